"""Statistics over seeds: bootstrap confidence intervals of a mean over seeds,
and paired differences between arms on the same episodes (of their means, or
of how they fall from one group of episodes to another).

Seeds, not episodes, are the unit of a learned method's variance (Agarwal et
al., "Deep RL at the edge of the statistical precipice"), so the tables'
intervals resample seeds.  A paired comparison resamples both levels (seeds of
each arm, and the shared episodes) because the episode set is a sample too.
"""
from __future__ import annotations

import numpy as np


def seed_ci(values, resamples: int = 10_000, level: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """(mean, low, high) of the mean over ``values`` (one value per seed) with a
    percentile bootstrap interval; (mean, nan, nan) for fewer than two seeds."""
    v = np.asarray([x for x in values if x == x], float)
    if len(v) == 0:
        return float("nan"), float("nan"), float("nan")
    if len(v) < 2:
        return float(v.mean()), float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    means = v[rng.integers(0, len(v), (resamples, len(v)))].mean(1)
    a = (1 - level) / 2
    return float(v.mean()), float(np.quantile(means, a)), float(np.quantile(means, 1 - a))


def paired_difference(a: np.ndarray, b: np.ndarray, resamples: int = 10_000, level: float = 0.95,
                      seed: int = 0) -> tuple[float, float, float]:
    """Mean of arm A minus arm B on the same episodes, with a two-level bootstrap
    interval.  ``a`` [seeds_A, E] and ``b`` [seeds_B, E] hold a per-episode score
    (e.g. success) for each seed on the same E episodes in the same order."""
    a, b = np.atleast_2d(np.asarray(a, float)), np.atleast_2d(np.asarray(b, float))
    if a.shape[1] != b.shape[1] or a.shape[1] == 0:
        raise ValueError(f"paired arms need the same episodes, got {a.shape[1]} and {b.shape[1]}")
    rng = np.random.default_rng(seed)
    e = a.shape[1]
    diff = a.mean() - b.mean()
    # resample weights: seeds of each arm and the shared episodes, all with replacement
    wa = _weights(rng, a.shape[0], resamples)
    wb = _weights(rng, b.shape[0], resamples)
    we = rng.multinomial(e, np.full(e, 1.0 / e), size=resamples) / e
    per_a = (wa @ a)  # [R, E]: seed-resampled mean per episode
    per_b = (wb @ b)
    boots = ((per_a - per_b) * we).sum(1)
    lo, hi = np.quantile(boots, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(diff), float(lo), float(hi)


def paired_drop(a: np.ndarray, b: np.ndarray | None, low: np.ndarray, high: np.ndarray, resamples: int = 10_000,
                level: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """How much arm A falls from the ``low`` episodes to the ``high`` ones (mean over
    the first minus mean over the second; e.g. few objects against many), minus the
    same fall of arm B on the same episodes (``b`` None: A's fall alone), with the
    two-level bootstrap of :func:`paired_difference`; the episodes are resampled
    within each group, so both keep their size."""
    a = np.atleast_2d(np.asarray(a, float))
    b = np.zeros((1, a.shape[1])) if b is None else np.atleast_2d(np.asarray(b, float))
    low, high = np.asarray(low, bool), np.asarray(high, bool)
    if a.shape[1] != b.shape[1] or low.shape != (a.shape[1],) or high.shape != low.shape:
        raise ValueError(f"paired arms and groups need the same episodes, got {a.shape[1]}, {b.shape[1]}, "
                         f"{low.shape} and {high.shape}")
    if not low.any() or not high.any():
        raise ValueError("both groups need at least one episode")
    rng = np.random.default_rng(seed)
    point = a.mean(0) - b.mean(0)
    per = _weights(rng, a.shape[0], resamples) @ a - _weights(rng, b.shape[0], resamples) @ b  # [R, E]

    def group_mean(mask: np.ndarray) -> np.ndarray:
        idx = np.flatnonzero(mask)
        return (per[:, idx] * _weights(rng, len(idx), resamples)).sum(1)

    boots = group_mean(low) - group_mean(high)
    lo, hi = np.quantile(boots, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(point[low].mean() - point[high].mean()), float(lo), float(hi)


def _weights(rng, n: int, resamples: int) -> np.ndarray:
    """[R, n] bootstrap weights over n items summing to 1 (all 1/n when n == 1)."""
    if n == 1:
        return np.ones((resamples, 1))
    return rng.multinomial(n, np.full(n, 1.0 / n), size=resamples) / n
