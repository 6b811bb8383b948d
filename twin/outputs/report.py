"""The report of ``twin paper``: ``DIR/index.html``, which opens from disk with no server.

It shows every figure of the folder with a caption, the table of the paper's claims against the
twin's numbers (from ``summary.json``), the parameters used, and the meshcat animation of the
default view scenario (``animation.html`` beside it, embedded and linked relatively). It adds the
figures that need one time-domain run: the FRF of C2 with the passive and uncontrolled references,
the time histories of x1 and x_d, force tracking and the force-displacement loop of that run.

Everything is read from the finished folder (``summary.json``, ``curves/*.csv``, ``*.png``), so the
report does not depend on how the sweep engine produced them.
"""

from __future__ import annotations

import csv
import html
import json
import math
from dataclasses import fields, replace
from pathlib import Path

from twin.engine.stepped_sine import FrfPoint, FrfResult
from twin.engine.jobs import FrfJob, closed_form_references
from twin.outputs import view
from twin.outputs.files import atomic_write_text
from twin.plant.law_names import C2, PASSIVE
from twin.plant.parameters import (ShakerParameters, SimulationSettings, TmdParameters, as_dict, bridge_preset,
                                   den_hartog_damping)

__all__ = ["write_report", "read_curve", "CAPTIONS"]

#: Captions of the figures ``twin paper`` writes (any other PNG in the folder gets its file name).
CAPTIONS = {
    "fig8_frf.png": "Figure 8 of the paper: amplitude ratio X1 k1/Fw (eq. 27) of the passive TMD (1.0 c2, no "
                    "residual force), C1, C2 and C3 at damping gain 1 and 0.7 with F0 = 2 N, nominal bridge, ideal "
                    "damper (8). Dotted lines: the edges f_cl, f_cu of C1's unconstrained band.",
    "fig9_equivalent.png": "Figure 9: desired stiffness k_des (2) and damping c_des (5) against frequency, with the "
                           "equivalent stiffness (17) and damping (18) of the simulated loops of C1, C2 and C3 at "
                           "damping gain 0.7, F0 = 2 N.",
    "fig10_loops.png": "Figure 10: force-displacement loops in steady state at 2.86 Hz (negative k_des) and 3.50 Hz "
                       "(positive k_des), C1, C2 and C3 at damping gain 0.7, F0 = 2 N.",
    "fig11_residual_force.png": "Figure 11: C1 (dashed) and C2 (solid) with residual forces F0 = 0, 2 and 4 N at "
                                "damping gain 0.7 and 0.5, against the passive TMD.",
    "fig_force_amplitude.png": "The main comparison (passive, C1, C2 at damping gain 0.7) with the disturbing force "
                               "Fw halved and doubled: with the ideal damper the FRF depends on Fw through F0/Fw only.",
    "fig_frf_references.png": "C2 at damping gain 0.7, F0 = 2 N (the twin, grid points) with the twin's passive TMD "
                              "and the exact linear references: the passive TMD 1.0 c2 and the uncontrolled bridge "
                              "(MR-STMD locked to the deck).",
    "fig_time_histories.png": "Time histories of the animated run (from rest): the deck displacement x1 and the "
                              "stroke x_d; the damper force f and the disturbing force F.",
    "fig_force_tracking.png": "Force tracking in the animated run, last second: the controller's desired force f_des "
                              "and the ideal damper's force f_act, clipped (7) where f_des would push and held at "
                              "the residual force F0 (8) where f_des is smaller.",
    "fig_run_loop.png": "Force-displacement loop of the last two excitation periods of the animated run.",
}
_ORDER = ("fig8_frf.png", "fig_frf_references.png", "fig9_equivalent.png", "fig10_loops.png",
          "fig11_residual_force.png", "fig_force_amplitude.png", "fig_time_histories.png", "fig_force_tracking.png",
          "fig_run_loop.png")
_FULL_ANIMATION = 10.0  # s, the default scenario; 5 s for a --quick run
_FIELDS = {f.name: f.type for f in fields(FrfPoint)}


def curve_file(key: str) -> str:
    """Returns the CSV file name ``twin paper`` gives the curve ``key`` (e.g. 'C2 beta=0.7 F0=2 Fw=230')."""
    return key.replace(" ", "_").replace("=", "") + ".csv"


def read_curve(path: Path) -> FrfResult:
    """Returns the FRF stored in a curve CSV (grid points only; refined peaks are not stored there)."""
    points = []
    with open(path, newline="") as handle:
        for row in csv.DictReader(handle):
            values = {}
            for name, text in row.items():
                if _FIELDS.get(name) == "bool":
                    values[name] = text == "True"
                elif _FIELDS.get(name) == "int":
                    values[name] = int(text) if text != "" else 0
                elif name in _FIELDS:
                    values[name] = float(text) if text != "" else math.nan
            points.append(FrfPoint(**values))
    return FrfResult(points=points)


def _key(controller, beta, f0, fw) -> str:
    return f"{controller} beta={beta:g} F0={f0:g} Fw={fw:g}"


def _frf_references_figure(folder: Path, force_amplitude: float) -> bool:
    from twin.outputs.plots import frf_figure, save_figure  # matplotlib: loaded only when a figure is drawn

    c2, passive = (folder / "curves" / curve_file(_key(*k, force_amplitude)) for k in ((C2, 0.7, 2.0),
                                                                                        (PASSIVE, 1.0, 0.0)))
    if not c2.is_file():
        return False
    result = read_curve(c2)
    job = FrfJob(force_amplitude=force_amplitude)
    frequencies = result.column("frequency_hz")
    references = closed_form_references(job, frequencies)
    references[0] = ("uncontrolled: MR-STMD locked (exact)",) + references[0][1:]
    if passive.is_file():
        twin_passive = read_curve(passive)
        references.append(("passive TMD 1.0 $c_2$ (twin)", twin_passive.column("frequency_hz"),
                           twin_passive.column("amplitude_ratio"), {"color": "0.3", "marker": ".", "ls": ":"}))
    save_figure(frf_figure(result, f"C2, damping gain 0.7, $F_0$ = 2 N, nominal bridge, ideal damper, Fw = "
                                   f"{force_amplitude:g} N", references), folder / "fig_frf_references.png")
    return True


def _run_figures(folder: Path, force_amplitude: float, duration: float) -> str:
    """Runs the default view scenario; writes animation.html and its figures; returns its description."""
    from twin.outputs.plots import (force_displacement_figure, force_tracking_figure, save_figure,
                                    time_histories_figure)

    scenario = view.DEFAULT_SCENARIO
    scenario = replace(scenario, duration=duration, force_amplitude=force_amplitude)
    _, _, record, commands = view.write_html(folder / "animation.html", scenario)
    save_figure(time_histories_figure(record, scenario.description), folder / "fig_time_histories.png")
    save_figure(force_tracking_figure(commands.time, commands.command, record.damper_force,
                                      f"{scenario.controller}, ideal damper, $F_0$ = {scenario.residual_force:g} N, "
                                      f"{scenario.frequency_hz:g} Hz"), folder / "fig_force_tracking.png")
    keep = record.time >= record.time[-1] - 2.0 / scenario.frequency_hz
    save_figure(force_displacement_figure([(f"{record.time[keep][0]:.1f}-{record.time[-1]:.1f} s", record.stroke[keep],
                                            record.damper_force[keep])],
                                          f"{scenario.controller} at {scenario.frequency_hz:g} Hz"),
                folder / "fig_run_loop.png")
    return view.caption(scenario, view.DEFAULT_MAGNIFICATION)


def _table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "\n".join("<tr>" + "".join(f"<td>{cell}</td>" for cell in row) + "</tr>" for row in rows)
    return f"<table>\n<tr>{head}</tr>\n{body}\n</table>"


def _number(value, digits: int = 4) -> str:
    if value is None:  # a NaN in summary.json
        return "-"
    if isinstance(value, bool):
        return html.escape(str(value))
    if isinstance(value, (int, float)):
        return f"{value:.{digits}g}" if math.isfinite(value) else "-"
    return html.escape(str(value))


def _parameters() -> list[list[str]]:
    bridge, tmd = bridge_preset("nominal"), TmdParameters()
    rows = []
    for group, values in as_dict(bridge, tmd, ShakerParameters(), SimulationSettings()).items():
        for name, value in values.items():
            rows.append([html.escape(group), html.escape(name), _number(value, 6)])
    derived = {"bridge natural frequency f1 [Hz]": bridge.natural_frequency,
               "bridge modal damping c1 [N s/m]": bridge.modal_damping,
               "MR-STMD natural frequency [Hz]": tmd.natural_frequency,
               "Den Hartog damping c2 [N s/m]": den_hartog_damping(tmd)}
    rows += [["derived", html.escape(name), _number(value, 6)] for name, value in derived.items()]
    return rows


_STYLE = """body {font: 14px/1.45 sans-serif; max-width: 1100px; margin: 1em auto; padding: 0 1em; color: #222;}
table {border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 12px;}
td, th {border: 1px solid #ccc; padding: 3px 6px; vertical-align: top; text-align: left;}
th {background: #f0f0f0;} .no {color: #b00; font-weight: bold;}
figure {margin: 1.5em 0;} figure img {max-width: 100%; border: 1px solid #ddd;}
figcaption {font-size: 13px; color: #444;} iframe {width: 100%; height: 520px; border: 1px solid #ddd;}"""


def write_report(folder: Path, summary: dict | None = None, *, animation_duration: float | None = None) -> Path:
    """Writes ``folder/index.html`` (and the animation and run figures it shows); returns its path.

    Args:
      folder: a finished ``twin paper`` folder (summary.json, curves/, figures).
      summary: the summary (default: read from folder/summary.json).
      animation_duration: simulated time of the animated run [s] (default 10 s, 5 s for a quick run).
    """
    folder = Path(folder)
    if summary is None:
        summary = json.loads((folder / "summary.json").read_text())
    settings = summary.get("settings", {})
    force_amplitude = settings.get("force_amplitude_n", 230.0)
    if animation_duration is None:
        animation_duration = _FULL_ANIMATION / 2 if settings.get("quick") else _FULL_ANIMATION
    _frf_references_figure(folder, force_amplitude)
    animation_caption = _run_figures(folder, force_amplitude, animation_duration)

    parts = ["<h1>MR-STMD digital twin: reproduction of Weber &amp; Maslanka (2014)</h1>",
             "<p>" + html.escape(", ".join(f"{k} = {v}" for k, v in settings.items())) +
             (f"; wall time {summary['wall_time_s']:.0f} s" if "wall_time_s" in summary else "") + "</p>"]
    claims = summary.get("claims", [])
    if claims:
        held = sum(c["holds"] for c in claims)
        parts.append(f"<h2>The paper's claims against the twin ({held} of {len(claims)} hold)</h2>")
        parts.append(_table(["claim (docs/model.md §7)", "twin", "holds", "evidence"],
                            [[html.escape(c["claim"]), html.escape(str(c["twin"])),
                              "yes" if c["holds"] else '<span class="no">no</span>', html.escape(str(c["evidence"]))]
                             for c in claims]))
    curves = summary.get("curves", {})
    if curves:
        parts.append("<h2>Curves</h2>")
        parts.append(_table(["curve", "max X1 k1/Fw", "at [Hz]", "improvement over passive", "f_cl [Hz]", "f_cu [Hz]",
                             "max damper force [N]", "guard points", "unsteady points"],
                            [[html.escape(key), _number(r.get("max_amplitude_ratio")),
                              _number(r.get("frequency_at_max_hz")),
                              _number(100 * r["improvement_over_passive"], 3) + " %"
                              if isinstance(r.get("improvement_over_passive"), (int, float)) else "-",
                              _number(r.get("f_cl_hz")), _number(r.get("f_cu_hz")),
                              _number(r.get("max_damper_force_n")),
                              _number(r.get("guard_active_points")), _number(r.get("unsteady_points"))]
                             for key, r in curves.items()]))
    parts.append("<h2>Figures</h2>")
    pngs = sorted(p.name for p in folder.glob("*.png"))
    for name in [n for n in _ORDER if n in pngs] + [n for n in pngs if n not in _ORDER]:
        caption = CAPTIONS.get(name, name.removesuffix(".png").replace("_", " "))
        parts.append(f'<figure><img src="{html.escape(name)}" alt="{html.escape(name)}">'
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    parts.append("<h2>Animation</h2>")
    parts.append(f'<p>{html.escape(animation_caption)} <a href="animation.html">Open it on its own page</a> '
                 "(drag to turn, scroll to zoom; the controls at the top right pause and scrub it).</p>")
    parts.append('<iframe src="animation.html" title="animation of the twin"></iframe>')
    parts.append("<h2>Parameters</h2><p>The nominal presets of twin/plant/parameters.py (SI units), as used by every "
                 "curve; the run's own settings are listed at the top.</p>")
    parts.append(_table(["group", "parameter", "value"], _parameters()))
    versions = summary.get("versions", {})
    if versions:
        parts.append("<p>Versions: " + html.escape(", ".join(f"{k} {v}" for k, v in versions.items())) + "</p>")
    page = ("<!DOCTYPE html>\n<html>\n<head><meta charset=\"utf-8\"><title>MR-STMD twin report</title>"
            f"<style>{_STYLE}</style></head>\n<body>\n" + "\n".join(parts) + "\n</body>\n</html>\n")
    index = folder / "index.html"
    atomic_write_text(index, page)
    return index
