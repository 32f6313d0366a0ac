"""The `vistrack` command: one entry point, one subcommand per ``NAME_command`` module here.

A command module defines `HELP: str`, `add_arguments(parser)` and `run(args) -> int`.
Heavy imports (torch, SB3, matplotlib) happen inside `run`, so `vistrack --help` is fast.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

import vistrack.baselines.cli as cli


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vistrack", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    found = {info.name.removesuffix("_command"): f"{cli.__name__}.{info.name}"
             for info in pkgutil.iter_modules(cli.__path__) if info.name.endswith("_command")}
    for name, module_name in sorted(found.items()):
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except ValueError as exc:  # bad input: one clear line, no traceback
        print(f"vistrack {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
