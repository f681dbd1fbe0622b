"""Lagrangian description of a mechanical model and Lagrange's equations.

Any model, a gear train or a user's own, reaches the pipeline as a
:class:`LagrangianSpec`: kinetic energy T, potential energy V, Rayleigh
dissipation D and generalized forces Q in plain SymPy symbols.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import sympy as sp

from ..process.errors import ModelDefinitionError
from .functions import NONSMOOTH_FUNCTIONS


@dataclass(frozen=True)
class NamedExpr:
    """A named quantity of the model (a relative coordinate, a mesh force...)."""

    name: str
    expr: sp.Expr
    kind: str
    unit: str = ""
    description: str = ""
    latex: str = ""


@dataclass(frozen=True)
class BodyCoordinates:
    """The physical coordinates of one rigid body of a gear train (for reading mode shapes).

    ``role`` is "planet", "carrier" or "gear"; ``rotation`` names the angle
    coordinate (None if the body is held), ``radius`` turns it into the
    displacement r*theta; ``translations`` name the centre's two coordinates
    (none if the centre is fixed or moves with a carrier).
    """

    name: str
    role: str
    rotation: str | None
    radius: sp.Expr
    translations: tuple[str, ...] = ()


@dataclass(frozen=True)
class Scaling:
    """Time and length scales of the dimensionless form.

    Dimensionless time is ``tau = time_scale * t`` and every coordinate is
    divided by ``length_scale``.
    """

    time_scale: sp.Expr = sp.Integer(1)
    length_scale: sp.Expr = sp.Integer(1)
    time_note: str = "the model is already dimensionless"
    length_note: str = "the model is already dimensionless"

    @property
    def is_identity(self) -> bool:
        """Whether time and length are unscaled."""
        return self.time_scale == 1 and self.length_scale == 1


@dataclass(frozen=True)
class LagrangianSpec:
    """Everything needed to derive a model's equations of motion.

    ``parameters`` lists the numeric parameter symbols in canonical order and
    ``parameter_values`` their values by symbol name. ``omega`` is the excitation
    frequency symbol (rad per unit of ``time``). ``relative_coordinates`` are
    named linear combinations of the coordinates (empty: the coordinates are
    already independent).
    """

    name: str
    time: sp.Symbol
    omega: sp.Symbol
    coordinates: tuple[sp.Symbol, ...]
    velocities: tuple[sp.Symbol, ...]
    kinetic: sp.Expr
    potential: sp.Expr
    dissipation: sp.Expr
    forces: tuple[sp.Expr, ...]
    parameters: tuple[sp.Symbol, ...]
    parameter_values: dict[str, float]
    coordinate_units: tuple[str, ...] = ()
    coordinate_latex: tuple[str, ...] = ()
    relative_coordinates: tuple[NamedExpr, ...] = ()
    outputs: tuple[NamedExpr, ...] = ()
    scaling: Scaling = field(default_factory=Scaling)
    definitions: tuple[tuple[sp.Expr, sp.Expr], ...] = ()
    relative_energies: tuple[sp.Expr, sp.Expr] | None = None
    notes: tuple[str, ...] = ()
    bodies: tuple[BodyCoordinates, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.coordinates)
        if n == 0:
            raise ModelDefinitionError(f"model '{self.name}': no coordinates")
        if len(self.velocities) != n or len(self.forces) != n:
            raise ModelDefinitionError(
                f"model '{self.name}': need one velocity and one generalized force per coordinate"
            )
        allowed = set(self.coordinates) | set(self.velocities) | set(self.parameters)
        allowed |= {self.time, self.omega}
        allowed |= {key for key, _ in self.definitions if isinstance(key, sp.Symbol)}
        pieces = [self.kinetic, self.potential, self.dissipation, *self.forces]
        pieces += [item.expr for item in self.relative_coordinates + self.outputs]
        pieces += [value for _, value in self.definitions]
        for piece in pieces:
            unknown = sp.sympify(piece).free_symbols - allowed
            if unknown:
                names = ", ".join(sorted(str(s) for s in unknown))
                raise ModelDefinitionError(f"model '{self.name}': undeclared symbol(s) {names}")
        for symbol in self.parameters:
            if symbol.name not in self.parameter_values:
                raise ModelDefinitionError(f"model '{self.name}': parameter '{symbol}' has no value")


@dataclass(frozen=True)
class SymbolicModel:
    """Equations of motion ``M(q) q'' = F(t, q, q', p)`` in physical coordinates."""

    spec: LagrangianSpec
    accelerations: tuple[sp.Symbol, ...]
    mass_matrix: sp.Matrix
    forces: sp.Matrix

    @property
    def name(self) -> str:
        """The model's name (of its specification)."""
        return self.spec.name

    def equations(self) -> list[sp.Eq]:
        """Governing equations with the state-free forcing on the right-hand side."""
        spec = self.spec
        state = set(spec.coordinates) | set(spec.velocities)
        result = []
        lhs_inertia = self.mass_matrix * sp.Matrix(self.accelerations)
        for i in range(len(spec.coordinates)):
            external, internal = sp.Integer(0), sp.Integer(0)
            for term in sp.Add.make_args(sp.expand(self.forces[i], deep=False)):
                if term.free_symbols & state:
                    internal += term
                else:
                    external += term
            result.append(sp.Eq(lhs_inertia[i] - internal, external))
        return result

    def compact_equations(self) -> list[sp.Eq] | None:
        """Equations with each spring's force written on its relative coordinate.

        Row i reads M q''_i + sum_k (ds_k/dq_i)(dV/ds_k + dD/ds'_k) = Q_i, the
        form of the paper's equations; ``None`` when the model gives V and D
        only in physical coordinates.
        """
        spec = self.spec
        if spec.relative_energies is None:
            return None
        potential, dissipation = spec.relative_energies
        inertia = self.mass_matrix * sp.Matrix(self.accelerations)
        rows = []
        for i, q in enumerate(spec.coordinates):
            lhs = inertia[i]
            for item in spec.relative_coordinates:
                gain = sp.diff(item.expr, q)
                if gain == 0:
                    continue
                s, s_dot = sp.Symbol(item.name, real=True), sp.Symbol(f"{item.name}_dot", real=True)
                force = sp.diff(potential, s) + sp.diff(dissipation, s_dot)
                if force != 0:
                    lhs += gain * force
            rows.append(sp.Eq(lhs, spec.forces[i]))
        return rows

    def expand_definitions(self, tidy: bool = True) -> "SymbolicModel":
        """The same model with every named coefficient (c_u1, k_u1(t)...) written out.

        ``tidy`` collects the forces by the clearance laws for reading (slow for large trains).
        """
        if not self.spec.definitions:
            return self
        mapping = dict(self.spec.definitions)

        def expand(expr):
            return sp.sympify(expr).xreplace(mapping)

        spec = replace(
            self.spec,
            definitions=(),
            potential=expand(self.spec.potential),
            dissipation=expand(self.spec.dissipation),
            forces=tuple(expand(f) for f in self.spec.forces),
            outputs=tuple(replace(o, expr=expand(o.expr)) for o in self.spec.outputs),
            relative_coordinates=tuple(replace(c, expr=expand(c.expr)) for c in self.spec.relative_coordinates),
        )
        return SymbolicModel(
            spec=spec,
            accelerations=self.accelerations,
            mass_matrix=self.mass_matrix.applyfunc(expand),
            forces=self.forces.applyfunc(lambda e: _tidy(expand(e)) if tidy else expand(e)),
        )


def derive_lagrange(spec: LagrangianSpec) -> SymbolicModel:
    """Lagrange's equations d/dt(dT/dq') - dT/dq + dV/dq + dD/dq' = Q."""
    q, qd, t = spec.coordinates, spec.velocities, spec.time
    qdd = tuple(sp.Symbol(f"{s.name}_ddot", real=True) for s in q)
    n = len(q)
    momentum = [sp.diff(spec.kinetic, v) for v in qd]
    mass = sp.Matrix(n, n, lambda i, j: sp.diff(momentum[i], qd[j]))
    for entry in mass:
        if entry.free_symbols & set(qd):
            raise ModelDefinitionError(
                f"model '{spec.name}': kinetic energy must be quadratic in the velocities"
            )
    forces = []
    for i in range(n):
        dp_dt_rest = sum(sp.diff(momentum[i], q[j]) * qd[j] for j in range(n)) + sp.diff(momentum[i], t)
        generalized = (
            spec.forces[i]
            + sp.diff(spec.kinetic, q[i])
            - sp.diff(spec.potential, q[i])
            - sp.diff(spec.dissipation, qd[i])
            - dp_dt_rest
        )
        forces.append(_tidy(generalized))
    for value in forces:
        _reject_derivatives(value, spec.name)
    return SymbolicModel(spec=spec, accelerations=qdd, mass_matrix=mass, forces=sp.Matrix(forces))


def _tidy(expr: sp.Expr) -> sp.Expr:
    """Collect terms by the non-smooth laws so printed equations read like the paper's."""
    expr = sp.expand(expr)
    laws = sorted(expr.atoms(*NONSMOOTH_FUNCTIONS), key=sp.default_sort_key)
    return sp.collect(expr, laws) if laws else expr


def _reject_derivatives(expr: sp.Expr, model: str) -> None:
    if expr.has(sp.Derivative, sp.DiracDelta):
        raise ModelDefinitionError(
            f"model '{model}': the equations contain an unevaluated derivative; "
            "use modelgen's Backlash/BacklashEnergy/Contact laws for non-smooth terms"
        )
