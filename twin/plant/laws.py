"""The control laws designed for a bridge: the one place where a law's name becomes a controller object.

Used for FRF jobs (:func:`twin.engine.factory.make_controller`) and scenarios
(:func:`twin.plant.scenarios.make_controller`), so that both design a law the same way: 'none' (the locked
reference, and the classical TMD whose oil damper is part of the device), 'passive'/'passive_emulated'
(damping_gain times Den Hartog's c2 for the design bridge), C1-C3 designed for the design bridge (its k1,
mu = m2/m1 and omega1; SPEC §2) and adapting to the actual frequency through their estimate of it.
"""

from __future__ import annotations

from controllers import NoControl, PassiveViscous, c1, c2, c3
from twin.plant.parameters import PASSIVE_CONTROLLERS, BridgeParameters, TmdParameters, den_hartog_damping

__all__ = ["SEMI_ACTIVE_LAWS", "design_controller", "law_label", "bridges_label"]

#: The semi-active laws of the paper by name.
SEMI_ACTIVE_LAWS = {"C1": c1, "C2": c2, "C3": c3}


def design_controller(name: str, *, damping_gain: float, design_bridge: BridgeParameters, tmd: TmdParameters,
                      residual_force: float, control_period: float, frequency_source: str, classical: bool = False,
                      **options):
    """Returns the controller ``name`` designed for ``design_bridge``.

    Args:
      name: 'none', 'passive', 'passive_emulated', 'C1', 'C2' or 'C3'.
      damping_gain: beta [-] on Den Hartog's c2 (passive) or on the desired damping (5) (C1-C3).
      design_bridge: the bridge the law is designed for.
      tmd: the MR-STMD (moving mass m2, spring stiffness k2).
      residual_force: the F0 [N] C1-C3 assume (their corrections (22), (26)).
      control_period: the controller's sample period [s].
      frequency_source: 'zero_crossings' or 'known' (C1-C3).
      classical: the classical TMD (its viscous damper is part of the device): no control.
      **options: further C1-C3 options (filter_time_constant, hysteresis, minimum_amplitude, initial_amplitude).
    """
    if name == "none" or classical:
        return NoControl()
    if name in PASSIVE_CONTROLLERS:
        return PassiveViscous(damping_gain * den_hartog_damping(tmd, design_bridge))
    return SEMI_ACTIVE_LAWS[name](
        damping_gain=damping_gain, primary_stiffness=design_bridge.modal_stiffness,
        nominal_mass_ratio=tmd.moving_mass / design_bridge.modal_mass,
        bridge_angular_frequency=design_bridge.angular_frequency, tmd_mass=tmd.moving_mass,
        spring_stiffness=tmd.spring_stiffness, residual_force=residual_force, sample_period=control_period,
        frequency_source=frequency_source, **options)


def law_label(name: str, damping_gain: float, classical: bool) -> str:
    """Returns what a run's controller is, as figures, reports and the console name it: 'MR-STMD locked',
    'passive TMD 1 c2 (classical)', 'passive TMD 0.7 c2 (emulated)', 'C2, damping gain 0.7', ..."""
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
