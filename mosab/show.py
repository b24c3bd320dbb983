"""``mosab show <what>``: pictures of the world.

- ``scene``: one scene of the configured source (classes + traversability) as PNG.
- ``world``: the world tour, the main job until training lands: procedural
  apartments of both splits and the iGibson floor plans (when present) with a
  random and a scripted rollout each, camera rays, a speed benchmark and a
  markdown page, written to ``show.out`` (default ``reports/world``).
"""
from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np
from omegaconf import OmegaConf

from mosab import io
from mosab.errors import ConfigError, SceneError
from mosab.sim import render
from mosab.sim.sources import ProceduralSource, make_source
from mosab.sim.world import World, WorldConfig

SCALE = 2


def run(cfg, run_dir: Path):
    shows = {"scene": show_scene, "world": show_world}
    if cfg.what not in shows:
        raise ConfigError(f"unknown picture {cfg.what!r}; choose one of: {', '.join(shows)} (mosab show <what>)")
    return shows[cfg.what](cfg, run_dir)


def show_scene(cfg, run_dir: Path) -> Path:
    source = make_source(cfg.scenes, float(cfg.world.cell_m), float(cfg.world.robot.radius_m))
    scene = source[int(cfg.show.scene_index)]
    path = io.write_png(run_dir / f"{scene.name}.png", _with_legend(render.scene_image(scene, SCALE)))
    print(f"{scene.name}: {scene.shape[1]}x{scene.shape[0]} cells, {scene.free_area_m2:.1f} m² traversable -> {path}")
    return path


def steer(angle: np.ndarray) -> np.ndarray:
    """Scripted heading controller: turn in place beyond ~20°, else drive with
    v ∝ cos(error) and w ∝ error (the baselines' path follower, in brief)."""
    w = np.clip(2.0 * angle, -1.0, 1.0)
    v = np.where(np.abs(angle) > np.deg2rad(20), 0.0, np.cos(angle))
    return np.stack([v, w], -1)


def rollout(world: World, steps: int, scripted: bool, rng: np.random.Generator, goals_per_env: int = 3):
    """Roll every env for ``steps``; scripted envs visit random goals via the
    waypoint label, the others take uniform random actions."""
    n = world.num_envs
    if scripted:
        for e in range(n):
            world.set_goals(e, world.sample_free_xy(e, goals_per_env))
    goals = world.goal_xy[:, :goals_per_env].copy()
    traj = np.zeros((steps + 1, n, 2))
    traj[0] = world.pose[:, :2]
    reached = np.zeros(n, np.int64)
    for t in range(steps):
        if scripted:
            d = world.goal_distances()
            current = np.argmin(np.where(world.goal_active, np.arange(world.config.max_goals)[None], 99), axis=1)
            _, angle, _ = world.waypoint(current, lookahead_m=0.25)
            done_now = world.goal_active[np.arange(n), current] & (d[np.arange(n), current] < 0.3)
            world.goal_active[np.arange(n)[done_now], current[done_now]] = False
            reached += done_now
            actions = np.where(world.goal_active.any(1)[:, None], steer(angle), 0.0)
        else:
            actions = rng.uniform(-1, 1, size=(n, 2))
        world.step(actions)
        traj[t + 1] = world.pose[:, :2]
    return traj, goals, reached


def show_world(cfg, run_dir: Path) -> Path:
    out = Path(cfg.show.out)
    cell, radius = float(cfg.world.cell_m), float(cfg.world.robot.radius_m)
    world_cfg = OmegaConf.to_container(cfg.world, resolve=True)
    rng = np.random.default_rng(int(cfg.seed))
    groups = []
    for split in ("train", "test"):
        src = ProceduralSource(split, int(cfg.show.scenes), int(cfg.seed), cell, radius)
        groups.append((f"procedural {split}", src))
    try:
        groups.append(("iGibson train", make_source(OmegaConf.create({"source": "igibson"}), cell, radius)))
    except SceneError as err:
        print(f"iGibson floor plans skipped: {err}")
    rows, images = [], []
    for label, src in groups:
        t0 = time.perf_counter()
        scenes = [src[i] for i in range(len(src))]
        load_s = (time.perf_counter() - t0) / len(scenes)
        results = {}
        for scripted in (False, True):
            world = World(scenes, WorldConfig.from_dict({**world_cfg, "num_envs": len(scenes)}), seed=int(cfg.seed))
            world.load_scenes(np.arange(len(scenes)), np.arange(len(scenes)))
            world.reset_poses(np.arange(len(scenes)))
            results[scripted] = (world, *rollout(world, int(cfg.show.steps), scripted, rng))
        for e, scene in enumerate(scenes):
            panel = []
            for scripted in (False, True):
                world, traj, goals, reached = results[scripted]
                img = render.scene_image(scene, SCALE)
                scan = world.scan()
                ends = _ray_ends(world, scan, e)
                render.draw_rollout(img, scene, traj[:, e], (world.pose[e, :2], ends),
                                    goals[e] if scripted else None, world.pose[e], SCALE)
                title = f"{'scripted (waypoint label)' if scripted else 'random actions'}: " \
                        f"{world.path_length[e]:.1f} m, {int(world.collision_count[e])} collision steps" + \
                        (f", {int(reached[e])}/{goals.shape[1]} goals" if scripted else "")
                panel.append(_titled(img, title))
            h = max(p.shape[0] for p in panel)
            panel = [cv2.copyMakeBorder(p, 0, h - p.shape[0], 0, 8, cv2.BORDER_CONSTANT, value=(255, 255, 255))
                     for p in panel]
            fname = f"{scene.name}.png"
            io.write_png(out / fname, np.hstack(panel))
            images.append((label, scene.name, fname))
            meta = scene.meta
            rows.append({"group": label, "scene": scene.name, "layout": meta.get("layout", "floor plan"),
                         "size_m": f"{scene.shape[1] * cell:.1f} x {scene.shape[0] * cell:.1f}",
                         "free_m2": f"{scene.free_area_m2:.1f}", "rooms": meta.get("rooms", ""),
                         "make_s": f"{load_s:.3f}",
                         "random_coll": int(results[False][0].collision_count[e]),
                         "scripted_goals": f"{int(results[True][3][e])}/{results[True][2].shape[1]}",
                         "scripted_m": f"{results[True][0].path_length[e]:.1f}"})
    io.write_png(out / "legend.png", render.legend())
    bench = _quick_bench(cfg)
    page = _page(cfg, rows, images, bench)
    io.write_text(out / "README.md", page)
    print(f"world tour: {len(images)} scenes -> {out / 'README.md'}")
    return out / "README.md"


def _ray_ends(world: World, scan, env: int) -> np.ndarray:
    ang = world.pose[env, 2] + world.ray_angles()
    d = scan.depth[env].astype(np.float64)
    return world.pose[env, :2] + d[:, None] * np.stack([np.cos(ang), np.sin(ang)], -1)


def _titled(img: np.ndarray, title: str) -> np.ndarray:
    bar = np.full((22, img.shape[1], 3), 255, np.uint8)
    cv2.putText(bar, title, (4, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (0, 0, 0), 1, cv2.LINE_AA)
    return np.vstack([bar, img])


def _with_legend(img: np.ndarray) -> np.ndarray:
    leg = render.legend()
    width = max(img.shape[1], leg.shape[1])
    pad = lambda a: cv2.copyMakeBorder(a, 0, 0, 0, width - a.shape[1], cv2.BORDER_CONSTANT, value=(255, 255, 255))
    return np.vstack([pad(img), pad(leg)])


def _quick_bench(cfg) -> dict:
    from mosab.bench import _set_threads, bench_world

    quick = OmegaConf.merge(cfg, {"bench": {"steps": 500, "repeats": 3, "num_envs": [16]}})
    _set_threads(int(cfg.bench.threads))
    return bench_world(quick)


def _page(cfg, rows: list[dict], images: list, bench: dict) -> str:
    table = _md_table(rows)
    lines = [
        "# The mosab world",
        "",
        "Generated by `make run` (`mosab show world`): procedural apartments of the `train` and `test` "
        "seed families and, when `../shared/scenes/igibson` exists, the eight iGibson training floor plans. "
        f"Each scene shows {int(cfg.show.steps)} control steps (10 Hz) of uniform random actions (left) and of a "
        "scripted driver that visits three random goals by following the world's ground-truth waypoint label "
        "(right). Yellow: the camera's 128 rays at the last pose; red: the trajectory; grey discs: goals.",
        "",
        "![legend](legend.png)",
        "",
        "## Scenes",
        "",
        table,
        "",
        "## Speed (this machine, one run)",
        "",
        f"- world step + camera scan, 16 robots, random actions: **{bench['env_steps_per_s']:,.0f} env-steps/s**",
        f"- procedural apartment generation: median {bench['apartment_gen_s_median'] * 1e3:.0f} ms",
        f"- geodesic distance field, 700x700 grid: {bench['geodesic_field_ms_700']:.1f} ms",
    ]
    if bench.get("igibson_load_s_median") is not None:
        lines.append(f"- iGibson floor plan load (0.01 m PNG -> {cfg.world.cell_m} m grid): "
                     f"median {bench['igibson_load_s_median'] * 1e3:.0f} ms")
    lines += ["", "Full figures: `mosab bench world` (JSON on the last line).", "", "## Pictures", ""]
    for label, name, fname in images:
        lines += [f"### {name} ({label})", "", f"![{name}]({fname})", ""]
    return "\n".join(lines)


def _md_table(rows: list[dict]) -> str:
    cols = list(rows[0])
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    out += ["| " + " | ".join(str(r[c]) for c in cols) + " |" for r in rows]
    return "\n".join(out)
