"""The jobs behind the command line: an FRF of one configuration, written to a result folder."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from controllers import NoControl, PassiveViscous, c1, c2, c3
from twin import modal
from twin.dampers import DAMPER_MODELS
from twin.frf import (CSV_COLUMNS, STARTS, FrfResult, SteadyStateCriterion, frequency_grid, predicted_point,
                      refine_in_rounds, steady_state_point)
from twin.frf import _refine as refine_peak
from twin.outputs import atomic_directory, check_output_folder, package_versions, write_csv, write_json
from twin.parameters import (CONTROLLERS, PASSIVE_CONTROLLERS, DEFAULT_FORCE_AMPLITUDE, is_classical_tmd,
                             require_no_residual_force, ParameterError, ShakerParameters, SimulationSettings,
                             TmdParameters, available_workers, bridge_preset, check_workers,
                             default_frequency_range, den_hartog_damping, require_excitation_frequency,
                             require_finite, require_residual_force)
from twin.processes import worker_pool

__all__ = ["CONTROLLERS", "PLANTS", "FREQUENCY_SOURCES", "FrfJob", "MIN_FRF_POINTS", "require_frf_grid",
           "make_controller", "make_plant", "run_frf", "write_frf", "ENGINES", "available_workers", "MAX_GRID_POINTS"]

PLANTS = ("twin", "modal")
FREQUENCY_SOURCES = ("zero_crossings", "known")
_SEMI_ACTIVE = {"C1": c1, "C2": c2, "C3": c3}
#: The most frequencies of one FRF grid (each is a dwell of seconds to minutes of simulated time).
MAX_GRID_POINTS = 10_000


def _check_grid_points(fmin: float, fmax: float, df: float) -> None:
    """Raises ParameterError (one line) if the grid fmin, fmin + df, ..., fmax has more than MAX_GRID_POINTS."""
    count = len(frequency_grid(fmin, fmax, df))
    if count > MAX_GRID_POINTS:
        raise ParameterError(f"df = {df:g} Hz gives {count} grid points from {fmin:g} to {fmax:g} Hz; allowed: at most "
                             f"{MAX_GRID_POINTS} points (a larger df or a narrower fmin..fmax)")


@dataclass(frozen=True)
class FrfJob:
    """One stepped-sine FRF: which bridge, MR-STMD control, damper, excitation and grid.

    Attributes:
      bridge: preset name (nominal, lighter, heavier).
      controller: 'none' (MR-STMD locked to the deck); 'passive': the passive TMD with damping_gain * c2, with
        the ideal damper the classical TMD of the paper's simulations (figures 8 and 11: a physical viscous
        damper, continuous in time, ``TmdParameters.viscous_damping``), with the real MR damper the
        experiments' passive TMD, emulated by the MR damper (section 5.3.1); 'passive_emulated': that
        emulation with any damper (the damper asked for damping_gain * c2 * xdot_d at every control tick,
        sampled and held); or the paper's semi-active laws 'C1' (uncorrected), 'C2' (precise stiffness,
        eq. 22), 'C3' (precise damping, eq. 26).
      damping_gain: beta [-], multiplies Den Hartog's c2 (passive) or the desired damping (5) (C1-C3).
      frequency_source: how C1-C3 know the bridge's frequency: 'zero_crossings' of x_d (the paper's
        estimator, low-pass filtered) or 'known' (the excitation frequency, for comparison).
      force_amplitude: Fw [N].
      residual_force: F0 of the damper [N].
      damper: damper model name ('ideal').
      fmin, fmax, df: grid [Hz]; fmin/fmax None = the bridge's default band.
      plant: 'twin' (MuJoCo) or 'modal' (the modal simplification).
      workers: processes for the sweep (the grid is split into contiguous segments).
      refined_peaks: how many of the highest interior maxima of the grid curve are refined (the two
        Den Hartog peaks by default; 0 for none).
      start: where each frequency starts (twin.frf): 'predicted' (its predicted steady state; the default
        for the ideal damper) or 'warm' (a stepped sine from the previous frequency; the default, and
        the only choice, for the real MR damper, whose hysteresis and remanence the closed forms do not
        predict).
      tmd, shaker, settings, criterion: parameter sets (defaults: the prototype).
    """

    bridge: str = "nominal"
    controller: str = "passive"
    damping_gain: float = 1.0
    force_amplitude: float = DEFAULT_FORCE_AMPLITUDE
    residual_force: float = 0.0
    damper: str = "ideal"
    frequency_source: str = "zero_crossings"
    fmin: float | None = None
    fmax: float | None = None
    df: float = 0.005
    plant: str = "twin"
    workers: int = 1
    refined_peaks: int = 2
    start: str | None = None
    tmd: TmdParameters = TmdParameters()
    shaker: ShakerParameters = ShakerParameters()
    settings: SimulationSettings = SimulationSettings()
    criterion: SteadyStateCriterion | None = None

    def __post_init__(self):
        if self.criterion is None:
            # C1-C3 can settle into a slowly modulated state instead of a fixed amplitude (e.g. C2 at
            # 2.9 Hz, gain 0.7, F0 = 2 N: +-1.5 % with a 5 s period, also at 4 kHz control, so not a sampling
            # effect); the stationary verdict of twin.frf takes those, and the cap flags what is left.
            semi_active = self.controller in _SEMI_ACTIVE
            criterion = (SteadyStateCriterion(max_dwell=60.0, stationary_blocks=5) if semi_active
                         else SteadyStateCriterion(max_dwell=300.0))
            object.__setattr__(self, "criterion", criterion)
        if self.start is None:
            object.__setattr__(self, "start", "predicted" if self.damper == "ideal" else "warm")
        if self.start not in STARTS:
            raise ParameterError(f"start = {self.start!r} is unknown; allowed: {', '.join(STARTS)}")
        if self.start == "predicted" and self.damper != "ideal":
            raise ParameterError(f"start = 'predicted' is out of range with damper = {self.damper!r}; allowed: warm")
        bridge = bridge_preset(self.bridge)
        if self.controller not in CONTROLLERS:
            raise ParameterError(f"controller = {self.controller!r} is unknown; allowed: {', '.join(CONTROLLERS)}")
        if self.damper not in DAMPER_MODELS:
            raise ParameterError(f"damper = {self.damper!r} is unknown; allowed: {', '.join(DAMPER_MODELS)}")
        if self.frequency_source not in FREQUENCY_SOURCES:
            raise ParameterError(f"frequency_source = {self.frequency_source!r} is unknown; allowed: "
                                 f"{', '.join(FREQUENCY_SOURCES)}")
        if self.plant not in PLANTS:
            raise ParameterError(f"plant = {self.plant!r} is unknown; allowed: {', '.join(PLANTS)}")
        require_finite("damping_gain", self.damping_gain, minimum=0, maximum=100, strict_minimum=False)
        require_finite("force_amplitude", self.force_amplitude, "N", minimum=0, maximum=1e6)
        require_residual_force("residual_force", self.residual_force, self.tmd)
        if self.classical:
            require_no_residual_force("residual_force", self.residual_force, "controller")
        if int(self.refined_peaks) != self.refined_peaks or not 0 <= self.refined_peaks <= 10:
            raise ParameterError(f"refined_peaks = {self.refined_peaks!r} is out of range; allowed: integer 0 to 10")
        check_workers(self.workers)
        low, high = default_frequency_range(bridge)
        object.__setattr__(self, "fmin", low if self.fmin is None else self.fmin)
        object.__setattr__(self, "fmax", high if self.fmax is None else self.fmax)
        frequency_grid(self.fmin, self.fmax, self.df)  # validates the grid
        for name in ("fmin", "fmax"):  # the band the control tick resolves (twin.parameters)
            require_excitation_frequency(name, getattr(self, name), self.settings.control_period)
        _check_grid_points(self.fmin, self.fmax, self.df)

    @property
    def bridge_parameters(self):
        """Returns the bridge preset's parameters."""
        return bridge_preset(self.bridge)

    @property
    def passive_damping(self) -> float:
        """Returns damping_gain * c2 [N s/m] (c2 of Den Hartog for the nominal bridge)."""
        return self.damping_gain * den_hartog_damping(self.tmd)

    @property
    def classical(self) -> bool:
        """True for the classical passive TMD: controller 'passive' with the ideal damper (an oil damper
        damping_gain * c2 in place of the MR damper, continuous in time)."""
        return is_classical_tmd(self.controller, self.damper)

    @property
    def device(self) -> TmdParameters:
        """Returns the MR-STMD as simulated: ``tmd``, with the oil damper damping_gain * c2 for the classical
        passive TMD (``TmdParameters.viscous_damping``)."""
        return replace(self.tmd, viscous_damping=self.passive_damping) if self.classical else self.tmd

    @property
    def frequencies(self) -> np.ndarray:
        """Returns the frequency grid [Hz]."""
        return frequency_grid(self.fmin, self.fmax, self.df)


#: Fewest grid points of an FRF that ``twin frf`` writes: with one or two points there is no curve and no
#: interior maximum (the refinement needs a point on either side).
MIN_FRF_POINTS = 3


def require_frf_grid(job: FrfJob) -> None:
    """Raises ParameterError (one line) when the job's grid has fewer than :data:`MIN_FRF_POINTS` points
    (``df`` larger than half the band). The API allows shorter grids (single points, segments)."""
    if len(job.frequencies) < MIN_FRF_POINTS:
        raise ParameterError(f"df = {job.df:g} Hz is out of range; allowed: <= (fmax - fmin) / "
                             f"{MIN_FRF_POINTS - 1} = {(job.fmax - job.fmin) / (MIN_FRF_POINTS - 1):g} Hz "
                             f"(an FRF needs at least {MIN_FRF_POINTS} grid points; the band gives "
                             f"{len(job.frequencies)})")


def make_controller(job: FrfJob):
    """Returns the job's controller. C1-C3 are designed for the nominal bridge (k1, mu = m2/m1, omega1)
    and adapt to the actual frequency through their estimate of it; they assume the damper's F0."""
    if job.controller == "none" or job.classical:  # the classical TMD: its oil damper is part of job.device
        return NoControl()
    if job.controller in PASSIVE_CONTROLLERS:
        return PassiveViscous(job.passive_damping)
    nominal = bridge_preset("nominal")
    return _SEMI_ACTIVE[job.controller](
        damping_gain=job.damping_gain, primary_stiffness=nominal.modal_stiffness,
        nominal_mass_ratio=job.tmd.moving_mass / nominal.modal_mass,
        bridge_angular_frequency=nominal.angular_frequency, tmd_mass=job.tmd.moving_mass,
        spring_stiffness=job.tmd.spring_stiffness, residual_force=job.residual_force,
        sample_period=job.settings.control_period, frequency_source=job.frequency_source)


def make_plant(job: FrfJob):
    """Returns the plant (MuJoCo twin or modal model) with the job's controller and damper."""
    locked = job.controller == "none"
    controller = make_controller(job)
    if job.damper == "mr":  # the experiments' chain: force tracking, sensors, MR damper (twin.experiment)
        from twin.experiment import make_mr_plant

        if job.plant != "twin":
            raise ParameterError(f"plant = {job.plant!r} is out of range with damper = 'mr'; allowed: twin")
        return make_mr_plant(job.bridge_parameters, job.device, job.shaker, job.settings, controller, locked=locked)
    damper = DAMPER_MODELS[job.damper](residual_force=job.residual_force)
    if job.plant == "modal":
        return modal.ModalPlant(job.bridge_parameters, job.device, job.settings, controller, damper, locked=locked)
    from twin.simulation import TwinPlant

    return TwinPlant(job.bridge_parameters, job.device, job.shaker, job.settings, controller, damper, locked=locked)


def _sweep_segment(job: FrfJob, frequencies: np.ndarray, progress: bool = False):
    """Runs a contiguous part of the grid ('warm': from rest, each point from the previous one; 'predicted':
    each point from its predicted steady state); returns its points and the plant state after each."""
    plant = make_plant(job)
    plant.reset()
    stiffness = job.bridge_parameters.modal_stiffness
    points, snapshots = [], []
    bar = _progress_bar(job, len(frequencies)) if progress else None
    point_at = predicted_point if job.start == "predicted" else steady_state_point
    for f in frequencies:
        point, records = point_at(plant, f, job.force_amplitude, job.criterion, stiffness)
        if job.damper == "mr":  # eq. (28) from the measured signals, as in the experiments
            from twin.experiment import measured_point

            point = measured_point(point, records, stiffness, job.shaker.shaking_mass)
        points.append(point)
        snapshots.append(plant.snapshot())
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return points, snapshots


def _progress_bar(job: FrfJob, total: int):
    """A tqdm bar for one sweep on stderr; tqdm keeps it silent when stderr is not a terminal."""
    from tqdm import tqdm

    return tqdm(total=total, desc=f"{job.controller} {job.bridge}", unit="pt", disable=None, dynamic_ncols=True)


ENGINES = ("auto", "batch", "plant")


def run_frf(job: FrfJob, engine: str = "auto", progress: bool = True) -> FrfResult:
    """Returns the stepped-sine FRF of the job, its interior maxima refined.

    Engines: 'batch' (:mod:`twin.batch`: every point a task of its own ('predicted'), or the grid split into
    contiguous segments, each from rest ('warm'), all stepped together by mujoco.batch on ``workers``
    threads; MuJoCo twin with the ideal or the real MR damper),
    'plant' (TwinPlant or ModalPlant; with ``workers > 1`` the grid is split into contiguous segments
    swept in parallel processes, each warm-started along its own segment from rest, and the peaks are
    then refined from the state saved at the grid maximum, or in rounds of predicted points), 'auto'
    (batch where it can run and the grid has at least ``twin.batch.WORTHWHILE_SLOTS`` points ('predicted'),
    or for C1-C3 where it gives that many segments of 8 points ('warm'), or with the real MR damper; else plant).
    ``progress`` shows a bar per sweep on a terminal.
    """
    if engine not in ENGINES:
        raise ParameterError(f"engine = {engine!r} is unknown; allowed: {', '.join(ENGINES)}")
    from twin import batch

    # 'warm' on the batch engine splits a curve into segments that each start from rest: measured on an idle
    # 2-core machine (2026-12-13, default 241-point sweeps) passive 25.0 s on two processes against 43.1 s
    # batched, C2 57.4 s against 56.9 s; so 'auto' batches 'warm' curves only for the semi-active laws.
    # 'predicted' points are independent: every point is a task of its own.
    # The real MR damper's chain (sensors, force tracking, MR damper) costs about 40 us per step on TwinPlant's
    # Python loop against a few us in a batch slot: 'auto' batches every real-damper curve.
    if job.start == "predicted":
        worthwhile = len(job.frequencies) >= batch.WORTHWHILE_SLOTS
    elif job.damper == "mr":
        worthwhile = True
    else:
        worthwhile = (job.controller in ("C1", "C2", "C3")
                      and batch.default_segments(len(job.frequencies), 1) >= batch.WORTHWHILE_SLOTS)
    if engine == "batch" or (engine == "auto" and worthwhile and batch.supports(job)):
        return batch.run_batch([job], nthread=job.workers, progress=progress)[0]
    # one BLAS thread, as the batch engine (twin.batch): the plants' small matrix products gain nothing from
    # OpenBLAS's threads, which compete with the other processes for the cores
    with threadpool_limits(limits=1, user_api="blas"):
        return _run_frf_on_plants(job, progress)


def _run_frf_on_plants(job: FrfJob, progress: bool) -> FrfResult:
    """run_frf's 'plant' engine: contiguous segments in processes, then the maxima refined."""
    frequencies = job.frequencies
    segments = [s for s in np.array_split(frequencies, min(job.workers, len(frequencies))) if len(s)]
    if len(segments) == 1:
        parts = [_sweep_segment(job, frequencies, progress)]
    else:
        with worker_pool(len(segments)) as pool:
            parts = list(pool.map(_sweep_segment, [job] * len(segments), segments))
    points = [p for part in parts for p in part[0]]
    snapshots = [s for part in parts for s in part[1]]
    result = FrfResult(points=points, force_amplitude=job.force_amplitude)
    plant = None
    # The real damper's points are discrete measurements by eq. (28), not refined (the search uses eq. 27).
    stiffness = job.bridge_parameters.modal_stiffness
    for i in interior_maxima(result.column("amplitude_ratio"), job.refined_peaks if job.damper != "mr" else 0):
        plant = plant or make_plant(job)
        if job.start == "predicted":
            result.peaks.append(refine_in_rounds(
                lambda fs: [predicted_point(plant, f, job.force_amplitude, job.criterion, stiffness)[0] for f in fs],
                frequencies[i - 1], frequencies[i + 1], points[i]))
        else:
            result.peaks.append(refine_peak(plant, snapshots[i], frequencies[i - 1], frequencies[i + 1],
                                            job.force_amplitude, stiffness, job.criterion, 2e-4))
    return result


def interior_maxima(values: np.ndarray, count: int) -> list[int]:
    """Returns the indices of the ``count`` highest interior local maxima of a grid curve."""
    indices = [i for i in range(1, len(values) - 1) if values[i] > values[i - 1] and values[i] >= values[i + 1]]
    return sorted(sorted(indices, key=lambda i: values[i], reverse=True)[:count])


def closed_form_references(job: FrfJob, frequencies: np.ndarray):
    """Returns the thin reference curves of the FRF figure: bridge with locked MR-STMD and the exact
    passive TMD (1.0 c2, continuous damper force)."""
    bridge, tmd = job.bridge_parameters, job.tmd
    dense = np.linspace(frequencies[0], frequencies[-1], 2000)
    return [
        ("MR-STMD locked (exact)", dense, modal.amplitude_ratio(dense, bridge, tmd, locked=True),
         {"color": "0.55"}),
        ("passive TMD 1.0 $c_2$ (exact)", dense,
         modal.amplitude_ratio(dense, bridge, tmd, passive_damping=den_hartog_damping(tmd)),
         {"color": "k", "ls": "--"}),
    ]


def summarize(job: FrfJob, result: FrfResult, wall_time: float) -> dict:
    """Returns the JSON summary of an FRF run: every parameter, the maximum, timings and versions."""
    maximum = result.maximum
    bridge = job.bridge_parameters
    rated_force = job.tmd.rated_force  # the device's (40 N for the prototype)
    job_dict = asdict(job)
    return {
        "job": job_dict,
        "bridge_parameters": asdict(bridge) | {"natural_frequency_hz": bridge.natural_frequency,
                                               "modal_damping_n_s_per_m": bridge.modal_damping},
        "passive_damping_n_s_per_m": job.passive_damping if job.controller in PASSIVE_CONTROLLERS else 0.0,
        "passive_damper": ("viscous, continuous (classical TMD)" if job.classical else
                           "emulated by the damper at each control tick" if job.controller in PASSIVE_CONTROLLERS
                           else None),
        "den_hartog_damping_c2_n_s_per_m": den_hartog_damping(job.tmd),
        "force_amplitude_n": job.force_amplitude,
        "max_amplitude_ratio": maximum.amplitude_ratio,
        "frequency_at_max_hz": maximum.frequency_hz,
        "max_amplitude_ratio_definition": "sqrt(2) rms of x1 over the 5 s window, times k1 / Fw (eq. 27); "
                                          "refined by a bounded search around each interior grid maximum",
        "peaks": [asdict(p) for p in result.peaks],
        "grid_points": len(result.points),
        "steady_points": int(sum(p.steady for p in result.points)),
        "max_damper_force_n": float(result.column("damper_force_peak_n").max()),
        "damper_force_exceeds_rated_40_n": bool(result.column("damper_force_peak_n").max() > rated_force),
        "max_stroke_amplitude_m": float(result.column("stroke_amplitude_m").max()),
        "simulated_time_s": float(result.column("dwell_s").sum()),
        "wall_time_s": wall_time,
        "versions": package_versions(),
    }


def write_frf(job: FrfJob, out: Path) -> dict:
    """Runs the FRF job and writes frf.csv, frf.png and summary.json into ``out`` (atomically)."""
    from twin.plots import plot_frf

    check_output_folder(out, "frf")  # before computing: a folder that holds a user's files is refused
    start = time.perf_counter()
    result = run_frf(job)
    wall = time.perf_counter() - start
    summary = summarize(job, result, wall)
    with atomic_directory(out, "frf") as staging:
        write_csv(staging / "frf.csv", result.rows(), CSV_COLUMNS)
        passive = "classical" if job.classical else "emulated"
        label = {"none": "MR-STMD locked", "passive": f"passive TMD {job.damping_gain:g} c2 ({passive})",
                 "passive_emulated": f"passive TMD {job.damping_gain:g} c2 (emulated)"}.get(
            job.controller, f"{job.controller}, damping gain {job.damping_gain:g}")
        rotor = "" if job.tmd.rotor_model == "massless" else f", {job.tmd.rotor_model} rotor"
        title = (f"{job.bridge} bridge, {label}, {job.damper} damper, F0 = {job.residual_force:g} N, "
                 f"Fw = {job.force_amplitude:g} N ({job.plant}{rotor})")
        plot_frf(staging / "frf.png", result, title, closed_form_references(job, job.frequencies))
        write_json(staging / "summary.json", summary)
    return summary

