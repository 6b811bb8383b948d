"""Reliability, class 3: no silently wrong numbers.

Each test checks behaviour a user sees: a sweep recomputes what changed, a run leaving the MR-STMD's travel
or the sampled band ends with one line, meaningless inputs are one-line errors naming the allowed range, and
the environment rejects actions that do not match its spec.
"""

import math
import re

import numpy as np
import pytest

from twin.plant.parameters import ParameterError
from twin.studies.sweep import load_sweep, point_inputs, point_key, run_sweep

SCENARIO = """
description = "sweep cache test"
duration_s = 1.0
[controller]
name = "passive"
[excitation]
type = "harmonic"
frequency_hz = {frequency}
amplitude_n = 230.0
"""


def _sweep(path, out):
    return run_sweep(load_sweep(str(path), grid=["controller.damping_gain=1.0,0.7"]), out)


# --- 1. stale sweep cache ---------------------------------------------------------------------------------

def test_a_changed_scenario_file_is_recomputed_and_an_unchanged_one_reused(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text(SCENARIO.format(frequency=3.0))
    first = _sweep(scenario, tmp_path / "out")
    assert (first.computed, first.reused) == (2, 0)
    again = _sweep(scenario, tmp_path / "out")
    assert (again.computed, again.reused) == (0, 2)
    assert [r["results"] for r in again.rows] == [r["results"] for r in first.rows]
    scenario.write_text(SCENARIO.format(frequency=2.8))
    changed = _sweep(scenario, tmp_path / "out")
    assert (changed.computed, changed.reused) == (2, 0)
    for old, new in zip(first.rows, changed.rows):
        assert old["parameters"] == new["parameters"] and old["key"] != new["key"]
        # 2.8 Hz is off the passive TMD's lower peak (3.0 Hz): the deck moves less in the first second.
        assert new["results"]["max_abs_x1_m"] != pytest.approx(old["results"]["max_abs_x1_m"], rel=1e-3)


def test_a_changed_force_history_changes_the_key(tmp_path):
    csv = tmp_path / "f.csv"
    csv.write_text("time_s,force_n\n0,0\n0.5,10\n1,0\n")
    scenario = tmp_path / "s.toml"
    scenario.write_text('duration_s = 1.0\n[excitation]\ntype = "force_history"\nfile = "f.csv"\n')
    parameters = {"scenario": str(scenario)}
    before = point_key("scenario", parameters, point_inputs("scenario", parameters))
    csv.write_text("time_s,force_n\n0,0\n0.5,20\n1,0\n")
    after = point_key("scenario", parameters, point_inputs("scenario", parameters))
    assert before != after


def test_frf_point_keys_are_unchanged():
    """The built-in robustness sweep stays resumable: an 'frf' point has no inputs beyond its parameters,
    and its key is the hash it had before (format 1)."""
    parameters = {"bridge": "nominal", "controller": "passive", "df": 0.05}
    assert point_inputs("frf", parameters) is None
    assert point_key("frf", parameters) == point_key("frf", parameters, None)
    import hashlib
    import json
    text = json.dumps({"format": 1, "kind": "frf", "parameters": parameters}, sort_keys=True)
    assert point_key("frf", parameters) == hashlib.sha256(text.encode()).hexdigest()[:20]


# --- 2. the MR-STMD's travel ------------------------------------------------------------------------------

def test_inside_the_travel_the_stroke_scales_linearly_and_beyond_it_the_run_ends():
    """Within the travel the twin is linear (the stroke doubles with Fw); 4600 N on the nominal bridge (a
    740 mm stroke before) is held by the end stops, and without them (tmd.end_stops = false) ends with one line
    naming the time and the stroke, in the MuJoCo twin and in the modal plant."""
    from dataclasses import replace

    from twin.engine.jobs import FrfJob
    from twin.engine.factory import make_plant
    from twin.plant.parameters import TmdParameters
    from twin.plant.record import SimulationError

    strokes = []
    for force in (230.0, 460.0):
        plant = make_plant(FrfJob(force_amplitude=force))
        plant.reset()
        strokes.append(np.max(np.abs(plant.run(3.0, force, 3.0).stroke)))
    assert 0.01 < strokes[0] < 0.11 and strokes[1] == pytest.approx(2 * strokes[0], rel=1e-6)
    for name in ("twin", "modal"):
        plant = make_plant(FrfJob(force_amplitude=4600.0, plant=name))
        plant.reset()
        held = plant.run(3.0, 4600.0, 5.0)
        assert 0.11 < np.max(np.abs(held.stroke)) < 1.1 * 0.11 and np.max(held.stop_force) > 0
        plant = make_plant(FrfJob(force_amplitude=4600.0, plant=name, tmd=replace(TmdParameters(), end_stops=False)))
        plant.reset()
        with pytest.raises(SimulationError) as error:
            plant.run(3.0, 4600.0, 5.0)
        text = str(error.value)
        assert "\n" not in text and re.search(r"left its travel at 3 Hz( \(modal model\))? at t = 0\.72\d s", text)
        assert "exceeds tmd.travel = 0.11 m" in text and "|stroke x_d| = 0.11" in text


def test_a_sweep_point_in_contact_has_numbers_and_one_that_diverges_is_nan_with_the_error_in_every_engine(tmp_path):
    """1500 N near 3 Hz drives the MR-STMD into its end stops: every engine gives the same points, those in contact
    flagged, and the sweep point its numbers; 30 kN drives the deck beyond the divergence limit: the error in every
    engine, and the sweep point NaN with the error's text."""
    from twin.engine.jobs import FrfJob, run_frf
    from twin.plant.record import SimulationError
    from twin.studies.sweep import frf_point

    job = FrfJob(force_amplitude=1500.0, fmin=2.9, fmax=3.1, df=0.1)
    results = [run_frf(job, engine=engine, progress=False) for engine in ("batch", "plant")]
    assert [p.stop_contacts for p in results[0].points] == [p.stop_contacts for p in results[1].points]
    assert results[0].contact_points >= 1 and [row["in_contact"] for row in results[0].rows()] == [
        p.stop_contacts > 0 for p in results[0].points]
    assert results[0].maximum.amplitude_ratio == results[1].maximum.amplitude_ratio
    result = frf_point({"force_amplitude": 1500.0, "fmin": 2.9, "fmax": 3.1, "df": 0.1, "refined_peaks": 0})
    assert math.isfinite(result["max_amplitude_ratio"]) and "error" not in result
    diverging = FrfJob(force_amplitude=3e4, fmin=2.9, fmax=3.1, df=0.1)
    for engine in ("batch", "plant"):
        with pytest.raises(SimulationError, match=r"diverged .*at t = .* \|deck displacement x1\| = 1 m exceeds 1 m"):
            run_frf(diverging, engine=engine, progress=False)
    result = frf_point({"force_amplitude": 3e4, "fmin": 2.9, "fmax": 3.1, "df": 0.1, "refined_peaks": 0})
    assert math.isnan(result["max_amplitude_ratio"]) and "diverged" in result["error"]


def test_the_travel_is_a_scenario_key_and_scaled_for_the_full_scale_preset():
    from twin.plant.parameters import PROTOTYPE_TRAVEL, WOLGOGRAD_LENGTH_SCALE, WOLGOGRAD_TMD, TmdParameters
    from twin.studies.run import run_scenario
    from twin.plant.scenarios import load_scenario
    from twin.plant.record import SimulationError

    assert TmdParameters().travel == PROTOTYPE_TRAVEL == 0.11
    assert WOLGOGRAD_TMD.travel == pytest.approx(0.11 * WOLGOGRAD_LENGTH_SCALE) and WOLGOGRAD_TMD.travel > 0.2
    with pytest.raises(ParameterError, match=r"^tmd.travel = 0.3 m is out of range; allowed: > 0 and <= 0.22 m$"):
        load_scenario("passive_nominal", {"tmd.travel": 0.3})
    # The built-in run strokes about 20 mm: with a 5 mm travel and no end stops it ends, with the default it does not.
    short = load_scenario("passive_nominal", {"duration_s": 1.0, "outputs.measure_from_s": 0.0, "tmd.travel": 0.005,
                                              "tmd.end_stops": False})
    with pytest.raises(SimulationError, match=r"exceeds tmd.travel = 0.005 m"):
        run_scenario(short)
    run_scenario(load_scenario("passive_nominal", {"duration_s": 1.0, "outputs.measure_from_s": 0.0}))


# --- 3. frequencies the step cannot resolve ---------------------------------------------------------------

def test_the_frf_band_is_bounded_by_the_control_tick_and_a_lowest_frequency(tmp_path, capsys):
    """1000 Hz at the 1 ms tick (one tick per period) returned 'steady' points with 8e-9 N at the deck; now
    the band is 0.1 Hz to 1 / (20 ticks) = 50 Hz, scaled with the tick, and the full-scale bridge passes."""
    from twin.cli import main
    from twin.engine.jobs import FrfJob
    from twin.plant.parameters import SimulationSettings, excitation_frequency_range

    assert excitation_frequency_range(1e-3) == (0.1, 50.0)
    out = tmp_path / "never"
    assert main(["frf", "--fmin", "1000", "--fmax", "1000.5", "--df", "1", "--out", str(out)]) == 2
    assert main(["frf", "--fmin", "0.01", "--fmax", "0.5", "--df", "0.1", "--out", str(out)]) == 2
    errors = capsys.readouterr().err.splitlines()
    assert len(errors) == 2 and not out.exists()
    assert "fmin = 1000 Hz is out of range; allowed: 0.1 to 50 Hz" in errors[0]
    assert "fmin = 0.01 Hz is out of range; allowed: 0.1 to 50 Hz" in errors[1]
    with pytest.raises(ParameterError, match=r"^fmax = 6 Hz is out of range; allowed: 0.1 to 5 Hz"):
        FrfJob(fmin=2.6, fmax=6.0, settings=SimulationSettings(timestep=1e-3, control_period=1e-2))
    FrfJob(fmin=2.6, fmax=50.0, df=1.0)
    from twin.plant.parameters import WOLGOGRAD_BRIDGE, default_frequency_range
    low, high = default_frequency_range(WOLGOGRAD_BRIDGE)
    FrfJob(fmin=low, fmax=high)


@pytest.mark.parametrize("excitation, key", [
    ({"type": "harmonic", "frequency_hz": 60.0}, "excitation.frequency_hz = 60 Hz"),
    ({"type": "harmonic", "frequency_hz": 0.05}, "excitation.frequency_hz = 0.05 Hz"),
    ({"type": "stepped_sine", "frequencies_hz": [3.0, 51.0], "dwell_s": 1.0}, "excitation.frequencies_hz = 51 Hz"),
    ({"type": "chirp", "start_hz": 0.01, "end_hz": 3.0, "sweep_duration_s": 1.0}, "excitation.start_hz = 0.01 Hz"),
    ({"type": "chirp", "start_hz": 3.0, "end_hz": 80.0, "sweep_duration_s": 1.0}, "excitation.end_hz = 80 Hz"),
    ({"type": "frequency_drift", "times_s": [0.0, 1.0], "frequencies_hz": [3.0, 0.0001]},
     "excitation.frequencies_hz = 0.0001 Hz"),
])
def test_every_scenario_excitation_is_bounded(excitation, key):
    from twin.plant.scenarios import parse_scenario

    with pytest.raises(ParameterError, match=re.escape(key) + r" is out of range; allowed: 0.1 to 50 Hz \(at least "
                                               r"20 control ticks"):
        parse_scenario({"excitation": excitation})


def test_the_band_follows_the_scenarios_control_tick_and_the_bridge_it_follows():
    from twin.plant.scenarios import load_scenario, parse_scenario

    slow_tick = {"simulation": {"timestep": 1e-3, "control_period": 5e-3}}
    with pytest.raises(ParameterError, match=r"frequency_hz = 12 Hz is out of range; allowed: 0.1 to 10 Hz"):
        parse_scenario({"excitation": {"type": "harmonic", "frequency_hz": 12.0}} | slow_tick)
    parse_scenario({"excitation": {"type": "harmonic", "frequency_hz": 9.0}} | slow_tick)
    load_scenario("wolgograd_c2")  # 0.4466 Hz
    # A force locked in to a bridge stiffened to 60 Hz: the followed frequency is checked too.
    with pytest.raises(ParameterError, match=r"frequencies_hz = 60 Hz is out of range"):
        load_scenario("bridge_lockin_passive", {"bridge.modal_stiffness": 1681.0 * (2 * math.pi * 60.0) ** 2,
                                                "bridge.added_mass_kg": [0.0, 0.0]})


def test_the_environment_and_the_view_are_bounded_too():
    from twin.env import make
    from twin.outputs.view import ViewScenario

    with pytest.raises(ParameterError, match=r"^frequency_hz = 200 Hz is out of range; allowed: 0.1 to 50 Hz"):
        make(frequency_hz=200.0)
    with pytest.raises(ParameterError, match=r"^frequency_band low = 0.01 Hz is out of range"):
        make(frequency_band=(0.01, 3.0))
    with pytest.raises(ParameterError, match=r"^frequency_hz = 99 Hz is out of range; allowed: 0.1 to 50 Hz"):
        ViewScenario(frequency_hz=99.0)


# --- 4. physically meaningless inputs ---------------------------------------------------------------------

def test_a_one_or_two_point_frf_is_refused_by_twin_frf(tmp_path, capsys):
    from twin.cli import main

    out = tmp_path / "never"
    assert main(["frf", "--fmin", "2.9", "--fmax", "3.1", "--df", "1", "--out", str(out)]) == 2
    assert main(["frf", "--fmin", "2.9", "--fmax", "3.0", "--df", "0.1", "--out", str(out)]) == 2
    errors = capsys.readouterr().err.splitlines()
    assert len(errors) == 2 and not out.exists()
    assert "df = 1 Hz is out of range; allowed: <= (fmax - fmin) / 2 = 0.1 Hz (an FRF needs at least 3 grid " \
           "points; the band gives 1)" in errors[0]
    assert "the band gives 2" in errors[1]


def test_the_residual_force_is_bounded_by_the_rated_force():
    """10 kN of residual force on a 26 kg mass was accepted; F0 is the damper's force at zero current, so at
    most its rated force at the mass: 40 N for the prototype, 40 N x the force scale at full scale."""
    from twin.env import make
    from twin.engine.jobs import FrfJob
    from twin.plant.parameters import WOLGOGRAD_FORCE_SCALE, WOLGOGRAD_TMD
    from twin.plant.scenarios import load_scenario

    line = r"residual_force = 10000 N is out of range; allowed: >= 0 and <= 40 N \(the MR damper's rated force"
    with pytest.raises(ParameterError, match="^" + line):
        FrfJob(residual_force=1e4)
    with pytest.raises(ParameterError, match="^damper." + line):
        load_scenario("c2_near_resonance", {"damper.residual_force": 1e4})
    with pytest.raises(ParameterError, match="^controller." + line):
        load_scenario("c2_near_resonance", {"controller.residual_force": 1e4})
    with pytest.raises(ParameterError, match="^" + line):
        make(residual_force=1e4)
    FrfJob(controller="C2", residual_force=40.0)
    assert WOLGOGRAD_TMD.rated_force == pytest.approx(40.0 * WOLGOGRAD_FORCE_SCALE)
    load_scenario("wolgograd_c2")  # F0 = 880 N, below the full-scale 17.6 kN
    with pytest.raises(ParameterError, match=r"<= 20 N"):
        load_scenario("c2_near_resonance", {"tmd.rated_force": 20.0, "damper.residual_force": 30.0})


def test_a_measure_window_after_the_end_is_an_error_on_load(tmp_path, capsys):
    from twin.cli import main
    from twin.studies.run import measures, run_scenario
    from twin.plant.scenarios import load_scenario

    with pytest.raises(ParameterError, match=r"^outputs.measure_from_s = 40 s is out of range; allowed: 0 to 1.999 s"):
        load_scenario("passive_nominal", {"duration_s": 2.0})
    with pytest.raises(ParameterError, match=r"^outputs.measure_from_s = 60 s is out of range"):
        load_scenario("passive_nominal", {"outputs.measure_from_s": 60.0})
    out = tmp_path / "never"
    assert main(["run", "passive_nominal", "--duration", "2", "--out", str(out)]) == 2
    assert "outputs.measure_from_s = 40 s is out of range" in capsys.readouterr().err and not out.exists()
    # The measures are taken over the window asked for, never silently from 0.
    scenario = load_scenario("passive_nominal", {"duration_s": 2.0, "outputs.measure_from_s": 1.0})
    run = run_scenario(scenario)
    m = measures(run)
    late = run.record.time >= 1.0
    assert m["window_start_s"] == pytest.approx(1.0)
    assert m["max_abs_x1_m"] == pytest.approx(np.max(np.abs(run.record.deck_displacement[late])))
    with pytest.raises(ParameterError, match="measure_from_s = 40 s is out of range for this run"):
        measures(run_scenario(load_scenario("passive_nominal"), duration=0.1))


# --- 5. the environment's actions -------------------------------------------------------------------------

@pytest.mark.parametrize("action", [[np.nan], np.nan, None, [np.inf], [1.0, 2.0], np.zeros((1, 1)), [], "5",
                                    [True]])
def test_the_environment_rejects_actions_that_do_not_match_its_spec(action):
    from twin.env import make

    env = make(plant="modal", frequency_hz=3.0, episode_duration=1.0)
    env.reset()
    time = env.plant.time
    with pytest.raises(ValueError, match=r"^action .* does not match the action spec BoundedArray\(shape=\(1,\)"):
        env.step(action)
    assert env.plant.time == time  # nothing ran


def test_the_environment_takes_a_scalar_or_a_one_element_array_and_clips_finite_actions():
    """A scalar and a shape-(1,) array act the same; a finite action beyond the bounds is clipped (40 N)."""
    from twin.env import make

    steps = {}
    for name, action in (("scalar", 25.0), ("array", np.array([25.0])), ("list", [25.0]), ("big", [1e6]),
                         ("rated", 40.0)):
        env = make(plant="modal", frequency_hz=3.0, episode_duration=1.0)
        env.reset()
        for _ in range(50):
            timestep = env.step(action)
        steps[name] = (env.controller.command, timestep.observation["stroke"])
    assert steps["scalar"] == steps["array"] == steps["list"]
    assert steps["big"] == steps["rated"] and steps["big"][0] == 40.0
