"""Fuzz: random `vistrack` command lines either run (exit 0) or give one error line (exit 2).

Every subcommand gets argument lists drawn from its own flags with hostile values (negative,
zero, non-numbers, huge, unknown names, files that are broken, folders, a file where a folder
belongs) and junk flags, and runs in-process through `vistrack.baselines.cli.main`, the entry
point of the `vistrack` command. Nothing may escape `main` (a traceback), a failure must be
exactly one ``vistrack COMMAND: error: ...`` line, and every run stays small: each command
line starts with the flags that bound the work (a tiny tournament config, few steps, short
episodes, a coarse grid) and an --out inside the test's folder, so a drawn flag can only
change them towards an error or another small run. Each runs in the test's folder, so a drawn
relative path (``--out 0``) is created there, never in the checkout.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vistrack.baselines.cli import main

MODELS = Path(__file__).resolve().parents[2] / "baselines" / "sb3" / "models"


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    base = tmp_path_factory.mktemp("fuzz-cli")
    (base / "ok.json").write_text(json.dumps({"name": "ok", "bounds": [0, 0, 10, 10], "obstacles": [
        [[4, 4], [6, 4], [6, 6], [4, 6]]]}))
    (base / "cover.json").write_text(json.dumps({"name": "c", "bounds": [0, 0, 4, 4],
                                                "obstacles": [[[-1, -1], [5, -1], [5, 5], [-1, 5]]]}))
    (base / "latin1.json").write_bytes('{"name": "caf\u00e9", "obstacles": []}'.encode("latin-1"))
    (base / "bad.zip").write_bytes(b"not a model")
    (base / "bad.json").write_text((MODELS / "ppo-evader-greedy.json").read_text())
    (base / "a_file").write_text("x")
    (base / "a_dir.json").mkdir()
    (base / "tiny.toml").write_text('episodes = 1\nworkers = 1\ngifs = 0\ndt = 0.1\nmax_cycles = 5\n'
                                    '[policies]\npursuers = ["greedy"]\nevaders = ["random"]\n'
                                    f'[[maps]]\nname = "{base / "ok.json"}"\n')
    (base / "broken.toml").write_text("episodes = [\n")
    return base


def files(base: Path) -> st.SearchStrategy[str]:
    names = ["ok.json", "cover.json", "latin1.json", "bad.zip", "a_file", "a_dir.json", "tiny.toml",
             "broken.toml", "none.json", "a_file/below"]
    return st.sampled_from([str(base / n) for n in names])


def values(base: Path) -> st.SearchStrategy[str]:
    return st.one_of(st.sampled_from(["0", "-1", "1", "2", "3", "1e308", "nan", "inf", "x", "", "corner", "pillars",
                                      "greedy", "random", "tangent", "nobody", "ppo", "--", "-"]),
                     st.integers(-5, 5).map(str), st.text(max_size=5), files(base))


FLAGS = {
    "tournament": ["--out", "--workers", "--episodes", "--gifs", "--backend", "--fresh", "--no-progress", "--check"],
    "render": ["--map", "--map-params", "--pursuer", "--evader", "--seed", "--stride", "--fps", "--out", "--v-p",
               "--v-e", "--dt", "--radius", "--max-cycles"],
    "stress": ["--wedge-deg", "--speed-ratio", "--evader", "--episodes", "--seed", "--starts", "--pursuer",
               "--v-p", "--dt", "--radius", "--max-cycles", "--json"],
    "partition": ["--out", "--wedge-deg", "--vp", "--ve", "--evader", "--pursuer", "--extent", "--resolution",
                  "--only"],
    "fields": ["--out", "--map", "--evader", "--pursuer", "--ve", "--arrows", "--only"],
    "policies": ["--role", "--json"],
    "train": ["--role", "--against", "--map", "--algo", "--steps", "--hyper", "--env", "--n-envs", "--starts",
              "--action-repeat", "--out", "--resume"],
}


def bounded(cmd: str, base: Path, n: int) -> list[str]:
    """The flags that keep a run of `cmd` small (drawn flags come after them and may override them)."""
    out = str(base / f"out{n}")
    return {
        "tournament": [str(base / "tiny.toml"), "--out", out, "--no-progress"],
        "render": ["--map", str(base / "ok.json"), "--max-cycles", "5", "--out", f"{out}.gif"],
        "stress": ["--episodes", "1", "--max-cycles", "5", "--no-progress"],
        "partition": ["--out", out, "--only", "strategy", "--resolution", "6", "--extent", "4"],
        "fields": ["--out", out, "--only", "field_distance", "--arrows", "3"],
        "policies": [],
        "train": ["--role", "evader", "--against", "greedy", "--steps", "16", "--eval-every", "0",
                  "--final-eval-episodes", "1", "--n-envs", "1", "--max-cycles", "5", "--out", out, "--no-progress"],
    }[cmd]


@st.composite
def command_lines(draw, base: Path, commands: tuple[str, ...]) -> list[str]:
    cmd = draw(st.sampled_from(commands))
    extra: list[str] = []
    for _ in range(draw(st.integers(0, 3))):
        flag = draw(st.one_of(st.sampled_from(FLAGS[cmd]), st.sampled_from(["--nonsense", "-x", "--help"])))
        extra.append(flag)
        if draw(st.integers(0, 4)):  # mostly with a value, sometimes without
            extra.append(draw(values(base)))
    return [cmd, *bounded(cmd, base, draw(st.integers(0, 10**6))), *extra]


def run(argv: list[str], base: Path) -> None:
    """Run one command line in `base` (a drawn relative path such as ``--out 0`` lands there)."""
    err, out = io.StringIO(), io.StringIO()
    with contextlib.chdir(base), contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = main(argv)  # any exception escaping here is a traceback for the user
    assert isinstance(code, int)
    text = err.getvalue()
    assert "Traceback" not in text
    if code != 0:
        errors = [line for line in text.splitlines() if ": error: " in line]
        assert code == 2 and len(errors) == 1 and errors[0].startswith("vistrack"), (argv, text[-800:])
        assert text.strip().splitlines()[-1] == errors[0], (argv, text[-800:])


FAST = ("tournament", "render", "stress", "partition", "policies")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                 HealthCheck.too_slow])
@given(data=st.data())
def test_command_lines_run_or_give_one_error_line(folder, data):
    run(data.draw(command_lines(folder, FAST)), folder)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                HealthCheck.too_slow])
@given(data=st.data())
def test_heavy_command_lines_run_or_give_one_error_line(folder, data):
    """`train` (torch, a few SB3 steps) and `fields` (the corner-game table): fewer examples."""
    run(data.draw(command_lines(folder, ("train", "fields"))), folder)
