"""Damper models: what force the MR damper exerts for a command and the relative motion.

All dampers share one interface, so the same controller and damper objects run on the MuJoCo twin
and on the modal simplification::

    damper.reset()
    force = damper.force(command, stroke, stroke_velocity)   # called once per control tick

The force is positive against the relative motion convention of docs/model.md §8: +f acts on the deck and
-f on the MR-STMD mass; it dissipates energy where f * xdot_d > 0.
"""

from __future__ import annotations

import math

from numba import njit

from twin.plant.mr_damper import MrDamper
from twin.plant.parameters import ParameterError, require_finite

__all__ = ["IdealDamper", "DAMPER_MODELS", "ideal_damper_force", "require_force_limit", "kernel_force_limit",
           "FORCE_LIMIT_WORDS"]

#: The words a force limit takes besides a force [N] (FrfJob.force_limit, twin frf --force-limit, a scenario's
#: [damper] force_limit): the device's rated force (TmdParameters.rated_force, 40 N for the prototype), or none.
FORCE_LIMIT_WORDS = ("rated", "none")


def require_force_limit(name: str, value, residual_force: float = 0.0) -> float | None:
    """Returns the ideal damper's rated force [N] checked, or None for no limit (None or +inf); raises
    ParameterError (one line) for anything else than a number > 0 and >= the residual force F0 (the damper
    exerts at least F0 while moving and at most its rated force, so a limit below F0 is a contradiction)."""
    if value is None or (isinstance(value, (int, float)) and not isinstance(value, bool) and value == math.inf):
        return None
    allowed = f"allowed: a force > 0 N and >= the residual force F0 = {residual_force:g} N, or none (no limit)"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{name} = {value!r} has the wrong type ({type(value).__name__}); {allowed}")
    if not math.isfinite(value) or value <= 0 or value < residual_force:
        raise ParameterError(f"{name} = {value!r} N is out of range; {allowed}")
    return float(value)


def kernel_force_limit(force_limit: float | None) -> float:
    """Returns the limit as :func:`ideal_damper_force` takes it: +inf for none."""
    return math.inf if force_limit is None else float(force_limit)


class IdealDamper:
    """Ideal force tracking with clipping and the residual force (eqs. 7 and 8, docs/model.md §2).

    The command is the desired force f_des [N]. Clipping (7) removes the active part (an MR damper
    cannot push); the residual force F0 at 0 A (8), a Coulomb friction, is the least force the damper
    exerts while moving. At zero relative velocity the residual force has no sign; the damper then
    exerts no force (the next tick, the mass moves and picks a sign).

    The optional rated force bounds |f_act| (a real MR damper cannot exceed its yield force at the
    maximum current: 40 N for the prototype, ``TmdParameters.rated_force``); the paper's simulations
    have none (docs/model.md §7: the ideal damper tracks any dissipative force).

    Args:
      residual_force: F0 [N], >= 0 (2 N for the prototype without remanent magnetisation; 0 for the
        passive reference of the paper's simulations).
      force_limit: the rated force [N], > 0 and >= F0; None (default) or +inf: no limit.
    """

    name = "ideal"
    command_kind = "force"

    def __init__(self, residual_force: float = 0.0, force_limit: float | None = None):
        self.residual_force = require_finite("residual_force", residual_force, "N", minimum=0, strict_minimum=False)
        self.force_limit = require_force_limit("force_limit", force_limit, self.residual_force)
        self._limit = kernel_force_limit(self.force_limit)

    def reset(self) -> None:
        """The ideal damper has no internal state."""

    def force(self, command: float, stroke: float, stroke_velocity: float) -> float:
        """Returns f_act [N] for the desired force ``command`` (eqs. 7-8; :func:`ideal_damper_force`, which the
        batch engine runs too)."""
        return ideal_damper_force(float(command), float(stroke_velocity), self.residual_force, self._limit)


@njit(cache=True, nogil=True)
def ideal_damper_force(command, stroke_velocity, residual_force, force_limit):  # pragma: no cover - compiled
    """f_act [N] of the ideal damper for the desired force ``command`` [N] (eqs. 7-8): the clipped force (7),
    at most the rated force ``force_limit`` (+inf: none; >= F0), at least the residual force F0 (8) while
    moving, none at rest. The limit keeps the sign of the clipped force, so f_act xdot_d >= 0 still."""
    f0 = residual_force
    if stroke_velocity > 0.0:
        clipped = command if command > 0.0 else 0.0
        if clipped > force_limit:
            clipped = force_limit
        return clipped if clipped > f0 else f0
    if stroke_velocity < 0.0:
        clipped = command if command < 0.0 else 0.0
        if clipped < -force_limit:
            clipped = -force_limit
        return clipped if clipped < -f0 else -f0
    return 0.0


DAMPER_MODELS = {"ideal": IdealDamper, "mr": MrDamper}
