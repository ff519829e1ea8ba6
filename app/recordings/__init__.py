"""Recordings: uploaded chamber-test files, their geometry and their raw bytes."""
