"""The control laws of many simulations at once: numpy arrays over simulations, no simulator.

:class:`VectorisedController` runs one controller per simulation ("slot") of a batch, each slot
holding a scalar controller object of this package: :class:`~controllers.passive.NoControl`,
:class:`~controllers.passive.PassiveViscous` or a :class:`~controllers.semi_active.SemiActiveController`
(C1, C2, C3). Every control tick it takes the stroke x_d and its velocity of every slot as arrays and
returns the desired forces as an array, with the same numbers, operation by operation, as calling each
scalar controller (tests/test_batch_controllers.py checks this sample by sample):

* the per-sample work of the estimators of SPEC §2 (the Schmitt trigger of the zero crossings, the
  interpolated crossing time, the first-order filter of omega_w, the running peak of |x_d|) is done in
  numpy over all slots, with the arithmetic of :mod:`controllers.estimators` written the same way;
* the rare events (a confirmed crossing, about six per second and slot) are handled per slot: the new
  omega_w and X_d go to the slot's scalar controller through
  :meth:`~controllers.semi_active.SemiActiveController.apply_estimates`, which recomputes its law
  (2)-(6), (22) or (26) and the guard; the slot's k and Fc are then copied back into the arrays;
* the force law (1) for all slots: f_des = (c xdot_d + k x_d) + Fc sgn(xdot_d), with c the viscous
  coefficient of a passive slot (k = Fc = 0) and c = 0 for a semi-active slot, which gives bit for bit
  c xdot_d and k x_d +- Fc (adding a zero changes no float).

The scalar controllers keep their public state (estimated frequency, desired and applied stiffness,
friction, guard), so whatever reads it from a scalar controller reads it here from ``slot_controller(i)``.
Only the 'peak' amplitude method is vectorised; :meth:`VectorisedController.supports` says whether a
controller can be run here.
"""

from __future__ import annotations

import copy
import math

import numpy as np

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
        self._scratch = np.zeros(n)
        self._candidate = np.zeros(n)
        self._last_crossing = np.full(n, math.nan)
        self._crossing_before = np.full(n, math.nan)
        self._raw = np.ones(n)
        self._filtered = np.ones(n)
        self._peak = np.zeros(n)
        self._half_cycles = np.zeros(n, dtype=np.int64)
        self._amplitude = np.zeros(n)

    @staticmethod
    def supports(controller) -> bool:
        """Whether ``controller`` can run in a slot (NoControl, PassiveViscous, C1-C3 with 'peak' X_d)."""
        if isinstance(controller, (NoControl, PassiveViscous)):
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
                             "SemiActiveController with amplitude_method='peak'")
        self._controllers[slot] = controller
        if steady_state is not None and isinstance(controller, SemiActiveController):
            controller.seed_steady_state(*steady_state)
        else:
            controller.reset()
        semi = isinstance(controller, SemiActiveController)
        self._semi_active[slot] = semi
        self._estimating[slot] = semi and controller.frequency_estimator is not None
        self.viscous[slot] = controller.damping if isinstance(controller, PassiveViscous) else 0.0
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

    def __call__(self, stroke: np.ndarray, stroke_velocity: np.ndarray) -> np.ndarray:
        """Takes one sample of x_d [m] and xdot_d [m/s] per slot; returns f_des of (1) per slot [N]."""
        x = stroke
        # ZeroCrossingFrequencyEstimator.update: the interpolated time of a sign change between samples.
        # Before the first sample `previous` is NaN, so the first sample may be flagged, with a NaN
        # candidate; a confirmed crossing needs a later sign change, which overwrites it first.
        negative = x < 0.0
        change = negative != self._previous_negative
        if np.count_nonzero(change):  # (count_nonzero: a C call, several times cheaper than .any())
            i = np.flatnonzero(change)
            p = self._previous[i]
            count = self._tick - self._origin[i]
            self._candidate[i] = (count - 1 + p / (p - x[i])) * self._sample_period[i]
        # Both estimators: x_d leaves the hysteresis band on a side other than the last one left
        events = ()
        entered = (x > self._upper) | (x < self._lower)
        if np.count_nonzero(entered):
            events = np.flatnonzero(entered)
            for slot in events:
                if self._side[slot] != 0:
                    self._confirm_crossing(slot)
                self._side[slot] = 1 if x[slot] > 0.0 else -1
                self._peak[slot] = 0.0
                self._set_band(slot)
        scratch = self._scratch
        np.subtract(self._raw, self._filtered, out=scratch)
        scratch *= self._gain
        self._filtered += scratch
        np.maximum(self._peak, np.abs(x), out=self._peak)
        for slot in events:
            if self._semi_active[slot] and self._half_cycles[slot] != self._controllers[slot]._half_cycles:
                controller = self._controllers[slot]
                omega = self._filtered[slot] if self._estimating[slot] else controller.estimated_frequency
                controller.apply_estimates(float(omega), float(self._amplitude[slot]), int(self._half_cycles[slot]))
                self._copy_law(slot)
        self._tick += 1
        np.copyto(self._previous, x)
        self._previous_negative = negative
        return (self.viscous * stroke_velocity + self.stiffness * x) + self.friction * np.sign(stroke_velocity)

    def _confirm_crossing(self, slot: int) -> None:
        """A confirmed crossing: the frequency estimator's raw period and the amplitude of the half cycle."""
        time = self._candidate[slot]
        before = self._last_crossing[slot]
        period = time - self._crossing_before[slot]  # NaN until two crossings are known
        if period > 0.0:
            self._raw[slot] = 2.0 * math.pi / period
        self._crossing_before[slot] = before
        self._last_crossing[slot] = time
        self._amplitude[slot] = max(self._peak[slot], self._minimum_amplitude[slot])
        self._half_cycles[slot] += 1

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

    _STATE = ("viscous", "stiffness", "friction", "_semi_active", "_estimating", "_sample_period", "_hysteresis",
              "_gain", "_minimum_amplitude", "_previous", "_previous_negative", "_side", "_upper", "_lower",
              "_candidate", "_last_crossing", "_crossing_before", "_raw", "_filtered", "_peak", "_half_cycles",
              "_amplitude")
