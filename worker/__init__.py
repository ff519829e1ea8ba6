"""chamberlab background work: Celery wiring around plain job functions.

The jobs themselves (``worker.jobs``) are ordinary functions that take ids;
the Celery tasks (``worker.tasks``) only carry those ids to them, so the
embedded mode runs the very same functions in-process.
"""


def __getattr__(name: str) -> object:
    """``celery -A worker`` looks for ``worker.app``; build it only when asked."""
    if name == "app":
        from worker.tasks import app

        return app
    raise AttributeError(f"module 'worker' has no attribute {name!r}")
