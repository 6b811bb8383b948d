"""Force tracking in the MR damper: the current that makes the real damper exert a desired force (docs/model.md §5).

The control laws (passive viscous emulation, C1, C2, C3) return a desired force f_des. The real MR
damper takes a current. :class:`ForceTrackingController` wraps a force law and turns its output into
a current command, as the paper's scheme (section 2.3 and 5.3.2):

1. **Clipping** (7): f_clip = f_des where f_des xdot_d > 0, else 0 (the damper cannot push).
2. **Feed-forward** from an inverse Bingham model (Stanway et al. 1987; the paper's ref. [34]):
   f = F_c(i) sgn(xdot_d) + c_0 xdot_d, a current-dependent Coulomb force plus an almost
   current-independent viscous force. It is invertible because it has no pre-yield state: the
   Coulomb force needed is |f_clip| - c_0 |xdot_d| and i_ff = F_c^-1 of it (monotonic table).
3. **Proportional feedback** on the load-cell force error: i = i_ff + K_p (|f_clip| - max(s f_meas, 0)),
   s = sgn(xdot_d), i.e. more current while the measured dissipative force is below the target. Just
   after a reversal the pre-yield force still has the previous half cycle's sign (s f_meas < 0); no
   current changes that sign faster, so that part is not fed back (it would hold the current up
   exactly where the target steps down, and the force would overshoot).
4. **Demagnetising pulse**: when the target is far below the residual force
   (|f_clip| < ``far_below_ratio`` F0), the current is set to the (negative) ``demagnetising_current``,
   corrected by the same feedback. Negative current, from there or from the feedback where the force
   exceeds its target (the overshoot after a step down), is allowed for at most
   ``demagnetising_duration`` per half cycle of the motion (a new half cycle starts at each sign
   change of xdot_d) and never below ``demagnetising_limit``; otherwise the command stays >= 0 A.
   Noise on xdot_d can count extra sign changes near a reversal; they only renew the allowance
   during the millisecond or two the noise straddles zero, so a pulse lasts at most about the
   duration plus that (``direction_band`` > 0 would suppress them, at the price of starting each
   pulse late). The pulse cancels remanent magnetisation; a longer or stronger one would magnetise
   the damper the other way (paper, section 5.3.2).

The command is limited to [``demagnetising_limit``, ``maximum_current``] (``minimum_current`` is the
driver's limit, which the command never reaches with the default pulse limit). Nothing here imports the
simulator; measurements in, current out (``Measurements.damper_force`` is the load cell).

**Modes** (``mode``, :data:`TRACKING_MODES`; the column ``on_off`` of the compiled tick's row):

* ``'bingham'`` (default): steps 1-4 above, the paper's force tracking.
* ``'on_off'``: the clipped-optimal rule of Dyke, Spencer, Sain & Carlson (1996, Smart Mater. Struct. 5
  565-575: v = V_max H((f_c - f) f), here with the current for the voltage): i = i_max H((f_clip - f_meas) f_meas), the
  ``maximum_current`` while the load cell's force f_meas has the sign of the clipped desired force f_clip
  (step 1) and is smaller in magnitude, else 0 A. No feed-forward, no feedback gain, no demagnetising pulse.
  (f_clip = 0, a non-dissipative request, always gives 0 A; at rest with f_meas = 0 the rule gives 0 A
  until the residual force gives f_meas a sign.) Both forces are in the twin's sign (+f on the deck).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from controllers.measurements import Measurements

__all__ = ["BinghamModel", "ForceTrackingController", "tracking_errors", "tracking_tick", "tracking_ticks", "tracking_row",
           "TRACKING_MODES"]

#: The force tracking's modes (module docstring): the paper's tracking, or Dyke et al.'s on/off rule.
TRACKING_MODES = ("bingham", "on_off")


def _finite(name: str, value, unit: str, *, minimum: float | None = None, maximum: float | None = None) -> float:
    number = float(value)
    bad = not math.isfinite(number) or (minimum is not None and number < minimum) \
        or (maximum is not None and number > maximum)
    if bad:
        low = "" if minimum is None else f">= {minimum:g}"
        high = "" if maximum is None else f"<= {maximum:g}"
        allowed = " and ".join(part for part in (low, high) if part) or "finite"
        raise ValueError(f"{name} = {value!r} {unit} is out of range; allowed: {allowed} {unit}".replace("  ", " "))
    return number


@dataclass(frozen=True)
class BinghamModel:
    """Bingham model of the MR damper, f = F_c(i) sgn(xdot) + c_0 xdot, as identified on a test rig.

    Attributes:
      currents: constant test currents [A], ascending, >= 0.
      coulomb_forces: F_c at those currents [N], strictly ascending (the yield force grows with
        the current).
      viscous_damping: c_0 [N s/m], >= 0, current independent.
    """

    currents: tuple
    coulomb_forces: tuple
    viscous_damping: float

    def __post_init__(self):
        if len(self.currents) < 2 or len(self.currents) != len(self.coulomb_forces):
            raise ValueError(f"currents has {len(self.currents)} values and coulomb_forces {len(self.coulomb_forces)}; "
                             "allowed: the same number, at least 2")
        for name, values in (("currents", self.currents), ("coulomb_forces", self.coulomb_forces)):
            for a, b in zip(values, values[1:]):
                if not b > a:
                    raise ValueError(f"{name} = {tuple(values)!r} is out of range; allowed: strictly ascending")
        _finite("currents[0]", self.currents[0], "A", minimum=0.0)
        _finite("viscous_damping", self.viscous_damping, "N s/m", minimum=0.0)

    @property
    def tables(self) -> tuple:
        """Returns (currents, coulomb_forces) as float arrays, for the compiled force tracking."""
        tables = self.__dict__.get("_tables")
        if tables is None:
            tables = (np.array(self.currents, dtype=float), np.array(self.coulomb_forces, dtype=float))
            object.__setattr__(self, "_tables", tables)
        return tables

    def force(self, current: float, velocity: float) -> float:
        """Returns the model's force [N] at a constant current [A] and velocity [m/s] (forward model)."""
        currents, forces = self.tables
        fc = _interpolate(currents, forces, float(current))
        sign = 1.0 if velocity > 0 else -1.0 if velocity < 0 else 0.0
        return fc * sign + self.viscous_damping * velocity

    def current_for(self, force: float, velocity: float) -> float:
        """Returns the current [A] for which the model gives the force magnitude ``force`` [N] at the
        speed |velocity| [m/s] (inverse model; clamped to the identified current range)."""
        currents, forces = self.tables
        return _inverse_bingham(currents, forces, float(self.viscous_damping), float(force), float(velocity))


@njit(cache=True, nogil=True)
def _interpolate(xs, ys, x):  # pragma: no cover - compiled
    """Piecewise-linear y(x) through ascending xs, held constant outside."""
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    j = np.searchsorted(xs, x, side="right")  # as bisect.bisect_right
    x0, x1, y0, y1 = xs[j - 1], xs[j], ys[j - 1], ys[j]
    return y0 + (y1 - y0) * (x - x0) / (x1 - x0)


@njit(cache=True, nogil=True)
def _inverse_bingham(currents, coulomb_forces, viscous_damping, force, velocity):  # pragma: no cover - compiled
    """The inverse Bingham model (step 2): the current whose Coulomb force plus c_0 |xdot_d| is ``force``."""
    coulomb = force - viscous_damping * abs(velocity)
    return _interpolate(coulomb_forces, currents, coulomb)


# The force tracking's numbers as one row of floats per simulation, for the compiled tick (:func:`tracking_tick`).
# ``on_off``: 0 for the mode 'bingham', 1 for 'on_off'.
PARAMETER_COLUMNS = ("direction_band", "pulse_ticks", "threshold", "feedback_gain", "demagnetising_current",
                     "demagnetising_limit", "maximum_current", "viscous_damping", "on_off")
STATE_COLUMNS = ("direction", "pulse_left")
(_BAND, _PULSE_TICKS, _THRESHOLD, _GAIN, _DEMAG, _DEMAG_LIMIT, _MAX, _C0, _ON_OFF) = range(len(PARAMETER_COLUMNS))
(_DIRECTION, _PULSE_LEFT) = range(len(STATE_COLUMNS))


@njit(cache=True, nogil=True)
def tracking_tick(parameters, state, currents, coulomb_forces, desired, stroke_velocity,
                  damper_force):  # pragma: no cover - compiled
    """One tick of one force tracking (module docstring, steps 1-4, or the on/off rule where the row's ``on_off``
    is non-zero): from the desired force [N], the estimated stroke velocity [m/s] and the load cell's force [N],
    returns (current command [A], f_clip [N], feed-forward current [A], demagnetising pulse on) and advances the
    half-cycle ``state``."""
    p, s = parameters, state
    v = stroke_velocity
    band = p[_BAND]
    direction = 1.0 if v > band else -1.0 if v < -band else 0.0
    if direction != 0.0 and direction != s[_DIRECTION]:
        s[_DIRECTION] = direction
        s[_PULSE_LEFT] = p[_PULSE_TICKS]  # a new half cycle: a new pulse allowance
    clipped = desired if desired * v > 0.0 else 0.0  # (7)
    if p[_ON_OFF] != 0.0:  # Dyke et al.'s rule: i_max H((f_clip - f_meas) f_meas)
        current = p[_MAX] if (clipped - damper_force) * damper_force > 0.0 else 0.0
        return current, clipped, 0.0, False
    target = abs(clipped)
    delivered = s[_DIRECTION] * damper_force
    if delivered < 0.0:  # pre-yield force still of the previous half cycle: no current corrects its sign
        delivered = 0.0
    error = target - delivered
    if target >= p[_THRESHOLD]:
        feed_forward = _inverse_bingham(currents, coulomb_forces, p[_C0], target, v)
        current = feed_forward + p[_GAIN] * error
    else:
        feed_forward = 0.0
        current = p[_DEMAG] + p[_GAIN] * error
        if current > 0.0:
            current = 0.0
    demagnetising = False
    if current < 0.0:
        if s[_PULSE_LEFT] > 0.0:  # negative current: limited in time (per half cycle) and magnitude
            s[_PULSE_LEFT] -= 1.0
            demagnetising = True
            if current < p[_DEMAG_LIMIT]:
                current = p[_DEMAG_LIMIT]
        else:
            current = 0.0
    elif current > p[_MAX]:
        current = p[_MAX]
    return current, clipped, feed_forward, demagnetising


class ForceTrackingController:
    """A force law (passive, C1, C2, C3) with the paper's force tracking: current out (module docstring).

    Args:
      force_law: callable ``law(measurements) -> f_des`` [N] with ``reset()``.
      bingham: the inverse model's :class:`BinghamModel`.
      residual_force: F0 [N] the scheme assumes (2 N for the prototype without remanence, docs/model.md §1).
      feedback_gain: K_p [A/N], >= 0. Assumption: 0.03 A/N (a 10 N deficit adds 0.3 A). The load cell
        reads the previous tick's force, so the loop's pole is at about -K_p dF/di: with the damper's
        slope of about 49 N/A at low current (twin.plant.mr_damper), the driver's 0.5 ms lag (86 % of a step
        per 1 ms tick) and the pre-yield deformation's share of the change in one tick, K_p dF/di per
        tick is about 1, the stability limit of a proportional loop with a one-tick delay. A larger gain
        chatters where the damper has no magnetic hysteresis (1-3 N tick to tick at 0.04-0.05 A/N). On
        the passive TMD at 3 Hz and 21 mm it lowers the stiffness error of the magnetic hysteresis from
        +140 N/m (no feedback) to +55 N/m (0.6 % of k2).
      far_below_ratio: the pulse condition |f_clip| < ratio F0, 0 <= ratio <= 1 (assumption: 0.5).
      demagnetising_current: pulse level [A], <= 0. Assumption: -0.06 A, the mean remanent
        magnetisation of the model after high currents (twin.plant.mr_damper).
      demagnetising_limit: the most negative pulse current [A], between ``minimum_current`` and
        ``demagnetising_current``. Assumption: -0.09 A (1.5 times the pulse level). The limit matters:
        the yield force grows with |magnetisation|, so once the feedback has driven the damper past
        zero magnetisation a larger force asks for a still more negative current, a runaway that
        re-magnetises the damper the other way (the paper: the negative current "must be limited in
        time and magnitude").
      demagnetising_duration: longest pulse per half cycle [s], >= 0. Assumption: 20 ms (short
        against the 160 ms half period at 3.1 Hz, long against the driver's 0.5 ms lag and its 1 ms for a 0.2 A step).
      maximum_current, minimum_current: command limits [A] (+2 A; the driver's -1 A).
      direction_band: |xdot_d| [m/s] beyond which a sign change starts a new half cycle (default 0;
        0.01 m/s, above the filtered LVDT derivative's noise, delays each pulse by about 3 ms at
        3 Hz and 10 mm, which costs most of its effect where the force steps down at the extreme).
      sample_period: control tick [s] (1 ms).
      mode: 'bingham' (default: steps 1-4) or 'on_off' (Dyke et al.'s rule, module docstring: the maximum current
        or none; the Bingham model and the pulse's arguments are then unused).

    Attributes (after each call, for logs): desired_force, clipped_force, feed_forward_current,
    command_current [A], demagnetising (bool).
    """

    command_kind = "current"

    def __init__(self, force_law, bingham: BinghamModel, *, residual_force: float = 2.0,
                 feedback_gain: float = 0.03, far_below_ratio: float = 0.5, demagnetising_current: float = -0.06,
                 demagnetising_limit: float = -0.09, demagnetising_duration: float = 0.02,
                 maximum_current: float = 2.0, minimum_current: float = -1.0,
                 direction_band: float = 0.0, sample_period: float = 1e-3, mode: str = "bingham"):
        if mode not in TRACKING_MODES:
            raise ValueError(f"mode = {mode!r} is unknown; allowed: {', '.join(TRACKING_MODES)}")
        self.mode = mode
        self.force_law = force_law
        self.bingham = bingham
        self.name = f"{getattr(force_law, 'name', 'law')}+{'tracking' if mode == 'bingham' else 'on_off'}"
        self.residual_force = _finite("residual_force", residual_force, "N", minimum=0.0)
        self.feedback_gain = _finite("feedback_gain", feedback_gain, "A/N", minimum=0.0)
        self.far_below_ratio = _finite("far_below_ratio", far_below_ratio, "", minimum=0.0, maximum=1.0)
        self.maximum_current = _finite("maximum_current", maximum_current, "A", minimum=0.0)
        self.minimum_current = _finite("minimum_current", minimum_current, "A", maximum=0.0)
        self.demagnetising_current = _finite("demagnetising_current", demagnetising_current, "A",
                                             minimum=self.minimum_current, maximum=0.0)
        self.demagnetising_limit = _finite("demagnetising_limit", demagnetising_limit, "A",
                                           minimum=self.minimum_current, maximum=self.demagnetising_current)
        self.demagnetising_duration = _finite("demagnetising_duration", demagnetising_duration, "s", minimum=0.0)
        self.direction_band = _finite("direction_band", direction_band, "m/s", minimum=0.0)
        self.sample_period = _finite("sample_period", sample_period, "s", minimum=1e-6)
        self._pulse_ticks = int(round(self.demagnetising_duration / self.sample_period))
        self._threshold = self.far_below_ratio * self.residual_force
        self.row = tracking_row(self)
        self.state = np.zeros(len(STATE_COLUMNS))
        self.reset()

    def reset(self) -> None:
        """Resets the force law and the half-cycle bookkeeping."""
        self.force_law.reset()
        self.state[:] = 0.0
        self.desired_force = 0.0
        self.clipped_force = 0.0
        self.feed_forward_current = 0.0
        self.command_current = 0.0
        self.demagnetising = False

    def __call__(self, measurements: Measurements) -> float:
        """Returns the current command [A] for the wrapped law's desired force (steps 1-4): the n = 1 case
        of the compiled :func:`tracking_tick`, which the batch engine runs over many simulations."""
        desired = self.force_law(measurements)
        currents, forces = self.bingham.tables
        current, clipped, feed_forward, demagnetising = tracking_tick(
            self.row, self.state, currents, forces, float(desired), float(measurements.stroke_velocity),
            float(measurements.damper_force))
        self.desired_force, self.clipped_force = desired, clipped
        self.demagnetising = demagnetising
        self.feed_forward_current = feed_forward
        self.command_current = current
        return current

    def __getattr__(self, name):
        # The wrapped law's state (estimated frequency, desired stiffness, ...) for logs and FRF columns.
        if name.startswith("_") or name == "force_law":
            raise AttributeError(name)
        return getattr(self.force_law, name)


@njit(cache=True, nogil=True)
def tracking_ticks(parameters, states, currents, coulomb_forces, desired, stroke_velocity, damper_force,
                   command, clipped):  # pragma: no cover - compiled
    """One tick of n force trackings (row i of ``parameters`` and ``states``, one Bingham model): writes the
    current commands [A] and f_clip [N] into ``command`` and ``clipped`` (shape (n,))."""
    for i in range(command.shape[0]):
        command[i], clipped[i], _, _ = tracking_tick(parameters[i], states[i], currents, coulomb_forces, desired[i],
                                                     stroke_velocity[i], damper_force[i])


def tracking_row(controller: ForceTrackingController) -> np.ndarray:
    """Returns the force tracking's parameters as the row :func:`tracking_tick` reads."""
    c = controller
    return np.array([c.direction_band, c._pulse_ticks, c._threshold, c.feedback_gain, c.demagnetising_current,
                     c.demagnetising_limit, c.maximum_current, c.bingham.viscous_damping,
                     1.0 if c.mode == "on_off" else 0.0], dtype=float)


def tracking_errors(desired, actual, velocity, residual_force: float = 0.0) -> dict:
    """Force tracking errors of a record against the clipped desired force (docs/model.md §5), SI units.

    The target is f_clip of (7), or, with ``residual_force`` F0 > 0, the force of the ideal damper
    (8) (f_clip raised to +-F0 while moving), so that only the error the real damper adds to (8) is
    counted. With s = sgn(xdot_d) and e = s (f_act - target), the part e < 0 is the deficit of type
    FTE(a) (the force does not rise as fast as asked, at the displacement extremes) and e > 0 the
    excess of type FTE(b) (the force does not drop to the target near or below F0: remanence,
    overshoot). rms_a^2 + rms_b^2 = rms^2, all over the whole record.

    Args:
      desired: clipped desired force f_clip [N] per sample.
      actual: f_act [N] per sample (true or load cell).
      velocity: xdot_d [m/s] per sample.
      residual_force: F0 [N] of the ideal damper to compare with (0: compare with f_clip).

    Returns:
      dict: rms, rms_a, rms_b, peak_a, peak_b [N]; normalised_rms = rms / rms(target) [-].
    """
    n = len(desired)
    if n == 0 or len(actual) != n or len(velocity) != n:
        raise ValueError(f"desired, actual and velocity have {len(desired)}, {len(actual)}, {len(velocity)} samples; "
                         "allowed: the same number, > 0")
    f0 = _finite("residual_force", residual_force, "N", minimum=0.0)
    sum_a = sum_b = sum_d = 0.0
    peak_a = peak_b = 0.0
    for d, a, v in zip(desired, actual, velocity):
        s = 1.0 if v > 0 else -1.0 if v < 0 else 0.0
        if s != 0.0 and s * d < f0:
            d = s * f0
        e = s * (a - d) if s != 0.0 else a - d
        if e < 0.0:
            sum_a += e * e
            peak_a = max(peak_a, -e)
        else:
            sum_b += e * e
            peak_b = max(peak_b, e)
        sum_d += d * d
    rms_a, rms_b = math.sqrt(sum_a / n), math.sqrt(sum_b / n)
    rms = math.hypot(rms_a, rms_b)
    reference = math.sqrt(sum_d / n)
    return {"rms": rms, "rms_a": rms_a, "rms_b": rms_b, "peak_a": peak_a, "peak_b": peak_b,
            "normalised_rms": rms / reference if reference > 0 else math.nan}
