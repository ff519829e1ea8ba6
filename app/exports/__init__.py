"""Pseudonymous cohort exports for research: CSV rows and their data dictionary."""
