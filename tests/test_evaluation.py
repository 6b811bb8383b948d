"""Evaluation of steady-state cycles: the paper's definitions and the first harmonic."""

import math

import numpy as np
import pytest

from controllers import closed_forms
from twin.engine.evaluation import cycle_measures


def harmonic(frequency=3.0, amplitude=5e-3, periods=10, rate=1000.0, phase=0.4):
    t = np.arange(int(round(periods / frequency * rate))) / rate
    w = 2 * math.pi * frequency
    return t, amplitude * np.sin(w * t + phase), amplitude * w * np.cos(w * t + phase), w


def test_spring_and_dashpot_give_their_coefficients_by_both_definitions():
    t, x, v, w = harmonic()
    k, c = -1800.0, 55.0
    m = cycle_measures(t, x, k * x + c * v, w)
    assert m["first_harmonic_amplitude_m"] == pytest.approx(5e-3, rel=1e-9)
    for name, value in (("equivalent_stiffness", k), ("first_harmonic_stiffness", k),
                        ("equivalent_damping", c), ("first_harmonic_damping", c)):
        assert m[name] == pytest.approx(value, rel=2e-3), name


def test_constrained_ideal_damper_loop_matches_eqs_17_and_18():
    """Clipping and F0 constrain the force: (17)/(18) on the loop, and the first-harmonic damping equals (18)."""
    t, x, v, w = harmonic(frequency=2.86, amplitude=5e-3, periods=10, rate=20000.0)
    k, fc, f0 = -1700.0, 3.2, 2.0
    desired = k * x + fc * np.sign(v)
    force = closed_forms.ideal_damper_force(closed_forms.clipped_force(desired, v), v, f0)
    m = cycle_measures(t, x, force, w)
    assert m["equivalent_stiffness"] == pytest.approx(closed_forms.equivalent_stiffness(k, fc, 5e-3, f0), rel=2e-3)
    c_equiv = closed_forms.equivalent_damping(k, fc, 5e-3, f0, w)
    assert m["equivalent_damping"] == pytest.approx(c_equiv, rel=2e-3)
    assert m["first_harmonic_damping"] == pytest.approx(c_equiv, rel=2e-3)
    # inside the constrained case the two stiffness definitions differ by several per cent (docs/model.md §8)
    assert abs(m["first_harmonic_stiffness"] / m["equivalent_stiffness"] - 1) > 0.02


def test_a_locked_stroke_gives_no_numbers():
    t = np.arange(1000) / 1000.0
    assert all(math.isnan(v) for v in cycle_measures(t, np.zeros(1000), np.ones(1000), 20.0).values())
