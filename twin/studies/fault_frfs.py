"""The FRF study of the faults (docs/faults.md, "FRFs with faults"): the FRF of C2 at gain 0.7 on the nominal
bridge with the real MR damper (FrfJob damper 'mr', eq. 28), healthy and under each permanent fault that has a
meaning in an FRF, with the fail-safe supervisor on and off.

Run it with ``python -m twin.studies.fault_frfs --out docs`` (quick grid: 0.05 Hz over the default band, dwells
of 6 s to 30 s; the compute time is written into the table). It writes fault_frfs.csv (one row per case:
the FRF maximum X1 k1/Fw by eq. (28) and its frequency, the largest stroke amplitude, bounded or not, the
supervisor's trips and causes) and fault_frfs.png (the curves).

Left out: controller_crash (a crash from t = 0 holds the initial command, 0 A, for ever: the law never runs,
which is driver_stuck_0A with a frozen command), power_loss (every sensor reads 0, the FRF's own laser and
accelerometer too: eq. (28) has no value), noise_burst (its effect is its rms: a scan, not one case).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from twin.engine import batch  # noqa: E402
from twin.engine.jobs import FrfJob  # noqa: E402
from twin.engine.stepped_sine import SteadyStateCriterion  # noqa: E402
from twin.outputs.files import write_csv  # noqa: E402
from twin.plant.record import SimulationError  # noqa: E402

__all__ = ["CASES", "QUICK_DF", "QUICK_CRITERION", "COLUMNS", "fault_frf_job", "fault_frf_case", "fault_frf_study"]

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
    return FrfJob(bridge="nominal", controller="C2", damping_gain=0.7, damper="mr", df=df, criterion=criterion,
                  faults=tuple(faults), supervisor=supervisor)


def fault_frf_case(label: str, job: FrfJob, nthread: int = 2):
    """Runs one case on the batch engine; returns (its row of :data:`COLUMNS`, the FrfResult or None when the
    run left the MR-STMD's travel or diverged: unbounded)."""
    start = time.perf_counter()
    row = {"case": label, "supervisor": "on" if job.supervisor else "off", "grid_points": len(job.frequencies),
           "note": ""}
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
                ax.plot([], [], label=f"{label} (left its travel)")
                continue
            ax.plot(result.column("frequency_hz"), result.column("amplitude_ratio"), marker=".",
                    ls="--" if label == "healthy" else "-", lw=2.0 if label == "healthy" else 1.2, label=label)
        ax.set_title(f"supervisor {'on' if supervisor else 'off'}")
        ax.set_xlabel("frequency [Hz]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("X1 k1 / Fw (eq. 28)")
    axes[1].legend(fontsize=8)
    figure.suptitle(f"C2 at gain 0.7, nominal bridge, real MR damper, permanent faults (quick: df = {df:g} Hz, "
                    f"dwell {criterion.min_dwell:g}-{criterion.max_dwell:g} s)", fontsize=10)
    figure.tight_layout()
    figure.savefig(out / "fault_frfs.png", dpi=110)
    plt.close(figure)
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs", help="output folder (default docs)")
    parser.add_argument("--df", type=float, default=QUICK_DF, help=f"grid step [Hz] (default {QUICK_DF:g}, quick)")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    fault_frf_study(Path(args.out), df=args.df)
    print(f"fault FRF study in {time.perf_counter() - start:.0f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
