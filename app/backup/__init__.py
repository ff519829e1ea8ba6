"""Backup and restore of the whole service: every table and every raw file, checked.

``chamberlab backup --out DIR`` writes a manifest (schema revision, row
counts, the sha256 of every raw file), one JSON-lines file per table and the
raw files; ``chamberlab restore --from DIR`` puts them into an empty
database and an empty data directory, after checking all of it.
"""
