"""Passive references: no control, and the viscous damper emulated by the MR damper."""

from __future__ import annotations

import math

from controllers.measurements import Measurements

__all__ = ["NoControl", "PassiveViscous"]


class NoControl:
    """Asks for no damper force (used with the MR-STMD locked to the deck, or as 'damper off')."""

    name = "none"

    def reset(self) -> None:
        """Nothing to reset."""

    def __call__(self, measurements: Measurements) -> float:
        """Returns 0 N."""
        return 0.0


class PassiveViscous:
    """Viscous damping f_des = c xdot_d, the passive TMD of the paper ('1.0 c2' for damping_gain = 1).

    Args:
      damping: viscous coefficient c [N s/m], e.g. damping_gain * c2 with c2 from Den Hartog.
    """

    name = "passive"

    def __init__(self, damping: float):
        if not (math.isfinite(damping) and damping >= 0):
            raise ValueError(f"damping = {damping!r} N s/m is out of range; allowed: finite and >= 0")
        self.damping = float(damping)

    def reset(self) -> None:
        """Nothing to reset: the law has no state."""

    def __call__(self, measurements: Measurements) -> float:
        """Returns the desired force c xdot_d [N] (dissipative: f xdot_d >= 0)."""
        return self.damping * measurements.stroke_velocity
