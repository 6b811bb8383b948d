"""The modal simplification: closed forms against independent integrations and analytic limits."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers import NoControl, PassiveViscous
from twin.plant import modal
from twin.plant.dampers import IdealDamper
from twin.engine.stepped_sine import SteadyStateCriterion, frequency_grid, stepped_sine
from twin.plant.parameters import BRIDGE_PRESETS, SimulationSettings, TmdParameters, den_hartog_damping
from twin.engine import modal_plant

NOMINAL = BRIDGE_PRESETS["nominal"]
TMD = TmdParameters()
C2 = den_hartog_damping(TMD)


def test_bridge_alone_is_the_single_degree_of_freedom_oscillator():
    f = np.array([2.0, NOMINAL.natural_frequency, 4.0])
    r = f / NOMINAL.natural_frequency
    expected = 1 / np.sqrt((1 - r**2) ** 2 + (2 * NOMINAL.damping_ratio * r) ** 2)
    np.testing.assert_allclose(modal.amplitude_ratio(f, NOMINAL, None), expected, rtol=1e-12)
    assert modal.amplitude_ratio(NOMINAL.natural_frequency, NOMINAL, None) == pytest.approx(1 / (2 * 0.004))


def test_by_default_the_equations_are_those_of_spec_section_8():
    """docs/model.md §8: m1 x1'' + c1 x1' + k1 x1 = Fw + k2 x_d + f;  m2 (x1'' + x_d'') = -k2 x_d - f."""
    tmd = TmdParameters()
    m1, k1, c1, m2, k2 = NOMINAL.modal_mass, NOMINAL.modal_stiffness, NOMINAL.modal_damping, tmd.moving_mass, tmd.spring_stiffness
    for f in (2.9, 3.1, 3.3):
        w = 2 * math.pi * f
        # passive f = c xdot_d: solve the two equations of docs/model.md §8 for harmonic motion
        a = np.array([[k1 - m1 * w**2 + 1j * w * c1, -(k2 + 1j * w * C2)],
                      [-m2 * w**2, k2 + 1j * w * C2 - m2 * w**2]])
        x1 = np.linalg.solve(a, [1.0, 0.0])[0]
        assert modal.frequency_response(f, NOMINAL, tmd, passive_damping=C2) == pytest.approx(x1, rel=1e-12)


def test_closed_form_agrees_with_an_independent_runge_kutta_integration():
    """DOP853 integration of M q'' + C q' + K q = F sin(wt) to steady state vs the closed form."""
    mass, damping, stiffness = modal.modal_matrices(NOMINAL, TMD, passive_damping=C2)
    inverse = np.linalg.inv(mass)
    f = 3.05
    w = 2 * math.pi * f

    def rhs(t, y):
        q, v = y[:2], y[2:]
        return np.concatenate([v, inverse @ (np.array([math.sin(w * t), 0.0]) - damping @ v - stiffness @ q)])

    periods = 200
    t_end = periods / f
    window = np.linspace(t_end - 20 / f, t_end, 4001)
    sol = solve_ivp(rhs, (0, t_end), np.zeros(4), method="DOP853", rtol=1e-10, atol=1e-14, t_eval=window)
    amplitude = math.sqrt(2 * np.mean(sol.y[0, :-1] ** 2))
    assert amplitude == pytest.approx(abs(modal.frequency_response(f, NOMINAL, TMD, passive_damping=C2)), rel=1e-4)


def test_sampled_closed_form_tends_to_the_continuous_one_as_the_hold_shrinks():
    f = frequency_grid(2.8, 3.4, 0.05)
    continuous = modal.amplitude_ratio(f, NOMINAL, TMD, passive_damping=C2)
    errors = [np.max(np.abs(modal.sampled_amplitude_ratio(f, NOMINAL, TMD, passive_damping=C2, control_period=h)
                            / continuous - 1)) for h in (1e-3, 1e-4, 1e-5)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-4
    assert errors[1] == pytest.approx(errors[0] / 10, rel=0.1)  # first order in the hold period


def test_modal_plant_reproduces_the_sampled_closed_form():
    plant = modal_plant.ModalPlant(NOMINAL, TMD, SimulationSettings(), PassiveViscous(C2), IdealDamper())
    f = np.array([2.9, 3.0, 3.12, 3.25, 3.4])
    result = stepped_sine(plant, f, 100.0, NOMINAL.modal_stiffness, SteadyStateCriterion(tolerance=1e-5, min_dwell=30),
                          refine_peaks=False)
    exact = modal.sampled_amplitude_ratio(f, NOMINAL, TMD, passive_damping=C2, control_period=1e-3)
    np.testing.assert_allclose(result.column("amplitude_ratio"), exact, rtol=3e-4)


def test_modal_plant_with_continuous_damping_is_exact():
    plant = modal_plant.ModalPlant(NOMINAL, TMD, SimulationSettings(), NoControl(), IdealDamper(), passive_damping=C2)
    f = np.array([3.0, 3.2])  # 5 s windows of whole periods at 1 kHz sampling
    result = stepped_sine(plant, f, 100.0, NOMINAL.modal_stiffness, SteadyStateCriterion(tolerance=1e-6, min_dwell=40),
                          refine_peaks=False)
    np.testing.assert_allclose(result.column("amplitude_ratio"),
                               modal.amplitude_ratio(f, NOMINAL, TMD, passive_damping=C2), rtol=1e-5)


def test_locked_peak_is_found_by_the_refinement():
    plant = modal_plant.ModalPlant(NOMINAL, TMD, SimulationSettings(), NoControl(), IdealDamper(), locked=True)
    result = stepped_sine(plant, frequency_grid(3.06, 3.18, 0.02), 100.0, NOMINAL.modal_stiffness)
    m_locked = NOMINAL.modal_mass + TMD.block_mass
    zeta = NOMINAL.damping_ratio * math.sqrt(NOMINAL.modal_mass / m_locked)  # c1 is kept, the mass grows
    resonance = math.sqrt(NOMINAL.modal_stiffness / m_locked) / (2 * math.pi) * math.sqrt(1 - 2 * zeta**2)
    peak = 1 / (2 * zeta * math.sqrt(1 - zeta**2))
    assert result.maximum.frequency_hz == pytest.approx(resonance, rel=2e-4)
    assert result.maximum.amplitude_ratio == pytest.approx(peak, rel=5e-3)


@pytest.mark.parametrize("locked", [False, True])
def test_modal_plant_steps_the_exact_zero_order_hold_recurrence_to_the_bit(locked):
    """ModalPlant.run is z_k+1 = Phi z_k + gamma (f_act,k + f_stop,k) (twin.plant.modal.zero_order_hold_transition)
    to the last bit, written here with numpy's @ operator and elementwise arithmetic: C1 at gain 0.3 without F0 from
    rest under 2.5 kN, whose stroke reaches the end stops (their force, at the step's mid-point x_d + xdot_d h / 2,
    the end_stop_force kernel's value at every tick, 0 within the travel), and the locked 1-DOF model."""
    from twin.engine.jobs import FrfJob, make_plant
    from twin.plant.end_stops import end_stop_force

    job = FrfJob(controller="none" if locked else "C1", plant="modal", damping_gain=0.3)
    plant = make_plant(job)
    assert isinstance(plant, modal_plant.ModalPlant) and plant.ndof == (1 if locked else 2)
    frequency, force_amplitude, h = 3.05, 2500.0, plant.settings.control_period
    phi, gamma = modal.zero_order_hold_transition(plant.mass, plant.damping, plant.stiffness, 2 * math.pi * frequency,
                                                  force_amplitude, h)
    z = plant.state.copy()
    records = [plant.run(frequency, force_amplitude, 4.0), plant.run(frequency, force_amplitude, 0.5)]
    n = plant.ndof
    for rec in records:
        for k in range(len(rec.time)):
            xd, vd = (z[1], z[3]) if n == 2 else (0.0, 0.0)
            assert (rec.deck_displacement[k], rec.deck_velocity[k], rec.stroke[k], rec.stroke_velocity[k]) == (
                z[0], z[n], xd, vd)
            assert rec.disturbing_force[k] == force_amplitude * z[2 * n]
            stop = end_stop_force(xd + 0.5 * h * vd, vd, plant.tmd.travel, plant.tmd.stop_stiffness,
                                  plant.tmd.stop_damping) if n == 2 else 0.0
            assert rec.stop_force[k] == stop
            z = phi @ z + gamma * (rec.damper_force[k] + rec.stop_force[k])
    assert np.array_equal(plant.state, z)
    if not locked:
        assert np.count_nonzero(records[0].stop_force) > 100  # the stops were reached
    assert np.all(records[0].damper_force == 0.0) if locked else np.any(records[0].damper_force != 0.0)
