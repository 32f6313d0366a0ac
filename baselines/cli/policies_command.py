"""`vistrack policies`: list every registered policy (built-in and plug-in, e.g. shipped models)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Literal

HELP = "list the registered pursuer and evader policies"


@dataclass(frozen=True)
class Args:
    """List the registered policies."""

    role: Literal["pursuer", "evader", "all"] = "all"
    """only this role (default: both)"""
    json: bool = False
    """one JSON array of {name, role, kind, description}"""


def run(args: Args) -> int:
    from vistrack.policies.registry import entries

    rows = [{"name": e.name, "role": e.role, "kind": e.kind, "description": e.description}
            for e in entries(None if args.role == "all" else args.role)]
    if args.json:
        print(json.dumps(rows))
        return 0
    width = max((len(r["name"]) for r in rows), default=4)
    for role in ("pursuer", "evader"):
        mine = [r for r in rows if r["role"] == role]
        if not mine:
            continue
        print(f"{role}s:")
        for r in mine:
            print(f"  {r['name']:<{width}}  {r['kind']:<8}  {r['description']}")
    return 0
