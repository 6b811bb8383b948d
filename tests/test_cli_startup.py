"""The command line starts at once: its parsers load no simulator, compiler or plotting library, and each
command's help is the parser's own, whatever has been loaded before it (docs/speed.md, "Start-up of the command
line"). Behaviour only: the start-up times are measured in docs/speed.md, not here."""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from controllers import registry
from twin.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
#: The libraries the command line loads only when a command runs (the engine, its compiler, the figures, the
#: sweeps' cluster, the environment, the viewer).
HEAVY = ("mujoco", "numba", "llvmlite", "scipy", "matplotlib", "dask", "distributed", "dm_control", "meshcat")
#: Not needed by an FRF: the sweeps' cluster, the environment, the viewer.
NOT_FOR_AN_FRF = ("dask", "distributed", "dm_control", "meshcat")
COMMANDS = tuple(build_parser().commands.choices)


def _python(code: str, **env) -> subprocess.CompletedProcess:
    environment = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL="disable", **env)
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=environment, capture_output=True, text=True,
                          timeout=600)


def test_the_command_list_and_every_command_s_help_load_no_heavy_library():
    """``twin --help`` and ``twin CMD --help`` for every command, in one fresh interpreter: none of the heavy
    libraries is imported, and each help ends with exit code 0."""
    code = f"""
import contextlib, io, json, sys
from twin.cli import main
codes = []
for argv in [["--help"]] + [[command, "--help"] for command in {list(COMMANDS)!r}]:
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            main(argv)
        except SystemExit as stop:
            codes.append(stop.code)
print(json.dumps({{"codes": codes, "loaded": [m for m in {list(HEAVY)!r} if m in sys.modules]}}))
"""
    result = _python(code)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["codes"] == [0] * (len(COMMANDS) + 1)
    assert report["loaded"] == []


def test_listing_the_laws_compiles_no_kernel():
    """The registry gives every law's name, parameters and help from controllers.builtin_laws; a law's module
    (and numba) is imported when the law is designed."""
    code = f"""
import json, sys
from controllers import registry
from twin.studies.laws import laws_text, parameter_help
laws = registry.names()
text = laws_text() + parameter_help("c_high")
before = [m for m in {list(HEAVY)!r} if m in sys.modules]
from twin.plant.laws import design_context
from twin.plant.parameters import BRIDGE_PRESETS, default_tmd
bridge = BRIDGE_PRESETS["nominal"]
controller = registry.get("skyhook").build(design_context(default_tmd(bridge), bridge))
print(json.dumps({{"laws": laws, "before": before, "after": "numba" in sys.modules,
                   "controller": type(controller).__module__}}))
"""
    result = _python(code)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["laws"] == list(registry.names())  # the same laws in the same order as with every module loaded
    assert report["before"] == []
    assert report["after"] and report["controller"] == "controllers.skyhook"


@pytest.mark.parametrize("command", (None,) + COMMANDS)
def test_every_command_s_help_is_the_parser_s_own_with_every_module_loaded(command, monkeypatch):
    """``twin [CMD] --help`` from a fresh interpreter (the light path) is the help the same parser formats here,
    after every study and every law's module is imported (as the command line used to load them): the lazy
    loading changes no option, default, choice or help text."""
    for module in ("twin.studies.run", "twin.studies.sweep", "twin.studies.experiment", "twin.studies.design",
                   "twin.studies.compare", "twin.studies.viewing", "twin.studies.frf", "twin.studies.paper",
                   "twin.studies.validation", "controllers.passive", "controllers.semi_active",
                   "controllers.groundhook", "controllers.skyhook", "controllers.clipped_optimal"):
        importlib.import_module(module)
    monkeypatch.setenv("COLUMNS", "100")  # argparse wraps to the terminal's width
    parser = build_parser()
    expected = (parser if command is None else parser.commands.choices[command]).format_help()
    argv = ["--help"] if command is None else [command, "--help"]
    result = _python(f"import sys; from twin.cli import main; sys.exit(main({argv!r}))", COLUMNS="100")
    assert result.returncode == 0, result.stderr
    assert result.stdout == expected


def test_an_frf_loads_neither_the_cluster_nor_the_environment_nor_the_viewer(tmp_path):
    """``twin frf`` (a short passive FRF on the modal plant) runs without dask, dm_control or meshcat."""
    out = tmp_path / "frf"
    report = _frf_in_a_process(["--plant", "modal", "--fmin", "3.0", "--fmax", "3.1", "--df", "0.05", "--workers", "1",
                                "--out", str(out)], NOT_FOR_AN_FRF)
    assert report["code"] == 0 and (out / "frf.csv").is_file()
    assert report["loaded"] == []


def _frf_in_a_process(options, modules) -> dict:
    """Runs ``twin frf`` with ``options`` through twin.cli.main in a fresh Python; returns its exit code and which
    of ``modules`` it loaded."""
    code = f"""
import contextlib, io, json, sys
from twin.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    code = main({["frf", *options]!r})
print(json.dumps({{"code": code, "loaded": [m for m in {list(modules)!r} if m in sys.modules]}}))
"""
    result = _python(code)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_an_unknown_law_is_still_one_line_and_nothing_on_disk(capsys, tmp_path):
    """An unknown law is refused in one line naming the registered laws, exit code 2, no output folder."""
    assert main(["frf", "--controller", "no_such_law", "--out", str(tmp_path / "frf")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "controller = 'no_such_law' is unknown; allowed: none, passive" in err
    assert not (tmp_path / "frf").exists()


def test_the_default_frf_loads_no_signal_processing_statistics_or_semi_active_law(tmp_path):
    """The README's main job, ``twin frf`` (the passive TMD's exact FRF), loads neither scipy.signal nor scipy.stats
    (the records' fits load them where they compute) nor the semi-active laws (the predicted starts load them), nor
    what an FRF never needs: they cost about half a second of its start (docs/speed.md)."""
    out = tmp_path / "frf"
    modules = ("scipy.signal", "scipy.stats", "controllers.semi_active") + tuple(NOT_FOR_AN_FRF)
    report = _frf_in_a_process(["--out", str(out)], modules)
    assert report["code"] == 0 and (out / "frf.csv").is_file()
    assert report["loaded"] == []
