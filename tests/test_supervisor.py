"""The fail-safe supervisor's criteria (controllers.supervisor) on synthetic measurements with known answers:
the LVDT beyond its range reported without a trip, a reading failed to its rail, the total sensor loss of a
power loss, the laser against the accelerometer, and the fallback's friction scheduled on the stroke's
amplitude from the LVDT or the laser (the Coulomb equivalent of eq. (4)); and the healthy real-damper FRFs of
every preset bridge, which it must never trip."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from controllers.measurements import Measurements
from controllers.supervisor import CAUSES, FALLBACK_SOURCES, REPORTED, FailSafeSupervisor
from controllers.force_tracking import BinghamModel
from twin.plant.law_names import C1, C2, C3
from twin.plant.parameters import BRIDGE_PRESETS, den_hartog_damping, default_tmd
from twin.plant.sensors import SensorParameters

H = 1e-3
TMD_PERIOD = 0.32


class _Law:
    """A current that varies at every tick (a live law)."""

    def reset(self):
        pass

    def __call__(self, m):
        return 0.3 + 0.01 * math.sin(m.time)


def _supervisor(**options):
    return FailSafeSupervisor(fallback_current=0.5, tmd_period=TMD_PERIOD, **options)


def _run(supervisor, ticks, readings, law=_Law()):
    """Feeds ``readings(k) -> dict of Measurements fields`` for ``ticks`` ticks; returns the currents."""
    m = Measurements()
    currents = np.empty(ticks)
    for k in range(ticks):
        m.time = k * H
        for name, value in readings(k).items():
            setattr(m, name, value)
        currents[k] = supervisor(m, law(m))
    return currents


def _healthy(rng, stroke_amplitude=15e-3, deck_amplitude=3e-3, f=3.0, stroke_range=0.025):
    """Noisy readings of a TMD at f [Hz]: the stroke clipped at the LVDT's range as the sensor does."""
    def readings(k):
        t, w = k * H, 2 * math.pi * f
        stroke = stroke_amplitude * math.sin(w * t - 1.2) + 10e-6 * rng.standard_normal()
        return {"deck_displacement": deck_amplitude * math.sin(w * t) + 5e-6 * rng.standard_normal(),
                "deck_velocity": deck_amplitude * w * math.cos(w * t),
                "stroke": min(max(stroke, -stroke_range), stroke_range),
                "stroke_velocity": stroke_amplitude * w * math.cos(w * t - 1.2),
                "damper_force": 10 * math.cos(w * t) + 0.25 * rng.standard_normal(),
                "shaker_acceleration": 2.0 * math.sin(w * t) + 0.01 * rng.standard_normal()}
    return readings


def test_a_stroke_beyond_the_lvdt_range_is_reported_and_trips_nothing():
    # 57 mm at 3.58 Hz (the lighter bridge's largest healthy stroke): clipped over 71 % of each cycle, 99 ms at a
    # time, against a rail window of one TMD period; the clipped kinks left out of the noise check.
    supervisor = _supervisor()
    readings = _healthy(np.random.default_rng(1), stroke_amplitude=57e-3, f=3.58)
    _run(supervisor, 5000, readings)
    assert supervisor.trips == 0 and supervisor.events == []
    assert supervisor.causes == (REPORTED,)
    clipped = sum(abs(readings(k)["stroke"]) >= 0.999 * 0.025 for k in range(5000))
    assert supervisor.stroke_rail_ticks == clipped
    assert abs(clipped / 5000 - (1 - 2 * math.asin(0.999 * 25 / 57) / math.pi)) < 0.02


def test_an_lvdt_failed_to_its_rail_trips_out_of_range_after_one_tmd_period():
    supervisor = _supervisor()
    healthy = _healthy(np.random.default_rng(2))

    def readings(k):
        r = healthy(k)
        if k >= 1000:
            r["stroke"] = 0.025
        return r

    currents = _run(supervisor, 2000, readings)
    (time, what, causes, source), = supervisor.events
    assert what == "fallback" and causes == ("out of range",)
    assert round(time / H) == 999 + supervisor.rail_ticks  # the rail held rail_ticks ticks from tick 1000
    assert supervisor.rail_ticks == round(TMD_PERIOD / H)
    assert np.all(currents[round(time / H):] == 0.5)  # no amplitude schedule given: the constant current


def test_a_total_sensor_loss_keeps_the_fallback_while_it_lasts():
    # A power loss: every reading exactly 0 (a deck at rest but for the sensors' missing noise) from tick 1000
    # to 4000: the fallback from within a quarter period, held through the loss, then the law after the
    # recovery window.
    supervisor = _supervisor()
    healthy = _healthy(np.random.default_rng(3))
    zero = dict.fromkeys(healthy(0), 0.0)
    currents = _run(supervisor, 6000, lambda k: zero if 1000 <= k < 4000 else healthy(k))
    (fell, what, causes, _), (back, law, _, _) = supervisor.events
    assert what == "fallback" and law == "law"
    assert 1000 <= round(fell / H) <= 999 + supervisor.stuck_ticks
    assert {"stroke stuck", "force stuck", "laser stuck"} <= set(supervisor.causes)
    # Back: the jump of the returning readings trips the noise check for about 0.1 s, then the recovery window.
    assert 4000 + supervisor.recovery_ticks <= round(back / H) <= 4000 + supervisor.recovery_ticks + 0.5 * TMD_PERIOD / H
    # With no sensor left, the fallback is the constant current.
    assert np.all(currents[1000 + supervisor.stuck_ticks:4000] == 0.5)


@pytest.mark.parametrize("accelerometer_moves", [True, False])
def test_a_noise_free_laser_is_stuck_only_against_the_accelerometer(accelerometer_moves):
    supervisor = _supervisor(deck_noise=0.0)
    healthy = _healthy(np.random.default_rng(4))

    def readings(k):
        r = healthy(k)
        r["deck_displacement"] = 1e-3  # held
        if not accelerometer_moves:
            r["shaker_acceleration"] = 0.0
        return r

    _run(supervisor, 1000, readings)
    assert ("laser stuck" in supervisor.causes) is accelerometer_moves


# The inverse model of the scheduled fallback: a Bingham table given by hand, F_c from 2 N at 0 A to 40 N at 2 A
# as the prototype's damper (twin.plant.mr_damper's identify_bingham, which the factory's supervisor takes).
INVERSE = BinghamModel((0.0, 0.5, 1.0, 2.0), (2.0, 12.0, 20.0, 40.0), 2.5)


def _expected_current(velocity_amplitude, damping):
    """The current of the inverse Bingham model for the friction F_c = (pi / 4) c V_d: eq. (4) with X omega = V_d,
    c_eq = 4 F_c / (pi omega X) = c, interpolated independently of the kernel."""
    currents, forces = INVERSE.tables
    return float(np.interp(0.25 * math.pi * damping * velocity_amplitude, forces, currents))


def _settled(currents, f):
    """The mean current over the last ten half periods of the excitation at f [Hz]: the exponentially weighted
    mean squares' ripple at 2 f averages out."""
    return float(np.mean(currents[-round(10 / (2 * f) / H):]))


DAMPING = 100.0  # c2 - c_0 [N s/m] of the synthetic tests (F_c of 10-25 N: inside the inverse model's table)


def _scheduled(amplitude_window=3.0):
    return _supervisor(fallback_damping=DAMPING, tmd_damping_ratio=0.09, inverse_model=INVERSE.tables,
                       amplitude_window=amplitude_window)


def test_the_fallback_friction_follows_the_lvdts_stroke_amplitude():
    # A crash (the command frozen) with every sensor working: F_c from the stroke's velocity amplitude.
    supervisor = _scheduled()
    amplitude, f = 15e-3, 3.0
    currents = _run(supervisor, 12000, _healthy(np.random.default_rng(5), stroke_amplitude=amplitude, f=f),
                    law=lambda m: 0.3)
    assert supervisor.events[0][2] == ("command frozen",) and supervisor.events[0][3] == FALLBACK_SOURCES[1]
    expected = _expected_current(amplitude * 2 * math.pi * f, DAMPING)
    assert 0.0 < expected < 2.0  # inside the table (not clamped at 0 A or 2 A)
    assert abs(_settled(currents, f) / expected - 1) < 0.01


@pytest.mark.parametrize("f", [2.6, 3.12, 3.8])
def test_the_fallback_friction_follows_the_decks_amplitude_through_the_tmd(f):
    # A stuck LVDT: V_d = V_1 r^2 / sqrt((1 - r^2)^2 + (2 zeta r)^2), the TMD's relative motion under the deck's,
    # omega from the laser's own amplitudes V_1 / X_1.
    supervisor = _scheduled()
    healthy, deck = _healthy(np.random.default_rng(6), f=f), 1.5e-3

    def readings(k):
        r = healthy(k)
        r["stroke"] = 0.01
        r["deck_displacement"] = deck * math.sin(2 * math.pi * f * k * H)
        r["deck_velocity"] = deck * 2 * math.pi * f * math.cos(2 * math.pi * f * k * H)
        return r

    currents = _run(supervisor, 12000, readings)
    assert supervisor.events[0][2] == ("stroke stuck",) and supervisor.events[0][3] == FALLBACK_SOURCES[2]
    r = f * TMD_PERIOD
    stroke_velocity = deck * 2 * math.pi * f * r * r / math.sqrt((1 - r * r) ** 2 + (2 * 0.09 * r) ** 2)
    expected = _expected_current(stroke_velocity, DAMPING)
    assert 0.0 < expected < 2.0  # inside the table (not clamped at 0 A or 2 A)
    assert abs(_settled(currents, f) / expected - 1) < 0.01


def test_the_factory_schedules_den_hartogs_c2_less_the_dampers_own_viscous_part():
    from twin.engine.factory import fail_safe_supervisor
    from twin.engine.measured import bingham_model

    tmd = default_tmd(BRIDGE_PRESETS["nominal"])
    supervisor = fail_safe_supervisor(tmd, BRIDGE_PRESETS["nominal"], SensorParameters(), H)
    c2 = den_hartog_damping(tmd, BRIDGE_PRESETS["nominal"])
    assert supervisor.fallback_damping == pytest.approx(c2 - bingham_model().viscous_damping)
    assert supervisor.row[-1] == pytest.approx(c2 / (2 * tmd.moving_mass * 2 * math.pi * tmd.natural_frequency))
    assert CAUSES[-1] == REPORTED


# The healthy default real-damper FRFs of the semi-active laws on each preset bridge at the force amplitudes of the
# paper's experiments (twin.studies.experiment.FORCE_SCALES), at the grid points around each bridge's largest
# stroke (docs/experiment_full), quick dwells. The maxima are not refined (refined_peaks=0): a batch result's
# supervisor trips and causes are those of its grid segments (twin.engine.batch reports none of a refinement's
# dwells) and its stroke column is the grid's, so refining would add dwells that no assertion here reads; the grid
# segments are simulated the same with or without it (the refinement's dwells run in slots of their own).
PEAKS = {"nominal": (2.86, 2.94), "lighter": (3.52, 3.6), "heavier": (2.66, 2.74)}


@pytest.mark.slow
def test_the_supervisor_never_trips_on_a_healthy_frf_of_any_preset_bridge():
    # The batch engine loads the laws' compiled kernels: imported here, the other tests run with the kernels as
    # plain Python (NUMBA_DISABLE_JIT=1, as tools/mutate.py runs them).
    from twin.engine import batch
    from twin.engine.jobs import FrfJob
    from twin.engine.stepped_sine import SteadyStateCriterion
    from twin.studies.experiment import FORCE_SCALES

    quick = SteadyStateCriterion(max_dwell=30.0, stationary_blocks=5)
    assert set(PEAKS) == set(BRIDGE_PRESETS) == set(FORCE_SCALES)
    jobs = [FrfJob(bridge=bridge, controller=law, damping_gain=gain, damper="mr", fmin=low, fmax=high, df=0.04,
                   criterion=quick, force_amplitude=230.0 * FORCE_SCALES[bridge], refined_peaks=0)
            for bridge, (low, high) in PEAKS.items() for law in (C1, C2, C3) for gain in (1.0, 0.7)]
    assert all(job.supervisor for job in jobs)  # on by default
    results = batch.run_batch(jobs, nthread=2, progress=False)
    for job, result in zip(jobs, results):
        assert result.supervisor_trips == [0] * len(result.points), (job.bridge, job.controller, job.damping_gain)
        assert set(result.supervisor_causes) <= {REPORTED}
        if float(result.column("stroke_amplitude_m").max()) > 0.025:
            assert REPORTED in result.supervisor_causes


def test_a_laser_held_exactly_at_its_limit_is_at_its_rail_not_stuck():
    """Check 3 counts a reading at (not only beyond) 0.999 of its range as at the rail: a laser reading held exactly
    at 0.999 x 25 mm trips "out of range" after rail_ticks, and nothing else (check 6 leaves a reading at its rail
    to check 3: a held rail is not a stuck laser)."""
    supervisor = _supervisor()
    healthy = _healthy(np.random.default_rng(3))

    def readings(k):
        r = healthy(k)
        if k >= 1000:
            r["deck_displacement"] = 0.999 * 0.025
        return r

    _run(supervisor, 2000, readings)
    (time, what, causes, source), = supervisor.events
    assert what == "fallback" and causes == ("out of range",)
    assert round(time / H) == 999 + supervisor.rail_ticks


def test_bad_parameters_are_refused_in_one_line_naming_the_value_and_its_range():
    """ParameterError (a ValueError: callers that catch ValueError keep working) for a value out of its range; the
    edges themselves: 0 allowed for a level, a tolerance or a motion (a noise-free sensor, no friction), refused for
    a period or a window."""
    from twin.plant.parameters import ParameterError

    for name, value in (("fallback_current", -0.1), ("stroke_noise", math.nan), ("force_range", math.inf),
                        ("deck_noise", "loud"), ("stroke_tolerance", -1e-6), ("motion_threshold", -1e-9),
                        ("tmd_damping_ratio", -0.01), ("fallback_damping", -1.0), ("tmd_period", 0.0),
                        ("sample_period", -1e-3), ("stuck_window", 0.0), ("rail_window", math.nan),
                        ("frozen_window", -0.1), ("noise_window", 0.0), ("noise_threshold", 0.0),
                        ("recovery_window", math.inf), ("amplitude_window", 0.0)):
        options = {"fallback_current": 0.5, "tmd_period": TMD_PERIOD, name: value}
        with pytest.raises(ParameterError) as refused:
            FailSafeSupervisor(**options)
        message = str(refused.value)
        assert isinstance(refused.value, ValueError) and "\n" not in message
        assert message.startswith(f"{name} = {value!r}") and "allowed: finite and" in message
        positive = name.endswith(("period", "window")) or name == "noise_threshold"
        unit = {"fallback_current": "A", "force_range": "N", "tmd_damping_ratio": None, "fallback_damping": "N s/m",
                "noise_threshold": "m"}.get(name, "s" if positive else "m")
        assert message.endswith(f" {unit}" if unit else ">= 0")
        assert re.search(r"allowed: finite and (>=?) 0", message).group(1) == (">" if positive else ">=")
    with pytest.raises(ParameterError, match=r"fallback_damping = 0.001 N s/m needs inverse_model"):
        FailSafeSupervisor(fallback_current=0.5, tmd_period=TMD_PERIOD, fallback_damping=1e-3)
    edges = FailSafeSupervisor(fallback_current=0.0, tmd_period=TMD_PERIOD, stroke_noise=0.0, force_noise=0.0,
                               deck_noise=0.0, stroke_tolerance=0.0, motion_threshold=0.0, frozen_motion=0.0,
                               acceleration_motion=0.0, fallback_damping=0.0, tmd_damping_ratio=0.0)
    assert edges.fallback_current == 0.0 and edges.row[1] == 0.0  # the stroke's tolerance as given


@pytest.mark.parametrize("channel, cause", [("stroke", "stroke stuck"), ("damper_force", "force stuck"),
                                            ("deck_displacement", "laser stuck")])
def test_a_noisy_sensor_held_from_a_tick_on_trips_exactly_stuck_ticks_later(channel, cause):
    """Check 1, 2 and 6: a noisy reading held at its value of tick 1000 (no jump: nothing else fires) is counted
    from that tick; the stuck_ticks-th equal reading, tick 999 + stuck_ticks, trips it."""
    supervisor = _supervisor()
    healthy = _healthy(np.random.default_rng(7))
    held = healthy(1000)[channel]

    def readings(k):
        r = healthy(k)
        if k >= 1000:
            r[channel] = held
        return r

    _run(supervisor, 1200, readings)
    (time, what, causes, _), = supervisor.events
    assert what == "fallback" and causes == (cause,) and supervisor.stuck_ticks == round(0.25 * TMD_PERIOD / H)
    assert round(time / H) == 999 + supervisor.stuck_ticks


def test_a_reading_at_the_rail_restarts_the_stuck_count():
    """A held LVDT that touches its rail for one tick (tick 1040) is counted afresh from the tick after: the trip
    comes stuck_ticks after tick 1041, not after tick 1000 (a reading at the rail is check 3's, module docstring)."""
    supervisor = _supervisor()
    healthy = _healthy(np.random.default_rng(8))
    held = healthy(1000)["stroke"]

    def readings(k):
        r = healthy(k)
        if k >= 1000:
            r["stroke"] = 0.025 if k == 1040 else held
        return r

    _run(supervisor, 1300, readings)
    (time, what, causes, _), = supervisor.events
    assert causes == ("stroke stuck",) and round(time / H) == 1040 + supervisor.stuck_ticks
    assert supervisor.stroke_rail_ticks == 1 and supervisor.causes == ("stroke stuck", REPORTED)


def test_a_noise_free_lvdt_held_while_the_deck_is_still_is_not_stuck():
    """A noise-free LVDT reading 0 from the first tick, with a noise-free laser held at 1 mm and the accelerometer
    at rest: a TMD at rest on a still deck, nothing is implausible. When the deck starts to move (tick 500, 3 Hz,
    3 mm: past the 0.2 mm motion threshold within 4 ms) the held stroke trips check 1 stuck_ticks after."""
    supervisor = _supervisor(stroke_noise=0.0, deck_noise=0.0)
    healthy = _healthy(np.random.default_rng(9))

    def readings(k):
        r = healthy(k)
        r["stroke"], r["stroke_velocity"], r["shaker_acceleration"] = 0.0, 0.0, 0.0
        r["deck_displacement"] = 1e-3 if k < 500 else 1e-3 + 3e-3 * math.sin(2 * math.pi * 3.0 * (k - 500) * H)
        return r

    _run(supervisor, 499, readings)
    assert supervisor.events == [] and supervisor.causes == ()
    supervisor.reset()
    _run(supervisor, 700, readings)
    (time, what, causes, _), = supervisor.events
    assert causes == ("stroke stuck",)
    moved = next(k for k in range(500, 700) if 3e-3 * math.sin(2 * math.pi * 3.0 * (k - 500) * H) >= 2e-4)
    assert round(time / H) == max(moved, supervisor.stuck_ticks - 1)


def _weighted_mean_square(x, window):
    """The fallback's amplitude estimate of x [unit^2] at every tick, computed independently: the running mean of
    x^2 over the first ``window`` samples (a cumulative sum), then the exponentially weighted mean of weight
    1 / window (a first-order recursive filter, scipy.signal.lfilter) started from it."""
    from scipy.signal import lfilter

    squares = np.asarray(x, dtype=float) ** 2
    mean = np.cumsum(squares) / np.arange(1, len(squares) + 1)
    a = 1.0 / window
    mean[window:] = lfilter([a], [1.0, a - 1.0], squares[window:], zi=[(1.0 - a) * mean[window - 1]])[0]
    return mean


def test_the_lvdt_scheduled_fallback_follows_the_weighted_rms_at_every_tick():
    """A laser that reads NaN from the first tick trips check 3 at once; with the LVDT quiet, the fallback's friction
    at every tick k (the first included) is (pi / 4) (c2 - c_0) sqrt(2) rms_k(xdot_d), rms_k the running mean square
    of the estimated stroke velocity over samples 0..k for the first amplitude window (1 s) and the exponentially
    weighted one after it, through the inverse Bingham model."""
    supervisor = _scheduled(amplitude_window=1.0)
    healthy = _healthy(np.random.default_rng(10))
    records = [dict(healthy(k), deck_displacement=math.nan) for k in range(1500)]
    currents = _run(supervisor, len(records), lambda k: records[k])
    (time, what, causes, source), = supervisor.events
    assert time == 0.0 and causes == ("out of range",) and source == FALLBACK_SOURCES[1]
    mean_square = _weighted_mean_square([r["stroke_velocity"] for r in records], 1000)
    table_currents, forces = INVERSE.tables
    expected = np.interp(0.25 * math.pi * DAMPING * np.sqrt(2.0 * mean_square), forces, table_currents)
    assert np.allclose(currents, expected, rtol=1e-9, atol=0.0)  # roundoff of the two means only


def test_the_laser_scheduled_fallback_follows_the_tmds_response_at_every_tick():
    """An LVDT that reads NaN (stroke and its velocity) from the first tick: the laser's rms of x1 and xdot_1 at
    every tick k (as above) give omega = V_1 / X_1 and V_d = V_1 r^2 / sqrt((1 - r^2)^2 + (2 zeta r)^2),
    r = omega / omega2, the TMD's relative motion under the deck's (module docstring)."""
    supervisor = _scheduled(amplitude_window=1.0)
    healthy = _healthy(np.random.default_rng(11), f=2.8)
    records = [dict(healthy(k), stroke=math.nan, stroke_velocity=math.nan) for k in range(1500)]
    currents = _run(supervisor, len(records), lambda k: records[k])
    (time, what, causes, source), = supervisor.events
    assert time == 0.0 and causes == ("out of range",) and source == FALLBACK_SOURCES[2]
    deck = np.sqrt(2.0 * _weighted_mean_square([r["deck_displacement"] for r in records], 1000))
    deck_velocity = np.sqrt(2.0 * _weighted_mean_square([r["deck_velocity"] for r in records], 1000))
    r = deck_velocity / deck * TMD_PERIOD / (2 * math.pi)
    stroke_velocity = deck_velocity * r * r / np.sqrt((1 - r * r) ** 2 + (2 * 0.09 * r) ** 2)
    table_currents, forces = INVERSE.tables
    expected = np.interp(0.25 * math.pi * DAMPING * stroke_velocity, forces, table_currents)
    assert np.allclose(currents, expected, rtol=1e-9, atol=0.0)
    assert 0.0 < expected[-1] < 2.0  # inside the table at the end (the ratio r settled near 2.8 / 3.125)


def test_no_working_sensor_from_the_first_tick_gives_the_constant_current():
    """Every reading NaN from tick 0 (check 3 at once): neither the LVDT nor the laser has given a sample, so the
    scheduled fallback is the constant current at every tick."""
    supervisor = _scheduled()
    nan = dict.fromkeys(_healthy(np.random.default_rng(12))(0), math.nan)
    currents = _run(supervisor, 200, lambda k: nan)
    (time, what, causes, source), = supervisor.events
    assert time == 0.0 and causes == ("out of range",) and source == FALLBACK_SOURCES[0]
    assert np.all(currents == 0.5) and supervisor.trips == 1


@pytest.mark.parametrize("channel, limit", [("stroke", 0.025), ("damper_force", 500.0), ("deck_displacement", 0.025)])
def test_a_reading_held_exactly_at_its_limit_trips_out_of_range_after_the_rail_window(channel, limit):
    """Check 3 counts a reading at (not only beyond) 0.999 of its range: held there from tick 1000 it trips "out of
    range" rail_ticks later, and nothing else (the stuck checks leave a reading at its rail to check 3)."""
    supervisor = _supervisor()
    healthy = _healthy(np.random.default_rng(13))

    def readings(k):
        r = healthy(k)
        if k >= 1000:
            r[channel] = -0.999 * limit
        return r

    _run(supervisor, 1500, readings)
    (time, what, causes, source), = supervisor.events
    assert what == "fallback" and causes == ("out of range",) and supervisor.trips == 1
    assert round(time / H) == 999 + supervisor.rail_ticks


def test_a_jump_of_the_lvdt_trips_the_noise_check_at_once_and_only_above_the_threshold():
    """Check 4: a 2 mm jump (a dropout) gives a second difference of 2 mm, a weighted mean square of
    (2 mm)^2 / 20 above the threshold's square at the jump's own tick, also at the first tick the second difference
    exists (tick 2). With a one-tick window (weight 1) the mean square is the last d2^2: a d2 exactly at the
    threshold does not trip it, just above does."""
    quiet = dict(stroke_noise=0.0, force_noise=0.0, deck_noise=0.0)  # the other readings 0: a still deck
    for jump in (2, 700):
        supervisor = _supervisor(**quiet)
        _run(supervisor, jump + 5, lambda k: {"stroke": 2e-3 if k >= jump else 0.0})
        (time, what, causes, _), = supervisor.events
        assert causes == ("stroke noise",) and round(time / H) == jump
    step = 2.0 ** -12  # a second difference exactly representable: d2^2 equals the threshold's square exactly
    for threshold, trips in ((step, 0), (0.999 * step, 1)):
        supervisor = _supervisor(**quiet, noise_window=H, noise_threshold=threshold)
        _run(supervisor, 10, lambda k: {"stroke": step if k >= 5 else 0.0})
        assert supervisor.trips == trips


def test_a_reading_at_the_lvdts_limit_is_left_out_of_the_noise_check_on_both_sides():
    """The kink of a clipped stroke: the second differences over a reading at (exactly at) 0.999 of the range, the
    tick it leaves the rail and the tick after, are left out; the stroke is only reported. Ten ticks at the rail
    from tick 1000, and a single one at tick 1200 (the tick after it has only its previous reading at the rail)."""
    supervisor = _supervisor()
    healthy = _healthy(np.random.default_rng(14), stroke_amplitude=5e-3)

    def readings(k):
        r = healthy(k)
        if 1000 <= k < 1010 or k == 1200:
            r["stroke"] = 0.999 * 0.025
        return r

    _run(supervisor, 1400, readings)
    assert supervisor.events == [] and supervisor.causes == (REPORTED,) and supervisor.stroke_rail_ticks == 11


@pytest.mark.parametrize("channel, source", [("stroke", 1), ("deck_displacement", 2)])
def test_a_sensor_at_its_rail_is_no_source_of_the_amplitude_for_one_window(channel, source):
    """The fallback's amplitude from a sensor whose reading touched its rail within the last amplitude window
    (0.1 s) is not taken (its rms is not the amplitude's): with the other sensor out (NaN), the constant current
    from the rail tick (200) for 100 ticks, the scheduled friction again from tick 300 on."""
    supervisor = _scheduled(amplitude_window=0.1)
    healthy = _healthy(np.random.default_rng(15))
    out = {"stroke": ("deck_displacement",), "deck_displacement": ("stroke", "stroke_velocity")}[channel]

    def readings(k):
        r = dict(healthy(k), **dict.fromkeys(out, math.nan))
        if k == 200:
            r[channel] = 0.025
        return r

    currents = _run(supervisor, 600, readings)
    assert supervisor.events[0][3] == FALLBACK_SOURCES[source] and len(supervisor.events) == 1
    assert np.all(currents[200:300] == 0.5) and np.all(currents[300:] != 0.5) and np.all(currents[:200] != 0.5)
    assert supervisor.source == FALLBACK_SOURCES[source]


class _Restarted(_Law):
    def __init__(self, ticks):
        self.ticks, self.time = ticks, None

    def reset(self):
        self.ticks.append(round(self.time / H))

    def __call__(self, m):
        self.time = m.time
        return super().__call__(m)


def test_the_law_restarts_when_the_sensors_recover_and_returns_after_the_recovery_window():
    """An LVDT held from tick 1000 to 1399 (2.5 Hz: one period, so it rejoins the stroke without a jump): stuck at
    tick 999 + stuck_ticks; the sensor checks quiet again at tick 1400, when the law is restarted (once); the law
    back in charge after recovery_ticks quiet ticks, at tick 1399 + recovery_ticks."""
    ticks = []
    law = _Restarted(ticks)
    supervisor = _supervisor(restart=law.reset)
    healthy = _healthy(np.random.default_rng(16), f=2.5)
    held = healthy(1000)["stroke"]

    def readings(k):
        r = healthy(k)
        if 1000 <= k < 1400:
            r["stroke"] = held
        return r

    _run(supervisor, 2200, readings, law=law)
    (fell, _, causes, _), (back, what, _, _) = supervisor.events
    assert causes == ("stroke stuck",) and round(fell / H) == 999 + supervisor.stuck_ticks
    assert ticks == [1400] and supervisor.restarts == 1
    assert what == "law" and round(back / H) == 1399 + supervisor.recovery_ticks
    assert supervisor.recovery_ticks == round(2 * TMD_PERIOD / H)


def test_a_frozen_command_falls_back_without_restarting_the_law():
    """Check 5 is no sensor check: a command held from tick 1000 to 1499 trips it at tick 999 + frozen_ticks (the
    stroke moves 30 mm meanwhile); the law is not restarted; it is back recovery_ticks after it moves again."""
    ticks = []
    law = _Restarted(ticks)
    supervisor = _supervisor(restart=law.reset)
    frozen = lambda m: 0.3 if 1.0 <= m.time < 1.5 else law(m)  # noqa: E731
    _run(supervisor, 2300, _healthy(np.random.default_rng(17)), law=frozen)
    (fell, _, causes, _), (back, what, _, _) = supervisor.events
    assert causes == ("command frozen",) and round(fell / H) == 999 + supervisor.frozen_ticks
    assert supervisor.frozen_ticks == round(TMD_PERIOD / H)
    assert ticks == [] and supervisor.restarts == 0
    assert round(back / H) == 1499 + supervisor.recovery_ticks


def test_each_fallback_is_counted_and_each_switch_is_an_event():
    """Twelve separate dropouts of the load cell (held for 30 ticks, 60 ticks apart; 10-tick stuck and recovery
    windows): twelve trips, and alternating events to the fallback and back to the law."""
    supervisor = _supervisor(stuck_window=0.01, recovery_window=0.01)
    healthy = _healthy(np.random.default_rng(18))

    def readings(k):
        r = healthy(k)
        if k % 60 >= 30:
            r["damper_force"] = 7.0
        return r

    _run(supervisor, 12 * 60 + 30, readings)
    assert supervisor.trips == 12 and len(supervisor.events) == 24
    assert [e[1] for e in supervisor.events] == ["fallback", "law"] * 12
    assert [round(e[0] / H) for e in supervisor.events[::2]] == [60 * n + 39 for n in range(12)]
    assert [round(e[0] / H) for e in supervisor.events[1::2]] == [60 * n + 69 for n in range(12)]


def test_the_defaults_are_the_prototypes_sensors_and_the_windows_of_the_docstring():
    """With no options, the supervisor's row is that of the prototype's sensors (twin.plant.sensors'
    SensorParameters) and the 1 kHz control tick given explicitly, and its windows are the docstring's: T2 / 4, T2,
    T2, 2 T2, 20 ms, the tolerances 0.1 of the noise levels, the threshold 10 sqrt(6) sigma + X (2 pi 5 Hz h)^2."""
    from twin.plant.parameters import SimulationSettings

    sensors = SensorParameters()
    default = _supervisor()
    explicit = _supervisor(sample_period=SimulationSettings().control_period, stroke_range=sensors.stroke_range,
                           force_range=sensors.force_range, deck_range=sensors.deck_range,
                           stroke_noise=sensors.stroke_noise, force_noise=sensors.force_noise,
                           deck_noise=sensors.deck_noise, motion_threshold=40 * sensors.deck_noise,
                           acceleration_motion=10 * sensors.acceleration_noise, frozen_motion=4e-3,
                           noise_window=0.02)
    assert np.array_equal(default.row, explicit.row)
    row = dict(zip(("stuck_ticks", "stroke_tolerance", "force_tolerance", "motion_threshold", "stroke_limit",
                    "force_limit", "deck_limit", "noise_weight", "noise_threshold", "frozen_ticks", "recovery_ticks",
                    "fallback_current", "frozen_motion", "rail_ticks", "stroke_motion", "force_motion",
                    "laser_tolerance", "laser_motion", "amplitude_ticks", "fallback_damping",
                    "tmd_angular_frequency", "tmd_damping_ratio"), default.row))
    assert (row["stuck_ticks"], row["rail_ticks"], row["frozen_ticks"], row["recovery_ticks"],
            row["amplitude_ticks"]) == (80, 320, 320, 640, 320)
    assert row["noise_weight"] == 1 / 20 and row["stroke_motion"] == row["force_motion"] == row["laser_motion"] == 0
    assert row["stroke_tolerance"] == pytest.approx(1e-6) and row["force_tolerance"] == pytest.approx(0.025)
    assert row["laser_tolerance"] == pytest.approx(5e-7)
    assert row["stroke_limit"] == row["deck_limit"] == pytest.approx(0.999 * 0.025)
    assert row["force_limit"] == pytest.approx(0.999 * 500)
    assert row["noise_threshold"] == pytest.approx(10 * math.sqrt(6) * 10e-6 + 0.025 * (2 * math.pi * 5 * H) ** 2)
    assert row["tmd_angular_frequency"] == pytest.approx(2 * math.pi / TMD_PERIOD)
    assert row["fallback_damping"] == row["tmd_damping_ratio"] == 0.0  # the constant current only
    noise_free = _supervisor(stroke_noise=0.0, force_noise=0.0, deck_noise=0.0)
    assert noise_free.row[14] == noise_free.row[15] == 2e-4 and noise_free.row[17] == 0.1


def test_any_fallback_damping_schedules_the_friction():
    """A small c2 - c_0 (0.5 N s/m) still schedules: F_c = (pi / 4) 0.5 N s/m x 0.28 m/s = 0.11 N, below the table's
    2 N, gives its first current (0 A), not the constant 0.5 A."""
    supervisor = _supervisor(fallback_damping=0.5, inverse_model=INVERSE.tables)
    currents = _run(supervisor, 600, _healthy(np.random.default_rng(19)), law=lambda m: 0.3)
    (time, what, causes, source), = supervisor.events
    assert causes == ("command frozen",) and source == FALLBACK_SOURCES[1]
    assert np.all(currents[round(time / H):] == 0.0)


def test_after_tick_restarts_the_law_and_records_the_switches():
    """The Python side of a tick (as a compiled engine calls it): it restarts the law when told (and says so), never
    without a restart callable, and records an event at each switch only."""
    calls = []
    supervisor = _supervisor(restart=lambda: calls.append(1))
    assert supervisor.after_tick(0.1, True, 4, False) is False and supervisor.fallback is True
    assert supervisor.after_tick(0.2, True, 0, True) is True and calls == [1] and supervisor.restarts == 1
    assert supervisor.after_tick(0.3, False, 0, False) is False
    assert [(t, what, causes) for t, what, causes, _ in supervisor.events] == [(0.1, "fallback", ("out of range",)),
                                                                               (0.3, "law", ())]
    alone = _supervisor()
    assert alone.after_tick(0.1, False, 0, True) is False and alone.restarts == 0 and alone.events == []
