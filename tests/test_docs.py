"""The docs reproduce: every generated block of README.md and docs/*.md is what its script draws from
the committed data (docs/data/*.json, each with its git revision and machine load), the inputs of
``make docs`` exist, the pictures the docs show are in the repository, and nothing points outside it.

Redrawing a block from its data is cheap, so a change to a generator or to the data that leaves a
doc behind fails here; recomputing the data is ``make docs`` (and ``make bed-docs`` for the bed).
"""
import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BENCHMARKS = ROOT / "benchmarks"
GENERATORS = ["shear_flow_report", "numerics_report", "bed_report", "wall_form_cost", "study_report", "startup_report",
              "peer_closures_report", "transient_mms_report", "jet_bubble_report", "peer_bed",
              "paper_bed_umf", "plates_slab", "solver_scaling"]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


@pytest.fixture(scope="module")
def modules():
    sys.path.insert(0, str(BENCHMARKS))
    try:
        yield {name: importlib.import_module(name) for name in GENERATORS}
    finally:
        sys.path.remove(str(BENCHMARKS))


def doc_blocks():
    sys.path.insert(0, str(BENCHMARKS))
    try:
        import docgen
    finally:
        sys.path.remove(str(BENCHMARKS))
    return {(path, name): (script, body) for path in DOCS for name, (script, body) in docgen.blocks(path).items()}


@pytest.mark.parametrize("generator", GENERATORS)
def test_every_block_is_what_its_data_draws(modules, generator):
    module = modules[generator]
    found = doc_blocks()
    drawn = module.blocks()
    assert drawn, generator
    for name, body in drawn.items():
        key = (Path(module.DOC), name)
        assert key in found, f"{module.DOC.name} has no generated block {name!r}"
        script, text = found[key]
        assert script == f"benchmarks/{generator}.py", (name, script)
        assert text == body.rstrip("\n") + "\n", (f"{module.DOC.name}: block {name!r} is out of date; run "
                                                 f"`.venv/bin/python benchmarks/{generator}.py --render` or `make docs`")


def test_no_block_without_a_generator():
    known = {f"benchmarks/{g}.py" for g in GENERATORS}
    orphans = [(p.name, n, s) for (p, n), (s, _) in doc_blocks().items() if s not in known]
    assert not orphans, orphans


def test_every_data_file_carries_its_revision_and_load():
    import json

    files = sorted((ROOT / "docs" / "data").glob("*.json"))
    assert files
    for f in files:
        p = json.loads(f.read_text())["provenance"]
        assert re.fullmatch(r"[0-9a-f]{40}", p["git_revision"] or ""), f.name
        assert len(p["load_end"]) == 3 and p["nproc"] >= 1, f.name


def test_make_docs_inputs_exist():
    text = (ROOT / "Makefile").read_text()
    target = re.search(r"^docs:.*?\n((?:\t.*\n)+)", text, re.M)
    assert target, "Makefile has no docs target"
    scripts = re.findall(r"benchmarks/[\w/]+\.py", target.group(1))
    assert {f"benchmarks/{g}.py" for g in GENERATORS} | {"benchmarks/wall_accuracy.py"} <= set(scripts)
    for s in scripts:
        assert (ROOT / s).is_file(), s


def test_pictures_the_docs_show_exist():
    for path in DOCS:
        for target in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", path.read_text()):
            assert (path.parent / target).is_file(), (path.name, target)


def test_nothing_points_outside_the_repository():
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    outside = ["../" + "shared", "shared/" + "papers", "shared/" + "docs"]   # spelt apart: this file has none
    hits = []
    for f in files:
        p = ROOT / f
        if not p.is_file() or p.suffix in (".png", ".h5", ".msh"):
            continue
        for i, line in enumerate(p.read_text(errors="replace").splitlines(), 1):
            if any(o in line for o in outside):
                hits.append(f"{f}:{i}: {line.strip()[:80]}")
    assert not hits, "\n".join(hits)
