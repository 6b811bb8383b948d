"""The MR-STMD's end stops (twin.plant.end_stops): the contact force's own laws, the stops against an independent
integration, the energy they take, every engine the same, and a run in contact going on where it used to end."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from twin.engine.factory import make_plant
from twin.engine.jobs import FrfJob
from twin.plant.end_stops import contact_measures, end_stop_force
from twin.plant.modal import modal_matrices
from twin.plant.parameters import (STOP_STEP_LIMIT, TMD_PRESETS, ParameterError, SimulationSettings, TmdParameters)
from twin.plant.record import SimulationError

TMD = TmdParameters()
K_S, C_S, TRAVEL = TMD.stop_stiffness, TMD.stop_damping, TMD.travel


@settings(max_examples=300, deadline=None)
@given(st.floats(-0.3, 0.3), st.floats(-5.0, 5.0))
def test_the_stop_force_is_zero_inside_the_travel_pushes_only_and_is_odd(stroke, velocity):
    force = end_stop_force(stroke, velocity, TRAVEL, K_S, C_S)
    if abs(stroke) <= TRAVEL:
        assert force == 0.0
    elif stroke > TRAVEL:  # the upper buffer pushes the mass down (+f on the deck, -f on the mass), never pulls
        assert force >= 0.0 and force == max(0.0, K_S * (stroke - TRAVEL) + C_S * velocity)
    else:
        assert force <= 0.0 and force == min(0.0, K_S * (stroke + TRAVEL) + C_S * velocity)
    assert end_stop_force(-stroke, -velocity, TRAVEL, K_S, C_S) == -force
    assert end_stop_force(stroke, velocity, TRAVEL, 0.0, C_S) == 0.0  # no stops


def test_the_stops_are_the_device_s_scaled_with_it():
    """k_s and c_s follow the device: the contact frequency is the same multiple of the TMD's own on the prototype
    and the full-scale unit, the damping ratio of the contact the same."""
    for tmd in TMD_PRESETS.values():
        omega_tmd = 2 * math.pi * tmd.natural_frequency
        assert tmd.stop_stiffness == pytest.approx(tmd.stop_stiffness_ratio * tmd.spring_stiffness, rel=1e-12)
        assert tmd.stop_frequency / omega_tmd == pytest.approx(math.sqrt(tmd.stop_stiffness_ratio), rel=1e-12)
        assert tmd.stop_damping / (2 * math.sqrt(tmd.stop_stiffness * tmd.effective_mass)) == pytest.approx(
            tmd.stop_damping_ratio, rel=1e-12)
    off = replace(TMD, end_stops=False)
    assert off.stop_stiffness == 0.0 and off.stop_damping == 0.0 and off.stroke_limit == TMD.travel
    assert TMD.stroke_limit == TMD.spring_length


def test_a_timestep_that_cannot_resolve_a_contact_is_refused_naming_the_limit():
    limit = STOP_STEP_LIMIT / TMD.stop_frequency
    with pytest.raises(ParameterError, match=r"^simulation.timestep = 0.002 s is out of range for the MR-STMD's end "
                                             rf"stops .*allowed: <= {limit:.4g} s"):
        make_plant(FrfJob(settings=SimulationSettings(timestep=0.002, control_period=0.002)))
    make_plant(FrfJob(settings=SimulationSettings(timestep=0.002, control_period=0.002),
                      tmd=replace(TMD, end_stops=False)))  # without stops the step is the user's


def _reference(job, duration):
    """The modal 2-DOF under Fw sin(omega t) with the stops' force as a continuous function of the state, by scipy's
    DOP853 at tight tolerances and steps far below the contact's period (an integrator independent of both
    plants)."""
    mass, damping, stiffness = modal_matrices(job.bridge_parameters, job.tmd, passive_damping=job.passive_damping)
    inverse = np.linalg.inv(mass)
    omega, fw, tmd = 2 * math.pi * 3.0, job.force_amplitude, job.tmd

    def rhs(t, z):
        q, v = z[:2], z[2:]
        f = end_stop_force(q[1], v[1], tmd.travel, tmd.stop_stiffness, tmd.stop_damping)
        load = np.array([fw * math.sin(omega * t), -f])  # +f on the deck, -f on the mass: -f on x_d alone
        return np.concatenate([v, inverse @ (load - damping @ v - stiffness @ q)])

    h = job.settings.timestep
    times = h * np.arange(int(round(duration / h)))
    return solve_ivp(rhs, (0, times[-1]), np.zeros(4), method="DOP853", t_eval=times, rtol=1e-10, atol=1e-12,
                     max_step=2e-4)


def test_the_stops_hold_the_mass_as_an_independent_integration_does_and_the_twin_agrees():
    """An under-damped classical TMD (0.1 c2) under 2 kN at 3 Hz from rest hits its stops within a second: the modal
    plant (its held stop force at the step's mid-point) and the MuJoCo twin (MuJoCo's semi-implicit step) agree with
    the continuous contact integrated by scipy on how deep the mass goes into the buffers, how many contacts there
    are and what the deck does."""
    job = FrfJob(controller="passive", damping_gain=0.1, force_amplitude=2000.0)
    duration = 3.0
    reference = _reference(job, duration)
    x1_ref, xd_ref, vd_ref = reference.y[0], reference.y[1], reference.y[3]
    stop_ref = np.array([end_stop_force(x, v, TRAVEL, K_S, C_S) for x, v in zip(xd_ref, vd_ref)])
    ref = contact_measures(xd_ref, stop_ref, TRAVEL, job.settings.timestep)
    depth_ref = np.max(np.abs(xd_ref)) - TRAVEL
    assert ref["stop_contacts"] >= 4 and depth_ref > 1e-3
    # at 1 ms (contact frequency x step 0.28) the deepest contact is 1.0-1.6 % shallower than the continuous one,
    # the peak stop force 4 % higher; the deck's peak within 0.2 % (at 0.25 ms: 0.1 %, 0.5-1 %, 0.05 %)
    for name in ("modal", "twin"):
        plant = make_plant(replace(job, plant=name))
        plant.reset()
        rec = plant.run(3.0, job.force_amplitude, duration)
        got = contact_measures(rec.stroke, rec.stop_force, TRAVEL, job.settings.timestep)
        assert got["stop_contacts"] == ref["stop_contacts"], name
        assert np.max(np.abs(rec.stroke)) - TRAVEL == pytest.approx(depth_ref, rel=0.025), name
        assert got["stop_force_peak_n"] == pytest.approx(ref["stop_force_peak_n"], rel=0.06), name
        assert np.max(np.abs(rec.deck_displacement)) == pytest.approx(np.max(np.abs(x1_ref)), rel=0.004), name


def test_the_energy_balance_closes_with_the_work_the_stops_take():
    """The balance of twin validate (the work of the disturbing force against the deck's and the damper's
    dissipation, the stops' work and MuJoCo's stored energy) closes as well with contacts as without: its residual
    is the bookkeeping's end term h/2 k x xdot of each explicit spring, which grows with the stored energy, so the run
    is long enough for the work to dominate."""
    from twin.studies.validation import energy_balance

    balance = energy_balance(frequency_hz=3.0, duration=12.0, force_amplitude=4000.0)
    assert balance["end_stops_work_j"] > 0.05 * balance["work_disturbing_force_j"]
    assert balance["relative_error"] < 0.005
    quiet = energy_balance(frequency_hz=3.0, duration=4.0, force_amplitude=100.0)
    assert quiet["end_stops_work_j"] == 0.0


def test_the_compiled_block_and_the_python_loop_give_the_same_bits_in_contact(counted_blocks):
    """The end stops are a stage of the one tick: the compiled block and the Python loop run it to the bit. The
    compiled block must have run it (a block that diverges, as one with the stop's force of the wrong sign does,
    hands its run to the loop, whose bits would then agree trivially)."""
    job = FrfJob(controller="passive_emulated", damping_gain=0.1, force_amplitude=2000.0)
    records = []
    for compiled in (True, False):
        plant = make_plant(job)
        plant.compiled_path = compiled
        plant.reset()
        records.append(plant.run(3.0, 2000.0, 2.0))
        if compiled:
            assert counted_blocks and all(counted_blocks), counted_blocks
    assert np.max(records[0].stop_force) > 0
    for name in ("stroke", "deck_displacement", "damper_force", "stop_force"):
        np.testing.assert_array_equal(getattr(records[0], name), getattr(records[1], name))


def test_without_stops_the_old_error_ends_the_run():
    job = FrfJob(controller="passive", damping_gain=0.1, force_amplitude=2000.0, tmd=replace(TMD, end_stops=False))
    plant = make_plant(job)
    plant.reset()
    with pytest.raises(SimulationError, match=r"left its travel at 3 Hz at t = .* exceeds tmd.travel = 0.11 m .*"
                                              r"tmd.end_stops = false"):
        plant.run(3.0, 2000.0, 3.0)
