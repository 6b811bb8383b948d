"""Reliability, classes 4 and 5: caps on runaway work, and one-line errors (exit 1 or 2) instead of
tracebacks and spam."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from twin.cli import main
from twin.plant.parameters import ParameterError, check_workers, max_workers, require_finite
from twin.plant import record

ROOT = Path(__file__).resolve().parents[1]
HARMONIC = '[excitation]\ntype = "harmonic"\nfrequency_hz = 3.0\n'
# A stiff spring on a coarse explicit step: MuJoCo's accelerations become NaN at t = 0.02 s, and it warns
# (mjWARN_BADQACC) and resets the state; a large divergence limit leaves the warning as the only sign (no end stops:
# their explicit force would refuse the step first).
WARNS = ('duration_s = 2.0\n[tmd]\nspring_stiffness = 1e12\nend_stops = false\n[simulation]\ntimestep = 0.01\ncontrol_period = 0.01\n'
         'integrator = "Euler"\ndivergence_limit = 1000.0\n' + HARMONIC)


def _err(capsys) -> list[str]:
    return capsys.readouterr().err.strip().splitlines()


def _write(path: Path, text: str) -> str:
    path.write_text(text)
    return str(path)


# ---------------------------------------------------------------------------------------------
# Class 4: caps
# ---------------------------------------------------------------------------------------------


def test_the_sweep_grid_total_is_capped_before_any_point_is_validated(tmp_path, capsys):
    sweep = _write(tmp_path / "big.toml", 'kind = "frf"\n[grid]\ndf = [0.1]\n')
    start = time.perf_counter()
    code = main(["sweep", sweep, "--out", str(tmp_path / "out"), "--grid", "damping_gain=0:1:0.001",
                 "--grid", "force_amplitude=1:10000:1"])
    assert code == 2 and time.perf_counter() - start < 5
    (line,) = _err(capsys)
    assert "the grid has 10010000 points" in line and "allowed: at most 10000 points" in line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", ["paper", "validate", "experiment", "frf", "sweep"])
def test_workers_have_one_bound_on_every_command(command, tmp_path, capsys):
    arguments = {"sweep": ["sweep", "robustness", "--quick"], "experiment": ["experiment", "--quick"]}.get(
        command, [command])
    assert main(arguments + ["--workers", "1000", "--out", str(tmp_path / "out")]) == 2
    (line,) = _err(capsys)
    assert f"workers = 1000 is out of range; allowed: integer 1 to {max_workers()}" in line
    assert not (tmp_path / "out").exists()


def test_check_workers():
    assert check_workers(1) == 1 and check_workers(max_workers()) == max_workers()
    # 10**400: an int beyond the floats (found by the fuzz test: an OverflowError, an internal error)
    for bad in (0, -1, 2.5, max_workers() + 1, float("nan"), True, "2", None, 10**400):
        with pytest.raises(ParameterError, match="workers = .* is out of range"):
            check_workers(bad)


def test_a_number_beyond_the_floats_is_out_of_range_with_exit_2(tmp_path, capsys):
    """An integer option too large for a float (--df, --workers of 400 digits) is a one-line error, exit 2."""
    huge = "9" * 400
    for option in ("--df", "--workers"):
        assert main(["frf", option, huge, "--out", str(tmp_path / "out")]) == 2
        (line,) = _err(capsys)
        assert "is out of range" in line or "is not finite" in line
    with pytest.raises(ParameterError, match=r"df = 9+ Hz is out of range; allowed: > 0 Hz"):
        require_finite("df", int(huge), "Hz", minimum=0.0)
    assert not (tmp_path / "out").exists()


def test_the_number_of_steps_of_a_run_is_capped(tmp_path, capsys):
    tiny = _write(tmp_path / "tiny.toml", 'duration_s = 10.0\n[simulation]\ntimestep = 1e-9\n'
                  'control_period = 1e-3\n' + HARMONIC)
    for arguments in (["run", tiny, "--out", str(tmp_path / "out")], ["view", tiny, "--html", str(tmp_path / "v.html")]):
        assert main(arguments) == 2
        (line,) = _err(capsys)
        assert "is 1e+10 steps; allowed: at most 10000000 steps" in line
    fine = _write(tmp_path / "fine.toml", 'duration_s = 1.0\n[simulation]\ntimestep = 1e-7\n'
                  'control_period = 1e-3\n' + HARMONIC)  # 1e7 steps: allowed; a longer --duration is not
    assert main(["run", fine, "--duration", "100", "--out", str(tmp_path / "out")]) == 2
    assert "duration_s = 100 s at simulation.timestep = 1e-07 s is 1e+09 steps" in _err(capsys)[0]  # --duration's
    assert main(["view", fine, "--duration", "100", "--html", str(tmp_path / "v.html")]) == 2
    assert "duration = 100 s" in _err(capsys)[0]
    assert not (tmp_path / "out").exists() and not (tmp_path / "v.html").exists()


def test_the_frf_grid_points_are_capped(tmp_path, capsys):
    assert main(["frf", "--fmin", "2.0", "--fmax", "3.2", "--df", "1e-4", "--out", str(tmp_path / "out")]) == 2
    (line,) = _err(capsys)
    assert "df = 0.0001 Hz gives 12001 grid points from 2 to 3.2 Hz; allowed: at most 10000 points" in line


def test_free_text_is_capped(tmp_path, capsys):
    scenario = _write(tmp_path / "long.toml", f'description = "{"a" * 200_000}"\n' + HARMONIC)
    start = time.perf_counter()
    assert main(["run", scenario, "--out", str(tmp_path / "out")]) == 2
    assert time.perf_counter() - start < 5
    assert _err(capsys) == ["twin run: error: description is 200000 characters long; allowed: at most 1000"]
    sweep = _write(tmp_path / "sweep.toml", f'kind = "frf"\ndescription = "{"a" * 2000}"\n[grid]\ndf = [0.1]\n')
    assert main(["sweep", sweep, "--out", str(tmp_path / "out")]) == 2
    assert "description is 2000 characters long; allowed: at most 1000" in _err(capsys)[0]


# ---------------------------------------------------------------------------------------------
# Class 5: one line, exit 1 or 2
# ---------------------------------------------------------------------------------------------


def test_a_divergence_in_frf_is_one_line_and_exit_1(tmp_path, capsys):
    assert main(["frf", "--force-amplitude", "1e6", "--fmin", "3.0", "--fmax", "3.2", "--df", "0.1",
                 "--workers", "1", "--out", str(tmp_path / "out")]) == 1
    (line,) = _err(capsys)
    assert line.startswith("twin frf: the run diverged at t = ") and line.endswith("; no output written")
    assert not (tmp_path / "out").exists()


def test_a_mujoco_warning_in_view_is_one_line_and_exit_1(tmp_path, capsys):
    scenario = _write(tmp_path / "warns.toml", WARNS)
    assert main(["view", scenario, "--html", str(tmp_path / "v.html")]) == 1
    (line,) = _err(capsys)
    assert line.startswith("twin view: MuJoCo warned at t = 0.020 s: mjWARN_BADQACC x1; the simulation is unstable")
    assert not (tmp_path / "v.html").exists()


def test_a_mujoco_warning_ends_the_run_with_one_line_and_no_log_file(tmp_path):
    """In a subprocess: MuJoCo's default handler prints to stdout and writes MUJOCO_LOG.TXT into the cwd."""
    scenario = _write(tmp_path / "warns.toml", WARNS)
    env = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL="disable")
    done = subprocess.run([sys.executable, "-m", "twin", "run", scenario, "--out", str(tmp_path / "out")],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 1 and done.stdout == ""
    expected = ("twin run: MuJoCo warned at t = 0.020 s: mjWARN_BADQACC x1; the simulation is unstable (reduce the "
                "timestep or check the parameters); no output written")
    assert done.stderr.splitlines() == [expected]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["warns.toml"]  # no MUJOCO_LOG.TXT, no output


def test_the_twin_ends_at_the_first_warning_and_records_it():
    import tomllib

    from twin.engine import simulation
    from twin.studies.run import run_scenario
    from twin.plant.scenarios import parse_scenario

    scenario = parse_scenario(tomllib.loads(WARNS))
    before = simulation._WARNING_COUNT[0]
    with pytest.raises(record.SimulationError, match="MuJoCo warned at t = 0.020 s: mjWARN_BADQACC x1"):
        run_scenario(scenario)
    assert simulation._WARNING_COUNT[0] == before + 1  # one warning: the loop stopped at it
    assert "Nan, Inf or huge value in QACC" in simulation.mujoco_warnings()[-1]


@pytest.mark.parametrize("name, content", [
    ("binary.toml", bytes(range(256)) * 8),
    ("utf16.toml", 'duration_s = 1.0\n'.encode("utf-16")),
    ("deep.toml", ("x = " + "[" * 5000 + "]" * 5000 + "\n").encode()),
])
def test_unreadable_scenario_and_sweep_files_are_one_line(name, content, tmp_path, capsys):
    path = tmp_path / name
    path.write_bytes(content)
    for arguments in (["run", str(path), "--out", str(tmp_path / "out")],
                      ["view", str(path), "--html", str(tmp_path / "v.html")],
                      ["sweep", str(path), "--out", str(tmp_path / "out")]):
        assert main(arguments) == 2
        (line,) = _err(capsys)
        assert str(path.name) in line and ("not UTF-8" in line or "not valid TOML" in line or "nested too deeply" in line)
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


@pytest.mark.parametrize("text, arguments, message", [
    ('kind = "frf"\nbase = 5\n[grid]\ndf = [0.1]\n', [], "base = 5 has the wrong type (int); allowed: a table [base]"),
    ('kind = "frf"\ngrid = 5\n', [], "grid = 5 has the wrong type (int); allowed: a table [grid]"),
    ('kind = "frf"\nquick = 5\n[grid]\ndf = [0.1]\n', ["--quick"], "quick = 5 has the wrong type (int)"),
    ('kind = "frf"\n[quick]\ngrid = 5\n[grid]\ndf = [0.1]\n', ["--quick"], "quick.grid = 5 has the wrong type"),
    ('kind = 5\n[grid]\ndf = [0.1]\n', [], "kind = 5 is unknown"),
    ('kind = "frf"\n[grid]\nfmin = [1e400]\n', [], "fmin = inf Hz is not finite"),
    ('kind = "frf"\n[grid]\ndf = [0.1]\n', ["--grid", "damping_gain=0:1e400:1"], "allowed: finite start, stop and step"),
    ('kind = "frf"\n[grid]\ndf = [0.1]\n', ["--grid", "damping_gain=-1e400:1:1"], "allowed: finite start, stop and step"),
])
def test_wrong_types_and_infinite_bounds_in_a_sweep_are_one_line(text, arguments, message, tmp_path, capsys):
    sweep = _write(tmp_path / "sweep.toml", text)
    assert main(["sweep", sweep, "--out", str(tmp_path / "out")] + arguments) == 2
    (line,) = _err(capsys)
    assert message in line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("key, message", [
    ("remanence_widths = 0.1", "damper.remanence_widths = 0.1 has the wrong type; allowed: a non-empty list of numbers"),
    ('remanence_widths = ["a"]', "damper.remanence_widths[0] = 'a' has the wrong type (str); allowed: a number"),
    ('maximum_current = "2"', "damper.maximum_current = '2' has the wrong type (str); allowed: a number"),
    ("saturation_current = true", "damper.saturation_current = True has the wrong type (bool); allowed: a number"),
])
def test_mr_damper_keys_of_the_wrong_type_are_one_line(key, message, tmp_path, capsys):
    scenario = _write(tmp_path / "mr.toml", f'duration_s = 0.1\n[damper]\nmodel = "mr"\n{key}\n'
                      '[controller]\nname = "C2"\n' + HARMONIC)
    assert main(["run", scenario, "--out", str(tmp_path / "out")]) == 2
    assert _err(capsys) == [f"twin run: error: {message}"]


def test_mr_damper_remanence_widths_as_a_list():
    from twin.plant.scenarios import load_scenario, make_damper

    scenario = load_scenario("c2_mr_damper", {"damper.remanence_widths": [0.02, 0.04]})
    assert make_damper(scenario).parameters.remanence_widths == (0.02, 0.04)


@pytest.mark.parametrize("content", ["", "  \n"])
def test_an_empty_force_history_is_one_line(content, tmp_path, capsys):
    (tmp_path / "f.csv").write_text(content)
    scenario = _write(tmp_path / "fh.toml", 'duration_s = 0.1\n[excitation]\ntype = "force_history"\nfile = "f.csv"\n')
    assert main(["run", scenario, "--out", str(tmp_path / "out")]) == 2
    (line,) = _err(capsys)
    assert line.startswith("twin run: error: excitation.file = ") and "is empty" in line


def test_a_silent_dask_scheduler_is_one_line_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    from twin.studies import sweep
    monkeypatch.setattr(sweep, "CONNECT_TIMEOUT_S", 1.0)
    start = time.perf_counter()
    assert main(["sweep", "robustness", "--quick", "--scheduler", "tcp://127.0.0.1:1", "--out",
                 str(tmp_path / "out")]) == 2
    assert time.perf_counter() - start < 20
    (line,) = _err(capsys)
    assert line.startswith("twin sweep: error: scheduler = 'tcp://127.0.0.1:1' does not answer within 1 s")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("arguments, expected", [
    (["frf", "--df", "x"], "twin frf: error: argument --df: invalid float value: 'x'; see twin frf --help"),
    (["frf", "--bogus", "1"], "twin frf: error: unrecognized arguments: --bogus 1; see twin frf --help"),
    (["run"], "twin run: error: the following arguments are required: scenario; see twin run --help"),
    (["sweep", "robustness"], "twin sweep: error: the following arguments are required: --out; see twin sweep --help"),
    ([], "twin: error: the following arguments are required: command; see twin --help"),
])
def test_argparse_errors_are_one_line(arguments, expected, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(arguments)
    assert exit_.value.code == 2
    assert _err(capsys) == [expected]


def test_an_unexpected_error_is_one_line_unless_twin_debug(monkeypatch, capsys):
    from twin import cli

    def broken(args):
        raise KeyError("boom")

    parser = cli.build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    parser.commands.choices["scenarios"].set_defaults(handler=broken)
    monkeypatch.delenv("TWIN_DEBUG", raising=False)
    assert main(["scenarios"]) == 1
    assert _err(capsys) == ["twin scenarios: internal error: KeyError: 'boom' (run with TWIN_DEBUG=1 for the traceback)"]
    monkeypatch.setenv("TWIN_DEBUG", "1")
    with pytest.raises(KeyError):
        main(["scenarios"])
