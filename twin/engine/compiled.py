"""TwinPlant's control loop run in C: a block of steps as one ``mujoco.mj_step(model, data, nstep)`` call, the
control tick (twin.engine.tick) as MuJoCo's control callback.

TwinPlant's Python loop (twin.engine.simulation) costs about 3-4 us per tick on top of MuJoCo's step:
``mj_step1`` -> controller -> damper -> amplifier -> logs -> ``mj_step2``. MuJoCo calls its control callback
``mjcb_control`` inside ``mj_step`` exactly where TwinPlant's loop runs its chain: after the position and velocity
stages (sensors included: ``mj_step1`` ends with the same call), before the actuation stage. With a compiled C
callback running the tick, ``mj_step(nstep=n)`` runs the whole block without Python, and as the arithmetic is the
loop's, operation by operation, the trajectory and the record are the loop's to the bit
(tests/test_compiled_path.py).

Per tick the callback runs :func:`twin.engine.tick.tick_slot`, the kernel the batch engine runs for each of its slots,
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
schedule, and an integrator other than RK4 (under RK4 ``mj_step`` calls the callback at its four stages; the loop
holds the controls over each whole RK4 step). Everything else (a controller of one's own in Python, a controller
crash, a sub-stepped control period, energy, a modal-mass schedule) runs on TwinPlant's loop. A run that makes
MuJoCo warn is run again on the loop from the state before the block (the devices and the noise generators put back
too), so its SimulationError names the same step and counts.

An environment's step (twin.env) is :class:`HarmonicBlock`: the same tick and callback, its groups and table built
once and kept across the steps, the held action in its law's parameter row, and the whole step (keeping the state
for a failure, installing the callback, the n ticks, the bounds of the log, the closing ``mj_step1``) one call of a
compiled function that calls MuJoCo's C functions through their addresses in the library the mujoco package loaded
(:func:`_step_kernel`): about one C call per step from Python instead of eight. A MuJoCo error (``mju_error``, not a
warning) inside that call would end the process instead of raising (the bindings' handler throws through it); the
model of the twin raises none in a step.
"""

from __future__ import annotations

import copy
import ctypes
import math
import os
import time

import mujoco
import numpy as np
from llvmlite import ir
from numba import carray, cfunc, njit, types
from numba.extending import intrinsic

from controllers.force_tracking import ForceTrackingController
from controllers.kernels import (DAMPER_FORCE, DECK_DISPLACEMENT, DECK_VELOCITY, SHAKER_ACCELERATION, SIGNALS, STROKE,
                                 STROKE_VELOCITY, KernelLaw, has_kernels)
from controllers.supervisor import PARAMETER_COLUMNS as SUPERVISOR_PARAMETERS
from controllers.supervisor import FailSafeSupervisor
from controllers.supervisor import STATE_COLUMNS as SUPERVISOR_STATE
from twin.engine import tick as tick_module
from twin.engine.tick import (CHAIN_LOG, COLUMNS, DATA, PLANT_LOG, STEP, STEPS, TABLE_SIZE, Chain, Law, Logs, Plant,
                              Safety, Shaker, Tables, TickRun, column, fill_table, plant_index, set_device_values,
                              address_of, control_callback, global_table, store, table_events,
                              tick_from_contiguous_table)
from twin.engine.tick import _float_pointer, _int_pointer  # the table's float64 and int64 pointers
from twin.plant.dampers import IdealDamper
from twin.plant.faults import TABLE_COLUMNS as FAULT_COLUMNS
from twin.plant.faults import FaultSet
from twin.plant import names
from twin.plant.mr_damper import MrDamper
from twin.plant.parameters import require_finite
from twin.plant.record import Record
from twin.plant.sensors import SensorSuite

__all__ = ["MINIMUM_STEPS", "HarmonicBlock", "run_block", "advance", "compile_time", "covers", "register_measured_chain"]

#: The shortest run the block takes: its setup costs about 70-100 us (the groups, the state kept for a warning,
#: installing the callback) and it saves about 3 us per tick, so it breaks even at 20-35 steps; shorter runs stay on
#: the loop (an environment's steps, short and many, run as a :class:`HarmonicBlock`, set up once).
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


_context_table = global_table(_TABLE_NAME, TABLE_SIZE)  # the address of the callback's own context table


def _compiled_callback():
    """Returns the control callback, a numba cfunc ``void(const mjModel*, mjData*)``, loaded (or, the first time,
    compiled and cached on disk) on the first call in the process, and the context table it reads (a numpy
    view of its global array). Called with a null model, the callback writes the table's address at ``data``."""
    if _CALLBACK[0] is None:
        start = time.perf_counter()

        @cfunc(types.void(types.voidptr, types.voidptr), nopython=True, cache=True)
        def control(model, data):  # pragma: no cover - compiled
            table = _context_table()
            if address_of(model) == 0:
                store(address_of(data), table)
            else:
                _tick(table, address_of(data))

        address = ctypes.c_int64(0)
        control.ctypes(None, ctypes.byref(address))
        table = np.ctypeslib.as_array((ctypes.c_int64 * TABLE_SIZE).from_address(address.value))
        _CALLBACK[0], _CALLBACK[1], _CALLBACK[2] = control, table, time.perf_counter() - start
    return _CALLBACK[0], _CALLBACK[1]


#: The slots of the int64 arguments of the block's step (:func:`_step_kernel`).
STEP_ARGUMENTS = ("model", "data", "steps", "current", "table", "callback", "callback_pointer", "saved", "state_spec",
                  "warnings", "warning_count", "x1", "stroke", "squares", "limits", "mj_step", "mj_step1", "mj_step2",
                  "mj_getState", "mj_setState", "outputs", "sensordata", "sensors", "shaker_values", "chain_values",
                  "clock")
(_A_MODEL, _A_DATA, _A_STEPS, _A_CURRENT, _A_TABLE, _A_CALLBACK, _A_CALLBACK_POINTER, _A_SAVED, _A_SPEC, _A_WARNINGS,
 _A_WARNING_COUNT, _A_X1, _A_STROKE, _A_SQUARES, _A_LIMITS, _A_STEP, _A_STEP1, _A_STEP2, _A_GET_STATE,
 _A_SET_STATE, _A_OUTPUTS, _A_SENSORDATA, _A_SENSORS, _A_SHAKER_VALUES, _A_CHAIN_VALUES,
 _A_CLOCK) = range(len(STEP_ARGUMENTS))
#: What the block's step writes after a run it keeps (:attr:`HarmonicBlock.outputs`): first the observation of
#: twin.env in its order, then
#: the step's reward -2 mean((x1 / x_ref)^2), the shaker's phase wrapped by fmod (what TwinPlant keeps), the damper
#: force f_act of the last tick, and whether the state reached is sound (1.0: x1, xdot_1, x_d, xdot_d finite and
#: |x_d| within the stroke limit; what TwinPhysics.failure checks). The time is MjData's (``mj_getState``), omega the
#: block's constant.
STEP_OUTPUTS = ("time", "deck_displacement", "stroke", "stroke_velocity", "damper_force", "excitation_frequency",
                "excitation_phase", "deck_velocity", "reward", "phase", "applied_force", "sound")
(_O_TIME, _O_X1, _O_XD, _O_VD, _O_FORCE, _O_OMEGA, _O_WRAPPED_PHASE, _O_V1, _O_REWARD, _O_PHASE, _O_APPLIED,
 _O_SOUND) = range(len(STEP_OUTPUTS))
#: The sensors the block's step reads after a run (their slots in the argument ``sensors``).
_SENSOR_SLOTS = ("x1", "v1", "xd", "vd")
#: What the block's step returns.
STEP_RAN, STEP_UNDONE, STEP_BUSY, STEP_WARNED_BEFORE = 1, 0, -1, -2


@intrinsic
def _call_step(typingctx, address, model, data):
    """Calls ``void f(const mjModel*, mjData*)`` at the int64 ``address`` (mj_step, mj_step1, mj_step2, the control
    callback) with the int64 addresses of the model and the data."""
    def codegen(context, builder, signature, args):
        pointer = ir.IntType(8).as_pointer()
        function = builder.inttoptr(args[0], ir.FunctionType(ir.VoidType(), [pointer, pointer]).as_pointer())
        builder.call(function, [builder.inttoptr(args[1], pointer), builder.inttoptr(args[2], pointer)])
        return context.get_dummy_value()
    return types.void(types.int64, types.int64, types.int64), codegen


@intrinsic
def _call_state(typingctx, address, model, data, state, spec):
    """Calls ``void f(const mjModel*, mjData*, mjtNum* state, int sig)`` at the int64 ``address`` (mj_getState,
    mj_setState)."""
    def codegen(context, builder, signature, args):
        pointer = ir.IntType(8).as_pointer()
        kind = ir.FunctionType(ir.VoidType(), [pointer, pointer, ir.DoubleType().as_pointer(), ir.IntType(32)])
        function = builder.inttoptr(args[0], kind.as_pointer())
        builder.call(function, [builder.inttoptr(args[1], pointer), builder.inttoptr(args[2], pointer),
                                builder.inttoptr(args[3], ir.DoubleType().as_pointer()),
                                builder.trunc(args[4], ir.IntType(32))])
        return context.get_dummy_value()
    return types.void(types.int64, types.int64, types.int64, types.int64, types.int64), codegen


@intrinsic
def _int32_pointer(typingctx, address):
    """The int64 ``address`` as an int32 pointer (for numba.carray: MuJoCo's warning counters)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], ir.PointerType(ir.IntType(32)))
    return types.CPointer(types.int32)(types.int64), codegen


def _step_kernel():
    """Returns the C function ``int64 step(int64 arguments)`` of :class:`HarmonicBlock` (a numba cfunc, compiled on
    first use and cached on disk), one call per environment step, MuJoCo's C functions called through their
    addresses (``arguments``: of an int64 array in the order of :data:`STEP_ARGUMENTS`):

    * returns STEP_BUSY if a control callback is installed, STEP_WARNED_BEFORE if the data has a warning already;
    * keeps the state (``mj_getState``), installs the control callback (``mjcb_control``), runs the n ticks (from the
      stages of the last ``mj_step1``: the first tick by hand, ``mj_step2``, n - 1 ``mj_step``; else n ``mj_step``),
      removes the callback;
    * writes (x1 / x_ref)^2 of every tick into ``squares``; if MuJoCo warned or an |x1| or |x_d| of the log is beyond
      its limit (``limits``: [divergence limit, stroke limit, x_ref]; NaN is) puts the state back (``mj_setState``,
      the warnings cleared) and returns STEP_UNDONE; else ends with ``mj_step1``, writes :data:`STEP_OUTPUTS` into
      ``outputs`` (the reward from the squares as numpy's mean forms it, :func:`_pairwise_sum`; the sensors ``sensors``
      of ``sensordata``; the phase of ``shaker_values``, f_act of ``chain_values``) and returns STEP_RAN.
    """
    if _STEP[0] is None:
        @cfunc(types.int64(types.int64), nopython=True, cache=True, error_model="numpy")
        def step(address):  # pragma: no cover - compiled
            a = carray(_int_pointer(address), len(STEP_ARGUMENTS))
            m, d, n = a[_A_MODEL], a[_A_DATA], a[_A_STEPS]
            callback_pointer = carray(_int_pointer(a[_A_CALLBACK_POINTER]), 1)
            if callback_pointer[0] != 0:
                return STEP_BUSY
            warnings = carray(_int32_pointer(a[_A_WARNINGS]), 2 * a[_A_WARNING_COUNT])  # (lastinfo, number) pairs
            for i in range(a[_A_WARNING_COUNT]):
                if warnings[2 * i + 1] != 0:
                    return STEP_WARNED_BEFORE
            _call_state(a[_A_GET_STATE], m, d, a[_A_SAVED], a[_A_SPEC])
            # the clock (start, ticks, timestep) from the state's time (the first entry of the state kept), no tick yet
            clock = carray(_float_pointer(a[_A_CLOCK]), 2)
            clock[0], clock[1] = carray(_float_pointer(a[_A_SAVED]), 1)[0], 0.0
            table = carray(_int_pointer(a[_A_TABLE]), TABLE_SIZE)
            table[STEP] = 0
            callback_pointer[0] = a[_A_CALLBACK]
            if a[_A_CURRENT] != 0:
                _call_step(a[_A_CALLBACK], m, d)
                _call_step(a[_A_STEP2], m, d)
                for _ in range(n - 1):
                    _call_step(a[_A_STEP], m, d)
            else:
                for _ in range(n):
                    _call_step(a[_A_STEP], m, d)
            callback_pointer[0] = 0
            warned = table[STEP] != n
            for i in range(a[_A_WARNING_COUNT]):
                if warnings[2 * i + 1] != 0:
                    warned = True
            limits = carray(_float_pointer(a[_A_LIMITS]), 3)
            x1, xd, squares = (carray(_float_pointer(a[_A_X1]), n), carray(_float_pointer(a[_A_STROKE]), n),
                               carray(_float_pointer(a[_A_SQUARES]), n))
            divergence_limit, stroke_limit, reference = limits[0], limits[1], limits[2]
            inside = not warned
            for k in range(n):
                y = x1[k] / reference
                squares[k] = y * y
                if not (abs(x1[k]) <= divergence_limit and abs(xd[k]) <= stroke_limit):
                    inside = False
            if not inside:
                _call_state(a[_A_SET_STATE], m, d, a[_A_SAVED], a[_A_SPEC])
                for i in range(2 * a[_A_WARNING_COUNT]):
                    warnings[i] = 0
                return STEP_UNDONE
            _call_step(a[_A_STEP1], m, d)
            out = carray(_float_pointer(a[_A_OUTPUTS]), len(STEP_OUTPUTS))
            _call_state(a[_A_GET_STATE], m, d, a[_A_OUTPUTS] + 8 * _O_TIME, _MJ_STATE_TIME)
            if n <= PAIRWISE_BLOCK:
                out[_O_REWARD] = -2.0 * (_pairwise_sum(squares, n) / n)
            slots = carray(_int_pointer(a[_A_SENSORS]), 4)
            sensordata = carray(_float_pointer(a[_A_SENSORDATA]), max(slots[0], slots[1], slots[2], slots[3]) + 1)
            x1_end, v1_end, xd_end, vd_end = sensordata[slots[0]], sensordata[slots[1]], sensordata[slots[2]], \
                sensordata[slots[3]]
            out[_O_X1], out[_O_V1], out[_O_XD], out[_O_VD] = x1_end, v1_end, xd_end, vd_end
            phase = _fmod(carray(_float_pointer(a[_A_SHAKER_VALUES]), _SHAKER_PHASE + 1)[_SHAKER_PHASE], _TWO_PI)
            out[_O_PHASE], out[_O_WRAPPED_PHASE] = phase, phase % _TWO_PI  # (numba's %: Python's, as the task's)
            force = carray(_float_pointer(a[_A_CHAIN_VALUES]), _APPLIED_FORCE + 1)[_APPLIED_FORCE]
            out[_O_APPLIED], out[_O_FORCE] = force, force
            sound = (math.isfinite(x1_end) and math.isfinite(v1_end) and math.isfinite(xd_end)
                     and math.isfinite(vd_end) and not abs(xd_end) > limits[1])
            out[_O_SOUND] = 1.0 if sound else 0.0
            return STEP_RAN

        _STEP[0] = step
    return _STEP[0]


_STEP = [None]
_MJ_STATE_TIME = int(mujoco.mjtState.mjSTATE_TIME)


@njit(cache=True, nogil=True, error_model="numpy")
def _fmod(x, y):  # pragma: no cover - compiled
    """C's ``fmod(x, y)`` for y > 0 (``math.fmod``, which numba lacks), from numba's float ``%`` (Python's: exact, the
    sign of y): the same for x > 0, mirrored for x < 0; zeros and NaN pass through."""
    if x > 0.0:
        return x % y
    if x < 0.0:
        return -((-x) % y)
    return x


#: The longest step whose reward the block's step sums (numpy's pairwise sum is one block up to 128 terms; a longer
#: step's reward is numpy's own sum of the squares, its cost spread over more than 128 ticks).
PAIRWISE_BLOCK = 128


@njit(cache=True, nogil=True, error_model="numpy")
def _pairwise_sum(values, n):  # pragma: no cover - compiled
    """The sum of values[:n], n <= :data:`PAIRWISE_BLOCK`, as numpy's ``np.add.reduce`` of float64 forms it, to the
    bit: its pairwise summation (numpy/_core/src/umath/loops_utils.h.src, ``pairwise_sum``), a plain loop below 8
    terms; else eight running sums, added as ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7)), then the terms left
    over (tests/test_env_fast_step.py checks it against numpy at lengths of both branches)."""
    if n < 8:
        total = 0.0
        for i in range(n):
            total += values[i]
        return total
    r0, r1, r2, r3 = values[0], values[1], values[2], values[3]
    r4, r5, r6, r7 = values[4], values[5], values[6], values[7]
    i = 8
    whole = n - n % 8
    while i < whole:
        r0 += values[i]
        r1 += values[i + 1]
        r2 += values[i + 2]
        r3 += values[i + 3]
        r4 += values[i + 4]
        r5 += values[i + 5]
        r6 += values[i + 6]
        r7 += values[i + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        total += values[i]
        i += 1
    return total


def _mujoco_functions():
    """Returns the addresses of MuJoCo's C functions the block's step calls (mj_step, mj_step1, mj_step2, mj_getState,
    mj_setState) and of its control callback's pointer ``mjcb_control``, from the library the mujoco package loaded
    (None where it cannot be found)."""
    if _MUJOCO[0] is None:
        folder = os.path.dirname(mujoco.__file__)
        candidates = sorted(name for name in os.listdir(folder) if name.startswith("libmujoco.so"))
        if not candidates:
            _MUJOCO[0] = ()
            return None
        library = ctypes.CDLL(os.path.join(folder, candidates[0]))  # the loaded one: the same globals
        functions = tuple(ctypes.cast(getattr(library, name), ctypes.c_void_p).value
                          for name in ("mj_step", "mj_step1", "mj_step2", "mj_getState", "mj_setState"))
        _MUJOCO[0] = (ctypes.addressof(ctypes.c_void_p.in_dll(library, "mjcb_control")), *functions)
    return _MUJOCO[0] or None


_MUJOCO = [None]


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


class HarmonicBlock:
    """A compiled block of n ticks under the harmonic drive Fw sin(phase), set up once and run again and again: an
    environment's step, its law's command held over the block (the agent's action, written into the law's parameter
    row between runs, as twin.env.direct.HeldCommand does).

    :func:`advance` builds its groups and table for every run (70-100 us, more than ten physics steps cost); here they
    are built once (for the plant, n, the frequency and the amplitude: :meth:`matches`) and a run only sets the shaker's
    phase and f_act of the last tick, copies the block's table into the callback's and steps (the compiled step sets the
    clock from MjData's time, and writes the reward, the observation's values and the soundness of the state reached
    into :attr:`outputs`, twin.engine.compiled.STEP_OUTPUTS). The shaker's
    terms come from its phase in the tick (``terms`` of no ticks, as the batch engine's harmonic drive), so a run is
    ``TwinPlant.run(frequency_hz, force_amplitude, n h)`` of the loop to the bit (tests/test_env_fast_step.py): the
    same trajectory, the same record (:meth:`record`), the same shaker phase and f_act after it.

    The steps are those of dm_control's ``Physics.step``: a run starts from the position and velocity stages of the
    last ``mj_step1`` (the one that ended the previous run, which a run makes; where they may be stale, i.e. the first
    run of the block, the first after the shaker's start or after :meth:`invalidate`, the block steps with
    ``mj_step(nstep=n)`` instead), so the first tick runs on them and ``mj_step2`` integrates it, then
    ``mj_step(nstep=n - 1)`` and a closing ``mj_step1``, which leaves the kinematics and the position and velocity
    sensors of the state reached (what the loop's next ``mj_step1`` recomputes: the trajectory is unchanged). State
    set by hand between runs needs ``mj_forward`` or :meth:`invalidate` (as with dm_control).

    Covered: the ideal damper without sensors, a law with compiled kernels and no events (a held command, the
    passive laws), control at every physics step (:func:`covers`). A run that MuJoCo warned in, that diverged or
    that left the MR-STMD's travel is undone (the state before it put back) and :meth:`run` returns False: the
    caller runs that step on TwinPlant (which raises its SimulationError as the loop does), so a failing step is
    the loop's too. The plant's ``measurements`` are not updated by a run (no law reads them: their law is the
    block's).
    """

    def __init__(self, plant, n: int, frequency_hz: float, force_amplitude: float):
        require_finite("frequency", frequency_hz, "Hz", minimum=0)
        require_finite("force_amplitude", force_amplitude, "N", minimum=0, strict_minimum=False)
        self.plant, self.n = plant, int(n)
        self.frequency_hz, self.force_amplitude = frequency_hz, force_amplitude
        self.omega = 2 * math.pi * frequency_hz  # as TwinPlant.run
        self._warnings = plant.mujoco_warning_record  # the process's record of MuJoCo's warnings (twin.engine.simulation)
        m, d = plant.model, plant.data
        self.model, self.data = m, d
        group = _plant_group(plant)
        law = plant.controller
        group.clock[0] = (d.time, 0.0, m.opt.timestep, 0.0)  # (log_row: the batch's only)
        groups, _ = _block_groups(plant, group, None, law, self.n, self.omega, np.zeros((3, 0, 1)))
        # (memoryviews: a scalar read or write costs a fraction of numpy's)
        self._chain_values = memoryview(groups["chain"].values[0])
        self._shaker_values = shaker = memoryview(groups["shaker"].values[0])
        (shaker[_SHAKER_FEED_FORWARD], shaker[_SHAKER_TARGET_POSITION], shaker[_SHAKER_TARGET_VELOCITY],
         shaker[_SHAKER_PHASE_STEP], shaker[_SHAKER_HALF_PHASE_STEP]) = plant.harmonic_drive(self.omega, force_amplitude)
        self._groups = groups  # kept alive: the table holds their addresses
        log = groups["logs"].plant[:, :, 0]
        self._log, self._x1, self._xd = log, log[PLANT_LOG.index("deck_displacement")], log[PLANT_LOG.index("stroke")]
        self._squares = np.empty(self.n)
        self._limits = np.array([plant.settings.divergence_limit, plant.tmd.stroke_limit, 1.0])
        self._reference = 1.0  # x_ref of the squares the runs compute [m]
        callback, table = _compiled_callback()
        self._table = table
        self._own_table = np.zeros(TABLE_SIZE, dtype=np.int64)
        fill_table(self._own_table, groups, contiguous=True)
        self._own_table[STEPS] = self.n
        self._own_table[DATA] = d._address
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        self._saved = np.empty(mujoco.mj_stateSize(m, spec))
        callback_pointer, *functions = _mujoco_functions()
        warnings = d.warning.lastinfo  # (a view of MjData's warning counters: lastinfo, number per warning)
        self.outputs = np.zeros(len(STEP_OUTPUTS))
        self.outputs[_O_OMEGA] = self.omega
        self._outputs = memoryview(self.outputs)
        self._sensors = np.array([int(m.sensor(name).adr[0]) for name in (
            names.DECK_DISPLACEMENT_SENSOR, names.DECK_VELOCITY_SENSOR, names.STROKE_SENSOR,
            names.STROKE_VELOCITY_SENSOR)], dtype=np.int64)  # x1, xdot_1, x_d, xdot_d (:data:`_SENSOR_SLOTS`)
        self._arguments = np.array([m._address, d._address, self.n, 0, table.ctypes.data,
                                    ctypes.cast(callback.ctypes, ctypes.c_void_p).value, callback_pointer,
                                    self._saved.ctypes.data, int(spec), warnings.ctypes.data, len(warnings),
                                    self._x1.ctypes.data, self._xd.ctypes.data, self._squares.ctypes.data,
                                    self._limits.ctypes.data, *functions, self.outputs.ctypes.data,
                                    d.sensordata.ctypes.data, self._sensors.ctypes.data,
                                    groups["shaker"].values[0].ctypes.data, groups["chain"].values[0].ctypes.data,
                                    group.clock[0].ctypes.data], dtype=np.int64)
        self._flags = memoryview(self._arguments)
        self._step = _step_kernel().ctypes
        self._step_address = self._arguments.ctypes.data
        self._current = False

    @classmethod
    def build(cls, plant, n: int, frequency_hz: float, force_amplitude: float):
        """Returns the block of ``plant`` (a TwinPlant), or None where it does not cover the configuration: the
        ideal damper without sensors, a held law without events, control at every step (:func:`covers`)."""
        law = plant.controller
        if not (n >= 1 and covers(plant) and _chain(plant) is None and plant.supervisor is None
                and plant.faults is None and law.kernel.sample is None and type(law).prepare is KernelLaw.prepare):
            return None
        if _plant_group(plant) is None or _mujoco_functions() is None:
            return None
        return cls(plant, n, frequency_hz, force_amplitude)

    def matches(self, plant, n: int, frequency_hz: float, force_amplitude: float) -> bool:
        """Whether this block runs ``plant`` for n ticks at ``frequency_hz`` under ``force_amplitude`` (its data
        still the block's)."""
        return (plant is self.plant and n == self.n and frequency_hz == self.frequency_hz
                and force_amplitude == self.force_amplitude and plant.data is self.data)  # (its address is the block's)

    def invalidate(self) -> None:
        """Tells the block that the state may have changed since its last run: the next run starts with a whole
        ``mj_step`` (recomputing the position and velocity stages), and :attr:`sound` is False until then."""
        self._current = False
        self._outputs[_O_SOUND] = 0.0

    def run(self) -> bool:
        """Runs the n ticks (the class docstring); returns False, the state put back to before the run, where
        MuJoCo warned, the run diverged or left the travel, another tick is running or a control callback is
        installed: the caller then runs the step on TwinPlant."""
        plant = self.plant
        if plant.frequency is None:  # the shaker's start (TwinPlant.run), then the stages are stale
            plant._start_shaker(self.force_amplitude, self.omega)
            plant.frequency = self.frequency_hz
            self._current = False
        elif plant.frequency != self.frequency_hz:
            return False
        lock = tick_module.LOCK
        if not lock.acquire(blocking=False):
            return False
        count, messages = self._warnings
        seen, kept = count[0], messages[:]
        try:
            self._shaker_values[_SHAKER_PHASE] = plant.phase
            self._chain_values[_APPLIED_FORCE] = plant.last_damper_force
            if _TABLE_OWNER[0] is not self:
                self._table[:] = self._own_table
                _TABLE_OWNER[0] = self
            self._flags[_A_CURRENT] = 1 if self._current else 0
            # (no TickRun context: a law without a sample kernel and no supervisor raise no event)
            result = self._step(self._step_address)
        finally:
            lock.release()
        if result != STEP_RAN:
            if result == STEP_UNDONE:  # the warnings MuJoCo recorded meanwhile are forgotten with the run
                count[0] = seen
                messages[:] = kept
            self._current = False
            self._outputs[_O_SOUND] = 0.0
            return False
        outputs = self._outputs
        plant.phase, plant.last_damper_force = outputs[_O_PHASE], outputs[_O_APPLIED]
        self._current = True
        return True

    @property
    def sound(self) -> bool:
        """Whether the last run was kept and reached a sound state (x1, xdot_1, x_d, xdot_d finite, |x_d| within the
        stroke limit: what twin.env.physics.TwinPhysics.failure checks); False after :meth:`invalidate`."""
        return self._outputs[_O_SOUND] != 0.0

    def reward(self, reference_displacement: float) -> float:
        """Returns the last run's reward ``-2 mean((x1 / x_ref)^2)``, x_ref = ``reference_displacement`` [m], as
        numpy's mean of :meth:`step_squares` forms it, to the bit (the run computes it for the x_ref of the previous
        call)."""
        if self._reference == reference_displacement and self.n <= PAIRWISE_BLOCK:
            return self._outputs[_O_REWARD]
        return -2.0 * float(np.add.reduce(self.step_squares(reference_displacement)) / self.n)

    @property
    def deck_displacements(self) -> np.ndarray:
        """x1 [m] at the start of every physics step of the last run (a view, overwritten by the next run)."""
        return self._x1

    def step_squares(self, reference_displacement: float) -> np.ndarray:
        """Returns (x1 / x_ref)^2 at the start of every physics step of the last run, x_ref =
        ``reference_displacement`` [m]: numpy's elementwise ``(x1 / x_ref) * (x1 / x_ref)`` to the bit (the run
        computes them for the x_ref of the previous call; a view, overwritten by the next run)."""
        if self._reference == reference_displacement:
            return self._squares
        self._limits[2] = self._reference = reference_displacement  # computed by the runs from now on
        x1 = self._x1 / reference_displacement
        return x1 * x1

    def record(self) -> Record:
        """Returns the last run's Record (copies of the block's logs)."""
        return _record(self._log.copy())


def run_block(block, plant, n: int, frequency_hz: float, force_amplitude: float):
    """Runs one step of n ticks of ``plant`` as the compiled block ``block`` (a :class:`HarmonicBlock` or None), made
    anew where it does not match (:meth:`HarmonicBlock.matches`). Returns (the block to keep, or None where it does not
    cover the plant; whether it ran the step). A step it did not run (a failing one) is the caller's to run on
    TwinPlant; the block then starts its next run with a whole ``mj_step``."""
    if block is None or not block.matches(plant, n, frequency_hz, force_amplitude):
        block = HarmonicBlock.build(plant, n, frequency_hz, force_amplitude)
        if block is None:
            return None, False
    if block.run():
        return block, True
    block.invalidate()
    return block, False


_TABLE_OWNER = [None]  # the HarmonicBlock whose table the callback's holds (None: another's, or advance's)
_TWO_PI = 2 * math.pi
_SHAKER_PHASE, _SHAKER_PHASE_STEP, _SHAKER_HALF_PHASE_STEP, _SHAKER_FEED_FORWARD = (
    column("shaker.values.phase"), column("shaker.values.phase_step"), column("shaker.values.half_phase_step"),
    column("shaker.values.feed_forward"))
_SHAKER_TARGET_POSITION, _SHAKER_TARGET_VELOCITY = (column("shaker.values.target_position"),
                                                    column("shaker.values.target_velocity"))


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


def _block_groups(plant, group: Plant, chain, law, n: int, known_frequency, terms: np.ndarray):
    """The tick's groups of a block of n ticks of the plant (its plant group ``group``, its chain of devices
    (:func:`_chain`) or None for the ideal damper, its law), the shaker's ``terms`` (3, n, 1) of every tick or
    (3, 0, 1) for the harmonic drive from the shaker's phase, and the block's TickRun. The clock is set per block."""
    sensors, supervisor, faults = plant.sensors, plant.supervisor, plant.faults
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
    shaker_group = Shaker(shaker_values, terms)
    tables = Tables(noise, np.ascontiguousarray(fault_noise, dtype=float), currents, coulomb_forces)
    logs = Logs(np.zeros((len(PLANT_LOG), n, 1)), chain_log)
    run = TickRun([law], law_group, safety_group, shaker_group, [supervisor])
    return {"plant": group, "law": law_group, "chain": chain_group, "safety": safety_group, "shaker": shaker_group,
            "tables": tables, "logs": logs, "events": run.events}, run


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
    group.clock[0] = (d.time, 0.0, h, 0.0)
    terms = np.empty((3, n, 1))
    terms[0, :, 0], terms[1, :, 0], terms[2, :, 0] = forward, position_term, velocity_term
    groups, run = _block_groups(plant, group, chain, law, n, known_frequency, terms)
    law_group, chain_values, logs = groups["law"], groups["chain"].values, groups["logs"]
    fill_table(table, groups, contiguous=True)
    _TABLE_OWNER[0] = None
    table[STEP], table[STEPS] = 0, n
    table[DATA] = d._address
    warnings = d.warning.number.copy(), d.warning.lastinfo.copy()
    with run, control_callback(callback):  # raises what an event handler raised, after the block
        try:
            mujoco.mj_step(m, d, nstep=n)
        finally:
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
    rec = _record(plant_log)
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


def _record(plant_log: np.ndarray) -> Record:
    """The run's Record of a block's plant log (:data:`PLANT_LOG` rows, one column per tick; views)."""
    return Record(**{name: plant_log[PLANT_LOG.index(name)] for name in _RECORD_FIELDS}, energy=None)


_RECORD_FIELDS = ("time", "deck_displacement", "stroke", "stroke_velocity", "damper_force", "disturbing_force",
                  "deck_velocity", "stop_force")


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

