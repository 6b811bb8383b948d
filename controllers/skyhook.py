"""Skyhook damping of the TMD mass (Karnopp, Crosby & Harwood 1974), as a semi-active law of the MR-STMD.

Karnopp's skyhook damper connects a mass to the inertial frame ("the sky") and so damps its absolute velocity.
A damper between the deck and the TMD mass can give that force only while it dissipates: the semi-active
skyhook asks for it there and for nothing elsewhere (D. Karnopp, M. J. Crosby, R. A. Harwood, "Vibration control
using semi-active force generators", J. Eng. Ind. 96(2), 619-626, 1974).

**Signs (the twin's convention, controllers.groundhook).** The damper force f acts +f on the deck and -f on the
TMD mass; the stroke is x_d = x2 - x1, so the mass's absolute velocity is xdot_2 = xdot_1 + xdot_d. The skyhook
force on the mass is -c_sky xdot_2, i.e. f = c_sky xdot_2. A damper dissipates where f xdot_d > 0, so

    f_des = c_sky (xdot_1 + xdot_d)   where (xdot_1 + xdot_d) xdot_d > 0,
    f_des = 0                          elsewhere,

and the damper gives its residual force F0 where the request is 0 while moving (the ideal damper (8); the real
damper's force at 0 A). c_sky defaults to Den Hartog's c2 of the design bridge, the passive TMD's damping.

The law reads the deck's velocity: with the ideal damper the true xdot_1, with the real damper the laser's x1
differentiated by the sensors' velocity estimator (twin.plant.sensors), as the ground-hook laws.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.kernels import DECK_VELOCITY, STROKE_VELOCITY, KernelLaw, LawKernel, command_kernel

__all__ = ["Skyhook", "skyhook_command", "design_skyhook"]


@command_kernel
def skyhook_command(parameters, state, signals):  # pragma: no cover - compiled
    """f_des = c_sky (xdot_1 + xdot_d) where that dissipates, else 0 (module docstring); c_sky = parameters[0]."""
    stroke_velocity = signals[STROKE_VELOCITY]
    absolute = signals[DECK_VELOCITY] + stroke_velocity
    return parameters[0] * absolute if absolute * stroke_velocity > 0.0 else 0.0


class Skyhook(KernelLaw):
    """The semi-active skyhook law (module docstring).

    Args:
      c_sky: the skyhook damping on the TMD mass's absolute velocity [N s/m], finite and >= 0.
    """

    name = "skyhook"
    kernel = LawKernel(skyhook_command)

    def __init__(self, c_sky: float):
        if not (math.isfinite(c_sky) and c_sky >= 0):
            raise ValueError(f"c_sky = {c_sky!r} N s/m is out of range; allowed: finite and >= 0 N s/m")
        self.c_sky = float(c_sky)
        self.parameter_row = np.array([self.c_sky])
        self.state_row = np.zeros(1)
        super().__init__()

    def __repr__(self) -> str:
        return f"Skyhook(c_sky={self.c_sky:g} N s/m)"


def design_skyhook(context, *, c_sky: float) -> Skyhook:
    """The registry's 'skyhook' (controllers.builtin_laws) with its c_sky."""
    return Skyhook(c_sky)
