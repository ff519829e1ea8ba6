"""The append-only record of who viewed, created, changed or exported patient data."""
