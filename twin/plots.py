"""Figures of the twin's results, one consistent style, SI units on the axes."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["plot_frf", "plot_time_histories", "plot_force_tracking", "plot_force_displacement"]

STYLE = {"figure.dpi": 120, "axes.grid": True, "grid.alpha": 0.3, "font.size": 9, "legend.fontsize": 8}


def plot_frf(path: Path, result, title: str, references: list[tuple[str, np.ndarray, np.ndarray, dict]]) -> None:
    """Saves the FRF (amplitude ratio, stroke and damper force) with thin reference curves.

    Args:
      path: PNG file.
      result: :class:`twin.frf.FrfResult`.
      title: figure title (says which Fw was used).
      references: (label, frequency_hz, amplitude_ratio, matplotlib kwargs) drawn as thin lines.
    """
    with plt.rc_context(STYLE):
        fig, (ax, ax_stroke) = plt.subplots(2, 1, figsize=(7.0, 6.2), sharex=True,
                                            gridspec_kw={"height_ratios": [2.2, 1]})
        for label, f, ratio, style in references:
            ax.plot(f, ratio, lw=0.9, label=label, zorder=3, **style)  # on top: the twin hides nothing
        f = result.column("frequency_hz")
        ax.plot(f, result.column("amplitude_ratio"), "o-", ms=2.5, lw=1.4, color="C3", alpha=0.8, label="MuJoCo twin",
                zorder=2)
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
        ax_force.plot(f, result.column("damper_force_peak_n"), "--", color="C2", label="peak damper force")
        ax_force.set_ylabel("peak damper force [N]", color="C2")
        ax_stroke.set_xlabel("excitation frequency [Hz]")
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)


def plot_time_histories(path: Path, time, deck_displacement, stroke, title: str) -> None:
    """Saves the time histories of the deck displacement x1 and the stroke x_d (in mm against s).

    Args:
      path: PNG file.
      time: [s]; deck_displacement: x1 [m]; stroke: x_d [m] (e.g. from a :class:`twin.simulation.Record`).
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
