"""Floquet multipliers: Hill's method for harmonic balance, eigenvalues of a monodromy matrix."""

from __future__ import annotations

import numpy as np


def _centroids(vectors: np.ndarray, n_dof: int, H: int) -> np.ndarray:
    """Mean harmonic index of each Hill eigenvector in the complex exponential basis.

    A Floquet exponent appears in the truncated Hill spectrum once per harmonic
    shift (lambda + i k w); the copy that belongs to the exponent itself has its
    eigenvector centred on harmonic 0.
    """
    m = 2 * H + 1
    q = vectors[: n_dof * m]  # position part of the companion eigenvectors
    weights = np.zeros((2 * H + 1, q.shape[1]))
    for i in range(n_dof):
        block = q[i * m:(i + 1) * m]
        weights[H] += np.abs(block[0]) ** 2
        for k in range(1, H + 1):
            a, b = block[2 * k - 1], block[2 * k]
            weights[H + k] += np.abs((a - 1j * b) / 2) ** 2
            weights[H - k] += np.abs((a + 1j * b) / 2) ** 2
    index = np.arange(-H, H + 1)[:, None]
    return (index * weights).sum(axis=0) / np.maximum(weights.sum(axis=0), 1e-300)


def hill_exponents(J: np.ndarray, delta1: np.ndarray, n_dof: int, H: int, frequency: float) -> np.ndarray:
    """The 2 n_dof Floquet exponents of (J + lambda Delta_1 + lambda^2) q = 0.

    Candidates are taken in order of eigenvector centring, equally central ones
    (to 1e-8) in order of |Im lambda|: at low H an eigenvector of a harmonic
    copy can be as symmetric about harmonic 0 as the exponent's own (a saddle's
    real exponents and a pair near +-i w, both of centroid 0, at H = 1). A
    candidate that is a harmonic copy (same real part, imaginary part shifted by
    a multiple of the base frequency) of one already taken is skipped, so every
    exponent is represented once even where two copies are equally central
    (multipliers on the negative real axis, as at a period doubling).
    """
    size = J.shape[0]
    companion = np.block([[np.zeros((size, size)), np.eye(size)], [-J, -delta1]])
    values, vectors = np.linalg.eig(companion)
    order = np.lexsort((np.abs(values.imag), np.round(np.abs(_centroids(vectors, n_dof, H)), 8)))
    chosen: list[complex] = []
    for index in order:
        candidate = values[index]
        if not any(_is_copy(candidate, other, frequency) for other in chosen):
            chosen.append(candidate)
        if len(chosen) == 2 * n_dof:
            break
    return np.array(chosen)


def _is_copy(a: complex, b: complex, frequency: float) -> bool:
    if abs(a.real - b.real) > 1e-6 * (1 + abs(a)):
        return False
    shift = (a.imag - b.imag) / frequency
    k = round(shift)
    return k != 0 and abs(shift - k) < 1e-3


def multipliers_from_exponents(exponents: np.ndarray, base_frequency: float) -> np.ndarray:
    """mu = exp(lambda T) with T = 2 pi / w the period of the solution."""
    return np.exp(exponents * 2 * np.pi / base_frequency)


def sort_multipliers(multipliers: np.ndarray) -> np.ndarray:
    """By modulus, largest first (ties by angle), for side-by-side comparison."""
    multipliers = np.asarray(multipliers)
    return multipliers[np.lexsort((np.angle(multipliers), -np.abs(multipliers)))]
