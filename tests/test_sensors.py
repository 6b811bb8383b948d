"""Sensor models (twin.plant.sensors) and their hook into the stepping loop."""

import math

import numpy as np
import pytest

from controllers import PassiveViscous
from controllers.measurements import Measurements
from twin.plant.dampers import IdealDamper
from twin.plant.parameters import ParameterError, ShakerParameters, SimulationSettings, TmdParameters, bridge_preset
from twin.plant.sensors import SensorParameters, SensorSuite
from twin.engine.simulation import TwinPlant

QUIET = SensorParameters(stroke_noise=0.0, force_noise=0.0, deck_noise=0.0, acceleration_noise=0.0)


def _feed(suite, values):
    m = Measurements()
    out = []
    for k, (x1, xd, vd, f, a) in enumerate(values):
        m.time = k * suite.sample_period
        suite.measure(m, x1, xd, vd, f, a)
        out.append((m.deck_displacement, m.stroke, m.stroke_velocity, m.damper_force, m.shaker_acceleration))
    return np.array(out)


def test_noise_levels_are_the_stated_ones_and_seeded():
    p = SensorParameters()
    zeros = [(0.0, 0.0, 0.0, 0.0, 0.0)] * 20000
    a = _feed(SensorSuite(p, seed=3), zeros)
    b = _feed(SensorSuite(p, seed=3), zeros)
    c = _feed(SensorSuite(p, seed=4), zeros)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    for column, level in ((0, p.deck_noise), (1, p.stroke_noise), (3, p.force_noise), (4, p.acceleration_noise)):
        assert np.std(a[:, column]) == pytest.approx(level, rel=0.03)  # 20000 samples: 0.5 % standard error
    # The observer's velocity noise: sigma times the energy of its impulse response from the LVDT reading
    # to v (the linear recursion of the module docstring run on a unit impulse), and below 2.5 mm/s.
    expected = p.stroke_noise * math.sqrt(sum(g * g for g in _observer_velocity_impulse_response(p)))
    assert np.std(a[1000:, 2]) == pytest.approx(expected, rel=0.05)
    assert np.std(a[1000:, 2]) < 2.5e-3
    # The filtered difference: y_k = (1 - alpha) y_k-1 + alpha (n_k - n_k-1)/h: the impulse response
    # 1, -alpha beta^(j-1) of (1 - z^-1)/(1 - beta z^-1), beta = 1 - alpha, has the energy 2/(2 - alpha).
    q = SensorParameters(velocity_estimator="filtered_difference")
    d = _feed(SensorSuite(q, seed=3), zeros)
    alpha = 1 - math.exp(-2 * math.pi * q.velocity_filter_hz * 1e-3)
    expected = q.stroke_noise * alpha / 1e-3 * math.sqrt(2 / (2 - alpha))
    assert np.std(d[1000:, 2]) == pytest.approx(expected, rel=0.05)


def _observer_velocity_impulse_response(p, h=1e-3, n=2000):
    """Velocity estimates of the g-h-k recursion (position, velocity, acceleration) for readings 1, 0, 0, ..."""
    theta = math.exp(-2 * math.pi * p.velocity_observer_hz * h)
    g, gv, ga = 1 - theta**3, 1.5 * (1 - theta) ** 2 * (1 + theta) / h, (1 - theta) ** 3 / h**2
    x = v = a = 0.0
    out = []
    for k in range(n):
        y = 1.0 if k == 0 else 0.0
        x, v = x + h * v + 0.5 * h * h * a, v + h * a
        r = y - x
        x, v, a = x + g * r, v + gv * r, a + ga * r
        out.append(v)
    return out


def test_observer_gains_put_the_error_dynamics_triple_pole_at_theta():
    """The closed-form g-h-k gains against the eigenvalues of the observer's error matrix (I - L C) A."""
    h, p = 1e-3, SensorParameters()
    theta = math.exp(-2 * math.pi * p.velocity_observer_hz * h)
    gains = np.array([1 - theta**3, 1.5 * (1 - theta) ** 2 * (1 + theta) / h, (1 - theta) ** 3 / h**2])
    a = np.array([[1, h, h * h / 2], [0, 1, h], [0, 0, 1]])
    error = (np.eye(3) - np.outer(gains, [1, 0, 0])) @ a
    np.testing.assert_allclose(np.poly(error), np.poly([theta] * 3), atol=1e-12)
    np.testing.assert_allclose(SensorSuite(p)._gains, gains, rtol=1e-12)


@pytest.mark.parametrize("frequency", [2.6, 3.1, 3.8])
def test_observer_velocity_has_no_phase_lag_at_the_bridge_frequencies(frequency):
    """The default estimate of xdot_d against the true velocity on a harmonic stroke: the first harmonic
    within 0.2 degree and 2 % (the filtered difference lags 3.5 degrees at 3 Hz, which turns 8 % of the
    emulated damping into a stiffness)."""
    x0, omega = 0.01, 2 * math.pi * frequency
    t = np.arange(6000) * 1e-3
    out = _feed(SensorSuite(QUIET), [(0.0, x, 0.0, 0.0, 0.0) for x in x0 * np.sin(omega * t)])
    tail, v = t[2000:], out[2000:, 2]
    periods = int(len(tail) * 1e-3 * frequency)
    n = int(round(periods / (frequency * 1e-3)))
    tail, v = tail[:n], v[:n]
    in_phase = 2 * np.mean(v * np.cos(omega * tail)) / (x0 * omega)
    quadrature = 2 * np.mean(v * np.sin(omega * tail)) / (x0 * omega)
    lag_deg = math.degrees(math.atan2(quadrature, in_phase))
    assert abs(lag_deg) < 0.2
    assert math.hypot(in_phase, quadrature) == pytest.approx(1.0, abs=0.02)


def test_saturation_at_the_ranges():
    out = _feed(SensorSuite(QUIET), [(0.1, -0.04, 0.0, 800.0, -1e3)])
    assert out[0, 0] == 0.025 and out[0, 1] == -0.025 and out[0, 3] == 500.0 and out[0, 4] == -490.0


def test_filtered_velocity_follows_a_harmonic_stroke_with_the_first_order_lag():
    f, x0 = 3.0, 0.01
    omega = 2 * math.pi * f
    t = np.arange(3000) * 1e-3
    stroke = x0 * np.sin(omega * t)
    quiet = SensorParameters(stroke_noise=0.0, force_noise=0.0, deck_noise=0.0, acceleration_noise=0.0,
                             velocity_estimator="filtered_difference")
    out = _feed(SensorSuite(quiet), [(0.0, x, 0.0, 0.0, 0.0) for x in stroke])
    velocity = out[1000:, 2]
    # Backward difference (half-step delay) then the low-pass: amplitude and phase of H(omega).
    lag = math.atan(omega / (2 * math.pi * 50.0)) + omega * 0.5e-3
    expected = x0 * omega * np.cos(omega * t[1000:] - lag) / math.hypot(1, omega / (2 * math.pi * 50.0))
    assert np.max(np.abs(velocity - expected)) < 0.01 * x0 * omega


def test_default_plant_is_unchanged_and_the_sensors_see_what_the_plant_records():
    args = (bridge_preset("nominal"), TmdParameters(), ShakerParameters(), SimulationSettings())
    bare = TwinPlant(*args, PassiveViscous(78.6), IdealDamper()).run(3.0, 230.0, 1.0)
    suite = SensorSuite(QUIET)
    plant = TwinPlant(*args, PassiveViscous(78.6), IdealDamper(), sensors=suite)
    suite.start_log()
    rec = plant.run(3.0, 230.0, 1.0)
    log = suite.take_log()
    np.testing.assert_array_equal(log["deck_displacement"], rec.deck_displacement)
    np.testing.assert_array_equal(log["stroke"], rec.stroke)
    # The accelerometer holds the previous step's acceleration: the shaking mass's, ms a = -disturbing force.
    ms = ShakerParameters().shaking_mass
    np.testing.assert_allclose(ms * log["shaker_acceleration"][1:], -rec.disturbing_force[:-1], atol=1e-9)
    # The controller saw the filtered LVDT velocity, so the run differs from the bare one only slightly.
    assert not np.array_equal(rec.deck_displacement, bare.deck_displacement)
    assert np.max(np.abs(rec.deck_displacement - bare.deck_displacement)) < 0.02 * np.max(np.abs(bare.deck_displacement))


def test_bad_parameters_are_named():
    with pytest.raises(ParameterError, match="stroke_noise"):
        SensorParameters(stroke_noise=-1.0)
    with pytest.raises(ParameterError, match="velocity_estimator"):
        SensorParameters(velocity_estimator="kalman")
    with pytest.raises(ParameterError, match="seed"):
        SensorSuite(seed=-2)
