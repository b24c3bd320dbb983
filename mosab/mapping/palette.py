"""Map codes and their colours.

The global map stores one uint8 **code** per cell rather than RGB: the code is
what the map knows about a cell (unexplored, free, a wall, a target of category
i, ...), so integrating a scan and downsampling a crop compare small integers,
and the colours (the :class:`Palette`) are applied only when a picture or a
network input is made.

Colours follow the paper's Figure 4: black unexplored, blue free space, green
walls, a red agent trace, grey found targets, other colours for the
miscellaneous furniture.  Still-wanted targets get six saturated colours of
their own (the task must see which categories it has seen but not reached).
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace
from enum import IntEnum

import numpy as np

from mosab.errors import ConfigError
from mosab.sim.scene import NUM_CLASSES, SemanticClass

#: Target categories with a colour (and a code) of their own.
NUM_TARGET_CATEGORIES = 6

RGB = tuple[int, int, int]


class Code(IntEnum):
    """What the global map knows about a cell.  UNEXPLORED must stay 0 (maps start
    as zeros) and have the lowest priority."""

    UNEXPLORED = 0
    FREE = 1
    WALL = 2
    DOOR = 3  # an open doorway seen through
    SHELF = 4
    SOFA = 5
    TABLE = 6
    SINK = 7
    BED = 8
    CABINET = 9
    TARGET_0 = 10  # TARGET_0 + i: a still-wanted target of category i
    FOUND = 16  # a found target, or one whose category is not wanted
    TRACE = 17  # the robot's path


#: SemanticClass -> the code a sensed cell of that class gets.
code_of_class = np.zeros(NUM_CLASSES, np.uint8)
for _cls in SemanticClass:
    code_of_class[_cls] = Code[_cls.name]

#: Code -> rank used when one crop pixel (or one cell of a coarser map level)
#: covers several cells: the highest wins, so a coarse crop keeps thin walls and
#: small targets instead of the free space around them.  Targets > found >
#: furniture/walls/doors > trace > free > unexplored; the ranks are distinct, so
#: the winner does not depend on the order in which cells are looked at.
priority = np.zeros(256, np.uint8)
for _rank, _code in enumerate([Code.UNEXPLORED, Code.FREE, Code.TRACE, Code.DOOR, Code.WALL, Code.SHELF, Code.SOFA,
                               Code.TABLE, Code.SINK, Code.BED, Code.CABINET, Code.FOUND]):
    priority[_code] = _rank
priority[Code.TARGET_0:Code.TARGET_0 + NUM_TARGET_CATEGORIES] = np.arange(12, 12 + NUM_TARGET_CATEGORIES)


@dataclass(frozen=True)
class Palette:
    """RGB colour of every map code plus the two marks drawn on crops.

    The defaults use Figure 4's colours as pure primaries (black, blue, green,
    red, mid grey) and spread the rest so that no two entries are closer than
    ~80 (Euclidean, RGB).  ``prediction`` is the colour of a mark at probability
    1; marks are scaled by their probability (:mod:`mosab.mapping.crops`).
    """

    unexplored: RGB = (0, 0, 0)
    free: RGB = (0, 0, 255)
    wall: RGB = (0, 255, 0)
    door: RGB = (0, 150, 150)
    shelf: RGB = (150, 75, 0)
    sofa: RGB = (215, 180, 120)
    table: RGB = (130, 0, 70)
    sink: RGB = (185, 130, 215)
    bed: RGB = (255, 170, 200)
    cabinet: RGB = (80, 45, 25)
    targets: tuple[RGB, ...] = ((255, 255, 0), (0, 255, 255), (255, 0, 255),
                                (255, 140, 0), (150, 0, 255), (120, 200, 255))
    found: RGB = (128, 128, 128)
    trace: RGB = (255, 0, 0)
    robot: RGB = (255, 255, 255)  # the disc at the crop centre
    prediction: RGB = (180, 255, 180)  # the 12 prediction marks at probability 1 (pale green on blue)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "targets":
                if len(value) != NUM_TARGET_CATEGORIES:
                    raise ConfigError(f"palette.targets needs {NUM_TARGET_CATEGORIES} colours, got {len(value)}")
                object.__setattr__(self, f.name, tuple(_rgb(v, f"targets[{i}]") for i, v in enumerate(value)))
            else:
                object.__setattr__(self, f.name, _rgb(value, f.name))

    @classmethod
    def from_dict(cls, d) -> "Palette":
        """The defaults with some colours overridden (the ``palette`` config node);
        an unknown name is an error that lists the known ones."""
        d = dict(d)
        known = sorted(f.name for f in fields(cls))
        unknown = sorted(set(d) - set(known))
        if unknown:
            raise ConfigError(f"unknown palette key(s) {', '.join(unknown)}; known: {', '.join(known)}")
        return replace(cls(), **d)

    def lut(self) -> np.ndarray:
        """uint8 [256, 3]: code -> RGB (see :func:`lut_rgb`)."""
        return lut_rgb(self)


def _rgb(value, name: str) -> RGB:
    try:
        if isinstance(value, str):
            raise TypeError
        rgb = tuple(int(v) for v in value)
        ok = len(rgb) == 3 and all(0 <= v <= 255 for v in rgb) and all(float(v) == int(v) for v in value)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ConfigError(f"palette.{name} must be 3 integers in 0..255 (R, G, B), got {value!r}")
    return rgb  # type: ignore[return-value]


def lut_rgb(palette: Palette) -> np.ndarray:
    """uint8 [256, 3]: the RGB colour of each code (unused codes are unexplored-black)."""
    lut = np.zeros((256, 3), np.uint8)
    lut[:] = palette.unexplored
    for code in Code:
        if code is not Code.TARGET_0:
            lut[code] = getattr(palette, code.name.lower())
    lut[Code.TARGET_0:Code.TARGET_0 + NUM_TARGET_CATEGORIES] = palette.targets
    return lut
