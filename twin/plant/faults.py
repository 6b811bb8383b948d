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
| lvdt_offset | the LVDT's zero (a shifted mounting, a conditioner's offset or thermal drift) | the stroke reads ``offset_m`` [m] plus ``drift_m_per_s`` [m/s] times the time since start_s more (then saturated at the LVDT's range): the law's stiffness force k x_d is biased by k times it, and a zero-crossing frequency estimate sees the crossings shifted |
| sensor_gain | a sensor's calibration (conditioner gain, a wrong sensitivity) | the reading of ``sensor`` (lvdt, load_cell, laser, accelerometer) is multiplied by ``gain`` (then saturated at its range) |
| broken_spring | one of the four springs (a fatigue fracture) | the springs' stiffness is k2 times 1 - ``fraction`` (default 0.25: one of four; the TMD's frequency then sqrt(0.75) = 0.87 times its own, -13 %): the lost spring's force fraction k2 x_d is taken away between the deck and the mass at every physics step (the load cell, which measures the damper, does not see it) |
| yield_force_drift | the MR fluid's yield stress (temperature, ageing, sedimentation of the particles: 20-30 % over a damper's life) | the damper's yield force (its field-free part and its field-dependent part, ``twin.plant.mr_damper``) is multiplied by a factor going linearly from 1 at start_s to ``factor`` at start_s + ``ramp_s`` (default 0 s: a step) and held; the inverse model of the force tracking is not: it keeps the identified damper's |

The sensor faults act on the readings after the sensors' noise and saturation and before the stroke
velocity estimator (``twin.plant.sensors``), so the estimated xdot_d follows the faulty LVDT as on the
hardware. Precedence where several act on one reading at a time: the errors (noise_burst, lvdt_offset,
sensor_gain) first, in the list's order, then a fault that sets the reading (lvdt_dropout, lvdt_stuck,
load_cell_failure, power_loss) wins (a stuck reading holds the erroneous value of its last tick). Two faults
that set the same reading, or the driver's current, to different values at the same time (lvdt_dropout and
lvdt_stuck; the two load_cell_failure modes; driver_stuck_0A and driver_stuck_2A; power_loss and a driver
stuck at 2 A, a stuck LVDT or a stuck load cell), and two yield force drifts or two broken springs at the same time,
are refused
(:func:`parse_faults`, :func:`parse_permanent_faults`: one line naming both). The driver faults act on the command before the damper model's current driver, whose lag and
slew limit (200 A/s, ``twin.plant.mr_damper``) the coil current still follows (from 2 A to 0 A in 10 ms).
The yield force drift acts on the damper model's parameter row (:meth:`FaultSet.attach_damper`, and in
the compiled tick on the slot's row) at every tick, with the nominal values kept in its table row. The
controller crash wraps the controller (:class:`CrashedController`); a fail-safe supervisor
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

from twin.plant.mr_damper import PARAMETER_COLUMNS as DAMPER_COLUMNS
from twin.plant.mr_damper import MrDamperParameters
from twin.plant.mr_damper import parameter_row as damper_parameter_row
from twin.plant.parameters import ParameterError, require_finite
from twin.plant.sensors import SensorParameters

__all__ = ["FAULT_KINDS", "FAULT_KEYS", "Fault", "parse_faults", "FaultSet", "CrashedController", "fault_readings",
           "fault_command", "SENSOR_KINDS", "DRIVER_KINDS", "FRF_FAULT_KINDS", "parse_permanent_faults", "SENSORS",
           "refuse_contradictions", "sensor_ranges", "fault_spring_force", "MECHANICAL_KINDS"]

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
    "lvdt_offset": "the stroke reads offset_m + drift_m_per_s (t - start_s) more",
    "sensor_gain": "the reading of sensor is multiplied by gain",
    "yield_force_drift": "the damper's yield force times factor (reached over ramp_s)",
    "broken_spring": "the springs' k2 times 1 - fraction (0.25: one of four springs)",
}
_CODES = {kind: float(code) for code, kind in enumerate(FAULT_KINDS)}
(_DROPOUT, _STUCK, _NOISE, _LOAD_CELL, _DRIVER_0, _DRIVER_2, _CRASH, _POWER, _OFFSET, _GAIN,
 _YIELD, _SPRING) = range(len(FAULT_KINDS))
SENSOR_KINDS = ("lvdt_dropout", "lvdt_stuck", "noise_burst", "load_cell_failure", "power_loss", "lvdt_offset",
                "sensor_gain")
#: The kinds acting where the driver's command goes (the plant calls :meth:`FaultSet.command` for them).
DRIVER_KINDS = ("driver_stuck_0A", "driver_stuck_2A", "power_loss", "yield_force_drift")
#: The kinds acting on the device's mechanics at every physics step (the plant calls :meth:`FaultSet.spring_force`).
MECHANICAL_KINDS = ("broken_spring",)
#: The share of k2 a broken_spring fault takes away by default: one of the four springs (models/mr_stmd.xml).
BROKEN_SPRING_FRACTION = 0.25
_DAMPER_FY0, _DAMPER_SCALE = DAMPER_COLUMNS.index("field_free_yield_force"), DAMPER_COLUMNS.index("yield_scale")
#: The sensors of a sensor_gain fault, in the order of the readings (x1, x_d, f_act, shaker acceleration).
SENSORS = ("laser", "lvdt", "load_cell", "accelerometer")
#: The ranges [m, m, N, m/s^2] of the sensors' ranges' names in twin.plant.sensors.SensorParameters.
_RANGE_NAMES = ("deck_range", "stroke_range", "force_range", "acceleration_range")
#: The allowed ranges of the kinds' numbers: offset [m], drift [m/s], gain [-], yield factor [-], ramp [s].
OFFSET_LIMIT, DRIFT_LIMIT, GAIN_RANGE, YIELD_FACTOR_RANGE, RAMP_LIMIT = 0.025, 0.01, (0.1, 10.0), (0.5, 1.5), 1e5
#: The current [A] a driver stuck high delivers: the damper's maximum current (twin.plant.mr_damper, docs/model.md §1).
STUCK_HIGH_CURRENT = 2.0
LOAD_CELL_MODES = ("zero", "stuck")
#: The keys of a [[faults]] table: common, and the kinds' own.
FAULT_KEYS = {"kind": None, "start_s": None, "end_s": None, "noise_rms_m": "noise_burst", "mode": "load_cell_failure",
              "offset_m": "lvdt_offset", "drift_m_per_s": "lvdt_offset", "sensor": "sensor_gain",
              "gain": "sensor_gain", "factor": "yield_force_drift", "ramp_s": "yield_force_drift",
              "fraction": "broken_spring"}
#: One row per fault for the kernels: kind code, start [s], end [s], noise rms [m], load cell stuck (1) or zero (0),
#: offset [m], drift [m/s], gain or yield factor [-], the sensor's index in SENSORS, the sensor's range, the ramp
#: [s], the damper's nominal field-free yield force [N] and yield scale [N] (yield_force_drift).
TABLE_COLUMNS = ("kind", "start", "end", "noise_rms", "stuck", "offset", "drift", "factor", "sensor", "range", "ramp",
                 "nominal_yield_force", "nominal_yield_scale")
(_T_KIND, _T_START, _T_END, _T_NOISE, _T_STUCK, _T_OFFSET, _T_DRIFT, _T_FACTOR, _T_SENSOR, _T_RANGE, _T_RAMP,
 _T_FY0, _T_SCALE) = range(len(TABLE_COLUMNS))


@dataclass(frozen=True)
class Fault:
    """One fault (module docstring). start, end [s] (end = inf: to the end of the run); noise_rms [m]
    (noise_burst); mode 'zero' or 'stuck' (load_cell_failure); offset [m] and drift [m/s] (lvdt_offset); factor:
    the gain (sensor_gain), the yield force's factor (yield_force_drift) or the share of k2 lost (broken_spring); sensor, one of :data:`SENSORS`
    (sensor_gain); ramp [s] (yield_force_drift)."""

    kind: str
    start: float
    end: float = math.inf
    noise_rms: float = 0.0
    mode: str = "zero"
    offset: float = 0.0
    drift: float = 0.0
    factor: float = 1.0
    sensor: str = ""
    ramp: float = 0.0

    def active(self, time: float) -> bool:
        """True at the control ticks with start <= time < end."""
        return self.start <= time < self.end

    def sets(self) -> dict:
        """What the fault sets while active, by signal: {'stroke' | 'force' | 'deck' | 'acceleration' | 'current'
        | 'yield': a description of the value} (the errors that modify a reading set nothing)."""
        if self.kind == "lvdt_dropout":
            return {"stroke": "0 m"}
        if self.kind == "lvdt_stuck":
            return {"stroke": "its last reading"}
        if self.kind == "load_cell_failure":
            return {"force": "0 N" if self.mode == "zero" else "its last reading"}
        if self.kind == "driver_stuck_0A":
            return {"current": "0 A"}
        if self.kind == "driver_stuck_2A":
            return {"current": f"{STUCK_HIGH_CURRENT:g} A"}
        if self.kind == "power_loss":
            return {"stroke": "0 m", "force": "0 N", "deck": "0 m", "acceleration": "0 m/s^2", "current": "0 A"}
        if self.kind == "yield_force_drift":
            return {"yield": f"{self.factor:g} times the nominal"}
        if self.kind == "broken_spring":
            return {"springs": f"k2 less {self.factor:g} of it"}
        return {}


def refuse_contradictions(faults, labels) -> None:
    """Raises ParameterError (one line naming both) when two of ``faults`` are active at a common time and set
    one signal to different values, or both drift the yield force (module docstring: the precedence of the
    others); ``labels`` names each fault in the message."""
    for i, a in enumerate(faults):
        for j in range(i):
            b = faults[j]
            if not (a.start < b.end and b.start < a.end):
                continue
            for signal, value in a.sets().items():
                other = b.sets().get(signal)
                if other is not None and (other != value or signal in ("yield", "springs")):
                    when = f"from {max(a.start, b.start):g} s" + (
                        "" if math.isinf(min(a.end, b.end)) else f" to {min(a.end, b.end):g} s")
                    raise ParameterError(
                        f"{labels[i]} = {a.kind!r} contradicts {labels[j]} = {b.kind!r} {when}: the {signal} set to "
                        f"{value} and to {other} at once; allowed: faults that do not set one signal at the same time")


def parse_faults(tables, duration: float) -> tuple:
    """Returns the Faults of a scenario's ``[[faults]]`` list, validated against the run's ``duration`` [s];
    raises ParameterError (one line naming the value and the allowed kinds, keys or range; two contradictory
    faults: :func:`refuse_contradictions`)."""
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
        extra = {}
        if kind == "lvdt_offset":
            extra = {"offset": _signed(f"{key}.offset_m", table.get("offset_m", 0.0), "m", OFFSET_LIMIT),
                     "drift": _signed(f"{key}.drift_m_per_s", table.get("drift_m_per_s", 0.0), "m/s", DRIFT_LIMIT)}
            if extra["offset"] == 0.0 and extra["drift"] == 0.0:
                raise ParameterError(f"{key}: offset_m and drift_m_per_s are both 0 for kind = 'lvdt_offset'; "
                                     f"allowed: an offset or a drift other than 0")
        elif kind == "sensor_gain":
            sensor = table.get("sensor")
            if sensor not in SENSORS:
                raise ParameterError(f"{key}.sensor = {sensor!r} is unknown; allowed: {', '.join(SENSORS)}")
            if "gain" not in table:
                raise ParameterError(f"{key}.gain is missing for kind = 'sensor_gain'; allowed: a gain from "
                                     f"{GAIN_RANGE[0]:g} to {GAIN_RANGE[1]:g}")
            extra = {"sensor": sensor, "factor": _number(f"{key}.gain", table["gain"], "", *GAIN_RANGE)}
        elif kind == "yield_force_drift":
            if "factor" not in table:
                raise ParameterError(f"{key}.factor is missing for kind = 'yield_force_drift'; allowed: a factor from "
                                     f"{YIELD_FACTOR_RANGE[0]:g} to {YIELD_FACTOR_RANGE[1]:g}")
            extra = {"factor": _number(f"{key}.factor", table["factor"], "", *YIELD_FACTOR_RANGE),
                     "ramp": _time(f"{key}.ramp_s", table.get("ramp_s", 0.0))}
        elif kind == "broken_spring":
            extra = {"factor": _spring_fraction(f"{key}.fraction", table.get("fraction", BROKEN_SPRING_FRACTION))}
        faults.append(Fault(kind, start, end, noise_rms, mode, **extra))
    refuse_contradictions(faults, [f"faults[{i}]" for i in range(len(faults))])
    return tuple(faults)


#: The kinds an FRF can carry, permanent from t = 0 of every dwell (``twin.engine.jobs.FrfJob.faults``): in a
#: stepped sine a start time has no meaning. Left out: controller_crash (a crash from t = 0 holds the initial
#: command, 0 A, for ever: the law never runs, which is driver_stuck_0A with a frozen command) and power_loss
#: (every sensor reads 0, the FRF's laser and accelerometer too: eq. (28) has no value).
FRF_FAULT_KINDS = tuple(kind for kind in FAULT_KINDS if kind not in ("controller_crash", "power_loss"))


def parse_permanent_faults(specs, key: str = "faults") -> tuple:
    """Returns the permanent Faults (start 0 s, no end) of an FRF's fault names: a kind of
    :data:`FRF_FAULT_KINDS`, ``noise_burst:RMS`` (the noise rms [m], required, > 0 and <= 1 m),
    ``load_cell_failure:MODE`` (zero, the default, or stuck), ``lvdt_offset:OFFSET`` [m],
    ``sensor_gain:SENSOR:GAIN``, ``yield_force_drift:FACTOR`` (a step from t = 0) or ``broken_spring[:FRACTION]``
    (the share of k2 lost, default 0.25). Raises ParameterError (one
    line naming the value and the allowed kinds or range; two contradictory faults: :func:`refuse_contradictions`).
    Held from t = 0, lvdt_stuck and load_cell_failure:stuck read the rest value 0 (no reading before the fault),
    as lvdt_dropout and load_cell_failure:zero do."""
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
                                 "(noise_burst:RMS in m, load_cell_failure:zero|stuck, lvdt_offset:OFFSET in m, "
                                 "sensor_gain:SENSOR:GAIN, yield_force_drift:FACTOR, broken_spring[:FRACTION])")
        fields = {}
        if kind == "noise_burst":
            fields["noise_rms"] = _option(key, spec, option, "noise rms", "m", 0.0, 1.0, "noise_burst:RMS with RMS in m, "
                                          "> 0 and <= 1 (e.g. noise_burst:1e-4)", strict=True)
        elif kind == "load_cell_failure":
            fields["mode"] = option or "zero"
            if fields["mode"] not in LOAD_CELL_MODES:
                raise ParameterError(f"{key} entry {spec!r}: mode = {fields['mode']!r} is unknown; allowed: "
                                     f"{', '.join(LOAD_CELL_MODES)}")
        elif kind == "lvdt_offset":
            fields["offset"] = _option(key, spec, option, "offset", "m", -OFFSET_LIMIT, OFFSET_LIMIT,
                                       f"lvdt_offset:OFFSET with OFFSET in m, not 0, |OFFSET| <= {OFFSET_LIMIT:g} "
                                       "(e.g. lvdt_offset:2e-3)")
            if fields["offset"] == 0.0:
                raise ParameterError(f"{key} entry {spec!r}: offset = 0 m is out of range; allowed: an offset other "
                                     "than 0")
        elif kind == "sensor_gain":
            sensor, _, gain = option.partition(":")
            if sensor not in SENSORS:
                raise ParameterError(f"{key} entry {spec!r}: sensor = {sensor!r} is unknown; allowed: "
                                     f"{', '.join(SENSORS)} (sensor_gain:SENSOR:GAIN, e.g. sensor_gain:lvdt:1.1)")
            fields["sensor"] = sensor
            fields["factor"] = _option(key, spec, gain, "gain", "", *GAIN_RANGE,
                                       f"sensor_gain:SENSOR:GAIN with GAIN from {GAIN_RANGE[0]:g} to "
                                       f"{GAIN_RANGE[1]:g} (e.g. sensor_gain:lvdt:1.1)")
        elif kind == "yield_force_drift":
            fields["factor"] = _option(key, spec, option, "factor", "", *YIELD_FACTOR_RANGE,
                                       f"yield_force_drift:FACTOR from {YIELD_FACTOR_RANGE[0]:g} to "
                                       f"{YIELD_FACTOR_RANGE[1]:g} (e.g. yield_force_drift:0.75)")
        elif kind == "broken_spring":
            fields["factor"] = BROKEN_SPRING_FRACTION if not option else _option(
                key, spec, option, "fraction", "", 0.0, 0.95, "broken_spring:FRACTION with FRACTION > 0 and <= 0.95, "
                "the share of k2 lost (e.g. broken_spring:0.25, one of four springs)", strict=True)
        elif option:
            raise ParameterError(f"{key} entry {spec!r} takes no option; allowed: {kind}")
        faults.append(Fault(kind, 0.0, math.inf, **fields))
    refuse_contradictions(faults, [f"{key} entry {spec!r}" for spec in specs])
    return tuple(faults)


def _option(key, spec, text, what, unit, minimum, maximum, allowed, strict=False) -> float:
    """The number of a fault name's option, in [minimum, maximum] (> minimum if ``strict``); else one line."""
    try:
        value = float(text)
    except ValueError:
        raise ParameterError(f"{key} entry {spec!r} has no {what}; allowed: {allowed}") from None
    if not (math.isfinite(value) and (minimum < value if strict else minimum <= value) and value <= maximum):
        raise ParameterError(f"{key} entry {spec!r}: {what} = {value:g}{' ' + unit if unit else ''} is out of "
                             f"range; allowed: {allowed}")
    return value


def _spring_fraction(key, value) -> float:
    """The share of k2 a broken spring takes away, > 0 and <= 0.95 (a TMD left without springs is no TMD)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{key} = {value!r} has the wrong type ({type(value).__name__}); allowed: a number > 0 "
                             "and <= 0.95")
    return require_finite(key, value, "", minimum=0.0, maximum=0.95)


def _signed(key, value, unit, limit):
    """A signed number [unit] with |value| <= limit; else one line."""
    return _number(key, value, unit, -limit, limit)


def _number(key, value, unit, minimum, maximum):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{key} = {value!r} has the wrong type ({type(value).__name__}); allowed: a number"
                             + (f" [{unit}]" if unit else ""))
    return require_finite(key, value, unit, minimum=minimum, maximum=maximum)


def _time(key, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{key} = {value!r} has the wrong type ({type(value).__name__}); allowed: a time [s]")
    return require_finite(key, value, "s", minimum=0, maximum=1e5, strict_minimum=False)


def sensor_ranges(sensors: SensorParameters) -> tuple:
    """The sensors' ranges in the order of :data:`SENSORS` [m, m, N, m/s^2]."""
    return tuple(float(getattr(sensors, name)) for name in _RANGE_NAMES)


def fault_table(faults, ranges=None, nominal_yield=(0.0, 0.0)) -> np.ndarray:
    """Returns the faults as rows of :data:`TABLE_COLUMNS` for the kernels: ``ranges`` the sensors' ranges in the
    order of :data:`SENSORS` (None: twin.plant.sensors.SensorParameters' defaults), ``nominal_yield`` the damper's
    field-free yield force and yield scale [N] (its parameter row's, twin.plant.mr_damper)."""
    if ranges is None:
        ranges = sensor_ranges(SensorParameters())
    rows = []
    for f in faults:
        sensor = SENSORS.index(f.sensor) if f.sensor else SENSORS.index("lvdt")
        rows.append([_CODES[f.kind], f.start, f.end, f.noise_rms, 1.0 if f.mode == "stuck" else 0.0, f.offset, f.drift,
                     f.factor, sensor, ranges[sensor], f.ramp, *nominal_yield])
    return np.array(rows, dtype=float).reshape(-1, len(TABLE_COLUMNS))


@njit(cache=True, nogil=True)
def _clip(value, limit):  # pragma: no cover - compiled
    return limit if value > limit else -limit if value < -limit else value


@njit(cache=True, nogil=True)
def fault_readings(table, held, time, noise, stroke_range, deck_displacement, stroke, damper_force,
                   shaker_acceleration):  # pragma: no cover - compiled
    """Returns the sensors' readings (x1, x_d, f_act, shaker acceleration) at ``time`` [s] with the sensor
    faults of ``table``: first the errors (noise burst, offset, gain) in its order, then the faults that set a
    reading (module docstring: precedence); ``held[j]`` keeps fault j's last reading before it (the stuck
    value), ``noise[j]`` is this tick's standard normal draw for fault j (noise_burst)."""
    x1, xd, f, acc = deck_displacement, stroke, damper_force, shaker_acceleration
    for j in range(table.shape[0]):
        kind = int(table[j, _T_KIND])
        if not table[j, _T_START] <= time < table[j, _T_END]:
            continue
        if kind == _NOISE:
            xd = _clip(xd + table[j, _T_NOISE] * noise[j], stroke_range)
        elif kind == _OFFSET:
            xd = _clip(xd + table[j, _T_OFFSET] + table[j, _T_DRIFT] * (time - table[j, _T_START]), stroke_range)
        elif kind == _GAIN:
            sensor, gain, limit = int(table[j, _T_SENSOR]), table[j, _T_FACTOR], table[j, _T_RANGE]
            if sensor == 0:
                x1 = _clip(x1 * gain, limit)
            elif sensor == 1:
                xd = _clip(xd * gain, limit)
            elif sensor == 2:
                f = _clip(f * gain, limit)
            else:
                acc = _clip(acc * gain, limit)
    for j in range(table.shape[0]):
        kind = int(table[j, _T_KIND])
        active = table[j, _T_START] <= time < table[j, _T_END]
        if kind == _DROPOUT:
            if active:
                xd = 0.0
        elif kind == _STUCK:
            if active:
                xd = held[j]
            else:
                held[j] = xd
        elif kind == _LOAD_CELL:
            if active:
                f = held[j] if table[j, _T_STUCK] != 0.0 else 0.0
            else:
                held[j] = f
        elif kind == _POWER:
            if active:
                x1, xd, f, acc = 0.0, 0.0, 0.0, 0.0
    return x1, xd, f, acc


@njit(cache=True, nogil=True)
def fault_command(table, time, command, damper_row):  # pragma: no cover - compiled
    """Returns the current [A] the driver is commanded at ``time`` [s]: ``command`` with the driver faults
    and the power loss of ``table`` applied in its order; sets the yield force of the damper's parameter row
    ``damper_row`` (twin.plant.mr_damper) for a yield force drift (the nominal one outside it)."""
    out = command
    for j in range(table.shape[0]):
        kind = int(table[j, _T_KIND])
        active = table[j, _T_START] <= time < table[j, _T_END]
        if kind == _YIELD:
            factor = 1.0
            if active:
                ramp = table[j, _T_RAMP]
                progress = 1.0 if ramp <= 0.0 else min(1.0, (time - table[j, _T_START]) / ramp)
                factor = 1.0 + (table[j, _T_FACTOR] - 1.0) * progress
            damper_row[_DAMPER_FY0] = table[j, _T_FY0] * factor
            damper_row[_DAMPER_SCALE] = table[j, _T_SCALE] * factor
        elif active:
            if kind == _DRIVER_0 or kind == _POWER:
                out = 0.0
            elif kind == _DRIVER_2:
                out = STUCK_HIGH_CURRENT
    return out


@njit(cache=True, nogil=True)
def fault_spring_force(table, time, stroke, spring_stiffness):  # pragma: no cover - compiled
    """Returns the force [N] (+f on the deck, -f on the mass, as the damper's) that takes away the springs lost to
    the broken_spring faults of ``table`` active at ``time`` [s]: -fraction k2 x_d (the springs' own force on the
    mass is -k2 x_d), so that the mass feels (1 - fraction) k2; 0 where none is active."""
    lost = 0.0
    for j in range(table.shape[0]):
        if int(table[j, _T_KIND]) == _SPRING and table[j, _T_START] <= time < table[j, _T_END]:
            lost += table[j, _T_FACTOR]
    return -lost * spring_stiffness * stroke


class FaultSet:
    """The faults of one run, with their state (stuck values, the noise stream).

    Args:
      faults: :class:`Fault` objects.
      seed: seed of the noise bursts' generator (its own stream: the sensors' noise is unchanged).
      stroke_range: the LVDT's range [m] (a noisy or offset reading saturates there).
      sensors: the sensors' SensorParameters (the ranges where a sensor_gain saturates; None: the defaults,
        with ``stroke_range``).
      damper: the MR damper's MrDamperParameters (the nominal yield force of a yield_force_drift; None: the
        defaults).

    The sensors call :meth:`readings` (``twin.plant.sensors.SensorSuite``), the plant :meth:`command`
    (``twin.engine.simulation.TwinPlant``); :meth:`crash` wraps a controller when there is a crash; a yield
    force drift acts on the damper given to :meth:`attach_damper`.
    """

    _BLOCK = 4096

    def __init__(self, faults, *, seed: int = 0, stroke_range: float = 0.025, sensors=None, damper=None):
        self.faults = tuple(faults)
        ranges = list(sensor_ranges(sensors if sensors is not None else SensorParameters()))
        ranges[SENSORS.index("lvdt")] = float(stroke_range)
        nominal = damper_parameter_row(damper if damper is not None else MrDamperParameters(), 1e-3)
        self.table = fault_table(self.faults, ranges, (nominal[_DAMPER_FY0], nominal[_DAMPER_SCALE]))
        self.seed = seed
        self.stroke_range = float(stroke_range)
        self.held = np.zeros(len(self.faults))
        self.has_sensor_faults = any(f.kind in SENSOR_KINDS for f in self.faults)
        self.has_driver_faults = any(f.kind in DRIVER_KINDS for f in self.faults)
        self.has_mechanical_faults = any(f.kind in MECHANICAL_KINDS for f in self.faults)
        self.crashes = tuple(f for f in self.faults if f.kind == "controller_crash")
        self._bursts = any(f.kind == "noise_burst" for f in self.faults)
        self._drifts = any(f.kind == "yield_force_drift" for f in self.faults)
        self._damper_row = np.zeros(len(DAMPER_COLUMNS))
        self.reset()

    def attach_damper(self, damper) -> None:
        """The MR damper (twin.plant.mr_damper.MrDamper) whose parameter row a yield force drift sets."""
        self._damper_row = damper.row
        self._drifts = False  # attached: nothing left to refuse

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
        """Returns the current [A] the driver gets at ``time`` [s] for the controller's ``command`` (and sets the
        attached damper's yield force for a yield force drift)."""
        if self._drifts:
            raise RuntimeError("a yield_force_drift needs its damper: FaultSet.attach_damper")
        return fault_command(self.table, float(time), float(command), self._damper_row)

    def spring_force(self, time, stroke, spring_stiffness):
        """Returns the force [N] that takes away the broken springs at ``time`` [s] (:func:`fault_spring_force`)."""
        return fault_spring_force(self.table, float(time), float(stroke), float(spring_stiffness))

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
