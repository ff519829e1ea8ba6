"""The append-only record of who viewed, created, changed or exported patient data."""

# Every session links the audit rows it inserts into the hash chain (a flush listener).
from app.audit import chain as _chain  # noqa: F401
