"""The harmonic-balance Jacobian as a harmonic-wise block diagonal plus a low-rank term, and its bordered factors.

In a gear train only the mesh (and clearance) forces vary along the orbit, and each acts along one fixed
direction of the coordinates: the sample Jacobians are G(theta) = G_mean + U S(theta) W^T with U, W of r
columns (r the number of varying meshes), whatever the number of coordinates n. Projected on the harmonics
(coefficients coordinate-major, m = 2H + 1 per coordinate), the Jacobian dR/dX is then

    J = A - (U kron I_m) T Z^T,   Z^T = W_y^T kron I_m + W_v^T kron w D,

where A (the mean part) couples only the cosine and sine of one harmonic, a block of 2n per harmonic, and T
(r m x r m) holds the projections of the entries of S. The bordered matrix of the continuation,
[[x_unit J, c], [p^T]], is A (scaled, and 1 for the border) plus a term of rank r m + 2, so it is solved by
the Woodbury identity: block solves with A, and one dense factorisation of the r m + 2 capacitance matrix
instead of one of n m + 1 unknowns (at H = 32 on three planets: 392 instead of 1106). Its determinant is
det A det K (the matrix determinant lemma). The factors check their solves on two right-hand sides: where A is
much worse conditioned than M (an undamped resonance of the mean system), each solve is refined once against
the structured M, and where even that leaves a residual the factors are refused (the caller factors densely).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .lapack import LU

# the relative residual of the probe solves below which a Woodbury solve is taken as it is, and above which (after
# one refinement) the structured factors are refused
ACCURATE, REFUSED = 1e-10, 1e-8


def _max_abs(v: np.ndarray) -> float:
    return float(np.max(np.abs(v)))


@dataclass(frozen=True)
class HarmonicJacobian:
    """dR/dX = A - (U kron I) T Z^T of a harmonic balance with H harmonics at base frequency w.

    ``Gy``, ``Gv``: the mean sample Jacobians of the accelerations in the coordinates and the rates (n x n);
    ``U`` (n x r1), ``Wy``, ``Wv`` (n x r2): the directions the varying part acts along and on; ``T``
    (r1 m x r2 m): the projections of its entries, rows (a, k), columns (b, l).
    """

    Gy: np.ndarray
    Gv: np.ndarray
    U: np.ndarray
    Wy: np.ndarray
    Wv: np.ndarray
    T: np.ndarray
    w: float
    H: int

    @property
    def n_dof(self) -> int:
        """Number of coordinates."""
        return self.Gy.shape[0]

    @property
    def size(self) -> int:
        """Number of unknowns n m."""
        return self.n_dof * (2 * self.H + 1)

    def blocks(self) -> tuple[np.ndarray, np.ndarray]:
        """A's block of the mean (n x n) and its blocks on the cosine and sine of each harmonic (H, 2n, 2n)."""
        n, H, w = self.n_dof, self.H, self.w
        k = np.arange(1, H + 1)[:, None, None]
        diagonal = -(w * k) ** 2 * np.eye(n) - self.Gy
        rates = w * k * self.Gv
        blocks = np.empty((H, 2 * n, 2 * n))
        blocks[:, :n, :n] = diagonal
        blocks[:, n:, n:] = diagonal
        blocks[:, :n, n:] = -rates
        blocks[:, n:, :n] = rates
        return -self.Gy, blocks

    def apply_Z_transpose(self, X: np.ndarray) -> np.ndarray:
        """Z^T x for x of n m entries (coordinate-major): r2 m entries, rows (b, l)."""
        Xc = X.reshape(self.n_dof, -1)
        rates = np.zeros_like(Xc)  # X D^T: (a cos + b sin)' on the coefficients
        k = np.arange(1, self.H + 1)
        rates[:, 1::2] = k * Xc[:, 2::2]
        rates[:, 2::2] = -k * Xc[:, 1::2]
        return (self.Wy.T @ Xc + self.w * (self.Wv.T @ rates)).ravel()

    def apply_U(self, z: np.ndarray) -> np.ndarray:
        """(U kron I) z for z of r1 m entries: n m entries."""
        return (self.U @ z.reshape(self.U.shape[1], 2 * self.H + 1)).ravel()

    def matvec(self, X: np.ndarray) -> np.ndarray:
        """J x."""
        mean, blocks = self.blocks()
        return _block_apply(mean, blocks, X, self.n_dof) - self.apply_U(self.T @ self.apply_Z_transpose(X))

    def dense(self) -> np.ndarray:
        """J as a dense matrix (tests and small systems)."""
        return np.column_stack([self.matvec(e) for e in np.eye(self.size)])

    def bordered_factors(self, column: np.ndarray, row: np.ndarray, x_unit: float) -> BorderedFactors:
        """Factors of [[x_unit J, column], [row^T]] (the continuation's bordered matrix)."""
        return BorderedFactors(self, np.asarray(column, dtype=float), np.asarray(row, dtype=float), float(x_unit))


@functools.lru_cache(maxsize=32)
def _harmonic_order(n: int, H: int) -> np.ndarray:
    """The coefficients (coordinate-major) in harmonic-major order: the means, then the cosines and sines of
    each harmonic, so that A's blocks are contiguous."""
    return np.arange(n * (2 * H + 1)).reshape(n, 2 * H + 1).T.ravel()


def _block_apply(mean: np.ndarray, blocks: np.ndarray, X: np.ndarray, n: int) -> np.ndarray:
    """The harmonic-wise block-diagonal matrix (mean, blocks) times X (a vector or the columns of a matrix)."""
    H = blocks.shape[0]
    order = _harmonic_order(n, H)
    Y = X[order]
    out = np.empty_like(Y)
    out[:n] = mean @ Y[:n]
    pairs = Y[n:].reshape((H, 2 * n) + X.shape[1:])
    out[n:] = (np.matmul(blocks, pairs[..., None])[..., 0] if X.ndim == 1 else np.matmul(blocks, pairs)).reshape(
        (2 * H * n,) + X.shape[1:])
    result = np.empty_like(out)
    result[order] = out
    return result


class BorderedFactors:
    """Factors of M = [[x_unit J, c], [p^T]] with J a :class:`HarmonicJacobian`, with the interface of
    :class:`modelgen.solvers.lapack.LU` (``n``, ``solve``, ``sign``, ``log_abs_det``, ``inverse``).

    M = B + Y C^T with B = diag(x_unit A, 1) and Y = [-x_unit (U kron I) T, [c; 0], e], C = [[Z; 0], e,
    [p_x; p_n - 1]] (e the last unit vector); K = I + C^T B^-1 Y is factored densely. Raises
    ``numpy.linalg.LinAlgError`` where A or K is singular or not finite (the caller factors M densely then).
    """

    def __init__(self, J: HarmonicJacobian, column: np.ndarray, row: np.ndarray, x_unit: float):
        n, H, N = J.n_dof, J.H, J.size
        m, r1, r2 = 2 * H + 1, J.U.shape[1], J.Wy.shape[1]
        self.J, self.x_unit, self.column, self.row = J, x_unit, column, row
        self.n = N + 1
        mean, blocks = J.blocks()
        if not (np.all(np.isfinite(blocks)) and np.all(np.isfinite(mean)) and np.all(np.isfinite(J.T))
                and np.all(np.isfinite(column)) and np.all(np.isfinite(row))):
            raise np.linalg.LinAlgError("the structured Jacobian is not finite")
        self._A = (mean, blocks)
        sign0, log0 = np.linalg.slogdet(mean)
        signs, logs = np.linalg.slogdet(blocks)
        if sign0 == 0 or np.any(signs == 0):
            raise np.linalg.LinAlgError("the mean part of the Jacobian is singular")
        self._inverse_A = (np.linalg.inv(mean), np.linalg.inv(blocks))
        # A^-1 (U kron I), harmonic by harmonic: U on the cosine and on the sine of each
        U2 = np.zeros((2 * n, 2 * r1))
        U2[:n, :r1] = U2[n:, r1:] = J.U
        AU0, AU = self._inverse_A[0] @ J.U, self._inverse_A[1] @ U2                  # (n, r1), (H, 2n, 2r1)
        # Z^T of each harmonic: [[Wy^T, w k Wv^T], [-w k Wv^T, Wy^T]] on its cosine and sine
        k = np.arange(1, H + 1)[:, None, None]
        Zk = np.empty((H, 2 * r2, 2 * n))
        Zk[:, :r2, :n] = Zk[:, r2:, n:] = J.Wy.T
        Zk[:, :r2, n:] = J.w * k * J.Wv.T
        Zk[:, r2:, :n] = -J.w * k * J.Wv.T
        Q0, Q = J.Wy.T @ AU0, Zk @ AU                                                  # (r2, r1), (H, 2r2, 2r1)
        T = J.T.reshape(r1, m, r2 * m)
        QT = np.empty((r2, m, r2 * m))                                                 # Z^T A^-1 (U kron I) T
        QT[:, 0] = Q0 @ T[:, 0]
        pairs = np.moveaxis(T[:, 1:].reshape(r1, H, 2, r2 * m), 0, 2).reshape(H, 2 * r1, r2 * m)
        QT[:, 1:] = np.moveaxis((Q @ pairs).reshape(H, 2, r2, r2 * m), 2, 0).reshape(r2, 2 * H, r2 * m)
        size = r2 * m + 2
        K = np.eye(size)
        K[:r2 * m, :r2 * m] -= QT.reshape(r2 * m, r2 * m)
        self._Acol = self._solve_A(column[:N]) / x_unit
        K[:r2 * m, r2 * m] = J.apply_Z_transpose(self._Acol)
        K[r2 * m, r2 * m + 1] = 1.0
        # p_x^T (-A^-1 (U kron I) T), from A^-T p_x
        v = self._solve_A(row[:N], transpose=True)
        K[r2 * m + 1, :r2 * m] = -(J.U.T @ v.reshape(n, m)).ravel() @ J.T
        K[r2 * m + 1, r2 * m] = row[:N] @ self._Acol
        K[r2 * m + 1, r2 * m + 1] = row[N]
        self._K = LU(K, overwrite=True)
        self.sign = float(sign0 * np.prod(signs)) * self._K.sign
        self.log_abs_det = float(log0 + np.sum(logs) + N * np.log(x_unit)) + self._K.log_abs_det
        self._rank = r2 * m
        # how well the identity solves here, on the tangent's right-hand side and on a generic one: where A is
        # much worse conditioned than M, each solve is refined once against the structured M; where even that
        # leaves a residual, these factors are refused (the dense ones are taken)
        probes = np.zeros((2, N + 1))
        probes[0, N] = 1.0
        probes[1] = np.sin(1.0 + np.arange(N + 1))
        self._refine = False
        if not max(self._residual(b) for b in probes) < ACCURATE:
            self._refine = True
            if not max(self._residual(b) for b in probes) < REFUSED:
                raise np.linalg.LinAlgError("the structured factors do not solve accurately here")

    inverse = None  # the solves go through the structure

    def _solve_A(self, b: np.ndarray, transpose: bool = False) -> np.ndarray:
        mean, blocks = self._inverse_A
        if transpose:
            mean, blocks = mean.T, np.swapaxes(blocks, 1, 2)
        return _block_apply(mean, blocks, b, self.J.n_dof)

    def matvec(self, x: np.ndarray) -> np.ndarray:
        """M x, from the structure."""
        J, N = self.J, self.n - 1
        Jx = _block_apply(*self._A, x[:N], J.n_dof) - J.apply_U(J.T @ J.apply_Z_transpose(x[:N]))
        return np.append(self.x_unit * Jx + self.column[:N] * x[N], self.row @ x)

    def _woodbury(self, b: np.ndarray) -> np.ndarray:
        J, N, r = self.J, self.n - 1, self._rank
        y = self._solve_A(b[:N]) / self.x_unit
        projected = np.empty(r + 2)
        projected[:r] = J.apply_Z_transpose(y)
        projected[r] = b[N]
        projected[r + 1] = self.row[:N] @ y + (self.row[N] - 1.0) * b[N]
        z = self._K.solve(projected)
        x = np.empty(N + 1)
        x[:N] = y + self._solve_A(J.apply_U(J.T @ z[:r])) - self._Acol * z[r]
        x[N] = b[N] - z[r + 1]
        return x

    def _residual(self, b: np.ndarray) -> float:
        """|b - M x| / |b| (largest entries) of this solve of M x = b."""
        return _max_abs(b - self.matvec(self.solve(b))) / _max_abs(b)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x with M x = b (Woodbury; refined once against the structured M where it needs to be)."""
        b = np.asarray(b, dtype=float)
        x = self._woodbury(b)
        return x + self._woodbury(b - self.matvec(x)) if self._refine else x


def varying_entries_of(gy: np.ndarray, gv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sample Jacobians [gy, gv] (M, n, 2n) side by side, and the mask (n, 2n) of their entries that change
    along the orbit (beyond rounding of the first sample's)."""
    G = np.concatenate([gy, gv], axis=2)
    G0 = G[0]
    return G, np.any(np.abs(G - G0) > 1e-13 * (1 + np.abs(G0)), axis=0)


def low_rank_jacobian(gy: np.ndarray, gv: np.ndarray, w: float, weights: np.ndarray, H: int, projections,
                      most: float = 0.5) -> HarmonicJacobian | None:
    """The structured dR/dX from the sample Jacobians gy, gv (M, n, n) at the quadrature nodes (``weights``), or
    None where its low-rank term would have more than ``most`` of the unknowns' columns (dense is cheaper then).

    ``projections(series)``: the (V, m, m) projections sum_j w_j s_j e_k e_l (scaled as the projection) of V
    series s (V, M) on the nodes (:func:`modelgen.solvers.hb.pair_projections`).
    """
    M, n, _ = gy.shape
    m = 2 * H + 1
    G, varying = varying_entries_of(gy, gv)
    G0 = G[0]
    mean = G0.copy()
    mean[varying] = weights @ G[:, varying] / np.sum(weights)
    rows, columns = np.nonzero(varying.any(axis=1))[0], np.nonzero(varying.any(axis=0))[0]
    U, W = np.zeros((n, 0)), np.zeros((2 * n, 0))
    S = np.zeros((M, 0, 0))
    if len(rows):
        mask = varying[np.ix_(rows, columns)]
        delta = (G[:, rows][:, :, columns] - mean[np.ix_(rows, columns)]) * mask        # (M, |rows|, |columns|)
        # the directions from the Gram matrices (an SVD of the stacked samples costs 20 times more): the
        # eigenvalues dropped, below 1e-13 of the largest, change the Jacobian by at most sqrt(3 n 1e-13) of
        # its varying part (on the planetary sets the next one is 1e-16, rounding)
        stacked = delta.transpose(1, 0, 2).reshape(len(rows), -1)
        lam_u, vec_u = np.linalg.eigh(stacked @ stacked.T)
        stacked = delta.reshape(-1, len(columns))
        lam_w, vec_w = np.linalg.eigh(stacked.T @ stacked)
        vec_u, vec_w = vec_u[:, lam_u > 1e-13 * lam_u[-1]], vec_w[:, lam_w > 1e-13 * lam_w[-1]]
        if vec_w.shape[1] * m + 2 > most * (n * m + 1):
            return None
        U, W = np.zeros((n, vec_u.shape[1])), np.zeros((2 * n, vec_w.shape[1]))
        U[rows], W[columns] = vec_u, vec_w
        S = vec_u.T @ (delta @ vec_w)                                       # (M, r1, r2)
    r1, r2 = U.shape[1], W.shape[1]
    blocks = projections(S.reshape(M, r1 * r2).T) if r1 * r2 else np.zeros((0, m, m))
    T = blocks.reshape(r1, r2, m, m).transpose(0, 2, 1, 3).reshape(r1 * m, r2 * m)
    return HarmonicJacobian(mean[:, :n], mean[:, n:], U, W[:n], W[n:], T, float(w), int(H))
