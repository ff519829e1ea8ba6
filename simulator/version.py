"""The simulator's version, reported in its JSON output."""

__version__ = "0.3.1"
