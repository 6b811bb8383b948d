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
cache; its first compile, after a change of this file, takes about 3 s on the shared machine) and installed with ``mujoco.set_mjcb_control`` only for the block, in a ``try``/``finally``. It is process-global:
unlike a Python callback it does not make model compiles fail, but a compile calls it once, so it does nothing
for any other MjData than the block's (it checks the data's address; another simulation stepping meanwhile is
left alone too), and one block runs at a time (a lock; a second thread takes the loop). Its work is
:func:`_tick`; it finds
the block's arrays through one table of addresses, a global array of the callback's own compiled code (so the
callback has no per-process constant and numba caches it on disk: it loads in about 10 ms), filled before
each block. Per tick it calls the compiled kernels the loop and the batch engine call: the estimators' samples (controllers.estimators.frequency_sample,
amplitude_sample), controllers.groundhook.switching_force, twin.plant.dampers.ideal_damper_force and
twin.plant.shaker.amplifier_drive; the rare event of a semi-active law (a confirmed zero crossing of x_d,
about six per second) calls back into Python (a ctypes callback) to run the controller's own
``apply_estimates``, as :class:`controllers.vectorised.VectorisedController` does.

With the real MR damper (twin.engine.measured's chain, registered by that module), the tick also runs the
sensors (twin.plant.sensors.sensors_tick on the seed's noise, drawn for the whole block before it, in the loop's
order), the force tracking (controllers.force_tracking.tracking_tick) and the damper
(twin.plant.mr_damper.mr_damper_tick), and logs what the chain's Python wrappers keep; the logs are handed to
them after the block.

Covered (:func:`covers`): the ideal damper (7)-(8) without sensors, or the real damper's chain (sensors without
faults, force tracking, MR damper), with no control, the passive law, a switching law of controllers.groundhook
or C1-C3, control at every physics step, no supervisor, driver faults, energy recording or modal-mass schedule,
and an integrator other than RK4 (under RK4 ``mj_step`` calls the callback at its four stages, while the loop's
``mj_step2`` integrates with Euler). Everything else (a controller of one's own, the supervisor, faults, a
sub-stepped control period, energy, a modal-mass schedule) runs on TwinPlant's loop. A run that makes MuJoCo
warn is run again on the loop from the state before the block (the devices and the noise generator put back
too), so its SimulationError names the same step and counts.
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

from controllers.estimators import amplitude_sample, frequency_sample
from controllers.force_tracking import ForceTrackingController, tracking_tick
from controllers.groundhook import SwitchingController, switching_force
from controllers.passive import NoControl, PassiveViscous
from controllers.semi_active import SemiActiveController, force_law
from twin.plant.dampers import IdealDamper, ideal_damper_force
from twin.plant.mr_damper import STATE_COLUMNS as MR_STATE_COLUMNS
from twin.plant.mr_damper import MrDamper, mr_damper_tick
from twin.plant.record import empty_record
from twin.plant.sensors import SensorSuite, sensors_tick
from twin.plant.shaker import amplifier_drive

__all__ = ["LAW_CODES", "MINIMUM_STEPS", "advance", "compile_time", "covers", "register_measured_chain"]

#: The shortest run the block takes: its setup costs about 70-100 us (addresses, the state kept for a warning,
#: installing the callback) and it saves about 3 us per tick, so it breaks even at 20-35 steps (measured with
#: runs of 1-100 steps on the shared machine: at 50 steps 360 vs 410 us passive, 380 vs 480 us C2); shorter
#: runs (an environment's steps) stay on the loop.
MINIMUM_STEPS = 50

#: The controller kinds of the compiled tick, by class (exact classes: a subclass may change ``__call__``).
LAW_CODES = {NoControl: 0, PassiveViscous: 1, SwitchingController: 2, SemiActiveController: 3}

# The table of addresses and integers (the callback's global array) and of floats (_FLOATS) the callback reads,
# one each per process; their slots:
(_DATA, _STEP, _STEPS, _QPOS, _QVEL, _CTRL, _SENSORDATA, _NQ, _NV, _NU, _NSENSOR, _I_X1, _I_XD, _I_VD, _Q_DECK,
 _V_DECK, _Q_ARM, _V_ARM, _A_DAMPER, _A_SHAKER, _LAW, _SWITCHING_CODE, _ESTIMATING, _EVENT, _FORWARD, _POSITION_TERM,
 _VELOCITY_TERM, _LOG_T, _LOG_X1, _LOG_XD, _LOG_VD, _LOG_F, _LOG_FW, _LOG_V1, _FREQUENCY_STATE,
 _FREQUENCY_PARAMETERS, _AMPLITUDE_STATE, _AMPLITUDE_PARAMETERS, _FREQUENCY_STATE_SIZE, _FREQUENCY_PARAMETERS_SIZE,
 _AMPLITUDE_STATE_SIZE, _AMPLITUDE_PARAMETERS_SIZE, _FAILED, _FLOAT_TABLE,
 # the real damper's chain (0: the ideal damper): sensors, force tracking, MR damper, and their logs
 _CHAIN, _I_ACC, _SENSOR_ROW, _SENSOR_ROW_SIZE, _SENSOR_STATE, _SENSOR_STATE_SIZE, _NOISE, _NOISE_ROWS, _NOISE_ROW,
 _TRACKING_ROW, _TRACKING_ROW_SIZE, _TRACKING_STATE, _TRACKING_STATE_SIZE, _CURRENTS, _COULOMB_FORCES,
 _BINGHAM_SIZE, _DAMPER_ROW, _DAMPER_ROW_SIZE, _DAMPER_STATE, _DAMPER_STATE_SIZE, _SENSOR_LOG, _CHAIN_LOG) = range(66)
_CONTEXT_SIZE = 72
(_T0, _H, _TORQUE_PER_FORCE, _HALF_OIL, _OIL, _POSITION_GAIN, _VELOCITY_GAIN, _RESIDUAL, _FORCE_LIMIT, _VISCOUS,
 _HIGH, _LOW, _STIFFNESS, _FRICTION, _F_ACT, _F_MEASURED, _DECK_VELOCITY_ESTIMATE, _FEED_FORWARD,
 _DEMAGNETISING) = range(19)
_FLOATS_SIZE = 24
#: The columns of the chain's logs: SensorSuite.log's row of a tick (twin.plant.sensors), and what
#: twin.engine.measured's logged controller and damper keep (f_des, f_clip, the current command, the coil current).
_SENSOR_LOG_COLUMNS = 11
_CHAIN_LOG_COLUMNS = 4
_COIL_CURRENT = MR_STATE_COLUMNS.index("current")
_FLOATS = np.zeros(_FLOATS_SIZE)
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


@njit(cache=True, nogil=True, error_model="numpy")
def _tick(context_address, data_address):  # pragma: no cover - compiled
    """One control tick of TwinPlant's loop (twin.engine.simulation.TwinPlant._advance), on the arrays the table
    at ``context_address`` names, with the loop's operations in the loop's order: the measurements from the
    sensors of the position and velocity stages (x1, x_d, xdot_d; the deck's xdot_1 from qvel), the controller's
    command, the ideal damper's force (7)-(8), the rotor's torque -f L with the explicit half of the oil damper,
    the amplifier's drive and the logs of the tick. Does nothing for another MjData than the block's, nor past the
    block's last step, nor after an event handler failed."""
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
    xd = sensordata[context[_I_XD]]
    vd = sensordata[context[_I_VD]]
    chain = context[_CHAIN] != 0
    f_previous = floats[_F_ACT]
    floats[_F_MEASURED] = f_previous  # the loop's measurements.damper_force: the previous tick's f_act
    if chain:  # the sensors (SensorSuite.measure): the controller sees their readings
        acceleration = sensordata[context[_I_ACC]]  # of the previous step (mj_step2), as the loop's
        true_x1 = sensordata[context[_I_X1]]
        row = context[_NOISE_ROW]
        context[_NOISE_ROW] = row + 1
        noise = carray(_float_pointer(context[_NOISE]), (context[_NOISE_ROWS], 4))
        x1, x, v, measured_force, measured_acceleration, v1 = sensors_tick(
            _floats(context, _SENSOR_ROW, context[_SENSOR_ROW_SIZE]),
            _floats(context, _SENSOR_STATE, context[_SENSOR_STATE_SIZE]), noise, row, true_x1, xd, vd, f_previous,
            acceleration)
        log = carray(_float_pointer(context[_SENSOR_LOG]), (n, _SENSOR_LOG_COLUMNS))
        log[k, 0] = floats[_T0] + k * floats[_H]
        log[k, 1] = true_x1
        log[k, 2] = xd
        log[k, 3] = vd
        log[k, 4] = f_previous
        log[k, 5] = acceleration
        log[k, 6] = x1
        log[k, 7] = x
        log[k, 8] = v
        log[k, 9] = measured_force
        log[k, 10] = measured_acceleration
        floats[_F_MEASURED] = measured_force
        floats[_DECK_VELOCITY_ESTIMATE] = v1
    else:
        x, v, x1, v1 = xd, vd, sensordata[context[_I_X1]], qvel[context[_V_DECK]]
        measured_force = f_previous
    law = context[_LAW]
    if law == 0:  # NoControl
        command = 0.0
    elif law == 1:  # PassiveViscous
        command = floats[_VISCOUS] * v
    elif law == 2:  # a switching law of controllers.groundhook (SwitchingController.__call__)
        command = switching_force(context[_SWITCHING_CODE], floats[_HIGH], floats[_LOW], x1, v1, x, v)
    else:  # C1-C3 (SemiActiveController.__call__)
        if context[_ESTIMATING] != 0:
            frequency_sample(_floats(context, _FREQUENCY_STATE, context[_FREQUENCY_STATE_SIZE]),
                             _floats(context, _FREQUENCY_PARAMETERS, context[_FREQUENCY_PARAMETERS_SIZE]), x)
        if amplitude_sample(_floats(context, _AMPLITUDE_STATE, context[_AMPLITUDE_STATE_SIZE]),
                            _floats(context, _AMPLITUDE_PARAMETERS, context[_AMPLITUDE_PARAMETERS_SIZE]), x):
            _call(context[_EVENT])  # a half cycle ended: the controller's own law update (Python) sets k and Fc
            if context[_FAILED] != 0:
                return
        command = force_law(0.0, floats[_STIFFNESS], floats[_FRICTION], x, v)
    if chain:  # the force tracking (ForceTrackingController.__call__) and the MR damper (MrDamper.force)
        bingham = context[_BINGHAM_SIZE]
        current, clipped, feed_forward, demagnetising = tracking_tick(
            _floats(context, _TRACKING_ROW, context[_TRACKING_ROW_SIZE]),
            _floats(context, _TRACKING_STATE, context[_TRACKING_STATE_SIZE]), _floats(context, _CURRENTS, bingham),
            _floats(context, _COULOMB_FORCES, bingham), command, v, measured_force)
        damper_state = _floats(context, _DAMPER_STATE, context[_DAMPER_STATE_SIZE])
        f_act = mr_damper_tick(_floats(context, _DAMPER_ROW, context[_DAMPER_ROW_SIZE]), damper_state, current, xd, vd)
        logged = carray(_float_pointer(context[_CHAIN_LOG]), (n, _CHAIN_LOG_COLUMNS))
        logged[k, 0] = command
        logged[k, 1] = clipped
        logged[k, 2] = current
        logged[k, 3] = damper_state[_COIL_CURRENT]
        floats[_FEED_FORWARD] = feed_forward
        floats[_DEMAGNETISING] = 1.0 if demagnetising else 0.0
    else:
        f_act = ideal_damper_force(command, vd, floats[_RESIDUAL], floats[_FORCE_LIMIT])
    floats[_F_ACT] = f_act
    ctrl[context[_A_DAMPER]] = floats[_TORQUE_PER_FORCE] * (f_act + floats[_HALF_OIL] * vd)
    q_deck, q_arm, v_deck, v_arm = context[_Q_DECK], context[_Q_ARM], context[_V_DECK], context[_V_ARM]
    drive = amplifier_drive(_floats(context, _FORWARD, n)[k], _floats(context, _POSITION_TERM, n)[k],
                            _floats(context, _VELOCITY_TERM, n)[k], floats[_POSITION_GAIN], floats[_VELOCITY_GAIN],
                            qpos[q_deck], qpos[q_arm], qvel[v_deck], qvel[v_arm])
    ctrl[context[_A_SHAKER]] = drive
    _floats(context, _LOG_T, n)[k] = floats[_T0] + k * floats[_H]
    _floats(context, _LOG_X1, n)[k] = qpos[q_deck]
    _floats(context, _LOG_XD, n)[k] = xd
    _floats(context, _LOG_VD, n)[k] = vd
    _floats(context, _LOG_F, n)[k] = f_act + floats[_OIL] * vd
    _floats(context, _LOG_FW, n)[k] = -drive
    _floats(context, _LOG_V1, n)[k] = qvel[v_deck]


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
    """The Python side of a running block: the controller whose law an event recomputes, and the exception the
    event handler raised, if any."""

    def __init__(self, controller):
        self.controller, self.error = controller, None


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
        _FLOATS[_STIFFNESS] = controller.applied_stiffness
        _FLOATS[_FRICTION] = controller.applied_friction
    except BaseException as error:  # noqa: BLE001 - nothing may propagate into MuJoCo's C code
        block.error = error
        _CALLBACK[1][_FAILED] = 1


_EVENT_HANDLER = _EVENT_TYPE(_on_event)  # kept alive for the process
_EVENT_ADDRESS = ctypes.cast(_EVENT_HANDLER, ctypes.c_void_p).value


def _contiguous(array) -> bool:
    return isinstance(array, np.ndarray) and array.dtype == np.float64 and array.flags.c_contiguous


def register_measured_chain(logged_type, damper_view_type) -> None:
    """Tells the compiled block the wrapper types of twin.engine.measured's chain (the logged force tracking and
    the damper view around it), whose per-tick bookkeeping it does (its logs are filled after the block)."""
    _MEASURED_CHAIN[:] = [logged_type, damper_view_type]


_MEASURED_CHAIN: list = []


def _chain(plant):
    """Returns (logged wrapper, force tracking, MR damper) if the plant runs twin.engine.measured's chain of
    devices that the block covers (sensors without faults, the force tracking, the MR damper), else None."""
    if not _MEASURED_CHAIN:
        return None
    logged_type, view_type = _MEASURED_CHAIN
    logged, view, sensors = plant.controller, plant.damper, plant.sensors
    if type(logged) is not logged_type or type(view) is not view_type or view.logged is not logged:
        return None
    tracking, damper = logged.controller, logged.damper
    if type(tracking) is not ForceTrackingController or type(damper) is not MrDamper:
        return None
    if type(sensors) is not SensorSuite or sensors.faults is not None:
        return None
    arrays = (sensors.row, sensors.state, sensors._noise, tracking.row, tracking.state, *tracking.bingham.tables,
              damper.row, damper.state)
    return (logged, tracking, damper) if all(_contiguous(a) for a in arrays) else None


def covers(plant) -> bool:
    """Whether the compiled block can run this TwinPlant's configuration (module docstring): the ideal damper
    without sensors, or the real damper's chain of twin.engine.measured (sensors, force tracking, MR damper), with
    a force law of :data:`LAW_CODES` (C1-C3 with their estimators' own arrays), control at every step, no
    supervisor, driver faults, energy recording or modal-mass schedule, an integrator other than RK4."""
    chain = _chain(plant)
    if chain is not None:
        law = chain[1].force_law
    elif type(plant.damper) is IdealDamper and plant.sensors is None:
        law = plant.controller
    else:
        return False
    if type(law) not in LAW_CODES:
        return False
    if plant.supervisor is not None or plant.energy or plant.modal_mass_schedule is not None:
        return False
    if plant.faults is not None and plant.faults.has_driver_faults:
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


def _saved_devices(law, chain, sensors):
    """The devices' state before a block (the law's, and the chain's: sensors with their noise stream, force
    tracking, MR damper), for :func:`_restore_devices`."""
    saved_law = _law_state(law) if type(law) is SemiActiveController else None
    if chain is None:
        return saved_law, None
    _, tracking, damper = chain
    return saved_law, (sensors._rng.bit_generator.state, sensors._noise, sensors._index,
                       sensors.state.copy(), tracking.state.copy(),
                       tuple(getattr(tracking, name) for name in _TRACKING_OUTPUTS), damper.state.copy())


def _restore_devices(law, chain, sensors, saved) -> None:
    saved_law, saved_chain = saved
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
    c[_I_X1], c[_I_XD], c[_I_VD] = b.sensor_deck_displacement, b.sensor_stroke, b.sensor_stroke_velocity
    c[_Q_DECK], c[_V_DECK], c[_Q_ARM], c[_V_ARM] = b.deck_qpos, b.deck_dof, b.armature_qpos, b.armature_dof
    c[_A_DAMPER], c[_A_SHAKER], c[_I_ACC] = b.damper_actuator, b.shaker_actuator, b.sensor_armature_acceleration
    c[_EVENT] = _EVENT_ADDRESS
    plant.__dict__["_compiled_template"] = (d, c)
    return c


def _advance_locked(plant, n, forward, position_term, velocity_term, known_frequency):
    m, d = plant.model, plant.data
    if mujoco.get_mjcb_control() is not None or d.warning.number.any():
        return None
    callback, c = _compiled_callback()
    chain = _chain(plant)
    sensors = plant.sensors
    law_controller = chain[1].force_law if chain is not None else plant.controller
    law = LAW_CODES[type(law_controller)]
    semi_active = law == LAW_CODES[SemiActiveController]
    if semi_active and law_controller.frequency_source == "known" \
            and known_frequency != law_controller.estimated_frequency:
        law_controller._set_known_frequency(known_frequency)  # as its __call__ at the first tick (and the batch's)
    # the state before the block, put back if MuJoCo warns
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state, spec)
    saved = _saved_devices(law_controller, chain, sensors)

    arrays = [np.ascontiguousarray(a, dtype=float) for a in (forward, position_term, velocity_term)]
    rec = empty_record(n, False)
    logs = (rec.time, rec.deck_displacement, rec.stroke, rec.stroke_velocity, rec.damper_force, rec.disturbing_force,
            rec.deck_velocity)
    template = _template(plant)
    if template is None:
        return None
    c[:] = template
    c[_STEPS] = n
    c[_LAW] = law
    for slot, array in zip((_FORWARD, _POSITION_TERM, _VELOCITY_TERM), arrays):
        c[slot] = array.ctypes.data
    for slot, array in zip((_LOG_T, _LOG_X1, _LOG_XD, _LOG_VD, _LOG_F, _LOG_FW, _LOG_V1), logs):
        c[slot] = array.ctypes.data
    f = _FLOATS
    f[:] = 0.0
    f[_T0], f[_H] = d.time, m.opt.timestep
    f[_TORQUE_PER_FORCE] = -plant.tmd.lever_arm
    oil = plant.tmd.viscous_damping
    f[_OIL], f[_HALF_OIL] = oil, 0.5 * oil
    f[_POSITION_GAIN], f[_VELOCITY_GAIN] = plant._centering_gains()
    f[_F_ACT] = plant.last_damper_force
    if law == LAW_CODES[PassiveViscous]:
        f[_VISCOUS] = law_controller.damping
    elif law == LAW_CODES[SwitchingController]:
        c[_SWITCHING_CODE] = law_controller.code
        f[_HIGH], f[_LOW] = law_controller.high, law_controller.low
    elif semi_active:
        f[_STIFFNESS], f[_FRICTION] = law_controller.applied_stiffness, law_controller.applied_friction
        frequency, amplitude = law_controller.frequency_estimator, law_controller.amplitude_estimator
        c[_ESTIMATING] = frequency is not None
        rows = [(_AMPLITUDE_STATE, _AMPLITUDE_STATE_SIZE, amplitude.state),
                (_AMPLITUDE_PARAMETERS, _AMPLITUDE_PARAMETERS_SIZE, amplitude.parameters)]
        if frequency is not None:
            rows += [(_FREQUENCY_STATE, _FREQUENCY_STATE_SIZE, frequency.state),
                     (_FREQUENCY_PARAMETERS, _FREQUENCY_PARAMETERS_SIZE, frequency.parameters)]
        for slot, size, array in rows:
            c[slot] = array.ctypes.data
            c[size] = array.size
    if chain is None:
        f[_RESIDUAL], f[_FORCE_LIMIT] = plant.damper.residual_force, plant.damper._limit
    else:
        _, tracking, damper = chain
        noise, c[_NOISE_ROW] = _noise_table(sensors, n)
        sensor_log, chain_log = np.empty((n, _SENSOR_LOG_COLUMNS)), np.empty((n, _CHAIN_LOG_COLUMNS))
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
        c[_SENSOR_LOG], c[_CHAIN_LOG] = sensor_log.ctypes.data, chain_log.ctypes.data
    block = _Block(law_controller)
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
        _restore_devices(law_controller, chain, sensors, saved)
        return None
    plant.last_damper_force = float(f[_F_ACT])
    meas = plant.measurements
    meas.excitation_frequency = known_frequency
    meas.time = float(rec.time[-1])
    if chain is None:
        meas.deck_displacement, meas.deck_velocity = float(rec.deck_displacement[-1]), float(rec.deck_velocity[-1])
        meas.stroke, meas.stroke_velocity = float(rec.stroke[-1]), float(rec.stroke_velocity[-1])
        meas.damper_force = float(f[_F_MEASURED])
    else:
        _end_chain(chain, sensors, meas, sensor_log, chain_log)
    return rec


def _end_chain(chain, sensors, meas, sensor_log, chain_log) -> None:
    """Leaves the real damper's devices, their logs and the measurements as the loop would after the block."""
    logged, tracking, _ = chain
    last = sensor_log[-1]
    meas.deck_displacement, meas.stroke, meas.stroke_velocity = float(last[6]), float(last[7]), float(last[8])
    meas.damper_force, meas.shaker_acceleration = float(last[9]), float(last[10])
    meas.deck_velocity = float(_FLOATS[_DECK_VELOCITY_ESTIMATE])
    if sensors.log is not None:
        sensors.log.append(sensor_log)  # one entry for the block's rows (SensorSuite.take_log)
    for column, values in enumerate((logged.desired, logged.clipped, logged.command, logged.current)):
        values.extend(chain_log[:, column].tolist())
    tracking.desired_force, tracking.clipped_force = float(chain_log[-1, 0]), float(chain_log[-1, 1])
    tracking.command_current = float(chain_log[-1, 2])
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
