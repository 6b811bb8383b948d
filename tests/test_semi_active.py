"""Physics checks of the control laws C1, C2, C3 (controllers.semi_active; docs/model.md §2, §4, §8).

The controllers are fed a synthetic harmonic stroke x_d = X sin(omega t), xdot_d = X omega cos(omega t)
at 1 kHz, tick by tick through one in-place ``Measurements`` object as the plants do. The ideal damper
(7)+(8) is applied here with the vectorised closed forms, so the loops the tests evaluate are the ones
the twin would see with ``twin.plant.dampers.IdealDamper``.

Nominal system (docs/model.md §1): m1 = 1681 kg, f1 = 3.145 Hz, k1 = m1 (2 pi f1)^2, m2 = 26.325 kg,
k2 = 9966 N/m, mu = m2/m1.
"""

from __future__ import annotations

import copy
import itertools
import math

import numpy as np
import pytest

from controllers import closed_forms as cf
from controllers.measurements import Measurements
from controllers.semi_active import (
    SemiActiveController,
    _corrected_friction,
    _corrected_stiffness,
    _desired_damping,
    _desired_stiffness,
    c1,
    c2,
    c3,
)

DT = 1e-3
M1 = 1681.0
F1 = 3.145
OMEGA1 = 2.0 * math.pi * F1
K1 = M1 * OMEGA1**2
M2 = 26.325
K2 = 9966.0
MU = M2 / M1

NOMINAL = dict(primary_stiffness=K1, nominal_mass_ratio=MU, bridge_angular_frequency=OMEGA1, tmd_mass=M2,
               spring_stiffness=K2)

# A 350 ms period (2.857 Hz, the paper's fA = 2.86 Hz to 0.1 %): one cycle is exactly 350 samples,
# and the turning points fall halfway between samples.
F_A = 1000.0 / 350.0
SAMPLES_A = 350


def make(law, *, damping_gain=0.7, residual_force=2.0, frequency_source="known", **overrides):
    """A controller for the nominal system."""
    return law(damping_gain=damping_gain, residual_force=residual_force, frequency_source=frequency_source,
               **NOMINAL, **overrides)


def drive(controller, frequency_hz, amplitude, duration, *, phase=0.0, start=0, measurements=None):
    """Feeds x_d = X sin(omega t + phase) at 1 kHz; returns (x, v, f_des) arrays of the ticks."""
    omega = 2.0 * math.pi * frequency_hz
    meas = measurements or Measurements()
    meas.excitation_frequency = omega
    n = round(duration / DT)
    x = np.empty(n)
    v = np.empty(n)
    f = np.empty(n)
    for i in range(n):
        t = (start + i) * DT
        meas.time = t
        meas.stroke = x[i] = amplitude * math.sin(omega * t + phase)
        meas.stroke_velocity = v[i] = amplitude * omega * math.cos(omega * t + phase)
        f[i] = controller(meas)
    return x, v, f


def ideal(force, velocity, residual_force):
    """The ideal damper: clipping (7), then the residual force (8)."""
    return np.asarray(cf.ideal_damper_force(cf.clipped_force(force, velocity), velocity, residual_force))


def targets(frequency_hz, amplitude, damping_gain=0.7):
    """k_des, c_des, Fc_des of (2)-(6) from the vectorised closed forms."""
    omega = 2.0 * math.pi * frequency_hz
    k_des = cf.desired_stiffness(K1, MU, omega, OMEGA1, K2)
    c_des = cf.desired_viscous_damping(damping_gain, M2, MU, omega, OMEGA1)
    return k_des, c_des, cf.desired_friction(c_des, omega, amplitude)


# ---------------------------------------------------------------------------------------------
# Scalar forms used in the loop = the vectorised closed forms
# ---------------------------------------------------------------------------------------------


def test_scalar_forms_agree_with_vectorised_closed_forms():
    omegas = 2.0 * math.pi * np.array([0.5, 2.6, 2.86, F1, 3.5, 3.8, 6.0])
    for omega in omegas:
        assert _desired_stiffness(K1, MU, omega, OMEGA1, K2) == pytest.approx(
            cf.desired_stiffness(K1, MU, omega, OMEGA1, K2), rel=1e-12, abs=1e-9)
        assert _desired_damping(0.7, M2, MU, omega, OMEGA1) == pytest.approx(
            cf.desired_viscous_damping(0.7, M2, MU, omega, OMEGA1), rel=1e-12)
    stiffnesses = [-5000.0, -1681.0, -1.0, 0.0, 1.0, 339.0, 4378.0]
    frictions = [0.0, 0.5, 2.0, 3.2, 10.0]
    strokes = [1e-4, 1e-3, 5e-3, 15e-3]
    residuals = [0.0, 2.0, 4.0]
    for k, fc, x, f0 in itertools.product(stiffnesses, frictions, strokes, residuals):
        assert _corrected_stiffness(k, fc, x, f0) == pytest.approx(
            cf.corrected_stiffness(k, fc, x, f0), rel=1e-12, abs=1e-9)
        omega = 18.0
        c_des = 4.0 * fc / (math.pi * omega * x)
        assert _corrected_friction(fc, k, x, f0, omega, c_des) == pytest.approx(
            cf.corrected_friction(fc, k, x, f0, omega, c_des), rel=1e-12, abs=1e-9)


# ---------------------------------------------------------------------------------------------
# (a) k_des of (2)-(3) follows the frequency
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("frequency_hz", [2.6, 2.86, F1, 3.5, 3.8])
def test_desired_stiffness_is_the_closed_form_at_the_known_frequency(frequency_hz):
    controller = make(c1)
    drive(controller, frequency_hz, 5e-3, 1.0)
    omega = 2.0 * math.pi * frequency_hz
    k_des, c_des, _ = targets(frequency_hz, 5e-3)
    assert controller.estimated_frequency == omega
    assert controller.desired_stiffness == pytest.approx(k_des, rel=1e-12, abs=1e-9)
    assert controller.desired_damping == pytest.approx(c_des, rel=1e-12)
    # Zero at omega1 (k2 is the Den Hartog spring: 9966 N/m matches mu k1 / (1 + mu)^2 to 0.01 %),
    # negative below, positive above: -3089 N/m at 2.6 Hz, +4378 N/m at 3.8 Hz.
    if frequency_hz == F1:
        assert abs(controller.desired_stiffness) < 2.0  # N/m, against k2 = 9966
    elif frequency_hz < F1:
        assert controller.desired_stiffness < -1000.0
    else:
        assert controller.desired_stiffness > 1000.0
    # The retuned MR-STMD has the Den Hartog frequency for the apparent mass ratio (docs/model.md §2).
    mu_w = MU * (omega / OMEGA1) ** 2
    assert math.sqrt((K2 + controller.desired_stiffness) / M2) == pytest.approx(
        omega / (1.0 + mu_w), rel=2e-4)  # 2e-4: k2 = 9966 is rounded


def test_known_frequency_change_updates_the_law_on_the_same_tick():
    controller = make(c2)
    meas = Measurements()
    drive(controller, 3.5, 5e-3, 1.0, measurements=meas)
    meas.excitation_frequency = 2.0 * math.pi * 2.86
    controller(meas)
    assert controller.desired_stiffness == pytest.approx(targets(2.86, 5e-3)[0], rel=1e-12)


def test_zero_crossing_estimate_converges_to_the_known_frequency_law():
    """From the nominal 3.145 Hz, the filtered estimate (tau = 5 s) reaches 3.5 Hz; then C2 applies
    what it would with the frequency known."""
    frequency_hz, amplitude = 3.5, 3e-3
    estimating = make(c2, frequency_source="zero_crossings")
    knowing = make(c2)
    _, _, f_est = drive(estimating, frequency_hz, amplitude, 40.0, phase=0.3)
    _, _, f_known = drive(knowing, frequency_hz, amplitude, 40.0, phase=0.3)
    omega = 2.0 * math.pi * frequency_hz
    # 11 % initial error times exp(-40 / 5) leaves 0.004 %.
    assert estimating.estimated_frequency == pytest.approx(omega, rel=1e-4)
    assert estimating.stroke_amplitude == pytest.approx(amplitude, rel=1e-4)
    assert estimating.desired_stiffness == pytest.approx(knowing.desired_stiffness, rel=1e-3)
    assert estimating.applied_stiffness == pytest.approx(knowing.applied_stiffness, rel=1e-3)
    # The case is constrained (k* = 1.60 k_des), so this is the corrected law that converged.
    assert knowing.applied_stiffness > 1.3 * knowing.desired_stiffness
    assert np.max(np.abs(f_est[-1000:] - f_known[-1000:])) < 1e-2  # N, on forces of about 10 N
    # The first tick used the initial estimate omega1 (k_des = -1.1 N/m, about 0) and the initial
    # X_d = 1 mm: almost pure friction.
    k_nominal, _, fc_nominal = targets(F1, 1e-3)
    assert f_est[0] == pytest.approx(k_nominal * amplitude * math.sin(0.3) + fc_nominal, rel=1e-12)
    assert abs(k_nominal) < 2.0


# ---------------------------------------------------------------------------------------------
# (b) C1 = k_des x + Fc_des sgn(xdot), with Fc_des of (4)
# ---------------------------------------------------------------------------------------------


def test_c1_force_is_desired_stiffness_plus_energy_equivalent_friction():
    amplitude = 5e-3
    controller = make(c1)
    drive(controller, F_A, amplitude, 3.5)  # 20 cycles
    x, v, f = drive(controller, F_A, amplitude, SAMPLES_A * DT, start=3500)
    k_des, c_des, _ = targets(F_A, amplitude)
    # X_d is the sampled peak of the last half cycle: low by at most 1 - cos(omega dt / 2) = 4e-5.
    assert controller.stroke_amplitude == pytest.approx(amplitude, rel=5e-5)
    assert controller.stroke_amplitude <= amplitude
    fc_des = math.pi / 4.0 * c_des * (2.0 * math.pi * F_A) * controller.stroke_amplitude
    assert controller.desired_friction == pytest.approx(fc_des, rel=1e-12)
    assert controller.applied_friction == controller.desired_friction
    assert controller.applied_stiffness == controller.desired_stiffness
    np.testing.assert_allclose(f, k_des * x + fc_des * np.sign(v), rtol=1e-10, atol=1e-10)
    # 3.19 N of friction, -8.49 N of spring force at the stroke ends.
    assert fc_des == pytest.approx(3.19, abs=0.01) and k_des * amplitude == pytest.approx(-8.49, abs=0.01)


# ---------------------------------------------------------------------------------------------
# (c), (d) C2 and C3 through the ideal damper, a constrained case (fA, F0 = 2 N, beta = 0.7, 5 mm)
# ---------------------------------------------------------------------------------------------


def _loop(law, amplitude=5e-3, residual_force=2.0):
    """One steady 350-sample cycle of the ideal damper force under ``law``."""
    controller = make(law, residual_force=residual_force)
    drive(controller, F_A, amplitude, 3.5)
    x, v, f_des = drive(controller, F_A, amplitude, SAMPLES_A * DT, start=3500)
    return controller, x, v, ideal(f_des, v, residual_force)


def test_the_fa_case_is_constrained():
    amplitude, f0 = 5e-3, 2.0
    k_des, _, fc_des = targets(F_A, amplitude)
    # Middle case of (17): Fc - |k| X < F0 < Fc + |k| X  (-5.2 N < 2 N < 11.6 N).
    assert fc_des - abs(k_des) * amplitude < f0 < fc_des + abs(k_des) * amplitude
    # Middle case of (26): F0 <= Fc_des < F0 + |k_des| X.
    assert f0 <= fc_des < f0 + abs(k_des) * amplitude


def test_c2_loop_has_the_desired_equivalent_stiffness_c1_loop_does_not():
    omega = 2.0 * math.pi * F_A
    controller2, x, _, force2 = _loop(c2)
    controller1, _, _, force1 = _loop(c1)
    k_des = controller2.desired_stiffness
    amplitude, fc = controller2.stroke_amplitude, controller2.desired_friction
    # C2 asks for k* = 1.73 k_des (-2940 N/m against k_des = -1697 N/m), guard inactive. (A regression pin of this
    # case; (22) itself is checked against its definition in tests/test_closed_forms.py.)
    assert controller2.applied_stiffness == pytest.approx(1.732 * k_des, rel=1e-3)
    assert not controller2.guard_active
    k2_loop = cf.loop_equivalent_stiffness(x, force2)
    k1_loop = cf.loop_equivalent_stiffness(x, force1)
    # C2: the loop's energy-based stiffness (17) is k_des (observed error of the 1 kHz loop: 7e-5).
    assert k2_loop == pytest.approx(k_des, rel=1e-3)
    # C1: the loop has the constrained stiffness of (17), 37 % short of k_des.
    k1_closed = cf.equivalent_stiffness(k_des, fc, amplitude, 2.0)
    assert k1_loop == pytest.approx(k1_closed, rel=1e-3)
    assert (k_des - k1_loop) / k_des == pytest.approx(0.370, abs=0.005)  # regression pin: the 37 % of this case
    # The price of C2 (docs/model.md §4): more damping than asked for, 1.98 c_des against C1's 1.49 c_des: each
    # loop's damping (18) is that of the closed form (18) for the stiffness and friction the law applied.
    c_des = controller2.desired_damping
    for controller, force in ((controller2, force2), (controller1, force1)):
        closed = cf.equivalent_damping(controller.applied_stiffness, controller.applied_friction, amplitude, 2.0, omega)
        assert cf.loop_equivalent_damping(x, force, omega) == pytest.approx(closed, rel=1e-3)
    assert cf.loop_equivalent_damping(x, force2, omega) / c_des == pytest.approx(1.975, abs=0.01)  # regression pins
    assert cf.loop_equivalent_damping(x, force1, omega) / c_des == pytest.approx(1.493, abs=0.01)


def test_c3_loop_has_the_desired_equivalent_damping():
    omega = 2.0 * math.pi * F_A
    controller3, x, _, force3 = _loop(c3)
    _, _, _, force1 = _loop(c1)
    c_des = controller3.desired_damping
    # Feasible (middle case of (26)); Fc* is about 0: the clipped spring and F0 already dissipate
    # almost all of c_des, so the friction part nearly vanishes (it is even slightly negative).
    assert controller3.applied_friction == pytest.approx(-0.144, abs=0.005)  # regression pin ((26): test_closed_forms)
    assert controller3.applied_stiffness == controller3.desired_stiffness
    # Observed error of the 1 kHz loop: 3e-5.
    assert cf.loop_equivalent_damping(x, force3, omega) == pytest.approx(c_des, rel=1e-3)
    # C1 dissipates 49 % more than c_des asks for in the same case.
    c1_loop = cf.loop_equivalent_damping(x, force1, omega)
    assert c1_loop / c_des == pytest.approx(1.493, abs=0.01)  # regression pin (the same case's C1 above)
    # The price of C3: its equivalent stiffness (17) with Fc* is 72 % short of k_des (C1: 37 %).
    k3 = cf.loop_equivalent_stiffness(x, force3)
    assert k3 == pytest.approx(cf.equivalent_stiffness(controller3.applied_stiffness, controller3.applied_friction,
                                                       controller3.stroke_amplitude, 2.0), rel=1e-3)  # (17)
    assert k3 / controller3.desired_stiffness == pytest.approx(0.279, abs=0.005)  # regression pin
    assert abs(k3) < abs(cf.loop_equivalent_stiffness(x, force1)) < abs(controller3.desired_stiffness)


def test_c3_infeasible_case_gives_the_least_damping_reachable():
    """Fc_des < F0 (case iii of (26), 2.6 Hz, 1 mm): Fc* = F0 - |k_des| X; c_equiv = 4 F0/(pi omega X)."""
    frequency_hz, amplitude, f0 = 2.6, 1e-3, 2.0
    omega = 2.0 * math.pi * frequency_hz
    controller = make(c3, residual_force=f0)
    drive(controller, frequency_hz, amplitude, 2.0)
    assert controller.desired_friction < f0
    assert controller.applied_friction == pytest.approx(f0 - abs(controller.desired_stiffness)
                                                        * controller.stroke_amplitude, rel=1e-12)
    x, v, f = drive(controller, frequency_hz, amplitude, 10 * 0.385, start=2000)  # ~10 cycles
    cycle = slice(0, round(1.0 / frequency_hz / DT))
    c_loop = cf.loop_equivalent_damping(x[cycle], ideal(f, v, f0)[cycle], omega)
    # Residual force alone: 4 F0/(pi omega X) = 155.9 N s/m, against c_des = 37.5 N s/m.
    assert c_loop == pytest.approx(4.0 * f0 / (math.pi * omega * amplitude), rel=1e-3)
    assert c_loop > 4.0 * controller.desired_damping


# ---------------------------------------------------------------------------------------------
# (e) inside the unconstrained band, C1 = C2 = C3 exactly
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("frequency_hz", [3.08, F1, 3.2])
def test_laws_are_identical_where_no_constraint_is_active(frequency_hz):
    amplitude, f0 = 10e-3, 2.0
    k_des, _, fc_des = targets(frequency_hz, amplitude)
    assert f0 <= fc_des - abs(k_des) * amplitude  # unconstrained case of (17), (22), (26)
    forces = []
    for law in (c1, c2, c3):
        controller = make(law, residual_force=f0)
        forces.append(drive(controller, frequency_hz, amplitude, 3.0)[2])
        assert controller.corrections_active
        assert controller.applied_stiffness == controller.desired_stiffness
        assert controller.applied_friction == controller.desired_friction
    np.testing.assert_array_equal(forces[0], forces[1])
    np.testing.assert_array_equal(forces[0], forces[2])


# ---------------------------------------------------------------------------------------------
# (f) the guard (docs/model.md §8)
# ---------------------------------------------------------------------------------------------


def test_guard_is_inactive_in_the_representative_steady_cases():
    """Nominal bridge, F0 = 2 N, beta = 0.7, 2.6-3.8 Hz, X_d = 1-15 mm: C2 applies k* of (22) itself."""
    lowest_ratio, corrected_cases = math.inf, 0
    for frequency_hz in np.arange(2.6, 3.8001, 0.1):
        for amplitude in (1e-3, 2e-3, 5e-3, 10e-3, 15e-3):
            controller = make(c2, residual_force=2.0)
            drive(controller, frequency_hz, amplitude, 1.2)
            k_des = controller.desired_stiffness
            unguarded = cf.corrected_stiffness(k_des, controller.desired_friction,
                                               controller.stroke_amplitude, 2.0)
            assert controller.corrections_active
            assert not controller.guard_active
            assert controller.applied_stiffness == pytest.approx(unguarded, rel=1e-12, abs=1e-9)
            corrected_cases += controller.applied_stiffness != k_des
            lowest_ratio = min(lowest_ratio, (K2 + controller.applied_stiffness) / K2)
    # Most of the grid is constrained (the correction acts), and the tightest case, 2.6 Hz at 1 mm,
    # asks for a net stiffness of 10.1 % of k2, just above the default bound of 10 %.
    assert corrected_cases >= 45  # regression pins of this grid ((22): tests/test_closed_forms.py)
    assert lowest_ratio == pytest.approx(0.101, abs=0.001)


def test_guard_bounds_the_corrected_stiffness_at_tiny_strokes():
    """F0 = 4 N, X_d = 0.1 mm: (22) asks for k* = -5.9 k2 at 2.6 Hz and +6.2 k2 at 3.8 Hz."""
    amplitude, f0 = 1e-4, 4.0
    for frequency_hz, bound in ((2.6, -0.9 * K2), (3.8, 2.0 * K2)):
        controller = make(c2, residual_force=f0, hysteresis=1e-5, minimum_amplitude=1e-5)
        x, v, f = drive(controller, frequency_hz, amplitude, 2.0)
        unguarded = cf.corrected_stiffness(controller.desired_stiffness, controller.desired_friction,
                                           controller.stroke_amplitude, f0)
        assert abs(unguarded) > 5.5 * K2  # ~ 2 (F0 - Fc) / X_d: (22) blows up
        assert controller.guard_active
        assert controller.applied_stiffness == pytest.approx(bound, rel=1e-12)
        net = K2 + controller.applied_stiffness
        assert 0.1 * K2 * (1 - 1e-12) <= net <= 3.0 * K2 * (1 + 1e-12)
        assert np.all(np.isfinite(f))
        assert np.max(np.abs(f)) <= abs(bound) * amplitude + abs(controller.desired_friction) + 1e-12
    # The bounds are parameters: a 30 % net-stiffness floor is k* >= -0.7 k2.
    strict = make(c2, residual_force=f0, hysteresis=1e-5, minimum_amplitude=1e-5,
                  minimum_net_stiffness_ratio=0.3)
    drive(strict, 2.6, amplitude, 2.0)
    assert strict.applied_stiffness == pytest.approx(-0.7 * K2, rel=1e-12)
    assert strict.stiffness_bounds == pytest.approx((-0.7 * K2, 2.0 * K2))


def test_stroke_amplitude_is_floored():
    controller = make(c2, residual_force=4.0, hysteresis=1e-5)  # floor 0.1 mm
    drive(controller, 2.6, 3e-5, 2.0)
    assert controller.stroke_amplitude == 1e-4
    assert math.isfinite(controller.corrected_stiffness)


# ---------------------------------------------------------------------------------------------
# (g) start-up from rest
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("initial_amplitude", [1e-3, 0.0])
def test_start_up_from_rest_is_finite_and_uncorrected(initial_amplitude):
    f0, omega = 4.0, 2.0 * math.pi * F_A
    estimating = make(c2, residual_force=f0, frequency_source="zero_crossings",
                      initial_amplitude=initial_amplitude)
    reference = make(c1, residual_force=f0, frequency_source="zero_crossings",
                     initial_amplitude=initial_amplitude)
    meas = Measurements(excitation_frequency=omega)
    forces, forces_c1, active = [], [], []
    for i in range(8000):  # 1 s at rest, then a stroke growing to 5 mm over 3 s, then steady
        t = i * DT
        envelope = 0.0 if t < 1.0 else 5e-3 * min((t - 1.0) / 3.0, 1.0)
        meas.time = t
        meas.stroke = envelope * math.sin(omega * (t - 1.0))
        meas.stroke_velocity = envelope * omega * math.cos(omega * (t - 1.0))
        forces.append(estimating(meas))
        forces_c1.append(reference(meas))
        active.append(estimating.corrections_active)
    forces, forces_c1, active = np.array(forces), np.array(forces_c1), np.array(active)
    assert np.all(np.isfinite(forces))
    assert np.all(forces[:1000] == 0.0)  # at rest: no stroke, no velocity, no force
    # Until four half cycles are complete, C2 applies C1.
    assert not active[1200] and active[-1]
    np.testing.assert_array_equal(forces[~active], forces_c1[~active])
    assert estimating.state["half_cycles"] >= 4 * 2 * F_A
    assert np.max(np.abs(forces)) < 30.0  # N


# ---------------------------------------------------------------------------------------------
# (h) reset, copies, names
# ---------------------------------------------------------------------------------------------


def test_reset_restores_the_initial_state():
    controller = make(c2, frequency_source="zero_crossings")
    initial = controller.state
    _, _, first = drive(controller, 2.86, 5e-3, 5.0, phase=0.2)
    assert controller.state != initial
    controller.reset()
    assert controller.state == initial
    _, _, second = drive(controller, 2.86, 5e-3, 5.0, phase=0.2)
    np.testing.assert_array_equal(first, second)


def test_deep_copy_continues_independently():
    controller = make(c3, frequency_source="zero_crossings")
    drive(controller, 3.5, 4e-3, 3.0)
    twin = copy.deepcopy(controller)
    _, _, original = drive(controller, 3.5, 4e-3, 2.0, start=3000)
    _, _, copied = drive(twin, 3.5, 4e-3, 2.0, start=3000)
    np.testing.assert_array_equal(original, copied)
    assert twin.amplitude_estimator is not controller.amplitude_estimator


def test_names_and_factories():
    for law, name, correction in ((c1, "C1", "none"), (c2, "C2", "stiffness"), (c3, "C3", "damping")):
        controller = make(law)
        assert controller.name == name and controller.correction == correction
        assert isinstance(controller, SemiActiveController)
        assert name in repr(controller)


# ---------------------------------------------------------------------------------------------
# (i) bad parameters
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("override, parameter", [
    (dict(damping_gain=-0.7), "damping_gain"),
    (dict(damping_gain=math.nan), "damping_gain"),
    (dict(correction="precise"), "correction"),
    (dict(frequency_source="fft"), "frequency_source"),
    (dict(residual_force=-2.0), "residual_force"),
    (dict(residual_force=math.inf), "residual_force"),
    (dict(primary_stiffness=0.0), "primary_stiffness"),
    (dict(nominal_mass_ratio=math.nan), "nominal_mass_ratio"),
    (dict(bridge_angular_frequency=-1.0), "bridge_angular_frequency"),
    (dict(tmd_mass=0.0), "tmd_mass"),
    (dict(spring_stiffness=math.nan), "spring_stiffness"),
    (dict(sample_period=0.0), "sample_period"),
    (dict(filter_time_constant=-5.0), "filter_time_constant"),
    (dict(initial_frequency=0.0), "initial_frequency"),
    (dict(minimum_amplitude=0.0), "minimum_amplitude"),
    (dict(minimum_net_stiffness_ratio=1.0), "minimum_net_stiffness_ratio"),
    (dict(minimum_net_stiffness_ratio=-0.1), "minimum_net_stiffness_ratio"),
    (dict(maximum_net_stiffness_ratio=1.0), "maximum_net_stiffness_ratio"),
    (dict(maximum_net_stiffness_ratio=math.nan), "maximum_net_stiffness_ratio"),
    (dict(startup_half_cycles=-1), "startup_half_cycles"),
    (dict(startup_half_cycles=2.5), "startup_half_cycles"),
    (dict(amplitude_method="mean"), "amplitude_method"),
])
def test_bad_parameters_raise_naming_the_parameter_and_range(override, parameter):
    arguments = dict(correction="stiffness", damping_gain=0.7, residual_force=2.0, **NOMINAL)
    arguments.update(override)
    with pytest.raises(ValueError, match=parameter) as error:
        SemiActiveController(**arguments)
    assert "allowed" in str(error.value)


def test_known_frequency_source_needs_the_excitation_frequency():
    controller = make(c1)
    with pytest.raises(ValueError, match="excitation_frequency"):
        controller(Measurements(stroke=1e-3, stroke_velocity=0.0))
    with pytest.raises(ValueError, match="excitation_frequency"):
        controller(Measurements(excitation_frequency=-1.0))


@pytest.mark.parametrize("frequency_source", ["known", "zero_crossings"])
@pytest.mark.parametrize("law", [c1, c2, c3])
def test_the_compiled_kernels_give_the_python_loops_forces(law, frequency_source):
    """The law's kernel form (controllers.kernels: the sample kernel's estimators and events, then the command
    kernel's (1)), as every engine runs it, gives the same f_des at every tick as the Python loop, over a stroke
    whose amplitude and frequency change (2.7 Hz at 6 mm, then 3.3 Hz at 2 mm), events included."""
    from controllers.kernels import KernelLaw

    python, compiled = (make(law, frequency_source=frequency_source, filter_time_constant=0.5) for _ in range(2))
    meas = Measurements()
    forces = {"python": [], "compiled": []}
    for f_hz, amplitude, start in ((2.7, 6e-3, 0), (3.3, 2e-3, 1500)):
        omega = 2.0 * math.pi * f_hz
        meas.excitation_frequency = omega
        compiled.prepare(omega)  # as the engines do before a run (a known frequency)
        for i in range(1500):
            t = (start + i) * DT
            meas.time, meas.stroke = t, amplitude * math.sin(omega * t)
            meas.stroke_velocity = amplitude * omega * math.cos(omega * t)
            forces["python"].append(python(meas))
            forces["compiled"].append(KernelLaw.__call__(compiled, meas))
    assert np.array_equal(forces["python"], forces["compiled"])
    assert python.state == compiled.state and python.state["half_cycles"] >= 15
    assert compiled.applied_stiffness != make(law, frequency_source=frequency_source).applied_stiffness


def test_the_edges_of_the_parameters_and_the_documented_defaults():
    """The ranges' edges are allowed (0 where '>= 0', inf for the upper guard, no start-up half cycle: the
    corrections at once); the defaults are the docstring's (F0 = 0, 1 kHz, a 5 s filter from omega1, X_d = 1 mm
    before the first half cycle, floored at 0.1 mm, a 0.1 mm band, peaks, net stiffness 0.1 to 3 k2, 4 half
    cycles)."""
    edges = SemiActiveController(correction="stiffness", damping_gain=0.0, residual_force=0.0, filter_time_constant=0.0,
                                 initial_amplitude=0.0, hysteresis=0.0, minimum_net_stiffness_ratio=0.0,
                                 maximum_net_stiffness_ratio=math.inf, startup_half_cycles=0, sample_period=1e-9,
                                 minimum_amplitude=1e-12, initial_frequency=1e-9,
                                 **dict(NOMINAL, primary_stiffness=1e-9, nominal_mass_ratio=1e-9,
                                        bridge_angular_frequency=1e-9, tmd_mass=1e-9, spring_stiffness=1e-9))
    assert edges.corrections_active and edges.stiffness_bounds == (-1e-9, math.inf)
    controller = c1(damping_gain=0.7, **NOMINAL)
    assert (controller.residual_force, controller.sample_period, controller.filter_time_constant) == (0.0, 1e-3, 5.0)
    assert controller.initial_frequency == OMEGA1 and controller.estimated_frequency == OMEGA1
    assert (controller.initial_amplitude, controller.minimum_amplitude, controller.hysteresis) == (1e-3, 1e-4, 1e-4)
    assert controller.stroke_amplitude == 1e-3 and controller.amplitude_method == "peak"
    assert controller.stiffness_bounds == pytest.approx((-0.9 * K2, 2.0 * K2), rel=1e-12)
    assert controller.startup_half_cycles == 4 and not controller.corrections_active
    assert controller.frequency_source == "zero_crossings" and controller.frequency_estimator is not None


def test_the_registry_design_takes_the_design_context():
    """design_semi_active (the registry's C1-C3): mu = m2 / m1 of the design bridge, F0 the context's unless given."""
    from controllers.registry import DesignContext
    from controllers.semi_active import design_semi_active

    context = DesignContext(primary_stiffness=K1, modal_mass=M1, bridge_angular_frequency=OMEGA1,
                            bridge_damping_ratio=0.005, tmd_mass=M2, spring_stiffness=K2, den_hartog_damping=78.0,
                            rated_force=40.0, residual_force=2.0)
    law = design_semi_active(context, correction="damping", damping_gain=0.7, frequency_source="known",
                             residual_force=None)
    assert law.name == "C3" and law.nominal_mass_ratio == pytest.approx(MU, rel=1e-15)
    assert law.residual_force == 2.0 and law.sample_period == context.control_period
    assert design_semi_active(context, correction="none", damping_gain=0.7, frequency_source="known",
                              residual_force=5.0).residual_force == 5.0


def test_the_corrected_stiffness_of_a_vanishing_desired_stiffness_under_a_larger_residual_force():
    """(22) as k_des -> 0 with F0 > Fc: k* -> sgn(k_des) (F0 - Fc) / X (the root of (22) with |k| X = 0), and 0 for
    k_des = 0 itself; here F0 - Fc = 1 N at X = 1 mm: +-1000 N/m (plus sqrt(2 (F0 - Fc) |k_des| / X), 5e-6 N/m at
    k_des = 1e-14 N/m)."""
    for k in (1e-20, 1e-14):
        assert _corrected_stiffness(k, 1.0, 1e-3, 2.0) == pytest.approx(1000.0, rel=1e-6)
        assert _corrected_stiffness(-k, 1.0, 1e-3, 2.0) == pytest.approx(-1000.0, rel=1e-6)
    assert _corrected_stiffness(0.0, 1.0, 1e-3, 2.0) == 0.0


def test_the_corrected_friction_near_the_residual_force_is_the_middle_case_of_26():
    """(26) with F0 <= Fc_des < F0 + |k| X (a 10 N/m stiffness at X = 1 mm, F0 = 2 N, Fc_des = 2.005 N and c_des of (4)):
    Fc* = F0 - |k| X + sqrt(|k| pi omega X^2 c_des - 4 |k| X F0) = 1.99 N + sqrt(2e-4) N, however small the root."""
    omega, amplitude, fc = 20.0, 1e-3, 2.005
    c_des = 4.0 * fc / (math.pi * omega * amplitude)  # (4)
    expected = 2.0 - 0.01 + math.sqrt(10.0 * math.pi * omega * amplitude**2 * c_des - 4.0 * 10.0 * amplitude * 2.0)
    assert expected == pytest.approx(1.99 + math.sqrt(2e-4), rel=1e-9)
    for k in (10.0, -10.0):
        assert _corrected_friction(fc, k, amplitude, 2.0, omega, c_des) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("parameter, unit", [("primary_stiffness", " N/m"), ("nominal_mass_ratio", ""),
                                             ("bridge_angular_frequency", " rad/s"), ("tmd_mass", " kg"),
                                             ("spring_stiffness", " N/m"), ("sample_period", " s"),
                                             ("initial_frequency", " rad/s"), ("minimum_amplitude", " m")])
def test_a_parameter_that_must_be_positive_is_refused_at_zero(parameter, unit):
    """The controller's own one-line refusal, with the unit (before an estimator would refuse it without)."""
    arguments = dict(correction="stiffness", damping_gain=0.7, residual_force=2.0, **NOMINAL)
    arguments[parameter] = 0.0
    with pytest.raises(ValueError) as refused:
        SemiActiveController(**arguments)
    assert str(refused.value) == f"{parameter} = 0.0{unit} is out of range; allowed: finite and > 0{unit}"


def test_the_corrections_start_at_the_startup_half_cycle_and_a_seeded_law_is_corrected():
    """C2 corrects from the startup_half_cycles-th completed half cycle on (4: not at 3); seed_steady_state puts the
    law (and the zero-crossing estimator) at the given omega_w and X_d with the corrections on, as k*_des of (22)."""
    omega = 2.0 * math.pi * 2.86
    for frequency_source in ("known", "zero_crossings"):
        controller = make(c2, frequency_source=frequency_source)
        assert controller.state["half_cycles"] == 0 and not controller.corrections_active
        controller.apply_estimates(omega, 5e-3, 3)
        assert not controller.corrections_active and controller.applied_stiffness == controller.desired_stiffness
        controller.apply_estimates(omega, 5e-3, 4)
        assert controller.corrections_active and controller.state["half_cycles"] == 4
        seeded = make(c2, frequency_source=frequency_source)
        seeded.seed_steady_state(omega, 5e-3)
        k_des, _, fc_des = targets(2.86, 5e-3)
        assert seeded.corrections_active and seeded.estimated_frequency == omega and seeded.stroke_amplitude == 5e-3
        assert seeded.corrected_stiffness == pytest.approx(float(cf.corrected_stiffness(k_des, fc_des, 5e-3, 2.0)),
                                                           rel=1e-12)
        if frequency_source == "zero_crossings":
            assert seeded.frequency_estimator.angular_frequency == pytest.approx(omega, rel=1e-12)


def test_the_known_frequency_and_the_upper_guard_are_refused_at_their_edges():
    controller = make(c1)
    with pytest.raises(ValueError, match="excitation_frequency = 0.0 rad/s is out of range; allowed: finite and > 0"):
        controller(Measurements(excitation_frequency=0.0))
    guarded = make(c2, maximum_net_stiffness_ratio=1.0 + 1e-9)  # just above 1: allowed
    assert guarded.stiffness_bounds[1] == pytest.approx(1e-9 * K2, rel=1e-6)
