"""The HTML dossier as a person sees it and as it prints: screenshots to look at, an A4 PDF that reads.

Screenshots of the first screen and of the risk section, and the printed PDF, are kept under
``$REFLOAT_ARTIFACTS`` (default build/test-artifacts/) for a person to look at; the page count of the
PDF is written beside them (print-pages.txt) and must not change between two prints.
"""

from __future__ import annotations

import io

import numpy as np
import pypdf
from matplotlib import image as mpimg
from browser.report_pages import screenshot_first_screen, screenshot_section


def _png_is_a_picture(path):
    """A PNG that decodes and is not one flat colour."""
    pixels = mpimg.imread(path)
    assert pixels.ndim == 3 and pixels.shape[0] > 100 and pixels.shape[1] > 100, pixels.shape
    return float(np.std(pixels[..., :3])) > 0.02


def test_screenshots_of_the_first_screen_and_the_risk_section(report_page, artifacts_dir):
    page = report_page.page
    first = artifacts_dir / "report-first-screen.png"
    risk = artifacts_dir / "report-risk-section.png"
    screenshot_first_screen(page, first)
    # the first screen shows the whole verdict
    bottom = page.evaluate("() => document.querySelector('header#verdict').getBoundingClientRect().bottom")
    assert 0 < bottom <= page.viewport_size["height"]
    screenshot_section(page, "risk", risk)
    assert _png_is_a_picture(first)
    assert _png_is_a_picture(risk)


def _print(page):
    """The page printed to an A4 PDF the way a browser's print dialog does [bytes]."""
    return page.pdf(format="A4", print_background=True)


def test_the_printed_pdf_has_every_section_its_images_and_a_stable_page_count(report_page, artifacts_dir,
                                                                              record_property):
    page = report_page.page
    titles = page.evaluate("() => Array.from(document.querySelectorAll('section.dossier-section > h2, "
                           "section.dossier-section h2:first-of-type')).map(h => h.textContent.trim())")
    titles = list(dict.fromkeys(titles))
    static_images = page.evaluate("() => document.querySelectorAll('figure.refloat-figure img.static').length")
    first = _print(page)
    second = _print(page)
    (artifacts_dir / "report.pdf").write_bytes(first)
    pdf = pypdf.PdfReader(io.BytesIO(first))
    pages = len(pdf.pages)
    assert pages == len(pypdf.PdfReader(io.BytesIO(second)).pages), "two prints of one page differ in length"
    (artifacts_dir / "print-pages.txt").write_text(f"{pages}\n", encoding="utf-8")
    record_property("pdf_pages", pages)
    assert pages > 1
    text = " ".join(" ".join((p.extract_text() or "").split()) for p in pdf.pages)
    missing = [title for title in titles if " ".join(title.split()) not in text]
    assert not missing, f"section titles not in the printed PDF: {missing}"
    # the static twins are what prints: every one of them is an image in the PDF
    embedded = sum(len(p.images) for p in pdf.pages)
    assert embedded >= static_images > 0, (embedded, static_images)


def test_print_media_shows_the_static_twins_and_hides_the_interactive_figures(report_page):
    page = report_page.page
    page.emulate_media(media="print")
    try:
        shown = page.evaluate("""() => Array.from(document.querySelectorAll('figure.refloat-figure')).map(f => ({
            id: f.id,
            interactive: Array.from(f.querySelectorAll('div.interactive')).some(d => getComputedStyle(d).display !== 'none'),
            static: Array.from(f.querySelectorAll('.static')).some(s => getComputedStyle(s).display !== 'none'),
        }))""")
    finally:
        page.emulate_media(media="screen")
    assert shown
    for fig in shown:
        assert fig["static"] and not fig["interactive"], fig
