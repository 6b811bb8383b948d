"""A bridge mode from a shaker test's records: ``twin calibrate bridge FILE.csv --out DIR`` (docs/calibrate.md).

The mode is the twin's bridge (docs/model.md §1.1), one modal coordinate x1 at the anti-node under the measured
force F(t) on the deck::

    m1 x1'' + c1 x1' + k1 x1 = F(t),    c1 = 2 zeta1 m1 omega1,  k1 = m1 omega1^2,  omega1 = 2 pi f1.

Its natural frequency f1, damping ratio zeta1 and modal mass m1 are fitted in the time domain by output error: the
model's response to the sampled force, simulated exactly for a force linear between samples (the first-order hold
of :func:`scipy.signal.cont2discrete`, run as a recursive filter; the samples first pass a three-point pre-filter,
:func:`hold_compensated`, that undoes the hold's sinc^2 gain on a band-limited force), is matched to the measured
deck displacement ``x1_m`` and/or deck acceleration ``deck_acceleration_m_s2`` by least squares
(:func:`scipy.optimize.least_squares`).
The initial state (x1, x1') and a constant offset per channel are fitted too, so a record may start in motion and a
sensor may read a bias. For a given (f1, zeta1) the response is linear in 1 / m1, the initial state and the offsets,
so those are solved exactly inside each step (variable projection; G. H. Golub and V. Pereyra, 'The differentiation
of pseudo-inverses and nonlinear least squares problems whose variables separate', SIAM J. Numer. Anal. 10 (1973)
413-432), from a start at the peak of the H1 FRF estimate (Welch's cross spectra). With both channels each is
weighted by its own noise level, the rms of its residual (two passes).

The 95 % intervals come from the fit's covariance, s^2 (J^T J)^-1 of all the fitted parameters with s^2 the
weighted residuals' variance (Student t, n - p degrees of freedom): they assume a model that is right and
residuals that are white, independent and of one variance per channel; coloured noise (a filtered sensor, a
model error) makes them too narrow.

A shaker test with the TMD locked measures the mode with the TMD's mass riding on the deck: the fitted modal mass
then includes the locked TMD's block mass (the twin's locked mass, m1 + m_b: :func:`twin.plant.modal.modal_matrices`
locked, :func:`twin.plant.parameters.locked_resonant_amplitude`; the rotor and cantilever ride on the deck inside m1
in any case, ``TmdParameters.rotor_mass``). ``--subtract-design D.toml`` subtracts that design's block mass, keeping
k1 and c1: m1 = M - m_b, f1 = f sqrt(M / m1), zeta1 = zeta sqrt(M / m1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.linalg import lstsq
from scipy.optimize import least_squares
from threadpoolctl import threadpool_limits

from twin.outputs.files import atomic_directory, check_output_folder, package_versions, write_json
from twin.plant.design_file import read_design
from twin.plant.measured_data import Records, read_records
from twin.plant.modal import frequency_response
from twin.plant.parameters import (BRIDGE_DAMPING_RANGE, BridgeParameters, ParameterError,
                                   name_from_file, require_file_name,
                                   bridge_from_values)

__all__ = ["FORCE", "DISPLACEMENT", "ACCELERATION", "MIN_TIME_CONSTANTS", "MIN_PERIODS", "MIN_SAMPLES_PER_PERIOD",
           "Estimate", "BridgeCalibration", "fit_bridge_mode", "calibrate_records", "calibrate_bridge",
           "calibrate_bridge_command"]

FORCE = "disturbing_force_n"
DISPLACEMENT = "x1_m"
ACCELERATION = "deck_acceleration_m_s2"
#: The response channels a record may have (at least one), in the order they are fitted and drawn.
RESPONSES = (DISPLACEMENT, ACCELERATION)
_UNITS = {DISPLACEMENT: ("deck displacement $x_1$", "mm", 1e3), ACCELERATION: ("deck acceleration $x_1''$",
                                                                                "m/s$^2$", 1.0)}

#: The record must last this many time constants 1 / (zeta1 omega1) of the fitted mode: its free response then
#: decays to exp(-5) < 1 % within the record, and the half-power band 2 zeta1 f1 spans 5 / pi = 1.6 lines of the
#: record's frequency resolution 1 / T.
MIN_TIME_CONSTANTS = 5.0
#: A force band of fewer lines of the H1 estimate is a sine's: the fit starts at the force's frequency (and the
#: fitted mode must lie in the band, as for any force).
NARROW_BAND_LINES = 5
#: The record must last this many periods of the H1 estimate's peak before the fit: its segments (a third of the
#: record) then resolve the peak to within about a seventh of its frequency.
MIN_PERIODS = 20.0
#: Samples per period of the mode at least: the force, taken as linear between samples after
#: :func:`hold_compensated`, then reaches the model with a gain within 2e-3 of 1 at the mode.
MIN_SAMPLES_PER_PERIOD = 10.0
#: The force's energy band: the frequencies between these fractions of its cumulated power spectrum.
FORCE_BAND_FRACTIONS = (0.005, 0.995)
MIN_SAMPLES = 64
_ZETA_BOUNDS = (1e-5, 0.5)
_CONFIDENCE = 0.95
METHOD = ("time-domain output-error fit of m1 x1'' + c1 x1' + k1 x1 = F(t), the force linear between samples "
          "(exact first-order-hold discretisation, the samples pre-filtered against the hold's sinc^2 gain), the "
          "initial state and one offset per channel fitted; "
          "variable projection with scipy.optimize.least_squares, started at the H1 FRF estimate's peak; 95 % "
          "intervals from s^2 (J^T J)^-1")
INTERVAL_ASSUMPTIONS = ("the model is right and the residuals are white, independent and of one variance per "
                        "channel (each channel weighted by its residual rms); coloured noise or a model error "
                        "makes the intervals too narrow")


@dataclass(frozen=True)
class Estimate:
    """A fitted value with its standard error and its 95 % interval [lo, hi]."""

    value: float
    standard_error: float
    interval: tuple[float, float]

    def as_dict(self) -> dict:
        return {"value": self.value, "interval": list(self.interval), "standard_error": self.standard_error}


@dataclass
class BridgeCalibration:
    """The fitted bridge mode and what it was fitted to.

    Attributes:
      natural_frequency, damping_ratio, modal_mass: f1 [Hz], zeta1 [-], m1 [kg] of the bridge file, with their
        intervals: the mode as tested, or the bare mode when a locked TMD's mass was subtracted.
      tested: the same three of the mode as tested (before any subtraction).
      locked_tmd_mass: the block mass subtracted [kg] (0: none).
      records: the records fitted.
      channels: the response channels fitted.
      fitted: channel -> the fitted model's response at the samples.
      noise: channel -> the rms of its residual (its weight's noise level).
      nrmse: channel -> rms(residual) / standard deviation of the measured channel.
      initial_state: (x1 [m], x1' [m/s]) at the first sample; offsets: channel -> its fitted constant offset.
      start: the H1 estimate the fit started from: frequency_hz, damping_ratio (half-power band).
      force_band: the force's energy band [Hz] (:data:`FORCE_BAND_FRACTIONS`).
      frf: the H1 estimate: frequency_hz, and channel -> complex H1 (per newton).
    """

    natural_frequency: Estimate
    damping_ratio: Estimate
    modal_mass: Estimate
    tested: dict
    locked_tmd_mass: float
    records: Records = field(repr=False)
    channels: tuple
    fitted: dict = field(repr=False)
    noise: dict
    nrmse: dict
    initial_state: tuple
    offsets: dict
    start: dict
    force_band: tuple
    frf: dict = field(repr=False)

    @property
    def includes_locked_tmd(self) -> bool:
        """True when the modal mass is the mode as tested (a TMD locked during the test is in it); False when a
        design's locked TMD mass was subtracted."""
        return self.locked_tmd_mass == 0.0

    def bridge(self, name: str = "calibrated") -> BridgeParameters:
        """The bridge file's mode as BridgeParameters (its ranges checked: a ParameterError names a value out
        of them)."""
        return bridge_from_values(name, modal_mass=self.modal_mass.value,
                                  natural_frequency=self.natural_frequency.value,
                                  damping_ratio=self.damping_ratio.value, prefix="fitted bridge.")

    def tested_bridge(self) -> BridgeParameters:
        """The mode as tested (f, zeta, M), whose response the fit matched."""
        f, zeta, mass = (self.tested[key].value for key in ("natural_frequency", "damping_ratio", "modal_mass"))
        return BridgeParameters("tested", mass, mass * (2 * math.pi * f) ** 2, zeta)

    def to_frame(self):
        """A pandas DataFrame: time_s, and per channel fitted the measured values, the fitted model's and the
        residual (``x1_m``, ``x1_m_fitted``, ``x1_m_residual``, ...)."""
        import pandas

        table = {"time_s": self.records.time, FORCE: self.records[FORCE]}
        for name in self.channels:
            table[name] = self.records[name]
            table[f"{name}_fitted"] = self.fitted[name]
            table[f"{name}_residual"] = self.records[name] - self.fitted[name]
        return pandas.DataFrame(table)

    def summary(self) -> dict:
        """The summary.json of ``twin calibrate bridge`` (without its files and versions)."""
        tested = {key: value.as_dict() for key, value in self.tested.items()}
        return {
            "records": self.records.source, "channels": list(self.channels),
            "record_length_s": self.records.duration, "sampling_rate_hz": self.records.sampling_rate,
            "samples": int(self.records.time.size), "method": METHOD,
            "natural_frequency_hz": self.natural_frequency.as_dict(),
            "damping_ratio": self.damping_ratio.as_dict(),
            "modal_mass_kg": self.modal_mass.as_dict(),
            "modal_stiffness_n_per_m": self.tested["modal_stiffness"].as_dict(),
            "interval_confidence": _CONFIDENCE, "interval_assumptions": INTERVAL_ASSUMPTIONS,
            "includes_locked_tmd": self.includes_locked_tmd,
            "locked_tmd_mass_kg": self.locked_tmd_mass,
            "mass_note": (
                "the modal mass of the mode as tested: with the TMD locked during the test it includes the TMD's "
                "block mass (pass --subtract-design D.toml for the bare mode)" if self.includes_locked_tmd else
                f"the bare mode: the design's locked TMD block mass {self.locked_tmd_mass:g} kg subtracted from "
                "the tested modal mass, k1 and c1 kept"),
            "tested_mode": {"natural_frequency_hz": tested["natural_frequency"],
                            "damping_ratio": tested["damping_ratio"], "modal_mass_kg": tested["modal_mass"]},
            "nrmse": dict(self.nrmse), "noise_rms": dict(self.noise),
            "initial_state": {"x1_m": self.initial_state[0], "x1_velocity_m_s": self.initial_state[1]},
            "offsets": dict(self.offsets),
            "start": dict(self.start), "force_band_hz": list(self.force_band),
            "time_constant_s": 1.0 / (self.tested["damping_ratio"].value * 2 * math.pi
                                      * self.tested["natural_frequency"].value),
        }

    def plot(self):
        """The figure calibration.png: per channel, measured and fitted over the record and in a zoom of six
        periods around the largest response; the H1 estimate against the fitted model's FRF (magnitude and
        phase)."""
        return calibration_figure(self)


# --- the model ---------------------------------------------------------------------------------------------------

def _discrete_mode(frequency: float, damping_ratio: float, step: float):
    """Returns (numerators of x and v, denominator) of x'' + 2 zeta omega x' + omega^2 x = F(t) (unit mass) for F
    linear between the samples: the exact first-order-hold discretisation as transfer functions in z^-1."""
    from scipy.signal import cont2discrete, ss2tf  # (on use: the other commands start without scipy.signal)
    omega = 2 * math.pi * frequency
    a = np.array([[0.0, 1.0], [-omega**2, -2 * damping_ratio * omega]])
    discrete = cont2discrete((a, np.array([[0.0], [1.0]]), np.eye(2), np.zeros((2, 1))), step, method="foh")
    return ss2tf(*discrete[:4])


def _forced_unit_response(frequency: float, damping_ratio: float, step: float, force: np.ndarray):
    """Returns (x, v, the recursion's denominator) of x'' + 2 zeta omega x' + omega^2 x = F(t) (unit mass) for F
    linear between the samples, from rest with F = 0 one step before the first sample (the fitted initial state
    takes up the difference)."""
    from scipy.signal import lfilter  # (on use: the other commands start without scipy.signal)
    numerator, denominator = _discrete_mode(frequency, damping_ratio, step)
    return lfilter(numerator[0], denominator, force), lfilter(numerator[1], denominator, force), denominator


def hold_compensated(force: np.ndarray) -> np.ndarray:
    """Returns the samples whose linear interpolant carries a band-limited force's components at their own
    amplitude: the interpolant of the samples themselves has the gain sinc^2(f h) = 1 - (pi f h)^2 / 3 + ... at
    the frequency f (the triangle's transform), and the second difference's gain -(2 pi f h)^2 + ... gives the
    pre-filter u - (u[k+1] - 2 u[k] + u[k-1]) / 12 with the gain 1 + (pi f h)^2 / 3 + ...: their product is
    1 - O((f h)^4): 1.7e-3 low at 10 samples per period, 1e-4 at 20. The first and last sample are kept."""
    compensated = np.array(force, dtype=float)
    compensated[1:-1] -= (force[2:] - 2 * force[1:-1] + force[:-2]) / 12
    return compensated


def _free_response(frequency: float, damping_ratio: float, step: float, count: int, denominator: np.ndarray):
    """Returns ((x, v) from x = 1, v = 0) and ((x, v) from x = 0, v = 1) of the free, underdamped mode at ``count``
    samples: its closed form at the first two, continued by the recursion whose poles are the mode's exp(lambda h)
    (``denominator``, of :func:`_discrete_mode`), which every sampled free motion obeys exactly."""
    omega = 2 * math.pi * frequency
    sigma, omega_d = damping_ratio * omega, omega * math.sqrt(1 - damping_ratio**2)
    t = np.array([0.0, step])
    decay, cos, sin = np.exp(-sigma * t), np.cos(omega_d * t), np.sin(omega_d * t)
    first = ((decay * (cos + sigma / omega_d * sin), -decay * omega**2 / omega_d * sin),
             (decay * sin / omega_d, decay * (cos - sigma / omega_d * sin)))

    def continued(start):  # y[k] = -a1 y[k-1] - a2 y[k-2] from y[0], y[1]
        from scipy.signal import lfilter  # (on use: the other commands start without scipy.signal)
        drive = np.zeros(count)
        drive[0], drive[1] = start[0], start[1] + denominator[1] * start[0]
        return lfilter([1.0], denominator, drive)

    return tuple(tuple(continued(start) for start in pair) for pair in first)


def _basis(frequency: float, damping_ratio: float, records: Records, channels, held_force: np.ndarray) -> dict:
    """Returns channel -> the columns its response is a combination of: the forced response of unit mass (times
    1 / m1), the free responses from x1 = 1 and from x1' = 1 (``held_force``: :func:`hold_compensated` of the
    force)."""
    omega = 2 * math.pi * frequency
    force = records[FORCE]
    x, v, denominator = _forced_unit_response(frequency, damping_ratio, records.sample_step, held_force)
    from_x, from_v = _free_response(frequency, damping_ratio, records.sample_step, force.size, denominator)
    columns = {}
    for name in channels:
        if name == DISPLACEMENT:
            columns[name] = (x, from_x[0], from_v[0])
        else:  # x'' = (F - c v - k x) / m; the free motion's x'' = -2 zeta omega v - omega^2 x
            def acceleration(pos, vel, load=0.0):
                return load - 2 * damping_ratio * omega * vel - omega**2 * pos
            columns[name] = (acceleration(x, v, force), acceleration(*from_x), acceleration(*from_v))
    return columns


class _Problem:
    """The weighted least-squares problem of one record: the residuals of (f, zeta) with the linear parameters
    (1 / m, x0, v0, one offset per channel) solved exactly (variable projection)."""

    def __init__(self, records: Records, channels, noise: dict):
        self.records, self.channels, self.noise = records, tuple(channels), dict(noise)
        self.weights = {name: 1.0 / noise[name] for name in self.channels}
        self.measured = np.concatenate([records[name] * self.weights[name] for name in self.channels])
        self.held_force = hold_compensated(records[FORCE])

    def design_matrix(self, frequency: float, damping_ratio: float) -> np.ndarray:
        """The weighted columns: 1 / m, x0, v0, then one offset per channel."""
        basis = _basis(frequency, damping_ratio, self.records, self.channels, self.held_force)
        n, k = self.records.time.size, len(self.channels)
        matrix = np.zeros((k * n, 3 + k))
        for i, name in enumerate(self.channels):
            rows, weight = slice(i * n, (i + 1) * n), self.weights[name]
            for j, column in enumerate(basis[name]):
                matrix[rows, j] = column * weight
            matrix[rows, 3 + i] = weight
        return matrix

    def solve(self, frequency: float, damping_ratio: float):
        """Returns (linear parameters, weighted residual) at (f, zeta)."""
        matrix = self.design_matrix(frequency, damping_ratio)
        scale = np.linalg.norm(matrix, axis=0)
        scale[scale == 0] = 1.0
        solution = lstsq(matrix / scale, self.measured, lapack_driver="gelsy", check_finite=False)[0] / scale
        return solution, self.measured - matrix @ solution

    def per_channel(self, stacked: np.ndarray) -> dict:
        """channel -> its part of a stacked weighted vector, unweighted."""
        n = self.records.time.size
        return {name: stacked[i * n:(i + 1) * n] / self.weights[name] for i, name in enumerate(self.channels)}

    def residual(self, theta) -> np.ndarray:
        return self.solve(theta[0], theta[1])[1]

    def cost(self, frequency: float, damping_ratio: float) -> float:
        residual = self.residual((frequency, damping_ratio))
        return float(residual @ residual)

    def model(self, frequency: float, damping_ratio: float, linear) -> np.ndarray:
        """The weighted model response (all channels stacked) for given linear parameters."""
        return self.design_matrix(frequency, damping_ratio) @ linear


def _fit(problem: _Problem, start_frequency: float, resolution: float, start_zeta: float | None = None):
    """Returns (f, zeta) minimising the problem's residual within half to one and a half times the start
    frequency: without ``start_zeta`` a coarse search over zeta and f around the start first, then
    scipy.optimize.least_squares."""
    low = (0.5 * start_frequency, _ZETA_BOUNDS[0])
    high = (1.5 * start_frequency, _ZETA_BOUNDS[1])
    frequency, zeta = start_frequency, start_zeta
    if zeta is None:
        zeta = min(np.geomspace(3e-4, 0.3, 16), key=lambda z: problem.cost(frequency, z))
        for _ in range(2):  # f over +-2 lines of the H1 estimate (or +-4 half-power bands), then zeta again
            half = max(2 * resolution, 4 * zeta * frequency)
            frequencies = np.linspace(max(frequency - half, low[0]), min(frequency + half, high[0]), 21)
            frequency = min(frequencies, key=lambda f: problem.cost(f, zeta))  # steps of <= 0.4 half-power bands
            zetas = np.geomspace(max(zeta / 3, low[1]), min(3 * zeta, 0.45), 7)
            zeta = min(zetas, key=lambda z: problem.cost(frequency, z))
    result = least_squares(problem.residual, x0=[frequency, zeta], bounds=(low, high), x_scale="jac",
                           xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200)
    return float(result.x[0]), float(result.x[1])


def _covariance(problem: _Problem, frequency: float, zeta: float, linear: np.ndarray, residual: np.ndarray):
    """Returns the covariance of (f, zeta, m, x0, v0, offsets...) from s^2 (J^T J)^-1 and the degrees of
    freedom."""
    columns = []
    for index, value in ((0, frequency), (1, zeta)):  # central differences with the linear parameters held
        delta = 1e-6 * value
        up, down = [frequency, zeta], [frequency, zeta]
        up[index] += delta
        down[index] -= delta
        columns.append((problem.model(*up, linear) - problem.model(*down, linear)) / (2 * delta))
    matrix = problem.design_matrix(frequency, zeta)
    inverse_mass = linear[0]
    columns.append(-matrix[:, 0] * inverse_mass**2)  # d/dm of (1/m) g = -g / m^2, with g = column 0 = y / (1/m)
    jacobian = np.column_stack([*columns, matrix[:, 1:]])
    scale = np.linalg.norm(jacobian, axis=0)
    scale[scale == 0] = 1.0
    normal = (jacobian / scale).T @ (jacobian / scale)
    dof = max(residual.size - jacobian.shape[1], 1)
    variance = float(residual @ residual) / dof
    return variance * np.linalg.pinv(normal) / np.outer(scale, scale), dof


def _estimate(value: float, variance: float, t: float) -> Estimate:
    error = math.sqrt(max(variance, 0.0))
    return Estimate(float(value), error, (float(value - t * error), float(value + t * error)))


# --- the H1 estimate, the force's band and the record's checks ----------------------------------------------------

@dataclass(frozen=True)
class _Spectra:
    """Welch's averages over 5 half-overlapping Hann segments (a third of the record each): the frequencies [Hz],
    the force's power spectrum, channel -> H1 and channel -> the response's power spectrum, the force's band
    (first and last index, :data:`FORCE_BAND_FRACTIONS` of its cumulated spectrum, the mean removed)."""

    source: str
    frequency: np.ndarray
    force_power: np.ndarray
    h1: dict
    power: dict
    band: tuple

    @property
    def narrow(self) -> bool:
        """A sine's band: its H1 is known only at the force's own few lines."""
        return self.band[1] - self.band[0] < NARROW_BAND_LINES

    def in_band(self, frequency: float) -> bool:
        return bool(self.frequency[self.band[0]] <= frequency <= self.frequency[self.band[1]])

    def no_energy(self, channel: str, where: str) -> ParameterError:
        """The error of a force with no energy near the mode: where its energy is, where the response peaks."""
        response_peak = self.frequency[1 + int(np.argmax(self.power[channel][1:]))]
        low, high = self.frequency[self.band[0]], self.frequency[self.band[1]]
        return ParameterError(
            f"{self.source}: the force has no energy near the mode: 99 % of its energy lies at {low:.4g} to "
            f"{high:.4g} Hz, {where}, and the response ({channel}) peaks at {response_peak:.4g} Hz; allowed: a force "
            "whose energy spans the mode (a random or swept-sine force across f1)")


def _spectra(records: Records, channels) -> _Spectra:
    from scipy.signal import csd, welch  # (on use: the other commands start without scipy.signal)
    segment = max(records.time.size // 3, 16)
    rate, force = records.sampling_rate, records[FORCE]
    frequency, force_power = welch(force, fs=rate, nperseg=segment)
    divisor = np.where(force_power > 0, force_power, np.inf)
    h1 = {name: csd(force, records[name], fs=rate, nperseg=segment)[1] / divisor for name in channels}
    power = {name: welch(records[name], fs=rate, nperseg=segment)[1] for name in channels}
    cumulated = np.cumsum(force_power[1:])
    cumulated /= cumulated[-1]
    band = tuple(int(np.searchsorted(cumulated, fraction)) + 1 for fraction in FORCE_BAND_FRACTIONS)
    return _Spectra(records.source, frequency, force_power, h1, power, band)


def _half_power_damping(frequency: np.ndarray, magnitude: np.ndarray, peak: int) -> float:
    """zeta from the half-power band of |H| around its peak (at least one line wide)."""
    level = magnitude[peak] / math.sqrt(2)
    low = peak
    while low > 0 and magnitude[low] > level:
        low -= 1
    high = peak
    while high < magnitude.size - 1 and magnitude[high] > level:
        high += 1
    width = max(frequency[high] - frequency[low], frequency[1] - frequency[0])
    return float(width / (2 * frequency[peak]))


def _start(records: Records, spectra: _Spectra, channel: str) -> dict:
    """The fit's start: the peak of |H1| in the force's band (a sine's: the force's own frequency) and the
    half-power damping there; refuses a record too short for it and a force whose band ends at the peak."""
    frequency, magnitude, band = spectra.frequency, np.abs(spectra.h1[channel]), spectra.band
    if spectra.narrow:
        peak = 1 + int(np.argmax(spectra.force_power[1:]))
    else:
        peak = band[0] + int(np.argmax(magnitude[band[0]:band[1] + 1]))
    records.require_duration(MIN_PERIODS / frequency[peak],
                             f"{MIN_PERIODS:g} periods of the H1 estimate's peak at {frequency[peak]:.4g} Hz, for "
                             "the estimate that starts the fit to resolve the mode; the damping then needs "
                             f"{MIN_TIME_CONSTANTS:g} time constants 1 / (zeta1 omega1)")
    if not spectra.narrow and peak in band:
        raise spectra.no_energy(channel, f"|H1| rises to the band's edge at {frequency[peak]:.4g} Hz")
    return {"frequency_hz": float(frequency[peak]), "damping_ratio": _half_power_damping(frequency, magnitude, peak)}


def _check_signals(records: Records, channels) -> None:
    if records.time.size < MIN_SAMPLES:
        raise ParameterError(f"{records.source}: {records.time.size} rows; allowed: at least {MIN_SAMPLES} rows "
                             "(the H1 estimate's spectra need them)")
    for name in (FORCE, *channels):
        if not np.ptp(records[name]) > 0:
            raise ParameterError(f"{records.source}: {name} is constant ({records[name][0]:g}); allowed: a "
                                 "measured, varying signal")


def _check_mode(records: Records, spectra: _Spectra, channel: str, frequency: float, zeta: float) -> None:
    """Refuses a fitted mode the record cannot identify: outside the force's band, too lightly damped for its
    length (a sine away from the mode fits a mode at its own frequency with almost no damping), sampled too
    slowly, or too heavily damped for a bridge file."""
    if not spectra.in_band(frequency):
        raise spectra.no_energy(channel, f"the fitted mode is at {frequency:.4g} Hz")
    needed = MIN_TIME_CONSTANTS / (zeta * 2 * math.pi * frequency)
    if spectra.narrow and records.duration < needed:
        raise spectra.no_energy(channel, f"a sine's: the fit can only put a mode at its frequency ({frequency:.4g} "
                                         f"Hz, zeta1 = {zeta:.3g}, which would need {needed:.4g} s)")
    records.require_duration(needed, f"{MIN_TIME_CONSTANTS:g} time constants 1 / (zeta1 omega1) of the fitted mode, "
                                     f"f1 = {frequency:.4g} Hz, zeta1 = {zeta:.3g}, for its damping to be identified")
    if records.sampling_rate < MIN_SAMPLES_PER_PERIOD * frequency:
        raise ParameterError(f"{records.source}: sampled at {records.sampling_rate:.6g} Hz; allowed: at least "
                             f"{MIN_SAMPLES_PER_PERIOD:g} samples per period of the fitted mode (f1 = "
                             f"{frequency:.4g} Hz), {MIN_SAMPLES_PER_PERIOD * frequency:.4g} Hz")
    if zeta >= BRIDGE_DAMPING_RANGE[1]:
        raise ParameterError(f"{records.source}: the fitted damping ratio = {zeta:.3g} is out of range; allowed: "
                             f"below {BRIDGE_DAMPING_RANGE[1]:g} (a lightly damped mode)")


# --- the fit -----------------------------------------------------------------------------------------------------

def fit_bridge_mode(records: Records, locked_tmd_mass: float = 0.0) -> BridgeCalibration:
    """Fits the bridge mode (f1, zeta1, m1 with 95 % intervals) to a shaker test's records.

    Args:
      records: time_s, disturbing_force_n, and x1_m and/or deck_acceleration_m_s2 (twin.plant.measured_data).
      locked_tmd_mass: a locked TMD's block mass to subtract [kg] (TmdParameters.block_mass; 0: none).

    Raises:
      ParameterError (one line): a response channel missing, a constant signal, a force with no energy near the
      mode, a record shorter than :data:`MIN_PERIODS` periods of the H1 peak or :data:`MIN_TIME_CONSTANTS` time
      constants of the fitted mode, sampled at fewer than :data:`MIN_SAMPLES_PER_PERIOD` samples per period, a
      fitted damping ratio outside the bridge file's range, or a locked TMD mass not below the fitted modal mass.
    """
    channels = tuple(name for name in RESPONSES if name in records)
    if FORCE not in records or not channels:
        raise ParameterError(f"{records.source}: no column {FORCE if FORCE not in records else ' or '.join(RESPONSES)}"
                             f"; the records have: {', '.join(records.names)}; allowed: columns named as in twin "
                             "run's timeseries.csv")
    _check_signals(records, channels)
    lead = channels[0]
    spectra = _spectra(records, channels)
    start = _start(records, spectra, lead)
    with threadpool_limits(limits=1, user_api="blas"):  # small products: BLAS threads only contend
        problem, f1, zeta = _weighted_fit(records, channels, start, spectra)
        linear, residual = problem.solve(f1, zeta)
        if not linear[0] > 0:
            raise spectra.no_energy(lead, f"the fit finds no positive modal mass at {f1:.4g} Hz")
        _check_mode(records, spectra, lead, f1, zeta)
        covariance, dof = _covariance(problem, f1, zeta, linear, residual)
    mass = 1.0 / linear[0]
    if locked_tmd_mass and not locked_tmd_mass < mass:
        raise ParameterError(f"the design's locked TMD block mass = {locked_tmd_mass:g} kg is out of range; "
                             f"allowed: below the fitted modal mass {mass:.6g} kg")
    from scipy.stats import t as student  # (on use: the other commands start without scipy.stats)

    t = float(student.ppf(0.5 + _CONFIDENCE / 2, dof))
    tested = _transformed(np.array([f1, zeta, mass]), covariance[:3, :3], 0.0, t)
    bare = _transformed(np.array([f1, zeta, mass]), covariance[:3, :3], locked_tmd_mass, t) if locked_tmd_mass \
        else tested
    fitted = problem.per_channel(problem.measured - residual)
    nrmse = {name: float(np.sqrt(np.mean((records[name] - fitted[name]) ** 2)) / np.std(records[name]))
             for name in channels}
    return BridgeCalibration(
        natural_frequency=bare["natural_frequency"], damping_ratio=bare["damping_ratio"],
        modal_mass=bare["modal_mass"], tested=tested, locked_tmd_mass=float(locked_tmd_mass), records=records,
        channels=channels, fitted=fitted, noise=problem.noise, nrmse=nrmse,
        initial_state=(float(linear[1]), float(linear[2])),
        offsets={name: float(linear[3 + i]) for i, name in enumerate(channels)}, start=start,
        force_band=(float(spectra.frequency[spectra.band[0]]), float(spectra.frequency[spectra.band[1]])),
        frf={"frequency_hz": spectra.frequency, **spectra.h1})


def _weighted_fit(records: Records, channels, start: dict, spectra: _Spectra):
    """Returns (the problem with each channel weighted by its residual rms, f, zeta): a fit with each channel
    normalised by its standard deviation, then, with two channels, the fit again with the residuals' weights."""
    problem = _Problem(records, channels, {name: float(np.std(records[name])) for name in channels})
    resolution = float(spectra.frequency[1] - spectra.frequency[0])
    f1, zeta = _fit(problem, start["frequency_hz"], resolution)
    problem = _reweighted(problem, f1, zeta)
    if len(channels) > 1:  # the weights change the channels' balance: the fit again, and its residuals' weights
        f1, zeta = _fit(problem, f1, resolution, zeta)
        problem = _reweighted(problem, f1, zeta)
    return problem, f1, zeta


def _reweighted(problem: _Problem, frequency: float, zeta: float) -> _Problem:
    """The problem with each channel weighted by the rms of its residual at (f, zeta), its noise level."""
    residual = problem.per_channel(problem.solve(frequency, zeta)[1])
    rms = {name: float(np.sqrt(np.mean(values**2))) for name, values in residual.items()}
    return _Problem(problem.records, problem.channels,
                    {name: rms[name] if rms[name] > 0 else 1e-12 * problem.noise[name] for name in rms})


def _bare_mode(values: np.ndarray, subtracted: float) -> np.ndarray:
    """(f, zeta, M) of the mode as tested -> (f1, zeta1, m1, k1) of the mode with ``subtracted`` kg less on the
    deck, k1 = M omega^2 and c1 = 2 zeta M omega kept."""
    frequency, zeta, mass = values
    bare = mass - subtracted
    ratio = math.sqrt(mass / bare)
    return np.array([frequency * ratio, zeta * ratio, bare, mass * (2 * math.pi * frequency) ** 2])


def _transformed(values: np.ndarray, covariance: np.ndarray, subtracted: float, t: float) -> dict:
    """The estimates of f1, zeta1, m1, k1 after :func:`_bare_mode`, their covariance by the delta method (the
    transformation's Jacobian by central differences)."""
    centre = _bare_mode(values, subtracted)
    jacobian = np.empty((centre.size, values.size))
    for j in range(values.size):
        step = np.zeros(values.size)
        step[j] = 1e-7 * abs(values[j])
        jacobian[:, j] = (_bare_mode(values + step, subtracted) - _bare_mode(values - step, subtracted)) / (2 * step[j])
    variances = np.diag(jacobian @ covariance @ jacobian.T)
    keys = ("natural_frequency", "damping_ratio", "modal_mass", "modal_stiffness")
    return {key: _estimate(value, variance, t) for key, value, variance in zip(keys, centre, variances)}


# --- the figure --------------------------------------------------------------------------------------------------

def calibration_figure(calibration: BridgeCalibration):
    """Returns the Figure of calibration.png (see :meth:`BridgeCalibration.plot`)."""
    import matplotlib
    from matplotlib.figure import Figure

    from twin.outputs.plots import STYLE

    records, channels = calibration.records, calibration.channels
    tested = calibration.tested_bridge()
    f1 = tested.natural_frequency
    t = records.time
    low, high = calibration.force_band
    h1_frequency = calibration.frf["frequency_hz"]
    shown = (h1_frequency >= max(low, 0.4 * f1)) & (h1_frequency <= min(high, 1.8 * f1))
    grid = np.linspace(h1_frequency[shown][0], h1_frequency[shown][-1], 2000) if shown.sum() > 1 else \
        np.linspace(0.5 * f1, 1.5 * f1, 2000)
    receptance = frequency_response(grid, tested, None)
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(13.0, 3.0 * len(channels) + 0.7))
        axes = np.atleast_2d(fig.subplots(len(channels), 4, gridspec_kw={"width_ratios": [2.2, 1.3, 1.3, 1.3]}))
        for row, name in zip(axes, channels):
            label, unit, scale = _UNITS[name]
            measured, fitted = scale * records[name], scale * calibration.fitted[name]
            row[0].plot(t, measured, lw=0.5, color="0.55", label="measured")
            row[0].plot(t, fitted, lw=0.5, color="C3", alpha=0.8, label=f"fitted (nrmse {calibration.nrmse[name]:.3g})")
            row[0].set_ylabel(f"{label} [{unit}]")
            row[0].legend(loc="upper right")
            centre = t[int(np.argmax(np.abs(measured - np.median(measured))))]
            window = (t >= centre - 3 / f1) & (t <= centre + 3 / f1)
            row[1].plot(t[window], measured[window], ".", ms=2, color="0.45", label="measured")
            row[1].plot(t[window], fitted[window], lw=1.0, color="C3", label="fitted")
            row[1].set_title(f"zoom: six periods at t = {centre:.3g} s", fontsize=8)
            model = receptance * ((-(2 * np.pi * grid) ** 2) if name == ACCELERATION else 1.0)
            per = "m/N" if name == DISPLACEMENT else "m/s$^2$/N"
            h1 = calibration.frf[name][shown]
            row[2].semilogy(h1_frequency[shown], np.abs(h1), "o", ms=2.5, color="0.45", label="H1 of the records")
            row[2].semilogy(grid, np.abs(model), lw=1.1, color="C3", label="fitted mode")
            row[2].set_ylabel(f"|H| [{per}]")
            row[2].legend(loc="upper right")
            phase = np.unwrap(np.angle(model))  # the measured phase drawn beside the model's branch
            at_lines = np.interp(h1_frequency[shown], grid, phase)
            row[3].plot(h1_frequency[shown], np.degrees(at_lines + np.angle(h1 * np.exp(-1j * at_lines))), "o",
                        ms=2.5, color="0.45")
            row[3].plot(grid, np.degrees(phase), lw=1.1, color="C3")
            row[3].set_ylabel("phase of H [deg]")
        axes[-1, 0].set_xlabel("time [s]")
        axes[-1, 1].set_xlabel("time [s]")
        axes[-1, 2].set_xlabel("frequency [Hz]")
        axes[-1, 3].set_xlabel("frequency [Hz]")
        what = "includes a locked TMD if one was on the deck" if calibration.includes_locked_tmd else \
            f"the locked TMD's {calibration.locked_tmd_mass:.6g} kg subtracted; the curves are the mode as tested"
        fig.suptitle(f"{Path(records.source).name}: {_stated(calibration)} (95 %; m1 {what})", fontsize=9)
        fig.tight_layout()
    return fig


# --- the outputs and the command ---------------------------------------------------------------------------------

def bridge_toml(calibration: BridgeCalibration, name: str) -> str:
    """The text of bridge.toml: the [bridge] table (name, modal_mass, natural_frequency, damping_ratio) that
    read_bridge_file reads, the intervals in comments."""
    f, zeta, mass = calibration.natural_frequency, calibration.damping_ratio, calibration.modal_mass
    k = calibration.tested["modal_stiffness"]
    mass_line = ("# The modal mass is the mode as tested: with the TMD locked during the test it includes the TMD's "
                 "block mass\n# (twin calibrate bridge --subtract-design D.toml gives the bare mode)."
                 if calibration.includes_locked_tmd else
                 f"# The bare mode: the design's locked TMD block mass {calibration.locked_tmd_mass:.8g} kg subtracted "
                 f"from the tested\n# modal mass {calibration.tested['modal_mass'].value:.8g} kg (k1 and c1 kept).")

    def interval(e: Estimate) -> str:
        return f"95 %: [{e.interval[0]:.6g}, {e.interval[1]:.6g}]"

    return "\n".join([
        f"# Bridge mode calibrated by `twin calibrate bridge` from {calibration.records.source}",
        f"# ({', '.join(calibration.channels)}; {calibration.records.duration:.6g} s at "
        f"{calibration.records.sampling_rate:.6g} Hz): time-domain output-error fit (docs/calibrate.md).",
        "# 95 % intervals from the fit's covariance (white, independent residuals; see summary.json).",
        mass_line, "", "[bridge]", f'name = "{name}"',
        f"modal_mass = {mass.value!r}  # m1 [kg], {interval(mass)}",
        f"natural_frequency = {f.value!r}  # f1 [Hz], {interval(f)}",
        f"damping_ratio = {zeta.value!r}  # zeta1 [-], {interval(zeta)}",
        f"# modal_stiffness k1 = {k.value:.8g} N/m, {interval(k)}", ""])


def calibrate_records(records_path, subtract_design=None) -> BridgeCalibration:
    """Reads a shaker test's records (time_s, disturbing_force_n, x1_m and/or deck_acceleration_m_s2) and fits the
    mode (:func:`fit_bridge_mode`), less the locked TMD block mass of the design file ``subtract_design`` if given;
    raises ParameterError (one line) for bad records or a bad design file."""
    subtracted = 0.0
    if subtract_design is not None:
        subtracted = read_design(subtract_design)[1].block_mass
    records = read_records(records_path, required=("time_s", FORCE), one_of=(RESPONSES,),
                           what="shaker-test records")
    return fit_bridge_mode(records, subtracted)


def calibrate_bridge(records_path, out, subtract_design=None, name: str | None = None) -> BridgeCalibration:
    """Reads the records, fits the mode and writes DIR/bridge.toml, summary.json and calibration.png atomically.

    Args:
      records_path: the CSV file (time_s, disturbing_force_n, x1_m and/or deck_acceleration_m_s2).
      out: the output folder (twin.outputs.files.check_output_folder's rules).
      subtract_design: a design file of twin design whose locked TMD block mass is subtracted, or None.
      name: the bridge's name in bridge.toml (letters, digits, '.', '_', '-'), or None: the records file's stem.

    Raises:
      ParameterError (one line; nothing written): bad records, a bad design file, a folder that is not allowed.
    """
    from twin.outputs.plots import save_figure

    out = Path(out)
    check_output_folder(out, "calibrate bridge")  # before computing: a folder that holds a user's files is refused
    if name is not None:
        require_file_name("name", name)
    calibration = calibrate_records(records_path, subtract_design)
    records = calibration.records
    name = name_from_file(records.source, "calibrated") if name is None else name
    calibration.bridge(name)  # the bridge file's ranges, checked before anything is written
    with atomic_directory(out, "calibrate bridge") as staging:
        (staging / "bridge.toml").write_text(bridge_toml(calibration, name))
        save_figure(calibration.plot(), staging / "calibration.png")
        summary = calibration.summary() | {"subtract_design": None if subtract_design is None else str(subtract_design),
                                           "bridge_name": name,
                                           "files": ["bridge.toml", "summary.json", "calibration.png"],
                                           "versions": package_versions()}
        write_json(staging / "summary.json", summary)
    return calibration


def _stated(calibration: BridgeCalibration) -> str:
    """'f1 = 3.1449 Hz +- 2.1e-05, zeta1 = ..., m1 = ... kg +- ...' (95 % half-widths)."""
    parts = []
    for label, estimate, unit in (("f1", calibration.natural_frequency, " Hz"),
                                  ("zeta1", calibration.damping_ratio, ""),
                                  ("m1", calibration.modal_mass, " kg")):
        half = (estimate.interval[1] - estimate.interval[0]) / 2
        parts.append(f"{label} = {estimate.value:.6g}{unit} +- {half:.2g}")
    return ", ".join(parts)


def calibrate_bridge_command(args) -> int:
    """``twin calibrate bridge``: fits the mode and writes the output folder; prints one line of results."""
    calibration = calibrate_bridge(args.records, args.out, getattr(args, "subtract_design", None),
                                   getattr(args, "name", None))
    what = "includes the locked TMD if one was on the deck" if calibration.includes_locked_tmd else \
        f"the locked TMD's {calibration.locked_tmd_mass:.6g} kg subtracted"
    fits = ", ".join(f"{name} {value:.3g}" for name, value in calibration.nrmse.items())
    print(f"{Path(args.records).name} ({calibration.records.duration:.6g} s at {calibration.records.sampling_rate:.6g} "
          f"Hz): {_stated(calibration)} (95 %; m1 {what}); nrmse {fits} -> {args.out}")
    return 0
