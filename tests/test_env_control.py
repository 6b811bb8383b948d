"""twin.env.load: the dm_control environment (TwinPhysics + the tasks), its physics and its policies."""

import math
import os
import subprocess
import sys
from pathlib import Path

import dm_env
import numpy as np
import pytest
from absl.testing import absltest
from dm_env import test_utils

from controllers import PassiveViscous, c2
from twin import env as twin_env
from twin.plant.dampers import IdealDamper
from twin.env import TASKS, load, make, policies
from twin.plant.parameters import (BRIDGE_PRESETS, DEFAULT_FORCE_AMPLITUDE, WOLGOGRAD_BRIDGE, WOLGOGRAD_TMD, ParameterError,
                             ShakerParameters, SimulationSettings, TmdParameters, den_hartog_damping)
from twin.plant.sensors import SensorParameters
from twin.engine.simulation import TwinPlant

ROOT = Path(__file__).resolve().parent.parent
SHORT = {"wolgograd": 8.0}  # episode durations [s] in the invariant tests (others: 0.4 s)


def short(task, **kwargs):
    return load(task, episode_duration=SHORT.get(task, 0.4), control_decimation=10, **kwargs)


class HarmonicContractTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """dm_env's reusable checks on load('harmonic'): FIRST on reset, no reward on FIRST, specs respected,
    auto-reset after LAST."""

    def make_object_under_test(self):
        return load("harmonic", episode_duration=0.01, seed=0)  # 10 steps: the 20-action sequence reaches LAST


class RealDamperContractTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """The same checks with the current action and the noisy sensors."""

    def make_object_under_test(self):
        return load("real_damper", episode_duration=0.01, seed=0)


def run_episode(env, policy):
    """Returns the TimeSteps of one episode, the policy called with each TimeStep."""
    steps = [env.reset()]
    while not steps[-1].last():
        steps.append(env.step(policy(steps[-1])))
    return steps


def observations(steps):
    return np.array([[float(v) for v in s.observation.values()] for s in steps])


def test_harmonic_is_make_step_for_step():
    """load('harmonic') and make() (the hand-written dm_env environment) draw the same frequency from the
    same seed and step the same plant loop: identical observations and rewards, at 1 and 10 ticks a step."""
    def policy(step):
        return np.array([400.0 * float(step.observation["stroke_velocity"])])

    for decimation in (1, 10):
        a = run_episode(load("harmonic", seed=3, episode_duration=0.3, control_decimation=decimation), policy)
        b = run_episode(make(seed=3, episode_duration=0.3, control_decimation=decimation), policy)
        assert len(a) == len(b) == round(0.3 / (decimation * 1e-3)) + 1
        assert np.array_equal(observations(a), observations(b))
        assert [s.reward for s in a] == [s.reward for s in b]


@pytest.mark.parametrize("task", TASKS)
def test_every_task_keeps_the_contract(task):
    """Spec shapes and bounds, FIRST / MID / LAST with discount 1 at the time limit, finite non-positive
    rewards, observations finite and inside the device's travel, under a random policy at full force."""
    env = short(task, seed=0)
    spec = env.action_spec()
    assert spec.shape == (1,) and spec.dtype == np.float64 and spec.minimum[0] < 0 < spec.maximum[0]
    assert list(env.observation_spec()) == list(twin_env.OBSERVATION_UNITS)
    steps = run_episode(env, policies.random(env, seed=1))
    assert steps[0].first() and steps[-1].step_type == dm_env.StepType.LAST and steps[-1].discount == 1.0
    assert len(steps) - 1 == env.task.steps_per_episode
    for step in steps:
        for key, array_spec in env.observation_spec().items():
            array_spec.validate(step.observation[key])
    rewards = np.array([s.reward for s in steps[1:]])
    assert np.all(np.isfinite(rewards)) and np.all(rewards <= 0) and rewards.min() < 0
    obs = observations(steps)
    assert np.all(np.isfinite(obs))
    assert np.abs(obs[:, 2]).max() < env.physics.plant.tmd.travel  # stroke
    assert obs[-1, 0] == pytest.approx(env.task.steps_per_episode * env.control_timestep(), abs=1e-9)
    assert np.all((0 <= obs[:, 6]) & (obs[:, 6] < 2 * math.pi))  # excitation phase
    next_episode = env.step(np.zeros(1))  # the step after LAST starts a new episode
    assert next_episode.first()


@pytest.mark.parametrize("task", TASKS)
def test_same_seed_same_episodes_other_seed_other(task):
    def episodes(seed):
        env = short(task, seed=seed)
        policy = policies.random(env, seed=7)
        return [observations(run_episode(env, policy)) for _ in range(2)]

    a, b, c = episodes(11), episodes(11), episodes(12)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], c[0])
    assert not np.array_equal(a[0], a[1])  # the second episode is drawn anew


def test_named_accessors_are_the_models_state():
    """The accessors read the model's joints and the twin's loop: x1 and x_d are the joints' positions,
    the phase advances by omega h per physics step, the disturbing force is the shaker's reaction and tends
    to Fw sin(phase) (its amplifier's feed-forward), the damper force the ideal damper's for the held action."""
    env = load("harmonic", seed=2, frequency_hz=3.0, control_decimation=10, residual_force=1.0)
    physics = env.physics
    env.reset()
    assert physics.damper_force() == 0.0 and physics.disturbing_force() == 0.0 and physics.excitation_phase() == 0.0
    for _ in range(120):
        env.step(np.array([25.0]))
    named = physics.named.data
    assert physics.deck_displacement() == named.qpos["deck_vertical"][0] != 0
    assert physics.deck_velocity() == named.qvel["deck_vertical"][0]
    assert physics.stroke() == named.qpos["mr_stmd/stroke"][0]
    assert physics.stroke_velocity() == named.qvel["mr_stmd/stroke"][0]
    omega, n = 2 * math.pi * 3.0, 1200
    assert physics.excitation_phase() == pytest.approx((omega * n * 1e-3) % (2 * math.pi), abs=1e-9)
    record = physics.last_record
    assert physics.disturbing_force() == record.disturbing_force[-1]
    # Held over the last step, from the phase at that step's middle: Fw sin(phase - omega h / 2).
    expected = DEFAULT_FORCE_AMPLITUDE * math.sin(physics.excitation_phase() - 0.5 * omega * 1e-3)
    assert physics.disturbing_force() == pytest.approx(expected, abs=0.02 * DEFAULT_FORCE_AMPLITUDE)
    velocity = record.stroke_velocity[-1]
    assert physics.damper_force() == (25.0 if velocity > 0 else -1.0)  # clipping (7), F0 = 1 N (8)
    assert physics.modal_mass() == pytest.approx(BRIDGE_PRESETS["nominal"].modal_mass, rel=1e-12)


def test_passive_and_c2_policies_are_the_controllers_in_the_plants_loop():
    """At one tick per step the reference policies reproduce the same controllers run inside TwinPlant's
    own loop (PassiveViscous with Den Hartog's c2; the paper's C2 law) to rounding."""
    tmd, bridge = TmdParameters(), BRIDGE_PRESETS["nominal"]
    design = dict(primary_stiffness=bridge.modal_stiffness, nominal_mass_ratio=tmd.moving_mass / bridge.modal_mass,
                  bridge_angular_frequency=bridge.angular_frequency, tmd_mass=tmd.moving_mass,
                  spring_stiffness=tmd.spring_stiffness, residual_force=2.0, sample_period=1e-3)
    cases = ((policies.passive, {}, PassiveViscous(den_hartog_damping(tmd))),
             (policies.c2, {}, c2(damping_gain=0.7, **design)))
    for make_policy, options, controller in cases:
        env = load("harmonic", frequency_hz=3.2, episode_duration=3.0, max_force=1e3, residual_force=2.0)
        steps = run_episode(env, make_policy(env, **options))
        plant = TwinPlant(bridge, tmd, ShakerParameters(), SimulationSettings(), controller, IdealDamper(2.0))
        record = plant.run(3.2, DEFAULT_FORCE_AMPLITUDE, 3.0)
        x1 = observations(steps[:-1])[:, 1]
        scale = np.abs(record.deck_displacement).max()
        assert scale > 1e-4
        assert np.max(np.abs(x1 - record.deck_displacement)) < 1e-9 * scale


def test_detuned_and_drifting_change_the_modal_mass_within_the_range():
    """detuned: m1 within -15 %..+15 % of the nominal, constant over the episode, and the deck's free
    frequency sqrt(k1 / m1) follows (the frequency band scales with it); drifting: m1 moves linearly from
    m1 (1 + a) to m1 (1 + b) over the episode."""
    nominal = BRIDGE_PRESETS["nominal"]
    env = load("detuned", seed=4, episode_duration=0.2, control_decimation=10)
    masses = []
    for _ in range(20):
        env.reset()
        masses.append(env.physics.modal_mass())
        assert env.task.episode_modal_mass == pytest.approx(masses[-1], rel=1e-12)
        f1 = math.sqrt(nominal.modal_stiffness / masses[-1]) / (2 * math.pi)
        assert 2.6 * f1 / nominal.natural_frequency - 0.01 <= env.task.episode_frequency_hz \
            <= 3.8 * f1 / nominal.natural_frequency + 0.01
        env.step(np.zeros(1))
        assert env.physics.modal_mass() == pytest.approx(masses[-1], rel=1e-12)
    change = np.array(masses) / nominal.modal_mass - 1
    assert change.min() >= -0.15 and change.max() <= 0.15 and change.max() - change.min() > 0.1

    env = load("drifting", seed=4, episode_duration=1.0, control_decimation=100)
    step = env.reset()
    a, b = env.task.episode_mass_change
    seen = [env.physics.modal_mass()]
    while not step.last():
        step = env.step(np.zeros(1))
        seen.append(env.physics.modal_mass())
    # The mass set before each physics step is m1(t) at that step's start: the last is at t = 1 s - 1 ms.
    times = np.concatenate([[0.0], np.arange(1, 11) * 0.1 - 1e-3])
    assert np.allclose(seen, nominal.modal_mass * (1 + a + (b - a) * times), rtol=1e-12)
    assert abs(b - a) > 0 and -0.15 <= min(a, b) and max(a, b) <= 0.15


def test_real_damper_takes_a_current_and_observes_noisy_sensors():
    """The action is the coil current (A, the driver's range); the observed x1 and x_d differ from the true
    ones by noise of the sensors' stated size; a constant current dissipates energy; the noise is drawn anew
    each episode."""
    env = load("real_damper", seed=5, frequency_hz=3.1, episode_duration=2.0, control_decimation=1)
    spec = env.action_spec()
    assert env.task.action_unit == "A" and spec.name == "damper_current"
    assert spec.minimum[0] == -1.0 and spec.maximum[0] == 2.0
    physics, parameters = env.physics, SensorParameters()
    step, errors, work = env.reset(), [], 0.0
    while not step.last():
        step = env.step(np.array([0.5]))
        record = physics.last_record
        work += float(np.sum(record.damper_force * record.stroke_velocity)) * 1e-3
        errors.append((float(step.observation["stroke"]) - physics.stroke(),
                       float(step.observation["deck_displacement"]) - physics.deck_displacement()))
    errors = np.array(errors)
    assert work > 0
    assert np.std(errors[:, 0]) == pytest.approx(parameters.stroke_noise, rel=0.15)
    assert np.std(errors[:, 1]) == pytest.approx(parameters.deck_noise, rel=0.15)
    first = observations(run_episode(env, lambda s: np.array([0.5])))
    second = observations(run_episode(env, lambda s: np.array([0.5])))
    assert not np.array_equal(first[1:, 2], second[1:, 2])


def test_real_damper_observations_are_the_readings_a_controller_gets_in_the_loop():
    """The agent reads the sensors once per tick, exactly as a controller inside TwinPlant's loop would: an
    independent TwinPlant with the same MR damper, a SensorSuite of the episode's noise seed and a controller
    holding the same current logs the same readings (the noise stream and the velocity estimator advance
    once per tick, not twice: a second draw would move every reading by the noise, about 1e-5 m). To
    rounding: the plant wraps the shaker's phase at the end of each run call, so after a few hundred
    calls the disturbing force differs in its last bits."""
    from twin.plant.mr_damper import MrDamper
    from twin.plant.sensors import SensorSuite

    class Held:
        def reset(self):
            pass

        def __call__(self, measurements):
            return 0.7

    env = load("real_damper", seed=9, frequency_hz=3.0, episode_duration=0.5, control_decimation=5)
    steps = run_episode(env, lambda s: np.array([0.7]))
    seed = env.task.sensors.suite.seed
    suite = SensorSuite(sample_period=1e-3, seed=seed)
    plant = TwinPlant(BRIDGE_PRESETS["nominal"], TmdParameters(), ShakerParameters(), SimulationSettings(), Held(),
                      MrDamper(sample_period=1e-3), sensors=suite)
    suite.start_log()
    plant.run(3.0, DEFAULT_FORCE_AMPLITUDE, 0.5)
    log = suite.take_log()
    observed = observations(steps[:-1])  # at 0, 5, 10, ... ms
    ticks = np.arange(0, 500, 5)
    for column, key in ((1, "measured_deck_displacement"), (2, "measured_stroke"), (3, "measured_stroke_velocity"),
                        (4, "measured_damper_force")):
        reference = log[key][ticks]
        assert np.max(np.abs(observed[:, column] - reference)) <= 1e-9 * np.abs(reference).max()
    assert np.array_equal(observed[:20, 1:5], np.column_stack([log[k][ticks[:20]] for k in (
        "measured_deck_displacement", "measured_stroke", "measured_stroke_velocity", "measured_damper_force")]))
    assert np.std(log["measured_stroke"] - log["stroke"]) > 1e-6  # noisy indeed


def test_wolgograd_is_the_full_scale_preset():
    env = load("wolgograd", seed=0, episode_duration=20.0, control_decimation=10)
    assert env.physics.plant.bridge == WOLGOGRAD_BRIDGE and env.physics.plant.tmd == WOLGOGRAD_TMD
    assert env.action_spec().maximum[0] == WOLGOGRAD_TMD.rated_force
    env.reset()
    assert 0.37 <= env.task.episode_frequency_hz <= 0.54
    assert env.task.steps_per_episode == 2000
    assert env.physics.modal_mass() == pytest.approx(WOLGOGRAD_BRIDGE.modal_mass, rel=1e-12)


def test_bad_task_or_option_is_a_one_line_error():
    with pytest.raises(ParameterError, match="task_name = 'cartpole' is unknown; allowed: harmonic, detuned, "
                                             "drifting, real_damper, wolgograd") as error:
        load("cartpole")
    assert "\n" not in str(error.value)
    with pytest.raises(ParameterError, match="option 'max_force' is unknown for task 'real_damper'"):
        load("real_damper", max_force=3.0)
    with pytest.raises(ParameterError, match="control_decimation = 0"):
        load("harmonic", control_decimation=0)
    with pytest.raises(ParameterError, match="mass_change"):
        load("detuned", mass_change=(0.2, 0.1))
    env = load("harmonic", episode_duration=0.01)
    env.reset()
    with pytest.raises(ValueError, match="does not match the action spec"):
        env.step(np.array([math.nan]))


def test_the_viewer_runtime_runs_the_loader_and_policy_headless():
    """dm_control.viewer.launch(environment_loader=..., policy=...) drives its Runtime; without a display
    the same Runtime runs the same loader and policy (300 steps, no error logged)."""
    from dm_control.viewer import runtime

    loader = twin_env.loader("harmonic", seed=0, control_decimation=10)
    environment = loader()
    viewer_runtime = runtime.Runtime(environment, policy=policies.c2("harmonic"))
    viewer_runtime.tick(0.0, paused=False)  # starts the episode
    for _ in range(300):
        viewer_runtime.single_step()
    assert not viewer_runtime._error_logger.errors_found
    assert environment.physics.time() == pytest.approx(3.0, abs=1e-9)
    assert viewer_runtime.last_action.shape == (1,) and np.isfinite(viewer_runtime.last_action).all()
    with pytest.raises(ParameterError, match="unknown"):
        twin_env.loader("walker")


def test_import_is_light_and_the_cli_does_not_load_dm_control():
    """Importing twin.env (and the command line) does not load dm_control (it loads on first use). What is
    checked is what gets loaded, not how long it takes, which depends on the machine's load."""
    code = "import sys; import twin.env; import twin.cli; print('dm_control' in sys.modules, 'twin.env' in sys.modules)"
    env = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL="disable")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True).stdout
    dm_control_loaded, _ = out.split()
    assert dm_control_loaded == "False"
    code = "import sys, twin.cli; print('twin.env' in sys.modules, 'dm_control' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True).stdout
    assert out.split() == ["False", "False"]
