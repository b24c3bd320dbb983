"""The report's figures (matplotlib, Agg): learning curves with bands over
seeds, success per number of objects, and the trajectory grid."""
from __future__ import annotations

from pathlib import Path

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from mosab import io  # noqa: E402
from mosab.report.runs import CURVES, RunRecord  # noqa: E402


def _plain(labels: dict[str, str], arm: str) -> str:
    """An arm's display name without its markdown code marks (figures are not markdown)."""
    return labels.get(arm, arm).strip("`")


def _save(fig, path: Path) -> Path:
    io.atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=110, bbox_inches="tight",
                                                metadata={"Software": None}))
    plt.close(fig)
    return path


def learning_curves(arms: dict[str, list[RunRecord]], labels: dict[str, str], path: Path,
                    smooth: int = 5, points: int = 100) -> Path | None:
    """Mean over seeds (line) and min-max over seeds (band) of each metrics.csv
    column vs env steps; each seed's curve is smoothed over ``smooth`` updates
    (columns logged every update) and interpolated onto a common grid."""
    learned = {a: [r for r in runs if r.metrics is not None and len(r.metrics)] for a, runs in arms.items()}
    learned = {a: runs for a, runs in learned.items() if runs}
    if not learned:
        return None
    cols = [c for c in CURVES if any(c in r.metrics and pd.to_numeric(r.metrics[c], errors="coerce").notna().any()
                                     for runs in learned.values() for r in runs)]
    ncol = 3
    nrow = -(-len(cols) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.0 * nrow), squeeze=False, layout="constrained")
    handles = {}
    for ax, col in zip(axes.flat, cols):
        for arm, runs in learned.items():
            curves = [_smoothed(r.metrics, col, smooth, r.pretrain_env_steps or 0) for r in runs]
            curves = [c for c in curves if c is not None]
            if not curves:
                continue
            top = min(c.index.max() for c in curves)
            grid = np.linspace(min(c.index.min() for c in curves), top, points)
            ys = np.stack([np.interp(grid, c.index.to_numpy(float), c.to_numpy(float)) for c in curves])
            colour = f"C{list(labels).index(arm) % 10}"  # one colour per arm in every figure
            handles[arm] = ax.plot(grid, ys.mean(0), color=colour, label=f"{_plain(labels, arm)} ({len(curves)})")[0]
            if len(curves) > 1:
                ax.fill_between(grid, ys.min(0), ys.max(0), color=colour, alpha=0.2, linewidth=0)
        ax.set_title(CURVES[col], fontsize=9)
        ax.set_xlabel("env steps (pre-training included)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(cols):]:
        ax.axis("off")
    fig.legend(handles=list(handles.values()), loc="outside lower center", ncol=min(len(handles), 6), fontsize=8,
               title="arm (seeds)", title_fontsize=8)
    fig.suptitle("Learning curves: mean over seeds, band = min-max over seeds", fontsize=10)
    return _save(fig, path)


def _crop_same(images: list[np.ndarray], bar_px: int = 26, margin: int = 20) -> list[np.ndarray]:
    """Episode figures of one episode (same scene, same canvas) without their
    title bars, cropped alike to the union of what is not black in any of them
    (the explored maps, the targets) plus a margin."""
    images = [img[bar_px:] for img in images]
    mask = np.zeros(images[0].shape[:2], bool)
    for img in images:
        if img.shape[:2] != mask.shape:
            return images  # different canvases: show them whole
        mask |= img.max(2) > 0
    ys, xs = np.nonzero(mask)
    if len(ys) == 0:
        return images
    y0, y1 = max(ys.min() - margin, 0), min(ys.max() + margin + 1, mask.shape[0])
    x0, x1 = max(xs.min() - margin, 0), min(xs.max() + margin + 1, mask.shape[1])
    return [img[y0:y1, x0:x1] for img in images]


def _smoothed(metrics: pd.DataFrame, col: str, window: int, offset: int = 0) -> pd.Series | None:
    """``col`` against env steps, ``offset`` (the pre-training's) added: a run that starts from a
    pre-train starts where its budget stands, not at 0."""
    if col not in metrics:
        return None
    s = pd.Series(pd.to_numeric(metrics[col], errors="coerce").to_numpy(),
                  index=metrics["env_steps"].to_numpy() + offset)
    dense = s.notna().mean() > 0.5  # logged every update (sparse: the periodic evaluation)
    s = s.dropna()
    if s.empty:
        return None
    return s.rolling(window if dense else 1, min_periods=1).mean()


def success_by_k(summary: pd.DataFrame, labels: dict[str, str], blocks: list[str], path: Path) -> Path | None:
    """Success vs number of objects per arm, one panel per block, CI over seeds as error bars."""
    sub = summary[(summary.metric == "success") & (summary.k != "avg")]
    if sub.empty:
        return None
    fig, axes = plt.subplots(1, len(blocks), figsize=(5 * len(blocks), 3.4), squeeze=False, layout="constrained")
    for ax, block in zip(axes.flat, blocks):
        for i, arm in enumerate(labels):
            rows = sub[(sub.block == block) & (sub.arm == arm)]
            if rows.empty:
                continue
            k = rows.k.astype(int).to_numpy()
            m = 100 * rows["mean"].to_numpy()
            lo = np.nan_to_num(m - 100 * rows["ci_low"].to_numpy())
            hi = np.nan_to_num(100 * rows["ci_high"].to_numpy() - m)
            ax.errorbar(k + (i - len(labels) / 2) * 0.04, m, yerr=[lo, hi], marker="o", ms=3, capsize=2,
                        color=f"C{i % 10}", label=_plain(labels, arm))
        ax.set_xticks(sorted(sub[sub.block == block].k.astype(int).unique()))
        ax.set_title(f"success by number of objects: {block}", fontsize=9)
        ax.set_xlabel("objects (k)", fontsize=8)
        ax.set_ylabel("success (%)", fontsize=8)
        ax.set_ylim(-3, 103)
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=7)
    return _save(fig, path)


def grid_block(blocks: list[str]) -> str:
    """The block the trajectory grid shows: unseen apartments where evaluated."""
    return "unseen" if "unseen" in blocks else blocks[-1]


def trajectory_grid(arms: dict[str, list[RunRecord]], labels: dict[str, str], chosen: list[str], block: str,
                    path: Path, max_episodes: int = 4) -> Path | None:
    """The same ``block`` episodes (rows) for each arm of ``chosen`` (columns),
    from the final-map figures each evaluation saved (its first seed)."""
    cols = []
    for arm in chosen:
        runs = arms.get(arm, [])
        if runs and runs[0].figures.get(block):
            cols.append((arm, runs[0], runs[0].figures[block]))
    if not cols:
        return None
    common = sorted(set.intersection(*(set(f) for _, _, f in cols)))[:max_episodes]
    if not common:
        return None
    images = {}
    for ep in common:
        same = _crop_same([cv2.imdecode(np.frombuffer(figs[ep], np.uint8), cv2.IMREAD_COLOR) for _, _, figs in cols])
        images.update({(j, ep): img for j, img in enumerate(same)})
    aspect = [max(images[j, ep].shape[0] / images[j, ep].shape[1] for j in range(len(cols))) for ep in common]
    width = 5.0
    fig, axes = plt.subplots(len(common), len(cols), figsize=(width * len(cols), sum(width * a + 0.5 for a in aspect)),
                             squeeze=False, gridspec_kw={"height_ratios": aspect}, layout="constrained")
    for j, (arm, run, figs) in enumerate(cols):
        eps = run.evals[block].set_index("episode")
        for i, ep in enumerate(common):
            ax = axes[i, j]
            ax.imshow(images[j, ep][:, :, ::-1])
            ax.set_xticks([])
            ax.set_yticks([])
            r = eps.loc[ep]
            ax.set_title(f"{_plain(labels, arm)} · ep {ep} ({r['scene']}, k={int(r['k'])}): {int(r['num_found'])} "
                         f"found, SPL {r['spl']:.2f}, {int(r['steps'])} steps", fontsize=8)
    fig.suptitle(f"Trajectories on the same {block} episodes (final maps)", fontsize=10)
    return _save(fig, path)
