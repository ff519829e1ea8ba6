"""The readable table that ``chamberlab analyze`` prints without ``--json``."""

from __future__ import annotations

from estimator.analysis import AnalysisResult

HEADER = (
    f"{'cycle':>5} {'P mmHg':>7} {'ΔC_u mm':>8} {'ΔC_d mm':>8} {'creep':>6} {'χ':>6} "
    f"{'μ21 kPa':>8} {'μ20 kPa':>8} {'k m²':>9}  flags"
)


def format_table(result: AnalysisResult, source: str) -> str:
    """Per-cycle table, headline μ and k (or why k is not determinable), warnings."""
    rec = result.recording
    lines = [
        f"{source}: {rec['samples']} samples, {rec['duration_s']:.0f} s at "
        f"{rec['sampling_hz']:.0f} Hz",
        "",
        HEADER,
    ]
    for c in result.cycles:
        s = c.split
        k = f"{c.k_m2:9.2e}" if c.k_m2 is not None else f"{'—':>9}"
        lines.append(
            f"{c.hold.index + 1:>5} {c.hold.pressure_mmhg:7.1f} "
            f"{s.delta_c_undrained_m * 1e3:8.2f} {s.delta_c_drained_m * 1e3:8.2f} "
            f"{'yes' if s.creep_detected else 'no':>6} {c.chi:6.3f} {c.mu_pa / 1e3:8.2f} "
            f"{c.mu_eq20_pa / 1e3:8.2f} {k}  {'; '.join(s.flags)}"
        )
    r = result.result
    mu_cycle = result.cycles[[c.hold.index for c in result.cycles].index(r.mu_cycle)]
    lo, hi = r.mu_ci95_pa
    lines += [
        "",
        f"μ: {r.mu_pa / 1e3:.2f} kPa (95 % interval {lo / 1e3:.2f}–{hi / 1e3:.2f} kPa; "
        f"eq. 20: {r.mu_eq20_pa / 1e3:.2f} kPa), from cycle {r.mu_cycle + 1} at "
        f"{mu_cycle.hold.pressure_mmhg:.0f} mmHg",
    ]
    if r.k_m2 is None:
        lines.append(f"k: not determinable — {r.k_reason}")
    else:
        k_lo, k_hi = r.k_ci95_m2
        lines.append(
            f"k: {r.k_m2:.2e} m² (95 % interval {k_lo:.2e}–{k_hi:.2e} m², M = "
            f"{result.params.m:g} in {result.params.m_range[0]:g}–{result.params.m_range[1]:g})"
            f", from cycle {r.k_cycle + 1}"
        )
    lines += [f"warning: {w}" for w in result.warnings]
    return "\n".join(lines) + "\n"
