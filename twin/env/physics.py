"""The twin as a ``dm_control.mujoco.Physics``: the compiled model the twin steps, with named accessors.

:class:`TwinPhysics` wraps the ``MjModel`` / ``MjData`` of a :class:`twin.engine.simulation.TwinPlant` (built by
:func:`twin.plant.model.build_model` from ``models/empa_span.xml``), so dm_control's rendering, named indexing
(``physics.named.data.qpos['deck_vertical']``) and wrappers see the very arrays the twin's loop steps.
:meth:`TwinPhysics.step` is that loop: ``step(n)`` is one ``TwinPlant.run`` of n physics steps under the
shaker's harmonic force Fw sin(phase) (the shaker's amplifier and centring loop, the controller at every
control tick, the damper model, clipping (7) and F0 (8) of the ideal damper), followed by ``mj_step1`` so
that positions, velocities and the position/velocity sensors describe the state reached (what a
controller reads at the start of the next tick; the next step recomputes the same values, so the
trajectory is unchanged). Where the compiled block covers the plant (the ideal damper, a constant modal mass,
control at every physics step: every task but real_damper and drifting), the step is one run of
:class:`twin.engine.compiled.HarmonicBlock` instead: the same tick in C, one compiled call per step, the same
trajectory, record, observations and rewards to the bit (tests/test_env_fast_step.py); ``compiled_step = False``
selects the run above. A run that fails (the twin's SimulationError: it diverged, left the MR-STMD's
travel, or MuJoCo warned) does not raise: :meth:`TwinPhysics.failure` names it, and the task ends the
episode with discount 0 (``Task.get_termination``), as dm_control ends one on a physics divergence.

A TwinPhysics pickles and deep-copies with its plant (model, state and loop: shaker phase, controller,
damper, sensors): the copy steps exactly as the original.

This module imports dm_control; :mod:`twin.env` imports it only in :func:`twin.env.load`.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from dm_control.mujoco import engine, wrapper

from twin.engine import compiled
from twin.env.direct import step_reward
from twin.plant import names
from twin.plant.record import SimulationError

__all__ = ["TwinPhysics"]


class TwinPhysics(engine.Physics):
    """The MuJoCo twin behind the environment: dm_control's Physics on a :class:`TwinPlant`'s model and data.

    Build it with :meth:`from_plant`. The plant's controller is what the task sets the command of
    (:class:`twin.env.direct.HeldCommand`); ``frequency_hz`` and ``force_amplitude`` are the shaker's.
    ``copy()`` is not supported (the plant's loop state is not in ``MjData``); ``copy.deepcopy`` and pickle are.
    """

    plant = None
    #: The message of the SimulationError that ended the last :meth:`step`, None while the run is sound.
    divergence = None
    #: Whether :meth:`step` runs a configuration the compiled block covers (twin.engine.compiled.HarmonicBlock: the
    #: ideal damper, no modal-mass schedule, control at every physics step) as that block; False: always as one
    #: ``TwinPlant.run`` (the reference: the same trajectory to the bit, tests/test_env_fast_step.py).
    compiled_step = True
    _block = None
    _block_record = False  # whether the last step ran as the block (its record is the block's logs)
    _sound = False  # whether the last step ran as the block into a sound state (failure() is None: the block checked)

    @classmethod
    def from_plant(cls, plant, *, force_amplitude: float) -> "TwinPhysics":
        """Returns the physics stepping ``plant`` (a :class:`twin.engine.simulation.TwinPlant`) under Fw = ``force_amplitude`` [N]."""
        physics = cls(wrapper.MjData(plant.data))
        physics._attach(plant)
        physics.force_amplitude = float(force_amplitude)
        physics.frequency_hz = None
        physics.last_record = None
        return physics

    def _attach(self, plant) -> None:
        """Binds the accessors to ``plant`` (whose ``data`` this physics wraps)."""
        self.plant = plant
        model = plant.model
        self._sensor = {key: int(model.sensor(name).adr[0]) for key, name in (
            ("x1", names.DECK_DISPLACEMENT_SENSOR), ("v1", names.DECK_VELOCITY_SENSOR),
            ("xd", names.STROKE_SENSOR), ("vd", names.STROKE_VELOCITY_SENSOR))}
        self._shaker = model.actuator(names.SHAKER_ACTUATOR).id
        self._sensordata = memoryview(plant.data.sensordata)
        self._readings = tuple(self._sensor[key] for key in ("x1", "v1", "xd", "vd"))
        self._ctrl = memoryview(plant.data.ctrl)
        self._block, self._block_record, self._sound = None, False, False

    _STATE = ("plant", "force_amplitude", "frequency_hz", "last_record", "divergence")

    def __getstate__(self):
        return {name: getattr(self, name) for name in self._STATE}

    def __setstate__(self, state) -> None:
        plant = state["plant"]
        # An unpickled MjData carries its own copy of the model: the plant steps that one, which the physics
        # wraps too (a deep copy keeps the two as one already).
        plant.model = plant.data.model
        super().__setstate__(wrapper.MjData(plant.data))
        self._attach(plant)
        for name in self._STATE[1:]:
            setattr(self, name, state[name])

    @property
    def last_record(self):
        """The Record of the last :meth:`step` (twin.plant.record.Record), None after a reset or a failed step."""
        if self._block_record:
            self._last_record, self._block_record = self._block.record(), False
        return self._last_record

    @last_record.setter
    def last_record(self, record) -> None:
        self._last_record, self._block_record = record, False

    def step(self, nstep: int = 1) -> None:
        """Advances the twin by ``nstep`` physics steps under Fw sin(phase) at ``frequency_hz``.

        A run that fails (the twin's SimulationError: it diverged, left the MR-STMD's travel or MuJoCo warned)
        does not raise: its message is kept in :attr:`divergence` and :meth:`failure` returns it.

        Where the compiled block covers the plant (:attr:`compiled_step`), the step is one run of it (no Python per
        tick; the trajectory of ``TwinPlant.run`` to the bit); a step it does not finish (a failing one) runs on
        ``TwinPlant.run``. As with dm_control's ``Physics.step``, a state set by hand between steps needs
        :meth:`forward` (or :meth:`after_reset`) before the next step.
        """
        plant = self.plant
        if self.compiled_step:
            block, ran = compiled.run_block(self._block, plant, nstep, self.frequency_hz, self.force_amplitude)
            self._block = block
            if ran:
                self.divergence, self._block_record, self._sound = None, True, block.sound
                return
        self._sound = False
        try:
            self.last_record = plant.run(self.frequency_hz, self.force_amplitude, nstep * plant.model.opt.timestep)
            self.divergence = None
        except SimulationError as error:
            self.last_record, self.divergence = None, str(error)
            data = plant.data
            if not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
                return  # the sensors keep their last values; failure() names the divergence
        mujoco.mj_step1(plant.model, plant.data)

    def forward(self) -> None:
        """Recomputes the derived quantities of the current state (``mj_forward``); the next step starts from them."""
        super().forward()
        self._sound = False
        if self._block is not None:
            self._block.invalidate()

    def failure(self) -> str | None:
        """Returns why the twin cannot go on from its current state (one line), or None: the last step's
        SimulationError, a deck or stroke displacement or velocity that is not finite, or a stroke |x_d| beyond
        the range the MR-STMD stands for (``TmdParameters.stroke_limit``: through its end stops, or, without them,
        beyond its travel; it reads four sensor values: cheap enough for every step; after a step of the compiled
        block, which checked them, nothing)."""
        if self._sound:
            return None
        if self.divergence is not None:
            return self.divergence
        data, (i_x1, i_v1, i_xd, i_vd) = self._sensordata, self._readings
        x1, v1, xd, vd = data[i_x1], data[i_v1], data[i_xd], data[i_vd]
        isfinite = math.isfinite
        if not (isfinite(x1) and isfinite(v1) and isfinite(xd) and isfinite(vd)):
            return (f"the state is not finite at t = {self.plant.time:.3f} s: x1 = {x1:g} m, xdot_1 = {v1:g} m/s, "
                    f"x_d = {xd:g} m, xdot_d = {vd:g} m/s")
        tmd = self.plant.tmd
        if abs(xd) > tmd.stroke_limit:
            if tmd.end_stops:
                return (f"the MR-STMD went through its end stops at t = {self.plant.time:.3f} s: |stroke x_d| = "
                        f"{abs(xd):.6g} m exceeds tmd.spring_length = {tmd.stroke_limit:.6g} m")
            return (f"the MR-STMD left its travel at t = {self.plant.time:.3f} s: |stroke x_d| = {abs(xd):.6g} m "
                    f"exceeds tmd.travel = {tmd.stroke_limit:.6g} m")
        return None

    def reset(self, keyframe_id=None) -> None:
        """Returns the twin to rest (``TwinPlant.reset``: static equilibrium, shaker phase 0, controller,
        damper and sensors reset), then computes the kinematics and sensors without actuation."""
        if keyframe_id is not None:
            raise ValueError(f"keyframe_id = {keyframe_id!r} is out of range; allowed: None (the model has no keyframes)")
        self.plant.reset()
        self.last_record, self.divergence = None, None
        self.after_reset()

    def after_reset(self) -> None:
        """Recomputes the kinematics and sensors of the current state (actuation off), as dm_control does."""
        with self.model.disable("actuation"):
            self.forward()

    def copy(self, share_model=False):
        raise NotImplementedError("TwinPhysics.copy is not supported: the twin's loop state (shaker phase, "
                                  "controller, damper) is not in MjData; build another environment with twin.env.load")

    # -- named accessors in engineering terms ------------------------------------------------------

    def readings(self) -> tuple[float, float, float, float]:
        """Returns (x1 [m], xdot_1 [m/s], x_d [m], xdot_d [m/s]): the four sensors' true values (the accessors
        below, in one call)."""
        data, (x1, v1, xd, vd) = self._sensordata, self._readings
        return data[x1], data[v1], data[xd], data[vd]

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
        relative motion (+f on the deck, -f on the mass, docs/model.md §8); 0 after a reset."""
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

    def step_reward(self, reference_displacement: float) -> float:
        """Returns ``-2 mean((x1 / x_ref)^2)`` over the physics steps of the last :meth:`step` (x_ref =
        ``reference_displacement`` [m]): numpy's mean of :meth:`step_squares`, to the bit (the compiled block's
        run computes it; twin.env.direct.step_reward otherwise)."""
        if self._block_record:
            return self._block.reward(reference_displacement)
        return step_reward(self.step_squares(reference_displacement))

    def block_outputs(self) -> np.ndarray | None:
        """Returns what the compiled block's last step wrote (twin.engine.compiled.STEP_OUTPUTS: the observation's
        values in twin.env's order, the reward, ...; a view, overwritten by the next step) if the last :meth:`step`
        ran as the block into a sound state, else None."""
        return self._block.outputs if self._sound else None

    def step_squares(self, reference_displacement: float) -> np.ndarray:
        """Returns (x1 / x_ref)^2 at the start of every physics step of the last :meth:`step` (x_ref =
        ``reference_displacement`` [m]; numpy's elementwise ``(x1 / x_ref) * (x1 / x_ref)``, to the bit)."""
        if self._block_record:
            return self._block.step_squares(reference_displacement)
        x1 = self.step_deck_displacements() / reference_displacement
        return x1 * x1

    def step_deck_displacements(self) -> np.ndarray:
        """Returns x1 [m] at the start of every physics step of the last :meth:`step` (empty after a reset)."""
        if self._block_record:
            return self._block.deck_displacements.copy()
        return np.empty(0) if self._last_record is None else self._last_record.deck_displacement
