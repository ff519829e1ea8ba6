"""Planner benchmark: a 45-minute session of a 4-chamber sequential regimen on the default
mesh, both models, against the planner's targets.

    .venv/bin/python -m benchmarks.planner [--repeat N] [--session-min M]

The regimen: four 60-mm chambers distal to proximal at 60, 55, 50 and 45 mmHg, each
inflated over 5 s and held 30 s, all deflated over 5 s, then a 30-s pause; the paper's
tissue and limb (METHOD.md section 6). The prediction stops at a periodic steady state
when the cycles reach one and simulates the whole session otherwise.

Each model runs in a fresh process, and beside it the chamber test of benchmarks/simulator.py
(the paper's 3-cycle protocol) in another: their ratio carries the planner's time over to
a machine where the chamber test's time is known. Printed per model: wall time against
the target, the
cycles simulated of the session's, steps and Newton iterations, the shares of the wall time
spent assembling and in linear algebra, and the ratio of the wall time to the
linear-algebra floor (one factorisation plus one solve per solve performed, as
benchmarks/simulator.py prints it), with the load average beside: the machine is shared,
so compare runs side by side.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os

from estimator.geometry import Geometry
from estimator.units import M_PER_MM, PA_PER_MMHG
from simulator.prediction import predict
from simulator.regimen import Chamber, Regimen
from simulator.simulation import Scenario

TARGET_S = {"finite": 60.0, "linear": 10.0}
PRESSURES_MMHG = (60.0, 55.0, 50.0, 45.0)


def regimen(session_min: float) -> Regimen:
    return Regimen(
        tuple(Chamber(60.0 * M_PER_MM, p * PA_PER_MMHG) for p in PRESSURES_MMHG),
        mode="sequential",
        inflation_s=5.0,
        hold_s=30.0,
        deflation_s=5.0,
        pause_s=30.0,
        session_s=60.0 * session_min,
    )


def run(model: str, session_min: float) -> dict:
    geometry = Geometry.from_inputs(re_mm=90.0, r0_mm=60.0, b_mm=30.0, chamber_width_mm=90.0)
    load_before = os.getloadavg()[0]
    prediction = predict(Scenario(geometry, regimen=regimen(session_min), model=model))
    result = prediction.result
    s = result.stats
    per_factorisation = s.factorisation_s / max(s.factorisations, 1)
    per_solve = s.solve_s / max(s.solves, 1)
    floor = (per_factorisation + per_solve) * s.solves
    return {
        "model": model,
        "wall_s": result.wall_s,
        "cycles": prediction.cycles_simulated,
        "session_cycles": prediction.cycles_in_session,
        "steady": prediction.steady,
        "dofs": result.dofs,
        "steps": result.steps,
        "newton": s.newton_iterations,
        "factorisations": s.factorisations,
        "assembly": s.assembly_s / result.wall_s,
        "linear_algebra": (s.factorisation_s + s.solve_s) / result.wall_s,
        "floor_ratio": result.wall_s / floor,
        "volume_ml": prediction.expressed_per_session_m3 * 1e6,
        "balance": prediction.mass_balance_error,
        "load": (load_before, os.getloadavg()[0]),
    }


def chamber_test(model: str) -> float:
    """Wall time of the paper's chamber test (benchmarks/simulator.py's run)."""
    from simulator.simulation import simulate

    geometry = Geometry.from_inputs(re_mm=90.0, r0_mm=60.0, b_mm=30.0, chamber_width_mm=90.0)
    return simulate(Scenario(geometry, model=model)).wall_s


def report(r: dict) -> str:
    steady = "periodic steady state" if r["steady"] else "no periodic steady state"
    return (
        f"{r['model']:>6}: {r['wall_s']:6.2f} s (target ≤ {TARGET_S[r['model']]:g} s)  "
        f"{r['cycles']} of {r['session_cycles']} cycles simulated ({steady}), "
        f"{r['dofs']} unknowns, {r['steps']} steps, {r['newton']} Newton iterations, "
        f"{r['factorisations']} factorisations\n"
        f"        assembly {100 * r['assembly']:.0f} %, linear algebra "
        f"{100 * r['linear_algebra']:.0f} %, wall time / linear-algebra floor "
        f"{r['floor_ratio']:.2f}, {r['volume_ml']:.1f} mL per session, mass balance "
        f"{r['balance']:.1e}, load average {r['load'][0]:.1f} → {r['load'][1]:.1f}\n"
        f"        the chamber test beside it: {r['chamber_test_s']:.2f} s, ratio "
        f"{r['wall_s'] / r['chamber_test_s']:.1f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs per model (default 1)")
    parser.add_argument("--session-min", type=float, default=45.0, help="session length")
    args = parser.parse_args()
    context = multiprocessing.get_context("spawn")
    print(f"{os.cpu_count()} cores", flush=True)
    for _ in range(args.repeat):
        for model in ("linear", "finite"):
            with context.Pool(1) as pool:
                r = pool.apply(run, (model, args.session_min))
            with context.Pool(1) as pool:
                r["chamber_test_s"] = pool.apply(chamber_test, (model,))
            print(report(r), flush=True)


if __name__ == "__main__":
    main()
