"""Bad input leaves nothing behind: every subcommand that writes into ``--out`` refuses an
unknown map, an unknown policy or an impossible parameter with exit status 2 before it creates
the folder (or the file's folder)."""

from __future__ import annotations

import pytest

from vistrack.baselines.cli import main as cli_main

CASES = {
    "train, unknown map": ["train", "--role", "evader", "--against", "greedy", "--map", "nosuch", "--steps", "16"],
    "train, unknown opponent": ["train", "--role", "evader", "--against", "nosuch", "--map", "pillars", "--steps", "16"],
    "exploit, unknown map": ["exploit", "--pursuer", "greedy", "--map", "nosuch"],
    "exploit, unknown pursuer": ["exploit", "--pursuer", "nosuch", "--map", "pillars"],
    "population, unknown map": ["population", "--map", "nosuch"],
    "fields, unknown map": ["fields", "--map-name", "nosuch"],
    "partition, impossible wedge": ["partition", "--wedge-deg", "500"],
}


@pytest.mark.parametrize("argv", CASES.values(), ids=CASES.keys())
def test_bad_input_creates_no_output_folder(tmp_path, capsys, argv):
    if argv[0] in ("train", "exploit", "population"):
        pytest.importorskip("stable_baselines3")
    out = tmp_path / "out"
    assert cli_main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"vistrack {argv[0]}: error:") and "\n" not in err
    assert not out.exists(), f"{argv[0]} created {out} before refusing its input"


@pytest.mark.parametrize("bad", ["--map", "--pursuer"])
def test_render_refuses_before_writing(tmp_path, capsys, bad):
    args = {"--map": "pillars", "--pursuer": "corner", "--evader": "tangent"}
    args[bad] = "nosuch"
    out = tmp_path / "clips" / "ep.gif"
    assert cli_main(["render", *[x for kv in args.items() for x in kv], "--out", str(out)]) == 2
    assert "error:" in capsys.readouterr().err
    assert not out.parent.exists()


def test_tournament_with_an_unknown_policy_creates_nothing(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text('[lineup]\npursuers = ["nosuch"]\nevaders = ["tangent"]\n')
    out = tmp_path / "out"
    assert cli_main(["tournament", str(cfg), "--out", str(out)]) == 2
    assert "nosuch" in capsys.readouterr().err
    assert not out.exists()
