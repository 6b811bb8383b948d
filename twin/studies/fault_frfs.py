"""The FRF study of the faults (docs/faults.md, "FRFs with faults"): the FRF of C2 at gain 0.7 on the nominal
bridge with the real MR damper (FrfJob damper 'mr', eq. 28), healthy and under each permanent fault that has a
meaning in an FRF, with the fail-safe supervisor on and off.

Run it with ``python -m twin.studies.fault_frfs --out docs`` (``--trips``: the supervisor's trips on the
healthy default FRFs instead, :func:`supervisor_trip_check`) (quick grid: 0.05 Hz over the default band, dwells
of 6 s to 30 s; the compute time is written into the table). It writes fault_frfs.csv (one row per case:
the FRF maximum X1 k1/Fw by eq. (28) and its frequency, the largest stroke amplitude, bounded or not, the
supervisor's trips and causes) and fault_frfs.png (the curves).

Left out: controller_crash (a crash from t = 0 holds the initial command, 0 A, for ever: the law never runs,
which is driver_stuck_0A with a frozen command), power_loss (every sensor reads 0, the FRF's own laser and
accelerometer too: eq. (28) has no value), noise_burst (its effect is its rms: a scan, not one case).
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from twin.engine import batch  # noqa: E402
from twin.engine.jobs import FrfJob  # noqa: E402
from twin.engine.stepped_sine import SteadyStateCriterion  # noqa: E402
from controllers.supervisor import REPORTED  # noqa: E402
from twin.outputs.files import write_csv  # noqa: E402
from twin.plant.law_names import C1, C2, PASSIVE  # noqa: E402
from twin.plant.parameters import DEFAULT_FORCE_AMPLITUDE  # noqa: E402
from twin.plant.record import SimulationError  # noqa: E402
from twin.plant.sensors import SensorParameters  # noqa: E402
from twin.studies.experiment import FORCE_SCALES  # noqa: E402

__all__ = ["CASES", "QUICK_DF", "QUICK_CRITERION", "COLUMNS", "SECTION_MARK", "fault_frf_job", "fault_frf_case",
           "fault_frf_study", "markdown_section", "write_section", "supervisor_trip_check", "TRIP_COLUMNS"]

#: The cases: a label and the job's faults (permanent from t = 0, twin.plant.faults.parse_permanent_faults).
CASES = (("healthy", ()), ("lvdt_stuck", ("lvdt_stuck",)), ("lvdt_dropout", ("lvdt_dropout",)),
         ("load_cell_failure", ("load_cell_failure",)), ("driver_stuck_0A", ("driver_stuck_0A",)),
         ("driver_stuck_2A", ("driver_stuck_2A",)))
#: The quick grid step [Hz] and dwell criterion (the semi-active default's, its cap 30 s instead of 60 s).
QUICK_DF = 0.05
QUICK_CRITERION = SteadyStateCriterion(max_dwell=30.0, stationary_blocks=5)
COLUMNS = ("case", "supervisor", "max_amplitude_ratio", "frequency_at_max_hz", "max_stroke_amplitude_mm", "bounded",
           "steady_points", "grid_points", "supervisor_trips", "supervisor_causes", "compute_time_s", "note")


def fault_frf_job(faults=(), supervisor: bool = False, df: float = QUICK_DF,
                  criterion: SteadyStateCriterion = QUICK_CRITERION) -> FrfJob:
    """Returns the study's FRF job: C2 at gain 0.7 on the nominal bridge, the real MR damper, ``faults``."""
    return FrfJob(bridge="nominal", controller=C2, damping_gain=0.7, damper="mr", df=df, criterion=criterion,
                  faults=tuple(faults), supervisor=supervisor)


def fault_frf_case(label: str, job: FrfJob, nthread: int = 2):
    """Runs one case on the batch engine; returns (its row of :data:`COLUMNS`, the FrfResult or None when the
    run went through the MR-STMD's end stops or diverged: unbounded)."""
    start = time.perf_counter()
    row = dict.fromkeys(COLUMNS, "") | {"case": label, "supervisor": "on" if job.supervisor else "off",
                                         "grid_points": len(job.frequencies)}
    try:
        result = batch.run_batch([job], nthread=nthread, progress=False)[0]
    except SimulationError as error:
        result = None
        row.update(bounded="no", note=" ".join(str(error).split())[:200])
    row["compute_time_s"] = round(time.perf_counter() - start, 1)
    if result is not None:
        maximum = result.maximum
        row.update(bounded="yes", max_amplitude_ratio=round(maximum.amplitude_ratio, 3),
                   frequency_at_max_hz=round(maximum.frequency_hz, 3),
                   max_stroke_amplitude_mm=round(1e3 * float(result.column("stroke_amplitude_m").max()), 2),
                   steady_points=int(sum(p.steady for p in result.points)),
                   supervisor_trips="" if result.supervisor_trips is None else sum(result.supervisor_trips),
                   supervisor_causes="; ".join(result.supervisor_causes))
    return row, result


def fault_frf_study(out: Path, df: float = QUICK_DF, criterion: SteadyStateCriterion = QUICK_CRITERION,
                    nthread: int = 2) -> list[dict]:
    """Runs every case with the supervisor off and on; writes ``out``/fault_frfs.csv and fault_frfs.png; returns
    the rows."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows, curves = [], {}
    for supervisor in (False, True):
        for label, faults in CASES:
            row, result = fault_frf_case(label, fault_frf_job(faults, supervisor, df, criterion), nthread)
            rows.append(row)
            curves[label, supervisor] = result
            print(row, flush=True)
    write_csv(out / "fault_frfs.csv", rows, COLUMNS)
    figure, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for ax, supervisor in zip(axes, (False, True)):
        for label, _ in CASES:
            result = curves[label, supervisor]
            if result is None:
                ax.plot([], [], label=f"{label} (unbounded)")
                continue
            ax.plot(result.column("frequency_hz"), result.column("amplitude_ratio"), marker=".",
                    ls="--" if label == "healthy" else "-", lw=2.0 if label == "healthy" else 1.2, label=label)
        ax.set_title(f"supervisor {'on' if supervisor else 'off'}")
        ax.set_xlabel("frequency [Hz]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    axes[0].set_ylabel("X1 k1 / Fw (eq. 28)")
    figure.suptitle(f"C2 at gain 0.7, nominal bridge, real MR damper, permanent faults (quick: df = {df:g} Hz, "
                    f"dwell {criterion.min_dwell:g}-{criterion.max_dwell:g} s)", fontsize=10)
    figure.tight_layout()
    figure.savefig(out / "fault_frfs.png", dpi=110)
    plt.close(figure)
    return rows


TRIP_COLUMNS = ("bridge", "controller", "damping_gain", "grid_points", "supervisor_trips", "tripped_at",
                "supervisor_causes", "max_stroke_amplitude_mm", "max_amplitude_ratio", "compute_time_s",
                "force_amplitude_n")


def supervisor_trip_check(out: Path, df: float = QUICK_DF, nthread: int = 2) -> list[dict]:
    """Does the supervisor trip on the healthy real-damper FRFs? (twin.engine.jobs.SUPERVISOR_DEFAULT: on.) Runs
    `twin frf --damper mr`'s jobs (default band and dwells, grid ``df``) for passive, C1, C2 at gains 1 and 0.7 on
    the nominal, lighter and heavier bridges at the force amplitudes of the paper's experiments (Fw 230 N times
    twin.studies.experiment.FORCE_SCALES) in one batch; writes ``out``/fault_frfs_trips.csv (per curve: the trips,
    where (frequency [Hz]: trips during its dwell, its stroke amplitude [mm]) and their causes, the reported
    stroke beyond the LVDT's range included); returns the rows."""
    jobs = [FrfJob(bridge=bridge, controller=law, damping_gain=gain, damper="mr", df=df, supervisor=True,
                   force_amplitude=DEFAULT_FORCE_AMPLITUDE * FORCE_SCALES[bridge])
            for bridge in ("nominal", "lighter", "heavier") for law in (PASSIVE, C1, C2) for gain in (1.0, 0.7)]
    start = time.perf_counter()
    results = batch.run_batch(jobs, nthread=nthread, progress=False)
    wall = round(time.perf_counter() - start, 1)
    rows = []
    for job, result in zip(jobs, results):
        where = [f"{p.frequency_hz:.2f}: {n} ({1e3 * p.stroke_amplitude_m:.1f} mm)"
                 for p, n in zip(result.points, result.supervisor_trips) if n]
        rows.append({"bridge": job.bridge, "controller": job.controller, "damping_gain": job.damping_gain,
                     "grid_points": len(result.points), "supervisor_trips": sum(result.supervisor_trips),
                     "tripped_at": "; ".join(where), "supervisor_causes": "; ".join(result.supervisor_causes),
                     "max_stroke_amplitude_mm": round(1e3 * float(result.column("stroke_amplitude_m").max()), 2),
                     "max_amplitude_ratio": round(result.maximum.amplitude_ratio, 3), "compute_time_s": wall,
                     "force_amplitude_n": round(job.force_amplitude, 1)})
    Path(out).mkdir(parents=True, exist_ok=True)
    write_csv(Path(out) / "fault_frfs_trips.csv", rows, TRIP_COLUMNS)
    return rows


#: The heading of the study's section in faults.md (twin.studies.faults keeps it when it rewrites the file).
SECTION_MARK = "## FRFs with faults"


def markdown_section(rows, df: float, criterion: SteadyStateCriterion, wall: float) -> str:
    """Returns the study's section of faults.md: what was run, the table, the figure."""
    job = fault_frf_job(df=df, criterion=criterion)
    lines = [SECTION_MARK, "",
             f"Written by `python -m twin.studies.fault_frfs --out docs` (twin/studies/fault_frfs.py). `twin frf "
             f"--damper mr --fault KIND [--no-supervisor]` (FrfJob.faults, FrfJob.supervisor: on by default): the "
             f"fault is present during the whole FRF, from t = 0 of every dwell and segment (in a stepped sine a start time has no meaning), "
             f"on TwinPlant and in the batch engine's real-damper slots alike (the same compiled kernels, bit for bit; "
             f"tests/test_faults_frf.py). C2 at gain 0.7, nominal bridge, Fw = {job.force_amplitude:g} N, the real MR "
             f"damper, X1 k1/Fw by eq. (28). **Quick**: grid {job.fmin:.4g}-{job.fmax:.4g} Hz in steps of {df:g} Hz "
             f"({len(job.frequencies)} points, warm-started in segments of 5 from rest), dwells of "
             f"{criterion.min_dwell:g} s to {criterion.max_dwell:g} s"
             f"{' (the semi-active criterion with its cap halved)' if criterion == QUICK_CRITERION else ''}; "
             f"computed in {wall:.0f} s on the batch engine ({len(rows)} curves one after the other, 2 threads, on "
             "a machine shared with other jobs). Bounded: the run ended without going through the end stops "
             "(at the travel, +-110 mm, docs/end_stops.md) or diverging. Trips: how many times the supervisor fell back (it stays in its passive setting "
             "while a permanent sensor fault lasts). The segments start from rest at "
             f"{', '.join(f'{f:g}' for f in job.frequencies[::batch.REAL_SEGMENT_POINTS])} Hz. The fallback is a "
             "friction damper (a constant current): where the TMD's motion needs less than its yield force it "
             "sticks (the TMD locked to the deck, a stroke of a few mm or less), elsewhere it slides, and its curve "
             "jumps between the two; several of its points are not steady within the quick dwells: a quick grid's "
             "maxima, not a converged FRF.", "",
             "Not run: `controller_crash` (from t = 0 the held command is the initial 0 A for ever: the law never "
             "runs, driver_stuck_0A with a frozen command) and `power_loss` (every sensor reads 0, the FRF's own "
             "laser and accelerometer too: eq. (28) has no value); FrfJob refuses both. `noise_burst:RMS` runs "
             "(its effect depends on its rms; not in this table). The ideal damper of the paper's simulations and "
             "the modal plant (their scope) have no sensors and no current driver: FrfJob refuses faults and the "
             "supervisor there. Held from t = 0, `lvdt_stuck` has no earlier "
             "reading and reads the rest value 0, as `lvdt_dropout` does: the two rows are the same FRF.", "",
             "| fault | supervisor | max X1 k1/Fw | at [Hz] | max stroke [mm] | bounded | steady points | trips | "
             "causes |", "|---|---|---|---|---|---|---|---|---|"]
    def cell(row, name):
        value = row.get(name, "")
        return "-" if value in ("", None) else str(value)

    for row in rows:
        lines.append(f"| {row['case']} | {row['supervisor']} | {cell(row, 'max_amplitude_ratio')} | "
                     f"{cell(row, 'frequency_at_max_hz')} | {cell(row, 'max_stroke_amplitude_mm')} | {row['bounded']} | "
                     f"{cell(row, 'steady_points')}/{row['grid_points']} | {cell(row, 'supervisor_trips')} | "
                     f"{cell(row, 'supervisor_causes')} |")
    for setting in ("off", "on"):
        unbounded = [row["case"] for row in rows if row["supervisor"] == setting and row["bounded"] != "yes"]
        lines.append(f"{'' if setting == 'off' else ' '}Unbounded with the supervisor {setting}: "
                     f"{', '.join(unbounded) or 'none'}.")
    lines[-2:] = ["", lines[-2] + lines[-1]]
    for setting in ("off", "on"):  # the cases whose FRFs end alike (a fault that takes the same signal away)
        groups = {}
        for row in rows:
            if row["supervisor"] == setting and row["bounded"] == "yes":
                key = (row["max_amplitude_ratio"], row["frequency_at_max_hz"], row["max_stroke_amplitude_mm"])
                groups.setdefault(key, []).append(row["case"])
        for cases in groups.values():
            if len(cases) > 1:
                lines[-1] += (f" The same maximum, frequency and largest stroke with the supervisor {setting}: "
                              f"{', '.join(cases)}" + (" (all in the supervisor's passive fallback, one trip per "
                                                       "segment from rest)" if setting == "on" else "") + ".")
    notes = [f"- {row['case']}, supervisor {row['supervisor']}: {row['note']}" for row in rows if row["note"]]
    if notes:
        lines += ["", "Runs that ended early:", "", *notes]
    lines += ["", "![FRFs with permanent faults](fault_frfs.png)", ""]
    return "\n".join(lines)


def trips_section(rows) -> str:
    """Returns the paragraph and table of :func:`supervisor_trip_check`'s rows (how the default was chosen)."""
    tripped = [row for row in rows if int(row["supervisor_trips"])]
    tripped_bridges = sorted({row["bridge"] for row in tripped})
    largest = [float(row["max_stroke_amplitude_mm"]) for row in tripped] or [0.0]
    reported = [row for row in rows if REPORTED in row["supervisor_causes"]]
    forces = ", ".join(dict.fromkeys(f"{row['bridge']} {float(row['force_amplitude_n']):g} N" for row in rows))
    lines = ["### Is the supervisor on by default in FRFs?", "",
             "Yes (`FrfJob.supervisor` None is on with the real damper; `--no-supervisor` turns it off). Written by "
             "`python -m twin.studies.fault_frfs --trips --out docs` (fault_frfs_trips.csv): the healthy default FRFs "
             "of `twin frf --damper mr` (default band and dwells, grid 0.05 Hz) of passive, C1 and C2 at gains 1 and "
             f"0.7 on the nominal, lighter and heavier bridges at the force amplitudes of the paper's experiments "
             f"({forces}: twin.studies.experiment.FORCE_SCALES), {len(rows)} curves in one batch "
             f"({float(rows[0]['compute_time_s']):.0f} s, 2 threads, shared machine). " + (
                 f"It trips on {len(tripped)} of them (bridges: {', '.join(tripped_bridges)}; the largest stroke of a "
                 f"tripped curve: {min(largest):.1f} to {max(largest):.1f} mm)." if tripped else
                 "It never trips, so these FRFs are bit-identical with it on and off.") +
             f" A stroke beyond the LVDT's +-{1e3 * SensorParameters().stroke_range:g} mm range is reported (the "
             f"cause '{REPORTED}', no trip: {len(reported)} of the curves); only a reading held at its rail for a "
             "TMD period trips it (controllers.supervisor, check 3). At a uniform 230 N the lighter and heavier "
             "bridges' strokes reach 50-100 mm: reported, no trip, and C1 and C2 on the lighter bridge drive the "
             "MR-STMD to its end stops near 3.59 Hz with and without the supervisor (the laws' amplitude estimates read "
             "the clipped LVDT).", "",
             "| bridge | law | gain | trips | at [Hz]: trips (stroke) | causes |", "|---|---|---|---|---|---|"]
    for row in rows:
        lines.append(f"| {row['bridge']} | {row['controller']} | {row['damping_gain']} | {row['supervisor_trips']} | "
                     f"{row['tripped_at'] or '-'} | {row['supervisor_causes'] or '-'} |")
    return "\n".join(lines + [""])


def write_section(faults_md: Path, section: str) -> None:
    """Puts ``section`` into faults.md in place of its previous version (or at its end)."""
    text = faults_md.read_text(encoding="utf-8") if faults_md.exists() else "# Faults and the fail-safe supervisor\n\n"
    if SECTION_MARK in text:
        text = text[:text.index(SECTION_MARK)]
    faults_md.write_text(text.rstrip("\n") + "\n\n" + section, encoding="utf-8")


def _trips_text(out: Path) -> str:
    """The trips' section from ``out``/fault_frfs_trips.csv, or '' when it has not been written."""
    path = out / "fault_frfs_trips.csv"
    if not path.exists():
        return ""
    with open(path, newline="") as handle:
        return "\n" + trips_section(list(csv.DictReader(handle)))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs", help="output folder (default docs)")
    parser.add_argument("--df", type=float, default=QUICK_DF, help=f"grid step [Hz] (default {QUICK_DF:g}, quick)")
    parser.add_argument("--trips", action="store_true",
                        help="instead: count the supervisor's trips on the healthy default FRFs (fault_frfs_trips.csv)")
    parser.add_argument("--section-only", action="store_true",
                        help="only rewrite faults.md's section from the folder's fault_frfs.csv (its compute times)")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    if args.section_only:
        with open(Path(args.out) / "fault_frfs.csv", newline="") as handle:
            rows = list(csv.DictReader(handle))
        wall = sum(float(row["compute_time_s"]) for row in rows)
        write_section(Path(args.out) / "faults.md", markdown_section(rows, args.df, QUICK_CRITERION, wall)
                      + _trips_text(Path(args.out)))
        return 0
    if args.trips:
        rows = supervisor_trip_check(Path(args.out), df=args.df)
        print(f"{sum(r['supervisor_trips'] for r in rows)} trips in {len(rows)} FRFs, "
              f"{time.perf_counter() - start:.0f} s -> {args.out}/fault_frfs_trips.csv")
        return 0
    rows = fault_frf_study(Path(args.out), df=args.df)
    wall = time.perf_counter() - start
    write_section(Path(args.out) / "faults.md", markdown_section(rows, args.df, QUICK_CRITERION, wall)
                  + _trips_text(Path(args.out)))
    print(f"fault FRF study in {wall:.0f} s -> {args.out}/fault_frfs.csv, fault_frfs.png, faults.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
