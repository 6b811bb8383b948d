"""Online estimators of the stroke frequency omega_w and the stroke amplitude X_d (SPEC §2).

The controller runs at a fixed sample rate (1 kHz in the paper) and calls ``update(stroke)`` once
per sample. Everything here works on plain Python floats: no numpy array is allocated per call,
which keeps a call at about a microsecond inside the simulation loop.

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

__all__ = [
    "ZeroCrossingFrequencyEstimator",
    "HalfCycleAmplitudeEstimator",
    "KnownFrequency",
]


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

    Notes
    -----
    Never divides by zero: a raw estimate is only formed from two crossing times that differ,
    and until then ``initial_frequency`` is returned.
    """

    __slots__ = ("sample_period", "initial_frequency", "filter_time_constant", "hysteresis",
                 "seed_with_first_estimate", "_gain", "_count", "_previous", "_side", "_candidate",
                 "_last_crossing", "_crossing_before", "_crossings", "_raw", "_filtered", "_seeded")

    def __init__(self, sample_period: float, initial_frequency: float, filter_time_constant: float = 5.0,
                 hysteresis: float = 1e-4, seed_with_first_estimate: bool = False):
        self.sample_period = _require("sample_period", sample_period, positive=True)
        self.initial_frequency = _require("initial_frequency", initial_frequency, positive=True)
        self.filter_time_constant = _require("filter_time_constant", filter_time_constant)
        self.hysteresis = _require("hysteresis", hysteresis)
        self.seed_with_first_estimate = bool(seed_with_first_estimate)
        # Exact discretisation of dy/dt = (u - y)/tau for u held over one sample.
        if self.filter_time_constant == 0.0:
            self._gain = 1.0
        else:
            self._gain = -math.expm1(-self.sample_period / self.filter_time_constant)
        self.reset()

    def reset(self) -> None:
        """Forgets all crossings and returns the estimate to ``initial_frequency``."""
        self._count = 0                 # samples seen; time of sample n is n * sample_period
        self._previous = None           # previous stroke sample
        self._side = 0                  # +1 / -1: side of the band last left; 0: not yet known
        self._candidate = 0.0           # interpolated time of the latest sign change [s]
        self._last_crossing = None      # time of the last confirmed crossing [s]
        self._crossing_before = None    # time of the confirmed crossing before it [s]
        self._crossings = 0
        self._raw = self.initial_frequency
        self._filtered = self.initial_frequency
        self._seeded = False

    def seed(self, angular_frequency: float) -> None:
        """Resets and sets the raw and filtered estimates to ``angular_frequency`` [rad/s]: the state after a
        long periodic x_d of that frequency (the crossing times are still unknown, so the raw value is held
        until two new crossings give a full period)."""
        self.reset()
        self._raw = self._filtered = _require("angular_frequency", angular_frequency, positive=True)

    @property
    def angular_frequency(self) -> float:
        """The filtered estimate omega_w [rad/s]."""
        return self._filtered

    @property
    def raw_angular_frequency(self) -> float:
        """The unfiltered estimate from the last full period [rad/s] (initial value until known)."""
        return self._raw

    @property
    def crossings(self) -> int:
        """Number of confirmed zero crossings since the last reset."""
        return self._crossings

    def update(self, stroke: float) -> float:
        """Takes one stroke sample x_d [m] and returns the filtered angular frequency [rad/s]."""
        n = self._count
        self._count = n + 1
        previous = self._previous
        self._previous = stroke
        if previous is not None and (previous < 0.0) != (stroke < 0.0):
            # Sign change between samples n-1 and n: interpolate the zero linearly.
            self._candidate = (n - 1 + previous / (previous - stroke)) * self.sample_period
        side = 1 if stroke > self.hysteresis else (-1 if stroke < -self.hysteresis else 0)
        if side and side != self._side:
            if self._side:  # left the band on the other side: one confirmed crossing
                self._crossing(self._candidate)
            self._side = side
        self._filtered += self._gain * (self._raw - self._filtered)
        return self._filtered

    def _crossing(self, time: float) -> None:
        """Records a confirmed crossing and updates the raw estimate from the last full period."""
        self._crossings += 1
        before = self._last_crossing
        if self._crossing_before is not None:
            period = time - self._crossing_before
            if period > 0.0:
                self._raw = 2.0 * math.pi / period
                if self.seed_with_first_estimate and not self._seeded:
                    self._filtered = self._raw
                self._seeded = True
        self._crossing_before = before
        self._last_crossing = time


class HalfCycleAmplitudeEstimator:
    """Stroke amplitude X_d of the last completed half cycle (SPEC §2).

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

    Notes
    -----
    The first half cycle after start-up or reset is counted from the first time x_d leaves the
    band, so the first estimate comes from a possibly partial half cycle: it is its peak, for
    either method (its start is unknown). The sample period is not needed: the integrals are
    formed in units of samples (exactly, for x linear between samples).
    """

    __slots__ = ("initial_amplitude", "minimum_amplitude", "hysteresis", "method", "_peak_method",
                 "_previous", "_side", "_peak", "_area", "_square", "_started", "_candidate_area",
                 "_candidate_square", "_amplitude", "_half_cycles")

    def __init__(self, initial_amplitude: float = 1e-3, minimum_amplitude: float = 1e-4,
                 hysteresis: float = 1e-4, method: str = "peak"):
        self.minimum_amplitude = _require("minimum_amplitude", minimum_amplitude, positive=True)
        self.initial_amplitude = _require("initial_amplitude", initial_amplitude)
        self.hysteresis = _require("hysteresis", hysteresis)
        if method not in ("peak", "integral"):
            raise ValueError(f"method = {method!r}; allowed: 'peak', 'integral'")
        self.method = method
        self._peak_method = method == "peak"
        self.reset()

    def reset(self) -> None:
        """Forgets the motion and returns the estimate to ``initial_amplitude`` (floored)."""
        self._previous = None         # previous stroke sample
        self._side = 0                # +1 / -1: side of the band last left; 0: not yet known
        self._peak = 0.0              # peak |x| since the last confirmed crossing
        self._area = 0.0              # integral of |x| since the current half cycle's start
        self._square = 0.0            # integral of x^2 since the current half cycle's start
        self._started = False         # whether the current half cycle began at a known crossing
        self._candidate_area = 0.0    # the two integrals from the start up to the latest
        self._candidate_square = 0.0  # sign change (where the half cycle will end)
        self._amplitude = max(self.initial_amplitude, self.minimum_amplitude)
        self._half_cycles = 0

    def seed(self, amplitude: float, half_cycles: int) -> None:
        """Resets, then takes ``amplitude`` [m] (floored) as the last half cycle's and counts ``half_cycles``
        completed: the state after a long harmonic x_d of that amplitude."""
        self.reset()
        self._amplitude = max(_require("amplitude", amplitude), self.minimum_amplitude)
        self._half_cycles = int(half_cycles)

    @property
    def amplitude(self) -> float:
        """The current estimate X_d [m] (>= minimum_amplitude)."""
        return self._amplitude

    @property
    def half_cycles(self) -> int:
        """Number of completed half cycles since the last reset."""
        return self._half_cycles

    def update(self, stroke: float) -> float:
        """Takes one stroke sample x_d [m] and returns the amplitude of the last half cycle [m]."""
        magnitude = abs(stroke)
        previous = self._previous
        self._previous = stroke
        if previous is not None:
            # Exact integrals of |x| and x^2 for x linear between samples (unit sample spacing).
            if (previous < 0.0) != (stroke < 0.0):
                # Split the segment at the interpolated zero, where the half cycle will end.
                fraction = previous / (previous - stroke)
                rest = 1.0 - fraction
                self._candidate_area = self._area + 0.5 * abs(previous) * fraction
                self._candidate_square = self._square + previous * previous * fraction / 3.0
                self._area += 0.5 * (abs(previous) * fraction + magnitude * rest)
                self._square += (previous * previous * fraction + stroke * stroke * rest) / 3.0
            else:
                self._area += 0.5 * (abs(previous) + magnitude)
                self._square += (previous * previous + previous * stroke + stroke * stroke) / 3.0
        side = 1 if stroke > self.hysteresis else (-1 if stroke < -self.hysteresis else 0)
        if side and side != self._side:
            if self._side:  # the half cycle on the other side has ended
                self._finish_half_cycle()
            self._side = side
            self._peak = 0.0
        if magnitude > self._peak:
            self._peak = magnitude
        return self._amplitude

    def _finish_half_cycle(self) -> None:
        """Takes the amplitude of the half cycle that ended at the latest sign change."""
        value = self._peak
        if not self._peak_method and self._started and self._candidate_area > 0.0:
            value = 4.0 / math.pi * self._candidate_square / self._candidate_area
        self._amplitude = max(value, self.minimum_amplitude)
        self._half_cycles += 1
        # The next half cycle starts at that sign change; keep what was integrated since.
        self._started = True
        self._area -= self._candidate_area
        self._square -= self._candidate_square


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
