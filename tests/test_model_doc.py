"""The model document (docs/model.md) as the project's one citation of its physics, kept true to the code.

* No tracked text file cites the notes that live outside the repository (they are not part of it; the model
  document and the paper's equation numbers are what the code and the docs cite).
* Every citation "docs/model.md §n" (in prose "the model document §n") names a section that exists.
* Every row of the document's parameter table that names a code attribute prints the value the code has, to the
  digits printed: the names are evaluated with each parameter class standing for its default instance and each
  controller for the defaults of its constructor.
"""

import dataclasses
import decimal
import importlib
import inspect
import re
import subprocess
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODEL_DOC = ROOT / "docs" / "model.md"

# The citations that must not appear, written in pieces so that this file does not match them itself.
_NOTES = "SP" + "EC"
FORBIDDEN = re.compile("|".join([
    r"\b" + _NOTES + r"\b",                       # the notes' name, in every form ("... §8", ".md", "'s 2-DOF")
    re.escape("research/" + "literature"),        # the literature notes
    r"\b" + re.escape("literature" + ".md"),
    re.escape(".." + "/shared"),                  # the folder outside the repository
    re.escape("/work/" + "shared"),
    r"\b" + re.escape("tech" + "notes"),         # the notes on the tools
]))

#: A citation of the model document and the sections it names (a list such as "§8, §9" or a range "§2-§4").
CITATION = re.compile(r"(?:docs/model\.md|model document)((?:\s*(?:,|-|and|or)?\s*§\s?\d+(?:\.\d+)*)+)")
SECTION_NUMBER = re.compile(r"§\s?(\d+(?:\.\d+)*)")
HEADING = re.compile(r"^#{2,4} (\d+(?:\.\d+)*)\.? \S", re.MULTILINE)

#: The modules whose names the parameter table may use.
CODE_MODULES = ("twin.plant.parameters", "twin.plant.mr_damper", "twin.plant.sensors", "twin.engine.stepped_sine",
                "twin.engine.jobs", "controllers.semi_active", "controllers.force_tracking")


def tracked_text_files() -> dict[str, str]:
    """Returns {path: text} of every tracked file that is UTF-8 text (no NUL byte)."""
    try:
        listing = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: no list of tracked files")
    files = {}
    for name in listing.decode().split("\0"):
        path = ROOT / name
        if not name or not path.is_file():
            continue
        data = path.read_bytes()
        if b"\0" in data:
            continue
        try:
            files[name] = data.decode("utf-8")
        except UnicodeDecodeError:
            continue
    return files


def forbidden_citations(files: dict[str, str]) -> list[str]:
    return [f"{name}:{text.count(chr(10), 0, match.start()) + 1}: {match.group(0)!r}"
            for name, text in sorted(files.items()) for match in FORBIDDEN.finditer(text)]


def test_the_forbidden_patterns_catch_the_old_citation_forms():
    cited = [f"({_NOTES} §1, eq. (3))", f"``{_NOTES}.md``", f"against {_NOTES}'s 2-DOF", f"({_NOTES} eqs. 7-8)",
             "research/" + "literature" + ".md §1", "literature" + ".md §1", ".." + "/shared/paper",
             "research/" + "tech" + "notes.md §3", "(tech" + "notes §1.5)"]
    assert all(FORBIDDEN.search(text) for text in cited)
    assert not any(FORBIDDEN.search(text) for text in ("docs/model.md §8", "MjSpec", "spec.compile()", "SPECTRUM"))


def test_no_tracked_file_cites_the_notes_outside_the_repository():
    files = tracked_text_files()
    assert len(files) > 100  # the repository's text files were found
    offenders = forbidden_citations(files)
    assert not offenders, "\n".join(offenders[:40])


def test_readme_links_the_model_document():
    readme = (ROOT / "README.md").read_text()
    assert "](docs/model.md)" in readme


def model_sections() -> set[str]:
    return set(HEADING.findall(MODEL_DOC.read_text()))


def test_the_model_document_has_the_sections_1_to_10_in_order():
    top = [number for number in HEADING.findall(MODEL_DOC.read_text()) if "." not in number]
    assert top == [str(n) for n in range(1, 11)]
    titles = re.findall(r"^## (\d+)\. (.+)$", MODEL_DOC.read_text(), re.MULTILINE)
    assert [title for _, title in titles[:9]] == [
        "System", "Control of the MR-STMD", "Equivalent stiffness and damping of the constrained force",
        "Compensation methods", "Force tracking in the real damper", "Evaluation", "Reference results",
        "Derived results", "What the paper leaves open and how the twin reads it"]


def test_every_citation_of_the_model_document_names_a_section_that_exists():
    sections = model_sections()
    cited, missing = 0, []
    for name, text in tracked_text_files().items():
        for match in CITATION.finditer(text):
            for number in SECTION_NUMBER.findall(match.group(1)):
                cited += 1
                if number not in sections:
                    line = text.count("\n", 0, match.start()) + 1
                    missing.append(f"{name}:{line}: {match.group(0)!r} (no section {number})")
    assert cited > 0
    assert not missing, "\n".join(missing)


def test_the_citation_pattern_reads_lists_and_ranges():
    text = "(docs/model.md §8, §9), the model document §2-§4 and docs/model.md §1.2 and §7"
    numbers = [SECTION_NUMBER.findall(m.group(1)) for m in CITATION.finditer(text)]
    assert numbers == [["8", "9"], ["2", "4"], ["1.2", "7"]]


def parameter_rows() -> list[dict]:
    """Returns the rows of the table of section 10 as dicts keyed by its header."""
    text = MODEL_DOC.read_text().split("\n## 10. Parameters", 1)[1].split("\n## ", 1)[0]
    lines = [line for line in text.splitlines() if line.startswith("|")]
    header = [cell.strip() for cell in lines[0].strip().strip("|").split("|")]
    rows = []
    for line in lines[2:]:
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        assert len(cells) == len(header), f"a row of {len(cells)} cells, not {len(header)}: {line}"
        rows.append(dict(zip(header, cells)))
    return rows


def code_namespace(names) -> dict:
    """Returns the values of ``names`` in the code: a dataclass as its default instance, another class as the
    defaults of its constructor's arguments, anything else as it is."""
    modules = [importlib.import_module(module) for module in CODE_MODULES]
    namespace = {}
    for name in names:
        found = [getattr(module, name) for module in modules if hasattr(module, name)]
        assert found, f"{name} is in none of {', '.join(CODE_MODULES)}"
        value = found[0]
        if isinstance(value, type) and dataclasses.is_dataclass(value):
            value = value()
        elif isinstance(value, type):
            parameters = inspect.signature(value.__init__).parameters.values()
            value = types.SimpleNamespace(**{p.name: p.default for p in parameters if p.default is not p.empty})
        namespace[name] = value
    return namespace


def printed_value_matches(printed: str, value) -> bool:
    """True when the table's text ``printed`` is ``value`` (a number to the digits printed)."""
    if value is None:
        return printed == "none"
    if isinstance(value, bool):
        return printed == ("true" if value else "false")
    if isinstance(value, str):
        return printed == repr(value)
    if isinstance(value, (tuple, list)):
        parts = [part.strip() for part in printed.split(",")]
        return len(parts) == len(value) and all(printed_value_matches(p, v) for p, v in zip(parts, value))
    number = decimal.Decimal(printed)
    half_digit = 0.5 * 10.0 ** number.as_tuple().exponent
    return abs(float(number) - float(value)) <= half_digit * (1 + 1e-9)


def test_printed_values_are_compared_to_the_digits_printed():
    assert printed_value_matches("656.40e3", 656400.27) and not printed_value_matches("656.48e3", 656400.27)
    assert printed_value_matches("0.896", 0.89576) and not printed_value_matches("0.896", 0.8966)
    assert printed_value_matches("0.03, 0.06, 0.09", (0.03, 0.06, 0.09))
    assert printed_value_matches("'massless'", "massless") and printed_value_matches("true", True)
    assert printed_value_matches("none", None) and not printed_value_matches("0", None)


def test_every_parameter_in_the_table_has_the_value_the_code_has():
    rows = [row for row in parameter_rows() if row["code"].startswith("`")]
    expressions = {row["code"].strip("`") for row in rows}
    heads = {re.match(r"[A-Za-z_]\w*", expression).group(0) for expression in expressions}
    namespace = code_namespace(heads)
    wrong = []
    for row in rows:
        expression = row["code"].strip("`")
        value = eval(expression, {"__builtins__": {}}, namespace)  # noqa: S307 - the document's own names
        if not printed_value_matches(row["value"], value):
            wrong.append(f"{row['symbol']}: {expression} is {value!r} in the code, {row['value']} in docs/model.md")
    assert len(rows) >= 60  # the table names the code for most of its rows
    assert not wrong, "\n".join(wrong)
