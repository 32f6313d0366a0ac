"""Registers every built-in policy with vistrack.policies.registry (imported lazily by it)."""

from __future__ import annotations

from vistrack.policies import scripted
from vistrack.policies.registry import register

register("random", "pursuer", scripted.RandomPolicy, "uniform random velocity commands")
register("random", "evader", scripted.RandomPolicy, "uniform random velocity commands")
register("greedy", "pursuer", scripted.GreedyPursuer, "move straight at the evader at full speed")
