"""scripts/probe_inputs.py: hostile inputs through the real `vistrack` command, and docs/errors.md.

The suite runs the probes marked quick (one of each kind: an unplayable map, a map file that is
not a map, a corner map by geometry, a damaged model, --out a file, a bad --hyper, concurrent
runs into one folder, a duplicated row, a misspelt config key, an unreachable Ray cluster), each
as a subprocess: exit status, no traceback, exactly one error line. `python scripts/probe_inputs.py`
runs them all; docs/errors.md holds that table, and must list every probe.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def load_probes():
    spec = importlib.util.spec_from_file_location("probe_inputs", ROOT / "scripts" / "probe_inputs.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses resolve the module's annotations through it
    spec.loader.exec_module(module)
    return module


probes = load_probes()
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
