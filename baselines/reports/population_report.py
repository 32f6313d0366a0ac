"""The report of a `vistrack population` run: ``report.json``, ``report.md`` and ``worst_case.png``.

Built from the run folder alone (``population.json`` and ``matchups.jsonl``), so it can be
rebuilt from a finished, resumed or still running run (`write_population_report`). Tracking
times are means over the held-out paired starts with 95% Student-t intervals; escape rates with
95% Wilson intervals.

The verdict of the goal: the final learned pursuer's worst case over the final pool (scripted
evaders and every best response) against each analytic pursuer's worst case over the same pool
and starts: "better, intervals separated" when the learned interval lies above the analytic one,
"worse, intervals separated" below it, "intervals overlap" (with which mean is higher) otherwise.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from vistrack.baselines.sb3.population_config import PopulationConfig, eval_seeds
from vistrack.baselines.sb3.population_eval import MatchupStore, display_name, stats_of
from vistrack.envs.errors import InputError, read_json


def verdict(mine: Mapping[str, Any], other: Mapping[str, Any]) -> str:
    """How interval `mine` compares with `other` (tracking times: higher is better for a pursuer)."""
    if mine["tracking_time_ci"][0] > other["tracking_time_ci"][1]:
        return "better, intervals separated"
    if mine["tracking_time_ci"][1] < other["tracking_time_ci"][0]:
        return "worse, intervals separated"
    higher = mine["tracking_time"] > other["tracking_time"]
    return f"intervals overlap (mean {'higher' if higher else 'lower or equal'})"


def _fmt(row: Mapping[str, Any]) -> str:
    lo, hi = row["tracking_time_ci"]
    return f"{row['tracking_time']:.2f} [{lo:.2f}, {hi:.2f}]"


def _esc(row: Mapping[str, Any]) -> str:
    lo, hi = row["escape_rate_ci"]
    return f"{100 * row['escape_rate']:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}]"


def build(out: Path) -> dict[str, Any]:
    """The report's content (what ``report.json`` holds)."""
    state = read_json(out / "population.json", "population state file")
    if not isinstance(state, dict) or not state.get("generations"):
        raise InputError(f"{str(out)!r}: no finished generation yet (population.json)")
    config = PopulationConfig.from_dict(state["config"])
    gens = sorted(state["generations"], key=lambda s: int(s["generation"]))
    store = MatchupStore(out, eval_seeds(config))
    last = gens[-1]
    final = last["pursuer_worst_case"]
    goal = {p: {"analytic_worst_case": row, "verdict": verdict(final, row)}
            for p, row in last["analytic_worst_case"].items()}
    sides = [read_json(out / f"gen-{g['generation']}" / "generation.json", "generation sidecar") for g in gens]
    return {"config": config.to_dict(), "map": config.map, "episodes": config.episodes,
            "eval_seeds": [eval_seeds(config)[0], config.episodes], "generations": gens,
            "final_pursuer": last["pursuer"], "final_worst_case": final, "goal": goal,
            "models": [m for s in sides for m in s["models"]],
            "peak_rss_mb": [s["peak_rss_mb"] for s in sides],
            "matchups": [stats_of(r).to_dict() for r in store.rows.values()]}


def markdown(rep: Mapping[str, Any]) -> str:
    """``report.md``: per generation, the goal's verdict, the models and the full matchup matrix."""
    c = rep["config"]
    lines = [f"# Population run on `{rep['map']}`", "",
             f"{len(rep['generations'])} generation(s), {c.get('pursuer_minutes') or c['minutes_per_model']:g} min "
             f"of training per pursuer and {c['minutes_per_model']:g} per evader (wall time, 2 shared cores), "
             f"{c['responders']} best-response evader(s) per generation, generation 0's pool "
             f"{', '.join(f'`{p}`' for p in c['pool'])}; {rep['episodes']} held-out paired starts per matchup "
             f"(seeds {rep['eval_seeds'][0]:,} to {rep['eval_seeds'][0] + rep['episodes'] - 1:,}, never a training "
             "seed). Mean tracking time in s [95% t interval]; escapes [95% Wilson interval].", "",
             *([f"Every learned pursuer is a residual policy on `{c['pursuer_residual']}`: it plays that "
                f"pursuer's action plus a learned correction of at most {c.get('pursuer_residual_scale', 0.5):g} "
                "per axis (`vistrack.baselines.sb3.residual`).", ""] if c.get("pursuer_residual") else []),
             *([f"From generation {c['join_from']} on the pool also holds "
                f"{', '.join(f'`{display_name(e)}`' for e in c['join'])} (`--join`: evaders trained elsewhere); "
                "the budgets are those of the last resume (each model's own seconds are in the models' table).",
                ""] if c.get("join") else []),
             "| gen | pursuer | pool | worst case (by) | escapes there | best response vs it | "
             + " | ".join(f"`{p}` worst case" for p in c["analytic"]) + " |",
             "|---|---|---:|---|---|---|" + "---|" * len(c["analytic"])]
    for g in rep["generations"]:
        w = g["pursuer_worst_case"]
        br = "; ".join(f"{_fmt(r)} ({_esc(r)})" for r in g["responders_vs_pursuer"])
        an = " | ".join(f"{_fmt(g['analytic_worst_case'][p])} ({g['analytic_worst_case'][p]['evader']})"
                        for p in c["analytic"])
        lines.append(f"| {g['generation']} | `{g['pursuer']}` | {len(g['evader_pool'])} | {_fmt(w)} (`{w['evader']}`) "
                     f"| {_esc(w)} | {br} | {an} |")
    lines += ["", f"**Goal** (final pursuer `{rep['final_pursuer']}`, worst case {_fmt(rep['final_worst_case'])} "
              f"over {len(rep['generations'][-1]['evader_pool'])} evaders):", ""]
    for p, v in rep["goal"].items():
        lines.append(f"- against `{p}` (worst case {_fmt(v['analytic_worst_case'])}, by "
                     f"`{v['analytic_worst_case']['evader']}`): {v['verdict']}")
    lines += ["", "Evaders' best case (over the analytic and learned pursuers, final generation):", "",
              "| evader | best case (against) | escapes there |", "|---|---|---|"]
    for e, r in rep["generations"][-1]["evaders_best_case"].items():
        lines.append(f"| `{e}` | {_fmt(r)} (`{r['pursuer']}`) | {_esc(r)} |")
    lines += ["", "Models (budget per model and the steps it reached):", "",
              "| model | role | warm start | steps | seconds | envs |", "|---|---|---|---:|---:|---:|"]
    for m in rep["models"]:
        lines.append(f"| `{m['name']}` | {m['role']} | {m['warm_start'] or '-'} | {m['steps']:,} | "
                     f"{m['train_seconds']:.0f} | {m['n_envs']} |")
    lines += ["", f"Peak RSS after each generation (MB): {', '.join(str(x) for x in rep['peak_rss_mb'])}.", "",
              "![worst case per generation](worst_case.png)", "", _matrix(rep)]
    return "\n".join(lines) + "\n"


def _matrix(rep: Mapping[str, Any]) -> str:
    rows: dict[str, dict[str, Any]] = {}
    for m in rep["matchups"]:
        rows.setdefault(m["pursuer"], {})[m["evader"]] = m
    evaders = list(dict.fromkeys(m["evader"] for m in rep["matchups"]))
    lines = ["Every matchup played (mean tracking time, s):", "",
             "| pursuer \\ evader | " + " | ".join(f"`{e}`" for e in evaders) + " |",
             "|---|" + "---:|" * len(evaders)]
    for p, by in rows.items():
        cells = [f"{by[e]['tracking_time']:.1f}" if e in by else "" for e in evaders]
        lines.append(f"| `{p}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_population_report(out: str | Path) -> dict[str, Any]:
    """Write ``report.json``, ``report.md`` and ``worst_case.png`` into the run folder `out`."""
    from vistrack.baselines.figures.population_plots import worst_case_figure

    out = Path(out)
    rep = build(out)
    (out / "report.json").write_text(json.dumps(rep, indent=2) + "\n")
    (out / "report.md").write_text(markdown(rep))
    worst_case_figure(rep["generations"], out / "worst_case.png",
                      f"{rep['map']}: worst case over the evader pool per generation\n"
                      f"({rep['episodes']} held-out paired starts, {rep['config'].get('pursuer_minutes') or rep['config']['minutes_per_model']:g} / "
                      f"{rep['config']['minutes_per_model']:g} min per pursuer / evader)")
    return rep
