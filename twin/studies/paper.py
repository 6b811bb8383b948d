"""Reproduction of the paper's simulations (figures 8-11) with the MuJoCo twin: ``twin paper``.

Every curve is a stepped-sine FRF (:mod:`twin.engine.stepped_sine`) of the nominal bridge with the ideal damper (8).
The disturbing force amplitude Fw is not given in the paper (docs/model.md §6); the default and its criterion
are in :data:`twin.plant.parameters.DEFAULT_FORCE_AMPLITUDE`, and the main comparison (passive, C1, C2 at
damping gain 0.7) is repeated with Fw halved and doubled, because with the ideal damper the FRF
depends on Fw through F0/Fw only (docs/model.md §8).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from controllers import registry
from twin.engine.stepped_sine import CSV_COLUMNS, predicted_point, steady_state_point
from twin.engine.jobs import FrfJob, run_frf, FREQUENCY_SOURCES
from twin.engine.factory import make_plant
from twin.outputs import paper_report
from twin.outputs.files import atomic_directory, check_output_folder, package_versions, write_csv, write_json
from twin.plant.parameters import DEFAULT_FORCE_AMPLITUDE, ParameterError, check_workers, require_finite
from twin.engine.processes import worker_pool
from twin.outputs.report import write_report
from twin.engine.batch import BatchTask, run_batch, supports
from twin.plant.law_names import C1, C2, PASSIVE

__all__ = ["PaperRun", "curve_jobs", "run_paper"]

LOOP_FREQUENCIES = {"fA": 2.86, "fB": 3.50}  # Hz, figure 10 (negative and positive k_des)


@dataclass(frozen=True)
class PaperRun:
    """Settings of the reproduction.

    Attributes:
      quick: coarse grid (0.05 Hz) and no refinement of the maxima, for a first look.
      force_amplitude: Fw [N].
      df: grid step [Hz]; default 0.05 (quick) or 0.01 (full).
      frequency_source: the controllers' frequency: 'known' (default: the excitation frequency) or
        'zero_crossings' (the paper's estimator). In steady state the estimator converges to the
        excitation frequency, so the FRFs agree (tests/test_paper.py measures by how much); the
        estimator's 5 s filter only makes every frequency step dwell three to four times longer.
      workers: cores: threads of the batch engine, or processes of the 'plant' engine (curves in parallel).
      plant: 'twin' (MuJoCo) or 'modal' (the modal simplification, e.g. for a fast check of the pipeline).
      engine: 'auto' (the batch engine, twin.engine.batch, for the MuJoCo twin; TwinPlant/ModalPlant processes
        otherwise) or 'plant' (always the latter).
      progress: a progress bar per curve on a terminal (batch engine).
    """

    quick: bool = False
    force_amplitude: float = DEFAULT_FORCE_AMPLITUDE
    df: float | None = None
    frequency_source: str = "known"
    workers: int = 1
    plant: str = "twin"
    engine: str = "auto"
    progress: bool = True

    def __post_init__(self):
        require_finite("force_amplitude", self.force_amplitude, "N", minimum=0, maximum=1e5)
        if self.frequency_source not in FREQUENCY_SOURCES:
            raise ParameterError(f"frequency_source = {self.frequency_source!r} is unknown; allowed: "
                                 f"{', '.join(FREQUENCY_SOURCES)}")
        if self.df is not None:
            require_finite("df", self.df, "Hz", minimum=0, maximum=0.5)
        if self.engine not in ("auto", "plant"):
            raise ParameterError(f"engine = {self.engine!r} is unknown; allowed: auto, plant")
        check_workers(self.workers)

    @property
    def grid_step(self) -> float:
        """Returns the grid step [Hz]."""
        if self.df is not None:
            return self.df
        return 0.05 if self.quick else 0.01


def curve_jobs(run: PaperRun) -> dict[str, FrfJob]:
    """Returns every FRF the figures need, keyed 'controller beta F0 Fw' (duplicates merged)."""
    # Quick runs do not refine maxima; full runs refine the highest one of each curve (a refinement of a
    # semi-active curve costs about ten dwells of up to 60 s).
    # The paper's TMD is designed once, for the nominal bridge (asked for explicitly: the default is the bridge
    # simulated, the same here).
    base = FrfJob(bridge="nominal", design_bridge="nominal", df=run.grid_step, frequency_source=run.frequency_source, workers=1,
                  plant=run.plant, refined_peaks=0 if run.quick else 1)
    jobs = {}

    def add(controller, beta, f0, fw):
        key = f"{controller} beta={beta:g} F0={f0:g} Fw={fw:g}"
        # criterion=None: each job takes its controller's steady-state criterion (FrfJob.__post_init__); the
        # base's is the passive one, without the stationary verdict and with a 300 s cap
        jobs[key] = replace(base, controller=controller, damping_gain=beta, residual_force=f0, force_amplitude=fw,
                            criterion=None)

    fw = run.force_amplitude
    for scale in (1.0, 0.5, 2.0):  # the Fw study: passive, C1, C2 at 0.7 with Fw halved and doubled
        add(PASSIVE, 1.0, 0.0, fw * scale)
    for beta in (1.0, 0.7):  # figure 8: every law of the paper
        for controller in registry.names("paper"):
            add(controller, beta, 2.0, fw)
    for beta in (0.7, 0.5):  # figure 11
        for f0 in (0.0, 2.0, 4.0):
            for controller in (C1, C2):
                add(controller, beta, f0, fw)
    for scale in (0.5, 2.0):
        for controller in (C1, C2):
            add(controller, 0.7, 2.0, fw * scale)
    return jobs


def _curve(job: FrfJob):
    start = time.perf_counter()
    return run_frf(job, engine="plant", progress=False), time.perf_counter() - start


def _loop(job: FrfJob, frequency: float):
    """Steady state at one frequency (from its predicted steady state, or from rest with start 'warm'); returns
    the last two cycles of x_d, f and the point."""
    plant = make_plant(job)
    plant.reset()
    point_at = predicted_point if job.start == "predicted" else steady_state_point
    point, records = point_at(plant, frequency, job.force_amplitude, job.criterion,
                              job.bridge_parameters.modal_stiffness)
    t = np.concatenate([r.time for r in records])
    xd = np.concatenate([r.stroke for r in records])
    force = np.concatenate([r.damper_force for r in records])
    keep = t >= t[-1] - 2.0 / frequency
    return point, xd[keep], force[keep]


def _batch_curves_and_loops(jobs: dict, loop_jobs: dict, run: PaperRun):
    """Every curve and loop in one mujoco.batch run (twin.engine.batch) on ``run.workers`` threads. A curve's
    wall time is not its own there (the curves share the batch): it is reported as NaN."""
    tasks = {key: BatchTask(job, frequency) for key, (job, frequency) in loop_jobs.items()}
    results = run_batch(list(jobs.values()), list(tasks.values()), nthread=run.workers, progress=run.progress)
    curves = {key: (result, float("nan")) for key, result in zip(jobs, results)}
    loops = {}
    for key, task in tasks.items():
        window, frequency = task.outcome.window, task.frequency_hz
        keep = window["time"] >= window["time"][-1] - 2.0 / frequency
        loops[key] = (task.outcome.point, window["stroke"][keep], window["damper_force"][keep])
    return curves, loops


def run_paper(out: Path, run: PaperRun, verbose: bool = True) -> dict:
    """Runs every curve and loop, writes the figures, the tables and summary.json; returns the summary."""
    check_output_folder(out, "paper")  # before computing: a folder that holds a user's files is refused
    start = time.perf_counter()
    jobs = curve_jobs(run)
    loop_jobs = {(controller, name): (replace(jobs[f"{controller} beta=0.7 F0=2 Fw={run.force_amplitude:g}"]),
                                      frequency)
                 for controller in registry.names("paper") for name, frequency in LOOP_FREQUENCIES.items()}
    if run.engine != "plant" and all(supports(job) for job in jobs.values()):
        curves, loops = _batch_curves_and_loops(jobs, loop_jobs, run)
    else:
        with worker_pool(run.workers) as pool:
            curve_futures = {key: pool.submit(_curve, job) for key, job in jobs.items()}
            loop_futures = {key: pool.submit(_loop, job, f) for key, (job, f) in loop_jobs.items()}
            curves = {key: future.result() for key, future in curve_futures.items()}
            loops = {key: future.result() for key, future in loop_futures.items()}
    wall = time.perf_counter() - start
    summary = paper_report.summarize(run, jobs, curves, loops, wall)
    summary["versions"] = package_versions()
    with atomic_directory(out, "paper") as staging:
        (staging / "curves").mkdir()
        for key, (result, _) in curves.items():
            name = key.replace(" ", "_").replace("=", "")
            write_csv(staging / "curves" / f"{name}.csv", result.rows(), CSV_COLUMNS)
        paper_report.write_figures(staging, run, jobs, curves, loops, summary)
        write_json(staging / "summary.json", summary)
        (staging / "claims.md").write_text(paper_report.claims_markdown(summary))
        write_report(staging, summary)
    if verbose:
        print(paper_report.claims_markdown(summary), end="")
    return summary
