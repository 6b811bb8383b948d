"""The vectorised control laws give, sample by sample, the numbers of the scalar controllers."""

import copy
import math

import numpy as np
import pytest

from controllers import Measurements, NoControl, PassiveViscous, c1, c2, c3
from controllers.vectorised import VectorisedController

NOMINAL = dict(primary_stiffness=656.48e3, nominal_mass_ratio=0.01566, bridge_angular_frequency=2 * math.pi * 3.145,
               tmd_mass=26.325, spring_stiffness=9966.0)


def _controllers():
    """One of every kind the batch runs, with the prototype's parameters."""
    return [
        c1(damping_gain=0.7, residual_force=2.0, **NOMINAL),
        c2(damping_gain=0.7, residual_force=2.0, **NOMINAL),
        c3(damping_gain=1.0, residual_force=4.0, **NOMINAL),
        c2(damping_gain=0.5, residual_force=0.0, frequency_source="known", **NOMINAL),
        c3(damping_gain=0.7, residual_force=2.0, frequency_source="known", **NOMINAL),
        c1(damping_gain=1.0, residual_force=2.0, amplitude_method="integral", **NOMINAL),
        PassiveViscous(300.0),
        NoControl(),
    ]


def _strokes(rng, slots, samples, dt=1e-3):
    """Strokes with a growing amplitude, a frequency step, noise of 0.05 mm (inside the 0.1 mm band, so
    noise alone never confirms a crossing) and an offset: what the estimators must survive."""
    t = np.arange(samples) * dt
    frequency = np.where(t < samples * dt / 2, 2.9, 3.4)[:, None] * rng.uniform(0.95, 1.05, slots)
    phase = np.cumsum(2 * math.pi * frequency * dt, axis=0)
    amplitude = 8e-3 * (1 - np.exp(-t / 1.5))[:, None]
    x = amplitude * np.sin(phase) + 2e-4 + 5e-5 * rng.standard_normal((samples, slots))
    v = np.gradient(x, dt, axis=0)
    v[::97] = 0.0  # exact zero velocity: sgn(0) = 0 in (1)
    return x, v, 2 * math.pi * frequency


@pytest.mark.parametrize("seed", [0, 1])
def test_vectorised_law_equals_each_scalar_controller_sample_by_sample(seed):
    rng = np.random.default_rng(seed)
    scalar = _controllers()
    slots = len(scalar)
    vectorised = VectorisedController(slots)
    for slot, controller in enumerate(scalar):
        vectorised.assign(slot, copy.deepcopy(controller))
        controller.reset()
    x, v, omega = _strokes(rng, slots, 6000)
    measurements = Measurements()
    corrected, stiffnesses = 0, set()
    for k in range(len(x)):
        for slot in range(slots):
            vectorised.set_known_frequency(slot, float(omega[k, slot]))
        forces = vectorised(x[k], v[k])
        for slot, controller in enumerate(scalar):
            measurements.stroke, measurements.stroke_velocity = float(x[k, slot]), float(v[k, slot])
            measurements.excitation_frequency = float(omega[k, slot])
            assert forces[slot] == controller(measurements), (k, slot)
        corrected += scalar[1].applied_stiffness != scalar[1].desired_stiffness
        stiffnesses.add(scalar[0].applied_stiffness)
    for slot, controller in enumerate(scalar[:6]):
        mirror = vectorised.slot_controller(slot)
        assert mirror.state == controller.state
        # its estimators are views of the vectorised rows: the same state as the scalar controller's own
        np.testing.assert_array_equal(mirror.amplitude_estimator.state, controller.amplitude_estimator.state)
        if controller.frequency_estimator is not None:
            np.testing.assert_array_equal(mirror.frequency_estimator.state, controller.frequency_estimator.state)
        assert mirror.amplitude_estimator.half_cycles == controller.amplitude_estimator.half_cycles > 30
    # the laws did change: C2 corrected its stiffness while F0 = 2 N constrained the small strokes, and
    # C1's stiffness followed its zero-crossing estimate of the frequency
    assert corrected > 100 and len(stiffnesses) > 10


def test_snapshot_and_restore_continue_exactly_and_slots_stay_independent():
    rng = np.random.default_rng(3)
    vectorised = VectorisedController(3)
    for slot in range(3):
        vectorised.assign(slot, c2(damping_gain=0.7, residual_force=2.0, **NOMINAL))
    x, v, _ = _strokes(rng, 3, 4000)
    for k in range(2000):
        vectorised(x[k], v[k])
    saved = vectorised.snapshot(1)
    ahead = [vectorised(x[k], v[k]).copy() for k in range(2000, 4000)]
    vectorised.restore(1, saved)
    vectorised.assign(2, PassiveViscous(100.0))  # another slot changes law meanwhile
    again = [vectorised(x[k], v[k]).copy() for k in range(2000, 4000)]
    np.testing.assert_array_equal(np.array(again)[:, 1], np.array(ahead)[:, 1])
    np.testing.assert_array_equal(np.array(again)[:, 2], 100.0 * v[2000:4000, 2])


def test_only_supported_controllers_are_accepted():
    class OwnLaw:  # a user's own Python controller runs on the plant's loop, not in a vectorised slot
        def reset(self):
            pass

        def __call__(self, measurements):
            return 0.0

    vectorised = VectorisedController(1)
    assert VectorisedController.supports(c1(damping_gain=1.0, amplitude_method="integral", **NOMINAL))
    assert not VectorisedController.supports(OwnLaw())
    with pytest.raises(ValueError, match="cannot be vectorised"):
        vectorised.assign(0, OwnLaw())
    with pytest.raises(ValueError, match="slots"):
        VectorisedController(0)
