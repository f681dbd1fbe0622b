"""Curves of folds and period doublings in two parameters, by minimally augmented systems.

A periodic-orbit problem R(x, Omega; q) = 0 (harmonic balance or shooting)
has a fold in Omega where J = dR/dx is singular, and (shooting) a period
doubling where the monodromy has a multiplier -1, i.e. where J with its
periodicity block turned from -I into +I is singular. With bordering vectors
b, c, the scalar g of

    [J  b] [v]   [0]
    [c' 0] [g] = [1]

vanishes exactly there (Govaerts, *Numerical methods for bifurcations of
dynamical equilibria*, ch. 4), so the fold curve is the solution set of the
n + 1 equations F(x, Omega; q) = [R; g] = 0 in n + 1 unknowns (x, Omega),
continued in q by the same driver as any branch. With the adjoint
[J' c; b' 0] [w; h] = [0; 1], the derivatives of g are g_z = -w' (dJ/dz) v.
They need second derivatives of R: here they are central differences of the
exact (AD) Jacobian along the null vector v, w' dJ/dx v = d/de [J(x + e v)' w]
and likewise for the Omega and q columns. For a backlash force, which is
piecewise linear, those second derivatives come almost entirely from the
contact changes moving with x; a difference of the exact Jacobian captures
them, where second derivatives by AD at the quadrature nodes would not. The
residual [R; g] is exact whatever the difference step; only the corrector's
Jacobian depends on it, so the step follows the accuracy of the base problem's
Jacobian (its ``difference_step``): 1e-6 for harmonic balance, whose Jacobian is
exact to rounding, 1e-3 for shooting, whose Jacobian with event location is
exact to O(h^4) only; a smaller step there turns that error into spikes of the
second derivatives that stall the corrector (seen on the fold curve of the seed
model's period-2 branch near grazing, kappa = 0.2176).

A cusp, where two fold curves meet and the multi-valued band is born or dies,
is a turning point in q of the fold curve: a fold of this continuation.

The bordering vectors are the null vectors of the last accepted point
(``accept``), so the bordered matrix stays well conditioned along the curve.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..process.errors import SolveError


class TwoParameterProblem(Protocol):
    """A periodic-orbit problem in (x, Omega, q): residual and all first derivatives."""

    n: int

    def residual(self, x: np.ndarray, omega: float, q: float) -> np.ndarray:
        """The periodic-orbit residual R(x, omega, q) in the frequency omega and the second parameter q."""
        ...

    def full(self, x: np.ndarray, omega: float, q: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """R, dR/dx, dR/dOmega, dR/dq."""

    def singular_matrix(self, J: np.ndarray, kind: str) -> np.ndarray:
        """The matrix that is singular at a bifurcation of ``kind`` ("fold" or "period-doubling")."""


def null_vectors(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Right and left singular vectors of the smallest singular value (unit length)."""
    U, _, Vt = np.linalg.svd(A)
    return Vt[-1], U[:, -1]


class BifurcationCurve:
    """F(y, q) = [R(x, Omega, q); g(x, Omega, q)] = 0 with y = [x; Omega]: the continuation problem of a
    fold (``kind = "fold"``) or period-doubling (``"period-doubling"``) curve in the parameter q."""

    def __init__(self, base: TwoParameterProblem, kind: str, y0: np.ndarray, q0: float, step: float | None = None):
        if kind not in ("fold", "period-doubling"):
            raise SolveError(f"unknown bifurcation curve '{kind}'")
        self.base, self.kind = base, kind
        self.step = step if step is not None else getattr(base, "difference_step", 1e-6)
        x, omega = np.asarray(y0[:-1], dtype=float), float(y0[-1])
        _, J, _, _ = base.full(x, omega, q0)
        self.c, self.b = null_vectors(base.singular_matrix(J, kind))
        self._last: tuple[bytes, tuple] | None = None

    def _bordered(self, A: np.ndarray) -> np.ndarray:
        n = len(A)
        B = np.zeros((n + 1, n + 1))
        B[:n, :n] = A
        B[:n, n] = self.b
        B[n, :n] = self.c
        return B

    def _solve(self, A: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """v, g and w of the bordered system and its adjoint."""
        B = self._bordered(A)
        rhs = np.zeros(len(B))
        rhs[-1] = 1.0
        try:
            vg = np.linalg.solve(B, rhs)
            wh = np.linalg.solve(B.T, rhs)
        except np.linalg.LinAlgError:
            raise SolveError(f"{self.kind} curve: the bordered matrix is singular") from None
        return vg[:-1], float(vg[-1]), wh[:-1]

    def test_function(self, y, q) -> float:
        """The bordered system's scalar g at y = (x, omega) and q: zero on the curve."""
        x, omega = np.asarray(y[:-1], dtype=float), float(y[-1])
        _, J, _, _ = self.base.full(x, omega, q)
        return self._solve(self.base.singular_matrix(J, self.kind))[1]

    def residual(self, y, q) -> np.ndarray:
        """The augmented residual (periodic-orbit residual and g) at y = (x, omega) and q."""
        return self.jacobian(y, q)[0]

    def jacobian(self, y, q):
        """The augmented residual and its derivatives in y and q, kept for the last point asked."""
        y = np.asarray(y, dtype=float)
        key = y.tobytes() + np.float64(q).tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        x, omega = y[:-1], float(y[-1])
        R, J, R_omega, R_q = self.base.full(x, omega, q)
        v, g, w = self._solve(self.base.singular_matrix(J, self.kind))
        # g_z = -w' (dJ/dz) v by central differences of the exact Jacobian along v
        e = self.step * max(1.0, float(np.max(np.abs(x)))) / max(float(np.linalg.norm(v)), 1e-300)
        _, J_plus, Ro_plus, Rq_plus = self.base.full(x + e * v, omega, q)
        _, J_minus, Ro_minus, Rq_minus = self.base.full(x - e * v, omega, q)
        g_x = -(J_plus.T @ w - J_minus.T @ w) / (2 * e)
        g_omega = -float(w @ (Ro_plus - Ro_minus)) / (2 * e)
        g_q = -float(w @ (Rq_plus - Rq_minus)) / (2 * e)
        F = np.concatenate([R, [g]])
        F_y = np.block([[J, R_omega[:, None]], [g_x[None, :], np.array([[g_omega]])]])
        F_q = np.concatenate([R_q, [g_q]])
        result = (F, F_y, F_q)
        self._last = (key, result)
        return result

    def accept(self, y, q) -> None:
        """Re-border with the null vectors at an accepted point."""
        x, omega = np.asarray(y[:-1], dtype=float), float(y[-1])
        _, J, _, _ = self.base.full(x, omega, q)
        v, _, w = self._solve(self.base.singular_matrix(J, self.kind))
        self.c, self.b = v / np.linalg.norm(v), w / np.linalg.norm(w)
        self._last = None
