"""Reading TOML files: the one place where scenario and sweep files are parsed.

Before the parser sees a file, a linear scan refuses what would make it fail in ways that name
nothing: arrays or inline tables nested deeper than :data:`~mrafsc.config.values.MAX_DEPTH`
(Python's parser recurses and would raise RecursionError) and integers too long for Python's
integer conversion. Both are reported with the table, key and line they are on.
"""

from __future__ import annotations

import os
import sys
import tomllib
from pathlib import Path
from typing import Any

from .._validation import closest
from .values import MAX_DEPTH, check_depth, short

__all__ = ["read_toml", "parse_toml", "MAX_FILE_BYTES"]

#: Largest scenario or sweep file read (bytes).
MAX_FILE_BYTES = 1 << 20


def _near_file(path: Path) -> str:
    """``"; did you mean 'folder/name.toml'?"`` for the TOML file beside ``path`` closest to its name, else ``"."``."""
    try:
        folder = path.parent
        names = sorted(q.name for q in folder.glob("*.toml")) if folder.is_dir() else []
    except (OSError, ValueError):
        return "."
    near = closest(path.name, names)
    return f"; did you mean {str(folder / near)!r}?" if near is not None else "."


def read_toml(path: str | os.PathLike[str], *, what: str = "Scenario file") -> dict[str, Any]:
    """Parse the TOML file ``path``.

    Raises
    ------
    FileNotFoundError
        If the file does not exist or is not a file.
    ValueError
        If it cannot be read, is not UTF-8, is larger than :data:`MAX_FILE_BYTES`, is not valid
        TOML, or nests values deeper than :data:`~mrafsc.config.values.MAX_DEPTH`; the message
        names the file (and the table, key and line where the scan finds them).
    """
    p = Path(path)
    name = short(str(p))
    try:
        is_file = p.is_file()
    except (OSError, ValueError):  # a name the file system refuses (too long, NUL)
        is_file = False
    if not is_file:
        raise FileNotFoundError(f"{what} {name} does not exist or is not a file{_near_file(p)}")
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ValueError(f"{what} {name} has {size} bytes; at most {MAX_FILE_BYTES} are read.")
        with p.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
        text = raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{what} {name} cannot be read: {short(str(exc), 200)}.") from None
    return parse_toml(text, f"{what} {name}")


def parse_toml(text: str, source: str = "The TOML text") -> dict[str, Any]:
    """Parse TOML ``text``; errors start with ``source`` (e.g. "Scenario file 'x.toml'")."""
    _scan(text, source)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{source} is not valid TOML: {short(str(exc), 200)}.") from None
    except (RecursionError, ValueError) as exc:  # the scan should have caught these first
        raise ValueError(f"{source} cannot be parsed: {short(str(exc), 200)}.") from None
    try:
        check_depth(data, "top level")
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    return data


def _scan(text: str, source: str) -> None:
    """Refuse deep nesting and over-long integers, naming the table, key and line."""
    max_digits = sys.get_int_max_str_digits() or 1 << 30
    depth = 0
    i, n = 0, len(text)
    line = 1
    table = "top level"
    key = ""
    at_line_start = True
    digits = 0
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            at_line_start = True
            digits = 0
            i += 1
            continue
        if c in " \t\r":
            i += 1
            digits = 0
            continue
        if c == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if c in "\"'":
            triple = text.startswith(c * 3, i)
            if triple:
                j = text.find(c * 3, i + 3)
                while c == '"' and j > 0 and _escaped(text, j):
                    j = text.find(c * 3, j + 1)
                end = n if j < 0 else j + 3
                while end < n and text[end] == c:  # """a"""" ends at the last quote
                    end += 1
                line += text.count("\n", i, end)
            else:
                j = i + 1
                while j < n and text[j] != c and text[j] != "\n":
                    j += 2 if (c == '"' and text[j] == "\\") else 1
                end = min(j + 1, n)
            if at_line_start and depth == 0:
                key = text[i:end]
            i = end
            at_line_start = False
            digits = 0
            continue
        if at_line_start and depth == 0:
            at_line_start = False
            if c == "[":  # a table header: [name] or [[name]]
                j = text.find("\n", i)
                header = text[i : n if j < 0 else j].split("#")[0].strip().strip("[]").strip()
                table = header or table
                key = ""
                i = n if j < 0 else j
                continue
            j = text.find("=", i)
            eol = text.find("\n", i)
            if j > i and (eol < 0 or j < eol):
                key = text[i:j].strip()
                i = j + 1
            else:
                i += 1
            continue
        if c in "[{":
            depth += 1
            if depth > MAX_DEPTH:
                raise ValueError(
                    f"{source}: [{_clip(table)}] {_clip(key)} (line {line}): lists or inline tables are "
                    f"nested more than {MAX_DEPTH} deep."
                )
        elif c in "]}":
            depth = max(depth - 1, 0)
        if c.isdigit():
            digits += 1
            if digits > max_digits:
                raise ValueError(
                    f"{source}: [{_clip(table)}] {_clip(key)} (line {line}): a number with more than "
                    f"{max_digits} digits; numbers must be finite and at most 1e12 in magnitude."
                )
        elif c != "_":
            digits = 0
        i += 1


def _clip(text: str, limit: int = 60) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _escaped(text: str, j: int) -> bool:
    """Whether the quote at ``j`` is escaped by an odd number of backslashes."""
    k = j - 1
    count = 0
    while k >= 0 and text[k] == "\\":
        count += 1
        k -= 1
    return count % 2 == 1
