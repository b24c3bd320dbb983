"""Episode metrics on hand-built maps with known optimal tours."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from mosab.eval.metrics import by_k, episode_metrics, format_table, subset_tour, summarize, weighted
from mosab.sim import geodesic
from mosab.sim.scene import Scene, SemanticClass, traversable_from_classes

CELL = 0.033


def corridor_legs(start_x: float, targets_x: list[float]):
    """Leg distances from geodesic fields in a straight corridor along x (robot
    centre on row 10), where every shortest path is the straight line."""
    classes = np.zeros((21, 400), np.uint8)
    classes[[0, -1], :] = SemanticClass.WALL
    classes[:, [0, -1]] = SemanticClass.WALL
    scene = Scene("corridor", classes, traversable_from_classes(classes, CELL, 0.18), CELL)
    y = 10.5 * CELL
    targets = np.array([(x, y) for x in targets_x])
    fields = np.stack([geodesic.distance_field(scene.traversable, scene.world_to_cell(t)[None], CELL) for t in targets])
    return geodesic.leg_distances(fields, (start_x, y), targets, CELL)


U = 30 * CELL  # ~1 m in whole cells, so grid geodesics are exact
# start at 5 U; targets at +1, -2 and +3 U: nearest-first goes 6, 8, 3 (1 + 2 + 5 = 8 U),
# the optimum 3, 6, 8 (2 + 3 + 2 = 7 U)
START, TARGETS = (5 * 30 + 0.5) * CELL, [(x * 30 + 0.5) * CELL for x in (6, 3, 8)]


def test_the_reference_is_the_exact_tour_not_nearest_first():
    d0, D = corridor_legs(START, TARGETS)
    np.testing.assert_allclose(d0, np.array([1, 2, 3]) * U, rtol=1e-6)
    m = episode_metrics(d0, D, np.ones(3, bool), path_end=10 * U, path_last_find=10 * U)
    assert m["ref_optimal"] == pytest.approx(7 * U) and m["ref_greedy"] == pytest.approx(8 * U)
    assert m["success"] == 1 and m["progress"] == 1 and m["num_found"] == 3
    assert m["spl"] == pytest.approx(0.7) and m["spl_greedy"] == pytest.approx(0.8)
    assert m["ppl"] == pytest.approx(m["spl"])  # everything found at the end: PPL = SPL


def test_spl_is_capped_at_one_and_zero_without_success():
    d0, D = corridor_legs(START, TARGETS)
    short = episode_metrics(d0, D, np.ones(3, bool), path_end=6.5 * U, path_last_find=6.5 * U)  # found from afar
    assert short["spl"] == 1.0 and short["spl_greedy"] == 1.0
    partial = episode_metrics(d0, D, np.array([True, False, True]), path_end=30 * U, path_last_find=4.5 * U)
    assert partial["success"] == 0 and partial["spl"] == 0 and partial["spl_greedy"] == 0
    # L*(F) over the found pair {6, 8}: 1 + 2 = 3 U, walked 4.5 U until the last find
    assert partial["progress"] == pytest.approx(2 / 3)
    assert partial["ppl"] == pytest.approx(2 / 3 * 3 / 4.5)


def test_ppl_uses_the_best_order_of_the_found_subset():
    d0, D = corridor_legs(START, TARGETS)
    both_sides = np.array([True, True, False])  # 6 and 3: 1 + 3 = 4 U, against 2 + 3 = 5 U the other way
    assert subset_tour(d0, D, both_sides) == pytest.approx(4 * U)
    m = episode_metrics(d0, D, both_sides, path_end=20 * U, path_last_find=8 * U)
    assert m["ppl"] == pytest.approx(2 / 3 * 4 / 8)
    assert episode_metrics(d0, D, np.zeros(3, bool), 20.0, 0.0)["ppl"] == 0
    assert subset_tour(d0, D, np.zeros(3, bool)) == 0


def test_weighting_edge_cases():
    assert weighted(0.0, 5.0, 1.0) == 0.0
    assert weighted(1.0, 5.0, 10.0) == 0.5
    assert weighted(0.5, 5.0, 2.0) == 0.5


def test_summary_by_k_and_per_scene():
    rows = [{"episode": i, "scene": f"s{i % 2}", "k": 1 + i % 3, "success": float(i % 2 == 0), "num_found": 1,
             "spl": 0.5 * (i % 2 == 0), "spl_greedy": 0.6 * (i % 2 == 0), "progress": 1.0 if i % 2 == 0 else 0.5,
             "ppl": 0.4, "steps": 100, "collisions": 0} for i in range(6)]
    df = pd.DataFrame(rows)
    s = summarize(df)
    assert s["episodes"] == 6 and s["success_avg"] == 0.5
    assert s["success_by_k"] == {"1": 0.5, "2": 0.5, "3": 0.5, "4": None, "5": None, "6": None}
    assert s["spl_by_k"]["1"] == 0.25 and s["spl_greedy_avg"] == 0.3
    assert set(s["per_scene"]) == {"s0", "s1"} and s["per_scene"]["s0"]["success_avg"] == 1.0
    table = by_k(df)
    assert table.loc["episodes", "avg"] == 6 and np.isnan(table.loc["success", "4"])
    text = format_table(df, "title")
    assert "k=1" in text and "avg" in text and "50.0" in text
