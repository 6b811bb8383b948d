"""``twin compare``: the paper's laws beside the semi-active laws other tools ship (OpenFAST's switching laws).

For the nominal, lighter and heavier bridges, with the MR-STMD designed once for the nominal bridge (the
paper's detuning study, as ``twin experiment``), the FRF maximum X1 k1 / Fw and the largest damper force of
every registered law with a row in the table (``Law.compare``: its label and parameter values, in the
registry's order; :func:`compared_laws`), today:

* the passive TMD at 1.0 c2 (with the ideal damper the paper's classical TMD, F0 = 0; with the real MR damper
  its emulation through force tracking, as in the experiments);
* C1, C2, C3 at damping gain 0.7 (the paper's recommended gain, section 4 and figures 11, 14-19);
* the five switching laws of :mod:`controllers.groundhook` at their default gains
  (:data:`twin.plant.laws.DEFAULT_HIGH`, :data:`twin.plant.laws.DEFAULT_LOW`), as stepped sines (``start='warm'``: they have no predicted
  steady state, and a point warm-started from the previous one settles sooner than one from rest);
* any law registered since with a ``compare`` entry (as a stepped sine if it says ``start='warm'``);

each with the ideal damper (7)-(8) with F0 = 2 N (the residual force the paper's simulations of C1-C3 use,
which C1-C3 also assume) and with the real MR damper chain (``damper='mr'``: sensors, force tracking, the MR
damper; the FRF by eq. (28) as in the experiments). Fw is ``force_amplitude`` on the nominal bridge and scaled
on the detuned ones as in ``twin experiment`` (twin.studies.experiment.FORCE_SCALES: strokes inside the LVDT's
range). All curves run in one batch of the batch engine (twin.engine.batch).

Outputs (atomic, the refuse/replace rules of every command): compare.csv (one row per bridge x damper x law),
compare.png (grouped bars), report.md (the table, the settings, the compute time), summary.json.

:func:`tuning_jobs` is the scan behind the switching laws' default C_HIGH and C_LOW (``twin compare --tune``:
tuning.csv, tuning.png): nominal bridge, ideal damper limited to the device's rated force, F0 = 2 N,
Fw = ``force_amplitude``.
"""

from __future__ import annotations

import math
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers import registry
from controllers.groundhook import FRICTION_LAWS
from twin.engine.batch import run_batch
from twin.engine.jobs import FrfJob, available_workers
from twin.engine.stepped_sine import SteadyStateCriterion
from twin.outputs.files import atomic_directory, check_output_folder, package_versions, write_csv, write_json
from twin.plant.law_names import PASSIVE, VELOCITY_GROUNDHOOKS
from twin.plant.laws import DEDICATED_PARAMETERS, DEFAULT_HIGH, DEFAULT_LOW, gains_of
from twin.plant.parameters import (DEFAULT_FORCE_AMPLITUDE, check_workers, den_hartog_damping, is_classical_tmd,
                                   require_finite)
from twin.studies.experiment import FORCE_SCALES, LAW_RESIDUAL_FORCE

__all__ = ["CompareRun", "LAWS", "compared_laws", "BRIDGES", "DAMPERS", "compare_jobs", "tuning_jobs", "run_compare",
           "compare_command", "TUNING_RATIOS", "TUNING_LOW_RATIOS", "tuning_family"]

BRIDGES = ("nominal", "lighter", "heavier")
DAMPERS = ("ideal", "mr")


def compared_laws() -> tuple:
    """Returns (label, controller, parameter values) of every law compared: the ``compare`` entry (label,
    values) of every registered law that has one, in the registry's order (looked up now). ``LAWS`` is the
    same, looked up at each access."""
    return tuple((law.compare[0], law.name, dict(law.compare[1])) for law in registry.laws() if law.compare is not None)


def __getattr__(name: str):
    if name == "LAWS":
        return compared_laws()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: The C_HIGH values of the tuning scan: multiples of c2 (damping laws) or of the rated force (friction law).
#: The friction law's scan stops at the rated force: the real damper cannot give more. 'velocity': the two
#: velocity ground hooks, scanned with C_LOW > 0 (:data:`TUNING_LOW_RATIOS`).
TUNING_RATIOS = {"damping": (0.25, 0.5, 1.0, 2.0, 4.0, 8.0), "friction": (0.25, 0.5, 0.75, 1.0),
                 "velocity": (0.5, 1.0, 2.0, 4.0)}
#: The C_LOW values of the tuning scan, in the units of :data:`TUNING_RATIOS`: the velocity ground hooks need
#: C_LOW > 0 (with C_LOW = 0 one coupled mode of the bridge and the TMD, in which xdot_d xdot_1 keeps its sign,
#: is undamped); under the rated force the displacement laws gain from C_LOW > 0 too; the friction law also
#: with a LOW friction of 0.1 x the rated force.
TUNING_LOW_RATIOS = {"damping": (0.0, 0.5, 1.0), "friction": (0.0, 0.1), "velocity": (0.25, 0.5, 1.0)}
VELOCITY_LAWS = VELOCITY_GROUNDHOOKS
COLUMNS = ("bridge", "damper", "law", "controller", "damping_gain", "c_high", "c_low", "gain_unit", "force_amplitude_n",
           "residual_force_n", "max_amplitude_ratio", "frequency_at_max_hz", "change_vs_passive",
           "max_damper_force_n", "exceeds_rated_force", "steady_points", "grid_points", "error")
TUNING_COLUMNS = ("controller", "ratio", "c_high", "gain_unit", "max_amplitude_ratio", "frequency_at_max_hz",
                  "max_damper_force_n", "steady_points", "grid_points", "error", "c_low")


@dataclass(frozen=True)
class CompareRun:
    """Settings of ``twin compare``.

    Attributes:
      quick: coarse grid (0.05 Hz), the laws told the excitation frequency ('known'), dwells of 5-10 s per point
        (passive up to 30 s), as ``twin experiment --quick``; full: 0.02 Hz, the zero-crossing estimator, the
        default dwells of ``twin frf`` (up to 60 s; passive 300 s), the ideal damper's maxima refined.
      df: grid step [Hz] (default 0.05 quick, 0.02 full).
      force_amplitude: Fw [N] on the nominal bridge (scaled on the detuned ones, module docstring).
      workers: threads of the batch engine.
      progress: progress bars on a terminal.
    """

    quick: bool = False
    df: float | None = None
    force_amplitude: float = DEFAULT_FORCE_AMPLITUDE
    workers: int = 1
    progress: bool = True

    def __post_init__(self):
        require_finite("force_amplitude", self.force_amplitude, "N", minimum=0, maximum=2e3)
        if self.df is not None:
            require_finite("df", self.df, "Hz", minimum=0, maximum=0.5)
        check_workers(self.workers)

    @property
    def grid_step(self) -> float:
        """Returns the grid step [Hz]."""
        return self.df if self.df is not None else (0.05 if self.quick else 0.02)

    def criterion_for(self, controller: str):
        """Returns the curve's steady-state criterion (None: FrfJob's default for the controller). Quick: 5-10 s
        for C1-C3 (which start from their predicted steady state with the ideal damper), up to 30 s for the
        passive TMDs and the laws run as stepped sines (the switching laws, and any law without a prediction:
        each point from the previous one)."""
        if not self.quick:
            return None
        longer = registry.get(controller).family == "passive" or _stepped(controller)
        return SteadyStateCriterion(min_dwell=5.0, max_dwell=30.0 if longer else 10.0)


def _stepped(controller: str) -> bool:
    """True for a law compared as a stepped sine (``start='warm'``): the switching laws, and any law that has no
    prediction of its steady state (``Law.start == 'warm'``)."""
    law = registry.get(controller)
    return law.family == "switching" or law.start == "warm"


def _job(run: CompareRun, bridge: str, damper: str, controller: str, values: dict | None = None, **extra) -> FrfJob:
    """The FRF job of one law on one bridge with one damper; ``values``: the law's parameters (its
    ``compare`` values: damping_gain, c_high, c_low, ... as FrfJob fields, the others as law_parameters)."""
    values = dict(values or {})
    fields = {key: values.pop(key) for key in DEDICATED_PARAMETERS if key in values and key != "residual_force"}
    fields.setdefault("damping_gain", 1.0)
    fields.setdefault("frequency_source", "known" if run.quick else "zero_crossings")
    classical = is_classical_tmd(controller, damper)
    return FrfJob(bridge=bridge, design_bridge="nominal", controller=controller,
                  force_amplitude=run.force_amplitude * FORCE_SCALES[bridge],
                  residual_force=0.0 if classical else LAW_RESIDUAL_FORCE, damper=damper, df=run.grid_step,
                  workers=run.workers, refined_peaks=0 if run.quick else 1, criterion=run.criterion_for(controller),
                  start="warm" if _stepped(controller) else None, law_parameters=values, **fields, **extra)


def compare_jobs(run: CompareRun) -> dict:
    """Returns every FRF job, keyed (bridge, damper, law label): each law with each damper it drives
    (``Law.dampers``)."""
    laws = compared_laws()
    return {(bridge, damper, label): _job(run, bridge, damper, controller, values)
            for bridge in BRIDGES for damper in DAMPERS for label, controller, values in laws
            if damper in registry.get(controller).dampers}


def tuning_family(controller: str) -> str:
    """The key of a switching law's scan in :data:`TUNING_RATIOS` and :data:`TUNING_LOW_RATIOS`."""
    if controller in FRICTION_LAWS:
        return "friction"
    return "velocity" if controller in VELOCITY_LAWS else "damping"


def tuning_jobs(run: CompareRun) -> dict:
    """Returns the scan of C_HIGH and C_LOW behind the defaults, keyed (controller, ratio, low ratio): nominal
    bridge, the ideal damper with F0 = 2 N and the device's rated force as its limit (``force_limit='rated'``,
    40 N: the defaults must suit the real device), C_HIGH = ratio x c2 (damping laws) or ratio x the rated force
    (friction law), C_LOW = low ratio x the same scale (:data:`TUNING_RATIOS`, :data:`TUNING_LOW_RATIOS`)."""
    jobs = {}
    for controller in registry.names("switching"):
        family = tuning_family(controller)
        probe = _job(run, "nominal", "ideal", controller)
        scale = (probe.tmd.rated_force if family == "friction"
                 else den_hartog_damping(probe.tmd, probe.design_bridge_parameters))
        for low in TUNING_LOW_RATIOS[family]:
            for ratio in TUNING_RATIOS[family]:
                jobs[(controller, ratio, low)] = _job(run, "nominal", "ideal", controller, c_high=ratio * scale,
                                                      c_low=low * scale, force_limit="rated")
    return jobs


def run_robustly(jobs: dict, nthread: int, progress: bool = False) -> dict:
    """Runs ``jobs`` ({key: FrfJob}) in one batch of the batch engine (twin.engine.batch). A curve that fails (the
    MR-STMD leaves its travel, or diverges: a SimulationError) stops alone (run_batch's ``failures``) and gets
    None and its error; the others run on. Returns {key: (FrfResult or None, error text or None)}."""
    failures = {}
    results = run_batch(list(jobs.values()), nthread=nthread, progress=progress, failures=failures)
    return {key: (result, failures.get(i)) for i, (key, result) in enumerate(zip(jobs, results))}


def _gains(job: FrfJob):
    """(C_HIGH, C_LOW, unit) of a switching law (twin.plant.laws.gains_of), NaN for the other laws."""
    gains = gains_of(job)
    if gains is None:
        return math.nan, math.nan, ""
    return (*gains, "N" if job.controller in FRICTION_LAWS else "N s/m")


def _curve_numbers(result) -> dict:
    """The FRF maximum, its frequency, the largest damper force and the steady points of a curve (NaN, 0 for a
    curve that failed: None)."""
    if result is None:
        return {"max_amplitude_ratio": math.nan, "frequency_at_max_hz": math.nan, "max_damper_force_n": math.nan,
                "steady_points": 0, "grid_points": 0}
    maximum = result.maximum
    return {"max_amplitude_ratio": maximum.amplitude_ratio, "frequency_at_max_hz": maximum.frequency_hz,
            "max_damper_force_n": float(result.column("damper_force_peak_n").max()),
            "steady_points": int(sum(p.steady for p in result.points)), "grid_points": len(result.points)}


def _reference_label() -> str:
    """The label of the row every change is measured against: the passive TMD's (``compare`` of 'passive')."""
    return registry.get(PASSIVE).compare[0]


def _labels(rows: list[dict]) -> list[str]:
    """The laws' labels in the order of the rows."""
    return list(dict.fromkeys(r["law"] for r in rows))


def _rows(jobs: dict, results: dict) -> list[dict]:
    rows = []
    reference = _reference_label()
    for (bridge, damper, label), job in jobs.items():
        result, error = results[(bridge, damper, label)]
        numbers = _curve_numbers(result)
        passive = _curve_numbers(results[(bridge, damper, reference)][0])["max_amplitude_ratio"]
        high, low, unit = _gains(job)
        rows.append({"bridge": bridge, "damper": damper, "law": label, "controller": job.controller,
                     "damping_gain": job.damping_gain, "c_high": high, "c_low": low, "gain_unit": unit,
                     "force_amplitude_n": job.force_amplitude, "residual_force_n": job.residual_force, **numbers,
                     "change_vs_passive": numbers["max_amplitude_ratio"] / passive - 1.0,
                     "exceeds_rated_force": bool(numbers["max_damper_force_n"] > job.tmd.rated_force),
                     "error": error or ""})
    return rows


def _table(rows: list[dict]) -> str:
    """The markdown table: one line per law, X1 k1/Fw (change against passive) and the largest force per case."""
    cases = [(b, d) for d in DAMPERS for b in BRIDGES]
    head = "| law | " + " | ".join(f"{b}, {d}" for b, d in cases) + " |"
    lines = [head, "|---" * (len(cases) + 1) + "|"]
    index = {(r["bridge"], r["damper"], r["law"]): r for r in rows}
    reference = _reference_label()
    for label in _labels(rows):
        cells = []
        for b, d in cases:
            r = index.get((b, d, label))
            if r is None:  # the law does not drive this damper
                cells.append("-")
                continue
            if r["error"]:
                cells.append("left the travel" if "travel" in r["error"] else "failed")
                continue
            change = "" if label == reference else f" ({100 * r['change_vs_passive']:+.0f} %)"
            cells.append(f"{r['max_amplitude_ratio']:.2f}{change}, {r['max_damper_force_n']:.0f} N")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _plot(path: Path, rows: list[dict], title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    index = {(r["bridge"], r["damper"], r["law"]): r for r in rows}
    labels = _labels(rows)
    x = np.arange(len(labels))
    width = 0.27
    fig, axes = plt.subplots(2, 2, figsize=(13, 8), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    for column, damper in enumerate(DAMPERS):
        for k, bridge in enumerate(BRIDGES):
            missing = {"max_amplitude_ratio": math.nan, "max_damper_force_n": math.nan}  # a damper the law cannot drive
            values = [index.get((bridge, damper, label), missing)["max_amplitude_ratio"] for label in labels]
            forces = [index.get((bridge, damper, label), missing)["max_damper_force_n"] for label in labels]
            axes[0, column].bar(x + (k - 1) * width, values, width, label=f"{bridge} bridge")
            for i, value in enumerate(values):
                if not np.isfinite(value) and (bridge, damper, labels[i]) in index:  # the curve did not complete
                    axes[0, column].text(x[i] + (k - 1) * width, 0.5, "left the travel", rotation=90, ha="center",
                                         va="bottom", fontsize=7, color=f"C{k}")
            axes[1, column].bar(x + (k - 1) * width, forces, width, label=f"{bridge} bridge")
        axes[0, column].set_title(f"{'ideal damper (F0 = 2 N)' if damper == 'ideal' else 'real MR damper (eq. 28)'}")
        axes[0, column].set_ylabel("FRF maximum X1 k1 / Fw")
        axes[1, column].set_ylabel("largest damper force [N]")
        axes[1, column].axhline(40.0, color="k", lw=0.8, ls="--")
        axes[1, column].set_xticks(x, labels, rotation=40, ha="right", fontsize=8)
        axes[0, column].grid(axis="y", alpha=0.3)
        axes[1, column].grid(axis="y", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(textwrap.fill(title, 140), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_tuning(path: Path, rows: list[dict]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for controller in dict.fromkeys(r["controller"] for r in rows):
        ax = axes[1 if controller in FRICTION_LAWS else 0]
        for low in sorted({r["low_ratio"] for r in rows if r["controller"] == controller}):
            mine = [r for r in rows if r["controller"] == controller and r["low_ratio"] == low]
            ax.plot([r["ratio"] for r in mine], [r["max_amplitude_ratio"] for r in mine], "o-",
                    label=f"{controller}, C_LOW {low:g}")
    axes[0].set_xlabel("C_HIGH / c2 (Den Hartog, nominal bridge)")
    axes[1].set_xlabel("C_HIGH / rated force (40 N)")
    for ax in axes:
        ax.set_ylabel("FRF maximum X1 k1 / Fw")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("tuning of C_HIGH and C_LOW (in units of the x axis): nominal bridge, ideal damper limited to the "
                 "rated 40 N, F0 = 2 N", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _settings_text(run: CompareRun) -> str:
    grid = f"{run.grid_step:g} Hz grid"
    if run.quick:
        return (f"quick: {grid}, dwells of 5-10 s per point (passive TMD and switching laws up to 30 s, the latter and "
                "the laws without a predicted steady state as stepped sines), C1-C3 told the excitation frequency, no "
                "refinement of the maxima")
    return (f"full: {grid}, dwells up to 60 s (passive 300 s; the switching laws and the laws without a predicted "
            "steady state as stepped sines), C1-C3 with the zero-crossing estimator, the ideal damper's maxima refined")


def run_compare(out: Path, run: CompareRun, tune: bool = False, verbose: bool = True) -> dict:
    """Runs every curve (and with ``tune`` the C_HIGH scan) in one batch; writes compare.csv, compare.png,
    report.md and summary.json (and tuning.csv, tuning.png) into ``out`` atomically; returns the summary."""
    check_output_folder(out, "compare")  # before computing: a folder that holds a user's files is refused
    start = time.perf_counter()
    jobs = compare_jobs(run)
    tuning = tuning_jobs(run) if tune else {}
    every = {("compare", *key): job for key, job in jobs.items()}
    every.update({("tuning", *key): job for key, job in tuning.items()})
    # one batch: a curve that fails (the MR-STMD leaves its travel) stops alone, the others run on
    results = run_robustly(every, run.workers, run.progress)
    wall = time.perf_counter() - start
    rows = _rows(jobs, {key: results[("compare", *key)] for key in jobs})
    tuning_rows = []
    for (controller, ratio, low_ratio), job in tuning.items():
        result, error = results[("tuning", controller, ratio, low_ratio)]
        high, low, unit = _gains(job)
        tuning_rows.append({"controller": controller, "ratio": ratio, "c_high": high, "gain_unit": unit,
                            **_curve_numbers(result), "error": error or "", "c_low": low, "low_ratio": low_ratio})
    settings = _settings_text(run)
    summary = {"settings": settings, "quick": run.quick, "df_hz": run.grid_step,
               "force_amplitude_nominal_n": run.force_amplitude, "force_scales": FORCE_SCALES,
               "residual_force_n": LAW_RESIDUAL_FORCE, "default_c_high": DEFAULT_HIGH,
               "default_c_low": DEFAULT_LOW, "rows": rows,
               "tuning": tuning_rows, "curves": len(every), "workers": run.workers, "wall_time_s": wall,
               "versions": package_versions()}
    table = _table(rows)
    report = (f"# twin compare: the paper's laws beside OpenFAST's switching laws\n\n"
              f"{settings}; Fw = {run.force_amplitude:g} N on the nominal bridge, x {FORCE_SCALES['lighter']:g} "
              f"(lighter) and x {FORCE_SCALES['heavier']:g} (heavier); TMD designed for the nominal bridge; ideal "
              f"damper with F0 = {LAW_RESIDUAL_FORCE:g} N (the classical passive TMD: F0 = 0). {len(every)} FRFs "
              f"in one batch on {run.workers} thread(s): {wall:.0f} s wall time.\n\n"
              "Each cell: FRF maximum X1 k1 / Fw (change against the passive TMD of the same column), largest "
              "damper force.\n\n" + table)
    failed = [r for r in rows if r["error"]] + [r for r in tuning_rows if r["error"]]
    if failed:
        report += "\nCurves that did not complete (no number in the table):\n\n" + "".join(
            f"- {r.get('bridge', 'nominal')}, {r.get('damper', 'ideal')}, {r.get('law', r['controller'])}"
            f"{'' if 'ratio' not in r else ' C_HIGH ratio ' + format(r['ratio'], 'g')}"
            f"{' C_LOW ratio ' + format(r['low_ratio'], 'g') if r.get('low_ratio') else ''}: {r['error']}\n"
            for r in failed)
    with atomic_directory(out, "compare") as staging:
        write_csv(staging / "compare.csv", rows, COLUMNS)
        _plot(staging / "compare.png", rows, f"twin compare ({settings}), {wall:.0f} s")
        if tuning_rows:
            write_csv(staging / "tuning.csv", tuning_rows, TUNING_COLUMNS)
            _plot_tuning(staging / "tuning.png", tuning_rows)
        (staging / "report.md").write_text(report)
        write_json(staging / "summary.json", summary)
    if verbose:
        print(table, end="")
    return summary


def compare_command(args) -> int:
    """``twin compare``: the laws on three bridges, both dampers: compare.csv, compare.png, report.md."""
    run = CompareRun(quick=args.quick, df=args.df, force_amplitude=args.force_amplitude,
                     workers=args.workers if args.workers is not None else available_workers())
    summary = run_compare(Path(args.out), run, tune=args.tune)
    print(f"{summary['curves']} FRFs in {summary['wall_time_s']:.0f} s -> {args.out}")
    return 0
