"""Single and multiple shooting on the RK4 flow of the integration kernel.

The orbit of period nu T (T = 2 pi / Omega) is split into m segments of
K = N nu / m RK4 steps each, starting at the phases s_k = 2 pi nu k / m of the
excitation. Unknowns are the segment start states X = [x_0; ...; x_{m-1}]; the
residual is

    R_k = phi_K(x_k, s_k) - x_{(k+1) mod m}

with Jacobian blocks A_k = d phi / d x_k and -I. A_k is the product of the
step Jacobians (the variational equations of the discrete flow, in C), and
the derivative along the continuation parameter comes with it. The monodromy
matrix is A_{m-1} ... A_0 and its eigenvalues are the Floquet multipliers.

By default every contact change (a clearance's switching function crossing
zero) is located within its step and the step restarted there, so the flow
stays fourth-order accurate across the kinks of the backlash force; the
saltation matrix at each crossing is the identity for the continuous backlash
force and is applied for a right-hand side that jumps (damping in contact only).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..process.errors import SolveError
from ..process.memory import format_bytes, require
from ..numeric.kernel import Kernel, OnKernel
from .rk4 import IntegrationError, check_steps


@dataclass(frozen=True)
class Shooting(OnKernel):
    """Shooting on one kernel: N steps per excitation period, m segments over nu periods."""

    kernel: Kernel
    steps_per_period: int
    segments: int
    nu: int
    events: bool = True

    @property
    def n_states(self) -> int:
        """Number of states of the model."""
        return self.kernel.n

    @property
    def n_unknowns(self) -> int:
        """Number of unknowns: the states at the start of every segment."""
        return self.segments * self.n_states

    @property
    def steps_per_segment(self) -> int:
        """RK4 steps of one segment."""
        return self.steps_per_period * self.nu // self.segments

    def start_phases(self) -> np.ndarray:
        """Excitation phase at the start of each segment."""
        return 2 * np.pi * self.nu * np.arange(self.segments) / self.segments

    def start_times(self, omega: float) -> np.ndarray:
        """Time at the start of each segment at the frequency omega."""
        return self.start_phases() / omega

    def advance(self, x0, s0: float, p) -> np.ndarray:
        """End state of the segment from phase s0."""
        try:
            return self.kernel.advance(x0, p, s0, 2 * np.pi / self.steps_per_period, self.steps_per_segment,
                                       self.events)[0]
        except SolveError as exc:
            raise IntegrationError(f"shooting: {exc}", float(p[0]), 0) from None

    def segment(self, x0, s0: float, p, dp=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """End state of the segment from phase s0, its Jacobian and its derivative along dp (default: Omega)."""
        if dp is None:
            dp = np.zeros(len(p))
            dp[0] = 1.0
        try:
            return self.kernel.segment(x0, p, dp, s0, 2 * np.pi / self.steps_per_period, self.steps_per_segment,
                                       self.events)
        except SolveError as exc:
            raise IntegrationError(f"shooting: {exc}", float(p[0]), 0) from None


def check_shooting(steps_per_period: int, segments: int, nu: int) -> None:
    """Refuse shooting settings that cannot work: the steps, a positive number of segments dividing the orbit's steps,
    a positive period multiple.
    """
    check_steps(steps_per_period)
    if int(segments) != segments or segments < 1:
        raise SolveError(f"shooting needs at least one segment, got {segments}")
    if int(nu) != nu or nu < 1:
        raise SolveError(f"the period multiple nu must be a positive integer, got {nu}")
    if (steps_per_period * nu) % segments:
        raise SolveError(f"{segments} segments must divide the {steps_per_period * nu} RK4 steps of the orbit")


def memory_estimate(n_states: int, n_outputs: int, steps_per_period: int, segments: int, nu: int) -> int:
    """Bytes one continuation point of shooting holds at its peak, with the recorded orbit it is measured on."""
    n = segments * n_states
    doubles = 8 * (n + 1) ** 2 + 2 * n_states**2                      # Jacobian, bordered matrix, inverse, LU
    doubles += (steps_per_period * nu + 1) * (n_states + n_outputs + 1)  # the orbit recorded for its measures
    return 8 * doubles


def check_memory(n_states: int, n_outputs: int, steps_per_period: int, segments: int, nu: int,
                 hint: str = "") -> None:
    """Refuse, before anything is allocated, a shooting problem that cannot fit in the machine's memory."""
    needed = memory_estimate(n_states, n_outputs, steps_per_period, segments, nu)
    n = segments * n_states
    require(needed, f"shooting with {segments} segment(s) of {steps_per_period * nu // segments} RK4 steps "
                    f"({n} unknowns, {format_bytes(8 * n * n)} per dense Jacobian, an orbit of "
                    f"{steps_per_period * nu} steps)", hint)


def build_shooting(kernel: Kernel, steps_per_period: int = 200, segments: int = 1, nu: int = 1,
                   events: bool = True) -> Shooting:
    """A shooting discretisation on a model's kernel, after checking its settings and its memory."""
    check_shooting(steps_per_period, segments, nu)
    check_memory(kernel.n, kernel.n_outputs, steps_per_period, segments, nu)
    return Shooting(kernel, int(steps_per_period), int(segments), int(nu), bool(events))


class ShootingProblem:
    """R(X, lam) = 0 with lam the excitation frequency or one named parameter."""

    def __init__(self, shooting: Shooting, p: np.ndarray, parameter_index: int | None = None):
        self.shooting, self.p, self.index = shooting, np.array(p, dtype=float), parameter_index
        self.direction = np.zeros(len(self.p))
        self.direction[0 if parameter_index is None else parameter_index] = 1.0
        self._recent: tuple = ()  # up to two (key, evaluation) pairs, the newest first (see _keep)

    @property
    def concurrent_calls(self) -> bool:
        """Whether two threads may evaluate this problem at once (see :mod:`modelgen.solvers.overlap`): the
        compiled kernel keeps no state between calls and releases the GIL (CasADi's virtual machine is not
        asked from two threads)."""
        return self.shooting.backend == "c"

    def forget(self) -> None:
        """Drop the cached evaluations (keyed by (x, lam) alone: after a change of the other parameters)."""
        self._recent = ()

    def _cached(self, key):
        for known, result in self._recent:  # one read: another thread may replace the tuple meanwhile
            if known == key:
                return result
        return None

    def _keep(self, key, result) -> None:
        # two entries: a midpoint's evaluation on another thread does not push out the step's end point
        self._recent = ((key, result),) + self._recent[:1]

    def _args(self, lam: float) -> np.ndarray:
        p = self.p.copy()
        p[0 if self.index is None else self.index] = lam
        return p

    def _evaluate(self, x, lam):
        key = (np.asarray(x, dtype=float).tobytes(), float(lam))
        cached = self._cached(key)
        if cached is not None:
            return cached
        p = self._args(lam)
        s, n, m = self.shooting, self.shooting.n_states, self.shooting.segments
        X = np.asarray(x, dtype=float).reshape(m, n)
        phases = s.start_phases()
        R = np.zeros(m * n)
        J = np.zeros((m * n, m * n))
        Jl = np.zeros(m * n)
        monodromy = np.eye(n)
        for k in range(m):
            xe, A, b = s.segment(X[k], phases[k], p, self.direction)
            nxt = (k + 1) % m
            R[k * n:(k + 1) * n] = xe - X[nxt]
            J[k * n:(k + 1) * n, k * n:(k + 1) * n] += A
            J[k * n:(k + 1) * n, nxt * n:(nxt + 1) * n] -= np.eye(n)
            Jl[k * n:(k + 1) * n] = b
            monodromy = A @ monodromy
        result = (R, J, Jl, monodromy)
        self._keep(key, result)
        return result

    def residual(self, x, lam):
        """R alone: the segments without their variational equations (a chord iteration needs no more)."""
        key = (np.asarray(x, dtype=float).tobytes(), float(lam))
        cached = self._cached(key)
        if cached is not None:
            return cached[0]
        p = self._args(lam)
        s, n, m = self.shooting, self.shooting.n_states, self.shooting.segments
        X = np.asarray(x, dtype=float).reshape(m, n)
        R = np.zeros(m * n)
        for k, s0 in enumerate(s.start_phases()):
            R[k * n:(k + 1) * n] = s.advance(X[k], s0, p) - X[(k + 1) % m]
        return R

    def jacobian(self, x, lam):
        """The residual and its derivatives in x and lam."""
        R, J, Jl, _ = self._evaluate(x, lam)
        return R, J, Jl

    def monodromy(self, x, lam) -> np.ndarray:
        """The monodromy matrix of the orbit at (x, lam)."""
        return self._evaluate(x, lam)[3]

    def multipliers(self, x, lam) -> np.ndarray:
        """Floquet multipliers of the orbit at (x, lam): the monodromy matrix's eigenvalues."""
        return np.linalg.eigvals(self.monodromy(x, lam))


def spread_over_segments(shooting: Shooting, x0: np.ndarray, omega: float, p: np.ndarray) -> np.ndarray:
    """Unknowns of a multiple-shooting problem from one start state, by integrating segment to segment."""
    q = np.array(p, dtype=float)
    q[0] = omega
    states = [np.asarray(x0, dtype=float)]
    phases = shooting.start_phases()
    for k in range(shooting.segments - 1):
        states.append(shooting.segment(states[-1], phases[k], q)[0])
    return np.concatenate(states)


class ShootingTwoParameter:
    """The shooting residual as a function of (X, Omega, q) with q = p[index], for bifurcation curves."""

    difference_step = 1e-3  # the Jacobian is exact to O(h^4): differences of it need a coarse step

    def __init__(self, shooting: Shooting, p: np.ndarray, index: int):
        self.shooting, self.p, self.index = shooting, np.array(p, dtype=float), int(index)
        self.n = shooting.n_unknowns
        self._omega = ShootingProblem(shooting, self.p)
        self._q = ShootingProblem(shooting, self.p, self.index)

    def _set(self, omega: float, q: float) -> None:
        for problem in (self._omega, self._q):
            if problem.p[0] != omega or problem.p[self.index] != q:
                problem.p[0], problem.p[self.index] = omega, q
                problem.forget()

    def residual(self, x, omega, q):
        """The shooting residual at x, frequency omega and second parameter q."""
        self._set(omega, q)
        return self._omega.residual(x, omega)

    def full(self, x, omega, q):
        """The residual, its Jacobian in x and its derivatives in omega and q."""
        self._set(omega, q)
        R, J, R_omega = self._omega.jacobian(x, omega)
        _, _, R_q = self._q.jacobian(x, q)
        return R, J, R_omega, R_q

    def singular_matrix(self, J, kind):
        """J itself at a fold; at a period doubling J with its periodicity block -I turned into +I
        (for one segment: the monodromy plus I, singular at a multiplier -1)."""
        if kind == "fold":
            return J
        n, m = self.shooting.n_states, self.shooting.segments
        A = np.array(J, dtype=float)
        A[(m - 1) * n:, :n] += 2 * np.eye(n)
        return A
