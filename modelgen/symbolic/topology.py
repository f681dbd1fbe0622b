"""Gear-train topology: gears, carriers, shafts, axial bodies, bearings, supports, meshes, torques.

Numeric fields are SymPy expressions (usually parameter symbols) so that the
derived equations stay symbolic in every parameter.

Sign conventions (those of the paper): each gear's rotation is positive in the
same sense for every gear (counter-clockwise seen from the front), so in an
external mesh a positive rotation of either gear compresses the teeth; mesh
deflections, shaft twists and axial displacements are positive in the
spring-compression direction. Lateral motion, internal meshes and the lines
of action are described in :mod:`modelgen.symbolic.geometry`.

A gear (or carrier) moves laterally (x, y of its centre) exactly when it has a
:class:`Bearing`; without one its centre is fixed to the ground or, for a planet,
to its carrier. A :class:`Support` is a torsional spring to the ground.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Literal

import sympy as sp

from ..process.errors import ModelDefinitionError

Hand = Literal["right", "left"]
StiffnessModel = Literal["sine", "square", "fourier"]
MeshDamping = Literal["viscous", "contact"]


GearKind = Literal["external", "internal", "carrier"]
Flank = Literal["positive", "negative"]


@dataclass(frozen=True)
class Gear:
    """A rigid rotating body: an external gear, an internal (ring) gear or a planet carrier.

    ``base_radius`` is the base-circle radius of a gear; for a carrier it is the
    reference radius of its rotation coordinate (usually the planet-centre
    circle). ``mass`` is needed when the centre moves (a bearing, or a planet).
    A planet names its ``carrier``, its position angle ``angle_deg`` on it and
    its ``orbit_radius`` (centre distance from the carrier axis). A ``fixed``
    body is held against rotation (no rotational coordinate).
    """

    name: str
    inertia: sp.Expr
    base_radius: sp.Expr
    teeth: int | None = None
    kind: GearKind = "external"
    mass: sp.Expr | None = None
    carrier: str | None = None
    angle_deg: sp.Expr | None = None
    orbit_radius: sp.Expr | None = None
    fixed: bool = False

    @property
    def is_planet(self) -> bool:
        """Whether the gear is a planet (carried by a carrier)."""
        return self.carrier is not None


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
class Bearing:
    """An isotropic radial bearing: spring and damper between a body's centre and its mount.

    The mount is the ground (``to`` is None), the body's carrier (a planet
    bearing, at the planet's position on the carrier) or another body with a
    bearing of its own (concentric). A zero stiffness leaves the centre free
    (a floating member) but keeps its lateral coordinates.
    """

    name: str
    body: str
    stiffness: sp.Expr
    damping_ratio: sp.Expr
    to: str | None = None


@dataclass(frozen=True)
class Support:
    """A torsional spring (N m/rad) and damper from a body's rotation to the ground.

    Its relative coordinate is ``u = r theta`` with ``r`` the body's base (or
    carrier reference) radius. A zero stiffness is no spring: the rotation stays
    free and the rank analysis reports it as a rigid-body mode.
    """

    name: str
    body: str
    stiffness: sp.Expr
    damping_ratio: sp.Expr
    coordinate: str = ""


@dataclass(frozen=True)
class Mesh:
    """A gear mesh (external, or internal when one gear is a ring) with time-varying stiffness and backlash.

    Stiffness ``k(t) = k_m (1 + kappa s(harmonic Omega t + phase))`` where ``s``
    is a unit sine, the N-term Fourier series of a unit square wave, or (``fourier``)
    ``sum_n a_n cos(n x) + b_n sin(n x)`` with the pairs ``(a_n, b_n)`` in ``fourier``;
    ``harmonic`` None derives the multiple of the base frequency Omega from the
    tooth counts (1 when they do not fix it). ``hand`` is the helix hand of
    ``gear_a`` (``gear_b`` has the other hand). ``flank`` chooses the line of
    action: "positive" is the flank that a positive rotation of ``gear_a``
    compresses. ``pressure_angle_deg`` and ``direction_deg`` (angle of the line
    from gear a's centre to gear b's) matter only where centres move; None
    derives the direction from a planet's position angle (else 0).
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
    pressure_angle_deg: sp.Expr | None = None
    direction_deg: sp.Expr | None = None
    flank: Flank = "positive"
    harmonic: int | None = None
    fourier: tuple[tuple[sp.Expr, sp.Expr], ...] = ()


@dataclass(frozen=True)
class Harmonic:
    """One harmonic ``amplitude cos(frequency t + phase)`` of an external torque or force.

    Its frequency is an exact multiple of either the speed of the loaded gear's shaft (``order``, an engine's
    or a motor's torque fluctuation: needs the train's tooth counts) or of the mesh frequency Omega
    (``ratio``); exactly one of them is given, as a fraction, so that every excitation of the train shares one
    base frequency (:mod:`modelgen.symbolic.excitation`).
    """

    amplitude: sp.Expr
    phase: sp.Expr = sp.Integer(0)
    order: Fraction | None = None
    ratio: Fraction | None = None


@dataclass(frozen=True)
class Torque:
    """An external torque on one gear, positive in the gear's positive sense: a constant plus ``harmonics``."""

    gear: str
    value: sp.Expr
    role: Literal["input", "load", "other"] = "other"
    harmonics: tuple[Harmonic, ...] = ()


@dataclass(frozen=True)
class Force:
    """An external force, positive along its coordinate: a constant plus ``harmonics``.

    ``direction`` "axial": on an axial body (an ``order`` refers to the speed of its first gear); "x" or "y" on
    a gear (or carrier) with a bearing, "r" or "t" (radial, tangential in the carrier frame) on a planet with
    one: along that translation coordinate (an ``order`` refers to the gear's own speed).
    """

    body: str
    value: sp.Expr
    harmonics: tuple[Harmonic, ...] = ()
    direction: str = "axial"


@dataclass(frozen=True)
class Topology:
    """A complete gear-train description.

    ``mesh_phasing`` derives the stiffness phase of each planet's meshes from
    the tooth counts of the sun and ring and the planet's position angle
    (Parker and Lin 2004); off, every planet's meshes vary in phase.
    """

    name: str
    gears: tuple[Gear, ...]
    shafts: tuple[Shaft, ...]
    axial_bodies: tuple[AxialBody, ...]
    meshes: tuple[Mesh, ...]
    torques: tuple[Torque, ...]
    bearings: tuple[Bearing, ...] = ()
    supports: tuple[Support, ...] = ()
    mesh_phasing: bool = True
    forces: tuple[Force, ...] = ()

    def gear(self, name: str) -> Gear:
        """The gear ``name`` (a one-line error if there is none)."""
        for gear in self.gears:
            if gear.name == name:
                return gear
        raise ModelDefinitionError(f"topology '{self.name}': unknown gear '{name}'")

    def coordinate_of(self, element: "Mesh | Shaft | AxialBody | Support") -> str:
        """Name of the relative coordinate an element defines (u_<mesh>, u_<shaft>, z_<body>, u_<body>)."""
        if element.coordinate:
            return element.coordinate
        if isinstance(element, Support):
            return f"u_{element.body}"
        prefix = "z" if isinstance(element, AxialBody) else "u"
        return f"{prefix}_{element.name}"

    def axial_body_of(self, gear: str) -> AxialBody | None:
        """The axial body holding ``gear``, if any."""
        for body in self.axial_bodies:
            if gear in body.gears:
                return body
        return None

    def bearing_of(self, body: str) -> Bearing | None:
        """The bearing of ``body``, if any."""
        for bearing in self.bearings:
            if bearing.body == body:
                return bearing
        return None

    def planets_of(self, carrier: str) -> tuple[Gear, ...]:
        """The planets of ``carrier``, in order."""
        return tuple(g for g in self.gears if g.carrier == carrier)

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
    for kind, elements in (("shaft", top.shafts), ("axial body", top.axial_bodies), ("mesh", top.meshes),
                           ("bearing", top.bearings), ("support", top.supports)):
        element_names = [e.name for e in elements]
        if len(set(element_names)) != len(element_names):
            raise ModelDefinitionError(f"{where}: duplicate {kind} names")
    known = set(names)

    def check_gear(gear: str, owner: str) -> None:
        if gear not in known:
            raise ModelDefinitionError(f"{where}: {owner} names unknown gear '{gear}'")

    _validate_bodies(top, where)
    for shaft in top.shafts:
        check_gear(shaft.gear_a, f"shaft '{shaft.name}'")
        check_gear(shaft.gear_b, f"shaft '{shaft.name}'")
        if shaft.gear_a == shaft.gear_b:
            raise ModelDefinitionError(f"{where}: shaft '{shaft.name}' couples gear '{shaft.gear_a}' to itself")
        if top.gear(shaft.gear_a).fixed and top.gear(shaft.gear_b).fixed:
            raise ModelDefinitionError(f"{where}: shaft '{shaft.name}' cannot twist: both gears are held")
    for mesh in top.meshes:
        check_gear(mesh.gear_a, f"mesh '{mesh.name}'")
        check_gear(mesh.gear_b, f"mesh '{mesh.name}'")
        if mesh.gear_a == mesh.gear_b:
            raise ModelDefinitionError(f"{where}: mesh '{mesh.name}' meshes gear '{mesh.gear_a}' with itself")
        _validate_mesh_options(top, mesh, where)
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
    _validate_mounts(top, where)
    for torque in top.torques:
        check_gear(torque.gear, "a torque")
    axial = [b.name for b in top.axial_bodies]
    for force in top.forces:
        if force.direction == "axial":
            if force.body not in axial:
                have = f"axial bodies: {', '.join(axial)}" if axial else "the train has no axial bodies"
                raise ModelDefinitionError(f"{where}: an axial force acts on '{force.body}', which is no axial body "
                                           f"({have}); torques act on gears, lateral forces (direction x, y) on "
                                           "gears with a bearing")
            continue
        if force.body not in known:
            raise ModelDefinitionError(f"{where}: a force acts on unknown body '{force.body}'")
        planet = top.gear(force.body).is_planet
        directions = ("r", "t") if planet else ("x", "y")
        if force.direction not in directions:
            raise ModelDefinitionError(f"{where}: the force on '{force.body}' needs direction "
                                       f"{' or '.join(directions)} (or axial on an axial body), "
                                       f"got '{force.direction}'")
        if top.bearing_of(force.body) is None:
            raise ModelDefinitionError(f"{where}: a lateral force acts on '{force.body}', whose centre is fixed "
                                       "(give it a [[bearing]])")
        if top.gear(torque.gear).fixed:
            raise ModelDefinitionError(f"{where}: a torque acts on '{torque.gear}', which is held against rotation")
    _check_connected(top)


def _validate_bodies(top: Topology, where: str) -> None:
    for gear in top.gears:
        if gear.kind not in ("external", "internal", "carrier"):
            raise ModelDefinitionError(
                f"{where}: gear '{gear.name}': kind must be 'external', 'internal' or 'carrier', got '{gear.kind}'"
            )
        if gear.teeth is not None and int(gear.teeth) < 1:
            raise ModelDefinitionError(f"{where}: gear '{gear.name}': teeth must be a positive integer")
        if gear.carrier is None:
            if gear.angle_deg is not None or gear.orbit_radius is not None:
                raise ModelDefinitionError(
                    f"{where}: gear '{gear.name}' has a position on a carrier but no carrier (a planet needs one)"
                )
            continue
        if gear.carrier not in {g.name for g in top.gears}:
            raise ModelDefinitionError(f"{where}: planet '{gear.name}' names unknown carrier '{gear.carrier}'")
        if top.gear(gear.carrier).kind != "carrier":
            raise ModelDefinitionError(f"{where}: planet '{gear.name}': '{gear.carrier}' is not a carrier")
        if gear.kind != "external":
            raise ModelDefinitionError(f"{where}: planet '{gear.name}' must be an external gear")
        if gear.angle_deg is None or gear.orbit_radius is None:
            raise ModelDefinitionError(f"{where}: planet '{gear.name}' needs a position angle and an orbit radius")


def _validate_mesh_options(top: Topology, mesh: Mesh, where: str) -> None:
    if mesh.hand not in ("right", "left"):
        raise ModelDefinitionError(f"{where}: mesh '{mesh.name}': hand must be 'right' or 'left'")
    if mesh.stiffness_model not in ("sine", "square", "fourier"):
        raise ModelDefinitionError(
            f"{where}: mesh '{mesh.name}': stiffness model must be 'sine', 'square' or 'fourier'"
        )
    if mesh.stiffness_model == "fourier" and not mesh.fourier:
        raise ModelDefinitionError(f"{where}: mesh '{mesh.name}': a 'fourier' stiffness needs its coefficients")
    if mesh.damping not in ("viscous", "contact"):
        raise ModelDefinitionError(f"{where}: mesh '{mesh.name}': damping must be 'viscous' or 'contact'")
    if mesh.flank not in ("positive", "negative"):
        raise ModelDefinitionError(f"{where}: mesh '{mesh.name}': flank must be 'positive' or 'negative'")
    if int(mesh.n_fourier) < 1:
        raise ModelDefinitionError(f"{where}: mesh '{mesh.name}': n_fourier must be >= 1")
    if mesh.harmonic is not None and int(mesh.harmonic) < 1:
        raise ModelDefinitionError(f"{where}: mesh '{mesh.name}': harmonic must be a positive integer")
    a, b = top.gear(mesh.gear_a), top.gear(mesh.gear_b)
    for gear in (a, b):
        if gear.kind == "carrier":
            raise ModelDefinitionError(f"{where}: mesh '{mesh.name}': '{gear.name}' is a carrier and has no teeth")
    if a.kind == "internal" and b.kind == "internal":
        raise ModelDefinitionError(f"{where}: mesh '{mesh.name}' pairs two internal gears")
    if a.fixed and b.fixed and not (top.bearing_of(a.name) or top.bearing_of(b.name) or a.is_planet or b.is_planet):
        raise ModelDefinitionError(f"{where}: mesh '{mesh.name}' cannot deflect: both gears are held")
    if a.is_planet and b.is_planet and mesh.direction_deg is None:
        raise ModelDefinitionError(f"{where}: mesh '{mesh.name}' between two planets needs direction_deg")


def _validate_mounts(top: Topology, where: str) -> None:
    known = {g.name for g in top.gears}
    for bearing in top.bearings:
        label = f"{where}: bearing '{bearing.name}'"
        if bearing.body not in known:
            raise ModelDefinitionError(f"{label} names unknown body '{bearing.body}'")
        if bearing.to is not None and bearing.to not in known:
            raise ModelDefinitionError(f"{label} is mounted on unknown body '{bearing.to}'")
        body = top.gear(bearing.body)
        if bearing.to == bearing.body:
            raise ModelDefinitionError(f"{label} mounts '{bearing.body}' on itself")
        if sum(1 for other in top.bearings if other.body == bearing.body) > 1:
            raise ModelDefinitionError(f"{where}: body '{bearing.body}' has more than one bearing")
        if body.is_planet and bearing.to != body.carrier:
            raise ModelDefinitionError(f"{label}: planet '{body.name}' must be mounted on its carrier '{body.carrier}'")
        if bearing.to is not None and top.gear(bearing.to).kind == "carrier" and not body.is_planet:
            raise ModelDefinitionError(
                f"{label}: '{body.name}' is mounted on carrier '{bearing.to}' but is not a planet of it "
                "(give its carrier and position angle)"
            )
        if bearing.to is not None and top.gear(bearing.to).kind != "carrier" and top.bearing_of(bearing.to) is None:
            raise ModelDefinitionError(f"{label}: '{bearing.to}' has no bearing, so it cannot carry one")
    for support in top.supports:
        if support.body not in known:
            raise ModelDefinitionError(f"{where}: support '{support.name}' names unknown body '{support.body}'")
        if top.gear(support.body).fixed:
            raise ModelDefinitionError(f"{where}: support '{support.name}': '{support.body}' is already held")


def _check_connected(top: Topology) -> None:
    links: dict[str, set[str]] = {g.name: set() for g in top.gears}
    pairs = [(s.gear_a, s.gear_b) for s in top.shafts] + [(m.gear_a, m.gear_b) for m in top.meshes]
    pairs += [(g.name, g.carrier) for g in top.gears if g.carrier is not None]
    pairs += [(b.body, b.to) for b in top.bearings if b.to is not None]
    for a, b in pairs:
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


def numeric_value(expr: sp.Expr, values: dict[sp.Symbol, float], what: str) -> float:
    """The value of a field at the given parameter values (undeclared symbols are an error)."""
    value = sp.sympify(expr).subs(values)
    if not value.is_number:
        raise ModelDefinitionError(f"{what} depends on undeclared symbol(s) {sorted(map(str, value.free_symbols))}")
    return float(value)


def _validate_values(top: Topology, values: dict[sp.Symbol, float]) -> None:
    def require(expr, what: str, strictly: bool = True) -> float:
        number = numeric_value(expr, values, what)
        if (strictly and number <= 0) or (not strictly and number < 0):
            relation = "positive" if strictly else "non-negative"
            raise ModelDefinitionError(f"{what} must be {relation}, got {number:g}")
        return number

    radius = {}
    for gear in top.gears:
        require(gear.inertia, f"inertia of gear '{gear.name}'")
        radius[gear.name] = require(gear.base_radius, f"base radius of gear '{gear.name}'")
        moves = gear.is_planet or top.bearing_of(gear.name) is not None
        if moves and gear.mass is None:
            raise ModelDefinitionError(f"gear '{gear.name}' moves laterally and needs a mass")
        if gear.mass is not None:
            require(gear.mass, f"mass of gear '{gear.name}'")
        if gear.is_planet:
            require(gear.orbit_radius, f"orbit radius of planet '{gear.name}'")
    _check_planet_angles(top, values)
    for shaft in top.shafts:
        require(shaft.stiffness, f"stiffness of shaft '{shaft.name}'")
        require(shaft.radius, f"radius of shaft '{shaft.name}'")
        require(shaft.damping_ratio, f"damping ratio of shaft '{shaft.name}'", strictly=False)
    for body in top.axial_bodies:
        require(body.mass, f"mass of axial body '{body.name}'")
        require(body.stiffness, f"axial stiffness of body '{body.name}'")
        require(body.damping_ratio, f"damping ratio of axial body '{body.name}'", strictly=False)
    for bearing in top.bearings:
        require(bearing.stiffness, f"stiffness of bearing '{bearing.name}'", strictly=False)
        require(bearing.damping_ratio, f"damping ratio of bearing '{bearing.name}'", strictly=False)
    for support in top.supports:
        require(support.stiffness, f"stiffness of support '{support.name}'", strictly=False)
        require(support.damping_ratio, f"damping ratio of support '{support.name}'", strictly=False)
    for mesh in top.meshes:
        require(mesh.stiffness, f"stiffness of mesh '{mesh.name}'")
        require(mesh.half_backlash, f"half backlash of mesh '{mesh.name}'", strictly=False)
        require(mesh.damping_ratio, f"damping ratio of mesh '{mesh.name}'", strictly=False)
        beta = numeric_value(mesh.helix_angle_deg, values, f"helix angle of mesh '{mesh.name}'")
        if not 0.0 <= beta < 90.0:
            raise ModelDefinitionError(
                f"helix angle of mesh '{mesh.name}' must be in [0, 90) degrees, got {beta:g}"
            )
        if mesh.pressure_angle_deg is not None:
            alpha = numeric_value(mesh.pressure_angle_deg, values, f"pressure angle of mesh '{mesh.name}'")
            if not 0.0 < alpha < 45.0:
                raise ModelDefinitionError(
                    f"pressure angle of mesh '{mesh.name}' must be in (0, 45) degrees, got {alpha:g}"
                )
        kappa = numeric_value(mesh.kappa, values, f"kappa of mesh '{mesh.name}'")
        if not 0.0 <= kappa < 1.0:
            raise ModelDefinitionError(
                f"stiffness variation kappa of mesh '{mesh.name}' must be in [0, 1), got {kappa:g}"
            )
        a, b = top.gear(mesh.gear_a), top.gear(mesh.gear_b)
        if "internal" in (a.kind, b.kind):
            ring, other = (a, b) if a.kind == "internal" else (b, a)
            if radius[other.name] >= radius[ring.name]:
                raise ModelDefinitionError(
                    f"ring mesh '{mesh.name}': gear '{other.name}' (base radius {radius[other.name]:g} m) "
                    f"does not fit inside ring '{ring.name}' (base radius {radius[ring.name]:g} m)"
                )


def _check_planet_angles(top: Topology, values: dict[sp.Symbol, float]) -> None:
    """Planets of one carrier must sit at distinct position angles."""
    for carrier in (g for g in top.gears if g.kind == "carrier"):
        seen: list[tuple[float, str]] = []
        for planet in top.planets_of(carrier.name):
            angle = numeric_value(planet.angle_deg, values, f"position angle of planet '{planet.name}'") % 360.0
            for other_angle, other in seen:
                gap = abs(angle - other_angle) % 360.0
                if min(gap, 360.0 - gap) < 1e-9:
                    raise ModelDefinitionError(
                        f"planets '{other}' and '{planet.name}' of carrier '{carrier.name}' sit at the same "
                        f"position angle ({angle:g} deg)"
                    )
            seen.append((angle, planet.name))
