"""The reproduction pipeline of ``twin paper``: every figure, table and claim is produced."""

import json

from twin.studies.paper import PaperRun, curve_jobs, run_paper


def test_curve_list_covers_figures_8_and_11_and_the_force_amplitude_study():
    jobs = curve_jobs(PaperRun(quick=True))
    controllers = {(j.controller, j.damping_gain, j.residual_force) for j in jobs.values()}
    for law in ("C1", "C2", "C3"):
        assert (law, 1.0, 2.0) in controllers and (law, 0.7, 2.0) in controllers
    for f0 in (0.0, 2.0, 4.0):
        assert ("C2", 0.5, f0) in controllers and ("C1", 0.5, f0) in controllers
    fw = PaperRun().force_amplitude
    assert {j.force_amplitude for j in jobs.values() if j.controller == "passive"} == {fw / 2, fw, 2 * fw}


def test_pipeline_writes_figures_tables_and_claims(tmp_path):
    """The modal plant on a very coarse grid: checks the pipeline, not the paper's numbers."""
    out = tmp_path / "paper"
    summary = run_paper(out, PaperRun(quick=True, df=0.3, plant="modal", workers=2), verbose=False)
    for name in ("fig8_frf.png", "fig9_equivalent.png", "fig10_loops.png", "fig11_residual_force.png",
                 "fig_force_amplitude.png", "summary.json", "claims.md"):
        assert (out / name).is_file(), name
    assert len(list((out / "curves").glob("*.csv"))) == len(summary["curves"])
    stored = json.loads((out / "summary.json").read_text())
    assert stored["settings"]["force_amplitude_n"] > 0
    assert all({"claim", "twin", "holds", "evidence"} <= set(c) for c in stored["claims"])
    assert "| claim (docs/model.md §7) |" in (out / "claims.md").read_text()
