"""Steady responses and frequency sweeps of a model: the API behind ``simulate`` and ``sweep``.

Frequencies are given as mesh frequencies in Hz (``Omega = 2 pi f``) or, with
``omega=``, directly in rad per unit of model time (the dimensionless
frequency of already-dimensionless models).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .analysis import (DYNAMIC_FACTOR_DEFINITION, Band, Jump, ResponseSummary, coordinate_indices, detect_jumps,
                       hysteresis_bands, summarize)
from .errors import SolveError
from .linear import StaticResult
from .pipeline import Model
from .solvers.integrate import IntegrationError, SweepBranch, Trajectory, record, sweep, sweep_both
from .solvers.rk4 import check_steps


@dataclass(frozen=True)
class IntegrationSettings:
    settle_periods: int = 200
    record_periods: int = 20
    steps_per_period: int = 200

    def __post_init__(self) -> None:
        check_steps(self.steps_per_period)
        if self.record_periods < 1:
            raise SolveError(f"record periods must be at least 1, got {self.record_periods}")
        if self.settle_periods < 0:
            raise SolveError(f"settle periods must be non-negative, got {self.settle_periods}")


@dataclass(frozen=True)
class SimulationResult:
    model: str
    settings: IntegrationSettings
    trajectory: Trajectory
    summary: ResponseSummary
    static: StaticResult | None
    output_names: tuple[str, ...]
    omega_h: float
    length_scale: float
    dynamic_factor_definition: str = DYNAMIC_FACTOR_DEFINITION


def omega_from_hz(model: Model, f_hz: float) -> float:
    """Scaled excitation frequency Omega / omega_h of a mesh frequency in Hz."""
    if not np.isfinite(f_hz) or f_hz <= 0:
        raise SolveError(f"frequencies must be positive, got {f_hz:g} Hz")
    omega_h, _ = model.scales()
    return 2 * np.pi * f_hz / omega_h


def _start(model: Model, state) -> tuple[np.ndarray, StaticResult | None]:
    """Initial scaled state: the given one, or the static equilibrium at rest."""
    n = model.casadi.n_states
    if state is not None:
        x = np.asarray(state, dtype=float)
        if x.shape != (n,):
            raise SolveError(f"initial state needs {n} values ({', '.join(model.casadi.state_names)})")
        return x, _try_static(model)
    return rest_state(model), _try_static(model)


def rest_state(model: Model) -> np.ndarray:
    """Scaled state at rest in the static equilibrium (zero if the model has none)."""
    static = _try_static(model)
    x = np.zeros(model.casadi.n_states)
    if static is not None:
        x[: model.casadi.n_dof] = static.state / static.length_scale
    return x


def _try_static(model: Model) -> StaticResult | None:
    try:
        return model.static()
    except SolveError:
        return None


def simulate(model: Model, f_hz: float | None = None, omega: float | None = None,
             settings: IntegrationSettings = IntegrationSettings(), state=None) -> SimulationResult:
    """Steady response at one excitation frequency, started from the static equilibrium."""
    omega = _omega(model, f_hz, omega)
    maps = model.period_maps(settings.steps_per_period)
    x0, static = _start(model, state)
    p = model.casadi.parameter_vector(omega)
    omega_h, length = model.scales()
    try:
        trajectory = record(maps, x0, p, settings.settle_periods, settings.record_periods)
    except IntegrationError as exc:
        raise IntegrationError(_where(exc, omega_h), exc.omega, exc.period_index) from None
    return SimulationResult(
        model.name, settings, trajectory, summarize(model.casadi, trajectory, omega_h, length, static), static,
        tuple(o.name for o in model.casadi.outputs), omega_h, length,
    )


def _where(exc: IntegrationError, omega_h: float) -> str:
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
    return omega_from_hz(model, f_hz)


@dataclass(frozen=True)
class SweepResult:
    model: str
    settings: IntegrationSettings
    f_hz: np.ndarray
    branches: tuple[SweepBranch, ...]
    coordinate_names: tuple[str, ...]
    coordinate_index: tuple[int, ...]
    omega_h: float
    length_scale: float
    jumps: tuple[Jump, ...]

    def branch(self, direction: str) -> SweepBranch:
        for b in self.branches:
            if b.direction == direction:
                return b
        raise SolveError(f"this sweep has no '{direction}' branch (have {', '.join(b.direction for b in self.branches)})")

    def bands(self, coordinate: str, relative: float = 0.05) -> tuple[Band, ...]:
        """Multi-valued bands of one coordinate: where the up and down sweeps differ (see hysteresis_bands)."""
        if coordinate not in self.coordinate_names:
            raise SolveError(f"unknown coordinate '{coordinate}' (have {', '.join(self.coordinate_names)})")
        up, down = (self.table(self.branch(d)) for d in ("up", "down"))
        key = f"{coordinate}_amplitude"
        # a sweep that stopped early is compared where both directions have points
        _, i_up, i_down = np.intersect1d(np.round(up["f_hz"], 6), np.round(down["f_hz"], 6), return_indices=True)
        return hysteresis_bands(up["f_hz"][i_up], up[key][i_up], down[key][i_down], relative)

    def state_at(self, direction: str, f_hz: float) -> np.ndarray:
        """State at the end of the recorded periods at the grid frequency nearest f_hz on one branch."""
        branch = self.branch(direction)
        f = np.array([pt.omega for pt in branch.points]) * self.omega_h / (2 * np.pi)
        if not len(f):
            raise SolveError(f"the {direction} sweep has no points")
        return np.array(branch.points[int(np.argmin(np.abs(f - f_hz)))].poincare[-1])

    def table(self, branch: SweepBranch) -> dict[str, np.ndarray]:
        """Columns per frequency of one branch: f_hz, then max/min/mean/rms/amplitude per coordinate (/L)."""
        omega = np.array([pt.omega for pt in branch.points])
        columns = {"f_hz": omega * self.omega_h / (2 * np.pi), "omega": omega}
        for name, i in zip(self.coordinate_names, self.coordinate_index):
            mx = np.array([pt.output_max[i] for pt in branch.points]) / self.length_scale
            mn = np.array([pt.output_min[i] for pt in branch.points]) / self.length_scale
            columns[f"{name}_max"] = mx
            columns[f"{name}_min"] = mn
            columns[f"{name}_mean"] = np.array([pt.output_mean[i] for pt in branch.points]) / self.length_scale
            columns[f"{name}_rms"] = np.array([pt.output_rms[i] for pt in branch.points]) / self.length_scale
            columns[f"{name}_amplitude"] = (mx - mn) / 2
        return columns


def frequency_grid(fmin: float, fmax: float, df: float | None = None, n: int | None = None) -> np.ndarray:
    """Mesh frequencies from fmin to fmax by step df or in n points."""
    for value, label in ((fmin, "fmin"), (fmax, "fmax")):
        if not np.isfinite(value) or value <= 0:
            raise SolveError(f"{label} must be positive, got {value:g}")
    if fmin >= fmax:
        raise SolveError(f"fmin must be below fmax, got {fmin:g} >= {fmax:g}")
    if (df is None) == (n is None):
        raise SolveError("give either a step (--df) or a number of frequencies (--n)")
    if n is not None:
        if n < 2:
            raise SolveError(f"a sweep needs at least 2 frequencies, got {n}")
        return np.linspace(fmin, fmax, int(n))
    if df <= 0:
        raise SolveError(f"the frequency step must be positive, got {df:g}")
    return np.arange(fmin, fmax + 0.5 * df, df)


def sweep_frequencies(model: Model, f_hz: Sequence[float], direction: str = "both",
                      settings: IntegrationSettings = IntegrationSettings(), state=None,
                      progress: Callable[[int, int, float], None] | None = None,
                      parallel: bool = True) -> SweepResult:
    """Frequency response by sweeping up, down or both, carrying the state along."""
    if direction not in ("up", "down", "both"):
        raise SolveError(f"direction must be up, down or both, got '{direction}'")
    f_hz = np.asarray(f_hz, dtype=float)
    omega_h, length = model.scales()
    omegas = [omega_from_hz(model, f) for f in f_hz]
    maps = model.period_maps(settings.steps_per_period)
    x0, _ = _start(model, state)
    p = model.casadi.parameter_vector(omegas[0])
    scaled_progress = None
    if progress is not None:
        def scaled_progress(i, total, omega):
            progress(i, total, omega * omega_h / (2 * np.pi))
    s, r = settings.settle_periods, settings.record_periods
    if direction == "both":
        branches = sweep_both(maps, p, omegas, x0, s, r, scaled_progress, parallel=parallel)
    else:
        branches = (sweep(maps, p, omegas, x0, s, r, direction, scaled_progress),)
    index = coordinate_indices(model.casadi)
    result = SweepResult(model.name, settings, f_hz, tuple(branches), tuple(index), tuple(index.values()),
                         omega_h, length, ())
    jumps = []
    for branch in branches:
        columns = result.table(branch)
        for name in index:
            jumps += detect_jumps(branch.direction, columns["f_hz"], columns[f"{name}_amplitude"], name)
    return SweepResult(result.model, settings, f_hz, result.branches, result.coordinate_names,
                       result.coordinate_index, omega_h, length, tuple(jumps))
