"""Where no browser can run, the report's browser test skips and says why; it never passes silently.

Independent of whether this machine has Chromium: the reasons come from `browser.unavailable` under
environments made to lack it, and the browser test module is run in a subprocess with a declared
reason (what .ci/run sets when an installed Chromium does not start) to see it skipped with that reason.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from vistrack.baselines.reports import browser

ROOT = Path(__file__).resolve().parents[2]


def test_a_declared_reason_wins(monkeypatch):
    monkeypatch.setenv("VISTRACK_NO_BROWSER", "chromium does not start")
    assert browser.unavailable() == "VISTRACK_NO_BROWSER: chromium does not start"


def test_a_missing_chromium_is_named(monkeypatch, tmp_path):
    monkeypatch.delenv("VISTRACK_NO_BROWSER", raising=False)
    monkeypatch.setenv("VISTRACK_CHROMIUM", str(tmp_path / "no-such-chromium"))
    why = browser.unavailable()
    assert why is not None and "no-such-chromium" in why and "not an executable file" in why
    monkeypatch.delenv("VISTRACK_CHROMIUM")
    monkeypatch.setenv("PATH", str(tmp_path))  # an empty folder: no chromium on PATH
    assert browser.find_chromium() is None
    why = browser.unavailable()
    assert why is not None and why.startswith(("no Chromium found", "the playwright package"))


def test_the_browser_test_skips_with_its_reason():
    env = {**os.environ, "VISTRACK_NO_BROWSER": "declared by the test"}
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider",
                           "tests/baselines/test_report_browser.py"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "passed" not in out and "5 skipped" in out, out
    assert "no browser: VISTRACK_NO_BROWSER: declared by the test" in out, out
