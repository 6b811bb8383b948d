"""Scenario files: one-line validation errors, every built-in runs, and the physics of the transient
scenarios (free decay, a bridge whose modal mass changes during the run, the full-scale similitude)."""

import math

import numpy as np
import pytest

import twin.plant.parameters as parameters
from twin.plant import dampers
from twin.studies.run import run_scenario
from twin.engine.factory import build_plant
from twin.plant.scenarios import list_scenarios, load_scenario, parse_scenario
from twin.plant.parameters import ParameterError, den_hartog_damping
from twin.plant.record import SimulationError

BUILT_INS = [name for name, _ in list_scenarios()]


def test_the_built_ins_are_listed_with_a_description():
    assert {"passive_nominal", "c1_near_resonance", "c2_near_resonance", "bridge_drift_passive", "bridge_drift_c2", "bridge_lockin_passive", "bridge_lockin_c2",
            "chirp_passive", "free_decay_locked", "force_history_example", "wolgograd_locked",
            "wolgograd_c2"} <= set(BUILT_INS)
    assert all(description for _, description in list_scenarios())


@pytest.mark.parametrize("name", BUILT_INS)
def test_every_built_in_loads_and_runs_briefly(name):
    scenario = load_scenario(name)
    run = run_scenario(scenario, duration=0.3)
    record = run.record
    assert record.time.size == 300
    assert np.all(np.isfinite(record.deck_displacement)) and np.all(np.isfinite(record.stroke))
    # Something moves: a force acts on the deck or the deck starts displaced.
    assert np.max(np.abs(record.deck_displacement)) > 0


def _minimal(**sections):
    data = {"excitation": {"type": "harmonic", "frequency_hz": 3.0}}
    for key, value in sections.items():
        data[key] = value
    return data


@pytest.mark.parametrize("data, key, allowed", [
    (_minimal(bridge={"modal_mas": 1700.0}), "bridge.modal_mas", "modal_mass"),
    (_minimal(bridge={"damping_ratio": 2.0}), "bridge.damping_ratio", "<= 0.2"),
    (_minimal(bridge={"damping_ratio": 0.0}), "bridge.damping_ratio", "> 0"),
    (_minimal(bridge={"modal_mass": 0.0}), "bridge.modal_mass", "> 0"),
    (_minimal(bridge={"natural_frequency": 0.0}), "bridge.natural_frequency", ">= 0.1"),
    (_minimal(bridge={"natural_frequency": 2.0, "modal_stiffness": 1e6}), "bridge.natural_frequency", "one of them"),
    (_minimal(controller={"name": "passive", "frequency_source": "known"}), "controller.frequency_source",
     "name, design_bridge, damping_gain"),
    (_minimal(controller={"name": "none", "damping_gain": 0.7}), "controller.damping_gain", "name, design_bridge"),
    (_minimal(controller={"design_bridge": "wooden"}), "controller.design_bridge", "nominal, lighter"),
    (_minimal(bridge={"preset": "wooden"}), "bridge.preset", "nominal, lighter, heavier, wolgograd"),
    (_minimal(controller={"damping_gain": "high"}), "controller.damping_gain", "a number"),
    (_minimal(controller={"name": "C4"}), "controller.name", "none, passive, passive_emulated, C1, C2, C3"),
    (_minimal(damper={"residual_force": 2.0}), "damper.residual_force", "0, or controller.name = 'passive_emulated'"),
    (_minimal(damper={"model": "oil"}), "damper.model", "ideal"),
    (_minimal(damper={"residual_force": -1.0}), "damper.residual_force", ">= 0"),
    (_minimal(damper={"current": 1.0}), "damper.current", "residual_force"),
    (_minimal(tmd={"moving_mass": 0.0}), "tmd.moving_mass", "> 0"),
    (_minimal(simulation={"timestep": 0.1}), "simulation.timestep", "<= 0.01"),
    (_minimal(simulation={"rotor_model": "hinge"}), "simulation.rotor_model is no longer a key", "tmd.rotor_model"),
    (_minimal(tmd={"rotor_model": "gear"}), "tmd.rotor_model", "massless, prototype"),
    (_minimal(outputs={"figures": 1}), "outputs.figures", "true, false"),
    (_minimal(duration_s=-1.0), "duration_s", "> 0"),
    (_minimal(seed=1.5), "seed", "an integer"),
    (_minimal(colour="red"), "colour", "duration_s"),
    ({"excitation": {"type": "sawtooth"}}, "excitation.type", "harmonic, stepped_sine, chirp"),
    ({"excitation": {"type": "harmonic"}}, "excitation.frequency_hz", "required: frequency_hz"),
    ({"excitation": {"type": "harmonic", "frequency_hz": 3.0, "end_hz": 3.5}}, "excitation.end_hz", "frequency_hz"),
    ({"excitation": {"type": "chirp", "start_hz": -1.0, "end_hz": 3.0, "sweep_duration_s": 5.0}},
     "excitation.start_hz", "0.1 to 50 Hz"),
    ({"excitation": {"type": "force_history", "file": "nowhere.csv"}}, "excitation.file", "time_s, force_n"),
    (_minimal(bridge={"added_mass_times_s": [0.0, 10.0], "added_mass_kg": [0.0]}), "bridge.added_mass_times_s",
     "as many as"),
    (_minimal(controller={"name": "C2", "frequency_source": "known"}) | {
        "excitation": {"type": "chirp", "start_hz": 2.6, "end_hz": 3.8, "sweep_duration_s": 5.0}},
     "controller.frequency_source", "zero_crossings"),
])
def test_validation_errors_are_one_line_naming_the_key_and_the_allowed_values(data, key, allowed):
    with pytest.raises(ParameterError) as error:
        parse_scenario(data)
    text = str(error.value)
    assert "\n" not in text
    assert key in text and allowed in text


def test_bad_files_and_overrides_are_one_line_errors(tmp_path):
    broken = tmp_path / "broken.toml"
    broken.write_text("duration_s = = 3\n")
    for call, words in ((lambda: load_scenario(broken), "not valid TOML"),
                        (lambda: load_scenario("no_such_scenario"), "passive_nominal"),
                        (lambda: load_scenario("passive_nominal", {"bridge.colour": 1}), "bridge.colour"),
                        (lambda: load_scenario("passive_nominal", {"nowhere.key": 1}), "nowhere.key"),
                        (lambda: load_scenario("passive_nominal", {"controller.damping_gain": -0.5}),
                         "controller.damping_gain = -0.5")):
        with pytest.raises(ParameterError, match=words) as error:
            call()
        assert "\n" not in str(error.value)


def test_dotted_overrides_change_the_plant_and_its_design_unless_a_detuning_is_asked_for():
    base = load_scenario("passive_nominal")
    heavier = base.override({"bridge.modal_mass": 1900.0, "controller.damping_gain": 0.7, "seed": 7})
    assert heavier.bridge.modal_mass == 1900.0 and heavier.bridge.modal_stiffness == base.bridge.modal_stiffness
    assert heavier.design_bridge == heavier.bridge and heavier.designed_for_bridge  # designed for what runs
    c2 = den_hartog_damping(heavier.tmd, heavier.bridge)
    assert heavier.device.viscous_damping == pytest.approx(0.7 * c2, rel=1e-12)
    assert heavier.controller_options["damping_gain"] == 0.7 and heavier.seed == 7
    assert base.bridge.modal_mass == parameters.BRIDGE_PRESETS["nominal"].modal_mass  # the original is unchanged
    detuned = base.override({"bridge.modal_mass": 1900.0, "controller.design_bridge": "nominal"})
    assert detuned.design_bridge == base.design_bridge and not detuned.designed_for_bridge  # asked for
    assert "designed for nominal" in detuned.title


def test_labels_follow_what_ran():
    """--set controller.name=passive on a C2 scenario: titled and summarised as the passive TMD, not by the file's
    C2 description; a key of the file that does not apply to the passive TMD is an error naming those that do."""
    passive = load_scenario("c2_near_resonance", {"controller.name": "passive", "damper.residual_force": 0.0})
    assert passive.controller_label.startswith("passive TMD") and "C2" not in passive.title.split("\n")[0]
    assert "overridden: controller.name = 'passive'" in passive.title and passive.description not in passive.title
    with pytest.raises(ParameterError, match="controller.hysteresis does not apply to controller.name = 'passive'; "
                                             "allowed: name, design_bridge, damping_gain"):
        load_scenario("wolgograd_c2", {"controller.name": "passive", "damper.residual_force": 0.0})


def test_a_bridge_file_and_a_design_file_in_a_scenario(tmp_path):
    from twin.studies.design import design_tmd, design_toml

    bridge = parameters.bridge_from_values("footbridge", 28000.0, 2.1, None, 0.005)
    design = design_tmd(bridge, 0.02, damped_optimum=False)
    (tmp_path / "design.toml").write_text(design_toml(design))
    path = str(tmp_path / "design.toml")
    by_values = load_scenario("passive_nominal", {"tmd.design": path, "bridge.modal_mass": 28000.0,
                                                  "bridge.natural_frequency": 2.1, "bridge.damping_ratio": 0.005})
    by_file = load_scenario("passive_nominal", {"tmd.design": path, "bridge.file": path})  # a design is a bridge file
    for scenario in (by_values, by_file):
        assert scenario.tmd.moving_mass == 560.0 and scenario.tmd.spring_stiffness == design.tmd.spring_stiffness
        assert scenario.device.viscous_damping == pytest.approx(design.passive_damping, rel=1e-12)
        assert scenario.designed_for_bridge
    assert by_file.bridge.name == "footbridge"
    with pytest.raises(ParameterError, match="tmd.design = .* is for the bridge 'footbridge'"):
        load_scenario("passive_nominal", {"tmd.design": path})  # on the nominal bridge
    with pytest.raises(ParameterError, match="bridge.modal_mass = 0 kg is out of range"):
        load_scenario("passive_nominal", {"bridge.file": path, "bridge.modal_mass": 0.0})


def test_a_registered_damper_model_is_accepted_with_its_own_arguments(monkeypatch):
    class DamperWithCurrent(dampers.IdealDamper):
        name = "mr"

        def __init__(self, residual_force: float = 0.0, maximum_current: float = 2.0):
            super().__init__(residual_force)
            self.maximum_current = maximum_current

    monkeypatch.setitem(dampers.DAMPER_MODELS, "mr", DamperWithCurrent)
    scenario = parse_scenario(_minimal(damper={"model": "mr", "maximum_current": 1.5}))
    assert scenario.damper == "mr" and scenario.damper_options == {"maximum_current": 1.5}
    with pytest.raises(ParameterError, match="damper.voltage is an unknown key; allowed: model, residual_force, "
                                             "maximum_current"):
        parse_scenario(_minimal(damper={"model": "mr", "voltage": 1.0}))


def _locked_frequency(scenario, t):
    """Natural frequency of the deck with the MR-STMD locked: sqrt(k1 / (m1(t) + block mass)) / 2 pi."""
    return np.sqrt(scenario.bridge.modal_stiffness / (scenario.modal_mass(t) + scenario.tmd.block_mass)) / (2 * math.pi)


def _zero_crossings(t, x):
    i = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    return t[i] + (t[i + 1] - t[i]) * (-x[i]) / (x[i + 1] - x[i])


def test_free_decay_gives_the_bridge_damping_ratio():
    scenario = load_scenario("free_decay_locked")
    record = run_scenario(scenario).record
    t, x = record.time, record.deck_displacement
    peaks = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])) + 1
    damped_frequency = 1 / np.mean(np.diff(t[peaks]))
    decrement = -np.polyfit(t[peaks], np.log(x[peaks]), 1)[0] / damped_frequency  # per period
    measured = decrement / math.sqrt(4 * math.pi**2 + decrement**2)
    # The locked MR-STMD adds its block's mass (the rotor is in m1): zeta = c1 / (2 sqrt(k1 (m1 + m_block))).
    bridge, block = scenario.bridge, scenario.tmd.block_mass
    expected = bridge.modal_damping / (2 * math.sqrt(bridge.modal_stiffness * (bridge.modal_mass + block)))
    assert expected == pytest.approx(bridge.damping_ratio * math.sqrt(bridge.modal_mass / (bridge.modal_mass + block)))
    # Tolerance 0.2 %: the peak fit over 94 periods; the integrator's own damping at omega h = 0.02 is far below.
    assert measured == pytest.approx(expected, rel=2e-3)
    assert damped_frequency == pytest.approx(_locked_frequency(scenario, 0.0) * math.sqrt(1 - expected**2), rel=1e-3)


def test_free_vibration_follows_a_changing_modal_mass():
    # Snow or a crowd: +501 kg over 30 s (nominal -> heavier bridge); MuJoCo's body mass is changed between steps.
    scenario = load_scenario("free_decay_locked", {"bridge.added_mass_times_s": [5.0, 35.0],
                                                   "bridge.added_mass_kg": [0.0, 501.3], "duration_s": 40.0})
    record = run_scenario(scenario).record
    crossings = _zero_crossings(record.time, record.deck_displacement)
    measured = 1 / np.diff(crossings)
    middle = 0.5 * (crossings[1:] + crossings[:-1])
    expected = _locked_frequency(scenario, middle)
    assert expected.min() < 0.89 * expected.max()  # the frequency really drifts (3.12 -> 2.74 Hz)
    # A period spans a mass change of 0.5 %: its mean frequency is the mid-period one to second order.
    assert np.max(np.abs(measured / expected - 1)) < 1e-3


def test_the_rotor_model_is_a_scenario_key():
    """[tmd] rotor_model: 'massless' (the default, the paper's 2-DOF, no rotor joint) or 'prototype' (the
    assumed rotor on its hinge)."""
    plants = {name: build_plant(load_scenario("passive_nominal", {"tmd.rotor_model": name}))
              for name in ("massless", "prototype")}
    assert load_scenario("passive_nominal").tmd.rotor_model == "massless"
    assert plants["massless"].built.rotor_qpos is None and plants["prototype"].built.rotor_qpos is not None
    assert plants["prototype"].model.nv == plants["massless"].model.nv + 1


def test_a_passive_scenario_with_the_ideal_damper_is_the_classical_tmd():
    """controller 'passive' with the ideal damper: an oil damper 1.0 c2 in the device (continuous), no
    emulation; 'passive_emulated': the damper asked for c2 xdot_d at every tick."""
    classical = load_scenario("passive_nominal")
    c2 = den_hartog_damping(classical.tmd, classical.design_bridge)
    assert classical.classical and classical.device.viscous_damping == pytest.approx(c2)
    assert build_plant(classical).controller.name == "none"
    emulated = load_scenario("passive_nominal", {"controller.name": "passive_emulated"})
    assert not emulated.classical and emulated.device.viscous_damping == 0.0
    assert build_plant(emulated).controller.damping == pytest.approx(c2)


def test_a_displacement_beyond_the_divergence_limit_stops_the_run():
    scenario = load_scenario("free_decay_locked", {"simulation.divergence_limit": 0.005})
    with pytest.raises(SimulationError, match="exceeds 0.005 m"):
        run_scenario(scenario, duration=0.1)


def test_full_scale_wolgograd_twin_is_similar_to_the_prototype():
    # Same mass ratio, damping ratio and Den Hartog tuning, and every MR-STMD quantity scaled: the full-scale
    # response under C2 is the prototype's with lengths x lambda_L and times x lambda_T (a check, free of the paper's numbers, of the
    # scaling and of MuJoCo at 3985 t, 1 ms, strokes near 0.2 m).
    length, period = parameters.WOLGOGRAD_LENGTH_SCALE, parameters.WOLGOGRAD_TIME_SCALE
    full = load_scenario("wolgograd_c2", {"duration_s": 10.0 * period, "outputs.measure_from_s": 0.0})
    assert full.settings.divergence_limit == pytest.approx(9.1)
    prototype = load_scenario("c2_near_resonance", {"duration_s": 10.0, "outputs.measure_from_s": 0.0,
                                                    "excitation.frequency_hz": full.excitation["frequency_hz"] * period})
    big, small = run_scenario(full).record, run_scenario(prototype).record
    window = small.time > 5.0
    scaled = np.interp(small.time[window] * period, big.time, big.deck_displacement) / length
    amplitude = np.max(np.abs(small.deck_displacement[window]))
    # 1 %: the same 1 ms step is 7x finer against the full-scale period (the control force's zero-order hold
    # lags h/2, omega h / 2 = 0.01 rad on the prototype); measured 0.44 % on x1.
    assert np.max(np.abs(scaled - small.deck_displacement[window])) < 0.01 * amplitude
    assert np.max(np.abs(big.stroke)) / length == pytest.approx(np.max(np.abs(small.stroke)), rel=0.01)


def test_the_real_mr_damper_runs_through_force_tracking_and_sensors():
    """``[damper] model = "mr"``: the scenario's force law is wrapped in the experiments' force tracking,
    the MR damper gets the control tick, and the controller sees the seeded, noisy sensors, not the truth;
    the damper's force stays within its yield force plus its viscous part (it saturates, docs/model.md §1)."""
    from controllers.force_tracking import ForceTrackingController
    from twin.plant.mr_damper import MrDamper
    from twin.engine.factory import build_plant
    from twin.plant.scenarios import make_excitation

    scenario = load_scenario("c2_mr_damper", {"duration_s": 3.0, "outputs.measure_from_s": 0.0})
    plant = build_plant(scenario)
    assert isinstance(plant.controller, ForceTrackingController) and isinstance(plant.damper, MrDamper)
    assert plant.damper.sample_period == scenario.settings.control_period
    assert plant.sensors is not None and plant.sensors.seed == scenario.seed
    record = plant.run_excitation(make_excitation(scenario), 3.0)
    p = plant.damper.parameters
    bound = p.maximum_yield_force + p.viscous_damping * np.abs(record.stroke_velocity).max()
    assert 5.0 < np.abs(record.damper_force).max() <= bound
    # the measurement the controller last saw differs from the true stroke by the LVDT's noise only
    error = abs(plant.measurements.stroke - record.stroke[-1])
    assert 0 < error < 10 * scenario.sensors["stroke_noise"] + np.abs(record.stroke_velocity).max() * 1e-3


def test_mr_damper_and_sensor_keys_are_checked():
    with pytest.raises(ParameterError) as error:
        load_scenario("c2_mr_damper", {"damper.coil_resistance": 3.0})
    assert "maximum_current" in str(error.value) and "damper.coil_resistance" in str(error.value)
    with pytest.raises(ParameterError) as error:
        load_scenario("c2_mr_damper", {"sensors.lvdt_noise": 1e-6})
    assert "stroke_noise" in str(error.value) and "\n" not in str(error.value)

