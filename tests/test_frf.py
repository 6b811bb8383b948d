"""Stepped-sine FRFs of the MuJoCo twin against the modal simplification."""

import numpy as np
import pytest

from twin import modal
from twin.frf import SteadyStateCriterion, block_verdict, frequency_grid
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


def _verdicts(envelope, criterion):
    """Feeds block amplitudes one by one; returns (blocks used, steady, window) at the first 'done'."""
    for count in range(1, len(envelope) + 1):
        done, steady, window = block_verdict(list(envelope[:count]), float(count), 1.0, criterion)
        if done:
            return count, steady, window
    return None


def test_steady_state_verdicts_tell_fixed_modulated_and_drifting_envelopes_apart():
    criterion = SteadyStateCriterion(max_dwell=60.0, stationary_blocks=5)  # as twin.jobs gives C1-C3
    t = np.arange(1, 61, dtype=float)  # 1-s blocks
    # a settling amplitude: fixed verdict over the paper's 5 s window once the decay is below 1e-3
    count, steady, window = _verdicts(1.0 + 0.05 * np.exp(-t / 1.5), criterion)
    assert steady and window == 5 and 0.05 * np.exp(-(count - 4) / 1.5) < 1e-3
    # a limit cycle modulated by +-1.5 % with a 5 s period: stationary verdict over 10 blocks after 20
    depth, period = 0.015, 5.0
    modulated = np.sqrt(1.0 + 2 * depth * np.sin(2 * np.pi * t / period))  # block amplitudes from mean squares
    count, steady, window = _verdicts(modulated, criterion)
    assert steady and window == criterion.stationary_blocks and count >= 2 * criterion.stationary_blocks
    reported = np.sqrt(np.mean(modulated[count - window:count] ** 2))
    # a window of whole blocks, not whole modulation periods, biases the rms by at most depth P / (pi W)
    assert abs(reported - 1.0) <= depth * period / (np.pi * window)
    # a slow monotonic drift is not stationary, although its 10-block windows differ by less than 3e-3 (and
    # its 5 blocks by more than 1e-3): its envelope does not oscillate about its mean
    count, steady, window = _verdicts(1.0 + 2.8e-4 * t, criterion)
    assert not steady and window == 5 and count == 60
    # without the stationary verdict (the default: linear systems) the modulated envelope runs to the cap
    assert _verdicts(modulated, SteadyStateCriterion(max_dwell=60.0))[1:] == (False, 5)
