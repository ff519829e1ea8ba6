"""Charts fit their boxes through a window resize and in print: the drawing never grows out
of its box over the caption or the next element (bounding boxes measured in Chromium)."""

from __future__ import annotations

from tests.browser.conftest import log_in, screenshot
from tests.browser.pages import open_patient, wait_for_analyses

# The box of each chart, its drawing, and the next element that is laid out after it.
BOXES = """() => {
    // The next element laid out after ``el`` (not a data block, not hidden or empty).
    const after = (el) => {
        for (let node = el; node && node !== document.body; node = node.parentElement) {
            for (let next = node.nextElementSibling; next; next = next.nextElementSibling) {
                const shown = next.getBoundingClientRect().height > 0;
                if (next.tagName !== 'SCRIPT' && shown) return next;
            }
        }
        return null;
    };
    return [...document.querySelectorAll('[data-figure]')].map(el => {
        const box = el.getBoundingClientRect();
        const svg = el.querySelector('.main-svg');
        const next = after(el);
        return {
            id: el.dataset.figure,
            top: box.top, bottom: box.bottom, left: box.left, right: box.right,
            drawing: svg ? svg.getBoundingClientRect().toJSON() : null,
            next_top: next ? next.getBoundingClientRect().top : null,
        };
    });
}"""


def assert_charts_fit(page, when: str) -> None:
    page.wait_for_timeout(600)  # the resize is laid out after a short pause
    charts = page.evaluate(BOXES)
    assert charts, f"{when}: no chart drawn"
    for chart in charts:
        drawing = chart["drawing"]
        assert drawing is not None, f"{when}: {chart['id']} was not drawn"
        assert drawing["bottom"] <= chart["bottom"] + 1, f"{when}: {chart['id']} overflows: {chart}"
        assert drawing["right"] <= chart["right"] + 1, f"{when}: {chart['id']} is too wide: {chart}"
        if chart["next_top"] is not None:
            assert chart["bottom"] <= chart["next_top"] + 1, (
                f"{when}: {chart['id']} covers the next element: {chart}"
            )


def resize_and_check(page, name: str) -> None:
    for width in (1280, 1000, 1280):
        page.set_viewport_size({"width": width, "height": 900})
        assert_charts_fit(page, f"{name} at {width} px")
    page.emulate_media(media="print")
    assert_charts_fit(page, f"{name} in print")
    page.emulate_media(media="screen")
    assert_charts_fit(page, f"{name} back on screen")


def test_the_trend_charts_fit_through_a_resize_and_in_print(page) -> None:
    log_in(page, "clinician")
    patient_id = open_patient(page, "DEMO-001")
    wait_for_analyses(page, patient_id)
    resize_and_check(page, "patient page")
    screenshot(page, "trend-after-resize-1280")


def test_the_analysis_chart_fits_through_a_resize_and_in_print(page) -> None:
    log_in(page, "clinician")
    patient_id = open_patient(page, "DEMO-001")
    wait_for_analyses(page, patient_id)
    page.locator(".recording-lines a").first.click()
    page.wait_for_url("**/recordings/*")
    page.wait_for_function(
        "() => [...document.querySelectorAll('[data-figure]')].every(e => e.data)"
    )
    resize_and_check(page, "analysis page")
