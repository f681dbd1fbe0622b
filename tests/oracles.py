"""Independent reference computations shared by several test modules (SciPy, closed forms)."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def mathieu_multipliers(omega: float, zeta: float, kappa: float) -> np.ndarray:
    """Floquet multipliers of z'' + 2 zeta z' + (1 + kappa sin(W t)) z = 0 by SciPy (DOP853, rtol 1e-12)."""
    def rhs(t, y):
        z = y.reshape(2, 2)
        A = np.array([[0.0, 1.0], [-(1 + kappa * np.sin(omega * t)), -2 * zeta]])
        return (A @ z).ravel()

    sol = solve_ivp(rhs, (0, 2 * np.pi / omega), np.eye(2).ravel(), method="DOP853", rtol=1e-12, atol=1e-14)
    return np.linalg.eigvals(sol.y[:, -1].reshape(2, 2))
