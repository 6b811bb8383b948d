"""Processes and leftovers (reliability, class 6): SIGTERM and SIGHUP end every long command as Ctrl-C
does, and no command leaves a process or a staging folder behind, even when it is killed outright.

Each test starts the real command line in a child process (its own session, a temporary working
folder), waits for a sign of work (a worker process, a staging folder, a point file), sends the signal
to the command's main process only, and checks the exit code (128 + signum), that every process it
started has ended within a bounded time, that no staging folder is left, and that a sweep keeps its
finished points and resumes.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from twin.cli import main
from twin.outputs.files import MANIFEST
from twin.engine.processes import Terminated, termination_as_interrupt, worker_pool

ROOT = Path(__file__).resolve().parent.parent
ENV = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL="disable")
GONE_WITHIN_S = 10.0  # every descendant must have ended this long after the main process


class Command:
    """``python -m twin ARGS`` in ``cwd``; keeps a record of every descendant it has seen."""

    def __init__(self, args, cwd: Path, stdout=None):
        self.cwd = cwd
        self.err = cwd / "stderr.txt"
        self.process = subprocess.Popen([sys.executable, "-m", "twin", *args], cwd=cwd, env=ENV,
                                        stdout=stdout or subprocess.DEVNULL, stderr=open(self.err, "w"),
                                        text=True, start_new_session=True)
        self.seen: dict[int, psutil.Process] = {}

    def descendants(self) -> list[psutil.Process]:
        try:
            children = psutil.Process(self.process.pid).children(recursive=True)
        except psutil.NoSuchProcess:
            children = []
        for child in children:
            self.seen.setdefault(child.pid, child)
        return children

    def wait_for(self, condition, timeout: float = 60.0, what: str = "a sign of work") -> None:
        deadline = time.monotonic() + timeout
        while not condition():
            self.descendants()
            assert self.process.poll() is None, f"the command ended before {what}: {self.stderr()}"
            assert time.monotonic() < deadline, f"no {what} within {timeout:g} s"
            time.sleep(0.02)
        self.descendants()

    def stop(self, signum: int, timeout: float = 30.0, group: bool = False) -> tuple[int, float]:
        """Sends ``signum`` to the main process (``group``: to its whole process group, as a closed
        terminal does); returns its exit code and the time it took to end."""
        self.descendants()
        start = time.monotonic()
        if group:
            os.killpg(self.process.pid, signum)
        else:
            self.process.send_signal(signum)
        code = self.process.wait(timeout=timeout)
        return code, time.monotonic() - start

    def survivors(self, timeout: float = GONE_WITHIN_S) -> list[str]:
        """The descendants still running ``timeout`` s after the main process ended (then killed)."""
        deadline = time.monotonic() + timeout
        alive = list(self.seen.values())
        while alive and time.monotonic() < deadline:
            alive = [p for p in alive if _running(p)]
            time.sleep(0.05)
        names = []
        for p in alive:
            try:
                names.append(f"{p.pid} {' '.join(p.cmdline())[:80]}")
                p.kill()
            except psutil.Error:
                pass
        return names

    def stderr(self) -> str:
        return self.err.read_text()

    def cleanup(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        self.survivors(timeout=0)


def _running(process: psutil.Process) -> bool:
    try:
        return process.is_running() and process.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _hidden(folder: Path) -> list[Path]:
    """Staging folders and temporary files: names starting with a dot, anywhere below ``folder`` (not the
    output's manifest, twin.outputs.files.MANIFEST)."""
    return [p for p in folder.rglob(".*") if p.name != MANIFEST]


@pytest.fixture
def command(tmp_path):
    started = []

    def start(*args, stdout=None):
        started.append(Command([str(a) for a in args], tmp_path, stdout))
        return started[-1]

    yield start
    for c in started:
        c.cleanup()


# A scenario swept over its duration: the 0.2 s point ends at once, the two others keep both workers busy
# for half a second or more each (150 s of simulated time: about 0.6 s on the compiled single run of an idle
# machine, 1.2 s on a loaded one, against the 0.06 s of the 15 s points that once ended before the signal).
# The signal goes as soon as the 0.2 s point's file exists, while the 160 s point has not started or has just
# started on the worker that made that file, so the check 1 <= saved < 3 holds while that one point is
# running; the long points' length only sets how much the rerun recomputes. A rerun computes only what is
# missing; it runs in this process (it is about the files the stopped sweep left, not about a process).
SWEEP = ("sweep", "c2_near_resonance", "--grid", "duration_s=0.2,150,160", "--grid", "outputs.measure_from_s=0",
         "--workers", "2", "--out", "sweep")


def _point_files(out: Path) -> list[Path]:
    return sorted((out / "points").glob("*.json")) if (out / "points").exists() else []


def _workers_busy(c: Command) -> bool:
    forkserver_and_workers = sum("forkserver" in " ".join(_cmdline(p)) for p in c.descendants())
    return bool(_point_files(c.cwd / "sweep")) and forkserver_and_workers >= 3


def _cmdline(process: psutil.Process) -> list[str]:
    try:
        return process.cmdline()
    except psutil.Error:
        return []


def _rerun_resumes(saved: list[Path], cwd: Path, monkeypatch, capsys) -> None:
    """The same sweep run again (in this process, in ``cwd``) computes only the points not ``saved``."""
    monkeypatch.chdir(cwd)
    capsys.readouterr()
    assert main(list(SWEEP)) == 0, capsys.readouterr().err
    assert f"({3 - len(saved)} computed, {len(saved)} reused)" in capsys.readouterr().out


@pytest.mark.parametrize("signum, group", [(signal.SIGTERM, False), (signal.SIGHUP, False), (signal.SIGHUP, True)],
                         ids=["SIGTERM", "SIGHUP", "SIGHUP-to-the-process-group"])
def test_sweep_stopped_by_a_signal_ends_its_processes_keeps_its_points_and_resumes(command, tmp_path, monkeypatch, capsys,
                                                                                  signum, group):
    """To the whole group, SIGHUP also reaches the workers, the forkserver and the resource tracker (which
    then must not die and be relaunched: the new one prints a traceback per semaphore). The resume is run after
    SIGTERM (and SIGKILL, below): after SIGHUP the same handler leaves the same point files, checked here."""
    c = command(*SWEEP)
    c.wait_for(lambda: _workers_busy(c), what="a point file and two busy workers")
    kinds = {("forkserver" if "forkserver" in " ".join(_cmdline(p)) else
              "resource_tracker" if "resource_tracker" in " ".join(_cmdline(p)) else "other") for p in c.seen.values()}
    assert {"forkserver", "resource_tracker"} <= kinds  # the forkserver, its workers, the resource tracker
    code, took = c.stop(signum, group=group)
    assert code == 128 + signum, c.stderr()
    assert took < 10 and "rerun the same command to resume" in c.stderr()
    assert len(c.stderr().strip().splitlines()) == 1, c.stderr()
    assert c.survivors() == []
    saved = _point_files(tmp_path / "sweep")
    assert 1 <= len(saved) < 3 and not _hidden(tmp_path / "sweep")
    assert not (tmp_path / "sweep" / "results.csv").exists()
    assert all(json.loads(f.read_text()) for f in saved)  # whole files, each a point's record
    if signum == signal.SIGTERM:
        _rerun_resumes(saved, tmp_path, monkeypatch, capsys)


def test_sweep_killed_outright_leaves_no_process_and_resumes(command, tmp_path, monkeypatch, capsys):
    """SIGKILL: no handler runs. The workers notice that the main process is gone (a watchdog on its pid;
    they are the forkserver's children), then the forkserver and the resource tracker end by themselves."""
    c = command(*SWEEP)
    c.wait_for(lambda: _workers_busy(c), what="a point file and two busy workers")
    code, _ = c.stop(signal.SIGKILL)
    assert code == -signal.SIGKILL
    assert c.survivors() == []
    saved = _point_files(tmp_path / "sweep")
    assert 1 <= len(saved) < 3
    _rerun_resumes(saved, tmp_path, monkeypatch, capsys)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_run_stopped_by_a_signal_leaves_no_staging_folder(command, tmp_path, signum):
    c = command("run", "c2_near_resonance", "--duration", "30", "--set", "outputs.measure_from_s=0")
    staging = tmp_path / "out" / "run"
    c.wait_for(lambda: staging.exists() and any(staging.glob(".c2_near_resonance.*")), what="a staging folder")
    code, took = c.stop(signum)
    assert code == 128 + signum, c.stderr()
    assert "interrupted; no output written" in c.stderr() and "Traceback" not in c.stderr()
    # nothing left: the staging folder is removed, and so are the folders out/run made for it
    assert took < 10 and not (tmp_path / "out").exists()
    assert c.survivors() == []


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_live_view_ends_its_meshcat_server_on_a_signal(command, signum):
    """SIGHUP is what a live view gets when its terminal goes away."""
    c = command("view", "--duration", "0.5", stdout=subprocess.PIPE)
    line = c.process.stdout.readline()
    found = re.search(r"meshcat server pid (\d+)", line)
    assert found, line + c.stderr()
    server = psutil.Process(int(found.group(1)))
    c.seen[server.pid] = server
    code, took = c.stop(signum)
    assert code == 128 + signum, c.stderr()
    assert "no meshcat server left running" in c.stderr()
    assert took < 10 and c.survivors() == []


POOLS = {
    # a stepped sine of the passive TMD: its segments run in worker processes (the real damper's run on the
    # batch engine's threads)
    "frf": ("frf", "--method", "stepped", "--start", "warm", "--fmin", "2.9", "--fmax", "3.1", "--df", "0.05", "--workers", "2",
            "--out", "result"),
    "paper": ("paper", "--quick", "--workers", "2", "--out", "result"),
    "validate": ("validate", "--workers", "2", "--out", "result"),
    "experiment": ("experiment", "--quick", "--workers", "2", "--out", "result"),
}


@pytest.mark.parametrize("name", list(POOLS))
def test_a_command_with_worker_processes_ends_them_on_sigterm(command, tmp_path, name):
    c = command(*POOLS[name])
    c.wait_for(lambda: len(c.descendants()) >= 2, what="two worker processes")
    code, took = c.stop(signal.SIGTERM)
    assert code == 143, c.stderr()
    assert "interrupted; no output written" in c.stderr() and took < 10
    assert c.survivors() == []
    assert not (tmp_path / "result").exists() and not _hidden(tmp_path)


def test_workers_of_a_killed_command_end_by_themselves(command, tmp_path):
    """SIGKILL of ``twin frf``: its pool's workers are its own children (fork) and end with it."""
    c = command(*POOLS["frf"])
    c.wait_for(lambda: len(c.descendants()) >= 2, what="two worker processes")
    code, _ = c.stop(signal.SIGKILL)
    assert code == -signal.SIGKILL
    assert c.survivors() == []


# In this process: the handlers are the command line's only while it runs, and a pool left by an
# interruption terminates its busy workers instead of waiting for them.

def test_the_handlers_are_restored_for_in_process_callers(capsys):
    before = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGHUP, signal.SIGINT)}
    assert main(["scenarios"]) == 0
    assert {s: signal.getsignal(s) for s in before} == before


def test_the_first_termination_signal_raises_and_the_next_ones_do_not():
    with pytest.raises(Terminated) as caught:
        with termination_as_interrupt():
            os.kill(os.getpid(), signal.SIGHUP)
            time.sleep(1)  # the handler runs here
    assert caught.value.signum == signal.SIGHUP and isinstance(caught.value, KeyboardInterrupt)
    with termination_as_interrupt() as received:
        with pytest.raises(Terminated):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1)
        os.kill(os.getpid(), signal.SIGTERM)  # while unwinding: recorded, not raised
        time.sleep(0.1)
        with termination_as_interrupt() as inner:  # nested: the same handlers and record
            assert inner is received
    assert received == [signal.SIGTERM, signal.SIGTERM]


def test_a_signal_inside_a_ctypes_callback_is_not_lost(capsys):
    """A signal whose handler runs inside a ctypes callback (numba's compile notifications on a first run, which
    a CI run caught) raises there, and ctypes would only print 'Exception ignored': the interruption is raised
    again in the main thread, once, and nothing is printed; the unraisable hook is restored afterwards."""
    import ctypes
    hook = sys.unraisablehook
    calls = []

    def inside():
        calls.append(True)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.5)  # the handler runs here, inside the callback

    callback = ctypes.CFUNCTYPE(None)(inside)
    with pytest.raises(Terminated) as caught:
        with termination_as_interrupt() as received:
            callback()
            time.sleep(1)  # the re-delivered interruption is raised here
    assert caught.value.signum == signal.SIGTERM and received == [signal.SIGTERM] and calls == [True]
    assert "Exception ignored" not in capsys.readouterr().err
    assert sys.unraisablehook is hook


def test_an_interrupted_pool_terminates_its_busy_workers():
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        with worker_pool(2) as pool:
            futures = [pool.submit(time.sleep, 60) for _ in range(3)]
            while not all(p.is_alive() for p in pool._processes.values()) or len(pool._processes) < 2:
                time.sleep(0.01)
            workers = [psutil.Process(pid) for pid in pool._processes]
            raise KeyboardInterrupt
    assert time.monotonic() - start < 10
    assert not [w for w in workers if _running(w)]
    # the pending point is cancelled, the running ones fail (BrokenProcessPool) as the executor notices;
    # done() counts a cancelled future whose executor never came to notify it (wait() does not)
    deadline = time.monotonic() + 10
    while not all(f.done() for f in futures) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert all(f.done() for f in futures)
