"""vistrack.policies.batch: policies for B worlds at once, for `vistrack.envs.BatchTrackingEnv`.

    from vistrack.envs import BatchTrackingEnv
    from vistrack.policies import make_batch
    env = BatchTrackingEnv(1024, map="pillars")
    pursuer = make_batch("field-time", "pursuer_0")      # any registered name or model path
    evader = make_batch("waypoints", "evader_0", n_random=4)
    obs, infos = env.reset(seed=0)
    pursuer.reset(seed=0); evader.reset(seed=0)           # world i = the scalar policy reset with seed 0 + i
    state = env.world_state()
    for _ in range(1000):
        acts = {"pursuer_0": pursuer.act(obs["pursuer_0"], state), "evader_0": evader.act(obs["evader_0"], state)}
        obs, rew, term, trunc, infos = env.step(acts)
        pursuer.reset(mask=infos["pursuer_0"]["_final"])  # worlds that auto-reset start a new episode
        evader.reset(mask=infos["evader_0"]["_final"])
        state = env.world_state()

## The interface (`BatchPolicy`)
``act(obs, state) -> (B, 2)`` float32: `obs` is the agent's (B, d) observation rows (``obs[agent]``
of the batch env; None is accepted by the privileged policies, which read `state`), `state` the
env's `BatchWorldState`. Rows of frozen worlds (``state.done``, with ``autoreset=False``) are
zeros and do not advance the policy's memory. World i's action is the scalar policy's action on
``state.world(i)`` (tested: `tests/policies/test_batch_policies.py`).

## Seeds and the reset mask
``reset(seed=s)``: world i is the scalar policy reset with seed ``s + i`` (the batch env's
convention: pass the same s to both); ``seed=[s_0, ..., s_{B-1}]`` sets each; ``seed=None``
draws fresh OS entropy. B comes from the first `act` (or from a seed sequence); after an int
seed any B works. ``reset(mask=m)`` with a (B,) bool mask starts a new episode in the worlds
where m is True (memory cleared: waypoints' path, the corner pursuer's plan, random streams
re-seeded); the others keep theirs. World i's k-th episode since it was seeded gets the seed
``episode_seed(base_i, k)`` (k = 0: base_i): the same whatever B and whenever other worlds end.
Call it after each `env.step` with ``infos[agent]["_final"]`` (auto-reset mode), or with the
mask given to ``env.reset(options={"reset_mask": m})`` (``autoreset=False``). As a safety net
`act` starts a new episode by itself in a world whose ``state.episode`` changed since it last
acted there; after a mask it starts once. A new seeded run needs ``reset(seed=...)``.

## Which policies are vectorised
`make_batch` builds the scalar policy first (its keyword arguments are validated there), then:

* a scalar policy with a ``batch_form()`` method (learned SB3 policies: one forward pass for all
  worlds, equal to the scalar actions up to float32 roundoff of the batched matrix products) is
  asked for its batched form;
* built-in scalar classes with a vectorised form (`VECTORISED`: random, greedy, keep-distance,
  max-min-escape, waypoints, to-corner, field-distance, field-time, tangent, corner) get it, with
  the prototype's parameters; their actions equal the scalar policy's exactly;
* everything else runs in `ScalarLoop`: one copy of the scalar policy per world
  (``vectorised = False``): today the adversary.

On the corner map the corner pursuer keeps its receding-horizon plans per world as arrays
(`corner_map`): the scalar solver's own answers for all worlds at once where the plan is a straight
run (`vistrack.policies.corner.rows.solve_rows`, bit for bit `solve`'s), the scalar `solve` only
for class 2 (its ride has no closed form; these worlds cost the scalar solve, ~40 ms each). The
tangent evader there tests the table for all worlds at once and, where it is not sure that the
pursuer wins, takes `solve_rows`'s answers too (scalar `solve` only for class 2).

The pursuit fields' cost is the tabulated game's lookups and the exact solves of its unsure cells
(`vistrack.policies.corner.table`): all worlds' unsure rows go to `solve_grid` in one call (every
wedge angle: one per row), whose per-row compiled kernels (`corner.kernels`) answer each row as
the scalar call does; the distance-weighted fields solve only the unsure corners they need
(`scripts/bench_batch.py` prints the decisions/s).

Modules: `base` (protocol, seeds, helpers), `loop` (the fallback), `scripted`, `waypoints`,
`fields` (pursuit fields, the corner pursuer), `corner_map` (the corner pursuer's plans on the
corner map), `evaders` (to-corner, tangent).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from vistrack.policies.base import Policy
from vistrack.policies.batch.base import BatchPolicy, BatchPolicyBase, WorldEpisodes, episode_seed
from vistrack.policies.batch.evaders import BatchTangent, BatchToCorner
from vistrack.policies.batch.fields import BatchCorner, BatchField
from vistrack.policies.batch.loop import ScalarLoop
from vistrack.policies.batch.maxmin import BatchMaxMinEscape
from vistrack.policies.batch.scripted import BatchGreedy, BatchKeepDistance, BatchRandom
from vistrack.policies.batch.team_evaders import BatchTeamSplit
from vistrack.policies.batch.team_pursuers import BatchTeamPursuer
from vistrack.policies.batch.waypoints import BatchWaypoints
from vistrack.policies.corner_pursuer import CornerPursuer
from vistrack.policies.evaders import TangentEvader, ToCornerEvader, WaypointEvader
from vistrack.policies.fields import FieldPursuer
from vistrack.policies.pursuers import KeepDistancePursuer, MaxMinEscapePursuer
from vistrack.policies.scripted import GreedyPursuer, RandomPolicy
from vistrack.policies.team_evaders import TeamSplitEvader
from vistrack.policies.team_pursuers import TeamPursuer

__all__ = ["VECTORISED", "BatchPolicy", "BatchPolicyBase", "ScalarLoop", "WorldEpisodes", "episode_seed",
           "make_batch"]

VECTORISED: dict[type, Callable[[Any, str], BatchPolicy]] = {
    RandomPolicy: BatchRandom,
    GreedyPursuer: BatchGreedy,
    KeepDistancePursuer: BatchKeepDistance,
    WaypointEvader: BatchWaypoints,
    FieldPursuer: BatchField,
    CornerPursuer: BatchCorner,
    ToCornerEvader: BatchToCorner,
    TangentEvader: BatchTangent,
    TeamPursuer: BatchTeamPursuer,
    TeamSplitEvader: BatchTeamSplit,
    MaxMinEscapePursuer: BatchMaxMinEscape,  # policies/batch/maxmin.py (tourbatch, #12 item 5)
}
"""Scalar policy class -> its vectorised form, built as ``form(prototype, name)`` (exact class
match: a subclass may change the behaviour, so it runs in the fallback)."""


def make_batch(name: str | Policy, agent: str, **kwargs: Any) -> BatchPolicy:
    """A batched policy for `agent` in every world of a batch (see the module docstring).

    Args:
        name: a registered policy name or model path (as for `vistrack.policies.make`), or a
            fresh scalar `Policy` object (never reset or acted; it is copied per world if it
            has no batched form).
        agent: the agent id it drives ("pursuer_0", "evader_0", ...).
        **kwargs: the scalar policy's keyword arguments.
    """
    from vistrack.policies.registry import make

    if isinstance(name, str):
        proto, label = make(name, agent, **kwargs), name
    else:
        if kwargs:
            raise ValueError("make_batch: keyword arguments are for policy names, not Policy objects")
        proto, label = name, type(name).__name__
        if getattr(proto, "agent", agent) != agent:
            raise ValueError(f"make_batch: the policy drives {proto.agent!r}, not {agent!r}")
    form = getattr(proto, "batch_form", None)
    if callable(form):
        return form()
    vectorised = VECTORISED.get(type(proto))
    if vectorised is not None:
        return vectorised(proto, label)
    return ScalarLoop(proto, label)
