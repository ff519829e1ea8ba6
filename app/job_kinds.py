"""Every kind of background job, in one list.

The dispatcher, the sweeper, the Celery configuration and the worker's tasks are built
from ``JOB_KINDS``. A new kind of job is a module in its domain declaring its
``JobKind`` (see ``app/analysis/job.py``) and one entry here.
"""

from __future__ import annotations

from app.analysis.job import ANALYSIS_JOB
from app.planning.job import PLAN_JOB
from app.simulations.automatic import automatic_simulation
from app.simulations.job import SIMULATION_JOB

JOB_KINDS = (
    ANALYSIS_JOB.then(automatic_simulation),  # the simulation the site asks for, if any
    SIMULATION_JOB,
    PLAN_JOB,
)
