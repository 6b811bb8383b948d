"""The documentation: README.md stays short, every relative link of README.md and docs/*.md leads to a file (and
heading) that exists, every ``twin ...`` command line shown in README.md parses with the command line's own parser,
and no tracked text file speaks of the work sessions that wrote it."""

import re
import shlex
import subprocess
import urllib.parse
from pathlib import Path

import pytest

from twin.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]
README_MAX_LINES = 300

FENCE = re.compile(r"^(```|~~~)(.*?)$")
CODE_SPAN = re.compile(r"(`+)(.+?)\1")
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^()\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
#: A placeholder of a syntax summary (DIR, MU, B, NAME_OR_FILE, FILE.gif), not a value one would type.
PLACEHOLDER = re.compile(r"(?<![\w-])(?:[A-Z][A-Z_]*[A-Z]|[A-Z])(?![a-z0-9_])")
ORGANISATION = re.compile(r"\b(sixth|this|last|previous)\s+session", re.IGNORECASE)


def _blocks(text: str):
    """Splits markdown into (kind, info, text) pieces: ("code", info string, block) and ("prose", "", lines)."""
    pieces, lines, fence, info = [], [], None, ""
    for line in text.splitlines():
        stripped = line.strip()
        match = FENCE.match(stripped)
        if fence is None and match:
            pieces.append(("prose", "", "\n".join(lines)))
            lines, fence, info = [], match.group(1), match.group(2).strip()
        elif fence is not None and stripped == fence:
            pieces.append(("code", info, "\n".join(lines)))
            lines, fence = [], None
        else:
            lines.append(line)
    pieces.append(("prose" if fence is None else "code", info if fence else "", "\n".join(lines)))
    return pieces


def _prose(text: str) -> str:
    return "\n".join(piece for kind, _, piece in _blocks(text) if kind == "prose")


def github_slug(heading: str) -> str:
    """GitHub's anchor of a heading: links reduced to their text, lower case, punctuation dropped, spaces as -."""
    heading = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)
    return re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """The anchors of a page's headings, a repeated heading numbered as GitHub numbers it (-1, -2, ...)."""
    seen: dict[str, int] = {}
    result = set()
    for line in _prose(page.read_text(encoding="utf-8")).splitlines():
        match = HEADING.match(line)
        if not match:
            continue
        slug = github_slug(match.group(2))
        count = seen.get(slug, 0)
        seen[slug] = count + 1
        result.add(slug if count == 0 else f"{slug}-{count}")
    return result


def relative_links(page: Path):
    """(target, anchor) of every link and image of a page that is not a URL, outside code."""
    prose = CODE_SPAN.sub("", _prose(page.read_text(encoding="utf-8")))
    for target in LINK.findall(prose):
        if SCHEME.match(target):
            continue
        path, _, anchor = urllib.parse.unquote(target).partition("#")
        yield path, anchor


def test_readme_is_at_most_300_lines():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines, at most {README_MAX_LINES}"


def test_github_slug_of_the_headings_used():
    assert github_slug("The ideal damper's force limit (`--force-limit`)") == "the-ideal-dampers-force-limit---force-limit"
    assert github_slug("Sweeps: `twin sweep`") == "sweeps-twin-sweep"
    assert github_slug("The dm_control environment: `twin.env.load`") == "the-dm_control-environment-twinenvload"


@pytest.mark.parametrize("page", PAGES, ids=lambda page: page.relative_to(ROOT).as_posix())
def test_every_relative_link_leads_to_a_file_and_heading(page):
    broken = []
    for path, anchor in relative_links(page):
        target = (page.parent / path).resolve() if path else page
        if not target.exists():
            broken.append(f"{path}: no such file")
        elif anchor and target.suffix == ".md" and anchor not in anchors(target):
            broken.append(f"{path}#{anchor}: no such heading in {target.relative_to(ROOT).as_posix()}")
    assert not broken, f"{page.relative_to(ROOT)}: " + "; ".join(broken)


def test_a_missing_file_or_heading_is_found(tmp_path):
    page = tmp_path / "page.md"
    (tmp_path / "other.md").write_text("# A heading\n\n```toml\n# not a heading\n```\n", encoding="utf-8")
    page.write_text("[a](other.md#a-heading) [b](other.md#not-a-heading) [c](missing.md) [d](https://x.org/y)\n"
                    "`[e](in_code.md)`\n", encoding="utf-8")
    links = list(relative_links(page))
    assert links == [("other.md", "a-heading"), ("other.md", "not-a-heading"), ("missing.md", "")]
    assert anchors(tmp_path / "other.md") == {"a-heading"}


def command_lines(text: str) -> list[list[str]]:
    """The shell words after ``twin`` (or ``python -m twin``) of every command shown in README's shell blocks
    (continuation lines joined, comments and environment assignments dropped, ``&&`` chains split) and of every
    inline code span that is a command one can type (no placeholder such as DIR, no [optional] or a|b part)."""
    commands = []
    shell = [piece for kind, info, piece in _blocks(text) if kind == "code" and info in ("bash", "sh", "shell", "")]
    for block in shell:
        for line in block.replace("\\\n", " ").splitlines():
            commands += _twin_words(shlex.split(line, comments=True))
    for span in CODE_SPAN.findall(_prose(text)):
        words = re.sub(r"^([A-Z_][A-Z0-9_]*=\S+\s+)+", "", span[1].strip())
        if re.match(r"^(twin|python -m twin)\s", words) and not re.search(r"[\[|]|\.\.\.", words) \
                and not PLACEHOLDER.search(words):
            commands += _twin_words(shlex.split(words))
    return commands


def _twin_words(words: list[str]) -> list[list[str]]:
    commands, segment = [], []
    for word in [*words, "&&"]:
        if word not in ("&&", ";", "||"):
            segment.append(word)
            continue
        while segment and re.match(r"^[A-Z_][A-Z0-9_]*=", segment[0]):
            segment = segment[1:]
        if segment[:1] == ["twin"]:
            commands.append(segment[1:])
        elif segment[:3] == ["python", "-m", "twin"]:
            commands.append(segment[3:])
        segment = []
    return commands


def parse_errors(words: list[str]) -> str | None:
    """None if the command line parses with ``twin``'s parser (as ``twin.cli.main`` parses it), else the error."""
    parser = build_parser()
    try:
        args, extra = parser.parse_known_args(words)
    except SystemExit as stop:
        return f"argparse stopped with exit code {stop.code}"
    if extra:
        return f"unrecognized arguments: {' '.join(extra)}"
    return None


def test_every_twin_command_line_in_the_readme_parses(capsys):
    commands = command_lines(README.read_text(encoding="utf-8"))
    # The quick start's first line and the three commands of reproducing the paper are among those checked.
    for expected in (["frf", "--out", "out/passive"], ["paper", "--quick", "--out", "out/paper_quick"],
                     ["validate", "--out", "out/validation"], ["experiment", "--quick", "--out", "out/experiment"]):
        assert expected in commands
    # A span of the command's name alone (`twin design`) names the command: it has to exist.
    names = build_parser().commands.choices
    assert not [words[0] for words in commands if len(words) == 1 and words[0] not in names]
    failed = {" ".join(words): error for words in commands if len(words) > 1 and (error := parse_errors(words))}
    assert not failed, f"README command lines that do not parse: {failed}; {capsys.readouterr().err.strip()}"


def test_a_command_line_that_does_not_parse_is_found(capsys):
    text = ("```bash\nMUJOCO_GL=egl twin frf --dampr mr --out out/x  # a misspelt option\n"
            "pip install -e . && twin validate --out out/v\n```\n"
            "`twin paper --out DIR` is a summary; `python -m twin run bridge_drift_c2` is a command.\n")
    commands = command_lines(text)
    assert commands == [["frf", "--dampr", "mr", "--out", "out/x"], ["validate", "--out", "out/v"],
                        ["run", "bridge_drift_c2"]]
    assert parse_errors(commands[0]) is not None
    assert parse_errors(commands[1]) is None
    assert parse_errors(["frf", "--force-amplitude", "many"]) is not None
    capsys.readouterr()


def test_the_readme_python_examples_compile():
    examples = [piece for kind, info, piece in _blocks(README.read_text(encoding="utf-8"))
                if kind == "code" and info == "python"]
    assert examples
    for example in examples:
        compile(example, "README.md", "exec")


def test_no_tracked_text_file_speaks_of_work_sessions():
    try:
        listed = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    found = []
    for name in listed.decode("utf-8", "surrogateescape").split("\0"):
        path = ROOT / name
        if not name or not path.is_file():
            continue
        data = path.read_bytes()
        if b"\0" in data[:8192]:
            continue  # a binary file
        for match in ORGANISATION.finditer(data.decode("utf-8", "replace")):
            found.append(f"{name}: {match.group(0)!r}")
    assert not found, "; ".join(found)
