"""Bad input and interruptions found by a held-out probe of the command line and the Python API: each gets one
line (a ParameterError, exit code 2) or the interruption's one line, and nothing is left on disk.

* TOML nested 100 000 levels deep (a table header, a dotted key, arrays): refused at once, by every reader;
* the step cap and ``outputs.measure_from_s`` are checked against the duration that runs (``--duration``
  applied with the ``--set`` overrides, then validated);
* ``run_scenario``/``write_run`` refuse a bad duration or a wrong type as the command line does;
* the wording: ``sensors.KEY``, an empty ``--html``/``--video``, an ``--out`` under /proc;
* a sweep interrupted in its first seconds prints no traceback of a worker the forkserver was still starting;
* the staging folder a SIGKILL leaves behind is removed by the next write to the same folder.
"""

from __future__ import annotations

import json
import multiprocessing.synchronize
import re
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import psutil
import pytest

from twin.cli import main
from twin.engine import processes
from twin.outputs import files
from twin.plant.parameters import ParameterError, read_bridge_file
from twin.plant.scenarios import load_scenario
from twin.plant.toml_text import MAX_NESTING, parse_toml
from twin.studies.run import run_scenario, write_run

ROOT = Path(__file__).resolve().parent.parent
ENV = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL="disable")
DEEP = 100_000
AT_ONCE_S = 1.0  # a refusal takes milliseconds; tomllib alone took about 10 s on the 100 000-part header

HARMONIC = '[excitation]\ntype = "harmonic"\nfrequency_hz = 3.0\n'


def _err(capsys) -> list[str]:
    return capsys.readouterr().err.strip().splitlines()


def _deep_documents() -> dict[str, str]:
    return {"table header": "[" + ".".join(["a"] * DEEP) + "]\n",
            "quoted header": "[" + '"a".' * DEEP + "a]\n",
            "dotted key": "a" + ".a" * DEEP + " = 1\n",
            "inline tables": "x = " + "{a = " * DEEP + "1" + "}" * DEEP + "\n",
            "arrays": "x = " + "[" * DEEP + "1" + "]" * DEEP + "\n"}


@pytest.mark.parametrize("kind", list(_deep_documents()))
def test_toml_nested_100000_deep_is_refused_at_once(kind):
    text = _deep_documents()[kind]
    start = time.perf_counter()
    with pytest.raises(tomllib.TOMLDecodeError, match=f"more than {MAX_NESTING}"):
        parse_toml(text)
    assert time.perf_counter() - start < AT_ONCE_S


def test_toml_nesting_up_to_the_limit_and_dots_outside_keys_are_read_as_tomllib_reads_them():
    """The limit counts levels of tables and arrays (the document is level 1); dots in numbers, strings and
    comments are no keys."""
    arrays = "x = " + "[" * (MAX_NESTING - 1) + "1" + "]" * (MAX_NESTING - 1) + "\n"
    assert parse_toml(arrays) == tomllib.loads(arrays)
    with pytest.raises(tomllib.TOMLDecodeError):
        parse_toml("x = [" + arrays[4:])
    header = "[" + ".".join(["a"] * (MAX_NESTING - 1)) + "]\nv = 1\n"
    assert parse_toml(header) == tomllib.loads(header)
    dots = "." * 500
    text = ("frequencies_hz = [" + ", ".join(f"{2 + i / 1000:.3f}" for i in range(5000)) + "]\n"
            f'description = "a{dots}b"\nliteral = \'{dots}\'\n# {dots}\n'
            f'notes = """\n{dots}\n"x"\n"""\nraw = \'\'\'{dots}\'\'\'\n"quoted.key" . b = 1\n')
    assert parse_toml(text) == tomllib.loads(text)


def test_every_reader_refuses_a_deep_toml_with_one_line(tmp_path, capsys):
    deep = tmp_path / "deep.toml"
    deep.write_text(_deep_documents()["table header"])
    for arguments in (["run", str(deep), "--out", str(tmp_path / "o")],  # scenario
                      ["run", "passive_nominal", "--bridge", str(deep), "--out", str(tmp_path / "o")],  # bridge file
                      ["run", "passive_nominal", "--design", str(deep), "--out", str(tmp_path / "o")],  # design file
                      ["frf", "--bridge", str(deep), "--out", str(tmp_path / "o")],
                      ["sweep", str(deep), "--out", str(tmp_path / "o")],  # sweep file
                      ["run", "passive_nominal", "--set", "controller.damping_gain=" + "[" * 5000 + "]" * 5000,
                       "--out", str(tmp_path / "o")]):
        start = time.perf_counter()
        assert main(arguments) == 2
        (line,) = _err(capsys)
        assert "error:" in line and "internal error" not in line, line
        assert time.perf_counter() - start < 5 * AT_ONCE_S
    with pytest.raises(ParameterError, match="not valid TOML"):
        read_bridge_file(deep)
    assert not (tmp_path / "o").exists()


def test_the_step_cap_and_the_window_use_the_duration_that_runs(tmp_path, capsys):
    """passive_nominal's own 60 s at 5 us would be 1.2e7 steps (over the cap); --duration 0.002 is 400."""
    out = tmp_path / "fine"
    assert main(["run", "passive_nominal", "--set", "simulation.timestep=5e-6", "--duration", "0.002",
                 "--set", "outputs.measure_from_s=0", "--set", "outputs.figures=false", "--out", str(out)]) == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["timings"]["simulated_s"] == pytest.approx(0.002)
    assert summary["parameters"]["settings"]["timestep"] == 5e-6
    # a window start beyond the file's duration_s, inside the --duration that runs
    short = tmp_path / "short.toml"
    short.write_text("duration_s = 0.01\n" + HARMONIC)
    out = tmp_path / "window"
    assert main(["run", str(short), "--duration", "0.03", "--set", "outputs.measure_from_s=0.02",
                 "--set", "outputs.figures=false", "--out", str(out)]) == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["measures"]["window_start_s"] == pytest.approx(0.02)
    assert summary["timings"]["simulated_s"] == pytest.approx(0.03)
    assert summary["overrides"]["duration_s"] == 0.03
    # still refused: a window after the end of the --duration, and a --duration over the cap
    assert main(["run", str(short), "--duration", "0.01", "--set", "outputs.measure_from_s=0.02",
                 "--out", str(tmp_path / "no")]) == 2
    assert "outputs.measure_from_s = 0.02 s is out of range" in _err(capsys)[0]
    assert main(["run", "passive_nominal", "--set", "simulation.timestep=5e-6", "--duration", "100",
                 "--set", "outputs.measure_from_s=0", "--out", str(tmp_path / "no")]) == 2
    assert "duration_s = 100 s at simulation.timestep = 5e-06 s is 2e+07 steps" in _err(capsys)[0]
    assert not (tmp_path / "no").exists()


@pytest.mark.parametrize("duration, message", [
    (-1, "duration = -1 s is out of range; allowed: > 0 and <= 100000 s"),
    (0, "duration = 0 s is out of range"),
    (float("nan"), "duration = nan s is not finite"),
    (2e5, "duration = 200000 s is out of range"),
    ("10", r"duration = '10' has the wrong type \(str\); allowed: a number \[s\]"),
    (True, r"duration = True has the wrong type \(bool\)"),
])
def test_the_python_api_refuses_a_bad_duration_as_the_command_line_does(tmp_path, duration, message):
    scenario = load_scenario("free_decay_locked")
    with pytest.raises(ParameterError, match=message):
        run_scenario(scenario, duration)
    with pytest.raises(ParameterError, match=message):
        write_run(scenario, tmp_path / "out", duration)
    assert not list(tmp_path.iterdir())


def test_the_python_api_refuses_wrong_types_with_one_line(tmp_path):
    for bad in ("passive_nominal", None, {"duration_s": 1.0}):
        with pytest.raises(ParameterError, match=r"scenario = .* has the wrong type .*allowed: a Scenario"):
            run_scenario(bad, 0.01)
    scenario = load_scenario("free_decay_locked")
    with pytest.raises(ParameterError, match=r"out = 12 has the wrong type \(int\)"):
        write_run(scenario, 12, 0.01)
    with pytest.raises(ParameterError, match="out = '' is empty"):
        write_run(scenario, "", 0.01)
    with pytest.raises(ParameterError, match=r"overrides = .* has the wrong type \(list\)"):
        load_scenario("free_decay_locked", ["controller.damping_gain=0.7"])
    assert run_scenario(scenario, 0.01).record.time.size == 10  # 10 steps of 1 ms: the API still runs


def test_a_sensor_value_is_named_with_its_section(tmp_path, capsys):
    for key, value, text in (("stroke_range", "0", "sensors.stroke_range = 0 is out of range; allowed: > 0"),
                             ("velocity_estimator", "x", "sensors.velocity_estimator = 'x' is unknown")):
        assert main(["run", "passive_nominal", "--set", f"sensors.{key}={value}", "--out", str(tmp_path / "o")]) == 2
        (line,) = _err(capsys)
        assert line == f"twin run: error: {text}" or line.startswith(f"twin run: error: {text}"), line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("option", ["--html", "--video"])
@pytest.mark.parametrize("value", ["", " "])
def test_view_refuses_an_empty_file_name_instead_of_serving(capsys, option, value):
    assert main(["view", option, value]) == 2
    (line,) = _err(capsys)
    assert line.startswith(f"twin view: error: {option} {value!r} is empty; allowed: a file name"), line


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux's /proc")
def test_an_out_under_proc_names_the_reason(tmp_path, capsys):
    for out in ("/proc/twin-out", "/proc/sys/twin/out"):
        assert main(["run", "free_decay_locked", "--duration", "0.01", "--out", out]) == 2
        (line,) = _err(capsys)
        assert "cannot be written" in line and "no folder can be made in it" in line, line
        assert "No such file or directory" not in line


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_a_staging_folder_of_a_killed_process_is_removed_by_the_next_write(tmp_path):
    out = tmp_path / "out"
    host = files._staging_prefix(out)
    assert host.startswith(".out.staging-")
    abandoned = tmp_path / f"{host}{_dead_pid()}.abcd_123"
    (abandoned / "nested").mkdir(parents=True)
    (abandoned / "nested" / "timeseries.csv").write_text("half written")
    running = tmp_path / f"{host}{os.getpid()}.abcd_123"  # a process still writing: kept
    other_host = tmp_path / f".out.staging-another-host-{_dead_pid()}.abcd_123"  # not ours to judge: kept
    users = tmp_path / f".out.{_dead_pid()}.abcd_123"  # not a staging name: kept
    for folder in (running, other_host, users):
        folder.mkdir()
    other_target = tmp_path / f"{files._staging_prefix(tmp_path / 'other')}{_dead_pid()}.abcd_123"
    other_target.mkdir()  # another output's: removed by a write to that one, not this
    with files.atomic_directory(out, "run") as staging:
        assert staging.name.startswith(f"{host}{os.getpid()}.")
        (staging / "a.txt").write_text("new")
    assert not abandoned.exists()
    assert running.exists() and other_host.exists() and users.exists()
    assert (out / "a.txt").read_text() == "new" and other_target.exists()


def test_a_run_killed_outright_leaves_its_staging_folder_to_the_next_run(tmp_path):
    """SIGKILL: no handler runs, so the staging folder stays; the next run to the same --out removes it."""
    args = [sys.executable, "-m", "twin", "run", "c2_near_resonance", "--duration", "30", "--set",
            "outputs.measure_from_s=0", "--out", "out/r"]
    process = subprocess.Popen(args, cwd=tmp_path, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while not any((tmp_path / "out").glob(".r.*")):
            assert process.poll() is None and time.monotonic() < deadline
            time.sleep(0.02)
    finally:
        process.kill()
        process.wait()
    assert [p.name.startswith(".r.staging-") for p in (tmp_path / "out").iterdir()] == [True]
    rerun = subprocess.run([sys.executable, "-m", "twin", "run", "free_decay_locked", "--duration", "0.02",
                            "--set", "outputs.figures=false", "--out", "out/r"], cwd=tmp_path, env=ENV,
                           capture_output=True, text=True, timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["r"]


def _abandoned_start_error() -> BaseException:
    """The error a worker gets when its pool's semaphore is gone: SemLock.__setstate__ of a removed name."""
    lock = multiprocessing.synchronize.Lock.__new__(multiprocessing.synchronize.Lock)
    try:
        lock.__setstate__((0, 1, 1, f"/twin-test-removed-{os.getpid()}"))
    except FileNotFoundError as error:
        return error
    pytest.skip("this platform rebuilds a semaphore without its name")


def test_the_forkserver_hook_is_silent_only_for_an_abandoned_worker_start(monkeypatch, capsys):
    reported = []
    monkeypatch.setattr(sys, "excepthook", lambda *info: reported.append(info[1]))
    processes.quiet_abandoned_starts()
    error = _abandoned_start_error()
    sys.excepthook(type(error), error, error.__traceback__)
    assert reported == []
    for other in (FileNotFoundError(2, "elsewhere"), RuntimeError("a worker's own error")):
        try:
            raise other
        except BaseException as raised:
            sys.excepthook(type(raised), raised, raised.__traceback__)
    assert [type(e) for e in reported] == [FileNotFoundError, RuntimeError]


def _forkserver_started(pid: int) -> bool:
    try:
        return any("forkserver" in " ".join(child.cmdline()) for child in psutil.Process(pid).children())
    except psutil.Error:
        return False


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_sweep_interrupted_while_its_workers_start_prints_one_line(tmp_path, signum):
    """The signal goes while the forkserver forks the pool's workers (0.3 s after it appears): before, each
    worker still reading its start-up data printed a 14-line FileNotFoundError traceback."""
    errors = tmp_path / "stderr.txt"
    with open(errors, "w") as stream:
        process = subprocess.Popen(
            [sys.executable, "-m", "twin", "sweep", "robustness", "--quick", "--workers", "2", "--out", "sweep"],
            cwd=tmp_path, env=ENV, stdout=subprocess.DEVNULL, stderr=stream, start_new_session=True,
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # a background shell ignores SIGINT
        try:
            deadline = time.monotonic() + 120
            while not _forkserver_started(process.pid):
                assert process.poll() is None and time.monotonic() < deadline, errors.read_text()
                time.sleep(0.01)
            time.sleep(0.3)
            process.send_signal(signum)
            code = process.wait(timeout=60)
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
    time.sleep(1.0)  # a worker's traceback would come from the forkserver's child after the command ended
    text = errors.read_text()
    assert code == (130 if signum == signal.SIGINT else 128 + signum), text
    (line,) = text.strip().splitlines() or [""]
    assert re.fullmatch(r"twin sweep: interrupted; \d+ new points? saved in sweep/points, rerun the same command "
                        r"to resume", line), text
