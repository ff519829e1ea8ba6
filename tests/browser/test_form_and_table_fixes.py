"""Small things the clinic's testers met: the upload page's duplicate notice shows only for
a duplicate, the new-visit form keeps the browser's UTC offset, required fields are
marked, and a table wider than a tablet's screen says it scrolls."""

from __future__ import annotations

from tests.browser.conftest import log_in, screenshot
from tests.browser.pages import open_patient, wait_for_analyses

TABLET = {"width": 768, "height": 1024}


def test_the_duplicate_notice_is_hidden_unless_the_file_is_a_duplicate(page) -> None:
    log_in(page, "clinician")
    patient_id = open_patient(page, "DEMO-001")
    wait_for_analyses(page, patient_id)
    visit = page.locator(".visit-entry h3 a").first.get_attribute("href")
    page.goto(f"{visit}/upload")
    duplicate = page.locator("[data-duplicate]")
    assert duplicate.count() == 1
    assert not duplicate.is_visible()
    assert not page.get_by_text("Store a second copy anyway").is_visible()
    # The steps are numbered as shown (by a CSS counter over the visible steps): the preview
    # step, hidden until a file is read, no longer leaves a gap ("1." then "3.").
    steps = page.locator("h2.step")
    assert page.locator("[data-preview]").is_hidden()
    assert [text[:1].isdigit() for text in steps.all_inner_texts()] == [False] * steps.count()
    assert "counter(step)" in steps.first.evaluate("h => getComputedStyle(h, '::before').content")
    # Required fields carry their mark beside the label.
    mark = page.locator("label[for='f-limb']").evaluate(
        "l => getComputedStyle(l, '::after').content"
    )
    assert mark == '" *"'
    assert page.get_by_label("Leg", exact=True).count() == 1  # the mark is not in its name


def test_the_new_visit_form_keeps_the_browsers_utc_offset(browser, live_server) -> None:
    context = browser.new_context(base_url=live_server.base_url, timezone_id="Asia/Kolkata")
    page = context.new_page()
    try:
        log_in(page, "clinician")
        patient_id = open_patient(page, "DEMO-002")
        page.goto(f"/patients/{patient_id}/visits/new")
        offset = page.locator("input[name='utc_offset']")
        assert offset.input_value() == "+05:30"
        page.locator("input[name='visit_at']").fill("2026-12-19T10:00")
        assert offset.input_value() == "+05:30"
        page.locator("input[name='ipc_chambers']").fill("-5")
        page.locator(
            f"form[action='/patients/{patient_id}/visits/new'] button[type=submit]"
        ).click()
        page.wait_for_selector(".notice-error")
        assert "IPC chambers:" in page.locator(".notice-error").inner_text()
        assert offset.input_value() == "+05:30"  # the refused form keeps what was sent
    finally:
        context.close()


def test_a_wide_table_scrolls_with_a_visible_cue_at_768_px(page) -> None:
    log_in(page, "clinician")
    patient_id = open_patient(page, "DEMO-001")
    wait_for_analyses(page, patient_id)
    page.set_viewport_size(TABLET)
    page.goto(f"/patients/{patient_id}")
    wrap = page.locator(".table-wrap", has=page.locator("table.ratio-table"))
    wrap.wait_for()
    # Five columns of numbers do not fit 768 px: the table scrolls, and says so.
    assert wrap.evaluate("e => e.scrollWidth > e.clientWidth")
    assert "scrolls" in wrap.get_attribute("class")
    cue = page.locator(".scroll-cue").first
    assert cue.is_visible() and "sideways" in cue.inner_text()
    wrap.evaluate("e => { e.scrollLeft = e.scrollWidth; e.dispatchEvent(new Event('scroll')); }")
    page.wait_for_function(
        "() => document.querySelector('.table-wrap.scrolls').classList.contains('at-end')"
    )
    assert page.evaluate("() => document.documentElement.scrollWidth <= window.innerWidth")
    screenshot(page, "patient-tables-768")
