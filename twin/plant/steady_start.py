"""Predicted steady states: where an FRF point starts, so that it settles in a few seconds.

A stepped-sine point is a steady state; how the simulation gets there does not change it (for the
semi-active laws up to the coexisting limit cycles of the piecewise law, about 1e-3 apart, see
docs/speed.md). Starting each point from the state the closed forms predict, instead of from rest or
from the previous frequency, makes every point independent of the others (so all points of all
curves can run at once, twin.engine.batch) and leaves only the error of the prediction to decay.

The prediction is the steady state of the modal model (twin.plant.modal, the same M and K as the twin's
compiled model) with the damper force sampled and held at the control rate (zero-order hold, exact
for a linear feedback f = k x_d + c xdot_d, as :func:`twin.plant.modal.sampled_amplitude_ratio`):

* MR-STMD locked, or passive TMD (f = c xdot_d): exact for the modal model;
* C1-C3 with the ideal damper (1), (7), (8): the describing function (first-harmonic stiffness and
  damping, docs/model.md §6) of the clipped force over one cycle x_d = X sin(theta), with the law's applied
  k and Fc at the excitation frequency and at X; X is found by a damped fixed-point iteration (the
  law and the clipping depend on X). Its error is that of the first-harmonic approximation and of the
  sampled estimators (measured on the nominal bridge, C2, damping gain 0.7, F0 = 2 N: the deck
  amplitude within 1-3 %).

A prediction whose stroke amplitude exceeds the MR-STMD's travel is none (the mass would be in contact with its end
stops, twin.plant.end_stops, or, without them, beyond the range the model stands for): that point starts from rest.

A controller that has :meth:`seed_steady_state` (C1-C3) is put into the state it has after a long
harmonic motion at that frequency and amplitude: frequency estimate and filter at omega, X_d at the
predicted amplitude, start-up half cycles over. Other controllers (force tracking of the real MR
damper, a user's own) have no prediction: :func:`predict_steady_state` returns None and the point
starts from rest.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np


from controllers.closed_forms import first_harmonic_coefficients, ideal_damper_cycle
from controllers.passive import NoControl, PassiveViscous
from controllers.semi_active import SemiActiveController
from twin.plant.modal import modal_matrices, sampled_steady_response, zero_order_hold_transition
from twin.plant.parameters import BridgeParameters, TmdParameters
from twin.plant.dampers import IdealDamper

__all__ = ["SteadyStart", "predict_steady_state", "plant_steady_start"]

# Describing-function iteration: samples of the cycle (a multiple of 4; the first-harmonic integrals
# are second order with the force jumps between samples: 1e-5 relative at 400), relaxation, tolerance.
_CYCLE_SAMPLES = 400
_RELAXATION = 0.5
_TOLERANCE = 1e-6
_ITERATIONS = 200


@dataclass(frozen=True)
class SteadyStart:
    """The predicted steady state as complex amplitudes: a signal is Im(Z exp(i phase)) under the
    excitation Fw sin(phase), so its value at phase 0 is Im(Z) and its amplitude |Z| (SI units).

    Attributes:
      deck, stroke: x1 and x_d [m] (stroke 0 when the MR-STMD is locked).
      deck_velocity, stroke_velocity: x1dot, xdot_d [m/s] of the continuous-time states (the modal plant's
        state variables). The MuJoCo twin's velocities are instead taken from the displacements, see
        :func:`twin.plant.model.set_steady_state`.
      angular_frequency: omega of the excitation [rad/s].
    """

    deck: complex
    stroke: complex
    deck_velocity: complex
    stroke_velocity: complex
    angular_frequency: float

    @property
    def deck_amplitude(self) -> float:
        """X1 [m]."""
        return abs(self.deck)

    @property
    def stroke_amplitude(self) -> float:
        """X_d [m]."""
        return abs(self.stroke)


def predict_steady_state(bridge: BridgeParameters, tmd: TmdParameters, controller, *, frequency_hz: float,
                         force_amplitude: float, residual_force: float, control_period: float,
                         locked: bool = False, force_limit: float | None = None) -> SteadyStart | None:
    """Returns the predicted steady state at phase 0 (see the module docstring), or None for a controller
    without a prediction.

    Args:
      bridge, tmd: the plant's parameters.
      controller: NoControl, PassiveViscous or a SemiActiveController (left unchanged: a copy is iterated).
      frequency_hz: excitation [Hz]; force_amplitude: Fw [N]; residual_force: the ideal damper's F0 [N].
      control_period: the tick [s] at which the damper force is sampled and held.
      locked: the MR-STMD locked to the deck.
      force_limit: the ideal damper's rated force [N] (None: none): the cycle's force is clipped to it, and
        an emulated passive TMD whose force reaches it is predicted by the same describing function.
    """
    omega = 2 * math.pi * frequency_hz
    if locked:
        if not isinstance(controller, NoControl):
            return None
        mass, damping, stiffness = modal_matrices(bridge, tmd, locked=True)
        z = sampled_steady_response(mass, damping, stiffness, omega, force_amplitude, control_period)
        return SteadyStart(complex(z[0]), 0j, complex(z[1]), 0j, omega)
    mass, damping, stiffness = modal_matrices(bridge, tmd)
    transition = zero_order_hold_transition(mass, damping, stiffness, omega, 1.0, control_period)

    def response(k, c):
        return sampled_steady_response(mass, damping, stiffness, omega, force_amplitude, control_period, k, c,
                                       transition)

    if isinstance(controller, (NoControl, PassiveViscous)):
        z = response(0.0, getattr(controller, "damping", 0.0))
        if force_limit is not None and isinstance(controller, PassiveViscous):
            z = _limited_viscous(controller.damping, z, response, force_limit, omega)
            if z is None:
                return None
    elif isinstance(controller, SemiActiveController):
        law = copy.deepcopy(controller)
        # first guess: the stroke of a viscous TMD with the law's desired damping c_des (5)
        law.apply_estimates(omega, max(law.initial_amplitude, law.minimum_amplitude), law.startup_half_cycles)
        amplitude = abs(response(0.0, max(law.desired_damping, 1e-9))[1])

        def cycle(amplitude):
            law.apply_estimates(omega, max(amplitude, law.minimum_amplitude), law.startup_half_cycles)
            theta, _, _, force = ideal_damper_cycle(law.applied_stiffness, law.applied_friction, amplitude,
                                                    residual_force, omega, samples=_CYCLE_SAMPLES)
            if force_limit is not None:  # the rated force (>= F0) bounds the clipped force, sign kept
                force = np.clip(force, -force_limit, force_limit)
            return theta, force

        z, _ = _fixed_point(amplitude, cycle, response, omega)  # not converged: the last iterate
        if z is None:
            return None
    else:
        return None
    if abs(z[1]) > tmd.travel:  # the predicted stroke crosses the end stops: no linear prediction holds (from rest)
        return None
    return SteadyStart(complex(z[0]), complex(z[1]), complex(z[2]), complex(z[3]), omega)


def _fixed_point(amplitude, cycle, response, omega):
    """The describing function's fixed point: the stroke amplitude X whose force cycle ``cycle(X) -> (theta,
    force)``, reduced to its first-harmonic stiffness and damping, gives back X through ``response(k, c)`` (the
    sampled-data steady state), relaxed. Returns (z of the last iterate, converged), (None, False) where the
    response is not finite or not positive."""
    z = None
    for _ in range(_ITERATIONS):
        theta, force = cycle(amplitude)
        k, c = first_harmonic_coefficients(theta, force, amplitude, omega)
        z = response(k, c)
        new = abs(z[1])
        if not math.isfinite(new) or new <= 0.0:
            return None, False
        converged = abs(new / amplitude - 1.0) < _TOLERANCE
        amplitude = (1.0 - _RELAXATION) * amplitude + _RELAXATION * new
        if converged:
            return z, True
    return z, False


def _limited_viscous(damping, z, response, force_limit, omega):
    """Returns the steady state of a viscous law c xdot_d whose force the rated force clips (the describing
    function of the saturated force, iterated as for C1-C3); ``z`` unchanged when the force stays below it;
    None if the iteration does not converge."""
    amplitude = abs(z[1])
    if damping * amplitude * omega <= force_limit:
        return z
    theta = (np.arange(_CYCLE_SAMPLES) + 0.5) * (2.0 * np.pi / _CYCLE_SAMPLES)

    def cycle(amplitude):
        return theta, np.clip(damping * amplitude * omega * np.cos(theta), -force_limit, force_limit)

    z, converged = _fixed_point(amplitude, cycle, response, omega)
    return z if converged else None


def plant_steady_start(plant, frequency_hz: float, force_amplitude: float) -> SteadyStart | None:
    """The prediction for a plant (TwinPlant or ModalPlant: ``bridge``, ``tmd``, ``controller``, ``damper``,
    ``settings``, ``locked``) that has just been reset, with its controller seeded (C1-C3,
    ``seed_steady_state``); None, and the controller left as reset, where there is none (a damper other
    than the ideal one, a controller without a prediction). The plant then writes the state itself."""
    if type(plant.damper) is not IdealDamper:
        return None
    start = predict_steady_state(plant.bridge, plant.tmd, plant.controller, frequency_hz=frequency_hz,
                                 force_amplitude=force_amplitude, residual_force=plant.damper.residual_force,
                                 control_period=plant.settings.control_period, locked=plant.locked,
                                 force_limit=plant.damper.force_limit)
    seed = getattr(plant.controller, "seed_steady_state", None)
    if start is not None and seed is not None:
        seed(start.angular_frequency, start.stroke_amplitude)
    return start
