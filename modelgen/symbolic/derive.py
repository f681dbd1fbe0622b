"""From a gear-train topology to its Lagrangian, and on to equations of motion.

Mesh deflection along the line of action (normal plane) of a mesh between gears
a and b with helix angle beta, hand h = +1 (right) or -1 (left) of gear a, with
fixed centres:

    u = cos(beta) (r_a theta_a + r_b theta_b) + h sin(beta) (z_A - z_B)

where z_A, z_B are the axial coordinates of the bodies carrying a and b (zero
for a gear on no axial body). Moving centres, internal meshes and the choice of
flank add to it as :mod:`modelgen.symbolic.geometry` derives. It is formed here
from the topology, never typed.
"""

from __future__ import annotations

import sympy as sp

from ..process.errors import ModelDefinitionError
from .functions import BacklashEnergy, Backlash, Contact
from .geometry import Kinematics, Vector, dot, mesh_deflection, minus, planet_angle
from .lagrangian import BodyCoordinates, LagrangianSpec, NamedExpr, Scaling, SymbolicModel, derive_lagrange
from .excitation import base_frequency, check_periodic, load_frequencies
from .meshing import mesh_harmonics, planet_phase_offsets
from .topology import Gear, Mesh, Topology, numeric_value

TIME = sp.Symbol("t", real=True)
OMEGA = sp.Symbol("Omega", positive=True)

DAMPING_NOTE = (
    "damping: every spring k has a viscous damper c = 2*zeta*sqrt(k*m_eff); "
    "mesh m_eff = J_a*J_b/(J_a*r_b**2 + J_b*r_a**2), shaft twist u = r*(theta_1 - theta_2): "
    "m_eff = J_1*J_2/((J_1 + J_2)*r**2), axial spring: the body's mass"
)
LATERAL_DAMPING_NOTE = (
    "damping of bearings: m_eff = the mass of the body on the bearing (the reduced mass m_1*m_2/(m_1 + m_2) "
    "between two moving bodies); torsional support u = r*theta: m_eff = J/r**2, i.e. c_theta = 2*zeta*sqrt(k_theta*J)"
)
CARRIER_FRAME_NOTE = (
    "planet translations are radial (zeta) and tangential (eta) in the carrier frame, taken as non-rotating: "
    "no Coriolis or centripetal terms (Lin and Parker's model)"
)


def gear_coordinate(name: str) -> tuple[sp.Symbol, sp.Symbol, str]:
    """The rotation of a gear: its angle and rate symbols and the angle's LaTeX."""
    return (
        sp.Symbol(f"theta_{name}", real=True),
        sp.Symbol(f"theta_{name}_dot", real=True),
        rf"\theta_{{{name}}}",
    )


def axial_coordinate(name: str) -> tuple[sp.Symbol, sp.Symbol, str]:
    """The axial displacement of a body: its displacement and rate symbols and LaTeX."""
    return sp.Symbol(f"z_{name}", real=True), sp.Symbol(f"z_{name}_dot", real=True), rf"z_{{{name}}}"


def stiffness_wave(mesh: Mesh, phase_argument: sp.Expr) -> sp.Expr:
    """Zero-mean stiffness variation s(x): unit sine, square-wave series, or a given Fourier series."""
    if mesh.stiffness_model == "sine":
        return sp.sin(phase_argument)
    if mesh.stiffness_model == "fourier":
        return sp.Add(*(a * sp.cos(n * phase_argument) + b * sp.sin(n * phase_argument)
                        for n, (a, b) in enumerate(mesh.fourier, start=1)))
    terms = [sp.sin((2 * n - 1) * phase_argument) / (2 * n - 1) for n in range(1, int(mesh.n_fourier) + 1)]
    return 4 / sp.pi * sp.Add(*terms)


def mesh_stiffness(mesh: Mesh, harmonic: int = 1, extra_phase: sp.Expr = sp.Integer(0)) -> sp.Expr:
    """k(t) = k_m (1 + kappa s(harmonic Omega t + phase + extra_phase))."""
    argument = harmonic * OMEGA * TIME + mesh.phase + extra_phase
    return mesh.stiffness * (1 + mesh.kappa * stiffness_wave(mesh, argument))


def lateral_coordinate(body: str, axis: str) -> tuple[sp.Symbol, sp.Symbol, str]:
    """One translation of a body (``x``, ``y``, or a planet's ``zeta``, ``eta``): its symbols and LaTeX."""
    tex = {"zeta": r"\zeta", "eta": r"\eta"}.get(axis, axis)
    return sp.Symbol(f"{axis}_{body}", real=True), sp.Symbol(f"{axis}_{body}_dot", real=True), rf"{tex}_{{{body}}}"


def topology_to_lagrangian(
    top: Topology,
    parameters: tuple[sp.Symbol, ...],
    parameter_values: dict[str, float],
    notes: tuple[str, ...] = (),
) -> LagrangianSpec:
    """Kinetic and potential energy, dissipation and torques of a gear train."""
    numeric = {s: parameter_values[s.name] for s in parameters}
    top.validate(numeric)
    angle, rate = {}, {}
    coords, vels, units, latex = [], [], [], []
    for gear in top.gears:
        if gear.fixed:
            continue
        q, v, tex = gear_coordinate(gear.name)
        angle[gear.name], rate[gear.name] = q, v
        coords.append(q), vels.append(v), units.append("rad"), latex.append(tex)
    axial, axial_rate = {}, {}
    for body in top.axial_bodies:
        q, v, tex = axial_coordinate(body.name)
        axial[body.name], axial_rate[body.name] = q, v
        coords.append(q), vels.append(v), units.append("m"), latex.append(tex)
    kin = _kinematics(top, angle)
    for gear in top.gears:
        for q in kin.lateral.get(gear.name, ()):
            v = sp.Symbol(f"{q.name}_dot", real=True)
            axis, _, body = q.name.partition("_")
            coords.append(q), vels.append(v), units.append("m"), latex.append(lateral_coordinate(body, axis)[2])

    kinetic = sum(g.inertia * rate[g.name] ** 2 for g in top.gears if not g.fixed) / 2
    kinetic += sum(b.mass * axial_rate[b.name] ** 2 for b in top.axial_bodies) / 2
    rate_of = dict(zip(coords, vels))

    def velocity(expr: sp.Expr) -> sp.Expr:
        return sum(sp.diff(expr, q) * rate_of[q] for q in coords)

    def vector_rate(vector: Vector) -> Vector:
        return tuple((velocity(c), a) for c, a in vector)

    for gear in top.gears:
        centre = kin.centre(gear.name)
        if centre:
            kinetic += gear.mass * sp.expand(dot(vector_rate(centre), vector_rate(centre))) / 2
    potential, dissipation = sp.Integer(0), sp.Integer(0)
    relative: list[NamedExpr] = []
    outputs: list[NamedExpr] = []
    potential_rel, dissipation_rel = sp.Integer(0), sp.Integer(0)
    extra_notes: list[str] = []

    def relative_symbols(name: str) -> tuple[sp.Symbol, sp.Symbol]:
        return sp.Symbol(name, real=True), sp.Symbol(f"{name}_dot", real=True)
    definitions: list[tuple[sp.Expr, sp.Expr]] = list(kin.definitions)

    def named_damping(coord: str, value: sp.Expr) -> sp.Symbol:
        symbol = sp.Symbol(f"c_{coord}", positive=True)
        definitions.append((symbol, value))
        return symbol

    def viscous(coord: str, ratio: sp.Expr, stiffness: sp.Expr, mass: sp.Expr) -> sp.Symbol:
        """The damper c = 2 zeta sqrt(k m_eff) beside a spring (the damping convention)."""
        return named_damping(coord, 2 * ratio * sp.sqrt(stiffness * mass))

    harmonics, harmonic_note = mesh_harmonics(top)
    harmonics, load_multiples, load_note = base_frequency(harmonics, load_frequencies(top), top)
    harmonic_note = load_note or harmonic_note
    phasing = planet_phase_offsets(top, numeric)
    for mesh in top.meshes:
        ga, gb = top.gear(mesh.gear_a), top.gear(mesh.gear_b)
        if kin.moves_laterally(mesh) and mesh.pressure_angle_deg is None:
            raise ModelDefinitionError(
                f"mesh '{mesh.name}' couples lateral motion and needs a pressure angle (pressure_angle_deg)"
            )
        u = mesh_deflection(kin, mesh, axial)
        u_dot = velocity(u)
        name = top.coordinate_of(mesh)
        k_t = sp.Function(f"k_{name}")(TIME)
        definitions.append((k_t, mesh_stiffness(mesh, harmonics[mesh.name], phasing[mesh.name])))
        c = viscous(name, mesh.damping_ratio, mesh.stiffness, _mesh_mass(ga, gb, kin))
        potential += k_t * BacklashEnergy(u, mesh.half_backlash)
        contact = Contact(u, mesh.half_backlash) if mesh.damping == "contact" else 1
        dissipation += contact * c * u_dot**2 / 2
        s, s_dot = relative_symbols(name)
        potential_rel += k_t * BacklashEnergy(s, mesh.half_backlash)
        dissipation_rel += (contact.xreplace({u: s}) if contact != 1 else 1) * c * s_dot**2 / 2
        relative.append(NamedExpr(name, u, "mesh", "m", f"deflection of mesh '{mesh.name}' ({ga.name}-{gb.name})"))
        elastic = k_t * Backlash(u, mesh.half_backlash)
        outputs += [
            NamedExpr(f"w_{name}", mesh.half_backlash, "mesh_half_backlash", "m", f"half backlash of mesh '{mesh.name}'"),
            NamedExpr(f"k_{name}", k_t, "mesh_stiffness", "N/m", f"stiffness of mesh '{mesh.name}'"),
            NamedExpr(f"Fe_{name}", elastic, "mesh_elastic_force", "N", f"elastic force k(t) f(u) of mesh '{mesh.name}'"),
            NamedExpr(f"F_{name}", elastic + contact * c * u_dot, "mesh_force", "N", f"total (elastic + damping) force of mesh '{mesh.name}'"),
        ]
    for shaft in top.shafts:
        ga, gb = top.gear(shaft.gear_a), top.gear(shaft.gear_b)
        u = shaft.radius * (angle.get(ga.name, 0) - angle.get(gb.name, 0))
        m_eff = _twist_mass(ga, gb) / shaft.radius**2
        c = viscous(top.coordinate_of(shaft), shaft.damping_ratio, shaft.stiffness, m_eff)
        potential += shaft.stiffness * u**2 / 2
        dissipation += c * velocity(u) ** 2 / 2
        s, s_dot = relative_symbols(top.coordinate_of(shaft))
        potential_rel += shaft.stiffness * s**2 / 2
        dissipation_rel += c * s_dot**2 / 2
        relative.append(
            NamedExpr(top.coordinate_of(shaft), u, "shaft", "m", f"twist of shaft '{shaft.name}' ({ga.name}-{gb.name})")
        )
        outputs.append(
            NamedExpr(f"F_{top.coordinate_of(shaft)}", shaft.stiffness * u + c * velocity(u), "shaft_force", "N",
                      f"spring + damper force of shaft '{shaft.name}'")
        )
    for body in top.axial_bodies:
        z = axial[body.name]
        c = viscous(top.coordinate_of(body), body.damping_ratio, body.stiffness, body.mass)
        potential += body.stiffness * z**2 / 2
        dissipation += c * axial_rate[body.name] ** 2 / 2
        s, s_dot = relative_symbols(top.coordinate_of(body))
        potential_rel += body.stiffness * s**2 / 2
        dissipation_rel += c * s_dot**2 / 2
        relative.append(NamedExpr(top.coordinate_of(body), z, "axial", "m", f"axial displacement of body '{body.name}'"))
        outputs.append(
            NamedExpr(f"F_{top.coordinate_of(body)}", body.stiffness * z + c * axial_rate[body.name], "axial_force", "N",
                      f"spring + damper force on axial body '{body.name}'")
        )
    for bearing in top.bearings:
        if numeric_value(bearing.stiffness, numeric, f"stiffness of bearing '{bearing.name}'") == 0:
            extra_notes.append(f"bearing '{bearing.name}' has zero stiffness: '{bearing.body}' floats on its meshes")
            continue
        body = top.gear(bearing.body)
        mount = kin.mount(body) if body.is_planet else kin.centre(bearing.to) if bearing.to else ()
        deflection = minus(kin.centre(body.name), mount)
        m_eff = _bearing_mass(top, body, bearing.to)
        c = viscous(f"b_{body.name}", bearing.damping_ratio, bearing.stiffness, m_eff)
        basis = kin.basis[body.name]
        mounted = f"on '{bearing.to}'" if bearing.to else "to ground"
        for axis, direction in zip(_axes(body), (basis, basis + sp.pi / 2)):
            coordinate = f"b_{body.name}_{axis}"
            b = sp.expand(dot(deflection, ((sp.Integer(1), direction),)))
            potential += bearing.stiffness * b**2 / 2
            dissipation += c * velocity(b) ** 2 / 2
            s, s_dot = relative_symbols(coordinate)
            potential_rel += bearing.stiffness * s**2 / 2
            dissipation_rel += c * s_dot**2 / 2
            relative.append(NamedExpr(coordinate, b, "bearing", "m",
                                      f"{axis} deflection of bearing '{bearing.name}' ({body.name} {mounted})"))
            outputs.append(NamedExpr(f"F_{coordinate}", bearing.stiffness * b + c * velocity(b), "bearing_force", "N",
                                     f"{axis} spring + damper force of bearing '{bearing.name}'"))
    for support in top.supports:
        if numeric_value(support.stiffness, numeric, f"stiffness of support '{support.name}'") == 0:
            extra_notes.append(f"support '{support.name}' has zero stiffness: '{support.body}' turns freely")
            continue
        body = top.gear(support.body)
        name = top.coordinate_of(support)
        u = body.base_radius * angle[body.name]
        k_u = support.stiffness / body.base_radius**2
        c_theta = 2 * support.damping_ratio * sp.sqrt(support.stiffness * body.inertia)
        c = named_damping(name, c_theta / body.base_radius**2)
        potential += k_u * u**2 / 2
        dissipation += c * velocity(u) ** 2 / 2
        s, s_dot = relative_symbols(name)
        potential_rel += k_u * s**2 / 2
        dissipation_rel += c * s_dot**2 / 2
        relative.append(NamedExpr(name, u, "support", "m",
                                  f"rotation r*theta of '{body.name}' on its torsional support '{support.name}'"))
        outputs.append(NamedExpr(f"T_{name}", body.base_radius * (k_u * u + c * velocity(u)), "support_torque", "N m",
                                 f"spring + damper torque of support '{support.name}'"))

    forces = [sp.Integer(0)] * len(coords)
    def fluctuation(kind: str, position: int, harmonics) -> sp.Expr:
        return sp.Add(*[h.amplitude * sp.cos(load_multiples[(kind, position, k)] * OMEGA * TIME + h.phase)
                        for k, h in enumerate(harmonics)])

    for position, torque in enumerate(top.torques):
        index = coords.index(angle[torque.gear])
        forces[index] += torque.value + fluctuation("torque", position, torque.harmonics)
    for position, force in enumerate(top.forces):
        if force.direction == "axial":
            index = coords.index(axial[force.body])
        else:
            index = coords.index(kin.lateral[force.body][0 if force.direction in ("x", "r") else 1])
        forces[index] += force.value + fluctuation("force", position, force.harmonics)

    first = top.meshes[0]
    first_gear = top.gear(first.gear_a)
    scaling = Scaling(
        time_scale=sp.sqrt(first.stiffness / (2 * first_gear.inertia / first_gear.base_radius**2)),
        # The paper scales by the half backlash; a gap-free first mesh falls back to 1 micrometre.
        length_scale=sp.Piecewise((first.half_backlash, first.half_backlash > 0), (sp.Float(1e-6), True)),
        time_note=(
            f"omega_h = sqrt(k_m/(2*m_{first_gear.name})) with k_m the mean stiffness of mesh "
            f"'{first.name}' and m_{first_gear.name} = J_{first_gear.name}/r_{first_gear.name}**2 "
            "(the paper's omega_h = sqrt(k_a1/2m_a1), m_a1 read as gear a1's mass on its base circle)"
        ),
        length_note=f"half backlash of mesh '{first.name}' (1 micrometre if that is zero)",
    )
    expanded = [sp.sympify(e).xreplace(dict(definitions)) for e in (kinetic, potential, dissipation, *forces)]
    used = set().union(*(e.free_symbols for e in expanded))
    used |= scaling.time_scale.free_symbols | scaling.length_scale.free_symbols
    active = tuple(s for s in parameters if s in used)
    if top.bearings or top.supports:
        extra_notes.insert(0, LATERAL_DAMPING_NOTE)
    if any(g.is_planet for g in top.gears):
        extra_notes.insert(0, CARRIER_FRAME_NOTE)
    if harmonic_note:
        extra_notes.append(harmonic_note)
    return LagrangianSpec(
        name=top.name,
        time=TIME,
        omega=OMEGA,
        coordinates=tuple(coords),
        velocities=tuple(vels),
        kinetic=kinetic,
        potential=potential,
        dissipation=dissipation,
        forces=tuple(forces),
        parameters=active,
        parameter_values={s.name: parameter_values[s.name] for s in active},
        coordinate_units=tuple(units),
        coordinate_latex=tuple(latex),
        relative_coordinates=tuple(relative),
        outputs=tuple(outputs),
        scaling=scaling,
        definitions=tuple(definitions),
        relative_energies=(potential_rel, dissipation_rel),
        notes=(DAMPING_NOTE, *extra_notes, *notes),
        bodies=_bodies(top, kin),
    )


def _kinematics(top: Topology, angle: dict[str, sp.Symbol]) -> Kinematics:
    """Lateral coordinates (bodies with a bearing) and named planet angles."""
    lateral, basis, definitions = {}, {}, []
    for gear in top.gears:
        if gear.is_planet:
            psi, named = planet_angle(gear)
            definitions += named
        if top.bearing_of(gear.name) is None:
            continue
        axes = _axes(gear)
        lateral[gear.name] = tuple(lateral_coordinate(gear.name, "zeta" if a == "r" else "eta" if a == "t" else a)[0]
                                   for a in axes)
        basis[gear.name] = psi if gear.is_planet else sp.Integer(0)
    return Kinematics(top, dict(angle), lateral, basis, tuple(definitions))


def _axes(gear: Gear) -> tuple[str, str]:
    """Bearing directions: radial, tangential for a planet; x, y otherwise."""
    return ("r", "t") if gear.is_planet else ("x", "y")


def _mesh_mass(ga: Gear, gb: Gear, kin: Kinematics) -> sp.Expr:
    """Equivalent mass of a mesh for its damper (the torsional one; the DAMPING_NOTE)."""
    if not ga.fixed and not gb.fixed:
        return ga.inertia * gb.inertia / (ga.inertia * gb.base_radius**2 + gb.inertia * ga.base_radius**2)
    turning = [g for g in (ga, gb) if not g.fixed]
    if turning:
        return turning[0].inertia / turning[0].base_radius**2
    moving = [g.mass for g in (ga, gb) if kin.centre(g.name)]
    return moving[0] if len(moving) == 1 else moving[0] * moving[1] / (moving[0] + moving[1])


def _twist_mass(ga: Gear, gb: Gear) -> sp.Expr:
    if ga.fixed or gb.fixed:
        return gb.inertia if ga.fixed else ga.inertia
    return ga.inertia * gb.inertia / (ga.inertia + gb.inertia)


def _bearing_mass(top: Topology, body: Gear, to: str | None) -> sp.Expr:
    if to is None or top.gear(to).kind == "carrier":
        return body.mass
    other = top.gear(to).mass
    return body.mass * other / (body.mass + other)


def _bodies(top: Topology, kin: Kinematics) -> tuple[BodyCoordinates, ...]:
    role = {"carrier": "carrier"}
    return tuple(
        BodyCoordinates(
            name=g.name,
            role="planet" if g.is_planet else role.get(g.kind, "gear"),
            rotation=kin.rotation[g.name].name if g.name in kin.rotation else None,
            radius=g.base_radius,
            translations=tuple(q.name for q in kin.lateral.get(g.name, ())),
        )
        for g in top.gears
    )


def derive(spec: LagrangianSpec) -> SymbolicModel:
    """Equations of motion in physical coordinates.

    Non-smooth terms of a user's model (``Piecewise``, ``Max``, ``Abs``...) are first written as clearance
    blocks or refused (:func:`modelgen.symbolic.nonsmooth.recognise_nonsmooth`), and so is time dependence
    other than at integer multiples of Omega (:func:`modelgen.symbolic.excitation.check_periodic`).
    """
    from .nonsmooth import recognise_nonsmooth

    check_periodic(spec)
    return derive_lagrange(recognise_nonsmooth(spec))
