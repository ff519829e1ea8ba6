"""Backup and restore of the whole service: every table and every raw file, checked.

``chamberlab backup --out DIR [--encrypt]`` writes a manifest (schema revision,
row counts and sha256 of each table, the sha256 of every raw file, signed with
the audit key), one JSON-lines file per table and the raw files, all owner-only
and, with ``--encrypt``, encrypted; ``chamberlab restore --from DIR`` puts them
into an empty database and an empty data directory, after checking all of it.
"""
