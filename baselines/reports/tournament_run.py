"""A tournament run folder read back: its config, its rows and the episodes still missing.

A report is built from the folder alone: ``config.json`` (the identity of the config that
wrote the rows, `TournamentConfig.identity`, with its hash) and ``results.jsonl`` (read
through `vistrack.baselines.tournament.store.read_rows`), so ``vistrack report RUN_DIR``
rebuilds the page of a finished, resumed, merged, interrupted or still running run. The
config is rebuilt from its identity; map and model files it names (by path, with their
sha256) are looked for beside the config file (when its folder is known), in the working
directory and in the run folder, and only a file with the recorded digest is taken (a
file not found only costs the GIFs of its episodes, which replay them).

Every row of this config's hash is checked (its fields and their types; an episode the
config plans): a row that fails stops the report with the file, line and field, instead of
being counted or dropped silently. Rows are kept per key (pursuer, evader, map, seed) in key order, the first of a key when
a merged file repeats one (as the store does), so the report does not depend on the order
in which the rows were written. `line` is each row's line in results.jsonl: the store
writes one row per line.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vistrack.baselines.tournament.store import CONFIG, RESULTS, Key, read_rows, row_key
from vistrack.baselines.tournament.tournament_config import LineupPolicy, TournamentConfig, TournamentMap
from vistrack.envs.errors import InputError
from vistrack.envs.params import GAME_FIELDS, GameParams


@dataclass(frozen=True)
class TournamentRun:
    """A run folder's config and rows (see the module docstring).

    Attributes:
        out: the run folder.
        config_hash: the hash in config.json (the rows of another hash are not this run's).
        identity: config.json's config (what the hash covers).
        config: the config rebuilt from `identity` (file paths resolved where found).
        rows: this config's rows, one per key, in key order.
        lines: key -> the row's line in results.jsonl (1-based).
        duplicates: rows that repeat a key already seen (ignored).
        foreign: rows of another config hash (ignored; the store never writes them).
        unresolved: (role or "map", name) -> why a file of the config was not found.
    """

    out: Path
    config_hash: str
    identity: dict[str, Any]
    config: TournamentConfig
    rows: tuple[dict[str, Any], ...]
    lines: dict[Key, int]
    duplicates: int
    foreign: int
    unresolved: dict[tuple[str, str], str]

    def expected(self) -> set[Key]:
        """Every episode the config plans."""
        cfg = self.config
        return {(p, e, m.label, s) for m in cfg.maps for p, e in cfg.matchups(m) for s in cfg.seeds}

    def missing(self) -> Counter[str]:
        """Map label -> planned episodes without a row."""
        have = set(self.lines)
        return Counter(k[2] for k in self.expected() - have)

    @property
    def total(self) -> int:
        """Episodes the config plans."""
        return len(self.expected())


def load_run(out: str | os.PathLike[str], *, config_dir: str | os.PathLike[str] | None = None) -> TournamentRun:
    """Read a run folder.

    Args:
        out: the folder `vistrack tournament --out` wrote.
        config_dir: the config file's folder, where relative map and model paths resolve first.

    Raises:
        ValueError: no results in `out`, a config.json that is not a tournament's, or a row of
            this config that is malformed or not an episode it plans (naming the line and field).
    """
    out = Path(out)
    cpath, rpath = out / CONFIG, out / RESULTS
    if not cpath.is_file():
        what = "has results.jsonl but no config.json" if rpath.is_file() else "holds no tournament results"
        raise InputError(f"{str(out)!r} {what} (`vistrack tournament --out {out}` writes both with its first episode)")
    try:
        record = json.loads(cpath.read_text(encoding="utf-8"))
        config_hash, identity = str(record["config_hash"]), dict(record["config"])
        base = Path(config_dir) if config_dir is not None else None
        cfg, unresolved = config_from_identity(identity, [d for d in (base, Path.cwd(), out) if d is not None])
    except (ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{str(cpath)!r} is not a tournament's config.json ({type(exc).__name__}: {exc})") from None
    rows: dict[Key, dict[str, Any]] = {}
    lines: dict[Key, int] = {}
    duplicates = foreign = 0
    planned = _Plan(cfg)
    for i, row in enumerate(read_rows(rpath) if rpath.is_file() else []):
        if row.get("config_hash") != config_hash:
            foreign += 1
            continue
        key = planned.check(row, f"{str(rpath)!r} line {i + 1}")
        if key in rows:
            duplicates += 1
            continue
        rows[key], lines[key] = row, i + 1
    ordered = tuple(rows[k] for k in sorted(rows))
    return TournamentRun(out, config_hash, identity, cfg, ordered, lines, duplicates, foreign, unresolved)


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _point(v: Any) -> bool:
    return isinstance(v, list) and len(v) == 2 and all(_number(x) for x in v)


class _Plan:
    """Checks a row of this config's hash: every field of the schema (`vistrack.baselines.tournament.runner`)
    with its type, and an episode the config plans. A row that fails is a damaged or hand-edited file:
    the report refuses it rather than count or drop it silently."""

    FIELDS: dict[str, tuple[Any, str]] = {
        "pursuer": (lambda v: isinstance(v, str), "a policy name"),
        "evader": (lambda v: isinstance(v, str), "a policy name"),
        "map": (lambda v: isinstance(v, str), "a map label"),
        "seed": (lambda v: isinstance(v, int) and not isinstance(v, bool), "an integer"),
        "steps": (lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 0, "an integer >= 0"),
        "tracking_time": (lambda v: _number(v) and v >= 0, "a number >= 0 (s)"),
        "winner": (lambda v: v in ("evader", "pursuer"), '"evader" or "pursuer"'),
        "broke_at": (lambda v: v is None or _point(v), "null or [x, y]"),
        "start": (lambda v: isinstance(v, dict) and bool(v) and all(_point(p) for p in v.values()),
                  "{agent: [x, y]}"),
        "t_star": (lambda v: v is None or v == "inf" or (_number(v) and v >= 0), 'null, a number or "inf"'),
        "ratio": (lambda v: v is None or _number(v), "null or a number"),
    }

    def __init__(self, cfg: TournamentConfig) -> None:
        self.cfg = cfg
        self.matchups = {m.label: set(cfg.matchups(m)) for m in cfg.maps}
        self.seeds = set(cfg.seeds)

    def check(self, row: dict[str, Any], where: str) -> Key:
        """The row's key; ValueError naming `where` and the field when the row does not fit."""
        for name, (ok, what) in self.FIELDS.items():
            if name not in row:
                raise InputError(f"{where}: the row has no field {name!r}; the results file is damaged")
            if not ok(row[name]):
                raise InputError(f"{where}: field {name!r} is {row[name]!r}, not {what}; the results file is damaged")
        p, e, m, seed = row["pursuer"], row["evader"], row["map"], row["seed"]
        why = (f"map {m!r} is not one of the config's ({', '.join(sorted(self.matchups))})" if m not in self.matchups
               else f"seed {seed} is not one of the config's" if seed not in self.seeds
               else f"matchup {p!r} vs {e!r} is not played on map {m!r} by the config"
               if (p, e) not in self.matchups[m] else "")
        if why:
            raise InputError(f"{where}: {why}, though the row carries its hash; the results file is damaged")
        return row_key(row)


def _find(name: str, digest: str, bases: list[Path]) -> Path | None:
    """The first of `name` (absolute, or under each base) whose sha256 is `digest`."""
    candidates = [Path(name)] if Path(name).is_absolute() else [b / name for b in bases]
    for path in candidates:
        if path.is_file() and hashlib.sha256(path.read_bytes()).hexdigest() == digest:
            return path.resolve()
    return None


def config_from_identity(identity: dict[str, Any], bases: list[Path]
                         ) -> tuple[TournamentConfig, dict[tuple[str, str], str]]:
    """The `TournamentConfig` a config.json identity describes, and the files not found.

    Args:
        identity: `TournamentConfig.identity()` as stored.
        bases: folders where relative file names are looked for, in order.
    """
    unresolved: dict[tuple[str, str], str] = {}

    def path_of(kind: str, name: str, digest: str) -> str:
        if not digest:
            return ""
        found = _find(name, digest, bases)
        if found is None:
            where = ", ".join(str(b) for b in bases) if not Path(name).is_absolute() else "its path"
            unresolved[(kind, name)] = f"{kind} file {name!r} with sha256 {digest[:12]}… not found ({where})"
            return ""
        return str(found)

    def lineup(role: str) -> tuple[LineupPolicy, ...]:
        return tuple(LineupPolicy(p["name"], tuple(p.get("maps", ())), p.get("digest", ""),
                                  path_of(role, p["name"], p.get("digest", "")))
                     for p in identity[f"{role}s"])

    maps = tuple(TournamentMap(m["label"], m["name"], dict(m.get("params", {})), m.get("digest", ""),
                               path_of("map", m["name"], m.get("digest", "")), m.get("starts", "env"),
                               int(m.get("n_pursuers", 1)), int(m.get("n_evaders", 1)))
                 for m in identity["maps"])
    game = GameParams(**{k: identity[k] for k in GAME_FIELDS if k in identity})
    cfg = TournamentConfig(pursuers=lineup("pursuer"), evaders=lineup("evader"), maps=maps,
                           seeds=tuple(int(s) for s in identity["seeds"]), game=game,
                           code=tuple(sorted(dict(identity.get("code", {})).items())))
    return cfg, unresolved
