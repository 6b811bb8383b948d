"""Figures of the twin's results, one consistent style, SI units on the axes.

Each ``*_figure`` function builds and returns a :class:`matplotlib.figure.Figure` (the object-oriented API: no
pyplot state, no GUI backend, so it works headless and in a notebook alike); :func:`save_figure` writes one as
the PNG the commands write. The same function draws a command's PNG and the Python API's ``.plot()``.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from twin.plant.law_names import C1, C2, COLOURS, PASSIVE

__all__ = ["STYLE", "save_figure", "place_apart", "frf_figure", "time_histories_figure", "force_tracking_figure",
           "force_displacement_figure", "mr_damper_figure", "experiment_frfs_figure", "force_tracking_cases_figure",
           "transient_figure"]

STYLE = {"figure.dpi": 120, "axes.grid": True, "grid.alpha": 0.3, "font.size": 9, "legend.fontsize": 8}


def save_figure(figure: Figure, path: Path) -> None:
    """Writes ``figure`` as a PNG file (in the figures' style, at its own dpi)."""
    with matplotlib.rc_context(STYLE):
        figure.savefig(path)


def frf_figure(result, title: str, references: list[tuple[str, np.ndarray, np.ndarray, dict]]) -> Figure:
    """Returns the FRF figure: the amplitude ratio X1 k1 / Fw (eq. 27) with thin reference curves; the stroke
    amplitude and the peak damper force; the deck's acceleration amplitude (2 pi f)^2 X1.

    Args:
      result: The stepped-sine FRF (its grid points and refined peaks).
      title: Figure title (says which Fw was used).
      references: (label, frequency [Hz], amplitude ratio [-], matplotlib keyword arguments), drawn as thin
        lines.

    Returns:
      A Figure of three axes sharing the frequency axis [Hz]; the peak labels do not overlap.
    """
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(7.0, 7.8))
        ax, ax_stroke, ax_acc = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": [2.2, 1, 1]})
        for label, f, ratio, style in references:
            ax.plot(f, ratio, lw=0.9, label=label, zorder=3, **style)  # on top: the twin hides nothing
        f = result.column("frequency_hz")
        ax.plot(f, result.column("amplitude_ratio"), "o-", ms=2.5, lw=1.4, color="C3", alpha=0.8, label="MuJoCo twin",
                zorder=2)
        contact = result.column("stop_contacts") > 0  # the points whose MR-STMD hit its end stops
        if contact.any():
            ax.plot(f[contact], result.column("amplitude_ratio")[contact], "x", ms=5, color="k", zorder=4,
                    label=f"in contact with the end stops ({int(contact.sum())} points)")
        labels = []
        for i, peak in enumerate(sorted(result.peaks, key=lambda p: p.frequency_hz)):
            ax.plot(peak.frequency_hz, peak.amplitude_ratio, "k^", ms=5)
            labels.append(ax.annotate(f"{peak.amplitude_ratio:.2f} at {peak.frequency_hz:.3f} Hz",
                                      (peak.frequency_hz, peak.amplitude_ratio), textcoords="offset points",
                                      xytext=(-8, 8) if i % 2 == 0 else (8, 8), ha="right" if i % 2 == 0 else "left"))
        # A sharp reference (the locked MR-STMD peaks near 126) would flatten the curve of interest.
        top = 1.6 * max(result.maximum.amplitude_ratio, 1e-12)
        notes = []
        if any(np.nanmax(ratio) > top for _, _, ratio, _ in references):
            ax.set_ylim(0, top)
            notes = [ax.text(0.01, 0.97, "references clipped at the top", transform=ax.transAxes, va="top", fontsize=7,
                             color="0.4")]
        ax.set_ylabel(r"$X_1 k_1 / F_w$  (eq. 27)  [-]")
        ax.set_title(title)
        legend = ax.legend(loc="upper right")
        ax_stroke.plot(f, 1e3 * result.column("stroke_amplitude_m"), "-", color="C0", label="stroke amplitude $X_d$")
        ax_stroke.set_ylabel("$X_d$ [mm]", color="C0")
        ax_force = ax_stroke.twinx()
        force = result.column("damper_force_peak_n")
        kilo = np.nanmax(np.abs(force), initial=0.0) >= 1e4  # forces in kN where they are large
        ax_force.plot(f, force / 1e3 if kilo else force, "--", color="C2", label="peak damper force")
        ax_force.set_ylabel(f"peak damper force [{'kN' if kilo else 'N'}]", color="C2")
        ax_acc.plot(f, (2 * np.pi * f) ** 2 * result.column("deck_amplitude_m"), "-", color="C4")
        ax_acc.set_ylabel("deck acceleration\namplitude [m/s$^2$]", color="C4")
        ax_acc.set_xlabel("excitation frequency [Hz]")
        fig.tight_layout()
        place_apart(labels, [legend, *notes])  # after the layout: the boxes as drawn
    return fig


def place_apart(labels, obstacles=(), gap: float = 2.0, tries: int = 40) -> None:
    """Places each annotation of ``labels`` (in their order) where its drawn box overlaps neither the boxes of
    ``obstacles`` nor those of the labels placed before it, inside its axes where it can: where it is if it
    collides with nothing, else the first free place of: its mirror image on the other side of its point,
    below its point (on either side), then up and down in steps of its own height plus ``gap`` [points].

    Args:
      labels: matplotlib annotations placed with an offset in points (``textcoords="offset points"``), all of
        one figure.
      obstacles: artists the labels must not cover (a legend, a note); one that is not drawn is skipped.
      gap: space between a moved label and what it would have covered [points].
      tries: steps up and down before a label is left at its first place (a figure too crowded to hold it).
    """
    placed = [a.get_window_extent() for a in obstacles if a.get_visible()]
    for label in labels:
        first, ha = label.xyann, label.get_ha()
        height = label.get_window_extent().height * 72.0 / label.figure.dpi + gap
        mirror = {"left": "right", "right": "left"}.get(ha, ha)
        sides = ((first[0], ha), (-first[0], mirror))
        rises = [first[1], -first[1] - height + gap] + [first[1] + sign * k * height for k in range(1, tries + 1)
                                                        for sign in (1, -1)]
        candidates = [((x, y), alignment) for y in rises for x, alignment in sides]
        frame = label.axes.get_window_extent() if label.axes is not None else None
        free = []
        for offset, alignment in candidates:
            label.xyann = offset
            label.set_ha(alignment)
            box = label.get_window_extent()
            if not any(box.overlaps(other) for other in placed):
                free.append((offset, alignment))
                if frame is None or frame.contains(box.x0, box.y0) and frame.contains(box.x1, box.y1):
                    break  # free and inside the axes
        else:  # none inside the axes: the first free place, or (too crowded) where it was
            offset, alignment = free[0] if free else (first, ha)
            label.xyann = offset
            label.set_ha(alignment)
        placed.append(label.get_window_extent())


def mr_damper_figure(loops: list[dict], title: str) -> Figure:
    """Returns the MR damper's force against stroke velocity and against stroke at several currents.

    Args:
      loops: From :func:`twin.plant.mr_damper.constant_current_loops` (current [A], stroke [m], stroke_velocity [m/s],
        force [N]).
      title: Figure title (says the stroke amplitude and frequency).
    """
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(8.0, 3.6))
        ax_v, ax_x = fig.subplots(1, 2, sharey=True)
        viridis = matplotlib.colormaps["viridis"]
        for i, loop in enumerate(loops):
            color = viridis(i / max(1, len(loops) - 1))
            label = f"{loop['current']:g} A"
            ax_v.plot(np.asarray(loop["stroke_velocity"]), loop["force"], color=color, lw=1.2, label=label)
            ax_x.plot(1e3 * np.asarray(loop["stroke"]), loop["force"], color=color, lw=1.2, label=label)
        ax_v.set_xlabel(r"stroke velocity $\dot x_d$ [m/s]")
        ax_v.set_ylabel("damper force at the mass [N]")
        ax_x.set_xlabel("stroke $x_d$ [mm]")
        ax_v.legend(title="coil current", loc="upper left")
        fig.suptitle(title)
        fig.tight_layout()
    return fig


def experiment_frfs_figure(curves: dict, bridges, key, title: str) -> Figure:
    """Returns the experiments' FRFs (figures 14, 17, 18): passive 1.0 c2, C1 and C2 at damping gain 1
    (left) and 0.7 (right), real MR damper (solid, eq. 28) and ideal damper (8) (thin dashed).

    Args:
      curves: {key: (FrfResult, seconds)}.
      bridges: Bridge names, one row each.
      key: (bridge, damper, law, beta) -> curve key.
      title: Figure title (says Fw).
    """
    colours = COLOURS
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(9.5, 3.6 * len(bridges)))
        axes = fig.subplots(len(bridges), 2, sharey="row", squeeze=False)
        for row, bridge in zip(axes, bridges):
            for ax, beta in zip(row, (1.0, 0.7)):
                for law, b in ((PASSIVE, 1.0), (C1, beta), (C2, beta)):
                    label = "passive TMD 1.0 $c_2$" if law == PASSIVE else f"{law}, gain {b:g}"
                    for damper, style in (("mr", {"lw": 1.4, "marker": "o", "ms": 2.5}),
                                          ("ideal", {"lw": 0.8, "ls": "--"})):
                        result = curves[key(bridge, damper, law, b)][0]
                        ax.plot(result.column("frequency_hz"), result.column("amplitude_ratio"), color=colours[law],
                                label=label if damper == "mr" else None, **style)
                ax.set_title(f"{bridge} bridge, damping gain {beta:g}")
                ax.set_xlabel("excitation frequency [Hz]")
                ax.legend(loc="upper right")
            row[0].set_ylabel(r"$X_1/X_{1,static}$  [-]")
        fig.suptitle(title)
        fig.tight_layout()
    return fig


def force_tracking_cases_figure(cases: list[dict], title: str) -> Figure:
    """Returns force tracking records (figures 15, 16, 19): per case, desired, clipped and actual force
    against time, the force against the stroke, and the current.

    Args:
      cases: From :func:`twin.studies.experiment.tracking_case` (with 'record').
      title: Figure title.
    """
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(11.0, 2.6 * len(cases)))
        axes = fig.subplots(len(cases), 3, squeeze=False)
        for (ax_t, ax_x, ax_i), case in zip(axes, cases):
            r = case["record"]
            t = r["time"]
            ax_t.plot(t, r["desired_force"], color="0.6", lw=0.8, label="$f_{des}$ (1)")
            ax_t.plot(t, r["clipped_force"], color="k", lw=1.0, ls="--", label="$f_{clip}$ (7)")
            ax_t.plot(t, r["measured_damper_force"], color="C3", lw=1.0, label="$f_{act}$ (load cell)")
            ax_t.set_ylabel("force [N]")
            ax_t.set_title(f"{case['bridge']}, {case['frequency_hz']:.2f} Hz, {case['law']}", fontsize=9)
            ax_x.plot(1e3 * r["stroke"], r["clipped_force"], color="k", lw=0.9, ls="--", label="$f_{clip}$")
            ax_x.plot(1e3 * r["stroke"], r["damper_force"], color="C3", lw=1.0, label="$f_{act}$")
            mr = case["mr"]
            ax_x.set_title(f"$k_{{des}}$ = {mr['desired_stiffness_n_per_m']:.0f}, $k_{{equiv}}$ = "
                           f"{mr['equivalent_stiffness_n_per_m']:.0f} N/m (17)", fontsize=8)
            ax_x.set_ylabel("force [N]")
            ax_i.plot(t, r["current_command"], color="0.5", lw=0.8, label="command")
            ax_i.plot(t, r["coil_current"], color="C0", lw=1.1, label="coil current")
            ax_i.axhline(0, color="k", lw=0.5)
            e = mr["errors_vs_ideal_damper"]
            ax_i.set_title(f"error vs (8): rms {e['rms']:.1f} N, FTE(a) {e['rms_a']:.1f}, FTE(b) {e['rms_b']:.1f}",
                           fontsize=8)
            ax_i.set_ylabel("current [A]")
        for ax, label in zip(axes[-1], ("time [s]", "stroke $x_d$ [mm]", "time [s]")):
            ax.set_xlabel(label)
        for ax in axes[0]:
            ax.legend(loc="upper right", fontsize=7)
        fig.suptitle(title)
        fig.tight_layout(rect=(0, 0, 1, 0.98))
    return fig


def transient_figure(transients: dict, title: str) -> Figure:
    """Returns the transient runs: deck displacement, stroke, excitation and estimated frequency.

    Args:
      transients: {law: result of :func:`twin.studies.experiment.transient_run`}.
      title: Figure title.
    """
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(9.0, 7.0))
        axes = fig.subplots(3, 1, sharex=True)
        for i, (law, result) in enumerate(transients.items()):
            s = result["signals"]
            axes[0].plot(s["time"], 1e3 * s["deck_displacement"], lw=0.6, color=f"C{i}", label=f"$x_1$, {law}")
            axes[1].plot(s["time"], 1e3 * s["stroke"], lw=0.6, color=f"C{i}", label=f"$x_d$, {law}")
            axes[2].plot(s["time"], s["estimated_hz"], lw=1.2, color=f"C{i}", label=f"estimated, {law}")
        first = next(iter(transients.values()))["signals"]
        axes[2].plot(first["time"], first["excitation_hz"], color="k", lw=0.9, ls="--", label="excitation")
        axes[0].set_ylabel("deck $x_1$ [mm]")
        axes[1].set_ylabel("stroke $x_d$ [mm]")
        axes[2].set_ylabel("frequency [Hz]")
        axes[2].set_xlabel("time [s]")
        for ax in axes:
            ax.legend(loc="upper right", fontsize=7)
        fig.suptitle(title)
        fig.tight_layout()
    return fig


def time_histories_figure(record, title: str, excitation_frequency=None, bridge_frequency=None) -> Figure:
    """Returns the time histories of a run: the deck displacement x1 and the stroke x_d; the damper force f and
    the disturbing force F; for a time-varying frequency (chirp, drift, stepped sine) the instantaneous
    amplitude of x1 (its peaks) and the frequencies.

    Args:
      record: The run's signals (a twin.plant.record.Record: time [s], deck_displacement [m], stroke [m],
        damper_force [N], disturbing_force [N]).
      title: Figure title (says what ran; wrapped at 100 characters).
      excitation_frequency: The excitation's instantaneous frequency at each sample [Hz] (NaN where there is
        none), or None; the third axes is drawn where it varies, or where ``bridge_frequency`` is given.
      bridge_frequency: The bridge's own frequency sqrt(k1 / m1(t)) / 2 pi at each sample [Hz] (a bridge whose
        modal mass changes), drawn dashed beside the excitation frequency; None: none.

    Returns:
      A Figure of two or three axes sharing the time axis [s].
    """
    varying = excitation_frequency is not None and bool(np.any(np.isfinite(excitation_frequency))) and (
        np.nanmax(excitation_frequency) > np.nanmin(excitation_frequency) or bridge_frequency is not None)
    rows = 3 if varying else 2
    t = record.time
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(7.5, 2.3 * rows + 0.6))
        axes = fig.subplots(rows, 1, sharex=True)
        ax = axes[0]
        ax.plot(t, 1e3 * record.stroke, lw=0.6, color="C1", alpha=0.8, label="stroke $x_d$")
        ax.plot(t, 1e3 * record.deck_displacement, lw=0.6, color="C0", label="deck $x_1$")
        ax.set_ylabel("displacement [mm]")
        ax.legend(loc="upper right")
        ax.set_title("\n".join(line for part in title.split("\n") for line in textwrap.wrap(part, 100)), fontsize=8)
        ax = axes[1]
        largest = max(np.max(np.abs(record.disturbing_force), initial=0.0),
                      np.max(np.abs(record.damper_force), initial=0.0))
        scale, unit = (1e-3, "kN") if largest >= 1e4 else (1.0, "N")  # forces in kN where they are large
        ax.plot(t, scale * record.disturbing_force, lw=0.5, color="0.5", label="disturbing force $F$")
        ax.plot(t, scale * record.damper_force, lw=0.6, color="C2", label="damper force $f$")
        ax.set_ylabel(f"force [{unit}]")
        ax.legend(loc="upper right")
        if varying:
            ax = axes[2]
            from scipy.signal import find_peaks  # scipy.signal costs about 1 s to import: only for this panel

            peaks, _ = find_peaks(np.abs(record.deck_displacement))
            ax.plot(t[peaks], 1e3 * np.abs(record.deck_displacement[peaks]), lw=0.9, color="C0",
                    label="amplitude of $x_1$ (its peaks)")
            ax.set_ylabel("$|x_1|$ amplitude [mm]", color="C0")
            ax_f = ax.twinx()
            ax_f.plot(t, excitation_frequency, lw=0.9, color="C3", label="excitation frequency")
            if bridge_frequency is not None:
                ax_f.plot(t, bridge_frequency, "--", lw=0.9, color="k", label=r"bridge $\sqrt{k_1/m_1(t)}/2\pi$")
            ax_f.set_ylabel("frequency [Hz]", color="C3")
            ax_f.legend(loc="center right")
            ax_f.grid(False)
        axes[-1].set_xlabel("time [s]")
        fig.tight_layout()
    return fig


def force_tracking_figure(time, desired_force, actual_force, title: str, last_seconds: float = 1.0) -> Figure:
    """Returns the desired force f_des and the damper force f_act against time, over the last seconds.

    Args:
      time: Sample times [s].
      desired_force: f_des [N] (the controller's command).
      actual_force: f_act [N].
      title: Figure title.
      last_seconds: Length of the window shown at the end of the run [s] (a few cycles stay legible).
    """
    time, desired, actual = (np.asarray(a, dtype=float) for a in (time, desired_force, actual_force))
    keep = time >= time[-1] - last_seconds
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(7.0, 3.2))
        ax = fig.subplots()
        ax.plot(time[keep], actual[keep], color="C3", lw=1.6, label="damper $f_{act}$")
        ax.plot(time[keep], desired[keep], "k--", lw=0.9, label="desired $f_{des}$")  # on top: both stay visible
        ax.axhline(0, color="0.5", lw=0.6)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("force [N]")
        ax.set_title(title)
        ax.legend(loc="upper right")
        fig.tight_layout()
    return fig


def force_displacement_figure(loops: list[tuple[str, np.ndarray, np.ndarray]], title: str) -> Figure:
    """Returns force-displacement loops: damper force f_act [N] against the stroke x_d [mm].

    Args:
      loops: (label, stroke [m], force [N]) per loop, e.g. the last cycles of a steady run.
      title: Figure title.
    """
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=(4.8, 4.0))
        ax = fig.subplots()
        for i, (label, stroke, force) in enumerate(loops):
            ax.plot(1e3 * np.asarray(stroke), force, color=f"C{(3 + i) % 10}", lw=1.0, label=label)
        ax.axhline(0, color="0.5", lw=0.6)
        ax.axvline(0, color="0.5", lw=0.6)
        ax.set_xlabel("stroke $x_d$ [mm]")
        ax.set_ylabel("damper force $f_{act}$ [N]")
        ax.set_title(title)
        ax.legend(loc="upper left")
        fig.tight_layout()
    return fig
