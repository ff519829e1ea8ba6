"""Handing analysis runs to whatever executes them: Celery, or an in-process runner."""
