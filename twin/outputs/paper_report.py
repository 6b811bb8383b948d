"""Tables, claims and figures of ``twin paper`` (docs/model.md §7, simulation part)."""

from __future__ import annotations

import math

import numpy as np

from controllers import registry
from twin.plant.law_names import C1, C2, C3, COLOURS, PASSIVE
from twin.plant.parameters import bridge_preset

__all__ = ["summarize", "claims_markdown", "write_figures"]

_BAND_TOLERANCE = 5e-3  # C1 = C2 = C3 inside the band: largest relative difference allowed


def _key(controller, beta, f0, fw):
    return f"{controller} beta={beta:g} F0={f0:g} Fw={fw:g}"


def unconstrained(result, residual_force: float) -> np.ndarray:
    """Returns per grid point whether no constraint acts on the desired force (docs/model.md §3, case 1 of (17)):
    F0 <= Fc_des - |k_des| X_d, with Fc_des = (pi/4) c_des omega_w X_d (4)."""
    k = result.column("desired_stiffness_n_per_m")
    c = result.column("desired_damping_n_s_per_m")
    omega = 2 * np.pi * result.column("estimated_frequency_hz")
    x = result.column("stroke_amplitude_m")
    friction = np.pi / 4 * c * omega * x
    return residual_force <= friction - np.abs(k) * x


def band_edges(result, residual_force: float) -> tuple[float, float]:
    """Returns (f_cl, f_cu) [Hz]: the unconstrained band around the bridge's f1 on the grid."""
    f = result.column("frequency_hz")
    free = unconstrained(result, residual_force)
    centre = int(np.argmin(np.abs(f - bridge_preset("nominal").natural_frequency)))
    if not free[centre]:
        return math.nan, math.nan
    low = high = centre
    while low > 0 and free[low - 1]:
        low -= 1
    while high < len(f) - 1 and free[high + 1]:
        high += 1
    return float(f[low]), float(f[high])


def _outside_band(c1, c2, residual_force: float) -> tuple[float, float, int]:
    """Returns (mean of C2/C1 - 1, share of points with C2 < C1, count) over the points outside C1's
    unconstrained band [f_cl, f_cu]."""
    f = c1.column("frequency_hz")
    low, high = band_edges(c1, residual_force)
    outside = (f < low) | (f > high) if math.isfinite(low) else np.ones(len(f), bool)
    if not outside.any():
        return math.nan, math.nan, 0
    change = c2.column("amplitude_ratio")[outside] / c1.column("amplitude_ratio")[outside] - 1
    return float(np.mean(change)), float(np.mean(change < 0)), int(outside.sum())


def summarize(run, jobs, curves, loops, wall) -> dict:
    """Returns the summary: per curve maxima and improvements, band edges, loops, claims, timings."""
    fw = run.force_amplitude
    rows = {}
    for key, (result, seconds) in curves.items():
        job = jobs[key]
        passive = curves[_key(PASSIVE, 1.0, 0.0, job.force_amplitude)][0]
        maximum = result.maximum
        row = {"controller": job.controller, "damping_gain": job.damping_gain, "residual_force_n": job.residual_force,
               "force_amplitude_n": job.force_amplitude, "max_amplitude_ratio": maximum.amplitude_ratio,
               "frequency_at_max_hz": maximum.frequency_hz,
               "improvement_over_passive": 1 - maximum.amplitude_ratio / passive.maximum.amplitude_ratio,
               "max_damper_force_n": float(result.column("damper_force_peak_n").max()),
               "max_stroke_amplitude_m": float(result.column("stroke_amplitude_m").max()),
               "guard_active_points": int(sum(p.guard_active for p in result.points)),
               "unsteady_points": int(sum(not p.steady for p in result.points)), "wall_time_s": seconds}
        if registry.get(job.controller).family == "paper":
            row["f_cl_hz"], row["f_cu_hz"] = band_edges(result, job.residual_force)
        rows[key] = row
    loop_rows = {f"{c} {name}": {"controller": c, "frequency_hz": point.frequency_hz,
                                 "desired_stiffness_n_per_m": point.desired_stiffness_n_per_m,
                                 "applied_stiffness_n_per_m": point.applied_stiffness_n_per_m,
                                 "equivalent_stiffness_n_per_m": point.equivalent_stiffness_n_per_m,
                                 "first_harmonic_stiffness_n_per_m": point.first_harmonic_stiffness_n_per_m,
                                 "desired_damping_n_s_per_m": point.desired_damping_n_s_per_m,
                                 "equivalent_damping_n_s_per_m": point.equivalent_damping_n_s_per_m,
                                 "first_harmonic_damping_n_s_per_m": point.first_harmonic_damping_n_s_per_m}
                 for (c, name), (point, _, _) in loops.items()}
    summary = {"settings": {"quick": run.quick, "grid_step_hz": run.grid_step, "force_amplitude_n": fw,
                            "frequency_source": run.frequency_source, "workers": run.workers,
                            "bridge": "nominal", "damper": "ideal (eq. 8)"},
               "curves": rows, "loops": loop_rows, "wall_time_s": wall}
    summary["claims"] = _claims(curves, rows, fw)
    return summary


def _claims(curves, rows, fw) -> list[dict]:
    claims = []

    def claim(text, value, holds, evidence):
        claims.append({"claim": text, "twin": value, "holds": bool(holds), "evidence": evidence})

    def curve(c, beta, f0=2.0, force=fw):
        return curves[_key(c, beta, f0, force)][0]

    def row(c, beta, f0=2.0, force=fw):
        return rows[_key(c, beta, f0, force)]

    for beta in (1.0, 0.7):
        reference = curve(C1, beta)
        free = unconstrained(reference, 2.0)
        ratio1 = reference.column("amplitude_ratio")
        worst = max(float(np.max(np.abs(curve(c, beta).column("amplitude_ratio")[free] / ratio1[free] - 1)))
                    if free.any() else math.nan for c in (C2, C3))
        f_cl, f_cu = row(C1, beta)["f_cl_hz"], row(C1, beta)["f_cu_hz"]
        claim(f"beta = {beta:g}: inside [f_cl, f_cu] no constraint is active and C1 = C2 = C3",
              f"band {f_cl:.3f}-{f_cu:.3f} Hz; largest difference there {100 * worst:.2f} %",
              worst < _BAND_TOLERANCE, f"{int(free.sum())} unconstrained grid points")
    m1, m2, m3 = (row(c, 1.0)["max_amplitude_ratio"] for c in (C1, C2, C3))
    claim("beta = 1: C1 and C2 almost equal", f"max C1 {m1:.3f}, C2 {m2:.3f} ({100 * (m2 / m1 - 1):+.1f} %)",
          abs(m2 / m1 - 1) < 0.05, "maxima of the FRFs")
    claim("beta = 1: C3 peaks higher than or equal to C1/C2", f"max C3 {m3:.3f}", m3 >= min(m1, m2) * (1 - 1e-3),
          "maxima of the FRFs")
    c1_07, c2_07, passive = row(C1, 0.7), row(C2, 0.7), row(PASSIVE, 1.0, 0.0)
    mean, share, count = _outside_band(curve(C1, 0.7), curve(C2, 0.7), 2.0)
    claim("beta = 0.7: C2 clearly below C1 outside the band",
          f"C2/C1 - 1 outside [f_cl, f_cu]: mean {100 * mean:+.1f} %, C2 < C1 at {100 * share:.0f} % of {count} points",
          mean < -0.02 and share >= 0.8, "grid points outside C1's unconstrained band")
    improvement = c2_07["improvement_over_passive"]
    claim("beta = 0.7: C2 up to 35 % below the passive TMD (1.0 c2)",
          f"{100 * improvement:.1f} % (C1: {100 * c1_07['improvement_over_passive']:.1f} %)",
          0.25 <= improvement <= 0.45, f"passive max {passive['max_amplitude_ratio']:.3f}; holds if 25-45 %")
    for controller in (C2, C3):
        result = curve(controller, 0.7)
        k_des = result.column("desired_stiffness_n_per_m")
        k_eq = result.column("equivalent_stiffness_n_per_m")
        guarded = np.array([p.guard_active for p in result.points])
        significant = (np.abs(k_des) > 300.0) & ~guarded
        error = float(np.max(np.abs(k_eq[significant] / k_des[significant] - 1))) if significant.any() else math.nan
        if controller == C2:
            claim("C2 gives the desired equivalent stiffness over the whole frequency range (beta = 0.7)",
                  f"largest |k_equiv/k_des - 1| = {100 * error:.1f} %", error < 0.05,
                  "k_equiv by the paper's definition (17) on the simulated loop, where |k_des| > 300 N/m; "
                  f"{int(guarded.sum())} points where the guard of (22) clamps k* left out")
        else:
            claim("C3 cannot give the desired stiffness (loses the frequency tuning at large shifts)",
                  f"largest |k_equiv/k_des - 1| = {100 * error:.1f} %", error > 0.10, "same measure as for C2")
    for beta in (0.7, 0.5):
        worse = []
        total = 0
        for f0 in (0.0, 2.0, 4.0):
            a, b = curve(C1, beta, f0), curve(C2, beta, f0)
            f = a.column("frequency_hz")
            mask = b.column("amplitude_ratio") > a.column("amplitude_ratio") * (1 + 2e-3)
            worse += [f"F0={f0:g}: {x:.2f}" for x in f[mask]]
            total += len(f)
        share = 1 - len(worse) / total
        claim(f"beta = {beta:g}, F0 = 0/2/4 N: C2 better than C1 almost everywhere, except slightly between "
              "about 2.95 Hz and f_cl", f"C2 <= C1 at {100 * share:.0f} % of the points",
              share >= 0.8, "C2 above C1 (by > 0.2 %) at: " + (", ".join(worse[:30]) or "nowhere"))
    lower = [(f0, row(C2, 0.5, f0)["max_amplitude_ratio"], row(C2, 0.7, f0)["max_amplitude_ratio"])
             for f0 in (0.0, 2.0, 4.0)]
    claim("beta = 0.5 does not lower the FRF maxima further than beta = 0.7 with C2",
          "; ".join(f"F0={f0:g}: {a:.3f} vs {b:.3f}" for f0, a, b in lower),
          all(a >= b * (1 - 0.01) for _, a, b in lower), "max C2(0.5) vs max C2(0.7)")
    for scale in (0.5, 2.0):
        p, a, b = (rows[_key(c, 0.7 if c != PASSIVE else 1.0, 2.0 if c != PASSIVE else 0.0, fw * scale)]
                   for c in (PASSIVE, C1, C2))
        mean, share, count = _outside_band(curve(C1, 0.7, 2.0, fw * scale), curve(C2, 0.7, 2.0, fw * scale), 2.0)
        claim(f"Fw x {scale:g} ({fw * scale:g} N): the main comparison (beta 0.7) keeps its order",
              f"max: passive {p['max_amplitude_ratio']:.3f}, C1 {a['max_amplitude_ratio']:.3f}, "
              f"C2 {b['max_amplitude_ratio']:.3f}; outside the band C2/C1 - 1 = {100 * mean:+.1f} % (mean)",
              a["max_amplitude_ratio"] < p["max_amplitude_ratio"] and b["max_amplitude_ratio"] < p["max_amplitude_ratio"]
              and mean < 0, "sensitivity to Fw (F0/Fw changes; docs/model.md §8)")
    return claims


def claims_markdown(summary: dict) -> str:
    """Returns the claims table and the per-curve table as Markdown."""
    s = summary["settings"]
    lines = [f"# Paper's simulation claims against the twin (nominal bridge, ideal damper, Fw = {s['force_amplitude_n']:g} N, "
             f"grid {s['grid_step_hz']:g} Hz, frequency from {s['frequency_source']})", "",
             "| claim (docs/model.md §7) | twin | holds | evidence |", "|---|---|---|---|"]
    for c in summary["claims"]:
        lines.append(f"| {c['claim']} | {c['twin']} | {'yes' if c['holds'] else '**no**'} | {c['evidence']} |")
    lines += ["", "| curve | max X1k1/Fw | at Hz | improvement over passive | f_cl | f_cu | max force N | guard pts |",
              "|---|---|---|---|---|---|---|---|"]
    for key, r in summary["curves"].items():
        lines.append(f"| {key} | {r['max_amplitude_ratio']:.3f} | {r['frequency_at_max_hz']:.3f} | "
                     f"{100 * r['improvement_over_passive']:.1f} % | {r.get('f_cl_hz', float('nan')):.3f} | "
                     f"{r.get('f_cu_hz', float('nan')):.3f} | {r['max_damper_force_n']:.1f} | {r['guard_active_points']} |")
    lines.append("")
    lines.append(f"wall time {summary['wall_time_s']:.0f} s")
    return "\n".join(lines) + "\n"


def write_figures(folder, run, jobs, curves, loops, summary) -> None:
    """Writes fig8_frf.png, fig9_equivalent.png, fig10_loops.png, fig11_residual_force.png and
    fig_force_amplitude.png into ``folder``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from twin.outputs.plots import STYLE

    fw = run.force_amplitude
    colours = COLOURS

    def curve(c, beta, f0=2.0, force=fw):
        return curves[_key(c, beta, f0, force)][0]

    def draw(ax, result, label, **style):
        style.setdefault("lw", 1.2)
        ax.plot(result.column("frequency_hz"), result.column("amplitude_ratio"), label=label, **style)

    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
        for ax, beta in zip(axes, (1.0, 0.7)):
            draw(ax, curve(PASSIVE, 1.0, 0.0), "passive TMD 1.0 $c_2$", color="k", ls="--")
            for c in registry.names("paper"):
                draw(ax, curve(c, beta), c, color=colours.get(c))
            row = summary["curves"][_key(C1, beta, 2.0, fw)]
            for edge in (row["f_cl_hz"], row["f_cu_hz"]):
                if math.isfinite(edge):
                    ax.axvline(edge, color="0.5", lw=0.8, ls=":")
            ax.set_title(f"damping gain {beta:g}, $F_0$ = 2 N (dotted: $f_{{cl}}$, $f_{{cu}}$)")
            ax.set_xlabel("excitation frequency [Hz]")
            ax.legend()
        axes[0].set_ylabel(r"$X_1 k_1 / F_w$ [-]")
        fig.suptitle(f"Figure 8: nominal bridge, ideal damper, Fw = {fw:g} N")
        fig.tight_layout()
        fig.savefig(folder / "fig8_frf.png")
        plt.close(fig)

        fig, (ax_k, ax_c) = plt.subplots(1, 2, figsize=(10, 4))
        for c in registry.names("paper"):
            r = curve(c, 0.7)
            f = r.column("frequency_hz")
            ax_k.plot(f, r.column("equivalent_stiffness_n_per_m"), color=colours.get(c), label=f"{c} $k_{{equiv}}$ (17)")
            ax_c.plot(f, r.column("equivalent_damping_n_s_per_m"), color=colours.get(c), label=f"{c} $c_{{equiv}}$ (18)")
        r = curve(C2, 0.7)
        f = r.column("frequency_hz")
        ax_k.plot(f, r.column("desired_stiffness_n_per_m"), "k--", lw=1, label="$k_{des}$ (2)")
        ax_k.plot(f, r.column("first_harmonic_stiffness_n_per_m"), color=colours[C2], ls=":", lw=1,
                  label="C2 first harmonic $k_{1h}$")
        ax_c.plot(f, r.column("desired_damping_n_s_per_m"), "k--", lw=1, label="$c_{des}$ (5)")
        ax_k.set_ylabel("stiffness [N/m]")
        ax_c.set_ylabel("damping [N s/m]")
        for ax in (ax_k, ax_c):
            ax.set_xlabel("excitation frequency [Hz]")
            ax.legend()
        fig.suptitle("Figure 9: desired and equivalent stiffness and damping, damping gain 0.7, $F_0$ = 2 N")
        fig.tight_layout()
        fig.savefig(folder / "fig9_equivalent.png")
        plt.close(fig)

        paper_laws = registry.names("paper")
        fig, axes = plt.subplots(2, len(paper_laws), figsize=(11, 6.5), squeeze=False)
        for i, name in enumerate(("fA", "fB")):
            for j, c in enumerate(paper_laws):
                point, xd, force = loops[(c, name)]
                ax = axes[i, j]
                ax.plot(1e3 * xd, force, color=colours.get(c), lw=1)
                ax.set_title(f"{c} at {point.frequency_hz:.2f} Hz", fontsize=9)
                ax.text(0.02, 0.97, f"$k_{{des}}$ = {point.desired_stiffness_n_per_m:.0f} N/m\n"
                        f"$k_{{equiv}}$ = {point.equivalent_stiffness_n_per_m:.0f} N/m\n"
                        f"$c_{{des}}$ = {point.desired_damping_n_s_per_m:.1f} N s/m\n"
                        f"$c_{{equiv}}$ = {point.equivalent_damping_n_s_per_m:.1f} N s/m",
                        transform=ax.transAxes, va="top", fontsize=7)
                ax.set_xlabel("$x_d$ [mm]")
                ax.set_ylabel("$f_{act}$ [N]")
        fig.suptitle(f"Figure 10: force-displacement loops, damping gain 0.7, $F_0$ = 2 N, Fw = {fw:g} N")
        fig.tight_layout()
        fig.savefig(folder / "fig10_loops.png")
        plt.close(fig)

        fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
        shades = {0.0: "C0", 2.0: "C1", 4.0: "C3"}
        for ax, beta in zip(axes, (0.7, 0.5)):
            draw(ax, curve(PASSIVE, 1.0, 0.0), "passive 1.0 $c_2$", color="k", lw=0.8)
            for f0, colour in shades.items():
                draw(ax, curve(C1, beta, f0), f"C1, $F_0$ = {f0:g} N", color=colour, ls="--")
                draw(ax, curve(C2, beta, f0), f"C2, $F_0$ = {f0:g} N", color=colour)
            ax.set_title(f"damping gain {beta:g}")
            ax.set_xlabel("excitation frequency [Hz]")
            ax.legend(ncol=2, fontsize=7)
        axes[0].set_ylabel(r"$X_1 k_1 / F_w$ [-]")
        fig.suptitle(f"Figure 11: C1 (dashed) and C2 (solid) for three residual forces, Fw = {fw:g} N")
        fig.tight_layout()
        fig.savefig(folder / "fig11_residual_force.png")
        plt.close(fig)

        fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), sharey=True)
        for ax, scale in zip(axes, (0.5, 1.0, 2.0)):
            draw(ax, curve(PASSIVE, 1.0, 0.0, fw * scale), "passive 1.0 $c_2$", color="k", ls="--")
            for c in (C1, C2):
                draw(ax, curve(c, 0.7, 2.0, fw * scale), f"{c}, gain 0.7", color=colours[c])
            ax.set_title(f"Fw = {fw * scale:g} N ($F_0/F_w$ = {2.0 / (fw * scale):.3f})")
            ax.set_xlabel("excitation frequency [Hz]")
            ax.legend()
        axes[0].set_ylabel(r"$X_1 k_1 / F_w$ [-]")
        fig.suptitle("Sensitivity to the disturbing force amplitude ($F_0$ = 2 N)")
        fig.tight_layout()
        fig.savefig(folder / "fig_force_amplitude.png")
        plt.close(fig)
