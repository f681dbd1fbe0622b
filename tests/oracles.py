"""Independent reference computations shared by several test modules (SciPy, closed forms)."""

from __future__ import annotations

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from modelgen.symbolic.functions import NUMPY_MODULE


def mathieu_multipliers(omega: float, zeta: float, kappa: float) -> np.ndarray:
    """Floquet multipliers of z'' + 2 zeta z' + (1 + kappa sin(W t)) z = 0 by SciPy (DOP853, rtol 1e-12)."""
    def rhs(t, y):
        z = y.reshape(2, 2)
        A = np.array([[0.0, 1.0], [-(1 + kappa * np.sin(omega * t)), -2 * zeta]])
        return (A @ z).ravel()

    sol = solve_ivp(rhs, (0, 2 * np.pi / omega), np.eye(2).ravel(), method="DOP853", rtol=1e-12, atol=1e-14)
    return np.linalg.eigvals(sol.y[:, -1].reshape(2, 2))


def sympy_accelerations(model):
    """Reduced SI right-hand side straight from SymPy, every named coefficient written out.

    Returns ``evaluate(t, x, p)`` with ``p = (Omega, *parameters)`` in the order of ``model.spec.parameters``.
    """
    spec, reduced = model.spec, model.reduced
    definitions = dict(spec.definitions)
    exprs = []
    for expr in reduced.accelerations:
        for _ in range(10):
            expanded = sp.sympify(expr).xreplace(definitions)
            if expanded == expr:
                break
            expr = expanded
        exprs.append(expr)
    args = (spec.time, spec.omega, *reduced.states, *reduced.rates, *spec.parameters)
    leftover = set().union(*(e.free_symbols for e in exprs)) - set(args)
    assert not leftover, f"unsubstituted symbols {leftover}"
    assert not any(e.atoms(sp.core.function.AppliedUndef) for e in exprs)
    f = sp.lambdify(args, exprs, modules=[NUMPY_MODULE, "numpy"])
    n = len(reduced.states)

    def evaluate(t, x, p):
        accel = np.array([float(a) for a in f(t, p[0], *x, *p[1:])])
        return np.concatenate([x[n:], accel])

    return evaluate
