"""`InputError`: the one exception type of bad input, and the file readers that raise it.

Bad input is anything a user gives: a file (map, config, model, results), a config field, a
command-line value, a keyword argument. It raises `InputError`, a ValueError whose message
is one line that names the culprit (the file, the field and its index, the flag) and says what
is wrong. `vistrack.envs.config.ConfigError` (a bad env argument) is one. The `vistrack`
command turns an `InputError` into that one line on stderr and exit status 2; every other
exception is a bug and keeps its traceback (`vistrack.baselines.cli.main`).

The readers here turn what can go wrong with a user's file into an `InputError` naming it:
missing, a directory, unreadable, not UTF-8, not valid JSON or TOML, nested too deeply for
the parser (Python's parsers recurse: a deeply nested document ends in RecursionError).
"""

from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path
from typing import Any


class InputError(ValueError):
    """Bad input from a user; the message (one line) names the culprit."""


def read_text(path: str | os.PathLike[str], what: str = "file") -> str:
    """The text of a UTF-8 file, or an `InputError` naming it (``"{what} 'path' ..."``)."""
    p = Path(path)
    name = f"{what} {str(p)!r}"
    if not p.exists():
        raise InputError(f"{name} does not exist")
    if p.is_dir():
        raise InputError(f"{name} is a directory, not a file")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise InputError(f"{name} cannot be read: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise InputError(f"{name} is not UTF-8 text (byte {data[exc.start]:#04x} on line {line}); "
                         "save it as UTF-8") from None


def parse_json(text: str, source: str) -> Any:
    """A JSON document, or an `InputError` starting with `source` (invalid, or nested too deeply)."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{source}: invalid JSON: {exc}") from None
    except RecursionError:
        raise InputError(f"{source}: JSON nested too deeply to read") from None


def read_json(path: str | os.PathLike[str], what: str = "file") -> Any:
    """`read_text` and `parse_json` of a file."""
    return parse_json(read_text(path, what), f"{what} {str(Path(path))!r}")


def read_toml(path: str | os.PathLike[str], what: str = "file") -> dict[str, Any]:
    """A TOML file as a dict, or an `InputError` naming it (invalid TOML, nested too deeply, ...)."""
    text = read_text(path, what)
    source = f"{what} {str(Path(path))!r}"
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source} is not valid TOML: {exc}") from None
    except RecursionError:
        raise InputError(f"{source}: TOML nested too deeply to read") from None


def check_out_dir(path: str | os.PathLike[str], what: str = "--out") -> Path:
    """An output folder that can be created or written, checked without creating anything.

    The folder may exist (then it must be a folder) or not (then its nearest existing parent
    must be a writable folder).

    Raises:
        InputError: naming `what` and the path: a file, below a file, or not writable.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError(f"{what} {str(p)!r} is a file, not a folder")
    probe = p
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise InputError(f"{what} {str(p)!r} lies below {str(probe)!r}, which is a file, not a folder")
    if probe.exists() and not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(f"{what} {str(p)!r}: {str(probe)!r} is not writable")
    return p
