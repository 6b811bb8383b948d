"""Exact FRFs of the linear configurations (twin.engine.linear_frf) against independent references: the closed
forms of the modal model, the twin's own stepping loop, and the stepped sine of the same job."""

import json
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from controllers import registry
from twin.cli import main
from twin.engine import linear_frf
from twin.engine.factory import make_plant
from twin.engine.jobs import FrfJob, run_frf
from twin.engine.simulation import TwinPlant
from twin.studies.frf import LAW_STATE_COLUMNS
from twin.engine.stepped_sine import CSV_COLUMNS, SteadyStateCriterion
from twin.plant import modal
from twin.plant.parameters import BRIDGE_PRESETS, ParameterError, SimulationSettings, TmdParameters, den_hartog_damping
from twin.studies.validation import exact_peaks

NOMINAL, TMD = BRIDGE_PRESETS["nominal"], TmdParameters()
C2 = den_hartog_damping(TMD)


def _exact(job):
    result = run_frf(job, progress=False)
    assert result.method == "exact" and result.method_note == ""
    return result


def _deviation(ratio, reference):
    return float(np.max(np.abs(ratio / reference - 1)))


def test_classical_passive_tmd_against_the_continuous_closed_form_on_the_default_grid():
    """The classical TMD (an oil damper c2, continuous) against the exact continuous 2-DOF FRF at all 241 default
    frequencies: within 0.3 % (measured 4.5e-4, the twin's own integration at 1 ms); what is left is the
    integrator's, of first order in the step (measured 4.5e-4, 2.8e-4, 1.5e-4 at 1, 0.5, 0.25 ms)."""
    job = FrfJob(controller="passive")
    result = _exact(job)
    f = result.column("frequency_hz")
    assert len(f) == 241
    continuous = modal.amplitude_ratio(f, NOMINAL, TMD, passive_damping=C2)
    at_1ms = _deviation(result.column("amplitude_ratio"), continuous)
    assert at_1ms < 1e-3
    fine = _exact(replace(job, settings=SimulationSettings(timestep=2.5e-4, control_period=2.5e-4)))
    assert _deviation(fine.column("amplitude_ratio"), continuous) < 0.4 * at_1ms
    # the refined peaks are the exact curve's maxima, on the closed form's (docs/model.md §9: 2.977 and 3.263 Hz)
    peaks = sorted(exact_peaks(lambda x: modal.amplitude_ratio(x, NOMINAL, TMD, passive_damping=C2), f[0], f[-1]))
    assert len(result.peaks) == 2
    for refined, (frequency, value) in zip(sorted(result.peaks, key=lambda p: p.frequency_hz), peaks):
        assert refined.amplitude_ratio == pytest.approx(value, rel=1e-3)
        assert refined.frequency_hz == pytest.approx(frequency, abs=1e-3)
        linear = linear_frf.linearise(job)
        around = linear_frf.exact_points(linear, refined.frequency_hz + np.array([-1e-5, 1e-5]), job.force_amplitude)
        assert all(p.amplitude_ratio < refined.amplitude_ratio for p in around)


def test_emulated_passive_tmd_against_the_sampled_data_closed_form():
    """The damper asked for c2 xdot_d at every 1 kHz tick and held: against the sampled-data closed form (the modal
    model with the force held, exact in time, twin.plant.modal.sampled_amplitude_ratio) at every default frequency
    within 1e-3 (measured 4.8e-4); with four physics steps per 1 ms tick (the hold unchanged, the structure
    integrated finer) the twin converges to it."""
    job = FrfJob(controller="passive_emulated")
    f = job.frequencies
    sampled = modal.sampled_amplitude_ratio(f, NOMINAL, TMD, passive_damping=C2, control_period=1e-3)
    coarse = _deviation(_exact(job).column("amplitude_ratio"), sampled)
    assert coarse < 1e-3
    fine_job = replace(job, settings=SimulationSettings(timestep=2.5e-4, control_period=1e-3))
    fine = _deviation(_exact(fine_job).column("amplitude_ratio"), sampled)
    assert fine < 0.4 * coarse
    # the hold is what separates it from the continuous TMD (0.9 % near the peaks)
    continuous = modal.amplitude_ratio(f, NOMINAL, TMD, passive_damping=C2)
    assert _deviation(sampled, continuous) > 4e-3


@pytest.mark.parametrize("controller, substeps, stroke_tolerance",
                         [("passive_emulated", 1, 1e-7), ("passive_emulated", 3, 1e-7), ("none", 1, 1e-6)])
def test_the_exact_steady_state_is_the_twins_own_trajectory(controller, substeps, stroke_tolerance):
    """Written into the twin at phase 0, the exact steady state is what TwinPlant's loop steps, step for step: the
    deck, the stroke and the logged damper force over two excitation periods, within 1e-7 of the deck's amplitude
    (the locked stroke, about 1e-7 m that the soft lock lets through, within 1e-6: its constraint force is solved
    to the solver's tolerance)."""
    settings = SimulationSettings(timestep=1e-3, control_period=substeps * 1e-3)
    job = FrfJob(controller=controller, settings=settings)
    linear, frequency = linear_frf.linearise(job), 3.05
    states, force, _, omega = linear_frf.steady_states(linear, frequency, job.force_amplitude)
    plant = make_plant(job)
    plant.compiled_path = False  # the loop (the compiled block is its bit-for-bit copy), without the block's compile
    plant.reset()
    start = states[0, 0]
    nv = plant.model.nv
    mujoco.mj_integratePos(plant.model, plant.data.qpos, start.imag[:nv], 1.0)
    plant.data.qvel[:] = start.imag[nv:]
    plant.frequency = frequency  # the shaker runs on the state written
    ticks = int(round(2 / frequency / settings.control_period))
    record = plant.run(frequency, job.force_amplitude, ticks * settings.control_period)
    steps = np.arange(ticks * substeps)
    tick, step = steps // substeps, steps % substeps
    turn = np.exp(1j * omega[0] * tick * settings.control_period)
    deck = (states[step, 0, plant.built.deck_dof] * turn).imag
    stroke = (states[step, 0] @ linear.outputs[1] * turn).imag
    held = (force[0] * turn).imag
    scale = np.max(np.abs(deck))
    np.testing.assert_allclose(record.deck_displacement, deck, rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(record.stroke, stroke, rtol=0, atol=stroke_tolerance * scale)
    np.testing.assert_allclose(record.damper_force, held, rtol=0, atol=1e-7 * max(np.max(np.abs(held)), 1.0))


@pytest.fixture
def loop(monkeypatch):
    """TwinPlant's Python loop, not its compiled block (the same trajectory to the bit, without the block's compile
    in a short test)."""
    monkeypatch.setattr(TwinPlant, "compiled_path", False)


def test_exact_and_stepped_sine_agree_for_the_same_job(loop):
    """The stepped sine of the same job on a coarse grid: every column the exact method fills alike within 1e-3
    (the stepped sine's own steady-state tolerance; measured 2e-4, its window of whole periods rounded to steps)."""
    job = FrfJob(controller="passive_emulated", df=0.1, workers=1)
    exact = _exact(job)
    stepped = run_frf(replace(job, method="stepped"), engine="plant", progress=False)
    assert stepped.method == "stepped"
    for column in ("amplitude_ratio", "deck_amplitude_m", "stroke_amplitude_m", "damper_force_peak_n",
                   "disturbing_force_amplitude_n", "first_harmonic_damping_n_s_per_m", "equivalent_damping_n_s_per_m"):
        np.testing.assert_allclose(exact.column(column), stepped.column(column), rtol=1e-3, err_msg=column)
    assert exact.maximum.amplitude_ratio == pytest.approx(stepped.maximum.amplitude_ratio, rel=1e-3)
    assert all(p.steady and p.dwell_s == 0 and p.stop_contacts == 0 for p in exact.points)


def test_locked_mr_stmd():
    """The MR-STMD locked: the bridge with the block's mass, a single sharp peak (zeta1 = 0.4 %) on the closed
    form's within 1e-3 Hz and 0.5 %; the stroke only what the soft lock lets through (below 1e-4 of the deck's)."""
    job = FrfJob(controller="none")
    result = _exact(job)
    f = result.column("frequency_hz")
    assert _deviation(result.column("amplitude_ratio"), modal.amplitude_ratio(f, NOMINAL, TMD, locked=True)) < 5e-3
    (frequency, value), = exact_peaks(lambda x: modal.amplitude_ratio(x, NOMINAL, TMD, locked=True), f[0], f[-1])
    peak, = result.peaks
    assert peak.frequency_hz == pytest.approx(frequency, abs=1e-3)
    assert peak.amplitude_ratio == pytest.approx(value, rel=5e-3)
    assert np.all(result.column("stroke_amplitude_m") < 1e-4 * result.column("deck_amplitude_m"))
    assert np.all(np.isnan(result.column("first_harmonic_stiffness_n_per_m")))


def test_end_stops_and_force_limit_fall_back_to_the_stepped_sine(loop):
    """A force that drives the stroke past the travel: the exact answer does not hold, the curve is stepped and
    says why; a force limit below the exact damper force likewise, one above it keeps the exact curve."""
    grid = dict(controller="passive_emulated", fmin=3.05, fmax=3.15, df=0.05, refined_peaks=0, workers=1,
                criterion=SteadyStateCriterion(max_dwell=12.0))
    linear = linear_frf.linearise(FrfJob(**grid))
    stroke = linear_frf.exact_points(linear, [3.1], 230.0)[0].stroke_amplitude_m
    big = 230.0 * 1.5 * TMD.travel / stroke
    result = run_frf(FrfJob(force_amplitude=big, **grid), progress=False)
    assert result.method == "stepped" and "exceeds the travel" in result.method_note
    assert result.contact_points > 0
    force = max(p.damper_force_peak_n for p in _exact(FrfJob(**grid)).points)
    limited = run_frf(FrfJob(force_limit=0.8 * force, **grid), progress=False)
    assert limited.method == "stepped" and "force limit" in limited.method_note
    assert _exact(FrfJob(force_limit=1.2 * force, **grid)).maximum.amplitude_ratio > 0


def test_which_configurations_are_exact():
    """The registry says which laws are linear; the ideal damper's F0, the real damper and the modal plant keep
    the stepped sine, and asking for the exact method there is a one-line error naming why."""
    assert {law.name for law in registry.laws() if law.linear} == {"none", "passive", "passive_emulated"}
    assert linear_frf.inapplicable(FrfJob(controller="passive_emulated")) is None
    for job, word in ((FrfJob(controller="C2"), "C2"),
                      (FrfJob(controller="passive_emulated", residual_force=2.0), "F0"),
                      (FrfJob(controller="passive", damper="mr"), "mr"), (FrfJob(plant="modal"), "modal")):
        assert word in linear_frf.inapplicable(job)
        with pytest.raises(ParameterError, match=r"^method = 'exact' is out of range with .*; allowed: stepped, auto$"):
            replace(job, method="exact")
    assert "no exact method" in run_frf(FrfJob(plant="modal", df=0.4), progress=False).method_note
    with pytest.raises(ParameterError, match="method = 'linear' is unknown"):
        FrfJob(method="linear")


def test_command_line_exact_by_default_and_refused_for_c2(tmp_path, capsys, loop):
    out = tmp_path / "frf"
    assert main(["frf", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frf_method"] == "exact" and summary["frf_method_note"] == "" and summary["simulated_time_s"] == 0
    # frf.csv's columns, less the law-state columns no grid point of the passive TMD has (twin.studies.frf)
    assert (out / "frf.csv").read_text().splitlines()[0].split(",") == [c for c in CSV_COLUMNS
                                                                         if c not in LAW_STATE_COLUMNS]
    assert summary["grid_points"] == 241 and summary["steady_points"] == 241
    capsys.readouterr()
    refused = tmp_path / "c2"
    assert main(["frf", "--controller", "C2", "--method", "exact", "--out", str(refused)]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and "method = 'exact'" in error and "'C2'" in error
    assert not refused.exists()
    stepped = tmp_path / "stepped"
    assert main(["frf", "--method", "stepped", "--fmin", "3.0", "--fmax", "3.2", "--df", "0.1", "--workers", "1",
                 "--out", str(stepped)]) == 0
    assert json.loads((stepped / "summary.json").read_text())["frf_method"] == "stepped"


class _Linear:
    """A law of one's own: f_des = gain * (the measured signal ``signal``)."""

    def __init__(self, gain: float, signal: str):
        self.gain, self.signal = gain, signal

    def reset(self):
        pass

    def __call__(self, measurements):
        return self.gain * getattr(measurements, self.signal)


@pytest.fixture
def own_laws():
    for name, signal in (("own_viscous", "stroke_velocity"), ("own_spring", "stroke")):
        registry.register(registry.Law(name, f"f = gain {signal} (a test law)", linear=True, dampers=("ideal",),
                                       design=lambda context, signal=signal: _Linear(context.den_hartog_damping, signal)))
    yield
    for name in ("own_viscous", "own_spring"):
        registry.unregister(name)


def test_a_linear_law_of_ones_own(own_laws):
    """``Law.linear`` on a law of one's own: its gains are probed, so c2 xdot_d is the emulated passive TMD's curve
    to rounding; a force on the stroke is refused (the ideal damper's clipping (7) makes it nonlinear)."""
    own = _exact(FrfJob(controller="own_viscous", df=0.05))
    emulated = _exact(FrfJob(controller="passive_emulated", df=0.05))
    np.testing.assert_allclose(own.column("amplitude_ratio"), emulated.column("amplitude_ratio"), rtol=1e-12)
    assert "clips it" in linear_frf.inapplicable(FrfJob(controller="own_spring"))
