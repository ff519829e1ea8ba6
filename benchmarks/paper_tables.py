"""The source paper's Tables 2, 3 and 4 re-computed by the simulator, for the default model
and for each modelling variant of the validation study (docs/validation.md).

    .venv/bin/python -m benchmarks.paper_tables [--variants NAME,...] [--models linear,finite]
                                                [--workers 2] [--out results.json]
    .venv/bin/python -m benchmarks.paper_tables --report results.json

Table 2: the paper's case (E_m 25 kPa, E_s 0.25 MPa, k 15e-14 m²) over 50/80/100 mmHg,
u_eu from R_e at the end of each ramp. Table 3: μ by eq. 21 from the simulated undrained
drop at 50 mmHg for E_m 12.5/25/50 kPa × E_s 0.25/0.5 MPa. Table 4: the calibration
constant M that returns the simulated k through eq. 22, for those six × k 5/15/45e-14 m²,
one 180-s hold at 50 mmHg, with two read-outs: the model read-out (end of ramp to release)
and the paper's (METHOD.md section 5). Each case runs in its own process, ``--workers`` at
a time; ``--out`` keeps the raw numbers so that ``--report`` reprints the tables.
"""

from __future__ import annotations

import argparse
import itertools
import json
import multiprocessing
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from estimator.geometry import Geometry
from estimator.units import PA_PER_MMHG
from simulator.materials import Skin, Tissue
from simulator.physics import Physics
from simulator.protocol import Protocol
from simulator.readout import Readout
from simulator.simulation import Scenario, simulate

GEOMETRY = Geometry.from_inputs(re_mm=90.0, r0_mm=60.0, b_mm=30.0, chamber_width_mm=90.0)
E_M_KPA = (12.5, 25.0, 50.0)
E_S_MPA = (0.25, 0.5)
K_M2 = (5e-14, 15e-14, 45e-14)
PRESSURE_MMHG = 50.0
VISCOSITY_PA_S = 1e-3

# The paper's reference numbers. Table 2: u_eu [mm] from R_e (METHOD.md section 6). Table 3:
# the paper's μ, given as the u_eu [mm] that returns it through eq. 21 at 50 mmHg (the
# independent check's inversion, METHOD.md section 6). Table 4: only the numbers on record
# here: the range, the mean and the three values of E_m 12.5 / E_s 0.25.
TABLE2_U_EU_MM = {50.0: 4.1, 80.0: 6.2, 100.0: 7.6}
TABLE3_U_EU_MM = {
    (0.25, 12.5): 6.86,
    (0.25, 25.0): 4.12,
    (0.25, 50.0): 2.32,
    (0.5, 12.5): 5.32,
    (0.5, 25.0): 3.47,
    (0.5, 50.0): 2.09,
}
TABLE4_KNOWN_M = {(0.25, 12.5, 5e-14): 0.18, (0.25, 12.5, 15e-14): 0.18, (0.25, 12.5, 45e-14): 0.11}
TABLE4_RANGE = (0.11, 0.45)
TABLE4_MEAN = 0.29
M_WITHIN = 0.08
TABLE3_WITHIN = 0.10
TABLE2_WITHIN = 0.05

VARIANTS: dict[str, Physics] = {
    "default": Physics(),
    "dead load": Physics(load="dead"),
    "load edge 10 mm": Physics(load_edge_m=0.010),
    "bonded core": Physics(core="bonded"),
    "drained z = 0": Physics(base="drained"),
    "drained unloaded surface": Physics(drainage="end-and-unloaded-surface"),
    "skin sealed poroelastic": Physics(skin_fluid="sealed"),
    "skin permeable": Physics(skin_fluid="permeable"),
    "compressible water": Physics(fluid_bulk_modulus_pa=2.2e9),
    "Darcy in reference frame": Physics(darcy="reference"),
    "Kozeny-Carman": Physics(permeability="kozeny-carman"),
    "Holmes-Mow k=2": Physics(permeability="holmes-mow", holmes_mow_exponent=2.0),
    "Holmes-Mow k=1": Physics(permeability="holmes-mow", holmes_mow_exponent=1.0),
    "Kozeny-Carman, dead load": Physics(permeability="kozeny-carman", load="dead"),
}


@dataclass(frozen=True)
class StudyCase:
    variant: str
    model: str
    table: str  # "2" or "4"
    e_m_kpa: float
    e_s_mpa: float
    k_m2: float


def _readout_json(r: Readout, pressure_pa: float, k_m2: float) -> dict[str, float]:
    return {
        "u_eu_mm": r.u_eu_m * 1e3,
        "u_ed_mm": r.u_ed_m * 1e3,
        "m": r.calibration_constant(pressure_pa, GEOMETRY, k_m2, VISCOSITY_PA_S),
        "mu_kpa": r.shear_modulus_pa(pressure_pa, GEOMETRY) / 1e3,
    }


def scenario(case: StudyCase) -> Scenario:
    tissue = Tissue(
        youngs_modulus_pa=case.e_m_kpa * 1e3, poisson_ratio=0.33, permeability_m2=case.k_m2
    )
    pressures = tuple(TABLE2_U_EU_MM) if case.table == "2" else (PRESSURE_MMHG,)
    pause = 60.0 if case.table == "2" else 0.0
    return Scenario(
        GEOMETRY,
        tissue,
        Skin(case.e_s_mpa * 1e6),
        Protocol.standard(pressures, pause_s=pause),
        model=case.model,
        physics=VARIANTS[case.variant],
    )


def run(case: StudyCase) -> dict[str, Any]:
    start = time.perf_counter()
    out: dict[str, Any] = {"case": case.__dict__}
    try:
        result = simulate(scenario(case))
    except ValueError as error:  # a SimulatorError: the variant fails on this case
        return out | {"error": str(error), "wall_s": time.perf_counter() - start}
    out["cycles"] = [
        {
            "pressure_mmhg": c.hold.pressure_pa / PA_PER_MMHG,
            **{
                name: _readout_json(r, c.hold.pressure_pa, case.k_m2)
                for name, r in c.readouts.items()
            },
        }
        for c in result.cycles
    ]
    out["min_j"] = result.min_tissue_j
    out["warnings"] = list(result.warnings)
    out["wall_s"] = time.perf_counter() - start
    return out


def study_cases(variants: list[str], models: list[str]) -> list[StudyCase]:
    out = []
    for variant, model in itertools.product(variants, models):
        out.append(StudyCase(variant, model, "2", 25.0, 0.25, 15e-14))
        for e_s, e_m, k in itertools.product(E_S_MPA, E_M_KPA, K_M2):
            out.append(StudyCase(variant, model, "4", e_m, e_s, k))
    return out


def _key(case: dict[str, Any]) -> tuple[float, float, float]:
    return (case["e_s_mpa"], case["e_m_kpa"], case["k_m2"])


def report(results: list[dict[str, Any]]) -> str:
    """The three tables and the study summary, per variant and model."""
    lines = []
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in results:
        groups.setdefault((r["case"]["variant"], r["case"]["model"]), []).append(r)
    summary = [
        "| variant | model | Table 2 worst | Table 3 within 10 % | Table 4 M (ramp-end) "
        "mean, range | known 3 within ±0.08 | M(k=45)/M(k=5) |",
        "|---|---|---|---|---|---|---|",
    ]
    for (variant, model), group in groups.items():
        errors = [r for r in group if "error" in r]
        if errors:
            summary.append(f"| {variant} | {model} | fails: {errors[0]['error'][:80]} | | | | |")
            continue
        t2 = next(r for r in group if r["case"]["table"] == "2")
        t2_err = [
            c["ramp-end"]["u_eu_mm"] / TABLE2_U_EU_MM[c["pressure_mmhg"]] - 1 for c in t2["cycles"]
        ]
        t4 = {_key(r["case"]): r["cycles"][0] for r in group if r["case"]["table"] == "4"}
        t3_err = {
            (e_s, e_m): t4[(e_s, e_m, 15e-14)]["ramp-end"]["u_eu_mm"] / u - 1
            for (e_s, e_m), u in TABLE3_U_EU_MM.items()
        }
        mu_err = {
            key: _mu_error(t4[(*key, 15e-14)]["ramp-end"]["u_eu_mm"], u)
            for key, u in TABLE3_U_EU_MM.items()
        }
        m_ramp = {key: c["ramp-end"]["m"] for key, c in t4.items()}
        m_paper = {key: c["paper"]["m"] for key, c in t4.items()}
        known = sum(abs(m_ramp[key] - m) <= M_WITHIN for key, m in TABLE4_KNOWN_M.items())
        trend = statistics.median(
            m_ramp[(e_s, e_m, 45e-14)] / m_ramp[(e_s, e_m, 5e-14)]
            for e_s, e_m in itertools.product(E_S_MPA, E_M_KPA)
        )
        within3 = sum(abs(e) <= TABLE3_WITHIN for e in mu_err.values())
        summary.append(
            f"| {variant} | {model} | {100 * max(t2_err, key=abs):+.1f} % | {within3}/6 "
            f"(worst {100 * max(mu_err.values(), key=abs):+.1f} %) | "
            f"{statistics.mean(m_ramp.values()):.2f}, {min(m_ramp.values()):.2f}–"
            f"{max(m_ramp.values()):.2f} | {known}/3 | {trend:.2f} |"
        )
        lines += [
            f"### {variant}, {model} model",
            "",
            "Table 2 u_eu [mm] (ramp-end): "
            + ", ".join(
                f"{c['pressure_mmhg']:.0f} mmHg {c['ramp-end']['u_eu_mm']:.3f} "
                f"(paper {TABLE2_U_EU_MM[c['pressure_mmhg']]})"
                for c in t2["cycles"]
            ),
            "",
            "| E_s [MPa] | E_m [kPa] | u_eu [mm] | paper | μ₂₁ error | "
            "M k=5 | M k=15 | M k=45 | M (paper read-out) k=5/15/45 |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for e_s, e_m in itertools.product(E_S_MPA, E_M_KPA):
            c15 = t4[(e_s, e_m, 15e-14)]["ramp-end"]
            lines.append(
                f"| {e_s} | {e_m} | {c15['u_eu_mm']:.2f} | {TABLE3_U_EU_MM[(e_s, e_m)]} | "
                f"{100 * mu_err[(e_s, e_m)]:+.1f} % | "
                + " | ".join(f"{m_ramp[(e_s, e_m, k)]:.3f}" for k in K_M2)
                + " | "
                + " / ".join(f"{m_paper[(e_s, e_m, k)]:.3f}" for k in K_M2)
                + " |"
            )
        lines.append("")
        del t3_err
    known_text = ", ".join(
        f"E_s {e_s} E_m {e_m} k {k / 1e-14:.0f}e-14: {m}"
        for (e_s, e_m, k), m in TABLE4_KNOWN_M.items()
    )
    header = [
        f"Paper: Table 4 M range {TABLE4_RANGE[0]}–{TABLE4_RANGE[1]}, mean {TABLE4_MEAN}; "
        f"known values {known_text}",
        "",
        *summary,
        "",
    ]
    return "\n".join(header + lines)


def _mu_error(u_eu_mm: float, paper_u_eu_mm: float) -> float:
    from estimator.tube import shear_modulus_eq21

    p = PRESSURE_MMHG * PA_PER_MMHG
    R_e, r_0 = GEOMETRY.outer_radius_m, GEOMETRY.core_radius_m
    ours = shear_modulus_eq21(p, R_e, r_0, R_e - u_eu_mm * 1e-3)
    paper = shear_modulus_eq21(p, R_e, r_0, R_e - paper_u_eu_mm * 1e-3)
    return float(ours / paper - 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", help=f"comma-separated, of: {', '.join(VARIANTS)}")
    parser.add_argument("--models", default="linear,finite")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", help="write the raw results (JSON) here")
    parser.add_argument("--report", help="print the tables of saved results instead")
    args = parser.parse_args()
    if args.report:
        with open(args.report, encoding="utf-8") as handle:
            print(report(json.load(handle)))
        return
    variants = args.variants.split(",") if args.variants else list(VARIANTS)
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        parser.error(f"unknown variants: {', '.join(unknown)}")
    results = run_all(
        run, study_cases(variants, args.models.split(",")), args.workers, _progress, args.out
    )
    print(report(results))


def _progress(result: dict[str, Any]) -> str:
    t = result["case"]
    return (
        f"{t['variant']:>28} {t['model']:>6} table {t['table']} E_m {t['e_m_kpa']:4.1f} "
        f"E_s {t['e_s_mpa']:.2f} k {t['k_m2']:.0e}: {result['wall_s']:.1f} s"
    )


def run_all(
    function: Callable[[Any], dict[str, Any]],
    todo: list[Any],
    workers: int,
    describe: Callable[[dict[str, Any]], str],
    out: str | None,
) -> list[dict[str, Any]]:
    """``function`` over ``todo`` in ``workers`` fresh processes, printing ``describe`` of each
    result as it comes, and the raw results written to ``out`` (JSON) when given, after
    every result, so that a long run stopped part-way keeps what it finished."""
    results = []
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        for result in pool.imap(function, todo):
            results.append(result)
            print(describe(result), flush=True)
            if out:
                with open(out, "w", encoding="utf-8") as handle:
                    json.dump(results, handle)
    return results


if __name__ == "__main__":
    main()
