"""Independent reference computations shared by several test modules (SciPy, closed forms).

The dynamics here are written out from the textbook equations, not taken from modelgen: the damped Mathieu
equation, the clearance oscillator (kappa = 0) and the forced van der Pol oscillator, integrated by SciPy's
DOP853 with their variational equations, periodic orbits by fsolve on those flow maps and bifurcations by
brentq on their Floquet multipliers. ``sympy_accelerations`` is the exception, see its docstring.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, fsolve

from modelgen.symbolic.functions import NUMPY_MODULE


def mathieu_multipliers(omega: float, zeta: float, kappa: float) -> np.ndarray:
    """Floquet multipliers of z'' + 2 zeta z' + (1 + kappa sin(W t)) z = 0 by SciPy (DOP853, rtol 1e-12)."""
    def rhs(t, y):
        z = y.reshape(2, 2)
        A = np.array([[0.0, 1.0], [-(1 + kappa * np.sin(omega * t)), -2 * zeta]])
        return (A @ z).ravel()

    sol = solve_ivp(rhs, (0, 2 * np.pi / omega), np.eye(2).ravel(), method="DOP853", rtol=1e-12, atol=1e-14)
    return np.linalg.eigvals(sol.y[:, -1].reshape(2, 2))


def _region_field(side: int, zeta: float, Fm: float, Fa: float):
    """x'' + 2 zeta x' + f(x) = Fm + Fa cos(W t) with its variational equation on one smooth piece of the dead
    zone: f = x - side for side = 1 (x > 1) and -1 (x < -1), f = 0 in the gap (side = 0)."""
    k = float(abs(side))

    def rhs(t, y, omega):
        x, v, a, b, c, d = y
        return [v, Fm + Fa * math.cos(omega * t) - 2 * zeta * v - k * (x - side),
                c, d, -k * a - 2 * zeta * c, -k * b - 2 * zeta * d]

    return rhs


def _crossing(level: float, direction: int):
    def event(t, y, omega):
        return y[0] - level

    event.terminal, event.direction = True, direction
    return event


# per smooth piece: the contact changes that leave it and the piece each one leads to
_EXITS = {1: ((_crossing(1.0, -1), 0),), 0: ((_crossing(1.0, 1), 1), (_crossing(-1.0, -1), -1)),
          -1: ((_crossing(-1.0, 1), 0),)}


def clearance_flow(x0, omega: float, periods: int, zeta: float, Fm: float, Fa: float):
    """State and monodromy matrix after ``periods`` excitation periods of the clearance oscillator with constant
    stiffness, x'' + 2 zeta x' + f(x) = Fm + Fa cos(W t), f(x) = x - 1 above the gap, 0 in it, x + 1 below.

    DOP853 (rtol 1e-11) on each smooth piece, stopped at every contact change x = +-1 (a terminal event) and
    restarted on the next piece; the steps are at most T/100 so that a short excursion across x = +-1 cannot
    hide inside one step. The force is continuous, so the variational equation needs no saltation matrix.
    """
    T = 2 * np.pi / omega
    x, v = float(x0[0]), float(x0[1])
    side = 1 if x > 1 or (x == 1 and v > 0) else -1 if x < -1 or (x == -1 and v < 0) else 0
    y, t = np.array([x, v, 1.0, 0.0, 0.0, 1.0]), 0.0
    while True:
        events, targets = zip(*_EXITS[side])
        piece = solve_ivp(_region_field(side, zeta, Fm, Fa), (t, periods * T), y, method="DOP853", rtol=1e-11,
                          atol=1e-12, args=(omega,), events=events, max_step=T / 100)
        assert piece.success, piece.message
        t, y = piece.t[-1], piece.y[:, -1]
        if piece.status == 0:
            return y[:2], y[2:].reshape(2, 2)
        side = targets[next(i for i, hits in enumerate(piece.t_events) if len(hits))]


def van_der_pol_flow(x0, omega: float, eps: float, g: float):
    """State and monodromy matrix after one period of x'' - eps (1 - x^2) x' + x = eps g cos(W t) (DOP853)."""
    def rhs(t, y):
        x, v, a, b, c, d = y
        dv_dx, dv_dv = -1 - 2 * eps * x * v, eps * (1 - x * x)
        return [v, eps * (1 - x * x) * v - x + eps * g * math.cos(omega * t),
                c, d, dv_dx * a + dv_dv * c, dv_dx * b + dv_dv * d]

    sol = solve_ivp(rhs, (0, 2 * np.pi / omega), [x0[0], x0[1], 1.0, 0.0, 0.0, 1.0], method="DOP853",
                    rtol=1e-11, atol=1e-12)
    return sol.y[:2, -1], sol.y[2:, -1].reshape(2, 2)


def periodic_orbit(flow, guess) -> tuple[np.ndarray, np.ndarray]:
    """Fixed point of the flow map x -> flow(x)[0] by fsolve (Jacobian: the monodromy minus I), and its
    monodromy matrix."""
    memo: dict = {}

    def evaluate(x):
        key = np.asarray(x, dtype=float).tobytes()
        if key not in memo:
            memo.clear()
            memo[key] = flow(x)
        return memo[key]

    x = fsolve(lambda z: evaluate(z)[0] - z, np.asarray(guess, dtype=float),
               fprime=lambda z: evaluate(z)[1] - np.eye(len(z)), xtol=1e-10)
    end, monodromy = evaluate(x)
    assert np.max(np.abs(end - x)) < 1e-9 * (1 + np.max(np.abs(x))), "fsolve found no periodic orbit"
    return x, monodromy


def multiplier_crossing(flow_at, omega: float, guess, width: float, kind: str) -> float:
    """The excitation frequency within omega +- width where a Floquet multiplier of the periodic orbit of
    ``flow_at(x, omega)`` leaves the unit circle: a real one through -1 (``kind`` "period-doubling": the sign
    change of det(I + M), the product of the 1 + mu) or a complex pair (``"neimark-sacker"``), by brentq, the
    orbit at each trial frequency by fsolve from the last.

    brentq raises if the multiplier does not cross within the bracket, so a bifurcation reported further away
    than ``width`` fails the test that asks."""
    state = np.array(guess, dtype=float)

    def test(w: float) -> float:
        x, monodromy = periodic_orbit(lambda z: flow_at(z, w), state)
        state[:] = x
        if kind == "period-doubling":
            return float(np.linalg.det(np.eye(len(x)) + monodromy))
        mu = np.linalg.eigvals(monodromy)
        assert np.all(np.abs(mu.imag) > 1e-9), f"real multipliers {mu} at Omega = {w}: no Neimark-Sacker point"
        return float(np.abs(mu).max() - 1)

    return brentq(test, omega - width, omega + width, xtol=1e-13)


def sympy_accelerations(model):
    """Reduced SI right-hand side straight from SymPy, every named coefficient written out.

    Not an independent model: these are modelgen's own reduced equations (``model.reduced``), evaluated by
    SymPy's lambdify instead of CasADi. Agreement with them verifies the conversion chain SymPy -> CasADi SX ->
    generated C (and the parameter and state layout), not the physics; the physics is checked against models
    written out by hand in physical coordinates (tests/test_reduce.py, test_casadi_model.py, test_cli.py).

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


def duffing_single_harmonic_folds(zeta: float, gamma: float, F: float, omega_min: float, omega_max: float):
    """Folds of the one-harmonic balance of x'' + 2 zeta x' + x + gamma x^3 = F cos(W t), closed form.

    With u = A^2 and X = 1 - W^2 the amplitude equation is the cubic (3 gamma/4)^2 u^3 + (3 gamma/2) X u^2 +
    (X^2 + 4 zeta^2 W^2) u - F^2 = 0; the folds are where it has a double root, the zeros of its discriminant
    in W (found on a grid of 2000 points and refined by brentq)."""
    def discriminant(omega):
        X = 1 - omega**2
        a, b, c, d = (0.75 * gamma) ** 2, 1.5 * gamma * X, X**2 + (2 * zeta * omega) ** 2, -F**2
        return 18 * a * b * c * d - 4 * b**3 * d + b**2 * c**2 - 4 * a * c**3 - 27 * a**2 * d**2

    grid = np.linspace(omega_min, omega_max, 2000)
    values = np.array([discriminant(w) for w in grid])
    changes = np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))
    return [brentq(discriminant, grid[i], grid[i + 1], xtol=1e-14) for i in changes]
