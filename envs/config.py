"""`EnvConfig`: every argument of the tracking env, with units, defaults and validation.

Units as in `vistrack.envs.state` (m, s, rad). A config is frozen (pydantic); derive variants
with `EnvConfig.with_overrides` (which rejects mistyped names with a hint).

Structure: the map (`map`, and its parameters `map_params`, which travel with the map: e.g.
``{"wedge_angle": 1.2}`` for "corner", ``{"map_seed": 3, "n_obstacles": 8}`` for "random"),
the game (`game`, a `vistrack.envs.params.GameParams`: v_p, v_e, dt, radius, max_cycles) and
the env's own fields (observation size, number of pursuers, reward).

Flat keyword arguments stay accepted, so ``EnvConfig(map="corner", v_p=1.2, wedge_angle=1.0)``
and ``TrackingEnv(v_e=0.5)`` work as before: game fields go into `game`, and the map
parameters ``wedge_angle`` (corner), ``map_seed`` and ``n_obstacles`` (random) into
`map_params` (for a map that does not take them it is an error naming the map). Reading
``config.v_p`` etc. reads ``config.game.v_p``.
"""

from __future__ import annotations

import dataclasses
import difflib
import os
from collections.abc import Callable
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from vistrack.envs.errors import InputError
from vistrack.envs.params import GAME_FIELDS, Count, GameFields, GameParams, PositiveCount, one_line
from vistrack.envs.state import TrackingMap, WorldState

RewardFn = Callable[[WorldState, bool, bool], dict[str, float]]
"""Custom shaping: ``fn(state, terminated, truncated) -> {agent id: reward}`` after each step."""

REWARDS = ("zero_sum", "sparse")

MAP_PARAM_FIELDS = {"wedge_angle": "corner", "map_seed": "random", "n_obstacles": "random"}
"""Map parameters still accepted as flat keyword arguments, and the built-in map taking each."""


MAX_RAYS, MAX_CORNERS, MAX_AGENTS = 10_000, 1_000, 100
"""Upper bounds of n_rays, n_corners and n_pursuers / n_evaders: far beyond any observation or team
studied (16 rays, 4 corners, 3 x 2), and low enough that a mistyped count (1e9 rays) is an error
naming the field instead of minutes of allocation: the observation grows with the rays and
corners, every step's sight tests with n_pursuers x n_evaders."""


class ConfigError(InputError, TypeError):
    """A bad env argument: an `InputError` (a ValueError, the project's convention) and a
    TypeError (Python's, for an unexpected keyword)."""


class EnvConfig(GameFields, BaseModel):
    """Arguments of `vistrack.envs.tracking.TrackingEnv` (see its docstring for the semantics).

    Attributes:
        map: built-in map name ("corner", "pillars", "office", "random"), path to a JSON map
            file, or a `TrackingMap`.
        map_params: parameters of a built-in map (see `vistrack.envs.maps.builtins`); empty for
            files and ready maps.
        game: speeds, control period, radius and episode length (`GameParams`).
        n_rays: range-scan rays per observation (0 disables the scan).
        n_corners: nearest convex obstacle corners per observation.
        n_pursuers: number of pursuers (an evader escapes when no pursuer sees it).
        n_evaders: number of evaders; each leaves the episode the step it escapes, the
            episode ends when all have escaped or at max_cycles.
        reward: "zero_sum" (pursuers +dt per tracked step, evader -dt), "sparse" (+-1 at the
            end only) or a `RewardFn`.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True, arbitrary_types_allowed=True)

    map: Any = "corner"
    map_params: dict[str, Any] = {}
    game: GameParams = GameParams()
    n_rays: Annotated[Count, Field(le=MAX_RAYS)] = 16
    n_corners: Annotated[Count, Field(le=MAX_CORNERS)] = 4
    n_pursuers: Annotated[PositiveCount, Field(le=MAX_AGENTS)] = 1
    n_evaders: Annotated[PositiveCount, Field(le=MAX_AGENTS)] = 1
    reward: Any = "zero_sum"

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise ConfigError(one_line(exc, quote=False)) from None

    @model_validator(mode="before")
    @classmethod
    def _fold_flat_arguments(cls, data: Any) -> Any:
        """Flat game fields into `game`, flat map parameters into `map_params`; typos named."""
        if not isinstance(data, dict):
            return data
        data = dict(data)
        names = cls.field_names()
        for key in data:
            if key not in names:
                close = difflib.get_close_matches(key, names, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise ConfigError(f"unknown env argument {key!r}{hint}; valid: {', '.join(names)}")
        game = {k: data.pop(k) for k in GAME_FIELDS if k in data}
        if game:
            base = data.get("game", GameParams())
            base = base if isinstance(base, GameParams) else GameParams(**base)
            try:
                data["game"] = dataclasses.replace(base, **game)
            except ValidationError as exc:
                raise ConfigError(one_line(exc, quote=False)) from None
        flat = {k: data.pop(k) for k in MAP_PARAM_FIELDS if k in data}
        if flat:
            map_name = data.get("map", "corner")
            for key in flat:
                if map_name != MAP_PARAM_FIELDS[key]:
                    raise ConfigError(f"{key} is a parameter of the {MAP_PARAM_FIELDS[key]!r} map, not of "
                                      f"map {map_name!r} (pass map parameters as map_params={{...}})")
            data["map_params"] = {**data.get("map_params", {}), **flat}
        return data

    @field_validator("map", mode="before")
    @classmethod
    def _check_map(cls, value: Any) -> Any:
        if not isinstance(value, str | os.PathLike | TrackingMap):
            raise ValueError(f"map must be a built-in name, a .json path or a TrackingMap, "
                             f"got {type(value).__name__}")
        return value

    @field_validator("reward", mode="before")
    @classmethod
    def _check_reward(cls, value: Any) -> Any:
        if not callable(value) and value not in REWARDS:
            raise ValueError(f"reward must be one of {REWARDS} or a callable, got {value!r}")
        return value

    # ------------------------------------------------------------ helpers

    @classmethod
    def field_names(cls) -> list[str]:
        """Every keyword argument accepted: the fields, the game fields and the flat map parameters."""
        return [*cls.model_fields, *GAME_FIELDS, *MAP_PARAM_FIELDS]

    def with_overrides(self, **overrides: Any) -> EnvConfig:
        """A copy with some fields replaced; an unknown name raises `ConfigError` with a hint."""
        if not overrides:
            return self
        current = {name: getattr(self, name) for name in type(self).model_fields}
        if "map" in overrides and "map_params" not in overrides and overrides["map"] != self.map:
            current["map_params"] = {}  # another map: the old map's parameters do not apply
        return EnvConfig(**{**current, **overrides})

    def agent_ids(self) -> list[str]:
        """["pursuer_0", ..., "pursuer_{n-1}", "evader_0", ..., "evader_{m-1}"]."""
        return ([f"pursuer_{i}" for i in range(self.n_pursuers)]
                + [f"evader_{k}" for k in range(self.n_evaders)])
