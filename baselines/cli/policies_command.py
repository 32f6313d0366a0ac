"""`vistrack policies`: list every registered policy (built-in and plug-in, e.g. shipped models)."""

from __future__ import annotations

import argparse
import json

HELP = "list the registered pursuer and evader policies"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--role", choices=["pursuer", "evader"], help="only this role")
    parser.add_argument("--json", action="store_true",
                        help="one JSON array of {name, role, kind, description}")


def run(args: argparse.Namespace) -> int:
    from vistrack.policies.registry import entries

    rows = [{"name": e.name, "role": e.role, "kind": e.kind, "description": e.description}
            for e in entries(args.role)]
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
