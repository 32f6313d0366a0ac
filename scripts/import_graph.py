"""Print vistrack's import graph between its packages (grimp, the graph import-linter checks).

    python scripts/import_graph.py            # Mermaid flowchart (docs/architecture.md embeds it)
    python scripts/import_graph.py --dot      # Graphviz DOT

Nodes are the sub-packages and the top modules of the three layers; an edge A --> B means some
module of A imports some module of B (lazy imports inside functions included).
"""

from __future__ import annotations

import sys
from collections import defaultdict

import grimp

ROOTS = ("vistrack.envs", "vistrack.policies", "vistrack.baselines")


def node(module: str) -> str:
    """A module collapsed to its layer, or to its sub-package in baselines and for the two
    sub-packages of the lower layers (vistrack.baselines.sb3.train -> baselines.sb3)."""
    parts = module.split(".")[1:]
    if parts[0] == "baselines" or (len(parts) > 1 and parts[1] in ("maps", "corner")):
        return ".".join(parts[:2])
    return parts[0]


def edges() -> dict[str, set[str]]:
    graph = grimp.build_graph(*ROOTS)
    out: dict[str, set[str]] = defaultdict(set)
    for module in graph.modules:
        for imported in graph.find_modules_directly_imported_by(module):
            if imported.startswith("vistrack.") and node(imported) != node(module):
                out[node(module)].add(node(imported))
    return out


def main() -> None:
    es = edges()
    dot = "--dot" in sys.argv[1:]
    print("digraph vistrack {" if dot else "flowchart TD")
    for src in sorted(es):
        for dst in sorted(es[src]):
            print(f'  "{src}" -> "{dst}";' if dot else f"  {src.replace('.', '_')}[{src}] --> {dst.replace('.', '_')}[{dst}]")
    if dot:
        print("}")


if __name__ == "__main__":
    main()
