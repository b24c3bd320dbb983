"""What `import mosab` gives (the gymnasium env id, nothing heavy) and the
package's layering: components and reports never import the trainer, and no
module imports one that imports it back."""
from __future__ import annotations

import ast
import importlib.metadata
import os
import subprocess
import sys
from pathlib import Path

from conftest import REPO


def _python(code: str) -> str:
    """Run ``code`` in a fresh interpreter (nothing imported yet); returns stdout."""
    res = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    return res.stdout


def test_import_mosab_registers_the_gym_env_without_torch():
    out = _python("import sys, mosab, gymnasium as gym\n"
                  "assert 'mosab/MultiObjectSearch-v0' in gym.registry\n"
                  "print(sorted(m for m in ('torch', 'numba', 'mosab.task') if m in sys.modules))\n"
                  "env = gym.make('mosab/MultiObjectSearch-v0')\n"
                  "print(type(env.unwrapped).__name__)")
    assert out.split("\n")[:2] == ["[]", "MultiObjectSearchGym"]


def test_gym_make_with_the_module_prefix_needs_no_import():
    out = _python("import sys, warnings, gymnasium as gym\n"
                  "assert 'mosab' not in sys.modules\n"
                  "warnings.filterwarnings('error', '.*Overriding environment')  # registered twice\n"
                  "env = gym.make('mosab:mosab/MultiObjectSearch-v0')\n"
                  "import mosab.task, mosab.task.gym_env\n"
                  "obs, info = env.reset(seed=0)\n"
                  "print(type(env.unwrapped).__name__, sorted(obs))")
    assert out.strip() == "MultiObjectSearchGym ['coarse_map', 'fine_map', 'state']"


def test_numba_runs_on_the_threading_layer_mosab_chose_and_a_users_choice_wins():
    """TBB where its library loads (cheap launches, no spinning against torch), else the
    work queue; never OpenMP unless asked for."""
    code = ("import mosab, numpy as np, numba\n"
            "@numba.njit(parallel=True)\n"
            "def k(a):\n"
            "    for i in numba.prange(a.shape[0]):\n"
            "        a[i] += 1.0\n"
            "k(np.zeros(4))\n"
            "print(mosab.NUMBA_THREADING_LAYER, numba.threading_layer())")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_THREADING_LAYER"}
    try:  # the wheel brings the library: then TBB it is
        importlib.metadata.version("tbb")
        default = "tbb"
    except importlib.metadata.PackageNotFoundError:
        default = None
    cases = [(None, default), ("workqueue", "workqueue")] + ([("tbb", "tbb")] if default else [])
    for forced, expected in cases:
        run_env = env if forced is None else {**env, "NUMBA_THREADING_LAYER": forced}
        res = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=300,
                             env={**run_env, "NUMBA_NUM_THREADS": "2"})
        assert res.returncode == 0, res.stderr[-3000:]
        chosen, running = res.stdout.split()
        assert chosen == running and chosen in ("tbb", "workqueue")
        assert expected is None or chosen == expected


def test_components_evaluation_and_reports_do_not_import_the_trainer():
    out = _python("import sys\n"
                  "import mosab.report.plots, mosab.report.build, mosab.report.callback\n"
                  "print(sorted(m for m in sys.modules if m.startswith(('mosab.train', 'mosab.study'))))\n"
                  "import mosab.agents.learned, mosab.eval.evaluate\n"
                  "print('mosab.train.ppo' in sys.modules)")
    assert out.split("\n")[:2] == ["[]", "False"]


#: package -> modules it must never import, not even lazily inside a function
FORBIDDEN = {"sim": ("mosab.agents", "mosab.train", "mosab.study", "mosab.eval", "torch"),
             "mapping": ("mosab.agents", "mosab.train", "mosab.study", "mosab.eval", "torch"),
             "task": ("mosab.agents", "mosab.train", "mosab.study"),
             "agents": ("mosab.train", "mosab.study"),
             "eval": ("mosab.train", "mosab.study"),
             "pretrain": ("mosab.train", "mosab.study", "mosab.eval"),
             "report": ("mosab.train", "mosab.study", "mosab.agents", "mosab.eval", "torch")}


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}  # `from mosab import study`
    return out


def test_layering_holds_for_lazy_imports_too():
    bad = []
    for package, forbidden in FORBIDDEN.items():
        for path in sorted((REPO / "mosab" / package).rglob("*.py")):
            bad += [f"{path.relative_to(REPO)} imports {m}" for m in sorted(_imports(path))
                    if any(m == f or m.startswith(f + ".") for f in forbidden)]
    assert not bad, bad


def _module_graph() -> dict[str, set[str]]:
    """mosab module -> the mosab modules it imports anywhere (lazy imports in functions too)."""
    paths = {".".join(p.relative_to(REPO).with_suffix("").parts).removesuffix(".__init__"): p
             for p in (REPO / "mosab").rglob("*.py")}

    def owner(name: str) -> str:  # `from mosab.x import f` imports mosab.x; `from mosab import io`, mosab.io
        while name and name not in paths:
            name = name.rpartition(".")[0]
        return name

    return {m: {owner(n) for n in _imports(p)} - {"", m} for m, p in paths.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle (its modules, the first repeated at the end), or None."""
    done, path = set(), []

    def visit(m: str) -> list[str] | None:
        if m in path:
            return path[path.index(m):] + [m]
        if m in done:
            return None
        path.append(m)
        found = next((c for c in map(visit, sorted(graph.get(m, ()))) if c), None)
        path.pop()
        done.add(m)
        return found

    return next((c for c in map(visit, sorted(graph)) if c), None)


def test_the_cycle_check_finds_a_cycle_and_passes_a_tree():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_no_import_cycle_among_mosab_modules_not_even_through_lazy_imports():
    graph = _module_graph()
    assert "mosab.agents.checkpoint_io" in graph["mosab.export"]  # imported inside a function: seen too
    assert _cycle(graph) is None, " -> ".join(_cycle(graph))


def test_every_mosab_module_imports():
    out = _python("import importlib, pkgutil, mosab\n"
                  "names = [m.name for m in pkgutil.walk_packages(mosab.__path__, 'mosab.')]\n"
                  "for name in names:\n"
                  "    importlib.import_module(name)\n"
                  "print(len(names))")
    assert int(out) == len(_module_graph()) - 1  # all but mosab itself
