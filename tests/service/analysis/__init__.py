"""Tests of the analysis domain's pure parts."""
