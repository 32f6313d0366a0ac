"""Raw records (a results row on the rows pages) are escaped for element text: markup cannot
break out, quotes stay as they are (5 bytes each as ``&#34;``), and the browser reads the row back."""

from __future__ import annotations

import html
import json
import re

from vistrack.baselines.reports.html_page import Page, Record, Records, Section, render


def test_a_record_keeps_its_quotes_and_escapes_markup():
    row = json.dumps({"pursuer": "a</code><script>x()</script>", "evader": "b & 'c'", "t": 1.5})
    page = render(Page(title="t", sections=[Section(title="s", id="s", blocks=[Records(items=[
        Record(id="r1", label="line 1", text=row)])])]))
    (code,) = re.findall(r'<li id="r1">.*?<code>(.*?)</code></li>', page, re.S)
    assert "<" not in code and ">" not in code and "&#34;" not in code
    assert code.count('"') == row.count('"')
    assert json.loads(html.unescape(code)) == json.loads(row)  # what the browser shows is the row
