"""Recorded episodes of a tournament: what an episode GIF draws, kept from the play itself.

A batch task (`workers.iter_task`) plays all the seeds of a matchup at once; it records every
world (`vistrack.policies.play_batch.Recording`) and keeps those of the matchup's most telling
episodes (`telling.telling`: the evader's best, the median, the pursuer's best, the episodes the
report draws), which the main process writes to ``RUN_DIR/recordings/<key digest>.npz`` next to
the results. The report's GIFs then draw them instead of replaying the episode
(`vistrack.baselines.reports.tournament_gifs`), which on the scalar path costs as much as
playing it. A file names its config hash (which covers the code) and its episode; one that does
not agree with the row (another hash, other steps or winner) is ignored and the episode replayed.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from vistrack.baselines.tournament.store import row_key
from vistrack.envs.atomic import atomic_path

FOLDER = "recordings"


def path_for(out: str | os.PathLike[str], row: dict[str, Any]) -> Path:
    """Where the recording of a row's episode is kept (a digest of its key: model paths make no file name)."""
    digest = hashlib.sha256(json.dumps(list(row_key(row))).encode()).hexdigest()[:20]
    return Path(out) / FOLDER / f"{digest}.npz"


def save(out: str | os.PathLike[str], config_hash: str, row: dict[str, Any], positions: np.ndarray,
         seen: np.ndarray) -> Path:
    """Write one episode's recording (through a temporary file: never half a file)."""
    path = path_for(out, row)
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, positions=positions, seen=seen, config_hash=np.array(config_hash),
                            key=np.array(json.dumps(list(row_key(row)))), steps=int(row["steps"]),
                            winner=np.array(str(row["winner"])))
    return path


def load(out: str | os.PathLike[str], config_hash: str, row: dict[str, Any]) -> tuple[np.ndarray, np.ndarray] | None:
    """(positions, seen) of a row's recorded episode, or None if none agrees with it (module docstring)."""
    path = path_for(out, row)
    try:
        with np.load(path, allow_pickle=False) as f:
            ok = (str(f["config_hash"]) == config_hash and str(f["key"]) == json.dumps(list(row_key(row)))
                  and int(f["steps"]) == int(row["steps"]) and str(f["winner"]) == str(row["winner"]))
            positions, seen = f["positions"], f["seen"]
    except (OSError, KeyError, ValueError):
        return None
    if not ok or len(positions) != int(row["steps"]) + 1 + (row["winner"] == "evader") or len(seen) != len(positions):
        return None
    return positions, seen


def clear(out: str | os.PathLike[str]) -> None:
    """Remove every recording of a run folder (its results were discarded)."""
    shutil.rmtree(Path(out) / FOLDER, ignore_errors=True)
