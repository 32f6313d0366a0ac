"""Tournament configuration: a TOML file -> a validated, hashed `TournamentConfig`.

A config names the line-up (pursuers and evaders by registry name or model path), the
maps (built-in name or JSON map file, with map parameters), the episodes and the game
(speeds in m/s, control period `dt` in s, `max_cycles` steps per episode). Everything is
checked before any episode runs; an error names the field and, where there is a list of
valid choices (policy names, map names), lists them.

Schema (every key but the line-up and maps optional, defaulting to the values shown; the
structure is checked by pydantic (`RawTournament`), the names and files by `from_dict`;
`default.toml` beside this module is the default job)::

    episodes = 8          # episodes per matchup per map
    seed = 0              # episode seeds: seed, seed + 1, ..., seed + episodes - 1
    # seeds = [3, 7, 11]  # or an explicit list (then `episodes` must be absent or match)
    workers = 0           # worker processes; 0 = every local core
    gifs = 2              # GIFs of the most interesting matchups per map (0 = none)
    v_p = 1.0             # the game (`vistrack.envs.params.GameParams`: v_p, v_e, dt, radius,
    dt = 0.05             # max_cycles), as top-level keys or as a [game] table; defaults: GameParams's

    [policies]
    learned = false       # true: add every registered policy of kind "learned" (shipped models
                          # only on maps of their team layout, and of the radius they trained at)
    pursuers = ["greedy", {name = "corner", maps = ["corner"]}]
    evaders = ["random", "models/my_evader.zip"]

    [[maps]]
    name = "corner"       # built-in map name or path to a JSON map file
    wedge_deg = 90        # any further keys are map parameters
    # label = "corner-90" # the map's name in results (default: name or file stem)
    # starts = "finite"   # corner maps: only starts where the evader can win (finite T*)

Map parameters are the built-in map's (`vistrack.envs.maps.builtins`: e.g. ``wedge_deg`` or
``wedge_angle`` for corner, ``map_seed`` and ``n_obstacles`` for random), passed through as
`TrackingEnv`'s ``map_params``.

A policy given as a table may restrict itself to some maps (`maps = [...]`, matched against
map labels and names); matchups of that policy on other maps are not played (for a
policy defined only on some maps; the built-in ones all play every map). The config hash covers everything that
decides an episode's outcome (line-up, maps with their parameters and file contents,
seeds, the game parameters, package version, and a digest of the code that plays the
episodes: the files of vistrack.envs and vistrack.policies and, when learned policies
play, of vistrack.baselines with its shipped models), not `workers` or `gifs`. So
results are never resumed across a code change; start such a run with `--fresh`.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from vistrack.baselines.tournament.schema import (
    RawMap,
    RawPolicies,
    RawPolicy,
    RawTournament,
)
from vistrack.envs.errors import InputError, read_toml
from vistrack.envs.params import GAME_FIELDS, GameFields, GameParams, one_line

DEFAULT_CONFIG = Path(__file__).with_name("default.toml")
STARTS = ("env", "finite")
ROLES = ("pursuer", "evader")


# ---------------------------------------------------------------- the validated config


@dataclass(frozen=True)
class LineupPolicy:
    """One policy of the line-up.

    Attributes:
        name: registry name, or a model path as written in the config (its name in results).
        maps: map labels/names this policy plays on (empty = every map).
        digest: sha256 of the model file when `name` is a path, else "".
        path: the model file, resolved against the config's folder ("" for registry names).
    """

    name: str
    maps: tuple[str, ...] = ()
    digest: str = ""
    path: str = ""

    @property
    def source(self) -> str:
        """What `vistrack.policies.registry.make` builds this policy from."""
        return self.path or self.name

    def plays_on(self, m: TournamentMap) -> bool:
        return not self.maps or m.label in self.maps or m.name in self.maps


@dataclass(frozen=True)
class TournamentMap:
    """One map of the tournament.

    Attributes:
        label: the map's name in results, unique within the config.
        name: built-in map name or path to a JSON map file.
        params: map parameters as written (e.g. {"wedge_deg": 90}): `TrackingEnv`'s map_params.
        digest: sha256 of the map file when `name` is a path, else "".
        path: the map file, resolved against the config's folder ("" for built-in names).
        starts: "env" (the env's seeded random starts) or "finite" (corner maps only: the
            first of the seed's draws whose T* is finite, `vistrack.policies.starts.finite_starts`).
        n_pursuers, n_evaders: the team setting: every pursuer of a line-up plays the matchup's
            pursuer policy, every evader its evader policy (1 x 1: the paper's game).
    """

    label: str
    name: str
    params: dict[str, Any] = field(default_factory=dict)
    digest: str = ""
    path: str = ""
    starts: str = "env"
    n_pursuers: int = 1
    n_evaders: int = 1

    @property
    def source(self) -> str:
        """What `vistrack.envs.maps.load_map` builds this map from."""
        return self.path or self.name

    @property
    def team(self) -> bool:
        """A team setting (more than one pursuer or evader)."""
        return (self.n_pursuers, self.n_evaders) != (1, 1)

    def lineup(self, pursuer: str, evader: str) -> dict[str, str]:
        """Agent id -> policy source for one matchup: every pursuer `pursuer`, every evader `evader`."""
        return {**{f"pursuer_{i}": pursuer for i in range(self.n_pursuers)},
                **{f"evader_{k}": evader for k in range(self.n_evaders)}}


@dataclass(frozen=True)
class TournamentConfig(GameFields):
    """A validated tournament configuration (see the module docstring for the schema)."""

    pursuers: tuple[LineupPolicy, ...]
    evaders: tuple[LineupPolicy, ...]
    maps: tuple[TournamentMap, ...]
    seeds: tuple[int, ...]
    game: GameParams = GameParams()
    workers: int = 0
    gifs: int = 2
    source: str = "<default>"
    code: tuple[tuple[str, str], ...] = ()

    def env_kwargs(self) -> dict[str, Any]:
        """The game kwargs shared by every episode (the map is added per map)."""
        return self.game.as_dict()

    def identity(self) -> dict[str, Any]:
        """Everything that decides the episodes' outcomes, as JSON-safe data."""
        def pol(p: LineupPolicy) -> dict[str, Any]:
            return {"name": p.name, "maps": list(p.maps), "digest": p.digest}

        return {
            "pursuers": [pol(p) for p in self.pursuers],
            "evaders": [pol(p) for p in self.evaders],
            "maps": [{"label": m.label, "name": m.name, "params": m.params, "digest": m.digest,
                      "starts": m.starts,
                      **({"n_pursuers": m.n_pursuers, "n_evaders": m.n_evaders} if m.team else {})}
                     for m in self.maps],
            "seeds": list(self.seeds),
            **self.game.as_dict(),
            "version": _package_version(),
            "code": dict(self.code),
        }

    @property
    def hash(self) -> str:
        """Short sha256 of `identity()` (canonical JSON)."""
        blob = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def matchups(self, m: TournamentMap) -> list[tuple[str, str]]:
        """(pursuer, evader) pairs played on map `m`, in config order."""
        return [(p.name, e.name) for p in self.pursuers if p.plays_on(m)
                for e in self.evaders if e.plays_on(m)]

    def sources(self) -> dict[tuple[str, str], str]:
        """(role, policy name) -> what to build it from (the resolved model path or the name)."""
        return {**{("pursuer", p.name): p.source for p in self.pursuers},
                **{("evader", e.name): e.source for e in self.evaders}}

    def n_workers(self) -> int:
        """Worker processes to use: `workers`, or with 0 the cores this process may run on."""
        if self.workers > 0:
            return self.workers
        if hasattr(os, "sched_getaffinity"):
            return max(1, len(os.sched_getaffinity(0)))
        return os.cpu_count() or 1


def _package_version() -> str:
    try:
        return importlib.metadata.version("vistrack")
    except importlib.metadata.PackageNotFoundError:  # running from a plain checkout
        return "unknown"


@functools.cache
def _tree_digest(folder: str) -> str:
    """sha256 over the relative paths and contents of a package folder's .py/.json/.zip files."""
    h = hashlib.sha256()
    root = Path(folder)
    for f in sorted(root.rglob("*")):
        if f.suffix in (".py", ".json", ".zip") and f.is_file() and "__pycache__" not in f.parts:
            h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def code_digest(learned: bool) -> tuple[tuple[str, str], ...]:
    """Digests of the code that decides outcomes (with `learned`: also vistrack.baselines and its models)."""
    import vistrack.baselines
    import vistrack.envs
    import vistrack.policies

    pkgs = [("envs", vistrack.envs), ("policies", vistrack.policies)]
    if learned:
        pkgs.append(("baselines", vistrack.baselines))
    return tuple((name, _tree_digest(str(Path(str(mod.__file__)).parent))) for name, mod in pkgs)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# ---------------------------------------------------------------- names and files


def _resolve_policy(item: RawPolicy, role: str, where: str, base: Path) -> LineupPolicy:
    from vistrack.policies import registry

    name, maps = item.name, tuple(item.maps)
    if name in registry.names(role):
        return LineupPolicy(name, maps)
    path = Path(name) if Path(name).is_absolute() else base / name
    if name.endswith(".zip"):
        if not path.is_file():
            what = "is a directory, not a model file" if path.is_dir() else "does not exist"
            raise InputError(f"config field {where}: model file {name!r} {what}")
        return LineupPolicy(name, maps, _sha256(path), str(path.resolve()))
    valid = ", ".join(registry.names(role))
    raise InputError(f"config field {where}: unknown {role} policy {name!r}; valid {role} policies: "
                     f"{valid} (or a path to a saved model .zip)")


def _learned_on(name: str, maps: list[TournamentMap], radius: float) -> list[LineupPolicy]:
    """`learned = true`'s entry for a learned policy: every map when its trained team layout
    (`shipped.team_layout`; 1 x 1 for models that are not shipped) is every map's, else only the
    maps of that layout, and none (left out) when no map has it or when it was trained with
    agents of another radius than `radius`, the tournament's (`layouts.trained_radius`: the
    clearances it learned are another game's; naming it in the line-up still plays it, with the
    preflight's warning)."""
    from vistrack.baselines.layouts import shipped_layouts, shipped_radii

    trained = shipped_radii().get(name)
    if trained is not None and not math.isclose(trained, radius):
        return []
    layout = shipped_layouts().get(name, (1, 1))
    fit = [m.label for m in maps if (m.n_pursuers, m.n_evaders) == layout]
    if len(fit) == len(maps):
        return [LineupPolicy(name)]
    return [LineupPolicy(name, tuple(fit))] if fit else []


def _lineup(raw: RawPolicies, role: str, maps: list[TournamentMap], base: Path,
            radius: float) -> list[LineupPolicy]:
    from vistrack.policies import registry

    where = f"policies.{role}s"
    specs = [_resolve_policy(item, role, f"{where}[{i}]", base) for i, item in enumerate(getattr(raw, f"{role}s"))]
    if raw.learned:
        taken = {p.name for p in specs}
        specs += [s for e in registry.entries(role) if e.kind == "learned" and e.name not in taken
                  for s in _learned_on(e.name, maps, radius)]
    names = [s.name for s in specs]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise InputError(f"config field {where!r} lists {dupes} more than once")
    if not specs:
        raise InputError(f"config field {where!r} is empty: name at least one {role}")
    map_names = {m.label for m in maps} | {m.name for m in maps}
    for i, s in enumerate(specs):
        bad = [m for m in s.maps if m not in map_names]
        if bad:
            raise InputError(f"config field {where}[{i}].maps: unknown map(s) {bad}; "
                             f"maps of this config: {sorted(map_names)}")
    return specs


def _resolve_map(raw: RawMap, where: str, base: Path, radius: float) -> TournamentMap:
    from vistrack.envs.maps import builtin_names, load_map, map_source
    from vistrack.envs.maps.playable import check_playable
    from vistrack.policies.starts import corner_game

    name, params = raw.name, raw.params
    path = None
    team = f"-{raw.n_pursuers}x{raw.n_evaders}" if (raw.n_pursuers, raw.n_evaders) != (1, 1) else ""
    if name in builtin_names():
        label, digest = raw.label or name + team, ""
    elif name.endswith(".json"):
        path = Path(name) if Path(name).is_absolute() else base / name
        if not path.is_file():
            what = "is a directory, not a map file" if path.is_dir() else "does not exist"
            raise InputError(f"config field {where}.name: map file {name!r} {what}")
        label, digest = raw.label or path.stem + team, _sha256(path)
    else:
        raise InputError(f"config field {where}.name: unknown map {name!r}; built-in maps: "
                         f"{', '.join(builtin_names())} (or a path to a JSON map file)")
    spec = TournamentMap(label, name, params, digest, "" if path is None else str(path.resolve()), raw.starts,
                         raw.n_pursuers, raw.n_evaders)
    if spec.team and raw.starts == "finite":
        raise ValueError(f"config field {where}.starts: 'finite' (T* of the one-on-one corner game) needs "
                         f"n_pursuers = n_evaders = 1, not {raw.n_pursuers} x {raw.n_evaders}")
    try:
        tmap = load_map(spec.source, **params)
        check_playable(tmap, radius, map_source(spec.source, tmap))
    except InputError as exc:
        raise InputError(f"config field {where} ({name!r}): {exc}") from None
    if raw.starts == "finite" and corner_game(tmap) is None:
        raise InputError(f"config field {where}.starts: 'finite' (starts with finite T*) needs a corner-game "
                         f"map (one convex wedge whose edges run to the bounds), and {name!r} is not one")
    return spec


def _explain(exc: ValidationError) -> str:
    """`one_line`, and for an unknown key the valid keys of its table."""
    msg = one_line(exc, "config field ")
    err = exc.errors()[0]
    if err["type"] != "extra_forbidden":
        return msg
    parent = [p for p in err["loc"][:-1] if isinstance(p, str)]
    models: dict[tuple[str, ...], type[BaseModel]] = {(): RawTournament, ("policies",): RawPolicies}
    model = models.get(tuple(parent), RawPolicy)
    valid = sorted({*model.model_fields, *(GAME_FIELDS if model is RawTournament else ())} - {"game"})
    return f"{msg}; valid fields: {', '.join(valid)}"


def from_dict(raw: dict[str, Any], *, base: Path | None = None, source: str = "<dict>") -> TournamentConfig:
    """Validate a parsed config (relative paths resolve against `base`, default the cwd).

    Raises:
        InputError: one line naming the offending field (and the valid choices where there are some).
    """
    from vistrack.policies import registry

    base = base or Path.cwd()
    try:
        parsed = RawTournament.model_validate(raw)
    except ValidationError as exc:
        raise InputError(_explain(exc)) from None
    maps = [_resolve_map(item, f"maps[{i}]", base, parsed.game.radius) for i, item in enumerate(parsed.maps)]
    labels = [m.label for m in maps]
    dupes = sorted({lab for lab in labels if labels.count(lab) > 1})
    if dupes:
        raise InputError(f"config field 'maps': duplicate map labels {dupes}; give each a distinct 'label'")
    lineup = {role: _lineup(parsed.policies, role, maps, base, parsed.game.radius) for role in ROLES}
    learned_kinds = {(e.role, e.name) for e in registry.entries() if e.kind == "learned"}
    learned_used = any(s.digest or (role, s.name) in learned_kinds for role in ROLES for s in lineup[role])
    cfg = TournamentConfig(
        pursuers=tuple(lineup["pursuer"]), evaders=tuple(lineup["evader"]), maps=tuple(maps),
        seeds=parsed.seed_list(), game=parsed.game, workers=parsed.workers, gifs=parsed.gifs,
        source=source, code=code_digest(learned_used))
    if not any(cfg.matchups(m) for m in cfg.maps):
        raise InputError("config: no matchup is played on any map (check the policies' 'maps' restrictions)")
    return cfg


def load(path: str | os.PathLike[str] | None = None, **overrides: Any) -> TournamentConfig:
    """Read and validate a TOML config (None = the default job); `overrides` replace top-level fields.

    Relative policy and map paths resolve against the config file's folder.
    """
    p = Path(path) if path is not None else DEFAULT_CONFIG
    raw = read_toml(p, "config file")
    overrides = {k: v for k, v in overrides.items() if v is not None}
    if "episodes" in overrides:
        raw.pop("seeds", None)
    raw.update(overrides)
    source = "<default>" if path is None else str(p)
    try:
        return from_dict(raw, base=p.parent if path is not None else Path.cwd(), source=source)
    except InputError as exc:
        raise InputError(f"{source}: {exc}" if path is not None else str(exc)) from None
