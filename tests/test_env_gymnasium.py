"""twin.env.load through gymnasium: shimmy's DmControlCompatibilityV0 and gymnasium's check_env, seeding by
reset(seed=...), the order FlattenObservation sees the keys in, and the wrapped environment's pickling."""

import pickle
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
shimmy = pytest.importorskip("shimmy")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.wrappers import FlattenObservation  # noqa: E402
from shimmy import DmControlCompatibilityV0  # noqa: E402

from twin.env import TASKS, flattened_observation_keys, load  # noqa: E402

SHORT = {"wolgograd": 8.0}  # episode durations [s] (others: 0.2 s)


def gym_env(task, **options):
    return DmControlCompatibilityV0(load(task, episode_duration=SHORT.get(task, 0.2), control_decimation=10,
                                         **options))


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("normalised", [False, True])
def test_check_env_passes_on_every_task(task, normalised):
    """gymnasium's check_env (spaces, reset(seed=...) determinism, step determinism, observations inside their
    spaces) passes through shimmy. What it still warns about is only what the twin chose: the two velocities
    have no physical bound, and the physical action range unless the action is normalised."""
    env = gym_env(task, normalised_action=normalised)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    messages = {str(w.message) for w in caught}
    allowed = ("observation space minimum value is -infinity", "observation space maximum value is infinity")
    if not normalised:
        allowed += ("we recommend using a symmetric and normalized space",)
    assert all(any(a in m for a in allowed) for m in messages), messages
    assert any("symmetric and normalized" in m for m in messages) is not normalised
    unbounded = [key for key, space in env.observation_space.spaces.items() if not np.isfinite(space.high).all()]
    assert sorted(unbounded) == ["deck_velocity", "stroke_velocity"]


def rollout(env, seed, actions):
    observation, _ = env.reset(seed=seed)
    frames, rewards = [observation], []
    for action in actions:
        observation, reward, terminated, truncated, _ = env.step(action)
        frames.append(observation)
        rewards.append(reward)
    return frames, rewards


@pytest.mark.parametrize("task", ["harmonic", "detuned", "drifting", "real_damper"])
def test_reset_seed_gives_the_episode_of_load_seed(task):
    """reset(seed=s) replaces the task's random by RandomState(s): twice the same episode, bit for bit, and the
    episode of load(task, seed=s) (frequency, detuned or drifting masses, sensors' noise); another seed another
    frequency."""
    actions = [np.array([0.3]) for _ in range(15)]
    env = gym_env(task)
    first = rollout(env, 123, actions)
    drawing = env.unwrapped._env.task
    drawn = drawing.episode_frequency_hz
    assert float(first[0][0]["excitation_frequency"]) == pytest.approx(2 * np.pi * drawn, rel=1e-15)
    if task != "detuned":  # the first draw of RandomState(123), uniform in the bridge's band
        assert drawn == np.random.RandomState(123).uniform(*drawing.frequency_band)
    rollout(env, 7, actions)  # something else in between
    again = rollout(env, 123, actions)
    plain = rollout(DmControlCompatibilityV0(load(task, seed=123, episode_duration=0.2, control_decimation=10)),
                    None, actions)
    for other in (again, plain):
        assert all(a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
                   for a, b in zip(first[0], other[0]))
        assert first[1] == other[1]
    other_seed = rollout(env, 124, actions)
    assert first[0][0]["excitation_frequency"] != other_seed[0][0]["excitation_frequency"]


def test_flatten_observation_order_is_alphabetical():
    """FlattenObservation concatenates the keys in gymnasium's sorted Dict order, which
    flattened_observation_keys names (not observation_spec's order)."""
    for observe_excitation in (True, False):
        env = gym_env("harmonic", observe_excitation=observe_excitation, frequency_hz=3.0)
        flat = FlattenObservation(env)
        vector, _ = flat.reset(seed=0)
        for _ in range(20):
            vector, *_ = flat.step(np.array([10.0]))
        task = env.unwrapped._env.task
        raw = task.get_observation(env.unwrapped._env.physics)
        keys = flattened_observation_keys(observe_excitation)
        assert keys == list(env.observation_space.spaces) == sorted(raw)
        assert keys != list(raw)  # the dm_control order differs
        assert np.array_equal(vector, np.array([float(raw[k]) for k in keys]))
        assert vector[keys.index("time")] == pytest.approx(0.2, abs=1e-9)


def test_the_wrapped_environment_pickles_and_steps_on_identically():
    env = gym_env("real_damper", frequency_hz=3.1)
    env.reset(seed=5)
    for _ in range(5):
        env.step(np.array([0.5]))
    copy = pickle.loads(pickle.dumps(env))
    for k in range(10):
        a, b = env.step(np.array([0.2 * k])), copy.step(np.array([0.2 * k]))
        assert all(np.array_equal(a[0][key], b[0][key]) for key in a[0]) and a[1:4] == b[1:4]
