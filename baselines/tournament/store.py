"""The results store: DIR/results.jsonl (one JSON row per episode) and DIR/config.json.

Every row carries the config hash and its key (pursuer, evader, map, seed). Rows are
appended and flushed one at a time, so a killed run loses at most the episodes in
flight; the OS keeps flushed rows even when the process is killed (no fsync: power loss
is out of scope). On open, the store reads the rows already there, keeps them, and
drops a truncated last line (a kill mid-write) by cutting the file back to its last
complete row; a damaged line anywhere else is an error, never silently skipped. Rows
of another config hash are refused with an error that names the differing config
fields (from config.json, the identity of the config that wrote the rows); a folder
with a config.json but no rows (a run stopped before its first episode) is reused.

One writer per folder. A store holds an exclusive lock on ``DIR/.results.lock`` (the
`filelock` library: ``flock`` on POSIX, its own fallback where a file system has none) from
the moment it reads the folder's rows until it is closed, and records its holder in
``DIR/.results.owner`` (pid, host, start time, command). A second store on the same folder,
in this process or any other, is refused at once with an `InputError` that names the
holder: it does not wait, since a tournament can run for hours; run it again once the
first has finished (it then resumes). The lock dies with its process (a killed run leaves
nothing locked). A folder that does not exist yet is locked when the first row is written
(its rows are read again then), so a run refused or failing before its first episode
leaves no trace. ``--fresh`` (`discard`) takes the same lock.

Every reader (`read_rows`, hence the leaderboard and the reports) refuses a file that
holds one episode twice, with an error naming the file, both lines and the key: no
statistic ever counts an episode twice.
"""

from __future__ import annotations

import datetime
import json
import os
import socket
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any, Self

from vistrack.envs.atomic import atomic_write_text
from vistrack.envs.errors import InputError

RESULTS = "results.jsonl"
CONFIG = "config.json"
LOCK = ".results.lock"
OWNER = ".results.owner"

Key = tuple[str, str, str, int]
"""(pursuer, evader, map label, seed): one episode."""


def row_key(row: dict[str, Any]) -> Key:
    return (row["pursuer"], row["evader"], row["map"], int(row["seed"]))


def _diff(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    return sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))


def read_rows(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """All complete rows of a results file (a truncated last line is ignored).

    Raises:
        InputError: a damaged line, a row without its key, or an episode (key) on two lines.
    """
    return [row for row, _ in _scan(Path(path))]


def _scan(path: Path) -> Iterator[tuple[dict[str, Any], int]]:
    """Yield (row, byte offset just past its line); a bad last line ends the scan; a repeated key raises."""
    data = path.read_bytes()
    seen: dict[Key, int] = {}
    pos = 0
    while pos < len(data):
        nl = data.find(b"\n", pos)
        end = len(data) if nl < 0 else nl + 1
        line = data[pos:end].strip()
        if line:
            lineno = data.count(b"\n", 0, pos) + 1
            try:
                row = json.loads(line)
                if not isinstance(row, dict):
                    raise ValueError("not an object")
            except (ValueError, RecursionError):
                if nl < 0 or not data[end:].strip():  # the last line: a kill mid-write
                    return
                raise InputError(f"results file {str(path)!r} line {lineno} is not a JSON row; "
                                 "the file is damaged (move it away to start afresh)") from None
            if nl < 0:  # a complete object without its newline: still a kill mid-write
                return
            key = _checked_key(row, path, lineno)
            if key in seen:
                raise InputError(
                    f"results file {str(path)!r} line {lineno} repeats the episode (pursuer, evader, map, seed) "
                    f"= {key} of line {seen[key]}; an episode is never counted twice (two runs wrote into "
                    "one folder at once, or the file was edited): remove one of the two lines")
            seen[key] = lineno
            yield row, end
        pos = end


def _checked_key(row: dict[str, Any], path: Path, lineno: int) -> Key:
    try:
        key = row_key(row)
    except (KeyError, TypeError, ValueError):
        key = None
    if key is None or not all(isinstance(k, str) for k in key[:3]) or isinstance(row["seed"], bool | float):
        raise InputError(f"results file {str(path)!r} line {lineno} is not an episode row (it needs string "
                         "'pursuer', 'evader', 'map' and an integer 'seed')")
    return key


def discard(out: str | os.PathLike[str]) -> None:
    """Remove the results and config.json of a folder (`vistrack tournament --fresh`), under its lock.

    Raises:
        InputError: another run holds the folder.
    """
    with _FolderLock(Path(out)):
        for name in (RESULTS, CONFIG):
            (Path(out) / name).unlink(missing_ok=True)


def _command() -> str:
    """This process's command line, as typed (``python -m MODULE`` for a module run with -m)."""
    if not sys.argv or not sys.argv[0]:
        return ""
    prog = Path(sys.argv[0]).name
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    if prog == "__main__.py" and spec is not None:
        prog = f"python -m {spec.name.removesuffix('.__main__')}"
    return " ".join([prog, *sys.argv[1:]])


OWNER_WAIT = 2.0
"""Seconds a refused run waits for the holder's record to appear (it is written just after the lock)."""


class _FolderLock:
    """The exclusive lock of one results folder (module docstring), with its holder's record."""

    def __init__(self, out: Path) -> None:
        self.out = out
        self._lock: Any = None

    def acquire(self) -> None:
        from filelock import FileLock, Timeout

        self.out.mkdir(parents=True, exist_ok=True)
        lock = FileLock(str(self.out / LOCK), timeout=0)
        try:
            lock.acquire()
        except Timeout:
            raise InputError(self._busy()) from None
        self._lock = lock
        record = {"pid": os.getpid(), "host": socket.gethostname(),
                  "since": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
                  "command": _command()}
        atomic_write_text(self.out / OWNER, json.dumps(record) + "\n")  # a reader never sees half of it

    def _holder(self) -> str | None:
        """The holder's record as words, or None while there is none (or none whole)."""
        try:
            rec = json.loads((self.out / OWNER).read_text(encoding="utf-8"))
            return (f"pid {rec['pid']} on {rec['host']}, running since {rec['since']}"
                    + (f": {rec['command']}" if rec.get("command") else ""))
        except (OSError, ValueError, KeyError, TypeError):
            return None

    def _busy(self) -> str:
        # The holder writes its record just after taking the lock: a run refused in between
        # waits for it (up to OWNER_WAIT s) rather than naming no holder.
        deadline = time.monotonic() + OWNER_WAIT
        holder = self._holder()
        while holder is None and time.monotonic() < deadline:
            time.sleep(0.02)
            holder = self._holder()
        holder = holder or "another process"
        return (f"results folder {str(self.out)!r} is in use by another tournament ({holder}); two runs into "
                "one folder would play and write every episode twice. Wait until it has finished and run "
                "this command again (it resumes), or use another --out")

    @property
    def held(self) -> bool:
        return self._lock is not None

    def release(self) -> None:
        if self._lock is None:
            return
        try:
            (self.out / OWNER).unlink(missing_ok=True)
        finally:
            self._lock.release()
            self._lock = None

    def __enter__(self) -> Self:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


class ResultsStore:
    """Append-only episode rows for one config hash in one output folder, its only writer.

    Nothing is written until the first `append` (then the folder and config.json are
    created), so a run refused or failing before its first episode leaves no trace. The
    folder's lock (module docstring) is held from opening (or, for a folder that does not
    exist yet, from the first `append`) until `close`.

    Args:
        out: output folder (created on the first append).
        config_hash: hash of the config these rows belong to.
        identity: the config's identity (stored in config.json, used to explain a mismatch).
        fresh: discard the folder's rows and config.json first (under the lock).

    Raises:
        InputError: another run holds the folder; it holds results of another config, a
            damaged file or an episode twice.
    """

    def __init__(self, out: str | os.PathLike[str], config_hash: str, identity: dict[str, Any], *,
                 fresh: bool = False) -> None:
        self.out = Path(out)
        self.path = self.out / RESULTS
        self.config_hash = config_hash
        self.identity = identity
        self.rows: dict[Key, dict[str, Any]] = {}
        self._fh: IO[str] | None = None
        self._lock = _FolderLock(self.out)
        if self.out.exists():
            self._open(fresh)

    def _open(self, fresh: bool = False) -> None:
        """Lock the folder, then read its rows (after discarding them if `fresh`)."""
        self._lock.acquire()
        try:
            if fresh:
                for name in (RESULTS, CONFIG):
                    (self.out / name).unlink(missing_ok=True)
            self._load()
        except BaseException:
            self._lock.release()
            raise

    def _load(self) -> None:
        good_end = 0
        self.rows = {}
        if self.path.exists():
            for row, end in _scan(self.path):
                if row.get("config_hash") != self.config_hash:
                    raise InputError(self._mismatch(f"holds results of config {row.get('config_hash')!r}"))
                self.rows[row_key(row)] = row
                good_end = end
        old = self._old_config()
        if self.rows and old is not None and old.get("config_hash") != self.config_hash:
            raise InputError(self._mismatch(f"has a config.json of config {old.get('config_hash')!r}"))
        if self.path.exists() and good_end < self.path.stat().st_size:
            with open(self.path, "r+b") as f:  # drop the truncated tail so appends start clean
                f.truncate(good_end)

    def _old_config(self) -> dict[str, Any] | None:
        cpath = self.out / CONFIG
        if not cpath.exists():
            return None
        try:
            old = json.loads(cpath.read_text(encoding="utf-8"))
        except (ValueError, RecursionError):
            raise InputError(f"{str(cpath)!r} is not valid JSON; remove it to start afresh") from None
        return old if isinstance(old, dict) else {}

    def _mismatch(self, what: str) -> str:
        old = self._old_config()
        fields = ""
        if old is not None and old.get("config_hash") != self.config_hash:
            config = old.get("config", {})
            diff = _diff(config if isinstance(config, dict) else {}, self.identity)
            fields = f"; differing config fields: {', '.join(diff) or 'none recorded'}"
        return (f"{str(self.out)!r} {what}, not of this config {self.config_hash!r}{fields}. Results of "
                "different configs are never mixed: use another --out folder, or --fresh to discard "
                "the old results")

    def _write_config(self) -> None:
        """config.json, written with the first row (so a run that fails early leaves none)."""
        record = {"config_hash": self.config_hash, "config": self.identity}
        atomic_write_text(self.out / CONFIG, json.dumps(record, indent=1, sort_keys=True) + "\n")

    def __contains__(self, key: Key) -> bool:
        return key in self.rows

    def __len__(self) -> int:
        return len(self.rows)

    def append(self, row: dict[str, Any]) -> bool:
        """Write one row (stamped with the config hash) and flush it; a known key is ignored.

        Returns:
            Whether the row was written (False: the folder already held its key, e.g. written by
            another run that finished between this run's start and its first row).
        """
        row = {"config_hash": self.config_hash, **row}
        key = row_key(row)
        line = json.dumps(row, allow_nan=False, separators=(",", ":")) + "\n"  # strict JSON, before anything is written
        if not self._lock.held:  # a folder that did not exist at opening: lock it now, read it again
            self._open()
        if key in self.rows:
            return False
        if self._fh is None:
            old = self._old_config()
            if old is None or old.get("config_hash") != self.config_hash:
                self._write_config()
            self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115  (held open for appends)
        self._fh.write(line)
        self._fh.flush()
        self.rows[key] = row
        return True

    def close(self) -> None:
        """Close the file and release the folder's lock."""
        try:
            if self._fh is not None:
                self._fh.close()
                self._fh = None
        finally:
            self._lock.release()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
