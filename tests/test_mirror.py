"""The left-right mirror augmentation (mosab/agents/mirror.py) against a mirrored world."""
from __future__ import annotations

import numpy as np
import torch

from mosab.agents.mirror import mirror_batch, mirror_bins, mirror_label, mirror_maps, mirror_state
from mosab.sim.scene import Scene, SemanticClass, traversable_from_classes
from mosab.sim.world import WorldConfig
from mosab.task.config import TaskConfig
from mosab.task.core import ObsConfig, SearchTask
from mosab.task.episodes import Episode

CELL = 0.033
OBS = ObsConfig(coarse_px=64, coarse_m=14.784, fine_px=48, fine_m=3.168)


def asymmetric_room(h=240, w=300) -> np.ndarray:
    classes = np.zeros((h, w), np.uint8)
    classes[[0, -1], :] = SemanticClass.WALL
    classes[:, [0, -1]] = SemanticClass.WALL
    classes[:, 180:183] = SemanticClass.WALL  # a wall with a doorway near the top
    classes[150:190, 180:183] = SemanticClass.FREE
    classes[40:60, 60:90] = SemanticClass.TABLE
    return classes


def task_on(classes, pose, target, cat=2) -> SearchTask:
    scene = Scene("room", classes, traversable_from_classes(classes, CELL, 0.18), CELL)
    t = SearchTask([scene], TaskConfig(min_start_dist_m=0.0), WorldConfig(num_envs=1), OBS, seed=0)
    t.reset(np.array([0]), [Episode(0, pose, (cat,), (target,))])
    return t


def test_bin_mirror_is_an_involution_that_keeps_ahead_and_behind():
    p = mirror_bins(12)
    assert p[0] == 0 and p[6] == 6 and p[3] == 9 and p[1] == 11  # left (bin 3) <-> right (bin 9)
    assert torch.equal(p[p], torch.arange(12))
    bins = torch.arange(12)
    assert torch.equal(mirror_label(mirror_label(bins, 12), 12), bins)
    state = torch.randn(5, 12 + 16 * 12 + 13)
    assert torch.equal(mirror_state(mirror_state(state, 12, 16, 6), 12, 16, 6), state)


def test_the_mirrored_observation_is_the_observation_of_the_mirrored_world():
    """Crops, state and label of a world mirrored about x equal the mirror of the
    original's, step after step (crops to a few pixels of rounding)."""
    classes = asymmetric_room()
    width = classes.shape[1] * CELL
    pose, target = (3.5, 3.0, 1.2), (7.5, 5.6)  # the target behind the doorway
    a = task_on(classes, pose, target)
    b = task_on(classes[:, ::-1].copy(), (width - pose[0], pose[1], np.pi - pose[2]), (width - target[0], target[1]))
    rng = np.random.default_rng(0)
    checked = 0
    for step in range(40):
        oa, ob = a.observe(), b.observe()
        td = mirror_batch(_td(oa), 12, a.task_cfg.history, a.task_cfg.num_categories)
        for key in ("coarse_map", "fine_map"):
            same = (td[key].numpy() == ob[key]).all(1).mean()
            assert same >= 0.99, (step, key, same)
        np.testing.assert_allclose(td["state"].numpy(), ob["state"], atol=1e-4)
        off = abs(np.angle(np.exp(1j * (ob["waypoint_angle"][0] + oa["waypoint_angle"][0]))))
        assert off < 0.03, (step, ob["waypoint_angle"], oa["waypoint_angle"])
        edge = abs(np.angle(np.exp(1j * 12 * (oa["waypoint_angle"][0] - np.pi / 12)))) / 12
        if edge > 0.03:
            assert int(td["waypoint_bin"][0]) == int(ob["waypoint_bin"][0])
            checked += 1
        act = np.array([[rng.uniform(0.2, 1.0), rng.uniform(-1, 1)]])
        a.step(act)
        b.step(act * [1, -1])
    assert checked >= 30


def test_mirror_maps_flips_columns_only():
    x = torch.arange(2 * 3 * 4 * 4).reshape(2, 3, 4, 4)
    assert torch.equal(mirror_maps(x)[..., 0], x[..., 3]) and torch.equal(mirror_maps(x)[..., 1, :], x[..., 1, :].flip(-1))


def _td(obs):
    from tensordict import TensorDict

    keys = ("coarse_map", "fine_map", "state", "waypoint_bin")
    return TensorDict({k: torch.as_tensor(np.asarray(obs[k])) for k in keys}, batch_size=[1])
