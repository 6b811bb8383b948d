"""twin.env.load under what an RL client does to it: the damper switched off (the end stops hold the mass and the
episode runs to its time limit; without stops the MR-STMD leaves its travel and the episode terminates, never
raises), pickling and deep copies, normalised actions, the observation bounds, and the device-bridge pairing."""

import copy
import math
import pickle
from dataclasses import replace

import dm_env
import numpy as np
import pytest

from twin.env import TASKS, load, make, policies
from twin.plant.parameters import (BRIDGE_PRESETS, DEFAULT_FORCE_AMPLITUDE, WOLGOGRAD_BRIDGE, ParameterError,
                                   SimulationSettings, TmdParameters)
from twin.plant.sensors import SensorParameters

SHORT = {"wolgograd": 8.0}
NO_STOPS = replace(TmdParameters(), end_stops=False)


def observations(steps):
    return np.array([[float(v) for v in s.observation.values()] for s in steps])


def locked_reward() -> float:
    """The steady reward per step of the nominal deck with the MR-STMD locked, at the locked resonance: minus the
    squared amplitude ratio k1 / (c1 omega_locked), c1 = 2 zeta1 m1 omega1, omega_locked^2 = k1 / (m1 + block)."""
    bridge = BRIDGE_PRESETS["nominal"]
    omega1 = 2 * math.pi * bridge.natural_frequency
    omega_locked = omega1 * math.sqrt(bridge.modal_mass / (bridge.modal_mass + TmdParameters().block_mass))
    ratio = bridge.modal_stiffness / (2 * bridge.damping_ratio * bridge.modal_mass * omega1 * omega_locked)
    return -ratio * ratio


# At 2.95 Hz, near the lower of the two resonances of the bridge with an undamped TMD, f1 (1 - sqrt(mu) / 2)
# = 3.145 (1 - 0.063) Hz, the stroke of the undamped MR-STMD grows past its 110 mm travel within 10-15 s.
def test_damper_off_is_an_episode_that_the_end_stops_hold():
    """Zero force at 2.95 Hz with the device's end stops: the mass reaches them and they hold it (within 5 % of the
    travel); the episode runs to its time limit (a truncation, discount 1) with finite rewards."""
    env = load("harmonic", seed=0, frequency_hz=2.95, episode_duration=20.0, control_decimation=100)
    steps = [env.reset()]
    while not steps[-1].last():
        steps.append(env.step(np.zeros(1)))
    assert len(steps) - 1 == env.task.steps_per_episode and steps[-1].discount == 1.0 and env.task.failure is None
    strokes = np.array([float(s.observation["stroke"]) for s in steps])
    travel = TmdParameters().travel
    assert travel < np.max(np.abs(strokes)) < 1.05 * travel
    assert np.all(np.isfinite([s.reward for s in steps[1:]]))


@pytest.mark.parametrize("task, off", [("harmonic", 0.0), ("real_damper", 0.0)])
def test_damper_off_without_stops_ends_the_episode_with_discount_zero_not_an_exception(task, off):
    """Zero force (zero current) at 2.95 Hz, the end stops removed: the stroke leaves the travel; the episode
    terminates (LAST, discount 0) before its time limit, the observation finite and inside the spec's bounds; the
    reward of that step scores the steps left at the locked MR-STMD's resonant response, Fw / (c1 omega_locked) with
    c1 = 2 zeta1 m1 omega1; the next step starts a new episode that runs normally."""
    env = load(task, seed=0, frequency_hz=2.95, episode_duration=20.0, control_decimation=100, tmd=NO_STOPS)
    steps = [env.reset()]
    while not steps[-1].last():
        steps.append(env.step(np.array([off])))
    last = steps[-1]
    assert last.step_type == dm_env.StepType.LAST and last.discount == 0.0
    assert len(steps) - 1 < env.task.steps_per_episode
    assert "left its travel" in env.task.failure and "exceeds tmd.travel = 0.11 m" in env.task.failure
    for key, spec in env.observation_spec().items():
        spec.validate(last.observation[key])
    assert all(s.discount == 1.0 for s in steps[1:-1])
    rewards = np.array([s.reward for s in steps[1:-1]])
    assert np.all(np.isfinite(rewards)) and np.all(rewards < 0)

    steps_left = env.task.steps_per_episode - (len(steps) - 1) + 1
    assert last.reward == pytest.approx(locked_reward() * steps_left, rel=1e-12)
    assert locked_reward() < 5 * rewards.min()  # a step of the locked device is far worse than any step that ran
    assert last.reward < rewards.sum()  # ending early never pays

    first = env.step(np.array([off]))
    assert first.first() and env.task.failure is None and env.physics.divergence is None
    assert env.physics.time() == 0.0
    following = env.step(np.array([1.0 if task == "real_damper" else 20.0]))
    assert following.mid() and following.discount == 1.0 and following.reward < 0


@pytest.mark.parametrize("plant", ["twin", "modal"])
def test_damper_off_ends_a_make_episode_the_same_way(plant):
    """make() (the hand-written dm_env environment, either plant), without stops: the same termination, the same
    reward."""
    env = make(plant=plant, frequency_hz=2.95, episode_duration=20.0, control_decimation=100, tmd=NO_STOPS)
    steps = [env.reset()]
    while not steps[-1].last():
        steps.append(env.step(np.zeros(1)))
    last = steps[-1]
    assert last.discount == 0.0 and len(steps) - 1 < env.steps_per_episode and "left its travel" in env.failure
    assert all(np.isfinite(float(v)) for v in last.observation.values())
    assert last.reward == pytest.approx(locked_reward() * (env.steps_per_episode - (len(steps) - 1) + 1), rel=1e-12)
    assert env.step(np.zeros(1)).first() and env.failure is None


def test_damper_off_through_gymnasium_is_terminated_not_truncated():
    shimmy = pytest.importorskip("shimmy")
    env = shimmy.DmControlCompatibilityV0(load("harmonic", frequency_hz=2.95, episode_duration=20.0,
                                               control_decimation=100, tmd=NO_STOPS))
    observation, _ = env.reset(seed=1)
    terminated = truncated = False
    while not (terminated or truncated):
        observation, reward, terminated, truncated, info = env.step(np.zeros(1))
    assert terminated and not truncated and info["timestep.discount"] == 0.0
    assert observation in env.observation_space


def test_failure_names_a_non_finite_state_and_the_travel():
    """TwinPhysics.failure also catches a state that went wrong without a SimulationError (belt and braces)."""
    env = load("harmonic", frequency_hz=3.0, episode_duration=1.0, control_decimation=10)
    env.reset()
    physics = env.physics
    assert physics.failure() is None
    physics.named.data.qvel["deck_vertical"] = np.nan
    physics.after_reset()  # the sensors of that state
    assert "the state is not finite" in physics.failure() and "xdot_1 = nan m/s" in physics.failure()
    physics.reset()
    stroke = physics.named.model.jnt_qposadr["mr_stmd/stroke"]
    physics.data.qpos[stroke] = 1.5 * physics.plant.tmd.travel  # in contact with the stops: the twin goes on
    physics.after_reset()
    assert physics.failure() is None
    physics.data.qpos[stroke] = 1.05 * physics.plant.tmd.spring_length  # through them
    physics.after_reset()
    assert "went through its end stops" in physics.failure()
    physics = load("harmonic", frequency_hz=3.0, episode_duration=1.0, control_decimation=10, tmd=NO_STOPS).physics
    physics.reset()
    physics.data.qpos[stroke] = 1.5 * physics.plant.tmd.travel
    physics.after_reset()
    assert "left its travel" in physics.failure()


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_every_task_pickles_and_deep_copies_and_steps_on_identically(task, how):
    """A copy taken mid-episode (shaker phase, held command, damper and sensor states, the task's random and
    its episode draws) steps exactly as the original, into the next episode too (the same draws)."""
    env = load(task, seed=3, episode_duration=SHORT.get(task, 0.3), control_decimation=10)
    policy = policies.random(env, seed=2)
    step = env.reset()
    for _ in range(7):
        step = env.step(policy(step))
    twin = pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)
    assert twin.physics.plant is not env.physics.plant and twin.physics.plant.model is twin.physics.model.ptr
    actions = [policy(step) for _ in range(env.task.steps_per_episode + 5)]
    a = [env.step(x) for x in actions]
    b = [twin.step(x) for x in actions]
    assert [s.step_type for s in a] == [s.step_type for s in b]
    assert any(s.first() for s in a)  # the run crossed into the next episode
    assert np.array_equal(observations(a), observations(b))
    assert [s.reward for s in a] == [s.reward for s in b]
    assert env.physics.modal_mass() == twin.physics.modal_mass()


@pytest.mark.parametrize("task", ["harmonic", "real_damper"])
def test_normalised_action_is_the_physical_one_mapped_from_minus_one_to_one(task):
    """normalised_action=True: the action a in [-1, 1] holds low + (a + 1) (high - low) / 2, the same run as
    that command given directly; the reference policies return the normalised action of their command."""
    plain = load(task, seed=4, frequency_hz=3.1, episode_duration=0.5, control_decimation=10)
    scaled = load(task, seed=4, frequency_hz=3.1, episode_duration=0.5, control_decimation=10,
                  normalised_action=True)
    spec = scaled.action_spec()
    assert spec.minimum[0] == -1.0 and spec.maximum[0] == 1.0 and spec.name == plain.action_spec().name
    low, high = plain.action_spec().minimum[0], plain.action_spec().maximum[0]
    plain.reset(), scaled.reset()
    for a in np.linspace(-1.0, 1.0, 49):
        command = low + (a + 1) * (high - low) / 2
        x, y = plain.step(np.array([command])), scaled.step(np.array([a]))
        assert scaled.physics.plant.controller.command == pytest.approx(command, rel=1e-14)  # to a few ulp
        assert float(y.observation["stroke"]) == pytest.approx(float(x.observation["stroke"]), rel=1e-12, abs=1e-15)
    assert scaled.task.action_for(low)[0] == -1.0 and scaled.task.action_for(high)[0] == 1.0
    if task == "real_damper":
        assert scaled.task.action_for(0.0)[0] == pytest.approx(-1 / 3, rel=1e-15)  # 0 A of -1 ... 2 A

    def run(env):
        policy, step, out = policies.passive(env), env.reset(), []
        while not step.last():
            step = env.step(policy(step))
            out.append(float(step.observation["deck_displacement"]))
        return np.array(out)

    reference, normalised = run(plain), run(scaled)
    assert np.max(np.abs(reference - normalised)) <= 1e-9 * np.abs(reference).max()


def test_observation_bounds_are_the_physical_ranges():
    ideal = load("harmonic", episode_duration=2.0, control_decimation=10, residual_force=2.0, max_force=30.0)
    spec = ideal.observation_spec()
    tmd, settings = TmdParameters(), SimulationSettings()
    assert (spec["stroke"].minimum, spec["stroke"].maximum) == (-tmd.spring_length, tmd.spring_length)
    assert (spec["deck_displacement"].minimum, spec["deck_displacement"].maximum) == (
        -settings.divergence_limit, settings.divergence_limit)
    assert spec["damper_force"].maximum == 30.0
    assert load("harmonic", max_force=1.0, residual_force=2.0).observation_spec()["damper_force"].maximum == 2.0
    assert (spec["excitation_phase"].minimum, spec["excitation_phase"].maximum) == (0.0, 2 * math.pi)
    assert spec["excitation_frequency"].minimum == pytest.approx(2 * math.pi * 0.1)
    assert spec["excitation_frequency"].maximum == pytest.approx(2 * math.pi * 50.0)  # 20 ticks of 1 ms a period
    assert spec["time"].minimum == 0.0 and spec["time"].maximum == pytest.approx(2.005)
    for key in ("stroke_velocity", "deck_velocity"):
        assert not hasattr(spec[key], "maximum")
    measured = load("real_damper").observation_spec()
    sensors = SensorParameters()
    assert measured["stroke"].maximum == sensors.stroke_range and measured["damper_force"].maximum == sensors.force_range
    assert measured["deck_displacement"].maximum == sensors.deck_range
    # the damper force never leaves its bound under full force either way
    step, env = ideal.reset(), ideal
    while not step.last():
        step = env.step(np.array([30.0 if float(step.observation["stroke_velocity"]) > 0 else -30.0]))
        spec["damper_force"].validate(step.observation["damper_force"])
        assert abs(float(step.observation["damper_force"])) in (0.0, 2.0, 30.0)


def test_the_prototype_on_the_wolgograd_deck_is_refused_in_one_line():
    """As on the command line (a mass ratio outside 0.1 % to 20 %): the prototype's 26 kg on the 3,985 t deck."""
    for build in (lambda: load("harmonic", bridge="wolgograd"), lambda: load("real_damper", bridge="wolgograd"),
                  lambda: make(bridge="wolgograd", tmd=TmdParameters())):
        with pytest.raises(ParameterError) as error:
            build()
        message = str(error.value)
        assert "\n" not in message
        assert "tmd.moving_mass = 26.325 kg on the bridge 'wolgograd'" in message
        assert f"m1 = {WOLGOGRAD_BRIDGE.modal_mass:g} kg" in message and "allowed: 0.001 to 0.2" in message
    assert load("wolgograd").physics.plant.bridge == WOLGOGRAD_BRIDGE  # the full-scale task with its own unit
    assert make(bridge="wolgograd").plant.tmd.moving_mass > 6e4


@pytest.mark.parametrize("seed", [-1, 2**32, 1.5, "0", True, np.random.default_rng(0)])
def test_a_bad_seed_is_a_one_line_error(seed):
    for build in (lambda: load("harmonic", seed=seed), lambda: make(seed=seed)):
        with pytest.raises(ParameterError, match=r"seed = .* is out of range; allowed: None, an integer 0 to "
                                                 r"4294967295 or a numpy.random.RandomState"):
            build()


def test_a_random_state_seed_is_used_as_the_tasks_random():
    random = np.random.RandomState(42)
    env = load("harmonic", seed=random)
    assert env.task.random is random
    env.reset()
    assert env.task.episode_frequency_hz == np.random.RandomState(42).uniform(2.6, 3.8)
    assert DEFAULT_FORCE_AMPLITUDE == env.physics.force_amplitude
