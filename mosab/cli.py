"""mosab's command line: ``mosab <command> [what] [hydra overrides]``.

Every command but ``list`` is a Hydra job over the same config tree
(``conf/``, with ablations from ``ablations/`` as the ``ablation`` group), so any
command takes overrides, ``+ablation=<name>`` and ``-m`` sweeps, and writes its
own run folder with the resolved config (``.hydra/``) and ``run.json``.
"""
from __future__ import annotations

import importlib
import sys
from pathlib import Path

#: command -> (module:function run as the Hydra job, one-line help)
COMMANDS = {
    "train": ("mosab.study:run_arm", "train the agent with PPO, then evaluate it on seen and unseen scenes (the default command)"),
    "pretrain": ("mosab.pretrain.stage:run", "make (or find in its cache) the clone that model.init=pretrain starts from; one JSON line"),
    "eval": ("mosab.eval.evaluate:run", "evaluate an agent (`agent=sgolam|oracle|random` or `checkpoint=<run>`) on fixed episodes"),
    "bench": ("mosab.bench:run", "measure speed; `mosab bench world` ends with one JSON line"),
    "show": ("mosab.show:run", "draw pictures: `mosab show scene` (one scene), `mosab show world` (the world tour)"),
    "export": ("mosab.export:run", "write a standalone inference file for a robot: `mosab export checkpoint=<run>`"),
    "report": ("mosab.report.build:run", "write reports/<name>/report.md from run folders: `mosab report <folder> ... [name=x]`"),
    "resume": (None, "continue a training run from its last checkpoint: `mosab resume <run_dir> [train.total_steps=N]`"),
    "list": (None, "list the registered components of every kind"),
}
#: commands whose first bare word is a target, e.g. `mosab bench world`
TAKES_WHAT = ("bench", "show")

USAGE = "usage: mosab <command> [what] [key=value ...] [+ablation=<name>] [-m]\n\ncommands:\n" + "\n".join(
    f"  {name:<10}{text}" for name, (_, text) in COMMANDS.items())


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help", "help"):
        print(USAGE)
        return 0
    # `train` is the default: `mosab +ablation=x` and `mosab -m seed=0,1` train
    command = args.pop(0) if args[0] in COMMANDS or _looks_like_command(args[0]) else "train"
    if command not in COMMANDS:
        return _fail(f"unknown command {command!r}; commands: {', '.join(COMMANDS)}")
    if command == "list":
        print_components()
        return 0
    if command == "resume":
        return resume(args)
    what = None
    if command in TAKES_WHAT and args and "=" not in args[0] and not args[0].startswith("-"):
        what = args.pop(0)
    from mosab.removed import REMOVED, REMOVED_ON

    for arg in args:  # the command is chosen by its word, not an override: `command=bench` alone would train
        key, _, value = arg.partition("=")
        if key in ("command", "what") and value != {"command": command, "what": what}[key]:
            return _fail(f"{arg!r} does not choose what runs: name it first, as in `mosab bench predictor ...` "
                         f"(this line runs `mosab {command}{' ' + what if what else ''}`)")
        if key.lstrip("+~") in REMOVED:
            return _fail(f"{key.lstrip('+~')} is a switch removed on {REMOVED_ON} (see docs/experiments.md); "
                         f"drop {arg!r}")
    if command == "report":
        args = _report_args(args)
    if command == "bench":  # `mosab bench fuzz steps=N` is short for bench.steps=N
        args = [f"bench.{a}" if a.startswith("steps=") else a for a in args]
    return run_job(command, what, args)


def _report_args(args: list[str]) -> list[str]:
    """`mosab report <folder> ... [name=x]` -> Hydra overrides of the ``report`` node."""
    folders = [a for a in args if "=" not in a and not a.startswith("-")]
    rest = [f"report.{a}" if a.split("=")[0] in ("name", "out", "reference", "note", "records") else a
            for a in args if a not in folders]
    if not folders:
        return rest
    quoted = ",".join("'" + str(Path(f).resolve()).replace("'", "\\'") + "'" for f in folders)
    return [*rest, f"report.runs=[{quoted}]"]


#: Hydra flags that take a value (`--info` takes an optional one)
_VALUE_FLAGS = {"--cfg", "-c", "--package", "-p", "--config-path", "-cp", "--config-name", "-cn",
                "--config-dir", "-cd", "--experimental-rerun", "--info", "-i"}


def _split_flags(args: list[str]) -> tuple[list[str], list[str]]:
    """Hydra's flags (with their values) and the overrides, each in order."""
    flags, rest, i = [], [], 0
    while i < len(args):
        arg = args[i]
        if arg.startswith("-") and "=" not in arg:
            flags.append(arg)
            if arg in _VALUE_FLAGS and i + 1 < len(args) and "=" not in args[i + 1] \
                    and not args[i + 1].startswith("-"):
                flags.append(args[i + 1])
                i += 1
        else:
            rest.append(arg)
        i += 1
    return flags, rest


def _looks_like_command(arg: str) -> bool:
    """A bare word that is not an override or flag (so a typo is reported, not trained)."""
    return "=" not in arg and not arg.startswith(("-", "+", "~"))


def run_job(command: str, what: str | None, overrides: list[str]) -> int:
    """Run ``command`` as a Hydra app (single run or ``-m`` multirun).  Hydra's
    composition errors (an unknown group option or ablation, an override it cannot
    apply, a config naming an untrusted callable) exit 2 with its message on one line."""
    import os

    import hydra
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from mosab import guard
    from mosab.errors import MosabError

    module, _, func = COMMANDS[command][0].partition(":")
    extra = [f"command={command}"] + ([f"what={what}"] if what else [])
    in_job = []  # non-empty while a job runs: its exceptions are its own, not composition errors

    @hydra.main(config_path="pkg://mosab.conf", config_name="config", version_base="1.3")
    def job(cfg):
        in_job.append(True)
        result = _run(getattr(importlib.import_module(module), func), cfg)
        in_job.pop()
        return result

    argv0, full_error = sys.argv[0], os.environ.get("HYDRA_FULL_ERROR")
    flags, overrides = _split_flags(overrides)
    sys.argv = [argv0, *flags, *extra, *overrides]  # argparse wants the overrides in one run
    os.environ["HYDRA_FULL_ERROR"] = "1"  # Hydra raises its errors instead of printing them and exiting 1
    try:
        with guard.trusted_targets():
            job()
    except (HydraException, OmegaConfBaseException, MosabError) as err:
        if in_job:
            raise
        _fail(guard.one_line(err))
    finally:
        sys.argv = [argv0]
        if full_error is None:
            os.environ.pop("HYDRA_FULL_ERROR", None)
        else:
            os.environ["HYDRA_FULL_ERROR"] = full_error
    return 0


def _run(task, cfg):
    """Every job: the shared prologue, then the task; user errors -> exit 2 (a
    diverged training run 3, one stopped by SIGTERM 143).  A failing job of a sweep
    (``-m``) instead records its error in ``<run_dir>/failed.json`` and returns, so
    that its siblings still run under every launcher; the sweep exits non-zero once
    all jobs are done and the report is written (:mod:`mosab.report.callback`)."""
    from mosab.errors import MosabError, Stopped

    try:
        return _job(task, cfg)
    except Stopped as err:  # preempted, not failed: SLURM/submitit requeue on this exit
        _fail(str(err), err.exit_code, "stopped")
    except Exception as err:
        run_dir = _sweep_job_dir()
        if run_dir is None:
            if isinstance(err, MosabError):
                _fail(str(err), err.exit_code)
            raise  # a bug: its traceback
        return _record_failure(run_dir, err)


def _job(task, cfg):
    """Guards, run.json and seeding, then ``task(cfg, run_dir)``."""
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    from mosab import guard, io, runinfo
    from mosab.errors import ConfigError
    from mosab.run_folder import FAILED_FILE

    if isinstance(cfg.get("ablation"), (str, int, float)):
        # Hydra turns `+ablation=x` into a plain string key when the ablation group
        # is not on the search path: never run the base config under an ablation's name.
        raise ConfigError(f"ablation {cfg.ablation!r} was not applied: the `ablation` config group was not found")
    guard.check_types(cfg)
    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    (run_dir / FAILED_FILE).unlink(missing_ok=True)  # a job run again in its folder starts clean
    choices = OmegaConf.to_container(hc.runtime.choices)
    io.write_json(run_dir / "run.json", runinfo.run_info(
        int(cfg.seed), {"command": cfg.command, "what": cfg.what, "arm": cfg.arm,
                        "choices": {k: v for k, v in choices.items() if not k.startswith("hydra/")},
                        "overrides": list(hc.overrides.task), "run_dir": str(run_dir)}))
    runinfo.seed_everything(int(cfg.seed))
    return task(cfg, run_dir)


def _sweep_job_dir() -> Path | None:
    """This job's run folder if it is one job of a sweep, else None."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    if not HydraConfig.initialized():
        return None
    hc = HydraConfig.get()
    return Path(hc.runtime.output_dir) if hc.mode == RunMode.MULTIRUN else None


def _record_failure(run_dir: Path, err: Exception) -> dict:
    """Write ``failed.json`` (the one-line error, the exit code) for a failed sweep job."""
    import traceback

    from mosab import io
    from mosab.errors import MosabError
    from mosab.run_folder import FAILED_FILE

    if isinstance(err, MosabError):
        message, code = str(err), err.exit_code
    else:  # a bug: keep its traceback in the job's log
        traceback.print_exc()
        message, code = f"{type(err).__name__}: {err}", 1
    message = " ".join(message.split())
    io.write_json(run_dir / FAILED_FILE, {"error": message, "exit_code": code, "type": type(err).__name__})
    print(f"mosab: error: {message} (sweep job {run_dir.name} failed; the others go on: {run_dir / FAILED_FILE})",
          file=sys.stderr)
    return {"failed": message, "exit_code": code}


def _fail(message: str, code: int = 2, kind: str = "error") -> int:
    print(f"mosab: {kind}: {message}", file=sys.stderr)
    sys.exit(code)


#: what `mosab resume <run_dir> key=value ...` may change: the budget, and nothing that changes
#: how the steps already taken would have gone (an extended run equals one trained to the new budget)
RESUME_KEYS = ("train.total_steps", "train.progress", "eval.after_train")


def resume(args: list[str]) -> int:
    """Rebuild a training run from its recorded config and continue it in place; ``key=value``
    arguments (:data:`RESUME_KEYS`) are written into the recorded config first."""
    from omegaconf import OmegaConf

    from mosab import guard, io, removed, runinfo
    from mosab.errors import MosabError, Stopped
    from mosab.run_folder import FAILED_FILE

    if not args:
        return _fail("usage: mosab resume <run_dir> [train.total_steps=N]")
    run_dir, overrides = Path(args[0]), args[1:]
    bad = [o for o in overrides if o.partition("=")[0] not in RESUME_KEYS or "=" not in o]
    if bad:
        return _fail(f"mosab resume can change only {', '.join(k + '=...' for k in RESUME_KEYS)}; "
                     f"got {', '.join(bad)} (start a new run folder to change anything else)")
    cfg_file = run_dir / ".hydra" / "config.yaml"
    if not cfg_file.is_file():
        return _fail(f"{str(run_dir)!r} is not a run folder (no .hydra/config.yaml)")
    cfg = OmegaConf.load(cfg_file)
    if cfg.get("command") != "train":
        return _fail(f"{str(run_dir)!r} is a `{cfg.get('command')}` run; only training runs resume")
    try:
        cfg = OmegaConf.merge(removed.saved_config(cfg, f"run folder {str(run_dir)!r}"),
                              OmegaConf.from_dotlist(overrides))
        guard.check_types(cfg)  # as when a job starts
    except MosabError as err:
        return _fail(str(err))
    if overrides:  # the recorded config is the run's: later resumes and reports see the new budget
        io.atomic_write(cfg_file, lambda p: OmegaConf.save(cfg, p))
    info = runinfo.run_info(int(cfg.seed), {"command": "resume", "run_dir": str(run_dir), "overrides": overrides})
    io.write_json(run_dir / f"resume-{info['start_time'].replace(':', '')}.json", info)
    from mosab.study import run_arm

    try:
        run_arm(cfg, run_dir)  # the rest of the training, then the arm's evaluation
    except (MosabError, Stopped) as err:
        return _fail(str(err), err.exit_code, "stopped" if isinstance(err, Stopped) else "error")
    (run_dir / FAILED_FILE).unlink(missing_ok=True)  # a failed sweep job, now complete
    return 0


def print_components() -> None:
    from mosab import registry

    for kind, entries in registry.entries().items():
        print(kind)
        if not entries:
            print("  (none registered yet)")
        width = max((len(e.name) for e in entries), default=0)
        for e in entries:
            print(f"  {e.name:<{width}}  {e.doc}")


if __name__ == "__main__":
    sys.exit(main())
