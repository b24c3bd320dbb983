"""The target slot (model.target_hint): hand-drawn crops with known answers, the task's state
vector, the mirrored state, the predictor benchmark's layout and the head's slot check."""
from __future__ import annotations

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from mosab.agents.mirror import mirror_state
from mosab.errors import ConfigError
from mosab.mapping.frontier import INNER_RADIUS_M, target_path_closeness
from mosab.mapping.palette import Palette
from mosab.task import state as state_mod
from mosab.task.core import StateInputs
from mosab.task.episodes import Episode

from conftest import config_error, crops_dataset
from test_task import drive, room, task_in

SIZE, EXTENT = 64, 14.784
PIXEL = EXTENT / SIZE
CENTRE = (0.5 * SIZE - np.arange(SIZE) - 0.5) * PIXEL
AHEAD, LEFT = np.meshgrid(CENTRE, CENTRE, indexing="ij")  # row: ahead of the robot, column: left of it


def paint(crop, where, rgb):
    for ch in range(3):
        crop[ch][where] = rgb[ch]


def walled(pal, n=1):
    crop = np.zeros((n, 3, SIZE, SIZE), np.uint8)
    for e in range(n):
        paint(crop[e], np.ones((SIZE, SIZE), bool), pal.wall)
    return crop


def test_a_wanted_target_in_open_space_lights_its_own_bin_at_its_distance():
    pal = Palette()
    crop = np.zeros((1, 3, SIZE, SIZE), np.uint8)
    paint(crop[0], np.hypot(AHEAD, LEFT) < 6.0, pal.free)
    paint(crop[0], (np.abs(AHEAD) < 0.4) & (LEFT > 3.0) & (LEFT < 3.8), pal.targets[2])  # 90 deg left, 3 m
    out = target_path_closeness(crop, pal, EXTENT, 12)[0]
    # per bin, the nearest target when the robot sets off that way: the bins beside also reach it
    assert out.argmax() == 3 and set(np.flatnonzero(out)) <= {2, 3, 4}
    assert out[3] == pytest.approx(np.exp(-3.0 / 3.0), abs=0.03)


def test_a_target_behind_a_wall_lights_the_doorway_and_found_or_unwanted_pieces_light_nothing():
    pal = Palette()
    crop = walled(pal, 3)
    for e in range(3):
        paint(crop[e], (np.abs(LEFT) < 0.5) & (AHEAD > -0.5) & (AHEAD < 3.0), pal.free)  # a corridor ahead
        paint(crop[e], (AHEAD > 2.0) & (AHEAD < 3.0) & (LEFT > 0) & (LEFT < 4.0), pal.free)  # turning left
    colour = [pal.targets[0], pal.found, pal.bed]  # wanted, found, a piece of furniture no one asked for
    for e in range(3):
        paint(crop[e], (AHEAD > 2.0) & (AHEAD < 3.0) & (LEFT >= 4.0) & (LEFT < 4.6), colour[e])
    out = target_path_closeness(crop, pal, EXTENT, 12)
    # the target lies at ~55 deg (bin 2) behind the corridor's wall; the path sets off ahead
    assert set(np.flatnonzero(out[0])) <= {0, 1} and out[0].any()
    along = -3.0 * np.log(out[0].max())
    assert np.hypot(2.5, 4.0) + 0.5 < along < 2.5 + 4.0 + 2 * PIXEL
    assert not out[1:].any()


def test_a_target_no_path_reaches_is_left_out():
    pal = Palette()
    crop = walled(pal)
    paint(crop[0], np.hypot(AHEAD, LEFT) < 1.5, pal.free)
    paint(crop[0], (AHEAD > 2.0) & (AHEAD < 2.6) & (np.abs(LEFT) < 0.5), pal.targets[5])  # beyond the wall
    assert not target_path_closeness(crop, pal, EXTENT, 12).any()


def test_a_target_inside_the_robots_disc_is_left_out():
    pal = Palette()
    crop = walled(pal)
    paint(crop[0], np.hypot(AHEAD, LEFT) < 3.0, pal.free)
    paint(crop[0], (np.abs(AHEAD) < 0.2) & (LEFT > 0.3) & (LEFT < 0.6), pal.targets[0])  # within INNER_RADIUS_M
    assert not target_path_closeness(crop, pal, EXTENT, 12).any()
    paint(crop[0], (np.abs(AHEAD) < 0.2) & (LEFT > 2.0) & (LEFT < 2.4), pal.targets[0])  # one further out is not
    assert target_path_closeness(crop, pal, EXTENT, 12)[0].argmax() == 3


def test_the_task_appends_the_target_slot_only_when_asked_and_it_shows_a_seen_target():
    t = task_in(room(), Episode(0, (1.0, 2.0, 0.0), (4,), ((5.5, 2.0),)))
    drive(t, [0.0, 0.0], 1)
    base = t.observe()["state"]
    assert base.shape[1] == state_mod.state_dim() and "target" not in t.slots
    t.inputs = StateInputs(target_hint=True)
    obs, s = t.observe(), t.slots
    assert obs["state"].shape[1] == state_mod.state_dim(target=True) == base.shape[1] + 12
    assert s["target"].start == base.shape[1]
    assert np.array_equal(obs["state"][:, :base.shape[1]], base)  # every other slot keeps its place
    expected = target_path_closeness(obs["coarse_map"], t.palette, t.obs_cfg.coarse_m, 12)
    assert np.array_equal(obs["state"][:, s["target"]], expected)
    assert np.array_equal(t.state()[:, s["target"]], expected)  # the same without crops at hand
    assert obs["target_seen"][0] and expected.any()  # the target 4.5 m straight ahead in an empty room
    assert expected[0].argmax() == obs["waypoint_bin"][0] == 0


def test_the_mirrored_state_mirrors_the_target_slot():
    sl = state_mod.slots(target=True)
    state = torch.rand(3, state_mod.state_dim(target=True))
    out = mirror_state(state, 12, 16, 6)
    perm = (-torch.arange(12)) % 12
    assert torch.equal(out[:, sl["target"]], state[:, sl["target"]][:, perm])
    assert torch.equal(mirror_state(out, 12, 16, 6), state)


def test_the_predictor_benchmark_appends_the_target_slot_a_model_reads():
    from mosab.eval.predictor import for_model

    pal = Palette()
    coarse = walled(pal, 2)
    paint(coarse[0], np.hypot(AHEAD, LEFT) < 3.0, pal.free)
    paint(coarse[0], (np.abs(AHEAD) < 0.4) & (LEFT < -2.0) & (LEFT > -2.6), pal.targets[1])
    m, data = len(coarse), crops_dataset(coarse)
    cfg = OmegaConf.create({"world": {"geodesic": {"num_bins": 12}}, "task": {"history": 16, "num_categories": 6},
                            "obs": {"coarse_m": EXTENT, "palette": {}}})
    assert for_model(data, cfg, {"target_hint": False}) is data
    out = for_model(data, cfg, {"target_hint": True})
    sl = state_mod.slots(target=True)
    assert out.state.shape == (m, state_mod.state_dim(target=True))
    assert np.array_equal(out.state[:, :state_mod.state_dim()], data.state)
    assert np.array_equal(out.state[:, sl["target"]], target_path_closeness(coarse, pal, EXTENT, 12))
    assert out.state[0, sl["target"]].argmax() == 9 and not out.state[1, sl["target"]].any()  # 90 deg right
    assert for_model(out, cfg, {"target_hint": True}) is out  # already laid out
    with pytest.raises(ConfigError, match="roll the dataset again"):
        for_model(out, cfg, {"target_hint": False})


def test_the_head_reads_the_target_slot_only_where_the_state_has_it(tmp_path):
    from test_train import trainer

    tr = trainer(tmp_path / "run")  # the method reads the slot
    sl = state_mod.slots(target=True)
    assert set(range(sl["target"].start, sl["target"].stop)) <= set(tr.model.head_index.tolist())
    assert config_error("model.target_hint=false") == \
        "model.head.state_slots names target, which the state has only with model.target_hint=true"
