"""A file that takes too long to read is refused on its own: the uploads beside it are read
by the other readers and accepted, and nobody gets a 500."""

from __future__ import annotations

import io
import itertools
from concurrent.futures import ThreadPoolExecutor

import openpyxl
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.recordings.file_check import FILE_CHECKER, TOO_LONG
from tests.reliability.traffic import distinct_csv
from tests.service.clinic import Clinic

# Far more than the normal files need to read, far less than the slow one does.
TIME_LIMIT_S = 1.5
# About 4.7 s of openpyxl on a quiet machine, three times the limit (60,000 rows took
# 1.4-1.8 s, too near it: a quiet run read them in time).
SLOW_ROWS = 150_000
SEEDS = itertools.count(1000)


def slow_workbook() -> bytes:
    """A legal recording as an .xlsx, long enough to take several seconds to read."""
    book = openpyxl.Workbook(write_only=True)
    sheet = book.create_sheet("recording")
    sheet.append(["time_s", "circumference_mm"])
    for i in range(SLOW_ROWS):
        sheet.append([i / 100.0, 565.0 + (i % 200) / 100.0])
    out = io.BytesIO()
    book.save(out)
    return out.getvalue()


@pytest.fixture(scope="module")
def slow_xlsx() -> bytes:
    return slow_workbook()


@pytest.fixture
def limited_clinic(sqlite_url: str, make_clinic) -> Clinic:
    clinic = make_clinic(sqlite_url, upload_check_time_limit_s=TIME_LIMIT_S, upload_concurrency=4)
    yield clinic
    FILE_CHECKER.configure(processes=FILE_CHECKER.processes, time_limit_s=20.0)


@settings(
    max_examples=3, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    slow=st.lists(st.booleans(), min_size=3, max_size=5).filter(lambda xs: any(xs) and not all(xs))
)
def test_slow_and_normal_uploads_at_once(
    limited_clinic: Clinic, slow_xlsx: bytes, slow: list[bool]
):
    def upload(is_slow: bool):
        if is_slow:
            return limited_clinic.upload(slow_xlsx, filename="long.xlsx")
        return limited_clinic.upload(distinct_csv(next(SEEDS)))

    with ThreadPoolExecutor(max_workers=len(slow)) as pool:
        answers = list(pool.map(upload, slow))

    for is_slow, answer in zip(slow, answers, strict=True):
        if is_slow:
            assert answer.status_code == 422, answer.text
            assert TOO_LONG in answer.text
        else:
            assert answer.status_code == 202, answer.text
