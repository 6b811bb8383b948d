"""``twin calibrate damper``: the twin's MR damper model (twin.plant.mr_damper) fitted to a damper test rig's records.

The rig imposes a sine stroke x_d(t) and a coil current i(t) held constant over segments (the paper's
characterisation: strokes at several constant currents and frequencies, docs/model.md §1) and measures the damper
force. The model is driven with the **measured** current as its coil current: the fit's damper has no driver lag
(``driver_time_constant = 0``: the lag factor 1 - exp(-h/tau) is 1, the current is the command) and no slew limit,
so the records' current passes to the magnetic hysteresis unchanged (module docstring of twin.plant.mr_damper,
steps 2-5). The driver's own parameters (time constant, slew rate, current range) are not in such records; the
damper file keeps the prototype's.

Method (docs/calibrate_damper.md):

1. The records are split into constant-current levels: the steady samples (the current :data:`STEADY_S` before and
   after within :data:`LEVEL_GAP`) whose currents lie within LEVEL_GAP of each other; a level holds at least
   :data:`LEVEL_SHARE` of the samples; the rest are the steps between them (in the fit, not in a level's NRMSE).
2. Start values, as :func:`twin.plant.mr_damper.identify_bingham` identifies the Bingham model: at each level the
   force in the middle of the stroke (|x_d - centre| < half the amplitude, where the pre-yield force has yielded)
   is F_c sgn(xdot_d) + c_0 xdot_d + offset, a linear least-squares fit; then the tanh yield curve of step 3,
   F_y0 + (F_ymax - F_y0) tanh(|i| / m_sat) / tanh(2 A / m_sat), fitted to the F_c of the levels.
3. The whole model run over the whole record (every sample, the steps included) and fitted to the measured force
   with :func:`scipy.optimize.least_squares` (trust-region reflective, bounds): F_y0, F_ymax - F_y0 >= 0,
   log m_sat, c_visc, log k_pre, the roll-off velocity v_r >= 0 of the pre-yield force (step 4b: a dashpot in series
   with Dahl's element, from ROLLOFF_START) and, where the records show the remanence (a level reached from a
   higher current), the mean play width; the widths keep the prototype's proportions (1 : 2 : 3), since only their
   mean sets the force at a constant current reached from far above or below. Where the records show no roll-off
   (v_r at its bound 0, or its 95 % interval reaching 0) the fit is repeated from its optimum with v_r = 0, the
   rate-independent Dahl force (the nested model), and v_r is reported as not determined.
4. 95 % intervals from the Jacobian at the optimum (s^2 (J^T J)^-1, normal quantile 1.96). They assume independent
   residuals: where the model misfits the damper (residuals correlated over a cycle) they are too narrow.

The force NRMSE is the RMS of (fitted - measured) force over the standard deviation of the measured force, over all
samples and per current level.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from twin.outputs.files import atomic_directory, check_output_folder, write_json
from twin.plant.damper_file import damper_toml
from twin.plant.measured_data import Records, read_records
from twin.plant.mr_damper import (STATE_COLUMNS, MrDamper, MrDamperParameters, mr_damper_history, parameter_row,
                                   reset_state)
from twin.plant.parameters import ParameterError

__all__ = ["RECORD_COLUMNS", "RigRecords", "rig_records", "rig_parameters", "rig_force", "bingham_levels",
           "DamperCalibration", "calibrate_damper", "write_calibration", "calibrate_damper_command"]

#: The columns of a damper test rig's records (SI units, as twin run's timeseries.csv names them).
RECORD_COLUMNS = ("time_s", "xd_m", "xd_velocity_m_s", "current_a", "damper_force_n")
#: [A] sample currents closer than this to their neighbours (sorted) belong to one constant-current level.
LEVEL_GAP = 0.02
#: [s] a sample is steady (of a level) when the current this long before and after it differs by less than LEVEL_GAP.
STEADY_S = 0.005
#: The smallest share of the samples a level holds; fewer samples are the steps between levels.
LEVEL_SHARE = 0.02
#: [A] the largest spread of the currents of one level (a wider one is a current that varies continuously).
LEVEL_SPREAD = 0.1
#: The fewest current levels that determine the yield curve's three parameters (F_y0, F_ymax, m_sat).
MINIMUM_LEVELS = 3
#: The largest share of a half cycle's stroke after a reversal over which the force may take to cover half its
#: swing for the yield to show, halfway between a yielding loop (near 0) and a pre-yield, elastic one (0.5): Dahl's
#: force takes F_y ln 2 / k_pre, 0.25 of the stroke 2X when X = 1.4 F_y / k_pre, over which it reaches 88 % of F_y.
YIELD_SHOWS = 0.25
#: [A] a level reached from a current at least this much higher shows the remanence (the descending branch).
REMANENCE_STEP = 0.3
#: The prototype's play widths' proportions (twin.plant.mr_damper: 0.03, 0.06, 0.09 A), kept by the fit.
WIDTH_SHAPE = (0.5, 1.0, 1.5)
#: [Hz] the measured stroke that drives the model is low-passed (zero phase) at this frequency: its noise would
#: otherwise reverse the Dahl force at every sample near a stroke reversal (a sensor's noise is not the damper's
#: motion); 50 Hz is ten times the strokes' frequencies. The current is not: a filter would ring at its steps.
DRIVE_CUTOFF_HZ = 50.0
#: Slew rate [A/s] of the fit's driver: no limit (the records' current is the coil current).
_NO_SLEW_LIMIT = 1e12
#: [m/s] the start value and the upper bound of the fit's roll-off velocity v_r (twin.plant.mr_damper, step 4b)
ROLLOFF_START, ROLLOFF_TOP = 1e-3, 10.0
#: The fit's vector: F_y0, F_ymax - F_y0, log m_sat, c_visc, log k_pre, v_r, the mean play width
#: (:func:`_parameters_of`); the indices of v_r and the width
_ROLLOFF, _WIDTH = 5, 6
_Z95 = 1.959963984540054  # the normal distribution's 97.5 % quantile

#: summary.json's names of the fitted values where they differ from MrDamperParameters' fields
_SUMMARY_NAMES = {"remanence_widths": "mean_remanence_width"}
_FREE = ("field_free_yield_force", "maximum_yield_force", "saturation_current", "viscous_damping",
         "preyield_stiffness", "rolloff_velocity", "remanence_widths")


@dataclass(frozen=True)
class RigRecords:
    """A damper test rig's records, checked and split into constant-current levels.

    Attributes:
      source: the file (or a description).
      time, stroke, velocity, current, force: [s], x_d [m], xdot_d [m/s], coil current [A], damper force [N].
      sample_step: [s].
      level: the index of each sample's current level in ``level_currents`` (-1: a step between levels).
      level_currents: the levels' mean currents [A] to 1 mA, ascending.
      remanence_shown: a level is reached from a current at least REMANENCE_STEP higher (the remanence shows).
    """

    source: str
    time: np.ndarray = field(repr=False)
    stroke: np.ndarray = field(repr=False)
    velocity: np.ndarray = field(repr=False)
    current: np.ndarray = field(repr=False)
    force: np.ndarray = field(repr=False)
    sample_step: float
    level: np.ndarray = field(repr=False)
    level_currents: tuple
    remanence_shown: bool


def rig_records(records: Records, parameters: MrDamperParameters | None = None) -> RigRecords:
    """Returns the rig's records checked for a calibration; raises ParameterError (one line) for a current outside
    the driver's range, a current without constant levels, fewer than MINIMUM_LEVELS levels, or a level whose
    stroke is too small for the yield to show."""
    for name in RECORD_COLUMNS:
        if name not in records:
            raise ParameterError(f"{records.source}: no column {name}; the records have: {', '.join(records.names)}; "
                                 f"allowed: {', '.join(RECORD_COLUMNS)}")
    p = parameters or MrDamperParameters()
    current = records["current_a"]
    low, high = float(current.min()), float(current.max())
    margin = 0.05 * (p.maximum_current - p.minimum_current)
    if low < p.minimum_current - margin or high > p.maximum_current + margin:
        raise ParameterError(f"{records.source}: current_a reaches {low:.4g} A to {high:.4g} A; allowed: "
                             f"{p.minimum_current:g} A to {p.maximum_current:g} A (the driver's range; F_ymax is "
                             f"the yield force at {p.maximum_current:g} A)")
    if high - low < LEVEL_GAP:
        raise ParameterError(f"{records.source}: current_a is constant at {np.mean(current):.4g} A (no current "
                             f"change); allowed: segments at {MINIMUM_LEVELS} or more constant currents (the fit of "
                             "the yield force against current needs them, e.g. 0, 0.5, 1 and 2 A)")
    level, level_currents = _levels(current, records.source, records.sample_step)
    if len(level_currents) < MINIMUM_LEVELS:
        found = ", ".join(f"{c:.3g} A" for c in level_currents) or "none"
        raise ParameterError(f"{records.source}: {len(level_currents)} constant current level(s) ({found}); allowed: "
                             f"at least {MINIMUM_LEVELS} levels, each held over {100 * LEVEL_SHARE:g} % of the "
                             "samples or more (the yield force's F_y0, F_ymax and m_sat need three, e.g. 0, 0.5, "
                             "1 and 2 A)")
    stroke, force = _low_passed(records["xd_m"], records.sample_step), records["damper_force_n"]
    for j, c in enumerate(level_currents):
        share, amplitude = min(_buildup_fraction(stroke[run], force[run]) for run in _runs(level, j))
        if not share <= YIELD_SHOWS:
            raise ParameterError(f"{records.source}: at {c:.3g} A the stroke's amplitude of {1e3 * amplitude:.3g} mm "
                                 f"is too small for the yield to show (after a reversal the force takes "
                                 f"{100 * share:.3g} % of the stroke to cover half its swing; elastic: 50 %); allowed: "
                                 f"strokes over which the force yields, at most {100 * YIELD_SHOWS:g} % in a "
                                 "segment of the level")
    return RigRecords(records.source, records.time, stroke, records["xd_velocity_m_s"],
                      current, force, records.sample_step, level,
                      tuple(level_currents), _remanence_shown(level, level_currents))


def _low_passed(signal: np.ndarray, step: float) -> np.ndarray:
    """The signal low-passed without phase (scipy.signal.sosfiltfilt, 4th-order Butterworth at DRIVE_CUTOFF_HZ);
    unchanged where the sampling rate is below 4 DRIVE_CUTOFF_HZ or the record too short for the filter."""
    from scipy.signal import butter, sosfiltfilt  # (on use: the other commands start without scipy.signal)
    rate = 1.0 / step
    if rate < 4 * DRIVE_CUTOFF_HZ or signal.size < 64:
        return signal
    return sosfiltfilt(butter(4, DRIVE_CUTOFF_HZ, fs=rate, output="sos"), signal)


def _levels(current: np.ndarray, source: str, step: float) -> tuple[np.ndarray, list[float]]:
    """(level index per sample, -1 between levels; the levels' mean currents) by clustering the sorted currents of
    the steady samples (those whose current STEADY_S before and after differs by less than LEVEL_GAP: a step's
    samples, however many the sampling rate gives, are not clustered)."""
    m = max(1, int(round(STEADY_S / step)))
    padded = np.r_[np.full(m, current[0]), current, np.full(m, current[-1])]
    steady = np.flatnonzero(np.abs(padded[2 * m:] - padded[:-2 * m]) < LEVEL_GAP)
    order = steady[np.argsort(current[steady], kind="stable")]
    ordered = current[order]
    cuts = np.flatnonzero(np.diff(ordered) > LEVEL_GAP) + 1
    level = np.full(current.size, -1)
    currents = []
    for group in np.split(np.arange(order.size), cuts):
        if group.size < LEVEL_SHARE * current.size:
            continue
        values = ordered[group]
        if values[-1] - values[0] > LEVEL_SPREAD:
            raise ParameterError(f"{source}: current_a varies continuously from {values[0]:.4g} A to {values[-1]:.4g} A; "
                                 f"allowed: segments at constant currents (within {LEVEL_SPREAD:g} A)")
        level[order[group]] = len(currents)
        currents.append(round(float(values.mean()), 3) + 0.0)  # to 1 mA (+ 0.0: no -0)
    return level, currents


def _runs(level: np.ndarray, j: int) -> list[np.ndarray]:
    """The sample indices of each uninterrupted stretch of level j (a segment of the records)."""
    chosen = np.flatnonzero(level == j)
    return np.split(chosen, np.flatnonzero(np.diff(chosen) > 1) + 1)


def _remanence_shown(level: np.ndarray, currents) -> bool:
    """True when some level follows one whose current is at least REMANENCE_STEP higher (the descending branch)."""
    runs = level[level >= 0]
    if runs.size == 0:
        return False
    starts = np.flatnonzero(np.diff(runs) != 0)
    return any(currents[runs[k]] - currents[runs[k + 1]] >= REMANENCE_STEP for k in starts)


def _centre(stroke: np.ndarray) -> tuple[float, float]:
    """The stroke's centre and amplitude [m] (from its 0.5 % and 99.5 % percentiles: noise does not widen them)."""
    top, bottom = np.percentile(stroke, 99.5), np.percentile(stroke, 0.5)
    return float(0.5 * (top + bottom)), float(0.5 * (top - bottom))


def _middle(stroke: np.ndarray) -> tuple[np.ndarray, float]:
    """Samples in the middle half of the stroke (|x - centre| < amplitude / 2) and the amplitude [m]."""
    centre, amplitude = _centre(stroke)
    return np.abs(stroke - centre) < 0.5 * amplitude, amplitude


def _buildup_fraction(stroke: np.ndarray, force: np.ndarray) -> tuple[float, float]:
    """(the median share of a half cycle's stroke after a reversal the force takes to cover half its swing to the
    next reversal, the stroke's amplitude [m]); 1 where the segment holds no whole half cycle.

    A yielded loop covers half its swing just after the reversal (Dahl: after F_y ln 2 / k_pre of stroke); a
    pre-yield, elastic loop only at the stroke's centre (a share of 0.5)."""
    centre, amplitude = _centre(stroke)
    crossings = np.flatnonzero(np.diff(np.sign(stroke - centre)) != 0)
    extremes = [a + int(np.argmax(np.abs(stroke[a:b] - centre))) for a, b in zip(crossings[:-1], crossings[1:])]
    shares = []
    for a, b in zip(extremes[:-1], extremes[1:]):
        swing = force[b] - force[a]
        if b - a < 4 or swing == 0:
            continue
        past = np.flatnonzero((force[a:b + 1] - force[a]) / swing >= 0.5)
        if past.size:
            shares.append(abs(stroke[a + past[0]] - stroke[a]) / max(abs(stroke[b] - stroke[a]), 1e-300))
    return (float(np.median(shares)) if shares else 1.0), amplitude


def bingham_levels(rig: RigRecords) -> list[dict]:
    """Returns the Bingham model of each level: current [A], yield F_c [N], viscous slope c_0 [N s/m], offset [N],
    from F = F_c sgn(xdot) + c_0 xdot + offset fitted in the middle half of the stroke (linear least squares)."""
    rows = []
    for j, c in enumerate(rig.level_currents):
        chosen = rig.level == j
        middle, _ = _middle(rig.stroke[chosen])
        v, f = rig.velocity[chosen][middle], rig.force[chosen][middle]
        design = np.column_stack([np.sign(v), v, np.ones_like(v)])
        (fc, c0, offset), *_ = np.linalg.lstsq(design, f, rcond=None)
        rows.append({"current_a": c, "yield_force_n": float(fc), "viscous_slope_n_s_m": float(c0),
                     "offset_n": float(offset)})
    return rows


def rig_parameters(parameters: MrDamperParameters) -> MrDamperParameters:
    """The damper as the rig drives it: the measured current is the coil current (no driver lag, no slew limit)."""
    return replace(parameters, driver_time_constant=0.0, driver_slew_rate=_NO_SLEW_LIMIT)


def rig_force(parameters: MrDamperParameters, rig: RigRecords) -> np.ndarray:
    """Returns the model's force [N] at every sample of the records, from a demagnetised damper at rest, driven by
    the measured current, stroke and stroke velocity (:func:`rig_parameters`)."""
    row = parameter_row(rig_parameters(parameters), rig.sample_step)
    state = np.zeros(len(STATE_COLUMNS) + len(parameters.remanence_widths))
    reset_state(row, state)
    out = np.empty(rig.time.size)
    mr_damper_history(row, state, rig.current, rig.stroke, rig.velocity, out)
    return out


def _nrmse(fitted: np.ndarray, measured: np.ndarray) -> float:
    spread = float(np.std(measured))
    return float(np.sqrt(np.mean((fitted - measured) ** 2)) / spread) if spread > 0 else math.nan


@dataclass(frozen=True)
class DamperCalibration:
    """The MR damper model fitted to a rig's records.

    Attributes:
      parameters: the fitted MrDamperParameters (the driver's and the current range the prototype's).
      estimates: {name: value} of the fitted parameters (remanence_widths as their mean width [A]).
      intervals: {name: [low, high]} 95 % intervals, None where the fit gives none (a bound reached, or a
        parameter the records do not determine).
      undetermined: {name: why} of the parameters the records do not determine (at a bound of the fit, or the
        remanence without a level reached from a higher current: the base damper's widths kept).
      bingham: the Bingham start values per level (:func:`bingham_levels`).
      rig: the records. fitted_force: the model's force at every sample [N].
      force_nrmse: over all samples; force_nrmse_by_current: {level current [A]: NRMSE}.
      evaluations: model runs of the fit.
    """

    parameters: MrDamperParameters
    estimates: dict
    intervals: dict
    undetermined: dict
    bingham: list
    rig: RigRecords = field(repr=False)
    fitted_force: np.ndarray = field(repr=False)
    force_nrmse: float
    force_nrmse_by_current: dict
    evaluations: int

    def to_frame(self):
        """The records and the fitted force as a pandas DataFrame (one row per sample)."""
        import pandas as pd

        r = self.rig
        levels = np.array([r.level_currents[j] if j >= 0 else np.nan for j in r.level])
        return pd.DataFrame({"time_s": r.time, "xd_m": r.stroke, "xd_velocity_m_s": r.velocity, "current_a": r.current,
                             "current_level_a": levels, "damper_force_n": r.force, "fitted_force_n": self.fitted_force})

    def plot(self):
        """Force against stroke velocity and against stroke, measured (solid) and fitted (dashed), a colour a level."""
        import matplotlib
        from matplotlib.figure import Figure

        from twin.outputs.plots import STYLE

        r = self.rig
        with matplotlib.rc_context(STYLE):
            fig = Figure(figsize=(9.0, 4.0))
            ax_v, ax_x = fig.subplots(1, 2, sharey=True)
            viridis = matplotlib.colormaps["viridis"]
            for j, current in enumerate(r.level_currents):
                color = viridis(j / max(1, len(r.level_currents) - 1))
                for run in _runs(r.level, j):
                    for ax, x in ((ax_v, r.velocity[run]), (ax_x, 1e3 * r.stroke[run])):
                        ax.plot(x, r.force[run], color=color, lw=0.8, alpha=0.6)
                        ax.plot(x, self.fitted_force[run], color=color, lw=1.0, ls="--")
                ax_v.plot([], [], color=color, label=f"{current:.3g} A, NRMSE "
                                                     f"{100 * self.force_nrmse_by_current[current]:.1f} %")
            ax_v.plot([], [], color="0.3", lw=0.8, label="measured")
            ax_v.plot([], [], color="0.3", lw=1.0, ls="--", label="fitted")
            ax_v.set_xlabel(r"stroke velocity $\dot x_d$ [m/s]")
            ax_v.set_ylabel("damper force [N]")
            ax_x.set_xlabel("stroke $x_d$ [mm]")
            ax_v.legend(title="coil current", loc="upper left", fontsize=7)
            fig.suptitle(f"MR damper model fitted to {Path(r.source).name}: force NRMSE {100 * self.force_nrmse:.1f} %")
            fig.tight_layout()
        return fig

    def summary(self) -> dict:
        """The JSON-ready summary: NRMSEs, fitted parameters with intervals, the Bingham start values."""
        p = self.parameters
        remanent = MrDamper(p).yield_force_of(float(np.mean(p.remanence_widths)))
        return {
            "records": self.rig.source, "samples": int(self.rig.time.size), "sample_step_s": self.rig.sample_step,
            "current_levels_a": list(self.rig.level_currents), "remanence_shown": self.rig.remanence_shown,
            "force_nrmse": self.force_nrmse,
            "force_nrmse_by_current": {f"{c:.6g}": v for c, v in self.force_nrmse_by_current.items()},
            "parameters": {_SUMMARY_NAMES.get(name, name): {
                "value": self.estimates[name], "interval_95": self.intervals[name],
                **({"not_determined": self.undetermined[name]} if name in self.undetermined else {})} for name in _FREE},
            "remanence_widths_a": list(p.remanence_widths),
            "residual_force_n": {"field_free_yield_force": p.field_free_yield_force,
                                 "zero_current_yield_after_maximum_current": remanent},
            "damper": p.as_dict(),
            "bingham_start_values": self.bingham, "evaluations": self.evaluations,
        }


def _start_values(bingham: list, base: MrDamperParameters, rig: RigRecords) -> dict:
    """Start values: the Bingham yields' tanh curve (step 3 without remanence), their median viscous slope, and the
    pre-yield stiffness of Dahl's build-up at the highest level: half the force's swing after a reversal over
    F_y ln 2 / k_pre of stroke (:func:`_buildup_fraction`)."""
    currents = np.array([abs(row["current_a"]) for row in bingham])
    yields = np.array([max(row["yield_force_n"], 1e-3) for row in bingham])
    top = base.maximum_current

    def curve(x):
        fy0, span, msat = x
        return fy0 + span * np.tanh(currents / msat) / math.tanh(top / msat) - yields

    low = float(yields[np.argmin(currents)])
    start = [low, max(yields.max() - low, 1e-3), base.saturation_current]
    fit = least_squares(curve, start, bounds=([1e-3, 0.0, 0.05], [np.inf, np.inf, 20.0]))
    fy0, span, msat = fit.x
    slopes = [row["viscous_slope_n_s_m"] for row in bingham]
    top_level = len(rig.level_currents) - 1
    buildups = []
    for run in _runs(rig.level, top_level):
        share, amplitude = _buildup_fraction(rig.stroke[run], rig.force[run])
        buildups.append(max(share, 1e-3) * 2 * amplitude)
    yield_top = max(bingham[top_level]["yield_force_n"], 1e-3)
    return {"field_free_yield_force": float(fy0), "span": float(span), "saturation_current": float(msat),
            "viscous_damping": max(float(np.median(slopes)), 0.0),
            "preyield_stiffness": float(yield_top * math.log(2) / min(buildups))}


def _parameters_of(x, base: MrDamperParameters) -> MrDamperParameters:
    """The damper of the fit's vector x (all seven entries, in the order of the comment at _ROLLOFF)."""
    fy0, span, log_msat, visc, log_k, rolloff, mean_width = x
    return replace(base, field_free_yield_force=float(fy0), maximum_yield_force=float(fy0 + span),
                   saturation_current=float(math.exp(log_msat)), viscous_damping=float(visc),
                   preyield_stiffness=float(math.exp(log_k)), rolloff_velocity=float(rolloff),
                   remanence_widths=tuple(float(mean_width * s) for s in WIDTH_SHAPE))


def _least_squares(rig: RigRecords, base: MrDamperParameters, x0, lower, upper, varied):
    """(scipy's result, the whole vector at the optimum): the entries ``varied`` (a mask) fitted from x0 within the
    bounds, the others held at x0's values."""
    held = np.array(x0, dtype=float)

    def whole(free):
        x = held.copy()
        x[varied] = free
        return x

    def residuals(free):
        return rig_force(_parameters_of(whole(free), base), rig) - rig.force

    low, high = lower[varied], upper[varied]
    fit = least_squares(residuals, np.clip(held[varied], low + 1e-9, high - 1e-9), bounds=(low, high),
                        x_scale="jac", method="trf")
    return fit, whole(fit.x)


def calibrate_damper(records, base: MrDamperParameters | None = None) -> DamperCalibration:
    """Fits the MR damper model to a rig's records (module docstring: the method).

    Args:
      records: twin.plant.measured_data.Records (read_records of the CSV) or RigRecords.
      base: the damper whose driver and current range the result keeps (default the prototype's).

    Returns:
      DamperCalibration.

    Raises:
      ParameterError: records the fit cannot use (:func:`rig_records`).
    """
    base = base or MrDamperParameters()
    rig = records if isinstance(records, RigRecords) else rig_records(records, base)
    bingham = bingham_levels(rig)
    start = _start_values(bingham, base, rig)
    span_top = 100.0 * max(start["field_free_yield_force"] + start["span"], 1.0)
    x0 = np.array([start["field_free_yield_force"], start["span"], math.log(start["saturation_current"]),
                   start["viscous_damping"], math.log(start["preyield_stiffness"]), ROLLOFF_START,
                   float(np.mean(base.remanence_widths))])
    lower = np.array([1e-3, 0.0, math.log(0.05), 0.0, math.log(1e2), 0.0, 0.0])
    upper = np.array([span_top, span_top, math.log(20.0), 1e4, math.log(1e9), ROLLOFF_TOP,
                      0.5 * base.maximum_current / max(WIDTH_SHAPE)])
    varied = np.ones(x0.size, bool)
    varied[_WIDTH] = rig.remanence_shown  # else the base damper's mean width held
    fit, x = _least_squares(rig, base, x0, lower, upper, varied)
    evaluations = int(fit.nfev)
    estimates, intervals, undetermined = _intervals(fit, varied, _parameters_of(x, base), rig.time.size)
    rolloff, interval = estimates["rolloff_velocity"], intervals["rolloff_velocity"]
    no_rolloff = interval is None or interval[0] <= 0.0
    if no_rolloff:  # the rate-independent Dahl force (v_r = 0) fits as well: refitted without the dashpot
        why = (f"the free fit's {rolloff:.3g} m/s, 95 % interval {interval[0]:.3g} to {interval[1]:.3g} m/s, "
               "includes 0" if interval is not None else f"the free fit's {rolloff:.3g} m/s is at its bound 0")
        x[_ROLLOFF] = 0.0
        varied[_ROLLOFF] = False
        fit, x = _least_squares(rig, base, x, lower, upper, varied)
        evaluations += int(fit.nfev)
        estimates, intervals, undetermined = _intervals(fit, varied, _parameters_of(x, base), rig.time.size)
        undetermined["rolloff_velocity"] = (f"the records show no roll-off of the force at low velocity ({why}): "
                                            "0, the rate-independent Dahl force")
    parameters = _parameters_of(x, base)
    fitted = rig_force(parameters, rig)
    if not rig.remanence_shown:
        undetermined["remanence_widths"] = ("no level is reached from a higher current (no 0 A segment after a "
                                            "high current): the prototype's widths are kept")
    by_current = {c: _nrmse(fitted[rig.level == j], rig.force[rig.level == j]) for j, c in enumerate(rig.level_currents)}
    return DamperCalibration(parameters, estimates, intervals, undetermined, bingham, rig, fitted,
                             _nrmse(fitted, rig.force), by_current, evaluations)


def _intervals(fit, varied: np.ndarray, parameters: MrDamperParameters, samples: int):
    """(estimates, 95 % intervals, undetermined) of the physical parameters from the fit's Jacobian (the delta
    method through F_ymax = F_y0 + span and the logarithms of m_sat and k_pre); a parameter held (not ``varied``)
    gets no interval, one at a bound of the fit neither (undetermined)."""
    p = parameters
    estimates = {"field_free_yield_force": p.field_free_yield_force, "maximum_yield_force": p.maximum_yield_force,
                 "saturation_current": p.saturation_current, "viscous_damping": p.viscous_damping,
                 "preyield_stiffness": p.preyield_stiffness, "rolloff_velocity": p.rolloff_velocity,
                 "remanence_widths": float(np.mean(p.remanence_widths))}
    count = varied.size
    # d(physical)/d(the fit's vector) for the parameters in _FREE's order
    gradient = np.eye(len(_FREE), count)
    gradient[1, 0] = 1.0
    gradient[2, 2] = p.saturation_current
    gradient[4, 4] = p.preyield_stiffness
    free = np.zeros(count, bool)
    free[np.flatnonzero(varied)[fit.active_mask == 0]] = True
    intervals = {name: None for name in _FREE}
    undetermined = {}
    jac = fit.jac[:, fit.active_mask == 0]
    dof = samples - int(free.sum())
    if dof > 0 and jac.size:
        s2 = 2.0 * fit.cost / dof
        try:
            covariance_free = s2 * np.linalg.inv(jac.T @ jac)
        except np.linalg.LinAlgError:
            covariance_free = None
        if covariance_free is not None and np.all(np.isfinite(covariance_free)):
            covariance = np.zeros((count, count))
            covariance[np.ix_(free, free)] = covariance_free
            for k, name in enumerate(_FREE):
                uses = gradient[k] != 0
                if not np.all(varied[uses]):
                    continue
                if not np.all(free[uses]):
                    undetermined[name] = "at a bound of the fit"
                    continue
                sigma = math.sqrt(max(float(gradient[k] @ covariance @ gradient[k]), 0.0))
                value = estimates[name]
                if name in ("saturation_current", "preyield_stiffness"):  # log-normal: exp(log value +- 1.96 sigma)
                    relative = sigma / value
                    intervals[name] = [value * math.exp(-_Z95 * relative), value * math.exp(_Z95 * relative)]
                else:
                    intervals[name] = [value - _Z95 * sigma, value + _Z95 * sigma]
    return estimates, intervals, undetermined


def write_calibration(calibration: DamperCalibration, out: Path) -> dict:
    """Writes DIR/damper.toml, DIR/summary.json and DIR/calibration.png atomically; returns the summary."""
    summary = calibration.summary()
    with atomic_directory(Path(out), "calibrate-damper") as staging:
        comments = {name: (f"95 % interval {interval[0]:.6g} to {interval[1]:.6g}" if interval is not None
                           else "no interval") for name, interval in calibration.intervals.items()}
        if calibration.intervals["remanence_widths"] is not None:
            low, high = calibration.intervals["remanence_widths"]
            comments["remanence_widths"] = (f"mean width {calibration.estimates['remanence_widths']:.6g} A, 95 % "
                                            f"interval {low:.6g} to {high:.6g}; the proportions 1 : 2 : 3 kept")
        comments |= {name: f"not determined: {why}" for name, why in calibration.undetermined.items()}
        for name in ("maximum_current", "minimum_current", "driver_time_constant", "driver_slew_rate"):
            comments[name] = "not in the rig's records: the prototype's"
        header = (f"MR damper parameters fitted by `twin calibrate damper` to {Path(calibration.rig.source).name}: "
                  f"force NRMSE {100 * calibration.force_nrmse:.2f} %.\n"
                  "`twin frf --damper mr --damper-file FILE` and a scenario's [damper] file = \"FILE\" take it "
                  "(docs/calibrate_damper.md).")
        (staging / "damper.toml").write_text(damper_toml(calibration.parameters, comments, header))
        from twin.outputs.plots import save_figure

        save_figure(calibration.plot(), staging / "calibration.png")
        summary["files"] = ["damper.toml", "summary.json", "calibration.png"]
        write_json(staging / "summary.json", summary)
    return summary


def calibrate_damper_command(args) -> int:
    """``twin calibrate damper FILE.csv --out DIR``: prints the NRMSEs and the fitted parameters."""
    out = Path(args.out)
    check_output_folder(out, "calibrate-damper")  # before reading and fitting
    records = read_records(args.records, required=RECORD_COLUMNS, what="damper test rig records")
    started = time.perf_counter()
    calibration = calibrate_damper(records)
    summary = write_calibration(calibration, out)
    by_current = ", ".join(f"{float(c):g} A {100 * v:.1f} %" for c, v in summary["force_nrmse_by_current"].items())
    print(f"twin calibrate damper: {len(calibration.rig.level_currents)} current levels, force NRMSE "
          f"{100 * calibration.force_nrmse:.2f} % ({by_current}); {time.perf_counter() - started:.1f} s")
    for name in _FREE:  # remanence_widths: their mean width
        entry = summary["parameters"][_SUMMARY_NAMES.get(name, name)]
        interval = entry["interval_95"]
        text = (f"95 % [{interval[0]:.5g}, {interval[1]:.5g}]" if interval is not None
                else f"not determined: {entry.get('not_determined', 'no interval')}")
        label = "remanence_widths (their mean)" if name == "remanence_widths" else name
        print(f"  {label} = {entry['value']:.5g}  {text}")
    print(f"wrote {out / 'damper.toml'}, summary.json, calibration.png")
    return 0
