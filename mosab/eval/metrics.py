"""Episode metrics for unordered multi-object search and their summaries.

Definitions (baselines-notes §2.3; MultiON's when the order is fixed), with
``L*(S)`` the shortest open tour from the start through the targets ``S`` over
all visiting orders (exact, :func:`mosab.sim.geodesic.shortest_tour`), ``F``
the targets found, ``P`` the path length (sum of per-step displacements) and
``t_l`` the step of the last find:

- success = 1[|F| = k], progress = |F| / k
- SPL = success * L*(G) / max(P(t_end), L*(G))
- SPL_greedy: the same with the nearest-first tour (correctly chained) as the
  reference, the Freiburg code's convention (its bug fixed)
- PPL = progress * L*(F) / max(P(t_l), L*(F)) (0 if F is empty): walking after
  the last find is not penalised (MultiON's code, not its README)

Averages are means over episodes (equal to the mean of the per-k means when k
is spread evenly, as in the fixed evaluation sets).

Each episode also has one :data:`OUTCOMES` entry (:func:`classify_outcomes`):
why it ended, and for a step-limit end whether the robot had stalled.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from mosab.sim import geodesic

#: Per-episode columns that are averaged by k (the summary and the tables).
METRICS = ("success", "spl", "spl_greedy", "progress", "ppl")
#: How an episode ended, one per episode (episodes.csv ``outcome``), in display order.
OUTCOMES = ("success", "timeout_moving", "stuck", "collision_limit")


def weighted(score: float, ref: float, path: float) -> float:
    """``score * ref / max(path, ref)``: SPL's path-length weighting (0 for a zero score)."""
    if score == 0:
        return 0.0
    return float(score * ref / max(path, ref)) if ref > 0 else float(score)


def subset_tour(d0: np.ndarray, D: np.ndarray, subset: np.ndarray) -> float:
    """L*(S): the shortest open tour from the start through the targets where
    ``subset`` [K] is True (0 for the empty set)."""
    idx = np.flatnonzero(subset)
    return geodesic.shortest_tour(np.asarray(d0)[idx], np.asarray(D)[np.ix_(idx, idx)])[0]


def episode_metrics(d0: np.ndarray, D: np.ndarray, found: np.ndarray, path_end: float,
                    path_last_find: float) -> dict:
    """Success, progress, SPL, SPL_greedy, PPL of one episode from its leg
    distances (``d0`` [K] start -> target, ``D`` [K, K]), which of its K targets
    were found (bool [K]) and the path length at the end and at the last find."""
    found = np.asarray(found, bool)
    k, n_found = len(found), int(found.sum())
    success = float(n_found == k)
    progress = n_found / k
    ref_optimal = geodesic.shortest_tour(d0, D)[0]
    ref_greedy = geodesic.greedy_tour(d0, D)[0]
    return {"success": success, "num_found": n_found, "progress": progress,
            "spl": weighted(success, ref_optimal, path_end), "spl_greedy": weighted(success, ref_greedy, path_end),
            "ppl": weighted(progress, subset_tour(d0, D, found), path_last_find),
            "ref_optimal": ref_optimal, "ref_greedy": ref_greedy}


def classify_outcomes(success, collision_limit, truncated, displacement, stuck_m: float) -> np.ndarray:
    """One of :data:`OUTCOMES` per episode (arrays [E]): ``success`` (all
    found) first, then ``collision_limit`` (terminated by the collision limit),
    then a step-limit end (``truncated``) is ``stuck`` when the robot moved less
    than ``stuck_m`` over the last window (``displacement``, metres) and
    ``timeout_moving`` otherwise.  An episode with none of the three flags did
    not end: an error."""
    success, coll, trunc = (np.asarray(a, bool).reshape(-1) for a in (success, collision_limit, truncated))
    disp = np.asarray(displacement, np.float64).reshape(-1)
    if not (success | coll | trunc).all():
        raise ValueError("classify_outcomes: an episode that is neither a success, a collision-limit end nor "
                         "truncated has not ended")
    return np.select([success, coll, disp < stuck_m], ["success", "collision_limit", "stuck"],
                     "timeout_moving").astype(object)


def outcome_fractions(outcome: pd.Series) -> dict | None:
    """{outcome: fraction of episodes} over :data:`OUTCOMES` (None without episodes)."""
    if not len(outcome):
        return None
    return {o: round(float((outcome == o).mean()), 4) for o in OUTCOMES}


def by_k(df: pd.DataFrame, ks=range(1, 7)) -> pd.DataFrame:
    """Rows = :data:`METRICS` (plus ``episodes``), columns = k ("1".."6") and
    "avg"; a k without episodes is NaN."""
    table = pd.DataFrame(index=[*METRICS, "episodes"], columns=[str(k) for k in ks] + ["avg"], dtype=float)
    for k in ks:
        sub = df[df["k"] == k]
        table[str(k)] = [*(sub[m].mean() if len(sub) else np.nan for m in METRICS), len(sub)]
    table["avg"] = [*(df[m].mean() if len(df) else np.nan for m in METRICS), len(df)]
    return table


def summarize(df: pd.DataFrame) -> dict:
    """The summary of an evaluation: ``<metric>_avg``, ``<metric>_by_k`` (keys
    "1".."6", null where no episode had that k), ``episodes``, with an
    ``outcome`` column ``outcome_frac`` ({outcome: fraction}) and
    ``outcome_frac_by_k`` ("1".."6" -> the same or null), and the metrics per
    scene under ``per_scene``."""
    def block(sub: pd.DataFrame) -> dict:
        t = by_k(sub)
        out: dict = {"episodes": int(len(sub))}
        for m in METRICS:
            out[f"{m}_avg"] = _num(t.loc[m, "avg"])
            out[f"{m}_by_k"] = {k: _num(t.loc[m, k]) for k in t.columns if k != "avg"}
        out["num_found_avg"] = _num(sub["num_found"].mean()) if len(sub) else None
        out["steps_avg"] = _num(sub["steps"].mean()) if len(sub) else None
        out["collisions_avg"] = _num(sub["collisions"].mean()) if len(sub) else None
        return out

    summary = block(df)
    if "outcome" in df:  # why episodes ended: overall and per k
        summary["outcome_frac"] = outcome_fractions(df["outcome"])
        summary["outcome_frac_by_k"] = {str(k): outcome_fractions(df.loc[df["k"] == k, "outcome"])
                                        for k in range(1, 7)}
    summary["per_scene"] = {str(s): block(sub) for s, sub in df.groupby("scene", sort=True)}
    return summary


def _num(x) -> float | None:
    return None if pd.isna(x) else round(float(x), 4)


def format_table(df: pd.DataFrame, title: str) -> str:
    """A fixed-width table of :func:`by_k` in percent (episodes as counts)."""
    t = by_k(df)
    cols = list(t.columns)
    lines = [title, f"{'':<12}" + "".join(f"{('k=' + c) if c != 'avg' else c:>8}" for c in cols)]
    for m in t.index:
        cells = (f"{v:>8.0f}" if m == "episodes" else (f"{100 * v:>8.1f}" if not pd.isna(v) else f"{'-':>8}")
                 for v in t.loc[m])
        lines.append(f"{m:<12}" + "".join(cells))
    return "\n".join(lines)


def format_scenes(df: pd.DataFrame) -> str:
    """One line per scene: episodes, success, SPL, progress (percent)."""
    lines = [f"{'scene':<28}{'episodes':>9}{'success':>9}{'spl':>8}{'progress':>9}"]
    for scene, sub in df.groupby("scene", sort=True):
        lines.append(f"{scene:<28}{len(sub):>9}{100 * sub['success'].mean():>9.1f}{100 * sub['spl'].mean():>8.1f}"
                     f"{100 * sub['progress'].mean():>9.1f}")
    return "\n".join(lines)
