"""The semi-active switching laws other tools ship: OpenFAST ServoDyn's structural control (StC) modes.

OpenFAST (modules/servodyn/src/StrucCtrl.f90, subroutine ``StC_GroundHookDamp``, read 2026-12-17 at commit
2895884d) switches the damping of a TMD between ``C_HIGH`` and ``C_LOW`` from the signs of four signals, in
its notation: the TMD's displacement and velocity relative to the structure, ``x%StC_x(1)`` and
``dxdt%StC_x(1)``, and the structure's displacement and velocity at the TMD, ``rdisp_P`` and ``rdot_P``.

**Mapping of the signs to the twin (docs/model.md §8, controllers.measurements).** OpenFAST's TMD equation is
m x'' = ... - C_ctrl x' + F_fr (x relative to the structure, x = mass - structure) and the structure receives
F_P = ... + C_ctrl x' - F_fr. The twin's stroke is x_d = x2 - x1 (mass relative to deck, the same direction as
x1) and its damper force f acts +f on the deck and -f on the mass. So OpenFAST's x, x' are the twin's x_d,
xdot_d; rdisp_P, rdot_P are x1, xdot_1 (the deck's absolute displacement and velocity); a damping C_ctrl is
f = c xdot_d; and a friction F_fr is f = -F_fr. With that:

===========================  ======================================  =================================
name (``--controller``)       OpenFAST StC_SA_MODE: HIGH when         desired force f_des
===========================  ======================================  =================================
groundhook_velocity           1 GH_vel: xdot_d xdot_1 <= 0            c xdot_d, c = C_HIGH or C_LOW
groundhook_inverse_velocity   2 GH_invVel: xdot_d xdot_1 >= 0         c xdot_d
groundhook_displacement       3 GH_disp: xdot_d x1 <= 0               c xdot_d
phase_friction                4 Ph_FF: the phase condition below      F sgn(xdot_d), F = C_HIGH or C_LOW [N]
phase_damping                 5 Ph_DF: the phase condition below      c xdot_d
===========================  ======================================  =================================

The phase condition (HIGH): (x1 > 0, xdot_1 < 0, x_d > 0, xdot_d < 0) or (x1 < 0, xdot_1 > 0, x_d < 0,
xdot_d > 0) or (x1 < 0, xdot_1 < 0, x_d > 0, xdot_d > 0) or (x1 > 0, xdot_1 > 0, x_d < 0, xdot_d < 0), all
comparisons strict as in OpenFAST. In its four HIGH cases OpenFAST's Ph_FF sets F_fr = +C_HIGH, -C_HIGH,
-C_HIGH, +C_HIGH, i.e. f = -F_fr = C_HIGH sgn(xdot_d) in every case: a dissipative friction force. Its LOW
branch sets F_fr = +C_LOW without a sign, a constant force that is not dissipative for C_LOW > 0; here LOW is
the friction C_LOW sgn(xdot_d) instead (the same for C_LOW = 0; the twin's default is 0.1 x the rated force,
twin.plant.laws.DEFAULT_LOW; stated as a deviation). OpenFAST's
end-stop braking (C_BRAKE near the stroke limits) is not part of these laws: the twin's device has its own
travel check. The velocity-based ground hook is Koo et al.'s (J. Vib. Control 10, 2004): the damper force on
the deck, c xdot_d, has the sign of the "ground hook" force -c xdot_1 exactly when xdot_d xdot_1 <= 0.

Every law is dissipative as commanded: f_des xdot_d = c xdot_d^2 >= 0 or F |xdot_d| >= 0 for C_HIGH, C_LOW
>= 0, so the ideal damper's clipping (7) never cuts it; the residual force (8) may still raise it to F0.

The law is written once, as the compiled scalar :func:`switching_force` (numba, no fast-math). The scalar
controller :class:`SwitchingController` calls it with the measured signals (n = 1); the batch engine
(twin.engine.tick, through the law's command kernel ``switching_command``) calls it for every simulation, and :func:`switching_forces` is the
array form. With C_HIGH = C_LOW = c the damping laws compute the single product c xdot_d, the float that
:class:`controllers.passive.PassiveViscous` returns.
"""

from __future__ import annotations

import math

from numba import njit

import numpy as np

from controllers.kernels import (DECK_DISPLACEMENT, DECK_VELOCITY, STROKE, STROKE_VELOCITY, KernelLaw, LawKernel,
                                 command_kernel)
from controllers.measurements import Measurements
from controllers.builtin_laws import FRICTION_LAWS, SWITCHING_LAWS

__all__ = ["SWITCHING_LAWS", "FRICTION_LAWS", "SwitchingController", "switching_force", "switching_forces",
           "is_high"]

_FRICTION_CODE = SWITCHING_LAWS["phase_friction"]


@njit(cache=True, nogil=True)
def is_high(law, deck_displacement, deck_velocity, stroke, stroke_velocity):  # pragma: no cover - compiled
    """Whether the law of code ``law`` (:data:`SWITCHING_LAWS`) asks for C_HIGH (module docstring's table)."""
    x1, v1, x, v = deck_displacement, deck_velocity, stroke, stroke_velocity
    if law == 1:
        return v * v1 <= 0.0
    if law == 2:
        return v * v1 >= 0.0
    if law == 3:
        return v * x1 <= 0.0
    return ((x1 > 0.0 and v1 < 0.0 and x > 0.0 and v < 0.0) or (x1 < 0.0 and v1 > 0.0 and x < 0.0 and v > 0.0)
            or (x1 < 0.0 and v1 < 0.0 and x > 0.0 and v > 0.0) or (x1 > 0.0 and v1 > 0.0 and x < 0.0 and v < 0.0))


@njit(cache=True, nogil=True)
def switching_force(law, high, low, deck_displacement, deck_velocity, stroke, stroke_velocity):  # pragma: no cover
    """The desired damper force f_des [N] of the switching law ``law`` with gains C_HIGH = ``high``, C_LOW =
    ``low`` (N s/m, or N for the friction law) from x1 [m], xdot_1 [m/s], x_d [m] and xdot_d [m/s]."""
    gain = high if is_high(law, deck_displacement, deck_velocity, stroke, stroke_velocity) else low
    if law == _FRICTION_CODE:
        return gain if stroke_velocity > 0.0 else (-gain if stroke_velocity < 0.0 else 0.0)
    return gain * stroke_velocity


@njit(cache=True, nogil=True)
def switching_forces(law, high, low, deck_displacement, deck_velocity, stroke, stroke_velocity,
                     out):  # pragma: no cover - compiled
    """:func:`switching_force` over arrays (one law code and gain pair per element), into ``out``."""
    for i in range(out.shape[0]):
        out[i] = switching_force(law[i], high[i], low[i], deck_displacement[i], deck_velocity[i], stroke[i],
                                 stroke_velocity[i])
    return out


@command_kernel
def switching_command(parameters, state, signals):  # pragma: no cover - compiled
    """:func:`switching_force` of the law code ``parameters[0]`` with C_HIGH, C_LOW = ``parameters[1:3]``."""
    return switching_force(np.int64(parameters[0]), parameters[1], parameters[2], signals[DECK_DISPLACEMENT],
                           signals[DECK_VELOCITY], signals[STROKE], signals[STROKE_VELOCITY])


class SwitchingController(KernelLaw):
    """One of OpenFAST's semi-active laws (module docstring): f_des from the measured x1, xdot_1, x_d, xdot_d.

    Args:
      law: a name of :data:`SWITCHING_LAWS`.
      high: C_HIGH [N s/m] (for 'phase_friction' a friction force [N]), finite and >= 0.
      low: C_LOW, same unit, finite and >= 0 (default 0).

    Needs ``measurements.deck_displacement`` and ``measurements.deck_velocity`` (the deck's absolute motion).
    """

    kernel = LawKernel(switching_command)

    def __init__(self, law: str, high: float, low: float = 0.0):
        if law not in SWITCHING_LAWS:
            raise ValueError(f"law = {law!r} is unknown; allowed: {', '.join(SWITCHING_LAWS)}")
        unit = "N" if law in FRICTION_LAWS else "N s/m"
        for label, value in (("c_high", high), ("c_low", low)):
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"{label} = {value!r} is not a number; allowed: finite and >= 0 {unit}") from None
            if not (math.isfinite(number) and number >= 0.0):
                raise ValueError(f"{label} = {value!r} {unit} is out of range; allowed: finite and >= 0 {unit}")
        self.name = self.law = law
        self.code = SWITCHING_LAWS[law]
        self.high, self.low = float(high), float(low)
        self.parameter_row = np.array([float(self.code), self.high, self.low])
        self.state_row = np.zeros(1)
        super().__init__()

    @property
    def unit(self) -> str:
        """The gains' unit: 'N' (friction law) or 'N s/m'."""
        return "N" if self.law in FRICTION_LAWS else "N s/m"

    def reset(self) -> None:
        """Nothing to reset: the law has no state."""

    def __call__(self, measurements: Measurements) -> float:
        """Returns f_des [N] (dissipative: f_des xdot_d >= 0)."""
        m = measurements
        return switching_force(self.code, self.high, self.low, m.deck_displacement, m.deck_velocity, m.stroke,
                               m.stroke_velocity)

    def __repr__(self) -> str:
        return f"SwitchingController({self.law!r}, high={self.high:g} {self.unit}, low={self.low:g} {self.unit})"


# -- the design of the registry's entries (controllers.builtin_laws) -----------------------------------------------

def design_switching(context, *, name: str, c_high: float, c_low: float) -> SwitchingController:
    """The switching law ``name`` with its gains C_HIGH and C_LOW."""
    return SwitchingController(name, c_high, c_low)
