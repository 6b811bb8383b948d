"""The control laws of many simulations at once: numpy arrays over simulations, no simulator.

:class:`VectorisedController` runs one controller per simulation ("slot") of a batch, each slot
holding a scalar controller object of this package: :class:`~controllers.passive.NoControl`,
:class:`~controllers.passive.PassiveViscous` or a :class:`~controllers.semi_active.SemiActiveController`
(C1, C2, C3). Every control tick it takes the stroke x_d and its velocity of every slot as arrays and
returns the desired forces as an array, with the same numbers, operation by operation, as calling each
scalar controller (tests/test_batch_controllers.py checks this sample by sample):

* the per-sample work of the estimators of SPEC §2 (the Schmitt trigger of the zero crossings, the
  interpolated crossing time, the first-order filter of omega_w, the running peak of |x_d|) is one
  compiled loop over all slots calling the estimators' own kernels
  (:func:`controllers.estimators.frequency_sample`, :func:`~controllers.estimators.amplitude_sample`) on
  each slot's state row; a slot controller's estimators hold views of those rows, so they are current;
* the rare events (a confirmed crossing, about six per second and slot) are handled per slot: the new
  omega_w and X_d go to the slot's scalar controller through
  :meth:`~controllers.semi_active.SemiActiveController.apply_estimates`, which recomputes its law
  (2)-(6), (22) or (26) and the guard; the slot's k and Fc are then copied back into the arrays;
* the force law (1) for all slots: f_des = (c xdot_d + k x_d) + Fc sgn(xdot_d), with c the viscous
  coefficient of a passive slot (k = Fc = 0) and c = 0 for a semi-active slot, which gives bit for bit
  c xdot_d and k x_d +- Fc (adding a zero changes no float);
* a switching law of :mod:`controllers.groundhook` (OpenFAST's ground-hook and phase-difference laws): the
  slot's ``law`` code and gains ``high``, ``low``; its force is the compiled
  :func:`controllers.groundhook.switching_force` of the deck's and the stroke's signals, the function the scalar
  :class:`~controllers.groundhook.SwitchingController` calls (``law`` 0: the force law (1) above).

The scalar controllers keep their public state (estimated frequency, desired and applied stiffness,
friction, guard), so whatever reads it from a scalar controller reads it here from ``slot_controller(i)``.
:meth:`VectorisedController.supports` says whether a controller can be run here.
"""

from __future__ import annotations

import copy

import numpy as np
from numba import njit

from controllers.estimators import (AMPLITUDE_PARAMETERS, AMPLITUDE_STATE, FREQUENCY_PARAMETERS, FREQUENCY_STATE,
                                   amplitude_sample, frequency_sample)
from controllers.groundhook import SwitchingController, switching_forces
from controllers.passive import NoControl, PassiveViscous
from controllers.semi_active import SemiActiveController, force_law

__all__ = ["VectorisedController", "estimator_samples"]


class VectorisedController:
    """Desired damper forces of ``slots`` simulations, each running its own controller.

    Args:
      slots: number of simulations.

    A slot starts with :class:`NoControl`; :meth:`assign` gives it a controller (reset, as at the start of
    a run). :meth:`set_known_frequency` is the excitation frequency the slot's controller is told (used
    by ``frequency_source='known'``), as ``Measurements.excitation_frequency``.
    """

    def __init__(self, slots: int):
        if int(slots) != slots or slots < 1:
            raise ValueError(f"slots = {slots!r} is out of range; allowed: integer >= 1")
        n = self.slots = int(slots)
        self._controllers = [NoControl() for _ in range(n)]
        # force law (1): f_des = (c v + k x) + Fc sgn(v)
        self.viscous = np.zeros(n)
        self.stiffness = np.zeros(n)
        self.friction = np.zeros(n)
        # the switching laws (controllers.groundhook): code (0: none, the force law (1)) and C_HIGH, C_LOW
        self.law = np.zeros(n, dtype=np.int64)
        self.high = np.zeros(n)
        self.low = np.zeros(n)
        # which slots run the estimators (semi-active) and which estimate omega from zero crossings
        self._semi_active = np.zeros(n, dtype=bool)
        self._estimating = np.zeros(n, dtype=bool)
        # the estimators' state and parameter rows (controllers.estimators); a slot controller's estimators
        # hold views of its rows
        self._frequency_state = np.zeros((n, len(FREQUENCY_STATE)))
        self._frequency_parameters = np.zeros((n, len(FREQUENCY_PARAMETERS)))
        self._amplitude_state = np.zeros((n, len(AMPLITUDE_STATE)))
        self._amplitude_parameters = np.zeros((n, len(AMPLITUDE_PARAMETERS)))
        self._events = np.zeros(n, dtype=np.int64)  # slots with an event in the current sample

    @staticmethod
    def supports(controller) -> bool:
        """Whether ``controller`` can run in a slot (NoControl, PassiveViscous, a SwitchingController, C1-C3)."""
        return isinstance(controller, (NoControl, PassiveViscous, SwitchingController, SemiActiveController))

    def slot_controller(self, slot: int):
        """Returns the scalar controller of ``slot`` (its law and estimator state are current)."""
        return self._controllers[slot]

    def assign(self, slot: int, controller, steady_state=None) -> None:
        """Gives ``slot`` the controller and resets it (and the slot's estimators), or, with
        ``steady_state = (omega [rad/s], X_d [m])`` for a semi-active controller, seeds it as
        :meth:`~controllers.semi_active.SemiActiveController.seed_steady_state` does."""
        if not self.supports(controller):
            raise ValueError(f"controller {controller!r} cannot be vectorised; allowed: NoControl, PassiveViscous, "
                             "SwitchingController, SemiActiveController")
        self._controllers[slot] = controller
        if steady_state is not None and isinstance(controller, SemiActiveController):
            controller.seed_steady_state(*steady_state)
        else:
            controller.reset()
        self._bind(slot)
        self._copy_law(slot)

    def _bind(self, slot: int) -> None:
        """Takes the slot controller's parameters (viscous c, switching law and gains) and estimator rows into the
        arrays, and gives its estimators views of its rows."""
        controller = self._controllers[slot]
        self.viscous[slot] = controller.damping if isinstance(controller, PassiveViscous) else 0.0
        switching = isinstance(controller, SwitchingController)
        self.law[slot] = controller.code if switching else 0
        self.high[slot] = controller.high if switching else 0.0
        self.low[slot] = controller.low if switching else 0.0
        semi = isinstance(controller, SemiActiveController)
        self._semi_active[slot] = semi
        self._estimating[slot] = semi and controller.frequency_estimator is not None
        for estimator, state, parameters in ((controller.frequency_estimator if semi else None,
                                              self._frequency_state, self._frequency_parameters),
                                             (controller.amplitude_estimator if semi else None,
                                              self._amplitude_state, self._amplitude_parameters)):
            if estimator is not None:
                state[slot] = estimator.state
                parameters[slot] = estimator.parameters
                estimator.state = state[slot]

    def set_known_frequency(self, slot: int, angular_frequency: float) -> None:
        """Tells the slot's controller the excitation's omega [rad/s] (frequency_source='known' uses it)."""
        controller = self._controllers[slot]
        if self._semi_active[slot] and not self._estimating[slot] \
                and angular_frequency != controller.estimated_frequency:
            controller._set_known_frequency(angular_frequency)
            self._copy_law(slot)

    def _copy_law(self, slot: int) -> None:
        controller = self._controllers[slot]
        if self._semi_active[slot]:
            self.stiffness[slot] = controller.applied_stiffness
            self.friction[slot] = controller.applied_friction
        else:
            self.stiffness[slot] = self.friction[slot] = 0.0

    def __call__(self, stroke: np.ndarray, stroke_velocity: np.ndarray, deck_displacement: np.ndarray | None = None,
                 deck_velocity: np.ndarray | None = None) -> np.ndarray:
        """Takes one sample of x_d [m] and xdot_d [m/s] per slot (and of the deck's x1 [m] and xdot_1 [m/s], which
        the switching laws need); returns f_des per slot [N]."""
        self.estimate(stroke)
        stroke, stroke_velocity = np.asarray(stroke, dtype=float), np.asarray(stroke_velocity, dtype=float)
        force = _force_laws(self.viscous, self.stiffness, self.friction, stroke, stroke_velocity, np.empty(self.slots))
        switching = self.law != 0
        if switching.any():
            if deck_displacement is None or deck_velocity is None:
                raise ValueError("deck_displacement = None is out of range with a switching law; allowed: the deck's "
                                 "x1 [m] and xdot_1 [m/s] per slot")
            x1, v1 = np.asarray(deck_displacement, dtype=float), np.asarray(deck_velocity, dtype=float)
            laws = np.empty(self.slots)
            switching_forces(self.law, self.high, self.low, x1, v1, stroke, stroke_velocity, laws)
            force = np.where(switching, laws, force)
        return force

    def estimate(self, stroke: np.ndarray) -> None:
        """Takes one sample of x_d [m] per slot into the estimators and, at a slot's confirmed crossing, gives
        its scalar controller the new omega_w and X_d (the law arrays ``stiffness`` and ``friction`` are then
        current for this sample). The per-sample arithmetic runs compiled (:func:`estimator_samples`, which
        twin.engine.compiled's single run calls too)."""
        events = estimator_samples(stroke, self._semi_active, self._estimating, self._frequency_state,
                           self._frequency_parameters, self._amplitude_state, self._amplitude_parameters, self._events)
        for slot in self._events[:events]:
            controller = self._controllers[slot]
            omega = controller.frequency_estimator.angular_frequency if self._estimating[slot] \
                else controller.estimated_frequency
            estimator = controller.amplitude_estimator
            controller.apply_estimates(omega, estimator.amplitude, estimator.half_cycles)
            self._copy_law(slot)

    def snapshot(self, slot: int):
        """Returns the slot's whole controller state, for :meth:`restore`."""
        return copy.deepcopy(self._controllers[slot])

    def restore(self, slot: int, snapshot) -> None:
        """Restores a state taken by :meth:`snapshot` into ``slot``."""
        self._controllers[slot] = copy.deepcopy(snapshot)
        self._bind(slot)
        self._copy_law(slot)


@njit(cache=True, nogil=True)
def estimator_samples(x, semi_active, estimating, frequency_state, frequency_parameters, amplitude_state,
              amplitude_parameters, events):  # pragma: no cover - compiled
    """One sample of every semi-active slot's estimators (the kernels of controllers.estimators on the slot's
    rows): omega_w from the zero crossings where the slot estimates it, X_d everywhere. Writes the slots whose
    sample ended a half cycle into ``events``; returns their count."""
    count_events = 0
    for i in range(x.shape[0]):
        if not semi_active[i]:
            continue
        if estimating[i]:
            frequency_sample(frequency_state[i], frequency_parameters[i], x[i])
        if amplitude_sample(amplitude_state[i], amplitude_parameters[i], x[i]):
            events[count_events] = i
            count_events += 1
    return count_events


@njit(cache=True, nogil=True)
def _force_laws(viscous, stiffness, friction, stroke, stroke_velocity, out):  # pragma: no cover - compiled
    """controllers.semi_active.force_law per slot, into ``out``."""
    for i in range(out.shape[0]):
        out[i] = force_law(viscous[i], stiffness[i], friction[i], stroke[i], stroke_velocity[i])
    return out
