"""The dossier as one self-contained HTML page (:func:`render_html`).

The page must open anywhere, years later, with no network: the CSS, plotly.js (once), every
figure's data and a PNG twin of every figure are inline, and nothing has an ``http(s)``
``src`` or ``href``. On screen the figures are interactive (zoom, hover values); printed,
the PNG twins take their place (``@media print``), each section starts a page and table
headers repeat. A machine-readable copy of the dossier's meta, verdict and numbers sits in
``<script type="application/json" id="refloat-dossier">``: ``refloat report --rerun`` reads
it back.

The renderer is generic: it walks the dossier's sections and blocks (``table``, ``figure``,
``text``, ``code``) without knowing what any section says, so a new table in the dossier
needs no change here. A block type or figure kind it does not know is a programming error
of the dossier (ValueError), not bad user input.
"""

from __future__ import annotations

import json
import math
import re
from importlib import resources

from refloat.errors import RefloatError, lazy_import
from refloat.report.blocks import DOSSIER_FORMAT, NOISE_FLOOR
from refloat.report.figures import FIGURE_KINDS, plotly_figure, static_data_uri

__all__ = ["render_html", "require_libraries", "format_value", "script_json", "REPORT_HINT", "BLOCK_TYPES",
           "PLOTLY_CONFIG", "PLOTLY_JS", "PLOTLY_TRACE_TYPES", "plotly_js"]

#: Install hint of the report's dependencies.
REPORT_HINT = "pip install 'refloat[report]'"
#: The dossier format this renderer reads.
#: Block types of a section.
BLOCK_TYPES = ("table", "figure", "text", "code")
#: plotly.js configuration of every interactive figure: no logo, no cloud links, no MathJax.
PLOTLY_CONFIG = {
    "displaylogo": False,
    "responsive": True,
    "showSendToCloud": False,
    "typesetMath": False,
    "modeBarButtonsToRemove": ["select2d", "lasso2d"],
    "toImageButtonOptions": {"format": "png", "scale": 2},
}
#: The plotly.js bundle embedded in the page (refloat/report/data): npm's plotly.js-basic-dist-min 4.1.1,
#: the plotly.js version of the plotly package's full bundle, MIT licence beside it.
PLOTLY_JS = "plotly-basic.min.js"
#: The trace types that bundle draws; a figure of another type would be blank on the page.
PLOTLY_TRACE_TYPES = ("scatter", "bar", "pie")
#: Significant figures of the numbers in tables [-].
SIGNIFICANT = 4
#: A table with more rows scrolls inside its own box on screen, header held [rows].
_TALL_TABLE = 30
#: A text cell longer than this may wrap inside words [characters].
_LONG_TEXT = 20
_STATUS_LABELS = {"safe": "SAFE", "unsafe": "UNSAFE", "refused": "REFUSED"}
_BOOT_JS = """(function () {
  "use strict";
  var config = %s;
  var specs = document.querySelectorAll("script.plot-spec");
  for (var i = 0; i < specs.length; i++) {
    var spec = JSON.parse(specs[i].textContent);
    Plotly.newPlot(document.getElementById(specs[i].getAttribute("data-target")), spec.data, spec.layout, config);
  }
})();"""


def _libraries():
    """jinja2 and the page's plotly.js, or a one-line error with the install hint."""
    try:
        jinja2 = lazy_import("jinja2")
        markupsafe = lazy_import("markupsafe")
        lazy_import("plotly")  # the extra's figure code; the page embeds PLOTLY_JS, not plotly's full bundle
    except ImportError as exc:
        raise RefloatError(f"the HTML report needs jinja2 and plotly ({exc.name.split('.')[0]} is missing); "
                           f"{REPORT_HINT}") from None
    return jinja2, markupsafe, plotly_js


def plotly_js():
    """The plotly.js the page embeds: the basic bundle (scatter, bar, pie), :data:`PLOTLY_JS`.

    The full plotly.min.js that the plotly package ships is 4.8 MB, four fifths of a page, for trace types
    the dossier never draws; the basic bundle is 1.2 MB. Its trace types are :data:`PLOTLY_TRACE_TYPES`,
    and tests/unit/report check that every figure uses only those.
    """
    return resources.files("refloat.report").joinpath("data", PLOTLY_JS).read_text(encoding="utf-8")


def require_libraries(tables=False):
    """Check that the report's extra is installed, before anything is computed.

    Parameters
    ----------
    tables : bool
        Also pandas and pyarrow, which the Monte Carlo part of a computed report needs.

    Raises
    ------
    refloat.errors.RefloatError
        One line naming the missing package and :data:`REPORT_HINT`.
    """
    _libraries()
    if tables:
        try:
            lazy_import("pandas")
            lazy_import("pyarrow.parquet")
        except ImportError as exc:
            raise RefloatError(f"the report's Monte Carlo study needs pandas and pyarrow "
                               f"({exc.name.split('.')[0]} is missing); {REPORT_HINT}") from None


def format_value(value, significant=SIGNIFICANT):
    """A table cell's text: numbers to a few significant figures, yes/no, a dash for none.

    Parameters
    ----------
    value : float, int, bool, str or None
        The cell value.
    significant : int
        Significant figures of a float [-].

    Returns
    -------
    str
        ``None`` -> "—", ``True`` -> "yes", ``0.39813`` -> "0.3981", ``600.0`` -> "600",
        ``3.2e-05`` -> "3.2e-05", ``2.44e-15`` -> "0" (below :data:`NOISE_FLOOR`), integers and
        strings as they are.
    """
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return "—"
        magnitude = abs(value)
        if magnitude < NOISE_FLOOR:
            return "0"
        if magnitude >= 1e6 or magnitude < 1e-3:
            mantissa, exponent = f"{value:.{significant - 1}e}".split("e")
            mantissa = mantissa.rstrip("0").rstrip(".") if "." in mantissa else mantissa
            return f"{mantissa}e{exponent}"
        decimals = max(0, significant - 1 - math.floor(math.log10(magnitude)))
        text = f"{value:.{decimals}f}"
        return text.rstrip("0").rstrip(".") if "." in text else text
    return str(value)


def script_json(obj):
    """JSON text that is safe inside a ``<script>`` element.

    ``<``, ``>`` and ``&`` become ``\\u003c``, ``\\u003e``, ``\\u0026`` (still the same JSON
    when parsed), so no string in the data can close the element (``</script>``) or open a
    comment (``<!--``).

    Raises
    ------
    ValueError
        For a NaN or infinite float (the dossier holds finite numbers or None).
    """
    text = json.dumps(obj, ensure_ascii=False, allow_nan=False, separators=(",", ":"))
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _inline(markup, text):
    """Plain text made safe for HTML, with `backtick` spans shown as code (commands in prose)."""
    if text is None:
        return None
    escaped = markup.escape(str(text))
    return markup(re.sub(r"`([^`]+)`", r"<code>\1</code>", str(escaped)))


def _inline_script(source):
    """JavaScript safe inside an inline ``<script>``: no ``</script`` can end it early.

    In JavaScript strings and regular expressions ``<\\/`` is the same text as ``</``.
    """
    return re.sub(r"</(script)", r"<\\/\1", source, flags=re.IGNORECASE)


def _require(mapping, key, where):
    if not isinstance(mapping, dict) or key not in mapping:
        raise ValueError(f"dossier {where} has no {key!r}")
    return mapping[key]


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _status_class(value):
    if value is None:
        return None
    slug = re.sub(r"[^a-z0-9]+", "-", str(value).strip().lower()).strip("-")
    return f"status-{slug}" if slug else None


def _table(block, where):
    columns = _require(block, "columns", where)
    rows = _require(block, "rows", where)
    status_key = block.get("status_key")
    status_column = block.get("status_column") or status_key
    keys = [_require(column, "key", f"{where} column") for column in columns]
    significant = {column["key"]: column.get("significant", SIGNIFICANT) for column in columns}
    numeric = {key: any(_is_number(row.get(key)) for row in rows)
               and all(row.get(key) is None or _is_number(row.get(key)) for row in rows) for key in keys}
    view_rows = []
    for row in rows:
        cells = []
        for key in keys:
            value = row.get(key)
            classes = ["num"] if numeric[key] else []
            if isinstance(value, str) and len(value) > _LONG_TEXT:
                classes.append("long")  # may break inside a word (field names), short words never
            if key == status_column and _status_class(row.get(status_key)):
                classes.append(_status_class(row.get(status_key)))
            cells.append({"text": format_value(value, significant[key]), "cls": " ".join(classes)})
        view_rows.append(cells)
    return {"type": "table", "id": _require(block, "id", where), "caption": block.get("caption", ""),
            "tall": len(rows) > _TALL_TABLE,
            "columns": [{"label": column.get("label", column["key"]), "unit": column.get("unit", ""),
                         "numeric": numeric[column["key"]]} for column in columns],
            "rows": view_rows}


def _figure(block, where, markup):
    kind = _require(block, "kind", where)
    if kind not in FIGURE_KINDS:
        raise ValueError(f"dossier {where}: unknown figure kind {kind!r}; expected one of {', '.join(FIGURE_KINDS)}")
    block_id = _require(block, "id", where)
    data = _require(block, "data", where)
    view = {"type": "figure", "id": block_id, "kind": kind, "caption": block.get("caption", ""),
            "png_uri": static_data_uri(kind, data), "plot_id": None}
    if block.get("interactive", False):
        spec = plotly_figure(kind, data)
        view.update(plot_id=f"plot-{block_id}", height_px=spec["layout"]["height"], spec_json=markup(script_json(spec)))
    return view


def _blocks(section, markup):
    out = []
    for i, block in enumerate(_require(section, "blocks", f"section {section.get('id')!r}")):
        where = f"section {section['id']!r} block {i}"
        kind = _require(block, "type", where)
        if kind == "table":
            out.append(_table(block, where))
        elif kind == "figure":
            out.append(_figure(block, where, markup))
        elif kind == "text":
            out.append({"type": "text", "text": _inline(markup, _require(block, "text", where))})
        elif kind == "code":
            out.append({"type": "code", "id": _require(block, "id", where), "language": block.get("language", "text"),
                        "text": _require(block, "text", where)})
        else:
            raise ValueError(f"dossier {where}: unknown block type {kind!r}; expected one of {', '.join(BLOCK_TYPES)}")
    return out


def _header_facts(meta):
    facts = [("Scenario", meta.get("scenario_name")), ("Mode", meta.get("mode")), ("Controller", meta.get("controller")),
             ("Seed", meta.get("seed")), ("Created", meta.get("created_utc")),
             ("Scenario hash", (meta.get("scenario_hash") or "")[:12] or None)]
    return [{"label": label, "value": format_value(value)} for label, value in facts if value is not None]


def render_html(dossier):
    """One self-contained HTML document of a dossier.

    Parameters
    ----------
    dossier : dict
        From :func:`refloat.report.dossier.build_dossier` (format ``refloat-dossier/1``).

    Returns
    -------
    str
        The page: no network reference of any kind, plotly.js embedded once.

    Raises
    ------
    refloat.errors.RefloatError
        When jinja2 or plotly is not installed (one line with :data:`REPORT_HINT`).
    ValueError
        When the dossier is malformed (an unknown format, block type or figure kind).
    """
    jinja2, markupsafe, load_plotly_js = _libraries()
    if _require(dossier, "format", "top level") != DOSSIER_FORMAT:
        raise ValueError(f"dossier format {dossier['format']!r} is not {DOSSIER_FORMAT!r}")
    meta = _require(dossier, "meta", "top level")
    verdict = _require(dossier, "verdict", "top level")
    numbers = _require(dossier, "numbers", "top level")
    status = _require(verdict, "status", "verdict")
    if status not in _STATUS_LABELS:
        raise ValueError(f"dossier verdict status {status!r} is not one of {', '.join(_STATUS_LABELS)}")
    markup = markupsafe.Markup
    sections = []
    for index, section in enumerate(_require(dossier, "sections", "top level")):
        sid = _require(section, "id", "section")
        blocks = _blocks(section, markup)
        if sid == "manifest":
            # how to reproduce, just above the plan it reproduces (or last)
            at = next((i for i, b in enumerate(blocks) if b["type"] == "code" and b["id"] == "scenario-toml"),
                      len(blocks))
            blocks.insert(at, {"type": "reproduce"})
        sections.append({"id": sid, "title": _require(section, "title", f"section {sid!r}"),
                         "computed": bool(section.get("computed", True)),
                         "missing": _inline(markup, section.get("missing")),
                         "intro": _inline(markup, section.get("intro")), "blocks": blocks,
                         # printed, a section with a figure (and the manifest, an appendix) starts a page;
                         # the first shares the page with the verdict
                         "page_break": index > 0 and (sid == "manifest" or any(b["type"] == "figure" for b in blocks))})
    code_ids = {block["id"] for section in sections for block in section["blocks"] if block["type"] == "code"}
    if "manifest" not in [section["id"] for section in sections]:
        raise ValueError("dossier has no 'manifest' section (the scenario and the command go there)")
    has_plots = any(block["type"] == "figure" and block["plot_id"] for s in sections for block in s["blocks"])
    name = meta.get("scenario_name") or "scenario"
    title = meta.get("title") or f"Lift plan: {name}"
    env = jinja2.Environment(loader=jinja2.PackageLoader("refloat.report", "templates"),
                             autoescape=True, undefined=jinja2.StrictUndefined, keep_trailing_newline=True)
    css = env.loader.get_source(env, "dossier.css")[0]
    return env.get_template("dossier.html.j2").render(
        meta={**meta, "title": title},
        page_title=title if name in title else f"{title} — {name}",
        # the verdict stays verbatim (its text is compared with the JSON copy); a reason the
        # sentence already says in full is not listed twice
        verdict={**verdict, "reasons": [r for r in verdict.get("reasons", [])
                                        if r.strip().rstrip(".") not in verdict.get("sentence", "")]},
        verdict_label=_STATUS_LABELS[status],
        header_facts=_header_facts(meta),
        sections=sections,
        has_command_block="refloat-command" in code_ids,
        has_toml_block="scenario-toml" in code_ids,
        rerun_name="FILE.html",  # the page's script puts its own file name here
        css=markup(css),
        dossier_json=markup(script_json({"format": dossier["format"], "meta": meta, "verdict": verdict,
                                         "numbers": numbers})),
        has_plots=has_plots,
        plotly_js=markup(_inline_script(load_plotly_js())) if has_plots else "",
        boot_js=markup(_BOOT_JS % json.dumps(PLOTLY_CONFIG)),
    )
