"""Validation targets of the twin against the modal simplification (the same as ``twin validate``)."""

import json

import pytest

from twin.studies.validation import (SEMI_ACTIVE_CASES, TARGETS, energy_balance, rotor_sensitivity_closed_forms,
                             run_validation)


def test_energy_balance_closes_within_half_a_percent():
    balance = energy_balance(frequency_hz=3.2, duration=15.0)
    assert balance["relative_error"] < TARGETS["energy_balance"]
    assert balance["dissipated_damper_j"] > 0 and balance["dissipated_deck_j"] > 0


def test_rotor_sensitivity_of_the_passive_tmd():
    """The closed forms of the rotor variants: counted in m2, the prototype rotor keeps the MR-STMD's own
    frequency and lowers the maximum (its bar couples to the deck); the same rotor as a pure inerter (the
    former default) raises it, and not counting it in m2 tunes the MR-STMD too low (f ~ 1/sqrt(m))."""
    effect = rotor_sensitivity_closed_forms()
    massless, prototype, inerter = effect["massless"], effect["prototype"], effect["inerter"]
    assert prototype["tmd_natural_frequency_hz"] == pytest.approx(massless["tmd_natural_frequency_hz"], rel=1e-12)
    assert prototype["max_ratio_change"] < -0.005 and inerter["max_ratio_change"] > 0.01
    outside = effect["prototype_not_in_m2"]
    expected = (1 + effect["rotor_inertia_at_mass_kg"] / 26.325) ** -0.5 - 1
    assert outside["frequency_change"] == pytest.approx(expected, rel=1e-9)
    assert outside["passive_max_amplitude_ratio"] > massless["passive_max_amplitude_ratio"]


@pytest.mark.slow
def test_twin_validate_meets_every_target(tmp_path):
    """Every target, with the locked and passive cases on a 0.04 Hz grid (the CLI: 0.02 Hz) and C1-C3 on a
    0.1 Hz grid (the CLI: 0.05 Hz, docs/validation.txt) to keep the suite short: their scipy reference steps the
    controller objects tick by tick. The grid targets are per point (each grid frequency against the closed
    form or the scipy model, so they hold at every point of the coarser grid too), and the maxima are refined
    between the grid points around them to 2e-4 Hz or finer whatever the grid: the same claims, checked at
    half of the CLI's grid points. The twin's cases run on the batch engine."""
    assert run_validation(tmp_path / "validation", df=0.04, workers=2, verbose=False, semi_active_df=0.1)
    report = json.loads((tmp_path / "validation" / "validation.json").read_text())
    assert report["passed"] and all(c["passed"] for c in report["checks"])
    # per bridge 5 (passive: closed form, modal, maximum; locked: frequency, peak), emulated passive, 6
    # semi-active cases x 2, energy, the prototype rotor's consistency
    assert len(report["checks"]) == 3 * 5 + 1 + 2 * len(SEMI_ACTIVE_CASES) + 1 + 1
    assert set(report["rotor_sensitivity"]["twin"]) == {"passive", "C1 0.7", "C2 0.7"}
