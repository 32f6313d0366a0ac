"""Import a third-party client library: skipped without the `clients` extra, required in CI."""

from __future__ import annotations

import importlib
import os
from types import ModuleType

import pytest


def client(name: str) -> ModuleType:
    """`import name`; outside CI a missing library skips the module (``pip install -e '.[clients]'``).

    In CI (``CI`` set, as `.ci/run` runs) a missing library is an error, so that these tests can
    never be skipped silently there.
    """
    if os.environ.get("CI"):
        return importlib.import_module(name)
    return pytest.importorskip(name, reason="needs the 'clients' extra: pip install -e '.[clients]'")
