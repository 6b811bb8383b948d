"""Stepped-sine FRFs of the MuJoCo twin against the modal simplification."""

import numpy as np
import pytest

from twin import modal
from twin.frf import frequency_grid
from twin.jobs import FrfJob, run_frf
from twin.parameters import BRIDGE_PRESETS, ParameterError, TmdParameters, den_hartog_damping


def test_frequency_grid_includes_both_ends_and_rejects_bad_bands():
    np.testing.assert_allclose(frequency_grid(2.6, 3.8, 0.005)[[0, -1]], [2.6, 3.8])
    assert len(frequency_grid(2.6, 3.8, 0.005)) == 241
    with pytest.raises(ParameterError, match="fmin"):
        frequency_grid(3.0, 3.0, 0.1)


@pytest.mark.parametrize("bridge", ["nominal", "heavier"])
def test_twin_passive_frf_matches_the_modal_model_within_half_a_percent(bridge):
    job = FrfJob(bridge=bridge, controller="passive", df=0.1)
    twin = run_frf(job)
    modal_result = run_frf(FrfJob(bridge=bridge, controller="passive", df=0.1, plant="modal"))
    f = twin.column("frequency_hz")
    exact = modal.sampled_amplitude_ratio(f, BRIDGE_PRESETS[bridge], TmdParameters(),
                                          passive_damping=den_hartog_damping(TmdParameters()), control_period=1e-3)
    np.testing.assert_allclose(twin.column("amplitude_ratio"), exact, rtol=5e-3)
    np.testing.assert_allclose(twin.column("amplitude_ratio"), modal_result.column("amplitude_ratio"), rtol=5e-3)
    np.testing.assert_allclose(twin.column("stroke_amplitude_m"), modal_result.column("stroke_amplitude_m"), rtol=5e-3)


def test_parallel_segments_give_the_same_curve_as_one_sweep():
    serial = run_frf(FrfJob(df=0.1, workers=1))
    parallel = run_frf(FrfJob(df=0.1, workers=2))
    np.testing.assert_allclose(parallel.column("amplitude_ratio"), serial.column("amplitude_ratio"), rtol=2e-3)
    assert parallel.maximum.amplitude_ratio == pytest.approx(serial.maximum.amplitude_ratio, rel=2e-3)
