"""Seeded procedural apartments: rooms, corridors, doorways and furniture on a grid.

Three layout families cover the floor plans an object-search robot meets:
``bsp`` (a rectangular or L-shaped footprint split recursively into rooms),
``corridor`` (rooms in a row on one or both sides of a long hallway) and
``enfilade`` (a chain of rooms, each opening only into the next).  The last two
are long-drawn on purpose: frontier exploration wastes time in them.

A layout is a list of axis-aligned spaces (rooms and corridors) in metres that
share boundaries exactly, plus the pairs of spaces joined by a door.  It is
snapped to the grid, randomly mirrored/transposed and rendered: the grid starts
as WALL (so the apartment is closed), each space's floor is carved out, which
leaves a wall of ``wall_m`` centred on every shared boundary, and doors are cut
through those walls.  Furniture is then placed room by room, away from door
approaches, and any piece that splits a room's traversable floor is dropped.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass

import cv2
import numpy as np

from mosab.sim.scene import BLOCKS_ROBOT, Scene, SceneError, disk, traversable_from_classes
from mosab.sim.scene import SemanticClass as C

MIN_SIDE_M = 2.2      # smallest room side
DOOR_CLEAR_M = 0.9    # furniture-free depth in front of a door, on both sides
TABLE_CLEAR_M = 0.6   # a free-standing table keeps this far from the walls
# The grid ends this far outside the outer walls' centre lines, so it is already
# tight: crop_to_content would cut into rooms whose outer side is all furniture.
OUTER_PAD_M = 0.2
WALK_M = 0.8          # a piece against a wall leaves at least this much of the room's depth
# (length along the wall, depth away from it) ranges in metres; a TABLE stands free.
SIZES_M = {C.SHELF: ((0.6, 1.6), (0.3, 0.45)), C.CABINET: ((0.5, 1.2), (0.4, 0.6)),
           C.SINK: ((0.5, 1.0), (0.4, 0.6)), C.SOFA: ((1.4, 2.2), (0.8, 1.0)),
           C.BED: ((0.9, 1.8), (1.9, 2.1)), C.TABLE: ((0.7, 1.6), (0.6, 1.0))}
# Room types by the furniture they hold: the first piece (one per room) always
# comes, more are drawn from the rest.  Rooms under BATH_MAX_M2 are bathrooms.
ROOM_TYPES = {"bedroom": (C.BED, C.CABINET, C.SHELF, C.TABLE),
              "living": (C.SOFA, C.TABLE, C.SHELF, C.CABINET),
              "kitchen": (C.SINK, C.CABINET, C.TABLE, C.SHELF),
              "study": (C.TABLE, C.SHELF, C.CABINET, C.SOFA)}
ROOM_ODDS = (0.35, 0.25, 0.25, 0.15)
BATH = (C.SINK, C.CABINET, C.SHELF)
BATH_MAX_M2 = 6.0
# Traversable area per m² of footprint (measured with the default config); only
# sizes the footprint so that most first attempts land in the free-area range.
EFFICIENCY = {"bsp": 0.62, "corridor": 0.58, "enfilade": 0.62}
SPLIT_FAMILIES = {"train": 0x7261696E, "test": 0x74657374}


@dataclass(frozen=True)
class ApartmentConfig:
    cell_m: float = 0.033            # grid resolution
    robot_radius_m: float = 0.18     # traversability = blocked cells dilated by this
    min_rooms: int = 3
    max_rooms: int = 10
    min_free_m2: float = 20.0        # free (traversable) area bounds, m^2
    max_free_m2: float = 150.0
    wall_m: float = 0.12             # wall thickness
    door_min_m: float = 0.8
    door_max_m: float = 1.0
    layouts: tuple[str, ...] = ("bsp", "corridor", "enfilade")   # layout families, drawn uniformly
    furniture_per_room: tuple[int, int] = (1, 4)
    max_tries: int = 20


class _Reject(Exception):
    """An attempt that failed a check; the generator retries."""


def apartment_seed(split: str, index: int, base_seed: int = 0) -> np.random.SeedSequence:
    """Seed of apartment ``index`` of ``split``; the splits' seed families are disjoint."""
    if split not in SPLIT_FAMILIES:
        raise ValueError(f"unknown split {split!r}; valid splits: {', '.join(SPLIT_FAMILIES)}")
    return np.random.SeedSequence([base_seed, SPLIT_FAMILIES[split], index])


def generate_apartment(seed: int | np.random.SeedSequence, cfg: ApartmentConfig = ApartmentConfig(),
                       name: str | None = None) -> Scene:
    """A closed apartment whose traversable area lies in ``[min_free_m2, max_free_m2]``.

    Failed attempts continue on the same random stream, so a seed always maps to
    the same scene."""
    bad = [lay for lay in cfg.layouts if lay not in LAYOUTS]
    if bad or not cfg.layouts:
        raise ValueError(f"unknown layouts {bad}; valid layouts: {', '.join(LAYOUTS)}")
    if name is None:
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        name = "apartment-" + hashlib.sha1(repr((ss.entropy, ss.spawn_key)).encode()).hexdigest()[:10]
    rng = np.random.default_rng(seed)
    reasons = []
    for attempt in range(cfg.max_tries):
        layout = str(cfg.layouts[rng.integers(len(cfg.layouts))])
        target = np.exp(rng.uniform(np.log(cfg.min_free_m2), np.log(cfg.max_free_m2)))
        try:
            scene = _attempt(rng, layout, target / EFFICIENCY[layout], cfg, name)
        except _Reject as err:
            reasons.append(f"{layout}: {err}")
            continue
        scene.meta.update(seed=" ".join(repr(seed).split()), attempt=attempt)
        return scene
    raise SceneError(f"scene {name!r}: no valid apartment in {cfg.max_tries} tries; last failures: "
                     + "; ".join(reasons[-3:]))


def _attempt(rng, layout: str, footprint_m2: float, cfg: ApartmentConfig, name: str) -> Scene:
    spaces, is_corridor, doors = LAYOUTS[layout](rng, footprint_m2, cfg)
    is_corridor = np.array(is_corridor, bool)
    n_rooms = int((~is_corridor).sum())
    if not cfg.min_rooms <= n_rooms <= cfg.max_rooms:
        raise _Reject(f"{n_rooms} rooms")
    cell = cfg.cell_m
    wt = max(int(round(cfg.wall_m / cell)), 1)
    lo, hi = wt - wt // 2, wt // 2            # wall cells on either side of a boundary line
    rects = _transform(rng, np.rint(np.asarray(spaces) / cell).astype(np.int64))
    pad = int(round(OUTER_PAD_M / cell))
    rects += pad
    classes = np.full((rects[:, 3].max() + pad, rects[:, 2].max() + pad), C.WALL, np.uint8)
    floors = rects + [lo, lo, -hi, -hi]       # (x0, y0, x1, y1) floor cells inside the walls
    for x0, y0, x1, y1 in floors:
        classes[y0:y1, x0:x1] = C.FREE
    keep = np.zeros(classes.shape, bool)      # cells furniture may not take
    door_rects = [_cut_door(rng, classes, keep, rects[i], rects[j], lo, hi, cfg) for i, j in doors]
    kernel = disk(cfg.robot_radius_m / cell)
    types = _furnish(rng, classes, keep, floors, is_corridor, wt, kernel, cfg)
    trav = traversable_from_classes(classes, cell, cfg.robot_radius_m)
    if not all(trav[y0:y1, x0:x1].any() for x0, y0, x1, y1 in floors):
        raise _Reject("a space is unreachable")
    to_m = lambda r: [round(float(v) * cell, 4) for v in r]  # noqa: E731
    meta = {"layout": layout, "rooms": n_rooms, "corridors": int(is_corridor.sum()),
            "rooms_m": [to_m(f) for f, c in zip(floors, is_corridor) if not c],
            "corridors_m": [to_m(f) for f, c in zip(floors, is_corridor) if c],
            "room_types": types, "doors_m": [to_m(d) for d in door_rects]}
    scene = Scene(name, classes, trav, cell, (0.0, 0.0), "procedural", meta)
    if not cfg.min_free_m2 <= scene.free_area_m2 <= cfg.max_free_m2:
        raise _Reject(f"free area {scene.free_area_m2:.1f} m^2")
    scene.meta["free_m2"] = round(scene.free_area_m2, 3)
    return scene


# -- layout families: (rng, footprint m², cfg) -> (spaces [x0, y0, x1, y1] m, is_corridor, door pairs)

def _room_count(rng, footprint_m2: float, room_m2: tuple[float, float], cfg: ApartmentConfig) -> int:
    return int(np.clip(round(footprint_m2 / rng.uniform(*room_m2)), cfg.min_rooms, cfg.max_rooms))


def _bsp(rng, area, cfg):
    n = _room_count(rng, area, (9.0, 20.0), cfg)
    w = np.sqrt(area * rng.uniform(1.0, 1.8))
    h = area / w
    rooms = [[0.0, 0.0, w, h]]
    fa, fb = rng.uniform(0.3, 0.5, 2)
    s = 1.0 / np.sqrt(1.0 - fa * fb)          # keeps the area after cutting the corner block
    if rng.random() < 0.4 and min(fa * w, fb * h, (1 - fa) * w, (1 - fb) * h) * s >= MIN_SIDE_M:
        w, h = w * s, h * s
        rooms = [[0.0, 0.0, w, (1 - fb) * h], [0.0, (1 - fb) * h, (1 - fa) * w, h]]
    while len(rooms) < n:
        sides = np.array([[r[2] - r[0], r[3] - r[1]] for r in rooms])
        weight = sides.prod(1) * (sides.max(1) >= 2 * MIN_SIDE_M)
        if not weight.any():
            break
        i = rng.choice(len(rooms), p=weight / weight.sum())   # big rooms split first
        axis = int(sides[i, 1] > sides[i, 0])                 # cut across the longer side
        cut = rng.uniform(rooms[i][axis] + MIN_SIDE_M, rooms[i][axis + 2] - MIN_SIDE_M)
        rooms.append(list(rooms[i]))
        rooms[i][axis + 2] = rooms[-1][axis] = cut
    # Doors: a random spanning tree of the adjacency (random-order Kruskal) plus a few loops.
    min_seg = cfg.door_min_m + cfg.wall_m + 0.2     # slack for snapping to the grid
    edges = [(i, j) for i in range(len(rooms)) for j in range(i + 1, len(rooms))
             if (seg := _shared(rooms[i], rooms[j])) and seg[3] >= min_seg]
    root = list(range(len(rooms)))

    def find(i):
        while root[i] != i:
            i = root[i]
        return i

    doors, loops = [], []
    for k in rng.permutation(len(edges)):
        i, j = edges[k]
        ri, rj = find(i), find(j)
        (doors if ri != rj else loops).append(edges[k])
        root[ri] = rj
    return rooms, [False] * len(rooms), doors + [e for e in loops if rng.random() < 0.2][:2]


def _corridor(rng, area, cfg):
    cw = rng.uniform(1.1, 1.6)
    n = _room_count(rng, area, (10.0, 16.0), cfg)
    end = n > cfg.min_rooms and rng.random() < 0.5     # a room across one end of the corridor
    k = n - end
    two = k >= 4 and rng.random() < 0.7                 # rooms on both sides
    per_side = [k - k // 2, k // 2] if two else [k]
    depth = rng.uniform(2.6, 4.2, len(per_side))
    total = cw + depth.sum()
    end_w = rng.uniform(2.8, 4.5) if end else 0.0
    length = max(area / total - end_w, max(per_side) * 2.4)
    y = [0.0, depth[0], depth[0] + cw, total]           # side 0 | corridor | side 1
    spaces, doors = [[0.0, y[1], length, y[2]]], []
    for side, count in enumerate(per_side):
        x = _partition(rng, length, count, 2.4)
        y0, y1 = (y[0], y[1]) if side == 0 else (y[2], y[3])
        for i in range(count):
            spaces.append([x[i], y0, x[i + 1], y1])
            doors.append((0, len(spaces) - 1))
            if i and rng.random() < 0.2:                # occasionally to the neighbour too
                doors.append((len(spaces) - 2, len(spaces) - 1))
    if end:
        spaces.append([length, 0.0, length + end_w, total])
        doors.append((0, len(spaces) - 1))
    return spaces, [True] + [False] * (len(spaces) - 1), doors


def _enfilade(rng, area, cfg):
    n = _room_count(rng, area, (9.0, 15.0), cfg)
    side = n > cfg.min_rooms and rng.random() < 0.5     # one short room off the chain
    m = n - side
    widths, depths = rng.uniform(2.6, 4.8, m), rng.uniform(2.6, 4.5, m)
    side_w, side_d = rng.uniform(2.2, 3.2), rng.uniform(2.2, 3.0)
    scale = np.clip(np.sqrt((area - side * side_w * side_d) / (widths * depths).sum()), 0.85, 1.3)
    widths, depths = widths * scale, depths * scale
    x = np.concatenate([[0.0], np.cumsum(widths)])
    spaces = [[x[i], 0.0, x[i + 1], depths[i]] for i in range(m)]
    doors = [(i, i + 1) for i in range(m - 1)]
    if side:
        i = int(rng.integers(m))
        side_w = min(side_w, x[i + 1] - x[i])
        x0 = rng.uniform(x[i], x[i + 1] - side_w)
        spaces.append([x0, depths[i], x0 + side_w, depths[i] + side_d])
        doors.append((i, m))
    return spaces, [False] * len(spaces), doors


LAYOUTS = {"bsp": _bsp, "corridor": _corridor, "enfilade": _enfilade}


def _partition(rng, length: float, k: int, min_w: float) -> np.ndarray:
    """k + 1 edges splitting [0, length] into pieces of at least ``min_w``."""
    widths = min_w + (length - k * min_w) * rng.dirichlet(np.full(k, 4.0))
    x = np.concatenate([[0.0], np.cumsum(widths)])
    x[-1] = length                              # exact, so the corridor's end wall lines up
    return x


def _transform(rng, rects: np.ndarray) -> np.ndarray:
    """Random mirrors of integer rects, so ends and corners vary, then landscape
    orientation (x extent >= y extent): the world batches scenes in buffers of
    max height x max width, which stay small when no scene stands upright."""
    rects = rects - np.tile(rects[:, :2].min(0), 2)
    size = rects[:, 2:].max(0)
    for axis in (0, 1):
        if rng.random() < 0.5:
            rects[:, [axis, axis + 2]] = size[axis] - rects[:, [axis + 2, axis]]
    return rects[:, [1, 0, 3, 2]] if size[0] < size[1] else rects


def _shared(a, b):
    """(axis, line, s0, s1-s0) of the boundary a and b share (axis 0: the wall is
    the vertical line x = line, spanning y in [s0, s0 + length)), or None."""
    for axis in (0, 1):
        line = a[axis + 2] if a[axis + 2] == b[axis] else a[axis] if a[axis] == b[axis + 2] else None
        s0, s1 = max(a[1 - axis], b[1 - axis]), min(a[3 - axis], b[3 - axis])
        if line is not None and s1 > s0:
            return axis, line, s0, s1 - s0
    return None


def _cut_door(rng, classes, keep, a, b, lo, hi, cfg) -> list[int]:
    """Cut a door through the wall between cell rects a and b; mark its approach
    zones in ``keep``.  Returns the door's cell rect (x0, y0, x1, y1)."""
    axis, line, s0, length = _shared(a, b)
    margin = 1                                   # off the perpendicular walls' faces
    start, stop = s0 + lo + margin, s0 + length - hi - margin
    d_min, d_max = int(np.ceil(cfg.door_min_m / cfg.cell_m)), int(cfg.door_max_m / cfg.cell_m)
    d = min(int(rng.integers(d_min, d_max + 1)), stop - start)
    if d < d_min:
        raise _Reject("wall too short for a door")
    p = int(rng.integers(start, stop - d + 1))
    clear, flank = int(round(DOOR_CLEAR_M / cfg.cell_m)), int(round(0.15 / cfg.cell_m))

    def rect(across, along):                     # (x0, y0, x1, y1) from wall-frame spans
        return [across[0], along[0], across[1], along[1]] if axis == 0 else \
               [along[0], across[0], along[1], across[1]]

    door = rect((line - hi, line + lo), (p, p + d))
    zone = rect((line - hi - clear, line + lo + clear), (p - flank, p + d + flank))
    classes[door[1]:door[3], door[0]:door[2]] = C.DOOR
    keep[max(zone[1], 0):zone[3], max(zone[0], 0):zone[2]] = True
    return door


def _furnish(rng, classes, keep, floors, is_corridor, wt, kernel, cfg) -> list[str]:
    """Furnish every room (corridors stay empty); returns the room types."""
    cell, types = cfg.cell_m, []
    for (x0, y0, x1, y1), corridor in zip(floors, is_corridor):
        if corridor:
            continue
        if (x1 - x0) * (y1 - y0) * cell**2 < BATH_MAX_M2:
            kind, cats = "bath", BATH
        else:
            kind = str(rng.choice(list(ROOM_TYPES), p=ROOM_ODDS))
            cats = ROOM_TYPES[kind]
        types.append(kind)
        count = int(rng.integers(cfg.furniture_per_room[0], cfg.furniture_per_room[1] + 1))
        for k in range(count):
            cat = cats[0] if k == 0 else cats[1 + int(rng.integers(len(cats) - 1))]
            _place(rng, classes, keep, (x0, y0, x1, y1), cat, wt, kernel, cell)
    return types


def _place(rng, classes, keep, floor, cat, wt, kernel, cell, tries=10) -> None:
    """Place one piece in a room: a TABLE free-standing, anything else against a wall."""
    x0, y0, x1, y1 = floor
    (l0, l1), (d0, d1) = SIZES_M[cat]
    for _ in range(tries):
        length, depth = int(rng.uniform(l0, l1) / cell), int(rng.uniform(d0, d1) / cell)
        if cat == C.TABLE:
            m = int(TABLE_CLEAR_M / cell)
            w, h = (length, depth) if rng.random() < 0.5 else (depth, length)
            if x1 - x0 - 2 * m < w or y1 - y0 - 2 * m < h:
                continue
            x, y = int(rng.integers(x0 + m, x1 - m - w + 1)), int(rng.integers(y0 + m, y1 - m - h + 1))
        else:
            wall = int(rng.integers(4))          # against the wall at x0, x1, y0 or y1
            w, h = (depth, length) if wall < 2 else (length, depth)
            walk = int(WALK_M / cell)
            if x1 - x0 < w + walk * (wall < 2) or y1 - y0 < h + walk * (wall >= 2):
                continue
            x = (x0, x1 - w)[wall] if wall < 2 else int(rng.integers(x0, x1 - w + 1))
            y = (y0, y1 - h)[wall - 2] if wall >= 2 else int(rng.integers(y0, y1 - h + 1))
        piece = (slice(y, y + h), slice(x, x + w))
        if keep[piece].any():
            continue
        classes[piece] = cat
        # The room's floor plus its door gaps (the window reaches just through its
        # walls) must stay one traversable region, else the piece cuts the room.
        win = classes[max(y0 - wt, 0):y1 + wt, max(x0 - wt, 0):x1 + wt]
        free = cv2.dilate(BLOCKS_ROBOT[win].astype(np.uint8), kernel) == 0
        if cv2.connectedComponents(free.astype(np.uint8), connectivity=8)[0] == 2:
            keep[piece] = True
            return
        classes[piece] = C.FREE
