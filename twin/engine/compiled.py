"""TwinPlant's control loop run in C: a block of steps as one ``mujoco.mj_step(model, data, nstep)`` call, the
control tick (twin.engine.tick) as MuJoCo's control callback.

TwinPlant's Python loop (twin.engine.simulation) costs about 3-4 us per tick on top of MuJoCo's step:
``mj_step1`` -> controller -> damper -> amplifier -> logs -> ``mj_step2``. MuJoCo calls its control callback
``mjcb_control`` inside ``mj_step`` exactly where TwinPlant's loop runs its chain: after the position and velocity
stages (sensors included: ``mj_step1`` ends with the same call), before the actuation stage. With a compiled C
callback running the tick, ``mj_step(nstep=n)`` runs the whole block without Python, and as the arithmetic is the
loop's, operation by operation, the trajectory and the record are the loop's to the bit
(tests/test_compiled_path.py).

Per tick the callback runs :func:`twin.engine.tick.tick` at n = 1, the kernel the batch engine runs over its slots,
on the block's groups of arrays: MjData's own qpos, qvel, ctrl and accelerometer reading, the law's own rows (any
law with compiled kernels, controllers.kernels), the devices' own rows (sensors, force tracking, MR damper,
supervisor, faults), the excitation's terms of every tick and the block's logs. It finds them through the tick's
table of addresses and shapes (twin.engine.tick.fill_table, the batch engine's too), here a global array of the
callback's own compiled code (so the callback has no per-process constant and numba caches it on disk), filled
before each block. The rare events (a law's, the supervisor's) call
back into Python through twin.engine.tick.TickRun, as in the batch engine. After the block the logs go to what
TwinPlant's record and the real damper's Python wrappers keep.

The callback is a numba ``cfunc``, loaded once per process (:func:`compile_time`: milliseconds from numba's disk
cache; its first compile, on a fresh install or after an edit of any kernel, takes seconds: the cache's folder
follows the kernels' sources, controllers.compiled_cache), and installed with ``mujoco.set_mjcb_control`` only
for the block, in a ``try``/``finally``. It is process-global: unlike a Python callback it does not make model
compiles fail, but a compile calls it once, so it does nothing for any other MjData than the block's (it checks the
data's address; another simulation stepping meanwhile is left alone too), and one tick runs at a time per process
(twin.engine.tick.LOCK; a second thread takes the loop).

Covered (:func:`covers`): the ideal damper (7)-(8) without sensors, or the real damper's chain of
twin.engine.measured (sensors, force tracking, MR damper, with the fail-safe supervisor and a FaultSet's sensor and
driver faults if the plant has them), with any law that has compiled kernels (every registered law: NoControl,
PassiveViscous, the switching laws, C1-C3, ...), control at every physics step, no energy recording or modal-mass
schedule, and an integrator other than RK4 (under RK4 ``mj_step`` calls the callback at its four stages, while the
loop's ``mj_step2`` integrates with Euler). Everything else (a controller of one's own in Python, a controller
crash, a sub-stepped control period, energy, a modal-mass schedule) runs on TwinPlant's loop. A run that makes
MuJoCo warn is run again on the loop from the state before the block (the devices and the noise generators put back
too), so its SimulationError names the same step and counts.
"""

from __future__ import annotations

import copy
import ctypes
import time

import mujoco
import numpy as np
from llvmlite import ir
from numba import carray, cfunc, njit, types
from numba.extending import intrinsic

from controllers.force_tracking import ForceTrackingController
from controllers.kernels import (DAMPER_FORCE, DECK_DISPLACEMENT, DECK_VELOCITY, SHAKER_ACCELERATION, SIGNALS, STROKE,
                                 STROKE_VELOCITY, has_kernels)
from controllers.supervisor import PARAMETER_COLUMNS as SUPERVISOR_PARAMETERS
from controllers.supervisor import FailSafeSupervisor
from controllers.supervisor import STATE_COLUMNS as SUPERVISOR_STATE
from twin.engine import tick as tick_module
from twin.engine.tick import (CHAIN_LOG, COLUMNS, DATA, PLANT_LOG, STEP, STEPS, TABLE_SIZE, Chain, Law, Logs, Plant,
                              Safety, Shaker, Tables, TickRun, column, fill_table, plant_index, set_device_values,
                              table_events, tick_from_contiguous_table)
from twin.engine.tick import _int_pointer  # the table's int64 pointers
from twin.plant.dampers import IdealDamper
from twin.plant.faults import TABLE_COLUMNS as FAULT_COLUMNS
from twin.plant.faults import FaultSet
from twin.plant.mr_damper import MrDamper
from twin.plant.record import Record
from twin.plant.sensors import SensorSuite

__all__ = ["MINIMUM_STEPS", "advance", "compile_time", "covers", "register_measured_chain"]

#: The shortest run the block takes: its setup costs about 70-100 us (the groups, the state kept for a warning,
#: installing the callback) and it saves about 3 us per tick, so it breaks even at 20-35 steps; shorter runs (an
#: environment's steps) stay on the loop.
MINIMUM_STEPS = 50

_TABLE_NAME = "twin_compiled_context"
_CALLBACK = [None, None, 0.0]  # the cfunc (loaded on first use), its context table, its load/compile time [s]
_FALLBACK = SUPERVISOR_STATE.index("fallback")
_APPLIED_FORCE = column("chain.values.applied_force")
_FEED_FORWARD_CURRENT = column("chain.values.feed_forward_current")
_DEMAGNETISING = column("chain.values.demagnetising")
_PENDING_FAILED = COLUMNS["events.pending"].index("failed")


@njit(cache=True, nogil=True, error_model="numpy")
def _tick(context_address, data_address):  # pragma: no cover - compiled
    """One control tick of the block's simulation: twin.engine.tick.tick_from_contiguous_table at n = 1 on the table at
    ``context_address`` (twin.engine.tick.TABLE_SIZE slots, the logs at the tick's index). Does nothing for another
    MjData than the block's, nor past the block's last step, nor after an event handler failed."""
    c = carray(_int_pointer(context_address), TABLE_SIZE)
    if c[DATA] != data_address:  # not the block's simulation (a model compile, another thread)
        return
    k = c[STEP]
    if k >= c[STEPS] or table_events(c).pending[_PENDING_FAILED] != 0:
        return
    c[STEP] = k + 1
    tick_from_contiguous_table(c, k)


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
        kind = ir.ArrayType(ir.IntType(64), TABLE_SIZE)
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
        table = np.ctypeslib.as_array((ctypes.c_int64 * TABLE_SIZE).from_address(address.value))
        _CALLBACK[0], _CALLBACK[1], _CALLBACK[2] = control, table, time.perf_counter() - start
    return _CALLBACK[0], _CALLBACK[1]


def compile_time() -> float:
    """Returns the wall time [s] the control callback took to compile in this process (compiling it now if it was
    not yet): the cfunc, and the tick (from numba's disk cache after the first process)."""
    _compiled_callback()
    return _CALLBACK[2]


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
    a law that has compiled kernels (controllers.kernels.has_kernels), control at every step, with the real damper the
    fail-safe supervisor and the faults (a FaultSet's sensor and driver faults) if any, no energy recording or
    modal-mass schedule, an integrator other than RK4."""
    chain = _chain(plant)
    if chain is not None:
        law = chain[1].force_law
    elif type(plant.damper) is IdealDamper and plant.sensors is None:
        law = plant.controller
    else:
        return False
    if not has_kernels(law):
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
    return True


def advance(plant, n: int, forward, position_term, velocity_term, known_frequency):
    """Steps the covered plant (:func:`covers`) n >= 1 times as its loop would, in one ``mj_step(nstep=n)``
    call with the compiled tick as MuJoCo's control callback, and returns the record; or returns None, the plant
    untouched, where the loop must run instead: fewer than :data:`MINIMUM_STEPS` steps, another tick is running
    (another thread), a control callback is installed, the data has warned before, or MuJoCo warned during the
    block (the plant is then put back to its state before the block, so that the loop reports the warning as it
    does)."""
    if n < MINIMUM_STEPS or not tick_module.LOCK.acquire(blocking=False):
        return None
    try:
        return _advance_locked(plant, n, forward, position_term, velocity_term, known_frequency)
    finally:
        tick_module.LOCK.release()


_TRACKING_OUTPUTS = ("desired_force", "clipped_force", "feed_forward_current", "command_current", "demagnetising")


def _in_place(target, source) -> None:
    """Puts the law ``target`` back to the state of its copy ``source``, in place (others hold ``target``)."""
    restored = copy.deepcopy(source)
    state = restored.__getstate__()
    if getattr(type(target), "__setstate__", None) is not None:
        target.__setstate__(state)
        return
    attributes, slots = state if isinstance(state, tuple) else (state, None)
    target.__dict__.update(attributes or {})
    for name, value in (slots or {}).items():
        setattr(target, name, value)


def _saved_devices(law, chain, sensors, supervisor, faults):
    """The devices' state before a block (the law, and the chain's: sensors with their noise stream, force
    tracking, MR damper, supervisor, faults with their noise stream), for :func:`_restore_devices`."""
    saved_law = copy.deepcopy(law)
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
    _in_place(law, saved_law)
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


def _plant_group(plant) -> Plant | None:
    """The plant group of the plant's MjData (views of its qpos, qvel, ctrl and accelerometer reading, the
    model's indices), built once per plant (reading an address costs microseconds); None if an array is not
    contiguous. Its clock is set per block."""
    d, b = plant.data, plant.built
    cached = plant.__dict__.get("_compiled_plant")
    if cached is not None and cached[0] is d and cached[2] == d._address:  # not a copy of the plant's
        return cached[1]
    arrays = (d.qpos, d.qvel, d.ctrl, d.sensordata)
    if not all(_contiguous(array) for array in arrays):
        return None
    index = plant_index(b, b.sensor_armature_acceleration, 0)
    # the accelerometer: MuJoCo's sensor (of the previous step, as the loop's) plus a zero
    group = Plant(d.qpos.reshape(1, -1), d.qvel.reshape(1, -1), d.ctrl.reshape(1, -1), d.sensordata.reshape(1, -1),
                  np.zeros((1, 1)), np.zeros((1, len(COLUMNS["plant.clock"]))), index)
    plant.__dict__["_compiled_plant"] = (d, group, d._address)
    return group


def _row(array, width: int) -> np.ndarray:
    """A device's own row as the (1, size) row of one simulation, or a row of zeros where there is none."""
    return np.zeros((1, width)) if array is None else array.reshape(1, -1)


def _advance_locked(plant, n, forward, position_term, velocity_term, known_frequency):
    m, d = plant.model, plant.data
    if mujoco.get_mjcb_control() is not None or d.warning.number.any():
        return None
    group = _plant_group(plant)
    if group is None:
        return None
    callback, table = _compiled_callback()
    chain = _chain(plant)
    sensors, supervisor, faults = plant.sensors, plant.supervisor, plant.faults
    law = chain[1].force_law if chain is not None else plant.controller
    law.prepare(known_frequency)  # as its first call would (a law told the excitation's frequency)
    # the state before the block, put back if MuJoCo warns
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state, spec)
    saved = _saved_devices(law, chain, sensors, supervisor, faults)

    h = m.opt.timestep
    group.clock[0] = (d.time, 0.0, h)
    law_group = Law(np.array([law.kernel.addresses], dtype=np.int64), law.parameter_row.reshape(1, -1),
                    law.state_row.reshape(1, -1), np.zeros((1, len(SIGNALS))))
    chain_flags = np.zeros((1, len(COLUMNS["chain.flags"])), dtype=np.int64)
    chain_values = np.zeros((1, len(COLUMNS["chain.values"])))
    chain_values[0, column("chain.values.torque_per_force")] = -plant.tmd.lever_arm
    # the explicit half of a classical TMD's oil damper (the record adds both halves)
    chain_values[0, column("chain.values.half_oil_damping")] = 0.5 * plant.tmd.viscous_damping
    set_device_values(chain_values[0], plant.tmd)
    chain_values[0, _APPLIED_FORCE] = plant.last_damper_force
    safety_flags = np.zeros((1, len(COLUMNS["safety.flags"])), dtype=np.int64)
    safety_values = np.zeros((1, len(COLUMNS["safety.values"])))
    supervisor_rows = supervisor_states = fault_tables = fault_held = None
    fault_noise = np.zeros(1)
    noise, currents, coulomb_forces = np.zeros((1, 4)), np.zeros(2), np.ones(2)
    if chain is None:
        chain_values[0, column("chain.values.residual_force")] = plant.damper.residual_force
        chain_values[0, column("chain.values.force_limit")] = plant.damper._limit
        devices = (None,) * 6
        chain_log = np.zeros((len(CHAIN_LOG), 1, 1))
    else:
        _, tracking, damper = chain
        noise, chain_flags[0, column("chain.flags.noise_row")] = _noise_table(sensors, n)
        noise = np.ascontiguousarray(noise)
        currents, coulomb_forces = tracking.bingham.tables
        chain_flags[0, column("chain.flags.real")] = 1
        devices = (sensors.row, sensors.state, tracking.row, tracking.state, damper.row, damper.state)
        chain_log = np.zeros((len(CHAIN_LOG), n, 1))
        if supervisor is not None:
            safety_flags[0, column("safety.flags.supervised")] = 1
            safety_flags[0, column("safety.flags.was_fallback")] = int(supervisor.state[_FALLBACK] != 0.0)
            supervisor_rows, supervisor_states = supervisor.row, supervisor.state
        if faults is not None and faults.faults:
            fault_noise = _fault_noise_table(faults, n)
            safety_flags[0, column("safety.flags.fault_count")] = len(faults.faults)
            safety_flags[0, column("safety.flags.fault_bursts")] = int(faults._bursts)
            safety_values[0, column("safety.values.fault_range")] = faults.stroke_range
            fault_tables, fault_held = faults.table[None], faults.held[None]
    chain_group = Chain(chain_flags, chain_values, *(_row(a, 1) for a in devices))
    safety_group = Safety(safety_flags, safety_values, _row(supervisor_rows, len(SUPERVISOR_PARAMETERS)),
                          _row(supervisor_states, len(SUPERVISOR_STATE)),
                          np.zeros((1, 1, len(FAULT_COLUMNS))) if fault_tables is None else fault_tables,
                          np.zeros((1, 1)) if fault_held is None else fault_held)
    shaker_values = np.zeros((1, len(COLUMNS["shaker.values"])))
    gains = plant._centering_gains()
    shaker_values[0, column("shaker.values.position_gain")], shaker_values[0, column("shaker.values.velocity_gain")] = gains
    shaker_values[0, column("shaker.values.known_frequency")] = np.nan if known_frequency is None else known_frequency
    terms = np.empty((3, n, 1))
    terms[0, :, 0], terms[1, :, 0], terms[2, :, 0] = forward, position_term, velocity_term
    shaker_group = Shaker(shaker_values, terms)
    tables = Tables(noise, np.ascontiguousarray(fault_noise, dtype=float), currents, coulomb_forces)
    logs = Logs(np.zeros((len(PLANT_LOG), n, 1)), chain_log)
    run = TickRun([law], law_group, safety_group, shaker_group, [supervisor])
    groups = {"plant": group, "law": law_group, "chain": chain_group, "safety": safety_group, "shaker": shaker_group,
              "tables": tables, "logs": logs, "events": run.events}
    fill_table(table, groups, contiguous=True)
    table[STEP], table[STEPS] = 0, n
    table[DATA] = d._address
    warnings = d.warning.number.copy(), d.warning.lastinfo.copy()
    with run:  # raises what an event handler raised, after the block
        mujoco.set_mjcb_control(callback.ctypes)
        try:
            mujoco.mj_step(m, d, nstep=n)
        finally:
            mujoco.set_mjcb_control(None)
            table[DATA] = 0
    if table[STEP] != n:
        raise RuntimeError(f"the compiled block ran {int(table[STEP])} of its {n} ticks")  # MuJoCo skipped the callback
    if not np.array_equal(d.warning.number, warnings[0]):  # MuJoCo warned: back to the start, for the loop
        mujoco.mj_setState(m, d, state, spec)
        for i in range(len(d.warning)):
            d.warning[i].number, d.warning[i].lastinfo = int(warnings[0][i]), int(warnings[1][i])
        _restore_devices(law, chain, sensors, supervisor, faults, saved)
        return None
    plant_log = logs.plant[:, :, 0]
    rec = Record(**{name: plant_log[PLANT_LOG.index(name)] for name in ("time", "deck_displacement", "stroke",
                                                                        "stroke_velocity", "damper_force",
                                                                        "disturbing_force", "deck_velocity",
                                                                        "stop_force")},
                 energy=None)
    plant.last_damper_force = float(chain_values[0, _APPLIED_FORCE])
    meas = plant.measurements
    signals = law_group.signals[0]
    meas.excitation_frequency = known_frequency
    meas.time = float(rec.time[-1])
    meas.deck_displacement, meas.deck_velocity = float(signals[DECK_DISPLACEMENT]), float(signals[DECK_VELOCITY])
    meas.stroke, meas.stroke_velocity = float(signals[STROKE]), float(signals[STROKE_VELOCITY])
    meas.damper_force, meas.shaker_acceleration = float(signals[DAMPER_FORCE]), float(signals[SHAKER_ACCELERATION])
    if chain is not None:
        restarted_last = bool(run.restarted) and run.restarted[-1][1] == rec.time[-1]
        _end_chain(chain, sensors, plant_log, logs.chain[:, :, 0], chain_values[0], restarted_last)
    return rec


def _end_chain(chain, sensors, plant_log, chain_log, chain_values, restarted_last: bool) -> None:
    """Leaves the real damper's devices and their logs as the loop would after the block (the force tracking's
    outputs as its reset left them if the supervisor restarted it at the block's last tick)."""
    logged, tracking, _ = chain
    if sensors.log is not None:  # one entry for the block's rows (SensorSuite.take_log), in SensorSuite's order
        true = [plant_log[PLANT_LOG.index(name)] for name in ("time", "deck_displacement", "stroke", "stroke_velocity")]
        readings = [chain_log[CHAIN_LOG.index(name)] for name in (
            "true_damper_force", "true_shaker_acceleration", "measured_deck_displacement", "measured_stroke",
            "measured_stroke_velocity", "measured_damper_force", "measured_shaker_acceleration")]
        sensors.log.append(np.column_stack(true + readings))
    outputs = [chain_log[CHAIN_LOG.index(name)] for name in ("desired_force", "clipped_force", "current_command",
                                                             "coil_current")]
    for values, log in zip((logged.desired, logged.clipped, logged.command, logged.current), outputs):
        values.extend(log.tolist())
    if restarted_last:
        return
    desired, clipped, command, _ = outputs
    tracking.desired_force, tracking.clipped_force = float(desired[-1]), float(clipped[-1])
    tracking.command_current = float(command[-1])
    tracking.feed_forward_current = float(chain_values[_FEED_FORWARD_CURRENT])
    tracking.demagnetising = bool(chain_values[_DEMAGNETISING])

