"""Left-right mirror and quarter turns of observations and labels: augmentations the sight label allows.

Mirroring the world about the robot's heading axis mirrors everything the
prediction head sees.  A crop is a true top view, heading up, with pixel
centres symmetric about the robot (:mod:`mosab.mapping.crops`), so its mirror is
an exact flip of the columns, the overlay's mark k landing where mark -k is
drawn.  Bin k lies k * 360/B degrees counter-clockwise from ahead, so a mirrored
bin is -k mod B; the angular action changes sign; the goal, collisions and pose
variances are unchanged.  The sight label is equivariant (it rotates and mirrors
with the scene; the grid walk's label is not), so (mirrored observation,
mirrored label) is a valid new training sample.

A quarter turn is what the robot would see had it stood at the same place
facing 90 degrees to its right: the crops turn a quarter counter-clockwise
(exact, since the pixel centres are symmetric about the robot), every per-bin
slot and the label move B/4 bins, and nothing else changes.  That robot's
camera would have swept other ground, so it is a plausible sample rather than
one the world can produce; the behaviour's command is not carried over (it
would turn the other way), so a clone does not learn from turned samples.
"""
from __future__ import annotations

import functools
import math

import torch

from mosab.guard import AUGMENTS  # noqa: F401  (the symmetries train.head_augment and bench.predictor.augment name)
from mosab.task.state import slots, state_dim


def mirror_bins(num_bins: int) -> torch.Tensor:
    """Index permutation p with mirrored[..., k] = x[..., p[k]]: bin k <-> bin -k mod B."""
    return (-torch.arange(num_bins)) % num_bins


def mirror_maps(maps: torch.Tensor) -> torch.Tensor:
    """Crops [..., C, S, S] flipped left-right."""
    return maps.flip(-1)


def mirror_state(state: torch.Tensor, num_bins: int, history: int, num_categories: int) -> torch.Tensor:
    """The state vector [N, D] of the mirrored world (:mod:`mosab.task.state`)."""
    out = _permute_bins(state, mirror_bins(num_bins).to(state.device), num_bins, history, num_categories)
    at = slots(num_bins, history, num_categories)["prev_action"]
    out[:, at] = mirror_command(state[:, at])
    return out


def _permute_bins(state: torch.Tensor, perm: torch.Tensor, num_bins: int, history: int,
                  num_categories: int) -> torch.Tensor:
    """A copy of the state vectors [N, D] with every per-bin slot permuted by ``perm``: the
    direction input, each past prediction and the target slot where the vector ends in one."""
    sl = slots(num_bins, history, num_categories)
    base = state_dim(num_bins, history, num_categories)
    out = state.clone()
    out[:, sl["direction"]] = state[:, sl["direction"]][:, perm]
    out[:, base:] = state[:, base:].reshape(len(state), -1, num_bins)[..., perm].reshape(len(state), -1)
    hist = state[:, sl["pred_history"]].reshape(len(state), history, num_bins)
    out[:, sl["pred_history"]] = hist[..., perm].reshape(len(state), history * num_bins)
    return out


def rotate_bins(num_bins: int, quarters: int) -> torch.Tensor:
    """Index permutation p with turned[..., k] = x[..., p[k]] for ``quarters`` counter-clockwise
    quarter turns of the view: what was in bin k is then in bin k + quarters * B/4."""
    if num_bins % 4:
        raise ValueError(f"a quarter turn moves whole bins only when the bins divide by 4, got {num_bins}")
    return (torch.arange(num_bins) - quarters * (num_bins // 4)) % num_bins


def rotate_maps(maps: torch.Tensor, quarters: int) -> torch.Tensor:
    """Crops [..., C, S, S] turned ``quarters`` quarter turns counter-clockwise."""
    return torch.rot90(maps, quarters, dims=(-2, -1))


def rotate_state(state: torch.Tensor, num_bins: int, history: int, num_categories: int, quarters: int) -> torch.Tensor:
    """The state vector [N, D] of the turned view: every per-bin slot moves as the label does."""
    return _permute_bins(state, rotate_bins(num_bins, quarters).to(state.device), num_bins, history, num_categories)


def rotate_label(bins: torch.Tensor, num_bins: int, quarters: int) -> torch.Tensor:
    return (bins + quarters * (num_bins // 4)) % num_bins


def transform(coarse, fine, state, label, command, dims: tuple[int, int, int], flip: torch.Tensor,
              quarters: torch.Tensor):
    """Each sample i mirrored where ``flip[i]``, then turned ``quarters[i]`` quarter turns;
    ``dims=(num_bins, history, num_categories)``.  Returns the five tensors, new where changed.
    Every symmetry is a fixed permutation (with signs, for the state) of a sample's values, so the
    batch moves in one gather per tensor whatever mix of symmetries it holds."""
    quarters = quarters % 4
    g = flip.long() * 4 + quarters  # the symmetry's index in :func:`_pixel_table`'s order
    if not g.any():
        return coarse, fine, state, label, command
    nb = dims[0]
    if quarters.any():
        rotate_bins(nb, 1)  # a clear error where the bins do not divide by 4
    perm, sign = _state_table(state.shape[1], dims)
    state = state.gather(1, perm[g]) * sign[g].to(state.dtype)
    label = torch.where(g > 0, (torch.where(flip, -label, label) + quarters * (nb // 4)) % nb, label)
    if flip.any():
        command = torch.where(flip[:, None], mirror_command(command), command)
    return _permute_pixels(coarse, g), _permute_pixels(fine, g), state, label, command


def _permute_pixels(maps: torch.Tensor, g: torch.Tensor) -> torch.Tensor:
    """Crops [N, C, S, S], sample i under symmetry ``g[i]``, in the memory format they came in:
    one index_select of whole pixels (channels_last) or of values (a row gather is ~2x faster
    than torch.gather's and than flips and quarter turns per symmetry)."""
    n, c, h, w = maps.shape
    source = _pixel_table(h)[g]  # [N, S*S]
    if c > 1 and maps.is_contiguous(memory_format=torch.channels_last):  # a pixel is a row of C values
        rows = maps.permute(0, 2, 3, 1).reshape(n * h * w, c)
        index = (torch.arange(n)[:, None] * (h * w) + source).reshape(-1)
        return rows.index_select(0, index).view(n, h, w, c).permute(0, 3, 1, 2)
    index = ((torch.arange(n * c).view(n, c, 1) * (h * w)) + source[:, None, :]).reshape(-1)
    return maps.reshape(-1).index_select(0, index).view(n, c, h, w)


@functools.lru_cache(maxsize=None)
def _pixel_table(size: int) -> torch.Tensor:
    """int64 [8, S*S]: under symmetry g = 4 * mirrored + quarter turns (mirrored first), the source
    pixel of each output pixel of a square crop, row-major; read off :func:`mirror_maps` and
    :func:`rotate_maps`."""
    grid = torch.arange(size * size).reshape(size, size)
    return torch.stack([rotate_maps(mirror_maps(grid) if f else grid, q).reshape(-1)
                        for f in (False, True) for q in range(4)])


@functools.lru_cache(maxsize=None)
def _state_table(dim: int, dims: tuple[int, int, int]) -> tuple[torch.Tensor, torch.Tensor]:
    """(source index int64 [8, D], sign [8, D]) of the state vector under each symmetry, in
    :func:`_pixel_table`'s order; read off :func:`mirror_state` and :func:`rotate_state` applied to
    the values 1..D (every one of them is a signed permutation)."""
    probe = torch.arange(1, dim + 1, dtype=torch.float64)[None]
    turns = range(4) if dims[0] % 4 == 0 else (0, 0, 0, 0)  # no quarter turn of such bins (:func:`transform` says so)
    rows = []
    for f in (False, True):
        for q in turns:
            s = mirror_state(probe, *dims) if f else probe
            rows.append(rotate_state(s, *dims, q) if q else s)
    table = torch.cat(rows)
    return table.abs().long() - 1, table.sign()


def group(mode: str) -> list[tuple[bool, int]]:
    """The (mirrored, quarter turns) symmetries of :data:`AUGMENTS` ``mode``, the identity first."""
    flips = (False, True) if mode in ("mirror", "mirror_rot90") else (False,)
    return [(f, q) for f in flips for q in (range(4) if mode in ("rot90", "mirror_rot90") else (0,))]


def draw(mode: str, n: int, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """(flip, quarters) [N]: each of n samples mirrored with probability 1/2 and / or turned by a
    uniform number of quarter turns, as ``mode`` allows (a mode without one draws nothing for it)."""
    flips, turns = {f for f, _ in group(mode)}, {q for _, q in group(mode)}
    flip = torch.rand(n, generator=gen) < 0.5 if len(flips) > 1 else torch.zeros(n, dtype=torch.bool)
    quarters = torch.randint(4, (n,), generator=gen) if len(turns) > 1 else torch.zeros(n, dtype=torch.long)
    return flip, quarters


def other_symmetries(mode: str, n: int, gen: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """(flip, quarters) [N]: for each of n samples one of ``mode``'s symmetries other than the
    identity, uniformly (``mirror``: every sample mirrored)."""
    others = group(mode)[1:]
    if not others:
        raise ValueError(f"no symmetry other than the identity for {mode!r}")
    pick = torch.randint(len(others), (n,), generator=gen) if len(others) > 1 else torch.zeros(n, dtype=torch.long)
    table = torch.tensor(others)
    return table[pick, 0].bool(), table[pick, 1]


def mirror_command(command: torch.Tensor) -> torch.Tensor:
    """A (linear, angular) command [..., 2] in the mirrored world: the turn changes sign."""
    return torch.cat([command[..., :1], -command[..., 1:]], -1)


def mirror_label(bins: torch.Tensor, num_bins: int) -> torch.Tensor:
    return (-bins) % num_bins


# What a prediction head's loss reads of a sample: its observations and labels.
HEAD_KEYS = ("coarse_map", "fine_map", "state", "waypoint_bin", "goal_angle", "goal_dist", "pred_episode",
             "target_seen")


def head_sample(batch):
    """The head's observations and labels of ``batch`` (those it has), sharing storage."""
    return batch.select(*[k for k in HEAD_KEYS if k in batch.keys()])


def mirror_batch(batch, num_bins: int, history: int, num_categories: int):
    """A TensorDict of observations and labels, mirrored (a new TensorDict)."""
    n = batch.batch_size[0]
    return transform_batch(batch, (num_bins, history, num_categories), torch.ones(n, dtype=torch.bool),
                           torch.zeros(n, dtype=torch.long))


def transform_batch(batch, dims: tuple[int, int, int], flip: torch.Tensor, quarters: torch.Tensor):
    """A TensorDict of observations and labels, each sample mirrored where ``flip`` and turned
    ``quarters`` (a new TensorDict; see :func:`transform`)."""
    out = head_sample(batch).clone(False)
    label = batch["waypoint_bin"] if "waypoint_bin" in batch.keys() else torch.zeros(len(flip), dtype=torch.long)
    no_command = torch.zeros(len(flip), 2)
    out["coarse_map"], out["fine_map"], out["state"], label, _ = transform(
        batch["coarse_map"], batch["fine_map"], batch["state"], label, no_command, dims, flip, quarters)
    if "waypoint_bin" in batch.keys():
        out["waypoint_bin"] = label
    if "goal_angle" in batch.keys():
        angle = torch.where(flip, -batch["goal_angle"], batch["goal_angle"]) + quarters * (math.pi / 2)
        out["goal_angle"] = torch.remainder(angle + math.pi, 2 * math.pi) - math.pi  # (-pi, pi]
    return out
