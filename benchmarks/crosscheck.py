"""Cross-check of the simulator against the independent NGSolve engine (benchmarks/independent)
on the source paper's cases: the Table 2 case over its three cycles and the 18 Table 4 cases
(one 180-s hold at 50 mmHg), both models, read the same way (u_eu from R_e at the end of the
ramp, u_ed from there to the release, M by eq. 22).

    .venv/bin/python -m benchmarks.crosscheck [--models linear,finite] [--cases N]
                                              [--workers 2] [--out results.json]

Printed: one row per case and model with both engines' u_eu, u_ed and M and their relative
differences; last, the largest relative difference over every row, for the linear model
(the 2 % target) and for the finite one. The two engines share no code: other meshes
(structured against netgen's unstructured triangles), other weak forms and Newton
iterations, other time grids.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from dataclasses import dataclass
from typing import Any

from benchmarks.paper_tables import E_M_KPA, E_S_MPA, GEOMETRY, K_M2, TABLE2_U_EU_MM, run_all

PRESSURE_MMHG = 50.0
TARGET = 0.02


@dataclass(frozen=True)
class Case:
    model: str
    e_m_kpa: float
    e_s_mpa: float
    k_m2: float
    pressures: tuple[float, ...]
    pause_s: float

    def label(self) -> str:
        cycles = "/".join(f"{p:.0f}" for p in self.pressures)
        return (
            f"{self.model:>6} E_m {self.e_m_kpa:4.1f} E_s {self.e_s_mpa:.2f} "
            f"k {self.k_m2 / 1e-14:2.0f}e-14 @ {cycles} mmHg"
        )


def _m(u_eu_m: float, u_ed_m: float, pressure_mmhg: float, k_m2: float) -> float:
    from simulator.readout import Readout

    readout = Readout(
        "ramp-end", 2 * 3.141592653589793 * u_eu_m, 2 * 3.141592653589793 * u_ed_m, 180.0
    )
    return readout.calibration_constant(pressure_mmhg * 133.322, GEOMETRY, k_m2, 1e-3)


def simulator_side(case: Case) -> list[tuple[float, float]]:
    from simulator.materials import Skin, Tissue
    from simulator.protocol import Protocol
    from simulator.simulation import Scenario, simulate

    tissue = Tissue(youngs_modulus_pa=case.e_m_kpa * 1e3, permeability_m2=case.k_m2)
    result = simulate(
        Scenario(
            GEOMETRY,
            tissue,
            Skin(case.e_s_mpa * 1e6),
            Protocol.standard(case.pressures, pause_s=case.pause_s),
            model=case.model,
        )
    )
    return [(c.readouts["ramp-end"].u_eu_m, c.readouts["ramp-end"].u_ed_m) for c in result.cycles]


def independent_side(case: Case) -> list[tuple[float, float]]:
    from benchmarks.independent.problems import ChamberCase, ramp_end_readout, run_chamber

    chamber = ChamberCase(
        youngs_modulus_pa=case.e_m_kpa * 1e3,
        permeability_m2=case.k_m2,
        skin_modulus_pa=case.e_s_mpa * 1e6,
    )
    run, holds = run_chamber(chamber, case.pressures, case.model, pause_s=case.pause_s)
    return [ramp_end_readout(run, hold) for hold in holds]


def compare(case: Case) -> dict[str, Any]:
    start = time.perf_counter()
    ours = simulator_side(case)
    middle = time.perf_counter()
    theirs = independent_side(case)
    rows = []
    for pressure, (a_eu, a_ed), (b_eu, b_ed) in zip(case.pressures, ours, theirs, strict=True):
        m_a, m_b = _m(a_eu, a_ed, pressure, case.k_m2), _m(b_eu, b_ed, pressure, case.k_m2)
        rows.append(
            {
                "pressure_mmhg": pressure,
                "simulator": {"u_eu_mm": a_eu * 1e3, "u_ed_mm": a_ed * 1e3, "m": m_a},
                "independent": {"u_eu_mm": b_eu * 1e3, "u_ed_mm": b_ed * 1e3, "m": m_b},
            }
        )
    return {
        "case": case.__dict__,
        "rows": rows,
        "simulator_s": middle - start,
        "independent_s": time.perf_counter() - middle,
    }


def cases(models: list[str]) -> list[Case]:
    out = []
    for model in models:
        out.append(Case(model, 25.0, 0.25, 15e-14, tuple(TABLE2_U_EU_MM), 60.0))
        for e_s, e_m, k in itertools.product(E_S_MPA, E_M_KPA, K_M2):
            out.append(Case(model, e_m, e_s, k, (PRESSURE_MMHG,), 0.0))
    return out


def differences(row: dict[str, Any]) -> dict[str, float]:
    a, b = row["simulator"], row["independent"]
    return {name: a[name] / b[name] - 1 for name in ("u_eu_mm", "u_ed_mm", "m")}


def table(results: list[dict[str, Any]]) -> str:
    lines = [
        f"{'case':<48} {'P':>4}  {'u_eu sim / NGSolve [mm]':>24} {'Δ':>7}  "
        f"{'u_ed sim / NGSolve [mm]':>24} {'Δ':>7}  {'M sim / NGSolve':>16} {'Δ':>7}"
    ]
    worst: dict[str, tuple[float, str]] = {}
    for result in results:
        case = Case(**{**result["case"], "pressures": tuple(result["case"]["pressures"])})
        for row in result["rows"]:
            a, b, d = row["simulator"], row["independent"], differences(row)
            lines.append(
                f"{case.label():<48} {row['pressure_mmhg']:4.0f}  "
                f"{a['u_eu_mm']:11.4f} / {b['u_eu_mm']:.4f} {100 * d['u_eu_mm']:+6.2f}%  "
                f"{a['u_ed_mm']:11.4f} / {b['u_ed_mm']:.4f} {100 * d['u_ed_mm']:+6.2f}%  "
                f"{a['m']:7.3f} / {b['m']:.3f} {100 * d['m']:+6.2f}%"
            )
            for name, value in d.items():
                label = f"{name} of {case.label().strip()} (cycle at {row['pressure_mmhg']:.0f})"
                if abs(value) > abs(worst.get(case.model, (0.0, ""))[0]):
                    worst[case.model] = (value, label)
    for model, (value, label) in worst.items():
        verdict = f" (target ≤ {100 * TARGET:g} %)" if model == "linear" else ""
        lines.append(
            f"largest relative difference, {model} model: {100 * value:+.2f} %{verdict}: {label}"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", default="linear,finite")
    parser.add_argument("--cases", type=int, help="only the first N cases per model")
    parser.add_argument(
        "--only-k-m2", type=float, help="only the Table 4 cases of this k (and the Table 2 case)"
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", help="write the raw results (JSON) here")
    parser.add_argument("--report", help="print the table of saved results (comma-separated files)")
    parser.add_argument(
        "--skip-saved", help="leave out the cases already in this results file (a resumed run)"
    )
    args = parser.parse_args()
    if args.report:
        saved = []
        for name in args.report.split(","):
            with open(name, encoding="utf-8") as handle:
                saved += json.load(handle)
        print(table(saved))
        return
    models = args.models.split(",")
    todo = [c for model in models for c in cases([model])[: args.cases]]
    if args.only_k_m2 is not None:
        todo = [c for c in todo if len(c.pressures) > 1 or abs(c.k_m2 / args.only_k_m2 - 1) < 1e-6]
    if args.skip_saved:
        with open(args.skip_saved, encoding="utf-8") as handle:
            saved = [
                Case(**{**r["case"], "pressures": tuple(r["case"]["pressures"])})
                for r in json.load(handle)
            ]
        todo = [c for c in todo if c not in saved]
    print(table(run_all(compare, todo, args.workers, _progress, args.out)))


def _progress(result: dict[str, Any]) -> str:
    case = Case(**{**result["case"], "pressures": tuple(result["case"]["pressures"])})
    return (
        f"done {case.label()} (simulator {result['simulator_s']:.0f} s, "
        f"NGSolve {result['independent_s']:.0f} s)"
    )


if __name__ == "__main__":
    main()
