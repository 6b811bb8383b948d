"""Figures of the twin's results, one consistent style, SI units on the axes."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from twin.plant.law_names import C1, C2, COLOURS, PASSIVE  # noqa: E402

__all__ = ["plot_frf", "plot_time_histories", "plot_force_tracking", "plot_force_displacement",
           "plot_mr_damper", "plot_experiment_frfs", "plot_force_tracking_cases", "plot_transient"]

STYLE = {"figure.dpi": 120, "axes.grid": True, "grid.alpha": 0.3, "font.size": 9, "legend.fontsize": 8}


def plot_frf(path: Path, result, title: str, references: list[tuple[str, np.ndarray, np.ndarray, dict]]) -> None:
    """Saves the FRF (amplitude ratio; stroke and damper force; the deck's acceleration amplitude
    (2 pi f)^2 X1) with thin reference curves.

    Args:
      path: PNG file.
      result: :class:`twin.engine.stepped_sine.FrfResult`.
      title: figure title (says which Fw was used).
      references: (label, frequency_hz, amplitude_ratio, matplotlib kwargs) drawn as thin lines.
    """
    with plt.rc_context(STYLE):
        fig, (ax, ax_stroke, ax_acc) = plt.subplots(3, 1, figsize=(7.0, 7.8), sharex=True,
                                                    gridspec_kw={"height_ratios": [2.2, 1, 1]})
        for label, f, ratio, style in references:
            ax.plot(f, ratio, lw=0.9, label=label, zorder=3, **style)  # on top: the twin hides nothing
        f = result.column("frequency_hz")
        ax.plot(f, result.column("amplitude_ratio"), "o-", ms=2.5, lw=1.4, color="C3", alpha=0.8, label="MuJoCo twin",
                zorder=2)
        contact = result.column("stop_contacts") > 0  # the points whose MR-STMD hit its end stops
        if contact.any():
            ax.plot(f[contact], result.column("amplitude_ratio")[contact], "x", ms=5, color="k", zorder=4,
                    label=f"in contact with the end stops ({int(contact.sum())} points)")
        for i, peak in enumerate(sorted(result.peaks, key=lambda p: p.frequency_hz)):
            ax.plot(peak.frequency_hz, peak.amplitude_ratio, "k^", ms=5)
            ax.annotate(f"{peak.amplitude_ratio:.2f} at {peak.frequency_hz:.3f} Hz",
                        (peak.frequency_hz, peak.amplitude_ratio), textcoords="offset points",
                        xytext=(-8, 8) if i % 2 == 0 else (8, 8), ha="right" if i % 2 == 0 else "left")
        # A sharp reference (the locked MR-STMD peaks near 126) would flatten the curve of interest.
        top = 1.6 * max(result.maximum.amplitude_ratio, 1e-12)
        if any(np.nanmax(ratio) > top for _, _, ratio, _ in references):
            ax.set_ylim(0, top)
            ax.text(0.01, 0.97, "references clipped at the top", transform=ax.transAxes, va="top", fontsize=7,
                    color="0.4")
        ax.set_ylabel(r"$X_1 k_1 / F_w$  (eq. 27)  [-]")
        ax.set_title(title)
        ax.legend(loc="upper right")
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
        fig.savefig(path)
        plt.close(fig)


def plot_mr_damper(path: Path, loops: list[dict], title: str) -> None:
    """Saves the MR damper's force against stroke velocity and against stroke at several currents.

    Args:
      path: PNG file.
      loops: from :func:`twin.plant.mr_damper.constant_current_loops` (current [A], stroke [m],
        stroke_velocity [m/s], force [N]).
      title: figure title (says the stroke amplitude and frequency).
    """
    with plt.rc_context(STYLE):
        fig, (ax_v, ax_x) = plt.subplots(1, 2, figsize=(8.0, 3.6), sharey=True)
        for i, loop in enumerate(loops):
            color = plt.cm.viridis(i / max(1, len(loops) - 1))
            label = f"{loop['current']:g} A"
            ax_v.plot(np.asarray(loop["stroke_velocity"]), loop["force"], color=color, lw=1.2, label=label)
            ax_x.plot(1e3 * np.asarray(loop["stroke"]), loop["force"], color=color, lw=1.2, label=label)
        ax_v.set_xlabel(r"stroke velocity $\dot x_d$ [m/s]")
        ax_v.set_ylabel("damper force at the mass [N]")
        ax_x.set_xlabel("stroke $x_d$ [mm]")
        ax_v.legend(title="coil current", loc="upper left")
        fig.suptitle(title)
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)


def plot_experiment_frfs(path: Path, curves: dict, bridges, key, title: str) -> None:
    """Saves the experiments' FRFs (figures 14, 17, 18): passive 1.0 c2, C1 and C2 at damping gain 1
    (left) and 0.7 (right), real MR damper (solid, eq. 28) and ideal damper (8) (thin dashed).

    Args:
      path: PNG file.
      curves: {key: (FrfResult, seconds)}.
      bridges: bridge names, one row each.
      key: function (bridge, damper, law, beta) -> curve key.
      title: figure title (says Fw).
    """
    colours = COLOURS
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(len(bridges), 2, figsize=(9.5, 3.6 * len(bridges)), sharey="row", squeeze=False)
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
        fig.savefig(path)
        plt.close(fig)


def plot_force_tracking_cases(path: Path, cases: list[dict], title: str) -> None:
    """Saves force tracking records (figures 15, 16, 19): per case, desired, clipped and actual force
    against time, the force against the stroke, and the current.

    Args:
      path: PNG file.
      cases: from :func:`twin.studies.experiment.tracking_case` (with 'record').
      title: figure title.
    """
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(len(cases), 3, figsize=(11.0, 2.6 * len(cases)), squeeze=False)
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
        fig.savefig(path)
        plt.close(fig)


def plot_transient(path: Path, transients: dict, title: str) -> None:
    """Saves the transient runs: deck displacement, stroke, excitation and estimated frequency, current.

    Args:
      path: PNG file.
      transients: {law: result of :func:`twin.studies.experiment.transient_run`}.
      title: figure title.
    """
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(3, 1, figsize=(9.0, 7.0), sharex=True)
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
        fig.savefig(path)
        plt.close(fig)


def plot_time_histories(path: Path, time, deck_displacement, stroke, title: str) -> None:
    """Saves the time histories of the deck displacement x1 and the stroke x_d (in mm against s).

    Args:
      path: PNG file.
      time: [s]; deck_displacement: x1 [m]; stroke: x_d [m] (e.g. from a :class:`twin.plant.record.Record`).
      title: figure title (says what ran).
    """
    with plt.rc_context(STYLE):
        fig, (ax_deck, ax_stroke) = plt.subplots(2, 1, figsize=(7.0, 4.6), sharex=True)
        ax_deck.plot(time, 1e3 * np.asarray(deck_displacement), color="C0", lw=0.9)
        ax_deck.set_ylabel("deck $x_1$ [mm]")
        ax_deck.set_title(title)
        ax_stroke.plot(time, 1e3 * np.asarray(stroke), color="C3", lw=0.9)
        ax_stroke.set_ylabel("stroke $x_d$ [mm]")
        ax_stroke.set_xlabel("time [s]")
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)


def plot_force_tracking(path: Path, time, desired_force, actual_force, title: str, last_seconds: float = 1.0) -> None:
    """Saves the desired force f_des and the damper force f_act against time, over the last seconds.

    Args:
      path: PNG file.
      time: [s]; desired_force: f_des [N] (the controller's command); actual_force: f_act [N].
      title: figure title.
      last_seconds: length of the window shown at the end of the run [s] (a few cycles stay legible).
    """
    time, desired, actual = (np.asarray(a, dtype=float) for a in (time, desired_force, actual_force))
    keep = time >= time[-1] - last_seconds
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(7.0, 3.2))
        ax.plot(time[keep], actual[keep], color="C3", lw=1.6, label="damper $f_{act}$")
        ax.plot(time[keep], desired[keep], "k--", lw=0.9, label="desired $f_{des}$")  # on top: both stay visible
        ax.axhline(0, color="0.5", lw=0.6)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("force [N]")
        ax.set_title(title)
        ax.legend(loc="upper right")
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)


def plot_force_displacement(path: Path, loops: list[tuple[str, np.ndarray, np.ndarray]], title: str) -> None:
    """Saves force-displacement loops: damper force f_act [N] against the stroke x_d [mm].

    Args:
      path: PNG file.
      loops: (label, stroke [m], force [N]) per loop, e.g. the last cycles of a steady run.
      title: figure title.
    """
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(4.8, 4.0))
        for i, (label, stroke, force) in enumerate(loops):
            ax.plot(1e3 * np.asarray(stroke), force, color=f"C{(3 + i) % 10}", lw=1.0, label=label)
        ax.axhline(0, color="0.5", lw=0.6)
        ax.axvline(0, color="0.5", lw=0.6)
        ax.set_xlabel("stroke $x_d$ [mm]")
        ax.set_ylabel("damper force $f_{act}$ [N]")
        ax.set_title(title)
        ax.legend(loc="upper left")
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
