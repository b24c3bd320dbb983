"""Real floor plans from the iGibson 2 dataset layout.

Reads ``<root>/<Scene>/layout/floor_trav_no_obj_0.png`` (8-bit grey, 255 =
traversable, 0.01 m/px, world origin at the image centre: ``col = x/0.01 + S/2``,
``row = y/0.01 + S/2``, no vertical flip; facts in ``shared/scenes/README.md``).
The PNGs are already inflated by about the robot radius plus a margin, so their
free pixels are the robot-centre traversability directly.  For the camera we
thin the black wall bands back towards the real walls (``wall_erode_m``).
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from mosab.sim.scene import Scene, SceneError, SemanticClass, crop_to_content, disk, largest_component

LAYOUT_FILE = Path("layout") / "floor_trav_no_obj_0.png"
PNG_CELL_M = 0.01
#: grey (neither 0 nor 255) pixels tolerated in a layout PNG (the shared Pomaria_0_int has 0.003%)
MAX_GREY_FRACTION = 0.01

#: The paper's split (iGibson challenge 2020 scenes); only `train` ships in shared/.
SPLITS = {
    "train": ("Merom_0_int", "Benevolence_0_int", "Pomaria_0_int", "Wainscott_1_int",
              "Rs_int", "Ihlen_0_int", "Beechwood_1_int", "Ihlen_1_int"),
    "test": ("Benevolence_1_int", "Wainscott_0_int", "Pomaria_2_int", "Benevolence_2_int",
             "Beechwood_0_int", "Pomaria_1_int", "Merom_1_int"),
}


def available_scenes(root: Path) -> list[str]:
    """Scene folders under ``root`` that hold a layout PNG."""
    return sorted(p.parent.parent.name for p in Path(root).glob(f"*/{LAYOUT_FILE.as_posix()}"))


def scene_names(root: Path, split: str | None, names: list[str] | None) -> list[str]:
    """The scene names to load: ``names`` if given, else the split's list; every
    one must exist under ``root`` (the error names the root and what it found)."""
    root = Path(root)
    if not root.is_dir():
        raise SceneError(f"iGibson scene root {str(root)!r} does not exist; set scenes.root=<dir holding <Scene>/layout/>")
    if names:
        wanted = list(names)
    elif split in SPLITS:
        wanted = list(SPLITS[split])
    else:
        raise SceneError(f"unknown iGibson split {split!r}; splits: {', '.join(SPLITS)} (or give scenes.names=[...])")
    found = available_scenes(root)
    missing = [n for n in wanted if n not in found]
    if missing:
        raise SceneError(
            f"iGibson scene(s) {', '.join(missing)} not found under {str(root)!r} "
            f"(expected <root>/<Scene>/{LAYOUT_FILE.as_posix()}); found: {', '.join(found) or 'none'}")
    return wanted


def read_layout_png(path: Path) -> np.ndarray:
    """The traversability PNG as a bool grid (True = traversable), validated."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"{str(path)!r}: file not found")
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise SceneError(f"{str(path)!r}: not a readable PNG image")
    if img.ndim == 3:  # tolerate an RGB export of a grey map
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    if img.dtype != np.uint8:
        raise SceneError(f"{str(path)!r}: expected an 8-bit grey PNG, got dtype {img.dtype}")
    if img.shape[0] != img.shape[1]:
        raise SceneError(f"{str(path)!r}: expected a square map (origin at the centre), got {img.shape[1]}x{img.shape[0]} px")
    if img.size and img.max() == 1:
        raise SceneError(f"{str(path)!r}: a 0/1 mask; expected 0 = blocked, 255 = traversable (multiply it by 255)")
    grey = np.count_nonzero((img > 0) & (img < 255)) / max(img.size, 1)
    if grey > MAX_GREY_FRACTION:  # hand-painted edits leave a few grey pixels; a picture has many
        raise SceneError(f"{str(path)!r}: not a binary traversability map ({grey:.0%} of the pixels are neither "
                         f"0 nor 255); expected 0 = blocked, 255 = traversable")
    return img


def load_igibson_scene(root: Path, name: str, cell_m: float = 0.033, wall_erode_m: float = 0.15,
                       margin_m: float = 0.5) -> Scene:
    """Load one scene, resampled from 0.01 m to ``cell_m``.

    Traversable = cells that are mostly white pixels (area-averaged),
    largest 4-connected region.  Walls = non-traversable cells eroded by
    ``wall_erode_m`` (an obstacle that would vanish entirely is kept whole)."""
    path = Path(root) / name / LAYOUT_FILE
    img = read_layout_png(path)
    side_px = img.shape[0]
    # Pad (with obstacle) to a whole number of cells so the resampling is exact and
    # pixel (0, 0) keeps its world position.
    padded_px = _whole_cells_px(side_px, cell_m)
    img = cv2.copyMakeBorder(img, 0, padded_px - side_px, 0, padded_px - side_px, cv2.BORDER_CONSTANT, value=0)
    cells = int(round(padded_px * PNG_CELL_M / cell_m))
    small = cv2.resize(img, (cells, cells), interpolation=cv2.INTER_AREA)
    traversable = largest_component(small >= 128)  # majority-white cells
    if not traversable.any():
        raise SceneError(f"{str(path)!r}: no traversable (white) pixels")
    blocked = (small < 128).astype(np.uint8)
    classes = np.full(blocked.shape, SemanticClass.FREE, np.uint8)
    classes[_thin_walls(blocked, wall_erode_m / cell_m).astype(bool)] = SemanticClass.WALL
    half_m = side_px * PNG_CELL_M / 2.0
    origin = (-half_m, -half_m)  # the (unpadded) image centre is the world origin
    scene = Scene(name, classes, traversable, cell_m, origin, source="igibson",
                  meta={"path": str(path), "png_px": side_px})
    scene = crop_to_content(scene, margin_m)
    scene.meta["free_m2"] = scene.free_area_m2
    return scene


def _whole_cells_px(side_px: int, cell_m: float) -> int:
    """Smallest pixel count >= side_px spanning a whole number of cells (or side_px)."""
    for px in range(side_px, side_px + 2000):
        n = px * PNG_CELL_M / cell_m
        if abs(n - round(n)) < 1e-6:
            return px
    return side_px


def _thin_walls(blocked: np.ndarray, erode_cells: float) -> np.ndarray:
    """Erode obstacle bands, keeping whole any obstacle the erosion would remove."""
    if erode_cells <= 0:
        return blocked
    eroded = cv2.erode(blocked, disk(erode_cells))
    n, labels = cv2.connectedComponents(blocked, connectivity=8)
    survives = np.zeros(n, bool)
    survives[labels[eroded.astype(bool)]] = True
    return eroded.astype(bool) | (blocked.astype(bool) & ~survives[labels])
