"""What the audit trail's hash chain costs, on PostgreSQL on loopback, side by side in one run:
the latency of one audited commit with and without the chain (one writer, then four
threads at once, whose chain links wait for each other), and how fast `audit verify` walks.

    .venv/bin/python -m benchmarks.audit_chain [--commits 300]
"""

from __future__ import annotations

import argparse
import statistics
import threading
import time
from collections.abc import Callable

from sqlalchemy import event
from sqlalchemy.orm import Session

from app.audit import chain
from app.audit.service import record_event
from app.core.db import dispose_engines, get_engine, session_factory
from app.core.migrate import upgrade_database
from tests.support.keys import install_test_keys
from tests.support.services import create_scratch_database, drop_scratch_database, ensure_postgres

install_test_keys()  # a database other than the embedded SQLite needs its own keys
THREADS = 4


def audited_commit(database_url: str) -> float:
    start = time.perf_counter()
    with session_factory(database_url)() as session:
        record_event(session, actor=None, action="view", entity_type="patient", entity_id=1)
        session.commit()
    return time.perf_counter() - start


def latencies(database_url: str, commits: int, threads: int) -> list[float]:
    found: list[float] = []
    lock = threading.Lock()

    def work() -> None:
        mine = [audited_commit(database_url) for _ in range(commits // threads)]
        with lock:
            found.extend(mine)

    workers = [threading.Thread(target=work) for _ in range(threads)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join()
    return found


def unchained(run: Callable[[], list[float]]) -> list[float]:
    """The same work with the flush listener taken off (rows without links)."""
    event.remove(Session, "before_flush", chain._seal_new_events)
    try:
        return run()
    finally:
        event.listen(Session, "before_flush", chain._seal_new_events)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--commits", type=int, default=300)
    args = parser.parse_args()
    if ensure_postgres() is not None:
        raise SystemExit("PostgreSQL is needed on 127.0.0.1:5432")
    # Unchained rows go to a database of their own, so that the chained one verifies.
    database = create_scratch_database("chamberlab_bench_chain")
    plain_database = create_scratch_database("chamberlab_bench_plain")
    try:
        for url in (database.url, plain_database.url):
            upgrade_database(url)
            audited_commit(url)  # warm the pool
        for threads in (1, THREADS):

            def run(url: str, threads: int = threads) -> list[float]:
                return latencies(url, args.commits, threads)

            plain = unchained(lambda run=run: run(plain_database.url))
            chained = run(database.url)
            plain_ms = statistics.median(plain) * 1000
            chained_ms = statistics.median(chained) * 1000
            print(
                f"{threads} writer(s): median audited commit {chained_ms:.2f} ms chained, "
                f"{plain_ms:.2f} ms unchained: ratio {chained_ms / plain_ms:.2f}"
            )
        with get_engine(database.url).connect() as connection:
            start = time.perf_counter()
            report = chain.verify_chain(connection, chain.key_for(database.url))
            elapsed = time.perf_counter() - start
        print(
            f"verify: {report.checked} chained rows ({report.before_chain} unchained) in "
            f"{elapsed:.3f} s, {report.checked / elapsed:.0f} rows/s, intact={report.intact}"
        )
    finally:
        dispose_engines()
        drop_scratch_database(database)
        drop_scratch_database(plain_database)


if __name__ == "__main__":
    main()
