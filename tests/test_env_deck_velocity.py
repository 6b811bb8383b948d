"""twin.env.load: the observed deck velocity xdot_1, and the switching laws that read it run as policies."""

import numpy as np
import pytest

from controllers import PassiveViscous
from controllers.groundhook import SwitchingController
from twin.env import load, policies
from twin.env.policies import ControllerPolicy
from twin.plant.dampers import IdealDamper
from twin.plant.laws import design_controller
from twin.plant.mr_damper import MrDamper
from twin.plant.parameters import (BRIDGE_PRESETS, DEFAULT_FORCE_AMPLITUDE, ParameterError, ShakerParameters,
                                   SimulationSettings, TmdParameters)
from twin.plant.sensors import SensorSuite
from twin.engine.simulation import TwinPlant

FREQUENCY, DURATION, RESIDUAL = 3.2, 2.0, 2.0  # Hz (near the coupled modes), s, N (the prototype's F0)


def run_episode(env, policy):
    steps = [env.reset()]
    while not steps[-1].last():
        steps.append(env.step(policy(steps[-1])))
    return steps


def column(steps, key):
    return np.array([float(s.observation[key]) for s in steps])


def plant_run(controller):
    """x1 [m] at every tick of the same law run in TwinPlant's own loop (the ideal damper, F0 = 2 N)."""
    plant = TwinPlant(BRIDGE_PRESETS["nominal"], TmdParameters(), ShakerParameters(), SimulationSettings(), controller,
                      IdealDamper(RESIDUAL))
    return plant.run(FREQUENCY, DEFAULT_FORCE_AMPLITUDE, DURATION).deck_displacement


class DeckAtRest(ControllerPolicy):
    """The policy as it was before the observation had deck_velocity: the controller saw xdot_1 = 0."""

    def __call__(self, time_step):
        observation = dict(time_step.observation, deck_velocity=np.zeros(()))
        return super().__call__(time_step._replace(observation=observation))


def test_velocity_ground_hook_policy_is_the_law_in_the_plants_loop_and_needs_the_deck_velocity():
    """At one tick per step the velocity ground hook (HIGH when xdot_d xdot_1 <= 0) run as a policy reproduces
    the same law in TwinPlant's loop, which reads the true xdot_1, to rounding (the pattern of the passive and C2
    policies). Seeing xdot_1 = 0 instead, the law is HIGH at every tick: it is the passive damper at C_HIGH
    (PassiveViscous, the same product c xdot_d), and the deck moves measurably otherwise."""
    env = load("harmonic", frequency_hz=FREQUENCY, episode_duration=DURATION, max_force=1e3, residual_force=RESIDUAL)
    tmd, bridge = env.physics.plant.tmd, env.task.bridge
    law = design_controller("groundhook_velocity", damping_gain=1.0, design_bridge=bridge, tmd=tmd,
                            residual_force=RESIDUAL, control_period=1e-3, frequency_source="zero_crossings")
    assert isinstance(law, SwitchingController) and law.high > law.low > 0
    reference = plant_run(law)
    scale = np.abs(reference).max()
    assert scale > 1e-4

    policy = policies.switching(env)
    assert (policy.controller.law, policy.controller.high, policy.controller.low) == (law.law, law.high, law.low)
    x1 = column(run_episode(env, policy)[:-1], "deck_displacement")
    assert np.max(np.abs(x1 - reference)) < 1e-9 * scale

    blind = column(run_episode(env, DeckAtRest(SwitchingController(law.law, law.high, law.low)))[:-1],
                   "deck_displacement")
    always_high = plant_run(PassiveViscous(law.high))
    assert np.max(np.abs(blind - always_high)) < 1e-9 * scale
    assert np.max(np.abs(blind - reference)) > 0.05 * scale


def test_observed_deck_velocity_is_the_physics_or_the_sensors_estimate():
    """Ideal damper: the observation's deck_velocity is physics.deck_velocity() (the deck joint's velocity) at
    every step, and the rate of the observed x1 from one tick to the next: MuJoCo's Euler-type integrators
    (implicitfast) update q+ = q + h v+, so (x1_k - x1_(k-1)) / h = xdot_1_k to rounding. Sensors (real_damper):
    it is the estimate a controller in TwinPlant's loop reads (an independent TwinPlant, SensorSuite of the
    episode's noise seed: the laser's x1 through the estimator),
    noisy (not the true xdot_1) but following it: its noise, about 1.1 mm/s rms for the laser's 5 um
    (twin.plant.sensors: 2.2 mm/s for 10 um), is a few per cent of the deck's velocity after 2 s.
    observe_excitation=False keeps it."""
    env = load("harmonic", frequency_hz=FREQUENCY, episode_duration=0.6, control_decimation=1)
    physics, step, true, observed = env.physics, env.reset(), [], []
    policy = policies.passive(env)
    while not step.last():
        step = env.step(policy(step))
        true.append(physics.deck_velocity())
        observed.append(float(step.observation["deck_velocity"]))
    assert observed == true and np.abs(true).max() > 1e-3
    x1 = column(run_episode(env, policy), "deck_displacement")
    v1 = column(run_episode(env, policy), "deck_velocity")
    assert env.physics.model.opt.integrator == 3  # mjINT_IMPLICITFAST
    difference = np.diff(x1) / env.physics.model.opt.timestep
    assert np.max(np.abs(difference - v1[1:])) < 1e-9 * np.abs(v1).max()
    assert list(load("harmonic", observe_excitation=False).observation_spec()) == [
        "time", "deck_displacement", "stroke", "stroke_velocity", "damper_force", "deck_velocity"]

    class Logged:
        """Holds 0.7 A and logs the deck velocity it is given."""

        def __init__(self):
            self.seen = []

        def reset(self):
            pass

        def __call__(self, measurements):
            self.seen.append(measurements.deck_velocity)
            return 0.7

    env = load("real_damper", seed=9, frequency_hz=3.0, episode_duration=2.0, control_decimation=5)
    physics, step, observed, true = env.physics, env.reset(), [], []
    while not step.last():
        step = env.step(np.array([0.7]))
        observed.append(float(step.observation["deck_velocity"]))
        true.append(physics.deck_velocity())
    held = Logged()
    suite = SensorSuite(sample_period=1e-3, seed=env.task.sensors.suite.seed)
    plant = TwinPlant(BRIDGE_PRESETS["nominal"], TmdParameters(), ShakerParameters(), SimulationSettings(), held,
                      MrDamper(sample_period=1e-3), sensors=suite)
    plant.run(3.0, DEFAULT_FORCE_AMPLITUDE, 2.0)
    in_loop = np.array(held.seen)[5::5]  # the readings at 5, 10, ..., 1995 ms, where the agent observes
    observed, true = np.array(observed[:-1]), np.array(true[:-1])  # the last step's reading is past the run
    assert np.max(np.abs(observed - in_loop)) <= 1e-9 * np.abs(in_loop).max()
    assert not np.array_equal(observed, true)
    assert np.sqrt(np.mean((observed - true) ** 2)) < 0.1 * np.sqrt(np.mean(true**2))


def test_switching_policy_rejects_an_unknown_law():
    with pytest.raises(ParameterError, match="law = 'C2' is unknown; allowed: groundhook_velocity"):
        policies.switching("harmonic", "C2")
