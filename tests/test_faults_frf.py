"""Faults and the fail-safe supervisor in the FRF chain with the real damper (FrfJob.faults, FrfJob.supervisor):
the batch engine's real-damper slots against TwinPlant (make_mr_plant) to the bit, the healthy chain unchanged by
the supervisor, what a permanent fault does to the loop, and the one-line refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from twin.cli import main
from twin.engine import batch
from twin.engine.factory import (fail_safe_supervisor, job_supervisor, make_plant, make_supervisor,
                                 passive_fallback_current)
from twin.engine.jobs import FrfJob, _run_frf_on_plants
from twin.engine.stepped_sine import SteadyStateCriterion
from twin.plant.faults import FRF_FAULT_KINDS
from twin.plant.parameters import ParameterError
from twin.plant.scenarios import load_scenario
from twin.plant.sensors import SensorParameters

# Three points around the C2 curve's upper peak, short dwells (1 s to 1.5 s): a cheap FRF of the whole chain.
SHORT = SteadyStateCriterion(block_duration=0.5, window_blocks=2, min_dwell=1.0, max_dwell=1.5)
COLUMNS = ("amplitude_ratio", "deck_amplitude_m", "stroke_amplitude_m", "damper_force_peak_n", "dwell_s")


def _job(faults=(), supervisor=False, controller="C2", **options):
    return FrfJob(controller=controller, damping_gain=0.7, damper="mr", fmin=2.9, fmax=3.0, df=0.05, criterion=SHORT,
                  faults=faults, supervisor=supervisor, **options)


def _same(a, b) -> bool:
    return all(np.array_equal(a.column(name), b.column(name)) for name in COLUMNS)


# noise_burst at 0.1 mm rms sits at the supervisor's noise threshold: its check fires and goes quiet again
# tens of times a second, so the law is restarted (the slot's reset) many times in each dwell.
@pytest.mark.parametrize("faults, supervisor", [(("lvdt_dropout",), False), (("lvdt_dropout",), True),
                                                (("noise_burst:1e-4",), True), (("load_cell_failure:stuck",), True),
                                                (("driver_stuck_2A",), False), (("lvdt_stuck", "driver_stuck_0A"), True),
                                                (("lvdt_offset:2e-3",), False), (("sensor_gain:load_cell:0.8",), False),
                                                (("yield_force_drift:0.75",), True), (("broken_spring",), False)])
def test_batch_slot_is_twin_plant_to_the_bit(faults, supervisor):
    job = _job(faults, supervisor)
    plant = _run_frf_on_plants(job, False)
    batched = batch.run_batch([job], progress=False)[0]
    assert _same(plant, batched)
    assert plant.supervisor_trips == batched.supervisor_trips
    assert plant.supervisor_causes == batched.supervisor_causes
    # Every sensor fault is caught; the driver's and the damper's are not seen.
    if supervisor and faults not in (("driver_stuck_2A",), ("yield_force_drift:0.75",)):
        assert sum(plant.supervisor_trips) >= 1


def test_restarts_happen_in_the_noise_case():
    """The case above that exercises the law's restart does restart it (TwinPlant's supervisor counts them)."""
    plant = make_plant(_job(("noise_burst:1e-4",), True))
    plant.reset()
    plant.run(2.95, 230.0, 1.0)
    assert plant.supervisor.restarts > 0 and plant.supervisor.trips >= 1


def test_healthy_chain_is_bit_identical_with_and_without_the_supervisor():
    off, on = _job(supervisor=False), _job(supervisor=True)
    batched = batch.run_batch([off, on], progress=False)
    assert _same(batched[0], batched[1])
    assert batched[1].supervisor_trips == [0, 0, 0] and batched[0].supervisor_trips is None
    assert _same(_run_frf_on_plants(on, False), batched[0])


def test_a_stuck_driver_takes_the_law_out_of_the_loop():
    """With the driver stuck the damper's current no longer depends on the law: the passive law and C2 give the
    same FRF to the bit (the sensors' noise is the same seed's)."""
    for fault in ("driver_stuck_0A", "driver_stuck_2A"):
        passive, c2 = batch.run_batch([_job((fault,), controller="passive"), _job((fault,))], progress=False)
        assert _same(passive, c2)
    healthy_passive, healthy_c2 = batch.run_batch([_job(controller="passive"), _job()], progress=False)
    assert not _same(healthy_passive, healthy_c2)  # the law matters when the driver works


def test_a_permanent_stuck_lvdt_reads_the_rest_value_as_a_dropout():
    """Held from t = 0 the stuck LVDT has no earlier reading: it reads 0, the dropout's value (and the load cell
    stuck reads 0 as the zero mode)."""
    results = batch.run_batch([_job(("lvdt_stuck",)), _job(("lvdt_dropout",)), _job(("load_cell_failure:stuck",)),
                               _job(("load_cell_failure",))], progress=False)
    assert _same(results[0], results[1]) and _same(results[2], results[3])


def test_one_supervisor_builder_for_scenarios_and_jobs():
    """make_supervisor (a scenario) and the FRF job's supervisor are fail_safe_supervisor; its fallback current
    gives Den Hartog's c2 at the design stroke (the energy balance, tests/test_faults.py)."""
    scenario = load_scenario("c2_mr_damper")

    class Law:
        def reset(self):
            pass

    from_scenario = make_supervisor(scenario, Law())
    direct = fail_safe_supervisor(scenario.tmd, scenario.design_bridge, SensorParameters(**scenario.sensors),
                                  scenario.settings.control_period)
    assert np.array_equal(from_scenario.row, direct.row)
    job = _job(supervisor=True)
    assert job_supervisor(job).fallback_current == passive_fallback_current(job.tmd, job.design_bridge_parameters)


@pytest.mark.parametrize("options, words", [
    (dict(damper="mr", faults=("lvdt_wobble",)), "allowed: " + ", ".join(FRF_FAULT_KINDS)),
    (dict(damper="mr", faults=("controller_crash",)), "out of range in an FRF"),
    (dict(damper="mr", faults=("power_loss",)), "out of range in an FRF"),
    (dict(damper="mr", faults=("noise_burst",)), "noise_burst:RMS"),
    (dict(damper="mr", faults=("noise_burst:0",)), "out of range"),
    (dict(damper="mr", faults=("load_cell_failure:loose",)), "zero, stuck"),
    (dict(damper="mr", faults=("driver_stuck_0A", "driver_stuck_2A")),
     "'driver_stuck_2A' contradicts faults entry 'driver_stuck_0A' = 'driver_stuck_0A' from 0 s: the current set to 2 A"),
    (dict(damper="mr", faults=("lvdt_dropout", "lvdt_stuck")), "contradicts"),
    (dict(damper="mr", faults=("load_cell_failure:zero", "load_cell_failure:stuck")), "contradicts"),
    (dict(damper="mr", faults=("yield_force_drift:0.8", "yield_force_drift:0.9")), "the yield set to"),
    (dict(damper="mr", faults=("lvdt_offset",)), "lvdt_offset:OFFSET"),
    (dict(damper="mr", faults=("lvdt_offset:0.1",)), "offset = 0.1 m is out of range"),
    (dict(damper="mr", faults=("sensor_gain:gyro:1.1",)), "sensor = 'gyro' is unknown; allowed: laser, lvdt"),
    (dict(damper="mr", faults=("sensor_gain:lvdt:20",)), "gain = 20 is out of range"),
    (dict(damper="mr", faults=("yield_force_drift:2",)), "factor = 2 is out of range"),
    (dict(faults=("lvdt_stuck",)), "no sensors and no current driver"),
    (dict(damper="mr", plant="modal", faults=("lvdt_stuck",)), "modal plant"),
    (dict(supervisor=True), "no sensors and no current driver"),
    (dict(damper="mr", controller="none", supervisor=True), "locked"),
])
def test_refusals_are_one_line(options, words):
    with pytest.raises(ParameterError) as error:
        FrfJob(**options)
    assert words in str(error.value) and "\n" not in str(error.value)


def test_cli_refuses_a_bad_fault_and_writes_nothing(tmp_path: Path, capsys):
    out = tmp_path / "frf"
    assert main(["frf", "--damper", "mr", "--fault", "lvdt_wobble", "--out", str(out)]) == 2
    assert main(["frf", "--fault", "lvdt_stuck", "--out", str(out)]) == 2
    assert main(["frf", "--supervisor", "--out", str(out)]) == 2
    # Contradictory faults: refused (nothing says which one would win).
    assert main(["frf", "--damper", "mr", "--fault", "driver_stuck_0A", "--fault", "driver_stuck_2A", "--out",
                 str(out)]) == 2
    assert not out.exists()
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 4 and all(line.startswith("twin frf: error:") for line in lines)
    assert "contradicts" in lines[-1]
