"""Damper models: what force the MR damper exerts for a command and the relative motion.

All dampers share one interface, so the same controller and damper objects run on the MuJoCo twin
and on the modal simplification::

    damper.reset()
    force = damper.force(command, stroke, stroke_velocity)   # called once per control tick

The force is positive against the relative motion convention of SPEC §8: +f acts on the deck and
-f on the MR-STMD mass; it dissipates energy where f * xdot_d > 0.
"""

from __future__ import annotations

from numba import njit

from twin.mr_damper import MrDamper
from twin.parameters import require_finite

__all__ = ["IdealDamper", "DAMPER_MODELS", "ideal_damper_force"]


class IdealDamper:
    """Ideal force tracking with clipping and the residual force (SPEC eqs. 7 and 8).

    The command is the desired force f_des [N]. Clipping (7) removes the active part (an MR damper
    cannot push); the residual force F0 at 0 A (8), a Coulomb friction, is the least force the damper
    exerts while moving. At zero relative velocity the residual force has no sign; the damper then
    exerts no force (the next tick, the mass moves and picks a sign).

    Args:
      residual_force: F0 [N], >= 0 (2 N for the prototype without remanent magnetisation; 0 for the
        passive reference of the paper's simulations).
    """

    name = "ideal"
    command_kind = "force"

    def __init__(self, residual_force: float = 0.0):
        self.residual_force = require_finite("residual_force", residual_force, "N", minimum=0, strict_minimum=False)

    def reset(self) -> None:
        """The ideal damper has no internal state."""

    def force(self, command: float, stroke: float, stroke_velocity: float) -> float:
        """Returns f_act [N] for the desired force ``command`` (eqs. 7-8; :func:`ideal_damper_force`, which the
        batch engine runs too)."""
        return ideal_damper_force(float(command), float(stroke_velocity), self.residual_force)


@njit(cache=True, nogil=True)
def ideal_damper_force(command, stroke_velocity, residual_force):  # pragma: no cover - compiled
    """f_act [N] of the ideal damper for the desired force ``command`` [N] (eqs. 7-8): the clipped force (7),
    at least the residual force F0 (8) while moving, none at rest."""
    f0 = residual_force
    if stroke_velocity > 0.0:
        clipped = command if command > 0.0 else 0.0
        return clipped if clipped > f0 else f0
    if stroke_velocity < 0.0:
        clipped = command if command < 0.0 else 0.0
        return clipped if clipped < -f0 else -f0
    return 0.0


DAMPER_MODELS = {"ideal": IdealDamper, "mr": MrDamper}
