"""Reliability, classes 1 and 2: an output folder never loses a user's file, and no name climbs out of it.

A command writes only into a folder that does not exist, is empty, or holds this tool's own earlier
output of the same kind (its manifest ``.twin-output.json``); anything else is one line and exit 2 before
any computation, and every file on disk is left as it was.
"""

import json
import os
import stat

import pytest

from twin.cli import main
from twin.outputs.files import MANIFEST, ordinary_mode

FRF = ["frf", "--fmin", "2.9", "--fmax", "3.1", "--df", "0.1", "--workers", "1"]
RUN = ["run", "free_decay_locked", "--duration", "0.05"]
SCENARIO = ('description = "mine"\nduration_s = 0.05\n[controller]\nname = "none"\n'
            '[excitation]\ntype = "free_decay"\ninitial_displacement_m = 0.01\n')


def _snapshot(folder):
    """Every file under ``folder`` with its bytes and mode (links not followed)."""
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = os.path.join(root, name)
            info = os.lstat(path)
            content = None
            if stat.S_ISREG(info.st_mode):
                with open(path, "rb") as handle:
                    content = handle.read()
            out[os.path.relpath(path, folder)] = (stat.S_IMODE(info.st_mode), content)
    return out


def _refused(capsys, arguments, words):
    assert main(arguments) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert words in err, err
    return err


@pytest.mark.parametrize("command", [FRF, RUN], ids=["frf", "run"])
def test_a_folder_holding_a_users_file_is_refused_and_kept(tmp_path, capsys, command):
    out = tmp_path / "d"
    out.mkdir()
    (out / "notes.txt").write_text("x\n")
    before = _snapshot(tmp_path)
    err = _refused(capsys, [*command, "--out", str(out)], "holds files this tool did not write (notes.txt)")
    assert "allowed: a new or empty folder" in err
    assert _snapshot(tmp_path) == before


@pytest.mark.parametrize("command", [FRF, RUN], ids=["frf", "run"])
def test_out_naming_a_file_is_refused(tmp_path, capsys, command):
    target = tmp_path / "result.csv"
    target.write_text("mine\n")
    _refused(capsys, [*command, "--out", str(target)], "is a file")
    assert target.read_text() == "mine\n" and sorted(p.name for p in tmp_path.iterdir()) == ["result.csv"]
    # ... and a path below a file cannot be made either
    _refused(capsys, [*command, "--out", str(target / "sub")], "which is a file")


def test_the_working_folder_and_its_parents_are_refused_even_when_empty(tmp_path, capsys, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    for out in (".", str(work), "..", str(tmp_path)):
        _refused(capsys, [*RUN, "--out", out], "is the working folder or contains it")
    (work / "data.txt").write_text("keep\n")
    _refused(capsys, [*RUN, "--out", "."], "is the working folder")
    assert sorted(p.name for p in work.iterdir()) == ["data.txt"]


def test_a_scenario_run_into_the_folder_holding_its_file_is_refused(tmp_path, capsys):
    folder = tmp_path / "study"
    folder.mkdir()
    scenario = folder / "mine.toml"
    scenario.write_text(SCENARIO)
    before = _snapshot(tmp_path)
    _refused(capsys, ["run", str(scenario), "--out", str(folder)], "holds files this tool did not write (mine.toml)")
    assert _snapshot(tmp_path) == before


def test_a_symbolic_link_is_never_followed_to_empty_its_target(tmp_path, capsys):
    target = tmp_path / "precious"
    target.mkdir()
    (target / "thesis.tex").write_text("years of work\n")
    link = tmp_path / "link"
    link.symlink_to(target, target_is_directory=True)
    before = _snapshot(tmp_path)
    _refused(capsys, [*RUN, "--out", str(link)], "is a symbolic link")
    assert _snapshot(tmp_path) == before
    # An empty target behind the link is not replaced through it either.
    empty = tmp_path / "empty"
    empty.mkdir()
    (tmp_path / "link2").symlink_to(empty, target_is_directory=True)
    _refused(capsys, [*RUN, "--out", str(tmp_path / "link2")], "is a symbolic link")
    assert empty.is_dir() and not list(empty.iterdir())


def test_own_earlier_output_is_replaced_atomically_and_anything_added_is_protected(tmp_path, capsys):
    out = tmp_path / "run"
    assert main([*RUN, "--out", str(out)]) == 0
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["kind"] == "run" and set(manifest["files"]) == {p.name for p in out.iterdir()} - {MANIFEST}
    first = (out / "summary.json").read_text()
    assert main([*RUN, "--out", str(out), "--duration", "0.08"]) == 0  # replaced: the tool's own output
    second = json.loads((out / "summary.json").read_text())
    assert second["timings"]["simulated_s"] == pytest.approx(0.08) and (out / "summary.json").read_text() != first
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging or old folder left
    (out / "my_plot.png").write_bytes(b"not the tool's")
    before = _snapshot(tmp_path)
    _refused(capsys, [*RUN, "--out", str(out)], "holds files the earlier 'twin run' did not write (my_plot.png)")
    assert _snapshot(tmp_path) == before


def test_another_commands_output_is_refused(tmp_path, capsys):
    out = tmp_path / "result"
    assert main([*RUN, "--out", str(out)]) == 0
    before = _snapshot(tmp_path)
    _refused(capsys, [*FRF, "--out", str(out)], "holds a 'twin run' output; allowed")
    assert _snapshot(tmp_path) == before
    # A forged manifest of another tool is not ours either.
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / MANIFEST).write_text(json.dumps({"tool": "else", "kind": "run", "files": []}))
    _refused(capsys, [*RUN, "--out", str(tmp_path / "other")], "holds files this tool did not write")


def test_permissions_of_an_existing_folder_are_kept_and_new_ones_are_ordinary(tmp_path):
    kept = tmp_path / "kept"
    kept.mkdir()
    os.chmod(kept, 0o750)
    assert main([*RUN, "--out", str(kept)]) == 0
    assert stat.S_IMODE(kept.stat().st_mode) == 0o750 and (kept / "summary.json").is_file()
    new = tmp_path / "a" / "new"
    assert main([*RUN, "--out", str(new)]) == 0
    assert stat.S_IMODE(new.stat().st_mode) == ordinary_mode(directory=True)
    assert stat.S_IMODE((tmp_path / "a").stat().st_mode) == ordinary_mode(directory=True)
    for path in new.iterdir():
        assert stat.S_IMODE(path.stat().st_mode) == ordinary_mode(directory=False), path


def test_a_failed_run_leaves_no_parent_folder_it_made(tmp_path, capsys):
    out = tmp_path / "made" / "for" / "run"
    assert main([*RUN, "--out", str(out), "--duration", "0.2", "--set", "simulation.divergence_limit=0.005"]) == 1
    assert "diverged" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_view_html_never_replaces_a_users_file_or_a_folder(tmp_path, capsys):
    page = tmp_path / "view.html"
    page.write_text("<html>my own page</html>")
    _refused(capsys, ["view", "free_decay_locked", "--duration", "0.1", "--html", str(page)],
             "is a file this tool did not write")
    assert page.read_text() == "<html>my own page</html>"
    _refused(capsys, ["view", "free_decay_locked", "--duration", "0.1", "--html", str(tmp_path)], "is a folder")
    ours = tmp_path / "ours.html"
    for _ in range(2):  # a page the tool wrote is replaced by the next run
        assert main(["view", "free_decay_locked", "--duration", "0.1", "--html", str(ours)]) == 0
    assert stat.S_IMODE(ours.stat().st_mode) == ordinary_mode()


def test_sweep_folder_rule_and_ordinary_point_file_permissions(tmp_path, capsys):
    sweep = ["sweep", "free_decay_locked", "--grid", "duration_s=0.05,0.06", "--workers", "1"]
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "results.csv").write_text("mine\n")
    _refused(capsys, [*sweep, "--out", str(foreign)], "holds files this tool did not write (results.csv)")
    assert sorted(p.name for p in foreign.iterdir()) == ["results.csv"]
    out = tmp_path / "sweep"
    assert main([*sweep, "--out", str(out)]) == 0
    assert "2 computed" in capsys.readouterr().out
    assert main([*sweep, "--out", str(out)]) == 0  # resumed: the sweep's own folder
    assert "2 reused" in capsys.readouterr().out
    assert stat.S_IMODE((out / "points").stat().st_mode) == ordinary_mode(directory=True)
    for path in [*out.iterdir(), *(out / "points").iterdir()]:
        if path.is_file():
            assert stat.S_IMODE(path.stat().st_mode) == ordinary_mode(), path
    _refused(capsys, [*RUN, "--out", str(out)], "holds a 'twin sweep' output")


# ---------------------------------------------------------------------------------------------
# Class 2: names that become paths
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["", "../../../x", "..", ".", ".hidden", "a/b", "a\\b", "x" * 101, "tab\tname",
                                  "/abs"])
def test_a_scenario_name_that_is_not_a_plain_file_name_is_refused(tmp_path, capsys, monkeypatch, name):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out" / "run").mkdir(parents=True)
    (tmp_path / "out" / "run" / "earlier.txt").write_text("kept\n")
    scenario = tmp_path / "s.toml"
    scenario.write_text(f"name = {json.dumps(name)}\n" + SCENARIO)
    before = _snapshot(tmp_path)
    _refused(capsys, ["run", str(scenario)], "is not a plain file name; allowed: 1 to 100 letters, digits")
    _refused(capsys, ["run", "free_decay_locked", "--set", f"name={json.dumps(name)}"], "is not a plain file name")
    assert _snapshot(tmp_path) == before


def test_a_plain_scenario_name_becomes_the_default_output_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main([*RUN, "--set", 'name="decay-1.b_2"']) == 0
    assert (tmp_path / "out" / "run" / "decay-1.b_2" / "summary.json").is_file()


def test_an_interruption_after_the_output_is_in_place_says_so_and_keeps_it(tmp_path, capsys, monkeypatch):
    """A signal that lands after the folder was put in place (the command printing its summary) says which
    output is complete, not 'no output written'."""
    import builtins
    out = tmp_path / "run"
    real, raised = builtins.print, []

    def stopping_print(*args, **kwargs):  # the run's own summary line, after the folder is in place
        if out.exists() and not raised:
            raised.append(True)
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr("builtins.print", stopping_print)
    code = main(RUN + ["--out", str(out)])
    monkeypatch.undo()
    assert code == 130
    err = capsys.readouterr().err
    assert f"interrupted after its output was written: {out} (complete)" in err
    assert (out / MANIFEST).exists() and (out / "summary.json").exists()


def test_stopped_between_the_two_renames_the_earlier_output_is_back(tmp_path, monkeypatch):
    """Replacing an earlier output takes two renames (old aside, new in); an interruption between them puts
    the earlier output back and leaves no '.old' folder."""
    from twin.outputs import files
    out = tmp_path / "result"
    with files.atomic_directory(out, "run") as staging:
        (staging / "a.txt").write_text("first")
    real_replace = os.replace

    def interrupted_replace(source, destination):
        if str(source).startswith(str(tmp_path / ".result.")) and "old" not in str(source):
            raise KeyboardInterrupt  # the new folder's rename
        return real_replace(source, destination)

    monkeypatch.setattr(files.os, "replace", interrupted_replace)
    with pytest.raises(KeyboardInterrupt):
        with files.atomic_directory(out, "run") as staging:
            (staging / "a.txt").write_text("second")
    monkeypatch.undo()
    assert (out / "a.txt").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result"]
