"""Reruns every built-in scenario in full and prints the table of docs/scenarios.md; copies its figures.

    python docs/regenerate_scenarios.py [--out DIR]

Each scenario runs as ``twin run NAME --out DIR/NAME`` would (the whole duration, the twin at 1 ms); the
table's measures are the summary's, over the window from ``outputs.measure_from_s`` to the end, and the
wall time is this machine's. The figures docs/scenarios.md shows are copied into docs/scenarios/.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

from twin.studies.run import write_run
from twin.plant.scenarios import list_scenarios, load_scenario

FIGURES = ("bridge_drift_passive", "bridge_drift_c2", "chirp_passive", "wolgograd_c2")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="folder for the runs (default: a temporary one)")
    args = parser.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix="scenarios."))
    docs = Path(__file__).resolve().parent / "scenarios"
    print("| scenario | window from [s] | max x1 [mm] | rms x1 [mm] | max stroke [mm] | max damper force [N] | run |")
    print("|---|---|---|---|---|---|---|")
    for name, _ in list_scenarios():
        summary = write_run(load_scenario(name), out / name)
        m, t = summary["measures"], summary["timings"]
        print(f"| `{name}` | {m['window_start_s']:g} | {1e3 * m['max_abs_x1_m']:.4g} | {1e3 * m['rms_x1_m']:.4g} | "
              f"{1e3 * m['max_abs_stroke_m']:.4g} | {m['max_abs_damper_force_n']:.4g} | "
              f"{t['simulated_s']:g} s in {t['simulation_wall_s']:.1f} s |", flush=True)
        if name in FIGURES:
            shutil.copyfile(out / name / "time_histories.png", docs / f"{name}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
