"""Size and load time of a tournament's report.html in headless Chromium, beside a trivial page.

    python scripts/bench_report.py                           # the default tournament's runs/tournament
    python scripts/bench_report.py --run-dir DIR --loads 7 --screenshot docs/figures/report_screenshot.png

Prints, for the page: its file size, the bytes the browser loads to open it (the page and
every file it requests until the load event and a short settle: the embedded heatmaps are
in the page, the GIFs load lazily), and the whole report's size on disk (the page, its GIFs
and rows pages); and its load time in the same fresh headless Chromium as the peer, a
trivial page (one heading, one paragraph), loaded alternately `--loads` times each: the
Performance API's navigation timing (domContentLoaded and load event end, ms from the
navigation start) and the wall time of Playwright's ``goto(..., wait_until="load")``. The
goals (issue #15): the default tournament's page under 20 MB, opened in under 2 s.
With ``--rebuild`` it also times ``write_report`` on the folder (the GIFs already drawn are
reused) and once more with the GIFs drawn afresh.

It also times drawing one GIF frame (the longest episode of the run, replayed): the report's
palette drawing (`vistrack.baselines.figures.episode_gif`) against its peer, the env's own
``rgb_array`` frame (pygame, 640 px) downscaled to the same width and quantised to a palette
with PIL, at the same steps of the same episode.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import tyro

from vistrack.baselines.reports import browser

TRIVIAL = "<!DOCTYPE html><html><head><meta charset='utf-8'><title>t</title></head><body><h1>t</h1><p>x</p></body></html>"


@dataclass
class Args:
    run_dir: str = "runs/tournament"
    """a tournament folder with its report (make tournament)"""
    loads: int = 5
    """loads of each page (alternating), the median is printed"""
    screenshot: str | None = None
    """write a screenshot of the page's top here, and of its first matchup opened beside it (NAME_matchup.png)"""
    rebuild: bool = False
    """also time write_report on the folder (GIFs reused, then drawn afresh)"""


def _timing(page, url: str) -> dict[str, float]:
    t0 = time.perf_counter()
    page.goto(url, wait_until="load")
    wall = (time.perf_counter() - t0) * 1000
    nav = page.evaluate("JSON.parse(JSON.stringify(performance.getEntriesByType('navigation')[0]))")
    return {"dcl": nav["domContentLoadedEventEnd"], "load": nav["loadEventEnd"], "wall": wall}


def _loaded_bytes(ctx, url: str) -> tuple[int, int]:
    """(bytes of the files a fresh page requests until load + 1 s, how many files)."""
    from urllib.parse import unquote, urlparse

    page = ctx.new_page()
    urls: list[str] = []
    page.on("request", lambda r: urls.append(r.url))
    page.goto(url, wait_until="load")
    page.wait_for_timeout(1000)
    page.close()
    files = {Path(unquote(urlparse(u).path)) for u in urls if u.startswith("file:")}
    return sum(f.stat().st_size for f in files if f.is_file()), len(files)


def _screenshot(ctx, url: str, path: str) -> None:
    """Two views as a user sees them: the top of the page (run, leaderboards) into `path`, and the
    matchups after a click on "Matchups" and on the first matchup (its GIFs loaded) into PATH_matchup.png."""
    page = ctx.new_page()
    page.set_viewport_size({"width": 1280, "height": 1400})
    page.goto(url, wait_until="load")
    page.screenshot(path=path)
    page.locator("nav.toc a[href='#matchups']").click()
    group = page.locator("#matchup-table > tbody").first
    group.locator(":scope > tr.main").click()
    for gif in group.locator("img[src$='.gif']").all():
        page.wait_for_function("img => img.complete && img.naturalWidth > 0", arg=gif.element_handle())
    page.screenshot(path=str(Path(path).with_name(Path(path).stem + "_matchup.png")))
    page.close()


def _gif_frames(run_dir: Path, frames: int = 40) -> tuple[float, float, int, str]:
    """(ms per frame of the report's drawing, ms per frame of the env-render peer, frames, episode)."""
    from PIL import Image

    from vistrack.baselines.figures import episode_gif
    from vistrack.baselines.reports import tournament_gifs
    from vistrack.baselines.reports.tournament_run import load_run
    from vistrack.baselines.tournament.runner import map_env_kwargs
    from vistrack.envs.maps import view_box
    from vistrack.envs.tracking import TrackingEnv
    from vistrack.policies.play import build_lineup

    run = load_run(run_dir)
    row = max(run.rows, key=lambda r: (int(r["steps"]), r["map"], r["pursuer"], r["evader"], int(r["seed"])))
    kw = map_env_kwargs(run.config, next(m for m in run.config.maps if m.label == row["map"]))
    lineup = {"pursuer_0": row["pursuer"], "evader_0": row["evader"]}
    rep = episode_gif.replay(row, kw, lineup)
    ks = episode_gif.frame_steps(len(rep.positions) - 1, frames)
    width = int(tournament_gifs.STYLE["width"])
    canvas = episode_gif._Canvas(kw["map"], view_box(kw["map"]), width, rep.n_pursuers, tournament_gifs.caption(row))
    t0 = time.perf_counter()
    for k in ks:
        canvas.frame(rep, k)
    ours = (time.perf_counter() - t0) * 1000 / len(ks)
    env = TrackingEnv(**kw, render_mode="rgb_array")  # the peer: the same episode, the env's frames
    policies = build_lineup(lineup, env.possible_agents)
    seed = int(row["seed"])
    for p in policies.values():
        p.reset(seed=seed)
    obs, _ = env.reset(seed=seed, options={a: tuple(v) for a, v in row["start"].items()})
    peer, wanted = 0.0, set(ks)
    for k in range(max(ks) + 1):
        if k in wanted:
            t0 = time.perf_counter()
            img = Image.fromarray(env.render())
            img.resize((width, round(img.height * width / img.width)), Image.LANCZOS).quantize(256)
            peer += time.perf_counter() - t0
        if not env.agents:
            break
        state = env.world_state()
        obs, *_ = env.step({a: policies[a].act(obs[a], state) for a in env.agents})
    env.close()
    what = f"{row['map']} {row['pursuer']} vs {row['evader']} seed {row['seed']} ({row['steps']} steps)"
    return ours, peer * 1000 / len(ks), len(ks), what


def main(args: Args) -> int:
    run_dir = Path(args.run_dir)
    page_path = run_dir / "report.html"
    if not page_path.is_file():
        print(f"{page_path} does not exist: run `make tournament` (or vistrack report {run_dir})", file=sys.stderr)
        return 2
    why = browser.unavailable()
    if why:
        print(f"no browser: {why}", file=sys.stderr)
        return 2
    if args.rebuild:
        import shutil

        from vistrack.baselines.reports.tournament_report import write_report

        t0 = time.perf_counter()
        write_report(run_dir)
        warm = time.perf_counter() - t0
        shutil.rmtree(run_dir / "gifs")
        t0 = time.perf_counter()
        rep = write_report(run_dir)
        print(f"write_report: {warm:.1f} s with the GIFs reused, {time.perf_counter() - t0:.1f} s drawing "
              f"{len(rep.gifs)} GIFs afresh")
    html = page_path.stat().st_size
    total = sum(p.stat().st_size for p in [page_path, *(run_dir / "gifs").rglob("*.gif"),
                                           *(run_dir / "rows").glob("*.html")])
    with tempfile.TemporaryDirectory() as tmp, browser.session() as ctx:
        trivial = Path(tmp) / "trivial.html"
        trivial.write_text(TRIVIAL)
        urls = {"report.html": page_path.resolve().as_uri(), "trivial page": trivial.as_uri()}
        loaded, n_files = _loaded_bytes(ctx, urls["report.html"])
        times: dict[str, list[dict[str, float]]] = {k: [] for k in urls}
        page = ctx.new_page()
        for u in urls.values():  # one warm-up load of each (the OS file cache, Chromium's first paint)
            _timing(page, u)
        for _ in range(args.loads):
            for k, u in urls.items():
                times[k].append(_timing(page, u))
        page.close()
        if args.screenshot:
            _screenshot(ctx, urls["report.html"], args.screenshot)
    print(f"report.html: {html / 1e6:.2f} MB; loaded at open: {loaded / 1e6:.2f} MB in {n_files} file(s); "
          f"with its GIFs and rows pages: {total / 1e6:.2f} MB on disk (goal: under 20 MB)")
    for k, ts in times.items():
        med = {m: statistics.median(t[m] for t in ts) for m in ("dcl", "load", "wall")}
        print(f"{k:>13}: load event {med['load']:7.1f} ms, DOMContentLoaded {med['dcl']:7.1f} ms, "
              f"goto wall {med['wall']:7.1f} ms (median of {len(ts)} loads)")
    page_ms = statistics.median(t["load"] for t in times["report.html"])
    peer_ms = statistics.median(t["load"] for t in times["trivial page"])
    print(f"report.html opens in {page_ms / 1000:.2f} s (goal: under 2 s), {page_ms / max(peer_ms, 1e-9):.1f}x the "
          "trivial page in the same browser")
    ours, peer, n, what = _gif_frames(run_dir)
    print(f"GIF frame: {ours:.1f} ms (palette drawing at the GIF's size) vs {peer:.1f} ms (peer: the env's "
          f"rgb_array frame downscaled and quantised), {peer / max(ours, 1e-9):.1f}x; {n} frames of {what}")
    if args.screenshot:
        print(f"screenshot: {args.screenshot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(tyro.cli(Args)))
