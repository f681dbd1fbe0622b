"""Block-triangular inverse of sparse symbolic matrices, against a numeric inverse."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from modelgen.process.errors import ModelDefinitionError
from modelgen.symbolic.blocks import block_inverse


def random_sparse(n: int, density: float, seed: int) -> tuple[sp.Matrix, dict]:
    rng = np.random.default_rng(seed)
    symbols = sp.symbols(f"a0:{n * n}", positive=True)
    pattern = rng.random((n, n)) < density
    np.fill_diagonal(pattern, True)
    perm = rng.permutation(n)
    pattern = pattern[perm]  # rows shuffled: the matching has to find the diagonal
    matrix = sp.Matrix(n, n, lambda i, j: symbols[i * n + j] if pattern[i, j] else 0)
    values = {s: float(v) for s, v in zip(symbols, rng.uniform(0.5, 2.0, n * n))}
    return matrix, values


@pytest.mark.parametrize("n, density, seed", [(6, 0.15, 0), (12, 0.08, 1), (3, 1.0, 3)])
def test_block_inverse_is_the_inverse(n, density, seed):
    matrix, values = random_sparse(n, density, seed)
    inverse = block_inverse(matrix)
    numeric = np.array(matrix.xreplace(values).evalf(), dtype=float)
    np.testing.assert_allclose(np.array(inverse.xreplace(values).evalf(), dtype=float), np.linalg.inv(numeric),
                               rtol=1e-10, atol=1e-12)


def test_structurally_singular_matrix_is_an_error():
    a, b = sp.symbols("a b")
    with pytest.raises(ModelDefinitionError, match="structurally singular"):
        block_inverse(sp.Matrix([[a, b], [0, 0]]))
