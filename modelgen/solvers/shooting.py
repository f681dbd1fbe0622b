"""Single and multiple shooting on the compiled RK4 flow.

The orbit of period nu T (T = 2 pi / Omega) is split into m segments of
K = N nu / m RK4 steps each, starting at t_k = k nu T / m. Unknowns are the
segment start states X = [x_0; ...; x_{m-1}]; the residual is

    R_k = phi_K(x_k, t_k) - x_{(k+1) mod m}

with Jacobian blocks A_k = d phi / d x_k (AD through the RK4 steps) and -I.
The monodromy matrix is A_{m-1} ... A_0 and its eigenvalues are the Floquet
multipliers. The backlash kinks are crossed with fixed steps (no event
location), so the flow is accurate to O(h^2) at a kink crossing; the error is
measured against steps per period in the tests.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import casadi as ca
import numpy as np

from ..errors import SolveError
from ..numeric.casadi_model import CasadiModel
from ..numeric.codegen import compile_source, compiler_or_warn, generate_c, load_functions
from .rk4 import check_steps, rk4_step


@dataclass(frozen=True)
class Shooting:
    model: CasadiModel
    steps_per_period: int
    segments: int
    nu: int
    c_name: str
    functions: Mapping[str, ca.Function] = field(repr=False)
    backend: str = "vm"

    @property
    def n_states(self) -> int:
        return self.model.n_states

    @property
    def n_unknowns(self) -> int:
        return self.segments * self.n_states

    def segment(self, x0, t0: float, p):
        """End state and its Jacobians with respect to x0, t0 and p."""
        xe, A, At, Ap = self.functions[f"{self.c_name}_segment"](x0, t0, p)
        return (np.array(xe, dtype=float).ravel(), np.array(A, dtype=float), np.array(At, dtype=float).ravel(),
                np.array(Ap, dtype=float))

    def start_times(self, omega: float) -> np.ndarray:
        return np.arange(self.segments) * (2 * np.pi * self.nu / omega) / self.segments


def check_shooting(steps_per_period: int, segments: int, nu: int) -> None:
    check_steps(steps_per_period)
    if int(segments) != segments or segments < 1:
        raise SolveError(f"shooting needs at least one segment, got {segments}")
    if int(nu) != nu or nu < 1:
        raise SolveError(f"the period multiple nu must be a positive integer, got {nu}")
    if (steps_per_period * nu) % segments:
        raise SolveError(f"{segments} segments must divide the {steps_per_period * nu} RK4 steps of the orbit")


def build_shooting(model: CasadiModel, steps_per_period: int = 200, segments: int = 1, nu: int = 1) -> Shooting:
    check_shooting(steps_per_period, segments, nu)
    N, m = int(steps_per_period), int(segments)
    K = N * int(nu) // m
    n, n_p = model.n_states, len(model.parameter_names)
    c_name = f"{model.c_name}_shoot_{N}_{m}_{int(nu)}"
    coefficients, step = rk4_step(model, N, c_name)
    accumulate = step.mapaccum(f"{c_name}_steps", K)
    x0, t0, p = ca.MX.sym("x0", n), ca.MX.sym("t0"), ca.MX.sym("p", n_p)
    Z = accumulate(ca.vertcat(t0, x0), coefficients(p), p)
    xe = Z[1:, -1]
    segment = ca.Function(f"{c_name}_segment", [x0, t0, p],
                          [xe, ca.jacobian(xe, x0), ca.jacobian(xe, t0), ca.jacobian(xe, p)],
                          ["x0", "t0", "p"], ["xe", "dxe_dx0", "dxe_dt0", "dxe_dp"])
    return Shooting(model, N, m, int(nu), c_name, {segment.name(): segment})


def compile_shooting(shooting: Shooting) -> Shooting:
    if not compiler_or_warn():
        return shooting
    name = f"{shooting.c_name}_segment"
    files = generate_c(shooting.c_name, [shooting.functions[name]])
    library = compile_source(shooting.c_name, files[f"{shooting.c_name}.c"])
    return Shooting(shooting.model, shooting.steps_per_period, shooting.segments, shooting.nu, shooting.c_name,
                    load_functions([name], library), backend="c")


class ShootingProblem:
    """R(X, lam) = 0 with lam the excitation frequency or one named parameter."""

    def __init__(self, shooting: Shooting, p: np.ndarray, parameter_index: int | None = None):
        self.shooting, self.p, self.index = shooting, np.array(p, dtype=float), parameter_index
        self._last = (None, None)

    def _args(self, lam: float):
        p = self.p.copy()
        if self.index is None:
            p[0] = lam
        else:
            p[self.index] = lam
        return p[0], p

    def _evaluate(self, x, lam):
        key = (np.asarray(x, dtype=float).tobytes(), float(lam))
        if self._last[0] == key:
            return self._last[1]
        omega, p = self._args(lam)
        s, n, m = self.shooting, self.shooting.n_states, self.shooting.segments
        X = np.asarray(x, dtype=float).reshape(m, n)
        times = s.start_times(omega)
        R = np.zeros(m * n)
        J = np.zeros((m * n, m * n))
        Jl = np.zeros(m * n)
        blocks = []
        for k in range(m):
            xe, A, At, Ap = s.segment(X[k], times[k], p)
            nxt = (k + 1) % m
            R[k * n:(k + 1) * n] = xe - X[nxt]
            J[k * n:(k + 1) * n, k * n:(k + 1) * n] += A
            J[k * n:(k + 1) * n, nxt * n:(nxt + 1) * n] -= np.eye(n)
            if self.index is None:
                Jl[k * n:(k + 1) * n] = Ap[:, 0] + At * (-times[k] / omega)
            else:
                Jl[k * n:(k + 1) * n] = Ap[:, self.index]
            blocks.append(A)
        monodromy = np.eye(n)
        for A in blocks:
            monodromy = A @ monodromy
        result = (R, J, Jl, monodromy)
        self._last = (key, result)
        return result

    def residual(self, x, lam):
        return self._evaluate(x, lam)[0]

    def jacobian(self, x, lam):
        R, J, Jl, _ = self._evaluate(x, lam)
        return R, J, Jl

    def monodromy(self, x, lam) -> np.ndarray:
        return self._evaluate(x, lam)[3]

    def multipliers(self, x, lam) -> np.ndarray:
        return np.linalg.eigvals(self.monodromy(x, lam))


def spread_over_segments(shooting: Shooting, x0: np.ndarray, omega: float, p: np.ndarray) -> np.ndarray:
    """Unknowns of a multiple-shooting problem from one start state, by integrating segment to segment."""
    q = np.array(p, dtype=float)
    q[0] = omega
    states = [np.asarray(x0, dtype=float)]
    times = shooting.start_times(omega)
    for k in range(shooting.segments - 1):
        states.append(shooting.segment(states[-1], times[k], q)[0])
    return np.concatenate(states)
