"""The paper's tables: arms x (1-obj ... K-obj, Avg) for success and SPL per
evaluation block, mean over seeds with bootstrap intervals over seeds, the
paired comparisons against a reference arm, and why episodes fail (the
episodes.csv ``outcome`` column)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from mosab.report.runs import RunRecord
from mosab.report.stats import paired_difference, seed_ci

#: the metrics of the tables (episodes.csv columns), in display order
TABLE_METRICS = {"success": "Success", "spl": "SPL"}
#: arms that read privileged information; never marked best
PRIVILEGED = ("oracle",)
#: episodes.csv ``outcome`` values (mosab.eval.metrics.OUTCOMES) -> column titles, in display order
OUTCOME_TITLES = {"success": "Success", "timeout_moving": "Timed out while moving", "stuck": "Stuck",
                  "collision_limit": "Collision limit"}
#: the stuck episodes whose robot pressed into an obstacle (>= this many collisions in the
#: outcome's window, episodes.csv ``window_collisions``); the rest stalled in open space
PRESSED_COLLISIONS = 10
#: ... and, of those in open space, the ones not driving: mean linear command over the
#: window (``window_v``, of the world's [-1, 1]) below this; a learnt stop, forward and back
#: in turn, or turning on the spot
STILL_V = 0.1
#: ... of which turning on the spot: mean |angular command| (``window_w_abs``) at least this
TURNING_W = 0.5
#: the stuck episodes' sub-columns: outcome key -> title
STUCK_SPLITS = {"stuck_pressing": "of which pressing an obstacle",
                "stuck_turning": "of which turning on the spot",
                "stuck_still": "of which standing still in open space"}
_NEEDS = {"stuck_pressing": ("window_collisions",), "stuck_turning": ("window_collisions", "window_v", "window_w_abs"),
          "stuck_still": ("window_collisions", "window_v")}


def _stuck_split(df: pd.DataFrame, key: str) -> pd.Series | None:
    """Per episode: stuck and in the sub-column ``key`` (None: the columns it needs are missing;
    a folder from before ``window_w_abs`` counts a robot turning on the spot as standing still)."""
    if any(c not in df for c in _NEEDS[key]):
        return None
    pressing = df["window_collisions"] >= PRESSED_COLLISIONS
    if key == "stuck_pressing":
        sel = pressing
    else:
        idle = ~pressing & (df["window_v"].abs() < STILL_V)
        turning = df["window_w_abs"] >= TURNING_W if "window_w_abs" in df else pd.Series(False, index=df.index)
        sel = idle & turning if key == "stuck_turning" else idle & ~turning
    return (df["outcome"] == "stuck") & sel


def per_seed(runs: list[RunRecord], block: str, metric: str, ks: list[int]) -> pd.DataFrame:
    """[seeds x (k..., avg)]: each seed's mean per k and the mean of its per-k means."""
    rows = {}
    for r in runs:
        df = r.evals.get(block)
        if df is None or df.empty:
            continue
        means = df.groupby("k")[metric].mean()
        row = {str(k): float(means[k]) if k in means.index else np.nan for k in ks}
        present = [v for v in row.values() if v == v]
        row["avg"] = float(np.mean(present)) if present else np.nan
        rows[r.seed] = row
    return pd.DataFrame.from_dict(rows, orient="index")


def summary_table(arms: dict[str, list[RunRecord]], blocks: list[str], resamples: int, seed: int) -> pd.DataFrame:
    """Long table: arm, block, metric, k, mean, ci_low, ci_high, seeds, episodes."""
    rows = []
    for block in blocks:
        ks = sorted({int(k) for runs in arms.values() for r in runs if block in r.evals
                     for k in r.evals[block]["k"].unique()})
        for arm, runs in arms.items():
            eps = [len(r.evals[block]) for r in runs if block in r.evals]
            if not eps:
                continue
            for metric in TABLE_METRICS:
                table = per_seed(runs, block, metric, ks)
                for col in [*map(str, ks), "avg"]:
                    mean, lo, hi = seed_ci(table[col].to_numpy(), resamples, seed=seed)
                    rows.append({"arm": arm, "block": block, "metric": metric, "k": col, "mean": mean,
                                 "ci_low": lo, "ci_high": hi, "seeds": int(table[col].notna().sum()),
                                 "episodes": int(np.median(eps))})
    return pd.DataFrame(rows)


def markdown_table(summary: pd.DataFrame, block: str, metric: str, labels: dict[str, str]) -> str:
    """One block x metric in the paper's layout (percent), the best mean per
    column (privileged arms aside) in bold."""
    sub = summary[(summary.block == block) & (summary.metric == metric)]
    if sub.empty:
        return ""
    cols = [c for c in sub.k.unique() if c != "avg"] + ["avg"]
    head = ["Method", *[f"{c}-obj" for c in cols[:-1]], f"Avg {cols[0]}-{cols[-2]}" if len(cols) > 1 else "Avg",
            "seeds"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" + "---:|" * (len(head) - 1)]
    fair = sub[~sub.arm.isin(PRIVILEGED)]
    best = {c: fair[fair.k == c]["mean"].max() for c in cols}
    for arm in labels:
        rows = sub[sub.arm == arm].set_index("k")
        if rows.empty:
            continue
        cells = [labels[arm]]
        for c in cols:
            if c not in rows.index or rows.loc[c, "mean"] != rows.loc[c, "mean"]:
                cells.append("–")
                continue
            r = rows.loc[c]
            text = f"{100 * r['mean']:.1f}"
            if arm not in PRIVILEGED and abs(r["mean"] - best[c]) < 1e-12:
                text = f"**{text}**"
            if r["ci_low"] == r["ci_low"]:
                text += f" <sub>{100 * r['ci_low']:.1f}–{100 * r['ci_high']:.1f}</sub>"
            cells.append(text)
        cells.append(str(int(rows["seeds"].max())))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def episode_matrix(runs: list[RunRecord], block: str, metric: str) -> tuple[np.ndarray, pd.DataFrame] | None:
    """[seeds, E] per-episode scores of one arm, and the episode keys (same order)."""
    frames = [r.evals[block].sort_values("episode") for r in runs if block in r.evals]
    if not frames:
        return None
    keys = frames[0][["episode", "scene", "k"]].reset_index(drop=True)
    for f in frames[1:]:
        if not f[["episode", "scene", "k"]].reset_index(drop=True).equals(keys):
            return None  # seeds of one arm evaluated on different episode sets
    return np.stack([f[metric].to_numpy(float) for f in frames]), keys


def paired_rows(arms: dict[str, list[RunRecord]], reference: str, blocks: list[str], resamples: int,
                seed: int) -> pd.DataFrame:
    """Each arm minus ``reference`` on the same episodes: success and SPL
    differences with two-level bootstrap intervals."""
    rows = []
    for block in blocks:
        ref = {m: episode_matrix(arms.get(reference, []), block, m) for m in TABLE_METRICS}
        if ref["success"] is None:
            continue
        for arm, runs in arms.items():
            if arm == reference:
                continue
            row = {"arm": arm, "block": block}
            for m in TABLE_METRICS:
                other = episode_matrix(runs, block, m)
                if other is None or not other[1].equals(ref[m][1]):
                    row = None
                    break
                diff, lo, hi = paired_difference(other[0], ref[m][0], resamples, seed=seed)
                row.update({f"d_{m}": diff, f"d_{m}_low": lo, f"d_{m}_high": hi})
            if row is not None:
                row.update({"episodes": len(ref["success"][1]), "seeds": len(runs),
                            "ref_seeds": ref["success"][0].shape[0]})
                rows.append(row)
    return pd.DataFrame(rows)


def markdown_paired(paired: pd.DataFrame, block: str, labels: dict[str, str], reference: str) -> str:
    sub = paired[paired.block == block] if not paired.empty else paired
    if sub.empty:
        return ""
    lines = [f"| Method − {labels.get(reference, reference)} | Δ success (pp) | 95% CI | Δ SPL (pp) | 95% CI | "
             "episodes | seeds |", "|---|---:|---:|---:|---:|---:|---:|"]
    for arm in labels:
        r = sub[sub.arm == arm]
        if r.empty:
            continue
        r = r.iloc[0]
        cells = [labels[arm]]
        for m in TABLE_METRICS:
            lo, hi = 100 * r[f"d_{m}_low"], 100 * r[f"d_{m}_high"]
            mark = " ✱" if lo > 0 or hi < 0 else ""
            cells += [f"{100 * r[f'd_{m}']:+.1f}{mark}", f"[{lo:+.1f}, {hi:+.1f}]"]
        cells += [str(int(r["episodes"])), f"{int(r['seeds'])} vs {int(r['ref_seeds'])}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def outcome_table(arms: dict[str, list[RunRecord]], blocks: list[str]) -> pd.DataFrame:
    """Long table: arm, block, outcome, mean (each seed's fraction of episodes
    with that outcome, averaged over seeds), seeds.  Evaluations without an
    ``outcome`` column (run folders from before it existed) are left out; an arm
    with none has no rows."""
    rows = []
    for block in blocks:
        for arm, runs in arms.items():
            fracs = [r.evals[block]["outcome"].value_counts(normalize=True) for r in runs
                     if block in r.evals and "outcome" in r.evals[block] and len(r.evals[block])]
            for outcome in OUTCOME_TITLES if fracs else ():
                rows.append({"arm": arm, "block": block, "outcome": outcome,
                             "mean": float(np.mean([f.get(outcome, 0.0) for f in fracs])), "seeds": len(fracs)})
            for key in STUCK_SPLITS:
                split = [sel.mean() for df in (r.evals.get(block) for r in runs)
                         if df is not None and len(df) and (sel := _stuck_split(df, key)) is not None]
                if split:
                    rows.append({"arm": arm, "block": block, "outcome": key, "mean": float(np.mean(split)),
                                 "seeds": len(split)})
    return pd.DataFrame(rows, columns=["arm", "block", "outcome", "mean", "seeds"])


#: how the robots drive (episodes.csv columns): metric -> column title
DRIVING_TITLES = {"speed_mps": "Mean speed (m/s)", "path_m": "Path per episode (m)",
                  "collisions_per_100": "Collision steps per 100 steps",
                  "targets_seen_pct": "Targets ever on the map (%)"}


def driving_table(arms: dict[str, list[RunRecord]], blocks: list[str]) -> pd.DataFrame:
    """Long table: arm, block, metric, mean (each seed's mean over its episodes, averaged
    over seeds), seeds.  Speed is the path driven over the episode's time (its steps at
    the run's ``world.robot.control_hz``), so a robot that covers less ground than another
    shows it even where both time out. Targets ever on the map: the share of the block's
    targets its search uncovered (found or not; folders from before ``targets_seen`` have none)."""
    rows = []
    for block in blocks:
        for arm, runs in arms.items():
            per_seed = []
            for r in runs:
                df = r.evals.get(block)
                if df is None or not len(df) or not {"path_length", "steps", "collisions"} <= set(df):
                    continue
                hz = float(r.config["world"]["robot"]["control_hz"])
                steps = df["steps"].clip(lower=1)
                row = {"speed_mps": float((df["path_length"] * hz / steps).mean()),
                       "path_m": float(df["path_length"].mean()),
                       "collisions_per_100": float((100 * df["collisions"] / steps).mean())}
                if "targets_seen" in df:
                    row["targets_seen_pct"] = float(100 * df["targets_seen"].sum() / df["k"].sum())
                per_seed.append(row)
            for metric in DRIVING_TITLES:
                values = [v[metric] for v in per_seed if metric in v]
                if values:
                    rows.append({"arm": arm, "block": block, "metric": metric, "mean": float(np.mean(values)),
                                 "seeds": len(values)})
    return pd.DataFrame(rows, columns=["arm", "block", "metric", "mean", "seeds"])


def markdown_driving(driving: pd.DataFrame, block: str, labels: dict[str, str]) -> str:
    sub = driving[driving.block == block]
    if sub.empty:
        return ""
    metrics = [m for m in DRIVING_TITLES if (sub.metric == m).any()]
    lines = ["| Method | " + " | ".join(DRIVING_TITLES[m] for m in metrics) + " | seeds |",
             "|---|" + "---:|" * (len(metrics) + 1)]
    for arm in labels:
        rows = sub[sub.arm == arm].set_index("metric")
        if rows.empty:
            continue
        cells = [f"{rows.loc[m, 'mean']:.{2 if m == 'speed_mps' else 1}f}" if m in rows.index else "–"
                 for m in metrics]
        lines.append(f"| {labels[arm]} | " + " | ".join([*cells, str(int(rows['seeds'].max()))]) + " |")
    return "\n".join(lines)


def markdown_outcomes(outcomes: pd.DataFrame, block: str, labels: dict[str, str]) -> str:
    """One row per arm, one column per outcome (percent); "–" for an arm whose
    evaluations have no outcomes, no table when none has."""
    sub = outcomes[outcomes.block == block]
    if sub.empty:
        return ""
    titles = {**OUTCOME_TITLES, **{k: f"Stuck, {t}" for k, t in STUCK_SPLITS.items() if (sub.outcome == k).any()}}
    lines = ["| Method | " + " | ".join(titles.values()) + " | seeds |", "|---|" + "---:|" * (len(titles) + 1)]
    for arm in labels:
        rows = sub[sub.arm == arm].set_index("outcome")
        cells = [f"{100 * rows.loc[o, 'mean']:.1f}" if o in rows.index else "–" for o in titles]
        seeds = str(int(rows["seeds"].max())) if len(rows) else "–"
        lines.append(f"| {labels[arm]} | " + " | ".join([*cells, seeds]) + " |")
    return "\n".join(lines)
