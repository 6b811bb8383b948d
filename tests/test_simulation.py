"""The stepping loop: signs of the damper force, clear errors on instability and divergence."""

from dataclasses import replace

import numpy as np
import pytest

from controllers import NoControl, PassiveViscous
from twin.plant.dampers import IdealDamper
from twin.plant.parameters import BRIDGE_PRESETS, BridgeParameters, ShakerParameters, SimulationSettings, TmdParameters, den_hartog_damping
from twin.plant.record import SimulationError
from twin.engine.simulation import TwinPlant


class ConstantPlusViscous:
    """A test damper: a constant force plus viscous damping (not an MR damper: it may push)."""

    def __init__(self, constant, damping):
        self.constant, self.damping = constant, damping

    def reset(self):
        pass

    def force(self, command, stroke, stroke_velocity):
        return self.constant + self.damping * stroke_velocity


def make_plant(damper, controller=None, bridge=None, tmd=None, **kwargs):
    return TwinPlant(bridge or BRIDGE_PRESETS["nominal"], tmd or TmdParameters(), ShakerParameters(), SimulationSettings(),
                     controller or NoControl(), damper, **kwargs)


def test_a_positive_damper_force_pushes_the_mass_down_and_the_deck_up():
    """docs/model.md §8: +f on the deck, -f on the mass. Statically k2 x_d = -f and the deck's forces cancel."""
    force = 5.0
    plant = make_plant(ConstantPlusViscous(force, 200.0))
    rec = plant.run(3.0, 0.0, 20.0)
    late = rec.time > 15
    assert np.mean(rec.stroke[late]) == pytest.approx(-force / TmdParameters().spring_stiffness, rel=1e-3)
    assert abs(np.mean(rec.deck_displacement[late])) < 1e-3 * force / BRIDGE_PRESETS["nominal"].modal_stiffness
    # the first instant: the deck is pushed up (+f), the mass down (-f)
    assert rec.deck_displacement[20] > 0 and rec.stroke[20] < 0


def test_disturbing_force_reaches_the_deck_with_the_commanded_amplitude():
    plant = make_plant(IdealDamper(), PassiveViscous(den_hartog_damping(TmdParameters())))
    rec = plant.run(3.2, 150.0, 8.0)
    late = rec.time >= 3.0 - 1e-9  # 5 s = 16 whole periods, so the rms has no end effect
    amplitude = np.sqrt(2 * np.mean(rec.disturbing_force[late] ** 2))
    assert amplitude == pytest.approx(150.0, rel=5e-4)


def test_locked_mass_does_not_move_relative_to_the_deck():
    plant = make_plant(IdealDamper(), locked=True)
    rec = plant.run(3.12, 100.0, 5.0)
    # the lock is a stiff but soft constraint (solref 2 ms): a residual of the order of 1e-5 remains
    assert np.max(np.abs(rec.stroke)) < 1e-4 * np.max(np.abs(rec.deck_displacement))


def test_an_active_negative_damping_diverges_with_a_clear_error():
    """An active force that pumps energy in drives the mass through its end stops (the buffers crushed), and,
    without them, beyond the divergence limit: one line each, naming the time and the signal."""
    with pytest.raises(SimulationError, match=r"^the MR-STMD went through its end stops at 3 Hz at t = \d+\.\d+ s: "
                                              r"\|stroke x_d\| = .* exceeds tmd.spring_length = 0.22 m"):
        make_plant(ConstantPlusViscous(0.0, -1500.0)).run(3.0, 100.0, 30.0)
    no_stops = replace(TmdParameters(), end_stops=False)
    with pytest.raises(SimulationError, match=r"diverged at t = \d+\.\d+ s: \|(stroke x_d|deck displacement x1)\| = .* exceeds 1 m"):
        make_plant(ConstantPlusViscous(0.0, -1500.0), tmd=no_stops).run(3.0, 100.0, 30.0)


def test_a_numerically_unstable_model_raises_naming_the_time_and_the_warning(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo's own handler would log the warning to MUJOCO_LOG.TXT here
    stiff = BridgeParameters("stiff", 1681.0, 1e15, 0.004)
    with pytest.raises(SimulationError, match=r"(MuJoCo warned at t = \d+\.\d+ s: mjWARN_BADQACC)|(diverged at t =)"):
        make_plant(IdealDamper(), bridge=stiff).run(3.0, 100.0, 2.0)
    assert not list(tmp_path.iterdir())  # the twin's handler records it instead


def test_snapshot_and_restore_reproduce_a_run_exactly():
    plant = make_plant(IdealDamper(), PassiveViscous(80.0))
    plant.run(3.0, 100.0, 2.0)
    snapshot = plant.snapshot()
    first = plant.run(3.1, 100.0, 1.0)
    plant.restore(snapshot)
    second = plant.run(3.1, 100.0, 1.0)
    np.testing.assert_array_equal(first.deck_displacement, second.deck_displacement)
    np.testing.assert_array_equal(first.stroke, second.stroke)


def test_the_run_is_deterministic():
    runs = [make_plant(IdealDamper(2.0), PassiveViscous(80.0)).run(3.0, 100.0, 3.0) for _ in range(2)]
    np.testing.assert_array_equal(runs[0].stroke, runs[1].stroke)


def test_the_loop_steps_an_rk4_model_with_rk4():
    """MuJoCo's mj_step2 integrates with Euler whatever the model's integrator (it does not split RK4): under RK4 the
    loop's step is MuJoCo's whole RK4 step from the same state and controls, to the bit, and not the Euler step
    that mj_step1 + mj_step2 would take."""
    import mujoco

    plant = TwinPlant(BRIDGE_PRESETS["nominal"], TmdParameters(), ShakerParameters(), SimulationSettings(integrator="RK4"),
                      PassiveViscous(80.0), IdealDamper())
    assert plant.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    plant.run(3.0, 100.0, 0.5)  # moving
    before = mujoco.MjData(plant.model)
    mujoco.mj_copyData(before, plant.model, plant.data)
    plant.run(3.0, 100.0, plant.settings.timestep)  # one step, with the controls of the state it starts from
    whole, split = mujoco.MjData(plant.model), mujoco.MjData(plant.model)
    for data in (whole, split):
        mujoco.mj_copyData(data, plant.model, before)
        data.ctrl[:], data.qfrc_applied[:] = plant.data.ctrl, plant.data.qfrc_applied
    mujoco.mj_step(plant.model, whole)
    mujoco.mj_step1(plant.model, split)
    mujoco.mj_step2(plant.model, split)
    np.testing.assert_array_equal(plant.data.qpos, whole.qpos)
    np.testing.assert_array_equal(plant.data.qvel, whole.qvel)
    assert np.max(np.abs(split.qvel - whole.qvel)) > 1e-9  # the split's Euler step is another step
