"""Coordinated team pursuers: the team assignment (`vistrack.policies.team`), then per pair
the pursuit field or the corner strategy. Registered as "team-field-time" and "team-corner".

World frame and units as in `vistrack.envs.state`. Every pursuer computes the same assignment
from the shared `WorldState` (decentralised: nothing is communicated, the `Policy` protocol is
unchanged), then:

* "team-field-time": the time-weighted pursuit field (`vistrack.policies.fields`) against its
  evader, plus `evader_weight` times the unit vector to the evader. The evader's lead (on its
  most dangerous corner) uses every corner, as "field-time" does; every other pursuer of that
  evader uses its own corner and the ones no teammate covers (a teammate's corner is left to
  it). So two pursuers of one evader pull towards different corners instead of following one
  field, and the team never does worse than its lead alone. A pursuer that covers a corner none
  of its evader's pursuers sees heads straight for the evader (`Assignment.chase`).
* "team-corner": the corner game's optimal heading at its corner (`solve_grid` at that one
  corner, exact), at full speed, while that local game is finite; once the pursuer wins there
  (T = inf), or without a corner or a local game there, the team field above.

With one pursuer and one evader "team-field-time" is "field-time" (the pursuer is the lead).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vistrack.envs.state import WorldState
from vistrack.policies.base import heading_to_action
from vistrack.policies.fields import field_headings, solve_local
from vistrack.policies.map_corners import MapCorners
from vistrack.policies.team import Assignment, assign_shared

MODES = ("field-time", "corner")


@dataclass
class TeamPursuer:
    """One member of a coordinated pursuer team (see the module docstring).

    Attributes:
        agent: the pursuer it drives.
        mode: "field-time" or "corner" (what it does with its (evader, corner) pair).
        evader_weight: lam of the field, weight of the unit vector towards the evader.
        last: the assignment of the last `act` (for inspection and tests).
    """

    agent: str
    mode: str = "field-time"
    evader_weight: float = 0.5
    last: Assignment | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if not np.isfinite(self.evader_weight) or self.evader_weight < 0:
            raise ValueError(f"evader_weight must be a finite number >= 0, got {self.evader_weight!r}")

    def reset(self, seed: int | None = None) -> None:
        self.last = None

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        a = self.last = assign_shared(state)
        mc = MapCorners.of(state.map)
        me = np.asarray(state.positions[self.agent], dtype=np.float64)
        evader = a.evader[self.agent]
        e = np.asarray(state.positions[evader], dtype=np.float64)
        v_p, v_e = float(state.max_speeds[self.agent]), float(state.max_speeds[evader])
        mine = a.corner[self.agent]
        if self.agent in a.chase and a.lead.get(evader) != self.agent:  # an unseen corner: to the evader
            return heading_to_action(e - me)
        if self.mode == "corner" and mine >= 0:
            only = np.zeros((1, len(mc.vertices)), dtype=bool)
            only[0, mine] = True
            loc = solve_local(mc, me[None], e, v_p=v_p, v_e=v_e, exact=True, mask=only)
            if len(loc.point) and np.isfinite(loc.time[0]):
                return heading_to_action(loc.heading[0])
        mask = np.ones((1, len(mc.vertices)), dtype=bool)
        if a.lead.get(evader) != self.agent:
            taken = [c for p, c in a.corner.items() if p != self.agent and a.evader[p] == evader and c >= 0]
            mask[0, taken] = False
        h, _ = field_headings(mc, me[None], e, v_p=v_p, v_e=v_e, weighting="time",
                              evader_weight=self.evader_weight, mask=mask)
        return heading_to_action(h[0])
