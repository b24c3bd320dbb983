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
from mosab.eval.metrics import OUTCOMES
from mosab.report import records
from mosab.report.build import build
from mosab.report.runs import METRIC_COLUMNS, load_run
from mosab.report.stats import paired_difference, seed_ci
from mosab.report.tables import OUTCOME_TITLES

ARMS = ("ours", "map_only", "sgolam")
RECORD_FILES = (records.RUNS, records.EPISODES, records.METRICS, records.FIGURES)
REPORT_FILES = ("report.md", "summary.csv", "paired.csv", "outcomes.csv", "driving.csv", "findings.csv",
                "learning_curves.png", "success_by_k.png", "trajectories.png")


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
                  "Paired comparison", "`head=none` (was waypoint_bins)", "| Method | 1-obj |",
                  "**Why episodes fail** on unseen apartments", "| Method | Success | Timed out while moving |",
                  "## The paper's findings", "| Ours > SGoLAM | seen | Ours − SGoLAM |"):
        assert label in md, label
    # how each run started, and what its clone cost: one per learned arm and seed, none for SGoLAM
    runs = [line for line in md.splitlines() if line.startswith(("| Ours | ", "| Map-only | ", "| SGoLAM | "))
            and "`" in line.split("|")[-2]]
    assert len(runs) == 6 and "| start |" in md and "| pre-training (min) |" in md
    assert sum("| clone (pre-training stage) |" in line for line in runs) == 4
    assert all("| – | " in line for line in runs if line.startswith("| SGoLAM |"))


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


def test_a_report_with_records_rebuilds_from_them_alone_after_the_runs_are_gone(sweep, tmp_path):
    runs = tmp_path / "sweep"
    shutil.copytree(sweep / "sweep", runs)
    res = run_mosab("report", str(runs), "name=kept", "records=true", "note=a note", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    out = tmp_path / "reports" / "kept"
    assert sorted(p.name for p in (out / "records").iterdir()) == sorted(RECORD_FILES)
    first = {f: (out / f).read_bytes() for f in REPORT_FILES}
    assert b"> a note" in first["report.md"]
    shutil.rmtree(runs)  # the run folders are gone: the records are enough, the note and the name with them
    res = run_mosab("report", str(out), cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert {f: (out / f).read_bytes() for f in REPORT_FILES} == first
    # the same tables and figures as the report the sweep wrote from its run folders
    built = sweep / "reports" / "tiny"
    assert all((out / f).read_bytes() == (built / f).read_bytes() for f in REPORT_FILES if f != "report.md")
    tables = lambda md: [line for line in md.splitlines() if line.startswith("|")]  # noqa: E731
    assert tables((out / "report.md").read_text()) == tables((built / "report.md").read_text())


def test_records_are_four_files_whatever_the_number_of_runs_and_read_back_exactly(sweep, tmp_path):
    folders = sorted(p for p in (sweep / "sweep").iterdir() if (p / "run.json").is_file())
    assert len(folders) == 6
    for n in (1, 6):
        runs = [load_run(f) for f in folders[:n]]
        dest = records.write(tmp_path / str(n), runs, [], "")
        assert sorted(p.name for p in dest.iterdir()) == sorted(RECORD_FILES)
        again, failed, _ = records.read(dest)
        assert failed == [] and len(again) == n
        for a, b in zip(runs, again):
            assert (a.arm, a.seed, a.path.name, a.config, a.info, a.train) == (b.arm, b.seed, b.path.name, b.config,
                                                                            b.info, b.train)
            assert (a.eval_summaries, a.eval_configs, a.figures) == (b.eval_summaries, b.eval_configs, b.figures)
            if a.metrics is None:  # a baseline: nothing trained
                assert b.metrics is None
            else:
                pd.testing.assert_frame_equal(a.metrics, b.metrics, check_exact=True)
            assert set(a.evals) == set(b.evals) == {"seen", "unseen"}
            for block in a.evals:
                pd.testing.assert_frame_equal(a.evals[block], b.evals[block], check_exact=True)
    learned = [r for r in runs if r.metrics is not None]  # a run keeps what a report reads
    assert len(learned) == 4 and all(set(r.metrics.columns) <= set(METRIC_COLUMNS) for r in learned)
    assert all(set(r.figures) == {"seen", "unseen"} and len(r.figures["unseen"]) == 2 for r in runs)
    first = {p.name: p.read_bytes() for p in (tmp_path / "6").iterdir()}
    records.write(tmp_path / "6", records.read(tmp_path / "6")[0], [], "")
    assert {p.name: p.read_bytes() for p in (tmp_path / "6").iterdir()} == first  # the same runs, the same bytes


def test_records_missing_a_file_are_a_clear_error(sweep, tmp_path):
    folder = sorted(p for p in (sweep / "sweep").iterdir() if (p / "run.json").is_file())[0]
    dest = records.write(tmp_path / "records", [load_run(folder)], [], "")
    (dest / records.METRICS).unlink()
    res = run_mosab("report", str(tmp_path), cwd=tmp_path)
    assert res.returncode == 2 and "holds incomplete records" in res.stderr and "Traceback" not in res.stderr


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


def test_a_failed_sweep_job_does_not_stop_its_sibling(tmp_path):
    """Two parallel jobs of the cheapest arm; eval.k=9 composes but fails when the evaluation starts."""
    res = run_mosab("-m", "hydra/launcher=parallel", "preset=smoke", "+ablation=random", "eval.k=9,1",
                    "train.threads=1", f"hydra.sweep.dir={tmp_path}/sweep", "report.name=partial", cwd=tmp_path,
                    timeout=600)
    assert res.returncode == 2, res.stderr[-3000:]  # the failed job's exit code, once everything is done
    bad, good = tmp_path / "sweep" / "0", tmp_path / "sweep" / "1"
    failed = json.loads((bad / "failed.json").read_text())
    assert failed["exit_code"] == 2 and failed["error"].startswith("eval.k must be in 1..6")
    assert not (good / "failed.json").exists()
    assert all((good / "eval" / b / n).is_file() for b in ("seen", "unseen") for n in ("episodes.csv", "summary.json"))
    md = (tmp_path / "reports" / "partial" / "report.md").read_text()
    assert "1 run, 1 arm (Random: 1 seed). 1 run failed (below)." in md
    assert "## Failed runs" in md and "| Random | 0 | 2 | eval.k must be in 1..6" in md and "`0` |" in md
    summary = pd.read_csv(tmp_path / "reports" / "partial" / "summary.csv")
    assert set(summary.seeds) == {1}  # the tables hold the job that succeeded only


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


def _run_folder(path, arm: str, seed: int, outcomes: list[str] | None):
    """A hand-made study arm's folder: run.json, .hydra/config.yaml and both eval
    blocks' episodes.csv, with an ``outcome`` column unless ``outcomes`` is None
    (a folder written before outcomes were recorded)."""
    (path / ".hydra").mkdir(parents=True)
    (path / "run.json").write_text(json.dumps({"command": "train", "start_time": f"2024-01-0{seed + 1}"}))
    (path / ".hydra" / "config.yaml").write_text(f"arm: {arm}\nseed: {seed}\nscenes: {{source: procedural}}\n")
    n = len(outcomes) if outcomes else 4
    for block in ("seen", "unseen"):
        df = pd.DataFrame({"episode": range(n), "scene": "procedural-test-0000", "k": [1, 2] * (n // 2),
                           "success": [float(o == "success") for o in outcomes] if outcomes else 0.5,
                           "spl": 0.4, "num_found": 1, "steps": 100})
        if outcomes:
            df["outcome"] = outcomes
        (path / "eval" / block).mkdir(parents=True)
        df.to_csv(path / "eval" / block / "episodes.csv", index=False)


def test_outcome_titles_cover_every_outcome():
    assert list(OUTCOME_TITLES) == list(OUTCOMES)


def test_why_episodes_fail_table_is_the_mean_over_seeds_and_old_folders_show_a_dash(tmp_path):
    _run_folder(tmp_path / "runs" / "a", "ours", 0, ["success", "success", "stuck", "timeout_moving"])
    _run_folder(tmp_path / "runs" / "b", "ours", 1, ["success", "collision_limit", "stuck", "stuck"])
    _run_folder(tmp_path / "runs" / "c", "sgolam", 0, None)  # evaluated before the outcome column existed
    md = build([tmp_path / "runs"], tmp_path / "out", name="t", resamples=100, paired_resamples=50).read_text()
    head = "| Method | Success | Timed out while moving | Stuck | Collision limit | seeds |"
    assert md.count("**Why episodes fail**") == 2 and md.count(head) == 2
    # seed 0: 50 / 25 / 25 / 0 %, seed 1: 25 / 0 / 50 / 25 %
    assert md.count("| Ours | 37.5 | 12.5 | 37.5 | 12.5 | 2 |") == 2
    assert md.count("| SGoLAM | – | – | – | – | – |") == 2 and "before outcomes were recorded" in md
    table = pd.read_csv(tmp_path / "out" / "outcomes.csv")
    ours = table[(table.arm == "ours") & (table.block == "unseen")].set_index("outcome")["mean"]
    assert ours.sum() == pytest.approx(1) and ours["stuck"] == pytest.approx(0.375)
    assert set(table.arm) == {"ours"}


def test_the_failure_table_splits_stuck_robots_pressing_an_obstacle_turning_or_standing_still(tmp_path):
    run = tmp_path / "runs" / "a"
    _run_folder(run, "ours", 0, ["success", "stuck", "stuck", "timeout_moving", "stuck", "timeout_moving"])
    for block in ("seen", "unseen"):
        df = pd.read_csv(run / "eval" / block / "episodes.csv")
        df["window_collisions"] = [0, 100, 0, 30, 0, 0]  # one stuck robot pressed into a wall, two in the open
        df["window_v"] = [0.6, 0.0, -0.02, 0.5, 0.01, 0.7]  # both in the open drive nowhere...
        df["window_w_abs"] = [0.1, 0.0, 0.05, 0.2, 0.98, 0.1]  # ... one stands still, one spins on the spot
        df.to_csv(run / "eval" / block / "episodes.csv", index=False)
    md = build([tmp_path / "runs"], tmp_path / "out", name="t", resamples=100, paired_resamples=50).read_text()
    assert md.count("| Method | Success | Timed out while moving | Stuck | Collision limit | "
                    "Stuck, of which pressing an obstacle | Stuck, of which turning on the spot | "
                    "Stuck, of which standing still in open space | seeds |") == 2
    assert md.count("| Ours | 16.7 | 33.3 | 50.0 | 0.0 | 16.7 | 16.7 | 16.7 | 1 |") == 2
    for block in ("seen", "unseen"):  # a stuck robot circling in the open is in none of the sub-columns
        df = pd.read_csv(run / "eval" / block / "episodes.csv")
        df["window_v"] = [0.6, 0.0, 0.4, 0.5, 0.3, 0.7]
        df.to_csv(run / "eval" / block / "episodes.csv", index=False)
    md = build([tmp_path / "runs"], tmp_path / "out", name="t", resamples=100, paired_resamples=50).read_text()
    assert md.count("| Ours | 16.7 | 33.3 | 50.0 | 0.0 | 16.7 | 0.0 | 0.0 | 1 |") == 2
    for block in ("seen", "unseen"):  # a folder from before window_w_abs: no turning column, the rest as before
        df = pd.read_csv(run / "eval" / block / "episodes.csv").drop(columns="window_w_abs")
        df["window_v"] = [0.6, 0.0, -0.02, 0.5, 0.01, 0.7]
        df.to_csv(run / "eval" / block / "episodes.csv", index=False)
    md = build([tmp_path / "runs"], tmp_path / "out", name="t", resamples=100, paired_resamples=50).read_text()
    assert "turning on the spot |" not in md and md.count("| Ours | 16.7 | 33.3 | 50.0 | 0.0 | 16.7 | 33.3 | 1 |") == 2


def test_how_the_robots_drive_is_path_over_time_per_episode_then_the_mean_over_seeds(tmp_path):
    _run_folder(tmp_path / "runs" / "a", "ours", 0, ["success", "stuck", "success", "stuck"])
    _run_folder(tmp_path / "runs" / "b", "ours", 1, ["success", "stuck", "success", "stuck"])
    _run_folder(tmp_path / "runs" / "c", "sgolam", 0, None)  # no path_length: no row
    for run, paths, collisions in (("a", [10.0, 4.0, 10.0, 4.0], [0, 50, 0, 50]), ("b", [20.0] * 4, [10] * 4)):
        for block in ("seen", "unseen"):
            f = tmp_path / "runs" / run / "eval" / block / "episodes.csv"
            df = pd.read_csv(f)
            df["steps"] = [100, 1000, 100, 1000]  # 10 s and 100 s at the default 10 Hz
            df["path_length"], df["collisions"] = paths, collisions
            df.to_csv(f, index=False)
    md = build([tmp_path / "runs"], tmp_path / "out", name="t", resamples=100, paired_resamples=50).read_text()
    assert md.count("| Method | Mean speed (m/s) | Path per episode (m) | Collision steps per 100 steps | seeds |") == 2
    # seed 0: speeds 1.0 / 0.04 -> 0.52, paths 7, collisions 0 / 5 per 100 -> 2.5;
    # seed 1: speeds 2.0 / 0.2 -> 1.1, paths 20, collisions 10 / 1 -> 5.5
    assert md.count("| Ours | 0.81 | 13.5 | 4.0 | 2 |") == 2
    table = pd.read_csv(tmp_path / "out" / "driving.csv")
    assert set(table.arm) == {"ours"} and set(table.metric) == {"speed_mps", "path_m", "collisions_per_100"}
    for run, seen in (("a", [1, 0, 1, 0]), ("b", [1, 1, 1, 1])):  # the search's coverage, once episodes record it
        for block in ("seen", "unseen"):
            f = tmp_path / "runs" / run / "eval" / block / "episodes.csv"
            df = pd.read_csv(f)
            df["k"], df["targets_seen"] = [1, 3, 1, 3], seen
            df.to_csv(f, index=False)
    md = build([tmp_path / "runs"], tmp_path / "out", name="t", resamples=100, paired_resamples=50).read_text()
    assert md.count("Collision steps per 100 steps | Targets ever on the map (%) | seeds |") == 2
    assert md.count("| Ours | 0.81 | 13.5 | 4.0 | 37.5 | 2 |") == 2  # 2 of 8 targets, then 4 of 8


def test_a_report_of_old_folders_without_outcomes_still_builds(tmp_path):
    for seed in (0, 1):
        _run_folder(tmp_path / "runs" / str(seed), "ours", seed, None)
    md = build([tmp_path / "runs"], tmp_path / "out", name="t", resamples=100, paired_resamples=50).read_text()
    assert "**Success (%)** on unseen apartments" in md and "| Ours | **50.0**" in md
    assert "Why episodes fail" not in md and "Timed out while moving" not in md


def test_the_protocol_names_the_checkpoint_the_evaluations_took(tmp_path):
    from mosab.removed import saved_config
    from mosab.report.build import _which_checkpoint
    from mosab.report.runs import RunRecord, eval_config

    def run(config, agent, saved=None):  # run folders' configs, as a report reads them
        r = RunRecord(tmp_path, "ours", 0, saved_config(config, "run"), {}, None, None,
                      eval_summaries={"unseen": {"agent": agent}}, eval_configs={"unseen": eval_config(saved)})
        return _which_checkpoint(r, ["unseen"])

    best, last = "the best checkpoint of the periodic evaluation", "the run's last checkpoint"
    assert run({}, "checkpoint:/r/checkpoints/best.pt") == best
    assert run({}, "checkpoint:/r/checkpoints/step_0001998848.pt") == "checkpoint `step_0001998848.pt`"
    assert run({"eval": {"pick": "latest"}}, "checkpoint:/r") == last
    assert run({"eval": {}}, "checkpoint:/r") == best  # a run from before eval.pick
    assert run({"eval": {}}, "checkpoint:/r", saved=saved_config({"eval": {"pick": "latest"}}, "block")) == last
    assert run({"shipped": True}, "checkpoint:ours").startswith("the shipped agents")


def test_a_run_keeps_the_step_limit_and_pick_of_the_config_its_evaluations_saved(tmp_path):
    _run_folder(tmp_path / "runs" / "a", "ours", 0, None)
    for block in ("seen", "unseen"):
        (tmp_path / "runs" / "a" / "eval" / block / ".hydra").mkdir()
        (tmp_path / "runs" / "a" / "eval" / block / ".hydra" / "config.yaml").write_text(
            "task:\n  max_steps: 3500\n  k_max: 6\neval:\n  pick: latest\n  seed: 3\nworld: {}\n")
    assert load_run(tmp_path / "runs" / "a").eval_configs == \
        {b: {"task": {"max_steps": 3500}, "eval": {"pick": "latest"}} for b in ("seen", "unseen")}
    md = build([tmp_path / "runs"], tmp_path / "out", name="t", resamples=100, paired_resamples=50).read_text()
    assert "at most 3500 steps; learned agents act on their own predictions with deterministic actions " \
           "(the run's last checkpoint)" in md


def test_the_protocol_names_each_blocks_scenes_where_they_differ_from_trainings(tmp_path):
    from mosab.removed import saved_config
    from mosab.report.build import _protocol
    from mosab.report.runs import RunRecord

    def scenes_line(summaries):
        r = RunRecord(tmp_path, "ours", 0, saved_config({}, "run"), {}, None, None, eval_summaries=summaries)
        return next(line for line in _protocol({"ours": [r]}, list(summaries), "ours") if "Scenes:" in line)

    same = {"seen": {"source": "procedural", "split": "train"}, "unseen": {"source": "procedural", "split": "test"}}
    assert scenes_line(same) == "- Scenes: `procedural`; seen = split `train`; unseen = split `test`."
    mixed = {"seen": {"source": "igibson", "split": "train"}, "unseen": {"source": "procedural", "split": "test"}}
    assert scenes_line(mixed) == "- Scenes: seen = `igibson` split `train`; unseen = `procedural` split `test`."


def _study_arm(path, arm: str, seed: int, success_by_k: dict[int, float], per_k: int = 10, block: str = "unseen"):
    """A hand-made arm's folder with one block: ``per_k`` episodes for each k, all
    successes for k in ``success_by_k`` mapped to 1.0 (a fraction f: the first f of them)."""
    (path / ".hydra").mkdir(parents=True)
    (path / "run.json").write_text(json.dumps({"command": "train", "start_time": f"2024-01-0{seed + 1}"}))
    (path / ".hydra" / "config.yaml").write_text(f"arm: {arm}\nseed: {seed}\nscenes: {{source: procedural}}\n")
    ks = [k for k in success_by_k for _ in range(per_k)]
    success = [float(i < round(success_by_k[k] * per_k)) for k in success_by_k for i in range(per_k)]
    df = pd.DataFrame({"episode": range(len(ks)), "scene": "procedural-test-0000", "k": ks, "success": success,
                       "spl": 0.5, "num_found": 1, "steps": 100})
    (path / "eval" / block).mkdir(parents=True)
    df.to_csv(path / "eval" / block / "episodes.csv", index=False)


def test_the_papers_findings_are_tested_with_verdicts_read_off_the_paired_intervals(tmp_path):
    runs = tmp_path / "runs"
    every_k = {k: 1.0 for k in range(1, 7)}
    for seed in (0, 1):
        _study_arm(runs / f"ours{seed}", "ours", seed, every_k)
        _study_arm(runs / f"mo{seed}", "map_only", seed, {k: float(k <= 3) for k in range(1, 7)})
        _study_arm(runs / f"ng{seed}", "no_grad_flow", seed, {k: 0.0 for k in range(1, 7)})
    _study_arm(runs / "sg", "sgolam", 0, {k: float(k < 6) for k in range(1, 7)})
    md = build([runs], tmp_path / "out", name="t", resamples=100, paired_resamples=500).read_text()
    table = pd.read_csv(tmp_path / "out" / "findings.csv").set_index(["claim", "a", "b"], drop=False)
    assert table.loc[("ranking", "ours", "sgolam"), "d"].item() == pytest.approx(1 / 6, abs=1e-5)  # csv: 6 digits
    assert table.loc[("ranking", "sgolam", "map_only"), "d"].item() == pytest.approx(1 / 3, abs=1e-5)
    fall = table[table.claim == "falls_with_k"].iloc[0]
    assert (fall.d, fall.low, fall.high) == pytest.approx((1.0, 1.0, 1.0)) and fall.k_groups == "k = 1-3 minus k = 4-6"
    assert table[table.claim == "holds_with_k"].iloc[0].d == pytest.approx(1.0)
    assert table[table.claim == "gradient_flow"].iloc[0].d == pytest.approx(1.0)
    assert set(table.verdict) == {"holds"}
    assert "## The paper's findings" in md and "| Ours > SGoLAM | unseen | Ours − SGoLAM | +16.7 |" in md
    assert "| No gradient flow |" in md and "the ranking without Goal prediction" in md


def test_findings_a_study_cannot_test_are_named_with_what_they_need(tmp_path):
    runs = tmp_path / "runs"
    _study_arm(runs / "ours", "ours", 0, {2: 0.2})  # one k: no fall with k to measure
    _study_arm(runs / "sg", "sgolam", 0, {2: 0.9})
    _study_arm(runs / "mo", "map_only", 0, {2: 0.5})
    md = build([runs], tmp_path / "out", name="t", resamples=100, paired_resamples=500).read_text()
    assert "| Ours > SGoLAM | unseen | Ours − SGoLAM | -70.0 | [" in md and "| reversed |" in md
    assert "Map-only's fall with k (needs a block with more than one k)" in md
    assert "the gradient flow (needs No gradient flow)" in md
    table = pd.read_csv(tmp_path / "out" / "findings.csv")
    assert list(table.claim) == ["ranking", "ranking"]


def test_a_study_of_other_arms_has_no_findings_section(tmp_path):
    _study_arm(tmp_path / "runs" / "a", "small_encoder", 0, {1: 0.5, 3: 0.2})
    md = build([tmp_path / "runs"], tmp_path / "out", name="t", resamples=100, paired_resamples=50).read_text()
    assert "## The paper's findings" not in md and pd.read_csv(tmp_path / "out" / "findings.csv").empty


def test_verdicts_and_the_paired_fall():
    from mosab.report.findings import k_groups, verdict
    from mosab.report.stats import paired_drop

    assert [verdict(*x) for x in [(0.2, 0.1, 0.3), (0.1, -0.1, 0.3), (-0.1, -0.3, 0.1), (-0.2, -0.3, -0.1)]] == \
        ["holds", "not shown", "does not hold", "reversed"]
    low, high = k_groups(np.array([1, 2, 3, 1, 2, 3]))
    assert low.tolist() == [True, False, False, True, False, False] and high.tolist() == [False, False, True] * 2
    assert k_groups(np.array([2, 2])) is None
    a = np.array([[1, 0, 0, 1, 0, 0], [1, 1, 0, 1, 1, 0]], float)  # falls by 1.0 (seed 0) and 1.0 (seed 1)
    assert paired_drop(a, None, low, high, resamples=200) == pytest.approx((1.0, 1.0, 1.0))
    diff, lo, hi = paired_drop(a, a, low, high, resamples=200)
    assert diff == 0 and lo <= 0 <= hi
    with pytest.raises(ValueError):
        paired_drop(a, None, low, np.zeros(6, bool))


def test_env_steps_count_the_pre_training_in_the_runs_table_and_the_curves(tmp_path):
    from mosab.report.plots import _smoothed

    metrics = pd.DataFrame({"update": [1, 2], "env_steps": [2000, 4000], "success": [0.2, 0.4]})
    for name, summary in (("a", {"env_steps": 4000, "pretrain_env_steps": 1000}), ("b", {"env_steps": 4000})):
        _run_folder(tmp_path / "runs" / name, "ours", 0 if name == "a" else 1, None)
        (tmp_path / "runs" / name / "train_summary.json").write_text(json.dumps(summary))
        metrics.to_csv(tmp_path / "runs" / name / "metrics.csv", index=False)
    md = build([tmp_path / "runs"], tmp_path / "out", name="t", resamples=100, paired_resamples=50).read_text()
    rows = [line for line in md.splitlines() if line.startswith("| Ours |") and line.endswith(("`a` |", "`b` |"))]
    assert any("| 5,000 | 1,000 |" in r and "`a`" in r for r in rows)  # 4,000 PPO steps after 1,000 of pre-training
    assert any("| 4,000 | – |" in r and "`b`" in r for r in rows)  # an older run: not recorded
    assert list(_smoothed(metrics, "success", 1, 1000).index) == [3000, 5000]
