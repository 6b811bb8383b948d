"""The twin as a ``dm_control.mujoco.Physics``: the compiled model the twin steps, with named accessors.

:class:`TwinPhysics` wraps the ``MjModel`` / ``MjData`` of a :class:`twin.simulation.TwinPlant` (built by
:func:`twin.model.build_model` from ``models/empa_span.xml``), so dm_control's rendering, named indexing
(``physics.named.data.qpos['deck_vertical']``) and wrappers see the very arrays the twin's loop steps.
:meth:`TwinPhysics.step` is that loop: ``step(n)`` is one ``TwinPlant.run`` of n physics steps under the
shaker's harmonic force Fw sin(phase) (the shaker's amplifier and centring loop, the controller at every
control tick, the damper model, clipping (7) and F0 (8) of the ideal damper), followed by ``mj_step1`` so
that positions, velocities and the position/velocity sensors describe the state reached (what a
controller reads at the start of the next tick; the next step recomputes the same values, so the
trajectory is unchanged).

This module imports dm_control; :mod:`twin.env` imports it only in :func:`twin.env.load`.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from dm_control.mujoco import engine, wrapper
from dm_control.rl import control

from twin import names
from twin.simulation import SimulationError

__all__ = ["TwinPhysics"]


class TwinPhysics(engine.Physics):
    """The MuJoCo twin behind the environment: dm_control's Physics on a :class:`TwinPlant`'s model and data.

    Build it with :meth:`from_plant`. The plant's controller is what the task sets the command of
    (:class:`twin.env.direct.HeldCommand`); ``frequency_hz`` and ``force_amplitude`` are the shaker's.
    ``copy()`` is not supported (the plant's loop state is not in ``MjData``).
    """

    plant = None

    @classmethod
    def from_plant(cls, plant, *, force_amplitude: float) -> "TwinPhysics":
        """Returns the physics stepping ``plant`` (a :class:`twin.simulation.TwinPlant`) under Fw = ``force_amplitude`` [N]."""
        physics = cls(wrapper.MjData(plant.data))
        physics.plant = plant
        physics.force_amplitude = float(force_amplitude)
        physics.frequency_hz = None
        physics.last_record = None
        model = plant.model
        physics._sensor = {key: int(model.sensor(name).adr[0]) for key, name in (
            ("x1", names.DECK_DISPLACEMENT_SENSOR), ("v1", names.DECK_VELOCITY_SENSOR),
            ("xd", names.STROKE_SENSOR), ("vd", names.STROKE_VELOCITY_SENSOR))}
        physics._shaker = model.actuator(names.SHAKER_ACTUATOR).id
        physics._sensordata = memoryview(plant.data.sensordata)
        physics._ctrl = memoryview(plant.data.ctrl)
        return physics

    def step(self, nstep: int = 1) -> None:
        """Advances the twin by ``nstep`` physics steps under Fw sin(phase) at ``frequency_hz``.

        Raises:
          dm_control.rl.control.PhysicsError: the run diverged, left the MR-STMD's travel or MuJoCo warned
            (the twin's SimulationError, with its message).
        """
        plant = self.plant
        try:
            self.last_record = plant.run(self.frequency_hz, self.force_amplitude, nstep * plant.model.opt.timestep)
        except SimulationError as error:
            raise control.PhysicsError(str(error)) from error
        mujoco.mj_step1(plant.model, plant.data)

    def reset(self, keyframe_id=None) -> None:
        """Returns the twin to rest (``TwinPlant.reset``: static equilibrium, shaker phase 0, controller,
        damper and sensors reset), then computes the kinematics and sensors without actuation."""
        if keyframe_id is not None:
            raise ValueError(f"keyframe_id = {keyframe_id!r} is out of range; allowed: None (the model has no keyframes)")
        self.plant.reset()
        self.last_record = None
        self.after_reset()

    def after_reset(self) -> None:
        """Recomputes the kinematics and sensors of the current state (actuation off), as dm_control does."""
        with self.model.disable("actuation"):
            self.forward()

    def copy(self, share_model=False):
        raise NotImplementedError("TwinPhysics.copy is not supported: the twin's loop state (shaker phase, "
                                  "controller, damper) is not in MjData; build another environment with twin.env.load")

    # -- named accessors in engineering terms ------------------------------------------------------

    def deck_displacement(self) -> float:
        """Returns x1, the deck's vertical displacement at the anti-node [m] (the laser's true value)."""
        return self._sensordata[self._sensor["x1"]]

    def deck_velocity(self) -> float:
        """Returns x1dot, the deck's vertical velocity at the anti-node [m/s]."""
        return self._sensordata[self._sensor["v1"]]

    def stroke(self) -> float:
        """Returns x_d, the MR-STMD mass's displacement relative to the deck [m] (the LVDT's true value)."""
        return self._sensordata[self._sensor["xd"]]

    def stroke_velocity(self) -> float:
        """Returns xdot_d, the MR-STMD mass's velocity relative to the deck [m/s]."""
        return self._sensordata[self._sensor["vd"]]

    def damper_force(self) -> float:
        """Returns f_act, the damper's force applied over the last control tick [N], positive against the
        relative motion (+f on the deck, -f on the mass, SPEC §8); 0 after a reset."""
        return float(self.plant.last_damper_force)

    def disturbing_force(self) -> float:
        """Returns the shaker's force on the deck over the last physics step [N]: minus its drive force (the
        reaction of the shaking mass; Fw sin(phase) in the steady state); 0 after a reset."""
        return -self._ctrl[self._shaker]

    def excitation_phase(self) -> float:
        """Returns the phase of the disturbing force Fw sin(phase) at the current time [rad], in [0, 2 pi)."""
        return self.plant.phase % (2 * math.pi)

    def excitation_angular_frequency(self) -> float:
        """Returns omega of the disturbing force [rad/s] (NaN before the episode's frequency is set)."""
        return 2 * math.pi * self.frequency_hz if self.frequency_hz is not None else math.nan

    def modal_mass(self) -> float:
        """Returns m1, the bridge's modal mass in the model now [kg]: the deck body's mass plus the rotor's."""
        return float(self.model.body_mass[self.plant.deck_body]) + self.plant.tmd.rotor_mass

    def step_deck_displacements(self) -> np.ndarray:
        """Returns x1 [m] at the start of every physics step of the last :meth:`step` (empty after a reset)."""
        return np.empty(0) if self.last_record is None else self.last_record.deck_displacement
