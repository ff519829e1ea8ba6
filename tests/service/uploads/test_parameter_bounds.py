"""Every number of the geometry and the protocol has a physical upper bound: beyond it the
upload or re-analysis is refused with 422 naming the valid range, and nothing is stored."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.recordings.parameters import PARAMETERS
from tests.service.clinic import Clinic

NUMBERS = [p for p in PARAMETERS if p.kind in ("number", "list")]


def test_every_number_has_an_upper_bound():
    assert all(parameter.maximum is not None for parameter in NUMBERS), [
        parameter.name for parameter in NUMBERS if parameter.maximum is None
    ]


@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    parameter=st.sampled_from(NUMBERS),
    factor=st.sampled_from([1.001, 10.0, 1e6, 1e300]),
)
def test_a_number_beyond_its_bound_is_refused_naming_the_range(
    sqlite_clinic: Clinic, fast_csv: bytes, parameter, factor: float
):
    assert parameter.maximum is not None
    value = f"{parameter.maximum * factor:g}"
    # The one size of its group given (the form's geometry gives R_e and R0).
    form = {"re_mm": "", "r0_mm": "60"} if parameter.name == "circumference_mm" else {}
    if parameter.name == "thickness_mm":
        form["r0_mm"] = ""
    form[parameter.form_name] = value if parameter.kind == "number" else f"50,{value}"
    answer = sqlite_clinic.upload(fast_csv, **form)
    assert answer.status_code == 422, answer.text
    assert f"at most {parameter.maximum:g}" in answer.text, answer.text
    assert parameter.name in answer.text or parameter.form_name in answer.text


def test_the_reported_case_circumference_1e308(sqlite_clinic: Clinic, fast_csv: bytes):
    answer = sqlite_clinic.upload(fast_csv, re_mm="", circumference_mm="1e308")
    assert answer.status_code == 422, answer.text
    assert "circumference_mm: must be a number above 0 and at most 2000 mm" in answer.text
