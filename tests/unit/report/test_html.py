"""render_html: one self-contained page, the DOM the browser tests rely on, the JSON copy.

The dossier under test is built here from a real run (the 2.5 t box of examples/lifts, two
controllers, shortened), following the dossier contract field by field: the renderer must
not depend on anything build_dossier alone would know.
"""

from __future__ import annotations

import base64
import html as htmllib
import io
import json
import re
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from refloat.errors import RefloatError
from refloat.models.layout import bag_layout, lift_point
from refloat.physics.shapes import SHAPES, shape_height
from refloat.report.html import PLOTLY_CONFIG, format_value, render_html, script_json
from refloat.result import timeseries_table
from refloat.scenario import load_scenario
from refloat.simulation import run_scenario

pytest.importorskip("jinja2")
pytest.importorskip("plotly")

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "lifts" / "box-2t5-40m-sand.toml"
#: Section ids in the order of the dossier contract.
SECTION_IDS = ("plan", "design", "checks", "lift", "compare", "faults", "risk", "assumptions", "manifest")
HOSTILE = 'name = "a </script> b <!-- c --> & d <b>"\n'


def _series(result):
    text = timeseries_table(result)
    header = text.splitlines()[0].split(",")
    table = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, ndmin=2)
    return {name: table[:, i] for i, name in enumerate(header)}


@pytest.fixture(scope="module")
def runs():
    """The box lift under two controllers, 300 s: series and summaries as a bundle holds them."""
    scenario = load_scenario(EXAMPLE, {"simulation": {"duration_s": 300.0}})
    out = {}
    for controller in ("supervisor", "smc"):
        result = run_scenario(scenario, controller=controller)
        out[controller] = {"summary": result.summaries[0], "series": _series(result)}
    return scenario, out


def _panels(series_by_name, limits):
    spec = (("depth", "m", "depth_m", True), ("ascent rate", "m/s", "ascent_rate_m_s", False),
            ("pitch", "deg", "pitch_deg", False), ("gas volume", "m³", "gas_volume_m3", False))
    return [{"label": label, "unit": unit, "invert_y": invert,
             "traces": [{"name": name, "x": s["time_s"].tolist(), "y": s[column].tolist()}
                        for name, s in series_by_name.items()],
             "limits": limits.get(column, [])} for label, unit, column, invert in spec]


def _layout(scenario):
    v = scenario.vessel
    # z of the contract: the attachment's height above the keel (models.layout's z is below the
    # origin at mid-height, the deck at -H/2)
    bags = [{"label": f"B{i + 1}", "x_m": b.x_m, "z_m": 0.5 * v.height_m - b.z_m, "diameter_m": b.diameter_m,
             "height_m": float(shape_height(SHAPES[b.shape], b.diameter_m, b.length_m)), "open": b.kind == "open"}
            for i, b in enumerate(bag_layout(scenario))]
    return {"hull": {"length_m": v.length_m, "height_m": v.height_m, "breadth_m": v.breadth_m},
            "seabed_depth_m": scenario.site.water_depth_m, "bags": bags, "lift_point_x_m": lift_point(scenario)[0],
            "cg_x_m": v.cg_x_m}


def make_dossier(scenario, runs, scenario_toml=None):
    """A dossier of the contract's shape from real results (faults left not computed)."""
    sim = scenario.simulation
    sup, smc = runs["supervisor"], runs["smc"]
    limits = {"depth_m": [{"name": f"target {scenario.site.target_depth_m:g} m", "value": scenario.site.target_depth_m}],
              "ascent_rate_m_s": [{"name": "ascent-rate limit", "value": sim.ascent_rate_limit_m_s}],
              "pitch_deg": [{"name": "+pitch limit", "value": sim.pitch_limit_deg},
                            {"name": "-pitch limit", "value": -sim.pitch_limit_deg}]}
    # runs end at different times: the spread over the time both cover
    n = min(len(sup["series"]["time_s"]), len(smc["series"]["time_s"]))
    depth = np.vstack([sup["series"]["depth_m"][:n], smc["series"]["depth_m"][:n]])
    toml = scenario_toml if scenario_toml is not None else HOSTILE + "[site]\nwater_depth_m = 40.0\n"
    layout = _layout(scenario)
    numbers = {f"lift.{k}": v for k, v in sup["summary"].items() if isinstance(v, float) and np.isfinite(v)}
    numbers.update({f"compare.smc.{k}": v for k, v in smc["summary"].items()
                    if isinstance(v, float) and np.isfinite(v)})
    metrics = ("max_ascent_rate_m_s", "max_abs_pitch_deg", "time_to_target_s", "overshoot_m")
    units = {"max_ascent_rate_m_s": "m/s", "max_abs_pitch_deg": "deg", "time_to_target_s": "s", "overshoot_m": "m"}

    def section(sid, title, blocks, computed=True, missing=None, intro="A paragraph of plain text."):
        return {"id": sid, "title": title, "computed": computed, "missing": missing, "intro": intro, "blocks": blocks}

    ascent = [r["summary"]["max_ascent_rate_m_s"] for r in (sup, smc)]
    return {
        "format": "refloat-dossier/1",
        "meta": {"title": f"Lift plan: {scenario.name}", "scenario_name": scenario.name, "mode": scenario.mode,
                 "controller": "supervisor", "refloat_version": "0.1.0", "created_utc": "2026-12-15T12:00:00Z",
                 "command": "refloat report examples/lifts/box-2t5-40m-sand.toml --runs 20 --seed 0 <&>",
                 "scenario_toml": toml, "scenario_hash": "ab" * 32, "seed": 0,
                 "options": {"runs": 20, "seed": 0, "skip": ["faults"], "force": False, "acceptable_risk": 0.05},
                 "bundle_manifest": {"kind": "refloat-report-bundle", "parts": ["lift", "compare"]}},
        "verdict": {"status": "safe", "sentence": "The plan is safe: every limit holds with margin </script><!--.",
                    "reasons": [f"max ascent rate {ascent[0]:.3g} m/s under the {sim.ascent_rate_limit_m_s:g} m/s limit"]},
        "sections": [
            section("plan", "The plan", [
                {"type": "table", "id": "plan-bags", "caption": "Bags",
                 "columns": [{"key": "label", "label": "bag", "unit": ""}, {"key": "x_m", "label": "x", "unit": "m"},
                             {"key": "z_m", "label": "z", "unit": "m"},
                             {"key": "diameter_m", "label": "diameter", "unit": "m"},
                             {"key": "open", "label": "open", "unit": ""}],
                 "rows": layout["bags"], "status_key": None},
                {"type": "figure", "id": "plan-layout", "caption": "Bag layout, side view to scale", "kind": "layout",
                 "interactive": False, "data": layout}]),
            section("design", "The design", [
                {"type": "text", "text": "Gains from the linear design model."},
                {"type": "table", "id": "design-gains", "caption": "Gains",
                 "columns": [{"key": "gain", "label": "gain", "unit": ""}, {"key": "value", "label": "value", "unit": ""},
                             {"key": "source", "label": "source", "unit": ""}],
                 "rows": [{"gain": "heave_pole", "value": scenario.controller.smc.heave_pole, "source": "design"},
                          {"gain": "eta", "value": scenario.controller.smc.eta_m_s, "source": None}],
                 "status_key": None}]),
            section("checks", "Plan checks", [
                {"type": "table", "id": "checks", "caption": "Checks and margins",
                 "columns": [{"key": "check", "label": "check", "unit": ""},
                             {"key": "margin", "label": "margin", "unit": "%"},
                             {"key": "status", "label": "status", "unit": ""}],
                 "rows": [{"check": "lift capacity", "margin": 42.123456, "status": "ok"},
                          {"check": "pitch stability", "margin": 3.2e-5, "status": "warning"},
                          {"check": "gas supply", "margin": None, "status": "error"}],
                 "status_key": "status"}]),
            section("lift", "The nominal lift", [
                {"type": "figure", "id": "lift-timeseries", "caption": "Depth, ascent rate, pitch and gas",
                 "kind": "timeseries", "interactive": True,
                 "data": {"x_label": "time", "x_unit": "s", "panels": _panels({"supervisor": sup["series"]}, limits)}}]),
            section("compare", "Controller comparison", [
                {"type": "table", "id": "compare", "caption": "Controllers",
                 "columns": [{"key": "controller", "label": "controller", "unit": ""}]
                 + [{"key": m, "label": m.rsplit("_", 1)[0].replace("_", " "), "unit": units[m]} for m in metrics]
                 + [{"key": "verdict", "label": "verdict", "unit": ""}],
                 "rows": [{"controller": name, **{m: r["summary"][m] for m in metrics}, "verdict": "safe"}
                          for name, r in runs.items()], "status_key": "verdict"},
                {"type": "figure", "id": "compare-timeseries", "caption": "All controllers", "kind": "timeseries",
                 "interactive": True,
                 "data": {"x_label": "time", "x_unit": "s",
                          "panels": _panels({n: r["series"] for n, r in runs.items()}, limits)}}]),
            section("faults", "Fault battery", [], computed=False,
                    missing="not computed: skipped with --skip faults; compute it with `refloat report SCENARIO`"),
            section("risk", "Risk", [
                {"type": "figure", "id": "risk-fan", "caption": "Depth spread", "kind": "fan", "interactive": True,
                 "data": {"x_label": "time", "x_unit": "s", "y_label": "depth", "y_unit": "m", "invert_y": True,
                          "x": sup["series"]["time_s"][:n].tolist(), "lo": depth.min(axis=0).tolist(),
                          "mid": np.median(depth, axis=0).tolist(), "hi": depth.max(axis=0).tolist(),
                          "band_name": "5–95 % of runs", "mid_name": "median",
                          "limits": limits["depth_m"]}},
                {"type": "figure", "id": "risk-bars", "caption": "Largest ascent rate", "kind": "bars",
                 "interactive": True,
                 "data": {"orientation": "h", "x_label": "max ascent rate", "x_unit": "m/s",
                          "categories": list(runs), "values": ascent,
                          "lo": [0.9 * a for a in ascent], "hi": [1.1 * a for a in ascent]}}]),
            section("assumptions", "Assumptions", [
                {"type": "table", "id": "assumptions", "caption": "Assumptions",
                 "columns": [{"key": "id", "label": "id", "unit": ""}, {"key": "text", "label": "assumption", "unit": ""}],
                 "rows": [{"id": "A1", "text": "rigid hull"}], "status_key": None}]),
            section("manifest", "Manifest", [
                {"type": "code", "id": "scenario-toml", "language": "toml", "text": toml}]),
        ],
        "numbers": numbers,
    }


def without_figures(d):
    """The dossier with its figures left out (a faster page, for tests about the rest)."""
    for section in d["sections"]:
        section["blocks"] = [b for b in section["blocks"] if b["type"] != "figure"]
    return d


@pytest.fixture(scope="module")
def dossier(runs):
    return make_dossier(*runs)


@pytest.fixture(scope="module")
def page(dossier):
    return render_html(dossier)


class Dom(HTMLParser):
    """Every start tag with its attributes, and the text inside each element with an id."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tags = []
        self.stack = []
        self.text = {}

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append((tag, attrs))
        if tag not in ("meta", "img", "br", "link", "input", "hr"):
            self.stack.append(attrs.get("id"))

    def handle_endtag(self, tag):
        if tag not in ("meta", "img", "br", "link", "input", "hr") and self.stack:
            self.stack.pop()

    def handle_data(self, data):
        for element_id in self.stack:
            if element_id:
                self.text[element_id] = self.text.get(element_id, "") + data

    def find(self, tag=None, **attrs):
        return [a for t, a in self.tags if (tag is None or t == tag)
                and all(a.get(k.rstrip("_")) == v for k, v in attrs.items())]


@pytest.fixture(scope="module")
def dom(page):
    parser = Dom()
    parser.feed(page)
    parser.close()
    return parser


def test_no_external_reference(page, dom):
    for tag, attrs in dom.tags:
        for name in ("src", "href", "action", "data", "poster", "srcset"):
            value = (attrs.get(name) or "").strip().lower()
            assert not value.startswith(("http:", "https:", "//", "ftp:")), (tag, name, value[:80])
            if tag == "img" and name == "src":
                assert value.startswith("data:image/png;base64,"), value[:40]
    assert not dom.find("link")
    css = re.search(r"<style>(.*?)</style>", page, re.S).group(1)
    assert "@import" not in css and "url(" not in css and "@font-face" not in css
    assert "mathjax" not in page.split("<script>")[0].lower()


def test_plotly_embedded_once(page):
    scripts = re.findall(r"<script>(.*?)</script>", page, re.S)
    big = [s for s in scripts if len(s) > 1_000_000]
    assert len(big) == 1 and "plotly" in big[0][:2000].lower()
    assert page.count("Plotly.newPlot(") == 1  # one call, in the loop over the plot specs
    assert json.loads(re.search(r"var config = (\{.*?\});", page).group(1)) == PLOTLY_CONFIG
    assert PLOTLY_CONFIG["displaylogo"] is False and PLOTLY_CONFIG["typesetMath"] is False


def test_the_page_embeds_plotlys_basic_bundle_and_draws_only_its_trace_types(page):
    from refloat.report.html import PLOTLY_TRACE_TYPES

    (bundle,) = [s for s in re.findall(r"<script>(.*?)</script>", page, re.S) if len(s) > 1_000_000]
    # the basic bundle (1.2 MB), not the full plotly.min.js (4.8 MB) of the plotly package
    assert "plotly.js (basic - minified)" in bundle[:300] and len(bundle) < 1_500_000
    specs = [json.loads(s) for s in re.findall(r'<script type="application/json" class="plot-spec"[^>]*>(.*?)</script>',
                                                page, re.S)]
    assert specs
    used = {trace.get("type", "scatter") for spec in specs for trace in spec["data"]}
    assert used <= set(PLOTLY_TRACE_TYPES), used


def test_head_and_verdict(page, dom, dossier):
    assert dom.find("html")[0]["lang"] == "en"
    assert dom.find("meta", charset="utf-8")
    assert dossier["meta"]["scenario_name"] in dom.text.get(None, "") or \
        dossier["meta"]["scenario_name"] in re.search(r"<title>(.*?)</title>", page).group(1)
    header = dom.find("header", id="verdict")
    assert header and header[0]["class"] == "verdict" and header[0]["data-status"] == "safe"
    assert dossier["verdict"]["sentence"] in dom.text["verdict"]
    assert dossier["verdict"]["reasons"][0] in dom.text["verdict"]
    # the verdict comes before every section
    assert page.index('id="verdict"') < page.index('class="dossier-section"')


def test_sections_in_contract_order(page, dom):
    sections = dom.find("section")
    assert [s["id"] for s in sections] == list(SECTION_IDS)
    assert all("dossier-section" in s["class"].split() for s in sections)
    # printed, the sections with figures start a page (not the first: it shares one with the verdict)
    assert [s["id"] for s in sections if "page-break" in s["class"].split()] == ["lift", "compare", "risk", "manifest"]
    assert {s["id"]: s["data-computed"] for s in sections}["faults"] == "false"
    assert [s["data-computed"] for s in sections].count("true") == len(SECTION_IDS) - 1
    assert "skipped with --skip faults" in dom.text["faults"]
    faults = page[page.index('id="faults"'):page.index('id="risk"')]
    assert '<p class="not-computed">' in faults and "<h2>" in faults
    assert "compute it with <code>refloat report SCENARIO</code>" in faults
    # each section has its heading, and the contents link to every section
    assert page.count("<h2>") == len(SECTION_IDS)
    assert [a["href"] for a in dom.find("a") if a.get("href", "").startswith("#")] == [f"#{s}" for s in SECTION_IDS]


def test_every_figure_has_its_static_twin(page, dossier):
    figures = [b for s in dossier["sections"] for b in s["blocks"] if b["type"] == "figure"]
    for block in figures:
        start = page.index(f'id="fig-{block["id"]}"')
        element = page[page.rindex("<figure", 0, start):page.index("</figure>", start)]
        assert f'data-kind="{block["kind"]}"' in element and 'class="refloat-figure' in element
        src = re.search(r'<img class="static" alt="[^"]*" src="data:image/png;base64,([^"]+)"', element).group(1)
        png = base64.b64decode(src)
        assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 5000
        if block["interactive"]:
            assert '<div class="interactive" id="plot-' in element
            spec = json.loads(re.search(r'<script type="application/json" class="plot-spec"[^>]*>(.*?)</script>',
                                        element, re.S).group(1))
            assert spec["data"] and all(len(t["x"]) > 0 for t in spec["data"])
        else:
            assert 'class="interactive"' not in element


def test_timeseries_spec_carries_the_data_and_limits(page, dossier):
    element = page[page.index('id="fig-compare-timeseries"'):]
    spec = json.loads(re.search(r'class="plot-spec"[^>]*>(.*?)</script>', element, re.S).group(1))
    block = dossier["sections"][4]["blocks"][1]["data"]
    # one trace per controller and panel; the limits drawn as dashed lines
    assert len(spec["data"]) == 2 * len(block["panels"])
    assert spec["data"][0]["y"] == block["panels"][0]["traces"][0]["y"]
    assert {t["name"] for t in spec["data"] if t["showlegend"]} == {"supervisor", "smc"}
    assert len(spec["layout"]["shapes"]) == sum(len(p["limits"]) for p in block["panels"])
    assert spec["layout"]["yaxis"]["autorange"] == "reversed"


def test_tables_units_formatting_and_status(dom, page):
    checks = page[page.index('id="tbl-checks"'):page.index("</table>", page.index('id="tbl-checks"'))]
    assert "<caption>Checks and margins</caption>" in checks
    assert 'margin <span class="unit">[%]</span>' in checks
    assert '<td class="status-ok">ok</td>' in checks
    assert '<td class="status-warning">warning</td>' in checks
    assert '<td class="status-error">error</td>' in checks
    assert ">42.12<" in checks and ">3.2e-05<" in checks and ">—<" in checks
    bags = page[page.index('id="tbl-plan-bags"'):page.index("</table>", page.index('id="tbl-plan-bags"'))]
    assert ">yes<" in bags
    assert len(dom.find("table")) == 5 and all(t["class"] == "dossier-table" for t in dom.find("table"))


def test_manifest_toml_and_command(dom, dossier):
    assert htmllib.unescape(dom.text["scenario-toml"]) == dossier["meta"]["scenario_toml"]
    assert dom.find("pre", id="scenario-toml")
    assert dom.text["refloat-command"] == dossier["meta"]["command"]
    assert dom.find("code", id="refloat-command")


def test_json_copy_parses_back(page, dossier):
    found = re.findall(r'<script type="application/json" id="refloat-dossier">(.*?)</script>', page, re.S)
    assert len(found) == 1
    copy = json.loads(found[0])
    assert copy == {k: dossier[k] for k in ("format", "meta", "verdict", "numbers")}
    assert copy["meta"]["scenario_toml"].startswith(HOSTILE)
    assert "<" not in found[0] and ">" not in found[0] and "&" not in found[0]
    # the hostile text reaches the page only escaped: one </script> per script element
    assert page.count("</script>") == page.count("<script")


def test_print_rules(page):
    css = re.search(r"<style>(.*?)</style>", page, re.S).group(1)
    screen, _, printed = css.partition("@media print")
    assert ".has-interactive .static { display: none; }" in screen
    assert re.search(r"\.interactive \{ display: none", printed)
    assert "display: table-header-group" in printed and "break-before: page" in printed
    assert "@page { size: A4" in css


def test_rendering_is_deterministic(dossier, page):
    assert render_html(dossier) == page


def test_not_interactive_figures_show_the_image(runs):
    d = make_dossier(*runs)
    for section in d["sections"]:
        for block in section["blocks"]:
            if block["type"] == "figure":
                block["interactive"] = False
    out = render_html(d)
    assert "Plotly.newPlot" not in out and len(out) < 3_000_000
    assert out.count('<img class="static"') == 5


@pytest.mark.parametrize("status", ["unsafe", "refused"])
def test_verdict_status_is_rendered(runs, status):
    d = without_figures(make_dossier(*runs))
    d["verdict"]["status"] = status
    assert f'data-status="{status}"' in render_html(d)


def test_unknown_block_type_and_figure_kind_are_programming_errors(runs):
    d = make_dossier(*runs)
    d["sections"][1]["blocks"].append({"type": "video", "id": "x"})
    with pytest.raises(ValueError, match="unknown block type 'video'"):
        render_html(d)
    d = make_dossier(*runs)
    d["sections"][3]["blocks"][0]["kind"] = "pie"
    with pytest.raises(ValueError, match="unknown figure kind 'pie'"):
        render_html(d)
    d = make_dossier(*runs)
    d["verdict"]["status"] = "fine"
    with pytest.raises(ValueError, match="verdict status"):
        render_html(d)
    d = make_dossier(*runs)
    d["format"] = "refloat-dossier/0"
    with pytest.raises(ValueError, match="format"):
        render_html(d)


def test_missing_libraries_give_the_install_hint(monkeypatch, dossier):
    monkeypatch.setitem(sys.modules, "jinja2", None)
    with pytest.raises(RefloatError, match=r"pip install 'refloat\[report\]'"):
        render_html(dossier)


@pytest.mark.parametrize(("value", "text"), [
    (None, "—"), (True, "yes"), (False, "no"), (0.0, "0"), (0.398134, "0.3981"), (600.0, "600"), (12345.6, "12346"),
    (-1.23456, "-1.235"), (3.2e-5, "3.2e-05"), (2.5e7, "2.5e+07"), (7, "7"), ("smc", "smc"), (float("nan"), "—"),
    (9.99996, "10"),
    # rounding noise of a zero (the pitch of a level hull) is 0, not 2.44e-15; a small measured value stays
    (2.44e-15, "0"), (-3.7e-13, "0"), (-0.0, "0"), (1.5e-6, "1.5e-06"),
])
def test_format_value(value, text):
    assert format_value(value) == text


def test_script_json_escapes_and_refuses_nan():
    text = script_json({"a": "</script><!-- & >"})
    assert "<" not in text and ">" not in text and "&" not in text
    assert json.loads(text) == {"a": "</script><!-- & >"}
    with pytest.raises(ValueError):
        script_json({"a": float("nan")})


def test_interactive_layout_is_to_scale(runs):
    from refloat.report.figures import plotly_figure

    scenario, _ = runs
    data = _layout(scenario)
    spec = plotly_figure("layout", data)
    # sediment, hull, seabed line and one outline per bag, all under the markers; equal scales on both axes
    assert len(spec["layout"]["shapes"]) == 3 + len(data["bags"])
    assert all(shape["layer"] == "below" for shape in spec["layout"]["shapes"])
    assert spec["layout"]["yaxis"]["scaleanchor"] == "x" and spec["layout"]["yaxis"]["scaleratio"] == 1
    hull = spec["layout"]["shapes"][1]
    assert hull["x1"] - hull["x0"] == pytest.approx(scenario.vessel.length_m)
    assert {t["name"] for t in spec["data"]} == {"bags", "lift point", "centre of gravity"}
    # drawn from the keel up: a bag rigged at the deck (z = H above the keel) sits on the deck
    deck = [b for b in data["bags"] if b["z_m"] == pytest.approx(scenario.vessel.height_m)]
    assert deck, "the box's bags are rigged at the deck"
    centres = dict(zip(spec["data"][0]["x"], spec["data"][0]["y"]))
    assert spec["data"][0]["text"] == [b["label"] for b in data["bags"]]  # the box's two bags stand apart
    for bag in deck:
        assert centres[bag["x_m"]] == pytest.approx(scenario.vessel.height_m + bag["height_m"] / 2)


def test_static_twins_are_reproducible_pngs(dossier):
    from refloat.report.figures import static_png

    for section in dossier["sections"]:
        for block in section["blocks"]:
            if block["type"] == "figure":
                png = static_png(block["kind"], block["data"])
                assert png == static_png(block["kind"], block["data"]) and png.startswith(b"\x89PNG")
    with pytest.raises(ValueError, match="unknown figure kind"):
        static_png("pie", {})


def test_a_reason_the_sentence_already_says_is_not_repeated(runs):
    d = without_figures(make_dossier(*runs))
    d["verdict"]["sentence"] = "Unsafe: P(failure) = 60 % above the acceptable risk 5 %."
    d["verdict"]["reasons"] = ["P(failure) = 60 % above the acceptable risk 5 %", "pitch 20 deg above the limit"]
    dom = Dom()
    dom.feed(render_html(d))
    assert dom.text["verdict"].count("P(failure) = 60 %") == 1
    assert "pitch 20 deg above the limit" in dom.text["verdict"]


def test_a_refused_plan_renders_without_figures(runs):
    d = make_dossier(*runs)
    d["verdict"] = {"status": "refused", "sentence": "Refused: the bags cannot lift the hull.", "reasons": []}
    for section in d["sections"]:
        if section["id"] not in ("plan", "checks", "manifest"):
            section.update(computed=False, blocks=[], missing=f"not computed: the plan was refused; fix it ({section['id']})")
    d["sections"][0]["blocks"] = [b for b in d["sections"][0]["blocks"] if b["type"] != "figure"]
    out = render_html(d)
    dom = Dom()
    dom.feed(out)
    assert [s["id"] for s in dom.find("section")] == list(SECTION_IDS)
    assert out.count('<p class="not-computed">') == len(SECTION_IDS) - 3
    # no figure: no plotly.js either, and the page is small
    assert "Plotly.newPlot" not in out and len(out) < 200_000
    assert dom.find("header", id="verdict")[0]["data-status"] == "refused"
    assert dom.find("pre", id="scenario-toml") and dom.find("code", id="refloat-command")



def test_an_embedded_script_cannot_end_early(monkeypatch, runs):
    from refloat.report import html

    d = make_dossier(*runs)
    d["sections"] = [dict(s, blocks=[b for b in s["blocks"] if b.get("kind") != "timeseries"]) for s in d["sections"]]
    monkeypatch.setattr(html, "plotly_js", lambda: 'window.Plotly = {}; var a = "</script><p>";')
    out = render_html(d)
    assert 'var a = "<\\/script><p>";' in out
    assert out.count("</script>") == out.count("<script")


def test_a_long_table_scrolls_in_its_own_box(runs):
    d = without_figures(make_dossier(*runs))
    table = d["sections"][7]["blocks"][0]
    table["rows"] = [{"id": f"A{i}", "text": "an assumption"} for i in range(31)]
    out = render_html(d)
    assert '<div class="table-wrap tall">\n  <table class="dossier-table" id="tbl-assumptions">' in out
    assert out.count('<div class="table-wrap tall">') == 1


def test_a_status_can_colour_another_column_and_a_column_sets_its_figures(runs):
    from refloat.report.blocks import column, table

    d = without_figures(make_dossier(*runs))
    block = table("battery", "runs", [column("fault", "fault"), column("ascent", "ascent", "m/s", significant=3),
                                      column("outcome", "outcome")],
                  [{"fault": "bag_leak", "ascent": 0.456789, "outcome": "PT", "status": "error"},
                   {"fault": "none", "ascent": 0.398134, "outcome": "ok", "status": "ok"}], "status", status_column="outcome")
    d["sections"][0]["blocks"] = [block]
    out = render_html(d)
    body = re.search(r'<table class="dossier-table" id="tbl-battery">(.*?)</table>', out, re.S).group(1)
    assert "<th" in body and ">status<" not in body  # the status words colour the outcome, no column of their own
    assert '<td class="status-error">PT</td>' in body and '<td class="status-ok">ok</td>' in body
    assert '<td class="num">0.457</td>' in body and '<td class="num">0.398</td>' in body
    with pytest.raises(ValueError, match="status_column"):
        table("t", "c", [column("a", "a")], [], status_column="a")
