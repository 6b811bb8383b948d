"""Faults of the real-damper chain (twin.plant.faults) and the fail-safe supervisor (controllers.supervisor)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.measurements import Measurements
from controllers.supervisor import FALLBACK_SOURCES, FailSafeSupervisor
from twin.cli import main
from twin.engine.factory import build_plant, fallback_current
from twin.plant.faults import FAULT_KINDS, parse_faults
from twin.plant.mr_damper import constant_current_loops
from twin.plant.parameters import ParameterError, den_hartog_damping
from twin.plant.record import SimulationError
from twin.plant.scenarios import load_scenario, make_excitation, parse_scenario
from twin.studies.faults import FAULT_SCENARIOS

START = 15.0  # the built-in fault scenarios' fault start [s]
EARLY = 5.0  # the start [s] the tests of what a fault does move it to (a shorter run)
#: Faults on the driver's output: no command reaches the damper, so no supervisor can act on them.
DRIVER_OUTPUT = ("driver_stuck_0A", "power_loss")


def _run(name, duration, overrides=None, log_commands=False, start=None):
    """Returns (plant, record, damper commands per tick or None) of a scenario run for ``duration`` [s], its
    fault moved to ``start`` [s] (its end with it) if given."""
    scenario = load_scenario(name, overrides)
    if start is not None:
        shift = start - START
        faults = [{key: value + shift if key in ("start_s", "end_s") else value for key, value in table.items()}
                  for table in scenario.data["faults"]]
        scenario = parse_scenario(scenario.data | {"faults": faults}, name, scenario.base_dir)
    plant = build_plant(scenario)
    commands = None
    if log_commands:
        commands, force = [], plant.damper.force

        def logged(command, stroke, velocity):
            commands.append(command)
            return force(command, stroke, velocity)

        plant.damper.force = logged
    plant.sensors.start_log()
    record = plant.run_excitation(make_excitation(scenario), duration)
    return plant, record, commands


def _same(a, b):
    for name in ("deck_displacement", "stroke", "stroke_velocity", "damper_force", "disturbing_force"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_every_kind_has_a_built_in_scenario():
    kinds = {load_scenario(name).faults[0].kind for name in FAULT_SCENARIOS}
    assert kinds == set(FAULT_KINDS)


@pytest.mark.parametrize("duration", [10.0, pytest.param(40.0, marks=pytest.mark.slow)])
def test_a_healthy_run_is_bit_identical_with_and_without_the_supervisor_which_never_trips(duration):
    # 40 s: the whole built-in real-damper scenario.
    plant, on, _ = _run("c2_mr_damper", duration)
    assert plant.supervisor.trips == 0 and plant.supervisor.events == []
    _, off, _ = _run("c2_mr_damper", duration, {"supervisor.enabled": False})
    _same(on, off)


@pytest.mark.parametrize("name", ["passive_nominal", "chirp_passive", "bridge_drift_c2", "stepped_sine_passive"])
def test_the_supervisor_never_trips_on_the_built_ins_run_with_the_real_damper(name):
    plant, _, _ = _run(name, 10.0, {"damper.model": "mr"})
    assert isinstance(plant.supervisor, FailSafeSupervisor)
    assert plant.supervisor.trips == 0


def test_the_faults_machinery_before_the_faults_start_leaves_the_run_bit_identical():
    # Every kind, starting after the window compared: the readings go through the fault kernel and the split
    # sensor tick, the command through the driver kernel and the crash wrapper, all inactive.
    # (One after the other: two that set one signal at the same time are refused.)
    base = load_scenario("c2_mr_damper").data
    faults = [{"kind": kind, "start_s": 39.0 + 0.05 * i, "end_s": 39.05 + 0.05 * i} for i, kind in enumerate(FAULT_KINDS)]
    options = {"noise_burst": {"noise_rms_m": 1e-3}, "lvdt_offset": {"offset_m": 1e-3, "drift_m_per_s": 1e-3},
               "sensor_gain": {"sensor": "lvdt", "gain": 1.2}, "yield_force_drift": {"factor": 0.7, "ramp_s": 1.0}}
    faults = [table | options.get(table["kind"], {}) for table in faults]
    scenario = load_scenario("c2_mr_damper")
    faulty = parse_scenario(base | {"faults": faults}, "faulty", scenario.base_dir)
    assert len(faulty.faults) == len(FAULT_KINDS)
    records = []
    for s in (scenario, faulty):
        plant = build_plant(s)
        records.append(plant.run_excitation(make_excitation(s), 5.0))
    _same(*records)


@pytest.mark.parametrize("name", [pytest.param(name, marks=pytest.mark.slow) if
                                  load_scenario(name).faults[0].kind in DRIVER_OUTPUT else name
                                  for name in FAULT_SCENARIOS])
def test_every_fault_scenario_stays_bounded_with_the_supervisor(name):
    scenario = load_scenario(name)
    kind = scenario.faults[0].kind
    if kind in DRIVER_OUTPUT:
        # The damper gets 0 A whatever is commanded: with and without the supervisor the runs are the same (the
        # TMD keeps its residual friction only and, at 2.92 Hz on the lower mode of the undamped coupled system,
        # reaches its end stops, which hold it within 5 % of the travel); the supervisor cannot make them worse.
        strokes = []
        for enabled in (True, False):
            _, record, _ = _run(name, scenario.duration, {"supervisor.enabled": enabled})
            strokes.append(record.stroke)
            assert np.max(np.abs(record.stroke)) < 1.05 * scenario.tmd.travel and np.max(np.abs(record.stop_force)) > 0
        np.testing.assert_array_equal(strokes[0], strokes[1])
        return
    _, record, _ = _run(name, scenario.duration)  # raises SimulationError beyond the travel or diverging
    assert np.all(np.isfinite(record.stroke)) and np.max(np.abs(record.stroke)) < scenario.tmd.travel
    after = record.time >= START
    before = (record.time >= START - 5) & ~after
    # No divergence: the deck's amplitude under the fault stays of the order of the healthy one.
    assert np.max(np.abs(record.deck_displacement[after])) < 3 * np.max(np.abs(record.deck_displacement[before]))


def test_a_stuck_lvdt_is_detected_within_the_stated_time_and_the_fallback_held():
    plant, _, commands = _run("fault_lvdt_stuck", 7.0, log_commands=True, start=EARLY)
    supervisor = plant.supervisor
    h = supervisor.sample_period
    (time, what, causes, source), = supervisor.events
    # The LVDT is lost, the laser works: the fallback's friction follows the deck's amplitude.
    assert what == "fallback" and causes == ("stroke stuck",) and source == FALLBACK_SOURCES[2]
    # Stated: within stuck_ticks (a quarter of the TMD's period), i.e. within one half cycle.
    assert EARLY < time <= EARLY + supervisor.stuck_ticks * h + 1e-9
    assert time - EARLY <= 0.5 * supervisor.tmd_period
    ticks = np.round(np.arange(len(commands)) * h, 9)
    held = np.array(commands)[ticks >= time + h / 2]
    # Held in the fallback (no return to the law): a friction current inside the inverse model's range.
    assert supervisor.fallback and np.all((held >= 0.0) & (held <= 2.0))


def test_the_supervisor_returns_to_the_law_after_a_noise_burst_with_hysteresis():
    end = EARLY + 10.0
    plant, _, _ = _run("fault_noise_burst", end + 3.0, start=EARLY)
    supervisor = plant.supervisor
    assert [what for _, what, _, _ in supervisor.events] == ["fallback", "law"]  # no toggling at the tick rate
    fell, back = supervisor.events[0][0], supervisor.events[1][0]
    assert EARLY <= fell < EARLY + 0.01
    assert supervisor.restarts >= 1  # the law restarted: its estimates were made from the noisy stroke
    recovery = supervisor.recovery_ticks * supervisor.sample_period
    assert end + recovery <= back + 1e-9 <= end + recovery + 0.5 * supervisor.tmd_period


def test_the_stuck_detection_counts_ticks_exactly_on_synthetic_signals():
    # Measurements only: a noisy 3 Hz stroke and deck; the LVDT freezes at tick 1000.
    class Law:  # a current that varies at every tick
        def reset(self):
            pass

        def __call__(self, m):
            return 0.3 + 0.01 * math.sin(m.time)

    law = Law()
    supervisor = FailSafeSupervisor(restart=law.reset, fallback_current=0.5, tmd_period=0.32)
    rng = np.random.default_rng(3)
    m = Measurements()
    switched = []
    for k in range(3000):
        m.time = k * 1e-3
        w = 2 * math.pi * 3.0 * m.time
        m.deck_displacement = 3e-3 * math.sin(w) + 5e-6 * rng.standard_normal()
        m.stroke = 15e-3 * math.sin(w - 1.2) + 10e-6 * rng.standard_normal() if k < 1000 else m.stroke
        m.damper_force = 10 * math.cos(w) + 0.25 * rng.standard_normal()
        if supervisor(m, law(m)) == 0.5:
            switched.append(k)
    assert switched[0] == 999 + supervisor.stuck_ticks - 1  # the reading of tick 999 held stuck_ticks ticks
    assert switched == list(range(switched[0], 3000))


def test_the_fallback_current_gives_den_hartogs_damping_as_friction_at_the_design_stroke():
    # Through the damper model, independent of the inverse Bingham table: the energy per cycle of the constant
    # current at the design stroke X and the TMD's frequency, as c_eq = E / (pi omega X^2), on the ascending and
    # the descending branch of the magnetic hysteresis (the Bingham model is their mean); the Dahl pre-yield
    # deformation loses about F_y / (k_pre X) of the friction's area.
    scenario = load_scenario("c2_mr_damper")
    current, f2, amplitude = fallback_current(scenario), scenario.tmd.natural_frequency, 0.020
    omega = 2 * math.pi * f2
    damping = []
    for above in (False, True):
        loop = constant_current_loops([current], frequency_hz=f2, amplitude=amplitude, cycles=3, from_above=above)[0]
        x, f = np.array(loop["stroke"]), np.array(loop["force"])
        energy = np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(x)) + 0.5 * (f[0] + f[-1]) * (x[0] - x[-1])
        damping.append(energy / (math.pi * omega * amplitude**2))
    c2 = den_hartog_damping(scenario.tmd, scenario.design_bridge)
    coulomb = math.pi * omega * amplitude * c2 / 4
    assert abs(np.mean(damping) / c2 - 1) <= 2 * coulomb / (100e3 * amplitude)


def test_an_lvdt_dropout_reads_zero_and_a_stuck_lvdt_its_last_reading():
    for name in ("fault_lvdt_dropout", "fault_lvdt_stuck"):
        plant, _, _ = _run(name, EARLY + 0.5, {"supervisor.enabled": False}, start=EARLY)
        log = plant.sensors.take_log()
        fault = log["time"] >= EARLY
        last = log["measured_stroke"][~fault][-1]
        expected = 0.0 if name.endswith("dropout") else last
        assert np.all(log["measured_stroke"][fault] == expected)
        assert np.all(log["measured_stroke"][~fault][-100:-1] != expected)  # it moved until then
        assert np.std(log["stroke"][fault]) > 1e-3  # the true stroke still moves


def test_a_noise_burst_adds_noise_of_its_rms():
    plant, _, _ = _run("fault_noise_burst", EARLY + 2.0, {"supervisor.enabled": False}, start=EARLY)
    log = plant.sensors.take_log()
    burst = log["time"] >= EARLY
    error = log["measured_stroke"][burst] - log["stroke"][burst]
    rms = math.hypot(0.5e-3, plant.sensors.parameters.stroke_noise)
    # 2000 samples: the rms of Gaussian noise is estimated within 1/sqrt(2 n) = 1.6 % (one sigma); five sigma.
    assert abs(np.sqrt(np.mean(error**2)) / rms - 1) < 5 / math.sqrt(2 * error.size)


def test_a_load_cell_failure_reads_zero_or_its_last_reading():
    for mode in ("zero", "stuck"):
        scenario = load_scenario("fault_load_cell_failure")
        data = scenario.data | {"faults": [{"kind": "load_cell_failure", "start_s": EARLY, "mode": mode}],
                                "supervisor": {"enabled": False}}
        scenario = parse_scenario(data, "load_cell", scenario.base_dir)
        plant = build_plant(scenario)
        plant.sensors.start_log()
        plant.run_excitation(make_excitation(scenario), EARLY + 0.5)
        log = plant.sensors.take_log()
        fault = log["time"] >= EARLY
        expected = 0.0 if mode == "zero" else log["measured_damper_force"][~fault][-1]
        assert np.all(log["measured_damper_force"][fault] == expected)
        assert np.std(log["damper_force"][fault]) > 1.0  # the true force still varies


def test_a_driver_stuck_at_0_a_leaves_the_residual_force_of_the_remanence():
    plant, record, commands = _run("fault_driver_stuck_0a", EARLY + 2.0, log_commands=True, start=EARLY)
    damper = plant.damper
    h = 1e-3
    ticks = np.arange(len(commands)) * h
    assert np.all(np.array(commands)[ticks >= EARLY] == 0.0)
    assert damper.current == 0.0  # 0 A reached through the driver's slew limit within 10 ms
    # The force less its viscous part is the Dahl force: bounded by, and (sliding) equal to, the yield force of
    # the magnetisation the plays keep at 0 A, never above the remanence's (widths' mean).
    later = record.time >= EARLY + 0.05
    hysteretic = record.damper_force[later] - damper.parameters.viscous_damping * record.stroke_velocity[later]
    level = damper.yield_force_of(damper.magnetisation)
    assert np.max(np.abs(hysteretic)) <= level * (1 + 1e-12)
    assert np.max(np.abs(hysteretic)) >= level * (1 - 1e-9)
    assert level <= damper.yield_force_of(np.mean(damper.parameters.remanence_widths)) * (1 + 1e-12)
    assert level < 0.15 * damper.parameters.maximum_yield_force


def test_a_driver_stuck_at_2_a_nearly_locks_the_tmd():
    plant, record, commands = _run("fault_driver_stuck_2a", EARLY + 5.0, log_commands=True, start=EARLY)
    ticks = np.arange(len(commands)) * 1e-3
    assert np.all(np.array(commands)[ticks >= EARLY] == 2.0)
    assert plant.damper.current == 2.0
    hysteretic = record.damper_force - plant.damper.parameters.viscous_damping * record.stroke_velocity
    assert np.max(np.abs(hysteretic)) <= plant.damper.parameters.maximum_yield_force * (1 + 1e-12)
    before = (record.time >= EARLY - 2) & (record.time < EARLY)
    under = record.time >= EARLY + 2
    assert np.sqrt(np.mean(record.stroke[under] ** 2)) < 0.05 * np.sqrt(np.mean(record.stroke[before] ** 2))


def test_a_controller_crash_holds_the_last_command():
    plant, _, commands = _run("fault_controller_crash", EARLY + 1.0, {"supervisor.enabled": False}, log_commands=True,
                              start=EARLY)
    commands = np.array(commands)
    ticks = np.round(np.arange(commands.size) * 1e-3, 9)
    held = commands[ticks >= EARLY]
    assert np.all(held == commands[ticks < EARLY][-1]) and np.std(commands[(ticks > EARLY - 1) & (ticks < EARLY)]) > 0
    # With the supervisor: the frozen command is detected within a TMD period, then the fallback current.
    plant, _, commands = _run("fault_controller_crash", EARLY + 1.0, log_commands=True, start=EARLY)
    (time, what, causes, source), = plant.supervisor.events
    # The sensors work: the fallback's friction follows the LVDT's stroke amplitude.
    assert source == FALLBACK_SOURCES[1]
    assert what == "fallback" and causes == ("command frozen",) and EARLY < time <= EARLY + plant.supervisor.tmd_period + 1e-9


def test_a_power_loss_gives_0_a_and_every_reading_zero():
    plant, _, commands = _run("fault_power_loss", EARLY + 0.5, {"supervisor.enabled": False}, log_commands=True,
                              start=EARLY)
    ticks = np.arange(len(commands)) * 1e-3
    assert np.all(np.array(commands)[ticks >= EARLY] == 0.0)
    log = plant.sensors.take_log()
    fault = log["time"] >= EARLY
    for name in ("measured_deck_displacement", "measured_stroke", "measured_damper_force",
                 "measured_shaker_acceleration"):
        assert np.all(log[name][fault] == 0.0)


@pytest.mark.parametrize("faults, message", [
    ([{"kind": "lvdt_stcuk", "start_s": 1.0}], "faults[0].kind = 'lvdt_stcuk' is unknown; allowed: lvdt_dropout"),
    ([{"kind": "lvdt_stuck", "start": 1.0}], "faults[0].start is an unknown key; allowed: kind, start_s"),
    ([{"kind": "lvdt_stuck", "start_s": -1.0}], "faults[0].start_s = -1"),
    ([{"kind": "lvdt_stuck", "start_s": 10.0}], "faults[0].start_s = 10 s is out of range; allowed: 0 <= start_s < "
                                                "duration_s = 10 s"),
    ([{"kind": "lvdt_stuck", "start_s": 2.0, "end_s": 1.0}], "faults[0].end_s = 1 s is out of range"),
    ([{"kind": "lvdt_stuck", "start_s": 2.0, "end_s": 11.0}], "faults[0].end_s = 11 s is out of range"),
    ([{"kind": "noise_burst", "start_s": 2.0}], "faults[0].noise_rms_m is missing"),
    ([{"kind": "lvdt_stuck", "start_s": 2.0, "noise_rms_m": 1e-3}], "faults[0].noise_rms_m does not apply"),
    ([{"kind": "load_cell_failure", "start_s": 2.0, "mode": "open"}], "faults[0].mode = 'open' is unknown; allowed: "
                                                                      "zero, stuck"),
    ([{"kind": "lvdt_offset", "start_s": 2.0}], "faults[0]: offset_m and drift_m_per_s are both 0"),
    ([{"kind": "lvdt_offset", "start_s": 2.0, "offset_m": 0.03}], "faults[0].offset_m = 0.03 m is out of range"),
    ([{"kind": "sensor_gain", "start_s": 2.0, "gain": 1.1}], "faults[0].sensor = None is unknown; allowed: laser"),
    ([{"kind": "sensor_gain", "start_s": 2.0, "sensor": "lvdt"}], "faults[0].gain is missing"),
    ([{"kind": "yield_force_drift", "start_s": 2.0, "factor": 0.2}], "faults[0].factor = 0.2 is out of range"),
    ([{"kind": "yield_force_drift", "start_s": 2.0, "gain": 0.8}], "faults[0].gain does not apply"),
    ({"kind": "lvdt_stuck"}, "faults = "),
])
def test_bad_faults_are_one_line_errors(faults, message):
    with pytest.raises(ParameterError) as error:
        parse_faults(faults, 10.0)
    assert message in str(error.value) and "\n" not in str(error.value)


def test_bad_faults_exit_2_on_the_command_line_and_nothing_is_written(tmp_path, capsys):
    text = (tmp_path / "ok.toml")
    base = ('duration_s = 2.0\n[damper]\nmodel = "mr"\n[excitation]\ntype = "harmonic"\nfrequency_hz = 3.0\n')
    for i, (fault, message) in enumerate([
            ('kind = "lvdt_stcuk"\nstart_s = 1.0\n', "allowed: " + ", ".join(FAULT_KINDS)),
            ('kind = "lvdt_stuck"\nstart_s = 5.0\n', "allowed: 0 <= start_s < duration_s = 2 s"),
            ('kind = "lvdt_stuck"\nstart_s = -0.5\n', "faults[0].start_s = -0.5")]):
        text.write_text(base + "[[faults]]\n" + fault, encoding="utf-8")
        out = tmp_path / f"out{i}"
        assert main(["run", str(text), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1
        assert not out.exists()
    text.write_text(base.replace('model = "mr"', 'model = "ideal"') + '[[faults]]\nkind = "lvdt_stuck"\nstart_s = 1.0\n',
                    encoding="utf-8")
    assert main(["run", str(text), "--out", str(tmp_path / "ideal")]) == 2
    assert "damper.model = 'mr'" in capsys.readouterr().err
    with pytest.raises(ParameterError, match="supervisor.enable is an unknown key; allowed: enabled, design_stroke_m"):
        load_scenario("fault_lvdt_stuck", {"supervisor.enable": False})


def _noise_free(name, fault_overrides, duration):
    """A fault scenario with noise-free sensors and no supervisor, its fault at EARLY with ``fault_overrides``:
    (plant, sensors' log); a reading is then the true value with the fault's error exactly."""
    scenario = load_scenario(name, {"supervisor.enabled": False, "sensors.stroke_noise": 0.0,
                                    "sensors.force_noise": 0.0, "sensors.deck_noise": 0.0,
                                    "sensors.acceleration_noise": 0.0})
    faults = [table | {"start_s": EARLY} | fault_overrides for table in scenario.data["faults"]]
    scenario = parse_scenario(scenario.data | {"faults": faults}, name, scenario.base_dir)
    plant = build_plant(scenario)
    plant.sensors.start_log()
    plant.run_excitation(make_excitation(scenario), duration)
    return plant, plant.sensors.take_log()


def test_an_lvdt_offset_and_drift_add_to_the_stroke_reading():
    _, log = _noise_free("fault_lvdt_offset", {"offset_m": 0.002, "drift_m_per_s": 0.001}, EARLY + 1.0)
    fault = log["time"] >= EARLY
    expected = np.clip(log["stroke"] + 0.002 + 0.001 * (log["time"] - EARLY), -0.025, 0.025)
    assert np.array_equal(log["measured_stroke"][fault], expected[fault])
    assert np.array_equal(log["measured_stroke"][~fault], log["stroke"][~fault])


@pytest.mark.parametrize("sensor, true, measured, limit", [
    ("lvdt", "stroke", "measured_stroke", 0.025), ("load_cell", "damper_force", "measured_damper_force", 500.0),
    ("laser", "deck_displacement", "measured_deck_displacement", 0.025),
    ("accelerometer", "shaker_acceleration", "measured_shaker_acceleration", 490.0)])
def test_a_sensor_gain_error_scales_that_reading_only(sensor, true, measured, limit):
    _, log = _noise_free("fault_sensor_gain", {"sensor": sensor, "gain": 1.3}, EARLY + 0.5)
    fault = log["time"] >= EARLY
    assert np.array_equal(log[measured][fault], np.clip(1.3 * log[true][fault], -limit, limit))
    for other_true, other in (("stroke", "measured_stroke"), ("damper_force", "measured_damper_force"),
                              ("deck_displacement", "measured_deck_displacement"),
                              ("shaker_acceleration", "measured_shaker_acceleration")):
        if other != measured:
            assert np.array_equal(log[other], log[other_true])


def test_a_yield_force_drift_is_the_damper_with_its_yield_forces_scaled():
    # The independent reference: a damper whose parameters have both yield forces (field-free and at 2 A) times
    # the factor, driven through the same stroke history and currents.
    from twin.plant.faults import Fault, FaultSet
    from twin.plant.mr_damper import MrDamper, MrDamperParameters

    nominal = MrDamperParameters()
    drifting, reference = MrDamper(nominal, sample_period=1e-3), MrDamper(
        MrDamperParameters(maximum_yield_force=0.75 * nominal.maximum_yield_force,
                           field_free_yield_force=0.75 * nominal.field_free_yield_force), sample_period=1e-3)
    untouched = MrDamper(nominal, sample_period=1e-3)
    faults = FaultSet([Fault("yield_force_drift", 1.0, math.inf, factor=0.75, ramp=0.0)], damper=nominal)
    faults.attach_damper(drifting)
    for d in (drifting, reference, untouched):
        d.reset()
    forces = []
    for k in range(3000):
        t = k * 1e-3
        current = faults.command(t, 0.2 + 0.8 * (k // 500 % 2))  # steps of 0.2 A and 1 A
        x, v = 0.015 * math.sin(2 * math.pi * 3 * t), 0.015 * 2 * math.pi * 3 * math.cos(2 * math.pi * 3 * t)
        forces.append((drifting.force(current, x, v), reference.force(current, x, v), untouched.force(current, x, v)))
    forces = np.array(forces)
    before, after = np.arange(3000) < 1000, np.arange(3000) >= 1000
    assert np.array_equal(forces[before, 0], forces[before, 2])  # nominal before the fault
    # After the step: the hysteretic states started from the nominal damper's, then follow the scaled one.
    late = np.arange(3000) >= 1500
    assert np.allclose(forces[late, 0], forces[late, 1], rtol=0, atol=1e-6)
    assert np.max(np.abs(forces[after, 0] - forces[after, 2])) > 5.0
    # A ramp: the factor goes linearly from 1 to 0.75 over ramp_s.
    ramped = FaultSet([Fault("yield_force_drift", 1.0, math.inf, factor=0.75, ramp=2.0)], damper=nominal)
    ramped.attach_damper(drifting)
    ramped.command(2.0, 0.0)
    assert drifting.row[4] == pytest.approx(nominal.field_free_yield_force * 0.875)


def test_contradictory_faults_are_refused_and_the_rest_has_a_stated_precedence():
    stuck_0a = {"kind": "driver_stuck_0A", "start_s": 1.0, "end_s": 5.0}
    with pytest.raises(ParameterError) as error:
        parse_faults([stuck_0a, {"kind": "driver_stuck_2A", "start_s": 4.0}], 10.0)
    message = str(error.value)
    assert "faults[1] = 'driver_stuck_2A' contradicts faults[0] = 'driver_stuck_0A' from 4 s to 5 s" in message
    assert "\n" not in message
    for other in ({"kind": "power_loss", "start_s": 2.0}, {"kind": "driver_stuck_0A", "start_s": 2.0}):
        with pytest.raises(ParameterError, match="contradicts"):
            parse_faults([{"kind": "driver_stuck_2A", "start_s": 1.0}, other], 10.0)
    # One after the other, or agreeing (0 A and 0 A): accepted.
    assert len(parse_faults([stuck_0a, {"kind": "driver_stuck_2A", "start_s": 5.0}], 10.0)) == 2
    assert len(parse_faults([stuck_0a, {"kind": "power_loss", "start_s": 2.0}], 10.0)) == 2
    # An error and a fault that sets the reading: the setter wins whatever the order.
    from twin.plant.faults import FaultSet

    for order in (1, -1):
        faults = parse_faults([{"kind": "lvdt_offset", "start_s": 0.0, "offset_m": 0.003},
                               {"kind": "lvdt_dropout", "start_s": 0.0}][::order], 10.0)
        assert FaultSet(faults).readings(1.0, 1e-3, 0.01, 5.0, 0.1) == (1e-3, 0.0, 5.0, 0.1)


def test_a_power_loss_holds_the_supervisor_in_its_fallback_while_it_lasts():
    # Every reading exactly 0 reads as a deck at rest but for the sensors' missing noise: the supervisor must not
    # return to the law (it did at 15.72 s, 0.72 s after the loss, before the stuck laser was a cause).
    plant, _, _ = _run("fault_power_loss", EARLY + 3.0, start=EARLY)
    supervisor = plant.supervisor
    (time, what, _, _), = supervisor.events
    assert what == "fallback" and EARLY <= time < EARLY + 0.01 and supervisor.fallback
    assert {"stroke stuck", "force stuck", "laser stuck"} <= set(supervisor.causes)
    assert supervisor.source == FALLBACK_SOURCES[0]  # no sensor left: the constant current


@pytest.mark.parametrize("frequency", [2.92, pytest.param(3.3, marks=pytest.mark.slow)])
def test_the_scheduled_fallback_bounds_the_stroke_where_a_constant_friction_let_it_grow(frequency):
    # A stuck LVDT with the constant friction designed for a 5 mm stroke let the stroke reach 57 mm rms at 2.92 Hz
    # (docs/faults.md). Scheduled on the laser, the fallback is the passive TMD of c2 in the describing-function
    # sense: its deck and stroke stay within those of the passive law on the same chain.
    overrides = {"supervisor.design_stroke_m": 0.005, "excitation.frequency_hz": frequency}
    plant, record, _ = _run("fault_lvdt_stuck", 25.0, overrides, start=EARLY)
    assert plant.supervisor.source == FALLBACK_SOURCES[2]
    passive = load_scenario("passive_nominal", {"damper.model": "mr", "excitation.frequency_hz": frequency,
                                                "excitation.amplitude_n": 230.0})
    reference = build_plant(passive).run_excitation(make_excitation(passive), 25.0)
    end = record.time >= 20.0
    assert np.std(record.stroke[end]) < 0.025 and np.std(record.stroke[end]) <= 1.1 * np.std(reference.stroke[end])
    assert np.std(record.deck_displacement[end]) <= 1.1 * np.std(reference.deck_displacement[end])


def test_without_the_schedule_the_fallback_is_the_constant_current_of_the_design_stroke():
    plant, _, commands = _run("fault_lvdt_stuck", 7.0, {"supervisor.scheduled": False}, log_commands=True,
                              start=EARLY)
    supervisor = plant.supervisor
    (time, what, causes, source), = supervisor.events
    assert what == "fallback" and source == FALLBACK_SOURCES[0]
    h = supervisor.sample_period
    ticks = np.round(np.arange(len(commands)) * h, 9)
    assert supervisor.fallback_current == fallback_current(load_scenario("fault_lvdt_stuck"))  # 0.497 A: 20 mm
    assert np.all(np.array(commands)[ticks >= time + h / 2] == supervisor.fallback_current)


def test_a_broken_spring_is_the_device_with_a_quarter_of_k2_less():
    """broken_spring (one of four springs: fraction 0.25) from t = 0 moves the MR-STMD as the same device built with
    0.75 k2 (the passive law through the real MR damper, supervisor off, so that nothing else depends on k2): the
    lost spring's force is taken away between the deck and the mass, unseen by the load cell."""
    from dataclasses import replace

    from twin.engine.factory import make_plant
    from twin.engine.jobs import FrfJob
    from twin.plant.parameters import TmdParameters

    tmd = TmdParameters()
    broken = FrfJob(controller="passive", damper="mr", faults=("broken_spring",), supervisor=False)
    weaker = FrfJob(controller="passive", damper="mr", supervisor=False,
                    tmd=replace(tmd, spring_stiffness=0.75 * tmd.spring_stiffness))
    healthy = FrfJob(controller="passive", damper="mr", supervisor=False)
    records = []
    for job in (broken, weaker, healthy):
        plant = make_plant(job)
        plant.reset()
        records.append(plant.run(2.9, 230.0, 4.0))
    scale = np.max(np.abs(records[1].stroke))
    np.testing.assert_allclose(records[0].stroke, records[1].stroke, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(records[0].damper_force, records[1].damper_force, rtol=0, atol=1e-6)
    assert np.max(np.abs(records[0].stroke - records[2].stroke)) > 0.05 * scale  # and it is not the healthy device


@pytest.mark.parametrize("faults, message", [
    ([{"kind": "broken_spring", "start_s": 1.0, "fraction": 0.0}], "faults[0].fraction = 0 is out of range"),
    ([{"kind": "broken_spring", "start_s": 1.0, "fraction": 1.0}], "faults[0].fraction = 1 is out of range"),
    ([{"kind": "broken_spring", "start_s": 1.0}, {"kind": "broken_spring", "start_s": 2.0}], "the springs set to"),
])
def test_bad_broken_springs_are_one_line_errors(faults, message):
    import re

    with pytest.raises(ParameterError, match=re.escape(message)):
        parse_faults(faults, 10.0)
