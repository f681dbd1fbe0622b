"""Multi-harmonic balance with the Fourier integrals split at the contact changes.

For the second-order system y'' = g(tau, y, y', p) (the second half of the
scaled right-hand side) the unknowns are the Fourier coefficients of y,
C = [a_0, a_1, b_1, ..., a_H, b_H] per coordinate, of the base frequency
w = Omega / nu (nu > 1: sub-harmonic, period-nu solutions). With the phase
theta = w tau of the base period, basis E(theta) and d/dtheta = D on
coefficients, the residual is

    R(C, Omega, p) = w^2 D^2 C - (1/pi) int_0^{2 pi} e(theta) g(theta / w, E C, w E D C, p) dtheta

(e: the basis, 1/2 for the mean). The backlash force is piecewise linear in
the mesh deflection, so a sampled (AFT) integral is only piecewise smooth in C
and its continuation zigzags where the teeth start to separate. Here the
integral is split exactly where a clearance's switching function (u - w or
u + w) crosses zero, found as roots of the truncated series, and each smooth
piece is integrated by Gauss-Legendre quadrature with enough nodes to be exact
(to rounding) for an integrand with harmonics below N: ``0.35 K L + 12`` nodes
on a piece of length L for K = N - 1, measured for cos(K theta). Without
crossings the uniform N-point rule of AFT is used, which is exact for those
integrands too. The residual is then the exact Fourier integral of the
piecewise-smooth force, continuously differentiable in C (the crossings move
smoothly with it and the force is continuous across them), whatever N beyond
the integrand's bandwidth: N sets an accuracy, not a smoothness. On the compiled
kernel the whole residual (crossings, pieces, right-hand side at the nodes,
projection) is one C call; this module's NumPy version is the reference it is
tested against and what runs on the virtual machine. The Jacobian is the
exact derivative of that residual: the sample Jacobians of the model (one
batch call of compiled C) projected,
dR_i/dC_j = w^2 D^2 delta_ij - P diag(g_y,ij) E - w P diag(g_v,ij) E D, the
entries that vary along the orbit through the harmonics 0..2H of each (the
product-to-sum identities, exact at every node); a right-hand side that jumps
at a crossing (damping in contact only) adds the boundary terms of the moving
integration limits.

Stability comes from the monodromy matrix over one period of the flow started
on the harmonic-balance orbit (the kernel's product of RK4 step Jacobians, steps
restarted at the crossings), optionally from Hill's method as a cross-check.
The flow's start is first moved onto the periodic orbit of the RK4 flow nearest
to the HB state (one Gauss-Newton step with the frequency free, regular at
folds): the multipliers then carry the RK4 error of the monodromy only, not the
truncation error of the series, which on a lightly damped planetary set moved
Neimark-Sacker points by 1e-4 of their frequency.
Unknown layout: X = vec(C), coordinate-major.
"""

from __future__ import annotations

import functools
import threading
from dataclasses import dataclass, field, replace

import numpy as np

from ..process.errors import SolveError
from ..process.memory import format_bytes, require
from ..numeric.kernel import (BATCH_FWD, BATCH_JAC, BATCH_RHS, BATCH_RHS_MODE, BATCH_SWITCH,
                              BATCH_SWITCH_JAC, Kernel, OnKernel)
from .low_rank import HarmonicJacobian, low_rank_jacobian, varying_entries_of
from .stability import hill_exponents, multipliers_from_exponents

STABILITY_METHODS = ("monodromy", "hill")


def fourier_matrices(H: int, N: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample matrix Q (N x 2H+1) on a uniform grid, projection P (2H+1 x N) and derivative D (d/dtheta)."""
    theta = 2 * np.pi * np.arange(N) / N
    Q = basis(H, theta)
    P = np.full((2 * H + 1, N), 1.0 / N)
    for k in range(1, H + 1):
        P[2 * k - 1], P[2 * k] = 2 / N * np.cos(k * theta), 2 / N * np.sin(k * theta)
    return Q, P, derivative_matrix(H)


def derivative_matrix(H: int) -> np.ndarray:
    """D with (a cos k theta + b sin k theta)' = k b cos - k a sin, on [a_0, a_1, b_1, ...]."""
    D = np.zeros((2 * H + 1, 2 * H + 1))
    for k in range(1, H + 1):
        D[2 * k - 1, 2 * k] = k
        D[2 * k, 2 * k - 1] = -k
    return D


def basis(H: int, theta: np.ndarray) -> np.ndarray:
    """[1, cos theta, sin theta, ..., cos H theta, sin H theta] at each theta, shape (len(theta), 2H+1)."""
    theta = np.asarray(theta, dtype=float)
    E = np.empty((len(theta), 2 * H + 1))
    E[:, 0] = 1.0
    powers = np.empty((len(theta), H), dtype=complex)
    # exp(i k theta) as running products (a quarter of the cost of cos and sin of every k theta), exact again
    # every 32 harmonics so that their rounding stays below ~32 ulp
    for start in range(0, H, 32):
        width = min(32, H - start)
        block = np.repeat(np.exp(1j * theta)[:, None], width, axis=1)
        block[:, 0] = np.exp(1j * (start + 1) * theta)
        powers[:, start:start + width] = np.cumprod(block, axis=1)
    E[:, 1::2] = powers.real
    E[:, 2::2] = powers.imag
    return E


def check_discretisation(H: int, N: int, nu: int = 1) -> None:
    """Refuse a harmonic-balance discretisation that cannot work: H >= 1, N >= 2H + 1 and a positive integer
    sub-harmonic order nu.
    """
    if int(H) != H or H < 1:
        raise SolveError(f"harmonic balance needs at least one harmonic (H >= 1), got {H}")
    if int(N) != N or N < 2 * H + 1:
        raise SolveError(f"harmonic balance needs N >= 2H + 1 = {2 * H + 1} quadrature nodes, got {N}")
    if int(nu) != nu or nu < 1:
        raise SolveError(f"the sub-harmonic order nu must be a positive integer, got {nu}")


def memory_estimate(n_dof: int, H: int, N: int, n_switches: int = 0, stability: str = "monodromy",
                    varying: int | None = None) -> int:
    """Bytes one continuation point of the harmonic balance holds at its peak.

    ``varying``: the entries of the sample Jacobians' acceleration rows that change along an orbit (see
    :func:`varying_entries`; default all 2 n_dof^2). An upper estimate (it adds phases whose arrays are not all
    alive at once): the peak of the arrays allocated in a continuation, traced by tracemalloc in a fresh process,
    is 0.8 of it for duffing at H = 200 and 400, and 0.6 to 0.75 for the seed model at H = 20 to 80.
    """
    m = 2 * H + 1
    n = n_dof * m
    varying = 2 * n_dof**2 if varying is None else varying
    # uniform nodes on a smooth orbit, Gauss nodes on the pieces between contact changes otherwise
    nodes = N if n_switches == 0 else int(2.5 * N) + 48 * n_switches
    doubles = 8 * (n + 1) ** 2                      # D^2 (Kronecker), Jacobian, bordered matrix, inverse, LU copies
    doubles += max(8 * m, 64) * (m + n_switches)    # the grid on which contact changes are bracketed
    doubles += nodes * m * 4                        # bases E and E D, the projection P
    doubles += nodes * (4 * H + 1) * 3              # harmonics 0..2H at the nodes, and their complex running products
    doubles += (4 * varying + 3) * m * m            # product-to-sum blocks of the varying entries, index tables
    doubles += nodes * 4 * n_dof**2                 # sample Jacobians
    if stability == "hill":
        doubles += 20 * n**2                        # the companion eigenproblem of size 2n, complex vectors
    return 8 * doubles


def varying_entries(model) -> int:
    """Entries of the acceleration rows of a model's state Jacobian that depend on time or the state."""
    import casadi as ca

    t, x = ca.SX.sym("t"), ca.SX.sym("x", model.n_states)
    J = model.function("jac_x")(t, x, ca.SX.sym("p", len(model.parameter_names)))[model.n_dof:, :]
    pattern = ca.DM(ca.jacobian(ca.vec(J), ca.vertcat(t, x)).sparsity(), 1).full()
    return int(np.count_nonzero(pattern.any(axis=1)))


def check_memory(n_dof: int, H: int, N: int, n_switches: int = 0, stability: str = "monodromy",
                 varying: int | None = None) -> None:
    """Refuse, before anything is allocated, a discretisation that cannot fit in the machine's memory."""
    from ..process.memory import available_bytes

    def estimate(h: int, nodes: int) -> int:
        return memory_estimate(n_dof, h, nodes, n_switches, stability, varying)

    needed = estimate(H, N)
    available = available_bytes()
    if needed <= available:
        return
    if estimate(H, default_samples(H)) <= available:
        largest = _largest(lambda k: estimate(H, k) <= available, N)
        hint = f"at most N = {largest} nodes fit with H = {H}"
    else:
        largest = _largest(lambda k: estimate(k, default_samples(k)) <= available, H)
        hint = f"at most H = {largest} fits (N = 4H + 2)" if largest else "not even H = 1 fits"
    n = n_dof * (2 * H + 1)
    require(needed, f"harmonic balance with H = {H}, N = {N} on {n_dof} coordinate(s) ({n} unknowns, "
                    f"{format_bytes(8 * n * n)} per dense Jacobian)", hint)


def _largest(fits, upper: int) -> int:
    """The largest k in [0, upper) with fits(k), for a monotone fits (0 if none)."""
    lo, hi = 0, int(upper)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo


def default_samples(harmonics: int) -> int:
    """N = 4H + 2: the quadrature is exact for integrand harmonics up to 4H + 1.

    That covers the projection of a force with harmonics up to 3H (a cubic
    stiffness) and of the gear meshes' k(t) f(u) (about 2H + 1 with a sine
    stiffness); studies/hb_convergence.py measures the band edges against N.
    """
    return 4 * harmonics + 2


def gauss_nodes(bandwidth: int, length: float) -> int:
    """Gauss-Legendre nodes that integrate cos(K theta) over a piece of this length to about 1e-14.

    Rounded up to a multiple of 8, so that a branch needs a few rules rather than one per piece length.
    """
    return 8 * int(np.ceil((0.35 * bandwidth * length + 12) / 8))


@dataclass(frozen=True)
class Quadrature:
    """Nodes, weights and basis of one residual evaluation, with the crossings that split the period."""

    theta: np.ndarray          # (M,)
    weights: np.ndarray        # (M,)
    basis: np.ndarray          # (M, 2H+1)
    crossings: np.ndarray      # (K,) phases where a switching function crosses zero
    switches: np.ndarray       # (K,) which switching function


@dataclass(frozen=True)
class HarmonicBalance(OnKernel):
    """The HB residual of one model at (H, N, nu) on its kernel, with Jacobians and stability."""

    kernel: Kernel
    harmonics: int
    samples: int
    nu: int
    stability: str = "monodromy"
    stability_steps: int = 200  # RK4 steps per excitation period: multipliers to about 1e-8 on the seed model
    frequency_column: float = 1e-3  # of the stability orbit's correction (see monodromy)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        check_discretisation(self.harmonics, self.samples, self.nu)
        if self.stability not in STABILITY_METHODS:
            raise SolveError(f"stability must be one of {', '.join(STABILITY_METHODS)}, got '{self.stability}'")
        try:  # the upper estimate first: the exact count of varying entries needs CasADi's symbolic Jacobian
            check_memory(self.n_dof, self.harmonics, self.samples, self.model.n_switches, self.stability)
        except SolveError:
            check_memory(self.n_dof, self.harmonics, self.samples, self.model.n_switches, self.stability,
                         varying_entries(self.model))
        H, N = self.harmonics, self.samples
        uniform = 2 * np.pi * np.arange(N) / N
        grid = 2 * np.pi * np.arange(self.root_grid) / self.root_grid
        self._cache.update(
            D=derivative_matrix(H), D2=derivative_matrix(H) @ derivative_matrix(H),
            KD2_diagonal=np.tile(np.diag(derivative_matrix(H) @ derivative_matrix(H)), self.n_dof),
            uniform=uniform, uniform_weights=np.full(N, 2 * np.pi / N), uniform_basis=basis(H, uniform),
            grid=grid, grid_basis=basis(H, grid), scale=np.r_[1 / (2 * np.pi), np.full(2 * H, 1 / np.pi)],
            affine=_affine_switches(self.kernel),
            rules=GaussRules(gauss_nodes(N - 1, 2 * np.pi) // 8),  # the pieces' rules, shared by C and NumPy
        )

    @property
    def n_dof(self) -> int:
        """Number of independent coordinates."""
        return self.model.n_dof

    @property
    def n_unknowns(self) -> int:
        """Number of unknowns: the mean and H cosine and sine coefficients of every coordinate."""
        return self.n_dof * (2 * self.harmonics + 1)

    @property
    def root_grid(self) -> int:
        """Samples per base period on which the crossings are bracketed (before they are refined)."""
        return max(8 * (2 * self.harmonics + 1), 64)

    # ------------------------------------------------------------------ the orbit

    def coefficients(self, X) -> np.ndarray:
        """Fourier coefficients as a (2H+1, n_dof) array."""
        return np.asarray(X, dtype=float).reshape(self.n_dof, 2 * self.harmonics + 1).T

    def states_at(self, X, omega: float, theta: np.ndarray, E: np.ndarray | None = None,
                  ED: np.ndarray | None = None) -> np.ndarray:
        """Scaled states [y; y'] at phases theta of the base period, shape (len(theta), 2 n); ``E`` and ``ED``:
        the basis there and E D, if the caller keeps them (the same phases at every call)."""
        C = self.coefficients(X)
        E = basis(self.harmonics, theta) if E is None else E
        ED = E @ self._cache["D"] if ED is None else ED
        w = omega / self.nu
        return np.hstack([E @ C, w * (ED @ C)])

    def _switches_at(self, C, w, theta, p) -> np.ndarray:
        E = basis(self.harmonics, theta)
        states = np.hstack([E @ C, w * (E @ self._cache["D"] @ C)])
        return self.kernel.batch(BATCH_SWITCH, np.zeros(len(theta)), states, p)

    def crossings(self, X, omega: float, p) -> tuple[np.ndarray, np.ndarray]:
        """Phases in [0, 2 pi) where a switching function of the orbit crosses zero, and which one."""
        if self.model.n_switches == 0:
            return np.zeros(0), np.zeros(0, dtype=int)
        C, w = self.coefficients(X), omega / self.nu
        if self._cache["affine"]:
            return self._affine_crossings(C, w, p)
        grid = self._cache["grid"]
        S = self._switches_at(C, w, grid, p)
        a_idx, which = _brackets(S)
        if len(a_idx) == 0:
            return np.zeros(0), np.zeros(0, dtype=int)
        a = grid[a_idx]
        b = a + 2 * np.pi / len(grid)
        fa, fb = S[a_idx, which], S[(a_idx + 1) % len(grid), which]
        side = np.zeros(len(a))
        for _ in range(100):  # vectorised Illinois iteration on every bracket at once
            th = (fb * a - fa * b) / (fb - fa)
            bad = ~((th > a) & (th < b))
            th[bad] = 0.5 * (a[bad] + b[bad])
            ft = self._switches_at(C, w, th, p)[np.arange(len(th)), which]
            same = (ft > 0) == (fb > 0)
            b, fb, fa = np.where(same, th, b), np.where(same, ft, fb), np.where(same & (side == -1), fa / 2, fa)
            a, fa, fb = np.where(~same, th, a), np.where(~same, ft, fa), np.where(~same & (side == 1), fb / 2, fb)
            side = np.where(same, -1, 1)
            if np.all((b - a < 1e-14) | (ft == 0)):
                break
        else:
            raise SolveError(f"harmonic balance: the contact changes of the orbit at Omega/omega_h = {omega:.8g} "
                             "could not be located")
        return _sorted_roots(0.5 * (a + b), which)

    def _affine_switches_at(self, p) -> tuple[np.ndarray, np.ndarray]:
        """s(x) = s0 + G x of affine switching functions, for the parameters p (cached; Omega does not enter)."""
        key = np.asarray(p, dtype=float)[1:].tobytes()
        cached = self._cache.get("affine_at")
        if cached is None or cached[0] != key:
            zero = np.zeros((1, 2 * self.n_dof))
            s0 = self.kernel.batch(BATCH_SWITCH, np.zeros(1), zero, p)[0]
            G = self.kernel.batch(BATCH_SWITCH_JAC, np.zeros(1), zero, p)[0]
            cached = (key, s0, G)
            self._cache["affine_at"] = cached
        return cached[1], cached[2]

    def _affine_crossings(self, C, w, p):
        """Switching functions affine in the state: each is a trigonometric polynomial of the phase;
        its roots are bracketed on a grid and refined by safeguarded Newton steps on the polynomial."""
        s0, G = self._affine_switches_at(p)
        n, D, H = self.n_dof, self._cache["D"], self.harmonics
        coeff = C @ G[:, :n].T + w * (D @ C) @ G[:, n:].T      # (2H+1, n_sw)
        coeff[0] += s0
        candidates = np.nonzero(_may_vanish(coeff))[0]
        if len(candidates) == 0:
            return np.zeros(0), np.zeros(0, dtype=int)
        coeff = coeff[:, candidates]
        grid = self._cache["grid"]
        S = self._cache["grid_basis"] @ coeff
        a_idx, which = _brackets(S)
        if len(a_idx) == 0:
            return np.zeros(0), np.zeros(0, dtype=int)
        step = 2 * np.pi / len(grid)
        a, b = grid[a_idx], grid[a_idx] + step
        fa = S[a_idx, which]
        c, dc = coeff[:, which].T, (D @ coeff)[:, which].T    # (R, 2H+1): s and ds/dtheta of each root
        th = a + step * fa / (fa - S[(a_idx + 1) % len(grid), which])
        positive = fa >= 0
        for _ in range(50):
            E = basis(H, th)
            f, df = (E * c).sum(axis=1), (E * dc).sum(axis=1)
            left = (f >= 0) == positive
            a = np.where(left, th, a)
            b = np.where(left, b, th)
            usable = df != 0
            new = np.where(usable, th - f / np.where(usable, df, 1.0), 0.5 * (a + b))
            outside = ~((new >= a) & (new <= b))  # Newton left the bracket: bisect instead
            new[outside] = 0.5 * (a[outside] + b[outside])
            converged = np.max(np.abs(new - th)) < 1e-7
            th = new
            if converged:  # quadratic convergence: after a correction below 1e-7 the root is good to ~1e-13
                return _sorted_roots(th, candidates[which])
        raise SolveError("harmonic balance: the contact changes of the orbit could not be located")

    @property
    def in_c(self) -> bool:
        """Whether the residual and the quadrature run in the compiled kernel (one call each; affine switching
        functions); otherwise in NumPy, which is also the reference they are tested against."""
        return self.backend == "c" and (self.model.n_switches == 0 or self._cache["affine"])

    def _in_c(self, X, omega: float, p, residual: bool, quadrature: bool = True,
              degree: int | None = None) -> tuple[np.ndarray | None, Quadrature | None]:
        """The kernel's harmonic-balance call: the residual (or None) and the quadrature it integrated with (or
        None: its basis at the nodes costs as much as the call), its basis of ``degree`` (default H)."""
        cache = self._cache
        if "capacity" not in cache:
            H, N = self.harmonics, self.samples
            crossings = self.model.n_switches * 2 * H   # a trigonometric polynomial of degree H has <= 2H roots
            cache["capacity"] = max(N, int(0.35 * (N - 1) * 2 * np.pi) + 20 * crossings + 8)
        key = np.asarray(p, dtype=float)[1:].tobytes()
        if cache.get("c_constants", (None,))[0] != key:
            s0, G = self._affine_switches_at(p) if self.model.n_switches else (np.zeros(1), np.zeros((1, 1)))
            keep = (np.ascontiguousarray(s0, dtype=float), np.ascontiguousarray(G, dtype=float), cache["grid_basis"])
            addresses = (keep[0].ctypes.data, keep[1].ctypes.data, len(keep[2]), keep[2].ctypes.data, cache["rules"])
            cache["c_constants"] = (key, addresses, keep)
        R, theta, weights, crossings, switches = self.kernel.hb_residual(
            self.harmonics, omega / self.nu, X, self._p(omega, p), cache["c_constants"][1], self.samples,
            self.samples - 1, cache["capacity"], residual)
        if not quadrature:
            return R, None
        degree = self.harmonics if degree is None else degree
        if len(crossings) == 0:
            key = "uniform_basis" if degree == self.harmonics else ("uniform_basis", degree)
            if key not in cache:
                cache[key] = basis(degree, cache["uniform"])
            return R, Quadrature(cache["uniform"], cache["uniform_weights"], cache[key], crossings, switches)
        return R, Quadrature(theta, weights, basis(degree, theta), crossings, switches)

    def quadrature(self, X, omega: float, p) -> Quadrature:
        """The uniform N-point rule on a smooth orbit; Gauss nodes on each piece between crossings otherwise."""
        cache = self._cache
        if self.in_c:
            return self._in_c(X, omega, p, residual=False)[1]
        crossings, switches = self.crossings(X, omega, p)
        if len(crossings) == 0:
            return Quadrature(cache["uniform"], cache["uniform_weights"], cache["uniform_basis"], crossings, switches)
        a = crossings
        b = np.append(crossings[1:], crossings[0] + 2 * np.pi)
        thetas, weights = [], []
        for lo, hi in zip(a, b):
            xi, wi = cache["rules"].rule(gauss_nodes(self.samples - 1, hi - lo))
            half = 0.5 * (hi - lo)
            thetas.append(0.5 * (lo + hi) + half * xi)
            weights.append(half * wi)
        theta = np.concatenate(thetas)
        return Quadrature(theta, np.concatenate(weights), basis(self.harmonics, theta), crossings, switches)

    # ------------------------------------------------------------------ residual and Jacobians

    def _nodes(self, X, omega, p, quadrature: Quadrature | None = None):
        C, w = self.coefficients(X), omega / self.nu
        q = quadrature if quadrature is not None else self.quadrature(X, omega, p)
        E = q.basis
        ED = E @ self._cache["D"]
        states = np.hstack([E @ C, w * (ED @ C)])
        tau = q.theta / w
        P = self._cache["scale"][:, None] * (E * q.weights[:, None]).T
        return C, w, q, E, ED, states, tau, P

    def residual(self, X, omega: float, p) -> np.ndarray:
        """The exact Fourier residual of the equations of motion at the coefficients X, frequency omega and parameters
        p.
        """
        if self.in_c:
            return self._in_c(X, omega, p, residual=True, quadrature=False)[0]
        C, w, _, _, _, states, tau, P = self._nodes(X, omega, p)
        n = self.n_dof
        g = self.kernel.batch(BATCH_RHS, tau, states, self._p(omega, p))[:, n:]
        return (w**2 * (self._cache["D2"] @ C) - P @ g).T.ravel()

    def _p(self, omega, p) -> np.ndarray:
        q = np.array(p, dtype=float)
        q[0] = omega
        return q

    def jacobians(self, X, omega: float, p, parameter: int | None = None):
        """R, dR/dX and dR/dlam with lam = Omega (``parameter`` None) or p[parameter]."""
        R, JX, (Jl,) = self.jacobian_columns(X, omega, p, (parameter,))
        return R, JX, Jl

    def jacobian_columns(self, X, omega: float, p, parameters, structured: bool = False):
        """R, dR/dX and dR/dlam for each lam in ``parameters`` (None: Omega, an int: that entry of p), one pass.

        ``structured``: dR/dX as a :class:`~modelgen.solvers.low_rank.HarmonicJacobian` where its low-rank
        term is small and the right-hand side does not jump at the contact changes (else dense, as without).
        """
        m = 2 * self.harmonics + 1
        if self.in_c:  # the residual and the quadrature from one C call, with the basis to 2H the projection needs
            R, quad = self._in_c(X, omega, p, residual=True, degree=2 * self.harmonics)
        else:
            R, quad = None, self.quadrature(X, omega, p)
            quad = replace(quad, basis=basis(2 * self.harmonics, quad.theta))
        E2 = quad.basis
        quad = replace(quad, basis=np.ascontiguousarray(E2[:, :m]))  # the first 2H + 1 columns are the basis to H
        C, w, quad, E, ED, states, tau, P = self._nodes(X, omega, p, quad)
        n = self.n_dof
        p = self._p(omega, p)
        if R is None:
            g = self.kernel.batch(BATCH_RHS, tau, states, p)[:, n:]
            R = (w**2 * (self._cache["D2"] @ C) - P @ g).T.ravel()
        J = self.kernel.batch(BATCH_JAC, tau, states, p)
        JX = None
        if structured and not (self.model.discontinuous and len(quad.crossings)):
            H = self.harmonics
            JX = low_rank_jacobian(J[:, n:, :n], J[:, n:, n:], w, quad.weights, H,
                                   lambda series: pair_projections(series, quad.weights, E2, H))
        if JX is None:
            JX = projected_jacobian(J[:, n:, :n], J[:, n:, n:], P, E, ED, w, quad.theta, quad.weights, E2)
            np.negative(JX, out=JX)  # in place: at H = 32 on a planetary set each pass over JX costs 2 ms
            JX.flat[::len(JX) + 1] += w**2 * self._cache["KD2_diagonal"]  # D^2 is diagonal
        columns = []
        for parameter in parameters:
            dp = np.zeros(len(p))
            if parameter is None:
                dp[0] = 1.0
                rate = np.hstack([np.zeros((len(tau), n)), ED @ C / self.nu])
                f_l = self.kernel.batch(BATCH_FWD, tau, states, p, -tau / omega, rate, dp)[:, n:]
                Jl = (2 * w / self.nu * (self._cache["D2"] @ C) - P @ f_l).T.ravel()
            else:
                dp[parameter] = 1.0
                f_l = self.kernel.batch(BATCH_FWD, tau, states, p, np.zeros(len(tau)), np.zeros_like(states),
                                        dp)[:, n:]
                Jl = (-(P @ f_l)).T.ravel()
            if self.model.discontinuous and len(quad.crossings):
                JX_b, Jl = self._boundary_terms(C, w, omega, p, quad, JX, Jl, parameter)
            columns.append(Jl)
        if self.model.discontinuous and len(quad.crossings):
            JX = JX_b
        return R, JX, columns


    def parameter_jacobian(self, X, omega: float, p, index: int) -> np.ndarray:
        """dR/dp[index]."""
        return self.jacobians(X, omega, p, parameter=index)[2]

    def _boundary_terms(self, C, w, omega, p, quad, JX, Jl, parameter):
        """Moving integration limits: a jump [g] of the right-hand side at a crossing theta* adds
        e(theta*) [g] dtheta*/dX (and dtheta*/dlam) to the Jacobians."""
        n, H = self.n_dof, self.harmonics
        theta = quad.crossings
        E = basis(H, theta)
        ED = E @ self._cache["D"]
        EDD = ED @ self._cache["D"]
        states = np.hstack([E @ C, w * (ED @ C)])
        tau = theta / w
        grads = self.kernel.batch(BATCH_SWITCH_JAC, tau, states, p)
        before = (self._switches_at(C, w, theta - 1e-9, p) > 0).astype(float)
        after = before.copy()
        after[np.arange(len(theta)), quad.switches] = 1.0 - after[np.arange(len(theta)), quad.switches]
        jump = (self.kernel.batch(BATCH_RHS_MODE, tau, states, p, indicators=after)
                - self.kernel.batch(BATCH_RHS_MODE, tau, states, p, indicators=before))[:, n:]
        for k in range(len(theta)):
            grad = grads[k, quad.switches[k]]
            gy, gv = grad[:n], grad[n:]
            slope = gy @ (ED[k] @ C) + gv @ (w * (EDD[k] @ C))
            if abs(slope) < 1e-14:
                continue
            dtheta_dX = -(np.outer(gy, E[k]) + w * np.outer(gv, ED[k])).ravel() / slope
            row = np.outer(jump[k], self._cache["scale"] * E[k]).ravel()
            JX = JX + np.outer(row, dtheta_dX)
            if parameter is None:
                dtheta_dl = -(gv @ (ED[k] @ C) / self.nu) / slope
                Jl = Jl + row * dtheta_dl
        return JX, Jl

    # ------------------------------------------------------------------ stability

    def multipliers(self, X, omega: float, p) -> np.ndarray:
        """Floquet multipliers of the orbit over its period nu T."""
        if self.stability == "hill":
            return self.hill_multipliers(X, omega, p)
        return np.linalg.eigvals(self.monodromy(X, omega, p))

    def monodromy(self, X, omega: float, p) -> np.ndarray:
        """Monodromy matrix over the orbit's period nu T: the product of the kernel's RK4 step Jacobians along
        the flow from the HB state at phase 0 moved onto the nearest periodic orbit of the RK4 flow (see the
        module's notes; ``stability_steps`` per excitation period, steps restarted at every contact change,
        saltation where the right-hand side jumps)."""
        p = self._p(omega, p)
        x0 = self.states_at(X, omega, np.zeros(1))[0]
        steps = self.stability_steps * self.nu
        ds = 2 * np.pi / self.stability_steps
        along_omega = np.zeros(len(p))
        along_omega[0] = 1.0
        xT, Phi, dxT = self.kernel.segment(x0, p, along_omega, 0.0, ds, steps, True)
        miss = xT - x0
        # the smallest step (dx, W dOmega) that closes the orbit to first order: n equations in n + 1 unknowns,
        # of full rank at a fold too, where I - Phi alone is singular. The frequency's weight W makes its
        # column as small as a singular value of I - Phi of 1e-3: away from a fold the step is Newton's at
        # fixed Omega (a step in Omega would move the multipliers to another frequency), near one it is not.
        weight = max(np.linalg.norm(dxT), 1e-300) / self.frequency_column
        A = np.hstack([Phi - np.eye(len(x0)), dxT[:, None] / weight])
        step = np.linalg.lstsq(A, -miss, rcond=None)[0]
        q = p.copy()
        q[0] += step[-1] / weight
        x1 = x0 + step[:-1]
        if not np.all(np.isfinite(x1)):
            return Phi
        x1T, Phi1, _ = self.kernel.segment(x1, q, np.zeros(len(p)), 0.0, ds, steps, True)
        # kept where it closes the orbit better (not, say, at a branch point or a contact that appears)
        return Phi1 if np.max(np.abs(x1T - x1)) < 0.5 * np.max(np.abs(miss)) else Phi

    def hill_multipliers(self, X, omega: float, p) -> np.ndarray:
        """Floquet multipliers by Hill's method (the 2 n exponents picked from the Hill spectrum)."""
        _, JX, _ = self.jacobians(X, omega, p)
        exponents = hill_exponents(JX, self.hill_damping(X, omega, p), self.n_dof, self.harmonics,
                                   omega / self.nu)
        return multipliers_from_exponents(exponents, omega / self.nu)

    def hill_damping(self, X, omega: float, p) -> np.ndarray:
        """Delta_1 of the Hill problem (J + lambda Delta_1 + lambda^2 I) q = 0."""
        _, w, q, E, _, states, tau, P = self._nodes(X, omega, p)
        n = self.n_dof
        gv = self.kernel.batch(BATCH_JAC, tau, states, self._p(omega, p))[:, n:, n:]
        delta = -projected_jacobian(gv, np.zeros_like(gv), P, E, E @ self._cache["D"], w, q.theta, q.weights)
        return delta + np.kron(np.eye(n), 2 * w * self._cache["D"])


class GaussRules:
    """Gauss-Legendre rules on [-1, 1] with 8, 16, ..., 8 count nodes, each computed when a piece first needs it
    (a rule of q nodes costs an eigenproblem of size q), with the addresses of their nodes and weights for C."""

    def __init__(self, count: int):
        self.count = count
        self._lock = threading.Lock()
        self.rules: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # keeps the arrays the addresses point to
        self._x, self._w = np.zeros(count, dtype=np.uint64), np.zeros(count, dtype=np.uint64)
        self.x_addresses, self.w_addresses = self._x.ctypes.data, self._w.ctypes.data

    def rule(self, nodes: int) -> tuple[np.ndarray, np.ndarray]:
        """Nodes and weights of the rule with ``nodes`` nodes (a multiple of 8), computed the first time."""
        with self._lock:  # a rule is added once: the C code of another thread may read the addresses
            if nodes not in self.rules:
                x, w = np.polynomial.legendre.leggauss(nodes)
                self.rules[nodes] = (x, w)
                self._x[nodes // 8 - 1], self._w[nodes // 8 - 1] = x.ctypes.data, w.ctypes.data
            return self.rules[nodes]


def projected_jacobian(gy, gv, P, E, ED, w: float, theta, weights, E2: np.ndarray | None = None) -> np.ndarray:
    """sum_j P_kj (gy_j,iq E_jl + w gv_j,iq (E D)_jl) as the (n m, n m) matrix with rows (i, k), columns (q, l).

    gy, gv: the sample Jacobians (M, n, n) at the quadrature nodes theta (weights), P the projection and E, E D
    the basis there (E2, if given, the basis to 2H there). Entries that are the same at every node (the linear
    part of the model) are projected at once (G kron P E). For an entry d(theta) that varies along the orbit,
    sum_j w_j d_j e_k e_l follows from the harmonics 0..2H of d by the product-to-sum identities (exact at every
    node), so each block costs the 4H + 1 projections of d instead of an m x M x m product.
    """
    n = gy.shape[1]
    m = E.shape[1]
    H = (m - 1) // 2
    G, varying = varying_entries_of(gy, gv)                    # (M, n, 2n), (n, 2n)
    G0 = G[0]
    PE, PED = P @ E, w * (P @ ED)
    out = np.zeros((n, m, n, m))                               # rows (i, k), columns (q, l)
    pairs = np.nonzero((G0[:, :n] != 0) | (G0[:, n:] != 0))    # the (i, q) blocks the constant part fills
    if len(pairs[0]):
        out[pairs[0], :, pairs[1], :] = (G0[:, :n][pairs][:, None, None] * PE
                                         + G0[:, n:][pairs][:, None, None] * PED)
    out = out.reshape(n * m, n * m)
    rows, cols = np.nonzero(varying)
    if len(rows):
        out = out.reshape(n, m, n, m)
        delta = (G[:, rows, cols] - G0[rows, cols]).T                               # (V, M)
        S = pair_projections(delta, weights, basis(2 * H, theta) if E2 is None else E2, H)
        for group, rates in ((cols < n, False), (cols >= n, True)):  # (i, q) pairs unique in each group
            if np.any(group):
                blocks = w * (S[group] @ derivative_matrix(H)) if rates else S[group]   # y' = w E D C
                out[rows[group], :, cols[group] % n, :] += blocks
        out = out.reshape(n * m, n * m)
    return out


def pair_projections(series: np.ndarray, weights: np.ndarray, E2: np.ndarray, H: int) -> np.ndarray:
    """sum_j w_j d_j e_k e_l (scaled as the projection P) of each of V series d (V, M) on the nodes (weights, the
    basis to 2H there: E2), as (V, m, m): from the harmonics 0..2H of d by the product-to-sum identities."""
    harmonics = np.zeros((len(series), 4 * H + 2))                              # the last one stays 0
    harmonics[:, :-1] = (series * weights) @ E2                                 # (V, 4H + 1)
    first, second, sign = _product_to_sum(H)
    S = 0.5 * (harmonics[:, first] + sign * harmonics[:, second])               # (V, m, m): sum w d e_k e_l
    S[:, 0] /= 2 * np.pi
    S[:, 1:] /= np.pi
    return S


@functools.lru_cache(maxsize=16)
def _product_to_sum(H: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Index arrays with e_k e_l = (f[first] + sign f[second]) / 2 for the basis e = [1, cos, sin, ..., cos H,
    sin H] and f = [1, cos, sin, ..., cos 2H, sin 2H, 0] (cos a cos b = (cos(a - b) + cos(a + b)) / 2, ...)."""
    m = 2 * H + 1
    zero = 4 * H + 1

    def cos_index(r: int) -> int:
        return 0 if r == 0 else 2 * r - 1

    def sin_index(r: int) -> int:
        return zero if r == 0 else 2 * r

    kinds = ["c"] + ["c", "s"] * H
    orders = [0] + [k for k in range(1, H + 1) for _ in (0, 1)]
    first, second, sign = (np.zeros((m, m), dtype=int), np.zeros((m, m), dtype=int), np.zeros((m, m)))
    for K in range(m):
        for L in range(m):
            k, l, difference = orders[K], orders[L], int(np.sign(orders[K] - orders[L]))
            if kinds[K] == kinds[L]:
                first[K, L], second[K, L] = cos_index(abs(k - l)), cos_index(k + l)
                sign[K, L] = 1.0 if kinds[K] == "c" else -1.0
            else:
                first[K, L], second[K, L] = sin_index(k + l), sin_index(abs(k - l))
                sign[K, L] = -difference if kinds[K] == "c" else difference
    return first, second, sign


def _may_vanish(coeff: np.ndarray) -> np.ndarray:
    """Which columns of trigonometric-polynomial coefficients [a_0, a_1, b_1, ...] can have a root: none where
    |a_0| exceeds the sum of the harmonics' amplitudes sqrt(a_k^2 + b_k^2), a bound on |s - a_0| at every phase
    (an orbit that keeps its teeth in contact needs no search)."""
    amplitudes = np.sqrt(coeff[1::2] ** 2 + coeff[2::2] ** 2).sum(axis=0)
    return np.abs(coeff[0]) <= amplitudes


def _brackets(S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Grid intervals (index of the left end, cyclic) over which each column of S changes sign (zero counts as
    positive, consistently with the refinement)."""
    positive = S >= 0
    changes = np.empty(positive.shape, dtype=bool)
    np.not_equal(positive[:-1], positive[1:], out=changes[:-1])
    np.not_equal(positive[-1], positive[0], out=changes[-1])
    return np.nonzero(changes)


def _sorted_roots(theta: np.ndarray, which: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    theta = np.mod(theta, 2 * np.pi)
    order = np.argsort(theta)
    return theta[order], which[order]


def _affine_switches(kernel: Kernel) -> bool:
    """Whether the switching functions are affine in the state (their Jacobian the same at three generic states;
    irrational multiples rather than random numbers: numpy.random costs every command a 9 ms import)."""
    n_sw = kernel.model.n_switches
    if n_sw == 0:
        return False
    p = np.array(kernel.model.parameter_defaults, dtype=float)
    states = 3 * np.sin(np.sqrt(2) * np.arange(1, 3 * kernel.n + 1)).reshape(3, kernel.n) + np.array([[0], [1], [-2]])
    G = kernel.batch(BATCH_SWITCH_JAC, np.zeros(3), states, p)
    return bool(np.allclose(G[1:], G[0], rtol=1e-13, atol=1e-13))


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


def build_harmonic_balance(kernel: Kernel, harmonics: int, samples: int | None = None, nu: int = 1,
                           stability: str = "monodromy", stability_steps: int = 200) -> HarmonicBalance:
    """The harmonic balance of a model on its kernel (compiled C, or the Python kernel)."""
    H = int(harmonics)
    N = int(samples) if samples is not None else default_samples(H)
    return HarmonicBalance(kernel, H, N, int(nu), stability, int(stability_steps))


# from this many unknowns the bordered matrix is factored through the Jacobian's structure where it has one:
# below it a dense factorisation (an explicit inverse below 40 unknowns) costs less than the structure's steps
STRUCTURED_FROM = 400


class HBProblem:
    """R(X, lam) = 0 with lam the excitation frequency or one named parameter (Omega fixed).

    A parameter that enters the time scale omega_h (a mesh stiffness, the first gear's inertia or radius) would
    move the physical frequency at a fixed scaled Omega; with ``time_scale`` (p -> omega_h(p) and its
    derivative in p[parameter_index]) and ``frequency`` (the physical Omega, rad/s) the scaled Omega follows
    it, frequency / omega_h(p), and dR/dlam gets the chain-rule term dR/dOmega dOmega/dlam.
    """

    def __init__(self, hb: HarmonicBalance, p: np.ndarray, parameter_index: int | None = None,
                 time_scale=None, frequency: float | None = None):
        self.hb, self.p, self.index = hb, np.array(p, dtype=float), parameter_index
        self.time_scale, self.frequency = time_scale, frequency
        if time_scale is not None and (parameter_index is None or frequency is None):
            raise SolveError("a time scale that follows the parameter needs the parameter and the physical frequency")
        self._last = (None, None)  # the corrector, tangent and monitor ask for the same point in turn

    def arguments(self, lam: float):
        """The scaled Omega and the parameter vector at lam."""
        p = self.p.copy()
        if self.index is None:
            return lam, p
        p[self.index] = lam
        if self.time_scale is not None:
            p[0] = self.frequency / self.time_scale(p)[0]
        return p[0], p

    def residual(self, x, lam):
        """The residual at the unknowns x and the continuation parameter lam."""
        last = self._last  # read once: another thread (the monitor's) may replace it meanwhile
        if last[0] is not None and last[0] == (np.asarray(x, dtype=float).tobytes(), float(lam)):
            return last[1][0]  # with the Jacobians just asked for
        omega, p = self.arguments(lam)
        return self.hb.residual(x, omega, p)

    def jacobian(self, x, lam):
        """The residual and its derivatives in x and lam, kept for the last point asked."""
        return self._jacobian(x, lam, structured=False)

    def _jacobian(self, x, lam, structured: bool):
        key = (np.asarray(x, dtype=float).tobytes(), float(lam))
        last = self._last
        if last[0] == key and (structured or not isinstance(last[1][1], HarmonicJacobian)):
            return last[1]
        omega, p = self.arguments(lam)
        if self.time_scale is None:
            R, JX, (Jl,) = self.hb.jacobian_columns(x, omega, p, (self.index,), structured)
            result = (R, JX, Jl)
        else:
            R, JX, (J_p, J_omega) = self.hb.jacobian_columns(x, omega, p, (self.index, None), structured)
            omega_h, slope = self.time_scale(p)
            result = (R, JX, J_p - J_omega * omega * slope / omega_h)
        self._last = (key, result)
        return result

    def bordered_factors(self, x, lam, x_unit: float, lam_unit: float, previous: np.ndarray):
        """Factors of the continuation's bordered matrix [[x_unit dR/dx, lam_unit dR/dlam], [previous]] from the
        structure of the Jacobian (:mod:`modelgen.solvers.low_rank`), or None where the dense ones are cheaper
        (fewer than STRUCTURED_FROM unknowns, a low-rank term that is not small)."""
        if self.hb.n_unknowns < STRUCTURED_FROM:
            return None
        _, JX, Jl = self._jacobian(x, lam, structured=True)
        if not isinstance(JX, HarmonicJacobian):
            return None
        return JX.bordered_factors(Jl * lam_unit, previous, x_unit)

    def multipliers(self, x, lam) -> np.ndarray:
        """Floquet multipliers of the orbit at (x, lam)."""
        omega, p = self.arguments(lam)
        return self.hb.multipliers(x, omega, p)

    @property
    def concurrent_calls(self) -> bool:
        """Whether two threads may evaluate this problem at once (see :mod:`modelgen.solvers.overlap`): the
        compiled kernel keeps no state between calls and releases the GIL (CasADi's virtual machine is not
        asked from two threads)."""
        return self.hb.backend == "c"

    #: the multipliers share no work with the Jacobian (a monodromy of their own): they may be computed beside it
    independent_monitor = True


class HBTwoParameter:
    """The HB residual as a function of (X, Omega, q) with q = p[index], for bifurcation curves."""

    difference_step = 1e-6  # the Jacobian is exact to rounding

    def __init__(self, hb: HarmonicBalance, p: np.ndarray, index: int):
        self.hb, self.p, self.index = hb, np.array(p, dtype=float), int(index)
        self.n = hb.n_unknowns

    def _p(self, omega: float, q: float) -> np.ndarray:
        p = self.p.copy()
        p[0], p[self.index] = omega, q
        return p

    def residual(self, x, omega, q):
        """The residual at the coefficients x, frequency omega and second parameter q."""
        return self.hb.residual(x, omega, self._p(omega, q))

    def full(self, x, omega, q):
        """The residual, its Jacobian in x and its derivatives in omega and q."""
        R, J, (R_omega, R_q) = self.hb.jacobian_columns(x, omega, self._p(omega, q), (None, self.index))
        return R, J, R_omega, R_q

    def singular_matrix(self, J, kind):
        """The matrix that is singular on a curve of this kind: J itself at a fold (HB traces no period doublings)."""
        if kind != "fold":
            raise SolveError("period-doubling curves are traced by shooting (harmonic balance has no multiplier -1 "
                             "in its Jacobian)")
        return J
