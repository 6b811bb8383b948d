"""A fuzz of the inputs: generated scenario files and command-line values end in exit 0, 1 or 2, with at most
3 lines on stderr and no traceback, and never touch a file outside the output folder.

Hypothesis draws scenario files from the schema's own sections and keys (and unknown ones), with values of
every TOML type, out of range, non-finite, path-like or absurdly long, and sometimes bytes that are no TOML
at all; and `twin frf` options with values of the same kinds. Each example runs the real command line
in-process, in an empty working folder, so a file written anywhere but `--out` is seen.
"""

import os

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from twin.cli import main
from twin.plant.scenarios import SCHEMA

SECTIONS = [s for s in SCHEMA if s] + ["colour"]
KEYS = {section: list(fields) + ["unknown_key"] for section, fields in SCHEMA.items()}
KEYS["colour"] = ["red"]
KEYS["sensors"] = ["stroke_range", "force_noise", "velocity_filter_hz", "unknown_key"]
KEYS["damper"] = KEYS["damper"] + ["residual_force", "remanence_widths", "driver_time_constant"]

_NUMBERS = st.sampled_from(["0", "-1", "1", "2.5", "3.0", "1e-9", "1e9", "1e400", "-1e400", "inf", "-inf", "nan",
                            "0.05", "230.0", "100000", "9223372036854775807"])
_STRINGS = st.sampled_from(['""', '"../../../x"', '"."', '".."', '"/etc/passwd"', '"C2"', '"passive"', '"mr"',
                            '"harmonic"', '"chirp"', '"free_decay"', '"nominal"', '"wolgograd"', '"x"',
                            '"' + "d" * 5000 + '"', '"a/b"', '"prototype"', '"known"', '"\\u00e9t\\u00e9"'])
_SCALARS = st.one_of(_NUMBERS, _STRINGS, st.sampled_from(["true", "false"]))
_VALUES = st.one_of(_SCALARS, st.lists(_NUMBERS, max_size=4).map(lambda v: "[" + ", ".join(v) + "]"),
                    st.just("{ a = 1 }"))


@st.composite
def scenario_texts(draw):
    if draw(st.integers(0, 9)) == 0:  # not TOML at all
        return draw(st.sampled_from([b"\x00\xff\xfe binary", "ü".encode("utf-16"), b"[[[[", b"a = [" * 3000,
                                     b"name = 'x'\n" * 2]))
    lines = []
    for key in draw(st.lists(st.sampled_from(KEYS[""] + ["colour_top"]), max_size=3, unique=True)):
        lines.append(f"{key} = {draw(_VALUES)}")
    if draw(st.booleans()):  # usually a valid excitation, so that the other sections are reached
        lines += ["[excitation]", 'type = "harmonic"', f"frequency_hz = {draw(st.sampled_from(['3.0', '0.01', '1e4', '-3']))}"]
    for section in draw(st.lists(st.sampled_from(SECTIONS), max_size=3, unique=True)):
        if section == "excitation" and "[excitation]" in lines:
            continue
        lines.append(f"[{section}]")
        for key in draw(st.lists(st.sampled_from(KEYS[section]), min_size=1, max_size=3, unique=True)):
            lines.append(f"{key} = {draw(_VALUES)}")
    return ("\n".join(lines) + "\n").encode()


def _files(folder):
    return {os.path.relpath(os.path.join(root, name), folder) for root, _, names in os.walk(folder) for name in names}


def _check(code, err, work, allowed_prefix):
    lines = err.strip().splitlines()
    event(f"exit {code}")
    assert code in (0, 1, 2), (code, err)
    assert len(lines) <= 3 and "Traceback" not in err and "internal error" not in err, err
    stray = {f for f in _files(work) if not f.startswith(allowed_prefix)}
    assert not stray, stray


# each example runs the real command: no deadline; the fixtures (cwd, capsys) are reset per example by hand
_FUZZ = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@settings(max_examples=60, **_FUZZ)
@given(text=scenario_texts())
def test_any_scenario_file_ends_in_one_line_or_a_run(tmp_path_factory, monkeypatch, capsys, text):
    work = tmp_path_factory.mktemp("work")
    monkeypatch.chdir(work)
    (work / "in").mkdir()
    (work / "in" / "s.toml").write_bytes(text)
    code = main(["run", "in/s.toml", "--out", "out", "--duration", "0.05", "--set", "outputs.figures=false"])
    err = capsys.readouterr().err
    _check(code, err, work, ("out" + os.sep, "in" + os.sep))
    assert (work / "in" / "s.toml").read_bytes() == text  # the input is never touched


_OPTION_VALUES = st.sampled_from(["0", "-1", "1", "0.7", "2", "230", "1e400", "nan", "inf", "-inf", "x", "",
                                  "1e6", "2.95", "3.05", "0.05", "1000", "9" * 400])
_CHOICES = {"--bridge": ["nominal", "lighter", "wolgograd", "../x"], "--controller": ["passive", "C2", "none", "skyhook"],
            "--damper": ["ideal", "oil"], "--plant": ["twin", "modal", "x"], "--start": ["predicted", "warm", "cold"],
            "--frequency-source": ["known", "zero_crossings", "guess"], "--rotor-model": ["massless", "prototype", "x"]}
_NUMERIC = ["--damping-gain", "--force-amplitude", "--residual-force", "--workers", "--fmin", "--fmax", "--df"]


@st.composite
def frf_arguments(draw):
    arguments = {"--fmin": "2.95", "--fmax": "3.05", "--df": "0.05", "--workers": "1"}  # a small grid unless drawn
    for option in draw(st.lists(st.sampled_from(_NUMERIC + list(_CHOICES)), min_size=1, max_size=4, unique=True)):
        arguments[option] = draw(st.sampled_from(_CHOICES[option])) if option in _CHOICES else draw(_OPTION_VALUES)
    if draw(st.integers(0, 5)) == 0:
        arguments["--bogus"] = "1"
    return [item for pair in arguments.items() for item in pair]


@settings(max_examples=40, **_FUZZ)
@given(arguments=frf_arguments())
def test_any_frf_option_values_end_in_one_line_or_an_frf(tmp_path_factory, monkeypatch, capsys, arguments):
    work = tmp_path_factory.mktemp("work")
    monkeypatch.chdir(work)
    try:
        code = main(["frf", *arguments, "--out", "out"])
    except SystemExit as exit_:  # argparse's own errors exit (one line, code 2: OneLineParser)
        code = exit_.code
    err = capsys.readouterr().err
    _check(code, err, work, ("out" + os.sep,))
