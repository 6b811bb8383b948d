"""The shaker's amplifier, one formula for every engine (TwinPlant's loop and the batch engine's kernel).

The amplifier moves the armature (mass ms) along y* = Y sin(phase), Y = Fw / (ms omega^2), so that the deck
receives -ms y*'' = Fw sin(phase); a centring loop on the armature's absolute position and velocity removes
any deviation. The feed-forward is sampled at mid-step, the centre of the interval over which it is held, so
the held force has the phase of the continuous one (to O(h^2)); sampled at the step's start it would lag by
h/2 and the centring loop would add about 0.2 % to the force amplitude at 1 ms (twin.simulation.TwinPlant.run).

Compiled (numba, no fast-math, ``cache=True``); called from Python by TwinPlant and inside the batch
engine's tick (twin.batch), so the two give the same floats.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["harmonic_terms", "harmonic_drive_terms", "amplifier_drive"]


@njit(cache=True, nogil=True)
def harmonic_terms(feed_forward, target_position, target_velocity, phase, half_dphase):  # pragma: no cover - compiled
    """Returns the harmonic excitation's terms of one step at ``phase``: the feed-forward at mid-step
    (feed_forward sin(phase + half_dphase), feed_forward = -ms Y omega^2) and the centring loop's references
    (target_position sin(phase), target_velocity cos(phase): its gains times Y and Y omega) [N]."""
    return (feed_forward * math.sin(phase + half_dphase), target_position * math.sin(phase),
            target_velocity * math.cos(phase))


@njit(cache=True, nogil=True)
def harmonic_drive_terms(feed_forward, target_position, target_velocity, phase, dphase, half_dphase, forward,
                         position_term, velocity_term):  # pragma: no cover - compiled
    """Fills the terms of :func:`harmonic_terms` for ``len(forward)`` steps from ``phase``, advancing it by
    ``dphase`` per step; returns the phase after them."""
    for k in range(forward.shape[0]):
        forward[k], position_term[k], velocity_term[k] = harmonic_terms(feed_forward, target_position, target_velocity,
                                                                        phase, half_dphase)
        phase += dphase
    return phase


@njit(cache=True, nogil=True)
def amplifier_drive(forward, position_term, velocity_term, position_gain, velocity_gain, deck_position, armature_position,
                    deck_velocity, armature_velocity):  # pragma: no cover - compiled
    """Returns the amplifier's drive force [N] of one step: the feed-forward ``forward`` (minus the desired deck
    force) plus the centring loop, its references ``position_term``, ``velocity_term`` less its gains [N/m],
    [N s/m] times the armature's absolute position (deck + armature stroke) and velocity. The deck receives
    minus the drive."""
    drive = forward + position_term
    drive -= position_gain * (deck_position + armature_position)
    drive += velocity_term
    drive -= velocity_gain * (deck_velocity + armature_velocity)
    return drive
