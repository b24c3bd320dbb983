"""The multi-object search task: sampling, found rule, rewards, ends, state, envs."""
from __future__ import annotations

import numpy as np
import pytest

from mosab.errors import ConfigError, SceneError
from mosab.sim import geodesic
from mosab.sim.scene import Scene, SemanticClass, traversable_from_classes
from mosab.sim.sources import ProceduralSource
from mosab.sim.world import WorldConfig
from mosab.task import state as state_mod
from mosab.task.config import TaskConfig
from mosab.task.core import ObsConfig, SearchTask, StateInputs
from mosab.task.state import rotate_bins
from mosab.task.episodes import Episode, episode_set, sample_episode

CELL = 0.033
SMALL = ObsConfig(coarse_px=32, fine_px=24)


def room(h=120, w=200, wall_col=None, gap_rows=None) -> Scene:
    classes = np.zeros((h, w), np.uint8)
    classes[[0, -1], :] = SemanticClass.WALL
    classes[:, [0, -1]] = SemanticClass.WALL
    if wall_col is not None:
        classes[:, wall_col:wall_col + 3] = SemanticClass.WALL
        if gap_rows is not None:
            classes[gap_rows[0]:gap_rows[1], wall_col:wall_col + 3] = SemanticClass.FREE
    return Scene("room", classes, traversable_from_classes(classes, CELL, 0.18), CELL)


def task_in(scene, episode, **task_kw) -> SearchTask:
    t = SearchTask([scene], TaskConfig(**task_kw), WorldConfig(num_envs=1), SMALL, seed=0)
    t.reset(np.array([0]), [episode])
    return t


def drive(t: SearchTask, action, steps):
    out = []
    for _ in range(steps):
        out.append(t.step(np.array([action], np.float64)))
    return out


def test_sampled_targets_respect_distances_and_k():
    src = ProceduralSource("train", num_scenes=4)
    cfg = TaskConfig()
    rng = np.random.default_rng(0)
    for i in range(12):
        scene = src[i % 4]
        ep = sample_episode(scene, i % 4, cfg, rng)
        assert 1 <= ep.k <= 6 and len(set(ep.categories)) == ep.k
        start_rc = scene.world_to_cell(np.array(ep.start[:2]))
        field = geodesic.distance_field(scene.traversable, start_rc[None], CELL)
        xy = np.array(ep.targets)
        for p in xy:
            assert scene.traversable[tuple(scene.world_to_cell(p))]
            assert field[tuple(scene.world_to_cell(p))] >= 3.0
        gaps = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))[np.triu_indices(ep.k, 1)]
        assert (gaps >= 1.0 - CELL).all()
    assert all(e.k == 4 for e in episode_set(src, TaskConfig(fixed_k=4), 3, seed=1))
    ks = [e.k for e in episode_set(src, cfg, 6, seed=1)]
    assert sorted(set(ks)) == [1, 2, 3, 4, 5, 6]
    # fewer episodes per scene than k values: k still spreads evenly over the whole set
    few = [e.k for e in episode_set(src, cfg, 3, seed=1)]  # 4 scenes x 3 = 12 episodes
    assert sorted(few) == [1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6]
    assert episode_set(src, cfg, 2, seed=5) == episode_set(src, cfg, 2, seed=5)


def test_an_episode_starts_the_same_in_a_fresh_slot_and_in_one_that_ran_another_episode():
    scene = room()
    ep = sample_episode(scene, 0, TaskConfig(k_max=2), np.random.default_rng(3))
    other = sample_episode(scene, 0, TaskConfig(k_max=2), np.random.default_rng(4))
    fresh, reused = task_in(scene, ep), task_in(scene, other)
    rng = np.random.default_rng(0)
    for _ in range(30):  # the previous episode ends with a prediction drawn in its crops
        reused.step(rng.uniform(-1, 1, (1, 2)), rng.dirichlet(np.ones(reused.num_bins), 1).astype(np.float32))
    reused.reset(np.array([0]), [ep])
    for _ in range(3):
        a, b = fresh.observe(), reused.observe()
        for key in a:
            assert np.array_equal(a[key], b[key]), key
        pred = rng.dirichlet(np.ones(fresh.num_bins), 1).astype(np.float32)
        action = rng.uniform(-1, 1, (1, 2))
        fresh.step(action, pred)
        reused.step(action, pred)


def test_reference_habit_places_all_categories():
    src = ProceduralSource("train", num_scenes=1)
    ep = sample_episode(src[0], 0, TaskConfig(all_categories_present=True, fixed_k=2), np.random.default_rng(0))
    assert ep.k == 2 and len(ep.distractors) == 4
    assert sorted(ep.categories + tuple(c for c, _, _ in ep.distractors)) == list(range(6))


def test_a_scene_too_small_for_the_targets_is_a_clear_error():
    tiny = room(60, 60)
    with pytest.raises(SceneError, match="cannot hold 6 targets"):
        sample_episode(tiny, 0, TaskConfig(fixed_k=6, placement_tries=5), np.random.default_rng(0))


def test_config_errors():
    with pytest.raises(ConfigError, match="k_max=7 exceeds the 6"):
        TaskConfig(k_max=7)
    with pytest.raises(ConfigError, match="unknown key"):
        TaskConfig.from_dict({"kmax": 3})


def test_found_when_seen_and_near_with_rewards():
    t = task_in(room(), Episode(0, (1.0, 2.0, 0.0), (2,), ((4.0, 2.0),)))
    d0 = t.dist[0, 0]
    assert d0 == pytest.approx(3.0, abs=0.05)
    results = drive(t, [1.0, 0.0], 60)
    found_step = next(i for i, r in enumerate(results) if r[3][0] > 0)
    # found once within 1.3 m: 3.0 - 1.3 = 1.7 m at 0.05 m/step -> ~34 steps
    assert 32 <= found_step <= 36
    reward, terminated, truncated, found = results[found_step]
    assert found[0] == 1 and terminated[0] and not truncated[0] and t.success()[0]
    assert reward[0] == pytest.approx(10 - 0.0025, abs=0.06)  # no jump: the potential ends at 0
    for r, *_ in results[:found_step]:  # every earlier step: progress 0.05 m - time penalty
        assert r[0] == pytest.approx(0.05 - 0.0025, abs=1e-3)


def test_not_found_through_a_wall():
    # wall at x ~ 3.3 m with a gap far away; the target sits right behind it
    scene = room(wall_col=100, gap_rows=(95, 119))
    t = task_in(scene, Episode(0, (2.2, 1.0, 0.0), (0,), ((4.0, 1.0),)))
    assert np.hypot(4.0 - 2.2, 0.0) < 1.9
    drive(t, [1.0, 0.0], 20)  # up to the wall, 0.9 m from the target through it
    assert np.hypot(*(t.world.goal_xy[0, 0] - t.world.pose[0, :2])) < 1.3
    assert not t.map.seen[0, 0] and t.num_found[0] == 0 and t.wanted[0, 0]
    assert not t.observe()["target_seen"][0]  # its direction cannot be inferred from the map yet


def test_target_seen_label_turns_on_when_the_closest_target_is_mapped():
    # facing away at the start: the target 3 m ahead of +x is behind the camera
    t = task_in(room(), Episode(0, (1.0, 2.0, np.pi), (2,), ((4.0, 2.0),)))
    assert not t.observe()["target_seen"][0]
    for _ in range(40):  # turn on the spot until it comes into view
        drive(t, [0.0, 1.0], 1)
        if t.map.seen[0, 0]:
            break
    assert t.map.seen[0, 0] and t.observe()["target_seen"][0]


def test_the_privileged_vector_holds_the_ground_truth_a_critic_may_read():
    # target 3 m ahead behind the camera: not yet mapped, label straight back (bin 6 of 12)
    t = task_in(room(), Episode(0, (1.0, 2.0, np.pi), (2, 4), ((4.0, 2.0), (6.0, 3.0))))
    t.pred_episode[0] = True
    p = t.observe()["privileged"][0]
    assert p.shape == (12 + 5,) and p.dtype == np.float32
    assert p[:12].argmax() == 6 and p[:12].sum() == 1.0
    d = t.labels["goal_dist"][0]
    assert d == pytest.approx(3.0, abs=0.05)
    assert p[12] == pytest.approx(np.exp(-d / 3.0), rel=1e-5) and p[13] == pytest.approx(d / 30.0, rel=1e-5)
    assert p[14] == 0.0 and p[15] == pytest.approx(2 / 6) and p[16] == 1.0
    for _ in range(40):  # turn until the closest target is on the map
        drive(t, [0.0, 1.0], 1)
        if t.map.seen[0, 0]:
            break
    assert t.observe()["privileged"][0, 14] == 1.0
    t.wanted[0] = False  # none left: only the episode kind remains
    t._update_labels()
    assert np.array_equal(t.privileged()[0], np.r_[np.zeros(16), 1.0].astype(np.float32))
    assert t.state().shape[1] == state_mod.state_dim(12, t.history.history, 6)  # the state has none of it


def test_no_reward_jump_when_the_closest_target_changes():
    # two targets; driving left->right the closest switches from A to B, never found (blind: behind us)
    ep = Episode(0, (1.0, 2.0, 0.0), (0, 1), ((0.6, 3.5), (5.8, 2.0)))
    t = task_in(room(), ep, found_dist_m=0.01)
    closest = []
    for _ in range(80):
        r, *_ = t.step(np.array([[1.0, 0.0]]))
        closest.append(int(np.argmin(np.where(t.wanted[0], t.dist[0], np.inf))))
        assert abs(r[0] + 0.0025) <= 0.05 + 1e-3 + 0.01  # |progress| <= distance moved (+ grid slack)
    assert 0 in closest and 1 in closest


def test_new_best_progress_rewards_only_getting_closer_than_ever():
    # target 1.5 m behind the robot (never found): drive 1 m away, turn round, drive back past the start
    ep = Episode(0, (2.5, 2.0, 0.0), (0,), ((1.0, 2.0),))
    signed, best = (task_in(room(), ep, found_dist_m=0.01, reward_distance=mode) for mode in ("signed", "new_best"))
    plan = [([1.0, 0.0], 20), ([0.0, 1.0], 32), ([1.0, 0.0], 40)]
    r_signed, r_best, dist = [], [], []
    for action, steps in plan:
        r_signed += [r[0][0] for r in drive(signed, action, steps)]
        r_best += [r[0][0] for r in drive(best, action, steps)]
        dist += [best.dist[0, 0]]
    progress = np.array(r_best) + 0.0025
    assert (progress >= -1e-9).all()  # moving away costs nothing
    assert progress[:20] == pytest.approx(0.0, abs=1e-9) and min(r_signed[:20]) < -0.04  # the paper's reward penalises it
    start_d = 1.5
    closest = min(start_d, best.dist[0, 0])
    assert progress.sum() == pytest.approx(start_d - closest, abs=0.02)  # rewarded once, for the new ground only
    assert best.dist[0, 0] < start_d - 0.3  # it did get closer than at the start
    assert np.array_equal(signed.world.pose, best.world.pose)  # the reward changes nothing else
    with pytest.raises(ConfigError, match="reward_distance must be"):
        TaskConfig(reward_distance="clipped")


def test_explore_reward_pays_once_for_each_m2_the_scan_uncovers():
    # turning in place in an empty room: every new view pays, the first scan (the start's) does not,
    # and once the robot has looked all round nothing more is new
    ep = Episode(0, (3.3, 2.0, 0.0), (0,), ((1.0, 2.0),))
    plain, bonus = (task_in(room(), ep, found_dist_m=0.01, reward_explore=w) for w in (0.0, 0.05))
    turns = 2 * int(np.ceil(2 * np.pi / 0.1))  # two full turns at 1 rad/s, 10 Hz
    extra = [drive(bonus, [0.0, 1.0], 1)[0][0][0] - drive(plain, [0.0, 1.0], 1)[0][0][0]]
    start_view = bonus.map.explored_m2(bonus.world, 0)
    extra += [rb[0][0] - rp[0][0] for rp, rb in zip(drive(plain, [0.0, 1.0], turns - 1),
                                                     drive(bonus, [0.0, 1.0], turns - 1))]
    extra = np.array(extra)
    assert extra[0] == 0.0 and (extra >= 0).all() and extra[1:10].min() > 0
    assert extra[turns // 2 + 2:].sum() == pytest.approx(0.0, abs=1e-6)  # the second turn sees nothing new
    explored = bonus.map.explored_m2(bonus.world, 0)
    assert explored > 2 * start_view > 0  # the room is 6.6 m x 4.0 m; the start saw a third of it
    # all the rest, less the trace under the robot (painted, not scanned): 0.07 m2
    assert extra.sum() == pytest.approx(0.05 * (explored - start_view), rel=0.01)
    assert np.array_equal(plain.world.pose, bonus.world.pose)  # the reward changes nothing else
    with pytest.raises(ConfigError, match="reward_explore must be"):
        TaskConfig(reward_explore=-1.0)


def test_collision_penalty_and_termination():
    t = task_in(room(), Episode(0, (5.5, 2.0, 0.0), (0,), ((1.0, 2.0),)), max_collisions=3,
                reward_collision=-0.15)
    results = drive(t, [1.0, 0.0], 40)
    coll_rewards = [r[0][0] for r in results if t.world.collision_count[0] and r[0][0] < -0.1]
    assert coll_rewards and all(v == pytest.approx(-0.15 - 0.0025, abs=0.06) for v in coll_rewards)
    ended = next(i for i, r in enumerate(results) if r[1][0])
    assert t.world.collision_count[0] >= 4 and not results[ended][2][0] and not t.success()[0]


def test_truncation_at_the_step_limit():
    t = task_in(room(), Episode(0, (1.0, 2.0, 0.0), (0,), ((5.5, 2.0),)), max_steps=5)
    flags = [(r[1][0], r[2][0]) for r in drive(t, [0.0, 0.5], 5)]
    assert flags[:4] == [(False, False)] * 4 and flags[4] == (False, True)


def test_state_vector_slots():
    t = task_in(room(), Episode(0, (1.0, 2.0, 0.0), (4,), ((5.5, 2.0),)))
    s = state_mod.slots()
    assert state_mod.state_dim() == 12 + 16 * 12 + 2 + 1 + 1 + 1 + 2 + 6
    v = t.state()[0]
    assert v[s["direction"]].argmax() == t.labels["waypoint_bin"][0] == 0  # GT: straight ahead
    assert v[s["goal"]].tolist() == [0, 0, 0, 0, 1, 0]
    assert not v[s["pred_history"]].any() and v[s["pred_circvar"]][0] == 0
    p = np.full((1, 12), 0.02, np.float32)
    p[0, 5] = 0.78
    t.pred_episode[0] = True
    t.step(np.array([[0.5, 0.0]]), p)
    v = t.state()[0]
    assert np.allclose(v[s["direction"]], p[0])  # prediction episode: its own prediction
    t.step(np.array([[0.5, 0.0]]), p)
    v = t.state()[0]
    assert np.allclose(v[s["pred_history"]][-12:], p[0])  # the previous one entered the history
    assert v[s["pred_circvar"]][0] == pytest.approx(0.0, abs=1e-6)  # two identical directions
    assert v[s["prev_action"]].tolist() == [0.5, 0.0]
    t.pred_episode[0] = False
    assert t.state()[0][s["direction"]].argmax() == t.labels["waypoint_bin"][0]


def test_torchrl_env_specs_and_partial_reset():
    from torchrl.envs.utils import check_env_specs

    from mosab.task.torchrl_env import MultiObjectSearchEnv

    task = SearchTask(ProceduralSource("train", 4), TaskConfig(max_steps=20), WorldConfig(num_envs=3), SMALL, seed=0)
    env = MultiObjectSearchEnv(task)
    check_env_specs(env)
    td = env.reset()
    assert td["coarse_map"].shape == (3, 3, 32, 32) and td["fine_map"].dtype.is_floating_point is False
    roll = env.rollout(45, break_when_any_done=False)
    assert roll["next", "truncated"].any()  # the 20-step limit was hit and envs were reset
    assert (roll["next", "steps"] <= 20).all()


def test_gymnasium_env_passes_check_env():
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    import mosab.task  # noqa: F401  (registers the id)

    env = gym.make("mosab/MultiObjectSearch-v0", obs=SMALL, task=TaskConfig(max_steps=50))
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert set(obs) == {"coarse_map", "fine_map", "state"} and "waypoint_bin" in info
    obs, r, term, trunc, info = env.step(env.action_space.sample())
    assert isinstance(r, float)


def test_stable_baselines3_ppo_runs_unchanged():
    sb3 = pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    env = gym.make("mosab/MultiObjectSearch-v0", obs=ObsConfig(coarse_px=40, fine_px=40),
                   task=TaskConfig(max_steps=300))
    model = sb3.PPO("MultiInputPolicy", env, seed=0)  # defaults, unchanged
    model.learn(2000)


def test_the_task_runs_on_igibson_floor_plans():
    from conftest import SHARED_SCENES
    from mosab.sim.sources import IGibsonSource

    if not SHARED_SCENES.is_dir():
        pytest.skip("../shared/scenes/igibson not present")
    task = SearchTask(IGibsonSource(root=SHARED_SCENES, names=["Rs_int", "Merom_0_int"]), TaskConfig(),
                      WorldConfig(num_envs=2), SMALL, seed=0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        task.step(rng.uniform(-1, 1, (2, 2)))
    obs = task.observe()
    assert obs["coarse_map"].any() and task.map.explored_m2(task.world, 0) > 1.0
    assert (task.ref_optimal > 3.0).all()  # every target >= 3 m geodesic from the start


def test_in_open_space_the_label_is_the_targets_bearing_in_the_crop():
    """The target drawn in the heading-up coarse crop lies at the label's angle (to
    within the crop's pixel quantisation) and, away from bin edges, in its bin."""
    from mosab.mapping.palette import Palette

    scene, obs, pal = room(300, 300), ObsConfig(coarse_px=64, coarse_m=14.784, fine_px=48, fine_m=3.168), Palette()
    rng, robot, checked = np.random.default_rng(0), np.array([5.0, 5.0]), 0
    for _ in range(30):
        yaw, rel, dist, cat = rng.uniform(-np.pi, np.pi), rng.uniform(-np.pi, np.pi), rng.uniform(1.5, 3.5), 2
        target = robot + dist * np.array([np.cos(yaw + rel), np.sin(yaw + rel)])
        t = SearchTask([scene], TaskConfig(min_start_dist_m=0.0), WorldConfig(num_envs=1), obs, seed=0)
        t.reset(np.array([0]), [Episode(0, (*robot, yaw + rel), (cat,), (tuple(target),))])
        t.step(np.zeros((1, 2)))  # facing the target: it is mapped
        t.world.reset_poses(np.array([0]), np.array([[*robot, yaw]]))  # then turn away by rel
        t.dist[:] = t.world.goal_distances()
        t._update_labels()
        o = t.observe()
        rows, cols = np.nonzero((o["coarse_map"][0].transpose(1, 2, 0) == pal.targets[cat]).all(-1))
        ahead, left = 32 - rows.mean() - 0.5, 32 - cols.mean() - 0.5  # heading up, true top view
        pixel_angle = np.arctan2(left, ahead)
        tol = np.arctan2(0.75, np.hypot(ahead, left))  # the disc's centroid is within ~0.75 px
        err = abs(np.angle(np.exp(1j * (pixel_angle - o["waypoint_angle"][0]))))
        assert err <= tol, (np.degrees(pixel_angle), np.degrees(o["waypoint_angle"][0]))
        edge = abs(np.angle(np.exp(1j * 12 * (pixel_angle - np.pi / 12)))) / 12  # distance to a bin edge
        if edge > tol:
            width = 2 * np.pi / 12
            assert o["waypoint_bin"][0] == int(np.floor(np.mod(pixel_angle + width / 2, 2 * np.pi) / width)) % 12
            checked += 1
    assert checked >= 20


def test_soft_ground_truth_direction_peaks_at_the_label():
    src = ProceduralSource("train", num_scenes=4, base_seed=0)
    soft = SearchTask(src, TaskConfig(k_max=3, gt_kappa=3.0), WorldConfig(num_envs=4), SMALL, seed=0)
    hard = SearchTask(src, TaskConfig(k_max=3), WorldConfig(num_envs=4), SMALL, seed=0)
    for t in (soft, hard):
        t.reset(np.arange(4))
    d = soft.state()[:, soft.slots["direction"]]
    np.testing.assert_allclose(d.sum(1), 1.0, atol=1e-5)
    assert (d.argmax(1) == soft.labels["waypoint_bin"]).all() and 0.25 < d.max() < 0.45  # as soft as a prediction
    one_hot = hard.state()[:, hard.slots["direction"]]
    assert (one_hot.max(1) == 1.0).all() and (one_hot.sum(1) == 1.0).all()
    with pytest.raises(ConfigError, match="gt_kappa"):
        TaskConfig(gt_kappa=0.0)


@pytest.mark.parametrize("heading, expected_bin", [(0.0, 1), (0.3, 0), (0.8, 11)])
def test_mapped_direction_feeds_the_bearing_of_a_mapped_target_in_prediction_episodes(heading, expected_bin):
    # target 0 at 26.6 deg left of +x, 2.2 m away, in the camera's view; target 1 behind the
    # robot (never scanned from here): after one step standing still only the first is on the map
    t = task_in(room(), Episode(0, (1.0, 2.0, heading), (2, 3), ((3.0, 3.0), (0.3, 1.0))), k_min=2, k_max=2)
    drive(t, [0.0, 0.0], 1)
    assert t.map.seen[0, :2].tolist() == [True, False]
    one_hot = np.eye(12, dtype=np.float32)[expected_bin]
    assert np.array_equal(t.mapped_bearing()[0], one_hot)
    s, pred = state_mod.slots()["direction"], np.full((1, 12), 1 / 12, np.float32)
    t.pred_episode[0], t.history.last_pred[:] = True, pred
    assert np.allclose(t.state()[0][s], pred)  # off (the default): the prediction
    t.inputs = StateInputs(mapped_direction=True)
    assert np.array_equal(t.state()[0][s], one_hot)  # on: the mapped target's bearing
    t.pred_episode[0] = False
    assert t.state()[0][s].argmax() == t.labels["waypoint_bin"][0]  # ground-truth episodes keep the label
    t.pred_episode[0], t.wanted[0, 0] = True, False  # once the mapped one is found, only the unmapped one is left
    assert not t.mapped_bearing().any() and np.allclose(t.state()[0][s], pred)


def test_rotate_bins_turns_a_distribution_counter_clockwise_and_keeps_its_mass():
    rng = np.random.default_rng(0)
    p = rng.dirichlet(np.ones(12), size=4).astype(np.float32)
    whole = rotate_bins(p, np.full(4, 2 * 2 * np.pi / 12))  # two bins exactly: a shift
    np.testing.assert_allclose(whole, np.roll(p, 2, axis=1), atol=1e-6)
    np.testing.assert_allclose(rotate_bins(p, np.full(4, -2 * np.pi)), p, atol=1e-6)  # a full turn
    half = rotate_bins(np.eye(12, dtype=np.float32)[[0]], np.array([np.pi / 12]))  # half a bin left
    np.testing.assert_allclose(half[0, [0, 1]], [0.5, 0.5], atol=1e-6)
    angles = rng.uniform(-7, 7, size=4)
    turned = rotate_bins(p, angles)
    np.testing.assert_allclose(turned.sum(1), 1.0, atol=1e-5)
    centres = np.arange(12) * 2 * np.pi / 12  # the mean direction turns by the angle
    mean = lambda q: np.angle((q * np.exp(1j * centres)).sum(1))
    np.testing.assert_allclose(np.angle(np.exp(1j * (mean(turned) - mean(p) - angles))), 0.0, atol=0.08)


def test_history_in_the_current_heading_holds_a_world_fixed_guess_still():
    # the robot turns on the spot while its guess names world angle 0 (so the bin it outputs
    # moves the other way): turned into the current heading every history entry agrees, and
    # the guesses' circular variance is that of a guess held still; as made, they spread
    width = 2 * np.pi / 12

    def run(frame):
        t = task_in(room(), Episode(0, (3.0, 2.0, 0.0), (2,), ((1.0, 1.0),)), k_min=1, k_max=1)
        t.inputs = StateInputs(history_frame=frame)
        for _ in range(30):
            b = int(np.round(-t.world.pose[0, 2] / width)) % 12
            t.step(np.array([[0.0, 1.0]]), np.eye(12, dtype=np.float32)[[b]])
        state = t.state()[0]
        hist = state[t.slots["pred_history"]].reshape(t.task_cfg.history, 12)
        now = int(np.round(-t.world.pose[0, 2] / width)) % 12  # world angle 0 in today's heading
        off = np.abs((hist.argmax(1) - now + 6) % 12 - 6)
        return t, hist, off, float(state[t.slots["pred_circvar"]][0])

    t, hist, off, circvar = run("heading")
    _, _, off_made, circvar_made = run("made")  # the paper's: each entry in the frame it was made in
    assert off.max() <= 1 and off_made.max() >= 3  # it turned by 3+ bins over the history
    assert circvar < 0.02 and circvar_made > 0.1
    np.testing.assert_allclose(hist.sum(1), 1.0, atol=1e-5)  # turned, not lost
    t2 = task_in(room(), Episode(0, (3.0, 2.0, 0.0), (2,), ((1.0, 1.0),)), k_min=1, k_max=1)
    t2.inputs = t.inputs
    t2.load_state_dict(t.state_dict())  # the headings resume with the history
    np.testing.assert_array_equal(t2.state(), t.state())
    old = t.state_dict()
    for k in ("yaws", "last_yaw"):  # a task state saved before headings were kept still loads
        old["history"].pop(k)
    t2.load_state_dict(old)


@pytest.mark.parametrize("seconds", [0.0, 1.0])
def test_direction_filter_holds_a_world_fixed_guess_and_flattens_one_that_turns_with_the_robot(seconds):
    # the robot turns on the spot; guess A always names world angle 0 (so its bin moves as the
    # robot turns), guess B always says "straight ahead" (it turns with the robot)
    def run(guess):
        t = task_in(room(), Episode(0, (3.0, 2.0, 0.0), (2,), ((1.0, 1.0),)), k_min=1, k_max=1)
        t.inputs, t.pred_episode[0] = StateInputs(direction_filter_s=seconds), True
        for _ in range(40):
            yaw = t.world.pose[0, 2]
            b = 0 if guess == "ahead" else int(np.round(-yaw / (2 * np.pi / 12))) % 12
            t.step(np.array([[0.0, 1.0]]), np.eye(12, dtype=np.float32)[[b]])
        return t, t.state()[0][t.slots["direction"]]
    fixed_task, fixed = run("world")
    _, turning = run("ahead")
    assert fixed_task.world.pose[0, 2] != 0.0  # it did turn
    world_zero = int(np.round(-fixed_task.world.pose[0, 2] / (2 * np.pi / 12))) % 12
    assert abs((int(fixed.argmax()) - world_zero + 6) % 12 - 6) <= 1  # still pointing at world angle 0
    np.testing.assert_allclose([fixed.sum(), turning.sum()], 1.0, atol=1e-5)
    if seconds == 0:  # off (the default): the last prediction as it is
        assert turning.max() == 1.0 and turning.argmax() == 0 and fixed.max() == 1.0
    else:
        top2 = lambda q: np.sort(q)[-2:].sum()  # a guess rounded to whole bins spreads over two
        assert top2(fixed) > 0.8 and top2(turning) < 0.7 * top2(fixed)  # the turning guess is flattened ...
        assert int(turning.argmax()) in (9, 10, 11)  # ... and trails the left turn instead of leading it
    t2 = task_in(room(), Episode(0, (3.0, 2.0, 0.0), (2,), ((1.0, 1.0),)), k_min=1, k_max=1)
    t2.inputs = StateInputs(direction_filter_s=seconds)
    t2.load_state_dict(fixed_task.state_dict())  # the filter resumes exactly
    np.testing.assert_array_equal(t2.direction_world, fixed_task.direction_world)
    t2.reset(np.array([0]), [Episode(0, (3.0, 2.0, 0.0), (2,), ((1.0, 1.0),))])
    np.testing.assert_allclose(t2.direction_world, 1 / 12)  # a new episode starts uniform
