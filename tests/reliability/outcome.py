"""What every fault scenario must end with, read from the database, the store and the logs.

Every accepted upload is stored, has exactly one run, and that run succeeded
with the estimator's numbers for its bytes; no run is left queued or running;
no refused upload left a row or a file behind; and each run's result was
stored by exactly one job (the worker logs one line per stored result).
"""

from __future__ import annotations

import re
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from sqlalchemy import select

from app.analysis.models import AnalysisRun
from app.core.db import session_factory
from app.jobs.models import RunStatus
from app.recordings.models import Recording
from app.recordings.storage import RawFileStore
from tests.reliability.traffic import Attempt
from tests.service.uploads.test_upload_embedded import expected_result

SETTLE_TIMEOUT_S = 150.0
STORED_LINE = re.compile(rb"analysis run (\d+) succeeded \(attempt (\d+)\)")
UNFINISHED = (RunStatus.QUEUED.value, RunStatus.RUNNING.value)


@dataclass(frozen=True)
class Settled:
    """The end state, and how long the runs took to finish after the fault ended."""

    runs: dict[int, AnalysisRun]
    seconds: float


def wait_until_settled(database_url: str, timeout_s: float = SETTLE_TIMEOUT_S) -> Settled:
    """Poll until no run is queued or running; every run by id."""
    started = time.monotonic()
    while True:
        with session_factory(database_url)() as session:
            runs = {run.id: run for run in session.scalars(select(AnalysisRun))}
        unfinished = sorted(run.id for run in runs.values() if run.status in UNFINISHED)
        if not unfinished:
            return Settled(runs=runs, seconds=time.monotonic() - started)
        if time.monotonic() - started > timeout_s:
            raise AssertionError(f"runs still unfinished after {timeout_s:.0f} s: {unfinished}")
        time.sleep(0.2)


def results_stored_per_run(log_paths: list[Path]) -> Counter[int]:
    """How many times each run's result was stored, from every worker's log."""
    counts: Counter[int] = Counter()
    for path in log_paths:
        counts.update(int(match[0]) for match in STORED_LINE.findall(path.read_bytes()))
    return counts


def assert_every_accepted_upload_analysed_once(
    *, database_url: str, data_dir: Path, accepted: list[Attempt], worker_logs: list[Path]
) -> Settled:
    settled = wait_until_settled(database_url)
    with session_factory(database_url)() as session:
        recordings = {row.id: row for row in session.scalars(select(Recording))}
    accepted_ids = {attempt.body["recording_id"]: attempt for attempt in accepted}
    assert set(recordings) == set(accepted_ids), "a row exists for exactly the accepted uploads"

    runs_by_recording = Counter(run.recording_id for run in settled.runs.values())
    assert all(runs_by_recording[rid] == 1 for rid in recordings), runs_by_recording
    for run in settled.runs.values():
        assert run.status == RunStatus.SUCCEEDED.value, (run.id, run.status, run.error)
        assert run.result == expected_result(accepted_ids[run.recording_id].data), run.id

    stored = results_stored_per_run(worker_logs)
    not_once = {run_id: stored[run_id] for run_id in settled.runs if stored[run_id] != 1}
    assert not not_once, f"results stored (per the worker logs) other than once: {not_once}"

    store = RawFileStore(data_dir)
    files = {path.name for path in store.root.iterdir()} if store.root.is_dir() else set()
    assert files == {row.storage_key for row in recordings.values()}, "no orphan, none missing"
    for row in recordings.values():
        assert store.read(row.storage_key, sha256=row.sha256) == accepted_ids[row.id].data
    return settled
