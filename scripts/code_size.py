"""List the modules over ~400 lines and the functions over ~60 lines of the library and scripts.

    python scripts/code_size.py              # envs policies baselines scripts
    python scripts/code_size.py baselines    # one folder

The rule (docs/architecture.md): small modules named for what they do; a longer function is
listed, with its reason, in the README of its folder. Exit status 0 either way: this reports.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

MODULE_LINES, FUNCTION_LINES = 400, 60


def report(roots: list[str]) -> list[str]:
    out = []
    for root in roots:
        for f in sorted(Path(root).rglob("*.py")):
            src = f.read_text(encoding="utf-8")
            n = src.count("\n")
            if n > MODULE_LINES:
                out.append(f"module   {f}: {n} lines")
            for node in ast.walk(ast.parse(src)):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    length = (node.end_lineno or node.lineno) - node.lineno + 1
                    if length > FUNCTION_LINES:
                        out.append(f"function {f}:{node.lineno} {node.name}: {length} lines")
    return out


if __name__ == "__main__":
    lines = report(sys.argv[1:] or ["envs", "policies", "baselines", "scripts"])
    print("\n".join(lines) if lines else f"no module over {MODULE_LINES} lines, no function over {FUNCTION_LINES}")
