"""Queue and task names shared by the producer (the API) and the worker."""

from __future__ import annotations

from pydantic_settings import BaseSettings, SettingsConfigDict

ANALYSIS_TASK = "chamberlab.analyse_run"
SWEEP_TASK = "chamberlab.sweep"
SIMULATION_TASK = "simulation.run"


class QueueSettings(BaseSettings):
    """A prefix for the queue names, so that several deployments can share one Redis."""

    model_config = SettingsConfigDict(env_prefix="CHAMBERLAB_", extra="ignore")

    queue_prefix: str = ""

    @property
    def analysis_queue(self) -> str:
        return f"{self.queue_prefix}analysis"

    @property
    def simulation_queue(self) -> str:
        # The simulator's long patient-specific runs, so that they never hold up the
        # analyses queued behind them.
        return f"{self.queue_prefix}simulation"
