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
from app.simulations.parameters import WALL_TIME_S
from worker.queues import ANALYSIS_TASK, SIMULATION_TASK, SWEEP_TASK, QueueSettings

# Unacknowledged messages are redelivered only this long after the hard time limit.
VISIBILITY_MARGIN_S = 60
# Between the soft limit (the job records its failure) and the hard one (it is killed).
HARD_LIMIT_GRACE_MIN_S = 2
HARD_LIMIT_GRACE_MAX_S = 30
# Bounds on how long a publish may wait for the broker (a refused connection fails at once).
# The read timeout is for publishers only: a worker whose acknowledgement timed out
# against a hung broker stopped consuming for good, while one that waits resumes with it.
BROKER_CONNECT_TIMEOUT_S = 2
PUBLISHER_SOCKET_TIMEOUT_S = 3
# A simulation stops itself at its wall-time limit; its task's soft limit adds the
# re-analysis, the set-up and the writes, its hard limit the usual grace.
SIMULATION_OVERHEAD_S = 120
PUBLISH_RETRY_POLICY = {
    "max_retries": 0,
    "interval_start": 0,
    "interval_step": 0.5,
    "interval_max": 0.5,
}


def celery_config(settings: Settings, queues: QueueSettings, *, publisher: bool = False) -> dict:
    """Celery settings derived from the service's settings; ``publisher`` for an app that
    only sends tasks (the API's dispatcher), whose every wait on the broker is bounded."""
    if not settings.redis_url:
        raise ConfigurationError("CHAMBERLAB_REDIS_URL must be set to use the Celery worker")
    longest_job_s = max(hard_time_limit_s(settings), simulation_time_limits_s()[1])
    return {
        "broker_url": settings.redis_url,
        "broker_connection_retry_on_startup": True,
        # A worker keeps reconnecting to a broker that went away, however long it is gone.
        "broker_connection_retry": True,
        "broker_connection_max_retries": None,
        "broker_connection_timeout": BROKER_CONNECT_TIMEOUT_S,
        "broker_transport_options": {
            # Unacknowledged messages come back only after this long; it must
            # exceed the longest job (a simulation), or a slow job would be delivered twice.
            "visibility_timeout": longest_job_s + VISIBILITY_MARGIN_S,
            "socket_connect_timeout": BROKER_CONNECT_TIMEOUT_S,
            **({"socket_timeout": PUBLISHER_SOCKET_TIMEOUT_S} if publisher else {}),
        },
        # An upload must not wait long for a broker that is down: its run stays
        # queued in the database and the sweeper sends it once the broker is back.
        "task_publish_retry": True,
        "task_publish_retry_policy": PUBLISH_RETRY_POLICY,
        "task_serializer": "json",
        "result_serializer": "json",
        "accept_content": ["json"],
        "task_ignore_result": True,  # results live on the analysis_run row
        "task_acks_late": True,
        "task_reject_on_worker_lost": True,
        "worker_prefetch_multiplier": 1,
        "worker_cancel_long_running_tasks_on_connection_loss": True,
        "task_soft_time_limit": settings.job_time_limit_s,
        "task_time_limit": hard_time_limit_s(settings),
        "task_default_queue": queues.analysis_queue,
        # Simulations have a queue of their own, so that their long jobs get their own workers.
        "task_queues": (Queue(queues.analysis_queue), Queue(queues.simulation_queue)),
        "task_routes": {
            ANALYSIS_TASK: {"queue": queues.analysis_queue},
            SIMULATION_TASK: {"queue": queues.simulation_queue},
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


def simulation_time_limits_s() -> tuple[int, int]:
    """(soft, hard) time limits of a simulation task."""
    soft = int(WALL_TIME_S) + SIMULATION_OVERHEAD_S
    return soft, soft + HARD_LIMIT_GRACE_MAX_S


def create_celery_app(
    settings: Settings, queues: QueueSettings | None = None, *, publisher: bool = False
) -> Celery:
    celery = Celery("chamberlab", include=["worker.tasks"])
    celery.conf.update(celery_config(settings, queues or QueueSettings(), publisher=publisher))
    return celery
