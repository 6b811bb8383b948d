"""Validation targets of the twin against the modal simplification (the same as ``twin validate``)."""

import json

import pytest

from twin.validation import TARGETS, energy_balance, rotor_inertia_effect, run_validation


def test_energy_balance_closes_within_half_a_percent():
    balance = energy_balance(frequency_hz=3.2, duration=15.0)
    assert balance["relative_error"] < TARGETS["energy_balance"]
    assert balance["dissipated_damper_j"] > 0 and balance["dissipated_deck_j"] > 0


def test_rotor_inertia_outside_m2_tunes_the_mr_stmd_too_low():
    effect = rotor_inertia_effect()
    counted, outside = effect["counted_in_m2"], effect["not_counted"]
    # f ~ 1/sqrt(m): J/L^2 on top of m2 lowers the frequency by about half the mass fraction
    expected = (1 + effect["rotor_inertia_at_mass_kg"] / 26.325) ** -0.5 - 1
    assert outside["frequency_change"] == pytest.approx(expected, rel=1e-9)
    assert outside["passive_max_amplitude_ratio"] > counted["passive_max_amplitude_ratio"]


@pytest.mark.slow
def test_twin_validate_meets_every_target(tmp_path):
    """Every target on the CLI's 0.02 Hz grid; the twin's cases run on the batch engine. (On a 0.05 Hz grid
    the heavier bridge's passive FRF misses the 0.5 % target, 0.62 % against the closed form and 0.58 %
    against the modal model alike: the bigger frequency steps leave slow transients near its sharp peak
    that the 1e-3 block criterion lets through.)"""
    assert run_validation(tmp_path / "validation", df=0.02, workers=2, verbose=False)
    report = json.loads((tmp_path / "validation" / "validation.json").read_text())
    assert report["passed"] and all(c["passed"] for c in report["checks"])
    # per bridge 4, hinge vs reflected rotor, Den Hartog, C1 and C2, energy
    assert len(report["checks"]) == 3 * 4 + 1 + 1 + 2 + 1
    nominal_passive = next(r for r in report["frf_cases"] if r["bridge"] == "nominal" and r["controller"] == "passive")
    # the two rotor models differ only by the coupling equality's softness
    assert nominal_passive["max_difference_hinge_rotor"] < TARGETS["rotor_models"]
