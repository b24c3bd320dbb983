"""The left-right mirror augmentation (mosab/agents/mirror.py) against a mirrored world."""
from __future__ import annotations

import numpy as np
import torch

from mosab.agents.mirror import (mirror_batch, mirror_bins, mirror_label, mirror_maps, mirror_state, rotate_label,
                                 rotate_maps, rotate_state)
from mosab.sim.scene import Scene, SemanticClass, traversable_from_classes
from mosab.sim.world import WorldConfig
from mosab.task.config import TaskConfig
from mosab.task.core import ObsConfig, SearchTask, StateInputs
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


def test_a_quarter_turn_of_the_view_is_the_view_of_the_robot_turned_in_place():
    """On the same map, the robot turned 90 degrees clockwise sees the crops turned a quarter
    counter-clockwise, and its label and target slot move 3 bins (away from a bin's edge)."""
    classes = asymmetric_room()
    scene = Scene("room", classes, traversable_from_classes(classes, CELL, 0.18), CELL)
    t = SearchTask([scene], TaskConfig(min_start_dist_m=0.0), WorldConfig(num_envs=1), OBS, seed=0)
    t.inputs = StateInputs(target_hint=True)
    t.reset(np.array([0]), [Episode(0, (3.5, 3.0, 1.2), (2,), ((1.5, 6.0),))])  # the target in the room
    for _ in range(30):  # a full turn in place maps the room around the robot
        t.step(np.array([[0.0, 1.0]]))
    checked = 0
    for turn in np.linspace(0.0, 2 * np.pi, 9)[:-1]:
        t.world.pose[0, 2] += turn
        t._update_labels()
        a = t.observe()
        t.world.pose[0, 2] -= np.pi / 2
        t._update_labels()
        b = t.observe()
        t.world.pose[0, 2] += np.pi / 2 - turn
        for key in ("coarse_map", "fine_map"):
            same = (rotate_maps(torch.as_tensor(a[key]), 1).numpy() == b[key]).all(1).mean()
            assert same >= 0.995, (turn, key, same)
        state = rotate_state(torch.as_tensor(a["state"]), 12, t.task_cfg.history, t.task_cfg.num_categories, 1)
        target = t.slots["target"]
        np.testing.assert_allclose(state[:, target].numpy(), b["state"][:, target], atol=0.05)
        edge = abs(np.angle(np.exp(1j * 12 * (a["waypoint_angle"][0] - np.pi / 12)))) / 12
        if edge > 0.03:
            assert int(rotate_label(torch.as_tensor(a["waypoint_bin"]), 12, 1)[0]) == int(b["waypoint_bin"][0])
            checked += 1
    assert checked >= 6


def test_drawn_symmetries_turn_and_mirror_consistently_and_keep_commands_only_unturned():
    from mosab.agents.mirror import draw, transform

    gen = torch.Generator().manual_seed(0)
    coarse = torch.randint(0, 255, (64, 3, 8, 8), dtype=torch.uint8)
    fine = torch.randint(0, 255, (64, 3, 6, 6), dtype=torch.uint8)
    label = torch.randint(0, 12, (64,))
    state = torch.zeros(64, 12 + 16 * 12 + 13)
    state[torch.arange(64), label] = 1.0  # a direction input that equals the label
    command = torch.rand(64, 2)
    flip, quarters = draw("mirror_rot90", 64, gen)
    c, f, s, lab, cmd = transform(coarse, fine, state, label, command, (12, 16, 6), flip, quarters)
    holds = quarters == 0
    assert torch.equal(s[:, :12].argmax(1), lab)  # per-bin slots move with the label
    assert 5 < int(holds.sum()) < 30  # ~1/4 unturned
    # every sample is one of the square's 8 symmetries of the original
    for i in range(64):
        views = [rotate_maps(m, q) for m in (coarse[i], mirror_maps(coarse[i])) for q in range(4)]
        k = next(j for j, v in enumerate(views) if torch.equal(c[i], v))  # which one: its label follows
        base = label[i] if k < 4 else (-label[i]) % 12
        assert int(lab[i]) == int((base + 3 * (k % 4)) % 12)
    assert torch.equal(cmd[holds].abs(), command[holds].abs())


def test_the_batched_transform_is_each_samples_symmetry_applied_alone():
    """One gather per tensor gives, sample by sample, what mirroring then turning that sample
    alone gives: the same values and the memory format the crops came in."""
    from mosab.agents.mirror import mirror_command, transform

    dims, n = (12, 4, 6), 40
    gen = torch.Generator().manual_seed(1)
    flip, quarters = torch.rand(n, generator=gen) < 0.5, torch.randint(4, (n,), generator=gen)
    flip[:8], quarters[:8] = torch.tensor([False, True]).repeat_interleave(4), torch.arange(4).repeat(2)  # all 8
    state = torch.randn(n, 12 + 4 * 12 + 13 + 12, generator=gen)  # with a per-bin target slot at the end
    label, command = torch.randint(0, 12, (n,), generator=gen), torch.randn(n, 2, generator=gen)
    for fmt in (torch.contiguous_format, torch.channels_last):
        coarse = torch.randn(n, 3, 8, 8, generator=gen).contiguous(memory_format=fmt)
        fine = torch.randint(0, 255, (n, 1, 6, 6), generator=gen, dtype=torch.uint8)
        c, f, s, lab, cmd = transform(coarse, fine, state, label, command, dims, flip, quarters)
        assert c.is_contiguous(memory_format=fmt)
        for i in range(n):
            q, m = int(quarters[i]), bool(flip[i])
            one = (lambda x: rotate_maps(mirror_maps(x) if m else x, q))
            assert torch.equal(c[i], one(coarse[i])) and torch.equal(f[i], one(fine[i]))
            si = mirror_state(state[i:i + 1], *dims) if m else state[i:i + 1]
            assert torch.equal(s[i:i + 1], rotate_state(si, *dims, q) if q else si)
            li = mirror_label(label[i], 12) if m else label[i]
            assert int(lab[i]) == int(rotate_label(li, 12, q))
            assert torch.equal(cmd[i], mirror_command(command[i]) if m else command[i])
    flip[8:], quarters[8:] = False, 0  # identities beside other symmetries leave even an out-of-range label as it is
    odd = label - 20
    assert torch.equal(transform(coarse, fine, state, odd, command, dims, flip, quarters)[3][8:], odd[8:])


def test_test_time_augmentation_turns_each_views_answer_back_into_the_samples_bins():
    """A predictor that reads the direction slot (which moves as the label does) answers each
    mirrored or turned view in that view's bins; averaged back, the answer is the sample's own."""
    import contextlib

    from mosab.eval.predictor import Dataset, _predict_symmetric

    class ReadsDirection(torch.nn.Module):
        bf16 = False

        def autocast(self):
            return contextlib.nullcontext()

        def forward(self, coarse, fine, state):
            return 10.0 * state[:, :12] + 0.01 * torch.arange(12.0)  # a small bias: views disagree unless undone

    rng = np.random.default_rng(0)
    m, dim = 40, 12 + 16 * 12 + 13
    label = rng.integers(0, 12, m)
    state = np.zeros((m, dim), np.float32)
    state[np.arange(m), label] = 1.0
    data = Dataset(rng.integers(0, 255, (m, 3, 8, 8), dtype=np.uint8), rng.integers(0, 255, (m, 3, 6, 6), dtype=np.uint8),
                   state, label, label, np.zeros(m, bool), np.zeros(m, bool), np.zeros((m, 2), np.float32))
    for augment in ("mirror", "rot90", "mirror_rot90"):
        assert np.array_equal(_predict_symmetric(ReadsDirection(), data, augment, (12, 16, 6)), label), augment
