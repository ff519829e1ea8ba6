"""The simulator's version, reported in its JSON output."""

__version__ = "0.2.0"
