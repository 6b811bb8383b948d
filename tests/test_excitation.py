"""Excitations: closed-form phases against independent integration, the armature reference against
ms y*'' = -F, and the force the twin really puts on the deck against the requested one."""

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from controllers import PassiveViscous
from twin.plant.dampers import IdealDamper
from twin.plant.excitation import Chirp, ForceHistory, FrequencyDrift, Harmonic, SteppedSine, read_force_history
from twin.plant.parameters import BRIDGE_PRESETS, ParameterError, ShakerParameters, SimulationSettings, TmdParameters, \
    den_hartog_damping
from twin.engine.simulation import TwinPlant

SHAKING_MASS = ShakerParameters().shaking_mass


def _plant():
    return TwinPlant(BRIDGE_PRESETS["nominal"], TmdParameters(), ShakerParameters(), SimulationSettings(),
                     PassiveViscous(den_hartog_damping(TmdParameters())), IdealDamper())


@pytest.mark.parametrize("excitation", [
    Chirp(2.6, 3.8, 20.0, 230.0, start_time_s=2.0),
    FrequencyDrift([0.0, 5.0, 12.0, 20.0], [3.1, 2.8, 2.8, 3.4], 230.0),
    SteppedSine([2.9, 3.0, 3.2], 6.0, 230.0, start_time_s=1.0),
])
def test_phase_is_the_integral_of_the_frequency(excitation):
    # Independent: trapezoidal integration of 2 pi f(t) on a fine grid (exact for piecewise-linear f,
    # up to the grid step at the jumps of a stepped sine).
    t = np.linspace(0.0, 25.0, 250_001)
    phi, omega = excitation.phase(t)
    integrated = phi[0] + cumulative_trapezoid(omega, t, initial=0.0)
    assert np.max(np.abs(phi - integrated)) < 1e-6 * np.max(np.abs(phi)) + 2e-4
    assert np.allclose(omega / (2 * math.pi), excitation.frequency_hz(t))


def test_harmonic_reference_is_exact_and_chirp_reference_within_its_bound():
    t = np.linspace(0.0, 10.0, 100_001)
    h = t[1] - t[0]
    for excitation, bound in ((Harmonic(3.1, 230.0), 1e-6),
                              # the quasi-harmonic reference: relative error 3 omega' / omega^2 (module docstring)
                              (Chirp(2.6, 3.8, 10.0, 230.0), 3 * 2 * math.pi * 0.12 / (2 * math.pi * 2.6) ** 2)):
        y, v = excitation.armature_reference(t, SHAKING_MASS)
        acceleration = np.gradient(v, h)
        error = SHAKING_MASS * acceleration[5:-5] + excitation.force(t)[5:-5]
        assert np.max(np.abs(error)) <= 1.05 * bound * 230.0
        assert np.allclose(np.gradient(y, h)[5:-5], v[5:-5], atol=1e-4 * np.max(np.abs(v)))


def test_force_history_reference_integrates_exactly_and_has_no_trend():
    t = np.arange(0.0, 4.0, 0.01)
    force = 100 * np.sin(2 * math.pi * 2.0 * t) * np.sin(math.pi * t / 4) ** 2
    history = ForceHistory(t, force)
    fine = np.linspace(0.0, 4.0, 40_001)
    y, v = history.armature_reference(fine, SHAKING_MASS)
    h = fine[1] - fine[0]
    # y*'' = -F / ms with F linear between the samples
    residual = SHAKING_MASS * np.gradient(v, h)[10:-10] + history.force(fine)[10:-10]
    assert np.max(np.abs(residual)) < 1e-3 * np.max(np.abs(force))
    slope = np.polyfit(fine, y, 1)[0]
    assert abs(slope) < 1e-3 * np.max(np.abs(v))


def test_harmonic_excitation_reproduces_twin_plant_run():
    # run() accumulates the phase step by step, run_excitation evaluates omega t: the same motion.
    reference, general = _plant(), _plant()
    a = reference.run(3.1, 230.0, 3.0)
    b = general.run_excitation(Harmonic(3.1, 230.0), 3.0)
    scale = np.max(np.abs(a.deck_displacement))
    assert np.max(np.abs(a.deck_displacement - b.deck_displacement)) < 1e-9 * scale
    assert np.max(np.abs(a.disturbing_force - b.disturbing_force)) < 1e-8 * 230.0


def _deck_force_from_the_armature(plant, excitation, steps):
    """Runs step by step and returns -ms times the armature's absolute acceleration (second difference of its
    absolute position: exact for MuJoCo's semi-implicit update), the force the deck actually receives."""
    b = plant.built
    position = [excitation.armature_reference(np.array([0.0]), SHAKING_MASS)[0][0]]
    for _ in range(steps):
        plant.run_excitation(excitation, plant.model.opt.timestep)
        position.append(plant.data.qpos[b.deck_qpos] + plant.data.qpos[b.armature_qpos])
    h = plant.model.opt.timestep
    y = np.array(position)
    times = h * np.arange(1, steps)
    return times, -SHAKING_MASS * (y[2:] - 2 * y[1:-1] + y[:-2]) / h**2


@pytest.mark.parametrize("kind", ["chirp", "csv"])
def test_deck_receives_the_requested_force(kind, tmp_path):
    if kind == "chirp":
        excitation = Chirp(3.0, 3.3, 1.0, 230.0)
        tolerance = 3 * 2 * math.pi * 0.3 / (2 * math.pi * 3.0) ** 2  # relative error of the quasi-harmonic reference
    else:
        t = np.arange(0.0, 1.0005, 0.002)
        path = tmp_path / "force.csv"
        path.write_text("time_s,force_n\n" + "".join(f"{a:.3f},{b:.6f}\n" for a, b in
                                                      zip(t, 230 * np.sin(2 * math.pi * 3.1 * t) * np.sin(math.pi * t) ** 2)))
        excitation = ForceHistory(*read_force_history(path))
        tolerance = 1e-3  # the reference is exact: only the O(h^2) of the feed-forward's mid-step sampling is left
    times, deck_force = _deck_force_from_the_armature(_plant(), excitation, 1000)
    requested = excitation.force(times + 0.5e-3)  # held over the step, sampled at its middle
    assert np.max(np.abs(deck_force - requested)) < tolerance * 230.0


def test_force_history_errors_name_the_problem(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,newton\n0,1\n1,2\n")
    for path, text in ((tmp_path / "missing.csv", "does not exist"), (bad, "time_s, force_n")):
        with pytest.raises(ParameterError, match=text) as error:
            read_force_history(path)
        assert "\n" not in str(error.value)
    with pytest.raises(ParameterError, match="strictly increasing"):
        ForceHistory([0.0, 1.0, 1.0], [0.0, 1.0, 0.0])
    with pytest.raises(ParameterError, match="excitation.times_s"):
        FrequencyDrift([0.0, 0.0], [3.0, 3.1], 230.0)
