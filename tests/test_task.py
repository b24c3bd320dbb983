"""The multi-object search task: sampling, found rule, rewards, ends, state, envs."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import config_error
from mosab.errors import ConfigError, SceneError
from mosab.sim import geodesic
from mosab.sim.scene import Scene, SemanticClass, traversable_from_classes
from mosab.sim.sources import ProceduralSource
from mosab.sim.world import WorldConfig
from mosab.task import state as state_mod
from mosab.task.config import TaskConfig
from mosab.task.core import ObsConfig, SearchTask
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
    assert "task config: k_max=7 exceeds the 6" in config_error("task.k_max=7")
    assert "task config: k_max=7 exceeds the 6" in config_error("+eval.task={k_max: 7}")  # an evaluation's episodes
    assert config_error("task.k_min=3", "task.k_max=2") == "task config: need 1 <= k_min <= k_max"
    assert "found_metric must be 'euclidean' or 'geodesic'" in config_error("task.found_metric=manhattan")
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


def test_a_task_state_saved_with_entries_of_removed_switches_still_loads():
    # task states saved before 2026-12-21 (68f4730) also hold the direction filter, the new_best leg and the headings
    ep = Episode(0, (3.0, 2.0, 0.0), (2,), ((1.0, 1.0),))
    t = task_in(room(), ep)
    t.pred_episode[0] = True
    for _ in range(5):
        t.step(np.array([[0.5, 0.3]]), np.eye(12, dtype=np.float32)[[3]])
    old = t.state_dict()
    old.update(best=np.zeros(1), direction_world=np.full((1, 12), 1 / 12, np.float32))
    old["history"].update(yaws=np.zeros((1, 16)), last_yaw=np.zeros(1))
    t2 = task_in(room(), ep)
    t2.load_state_dict(old)
    np.testing.assert_array_equal(t2.state(), t.state())
    assert t2.pred_episode[0]
