"""TwinPlant's control loop run in C: a block of steps as one ``mujoco.mj_step(model, data, nstep)`` call, the
control chain as MuJoCo's control callback (issue 13).

TwinPlant's Python loop (twin.engine.simulation) costs about 3-4 us per tick on top of the 1 ms step of MuJoCo
(about 5 us here): ``mj_step1`` -> controller -> damper -> amplifier -> logs -> ``mj_step2``. MuJoCo calls its
control callback ``mjcb_control`` inside ``mj_step`` exactly where TwinPlant's loop runs its chain: after the
position and velocity stages (sensors included: ``mj_step1`` ends with the same call), before the actuation
stage. With a compiled C callback doing the chain, ``mj_step(nstep=n)`` runs the whole block without Python,
and as the arithmetic is the loop's, operation by operation, the trajectory and the record are the loop's to
the bit (tests/test_compiled_path.py).

The callback is a numba ``cfunc``, loaded once per process (:func:`compile_time`: about 10 ms from numba's disk
cache; its first compile, on a fresh install or after a change of this file, takes a few seconds; numba's cache
does not see a change of a kernel in another module, so after editing twin.engine.tick or a device's kernel,
delete ``twin/engine/__pycache__/compiled.*.nb?`` (the same holds for every cached kernel that calls another
file's: ``find . -name '*.nb?' -delete`` clears them all)) and installed
with ``mujoco.set_mjcb_control`` only for the block, in a ``try``/``finally``. It is process-global: unlike a
Python callback it does not make model compiles fail, but a compile calls it once, so it does nothing for any
other MjData than the block's (it checks the data's address; another simulation stepping meanwhile is left alone
too), and one block runs at a time (a lock; a second thread takes the loop). Its work is :func:`_tick`; it finds
the block's arrays through one table of addresses, a global array of the callback's own compiled code (so the
callback has no per-process constant and numba caches it on disk), filled before each block.

Per tick it runs the chain of twin.engine.tick, the one the batch engine runs over its slots, at n = 1: the
sensors (twin.engine.tick.sense; with the ideal damper the true signals), the estimators' samples
(controllers.vectorised.estimator_samples) and the law-to-torque chain (twin.engine.tick.actuate: the force law or
a switching law, the force tracking and the MR damper or the ideal damper, the rotor's torque, the amplifier's
drive from the excitation's terms of the tick); each simulation's value of the engine's per-simulation arrays is
a slot of one float table (or of the address table, for the flags), its devices' rows are the scalar devices'
own arrays. The rare event of a semi-active law (a confirmed zero crossing of x_d, about six per second) calls
back into Python (a ctypes callback) to run the controller's own ``apply_estimates``, as
:class:`controllers.vectorised.VectorisedController` does. The tick then logs what TwinPlant's record and the
real damper's Python wrappers keep (the sensors' rows of SensorSuite.log, f_des, f_clip, the current command and
the coil current); the logs are handed to them after the block.

Covered (:func:`covers`): the ideal damper (7)-(8) without sensors, or the real damper's chain (sensors, force
tracking, MR damper, with the fail-safe supervisor and a FaultSet's sensor and driver faults if the plant has
them), with no control, the passive law, a switching law of controllers.groundhook or C1-C3, control at every
physics step, no energy recording or modal-mass schedule, and an integrator other than RK4 (under RK4 ``mj_step``
calls the callback at its four stages, while the loop's ``mj_step2`` integrates with Euler): every configuration
the batch engine runs. The supervisor's rare events (a restart of the law, a switch to or from its fallback) call
back into Python as the law's do, for its ``restart`` and its event list. Everything else (a controller of one's
own, a controller crash, a sub-stepped control period, energy, a modal-mass schedule) runs on TwinPlant's loop. A
run that makes MuJoCo warn is run again on the loop from the state before the block (the devices and the noise
generators put back too), so its SimulationError names the same step and counts.
"""

from __future__ import annotations

import ctypes
import threading
import time

import mujoco
import numpy as np
from llvmlite import ir
from numba import carray, cfunc, njit, types
from numba.extending import intrinsic

from controllers.force_tracking import ForceTrackingController
from controllers.groundhook import SwitchingController
from controllers.passive import NoControl, PassiveViscous
from controllers.semi_active import SemiActiveController
from controllers.supervisor import PARAMETER_COLUMNS as SUPERVISOR_PARAMETERS
from controllers.supervisor import FailSafeSupervisor
from controllers.supervisor import STATE_COLUMNS as SUPERVISOR_STATE
from controllers.vectorised import estimator_samples
from twin.engine.tick import actuate, sense
from twin.plant.dampers import IdealDamper
from twin.plant.faults import TABLE_COLUMNS as FAULT_COLUMNS
from twin.plant.faults import FaultSet
from twin.plant.mr_damper import MrDamper
from twin.plant.record import empty_record
from twin.plant.sensors import SensorSuite

__all__ = ["LAWS", "MINIMUM_STEPS", "advance", "compile_time", "covers", "register_measured_chain"]

#: The shortest run the block takes: its setup costs about 70-100 us (addresses, the state kept for a warning,
#: installing the callback) and it saves about 3 us per tick, so it breaks even at 20-35 steps (measured with
#: runs of 1-100 steps on the shared machine: at 50 steps 360 vs 410 us passive, 380 vs 480 us C2); shorter
#: runs (an environment's steps) stay on the loop.
MINIMUM_STEPS = 50

#: The controllers the compiled tick runs, by class (exact classes: a subclass may change ``__call__``).
LAWS = (NoControl, PassiveViscous, SwitchingController, SemiActiveController)

# The table of addresses and integers (the callback's global array) and of floats (_FLOATS) the callback reads,
# one each per process; their slots:
(_DATA, _STEP, _STEPS, _QPOS, _QVEL, _CTRL, _SENSORDATA, _NQ, _NV, _NU, _NSENSOR, _I_XD, _I_VD, _I_ACC, _Q_DECK,
 _V_DECK, _Q_ARM, _V_ARM, _A_DAMPER, _A_SHAKER, _FLOAT_TABLE, _EVENT, _FAILED,
 # the force law: the switching law's code (0: the force law (1)), the estimators of C1-C3 and their events
 _LAW, _SEMI_ACTIVE, _ESTIMATING, _EVENTS, _FREQUENCY_STATE, _FREQUENCY_STATE_SIZE, _FREQUENCY_PARAMETERS,
 _FREQUENCY_PARAMETERS_SIZE, _AMPLITUDE_STATE, _AMPLITUDE_STATE_SIZE, _AMPLITUDE_PARAMETERS,
 _AMPLITUDE_PARAMETERS_SIZE,
 # the excitation's terms and the record of every tick
 _FORWARD, _POSITION_TERM, _VELOCITY_TERM, _LOG_T, _LOG_X1, _LOG_XD, _LOG_VD, _LOG_F, _LOG_FW, _LOG_V1,
 # the real damper's chain (_CHAIN 0: the ideal damper): sensors, force tracking, MR damper, and their logs; the
 # supervisor's and the driver faults' flags, all 0 here
 _CHAIN, _FRESH, _SUPERVISED, _RESTART, _FAULT_COUNTS, _FAULT_BURSTS, _FAULT_NOISE_ROW, _NOISE_ROW, _NOISE,
 _NOISE_ROWS, _SENSOR_ROW, _SENSOR_ROW_SIZE, _SENSOR_STATE, _SENSOR_STATE_SIZE, _TRACKING_ROW, _TRACKING_ROW_SIZE,
 _TRACKING_STATE, _TRACKING_STATE_SIZE, _CURRENTS, _COULOMB_FORCES, _BINGHAM_SIZE, _DAMPER_ROW, _DAMPER_ROW_SIZE,
 _DAMPER_STATE, _DAMPER_STATE_SIZE, _SUPERVISOR_ROW, _SUPERVISOR_ROW_SIZE, _SUPERVISOR_STATE, _SUPERVISOR_STATE_SIZE,
 _FAULT_TABLE, _FAULT_TABLE_COLUMNS, _FAULT_HELD, _SENSOR_LOG, _LOG_DESIRED, _LOG_CLIPPED, _LOG_COMMAND,
 _LOG_CURRENT,
 # the fail-safe supervisor's events (a restart of the law, a switch to or from the fallback) and the driver and
 # sensor faults' rows and noise stream
 _SUPERVISOR_EVENT, _RESTARTED_AT, _FAULT_ROWS, _FAULT_NOISE, _FAULT_NOISE_SIZE) = range(87)
_CONTEXT_SIZE = 96
# The floats: the constants of the run and the one simulation's values of twin.engine.tick's per-simulation arrays
(_T0, _H, _TORQUE_PER_FORCE, _HALF_OIL, _POSITION_GAIN, _VELOCITY_GAIN, _RESIDUAL, _FORCE_LIMIT, _VISCOUS,
 _STIFFNESS, _FRICTION, _HIGH, _LOW, _APPLIED_FORCE, _F_MEASURED, _CONTROL_X, _CONTROL_V, _CONTROL_X1, _CONTROL_V1,
 _MEASURED_FORCE, _HELD_ACCELERATION, _ACCELERATION_PART, _FAULT_RANGE, _SIM_TIME, _FEED_FORWARD, _DEMAGNETISING,
 _PHASE, _HALF_DPHASE, _SHAKER_FEED_FORWARD, _TARGET_POSITION, _TARGET_VELOCITY, _SENSED_X1, _SENSED_ACCELERATION,
 _SENSED_FORCE, _SUPERVISOR_CAUSE, _WAS_FALLBACK) = range(36)
_FLOATS_SIZE = 40
#: The columns of the sensors' log: SensorSuite.log's row of a tick (twin.plant.sensors).
_SENSOR_LOG_COLUMNS = 11
_FLOATS = np.zeros(_FLOATS_SIZE)
# what the ideal damper's block gives the chain's arrays that twin.engine.tick reads only with the real damper,
# and the rows of a supervisor and of driver faults, which the block does not run
_SUPERVISOR_FALLBACK = SUPERVISOR_STATE.index("fallback")
_UNUSED = np.zeros(max(len(SUPERVISOR_PARAMETERS), len(SUPERVISOR_STATE), len(FAULT_COLUMNS), 4))
_TABLE_NAME = "twin_compiled_context"
_LOCK = threading.Lock()
_EVENT_TYPE = ctypes.CFUNCTYPE(None)
_CALLBACK = [None, None, 0.0]  # the cfunc (loaded on first use), its context table, its load/compile time [s]
_BLOCK = [None]  # the Python side of the running block (its event handler and any exception it raised)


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


@intrinsic
def _call(typingctx, address):
    """Calls the C function ``void f(void)`` at the int64 ``address`` (the Python event handler, through ctypes,
    which takes the GIL)."""
    def codegen(context, builder, signature, args):
        function = builder.inttoptr(args[0], ir.PointerType(ir.FunctionType(ir.VoidType(), [])))
        builder.call(function, [])
        return context.get_dummy_value()
    return types.void(types.int64), codegen


@njit(inline="always")
def _floats(context, slot, size):  # pragma: no cover - compiled
    """The float64 array of ``size`` at the address in the table's ``slot`` (inlined: the slots are constants, and
    a compiled function would be specialised and cached for each)."""
    return carray(_float_pointer(context[slot]), size)


@njit(inline="always")
def _row(context, slot, size_slot):  # pragma: no cover - compiled
    """The float64 row at the table's ``slot`` (its size at ``size_slot``) as the (1, size) array of one
    simulation's device row in twin.engine.tick."""
    return carray(_float_pointer(context[slot]), (1, context[size_slot]))


@njit(inline="always")
def _column(context, slot, n):  # pragma: no cover - compiled
    """The float64 log of n ticks at the table's ``slot`` as the (n, 1) log of one simulation."""
    return carray(_float_pointer(context[slot]), (n, 1))


@njit(inline="always")
def _flag(context, slot):  # pragma: no cover - compiled
    """The table's int64 ``slot`` itself as a one-simulation array (a flag or counter of twin.engine.tick)."""
    return context[slot:slot + 1]


@njit(cache=True, nogil=True, error_model="numpy")
def _tick(context_address, data_address):  # pragma: no cover - compiled
    """One control tick of the block's simulation: twin.engine.tick's sensors, the estimators' samples, and
    twin.engine.tick's law-to-torque chain with the excitation's terms of this tick, at n = 1, on the arrays the
    table at ``context_address`` names (MjData's own for the state and the controls); then the logs of the tick.
    A confirmed zero crossing of a semi-active law calls the Python event handler between the estimators and the
    force law, as VectorisedController.estimate does. Does nothing for another MjData than the block's, nor past
    the block's last step, nor after an event handler failed."""
    context = carray(_int_pointer(context_address), _CONTEXT_SIZE)
    if context[_DATA] != data_address:  # not the block's simulation (a model compile, another thread)
        return
    k = context[_STEP]
    n = context[_STEPS]
    if k >= n or context[_FAILED] != 0:
        return
    context[_STEP] = k + 1
    floats = _floats(context, _FLOAT_TABLE, _FLOATS_SIZE)
    qpos = _floats(context, _QPOS, context[_NQ])
    qvel = _floats(context, _QVEL, context[_NV])
    ctrl = _floats(context, _CTRL, context[_NU])
    sensordata = _floats(context, _SENSORDATA, context[_NSENSOR])
    i_xd, i_vd, i_acc = context[_I_XD], context[_I_VD], context[_I_ACC]
    q_deck, q_arm, v_deck, v_arm = context[_Q_DECK], context[_Q_ARM], context[_V_DECK], context[_V_ARM]
    xd, vd = sensordata[i_xd:i_xd + 1], sensordata[i_vd:i_vd + 1]
    deck_q, deck_v = qpos[q_deck:q_deck + 1], qvel[v_deck:v_deck + 1]
    control_x, control_v = floats[_CONTROL_X:_CONTROL_X + 1], floats[_CONTROL_V:_CONTROL_V + 1]
    control_x1, control_v1 = floats[_CONTROL_X1:_CONTROL_X1 + 1], floats[_CONTROL_V1:_CONTROL_V1 + 1]
    measured_force = floats[_MEASURED_FORCE:_MEASURED_FORCE + 1]
    sim_time = floats[_SIM_TIME:_SIM_TIME + 1]
    real = _flag(context, _CHAIN)
    fault_counts = _flag(context, _FAULT_COUNTS)
    fault_table = carray(_float_pointer(context[_FAULT_TABLE]), (1, context[_FAULT_ROWS], context[_FAULT_TABLE_COLUMNS]))
    supervisor_state = _row(context, _SUPERVISOR_STATE, _SUPERVISOR_STATE_SIZE)
    t = floats[_T0] + k * floats[_H]
    sim_time[0] = t
    damper_row = _row(context, _DAMPER_ROW, _DAMPER_ROW_SIZE)
    damper_state = _row(context, _DAMPER_STATE, _DAMPER_STATE_SIZE)
    f_previous = floats[_APPLIED_FORCE]
    floats[_F_MEASURED] = f_previous  # the loop's measurements.damper_force: the previous tick's f_act
    if real[0] == 0:  # the ideal damper: the law sees the true signals (as the batch's ideal-damper slots)
        control_x, control_v, control_x1, control_v1 = xd, vd, deck_q, deck_v
    else:
        sense(real, xd, vd, deck_q, sensordata[i_acc:i_acc + 1],
              floats[_ACCELERATION_PART:_ACCELERATION_PART + 1],
              _flag(context, _FRESH), _row(context, _SENSOR_ROW, _SENSOR_ROW_SIZE),
              _row(context, _SENSOR_STATE, _SENSOR_STATE_SIZE),
              carray(_float_pointer(context[_NOISE]), (context[_NOISE_ROWS], 4)), _flag(context, _NOISE_ROW),
              damper_state, control_x, control_v, measured_force, floats[_SENSED_X1:_SENSED_X1 + 1].reshape((1, 1)),
              floats[_SENSED_ACCELERATION:_SENSED_ACCELERATION + 1].reshape((1, 1)),
              floats[_SENSED_FORCE:_SENSED_FORCE + 1].reshape((1, 1)), 0, deck_v, control_x1, control_v1,
              floats[_HELD_ACCELERATION:_HELD_ACCELERATION + 1], fault_counts, fault_table,
              carray(_float_pointer(context[_FAULT_HELD]), (1, context[_FAULT_ROWS])),
              _floats(context, _FAULT_NOISE, context[_FAULT_NOISE_SIZE]),
              _flag(context, _FAULT_NOISE_ROW), _flag(context, _FAULT_BURSTS), floats[_FAULT_RANGE:_FAULT_RANGE + 1],
              sim_time)
        # SensorSuite.log's row of the tick (the sensors' Python side reads it)
        log = carray(_float_pointer(context[_SENSOR_LOG]), (n, _SENSOR_LOG_COLUMNS))
        log[k, 0] = t
        log[k, 1] = deck_q[0]
        log[k, 2] = xd[0]
        log[k, 3] = vd[0]
        log[k, 4] = f_previous
        log[k, 5] = sensordata[i_acc]  # of the previous step (mj_step2), as the loop's
        log[k, 6] = control_x1[0]
        log[k, 7] = control_x[0]
        log[k, 8] = control_v[0]
        log[k, 9] = measured_force[0]
        log[k, 10] = floats[_SENSED_ACCELERATION]
        floats[_F_MEASURED] = measured_force[0]
    if context[_SEMI_ACTIVE] != 0 and estimator_samples(
            control_x, _flag(context, _SEMI_ACTIVE), _flag(context, _ESTIMATING),
            _row(context, _FREQUENCY_STATE, _FREQUENCY_STATE_SIZE),
            _row(context, _FREQUENCY_PARAMETERS, _FREQUENCY_PARAMETERS_SIZE),
            _row(context, _AMPLITUDE_STATE, _AMPLITUDE_STATE_SIZE),
            _row(context, _AMPLITUDE_PARAMETERS, _AMPLITUDE_PARAMETERS_SIZE), _flag(context, _EVENTS)):
        _call(context[_EVENT])  # a half cycle ended: the controller's own law update (Python) sets k and Fc
        if context[_FAILED] != 0:
            return
    bingham = context[_BINGHAM_SIZE]
    actuate(xd, vd, control_x, control_v, floats[_VISCOUS:_VISCOUS + 1], floats[_STIFFNESS:_STIFFNESS + 1],
            floats[_FRICTION:_FRICTION + 1], floats[_RESIDUAL:_RESIDUAL + 1], floats[_FORCE_LIMIT:_FORCE_LIMIT + 1],
            floats[_HALF_OIL:_HALF_OIL + 1], floats[_TORQUE_PER_FORCE:_TORQUE_PER_FORCE + 1],
            ctrl[context[_A_DAMPER]:context[_A_DAMPER] + 1], floats[_PHASE:_PHASE + 1],
            floats[_HALF_DPHASE:_HALF_DPHASE + 1], floats[_SHAKER_FEED_FORWARD:_SHAKER_FEED_FORWARD + 1],
            floats[_TARGET_POSITION:_TARGET_POSITION + 1], floats[_TARGET_VELOCITY:_TARGET_VELOCITY + 1],
            floats[_POSITION_GAIN:_POSITION_GAIN + 1], floats[_VELOCITY_GAIN:_VELOCITY_GAIN + 1], deck_q,
            qpos[q_arm:q_arm + 1], deck_v, qvel[v_arm:v_arm + 1], ctrl[context[_A_SHAKER]:context[_A_SHAKER] + 1],
            _column(context, _LOG_X1, n), _column(context, _LOG_XD, n), _column(context, _LOG_F, n),
            _column(context, _LOG_FW, n), _column(context, _LOG_VD, n), k, real,
            _row(context, _TRACKING_ROW, _TRACKING_ROW_SIZE), _row(context, _TRACKING_STATE, _TRACKING_STATE_SIZE),
            _floats(context, _CURRENTS, bingham), _floats(context, _COULOMB_FORCES, bingham), measured_force,
            damper_row, damper_state, _column(context, _LOG_DESIRED, n), _column(context, _LOG_CLIPPED, n),
            _column(context, _LOG_COMMAND, n), _column(context, _LOG_CURRENT, n), _flag(context, _LAW),
            floats[_HIGH:_HIGH + 1], floats[_LOW:_LOW + 1], control_x1, control_v1, _flag(context, _SUPERVISED),
            _row(context, _SUPERVISOR_ROW, _SUPERVISOR_ROW_SIZE),
            supervisor_state, _flag(context, _RESTART), fault_counts,
            fault_table, sim_time, False, _floats(context, _FORWARD, n)[k:k + 1],
            _floats(context, _POSITION_TERM, n)[k:k + 1], _floats(context, _VELOCITY_TERM, n)[k:k + 1],
            floats[_APPLIED_FORCE:_APPLIED_FORCE + 1], floats[_FEED_FORWARD:_FEED_FORWARD + 1],
            floats[_DEMAGNETISING:_DEMAGNETISING + 1], floats[_SUPERVISOR_CAUSE:_SUPERVISOR_CAUSE + 1])
    if context[_SUPERVISED] != 0:  # the supervisor restarted the law or switched: its Python side (events, reset)
        fallback = supervisor_state[0, _SUPERVISOR_FALLBACK]
        if context[_RESTART] != 0 or fallback != floats[_WAS_FALLBACK]:
            floats[_WAS_FALLBACK] = fallback
            _call(context[_SUPERVISOR_EVENT])
            if context[_FAILED] != 0:
                return
    _floats(context, _LOG_T, n)[k] = t
    _floats(context, _LOG_V1, n)[k] = deck_v[0]


@intrinsic
def _address_of(typingctx, pointer):
    """The void pointer ``pointer`` as an int64."""
    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], ir.IntType(64))
    return types.int64(types.voidptr), codegen


@intrinsic
def _context_table(typingctx):
    """The address of the context table: a global array of int64 in the callback's own compiled code (so the
    callback needs no per-process constant and is cached on disk with the rest)."""
    def codegen(context, builder, signature, args):
        kind = ir.ArrayType(ir.IntType(64), _CONTEXT_SIZE)
        try:
            table = builder.module.get_global(_TABLE_NAME)
        except KeyError:
            table = ir.GlobalVariable(builder.module, kind, _TABLE_NAME)
            table.linkage = "internal"
            table.initializer = ir.Constant(kind, None)
        return builder.ptrtoint(table, ir.IntType(64))
    return types.int64(), codegen


@intrinsic
def _store(typingctx, address, value):
    """Writes the int64 ``value`` at ``address``."""
    def codegen(context, builder, signature, args):
        builder.store(args[1], builder.inttoptr(args[0], ir.PointerType(ir.IntType(64))))
        return context.get_dummy_value()
    return types.void(types.int64, types.int64), codegen


def _compiled_callback():
    """Returns the control callback, a numba cfunc ``void(const mjModel*, mjData*)``, loaded (or, the first time,
    compiled and cached on disk) on the first call in the process, and the context table it reads (a numpy
    view of its global array). Called with a null model, the callback writes the table's address at ``data``."""
    if _CALLBACK[0] is None:
        start = time.perf_counter()

        @cfunc(types.void(types.voidptr, types.voidptr), nopython=True, cache=True)
        def control(model, data):  # pragma: no cover - compiled
            table = _context_table()
            if _address_of(model) == 0:
                _store(_address_of(data), table)
            else:
                _tick(table, _address_of(data))

        address = ctypes.c_int64(0)
        control.ctypes(None, ctypes.byref(address))
        table = np.ctypeslib.as_array((ctypes.c_int64 * _CONTEXT_SIZE).from_address(address.value))
        _CALLBACK[0], _CALLBACK[1], _CALLBACK[2] = control, table, time.perf_counter() - start
    return _CALLBACK[0], _CALLBACK[1]


def compile_time() -> float:
    """Returns the wall time [s] the control callback took to compile in this process (compiling it now if it was
    not yet): the cfunc, and :func:`_tick` (from numba's disk cache after the first process)."""
    _compiled_callback()
    return _CALLBACK[2]


class _Block:
    """The Python side of a running block: the controller whose law an event recomputes, the fail-safe supervisor
    (None: none), the excitation's omega (a restarted law told it again), and the exception an event handler
    raised, if any."""

    def __init__(self, controller, supervisor=None, known_frequency=None):
        self.controller, self.supervisor, self.known_frequency, self.error = controller, supervisor, known_frequency, None


def _copy_law(law) -> None:
    """A semi-active law's applied k and Fc into the tick's table."""
    if type(law) is SemiActiveController:
        _FLOATS[_STIFFNESS] = law.applied_stiffness
        _FLOATS[_FRICTION] = law.applied_friction


def _on_event() -> None:
    """A confirmed zero crossing of x_d in a semi-active controller's estimators (called from the compiled tick,
    through ctypes): the controller takes its estimators' omega_w and X_d and recomputes its law
    (SemiActiveController._new_half_cycle); k and Fc go to the tick's table. An exception stops the block's
    ticks and is raised when the block ends (ctypes would only print it)."""
    block = _BLOCK[0]
    try:
        controller = block.controller
        estimator = controller.frequency_estimator
        omega = controller.estimated_frequency if estimator is None else estimator.angular_frequency
        amplitude = controller.amplitude_estimator
        controller.apply_estimates(omega, amplitude.amplitude, amplitude.half_cycles)
        _copy_law(controller)
    except BaseException as error:  # noqa: BLE001 - nothing may propagate into MuJoCo's C code
        block.error = error
        _CALLBACK[1][_FAILED] = 1


def _on_supervisor_event() -> None:
    """The supervisor's kernel asked for the law's restart or switched to or from its fallback (called from the
    compiled tick, through ctypes): FailSafeSupervisor.after_tick with the tick's outputs (the restart: the force
    tracking's and the law's reset; the switch's event), then the restarted law's k and Fc into the tick's table
    (a known excitation frequency told again, as the law's next call would)."""
    block = _BLOCK[0]
    table = _CALLBACK[1]
    try:
        restart = table[_RESTART] != 0
        table[_RESTART] = 0
        fallback = bool(block.supervisor.state[_SUPERVISOR_FALLBACK] != 0.0)  # the kernel's flag of this tick
        if block.supervisor.after_tick(float(_FLOATS[_SIM_TIME]), fallback, int(_FLOATS[_SUPERVISOR_CAUSE]), restart):
            table[_RESTARTED_AT] = table[_STEP]
            law = block.controller
            if type(law) is SemiActiveController and law.frequency_source == "known" \
                    and block.known_frequency != law.estimated_frequency:
                law._set_known_frequency(block.known_frequency)
            _copy_law(law)
    except BaseException as error:  # noqa: BLE001 - nothing may propagate into MuJoCo's C code
        block.error = error
        table[_FAILED] = 1


_EVENT_HANDLER = _EVENT_TYPE(_on_event)  # kept alive for the process
_EVENT_ADDRESS = ctypes.cast(_EVENT_HANDLER, ctypes.c_void_p).value
_SUPERVISOR_HANDLER = _EVENT_TYPE(_on_supervisor_event)
_SUPERVISOR_ADDRESS = ctypes.cast(_SUPERVISOR_HANDLER, ctypes.c_void_p).value


def _contiguous(array) -> bool:
    return isinstance(array, np.ndarray) and array.dtype == np.float64 and array.flags.c_contiguous


def register_measured_chain(logged_type, damper_view_type) -> None:
    """Tells the compiled block the wrapper types of twin.engine.measured's chain (the logged force tracking and
    the damper view around it), whose per-tick bookkeeping it does (its logs are filled after the block)."""
    _MEASURED_CHAIN[:] = [logged_type, damper_view_type]


_MEASURED_CHAIN: list = []


def _chain(plant):
    """Returns (logged wrapper, force tracking, MR damper) if the plant runs twin.engine.measured's chain of
    devices that the block covers (sensors, with the plant's sensor faults if any, the force tracking, the MR
    damper), else None."""
    if not _MEASURED_CHAIN:
        return None
    logged_type, view_type = _MEASURED_CHAIN
    logged, view, sensors = plant.controller, plant.damper, plant.sensors
    if type(logged) is not logged_type or type(view) is not view_type or view.logged is not logged:
        return None
    tracking, damper = logged.controller, logged.damper
    if type(tracking) is not ForceTrackingController or type(damper) is not MrDamper:
        return None
    if type(sensors) is not SensorSuite or sensors.faults is not (plant.faults if plant.faults is not None
                                                                   and plant.faults.has_sensor_faults else None):
        return None
    arrays = (sensors.row, sensors.state, sensors._noise, tracking.row, tracking.state, *tracking.bingham.tables,
              damper.row, damper.state)
    return (logged, tracking, damper) if all(_contiguous(a) for a in arrays) else None


def covers(plant) -> bool:
    """Whether the compiled block can run this TwinPlant's configuration (module docstring): the ideal damper
    without sensors, or the real damper's chain of twin.engine.measured (sensors, force tracking, MR damper), with
    a force law of :data:`LAWS` (C1-C3 with their estimators' own arrays), control at every step, with the real
    damper the fail-safe supervisor and the faults (a FaultSet's sensor and driver faults) if any, no energy
    recording or modal-mass schedule, an integrator other than RK4."""
    chain = _chain(plant)
    if chain is not None:
        law = chain[1].force_law
    elif type(plant.damper) is IdealDamper and plant.sensors is None:
        law = plant.controller
    else:
        return False
    if type(law) not in LAWS:
        return False
    if plant.energy or plant.modal_mass_schedule is not None:
        return False
    supervisor, faults = plant.supervisor, plant.faults
    if supervisor is not None and (chain is None or type(supervisor) is not FailSafeSupervisor
                                   or not (_contiguous(supervisor.row) and _contiguous(supervisor.state))):
        return False
    if faults is not None and (chain is None or type(faults) is not FaultSet or faults.crashes
                               or not (_contiguous(faults.table) and _contiguous(faults.held))):
        return False
    if plant.settings.substeps != 1 or plant.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4:
        return False
    if type(law) is SemiActiveController:
        estimators = [law.amplitude_estimator]
        if law.frequency_estimator is not None:
            estimators.append(law.frequency_estimator)
        if not all(_contiguous(e.state) and _contiguous(e.parameters) for e in estimators):
            return False
    return True


def advance(plant, n: int, forward, position_term, velocity_term, known_frequency):
    """Steps the covered plant (:func:`covers`) n >= 1 times as its loop would, in one ``mj_step(nstep=n)``
    call with the compiled tick as MuJoCo's control callback, and returns the record; or returns None, the plant
    untouched, where the loop must run instead: fewer than :data:`MINIMUM_STEPS` steps, another block is running (another thread), a control callback
    is installed, the data has warned before, or MuJoCo warned during the block (the plant is then put back to
    its state before the block, so that the loop reports the warning as it does)."""
    if n < MINIMUM_STEPS or not _LOCK.acquire(blocking=False):
        return None
    try:
        return _advance_locked(plant, n, forward, position_term, velocity_term, known_frequency)
    finally:
        _LOCK.release()


_TRACKING_OUTPUTS = ("desired_force", "clipped_force", "feed_forward_current", "command_current", "demagnetising")


def _saved_devices(law, chain, sensors, supervisor, faults):
    """The devices' state before a block (the law's, and the chain's: sensors with their noise stream, force
    tracking, MR damper, supervisor, faults with their noise stream), for :func:`_restore_devices`."""
    saved_law = _law_state(law) if type(law) is SemiActiveController else None
    if chain is None:
        return saved_law, None, None
    _, tracking, damper = chain
    saved_chain = (sensors._rng.bit_generator.state, sensors._noise, sensors._index,
                   sensors.state.copy(), tracking.state.copy(),
                   tuple(getattr(tracking, name) for name in _TRACKING_OUTPUTS), damper.state.copy())
    saved_safety = (None if supervisor is None else (supervisor.state.copy(), list(supervisor.events),
                                                      supervisor.fallback, supervisor.restarts),
                    None if faults is None else (faults.held.copy(), faults._rng.bit_generator.state, faults._noise,
                                                 faults._index))
    return saved_law, saved_chain, saved_safety


def _restore_devices(law, chain, sensors, supervisor, faults, saved) -> None:
    saved_law, saved_chain, saved_safety = saved
    if saved_law is not None:
        _restore(law, saved_law)
    if saved_chain is not None:
        _, tracking, damper = chain
        rng_state, sensors._noise, sensors._index, sensor_state, tracking_state, outputs, damper_state = saved_chain
        sensors._rng.bit_generator.state = rng_state
        sensors.state[:] = sensor_state
        tracking.state[:] = tracking_state
        for name, value in zip(_TRACKING_OUTPUTS, outputs):
            setattr(tracking, name, value)
        damper.state[:] = damper_state
    if saved_safety is not None:
        saved_supervisor, saved_faults = saved_safety
        if saved_supervisor is not None:
            state, supervisor.events, supervisor.fallback, supervisor.restarts = saved_supervisor
            supervisor.state[:] = state
        if saved_faults is not None:
            held, rng_state, faults._noise, faults._index = saved_faults
            faults.held[:] = held
            faults._rng.bit_generator.state = rng_state


def _fault_noise_table(faults, n: int):
    """The noise bursts' draws of a FaultSet for the next n ticks as one flat array (row after row of one draw per
    fault, from the FaultSet's current row; FaultSet.readings draws a block when a tick needs one, so the blocks
    it would draw meanwhile are drawn now, in the same order), the FaultSet left at the block and row the loop
    would leave it at; without a noise burst, one row of zeros (never read)."""
    if not faults._bursts:
        return np.zeros(max(1, len(faults.faults)))
    rows, parts, left = faults._BLOCK, [], n
    while left > 0:
        if faults._index == rows:
            faults._noise = faults._rng.standard_normal((rows, len(faults.faults)))
            faults._index = 0
        used = min(left, rows - faults._index)
        parts.append(faults._noise[faults._index:faults._index + used])
        faults._index += used
        left -= used
    return np.ascontiguousarray(np.concatenate(parts)).ravel()


def _noise_table(sensors, n: int):
    """The sensors' draws for the next n ticks as one table, and its first row: the rest of the current block,
    then the blocks SensorSuite.measure would draw meanwhile (drawn now, in the same order, so the generator ends
    where the loop's would); the suite is left at the block and row the loop would leave it at."""
    rows = sensors._noise.shape[0]
    start = sensors._index
    if n <= rows - start:
        table = sensors._noise
        sensors._index = start + n
        return table, start
    parts = [sensors._noise[start:]]
    left = n - (rows - start)
    while left > 0:
        sensors._next_block()
        parts.append(sensors._noise)
        used = min(left, rows)
        sensors._index = used
        left -= used
    return np.ascontiguousarray(np.concatenate(parts)), 0


def _template(plant):
    """The table's slots that stay for the plant's MjData (its arrays' addresses, sizes, the model's indices),
    built once per plant (reading an address costs 1-3 us); None if an array is not contiguous."""
    d, b = plant.data, plant.built
    cached = plant.__dict__.get("_compiled_template")
    if cached is not None and cached[0] is d and cached[1][_DATA] == d._address:  # not a copy of the plant's
        return cached[1]
    arrays = (d.qpos, d.qvel, d.ctrl, d.sensordata)
    if not all(_contiguous(array) for array in arrays):
        return None
    c = np.zeros(_CONTEXT_SIZE, dtype=np.int64)
    c[_FLOAT_TABLE] = _FLOATS.ctypes.data
    c[_DATA] = d._address
    for slot, array in zip((_QPOS, _QVEL, _CTRL, _SENSORDATA), arrays):
        c[slot] = array.ctypes.data
    c[_NQ], c[_NV], c[_NU], c[_NSENSOR] = (array.size for array in arrays)
    c[_I_XD], c[_I_VD], c[_I_ACC] = b.sensor_stroke, b.sensor_stroke_velocity, b.sensor_armature_acceleration
    c[_Q_DECK], c[_V_DECK], c[_Q_ARM], c[_V_ARM] = b.deck_qpos, b.deck_dof, b.armature_qpos, b.armature_dof
    c[_A_DAMPER], c[_A_SHAKER] = b.damper_actuator, b.shaker_actuator
    c[_EVENT], c[_SUPERVISOR_EVENT] = _EVENT_ADDRESS, _SUPERVISOR_ADDRESS
    plant.__dict__["_compiled_template"] = (d, c)
    return c


_UNUSED_ROWS = (_FREQUENCY_STATE, _FREQUENCY_PARAMETERS, _AMPLITUDE_STATE, _AMPLITUDE_PARAMETERS, _SENSOR_ROW,
                _SENSOR_STATE, _TRACKING_ROW, _TRACKING_STATE, _DAMPER_ROW, _DAMPER_STATE, _SUPERVISOR_ROW,
                _SUPERVISOR_STATE, _FAULT_TABLE, _FAULT_HELD, _FAULT_NOISE, _NOISE, _CURRENTS, _COULOMB_FORCES, _SENSOR_LOG,
                _LOG_DESIRED, _LOG_CLIPPED, _LOG_COMMAND, _LOG_CURRENT)


def _advance_locked(plant, n, forward, position_term, velocity_term, known_frequency):
    m, d = plant.model, plant.data
    if mujoco.get_mjcb_control() is not None or d.warning.number.any():
        return None
    template = _template(plant)
    if template is None:
        return None
    callback, c = _compiled_callback()
    chain = _chain(plant)
    sensors = plant.sensors
    law = chain[1].force_law if chain is not None else plant.controller
    semi_active = type(law) is SemiActiveController
    if semi_active and law.frequency_source == "known" and known_frequency != law.estimated_frequency:
        law._set_known_frequency(known_frequency)  # as its __call__ at the first tick (and the batch's)
    # the state before the block, put back if MuJoCo warns
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state, spec)
    supervisor, faults = plant.supervisor, plant.faults
    saved = _saved_devices(law, chain, sensors, supervisor, faults)

    arrays = [np.ascontiguousarray(a, dtype=float) for a in (forward, position_term, velocity_term)]
    rec = empty_record(n, False)
    logs = (rec.time, rec.deck_displacement, rec.stroke, rec.stroke_velocity, rec.damper_force, rec.disturbing_force,
            rec.deck_velocity)
    c[:] = template
    c[_STEPS] = n
    for slot in _UNUSED_ROWS:  # what this block does not use: rows of one zero, never read
        c[slot] = _UNUSED.ctypes.data
    for slot in (_FREQUENCY_STATE_SIZE, _FREQUENCY_PARAMETERS_SIZE, _AMPLITUDE_STATE_SIZE,
                 _AMPLITUDE_PARAMETERS_SIZE, _SENSOR_ROW_SIZE, _SENSOR_STATE_SIZE, _TRACKING_ROW_SIZE,
                 _TRACKING_STATE_SIZE, _DAMPER_ROW_SIZE, _DAMPER_STATE_SIZE, _SUPERVISOR_ROW_SIZE,
                 _SUPERVISOR_STATE_SIZE, _FAULT_TABLE_COLUMNS, _FAULT_ROWS, _FAULT_NOISE_SIZE, _NOISE_ROWS,
                 _BINGHAM_SIZE):
        c[slot] = 1
    for slot, array in zip((_FORWARD, _POSITION_TERM, _VELOCITY_TERM), arrays):
        c[slot] = array.ctypes.data
    for slot, array in zip((_LOG_T, _LOG_X1, _LOG_XD, _LOG_VD, _LOG_F, _LOG_FW, _LOG_V1), logs):
        c[slot] = array.ctypes.data
    f = _FLOATS
    f[:] = 0.0
    f[_T0], f[_H] = d.time, m.opt.timestep
    f[_TORQUE_PER_FORCE] = -plant.tmd.lever_arm
    oil = plant.tmd.viscous_damping
    f[_HALF_OIL] = 0.5 * oil  # the explicit half of a classical TMD's oil damper (the record adds both halves)
    f[_POSITION_GAIN], f[_VELOCITY_GAIN] = plant._centering_gains()
    f[_APPLIED_FORCE] = plant.last_damper_force
    f[_FORCE_LIMIT] = np.inf
    if type(law) is PassiveViscous:
        f[_VISCOUS] = law.damping
    elif type(law) is SwitchingController:
        c[_LAW] = law.code
        f[_HIGH], f[_LOW] = law.high, law.low
    elif semi_active:
        f[_STIFFNESS], f[_FRICTION] = law.applied_stiffness, law.applied_friction
        frequency, amplitude = law.frequency_estimator, law.amplitude_estimator
        c[_SEMI_ACTIVE], c[_ESTIMATING] = 1, frequency is not None
        rows = [(_AMPLITUDE_STATE, _AMPLITUDE_STATE_SIZE, amplitude.state),
                (_AMPLITUDE_PARAMETERS, _AMPLITUDE_PARAMETERS_SIZE, amplitude.parameters)]
        if frequency is not None:
            rows += [(_FREQUENCY_STATE, _FREQUENCY_STATE_SIZE, frequency.state),
                     (_FREQUENCY_PARAMETERS, _FREQUENCY_PARAMETERS_SIZE, frequency.parameters)]
        for slot, size, array in rows:
            c[slot], c[size] = array.ctypes.data, array.size
    chain_logs = None
    if chain is None:
        f[_RESIDUAL], f[_FORCE_LIMIT] = plant.damper.residual_force, plant.damper._limit
    else:
        _, tracking, damper = chain
        noise, c[_NOISE_ROW] = _noise_table(sensors, n)
        sensor_log = np.empty((n, _SENSOR_LOG_COLUMNS))
        chain_logs = [np.empty(n) for _ in range(4)]  # f_des, f_clip, the current command, the coil current
        currents, coulomb_forces = tracking.bingham.tables
        c[_CHAIN] = 1
        c[_NOISE], c[_NOISE_ROWS] = noise.ctypes.data, noise.shape[0]
        c[_CURRENTS], c[_COULOMB_FORCES], c[_BINGHAM_SIZE] = currents.ctypes.data, coulomb_forces.ctypes.data, currents.size
        for slot, size, array in ((_SENSOR_ROW, _SENSOR_ROW_SIZE, sensors.row),
                                  (_SENSOR_STATE, _SENSOR_STATE_SIZE, sensors.state),
                                  (_TRACKING_ROW, _TRACKING_ROW_SIZE, tracking.row),
                                  (_TRACKING_STATE, _TRACKING_STATE_SIZE, tracking.state),
                                  (_DAMPER_ROW, _DAMPER_ROW_SIZE, damper.row),
                                  (_DAMPER_STATE, _DAMPER_STATE_SIZE, damper.state)):
            c[slot], c[size] = array.ctypes.data, array.size
        c[_SENSOR_LOG] = sensor_log.ctypes.data
        if supervisor is not None:
            c[_SUPERVISED] = 1
            for slot, size, array in ((_SUPERVISOR_ROW, _SUPERVISOR_ROW_SIZE, supervisor.row),
                                      (_SUPERVISOR_STATE, _SUPERVISOR_STATE_SIZE, supervisor.state)):
                c[slot], c[size] = array.ctypes.data, array.size
            f[_WAS_FALLBACK] = supervisor.state[_SUPERVISOR_FALLBACK]
        c[_RESTARTED_AT] = -1
        if faults is not None and faults.faults:
            fault_noise = _fault_noise_table(faults, n)
            c[_FAULT_COUNTS], c[_FAULT_ROWS] = len(faults.faults), len(faults.faults)
            c[_FAULT_TABLE], c[_FAULT_TABLE_COLUMNS] = faults.table.ctypes.data, faults.table.shape[1]
            c[_FAULT_HELD], c[_FAULT_BURSTS] = faults.held.ctypes.data, faults._bursts
            c[_FAULT_NOISE], c[_FAULT_NOISE_SIZE] = fault_noise.ctypes.data, fault_noise.size
            f[_FAULT_RANGE] = faults.stroke_range
        for slot, array in zip((_LOG_DESIRED, _LOG_CLIPPED, _LOG_COMMAND, _LOG_CURRENT), chain_logs):
            c[slot] = array.ctypes.data
    block = _Block(law, supervisor, known_frequency)
    _BLOCK[0] = block
    warnings = d.warning.number.copy(), d.warning.lastinfo.copy()
    mujoco.set_mjcb_control(callback.ctypes)
    try:
        mujoco.mj_step(m, d, nstep=n)
    finally:
        mujoco.set_mjcb_control(None)
        _BLOCK[0] = None
        c[_DATA] = 0
    if block.error is not None:
        raise block.error
    if c[_STEP] != n:
        raise RuntimeError(f"the compiled block ran {int(c[_STEP])} of its {n} ticks")  # MuJoCo skipped the callback
    if not np.array_equal(d.warning.number, warnings[0]):  # MuJoCo warned: back to the start, for the loop
        mujoco.mj_setState(m, d, state, spec)
        for i in range(len(d.warning)):
            d.warning[i].number, d.warning[i].lastinfo = int(warnings[0][i]), int(warnings[1][i])
        _restore_devices(law, chain, sensors, supervisor, faults, saved)
        return None
    plant.last_damper_force = float(f[_APPLIED_FORCE])
    meas = plant.measurements
    meas.excitation_frequency = known_frequency
    meas.time = float(rec.time[-1])
    if chain is None:
        meas.deck_displacement, meas.deck_velocity = float(rec.deck_displacement[-1]), float(rec.deck_velocity[-1])
        meas.stroke, meas.stroke_velocity = float(rec.stroke[-1]), float(rec.stroke_velocity[-1])
        meas.damper_force = float(f[_F_MEASURED])
    else:
        _end_chain(chain, sensors, meas, sensor_log, chain_logs, restarted_last=c[_RESTARTED_AT] == n)
    return rec


def _end_chain(chain, sensors, meas, sensor_log, chain_logs, restarted_last: bool) -> None:
    """Leaves the real damper's devices, their logs and the measurements as the loop would after the block (the
    force tracking's outputs as its reset left them if the supervisor restarted it at the block's last tick)."""
    logged, tracking, _ = chain
    last = sensor_log[-1]
    meas.deck_displacement, meas.stroke, meas.stroke_velocity = float(last[6]), float(last[7]), float(last[8])
    meas.damper_force, meas.shaker_acceleration = float(last[9]), float(last[10])
    meas.deck_velocity = float(_FLOATS[_CONTROL_V1])
    if sensors.log is not None:
        sensors.log.append(sensor_log)  # one entry for the block's rows (SensorSuite.take_log)
    for values, log in zip((logged.desired, logged.clipped, logged.command, logged.current), chain_logs):
        values.extend(log.tolist())
    if restarted_last:
        return
    desired, clipped, command, _ = chain_logs
    tracking.desired_force, tracking.clipped_force = float(desired[-1]), float(clipped[-1])
    tracking.command_current = float(command[-1])
    tracking.feed_forward_current = float(_FLOATS[_FEED_FORWARD])
    tracking.demagnetising = bool(_FLOATS[_DEMAGNETISING])


_LAW_VALUES = tuple(name for name in SemiActiveController.__slots__
                    if name not in ("frequency_estimator", "amplitude_estimator"))


def _law_state(controller: SemiActiveController):
    """The semi-active controller's state (its law's values, all immutable, and copies of its estimators' rows),
    for :func:`_restore`."""
    frequency = controller.frequency_estimator
    return (tuple(getattr(controller, name) for name in _LAW_VALUES),
            None if frequency is None else frequency.state.copy(), controller.amplitude_estimator.state.copy())


def _restore(controller: SemiActiveController, saved) -> None:
    """Puts the semi-active controller back to the state ``saved`` by :func:`_law_state`, in place."""
    values, frequency_state, amplitude_state = saved
    for name, value in zip(_LAW_VALUES, values):
        setattr(controller, name, value)
    if frequency_state is not None:
        controller.frequency_estimator.state[:] = frequency_state
    controller.amplitude_estimator.state[:] = amplitude_state
