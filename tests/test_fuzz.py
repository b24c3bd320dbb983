"""World fuzzing (:mod:`mosab.fuzz`): hypothesis-drawn random rollouts in every scene
source, one longer rollout across all of them, and the checker catching planted
bugs.  The long run is ``mosab bench fuzz steps=10000000``."""
from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st

from conftest import SHARED_SCENES
from mosab.fuzz import Fuzzer, fuzz
from mosab.mapping.palette import Code
from mosab.sim.scene import SemanticClass
from mosab.sim.sources import IGibsonSource, ProceduralSource
from mosab.sim.world import CameraConfig, GeodesicConfig, RobotConfig, WorldConfig

SOURCES = {"procedural-train": ProceduralSource("train", num_scenes=12, base_seed=5),
           "procedural-test": ProceduralSource("test", num_scenes=12, base_seed=5)}
if SHARED_SCENES.is_dir():
    SOURCES["igibson"] = IGibsonSource(root=SHARED_SCENES, names=["Rs_int", "Benevolence_0_int", "Merom_0_int"])


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), source=st.sampled_from(sorted(SOURCES)), connectivity=st.sampled_from([8, 16]),
       offset=st.sampled_from([0.0, 0.1]), substeps=st.integers(1, 4), penalty=st.sampled_from([0.0, 4.0]))
def test_world_invariants_hold_on_random_rollouts(seed, source, connectivity, offset, substeps, penalty):
    world = WorldConfig(num_envs=4, robot=RobotConfig(substeps=substeps), camera=CameraConfig(offset_m=offset),
                        geodesic=GeodesicConfig(connectivity=connectivity, penalty=penalty))
    fz = Fuzzer(SOURCES[source], world, seed=seed, max_steps=60, check_every=5, name=source).run(4 * 100)
    assert not fz.failures, fz.examples


def test_a_longer_random_rollout_across_all_sources():
    out = fuzz(SOURCES, 4500, WorldConfig(num_envs=8), seed=1)
    assert out["failures"] == 0, out["examples"]
    assert out["steps"] >= 4500 and out["sources"] == list(SOURCES)


def test_the_checker_catches_planted_bugs():
    fz = Fuzzer(SOURCES["procedural-train"], WorldConfig(num_envs=2), seed=0, check_every=1).run(40)
    assert not fz.failures, fz.examples
    w, m = fz.task.world, fz.task.map
    h, wd = w.h[0], w.w[0]
    # the robot inside a wall
    r, c = np.argwhere(~w.trav[0, :h, :wd])[0]
    pose = w.pose[0].copy()
    w.pose[0, :2] = w.origin[0] + (np.array([c, r]) + 0.5) * w.config.cell_m
    fz._check_pose()
    w.pose[0] = pose
    # a ray through a wall: its first cell made opaque
    first = w.last_scan.cells[0][w.last_scan.count[0] > 1][0, 0]
    cls = w.classes[0].reshape(-1)[first]
    w.classes[0].reshape(-1)[first] = SemanticClass.WALL
    fz._check_scan()
    w.classes[0].reshape(-1)[first] = cls
    # a map cell no ray reached (written around the map's own bookkeeping), a sensed cell of the wrong class
    r, c = np.argwhere((m.codes[0, :h, :wd] == Code.UNEXPLORED) & ~fz.allowed[0, :h, :wd])[0]
    m.codes[0, r, c] = Code.WALL
    r, c = np.argwhere(m.codes[0, :h, :wd] == Code.FREE)[0]
    m.codes[0, r, c] = Code.SOFA
    fz._check_map()
    # a dent in a goal's geodesic field
    r, c = np.argwhere(np.isfinite(w.fields[0, 0, :h, :wd]) & (w.fields[0, 0, :h, :wd] > 1.0))[0]
    w.fields[0, 0, r, c] -= 0.5
    fz._check_goals([0])
    assert {"pose_off_traversable", "ray_through_wall", "map_marks_unseen_cell", "map_wrong_class",
            "map_pooled_level_stale", "field_jump_between_neighbours"} <= set(fz.failures)


def test_a_wrong_mark_is_caught_on_the_episodes_final_map():
    """Between whole-map sweeps, the map of every episode that ends is checked before its reset."""
    fz = Fuzzer(SOURCES["procedural-train"], WorldConfig(num_envs=2), seed=0, max_steps=30, map_every=10**9).run(10)
    m, w = fz.task.map, fz.task.world
    r, c = np.argwhere((m.codes[1, : w.h[1], : w.w[1]] == Code.UNEXPLORED) & ~fz.allowed[1, : w.h[1], : w.w[1]])[0]
    m.codes[1, r, c] = Code.WALL  # written around the map's bookkeeping, far from anything a ray saw
    fz.run(2 * 30)  # both episodes end
    assert fz.failures["map_marks_unseen_cell"] >= 1 and "env 1" in fz.examples[0]


def test_bench_fuzz_contract(tmp_path):
    import json

    from conftest import run_mosab

    res = run_mosab("bench", "fuzz", "steps=1000", "scenes=mix", f"hydra.run.dir={tmp_path}/fuzz", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["what"] == "fuzz" and out["steps"] >= 1000 and out["failures"] == 0
    assert {"procedural-train", "procedural-test", "config-mix-train"} <= set(out["sources"])  # what a run trains on
