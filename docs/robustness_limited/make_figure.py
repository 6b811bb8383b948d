"""Draws docs/robustness_limited.png and prints the worst-case table of docs/robustness_limited.md from the
results.csv of the three sweeps (copied next to this file):

    twin sweep robustness --out DIR/robustness                         # C1, C2 limited to 40 N; classical passive
    twin sweep robustness_unlimited --out DIR/robustness_unlimited     # the former sweep, no limit
    twin sweep docs/robustness_limited/passive_emulated_limited.toml --out DIR/passive_emulated_limited
    twin sweep docs/robustness_limited/groundhook_limited.toml --out DIR/groundhook_limited   # two switching laws

Run: python docs/robustness_limited/make_figure.py (from the repository's root).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from twin.outputs.plots import STYLE  # noqa: E402

HERE = Path(__file__).resolve().parent
SWEEPS = {"limited": HERE / "robustness.csv", "unlimited": HERE / "robustness_unlimited.csv",
          "passive_emulated": HERE / "passive_emulated_limited.csv", "groundhook": HERE / "groundhook_limited.csv"}
COLORS = {"passive": "k", "passive_emulated": "0.45", "C1": "C0", "C2": "C3", "groundhook_displacement": "C2",
          "phase_friction": "C4"}
#: The switching laws (controllers.groundhook) have no damping gain: their C_HIGH, C_LOW are the defaults.
SWITCHING = ("groundhook_displacement", "phase_friction")


def _rows(path: Path) -> list[dict]:
    with path.open() as stream:
        return list(csv.DictReader(stream))


def _number(text: str) -> float:
    return float(text) if text not in ("", None) else math.nan


def curves() -> dict:
    """Returns {(sweep, controller, gain, limit): [(shift %, ratio, largest force N, points at the limit), ...]}."""
    out = {}
    for sweep, path in SWEEPS.items():
        for row in _rows(path):
            if sweep == "limited" and row["controller"] == "passive":
                continue  # the same points as the unlimited sweep's (the classical TMD has no limit)
            limit = _number(row.get("force_limit_n", ""))
            key = (sweep, row["controller"], float(row.get("damping_gain") or 1.0), None if math.isnan(limit) else limit)
            out.setdefault(key, []).append((100 * float(row["frequency_shift"]), _number(row["max_amplitude_ratio"]),
                                            _number(row["max_damper_force_n"]),
                                            int(_number(row.get("force_limited_points", "")) or 0)
                                            if row.get("force_limited_points") else 0,
                                            int(row["grid_points"])))
    return {key: sorted(points) for key, points in out.items()}


def label(controller: str, gain: float, limit) -> str:
    name = {"passive": f"passive TMD {gain:g} $c_2$ (oil damper)",
            "passive_emulated": f"passive {gain:g} $c_2$ emulated"}.get(
        controller, f"{controller}, default gains" if controller in SWITCHING else f"{controller}, gain {gain:g}")
    return name + ("" if limit is None else f", |f| <= {limit:g} N")


def main() -> None:
    data = curves()
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(7.5, 5.6))
        for (sweep, controller, gain, limit), points in sorted(data.items(), key=lambda item: (
                item[0][1], -item[0][2], item[0][0])):
            shift, ratio = [p[0] for p in points], [p[1] for p in points]
            style = "-" if limit is not None or controller == "passive" else ":"
            ax.plot(shift, ratio, style, marker="o" if gain == 1.0 else "s", ms=3.0,
                    lw=1.4 if limit is not None else 1.0, color=COLORS.get(controller),
                    alpha=1.0 if (limit is not None or controller == "passive") else 0.6,
                    label=label(controller, gain, limit) + ("" if limit is not None or controller == "passive"
                                                             else " (no limit)"))
        ax.set_xlabel("bridge frequency shift by modal mass change, $k_1$ kept [%]")
        ax.set_ylabel(r"max over frequency of $X_1 k_1 / F_w$ (eq. 27) [-]")
        ax.set_title("FRF maximum as the bridge detunes, MR-STMD designed for the nominal bridge, Fw = 230 N\n"
                     "ideal damper limited to the device's 40 N (solid) and without a limit (dotted); F0 = 2 N "
                     "(C1, C2, emulated passive, switching laws)", fontsize=8)
        ax.set_yscale("log")
        ax.legend(ncol=3, fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.13))
        fig.tight_layout()
        fig.savefig(HERE.parent / "robustness_limited.png")
        plt.close(fig)
    print("| law | damping gain | damper | worst case X1 k1/Fw | at shift | nominal (shift 0) | largest force [N] "
          "| grid points at the limit |")
    print("|---|---|---|---|---|---|---|---|")
    for (sweep, controller, gain, limit), points in sorted(data.items(), key=lambda item: (
            item[0][1], -item[0][2], item[0][0])):
        finite = [p for p in points if math.isfinite(p[1])]
        worst = max(finite, key=lambda p: p[1])
        nominal = next(p for p in points if p[0] == 0.0)
        damper = ("oil damper, continuous" if controller == "passive" else
                  "ideal, no limit" if limit is None else f"ideal, <= {limit:g} N")
        at_limit = "-" if limit is None else f"{sum(p[3] for p in points)} of {sum(p[4] for p in points)}"
        name = {"passive": "passive TMD (classical)", "passive_emulated": "passive TMD, emulated"}.get(controller,
                                                                                                     controller)
        print(f"| {name} "
              f"| {'default C_HIGH' if controller in SWITCHING else f'{gain:g}'} | {damper} | {worst[1]:.2f} | {worst[0]:+.1f} % | {nominal[1]:.2f} "
              f"| {max(p[2] for p in points):.1f} | {at_limit} |")


if __name__ == "__main__":
    main()
