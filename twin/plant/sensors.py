"""The test set-up's sensors: what the controller and the FRF of eq. (28) see instead of the true state.

Four sensors of the experiments (SPEC §1 and §5.2 of the paper), sampled at the control rate (1 kHz),
each with seeded Gaussian white noise of a stated level and saturation at its range:

| sensor | quantity | range | noise (rms) | source of the number |
|---|---|---|---|---|
| LVDT | stroke x_d | +-25 mm (a "50 mm" LVDT) | 10 um | range: paper; noise: assumption, 0.02 % of the 50 mm span, typical of an LVDT with its conditioner at 1 kHz bandwidth |
| load cell | damper force f_act | +-500 N | 0.25 N | range: paper; noise: assumption, 0.05 % of 500 N (strain-gauge cell and amplifier at 1 kHz) |
| laser triangulation | deck displacement x1 | +-25 mm | 5 um | range and noise: assumption (a 50 mm measuring-range laser triangulation sensor; the paper gives no model) |
| accelerometer | shaking-mass acceleration | +-490 m/s^2 (50 g) | 0.01 m/s^2 | assumption (a 50 g piezoelectric accelerometer with conditioner, 1 kHz bandwidth) |

The stroke velocity is not measured: the controller estimates it from the LVDT signal, by one of two
estimators (``velocity_estimator``):

- ``'observer'`` (default): a critically damped constant-acceleration tracking filter (the fading-memory
  polynomial or g-h-k filter: Brookner E 1998, *Tracking and Kalman Filtering Made Easy*, Wiley, ch. 1;
  Morrison N 1969, *Introduction to Sequential Smoothing and Prediction*, McGraw-Hill). Per tick of
  length h it predicts position, velocity and acceleration with x += h v + h^2 a / 2, v += h a, and
  corrects them with the residual r = x_LVDT - x: x += g r, v += (hh / h) r, a += (2 k / h^2) r, with
  g = 1 - theta^3, hh = 1.5 (1 - theta)^2 (1 + theta), 2 k = (1 - theta)^3, theta = exp(-2 pi f_o h):
  its error dynamics has a triple pole at theta (``velocity_observer_hz`` f_o). Its velocity follows a
  constant acceleration without lag; at the bridge's 2.6-3.8 Hz against f_o = 50 Hz it lags 0.04 to 0.17
  degree (of order (f/f_o)^3) and its gain is 0.6 to 1.5 % high (of order (f/f_o)^2), and its noise
  on xdot_d is 2.2 mm/s rms for the LVDT's 10 um (against 3 mm/s of the filter below). Why: the emulated
  damping c xdot_d of the passive TMD must not lag the true velocity; a lag phi turns part of it into a
  stiffness c omega tan(phi) (about +80 N/m, 0.8 % of k2, for the filter below at 3 Hz), which detunes
  the TMD (issue 12).
- ``'filtered_difference'``: the backward difference of the LVDT signal through a first-order low-pass
  filter of corner frequency ``velocity_filter_hz`` (50 Hz: 3.5 degrees of phase lag at 3 Hz, half a tick
  of it from the difference; the noise on xdot_d is then about 3 mm/s rms against a 150 mm/s amplitude).
  The twin's estimator before issue 12, kept for comparison.

The noise is drawn from ``numpy.random.default_rng(seed)`` in blocks (no per-sample allocation), so a
run with the same seed is reproducible; :meth:`SensorSuite.reset` restarts the stream.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from twin.plant.parameters import ParameterError, require_finite

__all__ = ["SensorParameters", "SensorSuite"]

_BLOCK = 4096
#: The stroke velocity estimators (module docstring).
VELOCITY_ESTIMATORS = ("observer", "filtered_difference")


@dataclass(frozen=True)
class SensorParameters:
    """Ranges (half spans) and noise levels of the sensors, SI units (module docstring: sources).

    Attributes:
      stroke_range, stroke_noise: LVDT [m].
      force_range, force_noise: load cell [N].
      deck_range, deck_noise: laser on x1 [m].
      acceleration_range, acceleration_noise: accelerometer on the shaking mass [m/s^2].
      velocity_estimator: how xdot_d is estimated from the LVDT: 'observer' (default) or
        'filtered_difference' (module docstring).
      velocity_observer_hz: f_o [Hz] of the observer's triple pole. Assumption: 50 Hz, the bandwidth of
        the previous filter: a lag below 0.2 degree at 2.6-3.8 Hz, noise 2.2 mm/s rms.
      velocity_filter_hz: corner frequency of the filtered LVDT derivative [Hz] ('filtered_difference').
    """

    stroke_range: float = 0.025
    stroke_noise: float = 10e-6
    force_range: float = 500.0
    force_noise: float = 0.25
    deck_range: float = 0.025
    deck_noise: float = 5e-6
    acceleration_range: float = 490.0
    acceleration_noise: float = 0.01
    velocity_filter_hz: float = 50.0
    velocity_estimator: str = "observer"
    velocity_observer_hz: float = 50.0

    def __post_init__(self):
        if self.velocity_estimator not in VELOCITY_ESTIMATORS:
            raise ParameterError(f"velocity_estimator = {self.velocity_estimator!r} is unknown; allowed: "
                                 f"{', '.join(VELOCITY_ESTIMATORS)}")
        for name in ("stroke_range", "force_range", "deck_range", "acceleration_range", "velocity_filter_hz",
                     "velocity_observer_hz"):
            require_finite(name, getattr(self, name), minimum=0)
        for name in ("stroke_noise", "force_noise", "deck_noise", "acceleration_noise"):
            require_finite(name, getattr(self, name), minimum=0, strict_minimum=False)

    def as_dict(self) -> dict:
        """Returns the parameters as a JSON-ready dict."""
        return asdict(self)


class SensorSuite:
    """LVDT, load cell, laser and accelerometer, sampled once per control tick.

    Args:
      parameters: :class:`SensorParameters`.
      sample_period: control tick [s].
      seed: seed of the noise generator (an int).

    Attributes:
      log: when not None (see :meth:`start_log`), the true and measured signals of every tick since
        :meth:`start_log`, read with :meth:`take_log`.
    """

    def __init__(self, parameters: SensorParameters | None = None, *, sample_period: float = 1e-3, seed: int = 0):
        self.parameters = parameters or SensorParameters()
        self.sample_period = require_finite("sample_period", sample_period, "s", minimum=0, maximum=0.1)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ParameterError(f"seed = {seed!r} is out of range; allowed: an integer >= 0")
        self.seed = seed
        p = self.parameters
        self._alpha = 1.0 - math.exp(-2 * math.pi * p.velocity_filter_hz * self.sample_period)
        self._observer = p.velocity_estimator == "observer"
        theta = math.exp(-2 * math.pi * p.velocity_observer_hz * self.sample_period)
        h = self.sample_period
        # Critically damped g-h-k gains (module docstring): the error dynamics' triple pole at theta.
        self._gains = (1.0 - theta**3, 1.5 * (1.0 - theta) ** 2 * (1.0 + theta) / h, (1.0 - theta) ** 3 / h**2)
        self._scales = np.array([p.deck_noise, p.stroke_noise, p.force_noise, p.acceleration_noise])
        self.log = None
        self.reset()

    def reset(self) -> None:
        """Restarts the noise stream from the seed and the velocity filter from rest."""
        self._rng = np.random.default_rng(self.seed)
        self._next_block()
        self._previous_stroke = None
        self._velocity = 0.0
        self._acceleration = 0.0
        self._position = 0.0

    def _next_block(self) -> None:
        noise = self._rng.standard_normal((_BLOCK, 4)) * self._scales
        self._noise = noise.tolist()
        self._index = 0

    _LOG_NAMES = ("time", "deck_displacement", "stroke", "stroke_velocity", "damper_force", "shaker_acceleration",
                  "measured_deck_displacement", "measured_stroke", "measured_stroke_velocity",
                  "measured_damper_force", "measured_shaker_acceleration")

    def start_log(self) -> None:
        """Starts (or restarts) recording the true and measured signals at every tick."""
        self.log = []

    def measure(self, measurements, deck_displacement: float, stroke: float, stroke_velocity: float,
                damper_force: float, shaker_acceleration: float) -> None:
        """Fills ``measurements`` (in place) with the sensors' readings of the true values given (SI)."""
        p = self.parameters
        if self._index == _BLOCK:
            self._next_block()
        n_deck, n_stroke, n_force, n_acc = self._noise[self._index]
        self._index += 1
        x1 = _saturate(deck_displacement + n_deck, p.deck_range)
        xd = _saturate(stroke + n_stroke, p.stroke_range)
        force = _saturate(damper_force + n_force, p.force_range)
        acc = _saturate(shaker_acceleration + n_acc, p.acceleration_range)
        if self._previous_stroke is None:  # the first reading: the estimators start from rest at it
            self._position = xd
        elif self._observer:
            h, a = self.sample_period, self._acceleration
            predicted = self._position + h * (self._velocity + 0.5 * h * a)
            residual = xd - predicted
            g, gv, ga = self._gains
            self._position = predicted + g * residual
            self._velocity += h * a + gv * residual
            self._acceleration = a + ga * residual
        else:
            self._velocity += self._alpha * ((xd - self._previous_stroke) / self.sample_period - self._velocity)
        self._previous_stroke = xd
        velocity = self._velocity
        measurements.deck_displacement = x1
        measurements.stroke = xd
        measurements.stroke_velocity = velocity
        measurements.damper_force = force
        measurements.shaker_acceleration = acc
        if self.log is not None:
            self.log.append((measurements.time, deck_displacement, stroke, stroke_velocity, damper_force,
                             shaker_acceleration, x1, xd, velocity, force, acc))

    def take_log(self) -> dict:
        """Returns the log since :meth:`start_log` as a dict of numpy arrays (keys: true signals
        time, deck_displacement, stroke, stroke_velocity, damper_force, shaker_acceleration, and their
        readings measured_*) and starts a new one."""
        rows = np.asarray(self.log or [], dtype=float).reshape(-1, len(self._LOG_NAMES))
        self.start_log()
        return {name: rows[:, j].copy() for j, name in enumerate(self._LOG_NAMES)}


def _saturate(value: float, limit: float) -> float:
    return limit if value > limit else -limit if value < -limit else value
