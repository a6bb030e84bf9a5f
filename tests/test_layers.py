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
PROGRAM_PACKAGES = ("train.cli", "train.fit", "train.reports")
"""Where the programs of ``train`` live: a module of these with a ``main`` is an entry point."""
DISPATCHERS = {"train.cli", "train.cli.__main__"}
"""``brake``: it runs the commands (by name, when one runs), and nothing imports them."""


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
            if d.split(".")[0] not in ALLOWED[pkg]:
                bad.append(f"{mod} imports {d}")
    assert bad == []


def _run_isolated(code: str) -> str:
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_brake_env_imports_no_sb3_nor_torch():
    mods = sorted(m for m in _modules() if m.split(".")[0] == "brake_env")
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
    assert "baselines.fastpath" in g["train.lives"] or "baselines.lifetime" in g["train.lives"]
    assert "brake_env.render" in g["brake_env.env"]  # imported inside render()


def _programs() -> list[str]:
    """Modules of the kit's programs: the console scripts and the ``python -m`` modules with a ``main``."""
    scripts = {f"{m}:{f}" for m, f in _scripts().values()}
    runnable = {f"{m}:main" for m, p in _modules().items() if 'if __name__ == "__main__":' in p.read_text()}
    commands = {f"{m}:main" for m in _entry_points()}
    return sorted(scripts | runnable | commands)


def _scripts() -> dict[str, tuple[str, str]]:
    """The console scripts of pyproject.toml: name -> (module, function)."""
    text = (ROOT / "pyproject.toml").read_text().split("[project.scripts]")[1].split("\n[")[0]
    pairs = [line.split("=") for line in text.splitlines() if "=" in line and not line.startswith("#")]
    return {k.strip(): tuple(v.strip().strip('"').split(":")) for k, v in pairs}


def test_every_program_applies_the_thread_settings_first():
    # brake_env sets nothing at import (above); each program's main sets OMP_WAIT_POLICY before its work
    progs = _programs()
    assert {"train.cli:main", "train.cli.train:main", "baselines.calibrate:main", "train.cli.fuzz:main",
            "train.fit.sensors:main"} <= set(progs)  # fmt: skip
    code = (
        "import contextlib, importlib, io, os, warnings\n"
        "warnings.simplefilter('ignore', DeprecationWarning)\n"
        f"for p in {progs!r}:\n"
        "    m, f = p.split(':')\n"
        "    os.environ.pop('OMP_WAIT_POLICY', None)\n"
        "    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()), "
        "contextlib.suppress(SystemExit):\n"
        "        getattr(importlib.import_module(m), f)(['--help'])\n"
        "    print(p, os.environ.get('OMP_WAIT_POLICY'))\n"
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


# ---- train/ by role: the programs import the library, never one another -------------------------


def _entry_points() -> set[str]:
    """The modules of ``train`` that define a program's ``main``: the commands of ``brake``
    (``train.cli.*``), the fits (``train.fit.*``) and the reports (``train.reports.*``)."""
    out = set()
    for m, p in _modules().items():
        if not m.startswith(PROGRAM_PACKAGES) or m in DISPATCHERS:
            continue
        if _defines_main(p):
            out.add(m)
    return out


def _defines_main(path: Path) -> bool:
    return any(isinstance(n, ast.FunctionDef) and n.name == "main" for n in ast.parse(path.read_text()).body)


def test_the_programs_live_in_the_program_packages():
    # a module of the library with a main would be a program the layout hides
    mods = _modules()
    library = [m for m in mods if m.startswith("train") and not m.startswith(PROGRAM_PACKAGES)]
    with_main = [m for m in library if _defines_main(mods[m])]
    assert with_main == []
    assert {"train.cli.train", "train.cli.life", "train.fit.sensors", "train.reports.quality"} <= _entry_points()


def test_no_program_is_imported_by_the_library_or_by_another_program():
    progs = _entry_points()
    bad = []
    for mod, deps in _graph().items():
        if not mod.startswith("train") or mod in DISPATCHERS:
            continue
        for d in deps:
            if d.startswith(PROGRAM_PACKAGES) and d not in ("train.cli", "train.fit", "train.reports"):
                if mod not in progs or d in progs:  # the library imports no program; a program no other one
                    bad.append(f"{mod} imports {d}")
    assert bad == []


def test_the_library_imports_nothing_of_the_program_packages():
    library = [m for m in _graph() if m.startswith("train") and not m.startswith(PROGRAM_PACKAGES)]
    g = _graph()
    assert [f"{m} imports {d}" for m in library for d in g[m] if d.startswith(PROGRAM_PACKAGES)] == []


def test_the_library_is_importable_without_any_program():
    library = sorted(m for m in _modules() if m.startswith("train") and not m.startswith(PROGRAM_PACKAGES))
    assert {"train.training", "train.evaluation", "train.lives", "train.montecarlo", "train.protocol"} <= set(library)
    code = (
        "import importlib, sys\n"
        f"for m in {library!r}:\n"
        "    importlib.import_module(m)\n"
        "print(sorted(n for n in sys.modules if n.startswith(('train.cli', 'train.fit', 'train.reports'))))"
    )
    assert _run_isolated(code) == "[]"


def _brake(*args: str, **kw) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    return subprocess.run([sys.executable, *args], env=env, cwd=ROOT, capture_output=True, text=True, timeout=300, **kw)


def _commands(table=None, prefix=()) -> list[tuple[str, ...]]:
    from train.cli import COMMANDS

    out = []
    for name, cmd in (COMMANDS if table is None else table).items():
        out += _commands(cmd, (*prefix, name)) if isinstance(cmd, dict) else [(*prefix, name)]
    return out


def test_brake_help_lists_every_command():
    p = _brake("-m", "train.cli", "--help")
    assert p.returncode == 0, p.stderr
    listed = {
        tuple(line.split()[:1])
        for line in p.stdout.splitlines()
        if line.startswith("  ") and not line.startswith("    ")
    }
    subs = {line.split()[0] for line in p.stdout.splitlines() if line.startswith("    ")}
    for cmd in _commands():
        assert (cmd[0],) in listed and (len(cmd) == 1 or cmd[1] in subs), cmd
    wanted = {"train", "eval", "life", "benchmark", "faults", "sweep", "speed", "render", "fuzz", "fit", "report"}
    assert wanted <= {c[0] for c in _commands()}
    assert {("fit", "sensors"), ("fit", "calibrate"), ("fit", "task"), ("fit", "convergence")} <= set(_commands())
    # no command and an unknown one: usage on stderr, exit code 2
    assert _brake("-m", "train.cli").returncode == 2
    bad = _brake("-m", "train.cli", "trian")
    assert bad.returncode == 2 and bad.stderr.strip().splitlines() == [
        "brake: error: unknown command 'trian' (choose from train, eval, life, benchmark, faults, sweep, speed, "
        "render, dataset, fuzz, fit, report)"
    ]


def test_every_command_has_its_help():
    from train.cli import COMMANDS

    code = (
        "import contextlib, io, sys\n"
        "from train.cli import main\n"
        f"for cmd in {_commands() + [('life', 'one'), ('life', 'monte-carlo')]!r}:\n"
        "    out = io.StringIO()\n"
        "    with contextlib.redirect_stdout(out), contextlib.suppress(SystemExit) as s:\n"
        "        code = main([*cmd, '--help'])\n"
        "    print(' '.join(cmd), out.getvalue().startswith('usage: '), 'error' not in out.getvalue()[:200])\n"
    )
    got = _run_isolated(code).splitlines()
    assert got == [f"{' '.join(c)} True True" for c in _commands() + [("life", "one"), ("life", "monte-carlo")]]
    assert "life" in COMMANDS


def test_a_command_names_itself_as_a_brake_command():
    p = _brake("-m", "train.cli", "eval", "--episodes", "0")
    assert p.returncode == 2 and p.stderr.startswith("brake eval: error: ")
    p = _brake("-m", "train.cli", "fit", "sensors", "--help")
    assert p.returncode == 0 and p.stdout.startswith("usage: brake fit sensors ")


def test_brake_is_the_one_program_and_the_old_modules_are_gone():
    # 0.5.0 removed the brake-* programs and the old module paths (CHANGELOG.md says where each went)
    assert _scripts() == {"brake": ("train.cli", "main")}
    import importlib.util

    for old in ("train.lifetime", "train.evaluate", "train.train_agent", "train.quality", "train._moved",
                "train.cli.aliases", "brake_env.sb3_vec"):  # fmt: skip
        assert importlib.util.find_spec(old) is None, old


def test_the_modes_of_brake_life_take_their_own_options():
    new = _brake("-m", "train.cli", "life", "monte-carlo", "1", "--profile", "faulty")
    assert new.returncode == 2 and "unrecognized arguments: --profile faulty" in new.stderr
    one = _brake("-m", "train.cli", "life", "one", "--resume")
    assert one.returncode == 2 and "unrecognized arguments: --resume" in one.stderr
    mode = _brake("-m", "train.cli", "life", "--seed", "3")
    assert mode.returncode == 2 and "choose a mode, one or monte-carlo" in mode.stderr
