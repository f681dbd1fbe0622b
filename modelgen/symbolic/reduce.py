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

from ..process.errors import ModelDefinitionError
from .blocks import block_inverse
from .functions import NONSMOOTH_FUNCTIONS, NUMPY_MODULE
from .lagrangian import NamedExpr, SymbolicModel

KIND_PRIORITY = {"mesh": 0, "axial": 1, "shaft": 2, "support": 3, "bearing": 4}
RANK_TOLERANCE = 1e-9
COLLECT_LIMIT = 8
"""Trains with at most this many relative coordinates get their reduced equations collected into one
coefficient per state and clearance law (the paper's form); that form grows as the square of the train,
so larger ones keep the per-spring form y_i'' = (A_y M^-1 Q)_i - sum_k g_ik f_k(s_k, s_k')."""


@dataclass(frozen=True)
class Dependency:
    """A relative coordinate that is a linear combination of the independent ones."""

    coordinate: str
    expression: sp.Expr

    def equation(self) -> str:
        """The dependency as text, ``coordinate = expression``."""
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
    notes: tuple[str, ...] = ()

    @property
    def spec(self):
        """The Lagrangian specification of the model."""
        return self.symbolic.spec

    @property
    def name(self) -> str:
        """The model's name."""
        return self.symbolic.name

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the independent coordinates."""
        return tuple(s.name for s in self.states)

    def dimension(self) -> int:
        """Number of independent coordinates."""
        return len(self.states)

    def numeric_maps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """B (q = B y + N phi), N (rigid-body modes as columns) and the mass matrix M, at the model's values."""
        spec = self.spec
        values = {s: spec.parameter_values[s.name] for s in spec.parameters}
        constants = _constant_definitions(spec)

        def number(matrix: sp.Matrix) -> np.ndarray:
            return np.array(matrix.xreplace(constants).xreplace(values).evalf(), dtype=float)

        n = len(spec.coordinates)
        rigid = sp.Matrix([list(m) for m in self.rigid_body_modes]).T if self.rigid_body_modes else sp.zeros(n, 0)
        return number(self.physical_map), number(rigid), number(self.symbolic.mass_matrix)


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
    constants = _constant_definitions(spec)
    A_num = np.array(A_all.xreplace(constants).subs(values).evalf(), dtype=float)
    _check_elastic(spec.name, spec.relative_coordinates, A_num)
    order = [spec.relative_coordinates.index(c) for c in ordered]
    chosen = _greedy_rows(A_num, order)
    rank = len(chosen)
    completed = _greedy_rows(np.vstack([A_num[chosen], np.eye(n)]), list(range(rank, rank + n)), list(range(rank)))
    gauge_rows = [g - rank for g in completed[rank:]]
    hide, show = _placeholders(model, set(spec.parameters))
    A_all = A_all.xreplace(hide)
    A_y = sp.Matrix([list(A_all.row(i)) for i in chosen])
    T = A_y.col_join(sp.Matrix([[1 if j == k else 0 for j in range(n)] for k in gauge_rows])) if gauge_rows else A_y
    T_inv = block_inverse(T)
    B, N = T_inv[:, :rank], T_inv[:, rank:]
    states = tuple(sp.Symbol(spec.relative_coordinates[i].name, real=True) for i in chosen)
    rates = tuple(sp.Symbol(f"{s.name}_dot", real=True) for s in states)

    position = dict(zip(q, B * sp.Matrix(states)))
    velocity = dict(zip(qd, B * sp.Matrix(rates)))
    substitute = _Substitution({**position, **velocity}, states + rates)
    R = (A_all * B).applyfunc(lambda e: sp.factor_terms(sp.cancel(e)))
    if not _forces_on_relative_coordinates(model):
        mass = model.mass_matrix.applyfunc(lambda e: substitute(e.xreplace(hide)))
        forces = model.forces.applyfunc(lambda e: substitute(e.xreplace(hide)))
        if mass.is_diagonal():
            accel_phys = sp.Matrix([forces[i] / mass[i, i] for i in range(n)])
        else:
            accel_phys = mass.LUsolve(forces)
        accelerations = tuple(substitute.clean(e).xreplace(show) for e in A_y * accel_phys)
    elif len(spec.relative_coordinates) <= COLLECT_LIMIT:
        accelerations = tuple(substitute.clean(e).xreplace(show) for e in
                              _accelerations_per_spring(model, A_all, A_y, R, states, rates, hide, lambda f: f))
    else:
        accelerations = tuple(e.xreplace(show) for e in
                              _accelerations_per_spring(model, A_all, A_y, R, states, rates, hide, substitute.clean))
    physical = _PhysicalModel(model, values, constants)
    physical.check_rigid_invariance(np.array(N.xreplace(show).xreplace(constants).subs(values).evalf(), dtype=float))
    physical.check_accelerations(accelerations, A_y.xreplace(show), B.xreplace(show), states, rates)

    R = R.applyfunc(lambda e: e.xreplace(show))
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
    chosen_exprs = [spec.relative_coordinates[i].expr for i in chosen]
    notes = []
    for dep in dependencies:
        original = spec.relative_coordinates[[c.name for c in spec.relative_coordinates].index(dep.coordinate)]
        residual = original.expr - dep.expression.xreplace(dict(zip(states, chosen_exprs)))
        verdict = _vanishes(residual, hide, constants, values)
        if verdict == "no":
            raise ModelDefinitionError(f"model '{spec.name}': dependency of {dep.coordinate} failed to verify")
        if verdict == "at these values":
            notes.append(
                f"the dependency of {dep.coordinate} holds at these parameter values (it rests on equal values, "
                "e.g. of pressure angles); changing one without re-deriving leaves the reduced model invalid"
            )
    if len(spec.relative_coordinates) <= COLLECT_LIMIT:
        reduced_output = lambda expr: substitute(expr.xreplace(hide)).xreplace(show)  # noqa: E731
    else:
        reduced_output = _OnRelativeCoordinates(spec, coordinates, coordinate_rates, substitute, hide, show)
    outputs = tuple(
        NamedExpr(o.name, reduced_output(o.expr), o.kind, o.unit, o.description, o.latex) for o in spec.outputs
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
        notes=tuple(notes),
    )


def _forces_on_relative_coordinates(model: SymbolicModel) -> bool:
    """Whether every state-dependent force comes from the energies on the relative coordinates.

    True for trains built from a topology: constant inertia, external forces
    free of the state, V and D given on the relative coordinates.
    """
    spec = model.spec
    state = set(spec.coordinates) | set(spec.velocities)
    return (
        spec.relative_energies is not None
        and not (model.mass_matrix.free_symbols & state)
        and not (sp.sympify(spec.kinetic).free_symbols & set(spec.coordinates))
        and not any(sp.sympify(f).free_symbols & state for f in spec.forces)
    )


def _accelerations_per_spring(model, A_all, A_y, R, states, rates, hide, tidy) -> list[sp.Expr]:
    """y'' = A_y M^-1 (Q - sum_k a_k^T f_k(s_k, s_k')), f_k the spring and damper force on s_k = R_k y.

    The same equations as substituting q = B y into the physical forces, without
    expanding those (which grows as the square of the train's size); ``tidy``
    is applied to each spring force f_k.
    """
    spec = model.spec
    potential, dissipation = (sp.sympify(e).xreplace(hide) for e in spec.relative_energies)
    mass = model.mass_matrix.xreplace(hide)
    inverse = sp.diag(*[1 / mass[i, i] for i in range(mass.shape[0])]) if mass.is_diagonal() else mass.inv()
    gain = (A_y * inverse).applyfunc(sp.cancel)
    on_relative = (gain * A_all.T).applyfunc(sp.cancel)
    external = gain * sp.Matrix([sp.sympify(f).xreplace(hide) for f in spec.forces])
    mapping = {}
    for k, item in enumerate(spec.relative_coordinates):
        expr = sum((R[k, j] * states[j] for j in range(len(states))), sp.Integer(0))
        rate = sum((R[k, j] * rates[j] for j in range(len(states))), sp.Integer(0))
        mapping[sp.Symbol(item.name, real=True)] = expr
        mapping[sp.Symbol(f"{item.name}_dot", real=True)] = rate
    forces = []
    for item in spec.relative_coordinates:
        s, s_dot = sp.Symbol(item.name, real=True), sp.Symbol(f"{item.name}_dot", real=True)
        forces.append(tidy((sp.diff(potential, s) + sp.diff(dissipation, s_dot)).xreplace(mapping)))
    return [external[i] - sum((on_relative[i, k] * f for k, f in enumerate(forces) if on_relative[i, k] != 0),
                              sp.Integer(0))
            for i in range(len(states))]


def _constant_definitions(spec) -> dict:
    """Named constants (symbols defined by parameter expressions, e.g. a planet's angle psi_p2)."""
    return {k: v for k, v in spec.definitions if isinstance(k, sp.Symbol) and not v.has(spec.time)}


def _check_elastic(name: str, coordinates, A_num: np.ndarray) -> None:
    """Every relative coordinate must be able to change, and something must be elastic."""
    for item, row in zip(coordinates, A_num):
        if not np.any(row):
            raise ModelDefinitionError(
                f"model '{name}': {item.description or item.name} cannot change (every body it joins is held)"
            )
    if not np.any(A_num):
        raise ModelDefinitionError(f"model '{name}': every motion is rigid, nothing elastic is left")


def _vanishes(residual: sp.Expr, hide: dict, constants: dict, values: dict) -> str:
    """How a dependency's residual vanishes: "exactly" (in rational form, for all parameter values),
    "at these values" (numerically, each coefficient of the linear residual: the dependency rests on
    identities of the hidden functions or on equalities among parameter values), or "no"."""
    if sp.cancel(sp.expand(residual.xreplace(hide))) == 0:
        return "exactly"
    residual = sp.expand(residual.xreplace(constants).xreplace(values))
    coordinates = sorted(residual.free_symbols, key=sp.default_sort_key)
    coefficients = [sp.diff(residual, q) for q in coordinates] + [residual.subs({q: 0 for q in coordinates})]
    scale = max([1.0] + [abs(float(v)) for v in values.values()])
    for coefficient in coefficients:
        number = sp.sympify(coefficient).evalf()
        if not number.is_number or abs(complex(number)) > 1e-9 * scale:
            return "no"
    return "at these values"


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


class _OnRelativeCoordinates:
    """Rewrite an expression in the physical coordinates through the relative ones it is made of.

    Each relative coordinate and its rate, where they occur whole (the argument
    of a clearance law, a spring's stretch), become their expressions in the
    states; whatever is left falls back to substituting q = B y.
    """

    def __init__(self, spec, coordinates, coordinate_rates, substitute, hide, show):
        self.mapping = {}
        rate_of = dict(zip(spec.coordinates, spec.velocities))
        for item, reduced, rate in zip(spec.relative_coordinates, coordinates, coordinate_rates):
            self.mapping[item.expr] = reduced.expr
            velocity = sum(sp.diff(item.expr, q) * rate_of[q] for q in spec.coordinates)
            self.mapping[velocity] = rate.expr
        self.physical = set(spec.coordinates) | set(spec.velocities)
        self.substitute, self.hide, self.show = substitute, hide, show

    def __call__(self, expr: sp.Expr) -> sp.Expr:
        result = sp.sympify(expr).xreplace(self.mapping)
        if result.free_symbols & self.physical:
            return self.substitute(sp.sympify(expr).xreplace(self.hide)).xreplace(self.show)
        return result


class _PhysicalModel:
    """The physical equations at the model's parameter values, evaluated numerically, for self-checks."""

    def __init__(self, model: SymbolicModel, values: dict, constants: dict):
        spec = model.spec
        self.spec, self.values, self.constants = spec, values, constants
        self.definitions = dict(spec.definitions)
        self.args = (spec.time, spec.omega, *spec.coordinates, *spec.velocities)
        exprs = [self._numeric(e) for e in list(model.forces) + list(model.mass_matrix)]
        self.evaluate = sp.lambdify(self.args, exprs, modules=[NUMPY_MODULE, "numpy"])
        self.n = len(spec.coordinates)

    def _numeric(self, expr):
        return sp.sympify(expr).xreplace(self.definitions).xreplace(self.constants).xreplace(self.values)

    def forces_and_mass(self, t: float, omega: float, q: np.ndarray, v: np.ndarray):
        out = np.array(self.evaluate(t, omega, *q, *v), dtype=float)
        return out[: self.n], out[self.n:].reshape(self.n, self.n)

    def check_rigid_invariance(self, N: np.ndarray) -> None:
        """Forces and inertia must not change along a rigid-body motion."""
        if N.shape[1] == 0:
            return
        rng = np.random.default_rng(0)
        for _ in range(3):
            q0, v0 = rng.normal(size=self.n) * 1e-3, rng.normal(size=self.n)
            shift = N @ rng.normal(size=N.shape[1])
            base = np.concatenate([a.ravel() for a in self.forces_and_mass(0.3, 1.7, q0, v0)])
            moved = np.concatenate([a.ravel() for a in self.forces_and_mass(0.3, 1.7, q0 + shift, v0 + shift)])
            if not np.allclose(base, moved, rtol=1e-9, atol=1e-9 * (np.abs(base).max() + 1)):
                raise ModelDefinitionError(
                    f"model '{self.spec.name}': forces change along a rigid-body motion, "
                    "so the relative coordinates do not describe the dynamics"
                )

    def check_accelerations(self, accelerations, A_y: sp.Matrix, B: sp.Matrix, states, rates) -> None:
        """The reduced accelerations must equal A_y M^-1 F(t, B y, B y') at a random state."""
        rng = np.random.default_rng(2)
        y, y_dot = rng.normal(size=len(states)) * 1e-4, rng.normal(size=len(states))
        B_num = np.array(self._numeric(B).evalf(), dtype=float)
        forces, mass = self.forces_and_mass(0.37, 1.3, B_num @ y, B_num @ y_dot)
        expected = np.array(self._numeric(A_y).evalf(), dtype=float) @ np.linalg.solve(mass, forces)
        reduced = sp.lambdify((self.spec.time, self.spec.omega, *states, *rates),
                              [self._numeric(a) for a in accelerations], modules=[NUMPY_MODULE, "numpy"])
        got = np.array(reduced(0.37, 1.3, *y, *y_dot), dtype=float)
        if not np.allclose(got, expected, rtol=1e-8, atol=1e-8 * (np.abs(expected).max() + 1)):
            raise ModelDefinitionError(
                f"model '{self.spec.name}': the reduced equations do not reproduce the physical ones"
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
        symbolic=reduced.symbolic.expand_definitions(tidy=False),
        accelerations=tuple(transform(a) for a in reduced.accelerations),
        outputs=tuple(replace(o, expr=transform(o.expr)) for o in reduced.outputs),
        coordinates=tuple(replace(c, expr=transform(c.expr)) for c in reduced.coordinates),
        coordinate_rates=tuple(replace(c, expr=transform(c.expr)) for c in reduced.coordinate_rates),
    )


def _average_over_time(expr: sp.Expr, time: sp.Symbol, model: str) -> sp.Expr:
    """Period average of an expression affine in the harmonics of the excitation.

    Each harmonic sin/cos(a Omega t + b) has zero mean, so where the expression
    is affine in them the average is the expression with every harmonic set to zero.
    """
    if not expr.has(time):
        return expr
    harmonics = sorted(
        (a for a in expr.atoms(sp.sin, sp.cos) if a.has(time)), key=sp.default_sort_key
    )
    marks = {h: sp.Dummy(f"h{i}") for i, h in enumerate(harmonics)}
    marked = expr.xreplace(marks)
    if _degree_in(marked, frozenset(marks.values()), {}) > 1:
        raise ModelDefinitionError(f"model '{model}': cannot average a product of excitation harmonics")
    average = marked.xreplace({mark: 0 for mark in marks.values()})
    if average.has(time):
        raise ModelDefinitionError(f"model '{model}': time enters other than through harmonics of Omega t")
    return average


def _degree_in(expr: sp.Expr, marks: frozenset, memo: dict) -> float:
    """Polynomial degree of an (unexpanded) expression in the marks; inf where they enter otherwise."""
    if expr in memo:
        return memo[expr]
    if expr in marks:
        degree = 1
    elif not (expr.free_symbols & marks):
        degree = 0
    elif isinstance(expr, sp.Add):
        degree = max(_degree_in(a, marks, memo) for a in expr.args)
    elif isinstance(expr, sp.Mul):
        degree = sum(_degree_in(a, marks, memo) for a in expr.args)
    elif isinstance(expr, sp.Pow) and expr.exp.is_Integer and expr.exp >= 0:
        degree = _degree_in(expr.base, marks, memo) * int(expr.exp)
    else:
        degree = float("inf")
    memo[expr] = degree
    return degree
