"""The batch engine (twin.engine.batch) gives TwinPlant's stepped-sine FRF points, and runs only what it supports."""

import copy
import math
from dataclasses import astuple, replace

import numpy as np
import pytest

from twin.engine.batch import BatchTask, run_batch, supports
from twin.engine.stepped_sine import SteadyStateCriterion
from twin.engine.jobs import FrfJob, run_frf
from twin.plant.parameters import ParameterError, SimulationSettings

# Short dwells keep the test cheap; the criterion is the same object on both engines.
SHORT = SteadyStateCriterion(max_dwell=20.0)


def _jobs(start):
    return [
        FrfJob(controller="passive", fmin=2.95, fmax=3.05, df=0.05, refined_peaks=1, workers=1, criterion=SHORT,
               start=start),
        FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0, fmin=2.9, fmax=3.0, df=0.05,
               refined_peaks=0, workers=1, criterion=SHORT, start=start),
        FrfJob(controller="C3", damping_gain=1.0, residual_force=2.0, frequency_source="known", fmin=3.3, fmax=3.4,
               df=0.05, refined_peaks=0, workers=1, criterion=SHORT, start=start),
        FrfJob(controller="none", fmin=3.05, fmax=3.1, df=0.05, refined_peaks=0, workers=1, criterion=SHORT,
               start=start),
    ]


@pytest.mark.parametrize("start", ["predicted", "warm"])
def test_batch_engine_reproduces_twinplant_points_and_peaks(start):
    """Same physics step by step: the per-slot arithmetic is TwinPlant's, sensors at the current state.

    On this machine the numbers are bit-identical. The tolerance 1e-9 leaves room for numpy's and libm's
    sin/cos differing by an ulp on other CPUs: a 1e-16 perturbation of the drive stays near 1e-15 in a
    damped response over a dwell. A tolerance at the level of physics (1e-4) would hide a changed step
    order, which shifts the 1 kHz hold by a sample and the amplitudes by about 1e-3."""
    jobs = _jobs(start)
    single = BatchTask(jobs[1], 2.9)
    # more tasks than the 3 slots: slots move between models (locked or not); 'warm': the refinement restores
    # a saved state into whichever slot is free; 'predicted': every point and each refinement round's
    # points are tasks of their own
    batch = run_batch(jobs, [single], segments=1, slots=3, nthread=2, progress=False)
    for job, result in zip(jobs, batch):
        reference = run_frf(job, engine="plant", progress=False)
        assert len(result.points) == len(reference.points) and len(result.peaks) == len(reference.peaks)
        for ours, theirs in zip(result.points + result.peaks, reference.points + reference.peaks):
            a, b = np.array(astuple(ours), dtype=float), np.array(astuple(theirs), dtype=float)
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=0, equal_nan=True, err_msg=job.controller)
    # the curves are physical: passive near its Den Hartog peak, locked at resonance far above
    assert batch[0].peaks and 2.95 <= batch[0].peaks[0].frequency_hz <= 3.05
    assert max(p.amplitude_ratio for p in batch[3].points) > 3 * batch[0].maximum.amplitude_ratio
    # a single steady state (from rest, or predicted) is the first point of the C2 curve, with its window kept
    task = single
    np.testing.assert_array_equal(astuple(task.outcome.point)[:8], astuple(batch[1].points[0])[:8])
    window = task.outcome.window
    period = 1 / 2.9
    assert window["time"][-1] - window["time"][0] == pytest.approx(task.outcome.point.evaluation_window_s - 1e-3)
    # whole periods: the window's length is a multiple of the excitation period
    assert (task.outcome.point.evaluation_window_s / period) == pytest.approx(
        round(task.outcome.point.evaluation_window_s / period), abs=0.01)
    assert np.all(np.diff(window["time"]) > 0)


def test_unsupported_jobs_go_to_twinplant_or_are_refused():
    assert supports(FrfJob())
    assert not supports(FrfJob(plant="modal"))
    fast_hold = FrfJob(settings=SimulationSettings(timestep=2.5e-4, control_period=1e-3))
    assert not supports(fast_hold)
    with pytest.raises(ParameterError, match="batch engine cannot run"):
        run_batch([fast_hold], progress=False)
    with pytest.raises(ParameterError, match="one SimulationSettings"):
        run_batch([FrfJob(), replace(FrfJob(), settings=SimulationSettings(timestep=5e-4, control_period=5e-4))],
                  progress=False)
    assert math.isfinite(run_frf(FrfJob(plant="modal", fmin=3.0, fmax=3.1, df=0.1, refined_peaks=0),
                                 progress=False).maximum.amplitude_ratio)


def test_peaks_first_and_early_refinement_change_no_number():
    """The batch engine gives a semi-active curve's points to the slots from the highest predicted amplitude
    down and refines a maximum before the grid is complete, once no missing point is predicted above it;
    TwinPlant sweeps the grid in order and refines after it. Both give the same points and the same refined
    maximum (C2 around its maximum near 3.17 Hz; with two slots the point at 3.25 Hz, predicted lowest,
    is still missing when the refinement of 3.15 Hz starts)."""
    job = FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0, fmin=3.1, fmax=3.25, df=0.05,
                 refined_peaks=1, workers=1, criterion=SHORT)
    statistics = {}
    result, = run_batch([job], slots=2, nthread=1, progress=False, statistics=statistics)
    reference = run_frf(job, engine="plant", progress=False)
    assert len(result.peaks) == len(reference.peaks) == 1
    for ours, theirs in zip(result.points + result.peaks, reference.points + reference.peaks):
        a, b = np.array(astuple(ours), dtype=float), np.array(astuple(theirs), dtype=float)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=0, equal_nan=True)
    assert 3.15 < result.peaks[0].frequency_hz < 3.2 and result.peaks[0].amplitude_ratio >= result.maximum.amplitude_ratio
    assert statistics["ticks"] > 0 and statistics["slots"] == 2


def test_the_batch_engine_reads_the_divergence_limit_of_the_settings():
    """A point whose predicted steady state (Fw = 1 MN on the prototype: x1 about 14 m) exceeds the settings'
    divergence limit ends the batch with the one divergence check of every plant (twin.plant.record); with the
    limit raised it is the MR-STMD's end stops, crushed, that end it instead."""
    from twin.plant.record import SimulationError

    job = FrfJob(force_amplitude=1e6, fmin=3.0, fmax=3.4, df=0.05, refined_peaks=0)
    with pytest.raises(SimulationError, match=r"^the run diverged at 3 Hz at t = \d+\.\d{3} s: \|deck displacement x1\| "
                                              r"= .* m exceeds 1 m$"):
        run_batch([job], progress=False)
    raised = replace(job, settings=replace(job.settings, divergence_limit=100.0))
    with pytest.raises(SimulationError, match="went through its end stops .* exceeds tmd.spring_length = 0.22 m"):
        run_batch([raised], progress=False)


def test_a_curve_that_leaves_its_travel_stops_alone():
    """With ``failures`` a curve whose MR-STMD leaves its travel stops with its error; the other curves are
    what they are alone (bit for bit: a slot's physics does not depend on the others), including one that
    shares the failed curve's slots after it stopped."""
    short_stroke = replace(FrfJob().tmd, travel=0.002, end_stops=False)  # 2 mm, no stops: left near 3 Hz at once
    failing = FrfJob(controller="passive", fmin=2.9, fmax=3.1, df=0.05, refined_peaks=0, workers=1, criterion=SHORT,
                     start="warm", tmd=short_stroke)
    healthy = [FrfJob(controller="passive", fmin=3.3, fmax=3.4, df=0.05, refined_peaks=0, workers=1, criterion=SHORT,
                      start="warm"),
               FrfJob(controller="none", fmin=3.05, fmax=3.1, df=0.05, refined_peaks=0, workers=1, criterion=SHORT,
                      start="warm")]
    failures = {}
    results = run_batch([healthy[0], failing, healthy[1]], segments=2, slots=2, nthread=1, progress=False,
                        failures=failures)
    assert results[1] is None and set(failures) == {1}
    assert "left its travel" in failures[1] and "0.002 m" in failures[1]
    for job, result in zip(healthy, (results[0], results[2])):
        alone = run_batch([job], segments=2, slots=2, nthread=1, progress=False)[0]
        np.testing.assert_array_equal(np.array([astuple(p) for p in result.points], dtype=float),
                                      np.array([astuple(p) for p in alone.points], dtype=float))
    # without ``failures`` the error ends the batch, as before
    from twin.plant.record import SimulationError
    with pytest.raises(SimulationError, match="left its travel"):
        run_batch([healthy[0], failing], segments=2, slots=2, nthread=1, progress=False)


def test_the_constraint_stage_is_skipped_only_where_no_constraint_row_can_arise():
    """constraint_free: the twin's plain model makes no constraint row (no contact, no active equality, no limit,
    no friction loss), so skipping MuJoCo's constraint stage leaves its trajectory the same to the bit; the locked
    MR-STMD (its stroke held by an active equality) and the prototype rotor (its coupling equality) keep it."""
    import mujoco

    from twin.engine.batch import constraint_free
    from twin.plant.model import build_model
    from twin.plant.parameters import ShakerParameters, TmdParameters, bridge_preset

    bridge, shaker, settings = bridge_preset("nominal"), ShakerParameters(), SimulationSettings()
    plain = build_model(bridge, TmdParameters(), shaker, settings).model
    assert constraint_free(plain)
    assert not constraint_free(build_model(bridge, TmdParameters(), shaker, settings, locked=True).model)
    assert not constraint_free(build_model(bridge, TmdParameters(rotor_model="prototype"), shaker, settings).model)
    skipped = copy.copy(plain)
    skipped.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    rng = np.random.default_rng(7)
    full, fast = mujoco.MjData(plain), mujoco.MjData(skipped)
    for data in (full, fast):
        data.qvel[:] = [0.02, -0.3, 0.1]
    for _ in range(300):
        full.ctrl[:] = fast.ctrl[:] = rng.normal(size=plain.nu) * 5.0
        mujoco.mj_step(plain, full, nstep=10)
        mujoco.mj_step(skipped, fast, nstep=10)
        assert full.nefc == 0
    assert np.array_equal(full.qpos, fast.qpos) and np.array_equal(full.qvel, fast.qvel)
    assert np.array_equal(full.qacc, fast.qacc) and np.any(full.qpos != 0.0)


@pytest.mark.parametrize("cores", [1, 2])
def test_the_batch_runs_no_more_threads_than_the_cores_the_process_may_use(monkeypatch, cores):
    """The batch's threads meet at every step: a thread without a core of its own makes every step wait for it
    (docs/speed.md), so two threads asked for run on as many cores as the process may use, and the points are
    the same either way."""
    from twin.engine import batch

    monkeypatch.setattr(batch, "available_workers", lambda: cores)
    statistics = {}
    job = FrfJob(controller="C2", damping_gain=0.7, fmin=2.9, fmax=3.2, df=0.02, refined_peaks=0, criterion=SHORT)
    result, = run_batch([job], nthread=2, progress=False, statistics=statistics)
    assert statistics["slots"] >= 8 and statistics["threads"] == cores
    reference, = run_batch([job], nthread=1, progress=False)
    assert [astuple(p) for p in result.points] == [astuple(p) for p in reference.points]


def test_the_callback_reads_the_pointers_of_mjdata_where_mujoco_keeps_them():
    """The byte offsets of qpos, qvel, ctrl, qacc and sensordata in mjData (found once per MuJoCo version) hold,
    in an MjData of the twin's own model (other sizes than the probe's), the addresses of its arrays."""
    import ctypes

    import mujoco

    from twin.engine.batch import DATA_POINTERS, _Engine, mjdata_offsets

    job = FrfJob(controller="C2", damping_gain=0.7)
    data = mujoco.MjData(_Engine(job.settings, 1, 1).built(job).model)
    offsets = mjdata_offsets()
    assert sorted(offsets) == sorted(DATA_POINTERS) and len(set(offsets.values())) == len(DATA_POINTERS)
    for name in DATA_POINTERS:
        assert ctypes.c_int64.from_address(data._address + offsets[name]).value == getattr(data, name).ctypes.data


def test_a_wrong_offset_is_refused_before_the_first_step(monkeypatch):
    """Each simulation's arrays read through its MjData's pointers are checked against the batch's own before any
    tick: qvel's pointer read as qpos's is refused, and the run leaves MuJoCo's callbacks as it found them."""
    import mujoco

    from twin.engine import batch

    right = batch.mjdata_offsets()
    monkeypatch.setattr(batch, "mjdata_offsets", lambda: {**right, "qpos": right["qvel"]})
    job = FrfJob(controller="C2", damping_gain=0.7, fmin=3.0, fmax=3.05, df=0.05, refined_peaks=0, workers=1, criterion=SHORT)
    with pytest.raises(RuntimeError, match=r"^the batch's simulation 0: its MjData's arrays are not where"):
        run_batch([job], progress=False)
    assert mujoco.get_mjcb_control() is None and mujoco.get_mjcb_time() is None


def test_a_run_puts_back_the_callbacks_it_found_and_keeps_no_stage_timings():
    """MuJoCo's control and timer callbacks are process-global: a batch run installs its own (the tick, a clock
    that reads nothing) and puts back whatever was installed before, here a user's C timer."""
    import mujoco
    from numba import cfunc, types

    @cfunc(types.float64())
    def users_clock():
        return 1.0

    job = FrfJob(controller="C2", damping_gain=0.7, fmin=3.0, fmax=3.05, df=0.05, refined_peaks=0, workers=1, criterion=SHORT)
    mujoco.set_mjcb_time(users_clock.ctypes)
    try:
        first, = run_batch([job], progress=False)
        assert mujoco.get_mjcb_time() is users_clock.ctypes and mujoco.get_mjcb_control() is None
    finally:
        mujoco.set_mjcb_time(None)
    again, = run_batch([job], progress=False)
    assert [astuple(p) for p in first.points] == [astuple(p) for p in again.points]  # timings are not physics


def test_the_batch_callback_installed_without_a_batch_leaves_a_simulation_alone():
    """The batch's control callback with no batch table (its cell 0, as outside a run) does nothing for any MjData:
    a step of the twin's model under it is a step without a callback."""
    import mujoco

    from twin.engine.batch import _Engine
    from twin.engine.tick import batch_callback

    job = FrfJob(controller="C2", damping_gain=0.7)
    model = _Engine(job.settings, 1, 1).built(job).model
    callback, cell = batch_callback()
    assert cell[0] == 0
    plain, under = mujoco.MjData(model), mujoco.MjData(model)
    for data in (plain, under):
        data.ctrl[:] = 0.25
        data.qvel[:] = 0.01
    for _ in range(20):
        mujoco.mj_step(model, plain)
    mujoco.set_mjcb_control(callback.ctypes)
    try:
        for _ in range(20):
            mujoco.mj_step(model, under)
    finally:
        mujoco.set_mjcb_control(None)
    assert np.array_equal(under.qpos, plain.qpos) and np.array_equal(under.ctrl, plain.ctrl)
