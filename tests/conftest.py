"""Test configuration: no rendering backend is needed by these tests."""

import os

# dm_control picks its OpenGL backend at import; the physics tests never render.
os.environ.setdefault("MUJOCO_GL", "disable")

# The longest files first (measured in the suite runs of 2026-12-17; the order matters, the list need not be
# complete): pytest-xdist hands whole files to its workers (--dist loadfile) in the collection's order
# (pyproject: --no-loadscope-reorder; by default it orders them by their number of tests, which put the 3-test
# test_validation.py, the longest of all, among the last files, and one worker then ran it alone while the
# other had nothing left). Inside a file the order stays as written; the other files keep theirs.
LONGEST_FIRST = ("test_validation.py", "test_design.py", "test_reliability_processes.py", "test_mr_refinement.py",
                 "test_batch.py", "test_frf.py", "test_experiment.py", "test_groundhook.py", "test_faults_frf.py",
                 "test_faults.py", "test_env_render.py", "test_semi_active.py", "test_reliability_fuzz.py",
                 "test_sweep.py", "test_env_control.py", "test_scenarios.py", "test_view.py", "test_paper.py")


def pytest_collection_modifyitems(session, config, items):
    rank = {name: place for place, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(LONGEST_FIRST)))  # stable: a file's order is kept
