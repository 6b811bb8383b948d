"""Online estimators of the stroke frequency omega_w and the stroke amplitude X_d (docs/model.md §2).

The controller runs at a fixed sample rate (1 kHz in the paper) and calls ``update(stroke)`` once
per sample. The per-sample arithmetic is written once, as two compiled kernels over a row of state
(:func:`frequency_sample`, :func:`amplitude_sample`): an estimator object is the n = 1 case, holding its
row, and :class:`controllers.vectorised.VectorisedController` runs the same kernels over the rows of n
simulations, the objects' rows being views of its arrays. No array is allocated per call.

* :class:`ZeroCrossingFrequencyEstimator`: omega_w from the times of the zero crossings of x_d,
  low-pass filtered (the paper's filter has about 5 s of delay).
* :class:`HalfCycleAmplitudeEstimator`: X_d as the peak |x_d| of the last completed half cycle,
  which lags by half a period (or, optionally, a noise-averaging integral estimate of it).
* :class:`KnownFrequency`: the known excitation frequency with the same interface, to compare a
  controller with and without the frequency estimation.

Both estimators detect zero crossings with a Schmitt trigger (a hysteresis band
[-hysteresis, +hysteresis]): a crossing is confirmed only once x_d has left the band on the other
side, so measurement noise around zero cannot count one crossing twice. The confirmed crossing
is timed at the last sign change before the signal left the band, interpolated linearly between
the two samples around it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "ZeroCrossingFrequencyEstimator",
    "HalfCycleAmplitudeEstimator",
    "KnownFrequency",
    "frequency_sample",
    "amplitude_sample",
    "FREQUENCY_STATE",
    "AMPLITUDE_STATE",
]

#: The state row of a frequency estimator (floats; NaN: not known yet): samples seen, the previous sample,
#: the side of the band last left (+1, -1, 0 unknown), the interpolated time of the latest sign change [s],
#: the last two confirmed crossing times [s], confirmed crossings, the raw and filtered omega_w [rad/s], and
#: whether a raw estimate was formed (for ``seed_with_first_estimate``).
FREQUENCY_STATE = ("samples", "previous", "side", "candidate", "last_crossing", "crossing_before", "crossings", "raw",
                   "filtered", "seeded")
#: Its parameter row: sample period [s], the filter's gain per sample, the band's half-width [m], and
#: ``seed_with_first_estimate`` (1 or 0).
FREQUENCY_PARAMETERS = ("sample_period", "gain", "hysteresis", "seed_with_first_estimate")
#: The state row of an amplitude estimator: the previous sample (NaN before the first), the side of the band
#: last left, the running peak |x_d| [m], the integrals of |x_d| and x_d^2 since the half cycle's start (in
#: samples), whether it began at a known crossing, the two integrals up to the latest sign change, the
#: estimate X_d [m] and the completed half cycles.
AMPLITUDE_STATE = ("previous", "side", "peak", "area", "square", "started", "candidate_area", "candidate_square",
                   "amplitude", "half_cycles")
#: Its parameter row: the floor of X_d [m], the band's half-width [m], and the method (1 peak, 0 integral).
AMPLITUDE_PARAMETERS = ("minimum_amplitude", "hysteresis", "peak_method")

(_SAMPLES, _F_PREVIOUS, _F_SIDE, _CANDIDATE, _LAST_CROSSING, _CROSSING_BEFORE, _CROSSINGS, _RAW, _FILTERED,
 _SEEDED) = range(len(FREQUENCY_STATE))
_SAMPLE_PERIOD, _GAIN, _F_HYSTERESIS, _SEED_FIRST = range(len(FREQUENCY_PARAMETERS))
(_A_PREVIOUS, _A_SIDE, _PEAK, _AREA, _SQUARE, _STARTED, _CANDIDATE_AREA, _CANDIDATE_SQUARE, _AMPLITUDE,
 _HALF_CYCLES) = range(len(AMPLITUDE_STATE))
_MINIMUM_AMPLITUDE, _A_HYSTERESIS, _PEAK_METHOD = range(len(AMPLITUDE_PARAMETERS))


def _require(name: str, value, *, positive: bool = False) -> float:
    """Returns ``value`` as a finite float that is >= 0 (or > 0), or raises ValueError."""
    number = float(value)
    if not math.isfinite(number) or number < 0.0 or (positive and number == 0.0):
        bound = "> 0" if positive else ">= 0"
        raise ValueError(f"{name} = {value!r} is out of range; allowed: finite and {bound}")
    return number


class ZeroCrossingFrequencyEstimator:
    """Angular frequency of the stroke x_d from its zero crossings, low-pass filtered.

    Each confirmed crossing k (alternately up and down) gives a raw estimate from the last full
    period, omega_raw = 2 pi / (t_k - t_{k-2}), updated every half cycle. Using a full period
    rather than a half period makes the raw value insensitive to an offset of x_d and to any
    bias of the crossing times that is the same for every up (or every down) crossing. The raw
    value, held between crossings, drives a first-order low-pass filter with time constant
    ``filter_time_constant`` (discretised exactly for a held input): its step response reaches
    63 % after one time constant, plus the raw estimate's own lag of about half to one period.

    Parameters
    ----------
    sample_period : float
        Controller sample period [s], ``> 0`` (1e-3 for 1 kHz).
    initial_frequency : float
        Angular frequency [rad/s] returned until the first raw estimate exists (three confirmed
        crossings), and the filter's initial state; e.g. omega1 of the nominal bridge.
    filter_time_constant : float, optional
        Time constant of the first-order filter [s] (default 5.0, the paper's "about 5 s
        delay"); 0 disables the filter (the raw estimate is returned).
    hysteresis : float, optional
        Half-width of the hysteresis band around zero [m] (default 1e-4 m = 0.1 mm). Choose it
        well above the measurement noise (a few standard deviations) and well below the
        smallest stroke amplitude of interest; strokes that stay inside the band are not seen.
    seed_with_first_estimate : bool, optional
        If True, the filter state jumps to the first raw estimate instead of starting from
        ``initial_frequency`` (faster start-up, but trusts the first, possibly transient,
        period). Default False.

    Attributes
    ----------
    state : ndarray
        The estimator's state row (:data:`FREQUENCY_STATE`), changed in place by every sample; a view
        of a :class:`~controllers.vectorised.VectorisedController`'s arrays while it runs the estimator.
    parameters : ndarray
        Its parameter row (:data:`FREQUENCY_PARAMETERS`).

    Notes
    -----
    Never divides by zero: a raw estimate is only formed from two crossing times that differ,
    and until then ``initial_frequency`` is returned.
    """

    __slots__ = ("sample_period", "initial_frequency", "filter_time_constant", "hysteresis",
                 "seed_with_first_estimate", "state", "parameters")

    def __init__(self, sample_period: float, initial_frequency: float, filter_time_constant: float = 5.0,
                 hysteresis: float = 1e-4, seed_with_first_estimate: bool = False):
        self.sample_period = _require("sample_period", sample_period, positive=True)
        self.initial_frequency = _require("initial_frequency", initial_frequency, positive=True)
        self.filter_time_constant = _require("filter_time_constant", filter_time_constant)
        self.hysteresis = _require("hysteresis", hysteresis)
        self.seed_with_first_estimate = bool(seed_with_first_estimate)
        # Exact discretisation of dy/dt = (u - y)/tau for u held over one sample.
        if self.filter_time_constant == 0.0:
            gain = 1.0
        else:
            gain = -math.expm1(-self.sample_period / self.filter_time_constant)
        self.parameters = np.array([self.sample_period, gain, self.hysteresis, float(self.seed_with_first_estimate)])
        self.state = np.empty(len(FREQUENCY_STATE))
        self.reset()

    def reset(self) -> None:
        """Forgets all crossings and returns the estimate to ``initial_frequency``."""
        omega = self.initial_frequency
        self.state[:] = (0.0, math.nan, 0.0, 0.0, math.nan, math.nan, 0.0, omega, omega, 0.0)

    def seed(self, angular_frequency: float) -> None:
        """Resets and sets the raw and filtered estimates to ``angular_frequency`` [rad/s]: the state after a
        long periodic x_d of that frequency (the crossing times are still unknown, so the raw value is held
        until two new crossings give a full period)."""
        self.reset()
        self.state[_RAW] = self.state[_FILTERED] = _require("angular_frequency", angular_frequency, positive=True)

    @property
    def angular_frequency(self) -> float:
        """The filtered estimate omega_w [rad/s]."""
        return float(self.state[_FILTERED])

    @property
    def raw_angular_frequency(self) -> float:
        """The unfiltered estimate from the last full period [rad/s] (initial value until known)."""
        return float(self.state[_RAW])

    @property
    def crossings(self) -> int:
        """Number of confirmed zero crossings since the last reset."""
        return int(self.state[_CROSSINGS])

    def update(self, stroke: float) -> float:
        """Takes one stroke sample x_d [m] and returns the filtered angular frequency [rad/s]
        (:func:`frequency_sample`)."""
        return frequency_sample(self.state, self.parameters, stroke)


@njit(cache=True, nogil=True)
def frequency_sample(state, parameters, stroke):  # pragma: no cover - compiled
    """One sample x_d [m] into a frequency estimator's ``state`` row (:data:`FREQUENCY_STATE`, changed in
    place) with its ``parameters`` row; returns the filtered omega_w [rad/s].

    A sign change between two samples interpolates the zero's time linearly; the crossing is confirmed once
    x_d leaves the band on the side other than the last one left, and then the last full period gives the
    raw estimate; the first-order filter (exact for a held input) takes one step.
    """
    n = state[_SAMPLES]
    state[_SAMPLES] = n + 1.0
    previous = state[_F_PREVIOUS]
    state[_F_PREVIOUS] = stroke
    if previous == previous and (previous < 0.0) != (stroke < 0.0):  # previous is NaN before the first sample
        # Sign change between samples n-1 and n: interpolate the zero linearly.
        state[_CANDIDATE] = (n - 1.0 + previous / (previous - stroke)) * parameters[_SAMPLE_PERIOD]
    h = parameters[_F_HYSTERESIS]
    side = 1.0 if stroke > h else (-1.0 if stroke < -h else 0.0)
    if side != 0.0 and side != state[_F_SIDE]:
        if state[_F_SIDE] != 0.0:  # left the band on the other side: one confirmed crossing
            time = state[_CANDIDATE]
            state[_CROSSINGS] += 1.0
            before = state[_LAST_CROSSING]
            period = time - state[_CROSSING_BEFORE]  # NaN until two crossings are known
            if period > 0.0:
                state[_RAW] = 2.0 * math.pi / period
                if parameters[_SEED_FIRST] != 0.0 and state[_SEEDED] == 0.0:
                    state[_FILTERED] = state[_RAW]
                state[_SEEDED] = 1.0
            state[_CROSSING_BEFORE] = before
            state[_LAST_CROSSING] = time
        state[_F_SIDE] = side
    filtered = state[_FILTERED]
    filtered += parameters[_GAIN] * (state[_RAW] - filtered)
    state[_FILTERED] = filtered
    return filtered


class HalfCycleAmplitudeEstimator:
    """Stroke amplitude X_d of the last completed half cycle (docs/model.md §2).

    Between two confirmed zero crossings of x_d the estimator measures the half cycle; when the
    half cycle ends (the next crossing is confirmed) its amplitude becomes the estimate, so the
    estimate lags by half a period plus the few samples x_d needs to leave the hysteresis band.

    Parameters
    ----------
    initial_amplitude : float, optional
        Amplitude [m] returned before the first half cycle has ended (default 1e-3 m).
    minimum_amplitude : float, optional
        Floor of the returned amplitude [m] (default 1e-4 m), so that 1/X_d terms downstream
        ((4), (17), (22)) stay finite; ``> 0``.
    hysteresis : float, optional
        Half-width of the zero-crossing hysteresis band [m] (default 1e-4 m), as for
        :class:`ZeroCrossingFrequencyEstimator`.
    method : {"peak", "integral"}, optional
        "peak" (default, the paper's reading): the largest |x_d| sample of the half cycle. The
        sampled peak of a sinusoid is low by at most 1 - cos(omega dt / 2) (4e-5 at 3 Hz and
        1 kHz), but measurement noise biases it up by roughly two to three noise standard
        deviations. "integral": X = (4 / pi) integral x^2 dt / integral |x| dt over the half
        cycle between the interpolated zero-crossing times, which is exact for a half sine. It
        averages the noise out, and since both integrands vanish at the crossings and the
        duration of the half cycle cancels, it is insensitive to noise on the crossing times.
        It assumes single-harmonic motion, as the closed forms do.

    Attributes
    ----------
    state, parameters : ndarray
        The state row (:data:`AMPLITUDE_STATE`, changed in place by every sample; a view of a
        :class:`~controllers.vectorised.VectorisedController`'s arrays while it runs the estimator) and
        the parameter row (:data:`AMPLITUDE_PARAMETERS`).

    Notes
    -----
    The first half cycle after start-up or reset is counted from the first time x_d leaves the
    band, so the first estimate comes from a possibly partial half cycle: it is its peak, for
    either method (its start is unknown). The sample period is not needed: the integrals are
    formed in units of samples (exactly, for x linear between samples).
    """

    __slots__ = ("initial_amplitude", "minimum_amplitude", "hysteresis", "method", "state", "parameters")

    def __init__(self, initial_amplitude: float = 1e-3, minimum_amplitude: float = 1e-4,
                 hysteresis: float = 1e-4, method: str = "peak"):
        self.minimum_amplitude = _require("minimum_amplitude", minimum_amplitude, positive=True)
        self.initial_amplitude = _require("initial_amplitude", initial_amplitude)
        self.hysteresis = _require("hysteresis", hysteresis)
        if method not in ("peak", "integral"):
            raise ValueError(f"method = {method!r}; allowed: 'peak', 'integral'")
        self.method = method
        self.parameters = np.array([self.minimum_amplitude, self.hysteresis, float(method == "peak")])
        self.state = np.empty(len(AMPLITUDE_STATE))
        self.reset()

    def reset(self) -> None:
        """Forgets the motion and returns the estimate to ``initial_amplitude`` (floored)."""
        self.state[:] = (math.nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                         max(self.initial_amplitude, self.minimum_amplitude), 0.0)

    def seed(self, amplitude: float, half_cycles: int) -> None:
        """Resets, then takes ``amplitude`` [m] (floored) as the last half cycle's and counts ``half_cycles``
        completed: the state after a long harmonic x_d of that amplitude."""
        self.reset()
        self.state[_AMPLITUDE] = max(_require("amplitude", amplitude), self.minimum_amplitude)
        self.state[_HALF_CYCLES] = int(half_cycles)

    @property
    def amplitude(self) -> float:
        """The current estimate X_d [m] (>= minimum_amplitude)."""
        return float(self.state[_AMPLITUDE])

    @property
    def half_cycles(self) -> int:
        """Number of completed half cycles since the last reset."""
        return int(self.state[_HALF_CYCLES])

    def update(self, stroke: float) -> float:
        """Takes one stroke sample x_d [m] and returns the amplitude of the last half cycle [m]
        (:func:`amplitude_sample`)."""
        amplitude_sample(self.state, self.parameters, stroke)
        return float(self.state[_AMPLITUDE])


@njit(cache=True, nogil=True)
def amplitude_sample(state, parameters, stroke):  # pragma: no cover - compiled
    """One sample x_d [m] into an amplitude estimator's ``state`` row (:data:`AMPLITUDE_STATE`, changed in
    place) with its ``parameters`` row; returns True when the sample ended a half cycle (a new X_d).

    The exact integrals of |x| and x^2 for x linear between samples (split at an interpolated zero, where
    the half cycle will end); at a confirmed crossing the ended half cycle's peak (or, with the integral
    method, (4/pi) integral x^2 / integral |x|), floored, becomes X_d; the running peak of |x_d|.
    """
    magnitude = abs(stroke)
    previous = state[_A_PREVIOUS]
    state[_A_PREVIOUS] = stroke
    if previous == previous:  # previous is NaN before the first sample
        if (previous < 0.0) != (stroke < 0.0):
            # Split the segment at the interpolated zero, where the half cycle will end.
            fraction = previous / (previous - stroke)
            rest = 1.0 - fraction
            state[_CANDIDATE_AREA] = state[_AREA] + 0.5 * abs(previous) * fraction
            state[_CANDIDATE_SQUARE] = state[_SQUARE] + previous * previous * fraction / 3.0
            state[_AREA] += 0.5 * (abs(previous) * fraction + magnitude * rest)
            state[_SQUARE] += (previous * previous * fraction + stroke * stroke * rest) / 3.0
        else:
            state[_AREA] += 0.5 * (abs(previous) + magnitude)
            state[_SQUARE] += (previous * previous + previous * stroke + stroke * stroke) / 3.0
    h = parameters[_A_HYSTERESIS]
    side = 1.0 if stroke > h else (-1.0 if stroke < -h else 0.0)
    ended = False
    if side != 0.0 and side != state[_A_SIDE]:
        if state[_A_SIDE] != 0.0:  # the half cycle on the other side has ended (at the latest sign change)
            value = state[_PEAK]
            if parameters[_PEAK_METHOD] == 0.0 and state[_STARTED] != 0.0 and state[_CANDIDATE_AREA] > 0.0:
                value = 4.0 / math.pi * state[_CANDIDATE_SQUARE] / state[_CANDIDATE_AREA]
            floor = parameters[_MINIMUM_AMPLITUDE]
            state[_AMPLITUDE] = floor if floor > value else value
            state[_HALF_CYCLES] += 1.0
            # The next half cycle starts at that sign change; keep what was integrated since.
            state[_STARTED] = 1.0
            state[_AREA] -= state[_CANDIDATE_AREA]
            state[_SQUARE] -= state[_CANDIDATE_SQUARE]
            ended = True
        state[_A_SIDE] = side
        state[_PEAK] = 0.0
    if magnitude > state[_PEAK]:
        state[_PEAK] = magnitude
    return ended


class KnownFrequency:
    """The known excitation angular frequency, with the interface of the frequency estimator.

    Parameters
    ----------
    angular_frequency : float
        omega [rad/s], ``> 0``; may be changed later by assigning ``angular_frequency``.
    """

    __slots__ = ("angular_frequency",)

    def __init__(self, angular_frequency: float):
        self.angular_frequency = _require("angular_frequency", angular_frequency, positive=True)

    def reset(self) -> None:
        """Nothing to reset: the value is given."""

    def update(self, stroke: float) -> float:
        """Ignores the stroke and returns the known angular frequency [rad/s]."""
        return self.angular_frequency
