"""The dossier's tables fit a laptop screen and an A4 page, and a row of short values is one line high.

A table wider than its box scrolls on screen, hiding its last columns (the fault battery's outcome), and
is clipped on paper; a short value that wraps ("vertical cylinder" on two lines) doubles the height of
every row of its table.
"""

from __future__ import annotations

import pytest

# the printable width of an A4 page at the dossier's @page margins (210 mm - 2 x 13 mm) [CSS px]
A4_CONTENT_PX = round((210 - 2 * 13) / 25.4 * 96)

_WIDTHS = """() => Array.from(document.querySelectorAll('table.dossier-table')).map(t => ({
    id: t.id, table: Math.ceil(t.getBoundingClientRect().width), box: t.parentElement.clientWidth,
    scrolls: t.parentElement.scrollWidth > t.parentElement.clientWidth + 1}))"""

_WRAPPED = """() => {
  const out = [];
  for (const cell of document.querySelectorAll('table.dossier-table td:not(.long)')) {
    const range = document.createRange();
    range.selectNodeContents(cell);
    const lines = new Set(Array.from(range.getClientRects()).map(r => Math.round(r.top)));
    if (cell.textContent.trim() && lines.size > 1) out.push([cell.closest('table').id, cell.textContent.trim()]);
  }
  return out;
}"""


@pytest.mark.parametrize("media", ["screen", "print"])
def test_every_table_fits_its_page(report_page, media):
    page = report_page.page
    viewport = dict(page.viewport_size)
    try:
        if media == "print":
            page.emulate_media(media="print")
            page.set_viewport_size({"width": A4_CONTENT_PX, "height": viewport["height"]})
        tables = page.evaluate(_WIDTHS)
    finally:
        page.emulate_media(media="screen")
        page.set_viewport_size(viewport)
    assert any(t["id"] == "tbl-faults-table" for t in tables), [t["id"] for t in tables]
    wide = [t for t in tables if t["scrolls"] or t["table"] > t["box"] + 1]
    assert not wide, wide


@pytest.mark.parametrize("media", ["screen", "print"])
def test_short_values_stay_on_one_line(report_page, media):
    page = report_page.page
    viewport = dict(page.viewport_size)
    try:
        if media == "print":
            page.emulate_media(media="print")
            page.set_viewport_size({"width": A4_CONTENT_PX, "height": viewport["height"]})
        wrapped = page.evaluate(_WRAPPED)
    finally:
        page.emulate_media(media="screen")
        page.set_viewport_size(viewport)
    assert not wrapped, wrapped
