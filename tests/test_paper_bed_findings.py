"""benchmarks/paper_bed_findings.py on synthetic averages whose answers are known by construction:
a 4 x 4 bed of 2 cm cells, its outer columns the near-wall strips, every field of the 'new' and
the 'old' walls chosen so that each of the paper's findings holds (then, models swapped, the
comparisons fail), and each measured quantity computed here by hand."""
import copy
import importlib.util
import os

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_spec = importlib.util.spec_from_file_location("paper_bed_findings", os.path.join(ROOT, "benchmarks",
                                                                                  "paper_bed_findings.py"))
F = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(F)

N, H = 4, 0.02
CENTRES = [((i + 0.5) * H, (j + 0.5) * H) for j in range(N) for i in range(N)]
NEAR = np.array([x < H or x > (N - 1) * H for x, _ in CENTRES])


def _profile(height, values):
    return {"height": height, "position": [(i + 0.5) * H for i in range(N)], "mean": values}


def _averages(eps_wall, speed, hot_cells, theta_r, strips, v_centre):
    theta_t = np.full(N * N, 1e-4)
    theta_t[:hot_cells] = 1e-2
    return {"mesh": {"cell_centres": CENTRES, "cell_areas": [H * H] * (N * N), "bounds": [[0, N * H], [0, N * H]]},
            "options": {"bands": [0.0, 0.04, N * H], "wall_strip": H},
            "maps": {"eps_s": {"mean": list(np.where(NEAR, eps_wall, 0.4))},
                     "u_s": {"mean": [[0.0, speed]] * (N * N)},
                     "theta_t": {"mean": list(theta_t)}, "theta_r": {"mean": list(theta_r)}},
            "theta_strips": {"theta_r": [{"strip": "near_wall", "mean": strips[0]},
                                         {"strip": "bulk", "mean": strips[1]}]},
            "theta_bands": {"theta_t": [{"mean": 1e-4}, {"mean": 3e-4}]},
            "theta_vs_eps_s": {"theta_t": {"eps_s": [0.0125, 0.3125, 0.5125], "mean": [1e-2, 5e-3, 1e-4]}},
            "v_s_horizontal": [_profile(0.03, [-0.1, v_centre, v_centre, -0.1])],
            "mass_flux_horizontal": [_profile(0.03, [-5.0, 1.0, 1.0, -5.0])],
            "window": {"first": 1.0, "last": 6.0}}


NEW = _averages(0.6, 0.2, 1, np.where(NEAR, 1e-5, 3e-5), (1e-5, 3e-5), 0.2)
OLD = _averages(0.5, 0.1, 4, np.full(N * N, 2e-5), (2e-5, 2e-5), 0.3)


def _measured(new, old):
    avs = {"yang2017": new, "sinclair_jackson": old}
    threshold = F.theta_threshold(avs)
    return threshold, {k: F.measures(av, threshold) for k, av in avs.items()}


def test_each_quantity_is_the_hand_computed_one():
    threshold, m = _measured(NEW, OLD)
    assert threshold == pytest.approx(2e-4)              # twice the pooled median, 1e-4
    y, s = m["yang2017"], m["sinclair_jackson"]
    assert y["wall_dense_excess"] == pytest.approx(0.2) and s["wall_dense_excess"] == pytest.approx(0.1)
    assert y["circulation_m_s"] == pytest.approx(0.2) and s["circulation_m_s"] == pytest.approx(0.1)
    assert y["high_theta_area_fraction"] == pytest.approx(1 / 16)
    assert s["high_theta_area_fraction"] == pytest.approx(4 / 16)
    # Theta_r of the new walls: the 8 near-wall cells at 1e-5 and the 8 others at 3e-5: mean 2e-5, std 1e-5
    assert y["theta_r_variation"] == pytest.approx(0.5) and s["theta_r_variation"] == pytest.approx(0.0)
    assert y["theta_r_wall_over_bulk"] == pytest.approx(1 / 3)
    assert y["theta_peak_eps_s"] == 0.3125                  # the dilute bin's larger Theta is not the bed's
    assert y["v_s_centre_wall"] == [(0.03, 0.2, -0.1)] and s["v_s_centre_wall"] == [(0.03, 0.3, -0.1)]
    assert y["mass_flux_wall"] == [(0.03, -5.0)]


def test_the_findings_hold_by_construction_and_the_comparisons_fail_with_the_models_swapped():
    _, m = _measured(NEW, OLD)
    assert all(v is True for _, _, v in F.verdicts(m))
    _, swapped = _measured(OLD, NEW)
    by_fig = {}
    for fig, text, v in F.verdicts(swapped):
        by_fig.setdefault(fig, []).append(v)
    assert by_fig["7"] == [False] and by_fig["9"] == [False] and by_fig["10"] == [False] and by_fig["11"] == [False]
    assert by_fig["15"] == [True, False]          # up/down still holds; the faster centre is now the new walls'
    assert by_fig["12"] == by_fig["14"] == by_fig["16"] == [True]


def test_a_comparison_without_both_models_is_not_measured():
    m = {"yang2017": F.measures(copy.deepcopy(NEW), 2e-4)}
    v = {(fig, text): ok for fig, text, ok in F.verdicts(m)}
    assert [ok for (fig, _), ok in v.items() if fig in ("7", "9", "10", "11")] == [None] * 4
    assert v[("12", "Theta rises with height")] is True
