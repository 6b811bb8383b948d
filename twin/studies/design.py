"""Design of a passive TMD and its MR-STMD for any bridge: ``twin design --bridge ... --mass-ratio MU --out DIR``.

The bridge is its first vertical mode (modal mass m1, stiffness k1, damping ratio zeta1; ``--bridge`` a preset
or a bridge file). For a mass ratio mu = m2 / m1 the classical TMD is tuned by Den Hartog's rules for an
undamped primary under a harmonic force (J. P. Den Hartog, *Mechanical Vibrations*, 4th ed., McGraw-Hill
1956, sections 3.3-3.4; SPEC §1, '1.0 c2')::

    frequency ratio   f2 / f1 = 1 / (1 + mu)                       ->  k2 = m2 (omega1 / (1 + mu))^2
    damping           zeta2 = sqrt(3 mu / (8 (1 + mu)^3)),  c2 = 2 zeta2 m2 omega1
    peak (zeta1 = 0)  X1 k1 / Fw = sqrt(1 + 2 / mu)                (the height of the two fixed points)

These are the rules every law of the twin designs with (``twin.plant.parameters.den_hartog_damping``; C1-C3 take
k1, mu and omega1 of the design bridge), so the design file runs as designed. The structure's own damping
zeta1 lowers the peak; the expected maximum is that of the exact 2-DOF closed form (:func:`passive_response`)
with this TMD, maximised over frequency. For information the design also reports the minimax optimum of the
damped structure (frequency ratio and damping that minimise the peak of the same closed form, found
numerically, as Warburton & Ayorinde tabulated it: G. B. Warburton and E. O. Ayorinde, 'Optimum absorber
parameters for simple systems', Earthquake Engng Struct. Dyn. 8 (1980) 197-217); the design file keeps Den
Hartog's tuning.

The MR-STMD's other quantities (lever arm, rotor, spring length, travel, the damper's rated force) are an
image of the Empa prototype, as the full-scale wolgograd preset is (twin.plant.parameters): mass scale
m2 / 26.325 kg, length scale the ratio of the passive TMD's stroke amplitude at the stated force to the
prototype's under its 230 N, and the rated force the passive TMD's largest damper force amplitude times the
prototype's margin (its 40 N over the 1.0 c2 damper force the prototype needs at 230 N; C1-C3 ask for more
than the passive TMD, C2 at gain 0.7 about 40 N there).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from twin.plant.parameters import (BRIDGE_PRESETS, DEFAULT_FORCE_AMPLITUDE, PROTOTYPE_RATED_FORCE, BridgeParameters,
                                   ParameterError, TmdParameters, den_hartog_tuning, require_finite, resolve_bridge,
                                   den_hartog_damping)

from twin.plant.design_file import design_toml
from twin.plant.parameters import MASS_RATIO_RANGE  # 0.1 % to 20 % (twin.plant.parameters)
from scipy.optimize import minimize_scalar, minimize

__all__ = ["MASS_RATIO_RANGE", "Design", "passive_response", "passive_maximum", "den_hartog_tuning", "design_tmd",
           "optimum_for_damped_structure", "write_design", "add_design_parser"]
from twin.outputs.files import atomic_directory, check_output_folder, package_versions, write_json
_PROTOTYPE = TmdParameters()


def passive_response(frequency_hz, bridge: BridgeParameters, moving_mass: float, spring_stiffness: float,
                     damping: float) -> tuple[np.ndarray, np.ndarray]:
    """Returns (X1 / Fw, X_d / Fw) [m/N], complex, of the exact 2-DOF closed form: the deck (m1, k1,
    c1 = 2 zeta1 m1 omega1) under Fw sin(omega t), the TMD's mass m2 on a spring k2 and a viscous damper c on
    the stroke x_d = x2 - x1::

        m1 x1'' + c1 x1' + k1 x1 - (k2 x_d + c x_d') = Fw sin(omega t)
        m2 (x1'' + x_d'') + k2 x_d + c x_d' = 0
    """
    omega = 2 * np.pi * np.asarray(frequency_hz, dtype=float)
    spring = spring_stiffness + 1j * omega * damping
    inertia = omega**2 * moving_mass
    stroke_per_deck = inertia / (spring - inertia)
    deck = 1.0 / (bridge.modal_stiffness + 1j * omega * bridge.modal_damping - omega**2 * bridge.modal_mass
                  - spring * stroke_per_deck)
    return deck, deck * stroke_per_deck


def _maximum(function, low: float, high: float, points: int = 4001) -> tuple[float, float]:
    """Returns (frequency, value) of the largest value of a smooth positive function over [low, high]: the best
    of a dense grid, refined by a bounded search between its neighbours."""
    grid = np.linspace(low, high, points)
    values = function(grid)
    i = int(np.argmax(values))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, points - 1)]
    found = minimize_scalar(lambda f: -float(function(np.array([f]))[0]), bounds=(a, b), method="bounded",
                            options={"xatol": 1e-10 * high})
    return (float(found.x), float(-found.fun)) if -found.fun >= values[i] else (float(grid[i]), float(values[i]))


def _band(bridge: BridgeParameters) -> tuple[float, float]:
    return 0.5 * bridge.natural_frequency, 1.5 * bridge.natural_frequency


def passive_maximum(bridge: BridgeParameters, moving_mass: float, spring_stiffness: float, damping: float,
                    quantity: str = "amplitude_ratio") -> tuple[float, float]:
    """Returns (frequency [Hz], maximum) over 0.5 f1 .. 1.5 f1 of a quantity of :func:`passive_response`:
    'amplitude_ratio' X1 k1 / Fw (eq. 27), 'stroke' |X_d| / Fw [m/N], 'damper_force' c omega |X_d| / Fw [N/N],
    'acceleration' omega^2 |X1| / Fw [m/s^2/N]."""
    def value(f):
        deck, stroke = passive_response(f, bridge, moving_mass, spring_stiffness, damping)
        omega = 2 * np.pi * f
        return {"amplitude_ratio": lambda: np.abs(deck) * bridge.modal_stiffness, "stroke": lambda: np.abs(stroke),
                "damper_force": lambda: damping * omega * np.abs(stroke),
                "acceleration": lambda: omega**2 * np.abs(deck)}[quantity]()

    return _maximum(value, *_band(bridge))


def optimum_for_damped_structure(bridge: BridgeParameters, mass_ratio: float) -> dict:
    """Returns the minimax tuning of the damped structure (frequency ratio, damping ratio zeta2 = c/(2 m2
    omega1), and the peak X1 k1 / Fw): the pair that minimises the largest amplitude ratio of the exact closed
    form, found numerically (Nelder-Mead from Den Hartog's values; Warburton & Ayorinde 1980)."""
    m2 = mass_ratio * bridge.modal_mass
    omega1 = bridge.angular_frequency

    def peak(x):
        ratio, zeta = x
        if ratio <= 0 or zeta <= 0:
            return math.inf
        return passive_maximum(bridge, m2, m2 * (ratio * omega1) ** 2, 2 * zeta * m2 * omega1)[1]

    start = np.array(den_hartog_tuning(mass_ratio))
    found = minimize(peak, start, method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-7, "maxiter": 400})
    return {"frequency_ratio": float(found.x[0]), "damping_ratio": float(found.x[1]),
            "max_amplitude_ratio": float(found.fun)}


@dataclass(frozen=True)
class Design:
    """A designed MR-STMD for one bridge (SI units; see the module docstring for every formula).

    Attributes:
      bridge: the bridge designed for.
      tmd: the MR-STMD (Den Hartog's k2; the prototype's image for the rest).
      mass_ratio: mu = m2 / m1 [-].
      force_amplitude: Fw [N] the stroke, the damper force and the rated force are stated for.
      values: the design's numbers (frequency ratio, damping, expected maxima, per-newton values, ...).
    """

    bridge: BridgeParameters
    tmd: TmdParameters
    mass_ratio: float
    force_amplitude: float
    values: dict

    @property
    def passive_damping(self) -> float:
        """Returns Den Hartog's c2 [N s/m]."""
        return self.values["passive_damping_n_s_per_m"]


def _check_mass_ratio(mass_ratio) -> float:
    low, high = MASS_RATIO_RANGE
    try:
        return require_finite("mass_ratio", mass_ratio, minimum=low, maximum=high, strict_minimum=False)
    except ParameterError as error:
        raise ParameterError(f"{error} (0.1 % to 20 %)") from None


def _prototype_reference() -> dict:
    """Returns the prototype's passive stroke [m/N] and damper force [N/N] maxima on the nominal bridge."""
    nominal, tmd = BRIDGE_PRESETS["nominal"], _PROTOTYPE
    c2 = den_hartog_damping(tmd, nominal)
    return {"stroke": passive_maximum(nominal, tmd.moving_mass, tmd.spring_stiffness, c2, "stroke")[1],
            "damper_force": passive_maximum(nominal, tmd.moving_mass, tmd.spring_stiffness, c2, "damper_force")[1]}


def design_tmd(bridge: BridgeParameters, mass_ratio: float, force_amplitude: float = DEFAULT_FORCE_AMPLITUDE,
               damped_optimum: bool = True) -> Design:
    """Returns the MR-STMD designed for ``bridge`` at ``mass_ratio`` (0.1 % to 20 %), its stroke and forces
    stated for the disturbing force amplitude ``force_amplitude`` [N]; raises ParameterError (one line)."""
    mass_ratio = _check_mass_ratio(mass_ratio)
    force_amplitude = require_finite("force_amplitude", force_amplitude, "N", minimum=0, maximum=1e9)
    m2 = mass_ratio * bridge.modal_mass
    omega1 = bridge.angular_frequency
    frequency_ratio, zeta2 = den_hartog_tuning(mass_ratio)
    k2 = m2 * (frequency_ratio * omega1) ** 2
    c2 = 2 * zeta2 * m2 * omega1
    f_peak, peak = passive_maximum(bridge, m2, k2, c2)
    f_stroke, stroke = passive_maximum(bridge, m2, k2, c2, "stroke")
    f_force, damper_force = passive_maximum(bridge, m2, k2, c2, "damper_force")
    f_acc, acceleration = passive_maximum(bridge, m2, k2, c2, "acceleration")
    reference = _prototype_reference()
    mass_scale = m2 / _PROTOTYPE.moving_mass
    length_scale = stroke * force_amplitude / (reference["stroke"] * DEFAULT_FORCE_AMPLITUDE)
    force_margin = PROTOTYPE_RATED_FORCE / (reference["damper_force"] * DEFAULT_FORCE_AMPLITUDE)
    rated_force = force_margin * damper_force * force_amplitude
    p = _PROTOTYPE
    tmd = TmdParameters(moving_mass=m2, spring_stiffness=k2, lever_arm=p.lever_arm * length_scale,
                        rotor_inertia=p.rotor_inertia * mass_scale * length_scale**2,
                        rotor_mass=p.rotor_mass * mass_scale, cantilever_mass=p.cantilever_mass * mass_scale,
                        spring_length=min(p.spring_length * length_scale, 100.0),
                        travel=min(p.travel * length_scale, 100.0), rated_force=rated_force)
    values = {
        "formulas": "Den Hartog (1956): f2/f1 = 1/(1+mu), zeta2 = sqrt(3 mu/(8 (1+mu)^3)), c2 = 2 zeta2 m2 omega1",
        "mass_ratio": mass_ratio, "moving_mass_kg": m2,
        "bridge_natural_frequency_hz": bridge.natural_frequency,
        "frequency_ratio": frequency_ratio, "tmd_natural_frequency_hz": frequency_ratio * bridge.natural_frequency,
        "spring_stiffness_n_per_m": k2, "damping_ratio": zeta2, "passive_damping_n_s_per_m": c2,
        "den_hartog_peak_undamped_structure": math.sqrt(1 + 2 / mass_ratio),
        "expected_max_amplitude_ratio": peak, "frequency_at_max_hz": f_peak,
        "stroke_per_newton_m_per_n": stroke, "frequency_at_max_stroke_hz": f_stroke,
        "damper_force_per_newton": damper_force, "frequency_at_max_damper_force_hz": f_force,
        "deck_acceleration_per_newton_m_s2_per_n": acceleration, "frequency_at_max_acceleration_hz": f_acc,
        "force_amplitude_n": force_amplitude,
        "max_deck_amplitude_mm": 1e3 * peak * force_amplitude / bridge.modal_stiffness,
        "max_deck_acceleration_m_s2": acceleration * force_amplitude,
        "max_stroke_amplitude_mm": 1e3 * stroke * force_amplitude,
        "passive_damper_force_amplitude_n": damper_force * force_amplitude,
        "rated_force_n": rated_force,
        "rated_force_rule": f"passive damper force amplitude x the prototype's margin {force_margin:.4g} "
                            "(40 N over its 1.0 c2 force at 230 N on the nominal bridge)",
        "mass_scale": mass_scale, "length_scale": length_scale,
    }
    if damped_optimum:
        optimum = optimum_for_damped_structure(bridge, mass_ratio)
        values |= {"damped_structure_optimum_frequency_ratio": optimum["frequency_ratio"],
                   "damped_structure_optimum_damping_ratio": optimum["damping_ratio"],
                   "damped_structure_optimum_max_amplitude_ratio": optimum["max_amplitude_ratio"],
                   "damped_structure_optimum_reference": "minimax of the exact closed form, numerically "
                                                          "(Warburton & Ayorinde 1980); not used by the design"}
    return Design(bridge, tmd, mass_ratio, force_amplitude, values)


# --------------------------------------------------------------------------------------------
# The design file: a bridge file (twin.plant.parameters.read_bridge_file) with [tmd] and [design] tables
# --------------------------------------------------------------------------------------------

def write_design(design: Design, out: Path) -> dict:
    """Writes DIR/design.toml and DIR/design.json (the numbers), atomically (twin.outputs.files kind 'design')."""
    out = Path(out)
    check_output_folder(out, "design")
    summary = {"bridge": asdict(design.bridge) | {"natural_frequency_hz": design.bridge.natural_frequency,
                                                  "modal_damping_n_s_per_m": design.bridge.modal_damping},
               "tmd": asdict(design.tmd), "design": design.values, "versions": package_versions(),
               "files": ["design.toml", "design.json"]}
    with atomic_directory(out, "design") as staging:
        (staging / "design.toml").write_text(design_toml(design), encoding="utf-8")
        write_json(staging / "design.json", summary)
    return summary


def _design(args) -> int:
    check_output_folder(Path(args.out), "design")  # before computing: a folder that holds a user's files is refused
    bridge = resolve_bridge(args.bridge)
    design = design_tmd(bridge, args.mass_ratio, args.force_amplitude)
    write_design(design, Path(args.out))
    v = design.values
    print(f"{bridge.name} (f1 = {bridge.natural_frequency:.4g} Hz, m1 = {bridge.modal_mass:.6g} kg, zeta1 = "
          f"{bridge.damping_ratio:g}), mu = {design.mass_ratio:g}: m2 = {v['moving_mass_kg']:.6g} kg, k2 = "
          f"{v['spring_stiffness_n_per_m']:.6g} N/m (f2 = {v['tmd_natural_frequency_hz']:.4g} Hz), c2 = "
          f"{v['passive_damping_n_s_per_m']:.6g} N s/m (zeta2 = {v['damping_ratio']:.4g}); expected max X1 k1/Fw = "
          f"{v['expected_max_amplitude_ratio']:.4g} at {v['frequency_at_max_hz']:.4g} Hz; at Fw = "
          f"{design.force_amplitude:g} N stroke {v['max_stroke_amplitude_mm']:.3g} mm, damper force "
          f"{v['passive_damper_force_amplitude_n']:.4g} N, rated force {v['rated_force_n']:.4g} N -> {args.out}")
    return 0


def add_design_parser(commands) -> None:
    """Adds ``twin design`` to the command line's subparsers."""
    parser = commands.add_parser("design", help="design the passive TMD / MR-STMD for a bridge: design.toml, "
                                                "design.json")
    parser.add_argument("--bridge", default="nominal",
                        help="a preset (nominal, lighter, heavier, wolgograd) or a bridge file FILE.toml "
                             "(README 'Your own bridge'); default nominal")
    parser.add_argument("--mass-ratio", type=float, required=True,
                        help=f"mu = m2 / m1 [-], {MASS_RATIO_RANGE[0]:g} to {MASS_RATIO_RANGE[1]:g}")
    parser.add_argument("--force-amplitude", type=float, default=DEFAULT_FORCE_AMPLITUDE,
                        help=f"disturbing force amplitude Fw [N] the stroke and forces are stated for "
                             f"(default {DEFAULT_FORCE_AMPLITUDE:g})")
    parser.add_argument("--out", default="out/design", help="output folder (default out/design)")
    parser.set_defaults(handler=_design)
