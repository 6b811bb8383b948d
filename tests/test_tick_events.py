"""The tick's events (twin.engine.tick): its calls into Python from compiled code, a law's event and the fail-safe
supervisor's (a restart of the law, a switch to or from its fallback), handled by TickRun.

A slot's event is the rest of that slot's tick only: the batch engine's slots after it tick on and record what
their own TwinPlant loop records, to the bit. An exception raised in a handler comes out of the run as itself (ctypes
would only print it), the block cut at that tick and none of its outputs taken."""

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from controllers.supervisor import FailSafeSupervisor
from twin.engine import compiled, tick
from twin.engine.batch import RecordTask, run_batch
from twin.engine.factory import make_plant
from twin.engine.jobs import FrfJob

_FAILED = tick.COLUMNS["events.pending"].index("failed")


def _real(**options):
    return FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0, damper="mr", **options)


# noise_burst at 0.1 mm rms sits at the supervisor's noise threshold: it trips and restarts the law many times a second
NOISY = _real(faults=("noise_burst:1e-4",), supervisor=True)


def _loop(job):
    """The job's TwinPlant on its Python loop (the real damper's MeasuredPlant around one), reset."""
    plant = make_plant(job)
    (plant.plant if job.damper == "mr" else plant).compiled_path = False
    plant.reset()
    return plant


def test_a_slots_events_leave_the_slots_after_it_their_own_tick():
    """Three slots in one batch: the noisy supervised chain first, then a broken spring and the end stops in contact
    (the ideal damper, 0.1 c2 under 2 kN): every slot's record is its own loop's, to the bit, the first slot's
    supervisor having fallen back and restarted the law tens of times meanwhile."""
    jobs = [NOISY, _real(faults=("broken_spring",), supervisor=False),
            FrfJob(controller="passive_emulated", damping_gain=0.1, force_amplitude=2000.0)]
    runs = [(2.95, 230.0, 1.5), (2.9, 230.0, 1.5), (3.0, 2000.0, 1.5)]
    tasks = [RecordTask(job, [(*run, True)]) for job, run in zip(jobs, runs)]
    run_batch([], tasks, progress=False)
    for job, run, task in zip(jobs, runs, tasks):
        plant = _loop(job)
        rec = plant.run(*run)
        window, = task.outcome
        for name in (k for k in window if k != "law"):
            np.testing.assert_array_equal(window[name], getattr(rec, name), err_msg=f"{job.controller} {name}")
        if job is NOISY:
            supervisor = plant.plant.supervisor
            assert supervisor.restarts > 1 and supervisor.events
    assert np.max(np.abs(tasks[2].outcome[0]["stop_force"])) > 0  # the third slot was in contact


def test_an_exception_in_a_laws_event_comes_out_of_the_compiled_block_as_itself(monkeypatch):
    """C2's third half-cycle event raises: the run raises that very exception, no later tick called the law again,
    the callback is uninstalled and the plant took none of the block's outputs (its measurements, f_act)."""
    plant = make_plant(FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0))
    plant.compiled_path = True
    assert compiled.covers(plant)
    blocks = []
    advance = compiled.advance
    monkeypatch.setattr(compiled, "advance", lambda *args: blocks.append(args) or advance(*args))
    law, error, calls = plant.controller, RuntimeError("the law's event failed"), []
    on_event = law.on_event

    def failing():
        calls.append(None)
        if len(calls) == 3:
            raise error
        on_event()

    law.on_event = failing
    plant.reset()
    before = (plant.last_damper_force, repr(plant.measurements))
    with pytest.raises(RuntimeError) as raised:
        plant.run(3.0, 230.0, 2.0)
    assert raised.value is error and len(blocks) == 1
    assert len(calls) == 3
    assert mujoco.get_mjcb_control() is None
    assert (plant.last_damper_force, repr(plant.measurements)) == before


def test_an_exception_in_the_supervisors_event_comes_out_of_the_batch_as_itself(monkeypatch):
    """The supervisor's Python side (FailSafeSupervisor.after_tick) raises at its first event: run_batch raises that
    very exception after that tick, the task has no outcome and the tick's lock is free again."""
    error, calls = KeyError("the supervisor's event failed"), []

    def failing(self, *args):
        calls.append(args)
        raise error

    monkeypatch.setattr(FailSafeSupervisor, "after_tick", failing)
    task = RecordTask(NOISY, [(2.95, 230.0, 1.5, True)])
    with pytest.raises(KeyError) as raised:
        run_batch([], [task], progress=False)
    assert raised.value is error and len(calls) == 1
    assert task.outcome is None and not tick.LOCK.locked()


class _FailingLaw:
    """A law whose events raise the errors given, one per event."""

    def __init__(self, *errors):
        self.errors = list(errors)

    def on_event(self):
        raise self.errors.pop(0)


def test_a_handlers_first_exception_is_kept_and_raised_on_leaving_the_run():
    """The law's handler called through its C function pointer, as the tick calls it: the failure is flagged for the
    tick, and leaving the run raises the first exception (a second one is not raised instead)."""
    first, second = ValueError("first"), ValueError("second")
    law = _FailingLaw(first, second)
    run = tick.TickRun([law], None, None, None)
    with pytest.raises(ValueError) as raised:
        with run:
            tick._HANDLERS[0](0)
            assert run.pending[_FAILED] != 0
            tick._HANDLERS[0](0)
    assert raised.value is first and not law.errors


def test_a_run_is_a_context_manager_that_lets_its_bodys_exceptions_through():
    """``with TickRun(...) as run`` gives the run, installed for the handlers while inside; an exception of the body
    propagates (a handler's failure does not replace it); without supervisors every simulation has none."""
    run = tick.TickRun([None, None], None, None, None)
    assert run.supervisors == [None, None]
    with run as entered:
        assert entered is run and tick._RUNNING[0] is run
    assert tick._RUNNING[0] is None
    with pytest.raises(ZeroDivisionError):
        with run:
            1 / 0
    failing = tick.TickRun([_FailingLaw(ValueError("the handler's"))], None, None, None)
    with pytest.raises(ZeroDivisionError):
        with failing:
            tick._HANDLERS[0](0)
            1 / 0
    assert tick._RUNNING[0] is None
