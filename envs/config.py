"""`EnvConfig`: every argument of the tracking env, with units, defaults and validation.

Units as in `vistrack.envs.state` (m, s, rad). A config is frozen; derive variants with
`dataclasses.replace` or `EnvConfig.with_overrides` (which rejects mistyped names).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import numbers
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from vistrack.envs.state import TrackingMap, WorldState

RewardFn = Callable[[WorldState, bool, bool], dict[str, float]]
"""Custom shaping: ``fn(state, terminated, truncated) -> {agent id: reward}`` after each step."""

REWARDS = ("zero_sum", "sparse")


class ConfigError(TypeError, ValueError):
    """A bad env argument: a ValueError (the project's convention) and a TypeError (Python's, for
    an unexpected keyword)."""


@dataclass(frozen=True)
class EnvConfig:
    """Arguments of `vistrack.envs.tracking.TrackingEnv` (see its docstring for the semantics).

    Attributes:
        map: built-in map name ("corner", "pillars", "office", "random"), path to a JSON map
            file, or a `TrackingMap`.
        v_p: pursuers' max speed in m/s.
        v_e: evader's max speed in m/s.
        dt: control period in s (one env step).
        max_cycles: steps before truncation (the pursuer's win).
        radius: agents' disc radius in m (collisions with obstacles; sight runs between centres).
        n_rays: range-scan rays per observation (0 disables the scan).
        n_corners: nearest convex obstacle corners per observation.
        n_pursuers: number of pursuers (the evader escapes when no pursuer sees it).
        reward: "zero_sum" (pursuers +dt per tracked step, evader -dt), "sparse" (+-1 at the
            end only) or a `RewardFn`.
        wedge_angle: obstacle angle of the "corner" map in rad, in (0, pi).
        map_seed: seed of the "random" map generator.
    """

    map: str | os.PathLike | TrackingMap = "corner"
    v_p: float = 1.0
    v_e: float = 0.8
    dt: float = 0.05
    max_cycles: int = 600
    radius: float = 0.1
    n_rays: int = 16
    n_corners: int = 4
    n_pursuers: int = 1
    reward: str | RewardFn = "zero_sum"
    wedge_angle: float = math.pi / 2
    map_seed: int = 0

    def __post_init__(self) -> None:
        for name in ("v_p", "v_e", "dt", "radius"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (
                    math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")
        for name, low in (("max_cycles", 1), ("n_rays", 0), ("n_corners", 0), ("n_pursuers", 1),
                          ("map_seed", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
                raise ConfigError(f"{name} must be an int >= {low}, got {value!r}")
        w = self.wedge_angle
        if isinstance(w, bool) or not isinstance(w, numbers.Real) or not (0.0 < w < math.pi):
            raise ConfigError(f"wedge_angle must be in (0, pi) rad, got {w!r}")
        if not callable(self.reward) and self.reward not in REWARDS:
            raise ConfigError(f"reward must be one of {REWARDS} or a callable, got {self.reward!r}")
        if not isinstance(self.map, str | os.PathLike | TrackingMap):
            raise ConfigError(f"map must be a built-in name, a .json path or a TrackingMap, "
                              f"got {type(self.map).__name__}")

    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in dataclasses.fields(cls)]

    def with_overrides(self, **overrides: Any) -> EnvConfig:
        """A copy with some fields replaced; an unknown name raises `ConfigError` with a hint."""
        names = self.field_names()
        for key in overrides:
            if key not in names:
                close = difflib.get_close_matches(key, names, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise ConfigError(f"unknown env argument {key!r}{hint}; valid: {', '.join(names)}")
        return dataclasses.replace(self, **overrides) if overrides else self

    def agent_ids(self) -> list[str]:
        """["pursuer_0", ..., "pursuer_{n-1}", "evader_0"]."""
        return [f"pursuer_{i}" for i in range(self.n_pursuers)] + ["evader_0"]

    def map_params(self) -> dict[str, Any]:
        """The params that `load_map` takes for this config's map (only built-ins take any)."""
        if self.map == "corner":
            return {"wedge_angle": float(self.wedge_angle)}
        if self.map == "random":
            return {"map_seed": int(self.map_seed)}
        return {}
