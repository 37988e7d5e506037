# fem-tfm: set-up and the two entry points (see README).
#   make demo   - the default job: a small bubbling bed (2 ranks, its pictures), the steady shear flow
#                 (profile.json, ParaView files) and the wall figures
#   make test   - the whole test suite, serial and 2-rank MPI
#   make peers  - install the benchmarks' peer and client programs (OpenFOAM, ParaView) from Debian
#   make docs   - regenerate every table and number of docs/ that is cheap to compute (a few minutes; the
#                 transient MMS about 15 more)
VENV    := .venv
PY      := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
OUT     ?= results/demo
RANKS   ?= 2
# the bubbling bed of cases/fluidised_bed.toml on a coarse half column: 8 x 25 cells of 20 mm, a
# 0.25 m bed (noise breaks its mirror symmetry), 1.5 s; the strip shows 0.5-1.5 s, when voids form and rise
DEMO_BED := --end-time 1.5 --set mesh.parameters.cell_size=0.02 --set mesh.parameters.height=0.5 \
            --set initial.bed_height=0.25 --set initial.eps_s_noise=0.01
export OMP_NUM_THREADS ?= 1

.PHONY: venv demo test report docs bed-docs peers clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	@test -x $(PY) || { P=$$(PYTHON="$(PYTHON)" tools/find-python) && echo "using $$P" && $$P -m venv $(VENV); }
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	@touch $(STAMP)

demo: venv
	$(VENV)/bin/mpirun -n $(RANKS) $(VENV)/bin/fem-tfm run cases/fluidised_bed.toml --output $(OUT)/bubbling_bed $(DEMO_BED) --overwrite
	$(VENV)/bin/fem-tfm plot $(OUT)/bubbling_bed --from 0.5
	$(VENV)/bin/fem-tfm run cases/shear_flow.toml --output $(OUT)/shear_flow --overwrite
	$(VENV)/bin/fem-tfm plot $(OUT)/shear_flow
	$(VENV)/bin/fem-tfm walls figures --out $(OUT)/walls
	@echo "results in $(OUT)/:"
	@echo "  bubbling_bed/  eps_s.png (0.5-1.5 s) and a picture of every field, history.png (pressure drop, bed height), fields.xdmf for ParaView, summary.json"
	@echo "  shear_flow/    profile.png (every field across the gap), walls.png (slip, S/N, wall heat fluxes), fields.xdmf for ParaView, summary.json"
	@echo "  walls/         the wall-model figures (PNG)"

test: venv
	$(PY) -m pytest -q tests

report: venv
	$(PY) benchmarks/wall_accuracy.py --out docs/wall-closures.md

# make docs: the generated blocks of docs/*.md from their scripts, each writing docs/data/NAME.json with
# the git revision and the machine load (benchmarks/README.md); the bed's tables from its collected runs,
# the 5 mm start-up's from its data (benchmarks/startup_report.py alone measures it anew: about 20 min)
docs: venv
	$(PY) benchmarks/wall_accuracy.py --out docs/wall-closures.md
	$(PY) benchmarks/shear_flow_report.py
	$(PY) benchmarks/numerics_report.py
	$(PY) benchmarks/transient_mms_report.py
	$(PY) benchmarks/wall_form_cost.py --doc
	$(PY) benchmarks/bed_report.py
	$(PY) benchmarks/study_report.py
	$(PY) benchmarks/peer_closures_report.py
	$(PY) benchmarks/jet_bubble_report.py
	$(PY) benchmarks/peer_bed.py
	$(PY) benchmarks/paper_bed_umf.py
	$(PY) benchmarks/startup_report.py --render
	$(PY) benchmarks/plates_slab.py --render
	$(PY) benchmarks/solver_scaling.py --render
	$(PY) -m fem_tfm.case.markdown docs/case-files.md

# make bed-docs [BED_DOCS_ARGS="--cell-size 0.015" BED_DOCS_NAME=15mm-hdiv-2ranks]: a bed run over 2 s (long)
# collected into docs/data/bed-NAME.json and docs/figures/, then drawn into docs/fluidised-bed.md
BED_DOCS_ARGS ?= --cell-size 0.02
BED_DOCS_NAME ?= 20mm-hdiv-2ranks
bed-docs: venv
	$(PY) benchmarks/bubbling_bed.py --ranks 2 $(BED_DOCS_ARGS) --out results/bed-docs/$(BED_DOCS_NAME)
	$(PY) benchmarks/bed_report.py --collect results/bed-docs/$(BED_DOCS_NAME) --name $(BED_DOCS_NAME)

clean:
	rm -rf $(VENV) results

peers:
	tools/install-peers

# make bed [BED_ARGS="--ranks 1 --cell-size 0.02 --end-time 2"]: the bubbling bed over 2 s (benchmarks/README.md)
.PHONY: bed
bed: venv
	$(PY) benchmarks/bubbling_bed.py $(BED_ARGS)

# make peer [PEER_ARGS="--end-time 0.05 --ranks 2"]: cost against OpenFOAM (benchmarks/README.md)
.PHONY: peer
peer: venv peers
	$(PY) benchmarks/peer_openfoam.py $(PEER_ARGS)
