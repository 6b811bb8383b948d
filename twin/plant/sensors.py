"""The test set-up's sensors: what the controller and the FRF of eq. (28) see instead of the true state.

Four sensors of the experiments (docs/model.md §1 and section 5.2 of the paper), sampled at the control rate (1 kHz),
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
  the TMD.
- ``'filtered_difference'``: the backward difference of the LVDT signal through a first-order low-pass
  filter of corner frequency ``velocity_filter_hz`` (50 Hz: 3.5 degrees of phase lag at 3 Hz, half a tick
  of it from the difference; the noise on xdot_d is then about 3 mm/s rms against a 150 mm/s amplitude).
  A slower estimator, kept for comparison.

The noise is drawn from ``numpy.random.default_rng(seed)`` in blocks (no per-sample allocation), so a
run with the same seed is reproducible; :meth:`SensorSuite.reset` restarts the stream.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from twin.plant.parameters import ParameterError, require_finite

__all__ = ["SensorParameters", "SensorSuite", "sensors_tick", "sensor_readings", "estimate_velocities", "sensors_ticks", "parameter_row", "noise_block"]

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


# The sensors' numbers as one row of floats per simulation, for the compiled tick (:func:`sensors_tick`).
PARAMETER_COLUMNS = ("deck_range", "stroke_range", "force_range", "acceleration_range", "deck_noise", "stroke_noise",
                     "force_noise", "acceleration_noise", "observer", "alpha", "position_gain", "velocity_gain",
                     "acceleration_gain", "sample_period")
# The estimator's state of the stroke (LVDT) and, after it, of the deck (laser: xdot_1 for the ground-hook laws).
STATE_COLUMNS = ("previous_stroke", "has_previous", "velocity", "acceleration", "position", "previous_deck",
                 "deck_velocity", "deck_acceleration", "deck_position")
(_DECK_RANGE, _STROKE_RANGE, _FORCE_RANGE, _ACC_RANGE, _DECK_NOISE, _STROKE_NOISE, _FORCE_NOISE, _ACC_NOISE, _OBSERVER,
 _ALPHA, _G, _GV, _GA, _H) = range(len(PARAMETER_COLUMNS))
(_PREVIOUS, _HAS_PREVIOUS, _VELOCITY, _ACCELERATION, _POSITION, _DECK_PREVIOUS, _DECK_VELOCITY, _DECK_ACCELERATION,
 _DECK_POSITION) = range(len(STATE_COLUMNS))


def parameter_row(parameters: SensorParameters, sample_period: float) -> np.ndarray:
    """Returns the sensors' parameters as the row :func:`sensors_tick` reads (the estimators' gains included)."""
    p, h = parameters, sample_period
    alpha = 1.0 - math.exp(-2 * math.pi * p.velocity_filter_hz * h)
    theta = math.exp(-2 * math.pi * p.velocity_observer_hz * h)
    # Critically damped g-h-k gains (module docstring): the error dynamics' triple pole at theta.
    gains = (1.0 - theta**3, 1.5 * (1.0 - theta) ** 2 * (1.0 + theta) / h, (1.0 - theta) ** 3 / h**2)
    return np.array([p.deck_range, p.stroke_range, p.force_range, p.acceleration_range, p.deck_noise, p.stroke_noise,
                     p.force_noise, p.acceleration_noise, 1.0 if p.velocity_estimator == "observer" else 0.0, alpha,
                     *gains, h])


def noise_block(rng) -> np.ndarray:
    """Returns the next block of standard normal draws (``_BLOCK`` ticks x 4 sensors: laser, LVDT, load
    cell, accelerometer) of a generator; the sensors scale them by their noise levels."""
    return rng.standard_normal((_BLOCK, 4))


@njit(cache=True, nogil=True)
def _saturate(value, limit):  # pragma: no cover - compiled
    return limit if value > limit else -limit if value < -limit else value


@njit(cache=True, nogil=True)
def _track(p, s, measured, first, previous, velocity, acceleration, position):  # pragma: no cover - compiled
    """One tick of the velocity estimator (module docstring) of the reading ``measured``, its state in the
    columns ``previous``, ``velocity``, ``acceleration``, ``position`` of ``s``; returns the velocity."""
    if first:  # the first reading: the estimator starts from rest at it
        s[position] = measured
    elif p[_OBSERVER] != 0.0:
        h, a = p[_H], s[acceleration]
        predicted = s[position] + h * (s[velocity] + 0.5 * h * a)
        residual = measured - predicted
        s[position] = predicted + p[_G] * residual
        s[velocity] += h * a + p[_GV] * residual
        s[acceleration] = a + p[_GA] * residual
    else:
        s[velocity] += p[_ALPHA] * ((measured - s[previous]) / p[_H] - s[velocity])
    s[previous] = measured
    return s[velocity]


@njit(cache=True, nogil=True)
def sensor_readings(parameters, noise, row, deck_displacement, stroke, damper_force,
                    shaker_acceleration):  # pragma: no cover - compiled
    """The readings (x1, x_d, f_act, shaker acceleration) of one sensor suite: the true values (SI) with the
    standard normal draws ``noise[row]`` (laser, LVDT, load cell, accelerometer) scaled by the noise levels,
    saturated at the ranges."""
    p = parameters
    x1 = _saturate(deck_displacement + noise[row, 0] * p[_DECK_NOISE], p[_DECK_RANGE])
    xd = _saturate(stroke + noise[row, 1] * p[_STROKE_NOISE], p[_STROKE_RANGE])
    force = _saturate(damper_force + noise[row, 2] * p[_FORCE_NOISE], p[_FORCE_RANGE])
    acc = _saturate(shaker_acceleration + noise[row, 3] * p[_ACC_NOISE], p[_ACC_RANGE])
    return x1, xd, force, acc


@njit(cache=True, nogil=True)
def estimate_velocities(parameters, state, xd, x1):  # pragma: no cover - compiled
    """Advances the velocity estimators' ``state`` (module docstring) by the LVDT reading ``xd`` and the laser
    reading ``x1`` [m]; returns the estimated (xdot_d, xdot_1) [m/s], both by the same estimator."""
    p, s = parameters, state
    first = s[_HAS_PREVIOUS] == 0.0
    velocity = _track(p, s, xd, first, _PREVIOUS, _VELOCITY, _ACCELERATION, _POSITION)
    deck_velocity = _track(p, s, x1, first, _DECK_PREVIOUS, _DECK_VELOCITY, _DECK_ACCELERATION, _DECK_POSITION)
    s[_HAS_PREVIOUS] = 1.0
    return velocity, deck_velocity


@njit(cache=True, nogil=True)
def sensors_tick(parameters, state, noise, row, deck_displacement, stroke, stroke_velocity, damper_force,
                 shaker_acceleration):  # pragma: no cover - compiled
    """One reading of one sensor suite: returns (x1, x_d, xdot_d estimate, f_act, shaker acceleration,
    xdot_1 estimate) as measured, from the true values (SI) and the standard normal draws ``noise[row]``
    (laser, LVDT, load cell, accelerometer), and advances the velocity estimators' ``state`` (module
    docstring): the LVDT's x_d gives xdot_d, the laser's x1 the deck's xdot_1, by the same estimator."""
    x1, xd, force, acc = sensor_readings(parameters, noise, row, deck_displacement, stroke, damper_force,
                                         shaker_acceleration)
    velocity, deck_velocity = estimate_velocities(parameters, state, xd, x1)
    return x1, xd, velocity, force, acc, deck_velocity


class SensorSuite:
    """LVDT, load cell, laser and accelerometer, sampled once per control tick.

    One suite: the n = 1 case of the compiled tick :func:`sensors_tick`, which the batch engine runs over
    the rows of many suites (twin.engine.batch).

    Args:
      parameters: :class:`SensorParameters`.
      sample_period: control tick [s].
      seed: seed of the noise generator (an int).
      faults: optional ``twin.plant.faults.FaultSet`` acting on the readings (None: none).

    Attributes:
      log: when not None (see :meth:`start_log`), the true and measured signals of every tick since
        :meth:`start_log`, read with :meth:`take_log`.
    """

    def __init__(self, parameters: SensorParameters | None = None, *, sample_period: float = 1e-3, seed: int = 0,
                 faults=None):
        self.faults = faults
        self.parameters = parameters or SensorParameters()
        self.sample_period = require_finite("sample_period", sample_period, "s", minimum=0, maximum=0.1)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ParameterError(f"seed = {seed!r} is out of range; allowed: an integer >= 0")
        self.seed = seed
        self.row = parameter_row(self.parameters, self.sample_period)
        self._gains = tuple(float(g) for g in self.row[_G:_GA + 1])
        self.state = np.zeros(len(STATE_COLUMNS))
        self.log = None
        self.reset()

    def reset(self) -> None:
        """Restarts the noise stream from the seed and the velocity filter from rest."""
        self._rng = np.random.default_rng(self.seed)
        self._next_block()
        self.state[:] = 0.0
        if self.faults is not None:
            self.faults.reset()

    def _next_block(self) -> None:
        self._noise = noise_block(self._rng)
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
        if self._index == _BLOCK:
            self._next_block()
        if self.faults is None:
            x1, xd, velocity, force, acc, deck_velocity = sensors_tick(
                self.row, self.state, self._noise, self._index, float(deck_displacement), float(stroke),
                float(stroke_velocity), float(damper_force), float(shaker_acceleration))
        else:  # the faults act on the readings, before the velocity estimators (twin.plant.faults)
            x1, xd, force, acc = self.faults.readings(measurements.time, *sensor_readings(
                self.row, self._noise, self._index, float(deck_displacement), float(stroke), float(damper_force),
                float(shaker_acceleration)))
            velocity, deck_velocity = estimate_velocities(self.row, self.state, xd, x1)
        self._index += 1
        measurements.deck_displacement = x1
        measurements.deck_velocity = deck_velocity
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
        readings measured_*) and starts a new one. An entry of the log is one tick's tuple, or an array of
        ticks' rows (twin.engine.compiled logs a whole block as one)."""
        columns = len(self._LOG_NAMES)
        parts, ticks = [], []
        for entry in self.log or []:
            if isinstance(entry, np.ndarray):
                parts += [np.asarray(ticks, dtype=float).reshape(-1, columns), entry] if ticks else [entry]
                ticks = []
            else:
                ticks.append(entry)
        if ticks or not parts:
            parts.append(np.asarray(ticks, dtype=float).reshape(-1, columns))
        rows = parts[0] if len(parts) == 1 else np.concatenate(parts)
        self.start_log()
        return {name: rows[:, j].copy() for j, name in enumerate(self._LOG_NAMES)}


@njit(cache=True, nogil=True)
def sensors_ticks(parameters, states, noise, rows, deck_displacement, stroke, stroke_velocity, damper_force,
                  shaker_acceleration, measured):  # pragma: no cover - compiled
    """One reading of n sensor suites (row i of ``parameters`` and ``states``), suite i drawing
    ``noise[rows[i]]`` (each ``rows[i]`` then advances by one); writes x1, x_d, xdot_d, f_act and the shaker
    acceleration as measured into ``measured`` (shape (n, 5); the deck's xdot_1 estimate into a sixth column
    where it has one)."""
    for i in range(rows.shape[0]):
        x1, xd, v, f, a, v1 = sensors_tick(parameters[i], states[i], noise, rows[i], deck_displacement[i], stroke[i],
                                       stroke_velocity[i], damper_force[i], shaker_acceleration[i])
        rows[i] += 1
        measured[i, 0], measured[i, 1], measured[i, 2], measured[i, 3], measured[i, 4] = x1, xd, v, f, a
        if measured.shape[1] > 5:
            measured[i, 5] = v1
