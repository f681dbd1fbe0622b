"""LU factors from NumPy's LAPACK (and the NumPy fallback) against NumPy's own solve and determinant."""

import numpy as np
import pytest

from modelgen.solvers import lapack
from modelgen.solvers.lapack import LU


@pytest.fixture(params=["lapack", "numpy"])
def backend(request, monkeypatch):
    """The routines LU is given: LAPACK's at every size, or none (NumPy's inverse, LAPACK hidden)."""
    if request.param == "lapack":
        if not lapack.available():
            pytest.skip("no LAPACK symbols in NumPy's BLAS library here")
        return lapack._lapack()
    monkeypatch.setattr(lapack, "_lapack", lambda: None)
    return None


@pytest.mark.parametrize("n", [1, 7, 107])
def test_solves_and_determinant(backend, n):
    rng = np.random.default_rng(n)
    M = rng.standard_normal((n, n)) + n * np.eye(n) * rng.choice([-1, 1], n)
    b = rng.standard_normal(n)
    factors = LU(M, backend)
    assert np.allclose(M @ factors.solve(b), b, rtol=0, atol=1e-12 * n)
    sign, logdet = np.linalg.slogdet(M)
    assert factors.sign == sign
    assert factors.log_abs_det == pytest.approx(logdet, rel=1e-12)


def test_determinant_of_a_permutation_is_its_parity(backend):
    # the pivoting must enter the sign: an odd permutation of the identity has determinant -1
    P = np.eye(5)[[1, 0, 2, 4, 3]]  # two transpositions: even
    Q = np.eye(5)[[1, 2, 0, 4, 3]]  # a 3-cycle and a transposition: odd
    assert (LU(P, backend).sign, LU(Q, backend).sign) == (1.0, -1.0)
    assert LU(P, backend).log_abs_det == pytest.approx(0, abs=1e-15)


def test_solutions_are_new_arrays(backend):
    factors = LU(np.diag([2.0, 4.0]), backend)
    first = factors.solve(np.array([2.0, 4.0]))
    second = factors.solve(np.array([4.0, 8.0]))
    assert first.tolist() == [1.0, 1.0] and second.tolist() == [2.0, 2.0]


@pytest.mark.parametrize("matrix", [np.array([[1.0, 2.0], [2.0, 4.0]]), np.array([[np.nan, 0.0], [0.0, 1.0]])])
def test_singular_or_non_finite_matrices_raise(backend, matrix):
    with pytest.raises(np.linalg.LinAlgError):
        LU(matrix, backend)


def test_a_matrix_given_up_is_factored_in_place_and_one_kept_is_copied(backend):
    rng = np.random.default_rng(3)
    M = rng.standard_normal((60, 60)) + 60 * np.eye(60)
    b = rng.standard_normal(60)
    kept, given = M.copy(), M.copy()
    assert np.array_equal(LU(kept, backend).solve(b), LU(given, backend, overwrite=True).solve(b))
    assert np.array_equal(kept, M)  # without overwrite the caller's matrix is left alone
    if backend is not None:  # LAPACK's factors took the given matrix's place (NumPy's inverse leaves it)
        assert not np.array_equal(given, M)


def test_a_large_factorisation_on_several_threads_solves_as_on_one(monkeypatch):
    """From PARALLEL unknowns on the process's cores: the factors solve to rounding, with the same determinant."""
    if not lapack.available():
        pytest.skip("no LAPACK symbols in NumPy's BLAS library here")
    rng = np.random.default_rng(5)
    n = lapack.PARALLEL
    M = rng.standard_normal((n, n))
    b = rng.standard_normal(n)
    limits = []
    controller = lapack._controller()

    class Recording:
        def limit(self, **kwargs):
            limits.append(kwargs)
            return controller.limit(**kwargs)

    monkeypatch.setattr(lapack, "_controller", Recording)
    monkeypatch.setattr(lapack, "_threads", lambda: 2)
    several = LU(M)
    LU(M[:n - 1, :n - 1])  # below PARALLEL: no limit set
    assert limits == [{"limits": 2, "user_api": "blas"}]
    monkeypatch.setattr(lapack, "_threads", lambda: 1)
    one = LU(M)
    assert len(limits) == 1
    scale = np.abs(M).sum(axis=1).max() * np.abs(several.solve(b)).max()
    assert np.abs(M @ several.solve(b) - b).max() < 1e-12 * scale
    assert np.allclose(several.solve(b), one.solve(b), rtol=1e-9, atol=1e-9 * np.abs(one.solve(b)).max())
    assert several.sign == one.sign and several.log_abs_det == pytest.approx(one.log_abs_det, rel=1e-12)
