"""Pseudo-arclength continuation of R(x, lam) = 0, knowing only residuals and Jacobians.

Problem protocol (any discretisation of periodic orbits plugs in):

    problem.residual(x, lam) -> R                       (n,)
    problem.jacobian(x, lam) -> (R, dR/dx, dR/dlam)      (n,), (n, n), (n,)

An optional ``monitor(x, lam) -> multipliers`` (complex Floquet multipliers)
gives stability at every point; bifurcations are detected from sign changes of
test functions between consecutive points and located by the Illinois method
on the arclength, each trial point corrected onto the branch (not the midpoint
of two steps):

* fold (turning point in lam): the lam-component of the tangent changes sign;
* period doubling: a real multiplier crosses -1;
* Neimark-Sacker: a complex pair crosses the unit circle;
* branch point: the determinant of the bordered Jacobian [dR/dx dR/dlam; t] changes
  sign (it does not at a fold), so it is a property of the discretised problem
  itself, not of a stability estimate that may be computed otherwise.

An event whose location fails (the corrector does not converge inside the
bracket) is kept with ``located = False`` and its bracket, never reported as if
located.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from functools import wraps
from typing import Callable, Protocol

import numpy as np
from threadpoolctl import threadpool_limits

from ..process import interrupt
from ..process.errors import SolveError
from .lapack import LU
from .overlap import Overlap, available
from ..numeric.roots import illinois_update, secant


class Problem(Protocol):
    """What the driver continues: a residual R(x, lam) = 0 and its Jacobians (dR/dx, dR/dlam). A problem may
    also offer ``multipliers(x, lam)`` (stability and the bifurcation events) and ``accept(x, lam)``."""

    def residual(self, x: np.ndarray, lam: float) -> np.ndarray:
        """R(x, lam), shape (n,)."""
        ...

    def jacobian(self, x: np.ndarray, lam: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(R, dR/dx, dR/dlam) at (x, lam), shapes (n,), (n, n), (n,)."""
        ...


@dataclass(frozen=True)
class Settings:
    """Step control and stopping; ``lam_min``/``lam_max`` bound the branch."""

    lam_min: float
    lam_max: float
    ds: float = 0.02
    ds_min: float = 1e-7
    ds_max: float = 0.1
    max_steps: int = 5000
    newton_tol: float = 1e-10
    newton_max_iter: int = 10
    chord_max_iter: int = 12     # quasi-Newton iterations from the factored Jacobian of the last point
    target_iterations: int = 10  # corrector iterations per step the step size aims at
    lam_scale: float = 1.0
    locate_tol: float = 1e-10
    max_correction: float = 1.0  # a corrector that moves further than this times ds from the predictor ...
    min_tangent_cos: float = 0.9  # ... or a tangent that turns by more than acos(this) rejects the step
    stop_at: tuple[str, ...] = ()  # event kinds that end the branch (e.g. meeting another branch)
    # known branch points: a fold or branch point located at one of these lam is a branch point that ends
    # the branch (a period-doubled branch meeting its parent at the parent's other period doubling, where the
    # doubled problem has a pitchfork whose vertical tangent shows as a turn in lam)
    stop_at_lam: tuple[float, ...] = ()
    close_loops: bool = True  # stop when the branch returns to its first point (an isola)
    # folds are not sought until the branch has been this far in lam from its first point: a
    # period-doubled branch starts at the tip of a pitchfork, where the tiny lam component of the tangent
    # flips sign with rounding
    fold_window: float = 0.0
    # Step control by the branch's geometry: arclength in the RMS norm of the unknowns (x weighted by
    # 1/sqrt(n) against lam / lam_scale, so that neither the number of unknowns nor the range sets the step),
    # a step aimed at a turn of the tangent of ``target_angle`` and refused where the tangent turns by more
    # than ``max_angle`` or a monitored quantity (the tangent's lam component, the moduli of the multipliers,
    # the count of multipliers outside the unit circle) changes by more than its bound: ``guard_floor`` plus
    # half its distance from its critical value (0 for the lam component, 1 for a modulus), so that no step
    # carries a test function across zero and back.
    geometric: bool = False
    target_angle: float = 0.15
    max_angle: float = 0.35
    guard_floor: float = 0.05
    midpoint_zone: float = 0.15  # a test function this close to zero at an end of a step: its midpoint is checked
    # of an unknown in a step, against its size (at least 1 % of the largest, and of the first point's largest)
    max_relative_change: float = 0.25

    def __post_init__(self) -> None:
        if not self.lam_min < self.lam_max:
            raise SolveError(f"continuation range is empty: {self.lam_min:g} >= {self.lam_max:g}")
        if not 0 < self.ds_min <= self.ds <= self.ds_max:
            raise SolveError("continuation steps need 0 < ds_min <= ds <= ds_max")


@dataclass(frozen=True)
class Point:
    """One solution on the branch: unknowns ``x`` at ``lam``, the unit tangent there (in the driver's scaled
    unknowns), the corrector's iterations, the Floquet multipliers if the problem gives them, and the sign
    and log-modulus of the bordered determinant (whose sign change marks a branch point)."""

    x: np.ndarray
    lam: float
    tangent: np.ndarray = field(repr=False)
    iterations: int = 0
    multipliers: np.ndarray | None = field(default=None, repr=False)
    bordered: tuple[float, float] = (1.0, 0.0)  # sign and log|det| of [dR/dx dR/dlam; t] (branch points)

    @property
    def stable(self) -> bool | None:
        """All multipliers inside the unit circle (to 1e-6); None without multipliers."""
        if self.multipliers is None:
            return None
        return bool(np.all(np.abs(self.multipliers) < 1 + 1e-6))

    @property
    def max_multiplier(self) -> float | None:
        """The largest multiplier modulus, or None."""
        return None if self.multipliers is None else float(np.max(np.abs(self.multipliers)))


@dataclass(frozen=True)
class Event:
    """A located (or bracketed) fold, period doubling, Neimark-Sacker or branch point between two points."""

    kind: str  # "fold", "period-doubling", "neimark-sacker", "branch-point"
    point: Point
    after_index: int  # the event lies between points[after_index] and points[after_index + 1]
    located: bool = True  # False: the location failed; ``point`` is the last trial, the event lies in ``bracket``
    bracket: tuple[float, float] | None = None  # lam at the two ends of the step that holds the event


@dataclass(frozen=True)
class DriverState:
    """What the driver holds between two steps besides the last point: the point as it holds it (scaled lam),
    the step it tries next, the curvature of the last step (the second-order predictor) and the reference
    of its linearisation."""

    u: np.ndarray
    ds: float
    curvature: np.ndarray | None
    reference: np.ndarray | None = None  # the tangent the last point was linearised against (see Linearization)


@dataclass(frozen=True)
class Branch:
    """A continuation's result: its points and events in the order traced, how it ended (``status`` and a
    one-line ``message``) and, for a resume, the driver's state after the last point."""

    points: tuple[Point, ...]
    events: tuple[Event, ...]
    status: str  # "completed", "max-steps", "stalled", "newton-failed", "interrupted"
    message: str
    state: "DriverState | None" = field(default=None, repr=False, compare=False)  # where a resumed run goes on

    @property
    def ok(self) -> bool:
        """The branch ended as asked (the range's end, a closed loop, the step budget), not by a failure."""
        return self.status in ("completed", "max-steps")


def _norm(v: np.ndarray) -> float:
    return math.sqrt(float(v @ v))  # np.linalg.norm's checks cost more than the sum for these vectors


def _max_abs(v: np.ndarray) -> float:
    return float(np.abs(v).max())


# Largest arclength step of the geometric step control (RMS norm of the scaled unknowns): a cap for a figure
# that is smooth where the branch is straight; where it is not, the tangent's turn and the guards set the step.
DEFAULT_DS_MAX = 0.1


def default_step(lam_min: float, lam_max: float) -> float:
    """Largest arclength step of the old Euclidean control: 0.03, or a hundredth of a narrower range."""
    return min(0.03, (lam_max - lam_min) / 100)


class Linearization:
    """The bordered Jacobian M = [dR/du(u); t] at a point, factored once per point.

    It is factored with the previous tangent t0 as its last row, which gives the tangent t at u by one solve
    (M0 t_raw = e_n, t = +-t_raw / |t_raw|); the matrix with t as its last row, whose determinant marks branch
    points and which the next step's corrector solves with, differs from M0 in its last row only, so its
    determinant (det M = det M0 t . t_raw) and its solves (Sherman-Morrison) come from the same factors.
    """

    def __init__(self, factors: LU | None, previous: np.ndarray, keep: bool = False,
                 tangent: np.ndarray | None = None, bordered: tuple[float, float] | None = None):
        self.factors = factors
        if factors is None:  # see singular()
            self.tangent, self.bordered = tangent, bordered
            return
        n = factors.n
        e_n = np.zeros(n)
        e_n[-1] = 1.0
        t_raw = factors.solve(e_n)
        if keep:
            tangent = previous / _norm(previous)
        elif np.isfinite(t_raw).all() and _norm(t_raw) > 0:
            tangent = t_raw / _norm(t_raw)
            tangent = tangent if tangent @ previous >= 0 else -tangent
        else:
            tangent = previous / _norm(previous)
        self.tangent = tangent
        self._t_raw, self._delta = t_raw, tangent - previous
        self._scale = float(tangent @ t_raw)  # det M / det M0, and the Sherman-Morrison denominator
        inverse = factors.inverse  # small systems: the inverse of M itself, one product per solve
        self._inverse = None if inverse is None else inverse - np.outer(t_raw, self._delta @ inverse) / self._scale
        self.bordered = (factors.sign * float(np.sign(self._scale)),
                         factors.log_abs_det + float(np.log(abs(self._scale))) if self._scale != 0 else -np.inf)

    @classmethod
    def singular(cls, A: np.ndarray, previous: np.ndarray, keep: bool) -> Linearization:
        """No factors (M0 exactly singular: on a branch point the tangent is not unique, keep the direction)."""
        M = np.vstack([A, previous])
        rhs = np.zeros(len(previous))
        rhs[-1] = 1.0
        t = previous / _norm(previous)
        if not keep and np.all(np.isfinite(M)):
            t_ls = np.linalg.lstsq(M, rhs, rcond=None)[0]
            if np.all(np.isfinite(t_ls)) and _norm(t_ls) > 0:
                t = t_ls / _norm(t_ls)
                t = t if t @ previous >= 0 else -t
        bordered = tuple(float(v) for v in np.linalg.slogdet(np.vstack([A, t]))) if np.all(np.isfinite(M)) \
            else (0.0, -np.inf)
        return cls(None, previous, keep, t, bordered)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x with M x = b, M with the tangent at u as its last row."""
        if self._inverse is not None:
            return self._inverse @ b
        z = self.factors.solve(b)
        return z - self._t_raw * ((self._delta @ z) / self._scale)


class _Corrector:
    def __init__(self, problem: Problem, settings: Settings, n: int = 1, x_unit: float = 1.0):
        self.problem, self.settings = problem, settings
        # with the RMS norm, lam is weighted by sqrt(n) instead of x by 1 / sqrt(n): the same geometry, and
        # the Euclidean norm of u is sqrt(n) times the RMS one (``weight`` converts the steps); x is measured
        # in ``x_unit`` (see x_unit())
        self.weight = math.sqrt(n) if settings.geometric else 1.0
        self.lam_unit = settings.lam_scale / self.weight
        self.x_unit = x_unit

    def scaled(self, x, lam):
        return np.concatenate([np.asarray(x, dtype=float) / self.x_unit, [lam / self.lam_unit]])

    def split(self, u):
        return u[:-1] * self.x_unit, u[-1] * self.lam_unit

    def newton_fixed_lam(self, x, lam, max_iterations: int = 60):
        """Damped Newton at fixed lam for the start (its guess may be far: a settled time series, say)."""
        tol = self.settings.newton_tol
        R, Jx, _ = self.problem.jacobian(x, lam)
        for it in range(1, max_iterations + 1):
            if not np.all(np.isfinite(R)):
                raise SolveError(f"non-finite residual at lam = {lam:.8g}")
            try:
                dx = np.linalg.solve(Jx, -R)
            except np.linalg.LinAlgError:
                dx = np.linalg.lstsq(Jx, -R, rcond=None)[0]
            norm = np.linalg.norm(R)
            for _ in range(30):  # halve the step until the residual decreases (or the step is tiny)
                trial = x + dx
                R_trial, J_trial, _ = self.problem.jacobian(trial, lam)
                if np.all(np.isfinite(R_trial)) and np.linalg.norm(R_trial) < norm or \
                        np.max(np.abs(dx)) < tol * (1 + np.max(np.abs(x))):
                    break
                dx = dx / 2
            x, R, Jx = trial, R_trial, J_trial
            if np.max(np.abs(dx)) < tol * (1 + np.max(np.abs(x))) and \
                    np.max(np.abs(R)) < 1e3 * tol * (1 + np.max(np.abs(x))):
                return x, it
        raise SolveError(f"Newton did not converge at the start, lam = {lam:.8g} "
                         f"(residual {np.max(np.abs(R)):.3g} after {max_iterations} damped iterations)")

    def augmented(self, u):
        x, lam = self.split(u)
        R, Jx, Jl = self.problem.jacobian(x, lam)
        return R, np.hstack([Jx * self.x_unit, (Jl * self.lam_unit)[:, None]])

    def linearize(self, u, previous, keep: bool = False) -> Linearization:
        """The bordered Jacobian at u factored once: the tangent there (or ``previous`` kept, if ``keep``), the
        determinant with that tangent as its last row, and the solves of the next step's corrector."""
        x, lam = self.split(u)
        previous = np.asarray(previous, dtype=float)
        factors = self._structured(u, previous)
        if factors is not None:
            return Linearization(factors, previous, keep)
        _, Jx, Jl = self.problem.jacobian(x, lam)
        n = len(Jl)
        M = np.empty((n + 1, n + 1))  # built and factored in place: a copy of 1100 unknowns costs 2 ms
        np.multiply(Jx, self.x_unit, out=M[:n, :n])
        np.multiply(Jl, self.lam_unit, out=M[:n, n])
        M[n] = previous
        try:
            return Linearization(LU(M, overwrite=True), previous, keep)
        except np.linalg.LinAlgError:  # exactly on a branch point, or not finite: no factors to reuse
            return Linearization.singular(self.augmented(u)[1], previous, keep)

    def _structured(self, u, row):
        """Factors of [dR/du(u); row] from the structure of a problem that knows its Jacobian's shape (see
        :mod:`modelgen.solvers.low_rank`), or None (no structure, or not one to use here)."""
        structured = getattr(self.problem, "bordered_factors", None)
        if structured is None:
            return None
        x, lam = self.split(u)
        try:
            return structured(x, lam, self.x_unit, self.lam_unit, row)
        except np.linalg.LinAlgError:
            return None

    def correct(self, u_pred, t, linearization: Linearization | None = None, newton: bool = True):
        """[R(u); t . (u - u_pred)] = 0 by Broyden's method from the ``linearization`` at the last point (one
        residual per iteration), or by Newton if it has no factors or (``newton``) Broyden does not contract;
        returns (u, iterations) or None."""
        if linearization is not None and linearization.factors is not None:
            result = self._broyden(u_pred, t, linearization)
            if result is not None or not newton:
                return result
        result = self._newton(u_pred, t)
        if result is not None and linearization is not None:
            return result[0], result[1] + self.settings.chord_max_iter // 2  # a harder step than it looks
        return result

    def _size(self, u) -> float:
        """The unknowns' magnitude the tolerances are relative to (lam unweighted)."""
        return 1 + max(_max_abs(u[:-1]), abs(u[-1]) / self.weight)

    def _converged(self, u, step: float) -> bool:
        size = self._size(u)
        if step >= self.settings.newton_tol * size:
            return False
        # the residual alone: a point that is not accepted (a midpoint test, a refused step) needs no
        # Jacobian, which on a large harmonic balance costs twenty residuals
        R = self.problem.residual(*self.split(u))
        return bool(_max_abs(R) < 1e3 * self.settings.newton_tol * size)

    def _broyden(self, u_pred, t, linearization: Linearization):
        """Quasi-Newton from the factors of the last point's bordered Jacobian: "good" Broyden updates make the
        rate superlinear instead of the chord's linear one. With full steps the updated inverse is a product of
        rank-one factors of the steps themselves (C. T. Kelley, Iterative Methods for Linear and Nonlinear
        Equations, SIAM 1995, ch. 7), so an iteration costs one residual, one solve with the factors and a
        dot product per earlier step."""
        u = u_pred.copy()
        steps = np.zeros((self.settings.chord_max_iter + 1, len(u)))  # s_0, s_1, ...
        squares = np.zeros(self.settings.chord_max_iter + 1)          # |s_j|^2
        previous = np.inf
        for it in range(1, self.settings.chord_max_iter + 1):
            x, lam = self.split(u)
            try:
                R = self.problem.residual(x, lam)
            except SolveError:
                return None
            if not np.isfinite(R).all():
                return None
            F = np.concatenate([R, [t @ (u - u_pred)]])
            du = -linearization.solve(F)  # the chord step, then the updates of the steps so far
            n = it - 1
            if n:
                for j in range(n - 1):
                    du += steps[j + 1] * ((steps[j] @ du) / squares[j])
                denominator = 1 - (steps[n - 1] @ du) / squares[n - 1]
                if abs(denominator) < 1e-12:
                    return None  # the update is singular: Newton instead
                du /= denominator
            step = _max_abs(du)
            if it > 1 and step > 2 * previous:
                return None  # diverging: Newton instead (Broyden's early steps need not shrink, so no stricter test)
            steps[n], squares[n] = du, float(du @ du)  # zero only if F is: converged below
            u = u + du
            if self._converged(u, step):
                return u, it
            previous = step
        return None

    def _newton(self, u_pred, t):
        """Newton on [R(u); t . (u - u_pred)] = 0; returns (u, iterations) or None."""
        u = u_pred.copy()
        previous = np.inf
        for it in range(1, self.settings.newton_max_iter + 1):
            try:
                factors = self._structured(u, t)
                if factors is not None:
                    R, A = self.problem.residual(*self.split(u)), None
                else:
                    R, A = self.augmented(u)
            except SolveError:
                return None
            if not np.isfinite(R).all() or (A is not None and not np.isfinite(A).all()):
                return None
            F = np.concatenate([R, [t @ (u - u_pred)]])
            try:
                du = -factors.solve(F) if factors is not None else np.linalg.solve(np.vstack([A, t]), -F)
            except np.linalg.LinAlgError:
                return None
            step = _max_abs(du)
            if step > previous:
                return None  # Newton that does not contract here will not: a shorter step instead
            u = u + du
            if self._converged(u, step):
                return u, it
            previous = step
        return None


def single_threaded_blas(function):
    """Run with one BLAS thread: the matrices here are small, and a second BLAS thread that spins while
    the other core is busy (a sweep, another job) slows a 100 x 100 solve from 0.1 ms to 50 ms."""

    @wraps(function)
    def wrapper(*args, **kwargs):
        with threadpool_limits(limits=1, user_api="blas"):
            return function(*args, **kwargs)

    return wrapper


@single_threaded_blas
def continue_branch(problem: Problem, x0: np.ndarray | None, lam0: float, settings: Settings,
                    direction: int = 1, monitor: Callable | None = None,
                    progress: Callable[[int, float], None] | None = None,
                    start_tangent: np.ndarray | None = None, resume: Branch | None = None,
                    stop: Callable[[], str | None] = interrupt.reason,
                    keep_monitoring: Callable[[Point], bool] | None = None) -> Branch:
    """Trace a branch from (x0, lam0) toward increasing (direction=1) or decreasing lam.

    With ``start_tangent`` (x-part and lam-part, unscaled lam) the start is
    taken to be on the branch already and the first step goes along that
    direction: branch switching at a branch point, where the tangent is not
    unique. Never raises on a failure along the way: the branch so far is
    returned with ``status`` and a ``message`` saying where it stopped.

    ``stop()`` is asked before every step; a reason ends the branch with status
    "interrupted". ``resume`` (an interrupted branch of the same problem and
    settings, exact to the bit) goes on from its last point, tangent and step
    size, as the uninterrupted run would have (x0 and lam0 are then unused); a
    branch that ended otherwise is returned as it is.

    ``keep_monitoring(point)`` is asked at every point kept (and at the points
    of a resumed branch): from the first point it says False for, the branch
    goes on without ``monitor`` (a branch that will be traced again, say, whose
    stability is not wanted). The decision rests on the points kept alone, so a
    resumed branch drops the monitor where the uninterrupted one did.

    A problem that says ``concurrent_calls`` may have ``monitor`` called on a second thread while its residual
    and Jacobian are evaluated on this one (:mod:`modelgen.solvers.overlap`); the branch is the same as on one
    thread.
    """
    if resume is not None and resume.status != "interrupted":
        return resume
    n = len(resume.points[-1].x) if resume is not None else len(np.asarray(x0))
    if resume is None and start_tangent is None:  # the first point, at fixed lam0
        x0, _ = _Corrector(problem, settings).newton_fixed_lam(np.asarray(x0, dtype=float), float(lam0))
    first = resume.points[0].x if resume is not None else np.asarray(x0, dtype=float)
    c = _Corrector(problem, settings, n, x_unit(first) if settings.geometric else 1.0)
    unit = c.weight  # the Euclidean length in u of a unit step of the settings' norm
    if resume is not None:
        if resume.state is None or hasattr(problem, "accept"):
            raise SolveError("this branch cannot be resumed: it has no driver state, or its problem keeps "
                             "a state of its own along the branch")
        points, events = list(resume.points), list(resume.events)
        if keep_monitoring is not None and not all(keep_monitoring(pt) for pt in points):
            monitor = None
        u, reference = resume.state.u, resume.state.reference
        linear = c.linearize(u, points[-1].tangent if reference is None else reference, keep=reference is None)
        ds, curvature = resume.state.ds, resume.state.curvature
    else:
        points, events, ds = [], [], settings.ds
        u, reference, linear = _start(c, x0, lam0, settings, direction, start_tangent)
        points.append(_point(c, u, linear, 0, monitor))
        if keep_monitoring is not None and not keep_monitoring(points[-1]):
            monitor = None
        curvature = None  # (t - t_previous) / ds_previous: a second-order predictor from the last step
    t = linear.tangent
    costs = _Costs()
    left_start = any(abs(pt.lam - points[0].lam) >= settings.fold_window for pt in points)
    interrupt.keep()
    status, message = "max-steps", f"stopped after {settings.max_steps} steps"
    # with a second core, multipliers are computed beside the factors once they are seen to cost more than
    # handing them over (the branch is the same either way): the end point's where they need no factors
    # (``independent_monitor``), the midpoint check's in any case
    overlap, overlap_wanted = None, settings.geometric and available(problem, monitor)
    independent = bool(getattr(problem, "independent_monitor", False))
    speculate = False  # whether the last step needed a midpoint check (so the next one likely does)
    try:
        for _ in range(len(points) - 1, settings.max_steps):
            if overlap is None and overlap_wanted and \
                    max(costs.mean.get("monitor", 0.0) if independent else 0.0,
                        costs.mean.get("midpoint monitor", 0.0)) > OVERLAP_FROM:
                overlap = Overlap()
            why = stop()
            if why:
                status, message = "interrupted", f"{why} after {len(points)} points, at lam = {points[-1].lam:.8g}"
                break
            result, first, growth = None, True, 1.0
            while ds >= settings.ds_min:
                h = ds * unit
                predictor = u + h * t if curvature is None else u + h * t + 0.5 * h**2 * curvature
                # where Broyden fails on the full step, Newton from the same predictor mostly fails too (a fold
                # overshot), at a Jacobian an iteration: it is the fallback of the shortened steps only
                result = c.correct(predictor, t, linear, newton=not first)
                first = False
                if result is not None:
                    u_new, iterations = result
                    x_new, lam_new = c.split(u_new)
                    shortest = ds < 16 * settings.ds_min
                    if not shortest and \
                            _refused_without_tangent(c, settings, points[-1], u, u_new, x_new, lam_new, h, t):
                        result = None  # no factors, no multipliers for a step refused on its end point alone
                        ds /= 2
                        continue
                    multipliers, failure, midpoint = None, None, None
                    if overlap is not None and monitor is not None and not shortest:
                        # on the second thread while this one factors: the end's multipliers (where they
                        # need no factors), and those of the midpoint check (corrected here first) where the
                        # last step needed one
                        ahead = overlap.submit(monitor, x_new, lam_new) if independent else None
                        if speculate and points[-1].multipliers is not None:
                            u_mid = _midpoint_correction(c, u, t, h, curvature, linear)
                            midpoint = (u_mid, None if u_mid is None else overlap.submit(monitor, *c.split(u_mid)))
                        linear_new = costs.timed("linearize", c.linearize, u_new, t)
                        try:
                            multipliers = ahead.result() if ahead is not None else None
                        except SolveError as error:
                            failure = error  # raised below where the single thread would have asked for it
                    elif settings.geometric and monitor is not None and not shortest and \
                            costs.cheaper("monitor", "linearize"):
                        # the multipliers are cheaper than the factors here (a large harmonic balance): their
                        # guards first, and a step they refuse costs no factorisation (not on the shortest steps,
                        # which are taken whatever the guards say, and whose growth is the tangent guards')
                        try:
                            multipliers = costs.timed("monitor", monitor, x_new, lam_new)
                        except SolveError:  # asked again below, where the tangent guards would have let it be
                            multipliers = None
                        if multipliers is not None and min(_multiplier_guards(settings, points[-1], multipliers)) < 1:
                            result = None
                            ds /= 2
                            continue
                    if overlap is None or monitor is None or shortest:
                        linear_new = costs.timed("linearize", c.linearize, u_new, t)
                    t_new = linear_new.tangent
                    if settings.geometric:
                        # the guards that need no multipliers first: a step they refuse costs no stability
                        growth, refused = _geometric_growth(settings, points[-1], t_new, multipliers, iterations,
                                                            x_new, c.x_unit)
                        if monitor is not None and multipliers is None and not refused:
                            if failure is not None:
                                raise failure
                            multipliers = costs.timed("monitor", monitor, x_new, lam_new)
                            growth, refused = _geometric_growth(settings, points[-1], t_new, multipliers, iterations,
                                                                x_new, c.x_unit)
                    else:
                        refused = False
                    critical = settings.geometric and _near_critical(points[-1], t_new, multipliers,
                                                                     settings.midpoint_zone)
                    speculate = critical
                    if critical and not (refused or shortest):
                        refused = _midpoint_refuses(c, u, t, h, curvature, linear, points[-1], t_new, multipliers,
                                                    monitor, settings.guard_floor, settings.midpoint_zone, midpoint,
                                                    costs)
                    elif midpoint is not None and midpoint[1] is not None:
                        midpoint[1].cancel()  # not needed: dropped if it has not started
                    # a fold stepped over onto the other side: the branch turned sharply within one step
                    if shortest or (abs(float(np.dot(t, t_new))) >= settings.min_tangent_cos and not refused):
                        break
                    result = None
                ds /= 2
            if result is None:
                x_last, lam_last = c.split(u)
                status = "stalled"
                message = f"step size fell below {settings.ds_min:g} at lam = {lam_last:.8g} (Newton failed)"
                break
            new_point = _point(c, u_new, linear_new, iterations, monitor, multipliers)
            new_events = _events(c, points[-1], new_point, u, t, h, len(points) - 1, monitor, linear, left_start)
            if start_tangent is not None and len(points) == 1:
                # a switched branch starts on the branch point itself, where the bordered determinant vanishes
                new_events = [e for e in new_events if e.kind != "branch-point"]
            new_events = _unique_kinds([_known_branch_point(e, settings) for e in new_events])
            events += new_events
            points.append(new_point)
            if monitor is not None and keep_monitoring is not None and not keep_monitoring(new_point):
                monitor = None
            left_start = left_start or abs(new_point.lam - points[0].lam) >= settings.fold_window
            if hasattr(problem, "accept"):  # a problem with its own state along the branch (bordering vectors)
                problem.accept(new_point.x, new_point.lam)
            step_length = _norm(u_new - u)
            curvature = (t_new - t) / step_length if step_length > 0 else None
            u, t, reference, linear = u_new, t_new, t, linear_new
            if progress is not None:
                progress(len(points), new_point.lam)
            ending = [e for e in new_events if e.kind in settings.stop_at]
            if ending:
                status, message = "completed", f"reached a {ending[0].kind} at lam = {ending[0].point.lam:.8g}"
                break
            if settings.close_loops and len(points) > 10 and \
                    _norm(u - c.scaled(points[0].x, points[0].lam)) < 0.5 * ds * unit and \
                    (not settings.geometric or _relative_change(points[0].x, new_point.x, 0.01, c.x_unit) < 0.05):
                status, message = "completed", f"the branch closed on itself at lam = {new_point.lam:.8g}"
                break
            if not settings.lam_min <= new_point.lam <= settings.lam_max:
                status, message = "completed", f"left the range [{settings.lam_min:g}, {settings.lam_max:g}]"
                break
            if settings.geometric:
                factor = float(np.clip(growth, 0.5, 2.0))
            else:
                factor = np.clip(settings.target_iterations / max(iterations, 1), 0.5, 2.0)
            ds = float(np.clip(ds * factor, settings.ds_min, settings.ds_max))
    finally:
        if overlap is not None:
            overlap.close()
    return Branch(tuple(points), tuple(events), status, message, DriverState(u, ds, curvature, reference))


def continue_through(problem: Problem, start: Callable[[float], np.ndarray], settings: Settings,
                     direction: int = 1, monitor: Callable | None = None,
                     progress: Callable[[int, float], None] | None = None, resume: Branch | None = None,
                     first: float | None = None, extensions: int = 2,
                     stop: Callable[[], str | None] = interrupt.reason,
                     keep_monitoring: Callable[[Point], bool] | None = None) -> Branch:
    """:func:`continue_branch` through the range from its lower end (``direction`` 1) or its upper end.

    A start inside a stretch of several solutions (between two folds, one of them beyond the end) sees
    only part of it: the branch turns at the fold inside and leaves through the end it started from, or it
    never meets a fold at all (it started on the solution that goes on through the range), and either way
    the stretch inside the range is missed. So the branch is first probed from its start away from the
    range, without stability: a probe that turns and comes back past the start, or a branch that leaves
    through its start end, moves the start out (by the range's width, at most half a positive lower end,
    which stays above a quarter of itself; ``extensions`` times at most) and the branch is traced again
    from there. The first trace that crosses the range is returned; if none does, the one that covers most
    of it. ``start(lam)`` is the first guess at a start (asked once per start); ``first`` the lam a trace of
    this problem started from before (``resume``'s, by default): the trace begins at that start, unprobed.
    ``keep_monitoring``: as in :func:`continue_branch`, for every trace.

    A branch can also leave the range through an end and come back, past a fold beyond that end (a range
    inside a stretch of several solutions). So where a trace leaves through its far end it is probed on beyond
    it (without stability, PROBE_STEPS steps at most, as far as REACH of the larger of the range's width and
    the ends' distance from zero): where the probe comes back into the range, the trace goes on
    through the excursion with stability and back across the range; likewise through the end it started from,
    once it has been beyond the far end (at most EXCURSIONS returns).
    """
    width = settings.lam_max - settings.lam_min
    positive = direction > 0 and settings.lam_min > 0  # a frequency, say: it stays positive
    step = min(width, 0.5 * settings.lam_min) if positive else width
    beyond = REACH * max(abs(settings.lam_min), abs(settings.lam_max), width)
    guesses: dict[float, np.ndarray] = {}

    def widened(level: int) -> Settings:
        if direction > 0:
            lower = settings.lam_min - level * step
            return replace(settings, lam_min=max(lower, 0.25 * settings.lam_min) if positive else lower)
        return replace(settings, lam_max=settings.lam_max + level * step)

    def start_of(level: int) -> float:
        return widened(level).lam_min if direction > 0 else widened(level).lam_max

    def guess(lam: float) -> np.ndarray:  # a start costs a time integration: once for the probe and the trace
        if lam not in guesses:
            guesses[lam] = start(lam)
        return guesses[lam]

    def trace(level: int, resume: Branch | None = None) -> Branch:
        lam0 = start_of(level)
        window = widened(level)
        if resume is not None and resume.status == "interrupted" and resume.points and \
                not window.lam_min <= resume.points[-1].lam <= window.lam_max:
            # interrupted beyond an end (in an excursion or its probe): it had left the window there
            branch = replace(resume, status="completed", message="left the range")
        else:
            branch = continue_branch(problem, None if resume is not None else guess(lam0), lam0, window,
                                     direction, monitor, progress, resume=resume, stop=stop,
                                     keep_monitoring=keep_monitoring)
        while True:
            outside = _excursion(problem, branch, window, beyond, direction, stop)
            if outside is None:
                break
            if isinstance(outside, Branch):  # the probe was interrupted: resumed, the branch is probed again
                why = outside.message.split(" after ")[0]
                return replace(branch, status="interrupted", message=f"{why} after {len(branch.points)} points, "
                                                                     f"at lam = {branch.points[-1].lam:.8g}")
            branch = continue_branch(problem, None, lam0, outside, direction, monitor, progress,
                                     resume=replace(branch, status="interrupted"), stop=stop,
                                     keep_monitoring=keep_monitoring)
        if branch.status == "completed" and branch.message.startswith("left the range"):  # the range, not the window
            branch = replace(branch, message=f"left the range [{window.lam_min:g}, {window.lam_max:g}]")
        return branch

    def backs_out(branch: Branch) -> bool:
        last = branch.points[-1].lam if branch.points else settings.lam_min
        return branch.status == "completed" and (last < settings.lam_min if direction > 0 else last > settings.lam_max)

    def reach(branch: Branch) -> float:  # how far into the range the branch got
        lams = [pt.lam for pt in branch.points] or [start_of(0)]
        return max(lams) - settings.lam_min if direction > 0 else settings.lam_max - min(lams)

    first = resume.points[0].lam if first is None and resume is not None and resume.points else first
    level = 0 if first is None else next((k for k in range(extensions + 1) if start_of(k) == first), 0)
    traced: dict[int, Branch] = {}
    # the probe runs over the stretch the first move would add: from the start to the next start out
    behind = replace(settings, lam_min=start_of(1), lam_max=start_of(0)) if direction > 0 else \
        replace(settings, lam_min=start_of(0), lam_max=start_of(1))
    if first is not None or not _between_folds(problem, guess(start_of(0)), start_of(0), behind, direction, stop):
        traced[level] = trace(level, resume)
        if not backs_out(traced[level]):
            return traced[level]
    while level < extensions and start_of(level + 1) != start_of(level):
        level += 1
        try:
            traced[level] = trace(level)
        except SolveError:  # no start found out there: what was traced so far stands
            break
        if not backs_out(traced[level]) or traced[level].status == "interrupted":
            return traced[level]
    if 0 not in traced and first is None:
        traced[0] = trace(0)
    return max(sorted(traced.items()), key=lambda item: reach(item[1]))[1]


# how far beyond an end of the range a branch that left through it is probed for a fold that brings it back: this
# many steps at most (the seed's band seen from inside takes 31 and 40), within REACH of the larger of the
# range's width and the ends' distance from zero; and how often one trace goes on through such an excursion
PROBE_STEPS = 60
# a monitor that takes longer than this (s) on average is computed on a second thread where it can be
# (thread hand-overs cost tens of microseconds)
OVERLAP_FROM = 1e-3
REACH = 0.1
EXCURSIONS = 4


def _excursion(problem: Problem, branch: Branch, window: Settings, beyond: float, direction: int,
               stop: Callable[[], str | None]) -> Settings | Branch | None:
    """Where ``branch`` left ``window`` through its far end (or through the end it started from, once it has been
    beyond the far end) and, probed on beyond it (no stability), comes back into the window: the window widened at
    that end by ``beyond`` (to trace the excursion with stability); None otherwise, and after EXCURSIONS returns.
    A branch that turns within the range and leaves where it started has its start moved out instead (see
    :func:`continue_through`). Decided on the branch's points alone, so that a resumed branch is traced on as
    the uninterrupted one was; an interrupted probe gives its branch in place of the window."""
    if branch.status != "completed" or not branch.points or branch.state is None or hasattr(problem, "accept"):
        return None
    lams = np.array([pt.lam for pt in branch.points])
    inside = (lams >= window.lam_min) & (lams <= window.lam_max)
    if inside[-1] or np.count_nonzero(~inside[:-1] & inside[1:]) >= EXCURSIONS:
        return None
    high = lams[-1] > window.lam_max
    been_beyond_far = np.any(lams[:-1] > window.lam_max) if direction > 0 else np.any(lams[:-1] < window.lam_min)
    if high != (direction > 0) and not been_beyond_far:
        return None
    if high:
        probe_window = replace(window, lam_min=window.lam_max, lam_max=window.lam_max + beyond)
    else:
        lower = window.lam_min - beyond
        probe_window = replace(window, lam_min=max(lower, 0.25 * window.lam_min) if window.lam_min > 0 else lower,
                               lam_max=window.lam_min)
    probe_window = replace(probe_window, max_steps=len(branch.points) - 1 + PROBE_STEPS)
    probe = continue_branch(problem, None, 0.0, probe_window, direction, resume=replace(branch, status="interrupted"),
                            stop=stop)
    if probe.status == "interrupted":
        return probe
    back = probe.points[-1].lam
    if probe.status != "completed" or not (back < probe_window.lam_min if high else back > probe_window.lam_max):
        return None
    return replace(window, lam_max=probe_window.lam_max) if high else replace(window, lam_min=probe_window.lam_min)


def _between_folds(problem: Problem, x0: np.ndarray, lam0: float, behind: Settings, direction: int,
                   stop: Callable[[], str | None]) -> bool:
    """Whether the branch through (x0, lam0), traced over ``behind`` away from the range (without stability),
    turns and comes back past lam0: then lam0 lies between two folds, the nearer one behind the start."""
    if not behind.lam_min < behind.lam_max:
        return False
    try:
        probe = continue_branch(problem, x0, lam0, behind, -direction, stop=stop)
    except SolveError:
        return False  # the start itself fails: the trace says so
    last = probe.points[-1].lam if probe.points else lam0
    return probe.status == "completed" and (last > lam0 if direction > 0 else last < lam0)


def _geometric_growth(settings: Settings, before: Point, t_new: np.ndarray, multipliers,
                      iterations: int, x_new: np.ndarray | None = None, x_scale: float = 0.0) -> tuple[float, bool]:
    """How the step that led from ``before`` to a point with tangent ``t_new`` (and these multipliers) did:
    the factor the next step may grow by (the smallest of the tangent's turn, the corrector's iterations and
    each guard against their targets) and whether a guard refuses the step."""
    angle = math.acos(float(np.clip(before.tangent @ t_new, -1.0, 1.0)))
    aims = [settings.target_angle / max(angle, 1e-12), settings.target_iterations / max(iterations, 1)]
    guards = [settings.max_angle / max(angle, 1e-12), _bound(before.tangent[-1], t_new[-1], 0.0, settings.guard_floor)]
    if x_new is not None:
        change = _relative_change(before.x, x_new, 0.01, x_scale)
        guards.append(settings.max_relative_change / change if change > 0 else np.inf)
    worst = min(guards + _multiplier_guards(settings, before, multipliers))
    return min(min(aims), worst), worst < 1


def _multiplier_guards(settings: Settings, before: Point, multipliers) -> list[float]:
    """The guards on the multipliers of a step from ``before`` (see :func:`_geometric_growth`; none without
    multipliers at both ends): each bound over the change it allows, below 1 where the step is refused."""
    if before.multipliers is None or multipliers is None:
        return [np.inf]
    guards = []
    for kind, allowed in (("period-doubling", 1), ("neimark-sacker", 2)):
        if abs(_outside(before.multipliers, kind) - _outside(multipliers, kind)) > allowed:
            guards.append(0.25)  # two events of one kind in a step: the locator could not tell them apart
    a = np.sort(np.abs(before.multipliers))[::-1]
    b = np.sort(np.abs(multipliers))[::-1]
    if len(a) == len(b):
        near = (a > 0.5) | (b > 0.5)
        guards += [_bound(mu_a, mu_b, 1.0, settings.guard_floor) for mu_a, mu_b in zip(a[near], b[near])]
    return guards or [np.inf]


class _Costs:
    """Running means of how long the driver's calls take, so that of two checks that can each refuse a step
    the cheaper runs first (the decision is the same either way; the work on a refused step is not)."""

    def __init__(self):
        self.mean: dict[str, float] = {}

    def timed(self, name: str, function, *arguments):
        start = time.perf_counter()
        result = function(*arguments)
        seconds = time.perf_counter() - start
        self.mean[name] = seconds if name not in self.mean else 0.8 * self.mean[name] + 0.2 * seconds
        return result

    def cheaper(self, first: str, second: str) -> bool:
        """Whether ``first`` has been measured to take less time than ``second``."""
        return first in self.mean and second in self.mean and self.mean[first] < self.mean[second]


def _refused_without_tangent(c: _Corrector, settings: Settings, before: Point, u, u_new, x_new, lam_new: float,
                             h: float, t) -> bool:
    """Whether a step of length h along t is refused on what its corrected end point (u_new; unscaled, x_new and
    lam_new) shows alone: the corrector converged far from the predictor (branch jumping), the step passes the
    lam of a known branch point (a branch that arrives at the tip of a pitchfork turns there, one that passes it
    has jumped onto the branch it meets), or an unknown changes by more than its bound (the geometric control's
    guard on the relative change)."""
    if _norm(u_new - u - h * t) > settings.max_correction * h:
        return True
    if any((before.lam - lam) * (lam_new - lam) < 0 for lam in settings.stop_at_lam):
        return True
    if not settings.geometric:
        return False
    change = _relative_change(before.x, x_new, 0.01, c.x_unit)
    return change > 0 and settings.max_relative_change / change < 1


def _near_critical(before: Point, t_new: np.ndarray, multipliers, zone: float) -> bool:
    """Whether a test function is within ``zone`` of zero at either end of a step (the tangent's lam
    component, a multiplier's distance from the unit circle): there an excursion across zero and back could
    fit between the ends, which the guards on the ends' change cannot see."""
    if abs(before.tangent[-1]) < zone or abs(t_new[-1]) < zone:
        return True
    return any(m is not None and bool(np.any(np.abs(np.abs(m) - 1) < zone)) for m in (before.multipliers, multipliers))


def _midpoint_correction(c: _Corrector, u, t, h: float, curvature, linear: Linearization):
    """The point halfway along a step of length h from u along t, corrected from the factors ``linear`` (None
    if the correction fails)."""
    half = 0.5 * h
    predictor = u + half * t if curvature is None else u + half * t + 0.5 * half**2 * curvature
    result = c.correct(predictor, t, linear, newton=False)
    return None if result is None else result[0]


def _midpoint_refuses(c: _Corrector, u, t, h: float, curvature, linear: Linearization, before: Point,
                      t_new: np.ndarray, multipliers, monitor, floor: float, zone: float,
                      ahead: tuple | None = None, costs: _Costs | None = None) -> bool:
    """Whether the point halfway along a step shows what its ends do not: a test function of the same sign
    at both ends and the other sign there (two events of a kind inside the step: a fold pair, a narrow
    unstable stretch), or a monitored quantity off the straight line between the ends by more than
    ``floor``. A midpoint that cannot be corrected refuses too. ``ahead``: the midpoint already corrected
    and the future of its multipliers on another thread (or None: its correction failed); ``costs``: where the
    midpoint's multipliers are timed (as "midpoint monitor")."""
    u_mid, mu_ahead = ahead if ahead is not None else (_midpoint_correction(c, u, t, h, curvature, linear), None)
    if u_mid is None:
        return True
    a, b = before.tangent[-1], t_new[-1]
    if min(abs(a), abs(b)) < zone:  # the tangent there only where a fold pair could hide in the step
        if mu_ahead is not None and not getattr(c.problem, "independent_monitor", False):
            mu_ahead.exception()  # done first: the factors there take the work of the multipliers (shooting)
        m = c.linearize(u_mid, t).tangent[-1]
        if (np.sign(a) == np.sign(b) != np.sign(m)) or \
                abs(m - 0.5 * (a + b)) > min(floor, max(0.5 * abs(m), 1e-3)):
            return True
    if multipliers is None or before.multipliers is None:
        return False
    if mu_ahead is not None:
        mu_mid = mu_ahead.result()
    elif costs is not None:
        mu_mid = costs.timed("midpoint monitor", monitor, *c.split(u_mid))
    else:
        mu_mid = monitor(*c.split(u_mid))
    for kind in ("period-doubling", "neimark-sacker"):
        counts = [_outside(mu, kind) for mu in (before.multipliers, mu_mid, multipliers)]
        if counts[0] == counts[2] != counts[1]:
            return True
    moduli = [np.sort(np.abs(mu))[::-1] for mu in (before.multipliers, mu_mid, multipliers)]
    if len({len(v) for v in moduli}) == 1:
        # off the straight line by more than the floor, or by more than half its distance from the circle
        # there (near the circle the straight line cannot tell a crossing and return from a near miss)
        allowed = np.minimum(floor, np.maximum(0.5 * np.abs(moduli[1] - 1), 1e-3))
        if np.any(np.abs(moduli[1] - 0.5 * (moduli[0] + moduli[2])) > allowed):
            return True
    return False


def _bound(before: float, after: float, critical: float, floor: float) -> float:
    """The bound on a monitored quantity's change in a step (``floor`` plus half its distance from
    ``critical`` at the step's start) over the change it made."""
    change = abs(after - before)
    allowed = floor + 0.5 * abs(before - critical)
    return allowed / change if change > 0 else np.inf


def x_unit(x: np.ndarray) -> float:
    """The unit of the unknowns in the geometric norm: the largest of the branch's first solution (1 if it
    is zero), so that the model's units do not set the balance between x and lam."""
    size = _max_abs(np.asarray(x, dtype=float)) if len(x) else 0.0
    return size if size > 0 and math.isfinite(size) else 1.0


def _relative_change(x_old: np.ndarray, x_new: np.ndarray, floor: float, scale: float = 0.0) -> float:
    """The largest change of an unknown in a step relative to its size (at least ``floor`` times the largest
    unknown's, or times ``scale``, the branch's): a small orbit's fold next to large static values is a speck in
    any norm of the whole vector, but its coefficients change by tens of per cent where a step jumps over it.
    The ``scale`` floor keeps a solution that dies out (an amplitude going to zero) from stalling the steps."""
    size = np.maximum(np.maximum(np.abs(x_old), np.abs(x_new)), floor * max(_max_abs(x_old), scale, 1e-300))
    return float(np.max(np.abs(x_new - x_old) / size))


def _start(c: _Corrector, x0, lam0: float, settings: Settings, direction: int, start_tangent) -> tuple:
    """The first point (scaled), the reference of its linearisation and the linearisation (with the tangent);
    x0 is on the branch already (corrected at fixed lam0, or a branch point with ``start_tangent``)."""
    u = c.scaled(np.asarray(x0, dtype=float), lam0)
    if start_tangent is None:  # x0 is on the branch already (Newton at fixed lam0 above)
        guess = np.zeros(len(u))
        guess[-1] = direction
        return u, guess, c.linearize(u, guess)
    t = np.array(start_tangent, dtype=float)
    t[:-1] /= c.x_unit
    t[-1] /= c.lam_unit
    t /= np.linalg.norm(t)
    return u, None, c.linearize(u, t, keep=True)


def _unique_kinds(events: list[Event]) -> list[Event]:
    """One event of each kind per step (a fold relabelled as a known branch point and the determinant's own)."""
    kinds: set[str] = set()
    return [e for e in events if not (e.kind in kinds or kinds.add(e.kind))]


def _known_branch_point(event: Event, settings: Settings) -> Event:
    if event.kind in ("fold", "branch-point") and any(
            abs(event.point.lam - lam) <= 1e-6 * (1 + abs(lam)) for lam in settings.stop_at_lam):
        return replace(event, kind="branch-point") if "branch-point" in settings.stop_at else event
    return event


def _point(c: _Corrector, u, linear: Linearization, iterations, monitor, multipliers=None) -> Point:
    x, lam = c.split(u)
    if multipliers is None and monitor is not None:
        multipliers = monitor(x, lam)
    return Point(x, lam, linear.tangent, iterations, multipliers, linear.bordered)


def _outside(multipliers: np.ndarray, kind: str) -> int:
    """Number of multipliers of a kind outside the unit circle."""
    tol = 1e-9
    real = np.abs(multipliers.imag) <= 1e-7 * np.maximum(1, np.abs(multipliers))
    outside = np.abs(multipliers) > 1 + tol
    if kind == "period-doubling":
        return int(np.sum(outside & real & (multipliers.real < 0)))
    return int(np.sum(outside & ~real))


# a location ends where its test function is this close to zero: a multiplier's modulus is no more accurate
# (the seed model's monodromy at 200 RK4 steps a period is good to 1e-8 - 1e-6); at a fold lam is stationary
# along the arc, so a lam component t of the tangent puts lam within t^2 / (2 curvature) of the turn
TEST_ACCURACY = {"fold": 1e-9, "period-doubling": 1e-10, "neimark-sacker": 1e-10}


def _test_value(point: Point, kind: str, reference: Point) -> float:
    """Scalar whose sign change marks the event (``reference``: the bracket's first point, for scaling)."""
    if kind == "fold":
        return float(point.tangent[-1])
    if kind == "branch-point":
        sign, logdet = point.bordered
        return sign * float(np.exp(np.clip(logdet - reference.bordered[1], -700, 700)))
    # each multiplier of the kind once (one of a complex pair): the parity of the count outside the unit
    # circle flips whenever one of them crosses it, whichever it is, and the smallest distance from the
    # circle goes to zero there, so -(-1)^outside x distance is continuous with its zeros at the crossings
    # (the largest modulus is not: it does not change sign where a second pair crosses while one is outside)
    mu = point.multipliers
    real = np.abs(mu.imag) <= 1e-7 * np.maximum(1, np.abs(mu))
    candidates = mu[real & (mu.real < 0)] if kind == "period-doubling" else mu[~real & (mu.imag > 0)]
    if len(candidates) == 0:
        return -1.0
    distance = np.abs(candidates) - 1
    return float((-1) ** (1 + int(np.sum(distance > 0))) * np.min(np.abs(distance)))


def _events(c, before: Point, after: Point, u, t, ds, index, monitor, linear=None,
            folds: bool = True) -> list[Event]:
    found = []
    kinds = []
    if folds and np.sign(before.tangent[-1]) != np.sign(after.tangent[-1]):
        kinds.append("fold")
    if before.bordered[0] != after.bordered[0] and before.bordered[0] != 0 and after.bordered[0] != 0:
        kinds.append("branch-point")
    if before.multipliers is not None and after.multipliers is not None:
        for kind in ("period-doubling", "neimark-sacker"):
            if _outside(before.multipliers, kind) != _outside(after.multipliers, kind):
                kinds.append(kind)
    for kind in kinds:
        located, ok = _locate(c, u, t, ds, kind, before, after, monitor, linear)
        found.append(Event(kind, located, index, ok, (before.lam, after.lam)))
    return found


def _locate(c: _Corrector, u, t, ds, kind, before: Point, after: Point, monitor,
            linear: Linearization | None = None) -> tuple[Point, bool]:
    """Illinois iteration on the arclength s in (0, ds) for the event's test function.

    It ends when the bracket or the trial's move is below ``locate_tol`` ds. Returns the located point (with
    its multipliers) and whether the location succeeded (False: the corrector failed inside the bracket, and
    the point is the last one reached).
    """
    f_a, f_b = _test_value(before, kind, before), _test_value(after, kind, before)
    a, b = 0.0, ds
    best = after
    side, s_previous = 0, None
    tol = c.settings.locate_tol * max(ds, 1e-12)
    # a period doubling's or Neimark-Sacker point's test function is in the multipliers, a fold's or a branch
    # point's in the linearisation: each trial gets only what its test needs, the located point both
    multipliers_only = kind in ("period-doubling", "neimark-sacker")
    located, u_best = True, None
    for _ in range(60):
        s = secant(a, f_a, b, f_b)
        result = c.correct(u + s * t, t, linear)
        if result is None:
            located = False
            break
        u_best, iterations = result
        if multipliers_only:
            x_s, lam_s = c.split(u_best)
            best = Point(x_s, lam_s, t, iterations, monitor(x_s, lam_s))
        else:
            best = _point(c, u_best, c.linearize(u_best, t), iterations, None)
        f_s = _test_value(best, kind, before)
        if abs(b - a) < tol or abs(f_s) <= TEST_ACCURACY.get(kind, 0.0) or \
                (s_previous is not None and abs(s - s_previous) < tol):
            break
        a, f_a, b, f_b, side = illinois_update(a, f_a, b, f_b, s, f_s, side)
        s_previous = s
    if multipliers_only and best is not after:
        linearization = c.linearize(u_best, t)
        best = replace(best, tangent=linearization.tangent, bordered=linearization.bordered)
    return _with_multipliers(best, monitor), located


def _with_multipliers(point: Point, monitor) -> Point:
    if monitor is None or point.multipliers is not None:
        return point
    return replace(point, multipliers=monitor(point.x, point.lam))
