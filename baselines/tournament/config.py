"""Tournament configuration: a TOML file -> a validated, hashed `TournamentConfig`.

A config names the line-up (pursuers and evaders by registry name or model path), the
maps (built-in name or JSON map file, with map parameters), the episodes and the game
(speeds in m/s, control period `dt` in s, `max_cycles` steps per episode). Everything is
checked before any episode runs; an error names the field and, where there is a list of
valid choices (policy names, map names), lists them.

Schema (every key but the line-up and maps optional, defaulting to the values shown, which
are the env's defaults; `default.toml` beside this module is the default job)::

    episodes = 8          # episodes per matchup per map
    seed = 0              # episode seeds: seed, seed + 1, ..., seed + episodes - 1
    # seeds = [3, 7, 11]  # or an explicit list (then `episodes` must be absent or match)
    v_p = 1.0             # pursuer max speed, m/s
    v_e = 0.8             # evader max speed, m/s
    dt = 0.05             # control period, s
    max_cycles = 600      # steps per episode (horizon = max_cycles * dt)
    workers = 0           # worker processes; 0 = every local core
    gifs = 2              # GIFs of the most interesting matchups per map (0 = none)

    [policies]
    learned = false       # true: add every registered policy of kind "learned"
    pursuers = ["greedy", {name = "corner", maps = ["corner"]}]
    evaders = ["random", "models/my_evader.zip"]

    [[maps]]
    name = "corner"       # built-in map name or path to a JSON map file
    wedge_deg = 90        # any further keys are map parameters
    # label = "corner-90" # the map's name in results (default: name or file stem)
    # starts = "finite"   # corner maps: only starts where the evader can win (finite T*)

A policy given as a table may restrict itself to some maps (`maps = [...]`, matched against
map labels and names); matchups of that policy on other maps are not played (for a
policy defined only on some maps; the built-in ones all play every map). The config hash covers everything that
decides an episode's outcome (line-up, maps with their parameters and file contents,
seeds, speeds, dt, max_cycles, package version, and a digest of the code that plays the
episodes: the files of vistrack.envs and vistrack.policies and, when learned policies
play, of vistrack.baselines with its shipped models), not `workers` or `gifs`. So
results are never resumed across a code change; start such a run with `--fresh`.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.metadata
import json
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

DEFAULT_CONFIG = Path(__file__).with_name("default.toml")

_TOP_KEYS = {"episodes", "seed", "seeds", "v_p", "v_e", "dt", "max_cycles", "workers", "gifs",
             "policies", "maps"}
_POLICY_KEYS = {"learned", "pursuers", "evaders"}
_MAP_RESERVED = {"name", "label", "starts"}
STARTS = ("env", "finite")


@dataclass(frozen=True)
class PolicySpec:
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

    def plays_on(self, m: MapSpec) -> bool:
        return not self.maps or m.label in self.maps or m.name in self.maps


@dataclass(frozen=True)
class MapSpec:
    """One map of the tournament.

    Attributes:
        label: the map's name in results, unique within the config.
        name: built-in map name or path to a JSON map file.
        params: map parameters (e.g. {"wedge_deg": 90}), passed to the map builder.
        digest: sha256 of the map file when `name` is a path, else "".
        path: the map file, resolved against the config's folder ("" for built-in names).
        starts: "env" (the env's seeded random starts) or "finite" (corner maps only: the
            first of the seed's draws whose T* is finite, see `vistrack.baselines.tournament.runner`).
    """

    label: str
    name: str
    params: dict[str, Any] = field(default_factory=dict)
    digest: str = ""
    path: str = ""
    starts: str = "env"

    @property
    def source(self) -> str:
        """What `vistrack.envs.maps.load_map` builds this map from."""
        return self.path or self.name


@dataclass(frozen=True)
class TournamentConfig:
    """A validated tournament configuration (see the module docstring for the schema)."""

    pursuers: tuple[PolicySpec, ...]
    evaders: tuple[PolicySpec, ...]
    maps: tuple[MapSpec, ...]
    seeds: tuple[int, ...]
    v_p: float = 1.0
    v_e: float = 0.8
    dt: float = 0.05
    max_cycles: int = 600
    workers: int = 0
    gifs: int = 2
    source: str = "<default>"
    code: tuple[tuple[str, str], ...] = ()

    @property
    def horizon(self) -> float:
        """Longest possible tracking time in s (an episode truncated at max_cycles)."""
        return self.max_cycles * self.dt

    def env_kwargs(self) -> dict[str, Any]:
        """The game kwargs shared by every episode (the map is added per map)."""
        return {"v_p": self.v_p, "v_e": self.v_e, "dt": self.dt, "max_cycles": self.max_cycles}

    def identity(self) -> dict[str, Any]:
        """Everything that decides the episodes' outcomes, as JSON-safe data."""
        def pol(p: PolicySpec) -> dict[str, Any]:
            return {"name": p.name, "maps": list(p.maps), "digest": p.digest}

        return {
            "pursuers": [pol(p) for p in self.pursuers],
            "evaders": [pol(p) for p in self.evaders],
            "maps": [{"label": m.label, "name": m.name, "params": m.params, "digest": m.digest,
                      "starts": m.starts}
                     for m in self.maps],
            "seeds": list(self.seeds),
            "v_p": self.v_p, "v_e": self.v_e, "dt": self.dt, "max_cycles": self.max_cycles,
            "version": _package_version(),
            "code": dict(self.code),
        }

    @property
    def hash(self) -> str:
        """Short sha256 of `identity()` (canonical JSON)."""
        blob = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def matchups(self, m: MapSpec) -> list[tuple[str, str]]:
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
    return tuple((name, _tree_digest(str(Path(mod.__file__).parent))) for name, mod in pkgs)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _number(raw: dict[str, Any], key: str, default: float, *, positive: bool = True) -> float:
    v = raw.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ValueError(f"config field {key!r} must be a finite number, got {v!r}")
    if positive and v <= 0:
        raise ValueError(f"config field {key!r} must be > 0, got {v!r}")
    return float(v)


def _integer(raw: dict[str, Any], key: str, default: int, *, minimum: int) -> int:
    v = raw.get(key, default)
    if not _is_int(v):
        raise ValueError(f"config field {key!r} must be an integer, got {v!r}")
    if v < minimum:
        raise ValueError(f"config field {key!r} must be >= {minimum}, got {v!r}")
    return int(v)


def _seeds(raw: dict[str, Any]) -> tuple[int, ...]:
    if "seeds" in raw:
        seeds = raw["seeds"]
        if not isinstance(seeds, list) or not seeds or not all(_is_int(s) and s >= 0 for s in seeds):
            raise ValueError(f"config field 'seeds' must be a non-empty list of integers >= 0, got {seeds!r}")
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"config field 'seeds' has duplicates: {seeds!r}")
        if "episodes" in raw and raw["episodes"] != len(seeds):
            raise ValueError(f"config fields 'episodes' ({raw['episodes']!r}) and 'seeds' "
                             f"({len(seeds)} seeds) disagree; give one of them")
        return tuple(int(s) for s in seeds)
    n = _integer(raw, "episodes", 8, minimum=1)
    base = _integer(raw, "seed", 0, minimum=0)
    return tuple(range(base, base + n))


def _policy_list(raw: dict[str, Any], role: str, base: Path) -> list[PolicySpec]:
    items = raw.get(f"{role}s", [])
    where = f"policies.{role}s"
    if not isinstance(items, list):
        raise ValueError(f"config field {where!r} must be a list, got {items!r}")
    specs: list[PolicySpec] = []
    for i, item in enumerate(items):
        if isinstance(item, str):
            name, maps = item, []
        elif isinstance(item, dict):
            extra = set(item) - {"name", "maps"}
            if extra or not isinstance(item.get("name"), str):
                raise ValueError(f"config field {where}[{i}] must be a name or a table with keys "
                                 f"'name' (str) and 'maps' (list of map names), got {item!r}")
            name, maps = item["name"], item.get("maps", [])
            if not isinstance(maps, list) or not all(isinstance(m, str) for m in maps):
                raise ValueError(f"config field {where}[{i}].maps must be a list of map names, got {maps!r}")
        else:
            raise ValueError(f"config field {where}[{i}] must be a policy name or a table, got {item!r}")
        specs.append(_resolve_policy(name, tuple(maps), role, f"{where}[{i}]", base))
    return specs


def _resolve_policy(name: str, maps: tuple[str, ...], role: str, where: str, base: Path) -> PolicySpec:
    from vistrack.policies import registry

    if name in registry.names(role):
        return PolicySpec(name, maps)
    path = Path(name) if Path(name).is_absolute() else base / name
    if name.endswith(".zip"):
        if not path.is_file():
            raise ValueError(f"config field {where}: model file {name!r} does not exist")
        return PolicySpec(name, maps, _sha256(path), str(path.resolve()))
    valid = ", ".join(registry.names(role))
    raise ValueError(f"config field {where}: unknown {role} policy {name!r}; valid {role} policies: "
                     f"{valid} (or a path to a saved model .zip)")


def _registry_entries() -> list[Any]:
    from vistrack.policies import registry

    return registry.entries()


def _learned(role: str) -> list[PolicySpec]:
    return [PolicySpec(e.name) for e in _registry_entries() if e.role == role and e.kind == "learned"]


def _maps(raw: dict[str, Any], base: Path) -> list[MapSpec]:
    from vistrack.envs.maps import builtin_names, load_map
    from vistrack.policies.starts import corner_wedge


    items = raw.get("maps", [])
    if not isinstance(items, list) or not items:
        raise ValueError(f"config field 'maps' must be a non-empty list of maps, got {items!r}")
    specs: list[MapSpec] = []
    for i, item in enumerate(items):
        where = f"maps[{i}]"
        if isinstance(item, str):
            item = {"name": item}
        if not isinstance(item, dict) or not isinstance(item.get("name"), str):
            raise ValueError(f"config field {where} must be a map name or a table with a 'name', got {item!r}")
        name = item["name"]
        params = {k: v for k, v in item.items() if k not in _MAP_RESERVED}
        builtin = builtin_names()
        path = None
        if name in builtin:
            label, digest = item.get("label", name), ""
        elif name.endswith(".json"):
            path = Path(name) if Path(name).is_absolute() else base / name
            if not path.is_file():
                raise ValueError(f"config field {where}.name: map file {name!r} does not exist")
            label, digest = item.get("label", path.stem), _sha256(path)
        else:
            raise ValueError(f"config field {where}.name: unknown map {name!r}; built-in maps: "
                             f"{', '.join(builtin)} (or a path to a JSON map file)")
        if not isinstance(label, str) or not label:
            raise ValueError(f"config field {where}.label must be a non-empty string, got {label!r}")
        starts = item.get("starts", "env")
        if starts not in STARTS:
            raise ValueError(f"config field {where}.starts must be one of {list(STARTS)}, got {starts!r}")
        spec = MapSpec(label, name, params, digest, "" if path is None else str(path.resolve()), starts)
        try:
            tmap = load_map(spec.source, **params)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"config field {where} ({name!r}): {exc}") from None
        if starts == "finite" and corner_wedge(tmap) is None:
            raise ValueError(f"config field {where}.starts: 'finite' (starts with finite T*) needs a corner "
                             f"map, and {name!r} is not one")
        specs.append(spec)
    labels = [m.label for m in specs]
    dupes = sorted({lab for lab in labels if labels.count(lab) > 1})
    if dupes:
        raise ValueError(f"config field 'maps': duplicate map labels {dupes}; give each a distinct 'label'")
    return specs


_DEFAULTS = {f.name: f.default for f in dataclasses.fields(TournamentConfig)}
"""The game fields' defaults, where `from_dict` reads them (one source: the dataclass)."""


def from_dict(raw: dict[str, Any], *, base: Path | None = None, source: str = "<dict>") -> TournamentConfig:
    """Validate a parsed config (relative paths resolve against `base`, default the cwd).

    Raises:
        ValueError: naming the offending field (and the valid choices where there are some).
    """
    base = base or Path.cwd()
    unknown = sorted(set(raw) - _TOP_KEYS)
    if unknown:
        raise ValueError(f"unknown config field(s) {unknown}; valid fields: {sorted(_TOP_KEYS)}")
    pol_raw = raw.get("policies", {})
    if not isinstance(pol_raw, dict):
        raise ValueError(f"config field 'policies' must be a table, got {pol_raw!r}")
    unknown = sorted(set(pol_raw) - _POLICY_KEYS)
    if unknown:
        raise ValueError(f"unknown config field(s) {['policies.' + k for k in unknown]}; valid fields: "
                         f"{['policies.' + k for k in sorted(_POLICY_KEYS)]}")
    learned = pol_raw.get("learned", False)
    if not isinstance(learned, bool):
        raise ValueError(f"config field 'policies.learned' must be true or false, got {learned!r}")
    maps = _maps(raw, base)
    lineup: dict[str, list[PolicySpec]] = {}
    for role in ("pursuer", "evader"):
        specs = _policy_list(pol_raw, role, base)
        if learned:
            specs += [s for s in _learned(role) if s.name not in {p.name for p in specs}]
        names = [s.name for s in specs]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"config field 'policies.{role}s' lists {dupes} more than once")
        if not specs:
            raise ValueError(f"config field 'policies.{role}s' is empty: name at least one {role}")
        map_names = {m.label for m in maps} | {m.name for m in maps}
        for i, s in enumerate(specs):
            bad = [m for m in s.maps if m not in map_names]
            if bad:
                raise ValueError(f"config field policies.{role}s[{i}].maps: unknown map(s) {bad}; "
                                 f"maps of this config: {sorted(map_names)}")
        lineup[role] = specs
    learned_kinds = {(e.role, e.name) for e in _registry_entries() if e.kind == "learned"}
    learned_used = any(s.digest or (role, s.name) in learned_kinds
                       for role in ("pursuer", "evader") for s in lineup[role])
    cfg = TournamentConfig(
        pursuers=tuple(lineup["pursuer"]), evaders=tuple(lineup["evader"]), maps=tuple(maps),
        seeds=_seeds(raw), v_p=_number(raw, "v_p", _DEFAULTS["v_p"]), v_e=_number(raw, "v_e", _DEFAULTS["v_e"]),
        dt=_number(raw, "dt", _DEFAULTS["dt"]),
        max_cycles=_integer(raw, "max_cycles", _DEFAULTS["max_cycles"], minimum=1),
        workers=_integer(raw, "workers", _DEFAULTS["workers"], minimum=0),
        gifs=_integer(raw, "gifs", _DEFAULTS["gifs"], minimum=0),
        source=source, code=code_digest(learned_used))
    if not any(cfg.matchups(m) for m in cfg.maps):
        raise ValueError("config: no matchup is played on any map (check the policies' 'maps' restrictions)")
    return cfg


def load(path: str | os.PathLike[str] | None = None, **overrides: Any) -> TournamentConfig:
    """Read and validate a TOML config (None = the default job); `overrides` replace top-level fields.

    Relative policy and map paths resolve against the config file's folder.
    """
    p = Path(path) if path is not None else DEFAULT_CONFIG
    if not p.is_file():
        raise ValueError(f"config file {str(p)!r} does not exist")
    try:
        raw = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"config file {str(p)!r} is not valid TOML: {exc}") from None
    overrides = {k: v for k, v in overrides.items() if v is not None}
    if "episodes" in overrides:
        raw.pop("seeds", None)
    raw.update(overrides)
    source = "<default>" if path is None else str(p)
    return from_dict(raw, base=p.parent if path is not None else Path.cwd(), source=source)


def replace(cfg: TournamentConfig, **changes: Any) -> TournamentConfig:
    """A copy of `cfg` with some fields changed (no re-validation of names)."""
    return dataclasses.replace(cfg, **changes)
