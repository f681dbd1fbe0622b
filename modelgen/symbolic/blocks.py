"""Inverse of a sparse symbolic matrix by block-triangular decomposition.

The map from physical to independent coordinates of a gear train is sparse:
a bearing or a support fixes one coordinate, a planet's two meshes two. A
general symbolic LU inverse fills it in and grows expressions beyond use (an
18 x 18 planetary set does not finish in ten minutes). Instead: match every
row to a column it has a nonzero in (a maximum bipartite matching), order the
strongly connected blocks of the resulting dependency graph (Tarjan), and solve
block after block, each a small dense system, simplifying as it goes. This is
the block lower-triangular (BLT) sorting of equation-based modelling tools.
"""

from __future__ import annotations

import numpy as np
import sympy as sp
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_bipartite_matching

from ..process.errors import ModelDefinitionError


def block_inverse(matrix: sp.Matrix, simplify=sp.cancel) -> sp.Matrix:
    """The inverse of a square matrix whose structure is sparse, ``simplify`` applied entrywise."""
    n = matrix.shape[0]
    pattern = np.array([[matrix[i, j] != 0 for j in range(n)] for i in range(n)])
    row_of = _matching(pattern)
    inverse = sp.zeros(n, n)
    identity = sp.eye(n)
    for columns in _blocks(pattern, row_of):
        rows = [row_of[j] for j in columns]
        known = [k for k in range(n) if k not in columns and any(pattern[i, k] for i in rows)]
        rhs = sp.Matrix([list(identity.row(i)) for i in rows])
        for k in known:
            rhs -= matrix.extract(rows, [k]) * inverse.row(k)
        block = matrix.extract(rows, columns)
        solution = rhs / block[0, 0] if len(columns) == 1 else block.LUsolve(rhs)
        for position, j in enumerate(columns):
            inverse[j, :] = solution.row(position).applyfunc(simplify)
    return inverse


def _matching(pattern: np.ndarray) -> list[int]:
    """For each column, the row it is matched to."""
    match = maximum_bipartite_matching(csr_matrix(pattern.astype(np.int8)), perm_type="row")
    if np.any(match < 0):
        raise ModelDefinitionError("the coordinate map is structurally singular")
    return [int(r) for r in match]


def _blocks(pattern: np.ndarray, row_of: list[int]) -> list[list[int]]:
    """Strongly connected sets of columns, each after every set it depends on (Tarjan)."""
    n = len(row_of)
    depends = [[k for k in range(n) if k != j and pattern[row_of[j], k]] for j in range(n)]
    index: dict[int, int] = {}
    low: dict[int, int] = {}
    stack: list[int] = []
    on_stack: set[int] = set()
    order: list[list[int]] = []

    def visit(j: int) -> None:
        index[j] = low[j] = len(index)
        stack.append(j)
        on_stack.add(j)
        for k in depends[j]:
            if k not in index:
                visit(k)
                low[j] = min(low[j], low[k])
            elif k in on_stack:
                low[j] = min(low[j], index[k])
        if low[j] == index[j]:
            component = []
            while True:
                k = stack.pop()
                on_stack.discard(k)
                component.append(k)
                if k == j:
                    break
            order.append(sorted(component))

    for j in range(n):
        if j not in index:
            visit(j)
    return order
