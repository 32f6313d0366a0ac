"""Atomic file writes: a reader, or a second writer, never sees half a file.

`atomic_path(path)` yields a fresh temporary path in the target's folder (a unique name from
`tempfile.mkstemp`, so two processes writing the same file at once never share a temporary
file) and moves it onto `path` with `os.replace` when the block ends without an error; on an
error the temporary file is removed and `path` is left as it was. The last writer wins, and
whichever wins, `path` holds one whole file. `atomic_write_text` is the common case.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str | None = None) -> Iterator[Path]:
    """A temporary path to write instead of `path`, moved onto it when the block succeeds.

    Args:
        path: the file to write (its folder is created if missing).
        suffix: the temporary file's suffix (default: `path`'s own, for writers that pick a
            format by the file name, e.g. numpy's ``.npz``).

    Yields:
        The temporary file's path (it exists, empty; the writer may replace it).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix if suffix is None else suffix,
                                dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o644)  # mkstemp makes it private; the file is an ordinary output
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write `text` (UTF-8) into `path` atomically (module docstring); returns `path`."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)
