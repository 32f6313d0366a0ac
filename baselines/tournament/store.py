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
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any, Self

RESULTS = "results.jsonl"
CONFIG = "config.json"

Key = tuple[str, str, str, int]
"""(pursuer, evader, map label, seed): one episode."""


def discard(out: str | os.PathLike[str]) -> None:
    """Remove the results and config.json of a folder (`vistrack tournament --fresh`)."""
    for name in (RESULTS, CONFIG):
        (Path(out) / name).unlink(missing_ok=True)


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

    Nothing is written until the first `append` (then the folder and config.json are
    created), so a run refused or failing before its first episode leaves no trace.

    Args:
        out: output folder (created on the first append).
        config_hash: hash of the config these rows belong to.
        identity: the config's identity (stored in config.json, used to explain a mismatch).

    Raises:
        ValueError: when the folder holds results of another config, or a damaged file.
    """

    def __init__(self, out: str | os.PathLike[str], config_hash: str, identity: dict[str, Any]) -> None:
        self.out = Path(out)
        self.path = self.out / RESULTS
        self.config_hash = config_hash
        self.identity = identity
        self.rows: dict[Key, dict[str, Any]] = {}
        self._fh: IO[str] | None = None
        good_end = 0
        if self.path.exists():
            for row, end in _scan(self.path):
                if row.get("config_hash") != config_hash:
                    raise ValueError(self._mismatch(f"holds results of config {row.get('config_hash')!r}"))
                self.rows.setdefault(row_key(row), row)
                good_end = end
        old = self._old_config()
        if self.rows and old is not None and old.get("config_hash") != config_hash:
            raise ValueError(self._mismatch(f"has a config.json of config {old.get('config_hash')!r}"))
        if self.path.exists() and good_end < self.path.stat().st_size:
            with open(self.path, "r+b") as f:  # drop the truncated tail so appends start clean
                f.truncate(good_end)

    def _old_config(self) -> dict[str, Any] | None:
        cpath = self.out / CONFIG
        if not cpath.exists():
            return None
        try:
            old = json.loads(cpath.read_text())
        except ValueError:
            raise ValueError(f"{str(cpath)!r} is not valid JSON; remove it to start afresh") from None
        return old if isinstance(old, dict) else {}

    def _mismatch(self, what: str) -> str:
        old = self._old_config()
        fields = ""
        if old is not None and old.get("config_hash") != self.config_hash:
            diff = _diff(old.get("config", {}), self.identity)
            fields = f"; differing config fields: {', '.join(diff) or 'none recorded'}"
        return (f"{str(self.out)!r} {what}, not of this config {self.config_hash!r}{fields}. Results of "
                "different configs are never mixed: use another --out folder, or --fresh to discard "
                "the old results")

    def _write_config(self) -> None:
        """config.json, written with the first row (so a run that fails early leaves none)."""
        self.out.mkdir(parents=True, exist_ok=True)
        cpath = self.out / CONFIG
        tmp = cpath.with_suffix(".tmp")
        record = {"config_hash": self.config_hash, "config": self.identity}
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
            old = self._old_config()
            if old is None or old.get("config_hash") != self.config_hash:
                self._write_config()
            self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115  (held open for appends)
        self._fh.write(json.dumps(row, allow_nan=False, separators=(",", ":")) + "\n")
        self._fh.flush()
        self.rows[key] = row

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
