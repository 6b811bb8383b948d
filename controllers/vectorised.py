"""The control laws of many simulations at once: numpy arrays over simulations, no simulator.

:class:`VectorisedController` runs one controller per simulation ("slot") of a batch, each slot
holding a scalar controller object of this package: :class:`~controllers.passive.NoControl`,
:class:`~controllers.passive.PassiveViscous` or a :class:`~controllers.semi_active.SemiActiveController`
(C1, C2, C3). Every control tick it takes the stroke x_d and its velocity of every slot as arrays and
returns the desired forces as an array, with the same numbers, operation by operation, as calling each
scalar controller (tests/test_batch_controllers.py checks this sample by sample):

* the per-sample work of the estimators of SPEC §2 (the Schmitt trigger of the zero crossings, the
  interpolated crossing time, the first-order filter of omega_w, the running peak of |x_d|) is one
  compiled loop over all slots (numba, without fast-math), with the arithmetic of
  :mod:`controllers.estimators` written the same way;
* the rare events (a confirmed crossing, about six per second and slot) are handled per slot: the new
  omega_w and X_d go to the slot's scalar controller through
  :meth:`~controllers.semi_active.SemiActiveController.apply_estimates`, which recomputes its law
  (2)-(6), (22) or (26) and the guard; the slot's k and Fc are then copied back into the arrays;
* the force law (1) for all slots: f_des = (c xdot_d + k x_d) + Fc sgn(xdot_d), with c the viscous
  coefficient of a passive slot (k = Fc = 0) and c = 0 for a semi-active slot, which gives bit for bit
  c xdot_d and k x_d +- Fc (adding a zero changes no float).

* a switching law of :mod:`controllers.groundhook` (OpenFAST's ground-hook and phase-difference laws): the
  slot's ``law`` code and gains ``high``, ``low``; its force is the compiled
  :func:`controllers.groundhook.switching_force` of the deck's and the stroke's signals, the function the scalar
  :class:`~controllers.groundhook.SwitchingController` calls (``law`` 0: the force law (1) above).

The scalar controllers keep their public state (estimated frequency, desired and applied stiffness,
friction, guard), so whatever reads it from a scalar controller reads it here from ``slot_controller(i)``.
Only the 'peak' amplitude method is vectorised; :meth:`VectorisedController.supports` says whether a
controller can be run here.
"""

from __future__ import annotations

import copy
import math

import numpy as np
from numba import njit

from controllers.groundhook import SwitchingController, switching_forces
from controllers.passive import NoControl, PassiveViscous
from controllers.semi_active import SemiActiveController

__all__ = ["VectorisedController"]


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
        # estimator parameters
        self._sample_period = np.ones(n)
        self._hysteresis = np.full(n, math.inf)  # slots without estimators never leave the band: no events
        self._gain = np.ones(n)
        self._minimum_amplitude = np.full(n, 1e-4)
        # estimator state (ZeroCrossingFrequencyEstimator and HalfCycleAmplitudeEstimator: both see the
        # same samples through the same band, so they share the side of the band and the sample count)
        self._tick = 0                               # calls so far; a slot's sample count is tick - origin
        self._origin = np.zeros(n, dtype=np.int64)
        self._previous = np.full(n, math.nan)        # NaN: no sample yet (never a sign change, see __call__)
        self._previous_negative = np.zeros(n, dtype=bool)
        self._side = np.zeros(n, dtype=np.int8)
        self._upper = np.full(n, math.inf)           # the band's edges the slot's next event lies beyond
        self._lower = np.full(n, -math.inf)
        self._candidate = np.zeros(n)
        self._last_crossing = np.full(n, math.nan)
        self._crossing_before = np.full(n, math.nan)
        self._raw = np.ones(n)
        self._filtered = np.ones(n)
        self._peak = np.zeros(n)
        self._half_cycles = np.zeros(n, dtype=np.int64)
        self._amplitude = np.zeros(n)
        self._events = np.zeros(n, dtype=np.int64)  # slots with an event in the current sample

    @staticmethod
    def supports(controller) -> bool:
        """Whether ``controller`` can run in a slot (NoControl, PassiveViscous, a SwitchingController, C1-C3 with
        'peak' X_d)."""
        if isinstance(controller, (NoControl, PassiveViscous, SwitchingController)):
            return True
        return isinstance(controller, SemiActiveController) and controller.amplitude_method == "peak"

    def slot_controller(self, slot: int):
        """Returns the scalar controller of ``slot`` (its law state is current)."""
        return self._controllers[slot]

    def assign(self, slot: int, controller, steady_state=None) -> None:
        """Gives ``slot`` the controller and resets it (and the slot's estimators), or, with
        ``steady_state = (omega [rad/s], X_d [m])`` for a semi-active controller, seeds it as
        :meth:`~controllers.semi_active.SemiActiveController.seed_steady_state` does."""
        if not self.supports(controller):
            raise ValueError(f"controller {controller!r} cannot be vectorised; allowed: NoControl, PassiveViscous, "
                             "SwitchingController, SemiActiveController with amplitude_method='peak'")
        self._controllers[slot] = controller
        if steady_state is not None and isinstance(controller, SemiActiveController):
            controller.seed_steady_state(*steady_state)
        else:
            controller.reset()
        semi = isinstance(controller, SemiActiveController)
        self._semi_active[slot] = semi
        self._estimating[slot] = semi and controller.frequency_estimator is not None
        self.viscous[slot] = controller.damping if isinstance(controller, PassiveViscous) else 0.0
        switching = isinstance(controller, SwitchingController)
        self.law[slot] = controller.code if switching else 0
        self.high[slot] = controller.high if switching else 0.0
        self.low[slot] = controller.low if switching else 0.0
        self._hysteresis[slot] = math.inf
        if semi:
            amplitude = controller.amplitude_estimator
            self._hysteresis[slot] = controller.hysteresis
            self._minimum_amplitude[slot] = amplitude.minimum_amplitude
            self._amplitude[slot] = amplitude.amplitude
            estimator = controller.frequency_estimator
            if estimator is not None:
                self._sample_period[slot] = estimator.sample_period
                self._gain[slot] = estimator._gain
                self._raw[slot], self._filtered[slot] = estimator.raw_angular_frequency, estimator.angular_frequency
        self._origin[slot] = self._tick
        self._previous[slot] = math.nan
        self._previous_negative[slot] = False
        self._side[slot] = 0
        self._set_band(slot)
        self._candidate[slot] = 0.0
        self._last_crossing[slot] = self._crossing_before[slot] = math.nan
        self._peak[slot] = 0.0
        self._half_cycles[slot] = controller.amplitude_estimator.half_cycles if semi else 0
        self._copy_law(slot)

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

    def _set_band(self, slot: int) -> None:
        """Where x_d must go for the slot's next event: out of the band on the side not yet left."""
        h, side = self._hysteresis[slot], self._side[slot]
        self._upper[slot] = math.inf if side == 1 else h
        self._lower[slot] = -math.inf if side == -1 else -h

    def __call__(self, stroke: np.ndarray, stroke_velocity: np.ndarray, deck_displacement: np.ndarray | None = None,
                 deck_velocity: np.ndarray | None = None) -> np.ndarray:
        """Takes one sample of x_d [m] and xdot_d [m/s] per slot (and of the deck's x1 [m] and xdot_1 [m/s], which
        the switching laws need); returns f_des per slot [N]."""
        self.estimate(stroke)
        force = (self.viscous * stroke_velocity + self.stiffness * stroke) + self.friction * np.sign(stroke_velocity)
        switching = self.law != 0
        if switching.any():
            if deck_displacement is None or deck_velocity is None:
                raise ValueError("deck_displacement = None is out of range with a switching law; allowed: the deck's "
                                 "x1 [m] and xdot_1 [m/s] per slot")
            x1, v1 = np.asarray(deck_displacement, dtype=float), np.asarray(deck_velocity, dtype=float)
            laws = np.empty(self.slots)
            switching_forces(self.law, self.high, self.low, x1, v1, np.asarray(stroke, dtype=float),
                             np.asarray(stroke_velocity, dtype=float), laws)
            force = np.where(switching, laws, force)
        return force

    def estimate(self, stroke: np.ndarray) -> None:
        """Takes one sample of x_d [m] per slot into the estimators and, at a slot's confirmed crossing, gives
        its scalar controller the new omega_w and X_d (the law arrays ``stiffness`` and ``friction`` are then
        current for this sample). The per-sample arithmetic runs compiled (:func:`_estimate`)."""
        events = _estimate(stroke, self._tick, self._origin, self._previous, self._previous_negative, self._side,
                           self._upper, self._lower, self._hysteresis, self._candidate, self._last_crossing,
                           self._crossing_before, self._raw, self._filtered, self._gain, self._peak, self._half_cycles,
                           self._amplitude, self._minimum_amplitude, self._sample_period, self._events)
        for slot in self._events[:events]:
            if self._semi_active[slot] and self._half_cycles[slot] != self._controllers[slot]._half_cycles:
                controller = self._controllers[slot]
                omega = self._filtered[slot] if self._estimating[slot] else controller.estimated_frequency
                controller.apply_estimates(float(omega), float(self._amplitude[slot]), int(self._half_cycles[slot]))
                self._copy_law(slot)
        self._tick += 1

    def snapshot(self, slot: int):
        """Returns the slot's whole controller state, for :meth:`restore`."""
        arrays = {name: getattr(self, name)[slot].copy() for name in self._STATE}
        return copy.deepcopy(self._controllers[slot]), arrays, int(self._tick - self._origin[slot])

    def restore(self, slot: int, snapshot) -> None:
        """Restores a state taken by :meth:`snapshot` into ``slot``."""
        controller, arrays, count = snapshot
        self._controllers[slot] = copy.deepcopy(controller)
        for name, value in arrays.items():
            getattr(self, name)[slot] = value
        self._origin[slot] = self._tick - count

    _STATE = ("viscous", "stiffness", "friction", "law", "high", "low", "_semi_active", "_estimating", "_sample_period", "_hysteresis",
              "_gain", "_minimum_amplitude", "_previous", "_previous_negative", "_side", "_upper", "_lower",
              "_candidate", "_last_crossing", "_crossing_before", "_raw", "_filtered", "_peak", "_half_cycles",
              "_amplitude")


@njit(cache=True, error_model="numpy", nogil=True)
def _estimate(x, tick, origin, previous, previous_negative, side, upper, lower, hysteresis, candidate, last_crossing,
              crossing_before, raw, filtered, gain, peak, half_cycles, amplitude, minimum_amplitude, sample_period,
              events):  # pragma: no cover - compiled
    """One sample of every slot's estimators, the arithmetic of ZeroCrossingFrequencyEstimator.update and
    HalfCycleAmplitudeEstimator.update in the same order (no fast-math: the floats are the scalar ones).

    The interpolated time of a sign change between samples (before the first sample ``previous`` is NaN, so
    the first sample may be flagged with a NaN candidate; a confirmed crossing needs a later sign change,
    which overwrites it first); a confirmed crossing where x_d leaves the hysteresis band on a side other
    than the last one left (the raw period and the half cycle's amplitude); the first-order filter of
    omega_w; the running peak of |x_d|. Writes the slots with an event into ``events``; returns their count.
    """
    count_events = 0
    for i in range(x.shape[0]):
        xi = x[i]
        negative = xi < 0.0
        if negative != previous_negative[i]:
            p = previous[i]
            candidate[i] = (tick - origin[i] - 1 + p / (p - xi)) * sample_period[i]
        if xi > upper[i] or xi < lower[i]:
            if side[i] != 0:  # a confirmed crossing
                time = candidate[i]
                before = last_crossing[i]
                period = time - crossing_before[i]  # NaN until two crossings are known
                if period > 0.0:
                    raw[i] = 2.0 * math.pi / period
                crossing_before[i] = before
                last_crossing[i] = time
                amplitude[i] = minimum_amplitude[i] if minimum_amplitude[i] > peak[i] else peak[i]
                half_cycles[i] += 1
            side[i] = 1 if xi > 0.0 else -1
            peak[i] = 0.0
            h = hysteresis[i]
            upper[i] = math.inf if side[i] == 1 else h
            lower[i] = -math.inf if side[i] == -1 else -h
            events[count_events] = i
            count_events += 1
        filtered[i] += (raw[i] - filtered[i]) * gain[i]
        magnitude = abs(xi)
        if magnitude > peak[i]:
            peak[i] = magnitude
        previous[i] = xi
        previous_negative[i] = negative
    return count_events
