"""The paper's findings, tested on a study's own episodes.

Each finding is a paired difference on success, with the two-level bootstrap
interval of :mod:`mosab.report.stats`, and a verdict read off that interval, so
that a report says which of the paper's claims reproduce without anyone
choosing the words.  The claims (the paper, Sec. V and Tables I-III):

- the ranking on success, Ours > SGoLAM > Goal prediction > Map-only (each arm
  against the next one the study has);
- Map-only falls as the number of objects grows, while Ours stays high (its
  fall is smaller than Map-only's);
- the gradient flow from every episode into the shared encoder helps: Ours >
  No gradient flow.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from mosab.report.runs import RunRecord
from mosab.report.stats import paired_difference, paired_drop
from mosab.report.tables import episode_matrix

#: the paper's ranking on success, best first
PAPER_RANKING = ("ours", "sgolam", "goal_prediction", "map_only")
#: the arms each claim needs (a study without them lists the claim as not tested)
CLAIMS = {"ranking": PAPER_RANKING,
          "falls_with_k": ("map_only",), "holds_with_k": ("ours", "map_only"),
          "gradient_flow": ("ours", "no_grad_flow")}
CLAIM_ARMS = tuple(dict.fromkeys(a for need in CLAIMS.values() for a in need))
CLAIM_TITLES = {"ranking": "the ranking", "falls_with_k": "Map-only's fall with k",
                "holds_with_k": "Ours staying high with k", "gradient_flow": "the gradient flow"}
#: verdict -> its meaning (the report's legend)
VERDICTS = {"holds": "the interval excludes 0 in the paper's direction",
            "not shown": "the mean is in the paper's direction, the interval includes 0",
            "does not hold": "the mean is not in the paper's direction, the interval includes 0",
            "reversed": "the interval excludes 0 against the paper"}


def verdict(diff: float, lo: float, hi: float) -> str:
    """The verdict of a difference whose paper direction is > 0."""
    if lo > 0:
        return "holds"
    if hi < 0:
        return "reversed"
    return "not shown" if diff > 0 else "does not hold"


def k_groups(k: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Episodes with fewer objects than the middle of the block's range, and those
    with more (k = 1-3 against 4-6 for k = 1-6; 1 against 3 for k = 1-3); None
    for a block with one k."""
    k = np.asarray(k)
    mid = (k.min() + k.max()) / 2
    low, high = k < mid, k > mid
    return (low, high) if low.any() and high.any() else None


def findings_table(arms: dict[str, list[RunRecord]], blocks: list[str], resamples: int, seed: int) -> pd.DataFrame:
    """One row per (block, claim, comparison): ``claim``, ``a``, ``b`` (arm names;
    ``b`` empty for one arm's fall), ``d`` (a fraction), ``low``, ``high``,
    ``verdict``, ``episodes`` and, for the claims about k, ``k_groups``."""
    rows = []
    for block in blocks:
        mats = {a: episode_matrix(runs, block, "success") for a, runs in arms.items() if a in CLAIM_ARMS}
        keys = next((mat[1] for mat in mats.values() if mat is not None), None)
        if keys is None:
            continue
        # only arms evaluated on the same episodes are paired
        m = {a: mat[0] for a, mat in mats.items() if mat is not None and mat[1].equals(keys)}

        def add(claim, a, b, stat, k=""):
            rows.append({"block": block, "claim": claim, "a": a, "b": b, "d": stat[0], "low": stat[1],
                         "high": stat[2], "verdict": verdict(*stat), "episodes": len(keys), "k_groups": k})

        ranked = [a for a in PAPER_RANKING if a in m]
        for better, worse in zip(ranked, ranked[1:]):
            add("ranking", better, worse, paired_difference(m[better], m[worse], resamples, seed=seed))
        ks = keys["k"].to_numpy()
        groups = k_groups(ks)
        if groups is not None and "map_only" in m:
            k = _k_text(ks, *groups)
            add("falls_with_k", "map_only", "", paired_drop(m["map_only"], None, *groups, resamples, seed=seed), k)
            if "ours" in m:
                add("holds_with_k", "map_only", "ours",
                    paired_drop(m["map_only"], m["ours"], *groups, resamples, seed=seed), k)
        if "ours" in m and "no_grad_flow" in m:
            add("gradient_flow", "ours", "no_grad_flow",
                paired_difference(m["ours"], m["no_grad_flow"], resamples, seed=seed))
    return pd.DataFrame(rows, columns=["block", "claim", "a", "b", "d", "low", "high", "verdict", "episodes",
                                       "k_groups"])


def _k_text(k: np.ndarray, low: np.ndarray, high: np.ndarray) -> str:
    def span(ks):
        ks = sorted(set(ks.tolist()))
        return f"{ks[0]}" if len(ks) == 1 else f"{ks[0]}-{ks[-1]}"
    return f"k = {span(k[low])} minus k = {span(k[high])}"


def markdown_findings(table: pd.DataFrame, arms: dict[str, list[RunRecord]], labels: dict[str, str]) -> list[str]:
    """The report's section: the table, its legend, and what this study cannot test."""
    if not any(a in arms for a in CLAIM_ARMS):
        return []
    name = lambda a: labels.get(a, a)  # noqa: E731
    lines = ["## The paper's findings", "",
             "Each claim of the paper, tested on this study's own episodes: success, percentage points, "
             "mean over seeds, with the paired 95% interval (it resamples the seeds of both arms and the "
             "episodes). " + "; ".join(f"*{v}*: {meaning}" for v, meaning in VERDICTS.items()) + ".", ""]
    if not table.empty:
        lines += ["| Claim | Block | Measured | Δ success (pp) | 95% CI | Verdict |", "|---|---|---|---:|---:|---|"]
        for r in table.itertuples():
            claim, measured = {
                "ranking": (f"{name(r.a)} > {name(r.b)}", f"{name(r.a)} − {name(r.b)}"),
                "falls_with_k": (f"{name(r.a)} falls with the number of objects", f"{name(r.a)}, {r.k_groups}"),
                "holds_with_k": (f"{name(r.b)} stays high where {name(r.a)} falls",
                                 f"fall of {name(r.a)} − fall of {name(r.b)} ({r.k_groups})"),
                "gradient_flow": ("Gradient flow from every episode helps", f"{name(r.a)} − {name(r.b)}"),
            }[r.claim]
            lines.append(f"| {claim} | {r.block} | {measured} | {100 * r.d:+.1f} | "
                         f"[{100 * r.low:+.1f}, {100 * r.high:+.1f}] | {r.verdict} |")
        lines.append("")
    tested = set(table.claim)
    gaps = []
    for claim, need in CLAIMS.items():
        absent = [name(a) for a in need if a not in arms]
        if claim not in tested:
            why = (", ".join(absent) if absent else "a block with more than one k" if claim.endswith("_with_k")
                   else "its arms evaluated on the same episodes")
            gaps.append(f"{CLAIM_TITLES[claim]} (needs {why})")
        elif absent:
            gaps.append(f"{CLAIM_TITLES[claim]} without {', '.join(absent)}")
    if gaps:
        lines += ["Not tested here: " + "; ".join(gaps) + ".", ""]
    return lines
