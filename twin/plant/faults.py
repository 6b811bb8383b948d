"""Faults of the real-damper chain, injected at the control tick: sensors, controller, current driver.

A scenario lists its faults as ``[[faults]]`` tables (``twin.plant.scenarios``), each with a ``kind``, a
start ``start_s`` [s] and, optionally, an end ``end_s`` [s] (default: the end of the run)::

    [[faults]]
    kind = "lvdt_stuck"
    start_s = 15.0

A fault is active at the control ticks with start_s <= t < end_s. The kinds (:data:`FAULT_KINDS`):

| kind | what fails | what the chain sees / does while active |
|---|---|---|
| lvdt_dropout | the LVDT's signal is lost | the stroke reads 0 m (exactly) |
| lvdt_stuck | the LVDT's reading freezes | the stroke reads its last reading before start_s |
| noise_burst | interference on the LVDT cable | Gaussian white noise of rms ``noise_rms_m`` [m] (required) is added to the stroke reading (then saturated at the LVDT's range) |
| load_cell_failure | the load cell | the force reads 0 N (``mode = "zero"``, default) or its last reading before start_s (``mode = "stuck"``) |
| driver_stuck_0A | the current driver's output | the driver is commanded 0 A whatever the controller asks: the damper gives its residual force only |
| driver_stuck_2A | the current driver's output | the driver is commanded 2 A (the damper's maximum current): the yield force is 40 N, the TMD nearly locks |
| controller_crash | the controller hangs | no new command: the last command before start_s is held (the controller's state freezes; at end_s it resumes where it stopped) |
| power_loss | the controller cabinet's supply | the driver is commanded 0 A and the sensors' conditioners read 0 (laser, LVDT, load cell, accelerometer) |

The sensor faults act on the readings after the sensors' noise and saturation and before the stroke
velocity estimator (``twin.plant.sensors``), so the estimated xdot_d follows the faulty LVDT as on the
hardware. The driver faults act on the command before the damper model's current driver, whose lag and
slew limit (200 A/s, ``twin.plant.mr_damper``) the coil current still follows (from 2 A to 0 A in 10 ms).
The controller crash wraps the controller (:class:`CrashedController`); a fail-safe supervisor
(``controllers.supervisor``) outside it still sees the held command. With no fault the chain is unchanged
(the plant does not call this module).

The readings and the command pass through the compiled :func:`fault_readings` and :func:`fault_command`,
one row of :data:`TABLE_COLUMNS` per fault, so a batch engine can call the same kernels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from twin.plant.parameters import ParameterError, require_finite

__all__ = ["FAULT_KINDS", "FAULT_KEYS", "Fault", "parse_faults", "FaultSet", "CrashedController", "fault_readings",
           "fault_command", "SENSOR_KINDS", "DRIVER_KINDS", "FRF_FAULT_KINDS", "parse_permanent_faults"]

#: The fault kinds and what each does (module docstring).
FAULT_KINDS = {
    "lvdt_dropout": "the stroke reads 0",
    "lvdt_stuck": "the stroke reads its last value",
    "noise_burst": "white noise of rms noise_rms_m added to the stroke",
    "load_cell_failure": "the force reads 0 (mode = 'zero') or its last value (mode = 'stuck')",
    "driver_stuck_0A": "the driver gives 0 A",
    "driver_stuck_2A": "the driver gives 2 A",
    "controller_crash": "the last command is held",
    "power_loss": "0 A and every sensor reads 0",
}
_CODES = {kind: float(code) for code, kind in enumerate(FAULT_KINDS)}
(_DROPOUT, _STUCK, _NOISE, _LOAD_CELL, _DRIVER_0, _DRIVER_2, _CRASH, _POWER) = range(len(FAULT_KINDS))
SENSOR_KINDS = ("lvdt_dropout", "lvdt_stuck", "noise_burst", "load_cell_failure", "power_loss")
DRIVER_KINDS = ("driver_stuck_0A", "driver_stuck_2A", "power_loss")
#: The current [A] a driver stuck high delivers: the damper's maximum current (twin.plant.mr_damper, SPEC §1).
STUCK_HIGH_CURRENT = 2.0
LOAD_CELL_MODES = ("zero", "stuck")
#: The keys of a [[faults]] table: common, and the kinds' own.
FAULT_KEYS = {"kind": None, "start_s": None, "end_s": None, "noise_rms_m": "noise_burst", "mode": "load_cell_failure"}
#: One row per fault for the kernels: kind code, start [s], end [s], noise rms [m], load cell stuck (1) or zero (0).
TABLE_COLUMNS = ("kind", "start", "end", "noise_rms", "stuck")


@dataclass(frozen=True)
class Fault:
    """One fault (module docstring). start, end [s] (end = inf: to the end of the run); noise_rms [m]
    (noise_burst); mode 'zero' or 'stuck' (load_cell_failure)."""

    kind: str
    start: float
    end: float = math.inf
    noise_rms: float = 0.0
    mode: str = "zero"

    def active(self, time: float) -> bool:
        """True at the control ticks with start <= time < end."""
        return self.start <= time < self.end


def parse_faults(tables, duration: float) -> tuple:
    """Returns the Faults of a scenario's ``[[faults]]`` list, validated against the run's ``duration`` [s];
    raises ParameterError (one line naming the value and the allowed kinds, keys or range)."""
    if not isinstance(tables, list):
        raise ParameterError(f"faults = {tables!r} has the wrong type; allowed: [[faults]] tables (a list of tables)")
    faults = []
    for i, table in enumerate(tables):
        key = f"faults[{i}]"
        if not isinstance(table, dict):
            raise ParameterError(f"{key} = {table!r} has the wrong type; allowed: a [[faults]] table")
        for name in table:
            if name not in FAULT_KEYS:
                raise ParameterError(f"{key}.{name} is an unknown key; allowed: {', '.join(FAULT_KEYS)}")
        kind = table.get("kind")
        if kind not in FAULT_KINDS:
            raise ParameterError(f"{key}.kind = {kind!r} is unknown; allowed: {', '.join(FAULT_KINDS)}")
        for name, owner in FAULT_KEYS.items():
            if owner is not None and name in table and owner != kind:
                raise ParameterError(f"{key}.{name} does not apply to kind = {kind!r}; allowed: kind = {owner!r}")
        if "start_s" not in table:
            raise ParameterError(f"{key}.start_s is missing; allowed: a time from 0 to below duration_s = "
                                 f"{duration:g} s")
        start = _time(f"{key}.start_s", table["start_s"])
        if not start < duration:
            raise ParameterError(f"{key}.start_s = {start:g} s is out of range; allowed: 0 <= start_s < duration_s = "
                                 f"{duration:g} s")
        end = math.inf
        if "end_s" in table:
            end = _time(f"{key}.end_s", table["end_s"])
            if not start < end <= duration:
                raise ParameterError(f"{key}.end_s = {end:g} s is out of range; allowed: start_s = {start:g} s < end_s "
                                     f"<= duration_s = {duration:g} s")
        noise_rms = 0.0
        if kind == "noise_burst":
            if "noise_rms_m" not in table:
                raise ParameterError(f"{key}.noise_rms_m is missing for kind = 'noise_burst'; allowed: a noise rms "
                                     "> 0 m")
            noise_rms = _number(f"{key}.noise_rms_m", table["noise_rms_m"], "m", 0.0, 1.0)
        mode = table.get("mode", "zero")
        if mode not in LOAD_CELL_MODES:
            raise ParameterError(f"{key}.mode = {mode!r} is unknown; allowed: {', '.join(LOAD_CELL_MODES)}")
        faults.append(Fault(kind, start, end, noise_rms, mode))
    return tuple(faults)


#: The kinds an FRF can carry, permanent from t = 0 of every dwell (``twin.engine.jobs.FrfJob.faults``): in a
#: stepped sine a start time has no meaning. Left out: controller_crash (a crash from t = 0 holds the initial
#: command, 0 A, for ever: the law never runs, which is driver_stuck_0A with a frozen command) and power_loss
#: (every sensor reads 0, the FRF's laser and accelerometer too: eq. (28) has no value).
FRF_FAULT_KINDS = tuple(kind for kind in FAULT_KINDS if kind not in ("controller_crash", "power_loss"))


def parse_permanent_faults(specs, key: str = "faults") -> tuple:
    """Returns the permanent Faults (start 0 s, no end) of an FRF's fault names: a kind of
    :data:`FRF_FAULT_KINDS`, ``noise_burst:RMS`` (the noise rms [m], required, > 0 and <= 1 m) or
    ``load_cell_failure:MODE`` (zero, the default, or stuck). Raises ParameterError (one line naming the value
    and the allowed kinds or range). Held from t = 0, lvdt_stuck and load_cell_failure:stuck read the rest
    value 0 (no reading before the fault), as lvdt_dropout and load_cell_failure:zero do."""
    if isinstance(specs, str) or not isinstance(specs, (tuple, list)):
        raise ParameterError(f"{key} = {specs!r} has the wrong type; allowed: a list of fault kinds "
                             f"({', '.join(FRF_FAULT_KINDS)})")
    faults = []
    for spec in specs:
        if not isinstance(spec, str):
            raise ParameterError(f"{key} entry {spec!r} has the wrong type; allowed: a fault kind "
                                 f"({', '.join(FRF_FAULT_KINDS)})")
        kind, _, option = spec.partition(":")
        if kind not in FRF_FAULT_KINDS:
            why = (" is out of range in an FRF (every fault is permanent there: a crash from t = 0 never runs the "
                   "law, a power loss blanks the FRF's own laser and accelerometer)" if kind in FAULT_KINDS
                   else " is unknown")
            raise ParameterError(f"{key} kind {kind!r}{why}; allowed: {', '.join(FRF_FAULT_KINDS)} "
                                 "(noise_burst:RMS in m, load_cell_failure:zero|stuck)")
        noise_rms, mode = 0.0, "zero"
        if kind == "noise_burst":
            try:
                noise_rms = float(option)
            except ValueError:
                raise ParameterError(f"{key} entry {spec!r} has no noise rms; allowed: noise_burst:RMS with RMS in m, "
                                     "> 0 and <= 1 (e.g. noise_burst:1e-4)") from None
            if not (math.isfinite(noise_rms) and 0.0 < noise_rms <= 1.0):
                raise ParameterError(f"{key} entry {spec!r}: noise rms = {noise_rms:g} m is out of range; allowed: "
                                     "> 0 and <= 1 m")
        elif kind == "load_cell_failure":
            mode = option or "zero"
            if mode not in LOAD_CELL_MODES:
                raise ParameterError(f"{key} entry {spec!r}: mode = {mode!r} is unknown; allowed: "
                                     f"{', '.join(LOAD_CELL_MODES)}")
        elif option:
            raise ParameterError(f"{key} entry {spec!r} takes no option; allowed: {kind}")
        faults.append(Fault(kind, 0.0, math.inf, noise_rms, mode))
    return tuple(faults)


def _number(key, value, unit, minimum, maximum):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{key} = {value!r} has the wrong type ({type(value).__name__}); allowed: a number [{unit}]")
    return require_finite(key, value, unit, minimum=minimum, maximum=maximum)


def _time(key, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{key} = {value!r} has the wrong type ({type(value).__name__}); allowed: a time [s]")
    return require_finite(key, value, "s", minimum=0, maximum=1e5, strict_minimum=False)


def fault_table(faults) -> np.ndarray:
    """Returns the faults as rows of :data:`TABLE_COLUMNS` for the kernels."""
    return np.array([[_CODES[f.kind], f.start, f.end, f.noise_rms, 1.0 if f.mode == "stuck" else 0.0] for f in faults],
                    dtype=float).reshape(-1, len(TABLE_COLUMNS))


@njit(cache=True, nogil=True)
def fault_readings(table, held, time, noise, stroke_range, deck_displacement, stroke, damper_force,
                   shaker_acceleration):  # pragma: no cover - compiled
    """Returns the sensors' readings (x1, x_d, f_act, shaker acceleration) at ``time`` [s] with the sensor
    faults of ``table`` applied in its order; ``held[j]`` keeps fault j's last healthy reading (the stuck
    value), ``noise[j]`` is this tick's standard normal draw for fault j (noise_burst)."""
    x1, xd, f, acc = deck_displacement, stroke, damper_force, shaker_acceleration
    for j in range(table.shape[0]):
        kind = int(table[j, 0])
        active = table[j, 1] <= time < table[j, 2]
        if kind == _DROPOUT:
            if active:
                xd = 0.0
        elif kind == _STUCK:
            if active:
                xd = held[j]
            else:
                held[j] = xd
        elif kind == _NOISE:
            if active:
                xd += table[j, 3] * noise[j]
                xd = stroke_range if xd > stroke_range else -stroke_range if xd < -stroke_range else xd
        elif kind == _LOAD_CELL:
            if active:
                f = held[j] if table[j, 4] != 0.0 else 0.0
            else:
                held[j] = f
        elif kind == _POWER:
            if active:
                x1, xd, f, acc = 0.0, 0.0, 0.0, 0.0
    return x1, xd, f, acc


@njit(cache=True, nogil=True)
def fault_command(table, time, command):  # pragma: no cover - compiled
    """Returns the current [A] the driver is commanded at ``time`` [s]: ``command`` with the driver faults
    and the power loss of ``table`` applied in its order."""
    out = command
    for j in range(table.shape[0]):
        kind = int(table[j, 0])
        if table[j, 1] <= time < table[j, 2]:
            if kind == _DRIVER_0 or kind == _POWER:
                out = 0.0
            elif kind == _DRIVER_2:
                out = STUCK_HIGH_CURRENT
    return out


class FaultSet:
    """The faults of one run, with their state (stuck values, the noise stream).

    Args:
      faults: :class:`Fault` objects.
      seed: seed of the noise bursts' generator (its own stream: the sensors' noise is unchanged).
      stroke_range: the LVDT's range [m] (a noisy reading saturates there).

    The sensors call :meth:`readings` (``twin.plant.sensors.SensorSuite``), the plant :meth:`command`
    (``twin.engine.simulation.TwinPlant``); :meth:`crash` wraps a controller when there is a crash.
    """

    _BLOCK = 4096

    def __init__(self, faults, *, seed: int = 0, stroke_range: float = 0.025):
        self.faults = tuple(faults)
        self.table = fault_table(self.faults)
        self.seed = seed
        self.stroke_range = float(stroke_range)
        self.held = np.zeros(len(self.faults))
        self.has_sensor_faults = any(f.kind in SENSOR_KINDS for f in self.faults)
        self.has_driver_faults = any(f.kind in DRIVER_KINDS for f in self.faults)
        self.crashes = tuple(f for f in self.faults if f.kind == "controller_crash")
        self._bursts = any(f.kind == "noise_burst" for f in self.faults)
        self.reset()

    def reset(self) -> None:
        """Restarts the noise stream and forgets the stuck values."""
        self.held[:] = 0.0
        self._rng = np.random.default_rng(self.seed)
        self._noise = np.zeros((self._BLOCK, len(self.faults)))
        self._index = self._BLOCK if self._bursts else 0

    def readings(self, time, deck_displacement, stroke, damper_force, shaker_acceleration):
        """Returns (x1, x_d, f_act, shaker acceleration) as read with the sensor faults at ``time`` [s]."""
        if self._bursts:
            if self._index == self._BLOCK:
                self._noise = self._rng.standard_normal((self._BLOCK, len(self.faults)))
                self._index = 0
            noise = self._noise[self._index]
            self._index += 1
        else:
            noise = self._noise[0]
        return fault_readings(self.table, self.held, float(time), noise, self.stroke_range, float(deck_displacement),
                              float(stroke), float(damper_force), float(shaker_acceleration))

    def command(self, time, command):
        """Returns the current [A] the driver gets at ``time`` [s] for the controller's ``command``."""
        return fault_command(self.table, float(time), float(command))

    def crash(self, controller):
        """Returns the controller wrapped in :class:`CrashedController` when a fault is a controller crash."""
        return CrashedController(controller, self.crashes) if self.crashes else controller


class CrashedController:
    """A controller that hangs during its crash faults: no new command, the last one held (its state frozen).

    Args:
      controller: callable ``controller(measurements) -> command`` with ``reset()``.
      crashes: the controller_crash :class:`Fault` objects.
    """

    def __init__(self, controller, crashes):
        self.controller = controller
        self.crashes = tuple(crashes)
        self.command_kind = getattr(controller, "command_kind", "force")
        self.held_command = 0.0

    def reset(self) -> None:
        self.controller.reset()
        self.held_command = 0.0

    def __call__(self, measurements):
        t = measurements.time
        for crash in self.crashes:
            if crash.start <= t < crash.end:
                return self.held_command
        self.held_command = self.controller(measurements)
        return self.held_command

    def __getattr__(self, name):
        if name.startswith("_") or name in ("controller", "crashes"):
            raise AttributeError(name)
        return getattr(self.controller, name)
