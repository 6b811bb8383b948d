"""The control laws designed for a bridge: the one place where a law's name becomes a controller object.

Used for FRF jobs (:func:`twin.engine.factory.make_controller`) and scenarios
(:func:`twin.plant.scenarios.make_controller`), so that both design a law the same way: 'none' (the locked
reference, and the classical TMD whose oil damper is part of the device), 'passive'/'passive_emulated'
(damping_gain times Den Hartog's c2 for the design bridge), C1-C3 designed for the design bridge (its k1,
mu = m2/m1 and omega1; SPEC §2) and adapting to the actual frequency through their estimate of it, and OpenFAST's
switching laws (:mod:`controllers.groundhook`) with C_HIGH and C_LOW (:func:`switching_gains`).
"""

from __future__ import annotations

from controllers import NoControl, PassiveViscous, c1, c2, c3
from controllers.groundhook import FRICTION_LAWS, SwitchingController
from twin.plant.parameters import (PASSIVE_CONTROLLERS, SWITCHING_CONTROLLERS, BridgeParameters, ParameterError,
                                   TmdParameters, den_hartog_damping, require_finite)

__all__ = ["SEMI_ACTIVE_LAWS", "DEFAULT_HIGH", "DEFAULT_LOW", "design_controller", "switching_gains", "gains_of", "law_label", "bridges_label"]

#: The semi-active laws of the paper by name.
SEMI_ACTIVE_LAWS = {"C1": c1, "C2": c2, "C3": c3}

#: The default C_HIGH and C_LOW of each switching law: for the damping laws multiples of Den Hartog's c2 of the
#: design bridge (so they carry to any bridge; 77.89 N s/m on the nominal one), for 'phase_friction' of the
#: device's rated force (TmdParameters.rated_force, 40 N for the prototype). Chosen with the twin for the device
#: as built (twin.studies.compare.tuning_jobs, ``twin compare --quick --tune``; docs/compare_quick_tuning.csv):
#: nominal bridge, the ideal damper LIMITED to the rated 40 N (force_limit='rated'), F0 = 2 N, Fw = 230 N, quick
#: settings (0.05 Hz grid, stepped sine, dwells 5-30 s, so the maxima are good to a few per cent); C_HIGH 0.25-8
#: c2 x C_LOW 0/0.5/1 c2 (displacement, phase/damping), 0.5-4 c2 x C_LOW 0.25/0.5/1 c2 (velocity ground hooks),
#: 0.25-1 x rated x C_LOW 0/0.1 x rated (phase/friction); 122 FRFs (68 of the scan, 54 of the comparison) in
#: 972 s on the shared 2-core machine, 2 threads. Rule: the lowest FRF maximum X1 k1 / Fw among the points where
#: the law switches (C_HIGH > C_LOW), and where the curve is flat to 2 % the smallest such C_HIGH. For reference,
#: the classical passive TMD at 1 c2: 10.48 (10.56 for C_HIGH = C_LOW = 1 c2 in the scan, F0 = 2 N). Findings:
#: - velocity ground hooks: with C_LOW = 0 an undamped coupled mode drives them out of the travel (xdot_d xdot_1
#:   keeps its sign there, the law stays at C_LOW); the maximum falls as C_LOW rises (0.25 -> 1 c2) and as C_HIGH
#:   falls to C_LOW, the best being the passive corner C_HIGH = C_LOW = 1 c2 (10.56): switching does not help.
#:   Default C_HIGH 2 c2, C_LOW 1 c2 (the C_LOW edge of the scan): 12.44 (velocity), 11.94 (inverse), 40 N.
#: - displacement ground hook and phase/damping (the same law here): C_LOW matters most (C_LOW = 0: 21.99 at
#:   best). Default C_HIGH 8 c2 (the scan's edge; 9.11 at 4 c2, the maximum still falling), C_LOW 0.5 c2:
#:   8.75, the damper at its 40 N (17 % below the passive TMD).
#: - phase/friction: the lowest maximum at the rated force (the device cannot give more) with the LOW friction
#:   0.1 x rated (4 N), both scan edges: 19.33 (21.58 with C_LOW = 0; 0.25 x rated leaves the travel).
DEFAULT_HIGH = {"groundhook_velocity": 2.0, "groundhook_inverse_velocity": 2.0, "groundhook_displacement": 8.0,
                "phase_friction": 1.0, "phase_damping": 8.0}
DEFAULT_LOW = {"groundhook_velocity": 1.0, "groundhook_inverse_velocity": 1.0, "groundhook_displacement": 0.5,
               "phase_friction": 0.1, "phase_damping": 0.5}


def switching_gains(name: str, tmd: TmdParameters, design_bridge: BridgeParameters, c_high: float | None = None,
                    c_low: float | None = None) -> tuple[float, float]:
    """Returns (C_HIGH, C_LOW) of the switching law ``name`` [N s/m; N for 'phase_friction']: the given ones,
    checked (finite and >= 0; one line naming the value), or the defaults (:data:`DEFAULT_HIGH`,
    :data:`DEFAULT_LOW`: multiples of c2 of the design bridge, or of the rated force)."""
    friction = name in FRICTION_LAWS
    unit = "N" if friction else "N s/m"
    if c_high is None or c_low is None:
        scale = tmd.rated_force if friction else den_hartog_damping(tmd, design_bridge)
        c_high = DEFAULT_HIGH[name] * scale if c_high is None else c_high
        c_low = DEFAULT_LOW[name] * scale if c_low is None else c_low
    high = require_finite("c_high", c_high, unit, minimum=0, strict_minimum=False)
    low = require_finite("c_low", c_low, unit, minimum=0, strict_minimum=False)
    return high, low


def gains_of(job) -> tuple[float, float] | None:
    """(C_HIGH, C_LOW) of a job's switching law (:func:`switching_gains`; ``job`` has controller, tmd,
    design_bridge_parameters, c_high and c_low, as twin.engine.jobs.FrfJob), None for the other laws."""
    if job.controller not in SWITCHING_CONTROLLERS:
        return None
    return switching_gains(job.controller, job.tmd, job.design_bridge_parameters, job.c_high, job.c_low)


def design_controller(name: str, *, damping_gain: float, design_bridge: BridgeParameters, tmd: TmdParameters,
                      residual_force: float, control_period: float, frequency_source: str, classical: bool = False,
                      c_high: float | None = None, c_low: float | None = None, **options):
    """Returns the controller ``name`` designed for ``design_bridge``.

    Args:
      name: 'none', 'passive', 'passive_emulated', 'C1', 'C2', 'C3' or a switching law
        (twin.plant.parameters.SWITCHING_CONTROLLERS).
      damping_gain: beta [-] on Den Hartog's c2 (passive) or on the desired damping (5) (C1-C3).
      design_bridge: the bridge the law is designed for.
      tmd: the MR-STMD (moving mass m2, spring stiffness k2).
      residual_force: the F0 [N] C1-C3 assume (their corrections (22), (26)).
      control_period: the controller's sample period [s].
      frequency_source: 'zero_crossings' or 'known' (C1-C3).
      classical: the classical TMD (its viscous damper is part of the device): no control.
      c_high, c_low: a switching law's C_HIGH and C_LOW (None: :func:`switching_gains`'s defaults).
      **options: further C1-C3 options (filter_time_constant, hysteresis, minimum_amplitude, initial_amplitude).
    """
    if name == "none" or classical:
        return NoControl()
    if name in PASSIVE_CONTROLLERS:
        return PassiveViscous(damping_gain * den_hartog_damping(tmd, design_bridge))
    if name in SWITCHING_CONTROLLERS:
        return SwitchingController(name, *switching_gains(name, tmd, design_bridge, c_high, c_low))
    if name not in SEMI_ACTIVE_LAWS:
        raise ParameterError(f"controller = {name!r} is unknown; allowed: none, {', '.join(PASSIVE_CONTROLLERS)}, "
                             f"{', '.join(SEMI_ACTIVE_LAWS)}, {', '.join(SWITCHING_CONTROLLERS)}")
    return SEMI_ACTIVE_LAWS[name](
        damping_gain=damping_gain, primary_stiffness=design_bridge.modal_stiffness,
        nominal_mass_ratio=tmd.moving_mass / design_bridge.modal_mass,
        bridge_angular_frequency=design_bridge.angular_frequency, tmd_mass=tmd.moving_mass,
        spring_stiffness=tmd.spring_stiffness, residual_force=residual_force, sample_period=control_period,
        frequency_source=frequency_source, **options)


def law_label(name: str, damping_gain: float, classical: bool, gains: tuple[float, float] | None = None) -> str:
    """Returns what a run's controller is, as figures, reports and the console name it: 'MR-STMD locked',
    'passive TMD 1 c2 (classical)', 'passive TMD 0.7 c2 (emulated)', 'C2, damping gain 0.7',
    'groundhook_displacement, C_HIGH 623.1 N s/m, C_LOW 0 N s/m' (a switching law: its ``gains`` (C_HIGH, C_LOW),
    :func:`switching_gains`), ..."""
    if name in SWITCHING_CONTROLLERS:
        high, low = gains
        unit = "N" if name in FRICTION_LAWS else "N s/m"
        return f"{name}, C_HIGH {high:.4g} {unit}, C_LOW {low:.4g} {unit}"
    if name == "none":
        return "MR-STMD locked"
    if name in PASSIVE_CONTROLLERS:
        kind = "classical" if classical and name == "passive" else "emulated"
        return f"passive TMD {damping_gain:g} c2 ({kind})"
    return f"{name}, damping gain {damping_gain:g}"


def bridges_label(bridge: BridgeParameters, design_bridge: BridgeParameters, added_mass: bool = False) -> str:
    """Returns 'BRIDGE bridge (f1 = ... Hz), designed for it' or '..., designed for DESIGN (f1 = ... Hz)' (a
    detuning), with ', added mass' inside the bracket for a bridge with a mass schedule."""
    text = f"{bridge.name} bridge (f1 = {bridge.natural_frequency:.4g} Hz{', added mass' if added_mass else ''})"
    if design_bridge.same_mode(bridge):
        return text + ", designed for it"
    return text + f", designed for {design_bridge.name} (f1 = {design_bridge.natural_frequency:.4g} Hz)"
