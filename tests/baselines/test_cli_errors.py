"""The CLI's error contract: bad input is one line and exit 2, a bug keeps its traceback."""

from __future__ import annotations

import pytest

from vistrack.baselines.cli import main as cli_main
from vistrack.baselines.cli.main import _one_line
from vistrack.envs.errors import InputError

UNICODE_BOX = """╭─ Value error ──────────────────────────────────────────────────╮
│ Error parsing --x: invalid literal for int() with base 10: 'q' │
│ ────────────────────────────────────────────────────────────── │
│ Argument helptext:                                             │
│     --x INT                                                    │
╰────────────────────────────────────────────────────────────────╯
"""
ASCII_BOX = """ Unrecognized options
 ----------------------------------
  Unrecognized options: --nonsense
  ----------------------------------
  For full helptext, run -c --help
"""


def test_tyro_boxes_become_their_message():
    assert _one_line(UNICODE_BOX) == "Error parsing --x: invalid literal for int() with base 10: 'q'"
    assert _one_line(ASCII_BOX) == "Unrecognized options: --nonsense"


def test_input_error_is_one_line_and_a_bug_keeps_its_traceback(monkeypatch, capsys):
    from vistrack.baselines.cli import policies_command

    def refuse(args):
        raise InputError("file 'x.json' is\nbroken")

    monkeypatch.setattr(policies_command, "run", refuse)
    assert cli_main(["policies"]) == 2
    assert capsys.readouterr().err == "vistrack policies: error: file 'x.json' is broken\n"

    def bug(args):
        raise ValueError("operands could not be broadcast together")  # numpy's, say: not the user's fault

    monkeypatch.setattr(policies_command, "run", bug)
    with pytest.raises(ValueError, match="broadcast"):
        cli_main(["policies"])


def test_unknown_hyper_key_leaves_nothing_behind(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    argv = ["train", "--role", "evader", "--against", "greedy", "--steps", "16", "--eval-every", "0",
            "--final-eval-episodes", "1", "--n-envs", "1", "--max-cycles", "5", "--out", str(out), "--no-progress"]
    assert cli_main([*argv, "--hyper", "nonsense=1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("vistrack train: error: --hyper: PPO takes no argument 'nonsense'; valid: batch_size,")
    assert not out.exists()
    assert cli_main([*argv, "--hyper", "n_steps=0"]) == 2  # a value SB3 refuses: still before run.json
    assert "--hyper: PPO refuses the hyperparameters {'n_steps': 0}" in capsys.readouterr().err
    assert not (out / "run.json").exists()
    assert cli_main(argv) == 0  # the same folder takes a fresh run
    assert (out / "run.json").is_file()


@pytest.mark.parametrize("kind", ["missing", "empty"])
def test_resume_without_a_run_is_an_error_not_a_fresh_start(tmp_path, capsys, kind):
    """--resume where no run is (a mistyped --out) would retrain from step 0: refused, one line."""
    out = tmp_path / "run"
    if kind == "empty":
        out.mkdir()
    argv = ["train", "--role", "evader", "--against", "greedy", "--steps", "16", "--eval-every", "0",
            "--final-eval-episodes", "1", "--n-envs", "1", "--max-cycles", "5", "--out", str(out), "--no-progress"]
    assert cli_main([*argv, "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    says = "does not exist" if kind == "missing" else "is empty"
    assert err == (f"vistrack train: error: --resume: {str(out)!r} {says}, so there is no run to resume; "
                   "check --out, or drop --resume to start a fresh run there")
    assert (not out.exists()) if kind == "missing" else not any(out.iterdir())  # nothing was started
