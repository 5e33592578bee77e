"""The HTML dossier in a real browser: it loads offline and cleanly, has every section, draws every figure.

The page is the report ``refloat report`` writes for a small lift (conftest.py), opened from file:// in
headless Chromium. What is checked is the DOM contract of refloat.report.html (docs/report.md):
section ids and order, the verdict header, the figures' interactive and static twins, the embedded
machine-readable copy and the reproducibility block.
"""

from __future__ import annotations

import json
import math

from browser.report_pages import FIGURE_KINDS, GRAPH, SECTION_IDS, VERDICTS, open_report

def test_the_page_loads_offline_without_errors(report_page):
    assert report_page.problems() == []
    assert report_page.failed == []
    # the file itself and data: URIs only: no CDN, no font, no tracker, no favicon fetched from a server
    assert report_page.foreign_requests() == []
    assert report_page.requests[0] == report_page.url


def test_the_document_is_self_contained(report_page):
    page = report_page.page
    facts = page.evaluate("""() => ({
        lang: document.documentElement.lang,
        charset: document.characterSet,
        title: document.title,
        remote: Array.from(document.querySelectorAll('[src], [href]'))
            .map(el => el.getAttribute('src') || el.getAttribute('href'))
            .filter(url => /^\\s*(https?:)?\\/\\//i.test(url)),
        scriptsWithSrc: document.querySelectorAll('script[src]').length,
        links: document.querySelectorAll('link[rel=stylesheet]').length,
        plotlyCopies: Array.from(document.querySelectorAll('script:not([src])'))
            // the header of a plotly.js bundle: 'plotly.js v4.1.1', or 'plotly.js (basic - minified) v4.1.1'
            .filter(s => /plotly\\.js (\\([^)]*\\) )?v\\d/.test(s.textContent.slice(0, 200))).length,
        plotly: typeof window.Plotly === 'object' && typeof window.Plotly.newPlot === 'function',
        mathjax: typeof window.MathJax !== 'undefined',
    })""")
    dossier = _dossier(page)
    assert facts["lang"] == "en"
    assert facts["charset"].lower() == "utf-8"
    assert dossier["meta"]["scenario_name"] in facts["title"]
    assert facts["remote"] == []
    assert facts["scriptsWithSrc"] == 0 and facts["links"] == 0
    assert facts["plotly"] and facts["plotlyCopies"] == 1
    assert not facts["mathjax"]


def test_every_section_is_there_in_order_with_its_title(report_page):
    sections = report_page.page.evaluate("""() => Array.from(document.querySelectorAll('section.dossier-section'))
        .map(s => ({id: s.id, computed: s.dataset.computed,
                    h2: (s.querySelector('h2') || {}).textContent || '',
                    missing: (s.querySelector('p.not-computed') || {}).textContent || ''}))""")
    assert [s["id"] for s in sections] == list(SECTION_IDS)
    for section in sections:
        assert section["h2"].strip(), f"section {section['id']} has no h2 title"
        assert section["computed"] in ("true", "false"), section
        # a part that was not computed says so, and how to compute it
        if section["computed"] == "false":
            assert "refloat report" in section["missing"], section
        else:
            assert section["missing"] == "", section
    # the small lift's report computes every part
    assert all(s["computed"] == "true" for s in sections), [s["id"] for s in sections if s["computed"] != "true"]


def test_the_verdict_heads_the_page_and_matches_the_embedded_copy(report_page):
    page = report_page.page
    header = page.evaluate("""() => {
        const h = document.querySelector('header#verdict.verdict');
        const first = document.querySelector('section.dossier-section');
        return h && {status: h.dataset.status, text: h.textContent.trim(),
                     before: !!(h.compareDocumentPosition(first) & Node.DOCUMENT_POSITION_FOLLOWING),
                     top: h.getBoundingClientRect().top};
    }""")
    assert header, "no <header id=verdict class=verdict>"
    dossier = _dossier(page)
    assert header["status"] in VERDICTS
    assert header["status"] == dossier["verdict"]["status"]
    assert dossier["verdict"]["sentence"].strip() and dossier["verdict"]["sentence"].strip() in _spaces(header["text"])
    assert header["before"] and header["top"] < 200, "the verdict is not at the top of the page"


def test_the_embedded_copy_is_the_dossier_and_the_plan_is_reproducible(report_page):
    page = report_page.page
    dossier = _dossier(page)
    assert set(dossier) == {"format", "meta", "verdict", "numbers"}
    assert dossier["format"] == "refloat-dossier/1"
    assert dossier["numbers"], "no reproducible number embedded"
    for key, value in dossier["numbers"].items():
        assert value is None or isinstance(value, (int, float, str, bool)), key
        assert not isinstance(value, float) or math.isfinite(value), key
    shown = page.evaluate("""() => ({toml: document.querySelector('#manifest pre#scenario-toml').textContent,
                                     command: document.querySelector('#manifest code#refloat-command').textContent})""")
    assert shown["toml"].strip() == dossier["meta"]["scenario_toml"].strip()
    assert shown["command"].strip() == dossier["meta"]["command"].strip()
    assert dossier["meta"]["command"].startswith("refloat report")


def test_tables_have_captions_and_coloured_status_cells(report_page):
    tables = report_page.page.evaluate("""() => Array.from(document.querySelectorAll('table.dossier-table'))
        .map(t => ({id: t.id, caption: (t.querySelector('caption') || {}).textContent || '',
                    rows: t.querySelectorAll('tbody tr').length,
                    statuses: Array.from(t.querySelectorAll('[class*="status-"]')).map(c => c.className)}))""")
    assert tables, "no dossier table"
    for table in tables:
        assert table["id"].startswith("tbl-"), table
        assert table["caption"].strip(), table
        assert table["rows"] > 0, table
    # the checks and the fault battery colour their status column
    assert any(table["statuses"] for table in tables)


def test_every_figure_renders_with_data(report_page):
    figures = report_page.page.evaluate("""(graph) => Array.from(document.querySelectorAll('figure.refloat-figure'))
        .map(f => {
            const gd = f.querySelector(graph);
            const img = f.querySelector('img.static');
            const svg = f.querySelector('svg.static');
            return {
                id: f.id, kind: f.dataset.kind, section: f.closest('section').id,
                interactive: !!f.querySelector('div.interactive'),
                // _fullData: the traces as plotly drew them (base64 typed arrays decoded); calcdata: the points
                traces: gd ? gd._fullData.map((t, i) => ({type: t.type, name: t.name,
                    nx: (t.x || []).length, ny: (t.y || []).length,
                    points: (gd.calcdata[i] || []).filter(p => Number.isFinite(p.x) || Number.isFinite(p.y)
                                                              || Number.isFinite(p.s)).length})) : null,
                img: img && {src: img.getAttribute('src').slice(0, 22), width: img.naturalWidth,
                             height: img.naturalHeight, alt: img.alt, shown: getComputedStyle(img).display !== 'none'},
                svg: svg && {children: svg.querySelectorAll('*').length, width: svg.getBoundingClientRect().width},
                caption: (f.querySelector('figcaption') || {}).textContent || '',
            };
        })""", GRAPH)
    assert figures, "no figure"
    for fig in figures:
        assert fig["id"].startswith("fig-"), fig
        assert fig["kind"] in FIGURE_KINDS, fig
        assert fig["caption"].strip(), fig
        if fig["interactive"]:
            assert fig["traces"], f"{fig['id']}: the plotly graph has no trace"
            for trace in fig["traces"]:
                assert trace["nx"] > 0 and trace["ny"] > 0 and trace["points"] > 0, f"{fig['id']}: empty trace {trace}"
        # the print twin: a decoded PNG, or the bag layout's inline SVG
        if fig["img"]:
            assert fig["img"]["src"] == "data:image/png;base64,", fig
            assert fig["img"]["width"] > 0 and fig["img"]["height"] > 0, f"{fig['id']}: the static image is broken"
            assert fig["img"]["alt"].strip(), fig
            # on screen the static twin of an interactive figure is hidden
            assert fig["img"]["shown"] == (not fig["interactive"]), fig
        else:
            assert fig["svg"] and fig["svg"]["children"] > 0, f"{fig['id']}: no static image"
    # a full dossier draws each kind: the layout, the lift and comparison series, the fan, the risk bars
    assert {fig["kind"] for fig in figures} == set(FIGURE_KINDS)
    timeseries = [fig for fig in figures if fig["kind"] == "timeseries"]
    assert {fig["section"] for fig in timeseries} >= {"lift", "compare"}
    assert all(fig["interactive"] for fig in timeseries)
    assert {"plan", "risk"} <= {fig["section"] for fig in figures}


def test_a_time_series_zooms_and_hovers(browser, report_file):
    # a page of its own: the zoom must not leak into the other tests' screenshots
    opened = open_report(browser, report_file)
    page = opened.page
    try:
        figure = page.locator("figure.refloat-figure[data-kind=timeseries]:has(div.interactive)").first
        figure.scroll_into_view_if_needed()
        graph = figure.locator(GRAPH).first
        before = graph.evaluate("gd => gd._fullLayout.xaxis.range.slice()")
        # plotly's drag surface of the first subplot: a box drag over its middle third zooms x (and y)
        drag = graph.locator(".nsewdrag").first
        box = drag.bounding_box()
        y = box["y"] + box["height"] / 2
        page.mouse.move(box["x"] + box["width"] / 3, y)
        page.mouse.down()
        page.mouse.move(box["x"] + box["width"] / 2, y + 5, steps=8)
        page.mouse.move(box["x"] + 2 * box["width"] / 3, y + 10, steps=8)
        page.mouse.up()
        page.wait_for_function("([gd, lo, hi]) => { const r = gd._fullLayout.xaxis.range;"
                               " return r[0] !== lo || r[1] !== hi; }",
                               arg=[graph.element_handle(), before[0], before[1]], timeout=5_000)
        after = graph.evaluate("gd => gd._fullLayout.xaxis.range.slice()")
        assert before[0] < after[0] < after[1] < before[1], (before, after)
        # hover on a point of the first trace in the middle of the zoomed window: plotly shows its values
        point = graph.evaluate("""gd => {
            const t = gd._fullData[0], xa = gd._fullLayout[t.xaxis.replace('x', 'xaxis')],
                  ya = gd._fullLayout[t.yaxis.replace('y', 'yaxis')], r = gd.getBoundingClientRect();
            const mid = (xa.range[0] + xa.range[1]) / 2;
            let k = 0;
            for (let i = 0; i < t.x.length; i++) if (Math.abs(t.x[i] - mid) < Math.abs(t.x[k] - mid)) k = i;
            return {x: r.left + xa._offset + xa.l2p(t.x[k]), y: r.top + ya._offset + ya.l2p(t.y[k])};
        }""")
        page.mouse.move(point["x"] - 3, point["y"])
        page.mouse.move(point["x"], point["y"], steps=3)
        # the label is a .hovertext per trace, or one legend-like box in 'x unified' mode
        page.wait_for_function("gd => gd.querySelector('.hoverlayer').textContent.trim() !== ''",
                               arg=graph.element_handle(), timeout=5_000)
        hover = graph.evaluate("gd => gd.querySelector('.hoverlayer').textContent")
        assert any(ch.isdigit() for ch in hover), hover
        # a double click restores the full range
        page.mouse.dblclick(box["x"] + box["width"] / 2, y)
        page.wait_for_function("([gd, lo, hi]) => { const r = gd._fullLayout.xaxis.range;"
                               " return Math.abs(r[0] - lo) < 1e-9 && Math.abs(r[1] - hi) < 1e-9; }",
                               arg=[graph.element_handle(), before[0], before[1]], timeout=5_000)
        assert opened.problems() == []
    finally:
        page.close()


def test_plotly_shows_no_logo_and_no_cloud_link(report_page):
    buttons = report_page.page.evaluate("""(graph) => Array.from(document.querySelectorAll(graph))
        .map(gd => ({logo: !!gd.querySelector('.modebar-btn--logo'),
                     cloud: !!gd.querySelector('[data-title*="Chart Studio"], [data-title*="Edit in"]'),
                     responsive: !!(gd._context && gd._context.responsive),
                     displaylogo: gd._context ? gd._context.displaylogo : null}))""", GRAPH)
    assert buttons
    for graph in buttons:
        assert not graph["logo"] and not graph["cloud"], graph
        assert graph["responsive"] and graph["displaylogo"] is False, graph


def _dossier(page):
    """The machine-readable copy embedded in the page."""
    text = page.evaluate("() => (document.querySelector('script#refloat-dossier[type=\"application/json\"]') || {})"
                         ".textContent")
    assert text, "no <script type=application/json id=refloat-dossier>"
    return json.loads(text)


def _spaces(text):
    return " ".join(text.split())

