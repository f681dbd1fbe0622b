"""Relative coordinates: rank analysis, rigid-body modes, dependencies, reduced equations.

The named relative coordinates s = A q (mesh deflections, shaft twists, axial
displacements) are linear in the physical coordinates q. A greedy rank test at
the model's parameter values picks an independent subset y = A_y q, preferring
mesh deflections, then axial displacements, then shaft twists. Physical
coordinates are completed by gauge rows E (unit rows) so that T = [A_y; E] is
invertible; then q = B y + N phi with [B N] = T^-1, the columns of N span the
rigid-body modes (A N = 0), and

    y'' = A_y M^-1 F(t, B y, B y')

holds because F does not change along a rigid-body motion (checked).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..errors import ModelDefinitionError
from .functions import NONSMOOTH_FUNCTIONS, NUMPY_MODULE
from .lagrangian import NamedExpr, SymbolicModel

KIND_PRIORITY = {"mesh": 0, "axial": 1, "shaft": 2}
RANK_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Dependency:
    """A relative coordinate that is a linear combination of the independent ones."""

    coordinate: str
    expression: sp.Expr

    def equation(self) -> str:
        return f"{self.coordinate} = {sp.sstr(self.expression)}"


@dataclass(frozen=True)
class ReducedModel:
    """Equations of motion ``y'' = g(t, y, y', p)`` in independent coordinates."""

    symbolic: SymbolicModel
    states: tuple[sp.Symbol, ...]
    rates: tuple[sp.Symbol, ...]
    state_units: tuple[str, ...]
    accelerations: tuple[sp.Expr, ...]
    coordinates: tuple[NamedExpr, ...]
    coordinate_rates: tuple[NamedExpr, ...]
    dependencies: tuple[Dependency, ...]
    rigid_body_modes: tuple[tuple[sp.Expr, ...], ...]
    physical_map: sp.Matrix
    outputs: tuple[NamedExpr, ...]
    coordinate_rank: int

    @property
    def spec(self):
        return self.symbolic.spec

    @property
    def name(self) -> str:
        return self.symbolic.name

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.states)

    def dimension(self) -> int:
        return len(self.states)


def reduce(model: SymbolicModel) -> ReducedModel:
    """Choose independent coordinates and write the equations in them."""
    if not model.spec.relative_coordinates:
        return _identity_reduction(model)
    return _relative_reduction(model)


def _identity_reduction(model: SymbolicModel) -> ReducedModel:
    spec = model.spec
    accel = model.mass_matrix.LUsolve(model.forces) if not model.mass_matrix.is_diagonal() else sp.Matrix(
        [model.forces[i] / model.mass_matrix[i, i] for i in range(len(spec.coordinates))]
    )
    coords = tuple(
        NamedExpr(q.name, q, "coordinate", unit) for q, unit in zip(spec.coordinates, _units(spec))
    )
    rates = tuple(NamedExpr(f"{q.name}_dot", v, "rate") for q, v in zip(spec.coordinates, spec.velocities))
    return ReducedModel(
        symbolic=model,
        states=spec.coordinates,
        rates=spec.velocities,
        state_units=_units(spec),
        accelerations=tuple(sp.simplify(a) for a in accel),
        coordinates=coords,
        coordinate_rates=rates,
        dependencies=(),
        rigid_body_modes=(),
        physical_map=sp.eye(len(spec.coordinates)),
        outputs=spec.outputs,
        coordinate_rank=len(spec.coordinates),
    )


def _units(spec) -> tuple[str, ...]:
    return spec.coordinate_units or ("",) * len(spec.coordinates)


def _relative_reduction(model: SymbolicModel) -> ReducedModel:
    spec = model.spec
    q, qd = spec.coordinates, spec.velocities
    n = len(q)
    named = sorted(
        enumerate(spec.relative_coordinates), key=lambda item: (KIND_PRIORITY.get(item[1].kind, 3), item[0])
    )
    ordered = [item for _, item in named]
    A_all = sp.Matrix([[sp.diff(c.expr, s) for s in q] for c in spec.relative_coordinates])
    if A_all.free_symbols & (set(q) | set(qd)):
        raise ModelDefinitionError(f"model '{spec.name}': relative coordinates must be linear in the coordinates")
    values = {s: spec.parameter_values[s.name] for s in spec.parameters}
    A_num = np.array(A_all.subs(values).evalf(), dtype=float)
    order = [spec.relative_coordinates.index(c) for c in ordered]
    chosen = _greedy_rows(A_num, order)
    rank = len(chosen)
    completed = _greedy_rows(np.vstack([A_num[chosen], np.eye(n)]), list(range(rank, rank + n)), list(range(rank)))
    gauge_rows = [g - rank for g in completed[rank:]]
    hide, show = _placeholders(model, set(spec.parameters))
    A_all = A_all.xreplace(hide)
    A_y = sp.Matrix([list(A_all.row(i)) for i in chosen])
    T = A_y.col_join(sp.Matrix([[1 if j == k else 0 for j in range(n)] for k in gauge_rows])) if gauge_rows else A_y
    T_inv = T.inv(method="LU").applyfunc(sp.cancel)
    B, N = T_inv[:, :rank], T_inv[:, rank:]
    states = tuple(sp.Symbol(spec.relative_coordinates[i].name, real=True) for i in chosen)
    rates = tuple(sp.Symbol(f"{s.name}_dot", real=True) for s in states)
    _check_rigid_invariance(model.expand_definitions(), np.array(N.xreplace(show).subs(values).evalf(), dtype=float), values)

    position = dict(zip(q, B * sp.Matrix(states)))
    velocity = dict(zip(qd, B * sp.Matrix(rates)))
    substitute = _Substitution({**position, **velocity}, states + rates)
    mass = model.mass_matrix.applyfunc(lambda e: substitute(e.xreplace(hide)))
    forces = model.forces.applyfunc(lambda e: substitute(e.xreplace(hide)))
    if mass.is_diagonal():
        accel_phys = sp.Matrix([forces[i] / mass[i, i] for i in range(n)])
    else:
        accel_phys = mass.LUsolve(forces)
    accelerations = tuple(substitute.clean(e).xreplace(show) for e in A_y * accel_phys)

    R = (A_all * B).applyfunc(lambda e: sp.factor_terms(sp.cancel(e)).xreplace(show))
    B = B.xreplace(show)
    N = N.xreplace(show)
    coordinates, coordinate_rates, dependencies = [], [], []
    for i, item in enumerate(spec.relative_coordinates):
        expr = sum((R[i, j] * states[j] for j in range(rank)), sp.Integer(0))
        rate = sum((R[i, j] * rates[j] for j in range(rank)), sp.Integer(0))
        coordinates.append(NamedExpr(item.name, expr, item.kind, item.unit, item.description, item.latex))
        coordinate_rates.append(NamedExpr(f"{item.name}_dot", rate, item.kind + "_rate", f"{item.unit}/s"))
        if i not in chosen:
            dependencies.append(Dependency(item.name, expr))
    for dep in dependencies:
        original = spec.relative_coordinates[[c.name for c in spec.relative_coordinates].index(dep.coordinate)]
        residual = sp.simplify(original.expr - sp.Matrix([dep.expression]).subs(
            dict(zip(states, [c.expr for c in (spec.relative_coordinates[i] for i in chosen)]))
        )[0])
        if residual != 0:
            raise ModelDefinitionError(f"model '{spec.name}': dependency of {dep.coordinate} failed to verify")
    outputs = tuple(
        NamedExpr(o.name, substitute(o.expr.xreplace(hide)).xreplace(show), o.kind, o.unit, o.description, o.latex)
        for o in spec.outputs
    )
    units = tuple(spec.relative_coordinates[i].unit for i in chosen)
    modes = tuple(tuple(N[:, k]) for k in range(N.shape[1]))
    return ReducedModel(
        symbolic=model,
        states=states,
        rates=rates,
        state_units=units,
        accelerations=accelerations,
        coordinates=tuple(coordinates),
        coordinate_rates=tuple(coordinate_rates),
        dependencies=tuple(dependencies),
        rigid_body_modes=modes,
        physical_map=B,
        outputs=outputs,
        coordinate_rank=rank,
    )


def _placeholders(model: SymbolicModel, parameters: set) -> tuple[dict, dict]:
    """Stand-in symbols for transcendental functions of parameters (cos(beta)...).

    Elimination then works on rational functions, where ``cancel`` is exact and
    fast; identities such as sin^2 + cos^2 = 1 are not needed for correctness.
    """
    exprs = list(model.forces) + list(model.mass_matrix)
    exprs += [c.expr for c in model.spec.relative_coordinates + model.spec.outputs]
    atoms = set()
    for expr in exprs:
        for atom in sp.sympify(expr).atoms(sp.Function, sp.Pow):
            if isinstance(atom, sp.Pow) and atom.exp.is_Integer:
                continue
            if atom.free_symbols and atom.free_symbols <= parameters:
                atoms.add(atom)
    ordered = sorted(atoms, key=sp.default_sort_key)
    hide = {atom: sp.Symbol(f"_param_fn{i}") for i, atom in enumerate(ordered)}
    return hide, {v: k for k, v in hide.items()}


def _greedy_rows(matrix: np.ndarray, order: list[int], start: list[int] | None = None) -> list[int]:
    """Indices of rows, taken in ``order`` after ``start``, that each raise the rank."""
    chosen: list[int] = list(start or [])
    scale = max(np.abs(matrix).max(), 1.0)
    for i in order:
        trial = matrix[chosen + [i]]
        if np.linalg.matrix_rank(trial, tol=RANK_TOLERANCE * scale) == len(chosen) + 1:
            chosen.append(i)
    return chosen


def _check_rigid_invariance(model: SymbolicModel, N: np.ndarray, values: dict) -> None:
    """Forces and inertia must not change along a rigid-body motion."""
    if N.shape[1] == 0:
        return
    spec = model.spec
    args = (spec.time, spec.omega, *spec.coordinates, *spec.velocities)
    exprs = [e.subs(values) for e in list(model.forces) + list(model.mass_matrix)]
    evaluate = sp.lambdify(args, exprs, modules=[NUMPY_MODULE, "numpy"])
    rng = np.random.default_rng(0)
    n = len(spec.coordinates)
    for _ in range(3):
        q0, v0 = rng.normal(size=n) * 1e-3, rng.normal(size=n)
        shift = N @ rng.normal(size=N.shape[1])
        base = np.array(evaluate(0.3, 1.7, *q0, *v0), dtype=float)
        moved = np.array(evaluate(0.3, 1.7, *(q0 + shift), *(v0 + shift)), dtype=float)
        if not np.allclose(base, moved, rtol=1e-9, atol=1e-9 * (np.abs(base).max() + 1)):
            raise ModelDefinitionError(
                f"model '{spec.name}': forces change along a rigid-body motion, "
                "so the relative coordinates do not describe the dynamics"
            )


class _Substitution:
    """Substitute q = B y and keep the result readable.

    Expressions are linear in q except inside the clearance laws, whose arguments
    are linear too; each coefficient is simplified on its own, so mesh
    deflections come back as the state symbols instead of long trigonometric sums.
    """

    def __init__(self, mapping: dict, generators: tuple[sp.Symbol, ...]):
        self.mapping = mapping
        self.generators = generators

    def __call__(self, expr: sp.Expr) -> sp.Expr:
        return self.clean(sp.sympify(expr).xreplace(self.mapping))

    def clean(self, expr: sp.Expr) -> sp.Expr:
        expr = sp.expand(expr)
        laws = sorted(expr.atoms(*NONSMOOTH_FUNCTIONS), key=sp.default_sort_key)
        replaced = {law: law.func(*(self._linear(a) for a in law.args)) for law in laws}
        expr = sp.expand(expr.xreplace(replaced))
        basis = sorted(set(replaced.values()), key=sp.default_sort_key) + list(self.generators)
        parts = sp.collect(expr, basis, evaluate=False)
        total = sp.Integer(0)
        for key in sorted(parts, key=sp.default_sort_key):
            total += sp.factor_terms(sp.cancel(parts[key])) * key
        return total

    def _linear(self, arg: sp.Expr) -> sp.Expr:
        arg = sp.expand(arg)
        gens = [g for g in self.generators if arg.has(g)]
        if any(sp.diff(arg, g).has(*gens) for g in gens):
            return sp.cancel(arg)
        constant = sp.cancel(arg.subs({g: 0 for g in gens}))
        return constant + sum(sp.cancel(sp.diff(arg, g)) * g for g in gens)


def time_averaged(reduced: ReducedModel, contact_everywhere: bool = False) -> ReducedModel:
    """The model averaged over the excitation period at fixed state.

    Every term is linear in the harmonics sin/cos(a Omega t + b) of the
    excitation (stiffness variation, harmonic forcing), so its average drops
    them. With ``contact_everywhere`` every clearance law takes its in-contact
    form as well, which gives the linear, mean-stiffness model used for modes.
    The parameter layout is unchanged.
    """
    from dataclasses import replace

    from .functions import in_contact

    spec = reduced.spec
    definitions = dict(spec.definitions)

    def transform(expr: sp.Expr) -> sp.Expr:
        expr = sp.sympify(expr).xreplace(definitions)
        if contact_everywhere:
            expr = in_contact(expr)
        return _average_over_time(expr, spec.time, reduced.name)

    return replace(
        reduced,
        symbolic=reduced.symbolic.expand_definitions(),
        accelerations=tuple(transform(a) for a in reduced.accelerations),
        outputs=tuple(replace(o, expr=transform(o.expr)) for o in reduced.outputs),
    )


def _average_over_time(expr: sp.Expr, time: sp.Symbol, model: str) -> sp.Expr:
    """Period average of an expression affine in the harmonics of the excitation."""
    if not expr.has(time):
        return expr
    harmonics = sorted(
        (a for a in expr.atoms(sp.sin, sp.cos) if a.has(time)), key=sp.default_sort_key
    )
    marks = {h: sp.Dummy(f"h{i}") for i, h in enumerate(harmonics)}
    marked = sp.expand(expr.xreplace(marks))
    average = sp.Integer(0)
    for term in sp.Add.make_args(marked):
        degree = sum(sp.degree(term, m) for m in marks.values() if term.has(m))
        if degree == 0:
            average += term
        elif degree > 1:
            raise ModelDefinitionError(
                f"model '{model}': cannot average a product of excitation harmonics ({term.xreplace({v: k for k, v in marks.items()})})"
            )
    if average.has(time):
        raise ModelDefinitionError(f"model '{model}': time enters other than through harmonics of Omega t")
    return average
