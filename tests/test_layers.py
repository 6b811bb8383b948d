"""The package's layers (README "Layout"): imports point one way, with no circle, and at module top.

The contracts live in pyproject.toml ([tool.importlinter]) and are checked with import-linter, which counts
every import of a module, at its top or inside a function, directly or through other modules.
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
# `import twin` loads its Python API (twin.api) on first use of one of its names (PEP 562).
LAZY_IN = {"twin/__init__.py": ("twin.api",), "twin/env/__init__.py": ("twin.env",), "twin/env/direct.py": ("twin.engine", "twin.plant", "mujoco")}


def test_imports_point_down_the_layers_with_no_circle():
    lint = Path(sys.executable).with_name("lint-imports")
    result = subprocess.run([str(lint), "--config", str(ROOT / "pyproject.toml"), "--no-cache"], cwd=ROOT,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "2 kept, 0 broken" in result.stdout


def _function_imports(path: Path):
    tree = ast.parse(path.read_text())
    for function in (n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))):
        for node in ast.walk(function):
            if isinstance(node, ast.ImportFrom) and node.level == 0:
                yield node.lineno, node.module
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    yield node.lineno, alias.name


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
