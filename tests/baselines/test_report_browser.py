"""report.html of a tiny tournament in headless Chromium (Debian's chromium through Playwright), as a user
sees it: leaderboards, every heatmap and GIFs loaded, sorting, the map filter, opening a matchup, links, and
no console error or network request. Skipped, with the reason, where no Chromium or Playwright is installed
(.ci/run installs Debian's chromium; Playwright is in the `test` extra)."""

from __future__ import annotations

import pytest

from tests.baselines.report_helpers import tiny_run
from vistrack.baselines.reports import browser

pytestmark = pytest.mark.skipif(browser.unavailable() is not None, reason=f"no browser: {browser.unavailable()}")

LOADED = "img => img.complete && img.naturalWidth > 0"


@pytest.fixture(scope="module")
def opened(tmp_path_factory):
    out = tmp_path_factory.mktemp("browser")
    cfg = tiny_run(out)
    with browser.session() as ctx:
        page = ctx.new_page()
        errors, requests = [], []
        page.on("console", lambda m: errors.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(f"page error: {e}"))
        page.on("requestfailed", lambda r: errors.append(f"request failed: {r.url}"))
        page.on("request", lambda r: requests.append(r.url))
        page.goto((out / "report.html").as_uri(), wait_until="load")
        yield cfg, out, page, errors, requests


def column(page, table: str, index: int) -> list[str]:
    """The data-sort keys of one column of a table's rows, in their order on screen."""
    return page.eval_on_selector_all(f"#{table} > tbody > tr.main",
                                     f"rows => rows.map(r => r.cells[{index}].dataset.sort)")


def test_leaderboards_heatmaps_and_gifs_are_shown(opened):
    cfg, _, page, _, _ = opened
    for role in ("pursuer", "evader"):
        rows = page.locator(f"#summary-{role}s > tbody")
        assert rows.count() == len(getattr(cfg, f"{role}s"))
        for i in range(rows.count()):
            assert rows.nth(i).is_visible()
        assert page.locator(f"#summary-{role}s svg.ci").count() == rows.count() * len(cfg.maps)
    heatmaps = page.locator("section[id^='map-'] img[src^='data:image/png']")
    assert heatmaps.count() == len(cfg.maps)
    for i in range(heatmaps.count()):
        img = heatmaps.nth(i)
        img.scroll_into_view_if_needed()
        assert img.is_visible() and img.evaluate(LOADED), f"heatmap {i} did not load"
    featured = page.locator("section[id^='map-'] img[src$='.gif']").first
    featured.scroll_into_view_if_needed()
    page.wait_for_function(LOADED, arg=featured.element_handle(), timeout=10_000)
    assert featured.is_visible()


def test_a_matchup_row_opens_its_episodes(opened):
    _, out, page, _, _ = opened
    group = page.locator("#matchup-table > tbody").first
    main, details = group.locator(":scope > tr.main"), group.locator(":scope > tr.details")
    assert not details.is_visible()
    main.click()
    assert details.is_visible() and main.get_attribute("aria-expanded") == "true"
    gif = details.locator("img[src$='.gif']").first
    gif.scroll_into_view_if_needed()
    page.wait_for_function(LOADED, arg=gif.element_handle(), timeout=10_000)  # lazy: loads once opened
    assert details.locator("svg circle.dot").count() == 3  # one dot per episode
    page.screenshot(path=str(out / "screenshot.png"), full_page=False)
    assert (out / "screenshot.png").stat().st_size > 10_000
    main.click()
    assert not details.is_visible()


def test_sorting_a_column_reorders_the_rows(opened):
    _, _, page, _, _ = opened
    before = column(page, "matchup-table", 4)
    header = page.locator("#matchup-table thead th").nth(4)
    header.locator("button").click()
    up = column(page, "matchup-table", 4)
    assert sorted(up) == sorted(before) and up != before
    assert [float(x) for x in up] == sorted(float(x) for x in before)
    assert header.get_attribute("aria-sort") == "ascending"
    header.locator("button").click()
    down = [float(x) for x in column(page, "matchup-table", 4)]
    assert down == sorted(down, reverse=True) and header.get_attribute("aria-sort") == "descending"
    names = page.locator("#matchup-table thead th").nth(1)  # a text column: alphabetical
    names.locator("button").click()
    assert column(page, "matchup-table", 1) == sorted(column(page, "matchup-table", 1))


def test_the_map_filter_hides_the_other_maps(opened):
    cfg, _, page, _, _ = opened
    shown, hidden = cfg.maps[0].label, cfg.maps[1].label
    page.locator(f"fieldset.facet input[value='{hidden}']").uncheck()
    rows = page.locator("#matchup-table > tbody")
    for i in range(rows.count()):
        row_map = rows.nth(i).get_attribute("data-f-map")
        assert rows.nth(i).is_visible() == (row_map == shown), row_map
    assert not page.locator("#map-1").is_visible() and page.locator("#map-0").is_visible()
    assert not page.locator(f"#summary-pursuers th[data-f-map='{hidden}']").is_visible()
    page.locator("fieldset.facet button.facet-all").click()
    assert all(rows.nth(i).is_visible() for i in range(rows.count()))


def test_links_open_the_episode_rows_and_nothing_leaves_the_machine(opened):
    _, out, page, errors, requests = opened
    page.goto((out / "report.html").as_uri() + "#m1-p0-e1", wait_until="load")
    details = page.locator("#m1-p0-e1 > tr.details")
    assert details.is_visible(), "a link to a matchup opens it"
    link = details.locator("a", has_text="row").first
    href = link.get_attribute("href")
    link.click()
    page.wait_for_load_state("load")
    target = page.locator(f"li#{href.split('#')[1]}")
    assert page.url.endswith(href) and target.is_visible()
    assert target.locator("code").inner_text().startswith('{"config_hash"')
    assert errors == []
    assert requests and all(u.startswith(("file:", "data:")) for u in requests), requests
