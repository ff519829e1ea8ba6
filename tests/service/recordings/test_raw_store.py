"""The raw-file store keeps uploads byte for byte and proves it on every read."""

from __future__ import annotations

import hashlib
import uuid
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.recordings.storage import RawFileStore, StoredFileError


@settings(max_examples=25)
@given(data=st.binary(max_size=4096))
def test_bytes_come_back_unchanged_with_their_sha256(tmp_path_factory, data: bytes) -> None:
    store = RawFileStore(tmp_path_factory.mktemp("store"))
    stored = store.save(data)
    assert stored.sha256 == hashlib.sha256(data).hexdigest()
    assert stored.size_bytes == len(data)
    assert store.read(stored.storage_key, sha256=stored.sha256) == data


def test_files_are_named_by_uuid_and_leave_no_temporary_file(tmp_path: Path) -> None:
    store = RawFileStore(tmp_path)
    first, second = store.save(b"same bytes"), store.save(b"same bytes")
    assert first.storage_key != second.storage_key
    names = sorted(p.name for p in (tmp_path / "raw").iterdir())
    assert names == sorted([first.storage_key, second.storage_key])
    assert all(str(uuid.UUID(name)) == name for name in names)


def test_a_changed_file_is_refused(tmp_path: Path) -> None:
    store = RawFileStore(tmp_path)
    stored = store.save(b"time_s,circumference_mm\n0,500\n")
    store.path_for(stored.storage_key).write_bytes(b"tampered")
    with pytest.raises(StoredFileError, match="does not match its sha256"):
        store.read(stored.storage_key, sha256=stored.sha256)


def test_a_missing_file_is_reported(tmp_path: Path) -> None:
    store = RawFileStore(tmp_path)
    stored = store.save(b"x")
    store.delete(stored.storage_key)
    with pytest.raises(StoredFileError, match="missing"):
        store.read(stored.storage_key, sha256=stored.sha256)


def test_a_key_that_is_not_a_uuid_cannot_reach_outside_the_store(tmp_path: Path) -> None:
    with pytest.raises(ValueError):
        RawFileStore(tmp_path).path_for("../../etc/passwd")


def test_only_old_unreferenced_files_and_partial_writes_are_removed(tmp_path: Path) -> None:
    store = RawFileStore(tmp_path)
    kept = store.save(b"kept")
    store.save(b"orphan")
    partial = store.path_for(str(uuid.uuid4())).with_suffix(".partial")
    partial.write_bytes(b"half")

    assert store.remove_unreferenced({kept.storage_key}, older_than_s=3600) == 0  # all fresh
    assert store.remove_unreferenced({kept.storage_key}, older_than_s=0) == 2
    assert sorted(p.name for p in (tmp_path / "raw").iterdir()) == [kept.storage_key]


def test_files_and_directories_are_owner_only_whatever_the_umask(tmp_path: Path) -> None:
    import os

    previous = os.umask(0o002)  # a permissive umask: group and others may read by default
    try:
        data_dir = tmp_path / "var" / "data"
        store = RawFileStore(data_dir)
        saved = store.save(b"time_s,circumference_mm\n0,500\n")
        store.put(str(uuid.uuid4()), b"restored bytes")
    finally:
        os.umask(previous)
    assert data_dir.stat().st_mode & 0o777 == 0o700
    assert (data_dir / "raw").stat().st_mode & 0o777 == 0o700
    assert store.path_for(saved.storage_key).stat().st_mode & 0o777 == 0o600
    assert {p.stat().st_mode & 0o777 for p in (data_dir / "raw").iterdir()} == {0o600}


def test_the_embedded_database_directory_is_owner_only(tmp_path: Path) -> None:
    from app.core.migrate import ensure_sqlite_directory

    ensure_sqlite_directory(f"sqlite:///{tmp_path / 'var' / 'chamberlab.db'}")
    assert (tmp_path / "var").stat().st_mode & 0o777 == 0o700
