"""From a gear-train topology to its Lagrangian, and on to equations of motion.

Mesh deflection along the line of action (normal plane) of a mesh between gears
a and b with helix angle beta, hand h = +1 (right) or -1 (left) of gear a:

    u = cos(beta) (r_a theta_a + r_b theta_b) + h sin(beta) (z_A - z_B)

where z_A, z_B are the axial coordinates of the bodies carrying a and b (zero
for a gear on no axial body). It is formed here from the topology, never typed.
"""

from __future__ import annotations

import sympy as sp

from .functions import BacklashEnergy, Backlash, Contact
from .lagrangian import LagrangianSpec, NamedExpr, Scaling, SymbolicModel, derive_lagrange
from .topology import Mesh, Topology

TIME = sp.Symbol("t", real=True)
OMEGA = sp.Symbol("Omega", positive=True)

DAMPING_NOTE = (
    "damping: every spring k has a viscous damper c = 2*zeta*sqrt(k*m_eff); "
    "mesh m_eff = J_a*J_b/(J_a*r_b**2 + J_b*r_a**2), shaft twist u = r*(theta_1 - theta_2): "
    "m_eff = J_1*J_2/((J_1 + J_2)*r**2), axial spring: the body's mass"
)


def gear_coordinate(name: str) -> tuple[sp.Symbol, sp.Symbol, str]:
    return (
        sp.Symbol(f"theta_{name}", real=True),
        sp.Symbol(f"theta_{name}_dot", real=True),
        rf"\theta_{{{name}}}",
    )


def axial_coordinate(name: str) -> tuple[sp.Symbol, sp.Symbol, str]:
    return sp.Symbol(f"z_{name}", real=True), sp.Symbol(f"z_{name}_dot", real=True), rf"z_{{{name}}}"


def stiffness_wave(mesh: Mesh, phase_argument: sp.Expr) -> sp.Expr:
    """Unit-amplitude, zero-mean stiffness variation s(x)."""
    if mesh.stiffness_model == "sine":
        return sp.sin(phase_argument)
    terms = [sp.sin((2 * n - 1) * phase_argument) / (2 * n - 1) for n in range(1, int(mesh.n_fourier) + 1)]
    return 4 / sp.pi * sp.Add(*terms)


def mesh_stiffness(mesh: Mesh) -> sp.Expr:
    """k(t) = k_m (1 + kappa s(Omega t + phase))."""
    return mesh.stiffness * (1 + mesh.kappa * stiffness_wave(mesh, OMEGA * TIME + mesh.phase))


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
        q, v, tex = gear_coordinate(gear.name)
        angle[gear.name], rate[gear.name] = q, v
        coords.append(q), vels.append(v), units.append("rad"), latex.append(tex)
    axial, axial_rate = {}, {}
    for body in top.axial_bodies:
        q, v, tex = axial_coordinate(body.name)
        axial[body.name], axial_rate[body.name] = q, v
        coords.append(q), vels.append(v), units.append("m"), latex.append(tex)

    kinetic = sum(g.inertia * rate[g.name] ** 2 for g in top.gears) / 2
    kinetic += sum(b.mass * axial_rate[b.name] ** 2 for b in top.axial_bodies) / 2
    potential, dissipation = sp.Integer(0), sp.Integer(0)
    relative: list[NamedExpr] = []
    outputs: list[NamedExpr] = []
    rate_of = dict(zip(coords, vels))
    potential_rel, dissipation_rel = sp.Integer(0), sp.Integer(0)

    def relative_symbols(name: str) -> tuple[sp.Symbol, sp.Symbol]:
        return sp.Symbol(name, real=True), sp.Symbol(f"{name}_dot", real=True)
    definitions: list[tuple[sp.Expr, sp.Expr]] = []

    def named_damping(coord: str, value: sp.Expr) -> sp.Symbol:
        symbol = sp.Symbol(f"c_{coord}", positive=True)
        definitions.append((symbol, value))
        return symbol

    def velocity(expr: sp.Expr) -> sp.Expr:
        return sum(sp.diff(expr, q) * rate_of[q] for q in coords)

    for mesh in top.meshes:
        ga, gb = top.gear(mesh.gear_a), top.gear(mesh.gear_b)
        beta = sp.pi * mesh.helix_angle_deg / 180
        hand = 1 if mesh.hand == "right" else -1
        body_a, body_b = top.axial_body_of(ga.name), top.axial_body_of(gb.name)
        z_a = axial[body_a.name] if body_a else 0
        z_b = axial[body_b.name] if body_b else 0
        u = sp.cos(beta) * (ga.base_radius * angle[ga.name] + gb.base_radius * angle[gb.name])
        u += hand * sp.sin(beta) * (z_a - z_b)
        u_dot = velocity(u)
        name = top.coordinate_of(mesh)
        k_t = sp.Function(f"k_{name}")(TIME)
        definitions.append((k_t, mesh_stiffness(mesh)))
        m_eff = ga.inertia * gb.inertia / (ga.inertia * gb.base_radius**2 + gb.inertia * ga.base_radius**2)
        c = named_damping(name, 2 * mesh.damping_ratio * sp.sqrt(mesh.stiffness * m_eff))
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
        u = shaft.radius * (angle[ga.name] - angle[gb.name])
        m_eff = ga.inertia * gb.inertia / ((ga.inertia + gb.inertia) * shaft.radius**2)
        c = named_damping(top.coordinate_of(shaft), 2 * shaft.damping_ratio * sp.sqrt(shaft.stiffness * m_eff))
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
        c = named_damping(top.coordinate_of(body), 2 * body.damping_ratio * sp.sqrt(body.stiffness * body.mass))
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

    forces = [sp.Integer(0)] * len(coords)
    for torque in top.torques:
        index = coords.index(angle[torque.gear])
        forces[index] += torque.value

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
        notes=(DAMPING_NOTE, *notes),
    )


def derive(spec: LagrangianSpec) -> SymbolicModel:
    """Equations of motion in physical coordinates."""
    return derive_lagrange(spec)
