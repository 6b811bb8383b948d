"""C1-C3 on the MuJoCo twin and on the modal model: same controller objects, same physics."""

import math

import pytest

from twin.engine.stepped_sine import steady_state_point
from twin.engine.jobs import FrfJob
from twin.engine.factory import make_plant


def steady(job, frequency):
    plant = make_plant(job)
    plant.reset()
    point, _ = steady_state_point(plant, frequency, job.force_amplitude, job.criterion,
                                  job.bridge_parameters.modal_stiffness)
    return point


@pytest.mark.parametrize("law, frequency", [("C1", 2.8), ("C2", 2.8), ("C2", 3.5), ("C3", 3.5)])
def test_twin_and_modal_model_agree_for_the_semi_active_laws(law, frequency):
    job = FrfJob(controller=law, damping_gain=0.7, residual_force=2.0, frequency_source="known")
    twin = steady(job, frequency)
    modal = steady(FrfJob(controller=law, damping_gain=0.7, residual_force=2.0, frequency_source="known",
                          plant="modal"), frequency)
    assert twin.amplitude_ratio == pytest.approx(modal.amplitude_ratio, rel=0.02)
    assert twin.stroke_amplitude_m == pytest.approx(modal.stroke_amplitude_m, rel=0.02)


def test_c2_delivers_the_desired_stiffness_where_c1_does_not():
    """At 2.86 Hz (negative k_des, constrained by clipping and F0) C2's simulated loop has k_equiv = k_des."""
    c1 = steady(FrfJob(controller="C1", damping_gain=0.7, residual_force=2.0, frequency_source="known"), 2.86)
    c2 = steady(FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0, frequency_source="known"), 2.86)
    assert c2.desired_stiffness_n_per_m < 0
    assert c2.equivalent_stiffness_n_per_m == pytest.approx(c2.desired_stiffness_n_per_m, rel=0.03)
    assert abs(c1.equivalent_stiffness_n_per_m / c1.desired_stiffness_n_per_m - 1) > 0.15
    # the price of precise stiffness: more damping than desired
    assert c2.equivalent_damping_n_s_per_m > c2.desired_damping_n_s_per_m


def test_estimated_and_known_frequency_give_the_same_steady_state():
    known = steady(FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0, frequency_source="known",
                          plant="modal"), 3.3)
    estimated = steady(FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0,
                              frequency_source="zero_crossings", plant="modal"), 3.3)
    assert estimated.estimated_frequency_hz == pytest.approx(3.3, rel=1e-3)
    assert estimated.amplitude_ratio == pytest.approx(known.amplitude_ratio, rel=5e-3)


def test_inside_the_band_the_three_laws_coincide():
    points = [steady(FrfJob(controller=law, damping_gain=1.0, residual_force=2.0, frequency_source="known",
                            plant="modal"), 3.15) for law in ("C1", "C2", "C3")]
    ratios = [p.amplitude_ratio for p in points]
    assert max(ratios) / min(ratios) - 1 < 1e-9
    assert not any(math.isnan(r) for r in ratios)
