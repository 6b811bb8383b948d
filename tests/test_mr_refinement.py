"""Refined FRF maxima with the real MR damper (sensors -> force law -> force tracking -> MR damper, eq. 28).

The search (twin.engine.stepped_sine.bounded_search) evaluates each frequency as the grid points are: a dwell
from the state at the grid maximum (physics, law, force tracking, damper, the sensors with their noise stream
and the accelerometer's held reading) and eq. (28) of its measured window. On the batch engine a slot answers
the search from the same snapshot with the same kernels, so its refined point is TwinPlant's to the bit."""

from dataclasses import asdict, replace

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from twin.engine.batch import run_batch
from twin.engine.jobs import FrfJob, _run_frf_on_plants, run_frf
from twin.engine.stepped_sine import REFINEMENT_TOLERANCE_HZ, SteadyStateCriterion
from twin.plant import modal

# short dwells (blocks of 0.4 s, at most 6 blocks): the points are not steady, which does not matter for the
# engines' agreement and keeps the search's dozen dwells cheap
SHORT = SteadyStateCriterion(block_duration=0.4, min_dwell=2.0, max_dwell=2.4)
TINY = SteadyStateCriterion(block_duration=0.2, min_dwell=1.0, max_dwell=1.2)


def _same(a, b):
    """Every field of the points and the refined peaks equal (NaN where both are NaN)."""
    for p, q in zip(a.points + a.peaks, b.points + b.peaks, strict=True):
        for key, value in asdict(p).items():
            other = asdict(q)[key]
            assert value == other or (value != value and other != other), (p.frequency_hz, key, value, other)


def _job(**kw):
    return FrfJob(**{"damper": "mr", "residual_force": 2.0, "criterion": SHORT, "refined_peaks": 1, **kw})


def test_a_restored_real_damper_plant_runs_as_it_would_have():
    """TwinPlant's snapshot holds the sensors (noise stream, velocity filters) and the accelerometer's held
    reading: a run after restore() is, to the bit and from its first tick, the run that followed the snapshot,
    whatever ran in between (another frequency, more noise drawn)."""
    from twin.engine.factory import make_plant

    plant = make_plant(_job(controller="C2", damping_gain=0.7, fmin=2.9, fmax=3.1, df=0.1))
    plant.reset()
    plant.run(3.0, 230.0, 1.0)
    snapshot = plant.snapshot()
    first = plant.run(3.05, 230.0, 0.5)
    plant.run(2.9, 230.0, 0.7)
    plant.restore(snapshot)
    second = plant.run(3.05, 230.0, 0.5)
    for name in ("deck_displacement", "measured_deck_displacement", "measured_shaker_acceleration",
                 "measured_stroke", "measured_damper_force", "coil_current"):
        np.testing.assert_array_equal(getattr(first, name), getattr(second, name), err_msg=name)
    assert first.measured_shaker_acceleration[0] != 0.0  # the held reading, not a reset's zero


@pytest.mark.parametrize("controller, gain, fmin, fmax, df, criterion", [
    ("C2", 0.7, 2.88, 2.92, 0.01, TINY),
    pytest.param("passive", 1.0, 2.95, 3.05, 0.05, SHORT, marks=pytest.mark.slow)])  # its maximum a new point
def test_a_real_damper_refinement_on_the_batch_is_twinplants(controller, gain, fmin, fmax, df, criterion):
    """Each round's points on their own slots, each from the grid maximum's snapshot: TwinPlant's numbers."""
    job = _job(controller=controller, damping_gain=gain, fmin=fmin, fmax=fmax, df=df, criterion=criterion)
    plant = _run_frf_on_plants(job, False)
    batched, = run_batch([job], segments=1, progress=False)
    assert len(plant.peaks) == len(batched.peaks) == 1
    _same(plant, batched)
    peak, i = batched.peaks[0], int(np.argmax(batched.column("amplitude_ratio")))
    assert batched.points[i - 1].frequency_hz < peak.frequency_hz < batched.points[i + 1].frequency_hz
    assert peak.amplitude_ratio >= batched.points[i].amplitude_ratio  # the rounds keep the best point found


def _peak_frequency(bridge, tmd, damping, stiffness, low, high):
    """The closed form's maximum (a linear TMD with damper damping and stiffness added) between low and high."""
    device = replace(tmd, spring_stiffness=tmd.spring_stiffness + stiffness)
    return minimize_scalar(lambda f: -modal.amplitude_ratio(f, bridge, device, passive_damping=damping),
                           bounds=(low, high), method="bounded", options={"xatol": 1e-7}).x


@pytest.mark.slow
def test_the_real_dampers_refined_passive_peak_is_the_ideal_dampers():
    """The experiments' passive TMD 1.0 c2 (nominal bridge, Fw 230 N) with the real damper (force tracking of
    c2 xdot_d, F0 = 2 N, eq. 28) and with the ideal one (c2 xdot_d asked at every tick, F0 = 0, eq. 27), each
    refined from its own grid. The refined maximum is a steady point inside its bracket and not below any grid
    point (within the steadiness tolerance: a point is steady when its block amplitudes agree to that). The
    two dampers differ, as linear TMDs, by the first-harmonic damping and stiffness of their force loops at
    the peak; the closed form with those moves the peak by |df|, and the two refined frequencies agree within
    |df| plus both searches' tolerance."""
    kw = dict(controller="passive_emulated", damping_gain=1.0, fmin=2.9, fmax=3.05, df=0.05, refined_peaks=1,
              design_bridge="nominal")
    ideal = run_frf(FrfJob(damper="ideal", residual_force=0.0, **kw), progress=False)
    real = run_frf(FrfJob(damper="mr", residual_force=2.0, **{**kw, "controller": "passive"}), progress=False)
    job = FrfJob(damper="mr", residual_force=2.0, **{**kw, "controller": "passive"})
    peaks = {}
    for name, result in (("ideal", ideal), ("real", real)):
        assert len(result.peaks) == 1, name
        peak, grid = result.peaks[0], result.column("amplitude_ratio")
        i = int(np.argmax(grid))
        assert 0 < i < len(grid) - 1, name  # an interior maximum, refined between its neighbours
        assert result.points[i - 1].frequency_hz <= peak.frequency_hz <= result.points[i + 1].frequency_hz, name
        assert peak.steady, name
        assert peak.amplitude_ratio >= grid.max() * (1 - job.criterion.tolerance), name
        peaks[name] = peak
    bridge, tmd = job.bridge_parameters, job.tmd
    low, high = real.points[0].frequency_hz, real.points[-1].frequency_hz
    predicted = [_peak_frequency(bridge, tmd, p.first_harmonic_damping_n_s_per_m, p.first_harmonic_stiffness_n_per_m,
                                 low, high) for p in (peaks["ideal"], peaks["real"])]
    shift = abs(predicted[1] - predicted[0])
    assert abs(peaks["real"].frequency_hz - peaks["ideal"].frequency_hz) <= shift + 2 * REFINEMENT_TOLERANCE_HZ
