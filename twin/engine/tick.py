"""The control tick of n simulations of the twin, written once: sensors -> law -> force tracking, supervisor,
driver faults -> damper -> rotor torque and shaker drive -> logs, and the events that call back into Python.

Every simulation's numbers live in a few named groups of arrays (namedtuples whose fields, with their element
types and dimensions, are listed once, in :data:`GROUP_FIELDS`; a field of a group's ``flags`` or ``values``
matrix is a column named in :data:`COLUMNS`), per simulation i along the first axis (logs: along the last):

* ``plant`` (:class:`Plant`): the simulation's own MjData's qpos, qvel, ctrl (one row), the accelerometer's
  reading (the sum of a column of ``acceleration`` and one of ``acceleration_part``: MuJoCo's sensor and a zero, or
  qacc of the deck and of the armature), each simulation's clock (the tick's time is start + ticks x timestep, as the Python loop's
  t0 + k h) and the model's indices of the stroke, deck, armature, actuators and the accelerometer's columns;
* ``law`` (:class:`Law`): each simulation's law as its kernels' addresses and its parameter, state and signals
  rows (controllers.kernels: any registered law, compiled);
* ``chain`` (:class:`Chain`): the ideal damper's and the rotor's values, and the real MR damper's devices (the
  sensors, the force tracking, the MR damper) as their rows (twin.plant.sensors, controllers.force_tracking,
  twin.plant.mr_damper);
* ``safety`` (:class:`Safety`): the fail-safe supervisor's rows (controllers.supervisor) and the faults' tables
  (twin.plant.faults);
* ``shaker`` (:class:`Shaker`): the amplifier's gains and the harmonic drive's phase, or the excitation's terms of
  every tick;
* ``tables`` (:class:`Tables`): what the simulations share: the sensors' and the faults' noise streams, the
  force tracking's inverse Bingham tables;
* ``logs`` (:class:`Logs`): the record of every tick (:data:`PLANT_LOG`, :data:`CHAIN_LOG`) at row ``row``;
* ``events`` (:class:`Events`): the Python handlers' addresses and whether one failed.

One kernel, :func:`tick_slot`, runs the whole chain for one simulation with the devices' own compiled kernels
(twin.plant.sensors.sensors_tick, twin.plant.faults, the law's kernels through their addresses,
controllers.force_tracking.tracking_tick, controllers.supervisor.supervisor_tick, twin.plant.mr_damper.mr_damper_tick,
twin.plant.dampers.ideal_damper_force, twin.plant.shaker). Both engines call it from MuJoCo's control callback,
inside ``mj_step`` (:func:`control_callback`): the compiled single run (twin.engine.compiled) for its one
simulation, the batch engine (twin.engine.batch) for each simulation in its own ``mujoco.batch`` thread, many steps
per call (:func:`batch_callback`). TwinPlant's Python loop (twin.engine.simulation) runs the same stages, in the order of
:data:`STAGES`, with the devices' Python objects, for what cannot compile (a controller of one's own, energy, a
modal-mass schedule, sub-stepped control), and gives the same bits (tests/test_compiled_path.py, tests/test_batch*.py).

The rare events are handled in Python, once, by :class:`TickRun`: a law's event (its sample kernel returned
non-zero: C1-C3's zero crossing of x_d) between its sample and its command, and the supervisor's (a restart of
the law, a switch to or from its fallback) at the end of the simulation's tick; the kernel calls the handler
through a C function pointer (ctypes) with the simulation's index, and the handler takes the GIL (the batch's
threads handle their events one at a time).
"""

from __future__ import annotations

import contextlib
import ctypes
import threading
from collections import namedtuple

import mujoco
import numpy as np
from llvmlite import ir
from numba import carray, cfunc, njit, types
from numba.extending import intrinsic

from controllers.force_tracking import tracking_tick
from controllers.kernels import (DAMPER_FORCE, DECK_DISPLACEMENT, DECK_VELOCITY, EXCITATION_FREQUENCY, SHAKER_ACCELERATION,
                                 STROKE, STROKE_VELOCITY, TIME, call_command, call_sample, row_address)
from controllers.supervisor import STATE_COLUMNS as SUPERVISOR_STATE
from controllers.supervisor import supervisor_tick
from twin.plant.dampers import ideal_damper_force
from twin.plant.end_stops import end_stop_force
from twin.plant.faults import fault_command, fault_readings, fault_spring_force
from twin.plant.mr_damper import STATE_COLUMNS as DAMPER_STATE
from twin.plant.mr_damper import mr_damper_tick
from twin.plant.sensors import estimate_velocities, sensor_readings, sensors_tick
from twin.plant.shaker import amplifier_drive, harmonic_terms

__all__ = ["STAGES", "GROUP_FIELDS", "FIELDS", "COLUMNS", "PLANT_INDEX", "PLANT_LOG", "CHAIN_LOG", "Plant", "Law",
           "Chain", "Safety", "Shaker", "Tables", "Logs", "Events", "TickRun", "column", "plant_index", "LOCK",
           "set_device_values",
           "HEADER",
           "FIELD_KINDS", "TABLE_SIZE", "fill_table", "tick_from_contiguous_table", "tick_slot", "BATCH_HEADER",
           "BATCH_DATA", "batch_table", "batch_callback", "global_table", "address_of", "store", "no_clock",
           "control_callback"]

#: The stages of one control tick, in their order (every engine runs them so).
STAGES = ("sensors and sensor faults", "law sample (and its event)", "law command",
          "force tracking (real damper) or the ideal damper's clipping and residual force", "fail-safe supervisor",
          "driver faults", "MR damper", "end stops and broken springs", "rotor torque", "shaker amplifier", "logs", "supervisor's event")

#: The fields of every group (namedtuples of arrays), each with its element type and number of dimensions as the
#: C entry points read it from the table (a matrix may have a row stride of its own; the other arrays are
#: C-contiguous): the one definition of the groups, their namedtuples and the table's layout.
GROUP_FIELDS = {
    "plant": (("qpos", "f8", 2), ("qvel", "f8", 2), ("ctrl", "f8", 2), ("acceleration", "f8", 2),
              ("acceleration_part", "f8", 2), ("clock", "f8", 2), ("index", "i8", 1)),
    "law": (("kernels", "i8", 2), ("parameters", "f8", 2), ("state", "f8", 2), ("signals", "f8", 2)),
    "chain": (("flags", "i8", 2), ("values", "f8", 2), ("sensor_rows", "f8", 2), ("sensor_states", "f8", 2),
              ("tracking_rows", "f8", 2), ("tracking_states", "f8", 2), ("damper_rows", "f8", 2),
              ("damper_states", "f8", 2)),
    "safety": (("flags", "i8", 2), ("values", "f8", 2), ("supervisor_rows", "f8", 2), ("supervisor_states", "f8", 2),
               ("fault_tables", "f8", 3), ("fault_held", "f8", 2)),
    "shaker": (("values", "f8", 2), ("terms", "f8", 3)),
    "tables": (("noise", "f8", 2), ("fault_noise", "f8", 1), ("currents", "f8", 1), ("coulomb_forces", "f8", 1)),
    "logs": (("plant", "f8", 3), ("chain", "f8", 3)),
    "events": (("handlers", "i8", 1), ("pending", "i8", 1)),
}
#: The field names of every group, in the kernel's order of arguments.
FIELDS = {group: tuple(name for name, _, _ in fields) for group, fields in GROUP_FIELDS.items()}
Plant = namedtuple("Plant", FIELDS["plant"])
Law = namedtuple("Law", FIELDS["law"])
Chain = namedtuple("Chain", FIELDS["chain"])
Safety = namedtuple("Safety", FIELDS["safety"])
Shaker = namedtuple("Shaker", FIELDS["shaker"])
Tables = namedtuple("Tables", FIELDS["tables"])
Logs = namedtuple("Logs", FIELDS["logs"])
Events = namedtuple("Events", FIELDS["events"])

#: The named columns of the groups' per-simulation matrices (``flags``: int64, ``values``: float64) and of the
#: plant's ``clock``; the plant's ``index`` is the model's indices.
COLUMNS = {
    "plant.clock": ("start", "ticks", "timestep", "log_row"),
    "plant.index": ("stroke_qpos", "stroke_dof", "deck_qpos", "deck_dof", "armature_qpos", "armature_dof",
                    "damper_actuator", "shaker_actuator", "acceleration_column", "acceleration_part_column"),
    # the real damper's chain on (1) or the ideal damper; the accelerometer's first read since a reset or a
    # restore; the sensors' row in the noise table
    "chain.flags": ("real", "fresh", "noise_row"),
    # the ideal damper (F0, the rated force or +inf), the classical TMD's explicit half of its oil damper, the
    # rotor's torque per damper force (-L), f_act of the last tick, the force tracking's outputs of the last tick,
    # the accelerometer's reading at a fresh simulation's first tick; the end stops' travel, stiffness (0: none)
    # and damping (twin.plant.end_stops); the springs' k2 (what a broken spring takes a share of)
    "chain.values": ("residual_force", "force_limit", "half_oil_damping", "torque_per_force", "applied_force",
                     "feed_forward_current", "demagnetising", "held_acceleration", "stop_travel", "stop_stiffness",
                     "stop_damping", "spring_stiffness"),
    # the supervisor on, its restart request and cause code of the last tick, its fallback after the last event;
    # the faults' count, whether a noise burst draws, its row in the faults' noise stream
    "safety.flags": ("supervised", "restart", "cause", "was_fallback", "fault_count", "fault_bursts",
                     "fault_noise_row"),
    "safety.values": ("fault_range",),
    # the harmonic drive's phase and its step (and half step) per tick, the amplifier's feed-forward amplitude,
    # the centring loop's references and gains, the excitation's known angular frequency (NaN: none)
    "shaker.values": ("phase", "phase_step", "half_phase_step", "feed_forward", "target_position", "target_velocity",
                      "position_gain", "velocity_gain", "known_frequency"),
    "events.pending": ("failed",),
    "events.handlers": ("law", "safety"),
}
PLANT_INDEX = COLUMNS["plant.index"]
#: The record of every tick, per simulation: the time, the deck's x1 and xdot_1, the stroke x_d and xdot_d, the
#: damper force the MR-STMD receives (f_act plus a classical TMD's oil damper), the disturbing force on the deck and
#: the end stops' force.
PLANT_LOG = ("time", "deck_displacement", "deck_velocity", "stroke", "stroke_velocity", "damper_force",
             "disturbing_force", "stop_force")
#: With the real damper: the true load-cell force (f_act of the previous tick) and shaker acceleration the sensors
#: read, their readings (laser, LVDT, its velocity estimate, load cell, accelerometer), f_des, f_clip (7), the
#: current command and the coil current.
CHAIN_LOG = ("true_damper_force", "true_shaker_acceleration", "measured_deck_displacement", "measured_stroke",
             "measured_stroke_velocity", "measured_damper_force", "measured_shaker_acceleration", "desired_force",
             "clipped_force", "current_command", "coil_current")


def plant_index(built, acceleration_column: int, acceleration_part_column: int) -> np.ndarray:
    """The plant group's ``index`` (:data:`PLANT_INDEX`) of a built model (twin.plant.model.BuiltModel), with the
    columns of ``acceleration`` and ``acceleration_part`` whose sum is the accelerometer's reading."""
    b = built
    return np.array([b.stroke_qpos, b.stroke_dof, b.deck_qpos, b.deck_dof, b.armature_qpos, b.armature_dof,
                     b.damper_actuator, b.shaker_actuator, acceleration_column, acceleration_part_column],
                    dtype=np.int64)


def set_device_values(values: np.ndarray, tmd) -> None:
    """Writes what the tick reads of the MR-STMD ``tmd`` (TmdParameters) besides its damper: the end stops (travel,
    k_s, c_s; k_s 0 without stops) and the springs' k2 (of which a broken spring takes its share), into a
    simulation's ``chain.values`` row."""
    values[_STOP_TRAVEL], values[_STOP_STIFFNESS], values[_STOP_DAMPING] = tmd.travel, tmd.stop_stiffness, tmd.stop_damping
    values[_SPRING_STIFFNESS] = tmd.spring_stiffness


def column(name: str) -> int:
    """The index of column ``group.matrix.column`` (e.g. 'chain.values.applied_force') in :data:`COLUMNS`."""
    matrix, _, name = name.rpartition(".")
    return COLUMNS[matrix].index(name)


(_START, _TICKS, _TIMESTEP, _LOG_ROW) = range(len(COLUMNS["plant.clock"]))
(_STROKE_Q, _STROKE_V, _DECK_Q, _DECK_V, _ARM_Q, _ARM_V, _DAMPER_U, _SHAKER_U, _ACCELERATION_COLUMN,
 _ACCELERATION_PART_COLUMN) = range(len(PLANT_INDEX))
(_REAL, _FRESH, _NOISE_ROW) = range(len(COLUMNS["chain.flags"]))
(_RESIDUAL, _FORCE_LIMIT, _HALF_OIL, _TORQUE_PER_FORCE, _APPLIED_FORCE, _FEED_FORWARD_CURRENT, _DEMAGNETISING,
 _HELD_ACCELERATION, _STOP_TRAVEL, _STOP_STIFFNESS, _STOP_DAMPING, _SPRING_STIFFNESS) = range(len(COLUMNS["chain.values"]))
(_SUPERVISED, _RESTART, _CAUSE, _WAS_FALLBACK, _FAULT_COUNT, _FAULT_BURSTS,
 _FAULT_NOISE_ROW) = range(len(COLUMNS["safety.flags"]))
(_FAULT_RANGE,) = range(len(COLUMNS["safety.values"]))
(_PHASE, _PHASE_STEP, _HALF_PHASE_STEP, _FEED_FORWARD, _TARGET_POSITION, _TARGET_VELOCITY, _POSITION_GAIN,
 _VELOCITY_GAIN, _KNOWN_FREQUENCY) = range(len(COLUMNS["shaker.values"]))
(_FAILED,) = range(len(COLUMNS["events.pending"]))
(_LAW_HANDLER, _SAFETY_HANDLER) = range(len(COLUMNS["events.handlers"]))
(_L_TIME, _L_X1, _L_V1, _L_XD, _L_VD, _L_FORCE, _L_DISTURBING, _L_STOP) = range(len(PLANT_LOG))
(_L_TRUE_FORCE, _L_TRUE_ACCELERATION, _L_X1M, _L_XDM, _L_VDM, _L_FM, _L_AM, _L_DESIRED, _L_CLIPPED, _L_COMMAND,
 _L_CURRENT) = range(len(CHAIN_LOG))
_LAST_FORCE = DAMPER_STATE.index("last_force")
_COIL_CURRENT = DAMPER_STATE.index("current")
_FALLBACK = SUPERVISOR_STATE.index("fallback")


@intrinsic
def _call_handler(typingctx, address, slot):
    """Calls the C function ``void f(int64 slot)`` at the int64 ``address`` (a Python event handler, through ctypes,
    which takes the GIL: the batch's threads call it one at a time) for the simulation ``slot``."""
    def codegen(context, builder, signature, args):
        kind = ir.FunctionType(ir.VoidType(), [ir.IntType(64)])
        builder.call(builder.inttoptr(args[0], ir.PointerType(kind)), [args[1]])
        return context.get_dummy_value()
    return types.void(types.int64, types.int64), codegen


@njit(inline="always")
def tick_slot(i, plant, law, chain, safety, shaker, tables, logs, events, row):  # pragma: no cover - compiled
    """One control tick of simulation ``i`` (module docstring), each value with the operations of the devices'
    scalar kernels in the stages' order (:data:`STAGES`); its MuJoCo arrays (the plant's qpos, qvel, ctrl and
    accelerometer columns) those of its own MjData (one row), the logs written at ``row`` (and, without a
    harmonic drive, the excitation's terms read at ``row``). Returns early where an event handler failed.

    * sensors: the real damper's laser, LVDT, load cell (the MR damper's force of the previous tick) and
      accelerometer (the shaker's acceleration of the previous step; at the first tick after a reset or a restore
      the held reading) with the seed's noise, and the faults' readings between the readings and the velocity
      estimators (twin.plant.sensors.sensors_tick, twin.plant.faults.fault_readings); the ideal damper's law sees
      the true signals (f_act of the previous tick as the load cell);
    * the law: its sample kernel, its event (Python) where it asks for one, its command f_des;
    * the real damper: the force tracking (its feed-forward current and demagnetising flag kept), the supervisor
      (its fallback current where it falls back, its restart request kept for the event), the driver faults and the
      MR damper at the true x_d, xdot_d; or the ideal damper (7)-(8) with its rated force;
    * the torque -(f + f_stop) L on the rotor with a classical TMD's explicit half of its oil damper and the end
      stops' force (twin.plant.end_stops); the shaker's amplifier
      (feed-forward at mid-step plus the centring loop), the harmonic drive's phase advanced by a step;
    * the logs, then the supervisor's event (a restart of the law, a switch to or from its fallback).
    """
    harmonic = shaker.terms.shape[1] == 0
    qpos, qvel, ctrl, clock, index = plant.qpos, plant.qvel, plant.ctrl, plant.clock, plant.index
    chain_flags, chain_values, safety_flags = chain.flags, chain.values, safety.flags
    signals, shaker_values = law.signals, shaker.values
    plant_log, chain_log = logs.plant, logs.chain
    stroke_q, stroke_v, deck_q, deck_v = index[_STROKE_Q], index[_STROKE_V], index[_DECK_Q], index[_DECK_V]
    t = clock[i, _START] + clock[i, _TICKS] * clock[i, _TIMESTEP]
    clock[i, _TICKS] += 1.0
    x, v = qpos[0, stroke_q], qvel[0, stroke_v]
    x1, v1 = qpos[0, deck_q], qvel[0, deck_v]
    if chain_flags[i, _FRESH] != 0:
        a = chain_values[i, _HELD_ACCELERATION]
        chain_flags[i, _FRESH] = 0
    else:
        a = (plant.acceleration[0, index[_ACCELERATION_COLUMN]]
             + plant.acceleration_part[0, index[_ACCELERATION_PART_COLUMN]])
    g = signals[i]
    g[TIME] = t
    g[EXCITATION_FREQUENCY] = shaker_values[i, _KNOWN_FREQUENCY]
    real = chain_flags[i, _REAL] != 0
    lost = 0.0  # a broken spring's force (twin.plant.faults.fault_spring_force)
    # -- sensors and sensor faults
    if real:
        true_force = chain.damper_states[i, _LAST_FORCE]
        k = safety_flags[i, _FAULT_COUNT]
        noise_row = chain_flags[i, _NOISE_ROW]
        if k == 0:
            x1m, xm, vm, fm, am, v1m = sensors_tick(chain.sensor_rows[i], chain.sensor_states[i], tables.noise,
                                                    noise_row, x1, x, v, true_force, a)
        else:
            x1m, xm, fm, am = sensor_readings(chain.sensor_rows[i], tables.noise, noise_row, x1, x, true_force, a)
            bursts = safety_flags[i, _FAULT_BURSTS] != 0
            first = safety_flags[i, _FAULT_NOISE_ROW] * k if bursts else 0
            x1m, xm, fm, am = fault_readings(safety.fault_tables[i, :k], safety.fault_held[i, :k], t,
                                             tables.fault_noise[first:first + k], safety.values[i, _FAULT_RANGE],
                                             x1m, xm, fm, am)
            if bursts:
                safety_flags[i, _FAULT_NOISE_ROW] += 1
            vm, v1m = estimate_velocities(chain.sensor_rows[i], chain.sensor_states[i], xm, x1m)
        chain_flags[i, _NOISE_ROW] = noise_row + 1
        g[DECK_DISPLACEMENT], g[DECK_VELOCITY], g[STROKE], g[STROKE_VELOCITY] = x1m, v1m, xm, vm
        g[DAMPER_FORCE], g[SHAKER_ACCELERATION] = fm, am
        c = chain_log[:, row, i]
        c[_L_TRUE_FORCE], c[_L_TRUE_ACCELERATION] = true_force, a
        c[_L_X1M], c[_L_XDM], c[_L_VDM], c[_L_FM], c[_L_AM] = x1m, xm, vm, fm, am
    else:
        g[DECK_DISPLACEMENT], g[DECK_VELOCITY], g[STROKE], g[STROKE_VELOCITY] = x1, v1, x, v
        g[DAMPER_FORCE], g[SHAKER_ACCELERATION] = chain_values[i, _APPLIED_FORCE], a
    # -- the law: its sample (and event), its command
    sample, command_kernel = law.kernels[i, 0], law.kernels[i, 1]
    p, s, q = row_address(law.parameters, i), row_address(law.state, i), row_address(signals, i)
    if sample != 0 and call_sample(sample, p, s, q) != 0:
        _call_handler(events.handlers[_LAW_HANDLER], i)
        if events.pending[_FAILED] != 0:
            return
    command = call_command(command_kernel, p, s, q)
    # -- the damper: force tracking, supervisor, driver faults, MR damper; or the ideal damper
    if real:
        current, clipped, feed_forward_current, demagnetising = tracking_tick(
            chain.tracking_rows[i], chain.tracking_states[i], tables.currents, tables.coulomb_forces, command,
            g[STROKE_VELOCITY], g[DAMPER_FORCE])
        chain_values[i, _FEED_FORWARD_CURRENT] = feed_forward_current
        chain_values[i, _DEMAGNETISING] = demagnetising
        applied = current
        if safety_flags[i, _SUPERVISED] != 0:
            _, cause, restart_law, applied = supervisor_tick(
                safety.supervisor_rows[i], safety.supervisor_states[i], tables.currents, tables.coulomb_forces,
                g[DECK_DISPLACEMENT], g[DECK_VELOCITY], g[STROKE], g[STROKE_VELOCITY], g[DAMPER_FORCE],
                g[SHAKER_ACCELERATION], current)
            safety_flags[i, _CAUSE] = cause
            if restart_law:
                safety_flags[i, _RESTART] = 1
        k = safety_flags[i, _FAULT_COUNT]
        if k > 0:
            applied = fault_command(safety.fault_tables[i, :k], t, applied, chain.damper_rows[i])
            lost = fault_spring_force(safety.fault_tables[i, :k], t, x, chain_values[i, _SPRING_STIFFNESS])
        force = mr_damper_tick(chain.damper_rows[i], chain.damper_states[i], applied, x, v)
        c = chain_log[:, row, i]
        c[_L_DESIRED], c[_L_CLIPPED], c[_L_COMMAND] = command, clipped, current
        c[_L_CURRENT] = chain.damper_states[i, _COIL_CURRENT]
    else:
        force = ideal_damper_force(command, v, chain_values[i, _RESIDUAL], chain_values[i, _FORCE_LIMIT])
    chain_values[i, _APPLIED_FORCE] = force
    # -- rotor torque (the damper, a classical TMD's explicit half of its oil damper, the end stops, a broken
    # spring's lost force) and shaker
    half_oil = chain_values[i, _HALF_OIL]
    stop = end_stop_force(x, v, chain_values[i, _STOP_TRAVEL], chain_values[i, _STOP_STIFFNESS],
                          chain_values[i, _STOP_DAMPING])
    ctrl[0, index[_DAMPER_U]] = chain_values[i, _TORQUE_PER_FORCE] * (force + half_oil * v + stop + lost)
    if harmonic:
        forward, position_term, velocity_term = harmonic_terms(
            shaker_values[i, _FEED_FORWARD], shaker_values[i, _TARGET_POSITION], shaker_values[i, _TARGET_VELOCITY],
            shaker_values[i, _PHASE], shaker_values[i, _HALF_PHASE_STEP])
        shaker_values[i, _PHASE] += shaker_values[i, _PHASE_STEP]
    else:
        forward, position_term, velocity_term = shaker.terms[0, row, i], shaker.terms[1, row, i], shaker.terms[2, row, i]
    drive = amplifier_drive(forward, position_term, velocity_term, shaker_values[i, _POSITION_GAIN],
                            shaker_values[i, _VELOCITY_GAIN], x1, qpos[0, index[_ARM_Q]], v1, qvel[0, index[_ARM_V]])
    ctrl[0, index[_SHAKER_U]] = drive
    # -- logs
    r = plant_log[:, row, i]
    r[_L_TIME], r[_L_X1], r[_L_V1], r[_L_XD], r[_L_VD] = t, x1, v1, x, v
    r[_L_FORCE] = force + (half_oil + half_oil) * v
    r[_L_DISTURBING] = -drive
    r[_L_STOP] = stop
    # -- the supervisor's event: a restart of the law, or a switch to or from its fallback
    if real and safety_flags[i, _SUPERVISED] != 0:
        fallback_now = 1 if safety.supervisor_states[i, _FALLBACK] != 0.0 else 0
        if safety_flags[i, _RESTART] != 0 or fallback_now != safety_flags[i, _WAS_FALLBACK]:
            safety_flags[i, _WAS_FALLBACK] = fallback_now
            _call_handler(events.handlers[_SAFETY_HANDLER], i)
            if events.pending[_FAILED] != 0:
                return


#: One tick run at a time per process: the event handlers find their run in :data:`_RUNNING`.
LOCK = threading.Lock()
_RUNNING = [None]
_HANDLER = ctypes.CFUNCTYPE(None, ctypes.c_int64)


class TickRun:
    """The Python side of a running tick (its events), the one place where they are handled.

    Args:
      laws: per simulation, the law's Python object (its rows are the tick's ``law`` rows of that simulation).
      law_group, safety_group, shaker_group: the tick's groups (for the slot's signals, the supervisor's flags,
        the known frequency).
      supervisors: per simulation, the FailSafeSupervisor whose ``after_tick`` runs at its events (None: none);
        its ``restart`` restarts the simulation's force tracking and law.

    Use as a context manager around the ticks (``with run: ...``): it installs itself for the handlers and, on
    leaving, raises the first exception a handler raised (ctypes would only print it).
    """

    def __init__(self, laws, law_group: Law, safety_group: Safety, shaker_group: Shaker, supervisors=None):
        self.laws = laws
        self.law_group, self.safety_group, self.shaker_group = law_group, safety_group, shaker_group
        self.supervisors = supervisors if supervisors is not None else [None] * len(laws)
        self.pending = np.zeros(len(COLUMNS["events.pending"]), dtype=np.int64)
        self.events = Events(_HANDLER_ADDRESSES, self.pending)
        self.error = None
        self.restarted = []  # (slot, tick time [s]) of every restart of a law

    def __enter__(self):
        _RUNNING[0] = self
        return self

    def __exit__(self, kind, error, trace):
        _RUNNING[0] = None
        if self.error is not None and error is None:
            raise self.error
        return False

    def law_event(self, slot: int) -> None:
        """The law of ``slot`` asked for its event: its Python side runs (its rows change in place)."""
        self.laws[slot].on_event()

    def safety_event(self, slot: int) -> None:
        """The supervisor of ``slot`` restarted its law or switched: FailSafeSupervisor.after_tick with the tick's
        outputs (the restart resets the force tracking and the law, which is told the known frequency again)."""
        flags = self.safety_group.flags
        restart = flags[slot, _RESTART] != 0
        flags[slot, _RESTART] = 0
        supervisor = self.supervisors[slot]
        fallback = bool(self.safety_group.supervisor_states[slot, _FALLBACK] != 0.0)
        time = float(self.law_group.signals[slot, TIME])
        if supervisor.after_tick(time, fallback, int(flags[slot, _CAUSE]), restart):
            known = float(self.shaker_group.values[slot, _KNOWN_FREQUENCY])
            self.laws[slot].prepare(None if np.isnan(known) else known)
            self.restarted.append((slot, time))


def _handle(method: str, slot: int) -> None:
    run = _RUNNING[0]
    try:
        getattr(run, method)(int(slot))
    except BaseException as error:  # noqa: BLE001 - nothing may propagate into compiled code
        if run.error is None:
            run.error = error
        run.pending[_FAILED] = 1


def _on_law_event(slot: int) -> None:
    _handle("law_event", slot)


def _on_safety_event(slot: int) -> None:
    _handle("safety_event", slot)


_HANDLERS = (_HANDLER(_on_law_event), _HANDLER(_on_safety_event))  # kept alive for the process
_HANDLER_ADDRESSES = np.array([ctypes.cast(h, ctypes.c_void_p).value for h in _HANDLERS], dtype=np.int64)


# -- the tick over a table of addresses ------------------------------------------------------------------------------
# The compiled single run's MuJoCo callback (twin.engine.compiled) and the batch engine (twin.engine.batch) call the
# tick from C: a table of int64 holds a header (the block's MjData, its tick counter and length) and for every field of every group, in the order of FIELDS, its address, up to three dimensions and, for a matrix,
# its row stride in elements (MuJoCo's batch arrays are views with a stride of their own). The table is filled only
# where the arrays change (fill_table), so a tick costs one C call, not a numba dispatch of every array.

#: The table's header slots.
HEADER = ("data", "step", "steps")
DATA, STEP, STEPS = range(len(HEADER))
_SLOTS_PER_FIELD = 5
FIELD_SLOT = {}
for _group, _fields in FIELDS.items():
    for _field in _fields:
        FIELD_SLOT[_group, _field] = len(HEADER) + _SLOTS_PER_FIELD * len(FIELD_SLOT)
#: The number of int64 slots of a table.
TABLE_SIZE = len(HEADER) + _SLOTS_PER_FIELD * len(FIELD_SLOT)
#: Each field's element type and number of dimensions (:data:`GROUP_FIELDS`).
FIELD_KINDS = {(group, name): (kind, ndim) for group, fields in GROUP_FIELDS.items() for name, kind, ndim in fields}


def fill_table(table: np.ndarray, groups: dict, contiguous: bool = False) -> None:
    """Writes every group's arrays into ``table``: per field (FIELDS' order) its address, shape and, for a matrix,
    its row stride, each checked against :data:`FIELD_KINDS` (its element type and dimensions; C-contiguous, or,
    unless ``contiguous`` (a table for :func:`tick_from_contiguous_table`), a matrix of contiguous rows)."""
    for (group, field), slot in FIELD_SLOT.items():
        array = getattr(groups[group], field)
        kind, ndim = FIELD_KINDS[group, field]
        dtype = np.dtype(kind)
        good = isinstance(array, np.ndarray) and array.dtype == dtype and array.ndim == ndim
        stride = 0
        if good and ndim == 2:
            stride = array.shape[1] if array.shape[0] <= 1 else array.strides[0] // dtype.itemsize
            good = ((array.strides[1] == dtype.itemsize or array.shape[1] <= 1) and stride >= array.shape[1]
                    and (array.shape[0] <= 1 or array.strides[0] % dtype.itemsize == 0))
            good = good and (array.flags.c_contiguous or not contiguous)
        elif good:
            good = array.flags.c_contiguous
        if not good:
            raise TypeError(f"{group}.{field} of the tick must be a {kind} array of {ndim} dimensions (contiguous "
                            f"rows); got {getattr(array, 'dtype', type(array))} {getattr(array, 'shape', '')}")
        table[slot] = array.ctypes.data
        table[slot + 1:slot + 1 + ndim] = array.shape
        table[slot + 4] = stride


@intrinsic
def _float_pointer(typingctx, address):
    """The int64 ``address`` as a float64 pointer (for numba.carray)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], ir.PointerType(ir.DoubleType()))
    return types.CPointer(types.float64)(types.int64), codegen


@intrinsic
def _int_pointer(typingctx, address):
    """The int64 ``address`` as an int64 pointer (for numba.carray)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], ir.PointerType(ir.IntType(64)))
    return types.CPointer(types.int64)(types.int64), codegen


@njit(inline="always")
def _vector(pointer, c, slot):  # pragma: no cover - compiled
    """The table's 1-D array at ``slot`` (its element type that of ``pointer``)."""
    return carray(pointer, (c[slot + 1],))


@njit(inline="always")
def _matrix(pointer, c, slot):  # pragma: no cover - compiled
    """The table's C-contiguous matrix at ``slot``."""
    return carray(pointer, (c[slot + 1], c[slot + 2]))


@njit(inline="always")
def _cube(c, slot):  # pragma: no cover - compiled
    """The table's C-contiguous float64 array of three dimensions at ``slot``."""
    return carray(_float_pointer(c[slot]), (c[slot + 1], c[slot + 2], c[slot + 3]))


# the first slot of each group's fields (its fields follow in the order of FIELDS)
_S = _SLOTS_PER_FIELD
_PLANT, _LAW, _CHAIN = FIELD_SLOT["plant", "qpos"], FIELD_SLOT["law", "kernels"], FIELD_SLOT["chain", "flags"]
_SAFETY, _SHAKER = FIELD_SLOT["safety", "flags"], FIELD_SLOT["shaker", "values"]
_TABLES, _LOGS, _EVENTS = FIELD_SLOT["tables", "noise"], FIELD_SLOT["logs", "plant"], FIELD_SLOT["events", "handlers"]


@njit(inline="always")
def table_events(c):  # pragma: no cover - compiled
    """The events group of a table."""
    return Events(_vector(_int_pointer(c[_EVENTS]), c, _EVENTS),
                  _vector(_int_pointer(c[_EVENTS + _S]), c, _EVENTS + _S))


@njit(inline="always")
def _groups(c, matrix):  # pragma: no cover - compiled
    """The law, chain, safety, shaker, tables and logs groups of the table ``c`` (field by field, in the order of
    :data:`FIELDS` and :data:`FIELD_KINDS`), its matrices read by ``matrix`` (:func:`_matrix`)."""
    def f(slot):
        return matrix(_float_pointer(c[slot]), c, slot)

    def i(slot):
        return matrix(_int_pointer(c[slot]), c, slot)

    b = _LAW
    law = Law(i(b), f(b + _S), f(b + 2 * _S), f(b + 3 * _S))
    b = _CHAIN
    chain = Chain(i(b), f(b + _S), f(b + 2 * _S), f(b + 3 * _S), f(b + 4 * _S), f(b + 5 * _S), f(b + 6 * _S),
                  f(b + 7 * _S))
    b = _SAFETY
    safety = Safety(i(b), f(b + _S), f(b + 2 * _S), f(b + 3 * _S), _cube(c, b + 4 * _S), f(b + 5 * _S))
    b = _SHAKER
    shaker = Shaker(f(b), _cube(c, b + _S))
    b = _TABLES
    tables = Tables(f(b), _vector(_float_pointer(c[b + _S]), c, b + _S),
                    _vector(_float_pointer(c[b + 2 * _S]), c, b + 2 * _S),
                    _vector(_float_pointer(c[b + 3 * _S]), c, b + 3 * _S))
    b = _LOGS
    logs = Logs(_cube(c, b), _cube(c, b + _S))
    return law, chain, safety, shaker, tables, logs


@njit(cache=True, nogil=True, error_model="numpy")
def tick_from_contiguous_table(c, row):  # pragma: no cover - compiled
    """:func:`tick_slot` of the one simulation of a table of C-contiguous arrays (the compiled single run's: one
    MjData's and one law's own), the logs at ``row``."""
    b = _PLANT
    plant = Plant(_matrix(_float_pointer(c[b]), c, b), _matrix(_float_pointer(c[b + _S]), c, b + _S),
                  _matrix(_float_pointer(c[b + 2 * _S]), c, b + 2 * _S),
                  _matrix(_float_pointer(c[b + 3 * _S]), c, b + 3 * _S),
                  _matrix(_float_pointer(c[b + 4 * _S]), c, b + 4 * _S),
                  _matrix(_float_pointer(c[b + 5 * _S]), c, b + 5 * _S),
                  _vector(_int_pointer(c[b + 6 * _S]), c, b + 6 * _S))
    law, chain, safety, shaker, tables, logs = _groups(c, _matrix)
    tick_slot(0, plant, law, chain, safety, shaker, tables, logs, table_events(c), row)


# -- the batch engine's control callback ------------------------------------------------------------------------------
# The batch engine (twin.engine.batch) steps its simulations many steps per call of mujoco.batch, on the batch's
# threads; MuJoCo calls its control callback inside each simulation's mj_step, where TwinPlant's loop runs its chain
# (twin.engine.compiled's module docstring), and there the callback runs that simulation's tick (:func:`tick_slot`).
# A batch table is a tick's table followed by :data:`BATCH_HEADER` and the simulations' MjData addresses: the
# callback finds its simulation by the address MuJoCo passes, reads qpos, qvel, ctrl and the accelerometer's arrays
# through that MjData's pointers (at the byte offsets the engine found and checked, twin.engine.batch), the other
# groups through the table, and writes the logs at the simulation's own row (the plant's clock ``log_row``: each
# simulation ticks in its own thread). While ``discovering``, a call only records its MjData's address.

#: The batch table's slots after the tick's table.
BATCH_HEADER = ("simulations", "discovering", "discovered", "qpos_offset", "qvel_offset", "ctrl_offset",
                "acceleration_offset", "acceleration_part_offset")
(SIMULATIONS, DISCOVERING, DISCOVERED, QPOS_OFFSET, QVEL_OFFSET, CTRL_OFFSET, ACCELERATION_OFFSET,
 ACCELERATION_PART_OFFSET) = range(TABLE_SIZE, TABLE_SIZE + len(BATCH_HEADER))
#: The slot of the first simulation's MjData address in a batch table.
BATCH_DATA = TABLE_SIZE + len(BATCH_HEADER)


def batch_table(n: int) -> np.ndarray:
    """A zero batch table for n simulations (its ``acceleration_part_offset`` -1: the plant's own zero column)."""
    table = np.zeros(BATCH_DATA + n, dtype=np.int64)
    table[SIMULATIONS], table[ACCELERATION_PART_OFFSET] = n, -1
    return table


@intrinsic
def address_of(typingctx, pointer):
    """The void pointer ``pointer`` as an int64."""
    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], ir.IntType(64))
    return types.int64(types.voidptr), codegen


@intrinsic
def store(typingctx, address, value):
    """Writes the int64 ``value`` at ``address``."""
    def codegen(context, builder, signature, args):
        builder.store(args[1], builder.inttoptr(args[0], ir.PointerType(ir.IntType(64))))
        return context.get_dummy_value()
    return types.void(types.int64, types.int64), codegen


@intrinsic
def _load(typingctx, address):
    """The int64 at ``address``."""
    def codegen(context, builder, signature, args):
        return builder.load(builder.inttoptr(args[0], ir.PointerType(ir.IntType(64))))
    return types.int64(types.int64), codegen


def global_table(name: str, size: int):
    """An intrinsic giving the address of a global array of ``size`` int64 named ``name`` in the caller's own
    compiled code (so a callback needs no per-process constant and numba caches it on disk with the rest)."""
    @intrinsic
    def table_address(typingctx):
        def codegen(context, builder, signature, args):
            kind = ir.ArrayType(ir.IntType(64), size)
            try:
                table = builder.module.get_global(name)
            except KeyError:
                table = ir.GlobalVariable(builder.module, kind, name)
                table.linkage = "internal"
                table.initializer = ir.Constant(kind, None)
            return builder.ptrtoint(table, ir.IntType(64))
        return types.int64(), codegen
    return table_address


@njit(cache=True, nogil=True, error_model="numpy")
def _batch_tick(address, data):  # pragma: no cover - compiled
    """The tick of the simulation whose MjData is at ``data``, on the batch table at ``address``; nothing for an
    MjData not in the table, nor after an event handler failed."""
    c = carray(_int_pointer(address), BATCH_DATA)
    if c[DISCOVERING] != 0:
        c[DISCOVERED] = data
        return
    n = c[SIMULATIONS]
    datas = carray(_int_pointer(address + 8 * BATCH_DATA), n)
    s = 0
    while s < n and datas[s] != data:
        s += 1
    if s == n:
        return
    events = table_events(c)
    if events.pending[_FAILED] != 0:
        return
    b = _PLANT
    part = c[ACCELERATION_PART_OFFSET]
    plant = Plant(carray(_float_pointer(_load(data + c[QPOS_OFFSET])), (1, c[b + 2])),
                  carray(_float_pointer(_load(data + c[QVEL_OFFSET])), (1, c[b + _S + 2])),
                  carray(_float_pointer(_load(data + c[CTRL_OFFSET])), (1, c[b + 2 * _S + 2])),
                  carray(_float_pointer(_load(data + c[ACCELERATION_OFFSET])), (1, c[b + 3 * _S + 2])),
                  carray(_float_pointer(_load(data + part) if part >= 0 else c[b + 4 * _S]), (1, c[b + 4 * _S + 2])),
                  _matrix(_float_pointer(c[b + 5 * _S]), c, b + 5 * _S), _vector(_int_pointer(c[b + 6 * _S]), c, b + 6 * _S))
    law, chain, safety, shaker, tables, logs = _groups(c, _matrix)
    clock = plant.clock
    row = int(clock[s, _LOG_ROW])
    clock[s, _LOG_ROW] = row + 1 if row + 1 < logs.plant.shape[1] else 0
    tick_slot(s, plant, law, chain, safety, shaker, tables, logs, events, row)


_batch_context = global_table("twin_batch_context", 1)
_BATCH_CALLBACK = [None, None]  # the cfunc (loaded on first use) and its context cell


def batch_callback():
    """Returns the batch engine's control callback, a numba cfunc ``void(const mjModel*, mjData*)`` (compiled on
    first use and cached on disk), and its context cell (a numpy view of one int64: the batch table's address, 0 for
    none). Called with a null model, the callback writes its cell's address at ``data``."""
    if _BATCH_CALLBACK[0] is None:
        @cfunc(types.void(types.voidptr, types.voidptr), nopython=True, cache=True)
        def batch_control(model, data):  # pragma: no cover - compiled
            cell = _batch_context()
            if address_of(model) == 0:
                store(address_of(data), cell)
                return
            table = _load(cell)
            if table != 0:
                _batch_tick(table, address_of(data))

        address = ctypes.c_int64(0)
        batch_control.ctypes(None, ctypes.byref(address))
        _BATCH_CALLBACK[0] = batch_control
        _BATCH_CALLBACK[1] = np.ctypeslib.as_array((ctypes.c_int64 * 1).from_address(address.value))
    return _BATCH_CALLBACK[0], _BATCH_CALLBACK[1]


_NO_CLOCK = []


def no_clock():
    """A timer callback for MuJoCo's ``mjcb_time`` that reads no clock (a numba cfunc ``double(void)`` returning 0,
    compiled on first use and cached on disk). Without a timer callback MuJoCo times every stage of every step
    (mjData.timer) with the system's clock, which costs about a third of the twin's step where the clock is slow to
    read, as on a virtual machine (docs/speed.md). The engines keep no stage timings: the batch engine and the
    compiled single run install this one while they step."""
    if not _NO_CLOCK:
        @cfunc(types.float64(), nopython=True, cache=True)
        def zero_clock():  # pragma: no cover - compiled
            return 0.0

        _NO_CLOCK.append(zero_clock)
    return _NO_CLOCK[0]


@contextlib.contextmanager
def control_callback(callback):
    """MuJoCo's control callback ``callback`` (a cfunc ``void(const mjModel*, mjData*)``) installed while inside, and
    its stage timers off (:func:`no_clock`). MuJoCo's callbacks are process-global: the caller holds :data:`LOCK`
    (one tick run at a time per process), and the callbacks found are put back on leaving."""
    control, clock = mujoco.get_mjcb_control(), mujoco.get_mjcb_time()
    mujoco.set_mjcb_control(callback.ctypes)
    mujoco.set_mjcb_time(no_clock().ctypes)
    try:
        yield
    finally:
        mujoco.set_mjcb_control(control)
        mujoco.set_mjcb_time(clock)
