"""The learned-policy report: docs/learned_report.md and its figures (`scripts/make_learned_report.py`).

Two parts, both from seeded starts shared by every line-up (paired comparisons):

1. The stress test with learned evaders (`vistrack.baselines.evaluation.stress`): the analytic corner
   pursuer against each evader on the corner map from starts with finite T*. Reports
   violations (escapes before T* - 2 dt; expected 0), escapes before T*, and the distribution
   of escape time / T* (1 is the best any evader can do), learned vs the tangent-escape script.
2. Learned evaders and pursuers against the analytic, field and scripted policies on the
   multi-obstacle map: escape rate (Wilson 95% interval) and mean tracking time (t interval)
   per pursuer x evader, so that "who exploits whom, by how much" is read off one matrix.

Part 2 runs as a tournament config (`cross_play_config`: resumable, hashed, on the
tournament's workers); part 1's stress runs share a process pool of the same start method.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vistrack.baselines.evaluation.stats import wilson
from vistrack.envs.maps import CORNER_WEDGE_DEG
from vistrack.envs.params import GameParams

if TYPE_CHECKING:
    from vistrack.baselines.tournament.tournament_config import TournamentConfig


@dataclass(frozen=True)
class ReportConfig:
    """What the report plays (defaults: the README's numbers)."""

    stress_evaders: tuple[str, ...] = ("ppo-evader-corner", "tangent", "adversary", "to-corner", "random")
    stress_episodes: int = 300
    wedge_deg: float = CORNER_WEDGE_DEG
    speed_ratio: float = GameParams().speed_ratio
    map: str = "pillars"
    pursuers: tuple[str, ...] = ("greedy", "field-distance", "field-time", "max-min-escape", "keep-distance",
                                 "ppo-pursuer-population")
    evaders: tuple[str, ...] = ("ppo-evader-greedy", "ppo-evader-field-distance", "ppo-evader-field-time",
                                "tangent", "to-corner", "waypoints", "random")
    episodes: int = 60
    seed: int = 0
    workers: int = 2
    other_corners: tuple[tuple[float, float], ...] = ((60.0, 0.8), (120.0, 0.8), (90.0, 0.6), (90.0, 1.0))
    other_evaders: tuple[str, ...] = ("ppo-evader-corner", "tangent")
    other_episodes: int = 200


def is_learned(name: str, role: str) -> bool:
    """A model path, or a registered policy of kind "learned"."""
    from vistrack.policies.registry import entries

    return name.endswith(".zip") or any(e.name == name and e.kind == "learned" for e in entries(role))


# ------------------------------------------------------------------ part 1: stress


def stress_one(evader: str, cfg: ReportConfig, wedge_deg: float | None = None, speed_ratio: float | None = None,
               episodes: int | None = None) -> dict[str, Any]:
    """One stress run: the summary and the per-episode escape time / T* (inf: no escape).

    The corner and the episode count default to the report's main setting.
    """
    from vistrack.baselines.evaluation.stress import StressConfig, summarise

    sc = StressConfig(wedge_deg=cfg.wedge_deg if wedge_deg is None else wedge_deg,
                      speed_ratio=cfg.speed_ratio if speed_ratio is None else speed_ratio, evader=evader,
                      episodes=cfg.stress_episodes if episodes is None else episodes, seed=cfg.seed)
    summary = summarise(sc)
    ratios = summary.ratios
    return {"evader": evader, "wedge_deg": sc.wedge_deg, "speed_ratio": sc.ratio,
            "summary": summary.to_dict(), "ratios": ratios}


def ratio_stats(ratios: Sequence[float]) -> dict[str, Any]:
    """Escape rate (Wilson CI) and quantiles of escape time / T* over finite-T* starts."""
    r = np.asarray([x for x in ratios if not math.isnan(x)], dtype=float)
    escaped = r[np.isfinite(r)]
    q = {f"q{int(p)}": (float(np.quantile(escaped, p / 100)) if len(escaped) else None) for p in (10, 50, 90)}
    return {"n": int(len(r)), "escapes": int(len(escaped)), "escape_ci": wilson(len(escaped), len(r)),
            "min": float(escaped.min()) if len(escaped) else None,
            "within_10pct": float(np.mean(r <= 1.10)) if len(r) else None, **q}


# ------------------------------------------------------------------ part 2: matrix


def cross_play_config(cfg: ReportConfig) -> TournamentConfig:
    """Part 2 as a tournament config: every pursuer x evader on `cfg.map`, `cfg.episodes` seeds
    from 3,000,000 + `cfg.seed` (disjoint from training and evaluation seeds), no GIFs."""
    from vistrack.baselines.tournament import tournament_config as tconfig

    return tconfig.from_dict({"seed": cfg.seed + 3_000_000, "episodes": cfg.episodes, "workers": cfg.workers,
                              "gifs": 0, "policies": {"pursuers": list(cfg.pursuers), "evaders": list(cfg.evaders)},
                              "maps": [cfg.map]}, source="learned-policy report")


def cell(pursuer: str, evader: str, rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """One pursuer x evader cell from its tournament rows."""
    from vistrack.baselines.evaluation.scoring import score_results

    mine = sorted((r for r in rows if r["pursuer"] == pursuer and r["evader"] == evader), key=lambda r: r["seed"])
    s = score_results(pursuer, (r["winner"] for r in mine), (float(r["tracking_time"]) for r in mine), role="evader")
    return {"pursuer": pursuer, "evader": evader, "episodes": s.episodes, "escapes": s.wins,
            "escape_rate": s.win_rate, "escape_ci": s.win_rate_ci, "tracking_time": s.tracking_time,
            "tracking_time_ci": s.tracking_time_ci}


def run_report(cfg: ReportConfig, results: str | Path = "runs/learned_report", *,
               progress: bool = False) -> dict[str, Any]:
    """Play everything; returns {"stress": [...], "other_corners": [...], "matrix": [...], "config": cfg}.

    The cross-play is a tournament (`cross_play_config`) run in `results`: resumable, its
    results file tied to the config hash. The stress runs share a process pool of the
    tournament's start method.
    """
    from vistrack.baselines.tournament.runner import run_tournament
    from vistrack.baselines.tournament.store import RESULTS, read_rows
    from vistrack.baselines.tournament.workers import pool_context

    tcfg = cross_play_config(cfg)
    run_tournament(tcfg, results, progress=progress)
    rows = [r for r in read_rows(Path(results) / RESULTS) if r.get("config_hash") == tcfg.hash]
    matrix = [cell(p, e, rows) for p in cfg.pursuers for e in cfg.evaders]
    with ProcessPoolExecutor(cfg.workers, mp_context=pool_context()) as pool:
        stress_jobs = [pool.submit(stress_one, e, cfg) for e in cfg.stress_evaders]
        other_jobs = [pool.submit(stress_one, e, cfg, w, a, cfg.other_episodes)
                      for w, a in cfg.other_corners for e in cfg.other_evaders]
        stress = [j.result() for j in stress_jobs]
        others = [j.result() for j in other_jobs]
    return {"stress": stress, "other_corners": others, "matrix": matrix, "config": cfg}


# ------------------------------------------------------------------ figures and markdown


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.1f}"


def _ci(ci: Sequence[float], scale: float = 100.0, fmt: str = ".1f") -> str:
    return f"[{scale * ci[0]:{fmt}}, {scale * ci[1]:{fmt}}]"


def _num(x: float | None, fmt: str = ".3f") -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:{fmt}}"


def _recipe(meta: Mapping[str, Any]) -> str:
    """A model's recipe in a few words, from its sidecar: network, worlds, warm start, extra features."""
    arch = (meta.get("hyper") or {}).get("policy_kwargs", {}).get("net_arch", "?")
    parts = [f"{arch}", f"{meta.get('n_envs', '?')} {'worlds' if meta.get('vec') == 'BatchVecEnv' else 'envs'}"]
    warm = meta.get("warm_start") or {}
    if warm.get("teacher"):
        parts.append(f"BC of `{warm['teacher']}`")
    if meta.get("obs_sightline"):
        parts.append("sight-line features")
    return ", ".join(parts)


def markdown(report: Mapping[str, Any], figures: Mapping[str, str], models: Sequence[Mapping[str, Any]]) -> str:
    """The report page (numbers and sentences computed from `report`)."""
    cfg: ReportConfig = report["config"]
    lines = ["# Learned evaders and pursuers: stress test and cross-play", "",
             "Generated by `.venv/bin/python scripts/make_learned_report.py` (numbers below come from that run; "
             "rerun it after retraining). Shipped models (`vistrack policies` lists them as kind "
             "\"learned\"; `scripts/train_shipped.py` retrains them):", "",
             "| model | algo | trained against | map | recipe | steps (env steps) | train time | own eval: wins |",
             "|---|---|---|---|---|---:|---:|---:|"]
    for m in models:
        ev = m.get("eval") or {}
        lines.append(f"| `{m['name']}` | {m['algo'].upper()} | {', '.join(m['opponents'])} | {m['map']} | "
                     f"{_recipe(m)} | {m['steps']} ({m.get('env_steps', m['steps'])}) | "
                     f"{m.get('train_seconds', 0):.0f} s | {_pct(ev.get('win_rate'))}% of {ev.get('episodes')} |")
    lines += ["", "Recipe (from each sidecar; `vistrack train` and the evader recipe of docs/learning.md): an "
              "MLP behind a fixed observation rescaling (relative positions in units of L/5), a decision every "
              "4 env steps (0.2 s) held in between; \"BC of X\": a warm start by behaviour cloning of X before "
              "PPO (its decisions are not in the steps). Evaders get potential-based shaping for bringing the "
              "sight line to an obstacle corner (it leaves the optimal policies of the env's zero-sum reward "
              "unchanged); the pursuer is paid for closing in (3 per m, the potential kept after LOS breaks) "
              "and also sees the unit vector toward the evader (see `vistrack.baselines.sb3.shipped`). Every number "
              "below is measured with the env's own rules through `play()`.", "",
              "## 1. Stress test: the analytic corner pursuer against learned and scripted evaders", "",
              f"Corner map, wedge {cfg.wedge_deg:g} deg, v_e/v_p = {cfg.speed_ratio:g}, {cfg.stress_episodes} "
              "seeded starts with finite T* (the same starts for every evader; `vistrack stress` "
              "definitions: a violation is an escape before T* - 2 dt, \"early\" an escape before T*). "
              "Ratio = escape time / T*: 1 is the best any evader can do; no escape counts as inf.", "",
              "| evader | violations | early | escapes [95% CI] | min ratio | ratio q10 / median / q90 "
              "(escapes) | ratio <= 1.1 |",
              "|---|---:|---:|---:|---:|---:|---:|"]
    for run in report["stress"]:
        s, st = run["summary"], ratio_stats(run["ratios"])
        lines.append(f"| `{run['evader']}` | {s['violations']} | {s['early']} | {st['escapes']}/{st['n']} "
                     f"{_ci(st['escape_ci'])}% | {_num(st['min'])} | {_num(st['q10'])} / {_num(st['q50'])} / "
                     f"{_num(st['q90'])} | {_pct(st['within_10pct'])}% |")
    total_viol = sum(r["summary"]["violations"] for r in report["stress"])
    lines += ["", f"Guarantee violations over all evaders: **{total_viol}**"
              + (" (the pursuer's guarantee held against every evader, learned ones included)." if total_viol == 0
                 else ": each is a bug in the solver, the pursuer or the env (see the violation seeds in the "
                      "stress output)."), "", f"![escape time / T*]({figures['ratio']})", ""]
    by = {r["evader"]: ratio_stats(r["ratios"]) for r in report["stress"]}
    learned = [e for e in by if is_learned(e, "evader")]
    if "tangent" in by:
        t = by["tangent"]
        for e in learned:
            le = by[e]
            lines.append(f"`{e}` escapes from {le['escapes']} of {le['n']} starts (tangent escape: {t['escapes']}); "
                         f"its median ratio is {_num(le['q50'])} vs {_num(t['q50'])} for the tangent script, and "
                         f"{_pct(le['within_10pct'])}% of its starts end within 10% of T* "
                         f"({_pct(t['within_10pct'])}% for tangent)"
                         + (f"; the adversary escapes from {by['adversary']['escapes']}, median ratio "
                            f"{_num(by['adversary']['q50'])}." if "adversary" in by else "."))
        lines.append("")
    if report.get("other_corners"):
        lines += ["Other corners and speed ratios (the learned evader was trained at the main setting only; "
                  f"{cfg.other_episodes} finite-T* starts each):", "",
                  "| wedge | v_e/v_p | evader | violations | early | escapes | min ratio | median ratio (escapes) |",
                  "|---:|---:|---|---:|---:|---:|---:|---:|"]
        for run in report["other_corners"]:
            s, st = run["summary"], ratio_stats(run["ratios"])
            lines.append(f"| {run['wedge_deg']:g} | {run['speed_ratio']:g} | `{run['evader']}` | {s['violations']} | "
                         f"{s['early']} | {st['escapes']}/{st['n']} | {_num(st['min'])} | {_num(st['q50'])} |")
        more = sum(r["summary"]["violations"] for r in report["other_corners"])
        lines += ["", f"Violations at the other settings: **{more}**.", ""]
    lines += [f"## 2. Cross-play on `{cfg.map}`: who exploits whom", "",
              f"{cfg.episodes} paired seeded starts per cell (the env's own random starts, identical for every "
              "cell). Escape rate = fraction of episodes in which the evader broke line of sight before the "
              "step limit (Wilson 95% interval); tracking time in s (t interval; the episode is 30 s).", "",
              f"![escape rates]({figures['matrix']})", "",
              "| pursuer \\ evader | " + " | ".join(f"`{e}`" for e in cfg.evaders) + " |",
              "|---|" + "---:|" * len(cfg.evaders)]
    cells = {(c["pursuer"], c["evader"]): c for c in report["matrix"]}
    for p in cfg.pursuers:
        row = []
        for e in cfg.evaders:
            c = cells[(p, e)]
            row.append(f"{_pct(c['escape_rate'])}% {_ci(c['escape_ci'], fmt='.0f')}<br>"
                       f"{c['tracking_time']:.1f} s {_ci(c['tracking_time_ci'], 1.0)}")
        lines.append(f"| `{p}` | " + " | ".join(row) + " |")
    lines += ["", *cross_play_sentences(cells, cfg), ""]
    return "\n".join(lines) + "\n"


def cross_play_sentences(cells: Mapping[tuple[str, str], Mapping[str, Any]], cfg: ReportConfig) -> list[str]:
    """Findings read off the matrix: each learned evader's best and worst pursuer, the best scripted."""
    out = []
    scripted = [e for e in cfg.evaders if not is_learned(e, "evader")]
    for e in (e for e in cfg.evaders if is_learned(e, "evader")):
        rates = {p: cells[(p, e)]["escape_rate"] for p in cfg.pursuers}
        hi, lo = max(rates, key=lambda p: rates[p]), min(rates, key=lambda p: rates[p])
        best_s = max(scripted, key=lambda s: cells[(hi, s)]["escape_rate"]) if scripted else None
        text = (f"- `{e}` escapes most against `{hi}` ({_pct(rates[hi])}%) and least against `{lo}` "
                f"({_pct(rates[lo])}%)")
        if best_s is not None:
            text += f"; the best scripted evader against `{hi}` is `{best_s}` ({_pct(cells[(hi, best_s)]['escape_rate'])}%)"
        out.append(text + ".")
    for p in (p for p in cfg.pursuers if is_learned(p, "pursuer")):
        worst = max(cfg.evaders, key=lambda e: cells[(p, e)]["escape_rate"])
        out.append(f"- `{p}`'s worst case is `{worst}` ({_pct(cells[(p, worst)]['escape_rate'])}% escapes).")
    worst_case = {p: max(cells[(p, e)]["escape_rate"] for e in cfg.evaders) for p in cfg.pursuers}
    best = min(worst_case, key=lambda p: worst_case[p])
    out.append(f"- Ranked by their worst case over these evaders, the best pursuer is `{best}` "
               f"({_pct(worst_case[best])}% escapes at worst).")
    return out


def write(report: Mapping[str, Any], out_dir: str | Path) -> Path:
    """Write docs/learned_report.md and its two figures under `out_dir` (the docs folder)."""
    from vistrack.baselines.figures.learned_plots import matrix_figure, ratio_figure
    from vistrack.baselines.sb3.shipped import shipped_models

    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    figures = {"ratio": "figures/learned_escape_ratio.png", "matrix": "figures/learned_cross_play.png"}
    ratio_figure(report["stress"], out / figures["ratio"], report["config"])
    matrix_figure(report["matrix"], report["config"], out / figures["matrix"])
    page = out / "learned_report.md"
    page.write_text(markdown(report, figures, [m for _, m in shipped_models()]))
    return page
