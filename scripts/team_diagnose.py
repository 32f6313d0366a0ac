"""Where do team pursuers lose their evaders? A diagnosis of team matchups on the batch.

For one setting (MAP:NxM), one pursuer line-up and one evader, plays `--episodes` seeded
episodes as one `BatchTrackingEnv` (seeds 0..N-1, the starts of `scripts/team_goals.py`) and
records, for every escape: when it happened, how far apart the pursuers were (at the start and at
the escape), the escape corner (the convex corner the evader saw the step before that is nearest
to where it escaped), whether some pursuer had a local corner game there the step before ("game")
or none saw it ("unseen"), and whether the coordinated assignment (`team_assign.batch_assign`,
computed the step before whatever the line-up plays) had a pursuer on it. Prints the summary.

    python scripts/team_diagnose.py --setting pillars:2x1 --pursuers team-field-time field-time --evader team-split
"""

from __future__ import annotations

import argparse
import os

import numpy as np


def diagnose(map_name: str, n: int, m: int, pursuer: str, evader: str, episodes: int, max_cycles: int) -> dict:
    """Per-escape records of one matchup (see the module docstring)."""
    from vistrack.envs import BatchTrackingEnv
    from vistrack.policies import make_batch
    from vistrack.policies.batch.team_assign import batch_assign, pair_times
    from vistrack.policies.map_corners import MapCorners, vertices_visible

    env = BatchTrackingEnv(episodes, autoreset=False, map=map_name, n_pursuers=n, n_evaders=m, max_cycles=max_cycles)
    seeds = list(range(episodes))
    obs, _ = env.reset(seed=seeds)
    pols = {a: make_batch(pursuer if a.startswith("pursuer") else evader, a) for a in env.possible_agents}
    for p in pols.values():
        p.reset(seed=seeds)
    mc = MapCorners.of(env.map)
    state = env.world_state()
    pur, evs = state.pursuers, state.evaders
    start_sep = _separation(state.positions[:, pur])
    seps = []
    rec: dict[str, list] = {k: [] for k in ("t", "sep", "sep0", "kind", "assigned", "cover0")}
    cover0 = _start_cover(state, mc)
    step = 0
    while not env.done.all():
        live = np.flatnonzero(~env.done)
        a = batch_assign(state, live)
        corner_of = np.full((episodes, n), -1)
        corner_of[live] = a.corner
        times = np.zeros((episodes, n, m, len(mc.vertices)))
        times[live] = pair_times(state, live, mc)[0]
        e_sees = vertices_visible(state.positions[:, evs].reshape(-1, 2), mc).reshape(episodes, m, -1)
        before = state
        obs, *_ = env.step({a_: p.act(obs[a_], before) for a_, p in pols.items()})
        step += 1
        state = env.world_state()
        seps.append(_separation(state.positions[:, pur])[~env.done])
        new = state.escaped & ~before.escaped
        for w, j in zip(*np.nonzero(new), strict=True):
            pos = state.positions[w, evs[j]]
            seen = np.flatnonzero(e_sees[w, j])
            if len(seen):
                c = int(seen[np.argmin(np.hypot(*(mc.vertices[seen] - pos).T))])
                kind = "game" if (times[w, :, j, c] > 0).any() else "unseen"
                assigned = bool((corner_of[w] == c).any())
            else:
                kind, assigned = "none in sight", False
            rec["t"].append(step * env.config.dt)
            rec["sep"].append(float(_separation(state.positions[w:w + 1, pur])[0]))
            rec["sep0"].append(float(start_sep[w]))
            rec["kind"].append(kind)
            rec["assigned"].append(assigned)
            rec["cover0"].append(float(cover0[w, j]))
    rec["sep_all"] = np.concatenate(seps).tolist() if seps else []
    rec["escaped"] = int(state.escaped.sum())
    rec["episodes"] = episodes
    return rec


def _separation(p: np.ndarray) -> np.ndarray:
    """(B,) the smallest distance between two pursuers of each world (inf with one pursuer)."""
    n = p.shape[1]
    if n < 2:
        return np.full(len(p), np.inf)
    d = [np.hypot(*(p[:, i] - p[:, k]).T) for i in range(n) for k in range(i + 1, n)]
    return np.min(d, axis=0)


def _start_cover(state, mc) -> np.ndarray:
    """(B, m) the team's worst cover at the start: min over the corners the evader sees of the best
    pursuer's tracking time there (0 where no pursuer has a local game)."""
    from vistrack.policies.batch.team_assign import pair_times
    from vistrack.policies.map_corners import vertices_visible

    rows = np.arange(state.num_envs)
    times, _ = pair_times(state, rows, mc)
    cover = times.max(axis=1)                                     # (B, m, M)
    seen = vertices_visible(state.positions[:, state.evaders].reshape(-1, 2), mc).reshape(cover.shape)
    return np.where(seen, cover, np.inf).min(axis=2)


def summary(label: str, r: dict) -> str:
    t = np.array(r["t"])
    kind = np.array(r["kind"])
    assigned = np.array(r["assigned"], dtype=bool)
    cover0 = np.array(r["cover0"])
    lines = [f"{label}: {r['escaped']} escapes in {r['episodes']} episodes; "
             f"pursuer separation median {np.median(r['sep_all']):.2f} m over the play"
             + (f", at the escapes {np.median(r['sep']):.2f} m (start {np.median(r['sep0']):.2f} m)" if len(t) else "")]
    if not len(t):
        return lines[0]
    for lo, hi in ((0, 3), (3, 10), (10, np.inf)):
        sel = (t >= lo) & (t < hi)
        if not sel.any():
            continue
        ks = {k: int((kind[sel] == k).sum()) for k in ("game", "unseen", "none in sight")}
        lines.append(f"  escapes in [{lo}, {hi}) s: {int(sel.sum())}; corner {ks}; assigned to a pursuer "
                     f"{int(assigned[sel].sum())}; start cover < 1 s: {int((cover0[sel] < 1).sum())}, "
                     f"median start cover {np.median(cover0[sel]):.2f} s")
    return "\n".join(lines)


def main() -> None:
    from vistrack.baselines.layouts import setting_arg

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--setting", type=setting_arg, default="pillars:2x1")
    ap.add_argument("--pursuers", nargs="+", default=["team-field-time", "field-time"])
    ap.add_argument("--evader", nargs="+", default=["team-split"])
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--max-cycles", type=int, default=600)
    args = ap.parse_args()
    import vistrack.baselines  # noqa: F401  (learned policies)

    map_name, nm = args.setting.split(":")
    n, m = (int(x) for x in nm.split("x"))
    print(f"load average {os.getloadavg()[0]:.1f}")
    for ev in args.evader:
        for p in args.pursuers:
            r = diagnose(map_name, n, m, p, ev, args.episodes, args.max_cycles)
            print(summary(f"{args.setting} {p} x{n} vs {ev}", r), flush=True)


if __name__ == "__main__":
    main()
