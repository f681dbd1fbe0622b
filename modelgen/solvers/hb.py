"""Multi-harmonic balance with the alternating frequency-time scheme, as generated C.

For the second-order system y'' = g(tau, y, y', p) (the second half of the
scaled right-hand side) the unknowns are the Fourier coefficients of y,
C = [a_0, a_1, b_1, ..., a_H, b_H] per coordinate, of the base frequency
w = Omega / nu (nu > 1: sub-harmonic, period-nu solutions). With
theta_j = 2 pi j / N, tau_j = theta_j / w, sample matrix Q (N x 2H+1),
projection P (2H+1 x N) and d/dtheta = D on coefficients:

    R(X, Omega, p) = w^2 D^2 C - P g(tau_j, Q C, w Q D C, p)

The nonlinear forces are evaluated at N >= 2H+1 samples (AFT). Residual and
Jacobians come from CasADi's AD of one graph; the map over samples stays a loop
in the generated C. Unknown layout: X = vec(C), coordinate-major.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import casadi as ca
import numpy as np

from ..errors import SolveError
from ..numeric.casadi_model import CasadiModel
from ..numeric.codegen import compile_source, compiler_or_warn, generate_c, load_functions
from .stability import hill_exponents, multipliers_from_exponents


def fourier_matrices(H: int, N: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample matrix Q (N x 2H+1), projection P (2H+1 x N) and derivative D (d/dtheta)."""
    theta = 2 * np.pi * np.arange(N) / N
    Q = np.ones((N, 2 * H + 1))
    P = np.full((2 * H + 1, N), 1.0 / N)
    D = np.zeros((2 * H + 1, 2 * H + 1))
    for k in range(1, H + 1):
        Q[:, 2 * k - 1], Q[:, 2 * k] = np.cos(k * theta), np.sin(k * theta)
        P[2 * k - 1], P[2 * k] = 2 / N * np.cos(k * theta), 2 / N * np.sin(k * theta)
        D[2 * k - 1, 2 * k] = k   # (a cos + b sin)' = k b cos - k a sin
        D[2 * k, 2 * k - 1] = -k
    return Q, P, D


def check_discretisation(H: int, N: int, nu: int = 1) -> None:
    if int(H) != H or H < 1:
        raise SolveError(f"harmonic balance needs at least one harmonic (H >= 1), got {H}")
    if int(N) != N or N < 2 * H + 1:
        raise SolveError(f"harmonic balance needs N >= 2H + 1 = {2 * H + 1} time samples, got {N}")
    if int(nu) != nu or nu < 1:
        raise SolveError(f"the sub-harmonic order nu must be a positive integer, got {nu}")


@dataclass(frozen=True)
class HarmonicBalance:
    """The HB residual of one model at (H, N, nu), with its Jacobians and Hill matrix."""

    model: CasadiModel
    harmonics: int
    samples: int
    nu: int
    c_name: str
    functions: Mapping[str, ca.Function] = field(repr=False)
    backend: str = "vm"

    @property
    def n_dof(self) -> int:
        return self.model.n_dof

    @property
    def n_unknowns(self) -> int:
        return self.n_dof * (2 * self.harmonics + 1)

    def name(self, role: str) -> str:
        return f"{self.c_name}_{role}"

    def residual(self, X, omega: float, p) -> np.ndarray:
        return np.array(self.functions[self.name("residual")](X, omega, p), dtype=float).ravel()

    def jacobians(self, X, omega: float, p) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """R, dR/dX, dR/dOmega."""
        R, JX, Jw = self.functions[self.name("jacobian")](X, omega, p)
        return np.array(R, dtype=float).ravel(), np.array(JX, dtype=float), np.array(Jw, dtype=float).ravel()

    def parameter_jacobian(self, X, omega: float, p) -> np.ndarray:
        """dR/dp (column 0, the excitation frequency, is zero: use dR/dOmega)."""
        return np.array(self.functions[self.name("jacobian_p")](X, omega, p), dtype=float)

    def hill_damping(self, X, omega: float, p) -> np.ndarray:
        """Delta_1 of the Hill problem (J + lambda Delta_1 + lambda^2 I) q = 0."""
        return np.array(self.functions[self.name("hill")](X, omega, p), dtype=float)

    def coefficients(self, X) -> np.ndarray:
        """Fourier coefficients as a (2H+1, n_dof) array."""
        return np.asarray(X, dtype=float).reshape(self.n_dof, 2 * self.harmonics + 1).T

    def states_at(self, X, omega: float, theta: np.ndarray) -> np.ndarray:
        """Scaled states [y; y'] at phases theta of the base period, shape (len(theta), 2 n)."""
        C = self.coefficients(X)
        H = self.harmonics
        w = omega / self.nu
        basis = np.ones((len(theta), 2 * H + 1))
        dbasis = np.zeros_like(basis)
        for k in range(1, H + 1):
            basis[:, 2 * k - 1], basis[:, 2 * k] = np.cos(k * theta), np.sin(k * theta)
            dbasis[:, 2 * k - 1], dbasis[:, 2 * k] = -k * np.sin(k * theta), k * np.cos(k * theta)
        return np.hstack([basis @ C, w * (dbasis @ C)])


def from_time_series(states: np.ndarray, n_dof: int, H: int) -> np.ndarray:
    """HB unknowns from samples of [y; y'] over exactly one base period (uniform, end point excluded)."""
    y = states[:, :n_dof]
    N = len(y)
    spectrum = np.fft.rfft(y, axis=0) / N
    if H > len(spectrum) - 1:
        raise SolveError(f"{N} samples cannot resolve {H} harmonics")
    C = np.zeros((2 * H + 1, n_dof))
    C[0] = spectrum[0].real
    for k in range(1, H + 1):
        C[2 * k - 1] = 2 * spectrum[k].real
        C[2 * k] = -2 * spectrum[k].imag
    return C.T.ravel()


def build_harmonic_balance(model: CasadiModel, harmonics: int, samples: int | None = None,
                           nu: int = 1) -> HarmonicBalance:
    """HB residual, Jacobians and Hill matrix as CasADi functions (virtual machine until compiled).

    The Jacobians are assembled from the model's AD Jacobians at the samples,
    block by block: dR_i/dC_j = w^2 D^2 delta_ij - P diag(dg_i/dy_j) Q
    - w P diag(dg_i/dy'_j) Q D, which keeps the generated C small (AD through
    the dense Fourier matrices would not).
    """
    H = int(harmonics)
    N = int(samples) if samples is not None else default_samples(H)
    check_discretisation(H, N, nu)
    n = model.n_dof
    n_p = len(model.parameter_names)
    m = 2 * H + 1
    Q, P, D = fourier_matrices(H, N)
    rhs, jac_x = model.function("rhs"), model.function("jac_x")
    jac_p, jac_t = model.function("jac_p"), model.function("jac_t")
    c_name = f"{model.c_name}_hb_H{H}_N{N}_nu{int(nu)}"

    X = ca.MX.sym("X", n * m)
    omega = ca.MX.sym("Omega")
    p_in = ca.MX.sym("p", n_p)
    p = ca.vertcat(omega, p_in[1:])  # the excitation frequency is Omega, whatever p[0] holds
    w = omega / nu
    Qm, Pm, Dm = ca.DM(Q), ca.DM(P), ca.DM(D)
    C = ca.reshape(X, m, n)
    Cd = w * ca.mtimes(Dm, C)
    theta = ca.DM(2 * np.pi * np.arange(N) / N).T
    times = theta / w
    states = ca.vertcat(ca.mtimes(Qm, C).T, ca.mtimes(Qm, Cd).T)   # 2n x N
    forces = rhs.map(N)(times, states, p)[n:, :]                    # n x N
    R = ca.vec(w**2 * ca.mtimes(Dm @ Dm, C) - ca.mtimes(Pm, forces.T))
    residual = ca.Function(f"{c_name}_residual", [X, omega, p_in], [R], ["X", "Omega", "p"], ["R"])

    J = jac_x.map(N)(times, states, p)        # 2n x (2n N): block s is d rhs / dx at sample s
    rows = []
    hill_rows = []
    QD = Qm @ Dm
    for i in range(n):
        row, hill_row = [], []
        for j in range(n):
            gy = J[n + i, j::2 * n]            # 1 x N: dg_i/dy_j at each sample
            gv = J[n + i, n + j::2 * n]        # 1 x N: dg_i/dy'_j
            Pgy = Pm * ca.repmat(gy, m, 1)
            Pgv = Pm * ca.repmat(gv, m, 1)
            block = -ca.mtimes(Pgy, Qm) - w * ca.mtimes(Pgv, QD)
            damping = -ca.mtimes(Pgv, Qm)
            if i == j:
                block = block + w**2 * ca.DM(D @ D)
                damping = damping + 2 * w * Dm
            row.append(block)
            hill_row.append(damping)
        rows.append(ca.horzcat(*row))
        hill_rows.append(ca.horzcat(*hill_row))
    dR_dX = ca.vertcat(*rows)
    delta1 = ca.vertcat(*hill_rows)
    # dR/dOmega: w = Omega/nu enters through w^2 D^2, the sample times and the velocities.
    gt = jac_t.map(N)(times, states, p)[n:, :]                       # n x N
    velocity_rate = ca.mtimes(Qm, ca.mtimes(Dm, C)) / nu               # d(states velocity)/dOmega, N x n
    force_rate = gt * ca.repmat(-times / omega, n, 1)
    vel_terms = []
    for i in range(n):
        total = 0
        for j in range(n):
            total = total + J[n + i, n + j::2 * n] * velocity_rate[:, j].T
        vel_terms.append(total)
    Jp = jac_p.map(N)(times, states, p)        # 2n x (n_p N)
    force_rate = force_rate + ca.vertcat(*vel_terms) + Jp[n:, 0::n_p]   # Omega is also p[0] of the model
    dR_dw = ca.vec(2 * w / nu * ca.mtimes(Dm @ Dm, C) - ca.mtimes(Pm, force_rate.T))
    dR_dp = ca.horzcat(ca.MX(n * m, 1), *[ca.vec(-ca.mtimes(Pm, Jp[n:, k::n_p].T)) for k in range(1, n_p)])
    jacobian = ca.Function(
        f"{c_name}_jacobian", [X, omega, p_in], [R, dR_dX, dR_dw], ["X", "Omega", "p"], ["R", "dR_dX", "dR_dOmega"],
    )
    jacobian_p = ca.Function(f"{c_name}_jacobian_p", [X, omega, p_in], [dR_dp], ["X", "Omega", "p"], ["dR_dp"])
    hill = ca.Function(f"{c_name}_hill", [X, omega, p_in], [delta1], ["X", "Omega", "p"], ["Delta1"])
    functions = {f.name(): f for f in (residual, jacobian, jacobian_p, hill)}
    return HarmonicBalance(model, H, N, int(nu), c_name, functions)


def default_samples(harmonics: int) -> int:
    """At least 256 samples, and at least 4H + 1 rounded up to a power of two.

    From studies/hb_convergence.py on the seed model (H = 10): with N = 64 the
    AFT residual of the backlash force is too coarse and continuation stalls
    near the lower fold; N = 128, 256, 512 put the folds at 1383.85/1436.07,
    1383.85/1436.04 and 1383.82/1436.03 Hz.
    """
    needed = max(4 * harmonics + 1, 256)
    return 1 << (needed - 1).bit_length()


def compile_harmonic_balance(hb: HarmonicBalance) -> HarmonicBalance:
    if not compiler_or_warn():
        return hb
    names = [hb.name(r) for r in ("residual", "jacobian", "jacobian_p", "hill")]
    files = generate_c(hb.c_name, [hb.functions[n] for n in names])
    library = compile_source(hb.c_name, files[f"{hb.c_name}.c"])
    return HarmonicBalance(hb.model, hb.harmonics, hb.samples, hb.nu, hb.c_name,
                           load_functions(names, library), backend="c")


class HBProblem:
    """R(X, lam) = 0 with lam the excitation frequency or one named parameter (Omega fixed)."""

    def __init__(self, hb: HarmonicBalance, p: np.ndarray, parameter_index: int | None = None):
        self.hb, self.p, self.index = hb, np.array(p, dtype=float), parameter_index
        self._last = (None, None)  # the corrector, tangent and monitor ask for the same point in turn

    def _args(self, lam: float):
        p = self.p.copy()
        if self.index is None:
            return lam, p
        p[self.index] = lam
        return p[0], p

    def residual(self, x, lam):
        omega, p = self._args(lam)
        return self.hb.residual(x, omega, p)

    def jacobian(self, x, lam):
        key = (np.asarray(x, dtype=float).tobytes(), float(lam))
        if self._last[0] == key:
            return self._last[1]
        omega, p = self._args(lam)
        R, JX, Jw = self.hb.jacobians(x, omega, p)
        result = (R, JX, Jw if self.index is None else self.hb.parameter_jacobian(x, omega, p)[:, self.index])
        self._last = (key, result)
        return result

    def multipliers(self, x, lam) -> np.ndarray:
        omega, p = self._args(lam)
        _, JX, _ = self.jacobian(x, lam)
        delta1 = self.hb.hill_damping(x, omega, p)
        exponents = hill_exponents(JX, delta1, self.hb.n_dof, self.hb.harmonics, omega / self.hb.nu)
        return multipliers_from_exponents(exponents, omega / self.hb.nu)
