"""Reference policies for ``twin.env.load`` environments: the baselines a learned controller has to beat.

A policy is a callable ``policy(time_step) -> action`` (the signature ``dm_control.viewer.launch`` calls),
returning a shape-(1,) float64 array; a stateful one resets its controller at ``time_step.first()``.

* :func:`passive`: the passive TMD, f = beta c2 xdot_d with Den Hartog's c2 for the task's bridge (the
  damper emulating the viscous damper; :class:`controllers.PassiveViscous`).
* :func:`c2`: the paper's C2 law (:func:`controllers.c2`: precise stiffness emulation, eq. (22) in (1)),
  designed for the task's bridge and MR-STMD, sampling the observations once per env step.
* :func:`switching`: one of OpenFAST's switching laws (:mod:`controllers.groundhook`: the velocity and
  displacement ground hooks, the phase laws) with the twin's default C_HIGH, C_LOW for the task's bridge
  (:func:`twin.plant.laws.switching_gains`); the velocity laws read the observed ``deck_velocity``.
* :func:`random`: uniform in the action spec (seeded).

For ``real_damper`` (the action is a current) the force laws are wrapped in the experiments' force
tracking (:class:`controllers.force_tracking.ForceTrackingController`: the inverse Bingham model
identified from the damper model, load-cell feedback, demagnetising pulses), as ``twin frf --damper mr``.
The controllers see only the observation, never the physics.
"""

from __future__ import annotations

import numpy as np

from controllers import Measurements, PassiveViscous
from controllers import c2 as c2_law
from twin.plant.laws import design_controller
from twin.plant.parameters import (SWITCHING_CONTROLLERS, ParameterError, den_hartog_damping,
                                   WOLGOGRAD_LENGTH_SCALE as length, WOLGOGRAD_TIME_SCALE as time)
from twin.env import load
from controllers.force_tracking import ForceTrackingController
from twin.engine.measured import TRACKING_RESIDUAL_FORCE, bingham_model

__all__ = ["ControllerPolicy", "passive", "c2", "switching", "random"]


def _environment(env):
    if isinstance(env, str):
        return load(env)
    return env


class ControllerPolicy:
    """Runs a controller of :mod:`controllers` on the observations: ``policy(time_step) -> action``.

    Args:
      controller: ``controller(measurements) -> command`` with ``reset()``.
    """

    def __init__(self, controller):
        self.controller = controller
        self.measurements = Measurements()

    def __call__(self, time_step) -> np.ndarray:
        if time_step.first():
            self.controller.reset()
        observation, m = time_step.observation, self.measurements
        m.time = float(observation["time"])
        m.deck_displacement = float(observation["deck_displacement"])
        m.deck_velocity = float(observation["deck_velocity"])
        m.stroke = float(observation["stroke"])
        m.stroke_velocity = float(observation["stroke_velocity"])
        m.damper_force = float(observation["damper_force"])
        omega = observation.get("excitation_frequency")
        m.excitation_frequency = None if omega is None else float(omega)
        return np.array([self.controller(m)], dtype=np.float64)


def _with_damper(env, law, sample_period):
    """Wraps a force law in the force tracking when the task's action is a current."""
    if env.task.action_unit != "A":
        return law
    return ForceTrackingController(law, bingham_model(), sample_period=sample_period,
                                   residual_force=TRACKING_RESIDUAL_FORCE)


def passive(env, *, damping_gain: float = 1.0) -> ControllerPolicy:
    """Returns the passive-TMD policy f = damping_gain c2 xdot_d (Den Hartog's c2 for the task's bridge).

    Args:
      env: a ``twin.env.load`` environment, or a task name.
      damping_gain: beta [-].
    """
    env = _environment(env)
    law = PassiveViscous(damping_gain * den_hartog_damping(env.physics.plant.tmd, env.task.bridge))
    return ControllerPolicy(_with_damper(env, law, env.control_timestep()))


def c2(env, *, damping_gain: float = 0.7, frequency_source: str = "zero_crossings", **options) -> ControllerPolicy:
    """Returns the paper's C2 law as a policy, designed for the task's (nominal) bridge and its MR-STMD.

    Args:
      env: a ``twin.env.load`` environment, or a task name.
      damping_gain: beta [-] of the desired damping (5); 0.7 as the built-in C2 scenarios.
      frequency_source: 'zero_crossings' of the observed stroke (the paper's) or 'known' (the observed
        excitation_frequency; needs ``observe_excitation=True``).
      **options: further :class:`controllers.SemiActiveController` arguments.

    The law samples once per env step (its sample period is ``env.control_timestep()``) and assumes the
    damper's residual force F0: the ideal damper's, or 2 N for the real MR damper (the prototype's). On
    ``wolgograd`` the estimators' lengths and time constant are the prototype's scaled by the similitude
    (as the built-in scenario wolgograd_c2), unless given.
    """
    env = _environment(env)
    plant, bridge = env.physics.plant, env.task.bridge
    tmd, period = plant.tmd, env.control_timestep()
    if getattr(env.task, "name", None) == "wolgograd":  # the estimators' lengths and times at full scale
        options = dict(hysteresis=1e-4 * length, minimum_amplitude=1e-4 * length, initial_amplitude=1e-3 * length,
                       filter_time_constant=5.0 * time) | options
    if env.task.action_unit == "A":
        residual = TRACKING_RESIDUAL_FORCE
    else:
        residual = plant.damper.residual_force
    law = c2_law(damping_gain=damping_gain, primary_stiffness=bridge.modal_stiffness,
                 nominal_mass_ratio=tmd.moving_mass / bridge.modal_mass,
                 bridge_angular_frequency=bridge.angular_frequency, tmd_mass=tmd.moving_mass,
                 spring_stiffness=tmd.spring_stiffness, residual_force=residual, sample_period=period,
                 frequency_source=frequency_source, **options)
    return ControllerPolicy(_with_damper(env, law, period))


def switching(env, law: str = "groundhook_velocity", *, c_high: float | None = None,
              c_low: float | None = None) -> ControllerPolicy:
    """Returns a switching law of :mod:`controllers.groundhook` as a policy, as ``twin frf --controller LAW`` builds it.

    Args:
      env: a ``twin.env.load`` environment, or a task name.
      law: a name of ``twin.plant.parameters.SWITCHING_CONTROLLERS`` (default the velocity ground hook).
      c_high, c_low: C_HIGH and C_LOW [N s/m; N for 'phase_friction']; None: the defaults for the task's bridge
        (``twin.plant.laws.DEFAULT_HIGH``, ``DEFAULT_LOW``).
    """
    env = _environment(env)
    if law not in SWITCHING_CONTROLLERS:
        raise ParameterError(f"law = {law!r} is unknown; allowed: {', '.join(SWITCHING_CONTROLLERS)}")
    period = env.control_timestep()
    law = design_controller(law, damping_gain=1.0, design_bridge=env.task.bridge, tmd=env.physics.plant.tmd,
                            residual_force=0.0, control_period=period, frequency_source="zero_crossings",
                            c_high=c_high, c_low=c_low)
    return ControllerPolicy(_with_damper(env, law, period))


def random(env, *, seed=0):
    """Returns a policy drawing each action uniformly within the action spec's bounds (seeded)."""
    env = _environment(env)
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    low, high = spec.minimum.astype(np.float64), spec.maximum.astype(np.float64)

    def policy(time_step) -> np.ndarray:
        return rng.uniform(low, high)

    return policy
