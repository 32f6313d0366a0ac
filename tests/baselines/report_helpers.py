"""Helpers of the report tests: a tiny tournament folder and a minimal HTML tree (stdlib parser)."""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path

TINY = {
    "episodes": 3, "dt": 0.1, "max_cycles": 50, "workers": 1, "gifs": 1,
    "policies": {"pursuers": ["corner", "greedy"], "evaders": ["random", "tangent"]},
    "maps": [{"name": "corner", "wedge_deg": 90, "starts": "finite"}, {"name": "office"}],
}
TOTAL = 2 * 2 * 2 * 3  # maps x pursuers x evaders x episodes


def tiny_run(out: Path):
    """Play TINY into `out` and write its report; returns the config."""
    from vistrack.baselines.reports.tournament_report import write_report
    from vistrack.baselines.tournament import tournament_config as tconfig
    from vistrack.baselines.tournament.runner import run_tournament

    cfg = tconfig.from_dict(TINY)
    run_tournament(cfg, out, progress=False)
    write_report(out, config=cfg, workers=1)
    return cfg


def copy_results(src: Path, dst: Path, lines: list[str] | None = None) -> Path:
    """A new run folder with src's config.json, report settings and the given results lines (default: all)."""
    dst.mkdir(parents=True, exist_ok=True)
    for name in ("config.json", "report_settings.json"):
        shutil.copy(src / name, dst / name)
    text = (src / "results.jsonl").read_text()
    body = text if lines is None else "".join(line + "\n" for line in lines)
    (dst / "results.jsonl").write_text(body)
    return dst


VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "track", "wbr"}


@dataclass
class Node:
    tag: str
    attrs: dict[str, str]
    children: list[Node] = field(default_factory=list)
    text: str = ""

    def iter(self, tag: str | None = None):
        if tag is None or self.tag == tag:
            yield self
        for c in self.children:
            yield from c.iter(tag)

    def find_id(self, id_: str) -> Node | None:
        return next((n for n in self.iter() if n.attrs.get("id") == id_), None)

    def all_text(self) -> str:
        return self.text + "".join(c.all_text() for c in self.children)


class _Builder(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.root = Node("#root", {})
        self.stack = [self.root]

    def handle_starttag(self, tag, attrs):
        node = Node(tag, {k: v or "" for k, v in attrs})
        self.stack[-1].children.append(node)
        if tag not in VOID:
            self.stack.append(node)

    def handle_endtag(self, tag):
        for i in range(len(self.stack) - 1, 0, -1):
            if self.stack[i].tag == tag:
                del self.stack[i:]
                return

    def handle_data(self, data):
        self.stack[-1].children.append(Node("#text", {}, text=data))


def parse(html: str) -> Node:
    b = _Builder()
    b.feed(html)
    b.close()
    return b.root
