"""A clinic with one short analysed recording of the left leg (the simulations' clinic)."""

from tests.service.simulations.conftest import analysed, make_analysed

__all__ = ["analysed", "make_analysed"]
