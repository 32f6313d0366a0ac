"""The built-in policies, as registry entries (`vistrack.policies.registry` loads them lazily).

Factories take the agent id and optional keyword arguments of the policy class, e.g.
``make("field-time", "pursuer_0", evader_weight=0.0)``.
"""

from __future__ import annotations

from functools import partial

from vistrack.policies import scripted
from vistrack.policies.adversary import AdversaryEvader
from vistrack.policies.base import PolicyEntry
from vistrack.policies.corner_pursuer import CornerPursuer
from vistrack.policies.evaders import TangentEvader, ToCornerEvader, WaypointEvader
from vistrack.policies.fields import FieldPursuer
from vistrack.policies.pursuers import KeepDistancePursuer, MaxMinEscapePursuer
from vistrack.policies.team_evaders import TeamSplitEvader
from vistrack.policies.team_mpc import TeamMPC
from vistrack.policies.team_pursuers import TeamPursuer

BUILTINS: tuple[PolicyEntry, ...] = (
    PolicyEntry("random", "pursuer", scripted.RandomPolicy, "uniform random velocity commands", "scripted"),
    PolicyEntry("random", "evader", scripted.RandomPolicy, "uniform random velocity commands", "scripted"),
    PolicyEntry("greedy", "pursuer", scripted.GreedyPursuer, "move straight at the evader at full speed", "scripted"),
    PolicyEntry("corner", "pursuer", CornerPursuer,
                "paper §III optimal corner pursuer, re-solved every step (receding horizon)", "analytic"),
    PolicyEntry("field-distance", "pursuer", partial(FieldPursuer, weighting="distance"),
                "pursuit field, distance weighting: the corner with least d_p + d_e (paper §IV-A)", "analytic"),
    PolicyEntry("field-time", "pursuer", partial(FieldPursuer, weighting="time"),
                "pursuit field, time weighting w_i = 1/T_i (paper §IV-B)", "analytic"),
    PolicyEntry("team-field-time", "pursuer", partial(TeamPursuer, mode="field-time"),
                "coordinated team: pursuers assigned to (evader, escape corner) pairs by the corner game's "
                "times, then the time-weighted field over its corner and the uncovered ones", "analytic"),
    PolicyEntry("team-corner", "pursuer", partial(TeamPursuer, mode="corner"),
                "coordinated team: the same assignment, then the corner game's optimal heading at its corner",
                "analytic"),
    PolicyEntry("team-mpc", "pursuer", TeamMPC,
                "model-predictive team (one evader): team-field-time, and where rollouts against scripted evader "
                "models (tangent, to-corner, team-split) lose the evader, the best joint 0.5 s plan", "analytic"),
    PolicyEntry("keep-distance", "pursuer", KeepDistancePursuer, "hold a fixed distance to the evader", "scripted"),
    PolicyEntry("max-min-escape", "pursuer", MaxMinEscapePursuer,
                "LaValle et al.'s one-step max-min escape-time heuristic", "scripted"),
    PolicyEntry("to-corner", "evader", ToCornerEvader,
                "run to the nearest corner the pursuer cannot see around, then round it", "scripted"),
    PolicyEntry("tangent", "evader", TangentEvader,
                "corner-game best response: run to where the reachable disc touches the terminal line", "analytic"),
    PolicyEntry("waypoints", "evader", WaypointEvader, "follow a fixed (seeded random) waypoint path", "scripted"),
    PolicyEntry("team-split", "evader", TeamSplitEvader,
                "team-aware: escape through the corner the pursuers cover worst (max over pursuers of the corner "
                "game's time), teammates on different corners", "analytic"),
    PolicyEntry("adversary", "evader", AdversaryEvader,
                "white-box probe: predicts the corner pursuer's next move, takes the heading (of 32, tangent's, "
                "to-corner's) that minimises T* of the next state", "analytic"),
)
