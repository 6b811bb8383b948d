"""Passive references: no control, and the viscous damper emulated by the MR damper.

Both are laws of the kernel form (controllers.kernels): the engines run their compiled command; the Python
``__call__`` gives the same numbers (tests/test_batch_controllers.py)."""

from __future__ import annotations

import math

import numpy as np

from controllers.kernels import STROKE, STROKE_VELOCITY, KernelLaw, LawKernel, command_kernel
from controllers.measurements import Measurements
from controllers.force_law import force_law

__all__ = ["NoControl", "PassiveViscous", "design_locked", "design_passive", "design_passive_emulated"]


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


# -- the designs of the registry's entries (controllers.builtin_laws) ----------------------------------------------

def design_locked(context) -> NoControl:
    """'none': no damper force."""
    return NoControl()


def design_passive(context, *, damping_gain: float):
    """'passive': no control for the classical TMD (its oil damper is part of the device), else damping_gain c2."""
    return NoControl() if context.classical else PassiveViscous(damping_gain * context.den_hartog_damping)


def design_passive_emulated(context, *, damping_gain: float) -> PassiveViscous:
    """'passive_emulated': damping_gain c2 at every control tick, whatever the damper."""
    return PassiveViscous(damping_gain * context.den_hartog_damping)
