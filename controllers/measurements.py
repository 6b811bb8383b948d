"""The signals a controller sees at each control tick."""

from __future__ import annotations

__all__ = ["Measurements"]


class Measurements:
    """Measured signals at one control tick, SI units.

    The plant fills one instance in place at every tick (no allocation in the 1 kHz loop), so a
    controller must copy what it wants to keep.

    Attributes:
      time: [s].
      deck_displacement: x1, the anti-node displacement of the deck [m] (laser sensor).
      stroke: x_d, the relative displacement of the MR-STMD mass against the deck [m] (LVDT).
      stroke_velocity: xdot_d [m/s].
      damper_force: f_act applied during the previous tick [N] (load cell), positive against the
        relative motion convention of docs/model.md §8 (+f on the deck, -f on the mass).
      excitation_frequency: the known disturbing angular frequency [rad/s], for controllers that are
        told it instead of estimating it (None on hardware).
      shaker_acceleration: acceleration of the shaker's shaking mass [m/s^2] (accelerometer; None
        without a sensor model).
      deck_velocity: xdot_1, the deck's absolute velocity at the anti-node [m/s]: the true one on the ideal
        plants, the laser's x1 differentiated by the stroke velocity's estimator with the sensors
        (twin.plant.sensors); the ground-hook laws (controllers.groundhook) use it.
    """

    __slots__ = ("time", "deck_displacement", "stroke", "stroke_velocity", "damper_force", "excitation_frequency",
                 "shaker_acceleration", "deck_velocity")

    def __init__(self, time=0.0, deck_displacement=0.0, stroke=0.0, stroke_velocity=0.0, damper_force=0.0,
                 excitation_frequency=None, shaker_acceleration=None, deck_velocity=0.0):
        self.time = time
        self.deck_displacement = deck_displacement
        self.stroke = stroke
        self.stroke_velocity = stroke_velocity
        self.damper_force = damper_force
        self.excitation_frequency = excitation_frequency
        self.shaker_acceleration = shaker_acceleration
        self.deck_velocity = deck_velocity

    def __repr__(self):
        fields = ", ".join(f"{name}={getattr(self, name)!r}" for name in self.__slots__)
        return f"Measurements({fields})"
