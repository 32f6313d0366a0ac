"""The tournament config file's schema: every key, its type and default, checked by pydantic.

Structure only (types, ranges, unknown keys); names and files (policies in the registry,
built-in maps, model and map files) are checked by `vistrack.baselines.tournament.tournament_config`.
A plain name in a policy or map list stands for a ``{name = ...}`` table.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator

from vistrack.envs.errors import InputError
from vistrack.envs.params import GAME_FIELDS, Count, GameParams, PositiveCount

DEFAULT_EPISODES = 8
"""Episodes per matchup per map when a config gives neither `episodes` nor `seeds`."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class RawPolicy(_Strict):
    """A line-up entry given as a table."""

    name: str
    maps: list[str] = []


class RawMap(BaseModel):
    """A ``[[maps]]`` table: any key besides these is a map parameter."""

    model_config = ConfigDict(extra="allow", strict=True, frozen=True)

    name: str
    label: str | None = Field(default=None, min_length=1)
    starts: Literal["env", "finite"] = "env"
    n_pursuers: PositiveCount = 1
    n_evaders: PositiveCount = 1

    @property
    def params(self) -> dict[str, Any]:
        return dict(self.__pydantic_extra__ or {})


def _tables(value: Any) -> Any:
    """A list whose plain names stand for ``{name = ...}`` tables."""
    if isinstance(value, list):
        return [{"name": v} if isinstance(v, str) else v for v in value]
    return value


class RawPolicies(_Strict):
    learned: bool = False
    pursuers: Annotated[list[RawPolicy], BeforeValidator(_tables)] = []
    evaders: Annotated[list[RawPolicy], BeforeValidator(_tables)] = []


class RawTournament(_Strict):
    """A config file as parsed from TOML: every key, its type and its default (see the module docstring)."""

    episodes: PositiveCount | None = None
    seed: Count = 0
    seeds: list[Count] | None = Field(default=None, min_length=1)
    game: GameParams = GameParams()
    workers: Count = 0
    gifs: Count = 2
    policies: RawPolicies = RawPolicies()
    maps: Annotated[list[RawMap], BeforeValidator(_tables), Field(min_length=1)]

    @model_validator(mode="before")
    @classmethod
    def _fold_game(cls, data: Any) -> Any:
        """Top-level game keys (v_p = 1.2) and the [game] table into one `GameParams`."""
        if isinstance(data, dict) and (any(k in data for k in GAME_FIELDS) or "game" in data):
            data = dict(data)
            game = data.get("game", {})
            if not isinstance(game, dict):
                raise InputError(f"'game' must be a table, got {game!r}")
            game = {**game, **{k: data.pop(k) for k in GAME_FIELDS if k in data}}
            data["game"] = GameParams(**game)  # its ValidationError names the field
        return data

    def seed_list(self) -> tuple[int, ...]:
        if self.seeds is not None:
            if len(set(self.seeds)) != len(self.seeds):
                raise InputError(f"config field 'seeds' has duplicates: {self.seeds!r}")
            if self.episodes is not None and self.episodes != len(self.seeds):
                raise InputError(f"config fields 'episodes' ({self.episodes!r}) and 'seeds' "
                                 f"({len(self.seeds)} seeds) disagree; give one of them")
            return tuple(self.seeds)
        n = DEFAULT_EPISODES if self.episodes is None else self.episodes
        return tuple(range(self.seed, self.seed + n))
