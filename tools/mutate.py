"""Mutation testing of one module of the twin: how many small faults planted in it do its tests find?

    python tools/mutate.py controllers/closed_forms.py [--tests tests/test_x.py ...] [--list-survivors] [--every K]

Each *mutant* changes one thing in the module's source (the ``KINDS``): an arithmetic operator (``+`` <-> ``-``,
``*`` <-> ``/``, ``**`` -> ``*``, ``//`` -> ``/``, ``%`` -> ``*``, also in ``+=`` ...), a comparison (``<`` -> ``<=``,
``<=`` -> ``<``, ``>`` -> ``>=``, ``>=`` -> ``>``, ``==`` <-> ``!=``, ``is`` <-> ``is not``, ``in`` <-> ``not in``), a
constant (an integer n -> n + 1, a float x -> 1.1 x and 0.0 -> 1.0, True <-> False), a sign (a unary minus
dropped) or a return value (``return x`` -> ``return None``). Strings, docstrings, f-strings, annotations, decorators
and lines marked ``# pragma: no mutate`` are left alone. The mutant is written into a copy of the repository (the
working tree is never written: an interrupted or failed run leaves it as it was), and the module's test files run
there with ``pytest -x -q``; a mutant is *killed* when they fail (or cannot be collected), *survived* when they pass,
*timeout* when they run past the per-mutant limit (counted as killed: the fault changed the behaviour).

The score is killed / (mutants - equivalent): :data:`EQUIVALENT` lists the mutants that cannot change any result
(docs/testing.md gives each with its reason), keyed by the module, the original line and the mutated line.

numba: with ``--jit auto`` (default) the tests run with ``NUMBA_DISABLE_JIT=1`` (the kernels as plain Python: no
compilation per mutant) when they pass so on the unmutated module; where they do not (a ``cfunc`` law kernel
cannot call an un-compiled function), the kernels are compiled, with a numba cache private to the copy. numba's
own rule checks a kernel's own source file only, so the compiled kernels of the files that import the mutated
module (directly or through one another: the engine's tick, the compiled single run) are removed from that cache
before each mutant and compile again against it (``--callers recompile``, default); ``--callers keep`` loads them
compiled against the unmutated module (faster; a mutant seen only through them survives: a lower bound). The run
never touches the twin's shared cache folders (controllers.compiled_cache).
"""

from __future__ import annotations

import argparse
import ast
import bisect
import concurrent.futures
import dataclasses
import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: The core modules and the pytest arguments of the tests that cover them (``--tests`` replaces them).
DEFAULT_TESTS = {
    "controllers/closed_forms.py": ("tests/test_closed_forms.py",),
    "controllers/estimators.py": ("tests/test_estimators.py",),
    "twin/plant/dampers.py": ("tests/test_dampers.py",),
    "twin/engine/force_limit.py": ("tests/test_force_limit.py",),
    # Without the plant's run from rest (a minute with the kernels compiled: longer than the rest of the file
    # against each mutant; it reads the sensors through the engine's compiled tick, which keeps its compiled
    # original sensors, module docstring).
    "twin/plant/sensors.py": ("tests/test_sensors.py", "-k", "not test_default_plant_is_unchanged"),
    "twin/plant/mr_damper.py": ("tests/test_mr_damper.py",),
    # Without the supervisor over every preset bridge's FRF (marked slow: minutes against each mutant).
    "controllers/supervisor.py": ("tests/test_supervisor.py", "-m", "not slow"),
    "controllers/force_tracking.py": ("tests/test_force_tracking.py",),
    # The law kernels and the tick through the compiled loop (tests/test_law_registry.py, every law on every
    # path, takes several times longer against each mutant).
    "controllers/kernels.py": ("tests/test_device_kernels.py", "tests/test_compiled_path.py"),
    # The laws' kernel modules (their kernels are numba cfuncs: the tests run them compiled).
    "controllers/semi_active.py": ("tests/test_semi_active.py",),
    "controllers/skyhook.py": ("tests/test_skyhook.py",),
    # The passive references' designs and kernel, and the laws run side by side with the vectorised ones.
    "controllers/passive.py": ("tests/test_passive.py", "tests/test_batch_controllers.py"),
    # The tick's table, the compiled single run (contiguous tables) and the batch engine's real-damper points (its
    # strided tables and harmonic drive) against TwinPlant's loop, bit for bit; its events (several slots, a
    # handler's exception).
    "twin/engine/tick.py": ("tests/test_tick_table.py", "tests/test_compiled_path.py", "tests/test_batch_mr.py",
                            "tests/test_tick_events.py"),
    # The switching laws' signs by hand, through the Python call and the compiled kernel, their gains and design
    # (the file's plant runs take minutes against each mutant: the test functions named here only).
    "controllers/groundhook.py": ("tests/test_groundhook.py", "-k", "switching_condition or compiled_command or "
                                  "every_sign_pattern or defaults or accepts_gains or registrys_design"),
}

_AT_REST = ("a phase case that also takes xdot_d = 0: both phase laws' force is then 0 whatever the gain (C xdot_d, "
            "and the friction law's 0 at xdot_d = 0)")

#: Mutants that cannot change a result: (module, original line, mutated line) -> why (both lines stripped; the
#: same change of the same line elsewhere in the module is the same case). docs/testing.md lists them.
EQUIVALENT: dict[tuple[str, str, str], str] = {
    ('controllers/groundhook.py',
     'return ((x1 > 0.0 and v1 < 0.0 and x > 0.0 and v < 0.0) or (x1 < 0.0 and v1 > 0.0 and x < 0.0 and v > 0.0)',
     'return ((x1 > 0.0 and v1 < 0.0 and x > 0.0 and v <= 0.0) or (x1 < 0.0 and v1 > 0.0 and x < 0.0 and v > 0.0)'):
        _AT_REST,
    ('controllers/groundhook.py',
     'return ((x1 > 0.0 and v1 < 0.0 and x > 0.0 and v < 0.0) or (x1 < 0.0 and v1 > 0.0 and x < 0.0 and v > 0.0)',
     'return ((x1 > 0.0 and v1 < 0.0 and x > 0.0 and v < 0.0) or (x1 < 0.0 and v1 > 0.0 and x < 0.0 and v >= 0.0)'):
        _AT_REST,
    ('controllers/groundhook.py',
     'or (x1 < 0.0 and v1 < 0.0 and x > 0.0 and v > 0.0) or (x1 > 0.0 and v1 > 0.0 and x < 0.0 and v < 0.0))',
     'or (x1 < 0.0 and v1 < 0.0 and x > 0.0 and v >= 0.0) or (x1 > 0.0 and v1 > 0.0 and x < 0.0 and v < 0.0))'):
        _AT_REST,
    ('controllers/groundhook.py',
     'or (x1 < 0.0 and v1 < 0.0 and x > 0.0 and v > 0.0) or (x1 > 0.0 and v1 > 0.0 and x < 0.0 and v < 0.0))',
     'or (x1 < 0.0 and v1 < 0.0 and x > 0.0 and v > 0.0) or (x1 > 0.0 and v1 > 0.0 and x < 0.0 and v <= 0.0))'):
        _AT_REST,
    ('controllers/groundhook.py',
     'self.state_row = np.zeros(1)',
     'self.state_row = np.zeros(2)'):
        'the switching kernel keeps no state: its state row is never read',
    ('twin/engine/tick.py',
     'first = safety_flags[i, _FAULT_NOISE_ROW] * k if bursts else 0',
     'first = safety_flags[i, _FAULT_NOISE_ROW] * k if bursts else 1'):
        "without a noise burst among the faults, fault_readings reads no draw of the faults' noise: the slice's start "
        "is not read",
    ('twin/engine/tick.py',
     'fallback_now = 1 if safety.supervisor_states[i, _FALLBACK] != 0.0 else 0',
     'fallback_now = 1 if safety.supervisor_states[i, _FALLBACK] == 0.0 else 0'):
        "the inverted flag changes at the same ticks (one more event at the first tick): FailSafeSupervisor.after_tick "
        "reads the supervisor's own state and records a switch only where it changed",
    ('twin/engine/tick.py',
     'return False',
     'return None'):
        "TickRun.__exit__: None is false too, the exception propagates either way",
    ('twin/engine/tick.py',
     '_SLOTS_PER_FIELD = 5',
     '_SLOTS_PER_FIELD = 6'):
        "the table's layout follows it everywhere (FIELD_SLOT, TABLE_SIZE, the readers' _S): a sixth, unused slot a field",
    ('twin/engine/tick.py',
     '_vector(_int_pointer(c[_EVENTS + _S]), c, _EVENTS + _S))',
     '_vector(_int_pointer(c[_EVENTS + _S]), c, _EVENTS - _S))'):
        "the length of events.pending, read from another field's shape, bounds nothing: numba checks no bounds and the "
        "tick reads it at its fixed columns",
    ('twin/engine/tick.py',
     '_vector(_int_pointer(c[b + 6 * _S]), c, b + 6 * _S))',
     '_vector(_int_pointer(c[b + 6 * _S]), c, b + 7 * _S))'):
        "the length of plant.index, read from another field's shape, bounds nothing: numba checks no bounds and the "
        "tick reads it at its fixed columns",
    ('twin/engine/tick.py',
     'return context.get_dummy_value()',
     'return None'):
        "the handler's intrinsic is typed void and the tick discards its value: the call is emitted either "
        'way',
    ('twin/engine/tick.py',
     'tables.fault_noise[first:first + k], safety.values[i, _FAULT_RANGE],',
     'tables.fault_noise[first:first - k], safety.values[i, _FAULT_RANGE],'):
        "numba's empty slice starts at the same draw and fault_readings reads noise[j] (j < k) unchecked: the "
        'same addresses (the tick runs only compiled: its intrinsics have no Python form)',
    ('twin/engine/tick.py',
     'safety_flags[i, _RESTART] = 1',
     'safety_flags[i, _RESTART] = 2'):
        "a flag, only compared with 0 (the tick's event test, TickRun.safety_event), which the handler clears",
    ('twin/engine/tick.py',
     'if k > 0:',
     'if k >= 0:'):
        'with no fault, fault_command returns the command and fault_spring_force -0 k2 x_d, a signed zero: '
        "the torque differs at most in a zero's sign",
    ('twin/engine/tick.py',
     'fallback_now = 1 if safety.supervisor_states[i, _FALLBACK] != 0.0 else 0',
     'fallback_now = 2 if safety.supervisor_states[i, _FALLBACK] != 0.0 else 0'):
        'the flag is only compared with its own last value (was_fallback, which it sets): switches at the '
        'same ticks, one more event at the first tick of a block begun in fallback, where '
        'FailSafeSupervisor.after_tick sees no change',
    ('twin/engine/tick.py',
     'fallback_now = 1 if safety.supervisor_states[i, _FALLBACK] != 0.0 else 0',
     'fallback_now = 1 if safety.supervisor_states[i, _FALLBACK] != 1.0 else 0'):
        "the supervisor's fallback state is 0 or 1: the flag inverted, as == 0.0 (changes at the same ticks, "
        'one more event at the first tick, which FailSafeSupervisor.after_tick records only where the state '
        'changed)',
    ('twin/engine/tick.py',
     'run.pending[_FAILED] = 1',
     'run.pending[_FAILED] = 2'):
        "a flag, only compared with 0 (the tick, twin.engine.compiled's callback); the run's error carries "
        'the exception',
    ('twin/engine/tick.py',
     'stride = 0',
     'stride = 1'):
        "the stride slot of a vector or a cube: only a matrix's (recomputed below) is ever read",
    ('twin/engine/tick.py',
     'stride = array.shape[1] if array.shape[0] <= 1 else array.strides[0] // dtype.itemsize',
     'stride = array.shape[1] if array.shape[0] <= 1 else array.strides[0] / dtype.itemsize'):
        'a row stride that is no whole number of elements is refused in the same expression: otherwise the '
        'quotient is exact and stored as the same int64',
    ('twin/engine/tick.py',
     'return carray(_float_pointer(c[slot]), (c[slot + 1], c[slot + 2], c[slot + 3]))',
     'return carray(_float_pointer(c[slot]), (c[slot - 1], c[slot + 2], c[slot + 3]))'):
        "a C-contiguous cube's first length sets none of its strides and numba checks no bounds: the tick "
        'reads and writes the same addresses',
    ('twin/engine/tick.py',
     'return carray(_float_pointer(c[slot]), (c[slot + 1], c[slot + 2], c[slot + 3]))',
     'return carray(_float_pointer(c[slot]), (c[slot + 2], c[slot + 2], c[slot + 3]))'):
        "a C-contiguous cube's first length sets none of its strides and numba checks no bounds: the tick "
        'reads and writes the same addresses',
    ('twin/engine/tick.py',
     '_vector(_int_pointer(c[b + 6 * _S]), c, b + 6 * _S))',
     '_vector(_int_pointer(c[b + 6 * _S]), c, b - 6 * _S))'):
        'the length of plant.index, read from another slot, bounds nothing: numba checks no bounds and the '
        'tick reads it at its fixed columns',
    ('twin/engine/tick.py',
     '_vector(_float_pointer(c[b + 2 * _S]), c, b + 2 * _S),',
     '_vector(_float_pointer(c[b + 2 * _S]), c, b + 3 * _S),'):
        "the inverse Bingham tables are pairs of one length (BinghamModel refuses others): coulomb_forces' "
        "length is currents'",
    ('controllers/clipped_optimal.py',
     '_PARAMETER_SIZE = _MS + 1',
     '_PARAMETER_SIZE = _MS - 1'):
        "numba checks no bounds: p[_MS] reads the same address of the parameter row through a shorter view",
    ('controllers/clipped_optimal.py',
     '_PARAMETER_SIZE = _MS + 1',
     '_PARAMETER_SIZE = _MS + 2'):
        "a longer view of the parameter row: the kernels read no element beyond p[_MS]",
    ('controllers/clipped_optimal.py',
     's[_PREVIOUS_MEASURED] = 1.0 if measured else 0.0',
     's[_PREVIOUS_MEASURED] = 1.1 if measured else 0.0'):
        'a flag, only compared with 0',
    ('controllers/clipped_optimal.py',
     'return float(value)',
     'return None'):
        "_require's callers only check the context's numbers: its return value is not read",
    ('controllers/passive.py',
     'self.parameter_row = np.zeros(1)  # c = 0: the force law (1) gives 0 N',
     'self.parameter_row = np.zeros(2)  # c = 0: the force law (1) gives 0 N'):
        'the viscous kernel reads parameters[0] only: a second 0 is never read',
    ('controllers/passive.py',
     'self.state_row = np.zeros(1)',
     'self.state_row = np.zeros(2)'):
        'the viscous kernel keeps no state: its state row is never read',
    ('controllers/estimators.py',
     'if previous == previous and (previous < 0.0) != (stroke < 0.0):  # previous is NaN before the first sample',
     'if previous == previous and (previous <= 0.0) != (stroke < 0.0):  # previous is NaN before the first sample'):
        "a sample of exactly 0 on one side or the other: the interpolated zero is that sample's time either way",
    ('controllers/estimators.py',
     'if previous == previous and (previous < 0.0) != (stroke < 0.0):  # previous is NaN before the first sample',
     'if previous == previous and (previous < 0.0) != (stroke <= 0.0):  # previous is NaN before the first sample'):
        "a sample of exactly 0 on one side or the other: the interpolated zero is that sample's time either way",
    ('controllers/closed_forms.py',
     'np.where(force < f0, f0, force),',
     'np.where(force <= f0, f0, force),'):
        'equal values: F0 either way',
    ('controllers/closed_forms.py',
     'np.where(v < 0.0, np.where(force > -f0, -f0, force), np.where(np.abs(force) <= f0, 0.0, force)),',
     'np.where(v < 0.0, np.where(force >= -f0, -f0, force), np.where(np.abs(force) <= f0, 0.0, force)),'):
        'equal values: -F0 either way',
    ('controllers/closed_forms.py',
     'unconstrained = f0 <= fc - reach',
     'unconstrained = f0 < fc - reach'):
        "(17) and (18) are continuous at the case boundary F0 = Fc - |k| X: either case's value",
    ('controllers/closed_forms.py',
     'last = (f0 >= fc + reach) & ~unconstrained',
     'last = (f0 > fc + reach) & ~unconstrained'):
        "(17) and (18) are continuous at the case boundary F0 = Fc + |k| X: either case's value",
    ('controllers/closed_forms.py',
     'unconstrained = abs_k * amplitude <= d',
     'unconstrained = abs_k * amplitude < d'):
        '(22) is continuous at its boundary |k| X = Fc - F0: k* = k there',
    ('controllers/estimators.py',
     'self.state[:] = (0.0, math.nan, 0.0, 0.0, math.nan, math.nan, 0.0, omega, omega, 0.0)',
     'self.state[:] = (0.0, math.nan, 0.0, 1.0, math.nan, math.nan, 0.0, omega, omega, 0.0)'):
        'the candidate time is set at the sign change that precedes every confirmed crossing, before it is read',
    ('controllers/estimators.py',
     'side = 1.0 if stroke > h else (-1.0 if stroke < -h else 0.0)',
     'side = 1.1 if stroke > h else (-1.0 if stroke < -h else 0.0)'):
        "the side is a label, only compared with the other side's and with 0",
    ('controllers/estimators.py',
     'side = 1.0 if stroke > h else (-1.0 if stroke < -h else 0.0)',
     'side = 1.0 if stroke > h else (-1.1 if stroke < -h else 0.0)'):
        "the side is a label, only compared with the other side's and with 0",
    ('controllers/estimators.py',
     'if period > 0.0:',
     'if period >= 0.0:'):
        'the crossing times strictly increase (a crossing needs a new sign change), so the period is never 0',
    ('controllers/estimators.py',
     'state[_SEEDED] = 1.0',
     'state[_SEEDED] = 1.1'):
        'a flag, only compared with 0',
    ('controllers/estimators.py',
     'state[_STARTED] = 1.0',
     'state[_STARTED] = 1.1'):
        'a flag, only compared with 0',
    ('controllers/estimators.py',
     'self.state[:] = (math.nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,',
     'self.state[:] = (math.nan, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0,'):
        'the running peak is set to 0 when x_d first leaves the band, before it is read',
    ('controllers/estimators.py',
     'self.state[:] = (math.nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,',
     'self.state[:] = (math.nan, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0,'):
        'an offset of the integral of |x_d| is in its candidate too and leaves with it at the first crossing, before the integral method reads it',
    ('controllers/estimators.py',
     'self.state[:] = (math.nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,',
     'self.state[:] = (math.nan, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0,'):
        'an offset of the integral of x_d^2 is in its candidate too and leaves with it at the first crossing, before the integral method reads it',
    ('controllers/estimators.py',
     'self.state[:] = (math.nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,',
     'self.state[:] = (math.nan, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0,'):
        'the candidate integral is set at the sign change that precedes every confirmed crossing, before it is read',
    ('controllers/estimators.py',
     'self.state[:] = (math.nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,',
     'self.state[:] = (math.nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,'):
        'the candidate integral is set at the sign change that precedes every confirmed crossing, before it is read',
    ('controllers/estimators.py',
     'if (previous < 0.0) != (stroke < 0.0):',
     'if (previous <= 0.0) != (stroke < 0.0):'):
        '|x_d| and x_d^2 vanish on a sample of exactly 0: splitting the integrals there or at the next zero gives the same',
    ('controllers/estimators.py',
     'if (previous < 0.0) != (stroke < 0.0):',
     'if (previous < 0.0) != (stroke <= 0.0):'):
        '|x_d| and x_d^2 vanish on a sample of exactly 0: splitting the integrals there or at the next zero gives the same',
    ('controllers/estimators.py',
     'if parameters[_PEAK_METHOD] == 0.0 and state[_STARTED] != 0.0 and state[_CANDIDATE_AREA] > 0.0:',
     'if parameters[_PEAK_METHOD] == 0.0 and state[_STARTED] != 0.0 and state[_CANDIDATE_AREA] >= 0.0:'):
        'a half cycle that left the band has |x_d| > 0 before its last sign change: its integral is never 0',
    ('controllers/estimators.py',
     'state[_AMPLITUDE] = floor if floor > value else value',
     'state[_AMPLITUDE] = floor if floor >= value else value'):
        'equal values: either is taken',
    ('controllers/estimators.py',
     'if magnitude > state[_PEAK]:',
     'if magnitude >= state[_PEAK]:'):
        'equal values: the peak is the same',
    ('twin/plant/dampers.py',
     'clipped = command if command > 0.0 else 0.0',
     'clipped = command if command >= 0.0 else 0.0'):
        'a command of 0 is clipped to 0 either way',
    ('twin/plant/dampers.py',
     'if clipped > force_limit:',
     'if clipped >= force_limit:'):
        'equal values: the limit either way',
    ('twin/plant/dampers.py',
     'return clipped if clipped > f0 else f0',
     'return clipped if clipped >= f0 else f0'):
        'equal values: F0 either way',
    ('twin/plant/dampers.py',
     'clipped = command if command < 0.0 else 0.0',
     'clipped = command if command <= 0.0 else 0.0'):
        'a command of 0 is clipped to 0 either way',
    ('twin/plant/dampers.py',
     'if clipped < -force_limit:',
     'if clipped <= -force_limit:'):
        'equal values: minus the limit either way',
    ('twin/plant/dampers.py',
     'return clipped if clipped < -f0 else -f0',
     'return clipped if clipped <= -f0 else -f0'):
        'equal values: -F0 either way',
    ('twin/plant/dampers.py',
     'clipped = command if command < 0.0 else 0.0',
     'clipped = command if command < 1.0 else 0.0'):
        'on the down-stroke a clipped force >= 0 ends as -F0 either way (and never reaches -limit)',
    ('twin/plant/dampers.py',
     'clipped = command if command < 0.0 else 0.0',
     'clipped = command if command < 0.0 else 1.0'):
        'on the down-stroke a clipped force >= 0 ends as -F0 either way (and never reaches -limit)',
    ('twin/plant/sensors.py',
     '_BLOCK = 4096',
     '_BLOCK = 4097'):
        "the draws are the generator's stream in order whatever the block's length (a new block when one is used up)",
    ('twin/plant/sensors.py',
     'p.force_noise, p.acceleration_noise, 1.0 if p.velocity_estimator == "observer" else 0.0, alpha,',
     'p.force_noise, p.acceleration_noise, 1.1 if p.velocity_estimator == "observer" else 0.0, alpha,'):
        'a flag, only compared with 0',
    ('twin/plant/sensors.py',
     'return limit if value > limit else -limit if value < -limit else value',
     'return limit if value >= limit else -limit if value < -limit else value'):
        'equal values: the limit either way',
    ('twin/plant/sensors.py',
     'return limit if value > limit else -limit if value < -limit else value',
     'return limit if value > limit else -limit if value <= -limit else value'):
        'equal values: minus the limit either way',
    ('twin/plant/sensors.py',
     's[_HAS_PREVIOUS] = 1.0',
     's[_HAS_PREVIOUS] = 1.1'):
        'a flag, only compared with 0',
    ('controllers/closed_forms.py',
     'crossing = x0 * x1 < 0.0',
     'crossing = x0 / x1 < 0.0'):
        'x0 / x1 and x0 x1 differ in sign only where x1 = 0 (x0 / 0 = -inf for x0 < 0): that segment is then split at its end point, t = 1, which gives its unsplit parts',
    ('controllers/closed_forms.py',
     't = np.where(crossing, x0 / (x0 - x1), 0.0)',
     't = np.where(crossing, x0 / (x0 - x1), 1.0)'):
        't is read only where the segment crosses zero (np.where)',
    ('twin/plant/sensors.py',
     'parts += [np.asarray(ticks, dtype=float).reshape(-1, columns), entry] if ticks else [entry]',
     'parts += [np.asarray(ticks, dtype=float).reshape(-2, columns), entry] if ticks else [entry]'):
        "numpy's reshape infers a negative size, -2 as -1",
    ('twin/plant/sensors.py',
     'parts.append(np.asarray(ticks, dtype=float).reshape(-1, columns))',
     'parts.append(np.asarray(ticks, dtype=float).reshape(-2, columns))'):
        "numpy's reshape infers a negative size, -2 as -1",
    ('twin/plant/mr_damper.py',
     'if dashpot > fh:',
     'if dashpot >= fh:'):
        'c_pre xdot = F_h: the nearer root is F_h itself (e = 0), the step returns F_h either way',
    ('twin/plant/mr_damper.py',
     'elif dashpot < fh:',
     'elif dashpot <= fh:'):
        'c_pre xdot = F_h: the nearer root is F_h itself (e = 0), the step returns F_h either way',
    ('twin/plant/mr_damper.py',
     'return near - e if near > fh else near + e',
     'return near - e if near >= fh else near + e'):
        'near = F_h only with e = 0: near - e = near + e',
    ('twin/plant/mr_damper.py',
     'target = command if command < p[_MAX] else p[_MAX]',
     'target = command if command <= p[_MAX] else p[_MAX]'):
        'equal values: the maximum current either way',
    ('twin/plant/mr_damper.py',
     'if target < p[_MIN]:',
     'if target <= p[_MIN]:'):
        'equal values: the minimum current either way',
    ('twin/plant/mr_damper.py',
     'if step > p[_STEP]:',
     'if step >= p[_STEP]:'):
        'equal values: the slew limit either way',
    ('twin/plant/mr_damper.py',
     'elif step < -p[_STEP]:',
     'elif step <= -p[_STEP]:'):
        'equal values: minus the slew limit either way',
    ('twin/plant/mr_damper.py',
     'if i - w > m:',
     'if i - w >= m:'):
        'equal values: the play is i - w either way',
    ('twin/plant/mr_damper.py',
     'elif i + w < m:',
     'elif i + w <= m:'):
        'equal values: the play is i + w either way',
    ('twin/plant/mr_damper.py',
     'if fh > fy:',
     'if fh >= fy:'):
        'equal values: F_y either way',
    ('twin/plant/mr_damper.py',
     'elif fh < -fy:',
     'elif fh <= -fy:'):
        'equal values: -F_y either way',
    ('twin/plant/mr_damper.py',
     's[_HAS_PREVIOUS] = 1.0',
     's[_HAS_PREVIOUS] = 1.1'):
        'a flag, only compared with 0',
    ('twin/plant/mr_damper.py',
     'for _ in range(int(round(0.1 / sample_period))):',
     'for _ in range(int(round(0.11000000000000001 / sample_period))):'):
        "the driver and the plays have settled at the maximum current within 0.1 s (10 ticks at the slew limit, then the lag's e^-2 a tick): the state is the same after 0.11 s",
    ('twin/plant/mr_damper.py',
     'damper.force(damper.parameters.maximum_current, 0.0, 0.0)',
     'damper.force(damper.parameters.maximum_current, 0.0, 1.0)'):
        'the stroke velocity enters only the returned force (the viscous part), which the hold discards',
    ('twin/plant/mr_damper.py',
     'loops = constant_current_loops(currents, frequency_hz=f_hz, amplitude=amplitude, cycles=3,',
     'loops = constant_current_loops(currents, frequency_hz=f_hz, amplitude=amplitude, cycles=4,'):
        "the force at the peak-velocity sample is F_y + c_visc xdot once Dahl's force has yielded, at any phase of the sampling: a fourth cycle gives the same pair",
    ('twin/plant/mr_damper.py',
     'fast, slow = forces_at_peak_velocity(frequency_hz), forces_at_peak_velocity(0.5 * frequency_hz)',
     'fast, slow = forces_at_peak_velocity(frequency_hz), forces_at_peak_velocity(0.55 * frequency_hz)'):
        "the force at peak velocity is F_y + c_visc xdot (Dahl's force yielded) at any frequency: any second frequency gives the same c_0 and F_c",
    ('twin/plant/mr_damper.py',
     'fast, slow = forces_at_peak_velocity(frequency_hz), forces_at_peak_velocity(0.5 * frequency_hz)',
     'fast, slow = forces_at_peak_velocity(frequency_hz), forces_at_peak_velocity(0.5 / frequency_hz)'):
        "the force at peak velocity is F_y + c_visc xdot (Dahl's force yielded) at any frequency: any second frequency gives the same c_0 and F_c",
    ('controllers/supervisor.py',
     '_LVDT_BITS, _LASER_BITS = 1 | 8, 32',
     '_LVDT_BITS, _LASER_BITS = 1 | 9, 32'):
        '1 | 9 = 9 = 1 | 8: the same bits',
    ('controllers/supervisor.py',
     'return False',
     'return None'):
        "the one caller's `if` reads None as False",
    ('controllers/supervisor.py',
     'if other < s[low]:',
     'if other <= s[low]:'):
        'equal values: the same minimum',
    ('controllers/supervisor.py',
     'if other > s[high]:',
     'if other >= s[high]:'):
        'equal values: the same maximum',
    ('controllers/supervisor.py',
     's[count] = 1.0',
     's[count] = 1.1'):
        'the count is compared with a whole number of ticks N: 1.1 + n - 1 >= N exactly when n >= N',
    ('controllers/supervisor.py',
     'return 1.0 / s[samples] if s[samples] < window else 1.0 / window',
     'return 1.0 / s[samples] if s[samples] <= window else 1.0 / window'):
        'at samples = window both weights are 1 / window',
    ('controllers/supervisor.py',
     'velocity_amplitude = 0.0',
     'velocity_amplitude = 1.0'):
        'read only where a source (1 or 2) has set it',
    ('controllers/supervisor.py',
     's[_SEEN] += 1.0',
     's[_SEEN] += 1.1'):
        'the count of the first samples is only compared with 2: 0, 1.1, 2.2 reaches it at the same (third) tick as 0, 1, 2',
    ('controllers/supervisor.py',
     's[_SENSORS_BAD] = 1.0 if sensors_bad else 0.0',
     's[_SENSORS_BAD] = 1.1 if sensors_bad else 0.0'):
        'a flag, only compared with 0',
    ('controllers/supervisor.py',
     's[_FALLBACK_ON] = 1.0',
     's[_FALLBACK_ON] = 1.1'):
        'a flag, only compared with 0',
    ('controllers/supervisor.py',
     's[_QUIET] = 0.0',
     's[_QUIET] = 1.0'):
        'after the return to the law the quiet count is read again only after a trip, which sets it to 0 first',
    ('controllers/supervisor.py',
     'self.inverse_model = (np.zeros(1), np.zeros(1)) if inverse_model is None else tuple(',
     'self.inverse_model = (np.zeros(2), np.zeros(1)) if inverse_model is None else tuple('):
        'the placeholder table is never read: a scheduled source needs fallback_damping > 0, which needs inverse_model',
    ('controllers/supervisor.py',
     'self.inverse_model = (np.zeros(1), np.zeros(1)) if inverse_model is None else tuple(',
     'self.inverse_model = (np.zeros(1), np.zeros(2)) if inverse_model is None else tuple('):
        'the placeholder table is never read: a scheduled source needs fallback_damping > 0, which needs inverse_model',
    ('controllers/supervisor.py',
     '0.0 if m.shaker_acceleration is None else float(m.shaker_acceleration), float(command))',
     '1.0 if m.shaker_acceleration is None else float(m.shaker_acceleration), float(command))'):
        'a missing accelerometer reads a constant: its motion (max - min), all check 6 reads of it, is 0 either way',
    ('controllers/force_tracking.py',
     'if x <= xs[0]:',
     'if x < xs[0]:'):
        'at x = xs[0] the interpolation gives ys[0] + 0 (searchsorted puts x in the first segment)',
    ('controllers/force_tracking.py',
     'if delivered < 0.0:  # pre-yield force still of the previous half cycle: no current corrects its sign',
     'if delivered <= 0.0:  # pre-yield force still of the previous half cycle: no current corrects its sign'):
        'a delivered force of 0 is set to 0 either way',
    ('controllers/force_tracking.py',
     'if current > 0.0:',
     'if current >= 0.0:'):
        'a current of 0 is set to 0 either way',
    ('controllers/force_tracking.py',
     'if current < p[_DEMAG_LIMIT]:',
     'if current <= p[_DEMAG_LIMIT]:'):
        'equal values: the pulse limit either way',
    ('controllers/force_tracking.py',
     'elif current > p[_MAX]:',
     'elif current >= p[_MAX]:'):
        'equal values: the maximum current either way',
    ('controllers/force_tracking.py',
     '1.0 if c.mode == "on_off" else 0.0], dtype=float)',
     '1.1 if c.mode == "on_off" else 0.0], dtype=float)'):
        'a flag, only compared with 0',
    ('controllers/force_tracking.py',
     'if s != 0.0 and s * d < f0:',
     'if s != 0.0 and s * d <= f0:'):
        's d = F0 (s = +-1): the target s F0 is d itself',
    ('controllers/force_tracking.py',
     'if e < 0.0:',
     'if e <= 0.0:'):
        'an error of 0 adds 0 to either sum and leaves either peak',
    ('controllers/semi_active.py',
     'return 1 if amplitude_sample(s[_AMPLITUDE_STATE:], p[_AMPLITUDE_PARAMETERS:], x) else 0',
     'return 2 if amplitude_sample(s[_AMPLITUDE_STATE:], p[_AMPLITUDE_PARAMETERS:], x) else 0'):
        "any non-zero return of a sample kernel is an event (controllers.kernels)",
    ('controllers/skyhook.py',
     'self.state_row = np.zeros(1)',
     'self.state_row = np.zeros(2)'):
        'the law has no sample kernel: nothing reads its state row, whatever its length',
    ('controllers/semi_active.py',
     'if reach <= d:',
     'if reach < d:'):
        '(22) is continuous at its boundary |k| X = Fc - F0: k* = k there',
    ('controllers/semi_active.py',
     'discriminant = gap * gap + (d * d if d > 0.0 else -d * d if d < 0.0 else 0.0)',
     'discriminant = gap * gap + (d * d if d >= 0.0 else -d * d if d < 0.0 else 0.0)'):
        "d = 0: d^2 = 0, the last case's value",
    ('controllers/semi_active.py',
     'discriminant = gap * gap + (d * d if d > 0.0 else -d * d if d < 0.0 else 0.0)',
     'discriminant = gap * gap + (d * d if d > 0.0 else -d * d if d <= 0.0 else 0.0)'):
        "d = 0: -d^2 = -0 = 0, the last case's value",
    ('controllers/semi_active.py',
     'discriminant = gap * gap + (d * d if d > 0.0 else -d * d if d < 0.0 else 0.0)',
     'discriminant = gap * gap + (d * d if d > 0.0 else -d * d if d < 1.0 else 0.0)'):
        "reached only with d <= 0, where d < 1 and d < 0 differ only at d = 0: -0 = 0, the last case's value",
    ('controllers/semi_active.py',
     'root = math.sqrt(discriminant) if discriminant > 0.0 else 0.0',
     'root = math.sqrt(discriminant) if discriminant >= 0.0 else 0.0'):
        'a discriminant of 0: sqrt(0) = 0 either way',
    ('controllers/semi_active.py',
     'if fc >= f0 + reach:',
     'if fc > f0 + reach:'):
        "(26) is continuous at Fc = F0 + |k| X with Fc = (pi / 4) c_des omega X of (4), as the law calls it: either case's value",
    ('controllers/semi_active.py',
     'if fc < f0:',
     'if fc <= f0:'):
        '(26) is continuous at Fc = F0 with Fc = (pi / 4) c_des omega X of (4), as the law calls it: the root is 0',
    ('controllers/semi_active.py',
     'return lowest + math.sqrt(argument) if argument > 0.0 else lowest',
     'return lowest + math.sqrt(argument) if argument >= 0.0 else lowest'):
        'an argument of 0: sqrt(0) = 0 either way',
    ('controllers/semi_active.py',
     'self.parameter_row[_ESTIMATING] = 0.0 if self.frequency_estimator is None else 1.0',
     'self.parameter_row[_ESTIMATING] = 1.0 if self.frequency_estimator is None else 1.0'):
        "with a known frequency nothing reads the zero-crossing estimator's part of the rows, which the sample kernel then updates",
    ('controllers/semi_active.py',
     'self.parameter_row[_ESTIMATING] = 0.0 if self.frequency_estimator is None else 1.0',
     'self.parameter_row[_ESTIMATING] = 0.0 if self.frequency_estimator is None else 1.1'):
        'a flag, only compared with 0',
    ('controllers/kernels.py',
     'return cfunc(SAMPLE_SIGNATURE, nopython=True, cache=True, error_model="numpy")(function)',
     'return cfunc(SAMPLE_SIGNATURE, nopython=False, cache=True, error_model="numpy")(function)'):
        'numba (0.59 on) compiles in nopython mode whatever the flag says: the same kernel',
    ('controllers/kernels.py',
     'return cfunc(SAMPLE_SIGNATURE, nopython=True, cache=True, error_model="numpy")(function)',
     'return cfunc(SAMPLE_SIGNATURE, nopython=True, cache=False, error_model="numpy")(function)'):
        'the disk cache changes when a kernel compiles, not what it computes',
    ('controllers/kernels.py',
     'return cfunc(COMMAND_SIGNATURE, nopython=True, cache=True, error_model="numpy")(function)',
     'return cfunc(COMMAND_SIGNATURE, nopython=False, cache=True, error_model="numpy")(function)'):
        'numba (0.59 on) compiles in nopython mode whatever the flag says: the same kernel',
    ('controllers/kernels.py',
     'return cfunc(COMMAND_SIGNATURE, nopython=True, cache=True, error_model="numpy")(function)',
     'return cfunc(COMMAND_SIGNATURE, nopython=True, cache=False, error_model="numpy")(function)'):
        'the disk cache changes when a kernel compiles, not what it computes',
    ('controllers/kernels.py',
     'self.signals[:] = 0.0',
     'self.signals[:] = 1.0'):
        'every signal of the row is written (fill_signals) before a kernel reads it',
    ('controllers/kernels.py',
     'if cached is None or any(a is not b for a, b in zip(cached[1], rows)):  # made once per binding of the rows',
     'if cached is None or any(a is b for a, b in zip(cached[1], rows)):  # made once per binding of the rows'):
        'the pointers are then made anew at every call: slower, the same rows',
    ('twin/engine/tick.py',
     'plant = Plant(_matrix(_float_pointer(c[b]), c, b), _matrix(_float_pointer(c[b + _S]), c, b + _S),',
     'plant = Plant(_matrix(_float_pointer(c[b]), c, b), _matrix(_float_pointer(c[b + _S]), c, b - _S),'):
        "the compiled single run's qvel read with another field's row count: numba checks no bounds, the "
        "view's address and columns are qvel's",
    ('twin/engine/tick.py',
     'plant = Plant(carray(_float_pointer(_load(data + c[QPOS_OFFSET])), (1, c[b + 2])),',
     'plant = Plant(carray(_float_pointer(_load(data + c[QPOS_OFFSET])), (2, c[b + 2])),'):
        "a simulation's own MjData arrays are one row: a view of two rows reads only the first (numba checks "
        'no bounds)',
    ('twin/engine/tick.py',
     'carray(_float_pointer(_load(data + c[QVEL_OFFSET])), (1, c[b + _S + 2])),',
     'carray(_float_pointer(_load(data + c[QVEL_OFFSET])), (1, c[b + _S - 2])),'):
        "the column count of a simulation's qvel bounds nothing the tick reads: numba checks no bounds, it "
        'reads fixed columns',
    ('twin/engine/tick.py',
     'carray(_float_pointer(_load(data + c[CTRL_OFFSET])), (1, c[b + 2 * _S + 2])),',
     'carray(_float_pointer(_load(data + c[CTRL_OFFSET])), (2, c[b + 2 * _S + 2])),'):
        "a simulation's own MjData arrays are one row: a view of two rows reads only the first (numba checks "
        'no bounds)',
    ('twin/engine/tick.py',
     'carray(_float_pointer(_load(data + c[ACCELERATION_OFFSET])), (1, c[b + 3 * _S + 2])),',
     'carray(_float_pointer(_load(data + c[ACCELERATION_OFFSET])), (1, c[b + 4 * _S + 2])),'):
        "the column count of the accelerometer's array bounds nothing the tick reads: numba checks no bounds",
    ('twin/engine/tick.py',
     'carray(_float_pointer(_load(data + c[ACCELERATION_OFFSET])), (1, c[b + 3 * _S + 2])),',
     'carray(_float_pointer(_load(data + c[ACCELERATION_OFFSET])), (1, c[b + 3 * _S + 3])),'):
        "the column count of the accelerometer's array bounds nothing the tick reads: numba checks no bounds",
    ('twin/engine/tick.py',
     'carray(_float_pointer(_load(data + part) if part >= 0 else c[b + 4 * _S]), (1, c[b + 4 * _S + 2])),',
     'carray(_float_pointer(_load(data + part) if part >= 1 else c[b + 4 * _S]), (1, c[b + 4 * _S + 2])),'):
        'the offset of qacc in mjData is either -1 (no second column: the zeros) or far above 1: >= 0 and >= 1 agree',
    ('twin/engine/tick.py',
     'carray(_float_pointer(_load(data + part) if part >= 0 else c[b + 4 * _S]), (1, c[b + 4 * _S + 2])),',
     'carray(_float_pointer(_load(data + part) if part >= 0 else c[b + 4 * _S]), (1, c[b + 5 * _S + 2])),'):
        'the column count of acceleration_part bounds nothing the tick reads: numba checks no bounds',
    ('twin/engine/tick.py',
     'carray(_float_pointer(_load(data + part) if part >= 0 else c[b + 4 * _S]), (1, c[b + 4 * _S + 2])),',
     'carray(_float_pointer(_load(data + part) if part >= 0 else c[b + 4 * _S]), (1, c[b + 4 * _S + 3])),'):
        'the column count of acceleration_part bounds nothing the tick reads: numba checks no bounds',
    ('twin/engine/tick.py',
     '_batch_context = global_table("twin_batch_context", 1)',
     '_batch_context = global_table("twin_batch_context", 2)'):
        "the batch's context is its first cell; a second one is never read",
    ('twin/engine/tick.py',
     'return 0.0',
     'return 1.0'):
        "MuJoCo's stage timers subtract two readings of the clock: a clock that reads 1 gives the same zero "
        'durations, and nothing reads them',
}


KINDS = ("arithmetic", "comparison", "constant", "sign", "return")

_ARITHMETIC = {ast.Add: (ast.Sub, "+", "-"), ast.Sub: (ast.Add, "-", "+"), ast.Mult: (ast.Div, "*", "/"),
               ast.Div: (ast.Mult, "/", "*"), ast.Pow: (ast.Mult, "**", "*"), ast.FloorDiv: (ast.Div, "//", "/"),
               ast.Mod: (ast.Mult, "%", "*")}
_COMPARISON = {ast.Lt: ("<", "<="), ast.LtE: ("<=", "<"), ast.Gt: (">", ">="), ast.GtE: (">=", ">"),
               ast.Eq: ("==", "!="), ast.NotEq: ("!=", "=="), ast.Is: ("is", "is not"), ast.IsNot: ("is not", "is"),
               ast.In: ("in", "not in"), ast.NotIn: ("not in", "in")}
_SKIP_LINE = "pragma: no mutate"


@dataclasses.dataclass(frozen=True)
class Mutant:
    """One change of the module's source: bytes [start, end) replaced by ``replacement``."""

    number: int
    kind: str
    line: int
    start: int
    end: int
    replacement: bytes
    original_line: str
    mutated_line: str

    def apply(self, source: bytes) -> bytes:
        return source[:self.start] + self.replacement + source[self.end:]

    def describe(self) -> str:
        return f"#{self.number} line {self.line} [{self.kind}]: {self.original_line}  ->  {self.mutated_line}"


def _skipped_nodes(tree: ast.AST) -> set[int]:
    """The ids of the nodes left alone: decorators, annotations, f-strings, docstrings and all below them."""
    roots = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            roots += node.decorator_list
            if not isinstance(node, ast.ClassDef):
                roots += [node.returns] if node.returns else []
                arguments = node.args
                for argument in arguments.posonlyargs + arguments.args + arguments.kwonlyargs + [
                        arguments.vararg, arguments.kwarg]:
                    if argument is not None and argument.annotation is not None:
                        roots.append(argument.annotation)
        elif isinstance(node, ast.AnnAssign):
            roots.append(node.annotation)
        elif isinstance(node, ast.JoinedStr):
            roots.append(node)
    return {id(below) for root in roots for below in ast.walk(root)}


class _Source:
    """The module's bytes with the byte offset of each line (ast's col_offset counts UTF-8 bytes)."""

    def __init__(self, source: bytes):
        self.bytes = source
        self.line_starts = [0]
        for index, byte in enumerate(source):
            if byte == 0x0A:
                self.line_starts.append(index + 1)

    def offset(self, line: int, column: int) -> int:
        return self.line_starts[line - 1] + column

    def line_text(self, line: int, text: bytes | None = None) -> str:
        text = self.bytes if text is None else text
        start = self.line_starts[line - 1]
        end = text.find(b"\n", start)
        return text[start:end if end >= 0 else len(text)].decode().strip()

    def find_operator(self, after: ast.AST, before: ast.AST, symbol: str) -> tuple[int, int] | None:
        """The byte span of ``symbol`` between the end of node ``after`` and the start of node ``before`` (outside
        a comment)."""
        low = self.offset(after.end_lineno, after.end_col_offset)
        high = self.offset(before.lineno, before.col_offset)
        gap = re.sub(rb"#[^\n]*", lambda m: b" " * len(m.group()), self.bytes[low:high])
        if symbol[0].isalpha():  # is, is not, in, not in
            pattern = rb"\b" + rb"\s+".join(re.escape(w.encode()) for w in symbol.split()) + rb"\b"
        else:  # not part of a longer operator (* of **, < of <=)
            pattern = rb"(?<![*/<>=!])" + re.escape(symbol.encode()) + rb"(?![*/<>=])"
        match = re.search(pattern, gap)
        return None if match is None else (low + match.start(), low + match.end())


def _constant_replacement(value) -> str | None:
    if isinstance(value, bool):
        return repr(not value)
    if isinstance(value, int):
        return repr(value + 1)
    if isinstance(value, float):
        return "1.0" if value == 0.0 else repr(value * 1.1)
    return None


def generate_mutants(source: bytes) -> list[Mutant]:
    """Returns every mutant of a module's source (the ``KINDS``), in the order of the source."""
    text = _Source(source)
    tree = ast.parse(source)
    skipped = _skipped_nodes(tree)
    skip_lines = {n + 1 for n, line in enumerate(source.decode().splitlines()) if _SKIP_LINE in line}
    docstrings = {id(node.body[0].value) for node in ast.walk(tree)
                  if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
                  and node.body and isinstance(node.body[0], ast.Expr) and isinstance(node.body[0].value, ast.Constant)}
    found = []  # (start, end, replacement, kind, line)

    def operator_site(kind, left, right, symbol, new_symbol, line):
        span = text.find_operator(left, right, symbol)
        if span is not None:
            found.append((span[0], span[1], new_symbol.encode(), kind, line))

    for node in ast.walk(tree):
        if id(node) in skipped or id(node) in docstrings or getattr(node, "lineno", None) in skip_lines:
            continue
        if isinstance(node, ast.BinOp) and type(node.op) in _ARITHMETIC:
            _, symbol, new = _ARITHMETIC[type(node.op)]
            operator_site("arithmetic", node.left, node.right, symbol, new, node.lineno)
        elif isinstance(node, ast.AugAssign) and type(node.op) in _ARITHMETIC:
            _, symbol, new = _ARITHMETIC[type(node.op)]
            operator_site("arithmetic", node.target, node.value, symbol + "=", new + "=", node.lineno)
        elif isinstance(node, ast.Compare):
            left = node.left
            for op, right in zip(node.ops, node.comparators):
                symbol, new = _COMPARISON[type(op)]
                operator_site("comparison", left, right, symbol, new, node.lineno)
                left = right
        elif isinstance(node, ast.Constant):
            new = _constant_replacement(node.value)
            if new is not None:
                found.append((text.offset(node.lineno, node.col_offset), text.offset(node.end_lineno,
                              node.end_col_offset), new.encode(), "constant", node.lineno))
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            found.append((text.offset(node.lineno, node.col_offset), text.offset(node.operand.lineno,
                          node.operand.col_offset), b"", "sign", node.lineno))
        elif isinstance(node, ast.Return) and node.value is not None and not (
                isinstance(node.value, ast.Constant) and node.value.value is None):
            found.append((text.offset(node.value.lineno, node.value.col_offset), text.offset(
                node.value.end_lineno, node.value.end_col_offset), b"None", "return", node.lineno))
    mutants = []
    for number, (start, end, replacement, kind, _) in enumerate(sorted(found), start=1):
        line = bisect.bisect_right(text.line_starts, start)  # where the change is (a node may span lines)
        mutated = source[:start] + replacement + source[end:]
        mutants.append(Mutant(number, kind, line, start, end, replacement, text.line_text(line),
                              _Source(mutated).line_text(line)))
    return mutants


@dataclasses.dataclass
class Outcome:
    mutant: Mutant
    status: str  # killed, survived, timeout
    seconds: float
    equivalent: str | None = None


@dataclasses.dataclass
class Report:
    module: str
    tests: tuple[str, ...]
    jit: bool
    outcomes: list[Outcome]
    seconds: float

    def count(self, status: str) -> int:
        return sum(o.status == status for o in self.outcomes)

    @property
    def equivalent(self) -> list[Outcome]:
        return [o for o in self.outcomes if o.status == "survived" and o.equivalent]

    @property
    def survivors(self) -> list[Outcome]:
        return [o for o in self.outcomes if o.status == "survived" and not o.equivalent]

    @property
    def score(self) -> float:
        """Killed (timeouts included) over the non-equivalent mutants."""
        relevant = len(self.outcomes) - len(self.equivalent)
        return (self.count("killed") + self.count("timeout")) / relevant if relevant else 1.0

    def summary(self) -> str:
        return (f"{self.module}: {len(self.outcomes)} mutants, {self.count('killed')} killed, "
                f"{self.count('timeout')} timeout, {len(self.survivors)} survived, {len(self.equivalent)} equivalent; "
                f"score {100 * self.score:.1f} % in {self.seconds:.0f} s "
                f"({'compiled kernels' if self.jit else 'NUMBA_DISABLE_JIT=1'}; tests: {' '.join(self.tests)})")


def _copy_tree(root: Path, destination: Path) -> None:
    shutil.copytree(root, destination, symlinks=True, ignore=shutil.ignore_patterns(
        ".git", "__pycache__", ".pytest_cache", ".hypothesis", "*.egg-info", ".numba-cache"))


def _environment(copy: Path, jit: bool) -> dict:
    # pytest's plugins are not loaded by their entry points (a second or two per run of what the core modules'
    # tests do not use: playwright, xdist...); --plugin names those a test needs.
    environment = dict(os.environ, PYTHONPATH=str(copy), MUJOCO_GL="disable", NUMBA_CACHE_DIR=str(copy / ".numba-cache"),
                       PYTEST_DISABLE_PLUGIN_AUTOLOAD="1")
    environment.pop("NUMBA_DISABLE_JIT", None)
    if not jit:
        environment["NUMBA_DISABLE_JIT"] = "1"
    return environment


def _run_tests(copy: Path, tests, jit: bool, timeout: float | None, plugins=()) -> tuple[str, float]:
    """Runs the tests in ``copy`` (with the pytest ``plugins`` named); returns (killed | survived | timeout, seconds).
    Kills the whole process group of pytest on a timeout or an interruption."""
    command = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "--no-header", "-o", "addopts=",
               *(f"-p{plugin}" for plugin in plugins), *tests]
    started = time.monotonic()
    process = subprocess.Popen(command, cwd=copy, env=_environment(copy, jit), stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        code = process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
        return "timeout", time.monotonic() - started
    except BaseException:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
        raise
    if code == 5:
        raise SystemExit(f"error: no tests collected from {' '.join(tests)}")
    return ("survived" if code == 0 else "killed"), time.monotonic() - started


def _caller_stems(root: Path, module: str, packages=("controllers", "twin")) -> set[tuple[str, str]]:
    """The (folder name, file stem) of each source file under ``root``'s ``packages`` that holds numba kernels and
    imports ``module`` (a path relative to ``root``), directly or through another such file: its compiled kernels
    may call the module's, and numba's disk cache, which checks only a kernel's own source file, would load them
    compiled against the unmutated module."""
    names = {module[:-3].replace("/", ".")}
    sources = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            text = path.read_bytes()
            if b"numba" in text and path != root / module:
                imported = set()
                for node in ast.walk(ast.parse(text)):
                    if isinstance(node, ast.Import):
                        imported.update(alias.name for alias in node.names)
                    elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                        imported.add(node.module)
                        imported.update(f"{node.module}.{alias.name}" for alias in node.names)
                sources[path] = imported
    callers: set[Path] = set()
    grown = True
    while grown:
        grown = False
        for path, imported in sources.items():
            if path not in callers and imported & names:
                callers.add(path)
                names.add(path.relative_to(root).with_suffix("").as_posix().replace("/", "."))
                grown = True
    return {(path.parent.name, path.stem) for path in callers}


def _forget_callers(cache: Path, stems: set[tuple[str, str]]) -> None:
    """Removes the callers' compiled kernels (index and data files) from the numba cache ``cache``: they compile
    again, against the mutant, in the next run (numba names a cache folder after the source's folder and a file
    after the source's stem: ``engine_<hash>/compiled._tick-99.py311.nbi``)."""
    if not cache.is_dir():
        return
    for folder in cache.iterdir():
        for parent, stem in stems:
            if folder.is_dir() and folder.name.startswith(parent + "_"):
                for entry in folder.glob(f"{stem}.*"):
                    entry.unlink(missing_ok=True)


def _module_origin(copy: Path, module: str, jit: bool) -> str:
    name = module[:-3].replace("/", ".")
    result = subprocess.run([sys.executable, "-c", f"import importlib.util; print(importlib.util.find_spec({name!r}).origin)"],
                            cwd=copy, env=_environment(copy, jit), capture_output=True, text=True, check=True)
    return result.stdout.strip()


def run(module: str, tests=None, *, root: Path = ROOT, jobs: int = 1, timeout: float | None = None, jit: str = "auto",
        kinds=KINDS, numbers=None, plugins=(), progress=None, callers: str = "recompile") -> Report:
    """Mutates ``module`` (a path relative to ``root``) and runs ``tests`` (default: :data:`DEFAULT_TESTS`) on each
    mutant in copies of ``root`` (``jobs`` of them, in parallel); returns the :class:`Report`. ``timeout``: seconds
    per mutant (default: twice the unmutated run's plus 10 s); ``plugins``: the pytest plugins to load (none is
    autoloaded); ``numbers``: only the mutants of these numbers (as :func:`generate_mutants` numbers them).
    ``progress(outcome)`` is called after each mutant. ``callers``: 'recompile' (default) compiles again, for each
    mutant, the kernels of the files that import the module (:func:`_caller_stems`), so a kernel that calls a
    mutated one runs the mutant; 'keep' loads them from the copy's cache, compiled against the unmutated module
    (faster; a mutant seen only through them then survives)."""
    root = Path(root).resolve()
    tests = tuple(tests or DEFAULT_TESTS.get(module, ()))
    if not tests:
        raise SystemExit(f"error: no tests mapped to {module}; give them with --tests (mapped: {', '.join(DEFAULT_TESTS)})")
    source_path = root / module
    if not source_path.is_file():
        raise SystemExit(f"error: {module} is not a file under {root}")
    source = source_path.read_bytes()
    original_stat = source_path.stat()
    mutants = [m for m in generate_mutants(source) if m.kind in kinds and (not numbers or m.number in numbers)]
    started = time.monotonic()
    scratch = Path(tempfile.mkdtemp(prefix="mutate-"))
    try:
        copies = []
        for index in range(max(1, jobs)):
            copy = scratch / f"copy{index}"
            _copy_tree(root, copy)
            copies.append(copy)
        origin = _module_origin(copies[0], module, False)
        if Path(origin).resolve() != (copies[0] / module).resolve():
            raise SystemExit(f"error: {module} imports from {origin}, not from the copy: check PYTHONPATH and installs")
        use_jit = jit == "on"
        status, baseline = _run_tests(copies[0], tests, use_jit, None, plugins)
        if status != "survived" and jit == "auto":
            use_jit = True
            status, baseline = _run_tests(copies[0], tests, use_jit, None, plugins)
        if status != "survived":
            raise SystemExit(f"error: {' '.join(tests)} fail on the unmutated {module}; fix them first (pytest's "
                             "plugins are not autoloaded: name those the tests need with --plugin)")
        for copy in copies[1:]:  # each copy's own numba cache, compiled once before the mutants
            if use_jit:
                _run_tests(copy, tests, use_jit, None, plugins)
        stems = _caller_stems(root, module) if callers == "recompile" else set()
        if stems and use_jit:  # the unmutated run's time with the module's and its callers' kernels compiled again,
            # as for every mutant (the time of a survivor)
            own = (source_path.parent.name, source_path.stem)
            _forget_callers(copies[0] / ".numba-cache", stems | {own})
            status, baseline = _run_tests(copies[0], tests, use_jit, None, plugins)
        limit = timeout if timeout is not None else 2.0 * baseline + 10.0
        free = queue.Queue()
        for copy in copies:
            free.put(copy)

        def one(mutant: Mutant) -> Outcome:
            copy = free.get()
            target = copy / module
            try:
                target.write_bytes(mutant.apply(source))
                # A stamp of its own (whole seconds: a .pyc keeps the source's mtime in seconds, numba's index
                # its mtime and size), so no mutant's bytecode or compiled kernel is taken for another's.
                stamp = int(original_stat.st_mtime) + 10 + mutant.number
                os.utime(target, (stamp, stamp))
                if use_jit and stems:
                    _forget_callers(copy / ".numba-cache", stems)
                status, seconds = _run_tests(copy, tests, use_jit, limit, plugins)
            finally:
                target.write_bytes(source)
                os.utime(target, ns=(original_stat.st_atime_ns, original_stat.st_mtime_ns))
                free.put(copy)
            why = EQUIVALENT.get((module, mutant.original_line, mutant.mutated_line))
            outcome = Outcome(mutant, status, seconds, why)
            if progress is not None:
                progress(outcome)
            return outcome

        with concurrent.futures.ThreadPoolExecutor(max_workers=len(copies)) as pool:
            futures = [pool.submit(one, m) for m in mutants]
            try:
                outcomes = [f.result() for f in futures]
            except BaseException:
                for future in futures:
                    future.cancel()
                raise
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return Report(module, tests, use_jit, outcomes, time.monotonic() - started)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python tools/mutate.py", description=__doc__.split("\n")[0])
    parser.add_argument("module", help=f"the module's path in the repository (mapped: {', '.join(DEFAULT_TESTS)})")
    parser.add_argument("--tests", nargs="+", metavar="TEST",
                        help="the test files (or node ids) to run (default: the module's mapped ones)")
    parser.add_argument("-k", dest="select", metavar="EXPRESSION", help="only the tests pytest's -k EXPRESSION selects")
    parser.add_argument("--jobs", type=int, default=1, help="mutants run at once, each in its own copy (default 1)")
    parser.add_argument("--timeout", type=float, help="seconds per mutant (default: 2 x the unmutated run + 10 s)")
    parser.add_argument("--jit", choices=("auto", "on", "off"), default="auto",
                        help="compile the numba kernels: auto (default: only when the tests need it), on, off")
    parser.add_argument("--kinds", nargs="+", choices=KINDS, default=KINDS, help="the kinds of mutant (default: all)")
    parser.add_argument("--plugin", action="append", default=[], metavar="NAME",
                        help="a pytest plugin the tests need (none is autoloaded; repeat for more)")
    parser.add_argument("--mutants", nargs="+", type=int, metavar="N", help="only the mutants of these numbers (--list)")
    parser.add_argument("--every", type=int, default=1, metavar="K",
                        help="every K-th of the selected mutants only (the 1st, the (1 + K)th, ...): a sample that finds "
                             "survivors quickly")
    parser.add_argument("--callers", choices=("recompile", "keep"), default="recompile",
                        help="the compiled kernels of the files that import the module: compiled again for each mutant "
                             "(recompile, default: they run the mutant) or kept from the unmutated run (keep: faster, "
                             "a mutant seen only through them survives)")
    parser.add_argument("--list", action="store_true", help="list the mutants and stop (nothing runs)")
    parser.add_argument("--list-survivors", action="store_true", help="print each surviving mutant")
    parser.add_argument("--progress", action="store_true", help="print each mutant's outcome as it ends")
    return parser


def main(argv=None) -> int:
    arguments = build_parser().parse_args(argv)
    if arguments.jobs < 1:
        print(f"error: --jobs = {arguments.jobs} is out of range; allowed: an integer >= 1", file=sys.stderr)
        return 2
    if arguments.every < 1:
        print(f"error: --every = {arguments.every} is out of range; allowed: an integer >= 1", file=sys.stderr)
        return 2
    if arguments.timeout is not None and not arguments.timeout > 0:
        print(f"error: --timeout = {arguments.timeout} is out of range; allowed: > 0 s", file=sys.stderr)
        return 2
    path = ROOT / arguments.module
    if not path.is_file():
        print(f"error: {arguments.module} is not a file under {ROOT}", file=sys.stderr)
        return 2
    if not arguments.list and not arguments.tests and arguments.module not in DEFAULT_TESTS:
        print(f"error: no tests mapped to {arguments.module}; give them with --tests (mapped: "
              f"{', '.join(DEFAULT_TESTS)})", file=sys.stderr)
        return 2
    # the mutants of the kinds asked (and the --mutants numbers), then every K-th of them
    selected = [m for m in generate_mutants(path.read_bytes()) if m.kind in arguments.kinds
                and (not arguments.mutants or m.number in arguments.mutants)][::arguments.every]
    if not selected:
        print(f"error: no mutant of {arguments.module} is selected (--mutants, --kinds)", file=sys.stderr)
        return 2
    if arguments.list:
        for mutant in selected:
            print(mutant.describe())
        return 0
    progress = (lambda o: print(f"{o.status:8s} {o.seconds:5.1f} s  {o.mutant.describe()}", flush=True)
                ) if arguments.progress else None
    tests = arguments.tests and [*arguments.tests, *(("-k", arguments.select) if arguments.select else ())]
    if arguments.select and not tests:
        tests = [*DEFAULT_TESTS.get(arguments.module, ()), "-k", arguments.select]
    report = run(arguments.module, tests, jobs=arguments.jobs, timeout=arguments.timeout, jit=arguments.jit,
                 kinds=tuple(arguments.kinds), numbers=[m.number for m in selected], plugins=tuple(arguments.plugin),
                 progress=progress, callers=arguments.callers)
    if arguments.list_survivors:
        for outcome in report.survivors:
            print("survived:", outcome.mutant.describe())
        for outcome in report.equivalent:
            print("equivalent:", outcome.mutant.describe(), "--", outcome.equivalent)
    print(report.summary())
    return 0


if __name__ == "__main__":
    # A kill (SIGTERM) ends the run as Ctrl-C does: its finally removes the copies and ends the tests' processes.
    signal.signal(signal.SIGTERM, lambda number, frame: sys.exit(143))
    try:
        sys.exit(main())
    except KeyboardInterrupt:  # the copies are removed by run's finally; the working tree was never written
        sys.exit(130)
