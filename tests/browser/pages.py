"""Helpers for the patient, visit and trend pages in the browser tests."""

from __future__ import annotations

import time

ANALYSIS_TIMEOUT_S = 180


def open_patient(page, study_code: str) -> int:
    """Open the patient page of ``study_code`` from the list's search; its id."""
    page.goto(f"/patients?q={study_code}")
    page.get_by_role("link", name=study_code, exact=True).click()
    page.wait_for_url("**/patients/*")
    return int(page.url.rstrip("/").split("/")[-1])


def wait_for_analyses(page, patient_id: int) -> None:
    """Reload the patient page until none of its recordings waits for its analysis (the demo
    clinic's runs are analysed in the server's process after it starts)."""
    deadline = time.monotonic() + ANALYSIS_TIMEOUT_S
    while True:
        page.goto(f"/patients/{patient_id}")
        pending = page.locator(".recording-lines .badge-warn").count()
        if pending == 0 and page.locator("[data-figure]").count() > 0:
            break
        if time.monotonic() > deadline:
            raise AssertionError(f"the demo analyses did not finish in {ANALYSIS_TIMEOUT_S} s")
        time.sleep(1)
    page.wait_for_function(
        "() => [...document.querySelectorAll('[data-figure]')].every(e => e.data)"
    )


def traces(page, figure_id: str) -> list[dict]:
    """The plotly traces drawn in the chart fed by JSON block ``figure_id``: role, name, type,
    number of points, hover texts and whether it has error bars."""
    return page.evaluate(
        """(id) => {
            const el = document.querySelector(`[data-figure="${id}"]`);
            return el.data.map(t => ({
                role: (t.meta || {}).role, name: t.name, type: t.type,
                points: (t.x || []).length, hovertext: t.hovertext || [],
                error_bars: !!(t.error_y && t.error_y.array && t.error_y.array.length),
            }));
        }""",
        figure_id,
    )
