"""Test-run configuration shared by every test package.

Hypothesis runs derandomised so that CI is reproducible; set
``HYPOTHESIS_PROFILE=explore`` locally to search with fresh random examples.
A run that leaves a process behind fails (``tests/support/leftovers.py``).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys

import pytest
from hypothesis import HealthCheck, settings

from tests.support.keys import install_test_keys
from tests.support.leftovers import mark_run, survivors

install_test_keys()

RUN_MARK_KEY = pytest.StashKey[str]()

settings.register_profile(
    "ci",
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile(
    "explore",
    deadline=None,
    max_examples=500,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def pytest_sessionstart(session: pytest.Session) -> None:
    session.config.stash[RUN_MARK_KEY] = mark_run()


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """The run fails if a process it started outlives it (they are then ended)."""
    mark = session.config.stash.get(RUN_MARK_KEY, None)
    if mark is None or hasattr(session.config, "workerinput"):
        return
    checker = sys.modules.get("app.recordings.file_check")
    if checker is not None:
        checker.FILE_CHECKER.close()  # the in-process apps' readers, ended as a server would
    left = survivors(mark)
    if not left:
        return
    lines = "\n".join(f"  {pid}: {command}" for pid, command in sorted(left.items()))
    print(f"\nprocesses started by this test run outlived it:\n{lines}", file=sys.stderr)
    for pid in left:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
    session.exitstatus = pytest.ExitCode.TESTS_FAILED
