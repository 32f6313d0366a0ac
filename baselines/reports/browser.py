"""Report pages in a real browser: the system's headless Chromium, driven by Playwright.

Used by the report's browser test and `scripts/bench_report.py`. Playwright (the `test`
extra) drives the Chromium already on the machine (Debian's ``chromium`` package:
``apt-get install chromium``; or the binary named by ``$VISTRACK_CHROMIUM``); it never
downloads a browser (never run ``playwright install``). Chromium runs headless with a
fresh profile and its background networking off, so that a page that loads anything but
its own files shows up as a failed request instead of a silent download.

``$VISTRACK_NO_BROWSER`` (a reason) declares the browser unusable: CI's ``.ci/run`` sets it
when the installed Chromium does not start, so that the browser test skips with that reason.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync")
"""Chromium's command-line flags: headless, no sandbox (root in CI), no network of its own."""


def find_chromium() -> str | None:
    """$VISTRACK_CHROMIUM, else the first of chromium / chromium-browser / google-chrome on PATH."""
    env = os.environ.get("VISTRACK_CHROMIUM")
    if env:
        return env if os.path.isfile(env) and os.access(env, os.X_OK) else None
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def unavailable() -> str | None:
    """Why no browser session can start here (None when one can)."""
    declared = os.environ.get("VISTRACK_NO_BROWSER")
    if declared:
        return f"VISTRACK_NO_BROWSER: {declared}"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright package is not installed (pip install 'vistrack[test]')"
    if os.environ.get("VISTRACK_CHROMIUM") and find_chromium() is None:
        return f"VISTRACK_CHROMIUM={os.environ['VISTRACK_CHROMIUM']!r} is not an executable file"
    if find_chromium() is None:
        return ("no Chromium found (apt-get install chromium, or set VISTRACK_CHROMIUM to the binary; "
                "never `playwright install`)")
    return None


@contextmanager
def session(width: int = 1280, height: int = 900) -> Iterator[Any]:
    """A Playwright browser context of a fresh headless Chromium (closed on exit).

    Raises:
        RuntimeError: when `unavailable()` says why no browser can start.
    """
    why = unavailable()
    if why is not None:
        raise RuntimeError(why)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw, tempfile.TemporaryDirectory(prefix="vistrack-chromium-") as profile:
        ctx = pw.chromium.launch_persistent_context(
            profile, executable_path=find_chromium(), args=list(FLAGS), headless=True,
            viewport={"width": width, "height": height})
        try:
            yield ctx
        finally:
            ctx.close()
