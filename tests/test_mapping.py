"""The mapping module: what the global map records, and what the crops show where."""
from __future__ import annotations

import numpy as np
import pytest

from mosab.errors import ConfigError
from mosab.mapping import COARSE, FINE, Code, Palette, SemanticMap, egocentric_crops, priority
from mosab.sim.scene import Scene, SemanticClass, traversable_from_classes
from mosab.sim.sources import ProceduralSource
from mosab.sim.world import World, WorldConfig

CELL = 0.033
PAL = Palette()
NO_TARGETS = -np.ones((1, 6), np.int64)
ALL_WANTED = np.ones((1, 6), bool)


def scene(blocks=(), h_m: float = 4.0, w_m: float = 6.6, name: str = "room") -> Scene:
    """A walled room with (x0, x1, y0, y1, class) blocks in metres."""
    classes = np.zeros((round(h_m / CELL), round(w_m / CELL)), np.uint8)
    classes[[0, -1], :] = SemanticClass.WALL
    classes[:, [0, -1]] = SemanticClass.WALL
    for x0, x1, y0, y1, cls in blocks:
        classes[round(y0 / CELL):round(y1 / CELL), round(x0 / CELL):round(x1 / CELL)] = cls
    return Scene(name, classes, traversable_from_classes(classes, CELL, 0.18), CELL)


def setup(sc: Scene, pose, goals=None):
    world = World([sc], WorldConfig(num_envs=1))
    world.reset_poses([0], np.array([pose], float))
    if goals is not None:
        world.set_goals(0, np.array(goals, float))
    return world, SemanticMap(world)


def look(world, sm, pose=None, cat=NO_TARGETS, wanted=ALL_WANTED):
    if pose is not None:
        world.reset_poses([0], np.array([pose], float))
    sm.integrate(world, world.scan(), cat, wanted)


def code_at(sm, x, y, env=0):
    return sm.codes[env, int(y // CELL), int(x // CELL)]


def hwc(crops, env=0):
    return crops[env].transpose(1, 2, 0)


def pixels_of(img, rgb):
    """(rows, cols) of the pixels of exactly this colour."""
    return np.nonzero((img == np.array(rgb, np.uint8)).all(-1))


# -- the global map -----------------------------------------------------------

def test_cells_in_view_become_free_hits_become_walls_hidden_cells_stay_unexplored():
    world, sm = setup(scene([(4.0, 4.2, 1.5, 2.5, SemanticClass.WALL)]), (2.0, 2.0, 0.0))
    look(world, sm)
    assert code_at(sm, 3.0, 2.0) == Code.FREE  # ahead
    assert code_at(sm, 3.5, 2.4) == Code.FREE
    assert code_at(sm, 4.01, 2.0) == Code.WALL  # the block's near face
    assert code_at(sm, 4.1, 2.0) == Code.UNEXPLORED  # inside the block
    assert code_at(sm, 4.6, 2.0) == Code.UNEXPLORED  # behind it
    assert code_at(sm, 1.0, 2.0) == Code.UNEXPLORED  # behind the robot
    assert code_at(sm, 2.0, 3.2) == Code.UNEXPLORED  # 90 deg to the left, outside the 79 deg view
    far = sm.codes[0, int(0.4 // CELL):int(0.6 // CELL), -1]  # the outer wall, seen past the block
    assert (far == Code.WALL).sum() >= 3  # rays are ~5 cm apart there
    assert sm.explored_m2(world, 0) == pytest.approx(np.count_nonzero(sm.codes) * CELL**2)
    assert 0 < sm.explored_m2(world, 0) < 4.0 * 6.6 / 2


def test_doorways_seen_through_are_doors_and_furniture_takes_its_code():
    sc = scene([(3.0, 3.1, 0.0, 4.0, SemanticClass.WALL), (3.0, 3.1, 1.6, 2.4, SemanticClass.DOOR),
                (4.5, 4.8, 1.8, 2.2, SemanticClass.SOFA), (4.5, 4.8, 2.5, 2.8, SemanticClass.SINK)])
    world, sm = setup(sc, (2.0, 2.0, 0.0))
    look(world, sm)
    assert code_at(sm, 3.05, 2.0) == Code.DOOR
    assert code_at(sm, 4.0, 2.0) == Code.FREE  # beyond the doorway
    assert code_at(sm, 4.51, 2.0) == Code.SOFA
    assert code_at(sm, 4.51, 2.6) == Code.SINK
    assert code_at(sm, 3.01, 1.4) == Code.WALL  # the jamb wall beside the doorway
    assert code_at(sm, 3.5, 1.0) == Code.UNEXPLORED  # behind that wall


def test_trace_band_follows_the_path_and_is_never_overwritten():
    world, sm = setup(scene(), (1.0, 2.0, 0.0))
    look(world, sm)
    for _ in range(20):  # 1 m straight ahead
        world.step(np.array([[1.0, 0.0]]))
        look(world, sm)
    assert world.pose[0, 0] == pytest.approx(2.0, abs=1e-6)
    xs = np.arange(1.0, 2.0, CELL)
    for dy in (0.0, 0.04, -0.04):  # a band ~13 cm wide
        assert all(code_at(sm, x, 2.0 + dy) == Code.TRACE for x in xs)
    for dy in (0.1, -0.1):
        assert not any(code_at(sm, x, 2.0 + dy) == Code.TRACE for x in xs)
    trace = sm.codes == Code.TRACE
    look(world, sm, (3.0, 2.0, np.pi))  # look back along the path: rays cross the trace
    look(world, sm, (3.0, 2.3, np.pi))
    assert (sm.codes[trace] == Code.TRACE).all()
    assert code_at(sm, 0.5, 2.0) == Code.FREE  # the rays did mark the cells beyond it


def test_targets_in_view_are_painted_hidden_ones_are_not_found_ones_turn_grey():
    sc = scene([(4.0, 4.2, 1.5, 2.5, SemanticClass.WALL)])
    world, sm = setup(sc, (2.0, 2.0, 0.0), goals=[(3.0, 2.3), (4.8, 2.0), (3.2, 1.8)])
    cat = np.array([[2, 4, -1, -1, -1, -1]])
    wanted = np.array([[True, True, True, False, False, False]])
    look(world, sm, cat=cat, wanted=wanted)
    assert code_at(sm, 3.0, 2.3) == Code.TARGET_0 + 2
    assert code_at(sm, 3.1, 2.3) == Code.TARGET_0 + 2  # the disc, r = 0.15 m
    assert code_at(sm, 4.8, 2.0) == Code.UNEXPLORED  # behind the block
    assert code_at(sm, 3.2, 1.8) == Code.FREE  # slot without a category: never painted
    assert sm.seen[0, :3].tolist() == [True, False, False]

    wanted[0, 0] = False  # found: recoloured at once by mark_found ...
    sm.mark_found(world, [0], [0])
    assert code_at(sm, 3.0, 2.3) == Code.FOUND
    look(world, sm, (2.0, 2.0, np.pi), cat=cat, wanted=wanted)  # ... and stays found, out of view
    assert code_at(sm, 3.0, 2.3) == Code.FOUND
    assert sm.seen[0, 0]  # seen accumulates

    look(world, sm, (5.8, 2.0, np.pi), cat=cat, wanted=np.ones((1, 6), bool))  # see target 1 from the far side
    assert sm.seen[0, :2].all()
    assert code_at(sm, 4.8, 2.0) == Code.TARGET_0 + 4
    assert code_at(sm, 3.0, 2.3) == Code.TARGET_0 + 2  # integrate repaints from `wanted`
    look(world, sm, cat=cat, wanted=np.zeros((1, 6), bool))
    assert code_at(sm, 3.0, 2.3) == Code.FOUND and code_at(sm, 4.8, 2.0) == Code.FOUND

    sm.reset([0])
    assert not sm.codes.any() and not sm.seen.any() and not any(lv.any() for lv in sm.levels)


def test_rgb_is_the_palette_of_the_codes_over_the_scene_extent():
    world, sm = setup(scene(), (2.0, 2.0, 0.3))
    look(world, sm)
    img = sm.rgb(world, 0)
    assert img.shape == (world.h[0], world.w[0], 3) and img.dtype == np.uint8
    r, c = int(2.0 // CELL), int(3.0 // CELL)
    assert tuple(img[r, c]) == PAL.free
    assert tuple(img[r, int(2.0 // CELL)]) == PAL.trace
    assert tuple(img[0, 0]) == PAL.unexplored


def _pooled(level: np.ndarray) -> np.ndarray:
    """Reference 2x2 max-priority pooling."""
    n, h, w = level.shape
    pad = np.zeros((n, h + h % 2, w + w % 2), np.uint8)
    pad[:, :h, :w] = level
    blocks = pad.reshape(n, pad.shape[1] // 2, 2, pad.shape[2] // 2, 2).transpose(0, 1, 3, 2, 4).reshape(
        n, pad.shape[1] // 2, pad.shape[2] // 2, 4)
    pick = np.argmax(priority[blocks], -1)
    return np.take_along_axis(blocks, pick[..., None], -1)[..., 0]


def test_pooled_levels_stay_consistent_and_grow_with_the_world():
    src = ProceduralSource("test", num_scenes=3, base_seed=5)
    sizes = [src[i].classes.size for i in range(3)]
    small, big = int(np.argmin(sizes)), int(np.argmax(sizes))
    world = World(src, WorldConfig(num_envs=2), seed=1)
    world.load_scenes([0, 1], [small, small])
    world.reset_poses([0, 1])
    sm = SemanticMap(world)
    rng = np.random.default_rng(0)
    cat, wanted = -np.ones((2, 6), np.int64), np.ones((2, 6), bool)
    for t in range(60):
        if t == 30:  # a bigger scene arrives in env 1: the buffers grow, env 0's map is kept
            before = sm.codes[0, : world.h[0], : world.w[0]].copy()
            world.load_scenes([1], [big])
            world.reset_poses([1])
            sm.reset([1])
            sm.sync(world)
            assert sm.codes.shape[1:] == world.classes.shape[1:]
            assert (sm.codes[0, : world.h[0], : world.w[0]] == before).all()
        world.step(rng.uniform(-1, 1, (2, 2)))
        sm.integrate(world, world.scan(), cat, wanted)
    for lv in (1, 2):
        assert (sm.levels[lv] == _pooled(sm.levels[lv - 1])).all()


# -- crops ----------------------------------------------------------------------

YAWS = [0.0, np.pi / 2, np.pi, -np.pi / 4]


@pytest.mark.parametrize("yaw", YAWS)
@pytest.mark.parametrize("where", ["left", "ahead"])
def test_crop_is_a_heading_up_true_top_view(yaw, where):
    """A target on the robot's left shows on the crop's left, one ahead above the centre."""
    robot = np.array([4.0, 4.0])
    fwd, left = np.array([np.cos(yaw), np.sin(yaw)]), np.array([-np.sin(yaw), np.cos(yaw)])
    goal = robot + 1.0 * (left if where == "left" else fwd)
    world, sm = setup(scene(h_m=8.0, w_m=8.0), (*robot, yaw), goals=[goal])
    cat = np.array([[1, -1, -1, -1, -1, -1]])
    face = yaw + (np.pi / 2 if where == "left" else 0.0)
    look(world, sm, (*robot, face), cat=cat)  # see it, then turn back
    assert sm.seen[0, 0]
    world.reset_poses([0], np.array([[*robot, yaw]]))
    for size, extent in (FINE, COARSE, (64, 14.8)):
        rows, cols = pixels_of(hwc(egocentric_crops(sm, world, size, extent)), PAL.targets[1])
        assert len(rows) > 0
        offset = 1.0 / (extent / size)  # pixels from the centre
        du, dv = cols.mean() + 0.5 - size / 2, size / 2 - rows.mean() - 0.5  # right, up
        if where == "left":
            assert du == pytest.approx(-offset, abs=1.5) and abs(dv) < 1.5
        else:
            assert dv == pytest.approx(offset, abs=1.5) and abs(du) < 1.5


def test_wall_block_on_the_left_is_in_the_left_half():
    yaw = 0.7
    left = np.array([-np.sin(yaw), np.cos(yaw)])
    bx, by = np.array([3.0, 3.0]) + 0.9 * left
    sc = scene([(bx - 0.1, bx + 0.1, by - 0.1, by + 0.1, SemanticClass.CABINET)], h_m=6.0, w_m=6.0)
    world, sm = setup(sc, (3.0, 3.0, yaw + np.pi / 2))
    look(world, sm)
    world.reset_poses([0], np.array([[3.0, 3.0, yaw]]))
    img = hwc(egocentric_crops(sm, world, *FINE))
    rows, cols = pixels_of(img, PAL.cabinet)
    assert len(rows) > 0 and cols.max() < FINE[0] / 2 and abs(rows.mean() - FINE[0] / 2) < 6


@pytest.mark.parametrize("yaw", [0.0, np.pi / 2])
@pytest.mark.parametrize("size_extent", [FINE, COARSE])
def test_crop_scale_puts_a_wall_at_its_distance(yaw, size_extent):
    d = 1.0
    if yaw == 0.0:  # a wall across most of the room, 1 m ahead of the robot
        sc, pose = scene([(3.003, 3.2, 0.5, 3.5, SemanticClass.WALL)]), (3.003 - d, 2.0, yaw)
    else:
        sc, pose = scene([(0.5, 3.5, 3.003, 3.2, SemanticClass.WALL)], h_m=6.6, w_m=4.0), (2.0, 3.003 - d, yaw)
    world, sm = setup(sc, pose)
    look(world, sm)
    size, extent = size_extent
    img = hwc(egocentric_crops(sm, world, size, extent))
    column = (img[:, size // 2] == np.array(PAL.wall, np.uint8)).all(-1)
    face = np.flatnonzero(column[: size // 2]).max() + 1  # bottom edge of the wall's nearest pixel row
    assert face == pytest.approx(size / 2 - d / (extent / size), abs=1.0)


@pytest.mark.parametrize("yaw", [0.0, 0.3, np.pi / 2 + 0.2])
def test_downsampled_coarse_crop_keeps_a_thin_wall(yaw):
    """64 px over 14.8 m is 7 cells per pixel; the 12 cm wall is one cell thick in the map."""
    fwd, left = np.array([np.cos(yaw), np.sin(yaw)]), np.array([-np.sin(yaw), np.cos(yaw)])
    robot = np.array([4.0, 4.0])
    if abs(fwd[0]) > abs(fwd[1]):
        sc = scene([(6.0, 6.12, 0.0, 8.0, SemanticClass.WALL)], h_m=8.0, w_m=8.0)
    else:
        sc = scene([(0.0, 8.0, 6.0, 6.12, SemanticClass.WALL)], h_m=8.0, w_m=8.0)
    world, sm = setup(sc, (*robot, yaw))
    look(world, sm)
    size, extent = 64, 14.8
    img = hwc(egocentric_crops(sm, world, size, extent))
    wall = (img == np.array(PAL.wall, np.uint8)).all(-1)
    px = extent / size
    # every pixel column across the middle of the visible stretch has a wall pixel near the wall line
    for lateral in np.arange(-1.0, 1.0, px):
        p = robot + lateral * left
        dist = (6.0 - p[0]) / fwd[0] if abs(fwd[0]) > abs(fwd[1]) else (6.0 - p[1]) / fwd[1]
        j = int(np.floor(size / 2 - lateral / px))
        i = int(np.floor(size / 2 - dist / px))
        assert wall[max(i - 1, 0):i + 2, j].any(), (lateral, i, j)


def test_prediction_overlay_marks_bin_centres_with_intensity_of_the_probability():
    world, sm = setup(scene(), (3.0, 2.0, 0.4))
    look(world, sm)
    size, extent = FINE
    pred = np.zeros((1, 12), np.float32)
    pred[0, 3] = 1.0  # bin 3: 90 deg counter-clockwise = the robot's left
    img = hwc(egocentric_crops(sm, world, size, extent, pred))
    rows, cols = pixels_of(img, PAL.prediction)
    px = extent / size
    assert len(rows) == round(0.1 / px) ** 2  # one 0.1 m square
    assert cols.mean() + 0.5 - size / 2 == pytest.approx(-0.5 / px, abs=1.0)
    assert rows.mean() + 0.5 - size / 2 == pytest.approx(0.0, abs=1.0)

    plain = egocentric_crops(sm, world, size, extent)
    assert (egocentric_crops(sm, world, size, extent, np.zeros((1, 12), np.float32)) == plain).all()
    assert len(pixels_of(hwc(plain), PAL.prediction)[0]) == 0

    pred = np.full((1, 12), 1 / 12, np.float32)
    pred[0, 0] = 0.5  # bin 0 straight ahead
    img = hwc(egocentric_crops(sm, world, size, extent, pred))
    rows, cols = pixels_of(img, np.round(np.array(PAL.prediction) * 0.5))
    assert cols.mean() + 0.5 - size / 2 == pytest.approx(0.0, abs=1.0)
    assert size / 2 - rows.mean() - 0.5 == pytest.approx(0.5 / px, abs=1.0)
    dim = pixels_of(img, np.round(np.array(PAL.prediction) / 12))
    assert len(dim[0]) == 11 * len(rows)


def test_robot_disc_at_the_centre():
    world, sm = setup(scene(), (3.0, 2.0, 1.0))
    look(world, sm)
    for size, extent in (FINE, COARSE, (16, 14.8)):
        rows, cols = pixels_of(hwc(egocentric_crops(sm, world, size, extent)), PAL.robot)
        radius_px = max(0.18 / (extent / size), 1.0)
        assert len(rows) == pytest.approx(np.pi * radius_px**2, rel=0.35)
        assert rows.mean() + 0.5 == pytest.approx(size / 2) and cols.mean() + 0.5 == pytest.approx(size / 2)


def test_outside_the_map_is_unexplored_and_out_is_reused():
    world, sm = setup(scene(h_m=2.0, w_m=2.0), (1.0, 1.0, 0.0))
    look(world, sm)
    out = np.full((1, 3, 224, 224), 7, np.uint8)
    res = egocentric_crops(sm, world, *COARSE, out=out)
    assert res is out
    assert (out[0, :, :10, :10] == 0).all()  # 7 m from a 2 m room
    with pytest.raises(ValueError):
        egocentric_crops(sm, world, *COARSE, out=np.zeros((1, 3, 84, 84), np.uint8))


# -- batching -------------------------------------------------------------------

def test_batched_maps_and_crops_equal_each_env_alone():
    src = ProceduralSource("test", num_scenes=3, base_seed=2)
    scenes = [src[i] for i in range(3)]
    rng = np.random.default_rng(0)
    world = World(scenes, WorldConfig(num_envs=3), seed=0)
    world.load_scenes(np.arange(3), np.arange(3))
    world.reset_poses(np.arange(3))
    singles = []
    for e in range(3):
        goals = world.sample_free_xy(e, 3)
        world.set_goals(e, goals)
        one = World([scenes[e]], WorldConfig(num_envs=1))
        one.reset_poses([0], world.pose[e:e + 1])
        one.set_goals(0, goals)
        singles.append((one, SemanticMap(one)))
    sm = SemanticMap(world)
    cat = np.tile(np.array([0, 3, 5, -1, -1, -1]), (3, 1))
    wanted = np.tile(np.array([True, False, True, False, False, False]), (3, 1))
    for _ in range(40):
        actions = rng.uniform(-1, 1, (3, 2))
        pred = rng.dirichlet(np.ones(12), 3).astype(np.float32)
        world.step(actions)
        sm.integrate(world, world.scan(), cat, wanted)
        crops = [egocentric_crops(sm, world, *s, pred) for s in (COARSE, FINE, (48, 2.77))]
        for e, (one, sm1) in enumerate(singles):
            one.step(actions[e:e + 1])
            sm1.integrate(one, one.scan(), cat[e:e + 1], wanted[e:e + 1])
            h, w = one.h[0], one.w[0]
            assert (sm.codes[e, :h, :w] == sm1.codes[0, :h, :w]).all()
            assert (sm.seen[e] == sm1.seen[0]).all()
            for s, c in zip((COARSE, FINE, (48, 2.77)), crops):
                assert (c[e] == egocentric_crops(sm1, one, *s, pred[e:e + 1])[0]).all()
    assert sm.explored_m2(world, 0) > 1.0


# -- palette --------------------------------------------------------------------

def test_palette_overrides_and_errors():
    p = Palette.from_dict({"free": [10, 20, 30], "targets": [[1, 2, 3]] * 6})
    assert p.free == (10, 20, 30) and p.targets[5] == (1, 2, 3) and p.wall == Palette().wall
    lut = p.lut()
    assert lut.shape == (256, 3) and lut.dtype == np.uint8
    assert tuple(lut[Code.FREE]) == (10, 20, 30) and tuple(lut[Code.TARGET_0 + 5]) == (1, 2, 3)
    with pytest.raises(ConfigError, match=r"fre.*known: .*free"):
        Palette.from_dict({"fre": [0, 0, 0]})
    with pytest.raises(ConfigError, match="palette.wall"):
        Palette.from_dict({"wall": [0, 300, 0]})
    with pytest.raises(ConfigError, match="palette.trace"):
        Palette.from_dict({"trace": "red"})
    with pytest.raises(ConfigError, match="6 colours"):
        Palette.from_dict({"targets": [[0, 0, 0]]})


def test_default_palette_colours_are_distinct_and_priorities_ordered():
    p = Palette()
    colours = [p.unexplored, p.free, p.wall, p.door, p.shelf, p.sofa, p.table, p.sink, p.bed, p.cabinet,
               *p.targets, p.found, p.trace, p.robot, p.prediction]
    arr = np.array(colours, float)
    dist = np.linalg.norm(arr[:, None] - arr[None], axis=-1) + np.eye(len(arr)) * 1e9
    assert dist.min() > 75
    codes = sorted(set(Code) | {Code.TARGET_0 + i for i in range(6)})
    assert len(set(priority[codes])) == len(codes)  # distinct: the max does not depend on order
    targets = [priority[Code.TARGET_0 + i] for i in range(6)]
    assert min(targets) > priority[Code.FOUND] > max(priority[[Code.WALL, Code.DOOR, Code.SHELF, Code.CABINET]])
    assert min(priority[[Code.WALL, Code.DOOR, Code.SOFA]]) > priority[Code.TRACE] > priority[Code.FREE] > 0
