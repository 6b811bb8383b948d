"""Reading TOML text with bounded nesting: every TOML the twin reads (scenario, bridge and design files, sweep
files, ``--set`` and ``--grid`` values) goes through :func:`parse_toml`.

:func:`tomllib.loads` recurses once per nested array or inline table (a ``RecursionError`` after about a
thousand), and takes a time quadratic in the number of parts of a dotted key (``[a.a.a...]`` with 100 000
parts: about 10 s) before it builds a table nested that deep, which a deep copy or a validation that walks it
cannot take. The twin's files nest a few levels (a table, a list in it, a list of tables), so
:func:`parse_toml` refuses more than :data:`MAX_NESTING` levels, as a :class:`tomllib.TOMLDecodeError` (every
reader reports it as invalid TOML, one line): a dotted key that long is found by a linear scan of the text
before tomllib sees it, a deeper nest of arrays or inline tables by tomllib itself or by a walk of the result.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from controllers.registry import ParameterError

__all__ = ["MAX_NESTING", "parse_toml", "read_toml_file"]

#: The most levels of tables and arrays a TOML document may nest (the twin's own files use at most three).
MAX_NESTING = 32

# Outside strings and comments: what a dotted key's parts, the spaces around its dots and its dots are made of
# (anything else ends a key), and where a string or a comment starts.
_KEY_OR_SPACE = re.compile(r"[\w \t\-]*")
_BASIC_STRING_END = re.compile(r'(?:[^"\\\n]|\\.)*"')
_MULTILINE_BASIC_END = re.compile(r'(?:[^"\\]|\\.|"(?!""))*"""', re.DOTALL)


def read_toml_file(path, what: str) -> dict:
    """Returns the TOML document of the file ``path`` (:func:`parse_toml`); raises ParameterError, one line naming the
    file, where it cannot be read as one (``what`` names the kind of file in the allowed value, e.g. 'scenario
    file')."""
    try:
        return parse_toml(Path(path).read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise ParameterError(f"{path}: not valid TOML ({' '.join(str(error).split())[:200]}); allowed: a TOML "
                             f"{what}") from None
    except UnicodeDecodeError as error:
        raise ParameterError(f"{path}: not UTF-8 text (byte {error.start}: {error.reason}); allowed: a UTF-8 TOML "
                             f"{what}") from None
    except OSError as error:
        raise ParameterError(f"{path}: cannot be read ({error.strerror or error}); allowed: a readable TOML {what}") \
            from None


def parse_toml(text: str) -> dict:
    """Returns ``tomllib.loads(text)``; raises :class:`tomllib.TOMLDecodeError` for invalid TOML and for
    tables or arrays nested more than :data:`MAX_NESTING` levels deep (a dotted key of more parts included)."""
    _check_dotted_keys(text)
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise tomllib.TOMLDecodeError(_too_deep()) from None
    _check_depth(data)
    return data


def _too_deep() -> str:
    return f"tables or arrays nested more than {MAX_NESTING} levels deep"


def _check_dotted_keys(text: str) -> None:
    """Raises TOMLDecodeError at the first dotted key of more than MAX_NESTING parts, in one pass over the text
    (strings and comments skipped; a float has one dot, and a comma, bracket or new line ends it). An
    unterminated string ends the scan: tomllib reports it, and it reads nothing after it."""
    if text.count(".") <= MAX_NESTING:
        return
    dots, position, size = 0, 0, len(text)
    while position < size:
        position = _KEY_OR_SPACE.match(text, position).end()
        if position >= size:
            return
        char = text[position]
        if char == ".":
            dots += 1
            if dots > MAX_NESTING:
                line = text.count("\n", 0, position) + 1
                raise tomllib.TOMLDecodeError(f"line {line}: a dotted key of more than {MAX_NESTING} parts, "
                                              + _too_deep())
            position += 1
        elif char in "\"'":
            position = _string_end(text, position)
            if position < 0:
                return
        elif char == "#":
            end = text.find("\n", position)
            position, dots = (size if end < 0 else end), 0
        else:
            position, dots = position + 1, 0


def _string_end(text: str, start: int) -> int:
    """Returns the position after the string that starts at ``start`` (-1: it does not end)."""
    if text.startswith('"""', start):
        match = _MULTILINE_BASIC_END.match(text, start + 3)
        return -1 if match is None else match.end()
    if text.startswith("'''", start):
        end = text.find("'''", start + 3)
        return -1 if end < 0 else end + 3
    if text[start] == '"':
        match = _BASIC_STRING_END.match(text, start + 1)
        return -1 if match is None else match.end()
    end = text.find("'", start + 1)
    return -1 if end < 0 or "\n" in text[start:end] else end + 1


def _check_depth(data) -> None:
    """Raises TOMLDecodeError if tables and arrays nest more than MAX_NESTING levels (walked without recursion)."""
    stack = [(data, 1)]
    while stack:
        value, depth = stack.pop()
        if depth > MAX_NESTING:
            raise tomllib.TOMLDecodeError(_too_deep())
        children = value.values() if isinstance(value, dict) else value
        stack.extend((child, depth + 1) for child in children if isinstance(child, (dict, list)))
