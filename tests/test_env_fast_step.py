"""The environment step as one compiled block (twin.engine.compiled.HarmonicBlock) against the former step on
``TwinPlant.run`` (``compiled_step = False``): the same episodes to the bit, the failure handling and the copies; the
block's reward (its sum against numpy's), observation values and soundness check."""

from __future__ import annotations

import copy
import math
import pickle

import numpy as np
import pytest

from twin.engine.compiled import PAIRWISE_BLOCK, STEP_OUTPUTS, HarmonicBlock, _pairwise_sum
from twin.env import OBSERVATION_UNITS, load, make
from twin.plant.parameters import TmdParameters

NO_STOPS = TmdParameters(end_stops=False)


def timesteps(env, actions):
    """(step type, reward, discount, observation values) of every step of ``actions`` from a reset."""
    out = [env.reset()]
    out += [env.step(action) for action in actions]
    return [(s.step_type, s.reward, s.discount, tuple(float(v) for v in s.observation.values())) for s in out]


def uniform_actions(count, seed=1, bound=40.0):
    rng = np.random.RandomState(seed)
    return [rng.uniform(-bound, bound, 1) for _ in range(count)]


def _physics(env):
    return getattr(env, "physics", env)


def pair(factory):
    """The environment twice: compiled step, and the step on TwinPlant.run (the reference)."""
    fast, reference = factory(), factory()
    _physics(reference).compiled_step = False
    return fast, reference


@pytest.mark.parametrize("task,decimation", [("harmonic", 1), ("harmonic", 10), ("harmonic", 7), ("harmonic", 130),
                                             ("detuned", 10), ("wolgograd", 10)])
def test_the_compiled_step_gives_the_former_episodes_to_the_bit(task, decimation):
    """Over two episodes (the second with a new frequency, hence a new block), random actions beyond the bounds
    (clipped, eq. 7), F0 = 1 N (eq. 8): every reward, discount and observation is the former step's, bit for bit
    (the rewards of 1, 7 and 10 ticks summed in the block, of 130 ticks, beyond PAIRWISE_BLOCK, by numpy)."""
    duration = {"wolgograd": 2.0}.get(task, 0.3)
    options = {} if task == "wolgograd" else {"residual_force": 1.0}
    fast, reference = pair(lambda: load(task, seed=4, control_decimation=decimation, episode_duration=duration,
                                        **options))
    steps = 2 * fast.task.steps_per_episode + 3
    bound = 2.0 * float(fast.action_spec().maximum[0])
    actions = uniform_actions(steps, bound=bound)
    assert timesteps(fast, actions) == timesteps(reference, actions)
    assert type(fast.physics._block) is HarmonicBlock and reference.physics._block is None


@pytest.mark.parametrize("decimation", [1, 10])
def test_make_with_the_compiled_step_gives_the_former_episodes_to_the_bit(decimation):
    fast, reference = pair(lambda: make(seed=3, control_decimation=decimation, episode_duration=0.25))
    actions = uniform_actions(2 * fast.steps_per_episode + 2)
    assert timesteps(fast, actions) == timesteps(reference, actions)
    assert type(fast._block) is HarmonicBlock


def test_the_record_and_accessors_of_a_compiled_step_are_the_former_ones():
    fast, reference = pair(lambda: load("harmonic", seed=2, frequency_hz=3.0, control_decimation=10))
    for env in (fast, reference):
        env.reset()
        for action in uniform_actions(60):
            env.step(action)
    a, b = fast.physics, reference.physics
    for name in ("time", "deck_displacement", "stroke", "stroke_velocity", "damper_force", "disturbing_force",
                 "deck_velocity", "stop_force"):
        assert np.array_equal(getattr(a.last_record, name), getattr(b.last_record, name)), name
    assert np.array_equal(a.step_deck_displacements(), b.step_deck_displacements())
    for accessor in ("deck_displacement", "deck_velocity", "stroke", "stroke_velocity", "damper_force",
                     "disturbing_force", "excitation_phase"):
        assert getattr(a, accessor)() == getattr(b, accessor)(), accessor
    assert np.array_equal(a.data.sensordata, b.data.sensordata) and np.array_equal(a.data.xpos, b.data.xpos)
    # the reward of eq. (27)'s reference: -2 mean((x1 / x_ref)^2) of the record's x1
    x1 = a.last_record.deck_displacement / fast.task.reference_displacement
    assert fast.task.get_reward(a) == -2.0 * float(np.mean(x1 * x1))


def test_a_failing_step_ends_the_episode_as_the_former_one():
    """Without end stops the switched-off damper lets the MR-STMD leave its travel: the block undoes that step and it
    runs on TwinPlant.run, which ends the episode with discount 0 and the failure's reward and message."""
    fast, reference = pair(lambda: load("harmonic", frequency_hz=2.95, episode_duration=20.0, control_decimation=100,
                                        tmd=NO_STOPS))
    failures = []
    for env in (fast, reference):
        step, steps = env.reset(), []
        while not step.last():
            step = env.step(np.zeros(1))
            steps.append((step.reward, step.discount, tuple(float(v) for v in step.observation.values())))
        failures.append((steps, env.task.failure, env.step(np.zeros(1)).first()))
    assert failures[0] == failures[1]
    steps, message, restarted = failures[0]
    assert steps[-1][1] == 0.0 and len(steps) < fast.task.steps_per_episode and steps[-1][0] < -15_000
    assert "left its travel" in message and restarted  # the next step starts a new episode


def test_a_copy_taken_mid_episode_steps_on_as_the_original():
    env = load("harmonic", seed=3, episode_duration=0.3, control_decimation=10)
    env.reset()
    for action in uniform_actions(7):
        env.step(action)
    copies = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    actions = uniform_actions(40, seed=5)
    expected = [env.step(x) for x in actions]
    for twin in copies:
        got = [twin.step(x) for x in actions]
        assert [(s.reward, s.discount) for s in got] == [(s.reward, s.discount) for s in expected]
        assert all(all(np.array_equal(s.observation[k], t.observation[k]) for k in s.observation)
                   for s, t in zip(got, expected))
        assert type(twin.physics._block) is HarmonicBlock


def test_a_state_set_by_hand_and_forwarded_steps_as_on_the_former_path():
    """As with dm_control's Physics.step: a state written between steps and followed by forward() is stepped from."""
    fast, reference = pair(lambda: load("harmonic", seed=1, frequency_hz=3.0, control_decimation=10))
    results = []
    for env in (fast, reference):
        env.reset()
        for action in uniform_actions(5):
            env.step(action)
        env.physics.named.data.qvel["mr_stmd/stroke"] = 0.05
        env.physics.forward()
        results.append([env.step(action) for action in uniform_actions(20, seed=7)])
    assert [(s.reward, float(s.observation["stroke"])) for s in results[0]] == \
        [(s.reward, float(s.observation["stroke"])) for s in results[1]]


def test_the_block_covers_only_what_it_runs_to_the_bit():
    """The noisy sensors and the MR damper's current (real_damper) and a modal mass set at every step (drifting)
    stay on TwinPlant.run; the harmonic phase of the block is the loop's (omega h per step, wrapped)."""
    for task in ("real_damper", "drifting"):
        env = load(task, seed=0, control_decimation=10, episode_duration=0.1)
        env.reset()
        env.step(np.zeros(1))
        assert env.physics._block is None
    env = load("harmonic", seed=0, frequency_hz=3.0, control_decimation=10)
    env.reset()
    for _ in range(120):
        env.step(np.zeros(1))
    omega = 2 * math.pi * 3.0
    assert env.physics.excitation_phase() == pytest.approx((omega * 1200 * 1e-3) % (2 * math.pi), abs=1e-9)


def test_the_block_sums_the_squares_as_numpy_does_to_the_bit():
    """The block's reward is numpy's mean: its sum is numpy's pairwise summation (a plain loop below 8 terms, eight
    running sums up to PAIRWISE_BLOCK), the same float64 to the bit, over squares spanning 16 decades."""
    rng = np.random.default_rng(0)
    for n in range(1, PAIRWISE_BLOCK + 1):
        for _ in range(20):
            squares = rng.standard_normal(n) ** 2 * 10.0 ** rng.uniform(-8, 8, n)
            assert _pairwise_sum(squares, n) == np.add.reduce(squares), n


def test_the_block_outputs_are_the_observation_in_its_order():
    """The block writes the observation's values first, in OBSERVATION_UNITS' order, then the reward: after a step they
    are the accessors' values and -2 mean((x1 / x_ref)^2) of the record, for x_ref the task's or another."""
    assert STEP_OUTPUTS[:len(OBSERVATION_UNITS)] == tuple(OBSERVATION_UNITS)
    env = load("harmonic", seed=2, frequency_hz=3.1, control_decimation=10)
    env.reset()
    for action in uniform_actions(30):
        step = env.step(action)
    physics = env.physics
    outputs = physics.block_outputs()
    assert list(step.observation) == list(OBSERVATION_UNITS)
    expected = (physics.time(), physics.deck_displacement(), physics.stroke(), physics.stroke_velocity(),
                physics.damper_force(), physics.excitation_angular_frequency(), physics.excitation_phase(),
                physics.deck_velocity())
    assert tuple(float(v) for v in step.observation.values()) == expected
    assert tuple(outputs[:len(expected)]) == expected
    x1 = physics.last_record.deck_displacement
    for reference in (env.task.reference_displacement, 2.5e-3):
        y = x1 / reference
        assert physics.step_reward(reference) == -2.0 * float(np.mean(y * y))
    # the observation's arrays are the step's own: the next step does not change them
    kept = {key: float(value) for key, value in step.observation.items()}
    env.step(np.ones(1))
    assert {key: float(value) for key, value in step.observation.items()} == kept


def test_a_state_moved_out_of_the_travel_by_hand_is_a_failure_again():
    """After a sound compiled step failure() is None without reading the sensors; a state set by hand and forwarded
    (dm_control's contract) is read again: a stroke beyond the end stops is named."""
    env = load("harmonic", seed=1, frequency_hz=3.0, control_decimation=10)
    env.reset()
    for action in uniform_actions(5):
        env.step(action)
    physics = env.physics
    assert physics.failure() is None and physics.block_outputs() is not None
    physics.named.data.qpos["mr_stmd/stroke"] = 2.0 * env.task.tmd.stroke_limit
    physics.forward()
    assert physics.block_outputs() is None
    assert "end stops" in physics.failure()


@pytest.mark.parametrize("action", [np.array([math.nan]), np.array([math.inf]), np.array([-math.inf])])
def test_a_float64_action_that_is_not_finite_is_refused_before_the_step(action):
    for env in (load("harmonic", seed=0, control_decimation=10), make(seed=0, control_decimation=10)):
        env.reset()
        plant = env.physics.plant if hasattr(env, "physics") else env.plant
        with pytest.raises(ValueError, match="does not match the action spec.*not finite"):
            env.step(action)
        assert plant.time == 0.0
        step = env.step(np.array([1e9]))  # clipped to the bound (eq. 7 then applies)
        assert step.mid() and float(step.observation["damper_force"]) <= float(env.action_spec().maximum[0])
