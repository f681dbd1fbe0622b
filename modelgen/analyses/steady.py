"""Steady response at one excitation frequency: the API behind ``modelgen simulate``.

Frequencies are given as mesh frequencies in Hz (``Omega = 2 pi f``) or, with
``omega=``, directly in rad per unit of model time (the dimensionless
frequency of already-dimensionless models).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..equilibrium import StaticResult
from ..process.errors import SolveError
from ..measures import DYNAMIC_FACTOR_DEFINITION, ResponseSummary, summarize
from ..pipeline import Model
from ..solvers.integrate import IntegrationError, IntegrationSettings, Trajectory, record


@dataclass(frozen=True)
class SimulationResult:
    """What :func:`simulate` returns: the recorded trajectory, its response summary (extremes, regimes, dynamic
    factors, periodicity) and the static equilibrium it started from.
    """

    model: str
    settings: IntegrationSettings
    trajectory: Trajectory
    summary: ResponseSummary
    static: StaticResult | None
    output_names: tuple[str, ...]
    omega_h: float
    length_scale: float
    dynamic_factor_definition: str = DYNAMIC_FACTOR_DEFINITION


def static_or_none(model: Model) -> StaticResult | None:
    """The static equilibrium, or None for a model that has none (a free rotor, say)."""
    try:
        return model.static()
    except SolveError:
        return None


def simulate(model: Model, f_hz: float | None = None, omega: float | None = None,
             settings: IntegrationSettings = IntegrationSettings(), state=None) -> SimulationResult:
    """Steady response at one excitation frequency, started from the static equilibrium."""
    omega = _omega(model, f_hz, omega)
    maps = model.period_maps(settings.steps_per_period, events=settings.events)
    x0 = model.initial_state(state)
    static = static_or_none(model)
    p = model.casadi.parameter_vector(omega)
    omega_h, length = model.scales()
    try:
        trajectory = record(maps, x0, p, settings.settle_periods, settings.record_periods)
    except IntegrationError as exc:
        raise IntegrationError(where(exc, omega_h), exc.omega, exc.period_index) from None
    return SimulationResult(
        model.name, settings, trajectory, summarize(model.casadi, trajectory, omega_h, length, static), static,
        tuple(o.name for o in model.casadi.outputs), omega_h, length,
    )


def where(exc: IntegrationError, omega_h: float) -> str:
    """The failure location in physical units."""
    seconds = exc.period_index * 2 * np.pi / exc.omega / omega_h
    hz = exc.omega * omega_h / (2 * np.pi)
    return (f"non-finite state (NaN or overflow) at {hz:.6g} Hz (Omega/omega_h = {exc.omega:.6g}) "
            f"within period {exc.period_index}, t <= {seconds:.6g} s")


def _omega(model: Model, f_hz: float | None, omega: float | None) -> float:
    if (f_hz is None) == (omega is None):
        raise SolveError("give either a frequency in Hz or omega")
    if omega is not None:
        if not np.isfinite(omega) or omega <= 0:
            raise SolveError(f"omega must be positive, got {omega:g}")
        return float(omega)
    return model.omega_from_hz(f_hz)
