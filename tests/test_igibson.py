"""The iGibson floor-plan loader: frame convention, splits, errors, the shared scenes."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from conftest import SHARED_SCENES, needs_igibson
from mosab.errors import SceneError
from mosab.sim import igibson
from mosab.sim.scene import SemanticClass
from mosab.sim.sources import IGibsonSource

README_FREE_M2 = {"Merom_0_int": 56.4, "Benevolence_0_int": 11.9, "Pomaria_0_int": 45.9, "Wainscott_1_int": 119.6,
                  "Rs_int": 23.0, "Ihlen_0_int": 79.7, "Beechwood_1_int": 79.3, "Ihlen_1_int": 74.7}


def _write_layout(root, name, img):
    path = root / name / "layout" / "floor_trav_no_obj_0.png"
    path.parent.mkdir(parents=True)
    cv2.imwrite(str(path), img)
    return path


def test_world_pixel_convention_on_a_synthetic_png(tmp_path):
    # 10 m x 10 m image, origin at its centre; a free box at cols 600..699, rows 300..399:
    # x in [1.0, 2.0) m, y in [-2.0, -1.0) m (row = y / 0.01 + S/2, no flip).
    img = np.zeros((1000, 1000), np.uint8)
    img[300:400, 600:700] = 255
    _write_layout(tmp_path, "Box_int", img)
    scene = igibson.load_igibson_scene(tmp_path, "Box_int", cell_m=0.033, wall_erode_m=0.0)
    rows, cols = np.nonzero(scene.traversable)
    lo = scene.cell_to_world(np.array([rows.min(), cols.min()]))
    hi = scene.cell_to_world(np.array([rows.max(), cols.max()]))
    assert np.allclose(lo, [1.0, -2.0], atol=0.04) and np.allclose(hi, [2.0, -1.0], atol=0.04)
    assert scene.free_area_m2 == pytest.approx(1.0, rel=0.1)
    centre = scene.world_to_cell(np.array([1.5, -1.5]))
    assert scene.traversable[tuple(centre)]
    assert scene.classes[tuple(scene.world_to_cell(np.array([0.9, -1.5])))] == SemanticClass.WALL


def test_keeps_the_largest_region_and_thins_walls(tmp_path):
    img = np.zeros((600, 600), np.uint8)
    img[100:300, 100:500] = 255  # big room
    img[360:400, 100:140] = 255  # small island, dropped
    _write_layout(tmp_path, "Two_int", img)
    scene = igibson.load_igibson_scene(tmp_path, "Two_int", cell_m=0.033, wall_erode_m=0.15)
    island = scene.world_to_cell(np.array([(120 - 300) * 0.01, (380 - 300) * 0.01]))
    inside = (0 <= island[0] < scene.shape[0]) and (0 <= island[1] < scene.shape[1])
    assert not inside or not scene.traversable[tuple(island)]  # dropped (and cropped away)
    # free-but-not-traversable cells appear where the wall band was thinned
    assert ((scene.classes == SemanticClass.FREE) & ~scene.traversable).any()


def test_missing_scene_names_root_and_found(tmp_path):
    _write_layout(tmp_path, "Rs_int", np.full((100, 100), 255, np.uint8))
    with pytest.raises(SceneError) as err:
        IGibsonSource(root=tmp_path, split="train")
    msg = str(err.value)
    assert "Merom_0_int" in msg and str(tmp_path) in msg and "found: Rs_int" in msg


def test_missing_root_and_bad_split_are_clear(tmp_path):
    with pytest.raises(SceneError, match="does not exist"):
        IGibsonSource(root=tmp_path / "nope")
    with pytest.raises(SceneError, match="unknown iGibson split 'val'"):
        IGibsonSource(root=tmp_path, split="val")


def test_corrupt_and_malformed_pngs(tmp_path):
    bad = tmp_path / "Bad_int" / "layout" / "floor_trav_no_obj_0.png"
    bad.parent.mkdir(parents=True)
    bad.write_text("this is not a png")
    with pytest.raises(SceneError, match="not a readable PNG"):
        igibson.load_igibson_scene(tmp_path, "Bad_int")
    _write_layout(tmp_path, "Wide_int", np.full((100, 200), 255, np.uint8))
    with pytest.raises(SceneError, match="square"):
        igibson.load_igibson_scene(tmp_path, "Wide_int")
    _write_layout(tmp_path, "Black_int", np.zeros((100, 100), np.uint8))
    with pytest.raises(SceneError, match="no traversable"):
        igibson.load_igibson_scene(tmp_path, "Black_int")


@needs_igibson
def test_shared_training_scenes_load_with_the_documented_areas():
    source = IGibsonSource(root=SHARED_SCENES, split="train")
    assert source.names == list(igibson.SPLITS["train"])
    for i, name in enumerate(source.names):
        scene = source[i]
        assert scene.free_area_m2 == pytest.approx(README_FREE_M2[name], rel=0.03), name


@needs_igibson
def test_shared_scene_pixel_convention():
    img = igibson.read_layout_png(SHARED_SCENES / "Rs_int" / igibson.LAYOUT_FILE)
    free = (img == 255).astype(np.uint8)
    dist = cv2.distanceTransform(free, cv2.DIST_L2, 5)
    row, col = np.unravel_index(np.argmax(dist), dist.shape)  # deep inside free space
    side = img.shape[0]
    x, y = (col - side / 2) * 0.01, (row - side / 2) * 0.01
    scene = igibson.load_igibson_scene(SHARED_SCENES, "Rs_int")
    assert scene.traversable[tuple(scene.world_to_cell(np.array([x, y])))]
    # and a black pixel is never traversable
    brow, bcol = np.argwhere(cv2.erode(1 - free, np.ones((9, 9), np.uint8)) > 0)[0]
    cell = scene.world_to_cell(np.array([(bcol - side / 2) * 0.01, (brow - side / 2) * 0.01]))
    inside = (0 <= cell[0] < scene.shape[0]) and (0 <= cell[1] < scene.shape[1])
    assert not inside or not scene.traversable[tuple(cell)]


@needs_igibson
def test_mixed_source_draws_parts_by_weight_and_switches_split():
    from mosab.sim.sources import make_source

    parts = {"procedural": {"source": "procedural", "num_scenes": 10, "weight": 0.5},
             "igibson": {"source": "igibson", "root": str(SHARED_SCENES), "optional": True, "weight": 0.5}}
    mix = make_source({"source": "mix", "split": "train", "parts": parts}, 0.033, 0.18)
    assert len(mix) == 10 + 8 and mix[10].name == mix.names[10] and mix.names[0] == "procedural-train-0000"
    drawn = mix.sample_indices(np.random.default_rng(0), 4000)
    assert 0.45 < (drawn >= 10).mean() < 0.55 and drawn.min() >= 0 and drawn.max() < 18
    with pytest.warns(UserWarning, match="left out"):  # ../shared holds the 8 training floor plans only
        test = make_source({"source": "mix", "split": "test", "parts": parts}, 0.033, 0.18)
    assert test.names[0] == "procedural-test-0000" and not set(test.names) & set(mix.names)


def test_mixed_source_leaves_out_a_missing_optional_part(tmp_path):
    from mosab.sim.sources import make_source

    parts = {"procedural": {"source": "procedural", "num_scenes": 3},
             "igibson": {"source": "igibson", "root": str(tmp_path / "absent"), "optional": True}}
    with pytest.warns(UserWarning, match="optional part 'igibson' left out"):
        mix = make_source({"source": "mix", "parts": parts}, 0.033, 0.18)
    assert len(mix) == 3
    parts["igibson"]["optional"] = False
    with pytest.raises(SceneError, match="scenes.parts.igibson"):
        make_source({"source": "mix", "parts": parts}, 0.033, 0.18)
