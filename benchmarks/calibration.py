"""Calibration accuracy benchmark: μ and k from simulated noisy recordings, estimated the standard
way (M = 0.3, skin neglected) and calibrated by the simulator (METHOD.md sections 4–6).

    .venv/bin/python -m benchmarks.calibration [--cases N] [--geometry paper|small|both]
                                               [--user-skin-mpa E] [--truth-mesh LEVEL]

The test set is METHOD.md section 6's grid, E_m 12.5 / 25 / 50 kPa × E_s 0.25 / 0.5 MPa ×
k 5 / 15 / 45e-14 m², on two geometries (the paper's R_e 90 / R_0 60 mm, and R_e 70 /
R_0 55 mm), each simulated with the finite-deformation model over the standard protocol and
dressed with the estimator's gauge artefacts (pulse, noise, wander, drift, motion spikes;
a different seed per case). The estimator and the calibration see only what they would see
in the clinic: the noisy recording, the geometry, and the skin stiffness the user gives
(by default the case's true E_s; ``--user-skin-mpa`` gives every case the same value).
The calibration runs on the model and mesh that made the recordings unless
``--truth-mesh`` makes these on another mesh.
"""

from __future__ import annotations

import argparse
import itertools
import time
from dataclasses import dataclass

import numpy as np

from estimator.analysis import analyze
from estimator.errors import EstimatorError
from estimator.synthetic import DemoParameters
from simulator.calibration import calibrate
from simulator.errors import SimulatorError
from simulator.materials import Skin, Tissue
from simulator.replay import TISSUE_POISSON_RATIO
from simulator.simulation import Scenario
from simulator.synthetic import simulate_demo

GEOMETRIES_MM = {"paper": (90.0, 60.0), "small": (70.0, 55.0)}
E_M_KPA = (12.5, 25.0, 50.0)
E_S_MPA = (0.25, 0.5)
K_M2 = (5e-14, 15e-14, 45e-14)
K_WITHIN = 0.15
MU_WITHIN = 0.05
TARGET_CALIBRATION_S = 180.0


@dataclass(frozen=True)
class Case:
    geometry: str
    e_m_kpa: float
    e_s_mpa: float
    k_m2: float
    seed: int

    @property
    def mu_kpa(self) -> float:
        return self.e_m_kpa / (2.0 * (1.0 + TISSUE_POISSON_RATIO))

    def label(self) -> str:
        return (
            f"{self.geometry:>5} E_m {self.e_m_kpa:4.1f} kPa E_s {self.e_s_mpa:.2f} MPa "
            f"k {self.k_m2 / 1e-14:2.0f}e-14"
        )


@dataclass(frozen=True)
class Outcome:
    case: Case
    standard_mu: float  # relative errors
    standard_k: float | None
    calibrated_mu: float | None
    calibrated_k: float | None
    iterations: int
    truth_s: float
    calibration_s: float
    failure: str | None


def cases(geometries: list[str]) -> list[Case]:
    grid = itertools.product(geometries, E_M_KPA, E_S_MPA, K_M2)
    return [Case(g, e, s, k, seed) for seed, (g, e, s, k) in enumerate(grid)]


def run(case: Case, user_skin_mpa: float | None, truth_mesh: str) -> Outcome:
    outer, core = GEOMETRIES_MM[case.geometry]
    params = DemoParameters(
        outer_radius_mm=outer,
        core_radius_mm=core,
        shear_modulus_kpa=case.mu_kpa,
        permeability_m2=case.k_m2,
        seed=case.seed,
    )
    tissue = Tissue(
        youngs_modulus_pa=case.e_m_kpa * 1e3,
        poisson_ratio=TISSUE_POISSON_RATIO,
        permeability_m2=case.k_m2,
    )
    base = Scenario(params.geometry, tissue, Skin(case.e_s_mpa * 1e6), mesh=truth_mesh)
    start = time.perf_counter()
    recording, _ = simulate_demo(params, base)
    truth_s = time.perf_counter() - start
    analysis = analyze(recording, params.geometry)
    mu_true, k_true = tissue.shear_modulus_pa, case.k_m2
    standard_k = analysis.result.k_m2
    standard = (analysis.result.mu_pa / mu_true - 1, _relative(standard_k, k_true))
    user_skin = Skin((user_skin_mpa or case.e_s_mpa) * 1e6)
    start = time.perf_counter()
    try:
        c = calibrate(analysis, recording, skin=user_skin)
    except (SimulatorError, EstimatorError) as error:
        spent = time.perf_counter() - start
        return Outcome(case, *standard, None, None, 0, truth_s, spent, str(error))
    return Outcome(
        case,
        *standard,
        c.mu_pa / mu_true - 1,
        _relative(c.k_m2, k_true),
        len(c.steps),
        truth_s,
        c.wall_s,
        None if c.converged else "not converged in 6 iterations",
    )


def _relative(value: float | None, truth: float) -> float | None:
    return None if value is None else value / truth - 1


def _percent(value: float | None) -> str:
    return "   n.d." if value is None else f"{100 * value:+6.1f}%"


def line(o: Outcome) -> str:
    note = f"  [{o.failure}]" if o.failure else ""
    return (
        f"{o.case.label()}  standard μ {_percent(o.standard_mu)} k {_percent(o.standard_k)}"
        f"  calibrated μ {_percent(o.calibrated_mu)} k {_percent(o.calibrated_k)}"
        f"  ({o.iterations} it, truth {o.truth_s:.0f} s, calibration {o.calibration_s:.0f} s)"
        f"{note}"
    )


def summary(name: str, mu: list[float | None], k: list[float | None]) -> tuple[str, float]:
    """Median and worst |relative error| over the cases where a value was determined, how
    many were not, and the shares within 15 % (k) and 5 % (μ), where a value not
    determined counts as a miss; returns the text and the share for k."""

    def errors(values: list[float | None]) -> tuple[str, np.ndarray]:
        found = np.array([abs(v) for v in values if v is not None])
        missing = len(values) - found.size
        text = f"median {100 * np.median(found):5.1f} %, worst {100 * np.max(found):5.1f} %"
        return text + (f" (not determinable in {missing})" if missing else ""), found

    k_text, k_found = errors(k)
    mu_text, mu_found = errors(mu)
    k_share = float(np.count_nonzero(k_found <= K_WITHIN) / len(k))
    mu_share = float(np.count_nonzero(mu_found <= MU_WITHIN) / len(mu))
    return (
        f"{name:>10}: k {k_text}, within 15 %: {100 * k_share:3.0f} % of cases;  "
        f"μ {mu_text}, within 5 %: {100 * mu_share:3.0f} % of cases"
    ), k_share


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, help="run only the first N cases of the grid")
    parser.add_argument(
        "--geometry", choices=("paper", "small", "both"), default="both", help="default both"
    )
    parser.add_argument(
        "--user-skin-mpa", type=float, help="skin stiffness the user gives (default: the true E_s)"
    )
    parser.add_argument(
        "--truth-mesh",
        choices=("coarse", "default", "fine"),
        default="default",
        help="mesh of the simulations that make the recordings (default: default)",
    )
    args = parser.parse_args()
    geometries = list(GEOMETRIES_MM) if args.geometry == "both" else [args.geometry]
    selected = cases(geometries)[: args.cases]
    outcomes = []
    for case in selected:
        outcomes.append(run(case, args.user_skin_mpa, args.truth_mesh))
        print(line(outcomes[-1]), flush=True)
    calibrated_share, standard_share = summary_print(outcomes)
    calibration_s = [o.calibration_s for o in outcomes]
    print(
        f"wall time per calibration: median {np.median(calibration_s):.0f} s, worst "
        f"{np.max(calibration_s):.0f} s (target ≤ {TARGET_CALIBRATION_S:.0f} s); per recording "
        f"simulated: median {np.median([o.truth_s for o in outcomes]):.0f} s"
    )
    print(
        f"calibrated: k within 15 % in {100 * calibrated_share:.0f} % of cases "
        f"(standard method: {100 * standard_share:.0f} %)"
    )


def summary_print(outcomes: list[Outcome]) -> tuple[float, float]:
    """Print both methods' summaries; the shares of cases with k within 15 % (calibrated,
    standard)."""
    text, standard = summary(
        "standard", [o.standard_mu for o in outcomes], [o.standard_k for o in outcomes]
    )
    print(text)
    text, calibrated = summary(
        "calibrated", [o.calibrated_mu for o in outcomes], [o.calibrated_k for o in outcomes]
    )
    print(text)
    return calibrated, standard


if __name__ == "__main__":
    main()
