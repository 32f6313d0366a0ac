"""The results store: DIR/results.jsonl (one JSON row per episode) and DIR/config.json.

Every row carries the config hash and its key (pursuer, evader, map, seed). Rows are
appended and flushed one at a time, so a killed run loses at most the episodes in
flight; the OS keeps flushed rows even when the process is killed (no fsync: power loss
is out of scope). On open, the store reads the rows already there, keeps them, and
drops a truncated last line (a kill mid-write) by cutting the file back to its last
complete row; a damaged line anywhere else is an error, never silently skipped. A
results file or config.json written under another config hash is refused with an
error that names the differing config fields.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

RESULTS = "results.jsonl"
CONFIG = "config.json"

Key = tuple[str, str, str, int]
"""(pursuer, evader, map label, seed): one episode."""


def row_key(row: dict[str, Any]) -> Key:
    return (row["pursuer"], row["evader"], row["map"], int(row["seed"]))


def _diff(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    return sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))


def read_rows(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """All complete rows of a results file (a truncated last line is ignored)."""
    return [row for row, _ in _scan(Path(path))]


def _scan(path: Path) -> Iterator[tuple[dict[str, Any], int]]:
    """Yield (row, byte offset just past its line); a bad last line ends the scan."""
    data = path.read_bytes()
    pos = 0
    while pos < len(data):
        nl = data.find(b"\n", pos)
        end = len(data) if nl < 0 else nl + 1
        line = data[pos:end].strip()
        if line:
            try:
                row = json.loads(line)
                if not isinstance(row, dict):
                    raise ValueError("not an object")
            except ValueError:
                if nl < 0 or not data[end:].strip():  # the last line: a kill mid-write
                    return
                lineno = data.count(b"\n", 0, pos) + 1
                raise ValueError(f"results file {str(path)!r} line {lineno} is not a JSON row; "
                                 "the file is damaged (move it away to start afresh)") from None
            if nl < 0:  # a complete object without its newline: still a kill mid-write
                return
            yield row, end
        pos = end


class ResultsStore:
    """Append-only episode rows for one config hash in one output folder.

    Args:
        out: output folder (created if missing).
        config_hash: hash of the config these rows belong to.
        identity: the config's identity (stored in config.json, used to explain a mismatch).

    Raises:
        ValueError: when the folder holds results of another config, or a damaged file.
    """

    def __init__(self, out: str | os.PathLike[str], config_hash: str, identity: dict[str, Any]) -> None:
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.path = self.out / RESULTS
        self.config_hash = config_hash
        self._check_config(identity)  # refuses before anything is written
        self.rows: dict[Key, dict[str, Any]] = {}
        good_end = 0
        if self.path.exists():
            for row, end in _scan(self.path):
                if row.get("config_hash") != config_hash:
                    raise ValueError(
                        f"{str(self.path)!r} holds results of config {row.get('config_hash')!r}, not of "
                        f"this config {config_hash!r}; use another --out folder or remove the old results")
                self.rows.setdefault(row_key(row), row)
                good_end = end
            if good_end < self.path.stat().st_size:
                with open(self.path, "r+b") as f:  # drop the truncated tail so appends start clean
                    f.truncate(good_end)
        self._write_config(identity)
        self._fh: IO[str] | None = None

    def _check_config(self, identity: dict[str, Any]) -> None:
        cpath = self.out / CONFIG
        if cpath.exists():
            try:
                old = json.loads(cpath.read_text())
            except ValueError:
                raise ValueError(f"{str(cpath)!r} is not valid JSON; remove it to start afresh") from None
            if old.get("config_hash") != self.config_hash:
                fields = _diff(old.get("config", {}), identity)
                raise ValueError(
                    f"{str(self.out)!r} holds a tournament of another config ({old.get('config_hash')!r}, "
                    f"this one is {self.config_hash!r}; differing fields: {', '.join(fields) or 'unknown'}); "
                    "results are never mixed: use another --out folder or remove the old one")

    def _write_config(self, identity: dict[str, Any]) -> None:
        cpath = self.out / CONFIG
        if not cpath.exists():
            tmp = cpath.with_suffix(".tmp")
            record = {"config_hash": self.config_hash, "config": identity}
            tmp.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
            os.replace(tmp, cpath)

    def __contains__(self, key: Key) -> bool:
        return key in self.rows

    def __len__(self) -> int:
        return len(self.rows)

    def append(self, row: dict[str, Any]) -> None:
        """Write one row (stamped with the config hash) and flush it; a known key is ignored."""
        row = {"config_hash": self.config_hash, **row}
        key = row_key(row)
        if key in self.rows:
            return
        if self._fh is None:
            self._fh = open(self.path, "a", encoding="utf-8")
        self._fh.write(json.dumps(row, allow_nan=False, separators=(",", ":")) + "\n")
        self._fh.flush()
        self.rows[key] = row

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> ResultsStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
