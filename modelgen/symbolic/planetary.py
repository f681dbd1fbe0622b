"""The built-in planetary gear set: sun, ring, carrier and N equally spaced planets.

Lin and Parker's lumped model (J. Vib. Acoust. 121, 1999): each central member
(sun, ring, carrier) has x, y and a rotation, each planet a radial and a
tangential translation in the carrier frame and a rotation; sun-planet and
ring-planet meshes along their lines of action; isotropic bearings of the
central members to ground and of the planets on the carrier; torsional supports
of the central members (zero: free). Input torque on the sun, load torque on
the carrier; the ring is the reaction member.
"""

from __future__ import annotations

import sympy as sp

from ..process.errors import ModelDefinitionError
from ..params import ParameterValues
from .lagrangian import LagrangianSpec
from .topology import Bearing, Gear, Mesh, Support, Topology, Torque

CENTRAL = ("sun", "ring", "carrier")


def planet_names(n: int) -> tuple[str, ...]:
    """Names of ``n`` planets: ``p1``, ..., ``pn``."""
    return tuple(f"p{i}" for i in range(1, n + 1))


def planetary_topology(values: ParameterValues, name: str) -> Topology:
    """The topology of the built-in ``planetary`` model at these values."""
    s = values.symbol
    n = int(values["n_planets"])
    rigid = values["bearings"] == "rigid"
    ring_fixed = values["ring"] == "fixed"
    z_sun, z_ring = int(values["z_sun"]), int(values["z_ring"])
    phasing = values["mesh_phasing"] == "on"
    if phasing and (z_sun + z_ring) % n:
        raise ModelDefinitionError(
            f"planetary: {n} equally spaced planets need z_sun + z_ring divisible by {n} "
            f"(got {z_sun} + {z_ring}); change the tooth counts or set mesh_phasing=off"
        )
    gears = [
        Gear("sun", s("J_sun"), s("r_sun"), z_sun, "external", s("m_sun")),
        Gear("ring", s("J_ring"), s("r_ring"), z_ring, "internal", s("m_ring"), fixed=ring_fixed),
        Gear("carrier", s("J_carrier"), s("r_carrier"), None, "carrier", s("m_carrier")),
    ]
    planets = planet_names(n)
    for i, planet in enumerate(planets):
        gears.append(Gear(planet, s("J_planet"), s("r_planet"), None, "external", s("m_planet"),
                          carrier="carrier", angle_deg=sp.Rational(360 * i, n), orbit_radius=s("r_carrier")))
    bearings: list[Bearing] = []
    if not rigid:
        bearings = [Bearing(f"{m}", m, s(f"k_bearing_{m}"), s("zeta_bearing")) for m in CENTRAL]
        bearings += [Bearing(p, p, s("k_bearing_planet"), s("zeta_bearing"), to="carrier") for p in planets]
    supports = [Support(m, m, s(f"k_torsion_{m}"), s("zeta_torsion"))
                for m in CENTRAL if not (m == "ring" and ring_fixed)]
    meshes = []
    for kind in ("sun", "ring"):
        for planet in planets:
            meshes.append(_mesh(values, kind, planet))
    # The carrier torque that balances the sun's in the set's rigid rotation with the ring held:
    # theta_sun / theta_carrier = r_carrier (cos alpha_s + cos alpha_r) / r_sun.
    ratio = s("r_carrier") * (sp.cos(sp.pi * s("alpha_sun_deg") / 180) + sp.cos(sp.pi * s("alpha_ring_deg") / 180))
    torques = (Torque("sun", s("T_sun"), "input"), Torque("carrier", -s("T_sun") * ratio / s("r_sun"), "load"))
    return Topology(name, tuple(gears), (), (), tuple(meshes), torques, tuple(bearings), tuple(supports), phasing)


def _mesh(values: ParameterValues, central: str, planet: str) -> Mesh:
    from .models import stiffness_form

    s = values.symbol
    kind = f"{central}_planet"
    return Mesh(
        name=f"{central[0]}{planet}", gear_a=central, gear_b=planet, helix_angle_deg=sp.Integer(0), hand="right",
        stiffness=s(f"k_{kind}"), kappa=s(f"kappa_{kind}"), **stiffness_form(values, f"wave_{central}"),
        phase=s(f"phase_{kind}"), half_backlash=s(f"w_{kind}"),
        damping_ratio=s(f"zeta_{kind}"), damping=str(values["mesh_damping"]),
        coordinate=f"u_{central[0]}{planet}", pressure_angle_deg=s(f"alpha_{central}_deg"),
    )


def build_planetary(values: ParameterValues) -> LagrangianSpec:
    """The Lagrangian of ``planetary`` (Lin and Parker's model with ``n_planets`` planets) at these values."""
    from .models import finish

    n = int(values["n_planets"])
    top = planetary_topology(values, f"planetary-{n}")
    note = (f"{n} planets equally spaced; input torque T_sun on the sun, load on the carrier; "
            f"mesh phasing {'from z_sun, z_ring (Parker and Lin 2004)' if values['mesh_phasing'] == 'on' else 'off'}")
    return finish(top, values, (note,))
