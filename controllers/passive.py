"""Passive references: no control, and the viscous damper emulated by the MR damper.

Both are laws of the kernel form (controllers.kernels): the engines run their compiled command; the Python
``__call__`` gives the same numbers (tests/test_batch_controllers.py)."""

from __future__ import annotations

import math

import numpy as np

from controllers.kernels import STROKE, STROKE_VELOCITY, KernelLaw, LawKernel, command_kernel
from controllers.measurements import Measurements
from controllers.force_law import force_law

__all__ = ["NoControl", "PassiveViscous"]


@command_kernel
def viscous_command(parameters, state, signals):  # pragma: no cover - compiled
    """f_des = c xdot_d with c = ``parameters[0]``, as the force law (1) with k = Fc = 0."""
    return force_law(parameters[0], 0.0, 0.0, signals[STROKE], signals[STROKE_VELOCITY])


class NoControl(KernelLaw):
    """Asks for no damper force (used with the MR-STMD locked to the deck, or as 'damper off')."""

    name = "none"
    kernel = LawKernel(viscous_command)

    def __init__(self):
        self.parameter_row = np.zeros(1)  # c = 0: the force law (1) gives 0 N
        self.state_row = np.zeros(1)
        super().__init__()

    def __call__(self, measurements: Measurements) -> float:
        """Returns 0 N."""
        return 0.0


class PassiveViscous(KernelLaw):
    """Viscous damping f_des = c xdot_d, the passive TMD of the paper ('1.0 c2' for damping_gain = 1).

    Args:
      damping: viscous coefficient c [N s/m], e.g. damping_gain * c2 with c2 from Den Hartog.
    """

    name = "passive"
    kernel = LawKernel(viscous_command)

    def __init__(self, damping: float):
        if not (math.isfinite(damping) and damping >= 0):
            raise ValueError(f"damping = {damping!r} N s/m is out of range; allowed: finite and >= 0")
        self.damping = float(damping)
        self.parameter_row = np.array([self.damping])
        self.state_row = np.zeros(1)
        super().__init__()

    def __call__(self, measurements: Measurements) -> float:
        """Returns the desired force c xdot_d [N] (dissipative: f xdot_d >= 0)."""
        return self.damping * measurements.stroke_velocity


# -- the registry's entries (controllers.registry) ---------------------------------------------------------------

from controllers.registry import Law, LawParameter, register  # noqa: E402

#: beta, the multiple of Den Hartog's c2 of the passive TMDs (and of the desired damping (5) of C1-C3).
DAMPING_GAIN = LawParameter("damping_gain", "", "beta: multiplies Den Hartog's c2 (the passive TMDs) or the desired "
                            "damping (5) (C1-C3)", default=1.0, minimum=0.0, maximum=100.0)


def _passive_label(values: dict, classical: bool, name: str = "passive") -> str:
    kind = "classical" if classical and name == "passive" else "emulated"
    return f"passive TMD {values['damping_gain']:g} c2 ({kind})"


register(Law(
    "none", "the MR-STMD locked to the deck: the bridge without a working TMD (the reference)",
    design=lambda context: NoControl(), family="reference", label=lambda values, classical: "MR-STMD locked",
    linear=True))
register(Law(
    "passive", "the passive TMD f = damping_gain c2 xdot_d: with the ideal damper the classical TMD's continuous oil "
    "damper, with the real MR damper emulated by it (section 5.3.1)",
    design=lambda context, damping_gain: (NoControl() if context.classical
                                          else PassiveViscous(damping_gain * context.den_hartog_damping)),
    parameters=(DAMPING_GAIN,), family="passive", source="Den Hartog, Mechanical Vibrations (1956): c2 = 2 zeta2 m2 "
    "omega1, zeta2 = sqrt(3 mu / (8 (1 + mu)^3))", label=_passive_label, compare=("passive 1.0 c2", {"damping_gain": 1.0}),
    linear=True))
register(Law(
    "passive_emulated", "the passive TMD emulated by the damper with any damper: asked for damping_gain c2 xdot_d at "
    "every control tick, sampled and held",
    design=lambda context, damping_gain: PassiveViscous(damping_gain * context.den_hartog_damping),
    parameters=(DAMPING_GAIN,), family="passive", source="Den Hartog, Mechanical Vibrations (1956)",
    label=lambda values, classical: _passive_label(values, classical, "passive_emulated"), linear=True))
