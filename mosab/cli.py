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
    "eval": ("mosab.eval.evaluate:run", "evaluate an agent (`agent=sgolam|oracle|random` or `checkpoint=<run>`) on fixed episodes"),
    "bench": ("mosab.bench:run", "measure speed; `mosab bench world` ends with one JSON line"),
    "show": ("mosab.show:run", "draw pictures: `mosab show scene` (one scene), `mosab show world` (the world tour)"),
    "list": (None, "list the registered components of every kind"),
}
#: commands whose first bare word is a target, e.g. `mosab bench world`
TAKES_WHAT = ("bench", "show")

USAGE = "usage: mosab <command> [what] [key=value ...] [+ablation=<name>] [-m]\n\ncommands:\n" + "\n".join(
    f"  {name:<8}{text}" for name, (_, text) in COMMANDS.items())


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help", "help"):
        print(USAGE)
        return 0
    command = args.pop(0)
    if command not in COMMANDS:
        return _fail(f"unknown command {command!r}; commands: {', '.join(COMMANDS)}")
    if command == "list":
        print_components()
        return 0
    what = None
    if command in TAKES_WHAT and args and "=" not in args[0] and not args[0].startswith("-"):
        what = args.pop(0)
    return run_job(command, what, args)


def run_job(command: str, what: str | None, overrides: list[str]) -> int:
    """Run ``command`` as a Hydra app (single run or ``-m`` multirun)."""
    import hydra

    module, _, func = COMMANDS[command][0].partition(":")
    extra = [f"command={command}"] + ([f"what={what}"] if what else [])

    @hydra.main(config_path="pkg://mosab.conf", config_name="config", version_base="1.3")
    def job(cfg):
        return _run(getattr(importlib.import_module(module), func), cfg)

    argv0 = sys.argv[0]
    sys.argv = [argv0, *overrides, *extra]
    try:
        job()
    finally:
        sys.argv = [argv0]
    return 0


def _run(task, cfg):
    """Shared prologue of every job: guards, run.json, seeding; user errors -> exit 2."""
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    from mosab import io, runinfo
    from mosab.errors import MosabError

    if isinstance(cfg.get("ablation"), (str, int, float)):
        # Hydra turns `+ablation=x` into a plain string key when the ablation group
        # is not on the search path: never run the base config under an ablation's name.
        _fail(f"ablation {cfg.ablation!r} was not applied: the `ablation` config group was not found")
    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    choices = OmegaConf.to_container(hc.runtime.choices)
    io.write_json(run_dir / "run.json", runinfo.run_info(
        int(cfg.seed), {"command": cfg.command, "what": cfg.what, "arm": cfg.arm,
                        "choices": {k: v for k, v in choices.items() if not k.startswith("hydra/")},
                        "overrides": list(hc.overrides.task), "run_dir": str(run_dir)}))
    runinfo.seed_everything(int(cfg.seed))
    try:
        return task(cfg, run_dir)
    except MosabError as err:
        _fail(str(err))


def _fail(message: str) -> int:
    print(f"mosab: error: {message}", file=sys.stderr)
    sys.exit(2)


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
