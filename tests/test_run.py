"""twin run / twin scenarios: the files, their consistency with physics (energy balance), and bad input
that exits with code 2 and leaves nothing on disk."""

import json

import numpy as np
import pytest

from twin.cli import main
from twin.studies.run import TIMESERIES_COLUMNS, measures, run_scenario
from twin.plant.scenarios import list_scenarios, load_scenario


def _staging_left(folder):
    return [p for p in folder.iterdir() if p.name.startswith(".")]


def test_run_writes_timeseries_summary_and_figure(tmp_path):
    out = tmp_path / "chirp"
    assert main(["run", "chirp_passive", "--out", str(out), "--duration", "2",
                 "--set", "excitation.amplitude_n=115", "--set", "seed=5"]) == 0
    table = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
    assert set(("time_s", "x1_m", "xd_m", "damper_force_n", "disturbing_force_n")) <= set(table.dtype.names)
    assert list(table.dtype.names) == list(TIMESERIES_COLUMNS)
    assert table.size == 2000 and table["time_s"][1] - table["time_s"][0] == pytest.approx(1e-3)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 5 and summary["versions"]["mujoco"]
    assert summary["parameters"]["scenario"]["excitation"]["amplitude_n"] == 115
    assert summary["measures"]["max_abs_x1_m"] == pytest.approx(np.max(np.abs(table["x1_m"])), rel=1e-9)
    assert np.max(np.abs(table["disturbing_force_n"])) == pytest.approx(115, rel=0.01)
    assert summary["timings"]["simulated_s"] == pytest.approx(2.0)
    assert (out / "time_histories.png").stat().st_size > 20_000
    assert not _staging_left(tmp_path)


def test_energy_measures_balance():
    # Work of the disturbing force = damper dissipation + bridge dissipation + mechanical energy left at the end
    # (passive TMD from rest; the deck, the MR-STMD mass, the rotor and the springs).
    scenario = load_scenario("passive_nominal", {"duration_s": 4.0, "outputs.measure_from_s": 0.0})
    run = run_scenario(scenario)
    m, rec = measures(run), run.record
    tmd, bridge = scenario.tmd, scenario.bridge
    v1, vd, x1, xd = rec.deck_velocity[-1], rec.stroke_velocity[-1], rec.deck_displacement[-1], rec.stroke[-1]
    stored = (0.5 * bridge.modal_mass * v1**2 + 0.5 * tmd.block_mass * (v1 + vd) ** 2
              + 0.5 * tmd.rotor_inertia * (vd / tmd.lever_arm) ** 2
              + 0.5 * bridge.modal_stiffness * x1**2 + 0.5 * tmd.spring_stiffness * xd**2)
    balance = m["damper_dissipated_energy_j"] + m["bridge_dissipated_energy_j"] + stored
    assert m["damper_dissipated_energy_j"] > 0
    # 0.2 %: held forces against trapezoidal velocities (O(h^2)); the end state is logged at the last step's
    # start. Measured: 0.05 %.
    assert balance == pytest.approx(m["disturbing_force_work_j"], rel=2e-3)


def test_scenarios_lists_every_built_in_on_one_line(capsys):
    assert main(["scenarios"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [line.split()[0] for line in lines] == [name for name, _ in list_scenarios()]


@pytest.mark.parametrize("arguments, words", [
    (["no_such_scenario"], "is neither a built-in nor a file"),
    (["passive_nominal", "--set", "controller.damping_gain=\"high\""], "controller.damping_gain = 'high'"),
    (["passive_nominal", "--set", "bridge.colour=3"], "bridge.colour is an unknown key"),
    (["passive_nominal", "--set", "damping_gain"], "is not key=value"),
    (["passive_nominal", "--duration", "-1"], "--duration = -1.0 s is out of range"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, arguments, words):
    out = tmp_path / "run"
    assert main(["run", *arguments, "--out", str(out)]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and words in error
    assert not out.exists() and not _staging_left(tmp_path)


def test_a_diverging_run_leaves_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    out_before = tmp_path / "kept"
    assert main(["run", "free_decay_locked", "--out", str(out), "--duration", "0.2",
                 "--set", "simulation.divergence_limit=0.005"]) == 1
    assert "diverged" in capsys.readouterr().err
    assert not out.exists() and not _staging_left(tmp_path)
    # An existing result folder survives a failed run unchanged.
    assert main(["run", "free_decay_locked", "--out", str(out_before), "--duration", "0.1"]) == 0
    before = (out_before / "summary.json").read_text()
    assert main(["run", "free_decay_locked", "--out", str(out_before), "--duration", "0.2",
                 "--set", "simulation.divergence_limit=0.005"]) == 1
    assert (out_before / "summary.json").read_text() == before and not _staging_left(tmp_path)
