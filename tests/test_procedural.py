"""Procedural apartments: determinism, seed families, bounds, closure, doors,
connectivity and furniture."""
import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mosab.sim.procedural import ApartmentConfig, apartment_seed, generate_apartment
from mosab.sim.scene import BLOCKS_ROBOT, FURNITURE, Scene, SceneError, SemanticClass as C, disk

CFG = ApartmentConfig()
LAYOUTS = CFG.layouts
SEEDS = range(30)


@pytest.fixture(scope="module")
def scenes() -> dict[str, list[Scene]]:
    """30 apartments of each layout family."""
    return {lay: [generate_apartment(s, ApartmentConfig(layouts=(lay,))) for s in SEEDS] for lay in LAYOUTS}


def all_scenes(scenes):
    return [sc for group in scenes.values() for sc in group]


def cells(scene: Scene, rect_m) -> tuple[slice, slice]:
    """Grid slices (rows, cols) of a world rectangle [x0, y0, x1, y1]."""
    (r0, c0), (r1, c1) = scene.world_to_cell(np.array(rect_m).reshape(2, 2) + [[1e-6], [-1e-6]])
    return slice(r0, r1 + 1), slice(c0, c1 + 1)


def test_same_seed_same_scene_and_different_seeds_differ():
    a, b = generate_apartment(7), generate_apartment(7)
    assert a.classes.tobytes() == b.classes.tobytes() and a.traversable.tobytes() == b.traversable.tobytes()
    assert a.meta == b.meta and a.name == b.name
    ss = apartment_seed("train", 3)
    assert np.array_equal(generate_apartment(ss).classes, generate_apartment(ss).classes)
    c = generate_apartment(8)
    assert a.shape != c.shape or not np.array_equal(a.classes, c.classes)
    assert generate_apartment(7, name="procedural-train-0007").name == "procedural-train-0007"


def test_seed_families_are_disjoint():
    train = {tuple(apartment_seed("train", i).generate_state(4)) for i in range(200)}
    test = {tuple(apartment_seed("test", i).generate_state(4)) for i in range(200)}
    assert len(train) == len(test) == 200 and not train & test
    assert apartment_seed("train", 5, base_seed=1).entropy != apartment_seed("train", 5).entropy
    with pytest.raises(ValueError, match="train.*test"):
        apartment_seed("val", 0)


def test_rooms_and_free_area_within_bounds(scenes):
    for lay, group in scenes.items():
        for sc in group:
            assert sc.source == "procedural" and sc.meta["layout"] == lay
            assert CFG.min_rooms <= sc.meta["rooms"] == len(sc.meta["rooms_m"]) <= CFG.max_rooms
            assert CFG.min_free_m2 <= sc.free_area_m2 <= CFG.max_free_m2
            assert sc.meta["free_m2"] == pytest.approx(sc.free_area_m2, abs=1e-3)
    # Corridors really are corridors: one, 1.1-1.6 m across (floor plus the wall).
    for sc in scenes["corridor"]:
        (x0, y0, x1, y1), = sc.meta["corridors_m"]
        assert 1.1 - 0.2 < min(x1 - x0, y1 - y0) < 1.6 and max(x1 - x0, y1 - y0) > 4.0


def test_apartment_is_closed(scenes):
    for sc in all_scenes(scenes):
        border = np.concatenate([sc.classes[[0, -1]].ravel(), sc.classes[:, [0, -1]].ravel()])
        assert (border == C.WALL).all()
        t = sc.traversable
        assert not (t[[0, -1]].any() or t[:, [0, -1]].any())


def test_doorways_are_door_wide(scenes):
    for sc in all_scenes(scenes):
        doors = (sc.classes == C.DOOR).astype(np.uint8)
        n, _, stats, _ = cv2.connectedComponentsWithStats(doors, connectivity=4)
        widths = np.maximum(stats[1:, cv2.CC_STAT_WIDTH], stats[1:, cv2.CC_STAT_HEIGHT]) * sc.cell_m
        assert n - 1 == len(sc.meta["doors_m"]) >= sc.meta["rooms"] + sc.meta["corridors"] - 1
        assert (widths >= CFG.door_min_m).all() and (widths <= CFG.door_max_m + 1e-9).all()


def test_door_approaches_are_free_of_furniture(scenes):
    furniture = np.array([c in FURNITURE for c in C])
    for sc in all_scenes(scenes):
        for x0, y0, x1, y1 in sc.meta["doors_m"]:
            clear = CFG.door_min_m  # a little under the 0.9 m clear zone, against rounding
            zone = [x0 - clear, y0, x1 + clear, y1] if x1 - x0 < y1 - y0 else [x0, y0 - clear, x1, y1 + clear]
            assert not furniture[sc.classes[cells(sc, zone)]].any()


def test_single_component_reaching_every_room(scenes):
    kernel = disk(CFG.robot_radius_m / CFG.cell_m)
    for sc in all_scenes(scenes):
        n, _ = cv2.connectedComponents(sc.traversable.astype(np.uint8), connectivity=8)
        assert n == 2
        would_be = cv2.dilate(BLOCKS_ROBOT[sc.classes].astype(np.uint8), kernel) == 0
        assert sc.traversable.sum() >= 0.95 * would_be.sum()
        for rect in sc.meta["rooms_m"] + sc.meta["corridors_m"]:
            assert sc.traversable[cells(sc, rect)].any()


def test_furniture_against_walls_and_free_standing(scenes):
    seen = set()
    free_standing = 0
    for sc in all_scenes(scenes):
        present = {C(c) for c in np.unique(sc.classes)} & set(FURNITURE)
        assert present, sc.name
        seen |= present
        # A table stands free: the cells around it are floor, not wall.
        tables = (sc.classes == C.TABLE).astype(np.uint8)
        _, _, stats, _ = cv2.connectedComponentsWithStats(tables, connectivity=4)
        for x, y, w, h, _ in stats[1:]:
            ring = sc.classes[y - 1:y + h + 1, x - 1:x + w + 1]
            free_standing += not (ring == C.WALL).any()
    assert seen == set(FURNITURE) and free_standing > 10


def test_every_layout_family_is_drawn():
    assert {generate_apartment(s).meta["layout"] for s in range(30)} == set(LAYOUTS)


def test_impossible_config_raises_scene_error():
    with pytest.raises(SceneError, match="3 tries"):
        generate_apartment(0, ApartmentConfig(min_free_m2=0.5, max_free_m2=1.0, max_tries=3))
    with pytest.raises(ValueError, match="bsp"):
        generate_apartment(0, ApartmentConfig(layouts=("maze",)))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**64 - 1), st.sampled_from(["train", "test"]))
def test_any_seed_gives_a_valid_scene(seed, split):
    for s in (seed, apartment_seed(split, seed % 10_000)):
        sc = generate_apartment(s)
        assert sc.classes.dtype == np.uint8 and sc.classes.max() < len(C)
        assert sc.classes.shape == sc.traversable.shape
        assert CFG.min_free_m2 <= sc.free_area_m2 <= CFG.max_free_m2
        assert not BLOCKS_ROBOT[sc.classes[sc.traversable]].any()
