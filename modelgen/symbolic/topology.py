"""Gear-train topology: gears, shafts, axial bodies, meshes and torques.

Numeric fields are SymPy expressions (usually parameter symbols) so that the
derived equations stay symbolic in every parameter.

Sign conventions (those of the paper): each gear's rotation is positive in the
same sense for every gear (clockwise seen from one side), so in an external mesh
a positive rotation of either gear compresses the teeth; mesh deflections, shaft
twists and axial displacements are positive in the spring-compression direction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import sympy as sp

from ..errors import ModelDefinitionError

Hand = Literal["right", "left"]
StiffnessModel = Literal["sine", "square"]
MeshDamping = Literal["viscous", "contact"]


@dataclass(frozen=True)
class Gear:
    """A rigid gear with one rotational coordinate."""

    name: str
    inertia: sp.Expr
    base_radius: sp.Expr
    teeth: int | None = None


@dataclass(frozen=True)
class Shaft:
    """Torsional coupling of two gears.

    Its spring acts on the twist ``u = radius * (theta_a - theta_b)`` with a
    stiffness in N/m, as the paper states; the torsional stiffness is
    ``stiffness * radius**2``.
    """

    name: str
    gear_a: str
    gear_b: str
    stiffness: sp.Expr
    radius: sp.Expr
    damping_ratio: sp.Expr
    coordinate: str = ""


@dataclass(frozen=True)
class AxialBody:
    """A body moving axially, grounded by a spring; its gears share its coordinate."""

    name: str
    mass: sp.Expr
    stiffness: sp.Expr
    gears: tuple[str, ...]
    damping_ratio: sp.Expr
    coordinate: str = ""


@dataclass(frozen=True)
class Mesh:
    """An external gear mesh with time-varying stiffness and backlash.

    Stiffness ``k(t) = k_m (1 + kappa s(Omega t + phase))`` where ``s`` is a unit
    sine or the N-term Fourier series of a unit square wave.
    ``hand`` is the helix hand of ``gear_a`` (``gear_b`` has the other hand).
    """

    name: str
    gear_a: str
    gear_b: str
    helix_angle_deg: sp.Expr
    hand: Hand
    stiffness: sp.Expr
    kappa: sp.Expr
    stiffness_model: StiffnessModel
    n_fourier: int
    phase: sp.Expr
    half_backlash: sp.Expr
    damping_ratio: sp.Expr
    damping: MeshDamping = "viscous"
    coordinate: str = ""


@dataclass(frozen=True)
class Torque:
    """A constant external torque on one gear, positive in the gear's positive sense."""

    gear: str
    value: sp.Expr
    role: Literal["input", "load", "other"] = "other"


@dataclass(frozen=True)
class Topology:
    """A complete gear-train description."""

    name: str
    gears: tuple[Gear, ...]
    shafts: tuple[Shaft, ...]
    axial_bodies: tuple[AxialBody, ...]
    meshes: tuple[Mesh, ...]
    torques: tuple[Torque, ...]

    def gear(self, name: str) -> Gear:
        for gear in self.gears:
            if gear.name == name:
                return gear
        raise ModelDefinitionError(f"topology '{self.name}': unknown gear '{name}'")

    def coordinate_of(self, element: "Mesh | Shaft | AxialBody") -> str:
        """Name of the relative coordinate an element defines (u_<mesh>, u_<shaft>, z_<body>)."""
        if element.coordinate:
            return element.coordinate
        prefix = "z" if isinstance(element, AxialBody) else "u"
        return f"{prefix}_{element.name}"

    def axial_body_of(self, gear: str) -> AxialBody | None:
        for body in self.axial_bodies:
            if gear in body.gears:
                return body
        return None

    def validate(self, values: dict[sp.Symbol, float]) -> None:
        """Check structure and, with numeric ``values`` for the symbols, physical ranges."""
        _validate_structure(self)
        _validate_values(self, values)


def _validate_structure(top: Topology) -> None:
    where = f"topology '{top.name}'"
    if not top.gears:
        raise ModelDefinitionError(f"{where}: no gears")
    if not top.meshes:
        raise ModelDefinitionError(f"{where}: no meshes")
    names = [g.name for g in top.gears]
    if len(set(names)) != len(names):
        raise ModelDefinitionError(f"{where}: duplicate gear names")
    for kind, elements in (("shaft", top.shafts), ("axial body", top.axial_bodies), ("mesh", top.meshes)):
        element_names = [e.name for e in elements]
        if len(set(element_names)) != len(element_names):
            raise ModelDefinitionError(f"{where}: duplicate {kind} names")
    known = set(names)

    def check_gear(gear: str, owner: str) -> None:
        if gear not in known:
            raise ModelDefinitionError(f"{where}: {owner} names unknown gear '{gear}'")

    for shaft in top.shafts:
        check_gear(shaft.gear_a, f"shaft '{shaft.name}'")
        check_gear(shaft.gear_b, f"shaft '{shaft.name}'")
        if shaft.gear_a == shaft.gear_b:
            raise ModelDefinitionError(f"{where}: shaft '{shaft.name}' couples gear '{shaft.gear_a}' to itself")
    for mesh in top.meshes:
        check_gear(mesh.gear_a, f"mesh '{mesh.name}'")
        check_gear(mesh.gear_b, f"mesh '{mesh.name}'")
        if mesh.gear_a == mesh.gear_b:
            raise ModelDefinitionError(f"{where}: mesh '{mesh.name}' meshes gear '{mesh.gear_a}' with itself")
        if mesh.hand not in ("right", "left"):
            raise ModelDefinitionError(f"{where}: mesh '{mesh.name}': hand must be 'right' or 'left'")
        if mesh.stiffness_model not in ("sine", "square"):
            raise ModelDefinitionError(
                f"{where}: mesh '{mesh.name}': stiffness model must be 'sine' or 'square'"
            )
        if mesh.damping not in ("viscous", "contact"):
            raise ModelDefinitionError(
                f"{where}: mesh '{mesh.name}': damping must be 'viscous' or 'contact'"
            )
        if int(mesh.n_fourier) < 1:
            raise ModelDefinitionError(f"{where}: mesh '{mesh.name}': n_fourier must be >= 1")
    seen_on_body: dict[str, str] = {}
    for body in top.axial_bodies:
        if not body.gears:
            raise ModelDefinitionError(f"{where}: axial body '{body.name}' carries no gears")
        for gear in body.gears:
            check_gear(gear, f"axial body '{body.name}'")
            if gear in seen_on_body:
                raise ModelDefinitionError(
                    f"{where}: gear '{gear}' is on axial bodies '{seen_on_body[gear]}' and '{body.name}'"
                )
            seen_on_body[gear] = body.name
    for torque in top.torques:
        check_gear(torque.gear, "a torque")
    _check_connected(top)


def _check_connected(top: Topology) -> None:
    links: dict[str, set[str]] = {g.name: set() for g in top.gears}
    for a, b in [(s.gear_a, s.gear_b) for s in top.shafts] + [(m.gear_a, m.gear_b) for m in top.meshes]:
        links[a].add(b)
        links[b].add(a)
    start = top.gears[0].name
    reached, frontier = {start}, [start]
    while frontier:
        for other in links[frontier.pop()]:
            if other not in reached:
                reached.add(other)
                frontier.append(other)
    missing = [g.name for g in top.gears if g.name not in reached]
    if missing:
        raise ModelDefinitionError(
            f"topology '{top.name}': the train is not connected: gear(s) {', '.join(missing)} "
            f"are linked to '{start}' by no shaft or mesh"
        )


def _numeric(expr: sp.Expr, values: dict[sp.Symbol, float], what: str) -> float:
    value = sp.sympify(expr).subs(values)
    if not value.is_number:
        raise ModelDefinitionError(f"{what} depends on undeclared symbol(s) {sorted(map(str, value.free_symbols))}")
    return float(value)


def _validate_values(top: Topology, values: dict[sp.Symbol, float]) -> None:
    def require(expr, what: str, strictly: bool = True) -> None:
        number = _numeric(expr, values, what)
        if (strictly and number <= 0) or (not strictly and number < 0):
            relation = "positive" if strictly else "non-negative"
            raise ModelDefinitionError(f"{what} must be {relation}, got {number:g}")

    for gear in top.gears:
        require(gear.inertia, f"inertia of gear '{gear.name}'")
        require(gear.base_radius, f"base radius of gear '{gear.name}'")
    for shaft in top.shafts:
        require(shaft.stiffness, f"stiffness of shaft '{shaft.name}'")
        require(shaft.radius, f"radius of shaft '{shaft.name}'")
        require(shaft.damping_ratio, f"damping ratio of shaft '{shaft.name}'", strictly=False)
    for body in top.axial_bodies:
        require(body.mass, f"mass of axial body '{body.name}'")
        require(body.stiffness, f"axial stiffness of body '{body.name}'")
        require(body.damping_ratio, f"damping ratio of axial body '{body.name}'", strictly=False)
    for mesh in top.meshes:
        require(mesh.stiffness, f"stiffness of mesh '{mesh.name}'")
        require(mesh.half_backlash, f"half backlash of mesh '{mesh.name}'", strictly=False)
        require(mesh.damping_ratio, f"damping ratio of mesh '{mesh.name}'", strictly=False)
        beta = _numeric(mesh.helix_angle_deg, values, f"helix angle of mesh '{mesh.name}'")
        if not 0.0 <= beta < 90.0:
            raise ModelDefinitionError(
                f"helix angle of mesh '{mesh.name}' must be in [0, 90) degrees, got {beta:g}"
            )
        kappa = _numeric(mesh.kappa, values, f"kappa of mesh '{mesh.name}'")
        if not 0.0 <= kappa < 1.0:
            raise ModelDefinitionError(
                f"stiffness variation kappa of mesh '{mesh.name}' must be in [0, 1), got {kappa:g}"
            )
