"""The plan job: every regimen of a plan predicted on the patient's tissue, at the tissue's
k and at both ends of its interval (the volume range).

``compute`` is the plain job function that the runner calls between the claim and the
write of the result.
"""

from __future__ import annotations

from typing import Any

from app.core.config import Settings
from app.jobs.kind import JobContext, JobKind, Progress, TimeLimits
from app.jobs.runner import load_rows, run_claimed
from app.planning import service as plans
from app.planning.models import TreatmentPlan
from estimator.geometry import Geometry
from estimator.units import M_PER_MM, PA_PER_MMHG
from simulator.errors import SimulatorError
from simulator.materials import Tissue
from simulator.prediction import M3_PER_ML, Prediction, predict
from simulator.regimen import Chamber, Regimen
from simulator.simulation import Scenario
from simulator.version import __version__

POISSON_RATIO = Tissue().poisson_ratio  # the model's drained ν (METHOD.md section 6)
PLAN_TIME_LIMIT_S = 3600
CURVE_POINTS = 200  # of the cumulative volume curve kept for the chart


def regimen_of(inputs: dict[str, Any]) -> Regimen:
    """A regimen request (SI inside from here)."""
    return Regimen(
        tuple(
            Chamber(c["width_mm"] * M_PER_MM, c["pressure_mmhg"] * PA_PER_MMHG)
            for c in inputs["chambers"]
        ),
        mode=inputs["mode"],
        inflation_s=inputs["inflation_s"],
        hold_s=inputs["hold_s"],
        deflation_s=inputs["deflation_s"],
        pause_s=inputs["pause_s"],
        session_s=60.0 * inputs["session_min"],
    )


def tissue_of(mu_kpa: float, k_m2: float) -> Tissue:
    """The tissue of μ and k: E = 2 μ (1 + ν) at the model's ν (METHOD.md section 6)."""
    return Tissue(youngs_modulus_pa=2e3 * mu_kpa * (1 + POISSON_RATIO), permeability_m2=k_m2)


def _curve(prediction: Prediction) -> dict[str, list[float]]:
    t, v = prediction.cumulative_expressed()
    step = max(1, len(t) // CURVE_POINTS)
    keep = list(range(0, len(t), step))
    if keep[-1] != len(t) - 1:
        keep.append(len(t) - 1)
    return {
        "t_min": [float(t[i]) / 60.0 for i in keep],
        "volume_ml": [float(v[i]) / M3_PER_ML for i in keep],
    }


def regimen_result(name: str, regimen: Regimen, predictions: list[Prediction]) -> dict[str, Any]:
    """One regimen's numbers: at the tissue's k (the first prediction), and the volume at
    the interval's two ends (the others)."""
    nominal, *ends = predictions
    volumes = sorted(p.expressed_per_session_m3 / M3_PER_ML for p in ends)
    pressure_time = sum(c.pressure_pa for c in regimen.chambers) / PA_PER_MMHG
    pressure_time *= regimen.hold_s * regimen.cycles_in_session
    details = nominal.to_json()
    return {
        "name": name,
        "volume_ml_per_session": details["volume_ml_per_session"],
        "volume_ml_per_session_range": volumes,
        "volume_ml_per_cycle": details["volume_ml_per_cycle"],
        "cycles_simulated": nominal.cycles_simulated,
        "cycles_in_session": nominal.cycles_in_session,
        "peak_pore_pressure_kpa": details["peak_pore_pressure_kpa"],
        "drainage_time_constant_s": details["drainage_time_constant_s"],
        "wall_s": sum(p.result.wall_s for p in predictions),
        "volume_ml_per_mmhg_s": nominal.expressed_per_session_m3 / M3_PER_ML / pressure_time,
        "hold_share_of_steady": details["hold_share_of_steady"],
        "drainage_note": details["drainage_note"],
        "steady": nominal.steady,
        "cumulative": _curve(nominal),
        "details": details,
    }


def compute(plan_id: int, context: JobContext, progress: Progress | None = None) -> dict[str, Any]:
    """Every regimen of plan ``plan_id`` at the tissue's k and its interval's ends."""
    row = load_rows(
        context, f"loading plan {plan_id}", lambda session: session.get_one(TreatmentPlan, plan_id)
    )
    tissue, inputs = row.tissue, row.inputs
    geometry = Geometry(**tissue["geometry"])
    low, high = tissue["k_range_m2"]
    ks = (tissue["k_m2"], low, high)
    regimens = inputs["regimens"]
    runs, done = len(regimens) * len(ks), 0
    results = []
    for request in regimens:
        regimen = regimen_of(request)
        predictions: list[Prediction] = []
        for k in ks:
            scenario = Scenario(
                geometry,
                tissue=tissue_of(tissue["mu_kpa"], k),
                regimen=regimen,
                model=inputs["model"],
                mesh=inputs["mesh"],
            )

            def report(fraction: float, before: int = done) -> None:
                if progress is not None:
                    progress((before + fraction) / runs)

            predictions.append(predict(scenario, progress=report))
            done += 1
        results.append(regimen_result(request["name"], regimen, predictions))
    return {"model_version": __version__, "regimens": results}


def plan_limits(_settings: Settings) -> TimeLimits:
    return TimeLimits.with_grace(PLAN_TIME_LIMIT_S)


PLAN_JOB = JobKind(
    name="plan",
    noun="plan",
    activity="planning",
    task="plan.run",
    queue="simulation",  # long finite-element runs: the simulation workers
    lifecycle=plans.LIFECYCLE,
    compute=compute,
    record_success=plans.record_success,
    final_errors=(SimulatorError,),
    too_long="the plan took longer than its time limit",
    version={"model_version": __version__},
    time_limits=plan_limits,
)


def plan_run(plan_id: int, context: JobContext) -> str | None:
    """Claim, compute and store plan ``plan_id``; its final status, or None if it was not
    queued (a second delivery)."""
    return run_claimed(PLAN_JOB, plan_id, context)
