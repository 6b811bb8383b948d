"""A fail-safe supervisor: it watches the sensors and the law's command and falls back to a passive friction
damper when they are implausible, and back to the law when they recover.

:class:`FailSafeSupervisor` sits between a current-commanding controller (the force tracking around a law, or
any ``controller(measurements) -> current``) and the current driver: the plant calls it at every control tick
with the measurements and the controller's command, ``supervisor(measurements, command) -> current``
(``twin.engine.simulation.TwinPlant``, argument ``supervisor``). It sees only
:class:`controllers.measurements.Measurements` and that command. At every control tick it checks:

1. **stuck LVDT**: the stroke reading has not moved by more than ``stroke_tolerance`` for ``stuck_ticks``
   ticks while the deck's laser moved by at least ``motion_threshold`` over the same ticks (a TMD whose deck
   moves cannot keep its stroke still to a fraction of the LVDT's noise). A dropout (reads 0) and a stuck
   reading are both caught here (a dropout also by check 4).
2. **stuck load cell**: the same for the force reading, ``force_tolerance``.
3. **out of range**: a reading not finite, or at (or beyond) its sensor's saturation (|x_d| >= ``stroke_limit``,
   |f_act| >= ``force_limit`` or |x1| >= ``deck_limit``, 0.999 of the ranges) for ``stuck_ticks`` consecutive
   ticks. A healthy stroke whose peaks just exceed the LVDT's range is clipped for a few ticks per half cycle
   (20 ticks at 2 % over the range at 3 Hz) and does not trip it; a sensor failed to its rail, or a stroke far
   beyond the range (the law then blind over much of the cycle), does.
4. **implausible noise on the LVDT**: the rms of its second difference x_k - 2 x_(k-1) + x_(k-2) (an
   exponentially weighted mean over ``noise_ticks``) above ``noise_threshold``. A band-limited stroke of
   amplitude X at omega has a second difference of X (omega h)^2 (16 um for 25 mm at 4 Hz and 1 ms); white
   noise of rms sigma gives sqrt(6) sigma. The threshold is set well above both, so a healthy run never
   trips; a jump (a dropout) trips it at once.
5. **frozen command** (a controller that hangs, its output held): the controller's command exactly
   unchanged for ``frozen_ticks`` ticks while the stroke moves by at least ``frozen_motion`` (max - min). The
   force tracking's command varies at every tick with the load cell's noise except where it is 0 A: where
   (7) clips the force (at most a half cycle: the longest stretch in the built-in scenarios run with the MR
   damper is 146 ticks, against 161 ticks of a half period) and where the desired force is below the
   tracking's 1 N pulse threshold for a long time (a small stroke: the passive law at c2 asks for 1 N at a
   0.66 mm stroke at 3.1 Hz). Hence the defaults: ``frozen_ticks`` a whole TMD period (323 ms) and
   ``frozen_motion`` 4 mm (a 2 mm stroke amplitude, three times 0.66 mm).

Any check firing switches to the **fallback**: a constant current ``fallback_current``, i.e. the damper as a
friction damper of constant yield force. Its force F_c gives, at the stroke amplitude X and the angular
frequency omega, the equivalent viscous damping of Coulomb friction c_eq = 4 F_c / (pi omega X) (equal
dissipation per cycle, 4 F_c X = pi c_eq omega X^2: Den Hartog J P 1931, "Forced vibrations with combined
Coulomb and viscous friction", Trans. ASME 53, APM-53-9, 107-115; Den Hartog 1956, *Mechanical Vibrations*,
4th ed., McGraw-Hill, section 8.4). The factory (``twin.engine.factory``) sets F_c so that c_eq is Den
Hartog's optimum c2 at a design stroke amplitude; it works without any sensor. The supervisor returns to
the law after every check has been quiet for ``recovery_ticks`` consecutive ticks (hysteresis: a signal
that flickers does not toggle the damper at the tick rate). When the sensor checks (1-4) go quiet after one
fired, the controller is restarted (the ``restart`` callable, its ``reset``): its estimates (C1-C3's frequency and amplitude) were
computed from the faulty signals (after a 0.5 mm noise burst C2's zero-crossing frequency estimate is 80 Hz
and its command sits at 2 A, locking the TMD, long after the burst), and the fallback keeps the damper until the
restarted law has been quiet for ``recovery_ticks``.

Stated detection time: a stuck or dropped-out LVDT, a stuck load cell and a crash are detected within
``stuck_ticks`` (resp. ``frozen_ticks``) ticks of the fault (a quarter of the TMD's period by default: within
one half cycle; a crash within one period, two half cycles), provided the deck (resp. the stroke) moves by
``motion_threshold`` (``frozen_motion``) meanwhile; a reading out of range within ``stuck_ticks``, noise and a
dropout's jump within a few ticks.

The checks are one compiled tick (:func:`supervisor_tick`) over a parameter row and a state row, as the other
devices (``controllers.force_tracking``), so a batch engine can run it over many simulations. With every
check quiet the controller's command is returned unchanged (the same float): a healthy run is bit-identical
with and without the supervisor.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from controllers.measurements import Measurements

__all__ = ["FailSafeSupervisor", "supervisor_tick", "CAUSES"]

#: What tripped the supervisor, by bit of its cause code.
CAUSES = ("stroke stuck", "force stuck", "out of range", "stroke noise", "command frozen")
PARAMETER_COLUMNS = ("stuck_ticks", "stroke_tolerance", "force_tolerance", "motion_threshold", "stroke_limit",
                     "force_limit", "deck_limit", "noise_weight", "noise_threshold", "frozen_ticks", "recovery_ticks",
                     "fallback_current", "frozen_motion")
STATE_COLUMNS = ("stroke_ref", "stroke_count", "stroke_deck_min", "stroke_deck_max",
                 "force_ref", "force_count", "force_deck_min", "force_deck_max",
                 "command_ref", "command_count", "command_deck_min", "command_deck_max",
                 "previous_stroke", "previous_stroke_2", "seen", "noise_mean_square", "saturated",
                 "fallback", "quiet", "cause", "trips", "sensors_bad")
(_STUCK_TICKS, _STROKE_TOL, _FORCE_TOL, _MOTION, _STROKE_LIMIT, _FORCE_LIMIT, _DECK_LIMIT, _NOISE_WEIGHT,
 _NOISE_THRESHOLD, _FROZEN_TICKS, _RECOVERY_TICKS, _FALLBACK, _FROZEN_MOTION) = range(len(PARAMETER_COLUMNS))
(_S_REF, _S_COUNT, _S_MIN, _S_MAX, _F_REF, _F_COUNT, _F_MIN, _F_MAX, _C_REF, _C_COUNT, _C_MIN, _C_MAX,
 _PREV, _PREV2, _SEEN, _NOISE_MS, _SATURATED, _FALLBACK_ON, _QUIET, _CAUSE, _TRIPS, _SENSORS_BAD) = range(
    len(STATE_COLUMNS))


@njit(cache=True, nogil=True)
def _still(s, ref, count, low, high, value, other, tolerance, ticks, motion):  # pragma: no cover - compiled
    """Advances one channel's 'unchanged while another signal moves' counter; True when the value has held
    for ``ticks`` while ``other`` moved by ``motion`` (max - min)."""
    if s[count] > 0.0 and abs(value - s[ref]) <= tolerance:
        s[count] += 1.0
        if other < s[low]:
            s[low] = other
        if other > s[high]:
            s[high] = other
    else:
        s[ref] = value
        s[count] = 1.0
        s[low] = other
        s[high] = other
    return s[count] >= ticks and s[high] - s[low] >= motion


@njit(cache=True, nogil=True)
def supervisor_tick(parameters, state, deck_displacement, stroke, damper_force, command):  # pragma: no cover
    """One tick of one supervisor (module docstring): from the readings x1, x_d [m], f_act [N] and the wrapped
    controller's command [A], returns (fallback on, cause code of this tick, restart the controller) and
    advances ``state``. The restart flag is set at the tick the sensor checks (1-4) go quiet after one fired."""
    p, s = parameters, state
    cause = 0
    if _still(s, _S_REF, _S_COUNT, _S_MIN, _S_MAX, stroke, deck_displacement, p[_STROKE_TOL], p[_STUCK_TICKS],
              p[_MOTION]):
        cause |= 1
    if _still(s, _F_REF, _F_COUNT, _F_MIN, _F_MAX, damper_force, deck_displacement, p[_FORCE_TOL], p[_STUCK_TICKS],
              p[_MOTION]):
        cause |= 2
    finite = math.isfinite(stroke) and math.isfinite(damper_force) and math.isfinite(deck_displacement)
    if finite and (abs(stroke) >= p[_STROKE_LIMIT] or abs(damper_force) >= p[_FORCE_LIMIT]
                   or abs(deck_displacement) >= p[_DECK_LIMIT]):
        s[_SATURATED] += 1.0
    else:
        s[_SATURATED] = 0.0
    if not finite or s[_SATURATED] >= p[_STUCK_TICKS]:
        cause |= 4
    if s[_SEEN] >= 2.0:
        d2 = stroke - 2.0 * s[_PREV] + s[_PREV2]
        if math.isfinite(d2):
            s[_NOISE_MS] += p[_NOISE_WEIGHT] * (d2 * d2 - s[_NOISE_MS])
        if s[_NOISE_MS] > p[_NOISE_THRESHOLD] * p[_NOISE_THRESHOLD]:
            cause |= 8
    else:
        s[_SEEN] += 1.0
    s[_PREV2] = s[_PREV]
    s[_PREV] = stroke
    sensors_bad = cause != 0
    restart = s[_SENSORS_BAD] != 0.0 and not sensors_bad
    s[_SENSORS_BAD] = 1.0 if sensors_bad else 0.0
    if _still(s, _C_REF, _C_COUNT, _C_MIN, _C_MAX, command, stroke, 0.0, p[_FROZEN_TICKS], p[_FROZEN_MOTION]):
        cause |= 16
    if cause != 0:
        if s[_FALLBACK_ON] == 0.0:
            s[_TRIPS] += 1.0
        s[_FALLBACK_ON] = 1.0
        s[_QUIET] = 0.0
        s[_CAUSE] = float(int(s[_CAUSE]) | cause)
    elif s[_FALLBACK_ON] != 0.0:
        s[_QUIET] += 1.0
        if s[_QUIET] >= p[_RECOVERY_TICKS]:
            s[_FALLBACK_ON] = 0.0
            s[_QUIET] = 0.0
    return s[_FALLBACK_ON] != 0.0, cause, restart


class FailSafeSupervisor:
    """The fail-safe supervisor of a current-commanding controller (module docstring).

    Args:
      restart: callable without arguments that restarts the controller (its ``reset``) when the sensors
        recover; None: no restart.
      fallback_current: the passive setting [A], >= 0 (the factory: friction of c_eq = Den Hartog's c2).
      tmd_period: the TMD's natural period T2 [s]; the windows below default to fractions of it.
      sample_period: the control tick h [s].
      stroke_range, force_range, deck_range: the sensors' ranges [m, N, m] (a reading at 0.999 of one is
        out of range).
      stroke_tolerance, force_tolerance: [m, N] a change below which a reading counts as unchanged. Default
        0.1 of the sensors' noise levels (``stroke_noise``, ``force_noise``), which a live noisy sensor
        exceeds at almost every tick.
      motion_threshold: [m] the deck's motion (max - min of x1) that makes a still reading implausible.
        Default 0.2 mm (40 times the laser's 5 um noise; the deck moves 3 mm at the built-in 230 N).
      stuck_window: [s] default T2 / 4 (81 ms for the prototype).
      frozen_window: [s] default T2 (one period).
      frozen_motion: [m] the stroke's motion (max - min) that makes a frozen command implausible; default 4 mm.
      noise_window: [s] time constant of the second difference's mean square; default 20 ms.
      noise_threshold: [m] default 10 sqrt(6) stroke_noise + stroke_range (2 pi 5 Hz h)^2: ten times the
        LVDT's noise in the second difference, plus the second difference of a full-range stroke at 5 Hz.
      recovery_window: [s] quiet time before the law returns; default 2 T2 (four half cycles).
      stroke_noise, force_noise: the sensors' noise levels [m, N] the defaults above are based on.
    """

    def __init__(self, *, fallback_current: float, restart=None, tmd_period: float, sample_period: float = 1e-3,
                 stroke_range: float = 0.025, force_range: float = 500.0, deck_range: float = 0.025,
                 stroke_noise: float = 10e-6, force_noise: float = 0.25, stroke_tolerance: float | None = None,
                 force_tolerance: float | None = None, motion_threshold: float = 2e-4, frozen_motion: float = 4e-3,
                 stuck_window: float | None = None, frozen_window: float | None = None, noise_window: float = 0.02,
                 noise_threshold: float | None = None, recovery_window: float | None = None):
        for name, value in (("fallback_current", fallback_current), ("tmd_period", tmd_period),
                            ("sample_period", sample_period), ("stroke_range", stroke_range),
                            ("force_range", force_range), ("deck_range", deck_range), ("stroke_noise", stroke_noise),
                            ("force_noise", force_noise), ("motion_threshold", motion_threshold),
                            ("frozen_motion", frozen_motion),
                            ("noise_window", noise_window)):
            if not (math.isfinite(value) and value >= 0) or (name in ("tmd_period", "sample_period") and value == 0):
                raise ValueError(f"{name} = {value!r} is out of range; allowed: finite and >= 0"
                                 + (" (> 0)" if name in ("tmd_period", "sample_period") else ""))
        self.restart = restart
        h = float(sample_period)
        self.sample_period = h
        self.tmd_period = float(tmd_period)
        self.fallback_current = float(fallback_current)

        def ticks(window, default):
            return max(1, int(round((default if window is None else window) / h)))

        self.stuck_ticks = ticks(stuck_window, 0.25 * tmd_period)
        self.frozen_ticks = ticks(frozen_window, tmd_period)
        self.recovery_ticks = ticks(recovery_window, 2.0 * tmd_period)
        noise_ticks = ticks(noise_window, noise_window)
        self.noise_threshold = (10 * math.sqrt(6.0) * stroke_noise + stroke_range * (2 * math.pi * 5.0 * h) ** 2
                                if noise_threshold is None else float(noise_threshold))
        self.row = np.array([self.stuck_ticks, 0.1 * stroke_noise if stroke_tolerance is None else stroke_tolerance,
                             0.1 * force_noise if force_tolerance is None else force_tolerance, motion_threshold,
                             0.999 * stroke_range, 0.999 * force_range, 0.999 * deck_range, 1.0 / noise_ticks,
                             self.noise_threshold, self.frozen_ticks, self.recovery_ticks, self.fallback_current,
                             frozen_motion],
                            dtype=float)
        self.state = np.zeros(len(STATE_COLUMNS))
        self.reset()

    def reset(self) -> None:
        """Resets the checks (the law in charge)."""
        self.state[:] = 0.0
        self.events = []  # (time [s], 'fallback' or 'law', causes) at each switch
        self.fallback = False
        self.restarts = 0

    def __call__(self, measurements: Measurements, command: float) -> float:
        """Returns the controller's ``command`` [A] for these measurements, or the fallback current while a check
        fires."""
        fallback, cause, restart = supervisor_tick(self.row, self.state, float(measurements.deck_displacement),
                                                   float(measurements.stroke), float(measurements.damper_force),
                                                   float(command))
        self.after_tick(measurements.time, fallback, cause, restart)
        return self.fallback_current if fallback else command

    def after_tick(self, time: float, fallback: bool, cause: int, restart: bool) -> bool:
        """The Python side of one tick of :func:`supervisor_tick` (here, or in a compiled engine's tick) at
        ``time`` [s], from its outputs: the law's restart (``restart``, counted) and the event of a switch to or
        from the fallback. Returns whether the law was restarted."""
        restarted = bool(restart) and self.restart is not None
        if restarted:  # the sensors are quiet again: the law restarts afresh
            self.restart()
            self.restarts += 1
        if fallback != self.fallback:
            self.fallback = bool(fallback)
            self.events.append((float(time), "fallback" if fallback else "law", _cause_names(cause)))
        return restarted

    @property
    def trips(self) -> int:
        """How many times the supervisor fell back since :meth:`reset`."""
        return int(self.state[_TRIPS])

    @property
    def causes(self) -> tuple:
        """Every cause that fired since :meth:`reset` (names of :data:`CAUSES`)."""
        return _cause_names(self.state[_CAUSE])


def _cause_names(code) -> tuple:
    """The names of :data:`CAUSES` whose bits are set in the cause ``code``."""
    code = int(code)
    return tuple(c for bit, c in enumerate(CAUSES) if code >> bit & 1)
