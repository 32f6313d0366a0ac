"""scripts/probe_inputs.py: hostile inputs through the real `vistrack` command, and docs/errors.md.

The suite runs the probes marked quick (one of each kind: an unplayable map, a map file that is
not a map, a corner map by geometry, a damaged model, --out a file, a bad --hyper, concurrent
runs into one folder, a duplicated row, a misspelt config key, an unreachable Ray cluster), each
as a subprocess: exit status, no traceback, exactly one error line. `python scripts/probe_inputs.py`
runs them all; docs/errors.md holds that table, and must list every probe.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.baselines.script_helpers import load_script

ROOT = Path(__file__).resolve().parents[2]


probes = load_script("probe_inputs")
QUICK = [p for p in probes.PROBES if p.quick]


@pytest.mark.parametrize("probe", QUICK, ids=[p.name for p in QUICK])
def test_quick_probe(probe):
    outcome = probes.run_probe(probe)
    assert outcome.ok, f"{outcome.why}: {outcome.stderr[-1500:]}"
    if probe.expect == "error":
        assert outcome.code == 2 and outcome.line.startswith("vistrack")
        assert "vistrack-probe-" not in outcome.line  # the files as the user named them


def test_docs_errors_lists_every_probe_and_no_failure():
    text = (ROOT / "docs" / "errors.md").read_text(encoding="utf-8")
    rows = {line.split(" | ")[0].removeprefix("| ").replace("\\|", "|") for line in text.splitlines()
            if line.startswith("| ") and not line.startswith("| probe |")}
    assert {p.name for p in probes.PROBES} <= rows
    assert "FAIL (" not in text
