"""Physical constants and unit conversions (METHOD.md section 2: SI inside)."""

PA_PER_MMHG = 133.322
PA_PER_KPA = 1000.0
M_PER_MM = 1e-3
M_PER_CM = 1e-2


def mmhg_to_pa(pressure_mmhg: float) -> float:
    return pressure_mmhg * PA_PER_MMHG


def pa_to_mmhg(pressure_pa: float) -> float:
    return pressure_pa / PA_PER_MMHG
