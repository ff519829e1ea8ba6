"""Patients: a pseudonymous study code, identifying fields for clinical staff only."""
