"""The packages form layers that only point down, with no import cycles (all imports, also those
inside functions): brake_env (physics and env) <- baselines, monitor <- train (command line)."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("brake_env", "baselines", "monitor", "train")
ALLOWED = {
    "brake_env": {"brake_env"},
    "baselines": {"brake_env", "baselines"},
    "monitor": {"brake_env", "monitor"},
    "train": set(PACKAGES),
}
DEPRECATED_ALIASES = {"brake_env.sb3_vec": "train.sb3_vec"}
"""Modules kept for one release that re-export a module moved up a layer (they warn on import)."""


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The kit's modules that ``name`` imports anywhere in its source."""
    is_pkg = path.name == "__init__.py"
    base = name if is_pkg else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = base.split(".")[: len(base.split(".")) - (node.level - 1)]
                mod = ".".join([*anchor, *([node.module] if node.module else [])])
            else:
                mod = node.module or ""
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in known else mod for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name:
                out.add(t)
    return out


def _graph():
    mods = _modules()
    return {m: _imports(m, p, set(mods)) for m, p in mods.items()}


def test_layers_only_point_down():
    bad = []
    for mod, deps in _graph().items():
        pkg = mod.split(".")[0]
        for d in deps:
            if d.split(".")[0] not in ALLOWED[pkg] and DEPRECATED_ALIASES.get(mod) != d:
                bad.append(f"{mod} imports {d}")
    assert bad == []


def test_nothing_imports_a_deprecated_alias():
    # an alias may point up a layer only because nothing of the kit imports it
    users = [f"{m} imports {d}" for m, deps in _graph().items() for d in deps if d in DEPRECATED_ALIASES]
    assert users == []


def _run_isolated(code: str) -> str:
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_brake_env_imports_no_sb3_nor_torch():
    mods = sorted(m for m in _modules() if m.split(".")[0] == "brake_env" and m not in DEPRECATED_ALIASES)
    assert "brake_env.vector" in mods and "brake_env.env" in mods
    code = (
        "import importlib, sys\n"
        f"for m in {mods!r}:\n"
        "    importlib.import_module(m)\n"
        "print(sorted({n.split('.')[0] for n in sys.modules} & {'stable_baselines3', 'sb3_contrib', 'torch'}))"
    )
    assert _run_isolated(code) == "[]"


def test_importing_brake_env_sets_no_thread_settings():
    # importing the physics package changes nothing process-wide: OMP_WAIT_POLICY stays unset
    code = "import os, brake_env, brake_env.vector; print(os.environ.get('OMP_WAIT_POLICY'))"
    assert _run_isolated(code) == "None"


def test_the_deprecated_sb3_alias_warns_and_re_exports():
    code = (
        "import warnings\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    warnings.simplefilter('always')\n"
        "    from brake_env.sb3_vec import BrakeSB3VecEnv\n"
        "import train.sb3_vec\n"
        "print(BrakeSB3VecEnv is train.sb3_vec.BrakeSB3VecEnv, [x.category.__name__ for x in w])"
    )
    assert _run_isolated(code) == "True ['DeprecationWarning']"


def test_no_import_cycles():
    graph = _graph()
    # a package's __init__ re-exporting its own modules is not a cycle of the layering
    edges = {m: {d for d in deps if not (m == d.rpartition(".")[0] and m in PACKAGES)} for m, deps in graph.items()}
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(edges.get(m, ())):
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d) :] + [d])
            elif d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m)
    assert cycles == []


def test_the_walker_sees_function_level_imports():
    g = _graph()
    assert "baselines.fastpath" in g["train.lifetime"] or "baselines.lifetime" in g["train.lifetime"]
    assert "brake_env.render" in g["brake_env.env"]  # imported inside render()


def _programs() -> list[str]:
    """Modules of the kit's programs: the console scripts and the ``python -m`` modules with a ``main``."""
    text = (ROOT / "pyproject.toml").read_text().split("[project.scripts]")[1].split("\n[")[0]
    scripts = {line.split("=")[1].strip().strip('"').split(":")[0] for line in text.splitlines() if "=" in line}
    runnable = {m for m, p in _modules().items() if 'if __name__ == "__main__":' in p.read_text()}
    return sorted(scripts | runnable)


def test_every_program_applies_the_thread_settings_first():
    # brake_env sets nothing at import (above); each program's main sets OMP_WAIT_POLICY before its work
    progs = _programs()
    assert {"train.train_agent", "baselines.calibrate", "train.fuzz", "train.sensor_fit"} <= set(progs)
    code = (
        "import contextlib, importlib, io, os\n"
        f"for m in {progs!r}:\n"
        "    os.environ.pop('OMP_WAIT_POLICY', None)\n"
        "    with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
        "        importlib.import_module(m).main(['--help'])\n"
        "    print(m, os.environ.get('OMP_WAIT_POLICY'))\n"
    )
    got = dict(line.split() for line in _run_isolated(code).splitlines())
    assert got == dict.fromkeys(progs, "PASSIVE")


def test_a_ray_task_applies_the_thread_settings():
    # a Ray worker on another node does not inherit the program's environment
    code = (
        "import os\nfrom train.backends import _run_chunk\n"
        "print(_run_chunk(str, [1]), os.environ.get('OMP_WAIT_POLICY'))"
    )
    assert _run_isolated(code) == "['1'] PASSIVE"
