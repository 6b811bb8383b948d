"""Test configuration: no rendering backend is needed by these tests."""

import os
import subprocess
import sys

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


# The kernels most tests run, compiled into the kernel cache before the xdist workers start (two processes at
# once: the batch engine's tick and devices; the compiled single run's): in a fresh clone the workers and the
# commands they start would otherwise each compile them on first use, several at the same time.
_WARM_UP = (
    "from twin.engine.jobs import FrfJob\n"
    "from twin.engine.batch import run_batch\n"
    "run_batch([FrfJob(controller='C2', damping_gain=0.7, fmin=3.0, fmax=3.04, refined_peaks=0),\n"
    "           FrfJob(controller='C2', damper='mr', damping_gain=0.7, fmin=3.0, fmax=3.04, refined_peaks=0)],\n"
    "          nthread=1, progress=False)\n",
    "from twin.engine.jobs import FrfJob\n"
    "from twin.engine.factory import make_plant\n"
    "for job in (FrfJob(controller='C2', damping_gain=0.7), FrfJob(controller='C2', damper='mr', damping_gain=0.7)):\n"
    "    plant = make_plant(job)\n"
    "    plant.reset()\n"
    "    plant.run(3.0, job.force_amplitude, 0.5)\n",
)


def _warm_up_kernels() -> None:
    """Runs :data:`_WARM_UP` (a failure there is left to the tests that need the kernels to report)."""
    processes = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                 for code in _WARM_UP]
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
