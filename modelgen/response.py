"""Old import path of :mod:`modelgen.analyses.steady` and :mod:`modelgen.analyses.sweep`, kept for one release."""

from .analyses.steady import SimulationResult, simulate  # noqa: F401
from .analyses.sweep import SweepResult, frequency_grid, sweep_frequencies  # noqa: F401
from .solvers.integrate import IntegrationSettings  # noqa: F401


def omega_from_hz(model, f_hz: float) -> float:
    """Scaled excitation frequency of a mesh frequency in Hz (now ``Model.omega_from_hz``)."""
    return model.omega_from_hz(f_hz)


def rest_state(model):
    """Scaled rest state (now ``Model.rest_state``)."""
    return model.rest_state()
