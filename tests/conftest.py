"""Test configuration: no rendering backend is needed by these tests."""

import os
import subprocess
import sys

import pytest

# dm_control picks its OpenGL backend at import; the physics tests never render.
os.environ.setdefault("MUJOCO_GL", "disable")

# The longest files first (by their CPU and wall time in a suite run on 2 workers; the order matters, the list
# need not be complete): pytest-xdist hands whole files to its workers (--dist loadfile) in the collection's order
# (pyproject: --no-loadscope-reorder; by default it orders them by their number of tests, which put the 3-test
# test_validation.py, the longest of all, among the last files, and one worker then ran it alone while the
# other had nothing left). Inside a file the order stays as written; the other files keep theirs.
LONGEST_FIRST = ("test_validation.py", "test_reliability_processes.py", "test_supervisor.py", "test_design.py",
                 "test_sensitivity.py", "test_frf.py", "test_sweep.py", "test_faults.py", "test_batch.py",
                 "test_experiment.py", "test_paper.py", "test_cli_startup.py", "test_mutation_tool.py",
                 "test_groundhook.py", "test_examples.py", "test_env_render.py", "test_api.py", "test_replay.py",
                 "test_comfort.py", "test_mr_refinement.py", "test_probe_fixes.py", "test_linear_frf.py",
                 "test_calibrate_damper.py", "test_calibrate_bridge.py", "test_reliability_fuzz.py", "test_cli.py",
                 "test_modal.py", "test_clipped_optimal.py", "test_law_registry.py", "test_report.py", "test_view.py")


def _warm_up_kernels() -> None:
    """Compiles the kernels most tests run into the kernel cache before the xdist workers start, the batch engine's
    and the compiled single run's at once (tests/_warm_kernels.py): in a fresh clone the workers and the commands
    they start would otherwise each compile them on first use, several at the same time. A failure there is left
    to the tests that need the kernels to report."""
    script = os.path.join(os.path.dirname(__file__), "_warm_kernels.py")
    processes = [subprocess.Popen([sys.executable, script, part], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL) for part in ("batch", "single")]
    for process in processes:
        try:
            process.wait(timeout=600)
        except subprocess.TimeoutExpired:
            process.kill()


def pytest_configure(config):
    """The kernels compiled once before the xdist workers start (:func:`_warm_up_kernels`), and each worker on a
    core of its own (where there are as many cores as workers): the suite is CPU-bound, and a worker's batch
    threads and worker processes then take the cores this process may use (twin.plant.parameters.available_workers:
    the affinity) instead of competing with the other worker's, which costs a batch synchronised at every step
    twice its CPU (docs/speed.md)."""
    worker = getattr(config, "workerinput", None)
    if worker is None:
        if (config.getoption("numprocesses", None) or 0) and not config.getoption("collectonly", False):
            _warm_up_kernels()
        return
    if not hasattr(os, "sched_setaffinity"):
        return
    count, index = int(worker["workercount"]), int(worker["workerid"].lstrip("gw"))
    cores = sorted(os.sched_getaffinity(0))
    if 1 < count <= len(cores):
        os.sched_setaffinity(0, {cores[index % len(cores)]})


def pytest_collection_modifyitems(session, config, items):
    rank = {name: place for place, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(LONGEST_FIRST)))  # stable: a file's order is kept


@pytest.fixture
def counted_blocks(monkeypatch):
    """The blocks the compiled single run ran (twin.engine.compiled.advance returned a record: True; handed to the
    Python loop: False), in order."""
    from twin.engine import compiled

    blocks = []
    advance = compiled.advance

    def counting(*args):
        record = advance(*args)
        blocks.append(record is not None)
        return record

    monkeypatch.setattr(compiled, "advance", counting)
    return blocks
