"""`GameParams`: the parameters of the tracking game itself, one frozen, validated model.

Speeds in m/s, times in s, lengths in m (`vistrack.envs.state`). The env (`EnvConfig.game`),
training, the stress test and tournaments all embed this one model, so every game parameter
and its default is written here only. Validation is pydantic's, with errors turned into one
line naming the field (`one_line`).
"""

from __future__ import annotations

import math
import numbers
from typing import Annotated, Any

import numpy as np
from pydantic import BeforeValidator, ConfigDict, Field, ValidationError
from pydantic.dataclasses import dataclass


def _real(value: Any) -> Any:
    """Numbers (numpy's too) as float; bools and strings pass through to be rejected."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return float(value)
    return value


def _integral(value: Any) -> Any:
    """Integers (numpy's too) as int; bools, floats and strings pass through to be rejected."""
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        return int(value)
    return value


MAX_MAGNITUDE = 1e6
"""The domain of vistrack's arithmetic: every coordinate (m) is at most MAX_MAGNITUDE in magnitude,
and every length, speed (m/s) and time step (s) of a game lies in [1 / MAX_MAGNITUDE, MAX_MAGNITUDE].
Beyond it finite inputs still break float64: squared distances and cross products of 1e155 m
overflow to inf, d / v with v = 1e-308 m/s does too, and the tolerances scaled by a map's
magnitude lose their meaning. No tracking scene needs more (1,000 km, 1 um/s); inputs outside are
rejected where they enter (map files, env options, game parameters, solver arguments, flags)."""
MIN_MAGNITUDE = 1.0 / MAX_MAGNITUDE


def out_of_domain(value: Any) -> bool:
    """True if a number (or any entry of an array) is not finite or exceeds MAX_MAGNITUDE in magnitude."""
    arr = np.asarray(value, dtype=np.float64)
    return not bool(np.all(np.isfinite(arr)) and np.all(np.abs(arr) <= MAX_MAGNITUDE))


def magnitude_problem(value: Any) -> str | None:
    """What is wrong with a positive game quantity (a speed, length or step), or None if nothing."""
    if not isinstance(value, numbers.Real) or isinstance(value, bool) or not math.isfinite(value):
        return f"must be a finite number, got {value!r}"
    if not MIN_MAGNITUDE <= float(value) <= MAX_MAGNITUDE:
        return f"must be in [{MIN_MAGNITUDE:g}, {MAX_MAGNITUDE:g}], got {float(value):g}"
    return None


PositiveFloat = Annotated[float, BeforeValidator(_real), Field(gt=0, allow_inf_nan=False)]
"""A finite float > 0 (ints and numpy numbers accepted, bools rejected)."""
Magnitude = Annotated[float, BeforeValidator(_real),
                      Field(ge=MIN_MAGNITUDE, le=MAX_MAGNITUDE, allow_inf_nan=False)]
"""A game's speed, length or time step: a finite float in [MIN_MAGNITUDE, MAX_MAGNITUDE]."""
Count = Annotated[int, BeforeValidator(_integral), Field(ge=0)]
"""An int >= 0 (numpy ints accepted; bools and floats rejected)."""
PositiveCount = Annotated[int, BeforeValidator(_integral), Field(ge=1)]
"""An int >= 1."""

STRICT = ConfigDict(extra="forbid", strict=True, arbitrary_types_allowed=True)
"""The models' pydantic config: unknown fields rejected, no silent type coercion."""


@dataclass(frozen=True, config=STRICT)
class GameParams:
    """The game: speeds, control period, agent size and episode length.

    Attributes:
        v_p: pursuers' max speed in m/s.
        v_e: evader's max speed in m/s.
        dt: control period in s (one env step).
        radius: agents' disc radius in m (collisions with obstacles; sight runs between centres).
        max_cycles: steps before truncation (the pursuer's win); the horizon is max_cycles * dt.

    Speeds, dt and radius lie in [MIN_MAGNITUDE, MAX_MAGNITUDE] (`MAX_MAGNITUDE`: the arithmetic's domain).
    """

    v_p: Magnitude = 1.0
    v_e: Magnitude = 0.8
    dt: Magnitude = 0.05
    radius: Magnitude = 0.1
    max_cycles: PositiveCount = 600

    @property
    def horizon(self) -> float:
        """Longest possible tracking time in s (an episode truncated at max_cycles)."""
        return self.max_cycles * self.dt

    @property
    def speed_ratio(self) -> float:
        """v_e / v_p."""
        return self.v_e / self.v_p

    def as_dict(self) -> dict[str, Any]:
        """The fields as a plain dict (TrackingEnv keyword arguments)."""
        return {name: getattr(self, name) for name in GAME_FIELDS}


GAME_FIELDS = tuple(GameParams.__dataclass_fields__)
"""The names of the game parameters, in order."""


class GameFields:
    """Mixin: a config that embeds a `GameParams` as ``.game`` reads its fields through.

    ``config.v_p`` is ``config.game.v_p``, and so on for every game parameter and the horizon;
    a subclass may override one (the stress test's v_e follows its speed ratio).
    """

    game: GameParams

    @property
    def v_p(self) -> float:
        return self.game.v_p

    @property
    def v_e(self) -> float:
        return self.game.v_e

    @property
    def dt(self) -> float:
        return self.game.dt

    @property
    def radius(self) -> float:
        return self.game.radius

    @property
    def max_cycles(self) -> int:
        return self.game.max_cycles

    @property
    def horizon(self) -> float:
        """Longest possible tracking time in s (an episode truncated at max_cycles)."""
        return self.game.horizon

_MESSAGES = {
    "float_type": "must be a finite number", "finite_number": "must be a finite number",
    "int_type": "must be an integer", "greater_than": "must be > {gt}", "greater_than_equal": "must be >= {ge}",
    "less_than": "must be < {lt}", "less_than_equal": "must be <= {le}", "bool_type": "must be true or false",
    "string_type": "must be a string", "literal_error": "must be one of {expected}",
    "missing": "is required", "unexpected_keyword_argument": "is not a field",
    "extra_forbidden": "is not a field", "missing_argument": "is required",
    "model_type": "must be a table", "dict_type": "must be a table", "list_type": "must be a list",
    "too_short": "must have at least {min_length} item(s)", "dataclass_type": "must be a table",
}


def one_line(exc: ValidationError, prefix: str = "", *, quote: bool = True) -> str:
    """The first error of a pydantic ValidationError as one line: ``prefix 'field' must be ..., got X``.

    The field is written as a dotted path with indices (``maps[0].starts``), quoted unless
    `quote` is False. An unknown field comes first: a misspelt key (``episdes``) explains the
    "required" error of the key it was meant to be.
    """
    errors = exc.errors(include_url=False)
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = ""
    for part in err["loc"]:
        loc += f"[{part}]" if isinstance(part, int) else (f".{part}" if loc else str(part))
    kind = err["type"]
    template = _MESSAGES.get(kind)
    if template is None:  # a custom check: its own message
        msg = str(err.get("ctx", {}).get("error", err["msg"])).removeprefix("Value error, ")
        return f"{prefix}{loc}: {msg}" if loc else f"{prefix}{msg}"
    ctx = {k: v for k, v in (err.get("ctx") or {}).items()}
    msg = template.format(**ctx) if ctx or "{" not in template else template
    name = repr(loc) if quote else loc
    if kind in ("missing", "missing_argument"):
        return f"{prefix}{name} {msg}"
    return f"{prefix}{name} {msg}, got {err.get('input')!r}"
