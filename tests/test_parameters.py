"""Parameters and presets: traceable to docs/model.md §1, bad values rejected with a message naming them."""

import math

import pytest

from twin.plant.parameters import (BRIDGE_PRESETS, ParameterError, BridgeParameters, SimulationSettings, TmdParameters,
                             bridge_preset, default_frequency_range, den_hartog_damping)


def test_presets_keep_k1_and_change_the_modal_mass():
    nominal = BRIDGE_PRESETS["nominal"]
    assert nominal.modal_mass == 1681.0
    assert nominal.natural_frequency == pytest.approx(3.145)
    assert nominal.modal_stiffness == pytest.approx(656.48e3, rel=2e-4)  # the paper prints 656.48e3 (docs/model.md §1.1)
    for name, frequency in (("lighter", 3.487), ("heavier", 2.760)):
        preset = BRIDGE_PRESETS[name]
        assert preset.modal_stiffness == nominal.modal_stiffness
        assert preset.natural_frequency == pytest.approx(frequency)
    assert BRIDGE_PRESETS["lighter"].modal_mass < nominal.modal_mass < BRIDGE_PRESETS["heavier"].modal_mass


def test_den_hartog_design_reproduces_the_prototype_springs_and_damping():
    tmd, bridge = TmdParameters(), BRIDGE_PRESETS["nominal"]
    mu = tmd.moving_mass / bridge.modal_mass
    assert mu == pytest.approx(0.01566, abs=1e-5)
    assert mu * bridge.modal_stiffness / (1 + mu) ** 2 == pytest.approx(tmd.spring_stiffness, rel=1e-3)
    zeta2 = math.sqrt(3 * mu / (8 * (1 + mu) ** 3))
    assert den_hartog_damping(tmd) == pytest.approx(2 * zeta2 * tmd.moving_mass * bridge.angular_frequency)
    assert tmd.natural_frequency == pytest.approx(3.10, abs=0.005)  # docs/model.md §1: 3.10 Hz


def test_the_default_is_the_papers_2dof_and_the_prototype_rotor_counts_in_m2():
    tmd = TmdParameters()
    assert tmd.rotor_model == "massless"
    assert tmd.block_mass == tmd.effective_mass == tmd.moving_mass  # the whole m2 on the mass (docs/model.md §8, §9)
    assert tmd.stroke_inertia == tmd.deck_coupling_mass == 0.0
    prototype = TmdParameters(rotor_model="prototype")
    assert prototype.effective_mass == pytest.approx(tmd.moving_mass)
    assert prototype.stroke_inertia == pytest.approx(tmd.rotor_inertia / tmd.lever_arm**2)
    assert prototype.deck_coupling_mass == pytest.approx(prototype.cantilever_mass / 2)
    outside = TmdParameters(rotor_model="prototype", rotor_inertia_in_moving_mass=False)
    assert outside.effective_mass == pytest.approx(tmd.moving_mass + tmd.rotor_inertia_at_mass)


def test_default_band_covers_both_peaks_and_shifts_with_the_bridge():
    assert default_frequency_range(BRIDGE_PRESETS["nominal"]) == (2.6, 3.8)
    low, high = default_frequency_range(BRIDGE_PRESETS["heavier"])
    assert low < 2.76 * 0.9 and high > 3.10 * 1.05


@pytest.mark.parametrize("kwargs, name", [
    ({"modal_mass": 0.0}, "modal_mass"), ({"modal_mass": -5.0}, "modal_mass"),
    ({"modal_mass": float("nan")}, "modal_mass"), ({"modal_stiffness": float("inf")}, "modal_stiffness"),
    ({"damping_ratio": -0.1}, "damping_ratio"), ({"damping_ratio": 2.0}, "damping_ratio"),
])
def test_bad_bridge_parameters_are_rejected_by_name(kwargs, name):
    values = dict(name="x", modal_mass=1681.0, modal_stiffness=656e3, damping_ratio=0.004) | kwargs
    with pytest.raises(ParameterError, match=rf"^{name} = .*allowed"):
        BridgeParameters(**values)


@pytest.mark.parametrize("kwargs, name", [
    ({"moving_mass": 0.0}, "moving_mass"), ({"spring_stiffness": -1.0}, "spring_stiffness"),
    ({"lever_arm": float("nan")}, "lever_arm"), ({"rotor_model": "prototype", "rotor_inertia": 1e3}, "rotor_inertia"),
    ({"rotor_inertia": 0.5}, "rotor_inertia"),  # less than the cantilever bar's own m_bar L^2 / 3
    ({"rotor_model": "inerter"}, "rotor_model"), ({"cantilever_mass": 5.0}, "cantilever_mass"),
    ({"viscous_damping": -1.0}, "viscous_damping"),
])
def test_bad_tmd_parameters_are_rejected_by_name(kwargs, name):
    with pytest.raises(ParameterError, match=rf"^{name} = "):
        TmdParameters(**kwargs)


def test_unknown_bridge_and_bad_settings():
    with pytest.raises(ParameterError, match="bridge = 'stiff' is unknown; allowed: nominal, lighter, heavier"):
        bridge_preset("stiff")
    with pytest.raises(ParameterError, match="integer multiple"):
        SimulationSettings(timestep=1e-3, control_period=1.5e-3)
    with pytest.raises(ParameterError, match="discrete"):
        SimulationSettings(integrator="discrete")
