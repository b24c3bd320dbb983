"""`mosab report <runs_dir> [<runs_dir> ...] [name=...]`: a study's markdown
report from its run folders alone (CSV/JSON/YAML; nothing is re-run).

Writes ``<out>/<name>/report.md`` (GitHub-renderable, relative image links),
``summary.csv`` (every number of the tables), ``paired.csv``, ``outcomes.csv``
(why episodes fail), ``findings.csv`` (the paper's claims tested) and the PNGs;
with ``records=true`` also ``records/``, all it read in four files
(:mod:`mosab.report.records`), from which ``mosab report <out>/<name>`` rebuilds it.
Several folders combine into one report (baselines evaluated once, learned arms
later); an (arm, seed) present twice keeps its newest run.  Failed sweep jobs
(``failed.json``) are listed with their errors under "Failed runs", not tabled.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pandas as pd

from mosab import io
from mosab.errors import ConfigError
from mosab.report import plots, records as compact
from mosab.report.findings import findings_table, markdown_findings
from mosab.report.runs import FailedRun, RunRecord, by_arm, find_failed, find_runs
from mosab.report.tables import (PRESSED_COLLISIONS, STILL_V, TABLE_METRICS, TURNING_W, driving_table,
                                 markdown_driving, markdown_outcomes, markdown_paired, markdown_table, outcome_table,
                                 paired_rows, summary_table)
from mosab.run_folder import k_span, training_s

#: display names and the paper's row order; other arms follow, sorted
LABELS = {"random": "Random", "map_only": "Map-only", "goal_prediction": "Goal prediction", "sgolam": "SGoLAM",
          "no_grad_flow": "No gradient flow", "ours": "Ours"}
LAST = {"oracle": "Oracle (ground truth)"}
#: config keys that differ between runs of one arm by design, or say nothing about how it trained
RUN_KEYS = ("seed", "arm", "command", "what", "checkpoint", "report")  # report: how a study is written up


def build(roots: list[Path], out_dir: Path, *, name: str, reference: str = "ours", note: str = "",
          resamples: int = 10_000, paired_resamples: int = 2_000, seed: int = 0,
          trajectories: int = 4, records: bool = False) -> Path:
    """The report of the runs under ``roots`` (run folders, or a report's compact records)."""
    out_dir = Path(out_dir)
    runs, failed, kept_note = load(roots)
    arms = _arms(runs)
    reference = reference if reference in arms else next(iter(arms))
    # the note given, else the one the records kept, else the study's own
    note = note or kept_note or str(arms[reference][0].config["report"]["note"])
    blocks = sorted({b for runs in arms.values() for r in runs for b in r.evals}, key=_block_order)
    grid = plots.grid_block(blocks) if blocks else ""  # the trajectory grid: these arms' first seeds, this block
    shown = [a for a in (reference, "sgolam") if a in arms] or list(arms)[:2]
    has_records = records or any(compact.folder(r) for r in roots)
    if records:  # built from what the records hold, so that a rebuild from them is the same report
        kept = [replace(r, figures={b: f for b, f in r.figures.items() if b == grid and a in shown and r is rs[0]})
                for a, rs in arms.items() for r in rs]  # of the figures, those the grid draws
        runs, failed, _ = compact.read(compact.write(out_dir / compact.DIR, kept, failed, note))
        arms = _arms(runs)
    labels = arm_labels(arms)
    summary = summary_table(arms, blocks, resamples, seed)
    paired = paired_rows(arms, reference, blocks, paired_resamples, seed)
    outcomes = outcome_table(arms, blocks)
    driving = driving_table(arms, blocks)
    findings = findings_table(arms, blocks, paired_resamples, seed)
    io.atomic_write(out_dir / "summary.csv", lambda p: summary.to_csv(p, index=False, float_format="%.6g"))
    io.atomic_write(out_dir / "paired.csv", lambda p: paired.to_csv(p, index=False, float_format="%.6g"))
    io.atomic_write(out_dir / "outcomes.csv", lambda p: outcomes.to_csv(p, index=False, float_format="%.6g"))
    io.atomic_write(out_dir / "driving.csv", lambda p: driving.to_csv(p, index=False, float_format="%.6g"))
    io.atomic_write(out_dir / "findings.csv", lambda p: findings.to_csv(p, index=False, float_format="%.6g"))
    images = {
        "curves": plots.learning_curves(arms, labels, out_dir / "learning_curves.png"),
        "by_k": plots.success_by_k(summary, labels, blocks, out_dir / "success_by_k.png") if blocks else None,
        "trajectories": plots.trajectory_grid(arms, labels, shown, grid, out_dir / "trajectories.png",
                                              trajectories) if blocks else None,
    }
    text = render(name, arms, labels, blocks, summary, paired, reference, images, out_dir, note, outcomes,
                  failed, driving, findings, has_records)
    return io.write_text(out_dir / "report.md", text)


def load(roots: list[Path]) -> tuple[list[RunRecord], list[FailedRun], str]:
    """The runs and failed training jobs under ``roots``, and the note of the first compact records among them."""
    held = [compact.read(f) for f in map(compact.folder, roots) if f is not None]
    folders = [Path(r) for r in roots if compact.folder(r) is None]
    runs = [r for rs, _, _ in held for r in rs] + (find_runs(folders) if folders else [])
    failed = [f for _, fs, _ in held for f in fs] + [f for f in find_failed(folders) if f.command in ("train", None)]
    return runs, failed, next((note for _, _, note in held if note), "")


def _arms(runs: list[RunRecord]) -> dict[str, list[RunRecord]]:
    """arm -> its runs, in the paper's row order."""
    arms = by_arm(sorted(runs, key=lambda r: (r.arm, r.seed, str(r.path))))
    return {a: arms[a] for a in arm_labels(arms)}


def _block_order(block: str):
    return ({"seen": 0, "unseen": 1}.get(block, 2), block)


def arm_labels(arms: dict) -> dict[str, str]:
    """arm -> display name, in the paper's row order."""
    out = {a: LABELS[a] for a in LABELS if a in arms}
    out.update({a: f"`{a}`" for a in sorted(arms) if a not in LABELS and a not in LAST})
    out.update({a: LAST[a] for a in LAST if a in arms})
    return out


def render(name, arms, labels, blocks, summary, paired, reference, images, out_dir: Path, note: str,
           outcomes: pd.DataFrame | None = None, failed: list[FailedRun] = (),
           driving: pd.DataFrame | None = None, findings: pd.DataFrame | None = None,
           has_records: bool = False) -> str:
    runs = [r for rs in arms.values() for r in rs]
    lines = [f"# mosab report: {name}", ""]
    if note:
        lines += [f"> {note}", ""]
    seeds = {labels[a]: len(rs) for a, rs in arms.items()}
    per_arm = ", ".join(f"{k}: {_plural(v, 'seed')}" for k, v in seeds.items())
    lines += [f"{_plural(len(runs), 'run')}, {_plural(len(arms), 'arm')} ({per_arm})."
              + (f" {_plural(len(failed), 'run')} failed (below)." if failed else ""), ""]
    lines += _failed(failed)
    lines += _protocol(arms, blocks, reference)
    for block in blocks:
        lines += [f"## {block.capitalize()} apartments", ""]
        for metric, title in TABLE_METRICS.items():
            table = markdown_table(summary, block, metric, labels)
            if table:
                lines += [f"**{title} (%)** on {block} apartments: mean over seeds; small numbers are the 95% "
                          "bootstrap interval over seeds (none for one seed); **bold** is the best mean per "
                          "column (the oracle aside).", "", table, ""]
        pair = markdown_paired(paired, block, labels, reference)
        if pair:
            lines += [f"**Paired comparison on the same {block} episodes** (percentage points; the interval "
                      "resamples seeds of both arms and the episodes; ✱ = it excludes 0):", "", pair, ""]
        fail = markdown_outcomes(outcomes, block, labels) if outcomes is not None else ""
        if fail:
            lines += [f"**Why episodes fail** on {block} apartments (% of episodes, mean over seeds): all targets "
                      "found; the step limit while still moving; the step limit after getting less than "
                      "`eval.stuck_m` (straight line) over the last `eval.stuck_window_s` seconds (stuck); more "
                      "than `task.max_collisions` collision steps. Of the stuck ones: pressing an obstacle (at "
                      f"least {PRESSED_COLLISIONS} collision steps in that window), and, with fewer collisions and a "
                      f"mean linear command below {STILL_V} of its range, turning on the spot (mean angular "
                      f"command at least {TURNING_W} of its range) or standing still in open space."
                      + (" – = evaluated before outcomes were recorded." if "| – |" in fail else ""), "", fail, ""]
        drive = markdown_driving(driving, block, labels) if driving is not None else ""
        if drive:
            lines += [f"**How the robots drive** on {block} apartments (mean over episodes, then over seeds; "
                      "speed = path length over the episode's duration):", "", drive, ""]
    if findings is not None:
        lines += markdown_findings(findings, arms, {**LABELS, **labels})  # absent arms named too
    lines += ["## Figures", ""]
    captions = {"curves": "Learning curves", "by_k": "Success by number of objects (95% CI over seeds)",
                "trajectories": "The same unseen episodes, side by side (final semantic maps; first seed)"}
    for key, path in images.items():
        if path is not None:
            lines += [f"### {captions[key]}", "", f"![{captions[key]}]({Path(path).relative_to(out_dir)})", ""]
    lines += _configs(arms, labels, reference)
    lines += _metadata(arms, labels)
    lines += ["## Files", "", "`summary.csv` holds every number of the tables (arm, block, metric, k, mean, ci_low, "
              "ci_high, seeds, episodes); `paired.csv` the paired comparisons; `outcomes.csv` why episodes fail "
              "(arm, block, outcome, mean, seeds); `driving.csv` how the robots drive (arm, block, metric, mean, "
              "seeds); `findings.csv` the paper's claims tested (block, claim, a, b, d, low, high, verdict, "
              "episodes, k_groups). " + (
                  "`records/` holds all that it read of its runs, in four files: `mosab report <this folder>` "
                  "rebuilds it from them." if has_records else
                  f"Regenerate with `mosab report <run folders> name={name}`."), ""]
    return "\n".join(lines)


def _failed(failed: list[FailedRun]) -> list[str]:
    """The failed sweep jobs with their one-line errors (the tables are built without them)."""
    if not failed:
        return []
    labels = arm_labels({f.arm: None for f in failed})
    out = ["## Failed runs", "", "Left out of the tables; each folder's `failed.json` holds the error and exit code.",
           "", "| Method | seed | exit code | error | folder |", "|---|---:|---:|---|---|"]
    for f in failed:
        error = f.error.replace("|", "\\|")  # a table cell
        out.append(f"| {labels[f.arm]} | {f.seed} | {f.exit_code} | {error} | `{f.path.name}` |")
    out.append("")
    return out


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'s' * (n != 1)}"


def _protocol(arms, blocks, reference) -> list[str]:
    """How the evaluations were made, from the first run of the reference arm."""
    r = arms[reference][0]
    ev = r.config["eval"]
    eval_task = {**r.config["task"], **ev["task"]}
    fixed_k = eval_task["fixed_k"]
    k_range = f"{eval_task['k_min']}-{eval_task['k_max']}" if fixed_k is None else str(fixed_k)
    splits = ev["splits"]
    out = ["## Protocol", ""]
    source = r.config["scenes"]["source"]
    if not blocks:
        out.append(f"- Scenes: `{source}`. No evaluation blocks in these runs (`eval.after_train=false` or "
                   "unfinished runs): training curves only.")
    else:
        summary = lambda b: r.eval_summaries.get(b, {})  # noqa: E731
        split = lambda b: summary(b).get("split") or splits.get(b, b)  # noqa: E731
        # a block may read other scenes than training did (seen = the iGibson plans of a procedural run)
        sources = {b: summary(b).get("source") or source for b in blocks}
        sampled = [b for b in blocks if summary(b).get("stochastic")]
        scenes = (f"`{source}`; " + "; ".join(f"{b} = split `{split(b)}`" for b in blocks)
                  if set(sources.values()) == {source} else
                  "; ".join(f"{b} = `{sources[b]}` split `{split(b)}`" for b in blocks))
        out.append(f"- Scenes: {scenes}."
                   + (f" Learned agents sample their actions in {', '.join(sampled)}." if sampled else ""))
    eps = {b: len(r.evals[b]) for b in blocks if b in r.evals}
    if eps:
        task_of = {b: _block_task(r, b, k_range, eval_task["max_steps"]) for b in eps}
        if len(set(task_of.values())) == 1:  # one protocol for every block
            k, steps = next(iter(task_of.values()))
            per_block, common = ", ".join(f"{b} {n}" for b, n in eps.items()), f", k = {k} objects, at most {steps} steps"
        else:
            per_block = ", ".join(f"{b} {n} (k = {task_of[b][0]}, at most {task_of[b][1]} steps)" for b, n in eps.items())
            common = ""
        out.append(f"- Episodes per block: {per_block} (the same for every arm, seeded by `eval.seed={ev['seed']}`)"
                   f"{common}; learned agents act on their own predictions with "
                   f"deterministic actions ({_which_checkpoint(r, blocks)}).")
    # run.json (and a summary.json below) need not hold a key: records of a hand-made folder, or one older than it
    every = [set(run.info.get("overrides", [])) for runs in arms.values() for run in runs]
    overrides = [o for o in r.info.get("overrides", []) if all(o in e for e in every)
                 and not o.startswith(("seed=", "+ablation=", "command=", "report.", "hydra."))]
    out.append(f"- Common overrides of the study: `{' '.join(overrides) or '(none)'}`; reference arm: "
               f"`{reference}`.")
    out.append("")
    return out


def _block_task(run, block: str, k_range: str, max_steps) -> tuple[str, object]:
    """(k range, step limit) of one evaluation block: k from its episodes, the limit from
    the config the evaluation saved beside them (else the run's)."""
    k = k_span(run.evals[block]["k"].unique()) or k_range
    saved = run.eval_configs.get(block)  # {}: the evaluation saved none
    return k, saved["task"]["max_steps"] if saved else max_steps


def _which_checkpoint(run, blocks) -> str:
    """Which checkpoint the reference run's evaluations took: the file its first
    evaluation names, or else the ``eval.pick`` that evaluation (or, before
    evaluations saved their config, the run) was made with."""
    if run.config["shipped"]:
        return "the shipped agents, `checkpoints/<arm>.pt`"
    block = next((b for b in blocks if b in run.eval_summaries), None)
    agent = str(run.eval_summaries.get(block, {}).get("agent", "")) if block else ""
    name = Path(agent.split(":", 1)[-1]).name
    if name == "best.pt":
        return "the best checkpoint of the periodic evaluation"
    if name.endswith(".pt"):
        return "the run's last checkpoint" if name == "latest.pt" else f"checkpoint `{name}`"
    config = (run.eval_configs.get(block) if block else None) or run.config  # {}: the evaluation saved none
    pick = config["eval"]["pick"]
    return "the run's last checkpoint" if pick == "latest" else "the best checkpoint of the periodic evaluation"


def _flat(d, prefix="") -> dict:
    out = {}
    for k, v in (d or {}).items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.update(_flat(v, key + "."))
        else:
            out[key] = v
    return out


#: Hydra group -> the config node it fills (a switched group is shown as `group=choice`)
GROUP_NODES = {"encoder": "model.encoder", "head": "model.head", "action": "model.action", "curriculum": "curriculum",
               "grad_stop": "grad_stop", "agent": "agent", "scenes": "scenes", "eval": "eval"}


def config_diff(run: RunRecord, base: RunRecord) -> dict[str, tuple]:
    """What differs between two runs' configs: switched groups as ``group=`` ->
    (base choice, run choice), then the keys that differ outside those groups'
    nodes -> (base value, run value)."""
    ca, cb = base.info.get("choices", {}), run.info.get("choices", {})
    out, skip = {}, []
    for group, node in GROUP_NODES.items():
        if ca.get(group) != cb.get(group):
            out[f"{group}="] = (ca.get(group), cb.get(group))
            skip.append(node)
    a, b = _flat(base.config), _flat(run.config)
    for k in sorted(set(a) | set(b)):
        if a.get(k) != b.get(k) and k.split(".")[0] not in RUN_KEYS and not any(
                k == n or k.startswith(n + ".") for n in skip):
            out[k] = (a.get(k, "(absent)"), b.get(k, "(absent)"))
    return out


def _configs(arms, labels, reference) -> list[str]:
    base = arms[reference][0]
    out = ["## Configurations", "", f"Each arm's config against the reference arm ({labels[reference]}); only "
           "changed keys. Every run folder holds its full resolved config in `.hydra/`.", ""]
    for arm in labels:
        if arm == reference:
            continue
        diff = config_diff(arms[arm][0], base)
        parts = [f"`{k}{b}` (was {a})" if k.endswith("=") else f"`{k}`: {_short(a)} → {_short(b)}"
                 for k, (a, b) in diff.items()]
        out.append(f"- **{labels[arm]}**: " + (", ".join(parts) or "no difference"))
    out.append("")
    return out


def _short(v) -> str:
    text = str(v)
    return text if len(text) <= 40 else text[:37] + "..."


def _metadata(arms, labels) -> list[str]:
    out = ["## Runs", "", "Training: the minutes of collection and updates in the run's `metrics.csv` (every "
           "sitting of a resumed run; periodic evaluations left out); evaluation: the minutes of the evaluation "
           "blocks above. Env steps: PPO's and those spent on the data of its `model.init` (pre-training; – where "
           "an older run did not record them). Start: a clone made by the pre-training stage, a clone file, or "
           "fresh weights; pre-training: the minutes the clone took to make (found: made before, by a run "
           "that shares it).", "",
           "| Method | seed | git revision | start | env steps | of them pre-training | pre-training (min) | "
           "training (min) | evaluation (min) | device | host | torch | folder |",
           "|---|---:|---|---|---:|---:|---:|---:|---:|---|---|---|---|"]
    for arm in labels:
        for r in arms[arm]:
            git = r.info.get("git") or {}
            rev = (git.get("commit", "")[:10] + ("+dirty" if git.get("dirty") else "")) or "–"
            steps, pre = (r.train or {}).get("env_steps"), r.pretrain_env_steps
            training = "–" if (t := training_s(r.metrics)) is None else f"{t / 60:.1f}"
            evaluation = sum(s.get("wall_s", 0) for s in r.eval_summaries.values()) / 60
            total = "–" if not isinstance(steps, int) else f"{steps + (pre or 0):,}"
            pre = "–" if pre is None or r.train is None else f"{pre:,}"
            start, made = _start(r)
            out.append(f"| {labels[arm]} | {r.seed} | {rev} | {start} | {total} | {pre} | {made} | {training} | "
                       f"{evaluation:.1f} | "
                       f"{r.config['device']} ({r.info.get('cpu_count', '?')} CPUs) | "
                       f"{r.info.get('hostname', '?')} | {r.info.get('versions', {}).get('torch', '?')} | "
                       f"`{r.path.name}` |")
    out.append("")
    return out


def _start(r) -> tuple[str, str]:
    """How a run started (``model.init``) and the minutes its clone took to make, for the runs table."""
    if r.train is None:  # a baseline arm: nothing trained
        return "–", "–"
    init = (r.config.get("model") or {}).get("init")
    if init is None:
        return "fresh weights", "–"
    made = r.train.get("pretrain_clone_wall_s")
    minutes = "–" if made is None else f"{float(made) / 60:.1f}" + (" (found)" if r.train.get("pretrain_cached") else "")
    return ("clone (pre-training stage)" if str(init) == "pretrain" else f"clone `{Path(str(init)).name}`"), minutes


def from_config(rc, roots: list, default_name: str) -> Path:
    """Build the report configured by the ``report`` node ``rc`` over ``roots``."""
    name = str(rc.name or default_name)
    return build([Path(str(r)) for r in roots], Path(str(rc.out)) / name, name=name, reference=str(rc.reference),
                 note=str(rc.note or ""), resamples=int(rc.resamples), paired_resamples=int(rc.paired_resamples),
                 seed=int(rc.seed), trajectories=int(rc.trajectories),
                 records=bool(rc.records))


def run(cfg, run_dir: Path) -> dict:
    """The `mosab report` job: ``report.runs`` are the folders (the CLI's bare arguments)."""
    roots = list(cfg.report.runs)
    if not roots:
        raise ConfigError("usage: mosab report <run folder, sweep folder or report with records/> [...] "
                          "[name=<report name>]")
    first = Path(str(roots[0])).resolve()
    held = compact.folder(first)  # a report's records: that report's name
    path = from_config(cfg.report, roots, (held.parent if held is not None else first).name)
    print(f"report -> {path}")
    return {"report": str(path)}
