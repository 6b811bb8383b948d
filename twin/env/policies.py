"""Reference policies for ``twin.env.load`` environments: the baselines a learned controller has to beat.

A policy is a callable ``policy(time_step) -> action`` (the signature ``dm_control.viewer.launch`` calls),
returning a shape-(1,) float64 array; a stateful one resets its controller at ``time_step.first()``.

* :func:`law`: any law of the registry (controllers.registry; ``twin laws`` lists them), designed for the
  task's bridge and MR-STMD as ``twin frf --controller NAME`` designs it; the three below are uses of it.
* :func:`passive`: the passive TMD, f = beta c2 xdot_d with Den Hartog's c2 for the task's bridge (the
  damper emulating the viscous damper; :class:`controllers.PassiveViscous`).
* :func:`c2`: the paper's C2 law (:func:`controllers.c2`: precise stiffness emulation, eq. (22) in (1)),
  designed for the task's bridge and MR-STMD, sampling the observations once per env step.
* :func:`switching`: one of OpenFAST's switching laws (:mod:`controllers.groundhook`: the velocity and
  displacement ground hooks, the phase laws) with the twin's default C_HIGH, C_LOW for the task's bridge
  (:func:`twin.plant.laws.switching_gains`); the velocity laws read the observed ``deck_velocity``.
* :func:`random`: uniform in the action spec (seeded).

With ``normalised_action=True`` the policies return the normalised action of the same force or current.

For ``real_damper`` (the action is a current) the force laws are wrapped in the experiments' force
tracking (:class:`controllers.force_tracking.ForceTrackingController`: the inverse Bingham model
identified from the damper model, load-cell feedback, demagnetising pulses), as ``twin frf --damper mr``.
The controllers see only the observation, never the physics.
"""

from __future__ import annotations

import numpy as np

from controllers import Measurements, registry
from twin.plant.law_names import C2, PASSIVE, VELOCITY_GROUNDHOOKS
from twin.plant.laws import design_controller
from twin.plant.parameters import (ParameterError, WOLGOGRAD_LENGTH_SCALE as length,
                                   WOLGOGRAD_TIME_SCALE as time)
from twin.env import load
from controllers.force_tracking import ForceTrackingController
from twin.engine.measured import TRACKING_RESIDUAL_FORCE, bingham_model, tracking_mode

__all__ = ["ControllerPolicy", "law", "passive", "c2", "switching", "random"]

#: The estimators' parameters scaled on the full-scale task (wolgograd) by the similitude, unless given: the
#: zero-crossing band, the floor and start of the stroke amplitude (lengths) and the frequency filter's time
#: constant (a time), as the built-in scenario wolgograd_c2 (the laws' defaults are the prototype's).
_FULL_SCALE = {"hysteresis": length, "minimum_amplitude": length, "initial_amplitude": length,
               "filter_time_constant": time}


def _environment(env):
    if isinstance(env, str):
        return load(env)
    return env


class ControllerPolicy:
    """Runs a controller of :mod:`controllers` on the observations: ``policy(time_step) -> action``.

    Args:
      controller: ``controller(measurements) -> command`` with ``reset()``.
      to_action: ``to_action(command) -> action``; None: the command [N or A] as a shape-(1,) array (a task's
        ``action_for`` maps it onto a normalised action).
    """

    def __init__(self, controller, to_action=None):
        self.controller = controller
        self.measurements = Measurements()
        self.to_action = to_action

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
        command = self.controller(m)
        return np.array([command], dtype=np.float64) if self.to_action is None else self.to_action(command)


def _with_damper(env, law, sample_period):
    """Wraps a force law in the force tracking when the task's action is a current."""
    if env.task.action_unit != "A":
        return law
    return ForceTrackingController(law, bingham_model(), sample_period=sample_period,
                                   residual_force=TRACKING_RESIDUAL_FORCE, mode=tracking_mode(law))


def law(env, name: str, **parameters) -> ControllerPolicy:
    """Returns the registered law ``name`` (controllers.registry) as a policy, designed for the task's (nominal)
    bridge and its MR-STMD as ``twin frf --controller NAME`` designs it, sampling the observations once per env
    step; wrapped in the force tracking when the task's action is a current (module docstring).

    Args:
      env: a ``twin.env.load`` environment, or a task name.
      name: a registered law ('passive', 'C2', 'groundhook_velocity', ...; ``twin laws``).
      **parameters: the law's parameters (``Law.parameter_names``), each checked by its LawParameter; the others
        at their defaults (designed ones for the task's bridge). On ``wolgograd`` the estimators' lengths and
        time constant default to the prototype's scaled by the similitude (:data:`_FULL_SCALE`).

    The law's sample period is ``env.control_timestep()``; it assumes the damper's residual force F0: the ideal
    damper's, or 2 N for the real MR damper (the prototype's). A law that cannot drive the task's damper (the
    real MR damper when the action is a current, else the ideal one) is refused in one line.
    """
    env = _environment(env)
    chosen = registry.get(name)
    plant, period = env.physics.plant, env.control_timestep()
    current = env.task.action_unit == "A"
    chosen.check_damper("mr" if current else "ideal")
    if getattr(env.task, "name", None) == "wolgograd":  # the estimators' lengths and times at full scale
        parameters = {key: chosen.parameter(key).default * scale for key, scale in _FULL_SCALE.items()
                      if key in chosen.parameter_names} | parameters
    residual = TRACKING_RESIDUAL_FORCE if current else plant.damper.residual_force
    dedicated = {key: parameters.pop(key, None) for key in ("damping_gain", "frequency_source", "c_high", "c_low")}
    controller = design_controller(name, design_bridge=env.task.bridge, tmd=plant.tmd, residual_force=residual,
                                   control_period=period, damper="mr" if current else "ideal", **dedicated,
                                   **parameters)
    return ControllerPolicy(_with_damper(env, controller, period), to_action=env.task.action_for)


_law_policy = law  # (switching's argument ``law`` names the law)


def passive(env, *, damping_gain: float = 1.0) -> ControllerPolicy:
    """Returns the passive-TMD policy f = damping_gain c2 xdot_d (Den Hartog's c2 for the task's bridge).

    Args:
      env: a ``twin.env.load`` environment, or a task name.
      damping_gain: beta [-].
    """
    return law(env, PASSIVE, damping_gain=damping_gain)


def c2(env, *, damping_gain: float = 0.7, frequency_source: str = "zero_crossings", **options) -> ControllerPolicy:
    """Returns the paper's C2 law as a policy, designed for the task's (nominal) bridge and its MR-STMD.

    Args:
      env: a ``twin.env.load`` environment, or a task name.
      damping_gain: beta [-] of the desired damping (5); 0.7 as the built-in C2 scenarios.
      frequency_source: 'zero_crossings' of the observed stroke (the paper's) or 'known' (the observed
        excitation_frequency; needs ``observe_excitation=True``).
      **options: C2's further parameters (``twin laws``: filter_time_constant, hysteresis, minimum_amplitude,
        initial_amplitude, residual_force).

    The law samples once per env step (its sample period is ``env.control_timestep()``) and assumes the
    damper's residual force F0: the ideal damper's, or 2 N for the real MR damper (the prototype's). On
    ``wolgograd`` the estimators' lengths and time constant are the prototype's scaled by the similitude
    (as the built-in scenario wolgograd_c2), unless given (:func:`law`).
    """
    return law(env, C2, damping_gain=damping_gain, frequency_source=frequency_source, **options)


def switching(env, law: str = VELOCITY_GROUNDHOOKS[0], *, c_high: float | None = None,
              c_low: float | None = None) -> ControllerPolicy:
    """Returns a switching law of :mod:`controllers.groundhook` as a policy, as ``twin frf --controller LAW`` builds it.

    Args:
      env: a ``twin.env.load`` environment, or a task name.
      law: a switching law (``controllers.registry.names('switching')``; default the velocity ground hook).
      c_high, c_low: C_HIGH and C_LOW [N s/m; N for 'phase_friction']; None: the defaults for the task's bridge
        (``twin.plant.laws.DEFAULT_HIGH``, ``DEFAULT_LOW``).
    """
    switching_laws = registry.names("switching")
    if law not in switching_laws:
        raise ParameterError(f"law = {law!r} is unknown; allowed: {', '.join(switching_laws)}")
    return _law_policy(env, law, c_high=c_high, c_low=c_low)


def random(env, *, seed=0):
    """Returns a policy drawing each action uniformly within the action spec's bounds (seeded)."""
    env = _environment(env)
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    low, high = spec.minimum.astype(np.float64), spec.maximum.astype(np.float64)

    def policy(time_step) -> np.ndarray:
        return rng.uniform(low, high)

    return policy
