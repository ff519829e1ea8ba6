"""``chamberlab backup`` and ``chamberlab restore``: every row and every raw file comes back.

A clinic with analysed recordings is backed up through the command line and
restored into a new, empty database and data directory; every table is then
compared row for row, every raw file byte for byte (its sha256 rechecked),
and the restored service takes a new upload (its id sequences continue).
Restores that must be refused are: a non-empty target, a raw file changed
after the backup, a backup of another schema revision, a table edited by hand
(its digest, then the manifest's signature, then the audit chain give it away),
and an encrypted backup without its key.
"""

from __future__ import annotations

import hashlib
import json
import uuid
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path

import pytest
from sqlalchemy import select, text

from app.backup.manifest import MANIFEST_NAME, Manifest
from app.backup.service import tables
from app.cli import main
from app.core.config import get_settings
from app.core.db import session_factory
from app.recordings.storage import RawFileStore, sha256_hex
from tests.reliability.private_services import PrivatePostgres
from tests.reliability.traffic import distinct_csv
from tests.service.clinic import Clinic
from tests.support.keys import TEST_AUDIT_KEY

pytestmark = pytest.mark.integration

RECORDINGS = 3


@pytest.fixture
def run_cli(monkeypatch: pytest.MonkeyPatch) -> Iterator[Callable[..., int]]:
    """``chamberlab ARGS`` against a database URL and data directory of the caller's choice."""

    def run(database_url: str, data_dir: Path, *args: str) -> int:
        monkeypatch.setenv("CHAMBERLAB_ENV", "development")
        monkeypatch.setenv("CHAMBERLAB_DATABASE_URL", database_url)
        monkeypatch.setenv("CHAMBERLAB_DATA_DIR", str(data_dir))
        monkeypatch.delenv("CHAMBERLAB_REDIS_URL", raising=False)
        get_settings.cache_clear()
        try:
            return main(list(args))
        finally:
            get_settings.cache_clear()

    yield run
    get_settings.cache_clear()


def analysed_clinic(clinic: Clinic) -> Clinic:
    """The clinic with a few analysed recordings, one of them analysed twice."""
    run_ids = []
    for seed in range(RECORDINGS):
        response = clinic.upload(distinct_csv(seed))
        assert response.status_code == 202, response.text
        run_ids.append(response.json()["analysis_run_id"])
    again = clinic.client.post(
        f"/api/v1/recordings/{response.json()['recording_id']}/reanalyse",
        json={"m": 0.4},
        headers=clinic.headers(),
    )
    assert again.status_code == 202, again.text
    run_ids.append(again.json()["id"])
    for run_id in run_ids:
        assert clinic.wait_for_run(run_id)["status"] == "succeeded"
    return clinic


def all_rows(database_url: str) -> dict[str, list[dict]]:
    """Every row of every table, in primary-key order, as plain dicts."""
    with session_factory(database_url)() as session:
        return {
            table.name: [
                dict(row)
                for row in session.execute(
                    select(table).order_by(*table.primary_key.columns)
                ).mappings()
            ]
            for table in tables()
        }


def raw_bytes(data_dir: Path) -> dict[str, bytes]:
    store = RawFileStore(data_dir)
    return {key: store.path_for(key).read_bytes() for key in store.stored_keys()}


def assert_restored_equal(source: Clinic, target_url: str, target_dir: Path) -> None:
    before, after = all_rows(source.settings.database_url), all_rows(target_url)
    assert {name: len(rows) for name, rows in after.items()} == {
        name: len(rows) for name, rows in before.items()
    }
    assert after == before
    restored = raw_bytes(target_dir)
    assert restored == raw_bytes(source.settings.data_dir)
    checksums = {row["storage_key"]: row["sha256"] for row in after["recording"]}
    assert {key: sha256_hex(data) for key, data in restored.items()} == checksums
    assert len(checksums) == RECORDINGS


def test_a_postgres_backup_restores_into_an_empty_service(
    reliability_db: str,
    private_postgres: PrivatePostgres,
    make_clinic: Callable[..., Clinic],
    make_client,
    run_cli,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
):
    source = analysed_clinic(make_clinic(reliability_db, env="development"))
    backup = tmp_path / "backup"
    assert run_cli(reliability_db, source.settings.data_dir, "backup", "--out", str(backup)) == 0
    manifest = json.loads((backup / MANIFEST_NAME).read_text())
    assert manifest["tables"]["recording"] == RECORDINGS
    assert len(manifest["raw_files"]) == RECORDINGS

    target_url = private_postgres.create_database(f"restored_{uuid.uuid4().hex[:10]}")
    target_dir = tmp_path / "restored-data"
    assert run_cli(target_url, target_dir, "restore", "--from", str(backup)) == 0
    assert_restored_equal(source, target_url, target_dir)

    # The restored service works on: logins, sessions and id sequences continue.
    restored = make_client(target_url, env="development", data_dir=target_dir)
    response = restored.post(
        f"/api/v1/visits/{source.visit.id}/recordings",
        files={"file": ("new.csv", distinct_csv(99), "text/csv")},
        data={"re_mm": "90", "r0_mm": "60", "limb": "left", "affected": "true"},
        headers=source.headers(),
    )
    assert response.status_code == 202, response.text
    assert response.json()["recording_id"] == RECORDINGS + 1

    capsys.readouterr()
    assert run_cli(target_url, tmp_path / "other", "restore", "--from", str(backup)) == 2
    assert "target database is not empty" in capsys.readouterr().err


def test_a_sqlite_backup_restores_onto_postgres(
    sqlite_url: str,
    private_postgres: PrivatePostgres,
    make_clinic: Callable[..., Clinic],
    run_cli,
    tmp_path: Path,
):
    source = analysed_clinic(make_clinic(sqlite_url))
    backup = tmp_path / "backup"
    assert run_cli(sqlite_url, source.settings.data_dir, "backup", "--out", str(backup)) == 0

    target_url = private_postgres.create_database(f"restored_{uuid.uuid4().hex[:10]}")
    target_dir = tmp_path / "restored-data"
    assert run_cli(target_url, target_dir, "restore", "--from", str(backup)) == 0
    assert_restored_equal(source, target_url, target_dir)


@pytest.fixture
def sqlite_backup(
    sqlite_url: str, make_clinic: Callable[..., Clinic], run_cli, tmp_path: Path
) -> Path:
    source = analysed_clinic(make_clinic(sqlite_url))
    backup = tmp_path / "backup"
    assert run_cli(sqlite_url, source.settings.data_dir, "backup", "--out", str(backup)) == 0
    return backup


def test_a_changed_raw_file_is_refused_and_nothing_restored(
    sqlite_backup: Path, run_cli, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    victim = sorted((sqlite_backup / "raw").iterdir())[0]
    victim.write_bytes(victim.read_bytes() + b"0")
    target = tmp_path / "target.db"
    capsys.readouterr()

    code = run_cli(f"sqlite:///{target}", tmp_path / "t", "restore", "--from", str(sqlite_backup))

    assert code == 2
    assert f"raw file {victim.name} in the backup does not match its sha256" in (
        capsys.readouterr().err
    )
    assert not target.exists()
    assert not (tmp_path / "t").exists()


def test_a_backup_of_another_schema_revision_is_refused(
    sqlite_backup: Path, run_cli, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    # As an older release would have made it: signed under the same audit key.
    rewrite_manifest(sqlite_backup, alembic_revision="0001")
    capsys.readouterr()

    code = run_cli(
        f"sqlite:///{tmp_path / 'target.db'}",
        tmp_path / "t",
        "restore",
        "--from",
        str(sqlite_backup),
    )

    assert code == 2
    assert "the backup is of schema revision 0001" in capsys.readouterr().err


def test_a_backup_refuses_a_directory_that_is_not_empty(
    sqlite_url: str, run_cli, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    out = tmp_path / "busy"
    out.mkdir()
    (out / "something").write_text("keep me")
    capsys.readouterr()
    assert run_cli(sqlite_url, tmp_path / "data", "backup", "--out", str(out)) == 2
    assert "is not empty" in capsys.readouterr().err
    assert (out / "something").read_text() == "keep me"


def test_a_backup_refuses_a_database_with_tables_it_does_not_know(
    sqlite_url: str, run_cli, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    with session_factory(sqlite_url)() as session:
        session.execute(text("CREATE TABLE stray_notes (id INTEGER PRIMARY KEY, body TEXT)"))
        session.commit()
    capsys.readouterr()
    out = tmp_path / "backup"
    assert run_cli(sqlite_url, tmp_path / "data", "backup", "--out", str(out)) == 2
    assert "tables this backup does not know: stray_notes" in capsys.readouterr().err


def rewrite_manifest(backup: Path, *, key: bytes = TEST_AUDIT_KEY.encode(), **changes) -> None:
    manifest = replace(Manifest.read(backup), **changes).signed(key)
    (backup / MANIFEST_NAME).unlink()
    manifest.write(backup)


def edit_audit_row(backup: Path) -> Path:
    """What an intruder would do: turn a row recording a creation into a mere view."""
    path = backup / "tables" / "audit_event.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    number = next(i for i, line in enumerate(lines) if '"action": "create"' in line)
    lines[number] = lines[number].replace('"action": "create"', '"action": "view"')
    path.write_text("".join(lines))
    return path


def restore_fails(run_cli, backup: Path, tmp_path: Path, capsys) -> str:
    capsys.readouterr()
    target = tmp_path / "target.db"
    code = run_cli(f"sqlite:///{target}", tmp_path / "t", "restore", "--from", str(backup))
    assert code == 2
    assert not target.exists()
    return capsys.readouterr().err


def test_a_hand_edited_table_is_refused_and_named(
    sqlite_backup: Path, run_cli, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    edit_audit_row(sqlite_backup)
    err = restore_fails(run_cli, sqlite_backup, tmp_path, capsys)
    assert "table audit_event in the backup was changed" in err


def test_a_fixed_up_table_digest_is_caught_by_the_signature(
    sqlite_backup: Path, run_cli, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    path = edit_audit_row(sqlite_backup)
    manifest = json.loads((sqlite_backup / MANIFEST_NAME).read_text())
    manifest["table_sha256"]["audit_event"] = hashlib.sha256(path.read_bytes()).hexdigest()
    (sqlite_backup / MANIFEST_NAME).write_text(json.dumps(manifest))
    err = restore_fails(run_cli, sqlite_backup, tmp_path, capsys)
    assert "does not match its signature" in err


def test_a_forged_signature_without_the_audit_key_is_caught_by_the_chain(
    sqlite_backup: Path, run_cli, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    """Even with the manifest re-signed (someone holding the audit key would be needed for
    that), the edited row breaks the audit rows' hash chain: restore names the row."""
    path = edit_audit_row(sqlite_backup)
    digests = dict(Manifest.read(sqlite_backup).table_sha256)
    digests["audit_event"] = hashlib.sha256(path.read_bytes()).hexdigest()
    rewrite_manifest(sqlite_backup, table_sha256=digests)
    err = restore_fails(run_cli, sqlite_backup, tmp_path, capsys)
    assert "audit trail is broken at row" in err and "content does not match" in err


def test_backup_files_are_owner_only(sqlite_backup: Path):
    assert sqlite_backup.stat().st_mode & 0o777 == 0o700
    for path in sqlite_backup.rglob("*"):
        assert path.stat().st_mode & 0o777 == (0o700 if path.is_dir() else 0o600), path


BACKUP_KEY = "a backup passphrase kept offline, 7Qx9-Lm2p"


def test_an_encrypted_backup_restores_with_its_key_only(
    sqlite_url: str,
    make_clinic: Callable[..., Clinic],
    run_cli,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
):
    source = make_clinic(sqlite_url)
    assert source.upload(distinct_csv(1)).status_code == 202
    backup = tmp_path / "backup"
    monkeypatch.setenv("CHAMBERLAB_BACKUP_KEY", BACKUP_KEY)
    args = ("backup", "--out", str(backup), "--encrypt")
    assert run_cli(sqlite_url, source.settings.data_dir, *args) == 0
    code = source.patient.study_code.encode()
    stored = [p.read_bytes() for p in backup.rglob("*") if p.is_file() and p.name != MANIFEST_NAME]
    assert stored and all(data.startswith(b"CLBK1") for data in stored)
    assert not any(code in data for data in stored)
    raw_original = raw_bytes(source.settings.data_dir)
    assert raw_original and all(data not in b"".join(stored) for data in raw_original.values())

    monkeypatch.setenv("CHAMBERLAB_BACKUP_KEY", "not the key")
    assert "not the key this backup was encrypted with" in restore_fails(
        run_cli, backup, tmp_path, capsys
    )
    monkeypatch.delenv("CHAMBERLAB_BACKUP_KEY")
    assert "set CHAMBERLAB_BACKUP_KEY" in restore_fails(run_cli, backup, tmp_path, capsys)

    monkeypatch.setenv("CHAMBERLAB_BACKUP_KEY", BACKUP_KEY)
    target_url = f"sqlite:///{tmp_path / 'restored.db'}"
    assert run_cli(target_url, tmp_path / "restored-data", "restore", "--from", str(backup)) == 0
    assert all_rows(target_url) == all_rows(sqlite_url)
    assert raw_bytes(tmp_path / "restored-data") == raw_original


def test_an_encrypted_file_cut_short_is_refused(
    sqlite_url: str,
    make_clinic: Callable[..., Clinic],
    run_cli,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
):
    source = make_clinic(sqlite_url)
    backup = tmp_path / "backup"
    monkeypatch.setenv("CHAMBERLAB_BACKUP_KEY", BACKUP_KEY)
    assert run_cli(sqlite_url, source.settings.data_dir, "backup", "--out", str(backup),
                   "--encrypt") == 0  # fmt: skip
    path = backup / "tables" / "audit_event.jsonl"
    path.write_bytes(path.read_bytes()[:-1] + bytes([path.read_bytes()[-1] ^ 1]))
    assert "audit_event.jsonl in the backup was changed" in restore_fails(
        run_cli, backup, tmp_path, capsys
    )
