"""Bad input through the real `vistrack` command: every probe gives one clear line or runs.

Each probe builds its files in a fresh temporary folder (the working directory of the
command), runs ``python -m vistrack.baselines.cli ...`` as a subprocess and prints one row:

    probe | exit code | the error line of stderr

A probe expecting an error passes when the exit status is non-zero, stderr holds no
traceback and exactly one ``error:`` line (that line is shown); a probe expecting a run
passes when it exits 0 (and its own check of the output holds). The script fails (exit 1)
if any probe does not pass. ``--markdown`` prints the table as Markdown (docs/errors.md
holds its output); ``--only NAME ...`` runs some probes; ``--quick`` the subset the test
suite runs (tests/baselines/test_probe_inputs.py).

    python scripts/probe_inputs.py --markdown
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "baselines" / "sb3" / "models"
SHIPPED = "ppo-evader-greedy"


# ------------------------------------------------------------ fixtures (written into the probe's folder)

def write(path: Path, text: str | bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")


def map_json(obstacles: list, bounds: list | None = (0, 0, 10, 10), **extra: object) -> str:
    return json.dumps({"name": "probe", "bounds": None if bounds is None else list(bounds),
                       "obstacles": obstacles, **extra})


def square(x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


MAPS: dict[str, str | bytes] = {
    "cover.json": map_json([square(-1, -1, 11, 11)]),
    "spawn_in_obstacle.json": map_json([square(4, 4, 6, 6)], spawn={"evader": [4.5, 4.5, 5.5, 5.5]}),
    "spawn_hidden.json": map_json([square(4.5, -1, 5.5, 11)],
                                  spawn={"pursuer": [0.5, 0.5, 4, 9.5], "evader": [6, 0.5, 9.5, 9.5]}),
    "tiny_bounds.json": map_json([], bounds=(0, 0, 0.15, 0.15)),
    "params_str.json": map_json([square(4, 4, 6, 6)], params="x"),
    "nested.json": '{"name": "deep", "obstacles": ' + "[" * 100_000 + "]" * 100_000 + "}",
    "latin1.json": map_json([square(4, 4, 6, 6)]).replace('"probe"', '"caf\u00e9"').encode("latin-1"),
    "no_obstacle_wedge.json": map_json([], bounds=(-10, -10, 10, 10), params={"wedge_angle": 1.5708}),
    "ok.json": map_json([square(4, 4, 6, 6)]),
    "huge.json": map_json([[[1, 1], [1e300, 1], [1, 2]]], bounds=(0, 0, 1e301, 1e301)),
}


def tournament_toml(map_name: str = "ok.json", pursuers: Sequence[str] = ("greedy",),
                    evaders: Sequence[str] = ("random",), episodes: int = 1, max_cycles: int = 20,
                    starts: str | None = None) -> str:
    lines = [f"episodes = {episodes}", "workers = 1", "gifs = 0", "dt = 0.1", f"max_cycles = {max_cycles}",
             "[policies]", f"pursuers = {json.dumps(list(pursuers))}", f"evaders = {json.dumps(list(evaders))}",
             "[[maps]]", f"name = {json.dumps(map_name)}"]
    if starts:
        lines.append(f"starts = {json.dumps(starts)}")
    return "\n".join(lines) + "\n"


def setup_files(files: dict[str, str | bytes]) -> Callable[[Path], None]:
    def setup(tmp: Path) -> None:
        for name, text in files.items():
            write(tmp / name, text)
    return setup


def setup_models(tmp: Path) -> None:
    """bad.zip (not a zip), cut.zip (a shipped model cut in half), each with a valid sidecar."""
    sidecar = (MODELS / f"{SHIPPED}.json").read_text(encoding="utf-8")
    data = (MODELS / f"{SHIPPED}.zip").read_bytes()
    for name, blob in (("bad", b"this is not a saved model\n"), ("cut", data[: len(data) // 2])):
        write(tmp / f"{name}.zip", blob)
        write(tmp / f"{name}.json", sidecar)
    (tmp / "dir.zip").mkdir()
    write(tmp / "dir.json", sidecar)


def setup_all(tmp: Path) -> None:
    setup_files(MAPS)(tmp)
    setup_models(tmp)
    write(tmp / "a_file", "x")
    (tmp / "a_dir.json").mkdir()
    (tmp / "a_dir.toml").mkdir()
    for name in MAPS:
        write(tmp / f"t_{Path(name).stem}.toml", tournament_toml(name))
    write(tmp / "t_finite_no_obstacle.toml", tournament_toml("no_obstacle_wedge.json", starts="finite"))
    write(tmp / "t_map_dir.toml", tournament_toml("a_dir.json"))
    write(tmp / "t_bad_model.toml", tournament_toml(pursuers=["greedy"], evaders=["bad.zip"]))
    write(tmp / "t_cut_model.toml", tournament_toml(pursuers=["greedy"], evaders=["cut.zip"]))
    write(tmp / "t_dir_model.toml", tournament_toml(pursuers=["greedy"], evaders=["dir.zip"]))
    write(tmp / "latin1.toml", "episodes = 1\n# caf\u00e9\n".encode("latin-1"))
    write(tmp / "nested.toml", "x = " + "[" * 5_000 + "]" * 5_000 + "\n")
    write(tmp / "t_long.toml", tournament_toml(pursuers=["greedy", "random"], evaders=["random", "waypoints"],
                                               episodes=40, max_cycles=600))
    write(tmp / "t_ok.toml", tournament_toml())
    write(tmp / "misspelt.toml", "episdes = 3\n[[maps]]\nname = \"office\"\n")
    write(tmp / "zero.toml", "episodes = 0\n[[maps]]\nname = \"office\"\n")
    write(tmp / "unknown_map.toml", tournament_toml("nowhere"))
    write(tmp / "unknown_policy.toml", tournament_toml(pursuers=["nobody"]))
    write(tmp / "unknown_param.toml", tournament_toml("office") + "wedge_deg = 90\n")
    write(tmp / "huge_speed.toml", "v_e = 1e308\n" + tournament_toml())


def setup_duplicate_rows(tmp: Path) -> None:
    """A finished tournament whose results.jsonl then got one row twice."""
    setup_all(tmp)
    run_cli(["tournament", "t_ok.toml", "--out", "dup", "--no-progress"], tmp)
    results = tmp / "dup" / "results.jsonl"
    lines = results.read_text(encoding="utf-8").splitlines(keepends=True)
    results.write_text("".join(lines + lines[:1]), encoding="utf-8")


def setup_failed_train(tmp: Path) -> None:
    """A training run refused for an unknown --hyper key, in the folder the probe then trains in."""
    setup_all(tmp)
    run_cli(["train", "--role", "evader", "--against", "greedy", "--steps", "64", "--hyper", "nonsense=1",
             "--out", "run"], tmp)


# ------------------------------------------------------------ checks of successful runs

def rows(tmp: Path, out: str) -> list[dict]:
    path = tmp / out / "results.jsonl"
    return [json.loads(x) for x in path.read_text(encoding="utf-8").splitlines() if x.strip()]


def no_t_star(out: str) -> Callable[[Path], str | None]:
    def check(tmp: Path) -> str | None:
        bad = [r for r in rows(tmp, out) if r.get("t_star") is not None or r.get("ratio") is not None]
        return f"{len(bad)} rows with a T* on a map with no wedge" if bad else None
    return check


# ------------------------------------------------------------ the probes

@dataclass(frozen=True)
class Probe:
    """One command line and what it must give.

    Attributes:
        name: short id (the table's first column).
        argv: the `vistrack` arguments (run in the probe's temporary folder).
        expect: "error" (a non-zero exit with one error line) or "ok" (exit 0).
        setup: writes the probe's files into the folder.
        background: a command started first and kept running while the probe runs (until
            `ready` exists in the folder), then stopped.
        check: for "ok" probes, an extra check of the output (returns a complaint or None).
        env: environment variables set for the command.
        quick: part of the subset the test suite runs.
    """

    name: str
    argv: tuple[str, ...]
    expect: str = "error"
    setup: Callable[[Path], None] = setup_all
    background: tuple[str, ...] = ()
    ready: str = ""
    check: Callable[[Path], str | None] | None = None
    env: tuple[tuple[str, str], ...] = ()
    quick: bool = False


T = ("tournament",)
NP = ("--no-progress",)
PROBES: tuple[Probe, ...] = (
    # unplayable maps, at load time
    Probe("map: obstacle covers the arena", (*T, "t_cover.toml", "--out", "o", *NP), quick=True),
    Probe("map: spawn box inside an obstacle", (*T, "t_spawn_in_obstacle.toml", "--out", "o", *NP)),
    Probe("map: spawn boxes cannot see each other", (*T, "t_spawn_hidden.toml", "--out", "o", *NP), quick=True),
    Probe("map: bounds smaller than an agent", (*T, "t_tiny_bounds.toml", "--out", "o", *NP)),
    Probe("render: obstacle covers the arena", ("render", "--map", "cover.json", "--out", "ep.gif")),
    Probe("render: spawn boxes cannot see each other", ("render", "--map", "spawn_hidden.json", "--out", "ep.gif")),
    Probe("train: obstacle covers the arena", ("train", "--role", "evader", "--against", "greedy", "--map",
                                                "cover.json", "--steps", "64", "--out", "run", *NP)),
    # finite numbers beyond the arithmetic's domain (vistrack.envs.params.MAX_MAGNITUDE)
    Probe("map: coordinates of 1e300 m", (*T, "t_huge.toml", "--out", "o", *NP), quick=True),
    Probe("render: map with coordinates of 1e300 m", ("render", "--map", "huge.json", "--out", "ep.gif")),
    Probe("partition: --extent 1e308", ("partition", "--out", "figs", "--only", "strategy", "--resolution", "6",
                                        "--extent", "1e308"), quick=True),
    Probe("fields: --evader outside the map", ("fields", "--out", "figs", "--only", "field_distance",
                                               "--evader", "-100", "5")),
    Probe("stress: --speed-ratio 1e308", ("stress", "--speed-ratio", "1e308", "--episodes", "2")),
    Probe("config: v_e = 1e308", (*T, "huge_speed.toml", "--out", "o", *NP)),
    # map files that are not maps
    Probe('map: "params": "x"', (*T, "t_params_str.toml", "--out", "o", *NP)),
    Probe("map: deeply nested JSON", (*T, "t_nested.toml", "--out", "o", *NP), quick=True),
    Probe("map: not UTF-8", (*T, "t_latin1.toml", "--out", "o", *NP)),
    Probe("map: a directory named .json", (*T, "t_map_dir.toml", "--out", "o", *NP)),
    Probe("render: map a directory", ("render", "--map", "a_dir.json", "--out", "ep.gif")),
    Probe("render: deeply nested map", ("render", "--map", "nested.json", "--out", "ep.gif")),
    # corner maps follow from the geometry
    Probe("map: no obstacle but params.wedge_angle (runs, no T*)", (*T, "t_no_obstacle_wedge.toml", "--out", "o", *NP),
          expect="ok", check=no_t_star("o"), quick=True),
    Probe("map: no obstacle, starts=finite", (*T, "t_finite_no_obstacle.toml", "--out", "o", *NP)),
    # tournament configs that are not configs
    Probe("config: not UTF-8", (*T, "latin1.toml", "--out", "o", *NP)),
    Probe("config: deeply nested TOML", (*T, "nested.toml", "--out", "o", *NP)),
    Probe("config: a directory", (*T, "a_dir.toml", "--out", "o", *NP)),
    Probe("config: missing file", (*T, "none.toml", "--out", "o", *NP)),
    Probe("config: a misspelt key", (*T, "misspelt.toml", "--out", "o", *NP), quick=True),
    Probe("config: episodes = 0", (*T, "zero.toml", "--out", "o", *NP)),
    Probe("config: unknown map", (*T, "unknown_map.toml", "--out", "o", *NP)),
    Probe("config: unknown policy", (*T, "unknown_policy.toml", "--out", "o", *NP)),
    Probe("config: a parameter the map does not take", (*T, "unknown_param.toml", "--out", "o", *NP)),
    # models
    Probe("model: not a saved model (valid sidecar)", (*T, "t_bad_model.toml", "--out", "o", *NP), quick=True),
    Probe("model: truncated (valid sidecar)", (*T, "t_cut_model.toml", "--out", "o", *NP)),
    Probe("model: a directory named .zip", (*T, "t_dir_model.toml", "--out", "o", *NP)),
    Probe("render: model not a saved model", ("render", "--evader", "bad.zip", "--out", "ep.gif")),
    Probe("train: opponent a truncated model", ("train", "--role", "pursuer", "--against", "cut.zip", "--steps",
                                                 "64", "--out", "run", *NP)),
    # output folders
    Probe("tournament: --out is a file", (*T, "t_ok.toml", "--out", "a_file", *NP), quick=True),
    Probe("tournament: --out below a file", (*T, "t_ok.toml", "--out", "a_file/sub", *NP)),
    Probe("train: --out is a file", ("train", "--role", "evader", "--against", "greedy", "--steps", "64",
                                     "--out", "a_file", *NP)),
    Probe("render: --out below a file", ("render", "--out", "a_file/ep.gif")),
    Probe("partition: --out below a file", ("partition", "--out", "a_file/figs", "--only", "strategy",
                                            "--resolution", "8")),
    Probe("fields: --out below a file", ("fields", "--out", "a_file/figs", "--only", "field_distance",
                                         "--arrows", "3")),
    # training options
    Probe("train: unknown --hyper key", ("train", "--role", "evader", "--against", "greedy", "--steps", "64",
                                         "--hyper", "nonsense=1", "--out", "run", *NP), quick=True),
    Probe("train: unknown --hyper key, then a good run in the same folder",
          ("train", "--role", "evader", "--against", "greedy", "--steps", "64", "--eval-every", "0",
           "--final-eval-episodes", "2", "--n-envs", "1", "--out", "run", *NP), expect="ok",
          setup=setup_failed_train),
    # results that are never duplicated
    Probe("tournament: a second run into the same --out", (*T, "t_long.toml", "--out", "busy", *NP), quick=True,
          background=(*T, "t_long.toml", "--out", "busy", "--no-batch", *NP), ready="busy/results.jsonl"),
    Probe("tournament: --fresh while another run writes", (*T, "t_long.toml", "--out", "busy", "--fresh", *NP),
          background=(*T, "t_long.toml", "--out", "busy", "--no-batch", *NP), ready="busy/results.jsonl"),
    Probe("tournament: results.jsonl with a row twice", (*T, "t_ok.toml", "--out", "dup", *NP),
          setup=setup_duplicate_rows, quick=True),
    # the Ray backend
    Probe("tournament --backend ray: RAY_ADDRESS nothing answers on",
          (*T, "t_ok.toml", "--out", "o", "--backend", "ray", *NP), env=(("RAY_ADDRESS", "127.0.0.1:9"),), quick=True),
    # the other commands
    Probe("render: unknown map parameter", ("render", "--map", "office", "--map-params", "bogus=1", "--out", "ep.gif")),
    Probe("train: --steps 0", ("train", "--role", "evader", "--against", "greedy", "--steps", "0", "--out", "run", *NP)),
    Probe("stress: unknown evader", ("stress", "--evader", "nobody", "--episodes", "2")),
    Probe("stress: evader a truncated model", ("stress", "--evader", "cut.zip", "--episodes", "2")),
    Probe("policies: unknown role", ("policies", "--role", "nobody")),
    Probe("unknown command", ("nonsense",)),
)


# ------------------------------------------------------------ running

def run_cli(argv: Sequence[str], cwd: Path, timeout: float = 300,
            env_vars: Sequence[tuple[str, str]] = ()) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "MPLBACKEND": "Agg", "PYTHONPATH": "", **dict(env_vars)}
    return subprocess.run([sys.executable, "-m", "vistrack.baselines.cli", *argv], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout, check=False)


@dataclass
class Outcome:
    probe: Probe
    code: int
    line: str
    ok: bool
    why: str = ""
    stderr: str = field(default="", repr=False)


def error_line(stderr: str) -> tuple[str, int]:
    """The error line of stderr (its first line if there is none) and how many error lines it has."""
    lines = [x for x in stderr.splitlines() if x.strip()]
    errors = [x for x in lines if x.startswith("vistrack") and ": error: " in x]
    return (errors[0] if errors else (lines[0] if lines else "")), len(errors)


def run_probe(probe: Probe) -> Outcome:
    tmp = Path(tempfile.mkdtemp(prefix="vistrack-probe-"))
    bg = None
    try:
        probe.setup(tmp)
        if probe.background:
            env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "MPLBACKEND": "Agg"}
            bg = subprocess.Popen([sys.executable, "-m", "vistrack.baselines.cli", *probe.background], cwd=tmp,
                                  env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            deadline = time.monotonic() + 120
            while not (tmp / probe.ready).exists():
                if bg.poll() is not None or time.monotonic() > deadline:
                    return Outcome(probe, -1, "", False, f"background run did not start: {bg.stderr.read()[-300:]}")
                time.sleep(0.05)
        proc = run_cli(probe.argv, tmp, env_vars=probe.env)
        line, n_errors = error_line(proc.stderr.replace(f"{tmp}{os.sep}", ""))  # paths as the user typed them
        why = ""
        if "Traceback" in proc.stderr:
            why = "traceback"
        elif probe.expect == "error" and proc.returncode == 0:
            why = "exit status 0"
        elif probe.expect == "error" and n_errors != 1:
            why = f"{n_errors} error lines"
        elif probe.expect == "ok" and proc.returncode != 0:
            why = f"exit status {proc.returncode}"
        elif probe.expect == "ok" and probe.check is not None:
            why = probe.check(tmp) or ""
        if bg is not None and bg.poll() is not None and bg.returncode != 0:
            why = why or f"the background run failed: {bg.stderr.read()[-300:]}"
        if probe.expect == "ok":
            out_lines = [x for x in proc.stdout.splitlines() if x.strip()]
            line = "(runs)" + (f" {out_lines[0][:100]}" if out_lines else "")
        return Outcome(probe, proc.returncode, line, not why, why, proc.stderr)
    finally:
        if bg is not None:
            bg.kill()
            bg.wait()
        shutil.rmtree(tmp, ignore_errors=True)


def _code(text: str) -> str:
    """A Markdown code span of `text` (double backticks where it holds a backtick itself)."""
    return f"`` {text} ``" if "`" in text else f"`{text}`"


def table(outcomes: Sequence[Outcome], markdown: bool) -> str:
    head = ("probe", "exit", "stderr (the error line)")
    body = [(o.probe.name, str(o.code), o.line if o.ok else f"FAIL ({o.why}): {o.line}") for o in outcomes]
    if markdown:
        esc = [tuple(c.replace("|", "\\|") for c in r) for r in body]
        return "\n".join(["| " + " | ".join(head) + " |", "|---|---|---|"]
                         + [f"| {a} | {b} | {_code(c)} |" for a, b, c in esc])
    w = max(len(r[0]) for r in body)
    return "\n".join([f"{head[0]:<{w}} | {head[1]:>4} | {head[2]}"]
                     + [f"{a:<{w}} | {b:>4} | {c}" for a, b, c in body])


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", nargs="+", help="probe names (substrings) to run")
    parser.add_argument("--quick", action="store_true", help="the subset the test suite runs")
    parser.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    args = parser.parse_args(argv)
    probes = [p for p in PROBES if (not args.quick or p.quick)
              and (not args.only or any(s in p.name for s in args.only))]
    outcomes = []
    for p in probes:
        outcomes.append(run_probe(p))
        if not outcomes[-1].ok:
            print(f"--- {p.name}: {outcomes[-1].why}\n{outcomes[-1].stderr[-2000:]}", file=sys.stderr)
    print(table(outcomes, args.markdown))
    failed = [o for o in outcomes if not o.ok]
    print(f"\n{len(outcomes) - len(failed)} of {len(outcomes)} probes pass", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
