"""LU factors of small dense matrices, from the LAPACK that NumPy has loaded already.

NumPy solves and inverts but keeps its LU factors to itself, and SciPy's ``lu_factor`` costs a 0.16 s import
in every process. The continuation driver factors one bordered Jacobian per point and reuses it for the
tangent, the determinant and every corrector iteration of the next step, so it calls ``dgetrf``/``dgetrs``
of NumPy's own BLAS library (found by threadpoolctl) through ctypes. Where no such library or symbol is
found, and for matrices small enough that the calls cost more than the arithmetic, :class:`LU` keeps NumPy's
inverse and determinant instead, with the same interface and results to rounding.
"""

from __future__ import annotations

import ctypes
import functools
import os

import numpy as np

# (getrf, getrs, integer type), names that say their integer width: NumPy's wheels (scipy-openblas with 64-bit
# integers, or 32-bit), an ILP64 LAPACK with the usual suffix. A plain dgetrf_ may take either width (a wrong
# guess would crash, not fail), so such a library gets the NumPy fallback.
_SYMBOLS = (("scipy_dgetrf_64_", "scipy_dgetrs_64_", ctypes.c_int64), ("dgetrf_64_", "dgetrs_64_", ctypes.c_int64),
            ("scipy_dgetrf_", "scipy_dgetrs_", ctypes.c_int32))


@functools.cache
def _lapack():
    """(getrf, getrs, integer ctype, integer dtype) of NumPy's BLAS library, or None."""
    from threadpoolctl import threadpool_info

    for library in threadpool_info():
        if library.get("user_api") != "blas" or not library.get("filepath"):
            continue
        try:
            handle = ctypes.CDLL(library["filepath"])
        except OSError:
            continue
        for getrf_name, getrs_name, integer in _SYMBOLS:
            getrf, getrs = getattr(handle, getrf_name, None), getattr(handle, getrs_name, None)
            if getrf is None or getrs is None:
                continue
            getrf.argtypes, getrf.restype = [ctypes.c_void_p] * 6, None
            getrs.argtypes, getrs.restype = [ctypes.c_void_p] * 9 + [ctypes.c_size_t], None
            found = getrf, getrs, integer, np.dtype(np.int64 if integer is ctypes.c_int64 else np.int32)
            if _solves_correctly(found):
                return found
    return None


def _solves_correctly(lapack) -> bool:
    """One small system with pivoting through the found routines, against its known solution."""
    M = np.array([[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, 1.0]])
    x = np.array([1.0, -2.0, 0.5])
    try:
        factors = LU(M, lapack)
    except np.linalg.LinAlgError:
        return False
    return bool(np.allclose(factors.solve(M @ x), x, rtol=0, atol=1e-12)
                and factors.sign == np.sign(np.linalg.det(M)))


def available() -> bool:
    """Whether LU factors come from LAPACK (else from NumPy's inverse)."""
    return _lapack() is not None


# from this size on a factorisation runs on every core the process may use (the continuation driver keeps BLAS
# to one thread otherwise): measured for n = 1106, 28 ms on one thread and 17.6 ms on two with the second core
# free (33 ms with it busy); at n = 600 two threads gain 15 %
PARALLEL = 800


def _threads() -> int:
    """Threads for a large factorisation: what OPENBLAS_NUM_THREADS or OMP_NUM_THREADS say now (a Dask
    cluster sets them to 1 in the process that starts it, for the processes it spawns), else the cores this
    process may run on (at most 8). Recorded in every result's provenance: the rounding of the factors, and
    so the last digits of a branch, depend on it."""
    for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
        value = os.environ.get(variable, "").strip()
        if value.isdigit() and int(value) > 0:
            return int(value)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(8, cores))


@functools.cache
def _controller():
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


# below this size an explicit inverse (then a matrix-vector product per solve) beats the ctypes calls: measured
# for one factorisation and 12 solves, 35 (inverse) against 76 us (LAPACK) at n = 8, about even at n = 40,
# 0.59 against 0.19 ms at n = 107
SMALL = 40


class LU:
    """LU factors (partial pivoting) of a square matrix: solves with it, sign and log|det|.

    ``lapack``: the routines to factor with (default: NumPy's LAPACK above SMALL unknowns, else its inverse).
    ``overwrite``: the factors may take the place of the matrix (a C-ordered float array the caller gives
    up), instead of a copy. Raises ``numpy.linalg.LinAlgError`` if the matrix is exactly singular or not finite.
    """

    def __init__(self, matrix: np.ndarray, lapack=None, overwrite: bool = False):
        # C order is the transpose in Fortran's eyes: LAPACK factors M^T, and solves with M as with its transpose
        given = isinstance(matrix, np.ndarray) and matrix.dtype == np.float64 and matrix.flags.c_contiguous
        a = matrix if overwrite and given and matrix.flags.writeable else np.array(matrix, dtype=float, order="C")
        n = a.shape[0]
        if a.shape != (n, n) or not np.all(np.isfinite(a)):
            raise np.linalg.LinAlgError("LU needs a finite square matrix")
        self.n = n
        if lapack is None and n > SMALL:
            lapack = _lapack()
        if lapack is None:
            self._inverse = np.linalg.inv(a)
            self.sign, self.log_abs_det = (float(v) for v in np.linalg.slogdet(a))
            return
        getrf, self._getrs, integer, int_dtype = lapack
        self._integer = integer
        self._n, self._one, self._info = integer(n), integer(1), integer(0)
        pivots = np.empty(n, dtype=int_dtype)
        arguments = (ctypes.byref(self._n), ctypes.byref(self._n), a.ctypes.data, ctypes.byref(self._n),
                     pivots.ctypes.data, ctypes.byref(self._info))
        if n >= PARALLEL and _threads() > 1:
            with _controller().limit(limits=_threads(), user_api="blas"):
                getrf(*arguments)
        else:
            getrf(*arguments)
        diagonal = np.diag(a)
        if self._info.value != 0 or np.any(diagonal == 0):
            raise np.linalg.LinAlgError("singular matrix")
        self._factors, self._pivots, self._inverse = a, pivots, None
        self._buffer = np.empty(n)
        n_ref = ctypes.byref(self._n)  # the arguments of getrs but for its first, made once
        self._arguments = (n_ref, ctypes.byref(self._one), a.ctypes.data, n_ref, pivots.ctypes.data,
                           self._buffer.ctypes.data, n_ref, ctypes.byref(self._info), 1)
        swaps = int(np.count_nonzero(pivots != np.arange(1, n + 1)))
        self.sign = float(np.prod(np.sign(diagonal))) * (-1.0) ** swaps
        self.log_abs_det = float(np.sum(np.log(np.abs(diagonal))))

    @property
    def inverse(self) -> np.ndarray | None:
        """The explicit inverse where it is kept (small matrices, no LAPACK), else None."""
        return self._inverse

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x with M x = b."""
        if self._inverse is not None:
            return self._inverse @ b
        self._buffer[:] = b
        self._getrs(b"T", *self._arguments)  # the transpose of the factored M^T
        return self._buffer.copy()
