"""The Celery application: broker, serialisation, delivery guarantees and schedule.

``chamberlab worker`` (or ``celery -A worker worker``) starts a worker on
the application that ``worker.tasks`` builds from the settings. Delivery is
at-least-once (late acknowledgement, redelivery when a worker dies); the
jobs make that harmless by claiming their run first.
"""

from __future__ import annotations

from celery import Celery
from kombu import Queue

from app.core.config import Settings
from app.core.errors import ConfigurationError
from worker.queues import ANALYSIS_TASK, SWEEP_TASK, QueueSettings

# Unacknowledged messages are redelivered only this long after the hard time limit.
VISIBILITY_MARGIN_S = 60
# Between the soft limit (the job records its failure) and the hard one (it is killed).
HARD_LIMIT_GRACE_MIN_S = 2
HARD_LIMIT_GRACE_MAX_S = 30


def celery_config(settings: Settings, queues: QueueSettings) -> dict:
    """Celery settings derived from the service's settings."""
    if not settings.redis_url:
        raise ConfigurationError("CHAMBERLAB_REDIS_URL must be set to use the Celery worker")
    hard_limit_s = hard_time_limit_s(settings)
    return {
        "broker_url": settings.redis_url,
        "broker_connection_retry_on_startup": True,
        # Unacknowledged messages come back only after this long; it must
        # exceed the longest job, or a slow job would be delivered twice.
        "broker_transport_options": {"visibility_timeout": hard_limit_s + VISIBILITY_MARGIN_S},
        "task_serializer": "json",
        "result_serializer": "json",
        "accept_content": ["json"],
        "task_ignore_result": True,  # results live on the analysis_run row
        "task_acks_late": True,
        "task_reject_on_worker_lost": True,
        "worker_prefetch_multiplier": 1,
        "worker_cancel_long_running_tasks_on_connection_loss": True,
        "task_soft_time_limit": settings.job_time_limit_s,
        "task_time_limit": hard_limit_s,
        "task_default_queue": queues.analysis_queue,
        # The simulation queue is declared now so that its long jobs get workers of their own.
        "task_queues": (Queue(queues.analysis_queue), Queue(queues.simulation_queue)),
        "task_routes": {
            ANALYSIS_TASK: {"queue": queues.analysis_queue},
            SWEEP_TASK: {"queue": queues.analysis_queue},
        },
        "task_create_missing_queues": True,
        "beat_schedule": {
            "sweep-runs": {
                "task": SWEEP_TASK,
                "schedule": float(settings.sweeper_interval_s),
                "options": {"queue": queues.analysis_queue, "expires": settings.sweeper_interval_s},
            }
        },
        "timezone": "UTC",
        "enable_utc": True,
    }


def hard_time_limit_s(settings: Settings) -> int:
    """The soft limit lets a job record its failure; the hard limit kills it shortly after."""
    soft = settings.job_time_limit_s
    return soft + min(HARD_LIMIT_GRACE_MAX_S, max(HARD_LIMIT_GRACE_MIN_S, soft // 10))


def create_celery_app(settings: Settings, queues: QueueSettings | None = None) -> Celery:
    celery = Celery("chamberlab", include=["worker.tasks"])
    celery.conf.update(celery_config(settings, queues or QueueSettings()))
    return celery
