"""The fault study: every built-in fault scenario (``twin/scenario_files/fault_*.toml``) with and without the
fail-safe supervisor, as a table (docs/faults.md and docs/faults.csv).

Run it with ``python -m twin.studies.faults --out docs`` (about a minute on one core). For each fault and each
setting (supervisor on, off) it runs the scenario on the MuJoCo twin and reports the deck's rms and peak
displacement over the 5 s before the fault and over the last 5 s of the fault (the fault's steady state;
a noise burst: its last 5 s) and over the run's last 5 s, the largest stroke from the fault on, whether the response stays bounded (the stroke
inside the range the device stands for, the end stops holding it at its travel, twin.plant.record.check_travel, and
no divergence: the run ends without a SimulationError), and when the supervisor fell back to its passive setting and came back to the law.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

from twin.engine.factory import build_plant, fallback_current
from twin.plant.record import SimulationError
from twin.plant.scenarios import list_scenarios, load_scenario, make_excitation

__all__ = ["FAULT_SCENARIOS", "fault_row", "fault_table", "COLUMNS", "WINDOW", "design_stroke_scan",
           "SCAN_FREQUENCIES", "SCAN_STROKES"]

#: The built-in fault scenarios, one per fault kind.
FAULT_SCENARIOS = tuple(name for name, _ in list_scenarios() if name.startswith("fault_"))
#: Length of the windows before and under the fault [s].
WINDOW = 5.0
COLUMNS = ("scenario", "kind", "supervisor", "fault_start_s", "deck_rms_before_mm", "deck_peak_before_mm",
           "deck_rms_fault_mm", "deck_peak_fault_mm", "stroke_rms_fault_mm", "deck_rms_end_mm", "max_stroke_mm", "bounded", "fallback_at_s", "back_to_law_at_s",
           "causes", "note")


def fault_row(name: str, supervisor: bool, duration: float | None = None) -> dict:
    """Runs one fault scenario (supervisor on or off) and returns its row of :data:`COLUMNS` (SI units as named)."""
    scenario = load_scenario(name, {"supervisor.enabled": supervisor})
    if duration is not None:
        scenario = scenario.override({"duration_s": duration})
    fault = scenario.faults[0]
    plant = build_plant(scenario)
    excitation = make_excitation(scenario)
    note = ""
    try:
        record = plant.run_excitation(excitation, scenario.duration)
        bounded = True
    except SimulationError as error:
        record, bounded, note = None, False, str(error)
    row = {"scenario": name, "kind": fault.kind, "supervisor": "on" if supervisor else "off",
           "fault_start_s": fault.start, "bounded": "yes" if bounded else "no", "note": note}
    if record is not None:
        t, x1, xd = record.time, record.deck_displacement, record.stroke
        end = min(fault.end, scenario.duration)
        for label, (a, b) in (("before", (fault.start - WINDOW, fault.start)), ("fault", (end - WINDOW, end))):
            window = (t >= a - 1e-9) & (t < b - 1e-9)
            row[f"deck_rms_{label}_mm"] = 1e3 * float(np.sqrt(np.mean(x1[window] ** 2)))
            row[f"deck_peak_{label}_mm"] = 1e3 * float(np.max(np.abs(x1[window])))
        row["stroke_rms_fault_mm"] = 1e3 * float(np.sqrt(np.mean(xd[window] ** 2)))
        last = t >= scenario.duration - WINDOW - 1e-9
        row["deck_rms_end_mm"] = 1e3 * float(np.sqrt(np.mean(x1[last] ** 2)))
        row["max_stroke_mm"] = 1e3 * float(np.max(np.abs(xd[t >= fault.start - 1e-9])))
    watch = plant.supervisor
    if watch is not None:
        events = watch.events
        falls = [e for e in events if e[1] == "fallback"]
        backs = [e for e in events if e[1] == "law"]
        row["fallback_at_s"] = falls[0][0] if falls else math.nan
        row["back_to_law_at_s"] = backs[-1][0] if backs and backs[-1][0] > (falls[0][0] if falls else 0) else math.nan
        row["causes"] = "; ".join(watch.causes)
    return row


#: The excitation frequencies [Hz] and the supervisor's design strokes [m] of :func:`design_stroke_scan`.
SCAN_FREQUENCIES = (2.92, 3.12, 3.3)
SCAN_STROKES = (0.005, 0.010, 0.020, 0.040)


def design_stroke_scan() -> list[dict]:
    """Returns, for the stuck LVDT (fault_lvdt_stuck) at each of :data:`SCAN_FREQUENCIES`, the deck's and the
    stroke's rms over the 5 s before the fault and the last 5 s of the run with the supervisor's constant
    friction designed for each of :data:`SCAN_STROKES` (``supervisor.design_stroke_m``, ``supervisor.scheduled =
    false``), with its friction scheduled on the laser's deck amplitude (the default; design stroke 'scheduled')
    and without the supervisor (design stroke None)."""
    rows = []
    for frequency in SCAN_FREQUENCIES:
        for stroke in (*SCAN_STROKES, "scheduled", None):
            overrides = {"excitation.frequency_hz": frequency}
            if stroke is None:
                overrides |= {"supervisor.enabled": False}
            elif stroke != "scheduled":
                overrides |= {"supervisor.design_stroke_m": stroke, "supervisor.scheduled": False}
            scenario = load_scenario("fault_lvdt_stuck", overrides)
            constant = stroke not in (None, "scheduled")
            row = {"frequency_hz": frequency, "design_stroke_mm": 1e3 * stroke if constant else stroke,
                   "fallback_current_a": fallback_current(scenario) if constant else None}
            try:
                record = build_plant(scenario).run_excitation(make_excitation(scenario), scenario.duration)
            except SimulationError:
                rows.append(row | {"bounded": "no"})
                continue
            t = record.time
            before = (t >= 10.0 - 1e-9) & (t < 15.0 - 1e-9)
            last = t >= scenario.duration - WINDOW - 1e-9
            for name, signal in (("deck", record.deck_displacement), ("stroke", record.stroke)):
                row[f"{name}_rms_before_mm"] = 1e3 * float(np.sqrt(np.mean(signal[before] ** 2)))
                row[f"{name}_rms_end_mm"] = 1e3 * float(np.sqrt(np.mean(signal[last] ** 2)))
            rows.append(row | {"bounded": "yes"})
    return rows


def fault_table(duration: float | None = None) -> list[dict]:
    """Returns the rows of every fault scenario, supervisor on and off."""
    return [fault_row(name, supervisor, duration) for name in FAULT_SCENARIOS for supervisor in (True, False)]


def _cell(value, digits=3):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def write(out: Path, rows: list[dict], wall: float, scan: list[dict] | None = None, scan_wall: float = 0.0) -> None:
    """Writes out/faults.csv and out/faults.md (and out/faults_design_stroke.csv with the scan)."""
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "faults.csv", "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({key: row.get(key, "") for key in COLUMNS})
    scenario = load_scenario(FAULT_SCENARIOS[0])
    lines = [
        "# Faults and the fail-safe supervisor",
        "",
        "Written by `python -m twin.studies.faults --out docs` (twin/studies/faults.py). Every built-in fault scenario "
        "(`twin scenarios`: fault_*): C2 at damping gain 0.7 through the real MR damper (force tracking, sensors), "
        "nominal bridge, Fw = 230 N at 2.92 Hz, the fault from t = 15 s, a run of 35 s, with the fail-safe "
        "supervisor (on, the default) and without it (`supervisor.enabled = false`). Deck x1 rms and peak over the 5 s "
        "before the fault and over the fault's last 5 s (the noise burst: 20-25 s; the others: 30-35 s) and over the run's last "
        "5 s (30-35 s: after the noise burst, under the other faults); the largest stroke from the fault on; bounded: the stroke stayed inside the range the device stands "
        f"for (the end stops at its travel, +-{1e3 * scenario.tmd.travel:g} mm, holding the mass: docs/end_stops.md) and the run "
        "did not diverge. The supervisor's passive setting: "
        f"{fallback_current(scenario):.3f} A (friction giving Den Hartog's c2 at a 20 mm stroke) where no sensor "
        "gives the stroke's amplitude, else friction scheduled on it (from the LVDT, or the laser; controllers."
        "supervisor). Fallback/back: the times the supervisor switched to it and (last) back to the law.",
        "",
        f"Computed in {wall:.0f} s ({len(rows)} runs of 35 s simulated, one process, on a machine shared with other jobs).",
        "",
        "| fault | supervisor | x1 rms before [mm] | x1 peak before [mm] | x1 rms under fault [mm] | x1 peak under fault "
        "[mm] | stroke rms under fault [mm] | x1 rms at the end [mm] | max stroke [mm] | bounded | fallback at [s] | "
        "back to law at [s] | cause |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append("| " + " | ".join([r["kind"], r["supervisor"], _cell(r.get("deck_rms_before_mm")),
                                        _cell(r.get("deck_peak_before_mm")), _cell(r.get("deck_rms_fault_mm")),
                                        _cell(r.get("deck_peak_fault_mm")), _cell(r.get("stroke_rms_fault_mm")),
                                        _cell(r.get("deck_rms_end_mm")), _cell(r.get("max_stroke_mm")),
                                        r["bounded"], _cell(r.get("fallback_at_s"), 5),
                                        _cell(r.get("back_to_law_at_s"), 5), r.get("causes", "") or "-"]) + " |")
    notes = [r for r in rows if r.get("note")]
    if notes:
        lines += ["", "Runs that ended early:", ""] + [f"- {r['kind']}, supervisor {r['supervisor']}: {r['note']}"
                                                      for r in notes]
    if scan:
        columns = list(dict.fromkeys(key for row in scan for key in row))
        with open(out / "faults_design_stroke.csv", "w", newline="", encoding="utf-8") as handle:
            writer = csv.DictWriter(handle, fieldnames=columns)
            writer.writeheader()
            for row in scan:
                writer.writerow({key: row.get(key, "") for key in columns})
        lines += [
            "", "## The passive setting's design stroke", "",
            "The stuck LVDT (fault_lvdt_stuck) at three excitation frequencies (2.92 Hz: the lower natural frequency "
            "of the undamped coupled system, 2.93 Hz; 3.12 Hz: the bridge with the TMD locked; 3.3 Hz: near the "
            "upper one, 3.32 Hz), with the supervisor's constant friction designed for c_eq = c2 at a stroke of 5 "
            "to 40 mm (`supervisor.design_stroke_m`, `supervisor.scheduled = false`), with its friction scheduled "
            "on the laser's deck amplitude (scheduled: the default, which needs no design stroke while the laser "
            "works) and without the supervisor (-). A constant friction is right at one amplitude only: too little "
            "and the stroke grows, too much and the TMD sticks to the deck. Deck and stroke rms over 10-15 s (the "
            "law, before the fault) and over 30-35 s (the fallback). "
            f"Computed in {scan_wall:.0f} s ({len(scan)} runs of 35 s; faults_design_stroke.csv).", "",
            "| f [Hz] | design stroke [mm] | fallback [A] | x1 rms before [mm] | x1 rms end [mm] | stroke rms before "
            "[mm] | stroke rms end [mm] | bounded |",
            "|---|---|---|---|---|---|---|---|"]
        for r in scan:
            lines.append("| " + " | ".join([_cell(r["frequency_hz"]), _cell(r["design_stroke_mm"]),
                                            _cell(r["fallback_current_a"]), _cell(r.get("deck_rms_before_mm")),
                                            _cell(r.get("deck_rms_end_mm")), _cell(r.get("stroke_rms_before_mm")),
                                            _cell(r.get("stroke_rms_end_mm")), r["bounded"]]) + " |")
    previous = (out / "faults.md").read_text(encoding="utf-8") if (out / "faults.md").exists() else ""
    frfs = "## FRFs with faults"  # the FRF study's section (twin.studies.fault_frfs.SECTION_MARK) stays
    kept = "\n" + previous[previous.index(frfs):] if frfs in previous else ""
    (out / "faults.md").write_text("\n".join(lines) + "\n" + kept, encoding="utf-8")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m twin.studies.faults", description=__doc__.split("\n")[0])
    parser.add_argument("--out", default="docs", help="folder of faults.md and faults.csv (default docs)")
    parser.add_argument("--duration", type=float, default=None, help="simulated time per run [s] (default: 35 s)")
    parser.add_argument("--no-scan", action="store_true", help="without the design stroke scan")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    rows = fault_table(args.duration)
    wall = time.perf_counter() - start
    scan = None if args.no_scan else design_stroke_scan()
    write(Path(args.out), rows, wall, scan, time.perf_counter() - start - wall)
    for r in rows:
        print({k: _cell(v) for k, v in r.items() if k != "note"})
    print(f"{len(rows)} runs in {wall:.1f} s -> {args.out}/faults.md")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
