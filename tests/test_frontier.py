"""The frontier slot (model.frontier_hint): hand-drawn crops with known answers, the task's
state vector and the mirrored state."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from mosab.agents.mirror import mirror_state
from mosab.errors import ConfigError
from mosab.mapping.frontier import INNER_RADIUS_M, frontier_closeness, frontier_path_closeness
from mosab.mapping.palette import Palette
from mosab.task import state as state_mod
from mosab.task.core import StateInputs
from mosab.task.episodes import Episode

from conftest import crops_dataset
from test_task import drive, room, task_in

SIZE, EXTENT = 64, 14.784
PIXEL = EXTENT / SIZE
CENTRE = (0.5 * SIZE - np.arange(SIZE) - 0.5) * PIXEL
AHEAD, LEFT = np.meshgrid(CENTRE, CENTRE, indexing="ij")  # row: ahead of the robot, column: left of it


def paint(crop, where, rgb):
    for ch in range(3):
        crop[ch][where] = rgb[ch]


def test_a_free_disc_in_the_unknown_has_its_edge_at_the_same_closeness_in_every_bin():
    crop = np.zeros((1, 3, SIZE, SIZE), np.uint8)
    paint(crop[0], np.hypot(AHEAD, LEFT) < 2.5, Palette().free)
    out = frontier_closeness(crop, Palette(), EXTENT, 12)[0]
    # the closest unexplored pixel beside the disc lies 2.5 m out, within a pixel
    assert np.all(out >= np.exp(-(2.5 + PIXEL) / 3.0)) and np.all(out <= np.exp(-(2.5 - PIXEL) / 3.0))


def test_a_corridor_ahead_that_ends_in_the_unknown_lights_the_bin_ahead_only():
    pal = Palette()
    crop = np.zeros((2, 3, SIZE, SIZE), np.uint8)
    for e in range(2):
        paint(crop[e], np.ones((SIZE, SIZE), bool), pal.wall)
    corridor = (np.abs(LEFT) < 0.5) & (AHEAD > -0.5) & (AHEAD < 4.0)
    paint(crop[0], corridor, pal.free)
    paint(crop[0], (np.abs(LEFT) < 0.5) & (AHEAD >= 4.0) & (AHEAD < 5.0), pal.unexplored)
    paint(crop[1], corridor, pal.trace)  # the same corridor, walled off at its end: no frontier
    out = frontier_closeness(crop, pal, EXTENT, 12)
    assert out[0, 0] == pytest.approx(np.exp(-4.0 / 3.0), abs=0.02) and not out[0, 1:].any()
    assert not out[1].any()


def test_frontier_next_to_the_robot_is_left_out():
    crop = np.zeros((1, 3, SIZE, SIZE), np.uint8)
    paint(crop[0], np.hypot(AHEAD, LEFT) < INNER_RADIUS_M - 2 * PIXEL, Palette().free)
    assert not frontier_closeness(crop, Palette(), EXTENT, 12).any()


def test_in_open_space_the_path_metric_is_the_straight_line():
    crop = np.zeros((1, 3, SIZE, SIZE), np.uint8)
    paint(crop[0], np.hypot(AHEAD, LEFT) < 2.5, Palette().free)
    out = frontier_path_closeness(crop, Palette(), EXTENT, 12)[0]
    # 8-connected steps of 1 and sqrt 2 overshoot a straight line by at most ~8%
    assert np.all(out >= np.exp(-(2.5 * 1.08 + PIXEL) / 3.0)) and np.all(out <= np.exp(-(2.5 - PIXEL) / 3.0))


def l_corridor(pal):
    """Walls everywhere but a corridor 3 m ahead that turns left for 4 m and ends in the unknown."""
    crop = np.zeros((1, 3, SIZE, SIZE), np.uint8)
    paint(crop[0], np.ones((SIZE, SIZE), bool), pal.wall)
    paint(crop[0], (np.abs(LEFT) < 0.5) & (AHEAD > -0.5) & (AHEAD < 3.0), pal.free)
    paint(crop[0], (AHEAD > 2.0) & (AHEAD < 3.0) & (LEFT > 0) & (LEFT < 4.0), pal.free)
    paint(crop[0], (AHEAD > 2.0) & (AHEAD < 3.0) & (LEFT >= 4.0) & (LEFT < 5.0), pal.unexplored)
    return crop


def test_a_frontier_round_a_corner_lights_the_way_the_path_leaves_not_its_bearing():
    pal = Palette()
    crop = l_corridor(pal)
    line = frontier_closeness(crop, pal, EXTENT, 12)[0]
    path = frontier_path_closeness(crop, pal, EXTENT, 12)[0]
    # the frontier lies at 53-63 deg (bin 2), behind the corridor's wall; the path sets off
    # up the corridor (within 32 deg of ahead at the disc's edge: bins 0 or 1)
    assert np.flatnonzero(line).tolist() == [2]
    assert set(np.flatnonzero(path)) <= {0, 1} and path.any()
    straight, along = -3.0 * np.log(line.max()), -3.0 * np.log(path.max())
    assert along > straight + 0.5 and along < 2.5 + 4.0 + 2 * PIXEL  # longer, yet no longer than the L


def test_a_frontier_no_path_reaches_is_left_out_by_the_path_metric_only():
    pal = Palette()
    crop = np.zeros((1, 3, SIZE, SIZE), np.uint8)
    paint(crop[0], np.ones((SIZE, SIZE), bool), pal.wall)
    paint(crop[0], np.hypot(AHEAD, LEFT) < 1.5, pal.free)  # the robot's walled room
    pocket = (AHEAD > 2.0) & (AHEAD < 3.0) & (np.abs(LEFT) < 1.0)  # beyond its wall, beside the unknown
    paint(crop[0], pocket, pal.free)
    paint(crop[0], (AHEAD >= 3.0) & (AHEAD < 4.0) & (np.abs(LEFT) < 1.0), pal.unexplored)
    assert frontier_closeness(crop, pal, EXTENT, 12)[0, 0] > 0  # the pocket's edge, straight ahead
    assert not frontier_path_closeness(crop, pal, EXTENT, 12).any()


def test_the_predictor_benchmark_appends_the_frontier_slot_a_model_reads():
    from omegaconf import OmegaConf

    from mosab.eval.predictor import for_model

    pal = Palette()
    coarse = np.concatenate([l_corridor(pal), np.zeros((1, 3, SIZE, SIZE), np.uint8)])
    m, data = len(coarse), crops_dataset(coarse)
    cfg = OmegaConf.create({"world": {"geodesic": {"num_bins": 12}}, "task": {"history": 16, "num_categories": 6},
                            "obs": {"coarse_m": EXTENT, "palette": {}}})
    assert for_model(data, cfg, {"frontier_hint": False}) is data
    out = for_model(data, cfg, {"frontier_hint": True, "frontier_metric": "path"})
    assert out.state.shape == (m, state_mod.state_dim(frontier=True))
    assert np.array_equal(out.state[:, :state_mod.state_dim()], data.state)
    assert np.array_equal(out.state[:, state_mod.slots(frontier=True)["frontier"]],
                          frontier_path_closeness(coarse, pal, EXTENT, 12))
    assert for_model(out, cfg, {"frontier_hint": True, "frontier_metric": "path"}) is out  # already laid out


def test_a_bad_frontier_metric_is_refused():
    with pytest.raises(ConfigError, match="frontier_metric"):
        StateInputs.of({"frontier_metric": "geodesic"})


def test_the_task_appends_the_frontier_slot_of_its_coarse_crop_only_when_asked():
    t = task_in(room(), Episode(0, (1.0, 2.0, 0.0), (4,), ((5.5, 2.0),)))
    drive(t, [0.0, 0.0], 1)
    base = t.observe()["state"]
    assert base.shape[1] == state_mod.state_dim() and "frontier" not in t.slots
    t.inputs = StateInputs(frontier_hint=True)
    obs = t.observe()
    s = t.slots
    assert obs["state"].shape[1] == state_mod.state_dim(frontier=True) == base.shape[1] + 12
    assert np.array_equal(obs["state"][:, :base.shape[1]], base)  # every other slot keeps its place
    expected = frontier_closeness(obs["coarse_map"], t.palette, t.obs_cfg.coarse_m, 12)
    assert np.array_equal(obs["state"][:, s["frontier"]], expected) and expected.any()
    assert np.array_equal(t.state()[:, s["frontier"]], expected)  # the same without crops at hand
    t.inputs = StateInputs(frontier_hint=True, frontier_metric="path")
    obs = t.observe()
    expected = frontier_path_closeness(obs["coarse_map"], t.palette, t.obs_cfg.coarse_m, 12)
    assert np.array_equal(obs["state"][:, s["frontier"]], expected) and expected.any()


def test_the_mirrored_state_mirrors_the_frontier_bins():
    sl = state_mod.slots(frontier=True)
    state = torch.zeros(1, state_mod.state_dim(frontier=True))
    state[0, sl["frontier"].start + 2] = 0.7  # 60 deg to the left
    out = mirror_state(state, 12, 16, 6)
    assert out[0, sl["frontier"]].argmax() == 10 and out[0, sl["frontier"]].max() == pytest.approx(0.7)
