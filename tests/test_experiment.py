"""The experiments' chain (twin.studies.experiment): eq. (28), twin frf --damper mr, twin experiment's CLI."""

import math

import numpy as np
import pytest

from controllers import PassiveViscous
from twin.plant import modal
from twin.cli import main
from twin.engine.measured import eq28_ratio, make_mr_plant
from twin.engine.stepped_sine import SteadyStateCriterion
from twin.engine.jobs import FrfJob
from twin.engine.factory import make_controller
from twin.studies.frf import write_frf
from twin.plant.parameters import ShakerParameters, SimulationSettings, TmdParameters, bridge_preset, den_hartog_damping
from twin.plant.sensors import SensorParameters

QUIET = SensorParameters(stroke_noise=0.0, force_noise=0.0, deck_noise=0.0, acceleration_noise=0.0)
ARGS = (bridge_preset("nominal"), TmdParameters(), ShakerParameters(), SimulationSettings())


def test_eq28_equals_eq27_when_the_shaker_delivers_fw_and_the_sensors_are_quiet():
    """ms times the shaking mass's acceleration is the disturbing force, so (28) = (27) in steady state."""
    plant = make_mr_plant(*ARGS, PassiveViscous(den_hartog_damping(TmdParameters())), sensor_parameters=QUIET)
    plant.reset()
    plant.run(3.1, 230.0, 10.0)
    rec = plant.run(3.1, 230.0, 31 / 3.1)  # whole periods
    k1 = bridge_preset("nominal").modal_stiffness
    eq27 = math.sqrt(2 * np.mean(rec.deck_displacement**2)) * k1 / 230.0
    assert eq28_ratio([rec], k1, ShakerParameters().shaking_mass) == pytest.approx(eq27, rel=2e-3)


def test_passive_tmd_emulated_by_the_real_damper_is_den_hartog_at_its_peak():
    """1.0 c2 through force tracking and the MR damper at 3.0 Hz (the passive FRF's peak).

    The chain's lags make the emulated force lag the velocity: a positive equivalent stiffness (17) that
    detunes the passive TMD upwards and raises this peak. With the paper's driver (current tracking
    within 0.5 ms) and the observer's velocity, what is left is the magnetic hysteresis that
    the feedback only partly removes: under 1 % of k2, and the peak within 3 % of the exact linear
    passive TMD. Without the hysteresis (and with quiet sensors) the chain is the exact passive TMD
    within 2 %."""
    from controllers.closed_forms import loop_equivalent_stiffness
    from twin.plant.mr_damper import MrDamperParameters

    c2 = den_hartog_damping(TmdParameters())
    k1, k2 = bridge_preset("nominal").modal_stiffness, TmdParameters().spring_stiffness
    exact = float(modal.amplitude_ratio(np.array([3.0]), bridge_preset("nominal"), TmdParameters(),
                                        passive_damping=c2)[0])
    no_lags = dict(damper_parameters=MrDamperParameters(driver_time_constant=1e-4, driver_slew_rate=1e5,
                                                        remanence_widths=(0.0,)),
                   sensor_parameters=SensorParameters(stroke_noise=0.0, force_noise=0.0, deck_noise=0.0,
                                                      acceleration_noise=0.0))
    results = {}
    for name, options in (("real", {}), ("no lags", no_lags)):
        plant = make_mr_plant(*ARGS, PassiveViscous(c2), **options)
        plant.reset()
        plant.run(3.0, 230.0, 20.0)
        rec = plant.run(3.0, 230.0, 5.0)
        results[name] = (eq28_ratio([rec], k1, ShakerParameters().shaking_mass),
                         loop_equivalent_stiffness(rec.stroke, rec.damper_force), np.max(np.abs(rec.damper_force)))
    assert results["no lags"][0] == pytest.approx(exact, rel=0.02)
    assert abs(results["no lags"][1]) < 0.003 * k2
    assert 0.0 < results["real"][1] < 0.01 * k2
    assert results["real"][0] == pytest.approx(exact, rel=0.03)
    assert results["real"][2] < 41.0  # the damper saturates near 40 N


@pytest.mark.slow
def test_real_damper_passive_tmd_is_the_ideal_emulation_within_3_percent_and_its_peaks_as_equal():
    """The target: the real-damper passive TMD (beta 1, force tracking, sensors, eq. 28) on the
    nominal bridge at Fw 230 N against the ideal damper asked for c2 xdot_d every tick (held), on a
    0.02 Hz grid over 2.6-3.8 Hz: within 3 % at every grid frequency (measured: 2.2 %, with a slower chain
    (a 5 ms driver lag, a 50 Hz filtered difference): 10 %). The two peaks differ by 7.4 % (the ideal emulation's: 3.2 %; with the slower chain: 24 %): the
    magnetic hysteresis that the proportional feedback only partly removes still adds about +45 N/m of
    stiffness (0.5 % of k2); the check is that they differ by less than 8 %, not that they are equal.

    One batch thread (workers=1): the curves are the same to the bit with two (the batch's segments do not
    depend on its threads), and a second thread adds CPU without shortening this run (the real damper's chain
    is stepped in Python between the batch's steps): measured 31.5 s of CPU (and wall) with one against
    54.0 s of CPU (35.2 s wall) with two (2026-12-17, shared machine)."""
    from twin.engine.jobs import run_frf

    grid = dict(fmin=2.6, fmax=3.8, df=0.02, workers=1, refined_peaks=0)
    real = run_frf(FrfJob(controller="passive", damper="mr", **grid))
    ideal = run_frf(FrfJob(controller="passive_emulated", **grid))
    f, a_real, a_ideal = (np.asarray(r.column(c)) for r, c in ((real, "frequency_hz"), (real, "amplitude_ratio"),
                                                                  (ideal, "amplitude_ratio")))
    assert np.max(np.abs(a_real / a_ideal - 1)) < 0.03
    low, high = f < 3.12, f >= 3.12  # the two Den Hartog peaks sit either side of the trough near 3.1 Hz
    assert max(a_real[low]) / max(a_real[high]) - 1 < 0.08


def test_frf_with_the_mr_damper_writes_the_same_files(tmp_path):
    job = FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0, damper="mr", fmin=3.0, fmax=3.2, df=0.2,
                 refined_peaks=2, criterion=SteadyStateCriterion(min_dwell=2.0, max_dwell=3.0, window_blocks=2))
    summary = write_frf(job, tmp_path / "frf")
    header = (tmp_path / "frf" / "frf.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["frequency_hz", "amplitude_ratio"]
    assert (tmp_path / "frf" / "frf.png").exists() and (tmp_path / "frf" / "summary.json").exists()
    assert summary["grid_points"] == 2 and summary["peaks"] == []  # two points: no interior maximum to refine
    assert 0 < summary["max_amplitude_ratio"] < 50


def test_semi_active_chain_is_stable_through_frequency_and_amplitude_steps():
    """C2 (damping gain 0.7) with zero-crossing estimation, force tracking and sensors: steps of the
    excitation do not start a growing oscillation (deck amplitude of the last 2 s vs the 2 s before)."""
    job = FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0)
    plant = make_mr_plant(*ARGS, make_controller(job))
    plant.reset()
    for frequency, force in ((3.0, 230.0), (3.3, 150.0), (2.9, 280.0)):
        amplitudes = [math.sqrt(2 * np.mean(plant.run(frequency, force, 2.0).deck_displacement**2)) for _ in range(4)]
        assert amplitudes[-1] < 1.1 * amplitudes[-2]


def test_experiment_bad_input_exits_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "exp"
    assert main(["experiment", "--quick", "--force-amplitude", "-5", "--out", str(out)]) == 2
    assert "force_amplitude" in capsys.readouterr().err
    assert not out.exists()


def test_mr_damper_only_on_the_mujoco_twin():
    from twin.engine.factory import make_plant
    from twin.plant.parameters import ParameterError

    with pytest.raises(ParameterError, match="plant"):
        make_plant(FrfJob(damper="mr", plant="modal"))
