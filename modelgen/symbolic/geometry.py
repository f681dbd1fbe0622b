"""Plane kinematics of a gear train: centre displacements and lines of action.

Every rotation theta is positive counter-clockwise for every body, seen from
the front. A body with a bearing has two translations of its centre, along the
fixed x, y axes, or for a planet along the radial and tangential directions of
its position on the carrier (the carrier frame, taken as non-rotating: no
Coriolis or centripetal terms, as in Lin and Parker's model). A planet without
a bearing moves with its mount point on the carrier, ``d_c + r_c theta_c t``.

Line of action of a mesh between gears a and b. Let ``e`` be the unit vector
from a's centre towards the pitch point (from a to b for an external mesh and
for a ring a; from b to a when b is the ring), ``t = z x e`` its
counter-clockwise normal, alpha the transverse pressure angle, ``s = +1`` for
the flank that a positive rotation of a compresses (``flank = "positive"``)
and -1 for the other. The outward normal of a's tooth on that flank is

    n = k_a sin(alpha) e + s cos(alpha) t,        k_a = +1 (external a), -1 (ring a)

so the radial part of the mesh force always pushes the two gears apart. The
mesh deflection (compression) along the normal plane of a helical mesh is

    u = cos(beta) [s (r_a theta_a + eps r_b theta_b) + (d_a - d_b) . n] + s h sin(beta) (z_A - z_B)

with eps = +1 for an external mesh and -1 for an internal one (a ring and its
partner turning the same way slide along the line of action together), d the
centre displacements and h = +1 for a right-hand gear a. With fixed centres and
s = +1 this is the paper's ``u = cos(beta)(r_a theta_a + r_b theta_b) + h
sin(beta)(z_A - z_B)``. For a sun a and a planet b, and for a ring a and a
planet b, both with s = +1, it is Lin and Parker's (1999) delta_sn and delta_rn.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .topology import Gear, Mesh, Topology

Vector = tuple[tuple[sp.Expr, sp.Expr], ...]
"""A plane vector as a sum of terms (coefficient, angle): coefficient times the unit vector at angle."""

HALF_TURN = sp.pi
QUARTER_TURN = sp.pi / 2


def dot(v: Vector, w: Vector) -> sp.Expr:
    """Scalar product; cos of an angle difference simplifies exactly where the angles cancel."""
    return sp.Add(*[c * d * sp.cos(a - b) for c, a in v for d, b in w])


def scaled(v: Vector, factor: sp.Expr) -> Vector:
    """A symbolic vector (pairs of coefficient and direction angle) times a factor."""
    return tuple((c * factor, a) for c, a in v)


def minus(v: Vector, w: Vector) -> Vector:
    """The difference of two symbolic vectors."""
    return v + scaled(w, -1)


def degrees(value: sp.Expr) -> sp.Expr:
    """An angle in degrees as radians."""
    return sp.pi * value / 180


@dataclass(frozen=True)
class Kinematics:
    """Centre displacements of every body, from the topology and the physical coordinates.

    ``rotation`` maps a body to its angle symbol (absent if held), ``lateral``
    to its two translation symbols, ``basis`` to the angle of the first of them.
    ``definitions`` names the planets' position angles that are not multiples
    of 90 degrees (``psi_<planet>``), so cos and sin of them stay single symbols.
    """

    topology: Topology
    rotation: dict[str, sp.Symbol]
    lateral: dict[str, tuple[sp.Symbol, sp.Symbol]]
    basis: dict[str, sp.Expr]
    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...]

    def position_angle(self, gear: Gear) -> sp.Expr:
        """Angle of the gear's first lateral coordinate, or for a planet without them its position angle."""
        return self.basis[gear.name] if gear.name in self.lateral else planet_angle(gear)[0]

    def centre(self, name: str) -> Vector:
        """Displacement of a body's centre."""
        gear = self.topology.gear(name)
        if name in self.lateral:
            x, y = self.lateral[name]
            angle = self.basis[name]
            return ((x, angle), (y, angle + QUARTER_TURN))
        if gear.is_planet:
            return self.mount(gear)
        return ()

    def mount(self, planet: Gear) -> Vector:
        """Displacement of the point of the carrier where a planet's centre sits."""
        carrier = self.topology.gear(planet.carrier)
        angle = self.position_angle(planet)
        motion = self.centre(carrier.name)
        if carrier.name in self.rotation:
            motion += ((planet.orbit_radius * self.rotation[carrier.name], angle + QUARTER_TURN),)
        return motion

    def centre_line(self, mesh: Mesh) -> sp.Expr:
        """Angle of the line from gear a's centre to gear b's."""
        if mesh.direction_deg is not None:
            return degrees(mesh.direction_deg)
        a, b = self.topology.gear(mesh.gear_a), self.topology.gear(mesh.gear_b)
        if b.is_planet:
            return self.position_angle(b)
        if a.is_planet:
            return self.position_angle(a) + HALF_TURN
        return sp.Integer(0)

    def line_of_action(self, mesh: Mesh) -> Vector:
        """Unit normal n of the flank of gear a that the mesh deflection measures."""
        a, b = self.topology.gear(mesh.gear_a), self.topology.gear(mesh.gear_b)
        towards_pitch = self.centre_line(mesh) + (HALF_TURN if b.kind == "internal" else 0)
        alpha = degrees(mesh.pressure_angle_deg)
        radial = -1 if a.kind == "internal" else 1
        s = flank_sign(mesh)
        return ((radial * sp.sin(alpha), towards_pitch), (s * sp.cos(alpha), towards_pitch + QUARTER_TURN))

    def moves_laterally(self, mesh: Mesh) -> bool:
        """Whether either gear centre of ``mesh`` moves."""
        return bool(self.centre(mesh.gear_a) or self.centre(mesh.gear_b))


def flank_sign(mesh: Mesh) -> int:
    """+1 for the flank that a positive rotation of gear a compresses, -1 for the other."""
    return 1 if mesh.flank == "positive" else -1


def planet_angle(gear: Gear) -> tuple[sp.Expr, tuple[tuple[sp.Symbol, sp.Expr], ...]]:
    """A planet's position angle in radians, and its definition when it is named.

    Multiples of 90 degrees stay exact numbers; any other angle becomes the
    symbol ``psi_<planet>``, defined as its value, so the reduction sees
    cos(psi) and sin(psi) as two plain quantities (no nested radicals).
    """
    value = degrees(gear.angle_deg)
    if value.is_number and (2 * value / sp.pi).is_integer:
        return value, ()
    symbol = sp.Symbol(f"psi_{gear.name}", real=True)
    return symbol, ((symbol, value),)


def mesh_deflection(kin: Kinematics, mesh: Mesh, axial: dict[str, sp.Expr]) -> sp.Expr:
    """The deflection u of a mesh along its line of action (module docstring)."""
    top = kin.topology
    ga, gb = top.gear(mesh.gear_a), top.gear(mesh.gear_b)
    beta = sp.pi * mesh.helix_angle_deg / 180
    hand = 1 if mesh.hand == "right" else -1
    s = flank_sign(mesh)
    eps = -1 if "internal" in (ga.kind, gb.kind) else 1
    body_a, body_b = top.axial_body_of(ga.name), top.axial_body_of(gb.name)
    z_a = axial[body_a.name] if body_a else 0
    z_b = axial[body_b.name] if body_b else 0
    theta_a = kin.rotation.get(ga.name, 0)
    theta_b = kin.rotation.get(gb.name, 0)
    transverse = s * (ga.base_radius * theta_a + eps * gb.base_radius * theta_b)
    if kin.moves_laterally(mesh):
        transverse += dot(minus(kin.centre(ga.name), kin.centre(gb.name)), kin.line_of_action(mesh))
    return sp.cos(beta) * transverse + s * hand * sp.sin(beta) * (z_a - z_b)
