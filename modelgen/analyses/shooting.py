"""Periodic solutions by shooting with continuation and branch switching: the API behind ``modelgen shoot``.

Results are :class:`~modelgen.responses.FrequencyResponse` objects, as for
harmonic balance, so both print, plot and export the same way.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable, Sequence

import numpy as np

from ..process.errors import SolveError
from ..process.memory import format_bytes
from ..pipeline import Model
from ..responses import FrequencyResponse, OrbitMeasures, package_branch
from ..solvers.continuation import DEFAULT_DS_MAX, Branch, Settings, continue_branch, continue_through
from ..solvers.accuracy import ShootingAccuracy
from ..solvers.tolerance import check_tolerance, more_resolution
from ..solvers.integrate import settle
from ..solvers.shooting import (Shooting, ShootingProblem, build_shooting, check_memory, memory_estimate,
                                spread_over_segments)


# RK4's global error falls as steps^-4 (the step-doubling estimate on the seed model: 1.6e-7, 9.8e-9, 6.2e-10,
# 3.9e-11 at 100, 200, 400, 800 steps a period, with the contact changes located)
RK4_RATE = 4.0
MAX_STEPS_PER_PERIOD = 6400


def shooting_for(model: Model, steps: int, segments: int, nu: int, events: bool = True) -> Shooting:
    """Shooting of a model on its (compiled, cached) kernel."""
    return build_shooting(model.kernel(), steps, segments, nu, events)


class _OrbitMeasures:
    """Extremes of every named coordinate along the orbit, from the RK4 steps of nu periods."""

    def __init__(self, model: Model, steps: int, events: bool = True):
        self.maps = model.period_maps(steps, events=events)
        self.orbit = OrbitMeasures(model.casadi, model.scales()[1])

    def __call__(self, x0, p, nu: int):
        _, _, Y = self.maps.trajectory(x0, p, periods=nu)
        return self.orbit(Y[:-1])


def _package(model: Model, shooting: Shooting, branch: Branch, p, measures: _OrbitMeasures,
             traced: Branch | None = None, tol: float | None = None) -> FrequencyResponse:
    n = model.casadi.n_states
    return package_branch(model, branch, p, None, lambda x, omega, q: measures(x[:n], q, shooting.nu),
                          0, shooting.steps_per_period, shooting.nu, traced, ShootingAccuracy(shooting), tol)


class _Tracer:
    """Traces branches, each taken from an earlier run when it has it, keyed by (nu, start lam).

    A stored branch that ended is used as it is, an interrupted one is continued (see ``continue_branch``); so
    a resumed run retraces nothing and goes on where the interrupted one stopped, through the same switching
    decisions.
    """

    def __init__(self, stored: Sequence[tuple[int, Branch]] = ()):
        self.stored = {(nu, branch.points[0].lam): branch for nu, branch in stored}

    def __call__(self, nu: int, problem, start: Callable[..., np.ndarray], lam0: float, settings: Settings,
                 direction: int, monitor, progress, start_tangent=None) -> Branch:
        """The branch from an end of the range (``start(lam)`` its first guess at lam) or, with ``start_tangent``,
        from a branch point at lam0 (``start()`` the point)."""
        previous = self.stored.get((nu, lam0))
        if start_tangent is None:  # from an end of the range through it, the start moved out if need be
            beyond = [b for (n, lam), b in self.stored.items()
                      if n == nu and (lam < settings.lam_min if direction > 0 else lam > settings.lam_max)]
            return continue_through(problem, start, settings, direction, monitor, progress,
                                    resume=previous or (beyond[0] if beyond else None))
        x0 = start() if previous is None else None
        return continue_branch(problem, x0, lam0, settings, direction, monitor, progress, start_tangent,
                               resume=previous)


def shooting_start(model: Model, omega: float, p: np.ndarray, steps: int, periods: int = 300) -> np.ndarray:
    """State on the steady orbit reached by time integration from the static equilibrium (at most ``periods``)."""
    q = np.array(p, dtype=float)
    q[0] = omega
    return settle(model.period_maps(steps), model.rest_state(), q, periods)


def shooting_response(model: Model, omega_min: float, omega_max: float, steps: int = 200, segments: int = 1,
                      nu: int = 1, ds: float | None = None, ds_max: float | None = None, max_steps: int = 5000,
                      direction: str = "up", switch: bool = True, max_switches: int = 4,
                      progress: Callable[[int, float], None] | None = None,
                      events: bool = True, resume: Sequence[tuple[int, Branch]] = (),
                      tol: float | None = None, max_steps_per_period: int = MAX_STEPS_PER_PERIOD,
                      ) -> list[FrequencyResponse]:
    """The branch from one end of the range, then (``switch``) the period-doubled branches born on it.

    Returns the responses in the order they were traced: the first is the
    starting branch, each later one starts at a period doubling of an earlier one.
    ``events``: locate contact changes within the RK4 steps (fourth order across the backlash kinks).
    ``resume``: (nu, solver branch) of the responses of an interrupted run with the same arguments.
    An interrupted branch ends the tracing: the responses so far are returned, the last one interrupted.
    Every point and event carries its RK4 error estimate (step doubling); with ``tol`` the branches are
    traced again with more steps per period (``steps`` is the first try) until the largest estimate is
    within it, or ``max_steps_per_period`` or the memory is reached (the responses then say they are not).
    """
    check_tolerance(tol)
    while True:
        responses = _shooting_responses(model, omega_min, omega_max, steps, segments, nu, ds, ds_max, max_steps,
                                        direction, switch, max_switches, progress, events, resume, tol)
        worst = max((r.max_error for r in responses if r.max_error is not None), default=None)
        if tol is None or resume or worst is None or worst <= tol or \
                any(r.status not in ("completed", "max-steps") for r in responses):
            return responses
        following = more_resolution(steps, worst, tol, RK4_RATE, max_steps_per_period)
        if following is None:
            return responses
        following += -following % segments
        try:
            _check_switching_memory(model, following, segments, nu, max_switches if switch else 0)
        except SolveError:
            return responses
        steps = following


def _shooting_responses(model: Model, omega_min: float, omega_max: float, steps: int, segments: int, nu: int,
                        ds, ds_max, max_steps: int, direction: str, switch: bool, max_switches: int, progress,
                        events: bool, resume, tol) -> list[FrequencyResponse]:
    if not (np.isfinite(omega_min) and np.isfinite(omega_max)) or omega_min <= 0 or omega_min >= omega_max:
        raise SolveError(f"need 0 < omega_min < omega_max, got {omega_min:g}, {omega_max:g}")
    _check_switching_memory(model, steps, segments, nu, max_switches if switch else 0)
    ds_max = ds_max if ds_max is not None else DEFAULT_DS_MAX
    settings = Settings(lam_min=omega_min, lam_max=omega_max, ds=min(ds or ds_max, ds_max), ds_max=ds_max,
                        max_steps=max_steps, geometric=True)
    shooting = shooting_for(model, steps, segments, nu, events)
    p = model.casadi.parameter_vector(omega_min)
    lam0 = omega_min if direction == "up" else omega_max
    problem = ShootingProblem(shooting, p)
    measures = _OrbitMeasures(model, steps, events)
    trace = _Tracer(resume)
    branch = trace(nu, problem, lambda lam: spread_over_segments(shooting, shooting_start(model, lam, p, steps), lam, p),
                   lam0, settings, 1 if direction == "up" else -1, problem.multipliers, progress)
    responses = [_package(model, shooting, branch, p, measures, tol=tol)]
    if branch.status == "interrupted":
        return responses
    queue = [(shooting, problem, branch)]
    reached: list[tuple[int, float]] = []  # (nu, lam) where a switched branch met its parent again
    traced: list[tuple[int, Branch]] = []
    while switch and queue and len(responses) <= max_switches:
        parent_shooting, parent_problem, parent = queue.pop(0)
        for event in parent.events:
            if event.kind != "period-doubling" or len(responses) > max_switches:
                continue
            lam = event.point.lam
            if any(nu == 2 * parent_shooting.nu and abs(lam - end) < 1e-3 * (1 + abs(lam)) for nu, end in reached):
                continue  # the period-2 branch born here was already traced from its other end
            if any(_passes_near(branch_, event.point, parent_shooting.n_states, settings.ds_max)
                   for nu, branch_ in traced if nu == 2 * parent_shooting.nu):
                continue
            others = tuple(e.point.lam for e in parent.events if e.kind == "period-doubling" and e is not event)
            child = _switch(model, parent_shooting, parent_problem, event.point, settings, p, progress, others, trace)
            if child is None:
                continue
            child_shooting, child_problem, child_branch, raw = child
            traced.append((child_shooting.nu, child_branch))
            responses.append(_package(model, child_shooting, child_branch, p, measures, raw, tol))
            if child_branch.status == "interrupted":
                return responses
            if child_branch.message.startswith("reached a branch-point"):
                reached.append((child_shooting.nu, child_branch.points[-1].lam))
            queue.append(child[:3])
    return responses


def _check_switching_memory(model: Model, steps: int, segments: int, nu: int, doublings: int) -> None:
    """Refuse up front what the branch, or the deepest period-doubled one (period 2^doublings nu T), cannot fit."""
    n, n_out = model.casadi.n_states, len(model.casadi.outputs)
    check_memory(n, n_out, steps, segments, nu)
    if doublings:
        factor = 2**doublings
        hint = (f"that is branch switching down to period {factor * nu} T; --no-switch needs about "
                f"{format_bytes(memory_estimate(n, n_out, steps, segments, nu))}")
        check_memory(n, n_out, steps, segments * factor if segments > 1 else 1, nu * factor, hint)


def _passes_near(branch: Branch, point, n: int, ds: float) -> bool:
    """Whether a traced branch comes back to a bifurcation point (so it was born there too)."""
    target = np.concatenate([point.x[:n], [point.lam]])
    return any(np.linalg.norm(np.concatenate([pt.x[:n], [pt.lam]]) - target) < 5 * ds for pt in branch.points[5:])


def _switch(model, shooting: Shooting, problem: ShootingProblem, point, settings: Settings, p, progress,
            other_doublings: tuple[float, ...] = (), trace: _Tracer | None = None):
    """Start the period-2 branch at a period doubling along the Floquet vector of the multiplier -1.

    It ends where it meets a period-1 branch again: a branch point of the doubled problem, which at another
    period doubling of the parent (``other_doublings``) shows as a vertical tangent. Returns the doubled
    shooting, its problem, the branch without its start (the parent's orbit) and the branch as traced.
    """
    n = shooting.n_states
    monodromy = problem.monodromy(point.x, point.lam)
    values, vectors = np.linalg.eig(monodromy)
    k = int(np.argmin(np.abs(values + 1)))
    if abs(values[k].imag) > 1e-6 or values[k].real > 0:
        return None
    v = np.real(vectors[:, k])
    v /= np.linalg.norm(v)
    doubled = shooting_for(model, shooting.steps_per_period, shooting.segments * 2 if shooting.segments > 1 else 1,
                           shooting.nu * 2, shooting.events)
    q = np.array(p, dtype=float)
    q[0] = point.lam
    child_problem = ShootingProblem(doubled, p)
    x0 = spread_over_segments(doubled, point.x[:n], point.lam, q)  # also needed for the tangent
    # Tangent of the new branch: the Floquet vector carried along the segments, no change in lam.
    directions = [v]
    phases = doubled.start_phases()
    for segment in range(doubled.segments - 1):
        _, A, _ = doubled.segment(x0[segment * n:(segment + 1) * n], phases[segment], q)
        directions.append(A @ directions[-1])
    tangent = np.concatenate([*directions, [0.0]])
    # The period-2 branch ends where it meets a period-1 branch again (a branch point of the doubled problem).
    # A small first step: a full step along the unit Floquet vector can overshoot a small-amplitude orbit and
    # converge far along the new branch, leaving its start near the bifurcation untraced.
    # The PD is a pitchfork of the doubled problem whose tip turns in lam: that turn is the bifurcation, not a
    # fold, and the sign flips of the tiny lam component there are not folds until the branch leaves a window.
    child_settings = replace(settings, ds=max(settings.ds / 20, settings.ds_min), stop_at=("branch-point",),
                             stop_at_lam=other_doublings, fold_window=1e-3 * (1 + abs(point.lam)))
    trace = trace or _Tracer()
    raw = trace(doubled.nu, child_problem, lambda: x0, point.lam, child_settings, 1, child_problem.multipliers,
                progress, tangent)
    branch = raw
    if len(branch.points) < 3 and branch.status != "interrupted":
        return None
    # The start is the period-1 orbit itself; drop it so the branch holds period-2 points only.
    events = tuple(e for e in branch.events if e.after_index > 0)
    branch = Branch(branch.points[1:], events, branch.status, branch.message)
    return doubled, child_problem, branch, raw
