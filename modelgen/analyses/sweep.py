"""Frequency sweeps up and down, carrying the state from one frequency to the next: the API behind ``modelgen sweep``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np

from ..process.errors import SolveError
from ..measures import Band, Jump, coordinate_indices, detect_jumps, hysteresis_bands
from ..pipeline import Model
from ..solvers.integrate import IntegrationSettings, SweepBranch, sweep, sweep_both


@dataclass(frozen=True)
class SweepResult:
    """What :func:`sweep_frequencies` returns: the frequencies and, per direction (up, down), the steady response at
    each.
    """

    model: str
    settings: IntegrationSettings
    f_hz: np.ndarray
    branches: tuple[SweepBranch, ...]
    coordinate_names: tuple[str, ...]
    coordinate_index: tuple[int, ...]
    omega_h: float
    length_scale: float
    jumps: tuple[Jump, ...]
    state_names: tuple[str, ...] = ()

    @property
    def interrupted(self) -> str | None:
        """Why a signal stopped this sweep (None: it was not stopped)."""
        return next((b.interrupted for b in self.branches if b.interrupted), None)

    def branch(self, direction: str) -> SweepBranch:
        """The branch of one direction (``up`` or ``down``); a direction the sweep did not run is a one-line error."""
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
        """Columns per frequency of one branch: f_hz, then max/min/mean/rms/amplitude per coordinate (/L).

        Points read back from a file (a resumed sweep) give their columns as the file stored them.
        """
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
        for k, pt in enumerate(branch.points):
            if pt.stored is not None:
                for key, values in columns.items():
                    values[k] = pt.stored[key]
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
                      parallel: bool = True, resume: Mapping[str, SweepBranch] | None = None) -> SweepResult:
    """Frequency response by sweeping up, down or both, carrying the state along.

    ``resume``: the branches of an interrupted sweep with the same arguments (see
    :func:`modelgen.records.resume.sweep_branches`); an interrupted one goes on from its last finished frequency and
    state, the others are kept as they are.
    """
    if direction not in ("up", "down", "both"):
        raise SolveError(f"direction must be up, down or both, got '{direction}'")
    f_hz = np.asarray(f_hz, dtype=float)
    omega_h, length = model.scales()
    omegas = [model.omega_from_hz(f) for f in f_hz]
    maps = model.period_maps(settings.steps_per_period, events=settings.events)
    x0 = model.initial_state(state)
    p = model.casadi.parameter_vector(omegas[0])
    scaled_progress = None
    if progress is not None:
        def scaled_progress(i, total, omega):
            progress(i, total, omega * omega_h / (2 * np.pi))
    s, r = settings.settle_periods, settings.record_periods
    directions = ("up", "down") if direction == "both" else (direction,)
    resume = resume or {}
    todo = [d for d in directions if d not in resume or resume[d].interrupted]
    done = {d: resume[d].points for d in todo if d in resume}
    if len(todo) == 2:
        computed = dict(zip(directions, sweep_both(maps, p, omegas, x0, s, r, scaled_progress, parallel=parallel,
                                                   done=done)))
    else:
        computed = {d: sweep(maps, p, omegas, x0, s, r, d, scaled_progress, done=done.get(d, ())) for d in todo}
    branches = tuple(computed[d] if d in computed else resume[d] for d in directions)
    index = coordinate_indices(model.casadi)
    result = SweepResult(model.name, settings, f_hz, tuple(branches), tuple(index), tuple(index.values()),
                         omega_h, length, ())
    jumps = []
    for branch in branches:
        columns = result.table(branch)
        for name in index:
            jumps += detect_jumps(branch.direction, columns["f_hz"], columns[f"{name}_amplitude"], name)
    return SweepResult(result.model, settings, f_hz, result.branches, result.coordinate_names,
                       result.coordinate_index, omega_h, length, tuple(jumps), tuple(model.casadi.state_names))
