"""The patient list, search, pagination and the patient page with its trend charts."""

from __future__ import annotations

import uuid

from app.identity.roles import Role
from tests.browser.conftest import LiveServer, log_in, screenshot
from tests.browser.pages import open_patient, traces, wait_for_analyses
from tests.service.accounts import add_user
from tests.service.records import new_patient

TABLET = {"width": 768, "height": 1024}


def no_horizontal_scroll(page) -> bool:
    return page.evaluate("() => document.documentElement.scrollWidth <= window.innerWidth")


def test_list_shows_the_affected_limbs_latest_numbers(page) -> None:
    log_in(page, "clinician")
    patient_id = open_patient(page, "DEMO-001")
    wait_for_analyses(page, patient_id)
    page.goto("/patients?q=DEMO-")
    row = page.locator("tbody tr", has=page.get_by_role("link", name="DEMO-001", exact=True))
    assert "Alice Example" in row.inner_text()
    assert row.locator('td[data-limb="left"]').count() == 2  # μ and k of the affected left leg
    assert "kPa" in row.inner_text() and "m²" in row.inner_text()
    assert row.locator(".trend-arrow").count() == 2
    assert page.get_by_role("link", name="New patient").is_visible()
    screenshot(page, "patients-list-1280")
    page.set_viewport_size(TABLET)
    assert no_horizontal_scroll(page)
    screenshot(page, "patients-list-768")


def test_search_and_pages_of_fifty(page, live_server: LiveServer) -> None:
    author = add_user(live_server.database_url, (Role.CLINICIAN,), label="paging")
    tag = uuid.uuid4().hex[:8]
    for n in range(55):
        new_patient(live_server.database_url, author, name=f"Paging {tag} {n:02d}")
    log_in(page, "therapist")
    page.goto("/patients")
    page.get_by_label("Search").fill(f"paging {tag}")
    page.get_by_role("button", name="Search").click()
    page.wait_for_url(f"**q=paging+{tag}**")
    assert "55 patients" in page.locator("#result-count").inner_text()
    assert page.locator("tbody tr").count() == 50
    page.get_by_role("link", name="Next ›").click()
    page.wait_for_url("**page=2**")
    assert page.locator("tbody tr").count() == 5
    assert "showing 51–55" in page.locator("#result-count").inner_text()
    assert page.get_by_role("link", name="New patient").count() == 0  # therapists do not create


def test_patient_page_draws_the_trends_with_intervals_baselines_and_treatment(page) -> None:
    log_in(page, "clinician")
    patient_id = open_patient(page, "DEMO-001")
    wait_for_analyses(page, patient_id)
    for figure in ("fig-trend-mu", "fig-trend-k"):
        drawn = traces(page, figure)
        measured = [t for t in drawn if t["role"] == "measurement"]
        assert {t["name"] for t in measured} == {"left leg (affected)", "right leg (unaffected)"}
        assert all(t["points"] >= 3 and t["error_bars"] for t in measured)
        assert len([t for t in drawn if t["role"] == "baseline"]) == 2
        bands = next(t for t in drawn if t["role"] == "treatment")
        assert bands["points"] >= 1
        assert all("IPC:" in text for text in bands["hovertext"])
        # The bars really are drawn: plotly renders one path per band.
        assert page.locator(f'[data-figure="{figure}"] .bars .point').count() == bands["points"]
    k_axis = page.evaluate(
        "() => document.querySelector('[data-figure=\"fig-trend-k\"]').layout.yaxis2.type"
    )
    assert k_axis == "log"
    assert "than baseline" in page.locator(".course").first.inner_text()
    assert page.locator(".ratio-table tbody tr").count() >= 3
    screenshot(page, "patient-page-1280")
    page.set_viewport_size(TABLET)
    page.wait_for_timeout(300)
    assert no_horizontal_scroll(page)
    screenshot(page, "patient-page-768")


def test_admin_sees_the_pseudonymous_record_only(page) -> None:
    log_in(page, "admin")
    page.goto("/patients?q=DEMO-001")
    assert "Alice" not in page.content()
    assert page.locator("th", has_text="Latest μ").count() == 0
    open_patient(page, "DEMO-001")
    assert "Alice" not in page.content()
    assert page.locator("[data-figure]").count() == 0
    assert "Pseudonymous view" in page.content()
    assert page.locator(".timeline li").count() >= 3
