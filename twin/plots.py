"""Figures of the twin's results, one consistent style, SI units on the axes."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["plot_frf", "plot_mr_damper"]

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


def plot_mr_damper(path: Path, loops: list[dict], title: str) -> None:
    """Saves the MR damper's force against stroke velocity and against stroke at several currents.

    Args:
      path: PNG file.
      loops: from :func:`twin.mr_damper.constant_current_loops` (current [A], stroke [m],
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
