"""The harmonic-balance Jacobian as block diagonal plus low rank, and its bordered factors (solvers/low_rank)."""

from __future__ import annotations

import numpy as np
import pytest

from modelgen import load_model
from modelgen.analyses.hb import frequency_response, harmonic_balance, starting_guess
from modelgen.solvers import continuation, hb as hb_module
from modelgen.solvers.continuation import Linearization
from modelgen.solvers.hb import HBProblem, basis, derivative_matrix, pair_projections, projected_jacobian
from modelgen.solvers.lapack import LU
from modelgen.solvers.low_rank import HarmonicJacobian, low_rank_jacobian

LIGHT_PLANETARY = {"n_planets": 3, "z_sun": 27, "z_ring": 93, "phase_ring_planet": np.pi / 2, "kappa": 0.4,
                   "zeta": 0.01}


def kronecker_jacobian(J: HarmonicJacobian) -> np.ndarray:
    """The same matrix written out with Kronecker products, coordinate-major (the definition, not the blocks)."""
    n, m = J.n_dof, 2 * J.H + 1
    D = derivative_matrix(J.H)
    A = np.kron(np.eye(n), J.w**2 * D @ D) - np.kron(J.Gy, np.eye(m)) - J.w * np.kron(J.Gv, D)
    Zt = np.kron(J.Wy.T, np.eye(m)) + J.w * np.kron(J.Wv.T, D)
    return A - np.kron(J.U, np.eye(m)) @ J.T @ Zt


def random_jacobian(rng, n=5, H=4, r1=2, r2=3, w=0.8) -> HarmonicJacobian:
    m = 2 * H + 1
    return HarmonicJacobian(rng.standard_normal((n, n)) + 3 * np.eye(n), 0.3 * rng.standard_normal((n, n)),
                            rng.standard_normal((n, r1)), rng.standard_normal((n, r2)), rng.standard_normal((n, r2)),
                            0.2 * rng.standard_normal((r1 * m, r2 * m)), w, H)


def bordered(J: np.ndarray, column, row, x_unit) -> np.ndarray:
    return np.vstack([np.hstack([x_unit * J, column[:, None]]), row])


def test_the_blocks_and_the_low_rank_term_are_the_kronecker_form():
    J = random_jacobian(np.random.default_rng(3))
    assert np.allclose(J.dense(), kronecker_jacobian(J), rtol=0, atol=1e-13)


def test_bordered_factors_solve_and_give_the_determinant_of_the_dense_matrix():
    rng = np.random.default_rng(4)
    J = random_jacobian(rng)
    column, row = rng.standard_normal(J.size), rng.standard_normal(J.size + 1)
    M = bordered(kronecker_jacobian(J), column, row, 0.7)
    factors = J.bordered_factors(column, row, 0.7)
    b = rng.standard_normal(len(M))
    assert np.allclose(factors.solve(b), np.linalg.solve(M, b), rtol=1e-11, atol=1e-12)
    sign, log_abs_det = np.linalg.slogdet(M)
    assert factors.sign == sign and factors.log_abs_det == pytest.approx(log_abs_det, rel=1e-12)
    assert factors.n == len(M) and factors.inverse is None


def near_resonance(detuning: float) -> HarmonicJacobian:
    """A mean part undamped and detuned by this fraction from harmonic 2 of coordinate 0 (nearly singular there),
    with a varying part on that coordinate that makes the Jacobian regular."""
    n, H = 3, 3
    U = np.eye(n)[:, :1]
    T = 0.5 * np.random.default_rng(5).standard_normal((2 * H + 1, 2 * H + 1))
    return HarmonicJacobian(-np.diag([4.0 * (1 + detuning), 2.5, 6.5]), np.zeros((n, n)), U, U, np.zeros((n, 1)),
                            T, 1.0, H)


def test_a_mean_part_near_resonance_is_refined_and_a_singular_one_refused():
    """Near the resonance the identity loses digits: the solve is refined against the structured matrix and is as
    accurate as a dense one. Where even that is not enough, or A is singular, the factors are refused (the caller
    factors the dense matrix)."""
    rng = np.random.default_rng(6)
    J = near_resonance(1e-5)
    column, row = rng.standard_normal(J.size), rng.standard_normal(J.size + 1)
    M = bordered(kronecker_jacobian(J), column, row, 1.0)
    assert np.linalg.cond(M) < 100
    factors = J.bordered_factors(column, row, 1.0)
    b = rng.standard_normal(len(M))
    assert factors._refine
    assert np.max(np.abs(M @ factors.solve(b) - b)) < 1e-12 * np.max(np.abs(b))
    for detuning in (1e-9, 0.0):
        with pytest.raises(np.linalg.LinAlgError):
            near_resonance(detuning).bordered_factors(column, row, 1.0)


def synthetic_samples(rng, n, M, rank):
    """Sample Jacobians whose varying part has the given rank, with a constant part."""
    theta = 2 * np.pi * np.arange(M) / M
    U, W = rng.standard_normal((n, rank)), rng.standard_normal((2 * n, rank))
    S = np.cos(np.outer(theta, np.arange(1, rank + 1))) + 0.5                  # (M, rank)
    G = rng.standard_normal((n, 2 * n)) + np.einsum("ia,ja,qa->jiq", U, S, W)
    return theta, np.full(M, 2 * np.pi / M), G[:, :, :n], G[:, :, n:]


@pytest.mark.parametrize("rank", [0, 2])
def test_the_structured_jacobian_of_low_rank_samples_is_the_projected_one(rank):
    rng = np.random.default_rng(6)
    n, H, w = 6, 5, 0.9
    M = 4 * H + 2
    theta, weights, gy, gv = synthetic_samples(rng, n, M, rank)
    E2 = basis(2 * H, theta)
    E = E2[:, :2 * H + 1]
    D = derivative_matrix(H)
    P = np.r_[1 / (2 * np.pi), np.full(2 * H, 1 / np.pi)][:, None] * (E * weights[:, None]).T
    dense = -projected_jacobian(gy, gv, P, E, E @ D, w, theta, weights, E2)
    dense += np.kron(np.eye(n), w**2 * D @ D)
    J = low_rank_jacobian(gy, gv, w, weights, H, lambda s: pair_projections(s, weights, E2, H))
    assert J.U.shape[1] == rank and J.Wy.shape[1] == rank
    assert np.allclose(J.dense(), dense, rtol=0, atol=1e-12 * np.max(np.abs(dense)))


def test_samples_of_high_rank_keep_the_dense_jacobian():
    rng = np.random.default_rng(7)
    n, H = 6, 5
    theta, weights, gy, gv = synthetic_samples(rng, n, 4 * H + 2, 5)
    E2 = basis(2 * H, theta)
    assert low_rank_jacobian(gy, gv, 0.9, weights, H, lambda s: pair_projections(s, weights, E2, H)) is None


@pytest.fixture(scope="module")
def planetary():
    return load_model("planetary", LIGHT_PLANETARY)


@pytest.mark.heavy
def test_the_planetary_jacobian_has_the_rank_of_its_meshes_and_factors_as_the_dense_one(planetary):
    """Three planets at H = 16 (561 unknowns): the varying part has rank 6 (three sun and three ring meshes), the
    structured Jacobian is the dense one to rounding, and the bordered factors give its solves and determinant."""
    hb = harmonic_balance(planetary, 16)
    omega = planetary.omega_from_hz(1460)
    p = planetary.casadi.parameter_vector(omega)
    X = starting_guess(planetary, hb, omega, p)
    R, J, Jl = hb.jacobians(X, omega, p)
    R_s, S, (Jl_s,) = hb.jacobian_columns(X, omega, p, (None,), structured=True)
    assert isinstance(S, HarmonicJacobian) and S.U.shape[1] == S.Wy.shape[1] == 6
    assert np.array_equal(R, R_s) and np.array_equal(Jl, Jl_s)
    assert np.max(np.abs(S.dense() - J)) < 1e-14 * np.max(np.abs(J))
    rng = np.random.default_rng(8)
    previous = rng.standard_normal(len(X) + 1)
    previous /= np.linalg.norm(previous)
    dense = Linearization(LU(bordered(J, 1.3 * Jl, previous, 0.7)), previous)
    structured = Linearization(HBProblem(hb, p).bordered_factors(X, omega, 0.7, 1.3, previous), previous)
    assert np.max(np.abs(structured.tangent - dense.tangent)) < 1e-12
    assert structured.bordered[0] == dense.bordered[0]
    assert structured.bordered[1] == pytest.approx(dense.bordered[1], rel=1e-12)
    b = rng.standard_normal(len(X) + 1)
    assert np.allclose(structured.solve(b), dense.solve(b), rtol=1e-10, atol=1e-12 * np.max(np.abs(dense.solve(b))))


@pytest.mark.heavy
def test_continuation_with_structured_factors_finds_the_dense_events(planetary, monkeypatch):
    """The three-planet set at H = 12 (425 unknowns), 1446-1452 Hz (two folds 0.08 Hz apart, three
    Neimark-Sacker points between them): the branch traced with the structured factors has the events of the one
    traced with dense factors."""
    # the excursions beyond the range's ends (through the event-dense stretch up to 1453.3 Hz) would cost a
    # minute here and test nothing of the factors
    monkeypatch.setattr(continuation, "EXCURSIONS", 0)
    lo, hi = planetary.omega_from_hz(1446), planetary.omega_from_hz(1452)
    structured = frequency_response(planetary, lo, hi, harmonics=12, tol=None)
    monkeypatch.setattr(hb_module, "STRUCTURED_FROM", 10**9)
    dense = frequency_response(planetary, lo, hi, harmonics=12, tol=None)
    kinds = [sorted((e.kind, e.f_hz) for e in r.events) for r in (structured, dense)]
    assert [k for k, _ in kinds[0]] == [k for k, _ in kinds[1]]
    assert [k for k, _ in kinds[0]].count("fold") == 2 and [k for k, _ in kinds[0]].count("neimark-sacker") == 3
    assert np.allclose([f for _, f in kinds[0]], [f for _, f in kinds[1]], rtol=1e-9, atol=0)
