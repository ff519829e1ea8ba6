"""The keys every test process (and the servers and workers it starts) runs with.

A database other than the embedded SQLite one refuses the embedded secret key and needs
an audit key; the test apps share one PostgreSQL database per run, so they share these.
"""

from __future__ import annotations

import os

TEST_SECRET_KEY = "kN3v7Qz1pL0xW8rT5yB2mC9dF4gH6jS-test-secret_aZ7uE1iO3"
TEST_AUDIT_KEY = "R8tY2uI5oP0aS3dF6gH9jK1lZ4xC7vB-test-audit_qW2eE5rT8y"


def install_test_keys() -> None:
    os.environ["CHAMBERLAB_SECRET_KEY"] = TEST_SECRET_KEY
    os.environ["CHAMBERLAB_AUDIT_KEY"] = TEST_AUDIT_KEY
