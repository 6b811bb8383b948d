"""The experiments of the paper (section 5, figures 14-19) on the twin with the real MR damper chain.

The chain (``--damper mr``): a force law (passive viscous emulation '1.0 c2', C1, C2 or C3) ->
:class:`controllers.force_tracking.ForceTrackingController` (inverse Bingham feed-forward, load-cell
feedback, demagnetising pulses) -> current -> :class:`twin.plant.mr_damper.MrDamper` -> force on the MuJoCo
twin; the controller sees the sensors of :mod:`twin.plant.sensors` (LVDT, load cell), and the FRF is the
experiments' eq. (28) from the laser (x1) and the shaking mass's accelerometer:

    (28)  X1/X1static = rms(x1) k1 / (rms(xw'') ms),  rms over the 5 s steady-state window.

``twin experiment --out DIR`` runs figures 14, 17, 18 (FRFs), 15, 16, 19 (force tracking), a transient
with stepped frequency and amplitude, and the ideal damper (8) on the same cases.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from controllers import registry
from controllers.closed_forms import loop_equivalent_damping, loop_equivalent_stiffness
from controllers.force_tracking import tracking_errors
from twin.engine.factory import make_plant
from twin.engine.jobs import FrfJob, available_workers, run_frf
from twin.engine.measured import TRACKING_RESIDUAL_FORCE, bingham_model
from twin.engine.stepped_sine import CSV_COLUMNS, SteadyStateCriterion
from twin.outputs.files import atomic_directory, check_output_folder, package_versions, write_csv, write_json
from twin.plant.mr_damper import MrDamperParameters
from twin.plant.law_names import C1, C2, PASSIVE, PASSIVE_EMULATED
from twin.plant.parameters import (DEFAULT_FORCE_AMPLITUDE, ParameterError, check_workers, is_classical_tmd,
                                   require_finite)
from twin.plant.sensors import SensorParameters
from twin.outputs.plots import experiment_frfs_figure, force_tracking_cases_figure, save_figure, transient_figure
from types import SimpleNamespace
from twin.engine.batch import RecordTask, run_batch

__all__ = ["ExperimentRun", "curve_jobs", "tracking_case", "transient_run", "force_study", "run_experiment",
           "experiment_command"]

# ------------------------------------------------------------------------------------------------
# twin experiment: figures 14-19, the transient, ideal against real damper
# ------------------------------------------------------------------------------------------------

#: Improvements over the passive TMD at 1.0 c2 measured in the paper (section 5.3.1 and 5.4), at
#: damping gain 0.7: nominal bridge "19-41 %" for C1 and C2; lighter 42 % (C1) and 52 % (C2); heavier
#: 40 % (C1) and 50 % (C2).
PAPER_IMPROVEMENTS = {"nominal": {C1: (0.19, 0.41), C2: (0.19, 0.41)},
                      "lighter": {C1: (0.42, 0.42), C2: (0.52, 0.52)},
                      "heavier": {C1: (0.40, 0.40), C2: (0.50, 0.50)}}
#: Tolerance (percentage points) for a single measured improvement; stated, not fitted.
IMPROVEMENT_TOLERANCE = 0.10
#: Force tracking cases of figures 15, 16 and 19: (figure, bridge, frequency [Hz], laws).
TRACKING_CASES = (("fig15", "nominal", 2.92, (C1, C2)), ("fig16", "nominal", 3.28, (C1, C2)),
                  ("fig19", "lighter", 3.56, (C1, C2, PASSIVE)),
                  ("fig19", "heavier", 2.70, (C1, C2, PASSIVE)))
BRIDGES = ("nominal", "lighter", "heavier")
LAWS = ((PASSIVE, 1.0), (C1, 1.0), (C2, 1.0), (C1, 0.7), (C2, 0.7))
DAMPERS = ("mr", "ideal")
#: Residual force the laws C1/C2 assume (and the ideal damper has): the prototype's 2 N (docs/model.md §1).
LAW_RESIDUAL_FORCE = 2.0
#: Fw of each bridge relative to the nominal bridge's. The paper gives no Fw. The nominal 230 N follows
#: the criterion of twin.plant.parameters.DEFAULT_FORCE_AMPLITUDE (the largest force C2 at gain 0.7 asks of
#: the ideal damper over the sweep is near the 40 N the real one can give). At 230 N the detuned bridges
#: ask far more: 86 N (lighter) and 105 N (heavier), with strokes of 26-31 mm beyond the LVDT's +-25 mm
#: (twin experiment --quick --uniform-force, 2026-12-13), so the tests there cannot have run at that
#: force. The same 40 N criterion gives 230 x 40/86 = 107 N and 230 x 40/105 = 88 N: scales 0.46, 0.38.
FORCE_SCALES = {"nominal": 1.0, "lighter": 0.46, "heavier": 0.38}


@dataclass(frozen=True)
class ExperimentRun:
    """Settings of ``twin experiment``.

    Attributes:
      quick: coarse grid (0.1 Hz) and short dwells (5-10 s per point, passive up to 30 s) for a first look.
      force_amplitude: Fw [N] (the paper does not give it; twin.plant.parameters.DEFAULT_FORCE_AMPLITUDE).
      df: grid step [Hz]; default 0.1 (quick) or 0.02 (full).
      workers: processes (curves run in parallel).
      seed: the sensors' noise seed.
      uniform_force: use ``force_amplitude`` on every bridge instead of scaling it by FORCE_SCALES.
      frequency_source: the FRF curves' frequency for the laws: 'zero_crossings' (the experiments'
        estimator) or 'known'; default 'known' with ``quick`` (the 5 s filter makes a point settle
        three to four times slower), else 'zero_crossings'. Force tracking cases and the transient
        always use the zero crossings.
    """

    quick: bool = False
    force_amplitude: float = DEFAULT_FORCE_AMPLITUDE
    df: float | None = None
    workers: int = 1
    seed: int = 0
    uniform_force: bool = False
    frequency_source: str | None = None

    def __post_init__(self):
        require_finite("force_amplitude", self.force_amplitude, "N", minimum=0, maximum=2e3)
        if self.df is not None:
            require_finite("df", self.df, "Hz", minimum=0, maximum=0.5)
        check_workers(self.workers)
        if isinstance(self.seed, bool) or int(self.seed) != self.seed or self.seed < 0:
            raise ParameterError(f"seed = {self.seed!r} is out of range; allowed: integer >= 0")
        if self.frequency_source not in (None, "zero_crossings", "known"):
            raise ParameterError(f"frequency_source = {self.frequency_source!r} is unknown; allowed: "
                                 "zero_crossings, known")

    @property
    def curve_frequency_source(self) -> str:
        """Returns the FRF curves' frequency source (see the class docstring)."""
        return self.frequency_source or ("known" if self.quick else "zero_crossings")

    def force_for(self, bridge: str) -> float:
        """Returns Fw [N] on the bridge (``force_amplitude`` scaled by FORCE_SCALES unless uniform)."""
        return self.force_amplitude * (1.0 if self.uniform_force else FORCE_SCALES[bridge])

    @property
    def grid_step(self) -> float:
        """Returns the FRF grid step [Hz]."""
        return self.df if self.df is not None else (0.1 if self.quick else 0.02)

    def criterion_for(self, law: str):
        """Returns the steady-state criterion of a curve. Quick: 5-10 s per point for C1/C2, and up to
        30 s for the passive TMD, whose sharp peak on a detuned bridge (lightly damped) is still growing
        after 10 s; full: up to 60 s (semi-active, which also take a stationary modulated amplitude as
        steady, twin.engine.stepped_sine.block_verdict) and 300 s (passive), as ``twin frf``'s defaults (twin.engine.jobs.FrfJob)."""
        passive = registry.get(law).family == "passive"
        if self.quick:
            return SteadyStateCriterion(min_dwell=5.0, max_dwell=30.0 if passive else 10.0)
        if passive:
            return SteadyStateCriterion(max_dwell=300.0)
        return SteadyStateCriterion(max_dwell=60.0, stationary_blocks=5)

    @property
    def settle_time(self) -> float:
        """Returns the time [s] a force tracking case runs from rest before its record (4 x 5 s filter)."""
        return 25.0 if self.quick else 40.0


def curve_key(bridge: str, damper: str, law: str, beta: float) -> str:
    """Returns the key of one FRF curve, e.g. 'nominal mr C2 beta=0.7'."""
    return f"{bridge} {damper} {law} beta={beta:g}"


def curve_jobs(run: ExperimentRun) -> dict:
    """Returns every FRF job: 3 bridges x (real, ideal damper) x (passive 1.0 c2, C1 and C2 at 1 and 0.7).

    The laws estimate the frequency from the zero crossings of x_d, as in the experiments. The real
    damper's passive reference emulates 1.0 c2 through force tracking; the ideal damper's emulates it
    too ('passive_emulated': c2 xdot_d asked for at every tick, without residual force), so that the two
    compare the damper, not a continuous oil damper against a held force; C1/C2 assume (and the ideal
    damper has) F0 = 2 N. The full run refines each curve's highest maximum (the real damper's by eq. 28, as
    its grid points), the quick run none (as twin.studies.paper).
    """
    jobs = {}
    for bridge in BRIDGES:
        for damper in DAMPERS:
            for law, beta in LAWS:
                f0 = 0.0 if is_classical_tmd(law, damper) else LAW_RESIDUAL_FORCE
                jobs[curve_key(bridge, damper, law, beta)] = FrfJob(
                    bridge=bridge, controller=_controller(law, damper), damping_gain=beta, force_amplitude=run.force_for(bridge),
                    residual_force=f0, damper=damper, frequency_source=run.curve_frequency_source, df=run.grid_step,
                    workers=1, refined_peaks=0 if run.quick else 1, criterion=run.criterion_for(law),
                    design_bridge="nominal")
    return jobs


def _controller(law: str, damper: str) -> str:
    """The FrfJob controller of an experiment's law: the passive TMD is the damper's emulation of 1.0 c2 with
    either damper (with the real one 'passive' is that emulation already)."""
    return PASSIVE_EMULATED if is_classical_tmd(law, damper) else law


def _curve(job):
    start = time.perf_counter()
    return run_frf(job), time.perf_counter() - start


def _batch_experiment(jobs: dict, study_jobs: dict, run: ExperimentRun):
    """Every FRF curve (``jobs``), the Fw study's curves ({bridge: {(scale, law): job}}), the force tracking
    cases and the transients in one run of the batch engine (twin.engine.batch) on ``run.workers`` threads, the
    tracking cases and transients as RecordTasks (the same records as :func:`tracking_case` and
    :func:`transient_run` on TwinPlant). Returns ({key: (FrfResult, wall)}, {bridge: {(scale, law):
    FrfResult}}, the tracking cases, the transients); a curve's wall time is not its own there (the curves
    share the batch): NaN."""
    study_list = [(bridge, key, job) for bridge, group in study_jobs.items() for key, job in group.items()]
    every = list(jobs.values()) + [job for _, _, job in study_list]
    cases = []
    for figure, bridge, frequency, laws in TRACKING_CASES:
        for law in laws:
            tasks = {}
            for damper in DAMPERS:
                job = _tracking_job(bridge, law, run, damper)
                tasks[damper] = RecordTask(job, tracking_runs(job, frequency, run))
            cases.append((figure, bridge, frequency, law, tasks))
    transient_tasks = {}
    for law in (C1, C2):
        job = _tracking_job("nominal", law, run, "mr")
        transient_tasks[law] = RecordTask(job, transient_runs(job))
    records = [task for *_, tasks in cases for task in tasks.values()] + list(transient_tasks.values())
    results = run_batch(every, records, nthread=run.workers, progress=False)
    curves = {key: (result, math.nan) for key, result in zip(jobs, results)}
    studies = {}
    for (bridge, key, _), result in zip(study_list, results[len(jobs):]):
        studies.setdefault(bridge, {})[key] = result
    tracking = []
    for figure, bridge, frequency, law, tasks in cases:
        out = {"figure": figure, "bridge": bridge, "frequency_hz": frequency, "law": law}
        for damper, task in tasks.items():
            window = task.outcome[-1]
            _tracking_numbers(out, damper, frequency, SimpleNamespace(**window), window["law"])
        tracking.append(out)
    transients = {}
    for law, task in transient_tasks.items():
        transients[law] = _transient_summary(law, task.job, [(SimpleNamespace(**w), getattr(w["law"], "estimated_frequency", math.nan))
                                                             for w in task.outcome])
    return curves, studies, tracking, transients


def _tracking_job(bridge: str, law: str, run: ExperimentRun, damper: str):
    beta = 1.0 if law == PASSIVE else 0.7
    f0 = 0.0 if is_classical_tmd(law, damper) else LAW_RESIDUAL_FORCE
    return FrfJob(bridge=bridge, controller=_controller(law, damper), damping_gain=beta, force_amplitude=run.force_for(bridge),
                  residual_force=f0, damper=damper, frequency_source="zero_crossings", workers=1, refined_peaks=0,
                  design_bridge="nominal")


def tracking_case(bridge: str, frequency: float, law: str, run: ExperimentRun) -> dict:
    """Runs one force tracking case of figures 15, 16, 19 from rest and returns its record and numbers.

    The real chain runs ``settle_time`` at the frequency, then 2 s are recorded: time, x_d, f_des,
    f_clip, f_act (true and load cell), current command and coil current. Numbers: the tracking errors
    (rms, FTE(a), FTE(b); against f_clip and against the ideal damper (8) with F0 = 2 N), the equivalent
    stiffness (17) of the actual and of the desired loop, and the same case with the ideal damper.
    """
    out = {"bridge": bridge, "frequency_hz": frequency, "law": law}
    for damper in DAMPERS:
        job = _tracking_job(bridge, law, run, damper)
        plant = make_plant(job)
        plant.reset()
        rec = [plant.run(f, fw, duration) for f, fw, duration, _ in tracking_runs(job, frequency, run)][-1]
        _tracking_numbers(out, damper, frequency, rec, plant.controller)
    return out


def tracking_runs(job, frequency: float, run: ExperimentRun) -> list:
    """The runs of a force tracking case, (frequency [Hz], Fw [N], duration [s], recorded): ``settle_time``
    from rest, then the recorded whole cycles (about 2 s)."""
    cycles = max(2, round(2.0 * frequency))
    return [(frequency, job.force_amplitude, run.settle_time, False), (frequency, job.force_amplitude, cycles / frequency, True)]


def _tracking_numbers(out: dict, damper: str, frequency: float, rec, law_state) -> None:
    """Puts a force tracking case's numbers for ``damper`` (and, for the real one, its record) into ``out``;
    ``rec`` has the record's signals as attributes (a MeasuredRecord, or a batch record), ``law_state`` the
    force law's state at its end."""
    omega = 2 * math.pi * frequency
    stroke, force = rec.stroke, rec.damper_force
    numbers = {
        "stroke_amplitude_m": float(np.max(np.abs(stroke))),
        "deck_amplitude_m": float(math.sqrt(2 * np.mean(rec.deck_displacement**2))),
        "peak_force_n": float(np.max(np.abs(force))),
        "desired_stiffness_n_per_m": float(getattr(law_state, "desired_stiffness", math.nan)),
        "applied_stiffness_n_per_m": float(getattr(law_state, "applied_stiffness", math.nan)),
        "equivalent_stiffness_n_per_m": loop_equivalent_stiffness(stroke, force),
        "equivalent_damping_n_s_per_m": loop_equivalent_damping(stroke, force, omega),
    }
    if damper == "mr":
        numbers["desired_loop_equivalent_stiffness_n_per_m"] = loop_equivalent_stiffness(stroke, rec.clipped_force)
        numbers["errors_vs_clipped"] = tracking_errors(rec.clipped_force, force, rec.stroke_velocity)
        numbers["errors_vs_ideal_damper"] = tracking_errors(rec.clipped_force, force, rec.stroke_velocity,
                                                           TRACKING_RESIDUAL_FORCE)
        numbers["current_range_a"] = [float(rec.coil_current.min()), float(rec.coil_current.max())]
        out["record"] = {"time": rec.time - rec.time[0], "stroke": stroke, "desired_force": rec.desired_force,
                         "clipped_force": rec.clipped_force, "damper_force": force,
                         "measured_damper_force": rec.measured_damper_force,
                         "current_command": rec.current_command, "coil_current": rec.coil_current}
    out[damper] = numbers


#: The transient: (frequency [Hz], Fw scale, duration [s]) steps, as when the stepped-sine tests move on.
#: The scales keep the stroke inside the LVDT's +-25 mm (at 3.2 Hz, 230 N already gives about 22 mm).
TRANSIENT_STEPS = ((2.90, 1.0, 20.0), (3.00, 0.8, 15.0), (3.10, 0.6, 15.0), (3.20, 1.0, 15.0), (3.40, 1.2, 15.0),
                   (3.05, 0.8, 20.0))


def transient_run(law: str, run: ExperimentRun) -> dict:
    """Nominal bridge, damping gain 0.7, real chain: the excitation steps in frequency and amplitude
    (TRANSIENT_STEPS, from rest). Returns the signals (decimated to 100 Hz) and, per step, the deck
    amplitude over the last and the second-to-last 2 s: a growing oscillation shows as a ratio > 1."""
    job = _tracking_job("nominal", law, run, "mr")
    plant = make_plant(job)
    plant.reset()
    records = []
    for frequency, fw, duration, _ in transient_runs(job):
        records.append((plant.run(frequency, fw, duration),
                        getattr(plant.controller, "estimated_frequency", math.nan)))
    return _transient_summary(law, job, records)


def transient_runs(job) -> list:
    """The transient's runs, (frequency [Hz], Fw [N], 2 s, recorded), TRANSIENT_STEPS cut into 2 s records."""
    return [(frequency, scale * job.force_amplitude, 2.0, True) for frequency, scale, duration in TRANSIENT_STEPS
            for _ in range(int(duration / 2.0))]


def _transient_summary(law: str, job, records) -> dict:
    """:func:`transient_run`'s result from the records of :func:`transient_runs`, each with the force law's
    estimated omega [rad/s] at its end."""
    signals = {k: [] for k in ("time", "deck_displacement", "stroke", "excitation_hz", "estimated_hz", "coil_current")}
    steps = []
    runs = iter(records)
    for frequency, scale, duration in TRANSIENT_STEPS:
        amplitudes = []
        for _ in range(int(duration / 2.0)):
            rec, omega = next(runs)
            amplitudes.append(float(math.sqrt(2 * np.mean(rec.deck_displacement**2))))
            for name, values in (("time", rec.time), ("deck_displacement", rec.deck_displacement),
                                 ("stroke", rec.stroke), ("coil_current", rec.coil_current)):
                signals[name].extend(values[::10].tolist())
            estimated = omega / (2 * math.pi)
            signals["excitation_hz"].extend([frequency] * len(rec.time[::10]))
            signals["estimated_hz"].extend([estimated] * len(rec.time[::10]))
        steps.append({"frequency_hz": frequency, "force_amplitude_n": scale * job.force_amplitude,
                      "deck_amplitudes_m": amplitudes, "growth_last_block": amplitudes[-1] / amplitudes[-2],
                      "max_stroke_m": float(np.max(np.abs(rec.stroke)))})
    return {"law": law, "steps": steps, "signals": {k: np.asarray(v) for k, v in signals.items()},
            "stable": all(s["growth_last_block"] < 1.1 for s in steps),
            "max_stroke_m": float(max(abs(x) for x in signals["stroke"]))}


def _improvement(curve, reference) -> float:
    """1 - max(curve) / max(reference), the maxima refined where the curves were (FrfResult.maximum)."""
    return 1.0 - curve.maximum.amplitude_ratio / reference.maximum.amplitude_ratio


def summarize(run: ExperimentRun, jobs: dict, curves: dict, tracking: list, transients: dict, wall: float) -> dict:
    """Returns the summary: curve maxima, improvements (real and ideal damper) against the paper's
    measured ones, the claims, the force tracking numbers and the transient's stability."""
    table = {}
    for key, (result, seconds) in curves.items():
        maximum = result.maximum  # the refined maximum where there is one (the full run), else the grid's
        table[key] = {"max_amplitude_ratio": float(maximum.amplitude_ratio),
                      "frequency_at_max_hz": float(maximum.frequency_hz),
                      "max_refined": any(maximum is peak for peak in result.peaks),
                      "max_steady": bool(maximum.steady),
                      "max_damper_force_n": float(result.column("damper_force_peak_n").max()),
                      "max_stroke_amplitude_m": float(result.column("stroke_amplitude_m").max()),
                      "steady_points": int(sum(p.steady for p in result.points)), "points": len(result.points),
                      "wall_time_s": seconds}
    improvements = {}
    for bridge in BRIDGES:
        for damper in DAMPERS:
            passive = curves[curve_key(bridge, damper, PASSIVE, 1.0)][0]
            for law, beta in LAWS[1:]:
                improvements[curve_key(bridge, damper, law, beta)] = _improvement(
                    curves[curve_key(bridge, damper, law, beta)][0], passive)
    claims = []

    def claim(text, twin_text, holds, evidence):
        claims.append({"claim": text, "twin": twin_text, "holds": bool(holds), "evidence": evidence})

    for bridge in BRIDGES:
        for law in (C1, C2):
            low, high = PAPER_IMPROVEMENTS[bridge][law]
            real = improvements[curve_key(bridge, "mr", law, 0.7)]
            ideal = improvements[curve_key(bridge, "ideal", law, 0.7)]
            paper = f"{100 * low:.0f}-{100 * high:.0f} %" if low != high else f"{100 * low:.0f} %"
            claim(f"{bridge}: {law} at beta = 0.7 improves on the passive TMD 1.0 c2 by {paper} (measured)",
                  f"real damper {100 * real:.1f} % (ideal damper {100 * ideal:.1f} %)",
                  low - IMPROVEMENT_TOLERANCE <= real <= high + IMPROVEMENT_TOLERANCE,
                  f"1 - max(C)/max(passive), both by eq. (28) with the real damper; holds within "
                  f"{100 * IMPROVEMENT_TOLERANCE:.0f} points of the paper")
        c1, c2 = (improvements[curve_key(bridge, "mr", law, 0.7)] for law in (C1, C2))
        ratio = (curves[curve_key(bridge, "mr", C2, 0.7)][0].column("amplitude_ratio")
                 / curves[curve_key(bridge, "mr", C1, 0.7)][0].column("amplitude_ratio") - 1)
        ideal_ratio = (curves[curve_key(bridge, "ideal", C2, 0.7)][0].column("amplitude_ratio")
                       / curves[curve_key(bridge, "ideal", C1, 0.7)][0].column("amplitude_ratio") - 1)
        claim(f"{bridge}: C2 beats C1 at beta = 0.7",
              f"improvement C2 {100 * c2:.1f} % vs C1 {100 * c1:.1f} %; C2/C1 - 1 over the grid: mean "
              f"{100 * np.mean(ratio):+.1f} %, C2 < C1 at {100 * np.mean(ratio < 0):.0f} % of the points "
              f"(ideal damper: mean {100 * np.mean(ideal_ratio):+.1f} %)",
              c2 >= c1 - 0.005 and np.mean(ratio) < 0,
              "real damper: C2's maximum not above C1's (0.5 point margin) and C2 below C1 on average")
        b1, b2 = (improvements[curve_key(bridge, "mr", law, 1.0)] for law in (C1, C2))
        if bridge == "nominal":  # docs/model.md §7: at beta = 1 both about equal and better than the passive TMD
            claim(f"{bridge}: at beta = 1 C1 and C2 about equal and better than the passive TMD",
                  f"C1 {100 * b1:.1f} %, C2 {100 * b2:.1f} %", abs(b1 - b2) < 0.05 and min(b1, b2) > 0,
                  "improvements over the passive TMD, real damper; 'about equal': within 5 points")
        else:  # paper 5.4: "C2 outperforms C1 by more when the MR-STMD is operated at reduced damping"
            claim(f"{bridge}: C2's lead over C1 is larger at beta = 0.7 than at beta = 1",
                  f"C2 - C1: {100 * (c2 - c1):+.1f} points at 0.7, {100 * (b2 - b1):+.1f} points at 1",
                  c2 - c1 > b2 - b1, "improvements over the passive TMD, real damper")
    for law, result in transients.items():
        worst = max(s["growth_last_block"] for s in result["steps"])
        claim(f"transient (stepped frequency and amplitude): {law} stays stable", f"largest growth of the deck "
              f"amplitude over the last 2 s of a step: {100 * (worst - 1):+.1f} %; largest stroke "
              f"{1e3 * result['max_stroke_m']:.1f} mm", result["stable"],
              "no block-to-block growth above 10 % at the end of any step (the LVDT reads +-25 mm)")
    cases = []
    for case in tracking:
        row = {k: v for k, v in case.items() if k != "record"}
        cases.append(row)
    return {
        "run": {"quick": run.quick, "force_amplitude_n": run.force_amplitude, "df_hz": run.grid_step,
                "force_amplitude_per_bridge_n": {b: run.force_for(b) for b in BRIDGES},
                "curve_frequency_source": run.curve_frequency_source,
                "seed": run.seed, "workers": run.workers, "settle_time_s": run.settle_time,
                "criterion": {law: {"min_dwell_s": run.criterion_for(law).min_dwell,
                                    "max_dwell_s": run.criterion_for(law).max_dwell} for law in (PASSIVE, C1)}},
        "damper_parameters": MrDamperParameters().as_dict(),
        "sensor_parameters": SensorParameters().as_dict(),
        "bingham_model": {"currents_a": list(bingham_model().currents),
                          "coulomb_forces_n": list(bingham_model().coulomb_forces),
                          "viscous_damping_n_s_per_m": bingham_model().viscous_damping},
        "curves": table,
        "improvements": improvements,
        "survival_of_improvement": {key.replace(" mr ", " "): (improvements[key] / improvements[key.replace(" mr ", " ideal ")]
                                                               if improvements[key.replace(" mr ", " ideal ")] else math.nan)
                                    for key in improvements if " mr " in key},
        "claims": claims,
        "tracking": cases,
        "transient": {law: {"stable": r["stable"], "max_stroke_m": r["max_stroke_m"], "steps": r["steps"]}
                      for law, r in transients.items()},
        "wall_time_s": wall,
    }


def claims_markdown(summary: dict) -> str:
    """Returns the claims and results as markdown (claims.md)."""
    run = summary["run"]
    forces = ", ".join(f"{b} {f:.0f} N" for b, f in run["force_amplitude_per_bridge_n"].items())
    lines = [f"# The paper's experimental claims against the twin with the real MR damper "
             f"(Fw: {forces}; grid {run['df_hz']:g} Hz, {'quick' if run['quick'] else 'full'} run, FRF laws' "
             f"frequency: {run['curve_frequency_source']})", "",
             "| claim (docs/model.md §7) | twin | holds | evidence |", "|---|---|---|---|"]
    for c in summary["claims"]:
        lines.append(f"| {c['claim']} | {c['twin']} | {'yes' if c['holds'] else '**no**'} | {c['evidence']} |")
    lines += ["", "## FRF maxima (eq. 28 for the real damper, eq. 27 for the ideal one) and improvements over "
              "the passive TMD of the same damper", "",
              "| bridge | law | beta | max real | max ideal | improvement real | improvement ideal | real/ideal |"
              " max force real N |", "|---|---|---|---|---|---|---|---|---|"]
    for bridge in BRIDGES:
        for law, beta in LAWS:
            real = summary["curves"][curve_key(bridge, "mr", law, beta)]
            ideal = summary["curves"][curve_key(bridge, "ideal", law, beta)]
            if law == PASSIVE:
                imp_r = imp_i = share = "-"
            else:
                ir = summary["improvements"][curve_key(bridge, "mr", law, beta)]
                ii = summary["improvements"][curve_key(bridge, "ideal", law, beta)]
                imp_r, imp_i = f"{100 * ir:.1f} %", f"{100 * ii:.1f} %"
                share = f"{ir / ii:.2f}" if ii else "-"
            lines.append(f"| {bridge} | {law} | {beta:g} | {real['max_amplitude_ratio']:.3f} at "
                         f"{real['frequency_at_max_hz']:.2f} Hz | {ideal['max_amplitude_ratio']:.3f} at "
                         f"{ideal['frequency_at_max_hz']:.2f} Hz | {imp_r} | {imp_i} | {share} | "
                         f"{real['max_damper_force_n']:.1f} |")
    lines += ["", "## Force tracking (figures 15, 16, 19), real damper, 2 s of steady state", "",
              "| case | law | rms error N | FTE(a) rms N | FTE(b) rms N | rms vs ideal (8) N | FTE(b) vs (8) N |"
              " normalised | k_des N/m | k_equiv actual | k_equiv desired loop | k_equiv ideal damper |"
              " current A |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for case in summary["tracking"]:
        mr, ideal = case["mr"], case["ideal"]
        e, e8 = mr["errors_vs_clipped"], mr["errors_vs_ideal_damper"]
        lines.append(f"| {case['bridge']} {case['frequency_hz']:.2f} Hz | {case['law']} | {e['rms']:.2f} | "
                     f"{e['rms_a']:.2f} | {e['rms_b']:.2f} | {e8['rms']:.2f} | {e8['rms_b']:.2f} | "
                     f"{e8['normalised_rms']:.3f} | {mr['desired_stiffness_n_per_m']:.0f} | "
                     f"{mr['equivalent_stiffness_n_per_m']:.0f} | {mr['desired_loop_equivalent_stiffness_n_per_m']:.0f} | "
                     f"{ideal['equivalent_stiffness_n_per_m']:.0f} | {mr['current_range_a'][0]:.2f} to "
                     f"{mr['current_range_a'][1]:.2f} |")
    if summary.get("force_study"):
        lines += ["", "## Fw study: improvements with the real damper against the disturbing force amplitude", "",
                  "| bridge, Fw | passive max | C1 max | C2 max | improvement C1 | improvement C2 | max force C2 N |"
                  " max stroke C2 mm |", "|---|---|---|---|---|---|---|---|"]
        for key, row in summary["force_study"].items():
            lines.append(f"| {key.split()[0]} {row['force_amplitude_n']:.0f} N | {row[PASSIVE]:.2f} | {row[C1]:.2f} | "
                         f"{row[C2]:.2f} | {100 * row['improvement_C1']:.1f} % | {100 * row['improvement_C2']:.1f} % | "
                         f"{row['max_force_C2_n']:.1f} | {1e3 * row['max_stroke_C2_m']:.1f} |")
    lines += ["", f"Wall time {summary['wall_time_s']:.0f} s.", ""]
    return "\n".join(lines)


def run_experiment(out, run: ExperimentRun, verbose: bool = True) -> dict:
    """Runs every curve, tracking case and transient, writes figures, CSVs, summary.json and claims.md."""

    check_output_folder(out, "experiment")  # before computing: a folder that holds a user's files is refused
    start = time.perf_counter()
    jobs = curve_jobs(run)
    study_jobs = {} if run.quick else {bridge: force_study_jobs(bridge, scales, run, fmin=low, fmax=high)
                                       for bridge, (low, high, scales) in FORCE_STUDY.items()}
    # one run of the batch engine: every FRF curve, the Fw study, the force tracking cases and the transients
    curves, studies, tracking, transients = _batch_experiment(jobs, study_jobs, run)
    study = {f"{bridge} {scale:g}": force_study_summary(study_jobs[bridge], studies[bridge], run)[scale]
             for bridge, (_, _, scales) in FORCE_STUDY.items() if bridge in studies for scale in scales}
    wall = time.perf_counter() - start
    summary = summarize(run, jobs, curves, tracking, transients, wall)
    summary["force_study"] = study
    summary["versions"] = package_versions()
    with atomic_directory(Path(out), "experiment") as staging:
        (staging / "curves").mkdir()
        for key, (result, _) in curves.items():
            write_csv(staging / "curves" / f"{key.replace(' ', '_').replace('=', '')}.csv", result.rows(), CSV_COLUMNS)
        for figure, bridges in (("fig14_frf_nominal", ("nominal",)), ("fig17_frf_lighter", ("lighter",)),
                                ("fig18_frf_heavier", ("heavier",))):
            save_figure(experiment_frfs_figure(
                curves, bridges, curve_key, f"{bridges[0]} bridge, Fw = {run.force_for(bridges[0]):.0f} N: real MR "
                "damper (eq. 28, solid) and ideal damper (8) (thin dashed)"), staging / f"{figure}.png")
        for figure in ("fig15", "fig16", "fig19"):
            cases = [c for c in tracking if c["figure"] == figure]
            save_figure(force_tracking_cases_figure(
                cases, f"force tracking in the MR damper model (Fw: "
                f"{', '.join(f'{b} {run.force_for(b):.0f} N' for b in BRIDGES)}; C1/C2 at damping gain 0.7)"),
                staging / f"{figure}_force_tracking.png")
        save_figure(transient_figure(transients, f"nominal bridge, damping gain 0.7, real damper: stepped frequency "
                                                 f"and amplitude (Fw = {run.force_for('nominal'):g} N x step scale)"),
                    staging / "transient.png")
        write_json(staging / "summary.json", summary)
        (staging / "claims.md").write_text(claims_markdown(summary))
    if verbose:
        print(claims_markdown(summary), end="")
    return summary


#: Fw study of the full run: bridge -> (fmin, fmax, scales of the nominal Fw); the grid is 0.05 Hz.
FORCE_STUDY = {"lighter": (3.3, 3.8, (0.46, 0.6, 0.75, 1.0)), "heavier": (2.5, 2.95, (0.38, 0.5, 0.7, 1.0))}


def force_study(bridge: str, scales, run: ExperimentRun, *, fmin: float, fmax: float, df: float = 0.05) -> dict:
    """Improvements of C1 and C2 (gain 0.7) over the passive TMD, all with the real damper, at several
    Fw = scale x ``run.force_amplitude`` on one bridge: how the damper's 40 N capacity (saturation of
    the stiffness force k_des X_d on a detuned bridge) and F0/Fw change the improvement.

    Returns {scale: {"force_amplitude_n", "passive", "C1", "C2" (maxima), "improvement_C1",
    "improvement_C2", "max_force_C2_n"}}.
    """
    jobs = force_study_jobs(bridge, scales, run, fmin=fmin, fmax=fmax, df=df)
    return force_study_summary(jobs, {key: run_frf(job) for key, job in jobs.items()}, run)


_STUDY_LAWS = ((PASSIVE, 1.0), (C1, 0.7), (C2, 0.7))


def force_study_jobs(bridge: str, scales, run: ExperimentRun, *, fmin: float, fmax: float, df: float = 0.05) -> dict:
    """Returns the FrfJobs of :func:`force_study`: {(scale, law): job}."""
    jobs = {}
    for scale in scales:
        base = FrfJob(bridge=bridge, force_amplitude=scale * run.force_amplitude, damper="mr",
                      residual_force=LAW_RESIDUAL_FORCE, frequency_source=run.curve_frequency_source, fmin=fmin,
                      fmax=fmax, df=df, workers=1, refined_peaks=0, design_bridge="nominal")
        for law, beta in _STUDY_LAWS:
            jobs[(scale, law)] = replace(base, controller=law, damping_gain=beta, criterion=run.criterion_for(law))
    return jobs


def force_study_summary(jobs: dict, results: dict, run: ExperimentRun) -> dict:
    """Returns :func:`force_study`'s dict from the FrfResults of :func:`force_study_jobs` (same keys)."""
    out = {}
    for scale in dict.fromkeys(scale for scale, _ in jobs):
        curves = {law: results[(scale, law)] for law, _ in _STUDY_LAWS}
        maxima = {law: float(r.column("amplitude_ratio").max()) for law, r in curves.items()}
        out[scale] = {"force_amplitude_n": scale * run.force_amplitude, **maxima,
                      "improvement_C1": 1 - maxima[C1] / maxima[PASSIVE],
                      "improvement_C2": 1 - maxima[C2] / maxima[PASSIVE],
                      "max_force_C2_n": float(curves[C2].column("damper_force_peak_n").max()),
                      "max_stroke_C2_m": float(curves[C2].column("stroke_amplitude_m").max())}
    return out


def experiment_command(args) -> int:
    """``twin experiment``: the paper's experiments with the real MR damper, and its claims."""
    run = ExperimentRun(quick=args.quick, force_amplitude=args.force_amplitude, df=args.df, seed=args.seed,
                        uniform_force=args.uniform_force, frequency_source=args.frequency_source,
                        workers=args.workers if args.workers is not None else available_workers())
    summary = run_experiment(Path(args.out), run)
    failed = [c for c in summary["claims"] if not c["holds"]]
    print(f"{len(summary['claims']) - len(failed)} of {len(summary['claims'])} claims hold; "
          f"{summary['wall_time_s']:.0f} s -> {args.out}")
    return 0
