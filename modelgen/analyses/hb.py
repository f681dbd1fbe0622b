"""Frequency responses by harmonic balance and arclength continuation: the API behind ``modelgen hb``."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..process.errors import SolveError
from ..pipeline import Model
from ..responses import FrequencyResponse, OrbitMeasures, package_branch
from ..solvers.continuation import DEFAULT_DS_MAX, Branch, Settings, continue_branch, continue_through
from ..solvers.hb import (HarmonicBalance, HBProblem, basis, build_harmonic_balance, derivative_matrix,
                          from_time_series)
from ..numeric.kernel import BATCH_OUTPUTS
from ..solvers.accuracy import HBAccuracy, Remembered
from ..solvers.tolerance import check_tolerance, more_resolution

# the HB estimate falls about as H^-3 on a piecewise-linear contact force (measured on the seed model:
# 2.7e-5, 3.6e-6, 4.8e-7, 6.1e-8 at H = 5, 10, 20, 40); a smooth force converges faster
HB_RATE = 3.0
MAX_HARMONICS = 160
from ..solvers.integrate import settle


class _Measures:
    """Extremes of every named coordinate over one period, from the Fourier series on a fine grid."""

    def __init__(self, model: Model, hb: HarmonicBalance, samples: int = 128):
        self.model, self.hb = model, hb
        self.theta = 2 * np.pi * np.arange(samples) / samples
        self.basis = basis(hb.harmonics, self.theta)            # the same grid at every point
        self.rate_basis = self.basis @ derivative_matrix(hb.harmonics)
        self.orbit = OrbitMeasures(model.casadi, model.scales()[1])

    def __call__(self, x, omega, p):
        states = self.hb.states_at(x, omega, self.theta, self.basis, self.rate_basis)
        return self.orbit(self.hb.kernel.batch(BATCH_OUTPUTS, self.theta / (omega / self.hb.nu), states, p))


def starting_guess(model: Model, hb: HarmonicBalance, omega: float, p: np.ndarray, periods: int = 400,
                   steps: int | None = None) -> np.ndarray:
    """HB unknowns from the steady state reached by time integration (at most ``periods`` periods), period nu."""
    steps = steps or max(400, 8 * hb.harmonics)
    maps = model.period_maps(steps, events=True)
    q = np.array(p, dtype=float)
    q[0] = omega
    x = settle(maps, model.rest_state(), q, periods)
    _, X, _ = maps.trajectory(x, q, periods=hb.nu)
    return from_time_series(X[:-1], model.casadi.n_dof, hb.harmonics)


def harmonic_balance(model: Model, harmonics: int, samples: int | None = None, nu: int = 1,
                     compiled: bool = True, stability: str = "monodromy") -> HarmonicBalance:
    """The harmonic balance of a model on its kernel (compiled once per model, whatever H, N and nu)."""
    return build_harmonic_balance(model.kernel(compiled), harmonics, samples, nu, stability)


def frequency_response(model: Model, omega_min: float, omega_max: float, harmonics: int = 10,
                       samples: int | None = None, nu: int = 1, ds: float | None = None,
                       ds_max: float | None = None,
                       max_steps: int = 5000, direction: str = "up", stability: bool = True,
                       progress: Callable[[int, float], None] | None = None,
                       start: np.ndarray | None = None, compiled: bool = True,
                       stability_method: str = "monodromy", resume: Branch | None = None,
                       tol: float | None = None, max_harmonics: int = MAX_HARMONICS) -> FrequencyResponse:
    """HB branch in the scaled excitation frequency from omega_min to omega_max (or back); a branch that
    started inside a stretch of several solutions is traced beyond its start until the stretch closes (see
    :func:`~modelgen.solvers.continuation.continue_through`).

    ``stability_method``: "monodromy" (variational equation along the orbit) or "hill". ``resume``: the
    solver branch of an interrupted run with the same arguments, continued from its last point. Every point
    and event carries its error estimate (:class:`~modelgen.solvers.accuracy.HBAccuracy`); with ``tol`` the
    branch is traced again with more harmonics (``harmonics`` is the first try) until the largest estimate
    is within it, or ``max_harmonics`` or the memory is reached (the response then says it is not). A try
    below ``max_harmonics`` goes on without stability from its first point beyond the tolerance, since it is
    traced again (with more harmonics, or, where none fit in memory, with stability all the way; a try that
    stalled after dropping its stability is traced again with more harmonics too); a resumed try goes on
    through the tries that follow it.
    """
    if not (np.isfinite(omega_min) and np.isfinite(omega_max)) or omega_min <= 0 or omega_min >= omega_max:
        raise SolveError(f"need 0 < omega_min < omega_max, got {omega_min:g}, {omega_max:g}")
    check_tolerance(tol)
    p = model.casadi.parameter_vector(omega_min)
    lam0 = omega_min if direction == "up" else omega_max
    ds_max = ds_max if ds_max is not None else DEFAULT_DS_MAX
    ds = min(ds if ds is not None else ds_max, ds_max)
    settings = Settings(lam_min=omega_min, lam_max=omega_max, ds=ds, ds_max=ds_max, max_steps=max_steps,
                        geometric=True)
    H, first, watch = harmonics, None, stability and tol is not None
    while True:
        hb = harmonic_balance(model, H, samples, nu, compiled, stability_method)
        problem = HBProblem(hb, p)
        accuracy = Remembered(HBAccuracy(hb))  # asked at every point by the watch, and by the packaging
        # a try that a finer one can follow goes on without stability from its first point beyond the
        # tolerance (its monodromies, midpoint tests and event locations would be thrown away)
        watched = watch and H < max_harmonics
        if watched and resume is not None and _kept_stability_beyond(resume, accuracy, tol, p):
            watched = False  # the interrupted try was one traced again with stability all the way (below)

        def guess(lam: float) -> np.ndarray:
            # ``start`` belongs to the first start of the range (the caller's) or of the last try (a retrace)
            given = start is not None and lam == (lam0 if first is None else first)
            return start if given else starting_guess(model, hb, lam, p)

        def within(point) -> bool:
            return accuracy(point.x, point.lam, p).error <= tol

        branch = continue_through(problem, guess, settings, 1 if direction == "up" else -1,
                                  problem.multipliers if stability else None, progress, resume=resume, first=first,
                                  keep_monitoring=within if watched else None)
        resume = None  # a resumed trace goes on through the tries as the uninterrupted run would
        dropped = watched and any(pt.multipliers is None for pt in branch.points)
        response = package_branch(model, branch, p, None, _Measures(model, hb), hb.harmonics, hb.samples, hb.nu,
                                  accuracy=accuracy, tolerance=tol)
        if tol is None or response.within_tolerance is not False or branch.status == "interrupted" or \
                (not branch.ok and not dropped):
            return response
        following = more_resolution(H, response.max_error, tol, HB_RATE, max_harmonics)
        if following is not None:
            rate = _observed_rate(model, hb, response, p, following, samples, nu, compiled)
            if rate is not None:  # the rate this orbit shows: a branch traced once more, not at every guess
                following = more_resolution(H, response.max_error, tol, rate, max_harmonics) or following
            try:
                harmonic_balance(model, following, None, nu, compiled, stability_method)  # fits in memory?
            except SolveError:
                following = None
        if following is None:
            if not dropped:
                return response
            # no finer try fits in memory: this one again, with stability all the way
            watch, start, first = False, branch.points[0].x, branch.points[0].lam
            continue
        # the next try starts from this one's first orbit, its series extended by zeros
        start, first = pad_harmonics(branch.points[0].x, hb.n_dof, H, following), branch.points[0].lam
        H, samples = following, None


def _kept_stability_beyond(branch: Branch, accuracy, tol: float, p: np.ndarray) -> bool:
    """Whether a branch went on with stability past a point beyond the tolerance (a watched try drops it
    from there on): then it was traced with stability all the way."""
    for point, following in zip(branch.points, branch.points[1:]):
        if accuracy(point.x, point.lam, p).error > tol:
            return following.multipliers is not None
    return False


def _observed_rate(model: Model, hb: HarmonicBalance, response: FrequencyResponse, p: np.ndarray, probe: int,
                   samples: int | None, nu: int, compiled: bool) -> float | None:
    """The rate at which the error estimate of the branch's worst orbit falls from H to ``probe`` harmonics
    (that orbit solved again at its frequency with ``probe`` harmonics), between 1.5 and 8; None if the solve
    fails or the estimate does not fall."""
    worst = max((pt for pt in response.points if pt.error is not None), key=lambda pt: pt.error["error"],
                default=None)
    if worst is None or worst.error["error"] <= 0:
        return None
    finer = harmonic_balance(model, probe, samples, nu, compiled)
    q = np.array(p, dtype=float)
    q[0] = worst.omega
    x = pad_harmonics(worst.x, hb.n_dof, hb.harmonics, probe)
    for _ in range(12):
        R, J, _ = finer.jacobians(x, worst.omega, q)
        try:
            step = np.linalg.solve(J, R)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(step)):
            return None
        x = x - step
        if np.max(np.abs(step)) < 1e-9 * float(np.max(np.abs(x))):
            break
    else:
        return None
    error = HBAccuracy(finer)(x, worst.omega, q).error
    if not 0 < error < worst.error["error"]:
        return None
    rate = np.log(worst.error["error"] / error) / np.log(probe / hb.harmonics)
    return float(np.clip(rate, 1.5, 8.0))


def pad_harmonics(x: np.ndarray, n_dof: int, H: int, H_new: int) -> np.ndarray:
    """HB unknowns of H harmonics as unknowns of H_new >= H (the higher harmonics zero)."""
    C = np.asarray(x, dtype=float).reshape(n_dof, 2 * H + 1)
    return np.hstack([C, np.zeros((n_dof, 2 * (H_new - H)))]).ravel()


def parameter_response(model: Model, name: str, value_min: float, value_max: float, omega: float,
                       harmonics: int = 10, samples: int | None = None, nu: int = 1, ds: float = 0.03,
                       ds_max: float = 0.03, max_steps: int = 5000, stability: bool = True,
                       progress=None, compiled: bool = True, stability_method: str = "monodromy",
                       resume: Branch | None = None) -> FrequencyResponse:
    """HB branch in one named parameter at a fixed excitation frequency (``omega`` scaled by the model's time
    scale at its values; a parameter that changes the time scale keeps the physical frequency, not the scaled
    one). ``resume``: as above."""
    names = model.casadi.parameter_names
    if name not in names[1:]:
        raise SolveError(f"'{name}' is not a numeric parameter of {model.name} (have {', '.join(names[1:])})")
    if not value_min < value_max:
        raise SolveError(f"need {name} min < max, got {value_min:g}, {value_max:g}")
    index = names.index(name)
    hb = harmonic_balance(model, harmonics, samples, nu, compiled, stability_method)
    p = model.casadi.parameter_vector(omega, {name: value_min})
    scale_of = time_scale(model, index)
    problem = HBProblem(hb, p, index, scale_of, omega * model.scales()[0] if scale_of else None)
    scale = max(abs(value_min), abs(value_max))
    x0 = None
    if resume is None:  # start from the steady state of the model at value_min
        start_model = model.with_values({name: value_min})
        start_omega, p_start = problem.arguments(value_min)
        x0 = starting_guess(start_model, harmonic_balance(start_model, harmonics, samples, nu, compiled),
                            start_omega, p_start)
    settings = Settings(lam_min=value_min, lam_max=value_max, ds=min(ds, ds_max), ds_max=ds_max, max_steps=max_steps,
                        lam_scale=scale)
    branch = continue_branch(problem, x0, value_min, settings, 1, problem.multipliers if stability else None,
                             progress, resume=resume)
    return _package(model, hb, branch, p, index)


def time_scale(model: Model, index: int):
    """p -> (omega_h(p), d omega_h / d p[index]) if the time scale depends on that parameter, else None."""
    import casadi as ca

    functions = model.casadi.functions
    p = ca.SX.sym("p", len(model.casadi.parameter_names))
    omega_h = functions[f"{model.casadi.c_name}_scales"](p)[0]
    if not ca.depends_on(omega_h, p[index]):
        return None
    evaluate = ca.Function("time_scale", [p], [omega_h, ca.jacobian(omega_h, p[index])])
    return lambda q: tuple(float(v) for v in evaluate(q))


def _package(model: Model, hb: HarmonicBalance, branch: Branch, p, index) -> FrequencyResponse:
    return package_branch(model, branch, p, index, _Measures(model, hb), hb.harmonics, hb.samples, hb.nu,
                          accuracy=HBAccuracy(hb))
