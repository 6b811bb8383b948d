"""The package's layers (docs/layout.md): imports point one way, with no circle, and at module top.

The contracts live in pyproject.toml ([tool.importlinter]) and are checked with import-linter, which counts
every import of a module, at its top or inside a function, directly or through other modules: the deliberate
lazy imports below (LAZY, LAZY_IN) are allowed inside functions and still checked for their direction there.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Loaded inside the functions that use them: optional or heavy for a command that does not draw or serve
# (matplotlib and the modules that wrap it, scipy.signal; meshcat and its msgpack; dask; dm_control; imageio;
# pandas, for the Python API's tables).
LAZY = ("matplotlib", "twin.outputs.plots", "scipy.signal", "meshcat", "umsgpack", "distributed", "dm_control",
        "imageio", "imageio_ffmpeg", "PIL", "pandas")
# twin.env loads the engine (mujoco, scipy) and its dm_control modules on first use: `import twin.env` stays
# under 1.5 s for a reinforcement-learning user who only asks for the specs (tests/test_env_control.py).
# The command line loads only its parsers' light modules: each command's handler in twin/cli.py imports its study
# (and the engine) when it runs (test_the_command_line_imports_a_study_only_in_its_handler); the output helpers
# import mujoco and scipy only for their versions, the design its optimiser and engines only where it computes;
# `import controllers` compiles no kernel (its controllers load on first use).
# `import twin` loads its Python API (twin.api) on first use of one of its names (PEP 562).
LAZY_IN = {"twin/__init__.py": ("twin.api",), "twin/env/__init__.py": ("twin.env",), "twin/env/direct.py": ("twin.engine", "twin.plant", "mujoco"),
           "twin/cli.py": ("twin.studies", "twin.engine", "twin.api"),
           "twin/outputs/files.py": ("mujoco", "scipy"),
           "twin/studies/design.py": ("twin.engine", "scipy.optimize", "scipy.linalg"),
           # the predicted start loads the laws C1-C3 compile (their kernels): not for an exact FRF or a run from rest
           "twin/engine/simulation.py": ("twin.plant.steady_start",),
           "twin/engine/modal_plant.py": ("twin.plant.steady_start",),
           "twin/engine/batch.py": ("twin.plant.steady_start",),
           # the records' fits load scipy.stats where they compute (`twin frf` and the other commands start without it)
           "twin/studies/calibrate_bridge.py": ("scipy.stats",),
           "controllers/__init__.py": ("controllers.passive", "controllers.semi_active")}


def test_imports_point_down_the_layers_with_no_circle():
    lint = Path(sys.executable).with_name("lint-imports")
    result = subprocess.run([str(lint), "--config", str(ROOT / "pyproject.toml"), "--no-cache"], cwd=ROOT,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "2 kept, 0 broken" in result.stdout


def _function_imports(path: Path, with_function: bool = False):
    tree = ast.parse(path.read_text())
    for function in (n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))):
        for node in ast.walk(function):
            if isinstance(node, ast.ImportFrom) and node.level == 0:
                modules = [node.module]
            elif isinstance(node, ast.ImportFrom):  # from . import x: relative, not lazy-listed
                modules = [f".{node.module or ''}"]
            elif isinstance(node, ast.Import):
                modules = [alias.name for alias in node.names]
            else:
                continue
            for module in modules:
                yield (node.lineno, module, function.name) if with_function else (node.lineno, module)


def test_imports_are_at_module_top_except_the_optional_heavy_ones():
    inside = [f"{path.relative_to(ROOT)}:{line}: {module}"
              for package in ("twin", "controllers") for path in sorted((ROOT / package).rglob("*.py"))
              for line, module in _function_imports(path)
              if not any(module == lazy or module.startswith(lazy + ".")
                         for lazy in LAZY + LAZY_IN.get(str(path.relative_to(ROOT)), ()))]
    assert not inside, "imports inside functions:\n" + "\n".join(inside)


def test_controllers_see_measurements_not_the_simulator():
    for path in sorted((ROOT / "controllers").rglob("*.py")):
        modules = {n.module for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.ImportFrom)} | {
            a.name for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.Import) for a in n.names}
        assert not {m for m in modules if m and (m.split(".")[0] in ("mujoco", "twin"))}, path


def _handlers(tree: ast.Module) -> set[str]:
    """The names given as ``handler=NAME`` (set_defaults) in a module."""
    return {k.value.id for n in ast.walk(tree) if isinstance(n, ast.Call) for k in n.keywords
            if k.arg == "handler" and isinstance(k.value, ast.Name)}


def test_the_command_line_imports_a_study_only_in_its_handler():
    """twin/cli.py's lazy imports sit in the functions that run a command (a parser's handler, or main after the
    parsing), and point down the layers: to the Python API, the studies and the engine, never to the command line or
    twin.env."""
    path = ROOT / "twin" / "cli.py"
    handlers = _handlers(ast.parse(path.read_text()))
    assert {"_frf", "_run", "_sweep", "_view", "_design"} <= handlers
    lazy = list(_function_imports(path, with_function=True))
    assert lazy, "the command line's handlers import their studies when they run"
    for line, module, function in lazy:
        assert function in handlers | {"main"}, f"twin/cli.py:{line}: {module} imported in {function}()"
        assert module.split(".")[:2] in (["twin", "api"], ["twin", "studies"], ["twin", "engine"]), \
            f"twin/cli.py:{line}: {module}"
