"""Reports from a tiny real sweep: tables per arm and k, intervals over seeds,
paired comparisons, figures, regeneration from the CSV/JSON files alone."""
from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
import pandas as pd
import pytest

from conftest import run_mosab
from mosab.report.stats import paired_difference, seed_ci

ARMS = ("ours", "map_only", "sgolam")


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """2 seeds x 3 arms with preset=smoke; the Hydra callback writes the report."""
    root = tmp_path_factory.mktemp("study")
    res = run_mosab("-m", "preset=smoke", f"+ablation={','.join(ARMS)}", "seed=0,1", "eval.figures=2",
                    f"hydra.sweep.dir={root}/sweep", "report.name=tiny", cwd=root, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    return root


def test_multirun_writes_the_report_with_every_arm_and_k(sweep):
    md = (sweep / "reports" / "tiny" / "report.md").read_text()
    summary = pd.read_csv(sweep / "reports" / "tiny" / "summary.csv", dtype={"k": str})
    assert set(summary.arm) == set(ARMS)
    assert set(summary.block) == {"seen", "unseen"} and set(summary.metric) == {"success", "spl"}
    for block in ("seen", "unseen"):
        ks = sorted(pd.read_csv(sweep / "sweep" / "0" / "eval" / block / "episodes.csv").k.unique())
        for arm in ARMS:
            got = summary[(summary.arm == arm) & (summary.block == block) & (summary.metric == "success")]
            assert sorted(got.k) == sorted([*map(str, ks), "avg"])
            assert (got.seeds == 2).all()
    for label in ("| Ours |", "| Map-only |", "| SGoLAM |", "## Seen apartments", "## Unseen apartments",
                  "Paired comparison", "`head=none` (was waypoint_bins)", "| Method | 1-obj |"):
        assert label in md, label


def test_intervals_are_over_seeds_not_episodes(sweep):
    summary = pd.read_csv(sweep / "reports" / "tiny" / "summary.csv", dtype={"k": str})
    per_seed = {}
    for folder in sorted(p for p in (sweep / "sweep").iterdir() if (p / "run.json").is_file()):
        cfg = json.loads((folder / "run.json").read_text())
        df = pd.read_csv(folder / "eval" / "unseen" / "episodes.csv")
        per_seed.setdefault(cfg["arm"], []).append(df.groupby("k").spl.mean().mean())
    for arm, values in per_seed.items():
        assert len(values) == 2
        row = summary[(summary.arm == arm) & (summary.block == "unseen") & (summary.metric == "spl")
                      & (summary.k == "avg")].iloc[0]
        mean, lo, hi = seed_ci(values)
        assert row["mean"] == pytest.approx(mean) and row.ci_low == pytest.approx(lo, abs=1e-6)
        assert row.ci_high == pytest.approx(hi, abs=1e-6)
        assert row.ci_low == pytest.approx(min(values), abs=1e-6)  # 2 seeds: the interval spans them


def test_figures_are_real_pngs(sweep):
    out = sweep / "reports" / "tiny"
    md = (out / "report.md").read_text()
    for name in ("learning_curves.png", "success_by_k.png", "trajectories.png"):
        assert f"]({name})" in md  # relative links
        img = cv2.imread(str(out / name))
        assert img is not None and img.shape[0] > 100 and img.shape[1] > 100 and img.std() > 1, name


def test_regenerating_from_the_files_alone_gives_the_same_report(sweep, tmp_path):
    copy = tmp_path / "sweep"
    shutil.copytree(sweep / "sweep", copy, ignore=shutil.ignore_patterns("*.pt"))  # no checkpoints
    res = run_mosab("report", str(copy), "name=tiny", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert (tmp_path / "reports" / "tiny" / "report.md").read_text() == \
        (sweep / "reports" / "tiny" / "report.md").read_text()
    assert (tmp_path / "reports" / "tiny" / "summary.csv").read_text() == \
        (sweep / "reports" / "tiny" / "summary.csv").read_text()


def test_reports_combine_folders(sweep, tmp_path):
    res = run_mosab("+ablation=oracle", "preset=smoke", f"hydra.run.dir={tmp_path}/oracle", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    res = run_mosab("report", str(sweep / "sweep"), str(tmp_path / "oracle"), "name=combined", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    md = (tmp_path / "reports" / "combined" / "report.md").read_text()
    assert "| Oracle (ground truth) |" in md and "| Ours |" in md


def test_a_folder_without_runs_is_a_clear_error(tmp_path):
    (tmp_path / "empty").mkdir()
    res = run_mosab("report", str(tmp_path / "empty"), cwd=tmp_path)
    assert res.returncode == 2
    assert "no runs with results" in res.stderr and "Traceback" not in res.stderr


def test_seed_ci():
    assert np.isnan(seed_ci([0.5])[1]) and seed_ci([0.5])[0] == 0.5
    mean, lo, hi = seed_ci([0.2, 0.4, 0.6, 0.8])
    assert mean == pytest.approx(0.5) and 0.2 <= lo < mean < hi <= 0.8
    assert seed_ci([0.3, 0.3, 0.3]) == pytest.approx((0.3, 0.3, 0.3))


def test_paired_difference():
    rng = np.random.default_rng(0)
    a = (rng.random((3, 200)) < 0.7).astype(float)
    diff, lo, hi = paired_difference(a, a)
    assert diff == 0 and lo <= 0 <= hi
    diff, lo, hi = paired_difference(np.ones((2, 50)), np.zeros((3, 50)))
    assert (diff, lo, hi) == pytest.approx((1.0, 1.0, 1.0))
    better = np.clip(a + (rng.random((3, 200)) < 0.5), 0, 1)  # B never worse than A on an episode
    diff, lo, hi = paired_difference(better, a)
    assert diff > 0 and lo > 0
    with pytest.raises(ValueError):
        paired_difference(np.ones((1, 3)), np.ones((1, 4)))
