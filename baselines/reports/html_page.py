"""One self-contained HTML page from plain data: sections, tables, figures (the report pages' builder).

A report describes its page as data and `render` turns it into HTML with the jinja2 templates
beside this module (``templates/page.html.j2``; CSS and JavaScript inlined from
``templates/page.css`` and ``templates/page.js``). The page needs no network and no server: it
opens from the file system, images are embedded (`Image.embed`) or referenced by a path
relative to the page, and the script (plain JavaScript, ~100 lines) does three things:

* sortable tables: a click on a column header sorts the rows by the cells' `Cell.sort`
  keys (numbers numerically, missing values last), a second click reverses;
* facet filters: a `Facet` (e.g. "map") shows one checkbox per value; every element tagged
  with a value of that facet (`Row.facets`, `Section.facets`, `Column.facets`) is hidden
  while its value is unchecked;
* expandable rows: a `Row` with `details` opens them below itself on a click (images in
  them load only then), and a link to an id inside opens it.

Everything shown is escaped; text may mark code with backticks (`` `name` `` -> <code>).
Output is deterministic: the same data gives the same bytes (no time stamps, no random ids).

Example::

    page = Page("Exploitability", sections=[Section("Best responses", "best", [
        Table("br", [Column("policy"), Column("gap (s)", numeric=True)],
              [Row([Cell("greedy", code=True), Cell("4.2", sort=4.2, interval=Interval(4.2, 3.1, 5.3, 30))])]),
        Image(Image.embed("curve.png"), "learning curve"),
    ])])
    write(page, "report.html")
"""

from __future__ import annotations

import base64
import mimetypes
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from types import EllipsisType
from typing import Any, ClassVar, Literal

from vistrack.envs.atomic import atomic_write_text

TEMPLATES = Path(__file__).with_name("templates")
Facets = Mapping[str, str]
"""Facet name -> this element's value (e.g. {"map": "pillars"})."""


@dataclass(frozen=True)
class Interval:
    """A value with its interval, drawn as an error bar over [0, scale]."""

    value: float
    low: float
    high: float
    scale: float
    label: str = ""  # the bar's accessible text (default: "value [low, high]")


@dataclass(frozen=True)
class Cell:
    """One table cell.

    Attributes:
        text: what is shown.
        sort: the sort key: a number or a string; ``...`` (the default) sorts by the text; None
            (or NaN) is a missing value, which sorts last.
        interval: an error bar drawn after the text.
        href: makes the text a link.
        note: a second, smaller line (e.g. the opponent of a worst case).
        title: tooltip.
        code: show the text in monospace (names of policies, maps, files).
        cls: extra CSS classes ("muted", "warn", "good").
    """

    text: str = ""
    sort: float | str | EllipsisType | None = ...
    interval: Interval | None = None
    href: str | None = None
    note: str = ""
    title: str = ""
    code: bool = False
    cls: str = ""

    @property
    def sort_key(self) -> str:
        key = self.text if self.sort is ... else self.sort
        if key is None or (isinstance(key, float) and key != key):
            return ""
        return repr(key) if isinstance(key, float) else str(key)


@dataclass(frozen=True)
class Column:
    """A table column: a header, whether it sorts numerically, and its facets (hidden with them)."""

    label: str
    numeric: bool = False
    sortable: bool = True
    title: str = ""
    facets: Facets = field(default_factory=dict)


@dataclass(frozen=True)
class Block:
    """Base of everything a section holds; `kind` names its template macro."""

    kind: ClassVar[str] = ""


@dataclass(frozen=True)
class Row:
    """A table row; with `details`, a click opens them in a full-width row below it."""

    cells: Sequence[Cell]
    facets: Facets = field(default_factory=dict)
    details: Sequence[Block] = ()
    id: str = ""


@dataclass(frozen=True)
class Table(Block):
    """A sortable table; `caption` above it, `note` below."""

    kind: ClassVar[str] = "table"
    id: str
    columns: Sequence[Column]
    rows: Sequence[Row]
    caption: str = ""
    note: str = ""


@dataclass(frozen=True)
class Paragraph(Block):
    kind: ClassVar[str] = "paragraph"
    text: str


@dataclass(frozen=True)
class Notice(Block):
    """A highlighted line (e.g. "12 episodes are missing")."""

    kind: ClassVar[str] = "notice"
    text: str
    level: Literal["info", "warning"] = "info"


@dataclass(frozen=True)
class Link:
    text: str
    href: str


@dataclass(frozen=True)
class Definitions(Block):
    """Term -> description pairs (a description may be a `Link` or a list of `Link`s)."""

    kind: ClassVar[str] = "definitions"
    items: Sequence[tuple[str, str | Link | Sequence[Link]]]


@dataclass(frozen=True)
class Code(Block):
    """Preformatted text, collapsed under `summary` when one is given."""

    kind: ClassVar[str] = "code"
    text: str
    summary: str = ""


@dataclass(frozen=True)
class Image(Block):
    """An image (PNG, GIF, ...): `src` is a data: URI (`Image.embed`) or a path relative to the page.

    `lazy` images load when they come into view (and, inside closed details, only once opened).
    """

    kind: ClassVar[str] = "image"
    src: str
    alt: str
    caption: str = ""
    width: int | None = None  # px (with `height`: the page lays out before the image loads)
    height: int | None = None
    lazy: bool = False
    href: str | None = None

    @staticmethod
    def embed(path: str | os.PathLike[str]) -> str:
        """A data: URI of a file (its type from the file name)."""
        mime = mimetypes.guess_type(str(path))[0] or "application/octet-stream"
        return f"data:{mime};base64,{base64.b64encode(Path(path).read_bytes()).decode('ascii')}"


@dataclass(frozen=True)
class Gallery(Block):
    """Images side by side."""

    kind: ClassVar[str] = "gallery"
    images: Sequence[Image]


@dataclass(frozen=True)
class Columns(Block):
    """Blocks side by side (wrapping on narrow screens)."""

    kind: ClassVar[str] = "columns"
    blocks: Sequence[Block]


@dataclass(frozen=True)
class Dot:
    """One value of a `Dots` plot: its class colours it ("evader", "pursuer", ...)."""

    value: float
    cls: str = ""
    title: str = ""
    href: str | None = None


@dataclass(frozen=True)
class Dots(Block):
    """A distribution: one dot per value over [0, scale] (equal values stacked), with an optional
    interval drawn under it and a legend of the dot classes."""

    kind: ClassVar[str] = "dots"
    dots: Sequence[Dot]
    scale: float
    unit: str = ""
    interval: Interval | None = None
    legend: Sequence[tuple[str, str]] = ()  # (class, label)
    caption: str = ""
    width: int = 420  # px

    def layout(self, bins: int = 60) -> tuple[list[dict[str, Any]], int]:
        """Each dot's x on [0, width] and stack level (dots in one of `bins` x bins stack
        upwards), and the highest level."""
        height: dict[int, int] = {}
        out = []
        for d in sorted(self.dots, key=lambda d: (d.value, d.title)):
            frac = min(max(d.value / self.scale, 0.0), 1.0) if self.scale > 0 else 0.0
            b = min(int(frac * bins), bins - 1)
            level = height.get(b, 0)
            height[b] = level + 1
            out.append({"x": round(frac * self.width, 1), "level": level, "dot": d})
        return out, max(height.values(), default=1) - 1


@dataclass(frozen=True)
class Record:
    """One raw record with an anchor (e.g. a line of a results file)."""

    id: str
    label: str
    text: str
    link: Link | None = None


@dataclass(frozen=True)
class Records(Block):
    """Raw records, each addressable as page#id (e.g. the rows of a results file)."""

    kind: ClassVar[str] = "records"
    items: Sequence[Record]


@dataclass(frozen=True)
class Section(Block):
    """A titled section; the page's table of contents lists the top-level ones."""

    kind: ClassVar[str] = "section"
    title: str
    id: str
    blocks: Sequence[Block] = ()
    facets: Facets = field(default_factory=dict)
    intro: str = ""


@dataclass(frozen=True)
class Facet:
    """A filter: one checkbox per value; elements tagged with an unchecked value are hidden."""

    name: str
    label: str
    values: Sequence[str]


@dataclass(frozen=True)
class Page:
    """A whole page: a title, facet filters, notices on top, sections, a footer line."""

    title: str
    sections: Sequence[Section]
    subtitle: str = ""
    facets: Sequence[Facet] = ()
    notices: Sequence[Notice] = ()
    footer: str = ""
    toc: bool = True


@cache
def _environment() -> Any:
    import jinja2

    env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), autoescape=True,
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                             keep_trailing_newline=True)
    env.filters["inline"] = _inline
    env.filters["text"] = _text
    env.filters["facet_attrs"] = _facet_attrs
    env.globals["px"] = _px
    return env


def _text(value: str) -> Any:
    """`value` escaped for an element's text (``&``, ``<``, ``>``): quotes stay as they are, which
    autoescape would write as ``&#34;`` (5 bytes each; a results row has ~40 of them)."""
    import html

    import markupsafe

    return markupsafe.Markup(html.escape(str(value), quote=False))


def _px(value: float, scale: float, width: float) -> str:
    """`value` on [0, scale] as a coordinate on [0, width] (clamped), for the SVG drawings."""
    frac = min(max(value / scale, 0.0), 1.0) if scale > 0 and value == value else 0.0
    return f"{frac * width:.1f}"


def _inline(text: str) -> Any:
    """Escape text, then mark `code` spans."""
    from markupsafe import Markup, escape

    parts = str(escape(text)).split("`")
    return Markup("".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts)))


def _facet_attrs(facets: Facets) -> Any:
    """` data-f-NAME="VALUE"` attributes of an element (escaped)."""
    from markupsafe import Markup, escape

    return Markup("".join(f' data-f-{escape(k)}="{escape(v)}"' for k, v in sorted(facets.items())))


def render(page: Page, template: str = "page.html.j2") -> str:
    """The page as one HTML document (CSS and script inlined)."""
    env = _environment()
    css = (TEMPLATES / "page.css").read_text(encoding="utf-8")
    js = (TEMPLATES / "page.js").read_text(encoding="utf-8")
    return str(env.get_template(template).render(page=page, css=css, js=js))


def write(page: Page, path: str | os.PathLike[str]) -> Path:
    """Render `page` into `path` (written whole through a temporary file: a reader never sees half a page)."""
    return atomic_write_text(path, render(page))
