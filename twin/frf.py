"""Stepped-sine frequency response functions (eq. 27), for any plant with the twin's interface.

A plant has ``reset()``, ``run(frequency_hz, force_amplitude, duration) -> Record``, ``snapshot()`` and
``restore(snapshot)``; :class:`twin.simulation.TwinPlant` and :class:`twin.modal.ModalPlant` both do.

Stepped sine with warm start, as in a test on the bridge: each frequency starts from the final state
of the previous one. Each frequency is held in blocks of whole excitation periods (about 1 s each)
until the response is steady: the amplitudes of the last ``window_blocks`` blocks (5 s, the paper's
evaluation window) differ by less than ``tolerance`` relative to their mean, after at least
``min_dwell`` and at most ``max_dwell`` seconds. Amplitudes are sqrt(2) times the rms over that window
(whole periods), the same definition as the experiments' eq. (28), for the twin and the closed form.

Interior maxima of the grid curve are refined by a bounded scalar search (scipy), each evaluation
warm-started from the grid point of the maximum, so a peak narrower than the grid spacing (the locked
MR-STMD: half-power bandwidth 0.025 Hz) is not missed.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from twin.evaluation import cycle_measures
from twin.parameters import ParameterError, require_finite

__all__ = ["SteadyStateCriterion", "FrfPoint", "FrfResult", "frequency_grid", "stepped_sine", "steady_state_point",
           "CSV_COLUMNS", "block_duration", "block_verdict", "window_point"]

CSV_COLUMNS = ("frequency_hz", "amplitude_ratio", "deck_amplitude_m", "stroke_amplitude_m", "damper_force_peak_n",
               "disturbing_force_amplitude_n", "dwell_s", "steady",
               "equivalent_stiffness_n_per_m", "equivalent_damping_n_s_per_m",
               "first_harmonic_stiffness_n_per_m", "first_harmonic_damping_n_s_per_m",
               "desired_stiffness_n_per_m", "applied_stiffness_n_per_m", "desired_damping_n_s_per_m",
               "applied_friction_n", "estimated_frequency_hz", "guard_active")

# Controller properties recorded at the end of each point (NaN for controllers without them).
_CONTROLLER_STATE = {"desired_stiffness_n_per_m": "desired_stiffness", "applied_stiffness_n_per_m": "applied_stiffness",
                     "desired_damping_n_s_per_m": "desired_damping", "applied_friction_n": "applied_friction"}


@dataclass(frozen=True)
class SteadyStateCriterion:
    """When a stepped-sine point counts as steady (see module docstring).

    Attributes:
      block_duration: [s], rounded up to whole excitation periods.
      window_blocks: blocks in the evaluation window (5 x 1 s = the paper's 5 s).
      tolerance: largest relative spread of the block amplitudes inside the window.
      min_dwell: [s] at each frequency.
      max_dwell: [s] at each frequency; a point that is not steady by then is flagged ``steady = False``.
    """

    block_duration: float = 1.0
    window_blocks: int = 5
    tolerance: float = 1e-3
    min_dwell: float = 6.0
    max_dwell: float = 300.0

    def __post_init__(self):
        require_finite("block_duration", self.block_duration, "s", minimum=0)
        require_finite("tolerance", self.tolerance, minimum=0)
        require_finite("min_dwell", self.min_dwell, "s", minimum=0, strict_minimum=False)
        require_finite("max_dwell", self.max_dwell, "s", minimum=self.min_dwell)
        if int(self.window_blocks) != self.window_blocks or self.window_blocks < 2:
            raise ParameterError(f"window_blocks = {self.window_blocks!r} is out of range; allowed: integer >= 2")


@dataclass
class FrfPoint:
    """One steady-state point of a stepped sine (SI units)."""

    frequency_hz: float
    amplitude_ratio: float
    deck_amplitude_m: float
    stroke_amplitude_m: float
    damper_force_peak_n: float
    disturbing_force_amplitude_n: float
    dwell_s: float
    steady: bool
    equivalent_stiffness_n_per_m: float = math.nan
    equivalent_damping_n_s_per_m: float = math.nan
    first_harmonic_stiffness_n_per_m: float = math.nan
    first_harmonic_damping_n_s_per_m: float = math.nan
    desired_stiffness_n_per_m: float = math.nan
    applied_stiffness_n_per_m: float = math.nan
    desired_damping_n_s_per_m: float = math.nan
    applied_friction_n: float = math.nan
    estimated_frequency_hz: float = math.nan
    guard_active: bool = False


@dataclass
class FrfResult:
    """A stepped-sine FRF: the grid points, the refined peaks and the force amplitude used."""

    points: list[FrfPoint]
    peaks: list[FrfPoint] = field(default_factory=list)
    force_amplitude: float = float("nan")

    def column(self, name: str) -> np.ndarray:
        """Returns one column of the grid points as an array."""
        return np.array([getattr(p, name) for p in self.points], dtype=float)

    @property
    def maximum(self) -> FrfPoint:
        """Returns the highest point, refined peaks included."""
        return max(self.points + self.peaks, key=lambda p: p.amplitude_ratio)

    def rows(self) -> list[dict]:
        """Returns the grid points as dicts in CSV column order."""
        return [asdict(p) for p in self.points]


def frequency_grid(fmin: float, fmax: float, df: float) -> np.ndarray:
    """Returns the frequencies fmin, fmin + df, ..., fmax [Hz] (fmax included when on the grid)."""
    fmin = require_finite("fmin", fmin, "Hz", minimum=0)
    fmax = require_finite("fmax", fmax, "Hz", minimum=0)
    df = require_finite("df", df, "Hz", minimum=0)
    if fmin >= fmax:
        raise ParameterError(f"fmin = {fmin:g} Hz is out of range; allowed: below fmax = {fmax:g} Hz")
    count = int(math.floor((fmax - fmin) / df + 1e-9)) + 1
    if count > 100_000:
        raise ParameterError(f"df = {df:g} Hz is out of range; allowed: >= {(fmax - fmin) / 99_999:g} Hz for this band")
    return fmin + df * np.arange(count)


def _amplitude(signal: np.ndarray) -> float:
    return math.sqrt(2.0 * float(np.mean(signal * signal)))


def block_duration(frequency_hz: float, criterion: SteadyStateCriterion) -> float:
    """Returns the duration of one block [s]: the whole excitation periods nearest above block_duration."""
    periods = max(1, math.ceil(criterion.block_duration * frequency_hz))
    return periods / frequency_hz


def block_verdict(amplitudes: list[float], dwell: float, block: float,
                  criterion: SteadyStateCriterion) -> tuple[bool, bool]:
    """Returns (done, steady) after a block: whether to leave the frequency and whether it is steady.

    Args:
      amplitudes: deck amplitude of every block so far at this frequency [m].
      dwell: time spent at this frequency [s]; block: the block's duration [s].
    """
    window = criterion.window_blocks
    if len(amplitudes) < window or dwell < criterion.min_dwell:
        return False, False
    recent = np.array(amplitudes[-window:])
    mean = recent.mean()
    spread = (recent.max() - recent.min()) / mean if mean > 0 else 0.0
    steady = bool(spread < criterion.tolerance)
    return steady or dwell + block > criterion.max_dwell, steady


def window_point(frequency_hz: float, force_amplitude: float, stiffness: float, dwell: float, steady: bool,
                 time: np.ndarray, deck_displacement: np.ndarray, stroke: np.ndarray, damper_force: np.ndarray,
                 disturbing_force: np.ndarray, controller) -> FrfPoint:
    """Returns the FRF point of an evaluation window (whole periods) and the controller's state at its end."""
    deck_amplitude = _amplitude(deck_displacement)
    cycle = cycle_measures(time, stroke, damper_force, 2 * math.pi * frequency_hz)
    state = {column: float(getattr(controller, name, math.nan)) for column, name in _CONTROLLER_STATE.items()}
    estimated = getattr(controller, "estimated_frequency", math.nan)
    return FrfPoint(
        frequency_hz=float(frequency_hz),
        amplitude_ratio=deck_amplitude * stiffness / force_amplitude if force_amplitude > 0 else float("nan"),
        deck_amplitude_m=deck_amplitude,
        stroke_amplitude_m=_amplitude(stroke),
        damper_force_peak_n=float(np.max(np.abs(damper_force))),
        disturbing_force_amplitude_n=_amplitude(disturbing_force),
        dwell_s=dwell,
        steady=bool(steady),
        equivalent_stiffness_n_per_m=cycle["equivalent_stiffness"],
        equivalent_damping_n_s_per_m=cycle["equivalent_damping"],
        first_harmonic_stiffness_n_per_m=cycle["first_harmonic_stiffness"],
        first_harmonic_damping_n_s_per_m=cycle["first_harmonic_damping"],
        estimated_frequency_hz=estimated / (2 * math.pi),
        guard_active=bool(getattr(controller, "guard_active", False)),
        **state,
    )


def steady_state_point(plant, frequency_hz: float, force_amplitude: float,
                       criterion: SteadyStateCriterion, stiffness: float) -> tuple[FrfPoint, object]:
    """Holds one frequency until steady; returns the point and the record of its evaluation window."""
    block = block_duration(frequency_hz, criterion)
    amplitudes, records = [], []
    dwell = 0.0
    while True:
        rec = plant.run(frequency_hz, force_amplitude, block)
        dwell += block
        amplitudes.append(_amplitude(rec.deck_displacement))
        records.append(rec)
        records = records[-criterion.window_blocks:]
        done, steady = block_verdict(amplitudes, dwell, block, criterion)
        if done:
            break
    joined = {name: np.concatenate([getattr(r, name) for r in records])
              for name in ("time", "deck_displacement", "stroke", "damper_force", "disturbing_force")}
    point = window_point(frequency_hz, force_amplitude, stiffness, dwell, steady, controller=plant.controller,
                         **joined)
    return point, records


def stepped_sine(plant, frequencies, force_amplitude: float, stiffness: float,
                 criterion: SteadyStateCriterion | None = None, *, refine_peaks: bool = True,
                 peak_tolerance_hz: float = 2e-4, progress=None) -> FrfResult:
    """Returns the stepped-sine FRF of ``plant`` over ``frequencies`` (ascending, Hz).

    Args:
      plant: a plant with the twin's interface; it is reset first.
      frequencies: the grid [Hz].
      force_amplitude: Fw [N], > 0.
      stiffness: k1 [N/m] for the ratio X1 k1 / Fw of eq. (27).
      criterion: steady-state criterion (defaults above).
      refine_peaks: refine each interior maximum of the grid curve by a bounded search.
      peak_tolerance_hz: frequency tolerance of that search.
      progress: optional callable(done, total) after each grid point.
    """
    criterion = criterion or SteadyStateCriterion()
    require_finite("force_amplitude", force_amplitude, "N", minimum=0)
    frequencies = np.asarray(frequencies, dtype=float)
    plant.reset()
    points, snapshots = [], []
    for i, f in enumerate(frequencies):
        point, _ = steady_state_point(plant, f, force_amplitude, criterion, stiffness)
        points.append(point)
        snapshots.append(plant.snapshot() if refine_peaks else None)
        if progress is not None:
            progress(i + 1, len(frequencies))
    result = FrfResult(points=points, force_amplitude=force_amplitude)
    if refine_peaks and len(points) >= 3:
        ratio = result.column("amplitude_ratio")
        for i in range(1, len(points) - 1):
            if ratio[i] > ratio[i - 1] and ratio[i] >= ratio[i + 1]:
                result.peaks.append(_refine(plant, snapshots[i], frequencies[i - 1], frequencies[i + 1],
                                            force_amplitude, stiffness, criterion, peak_tolerance_hz))
    return result


def _refine(plant, snapshot, low, high, force_amplitude, stiffness, criterion, tolerance) -> FrfPoint:
    evaluated = {}

    def negative_ratio(f):
        plant.restore(snapshot)
        point, _ = steady_state_point(plant, f, force_amplitude, criterion, stiffness)
        evaluated[f] = point
        return -point.amplitude_ratio

    minimize_scalar(negative_ratio, bounds=(low, high), method="bounded", options={"xatol": tolerance})
    return max(evaluated.values(), key=lambda p: p.amplitude_ratio)
