"""twin sensitivity (twin.studies.sensitivity): the variants, the physics a variant changes, the table, the
command line's bad input and a small quick run."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import fields, replace

import numpy as np
import pytest

from twin.cli import main
from twin.engine.measured import bingham_identified_from, bingham_model
from twin.plant.mr_damper import MrDamper, MrDamperParameters
from twin.plant.parameters import ParameterError
from twin.studies import sensitivity
from twin.studies.sensitivity import (CSV_COLUMNS, HEADLINES, base_damper, base_value, parabolic_peak, sensitivity_rows,
                                      varied_damper, variants)
from twin.studies.sensitivity_settings import BY_NAME, PARAMETER_NAMES, VARIED, SensitivityRun


@pytest.mark.parametrize("variation", [0.5, 0.2])
def test_each_variant_scales_one_parameter_by_exactly_one_plus_or_minus_v_and_keeps_the_others(variation):
    """Every parameter appears at (1 - v) and (1 + v) x its base (every play width for the remanence), each row's base
    damper once (the nominal, or the nominal with the parameter's option on at its typical values), and no other
    field of MrDamperParameters moves from the row's base."""
    nominal = MrDamperParameters()
    found = {v.key: v for v in variants(SensitivityRun(variation=variation))}
    assert found["nominal"].damper == nominal
    options = {p.option for p in VARIED if p.option}
    assert len(found) == 1 + len(options) + 2 * len(VARIED)
    for varied in VARIED:
        base = found[varied.base_rule].damper
        assert base == replace(nominal, **dict(varied.option))
        for factor in (1 - variation, 1 + variation):
            damper = found[f"{varied.name} x{factor:g}"].damper
            for f in fields(MrDamperParameters):
                value, before = getattr(damper, f.name), getattr(base, f.name)
                if f.name != varied.name:
                    assert value == before, (varied.name, f.name)
                elif f.name == "remanence_widths":
                    assert value == tuple(factor * w for w in before)
                else:
                    assert value == factor * before and before != 0


def test_an_option_off_by_default_varies_about_its_typical_value_with_the_whole_option_on():
    """The field lag, the thermal state and the remanence growth default to 0 (off): their base is the typical value
    of docs/mr_damper_and_experiments.md, and a thermal coefficient varies with the thermal state on."""
    assert base_value(BY_NAME["field_time_constant"]) == 5e-3
    assert base_value(BY_NAME["remanence_growth_current"]) == 0.8
    thermal = base_damper(BY_NAME["viscosity_temperature_coefficient"])
    assert (thermal.thermal_capacity, thermal.thermal_conductance, thermal.yield_force_temperature_coefficient,
            thermal.viscosity_temperature_coefficient) == (1000.0, 1.0, -0.002, -0.02)
    assert base_damper(BY_NAME["preyield_stiffness"]) == MrDamperParameters()


def test_the_parameters_asked_for_run_in_the_table_s_order_and_an_unknown_one_is_refused_naming_the_allowed():
    assert SensitivityRun(parameters="driver_slew_rate, preyield_stiffness").parameters == (
        "preyield_stiffness", "driver_slew_rate")
    assert SensitivityRun().parameters == PARAMETER_NAMES == tuple(p.name for p in VARIED)
    with pytest.raises(ParameterError, match="'stiffness' is unknown; allowed: preyield_stiffness, viscous_damping"):
        SensitivityRun(parameters=("stiffness",))
    for bad in (0, 1, 1.5, -0.1, math.nan, True):
        with pytest.raises(ParameterError, match="allowed: 0 < variation < 1"):
            SensitivityRun(variation=bad)


def test_the_tracking_model_is_nominal_or_identified():
    assert SensitivityRun().tracking_model == "nominal"
    with pytest.raises(ParameterError, match="tracking_model = 'own' is unknown; allowed: nominal, identified"):
        SensitivityRun(tracking_model="own")


def test_the_bingham_model_identified_from_a_variant_holds_inside_the_block_only():
    """Inside bingham_identified_from the force tracking's model is the variant's: with half the saturation current
    the yield force saturates sooner (F_y = F_y0 + (F_ymax - F_y0) tanh(|m| / m_sat) / tanh(m_2A / m_sat)), so the
    Coulomb force at 0.3 A is higher, while at 2 A both give F_ymax = 40 N (the Dahl force yielded at the zero
    crossing of a 10 mm stroke: within 1 %). After the block the prototype's model is back."""
    prototype = bingham_model()
    variant = varied_damper(BY_NAME["saturation_current"], 0.5)
    with bingham_identified_from(variant) as identified:
        assert bingham_model() is identified
    assert bingham_model() is prototype
    at = dict(zip(identified.currents, identified.coulomb_forces)), dict(zip(prototype.currents,
                                                                           prototype.coulomb_forces))
    assert at[0][0.3] > at[1][0.3] + 5.0
    assert at[0][2.0] == pytest.approx(40.0, rel=1e-2) and at[1][2.0] == pytest.approx(40.0, rel=1e-2)
    assert identified.viscous_damping == pytest.approx(2.5, rel=5e-2)


def _virgin_branch(parameters: MrDamperParameters, current: float, strokes: np.ndarray) -> tuple[np.ndarray, float]:
    """The damper's force along a rising stroke from rest at a constant current, the current held first at rest
    until the coil and the plays have settled; stroke velocity given as 0, so the force is the hysteretic F_h."""
    damper = MrDamper(parameters)
    for _ in range(200):  # 0.2 s at rest: the driver's lag and slew are long over, F_h stays 0 (no stroke)
        damper.force(current, 0.0, 0.0)
    forces = np.array([damper.force(current, float(x), 0.0) for x in strokes])
    return forces, damper.yield_force


@pytest.mark.parametrize("factor", [0.5, 1.0, 1.5])
def test_a_pre_yield_variant_builds_up_its_force_as_dahl_s_closed_form_with_the_scaled_stiffness(factor):
    """Dahl's element (exponent 1) from F_h = 0 on a rising stroke: F_h(x) = F_y (1 - exp(-k_pre x / F_y)), exact
    over any stroke increment (docs/mr_damper_and_experiments.md, step 4); the variant's k_pre is 1e5 x factor."""
    variant = varied_damper(BY_NAME["preyield_stiffness"], factor)
    strokes = np.linspace(0.0, 2e-3, 41)[1:]
    forces, fy = _virgin_branch(variant, 1.0, strokes)
    stiffness = 100e3 * factor
    assert forces == pytest.approx(fy * (1 - np.exp(-stiffness * strokes / fy)), rel=1e-12, abs=1e-12)
    # the stiffer element reaches 63 % of F_y at x = F_y / k_pre
    assert np.interp(fy / stiffness, strokes, forces) == pytest.approx((1 - math.exp(-1)) * fy, rel=2e-2)


def test_a_viscous_variant_adds_its_scaled_slope_to_a_yielded_force():
    """Yielded (the stroke far past the pre-yield range), the force is F_y + c_visc xdot_d: two velocities at the
    same state differ by c_visc (1 +- v) times their difference."""
    for factor in (0.5, 1.5):
        variant = varied_damper(BY_NAME["viscous_damping"], factor)
        damper = MrDamper(variant)
        for k in range(300):
            damper.force(0.5, 1e-4 * k, 0.1)  # 30 mm of rising stroke: yielded
        state = damper.state.copy()
        slow = damper.force(0.5, 1e-4 * 300, 0.05)
        damper.state[:] = state
        fast = damper.force(0.5, 1e-4 * 300, 0.15)
        assert (fast - slow) / 0.1 == pytest.approx(2.5 * factor, rel=1e-12)


def test_a_remanence_variant_scales_the_0a_force_after_a_high_current_as_the_play_operators_say():
    """After 2 A and back to 0 A each play keeps +w_j, so the magnetisation is the mean width: the variant's
    magnetisation at 0 A is (1 +- v) x 0.06 A (Prandtl-Ishlinskii with equal weights)."""
    for factor in (0.5, 1.5):
        damper = MrDamper(varied_damper(BY_NAME["remanence_widths"], factor))
        for current in [2.0] * 200 + [0.0] * 200:
            damper.force(current, 0.0, 0.0)
        assert damper.magnetisation == pytest.approx(factor * 0.06, rel=1e-12)


def test_the_parabolic_peak_is_exact_for_a_parabola_and_says_when_the_maximum_is_at_the_window_s_edge():
    f = np.linspace(2.9, 3.06, 9)
    frequency, value, inside = parabolic_peak(f, 7.0 - 40.0 * (f - 2.987) ** 2)
    assert inside and frequency == pytest.approx(2.987, abs=1e-12) and value == pytest.approx(7.0, abs=1e-12)
    frequency, value, inside = parabolic_peak(f, f)
    assert not inside and frequency == f[-1] and value == f[-1]


def _evaluation(scale: float) -> dict:
    return {"headlines": {h.key: scale * (i + 1) for i, h in enumerate(HEADLINES)},
            "details": {"fte_b_n": {"fte_a_nominal": 0.5, "fte_a_heavier": 0.5}, "peak_inside_window": {"lighter C1": True}}}


def test_the_table_has_one_row_per_parameter_and_headline_with_the_changes_in_percent():
    run = SensitivityRun(parameters=("saturation_current",), variation=0.25)
    found = {"nominal": _evaluation(1.0), "saturation_current x0.75": _evaluation(0.9),
             "saturation_current x1.25": _evaluation(1.2)}
    rows = sensitivity_rows(run, found)
    assert [r["headline"] for r in rows] == [h.key for h in HEADLINES]
    for i, row in enumerate(rows):
        assert tuple(row) == CSV_COLUMNS
        assert (row["base_value"], row["low_value"], row["high_value"]) == pytest.approx((0.8, 0.6, 1.0))
        assert (row["value_at_low"], row["nominal_value"], row["value_at_high"]) == pytest.approx(
            (0.9 * (i + 1), i + 1, 1.2 * (i + 1)))
        assert (row["change_low_percent"], row["change_high_percent"]) == pytest.approx((-10.0, 20.0))
        assert row["run"] == "full run"


def test_a_conclusion_is_robust_only_when_it_holds_for_every_variant():
    found = {"nominal": _evaluation(1.0), "a x0.5": _evaluation(1.0)}
    found["a x0.5"]["headlines"]["c2_lead_heavier"] = -1.0
    ideal = {"passive_lower_peak": 1.0, "passive_upper_peak": 2.0}
    result = {c["conclusion"]: c for c in sensitivity.conclusions(found, ideal)}
    heavier = result["C2 lowers C1's maximum on the heavier bridge (lead > 0)"]
    assert heavier["holds_at_nominal"] and not heavier["robust"] and heavier["fails_for"] == ["a x0.5"]
    assert result["C2 lowers C1's maximum on the lighter bridge (lead > 0)"]["robust"]
    # the headlines of _evaluation: FTE(a) 5 and 6 N against FTE(b) 0.5 N; lower peak 1 below upper peak 2
    assert result["the force tracking error is mostly of type (a), at the stroke extremes (FTE(a) > FTE(b), "
                  "both cases)"]["robust"]
    assert not result["the emulated passive TMD's lower peak is its higher one (the hysteresis detunes it)"][
        "holds_at_nominal"]


@pytest.mark.parametrize("argv, message", [
    (["--parameters", "preyield_stiffness,slew"], "'slew' is unknown; allowed: preyield_stiffness"),
    (["--variation", "1"], "variation = 1.0 is out of range; allowed: 0 < variation < 1"),
    (["--variation", "0"], "variation = 0.0 is out of range"),
    (["--variation", "nan"], "variation = nan is out of range"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_on_disk(tmp_path, capsys, argv, message):
    out = tmp_path / "sens"
    assert main(["sensitivity", *argv, "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert message in error and error.count("\n") == 1
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_the_outputs_are_written_atomically_with_the_table_s_columns_and_a_quick_run_says_so(tmp_path, monkeypatch):
    """The writing path with the evaluation replaced (the physics is tested above and in the slow run below):
    sensitivity.csv's columns, summary.json's label, tornado.png; an error while writing leaves nothing."""
    def fake(run, dampers, progress=False):
        return [_evaluation(1.0 + 0.1 * i) for i in range(len(dampers))], {"passive_lower_peak": 1.0,
                                                                          "passive_upper_peak": 2.0}
    monkeypatch.setattr(sensitivity, "evaluate", fake)
    run = SensitivityRun(quick=True, parameters=("preyield_stiffness", "driver_slew_rate"))
    summary = sensitivity.run_sensitivity(tmp_path / "s", run, verbose=False)
    assert sorted(p.name for p in (tmp_path / "s").iterdir() if not p.name.startswith(".")) == [
        "sensitivity.csv", "summary.json", "tornado.png"]
    with open(tmp_path / "s" / "sensitivity.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0]) == CSV_COLUMNS and len(rows) == 2 * len(HEADLINES)
    assert {row["run"] for row in rows} == {"quick run"}
    assert json.loads((tmp_path / "s" / "summary.json").read_text())["run"]["label"] == "quick run"
    assert summary["run"]["quick"] and len(summary["variants"]) == 5

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")
    monkeypatch.setattr(sensitivity, "tornado_figure", broken)
    with pytest.raises(RuntimeError):
        sensitivity.run_sensitivity(tmp_path / "t", run, verbose=False)
    assert not (tmp_path / "t").exists()


@pytest.mark.slow
def test_a_small_quick_run_through_the_command_line(tmp_path, capsys):
    """One parameter, quick dwells, three-point windows: the nominal and its two variants in one batch. The
    nominal damper's headlines are those of twin experiment's chain: C2 lowers C1's maximum on both detuned
    bridges (docs/mr_damper_and_experiments.md), the force tracking error is mostly FTE(a).

    One batch thread (--workers 1): the batch's numbers do not depend on its threads (tests/test_batch.py: two
    threads reproduce the single plant's loop), and a second thread adds CPU to this run without shortening it by
    much (the real damper's chain is stepped in Python between the batch's steps)."""
    out = tmp_path / "quick"
    assert main(["sensitivity", "--quick", "--parameters", "viscous_damping", "--df", "0.04", "--workers", "1",
                 "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["run"]["label"] == "quick run" and "quick run" in capsys.readouterr().out
    nominal = summary["variants"]["nominal"]["headlines"]
    assert nominal["c2_lead_lighter"] > 0 and nominal["c2_lead_heavier"] > 0
    assert nominal["fte_a_heavier"] > summary["variants"]["nominal"]["details"]["fte_b_n"]["fte_a_heavier"]
    with open(out / "sensitivity.csv") as handle:
        assert len(list(csv.DictReader(handle))) == len(HEADLINES)


def test_the_tornado_has_one_panel_per_headline_with_the_largest_swing_on_top_about_the_nominal_value():
    run = SensitivityRun(parameters=("preyield_stiffness", "saturation_current", "driver_slew_rate"))
    found = {"nominal": _evaluation(1.0)}
    for name, swing in (("preyield_stiffness", 0.1), ("saturation_current", 0.3), ("driver_slew_rate", 0.01)):
        found[f"{name} x0.5"], found[f"{name} x1.5"] = _evaluation(1.0 - swing), _evaluation(1.0 + swing)
    figure = sensitivity.tornado_figure(sensitivity_rows(run, found), run)
    panels = [ax for ax in figure.axes if ax.get_visible()]
    assert len(panels) == len(HEADLINES)
    for i, ax in enumerate(panels):
        labels = [t.get_text().split(" ")[0] for t in ax.get_yticklabels()]
        assert labels == ["driver_slew_rate", "preyield_stiffness", "saturation_current"]  # bottom to top
        assert ax.lines[-1].get_xdata()[0] == pytest.approx(i + 1.0)  # the nominal value's line
