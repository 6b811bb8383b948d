"""The real MR damper's chain (sensors -> force tracking -> MR damper) on the batch engine (twin.engine.batch).

A slot runs the compiled per-slot kernels that MrDamper, ForceTrackingController and SensorSuite call on
TwinPlant (tests/test_device_kernels.py), on the same MuJoCo arithmetic (mujoco.batch is bit-identical to a
loop over MjData), with the sensors' noise of the same seed from the same reset: so an FRF point is the same
float on both engines, the tolerance is zero, not a choice."""

import types
from dataclasses import asdict, replace

import numpy as np
import pytest

from twin.engine import batch
from twin.engine.batch import run_batch
from twin.engine.stepped_sine import SteadyStateCriterion
from twin.engine.jobs import FrfJob, _run_frf_on_plants, run_frf

SHORT = SteadyStateCriterion(min_dwell=3.0, max_dwell=6.0)


def _same(a, b):
    """Every field of the points equal (NaN where both are NaN)."""
    for p, q in zip(a.points, b.points, strict=True):
        for key, value in asdict(p).items():
            other = asdict(q)[key]
            assert value == other or (value != value and other != other), (p.frequency_hz, key, value, other)


def _job(**kw):
    return FrfJob(**{"damper": "mr", "residual_force": 2.0, "fmin": 2.9, "fmax": 3.1, "df": 0.1, "criterion": SHORT,
                     "refined_peaks": 0, **kw})


@pytest.mark.parametrize("controller, gain, source", [("C2", 0.7, "zero_crossings"), ("passive", 1.0, "zero_crossings"),
                                                      ("C1", 0.7, "known")])
def test_real_damper_points_on_the_batch_are_twinplants(controller, gain, source):
    job = _job(controller=controller, damping_gain=gain, frequency_source=source)
    assert batch.supports(job)
    plant = _run_frf_on_plants(job, False)
    batched, = run_batch([job], segments=1, progress=False)
    _same(plant, batched)
    ratio = np.array([p.amplitude_ratio for p in batched.points])
    eq27 = np.array([p.deck_amplitude_m for p in batched.points]) * job.bridge_parameters.modal_stiffness \
        / job.force_amplitude
    # eq. (28) from the laser and the accelerometer against eq. (27) from the true x1 and Fw: the sensors' noise
    # (5 um on x1 of a few mm, 0.01 m/s^2) and the shaker's centring loop differ by well under 1 %
    np.testing.assert_allclose(ratio, eq27, rtol=1e-2)
    assert not batched.peaks  # refined_peaks = 0 here: the refinement is tests/test_mr_refinement.py's


def test_real_and_ideal_curves_in_one_batch_are_each_their_own():
    real = _job(controller="C2", damping_gain=0.7, fmax=3.0)
    ideal = replace(real, damper="ideal", start="warm", supervisor=None)  # (None: the default of the ideal damper)
    together = run_batch([real, ideal], segments=1, progress=False)
    _same(together[0], run_batch([real], segments=1, progress=False)[0])
    _same(together[1], run_batch([ideal], segments=1, progress=False)[0])


def test_run_frf_runs_real_damper_jobs_on_the_batch(monkeypatch):
    calls = []
    monkeypatch.setattr(batch, "run_batch", lambda jobs, **kw: calls.append(jobs) or [types.SimpleNamespace()])
    run_frf(_job(controller="passive"), progress=False)
    assert calls and calls[0][0].damper == "mr"


@pytest.mark.parametrize("rotor_model", ["massless", "prototype"])
def test_the_accelerometer_is_the_sum_of_the_deck_and_armature_accelerations(rotor_model):
    """The batch reads the shaker's accelerometer as qacc[deck] + qacc[armature] (no sensor stage): on the
    twin's model (no gravity, vertical slides) that is MuJoCo's sensor exactly, step after step."""
    import mujoco

    from twin.engine.batch import accelerometer_from_qacc
    from twin.plant.model import build_model
    from twin.plant.parameters import TmdParameters

    job = _job(controller="C2", tmd=TmdParameters(rotor_model=rotor_model))
    built = build_model(job.bridge_parameters, job.device, job.shaker, job.settings)
    assert accelerometer_from_qacc(built)
    m, d = built.model, mujoco.MjData(built.model)
    rng = np.random.default_rng(1)
    read = np.zeros((3000, 2))
    for k in range(len(read)):
        mujoco.mj_step1(m, d)
        d.ctrl[:] = 50.0 * rng.standard_normal(m.nu)
        mujoco.mj_step2(m, d)
        read[k] = d.sensordata[built.sensor_armature_acceleration], d.qacc[built.deck_dof] + d.qacc[built.armature_dof]
    assert np.all(read[:, 0] == read[:, 1]) and np.ptp(read[:, 0]) > 1.0


def test_record_tasks_are_consecutive_twinplant_runs():
    """A RecordTask (runs of fixed durations, frequency and Fw changing between them, as the experiment's
    force tracking cases and transient) records what consecutive TwinPlant.run calls record, to the bit."""
    from twin.engine.batch import RecordTask
    from twin.engine.factory import make_plant

    runs = [(2.92, 230.0, 1.5, False), (2.92, 230.0, 1.0, True), (3.1, 150.0, 1.0, True)]
    jobs = [_job(controller="C2", damping_gain=0.7), replace(_job(controller="C1", damping_gain=0.7), damper="ideal", supervisor=None,
                                                             start="warm")]
    tasks = [RecordTask(job, runs) for job in jobs]
    run_batch([], tasks, progress=False)
    for job, task in zip(jobs, tasks):
        plant = make_plant(job)
        plant.reset()
        for (frequency, fw, duration, keep), window in zip(runs, task.outcome):
            rec = plant.run(frequency, fw, duration)
            assert (window is None) == (not keep)
            if keep:
                names = [k for k in window if k != "law"]
                assert len(names) == (14 if job.damper == "mr" else 7)  # the stop force too
                for name in names:
                    np.testing.assert_array_equal(window[name], getattr(rec, name), err_msg=name)
                assert window["law"].estimated_frequency == plant.controller.estimated_frequency
