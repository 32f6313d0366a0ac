"""The TorchRL snippet of docs/clients.md runs as printed (the SuperSuit + SB3 one is the calls of
test_supersuit_sb3.py with a larger budget; every snippet's example runs in scripts/check_clients.py)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.clients.needs import client

DOC = Path(__file__).resolve().parents[2] / "docs" / "clients.md"


def snippet(section: str) -> str:
    """The first ```python block under the '## {section}' heading."""
    text = DOC.read_text()
    body = text.split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    return re.search(r"```python\n(.*?)```", body, re.S).group(1)


@pytest.mark.filterwarnings("ignore:PettingZoo in TorchRL is tested:UserWarning")
def test_torchrl_snippet_runs():
    client("torchrl")
    scope: dict = {}
    exec(compile(snippet("TorchRL"), "docs/clients.md:TorchRL", "exec"), scope)
    assert scope["td"].batch_size == (1000,)
    assert set(scope["env"].group_map) == {"pursuer", "evader"}
