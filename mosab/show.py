"""``mosab show <what>``: pictures of the world.

- ``scene``: one scene of the configured source (classes + traversability) as PNG.
- ``episode``: one task episode driven by the oracle (the path follower on the ground truth): the
  global semantic map, both egocentric crops and the state vector side by side
  (PNG, the last frame) and an mp4 of the episode.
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
from mosab.agents.follower import carrot, steer
from mosab.errors import ConfigError, SceneError
from mosab.registry import get
from mosab.sim import geodesic, render
from mosab.sim.sources import ProceduralSource, make_source
from mosab.sim.world import World, WorldConfig

SCALE = 2


def run(cfg, run_dir: Path):
    shows = {"scene": show_scene, "episode": show_episode, "world": show_world}
    if cfg.what not in shows:
        raise ConfigError(f"unknown picture {cfg.what!r}; choose one of: {', '.join(shows)} (mosab show <what>)")
    return shows[cfg.what](cfg, run_dir)


def show_scene(cfg, run_dir: Path) -> Path:
    source = make_source(cfg.scenes, float(cfg.world.cell_m), float(cfg.world.robot.radius_m))
    scene = source[int(cfg.show.scene_index)]
    path = io.write_png(run_dir / f"{scene.name}.png", _with_legend(render.scene_image(scene, SCALE)))
    print(f"{scene.name}: {scene.shape[1]}x{scene.shape[0]} cells, {scene.free_area_m2:.1f} m² traversable -> {path}")
    return path


def show_episode(cfg, run_dir: Path, out_dir: Path | None = None, video: bool = True) -> Path:
    """Drive one episode with the oracle agent and draw every step."""
    from mosab.task.core import build_task

    task = build_task(cfg, num_envs=1)
    name = task.world.scene(0).name
    out_dir = Path(out_dir or run_dir)
    driver = get("agent", "oracle")(task, seed=int(cfg.seed))
    driver.reset(task, np.array([0]))
    writer, frame = None, None
    for t in range(int(cfg.show.steps)):
        actions, _ = driver.act(task, None)
        # a stand-in for a learned prediction: the label, smoothed (shows the overlay)
        pred = np.full((1, task.num_bins), 0.1 / (task.num_bins - 1), np.float32)
        pred[0, task.labels["waypoint_bin"][0]] = 0.9
        _, terminated, truncated, _ = task.step(actions, pred)
        frame = episode_panel(task, 0, f"{name}  step {t + 1}  found {task.num_found[0]}/{task.k[0]}")
        if video:
            if writer is None:
                writer = _video(out_dir / f"episode-{name}.mp4", frame.shape)
            writer.write(frame)
        if terminated[0] or truncated[0]:
            break
    if writer is not None:
        writer.release()
    path = io.write_png(out_dir / f"episode-{name}.png", frame)
    print(f"episode in {name}: {task.num_found[0]}/{task.k[0]} found in {task.steps[0]} steps -> {path}")
    return path


def _video(path: Path, shape) -> cv2.VideoWriter:
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10, (shape[1], shape[0]))
    if not writer.isOpened():
        raise ConfigError(f"OpenCV cannot write {path} (no mp4v encoder); run with a different show.out")
    return writer


def episode_panel(task, env: int, title: str, height: int = 336) -> np.ndarray:
    """BGR panel: global map (true top view) | coarse crop | fine crop | state vector."""
    world = task.world
    glob = np.ascontiguousarray(task.map.rgb(world, env)[::-1, :, ::-1])
    scale = min(height / glob.shape[0], 2 * height / glob.shape[1])
    glob = cv2.resize(glob, (max(1, int(glob.shape[1] * scale)), max(1, int(glob.shape[0] * scale))),
                      interpolation=cv2.INTER_NEAREST)
    glob = cv2.copyMakeBorder(glob, 0, height - glob.shape[0], 0, 0, cv2.BORDER_CONSTANT, value=(0, 0, 0))
    coarse, fine = task.crops()
    crops = [cv2.resize(np.ascontiguousarray(c[env].transpose(1, 2, 0)[:, :, ::-1]), (height, height),
                        interpolation=cv2.INTER_NEAREST) for c in (coarse, fine)]
    tiles = [_titled(glob, "global map"), _titled(crops[0], "coarse crop"), _titled(crops[1], "fine crop"),
             _titled(state_image(task, env, height), "robot state")]
    pad = lambda a: cv2.copyMakeBorder(a, 0, 0, 0, 6, cv2.BORDER_CONSTANT, value=(255, 255, 255))
    return _titled(np.hstack([pad(t) for t in tiles]), title)


def state_image(task, env: int, height: int) -> np.ndarray:
    """The state vector as labelled rows of grey cells (value 0..1; pose variance rescaled)."""
    vec = task.state()[env]
    rows = [(name, vec[sl]) for name, sl in task.slots.items()]
    img = np.full((height, 300, 3), 255, np.uint8)
    row_h = (height - 8) // len(rows)
    for i, (name, vals) in enumerate(rows):
        y = 4 + i * row_h
        cv2.putText(img, f"{name} ({len(vals)})", (4, y + row_h // 2 + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.36,
                    (0, 0, 0), 1, cv2.LINE_AA)
        v = vals.reshape(-1, task.num_bins) if len(vals) > 24 else vals[None]
        v = v / max(float(np.abs(v).max()), 1.0) if name != "pose_var" else v / max(float(v.max()), 1e-9)
        cells = cv2.resize((255 * (1 - np.clip(np.abs(v), 0, 1))).astype(np.uint8), (150, row_h - 4),
                           interpolation=cv2.INTER_NEAREST)
        img[y:y + row_h - 4, 140:290] = cells[..., None]
    return img


def rollout(world: World, steps: int, scripted: bool, rng: np.random.Generator, goals_per_env: int = 3):
    """Roll every env for ``steps``; scripted envs visit random goals with the path
    follower on the clearance-aware shortest paths, the others take uniform random actions."""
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
            xy, _ = carrot(world.fields_pen, current, world.trav, world.h, world.w, world.origin,
                           world.config.cell_m, world.pose, 0.5)
            angle, _ = geodesic.waypoint_bin(xy, world.pose)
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
            meta = scene.meta  # what its source knows: procedural apartments have rooms and a layout
            rows.append({"group": label, "scene": scene.name, "layout": meta.get("layout", "floor plan"),
                         "size_m": f"{scene.shape[1] * cell:.1f} x {scene.shape[0] * cell:.1f}",
                         "free_m2": f"{scene.free_area_m2:.1f}", "rooms": meta.get("rooms", ""),
                         "make_s": f"{load_s:.3f}",
                         "random_coll": int(results[False][0].collision_count[e]),
                         "scripted_goals": f"{int(results[True][3][e])}/{results[True][2].shape[1]}",
                         "scripted_m": f"{results[True][0].path_length[e]:.1f}"})
    io.write_png(out / "legend.png", render.legend())
    episodes = []
    for scenes in ({"source": "procedural", "split": "test"}, {"source": "igibson", "names": ["Merom_0_int"]}):
        ep_cfg = cfg.copy()
        OmegaConf.set_struct(ep_cfg, False)
        ep_cfg.scenes = OmegaConf.merge(_scenes_node(scenes["source"]), scenes)
        try:
            episodes.append(show_episode(ep_cfg, run_dir, out, video=False).name)
        except SceneError as err:
            print(f"episode figure skipped: {err}")
    bench = _quick_bench(cfg)
    page = _page(cfg, rows, images, bench, episodes)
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
    from mosab.bench import bench_world
    from mosab.runinfo import set_threads

    quick = OmegaConf.merge(cfg, {"bench": {"steps": 500, "repeats": 3, "num_envs": [16]}})
    set_threads(int(cfg.bench.threads), torch_too=False)
    return bench_world(quick)


def _scenes_node(source: str):
    """The packaged ``scenes/<source>.yaml`` group option as a config node."""
    from importlib import resources

    return OmegaConf.create(resources.files("mosab.conf").joinpath(f"scenes/{source}.yaml").read_text())


def _page(cfg, rows: list[dict], images: list, bench: dict, episodes: list[str]) -> str:
    table = _md_table(rows)
    lines = [
        "# The mosab world",
        "",
        "Generated by `make run` (`mosab show world`): procedural apartments of the `train` and `test` "
        "seed families and, when `../shared/scenes/igibson` exists, the eight iGibson training floor plans. "
        f"Each scene shows {int(cfg.show.steps)} control steps (10 Hz) of uniform random actions (left) and of a "
        "scripted driver that visits three random goals with the baselines' path follower on the world's "
        "clearance-aware shortest paths (right). Yellow: the camera's 128 rays at the last pose; red: the trajectory; grey discs: goals.",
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
    lines += ["", "Full figures: `mosab bench world` (JSON on the last line).", "",
              "## The task: semantic map, egocentric crops and robot state", "",
              "One episode each, driven by the oracle agent (`mosab show episode`, "
              "which also writes an mp4). Left to right: the global semantic map (black unexplored, blue free, green "
              "walls, red trace, target colours while wanted, grey once found), the coarse and fine egocentric crops "
              "(heading up, true top view; the 12 marks on the 0.5 m circle are the previous prediction, brightness = "
              "probability; here the smoothed label stands in for a learned prediction) and the robot-state vector.", ""]
    lines += [f"![{name}]({name})\n" for name in episodes]
    lines += ["## Pictures", ""]
    for label, name, fname in images:
        lines += [f"### {name} ({label})", "", f"![{name}]({fname})", ""]
    return "\n".join(lines)


def _md_table(rows: list[dict]) -> str:
    cols = list(rows[0])
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    out += ["| " + " | ".join(str(r[c]) for c in cols) + " |" for r in rows]
    return "\n".join(out)
