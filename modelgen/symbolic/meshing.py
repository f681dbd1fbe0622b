"""Mesh excitation from the tooth counts: frequencies per mesh and phases between planets.

**Frequencies.** The solvers take every model to be periodic with period
2 pi / Omega, Omega = p[0]. In a parallel-axis train whose meshed gears all
have tooth counts, the tooth frequency of mesh (a, b) is ``Z_a |omega_a|``,
with the speeds fixed by the counts (``|omega_b| = |omega_a| Z_a / Z_b`` across a
mesh, equal along a shaft). Omega is then the base frequency: the largest
frequency of which every tooth frequency is an integer multiple, and each mesh
stiffness varies at its own multiple ``harmonic * Omega``. For a two-stage
reducer with counts Z1/Z2 and Z3/Z4 the multiples are Z2/g and Z3/g,
g = gcd(Z2, Z3). In a planetary set all meshes share the mesh frequency (in the
carrier frame), so every multiple is 1.

**Planet phasing** (Parker and Lin, J. Mech. Des. 126, 2004). The meshing state
of the sun with the planet at position angle psi repeats with the sun's tooth
pitch, as a function of ``Z_s (phi_s - psi)``, phi_s the sun's angle relative to
the carrier; the ring turns the other way relative to the carrier. So the sun
mesh of the planet at psi lags the one at psi = 0 by ``Z_s psi`` (radians of the
mesh cycle) and the ring mesh leads by ``Z_r psi``:

    k_sn(t) = k(Omega t + phase - Z_s psi_n),   k_rn(t) = k(Omega t + phase_r + Z_r psi_n).

Equally spaced planets can be assembled only if (Z_s + Z_r) / N is an integer;
then both phases are equal modulo 2 pi. The phase between a planet's sun and
ring meshes (``phase_r - phase``) depends on the tooth geometry, not on the
counts, and stays a parameter.
"""

from __future__ import annotations

import math
from fractions import Fraction

import sympy as sp

from ..process.errors import ModelDefinitionError
from .topology import Mesh, Topology, numeric_value


def mesh_harmonics(top: Topology) -> tuple[dict[str, int], str]:
    """Multiple of Omega for every mesh, and a note saying where it came from."""
    explicit = {m.name: int(m.harmonic) for m in top.meshes if m.harmonic is not None}
    derived = _harmonics_from_teeth(top)
    harmonics = {m.name: explicit.get(m.name, derived.get(m.name, 1)) for m in top.meshes}
    if set(harmonics.values()) == {1}:
        return harmonics, ""
    listing = ", ".join(f"mesh '{name}' at {n} Omega" for name, n in harmonics.items())
    source = "from the tooth counts" if derived and not explicit else "as given"
    return harmonics, f"mesh frequencies ({source}): {listing}; Omega is the base frequency"


def _harmonics_from_teeth(top: Topology) -> dict[str, int]:
    meshed = {g for m in top.meshes for g in (m.gear_a, m.gear_b)}
    gears = {g.name: g for g in top.gears}
    if any(g.kind == "carrier" for g in top.gears) or any(gears[g].teeth is None or gears[g].fixed for g in meshed):
        return {}
    links: dict[str, list[tuple[str, Fraction]]] = {name: [] for name in gears}
    for m in top.meshes:
        za, zb = int(gears[m.gear_a].teeth), int(gears[m.gear_b].teeth)
        links[m.gear_a].append((m.gear_b, Fraction(za, zb)))
        links[m.gear_b].append((m.gear_a, Fraction(zb, za)))
    for s in top.shafts:
        links[s.gear_a].append((s.gear_b, Fraction(1)))
        links[s.gear_b].append((s.gear_a, Fraction(1)))
    start = top.meshes[0].gear_a
    speed, frontier = {start: Fraction(1)}, [start]
    while frontier:
        here = frontier.pop()
        for other, ratio in links[here]:
            value = speed[here] * ratio
            if other not in speed:
                speed[other] = value
                frontier.append(other)
            elif speed[other] != value:
                raise ModelDefinitionError(
                    f"topology '{top.name}': the tooth counts around the loop through gear '{other}' disagree "
                    "(the train would lock)"
                )
    if not meshed <= speed.keys():
        return {}
    tooth = {m.name: speed[m.gear_a] * int(gears[m.gear_a].teeth) for m in top.meshes}
    scale = math.lcm(*(f.denominator for f in tooth.values()))
    integers = {name: int(f * scale) for name, f in tooth.items()}
    common = math.gcd(*integers.values())
    return {name: n // common for name, n in integers.items()}


def planet_phase_offsets(top: Topology, values: dict[sp.Symbol, float]) -> dict[str, sp.Expr]:
    """Phase added to each planet mesh by Parker and Lin's rule (module docstring); 0 elsewhere."""
    offsets = {m.name: sp.Integer(0) for m in top.meshes}
    if not top.mesh_phasing:
        return offsets
    for mesh in top.meshes:
        pair = _planet_and_central(top, mesh)
        if pair is None:
            continue
        planet, central = pair
        if central.teeth is None:
            continue
        sense = -1 if central.kind == "external" else 1
        cycles = sp.Integer(int(central.teeth)) * planet.angle_deg / 360
        if cycles.is_number:
            cycles = sp.Rational(cycles) % 1 if cycles.is_rational else cycles
        offsets[mesh.name] = sense * 2 * sp.pi * cycles
    _check_assembly(top, values)
    return offsets


def _planet_and_central(top: Topology, mesh: Mesh):
    a, b = top.gear(mesh.gear_a), top.gear(mesh.gear_b)
    if a.is_planet and not b.is_planet:
        return a, b
    if b.is_planet and not a.is_planet:
        return b, a
    return None


def _check_assembly(top: Topology, values: dict[sp.Symbol, float]) -> None:
    """Planets between a sun and a ring sit where (Z_s + Z_r) (psi_n - psi_1) / 2 pi is an integer."""
    for carrier in (g for g in top.gears if g.kind == "carrier"):
        planets = top.planets_of(carrier.name)
        counts = []
        for planet in planets:
            centrals = [pair[1] for m in top.meshes if (pair := _planet_and_central(top, m)) and pair[0] is planet]
            sun = [c.teeth for c in centrals if c.kind == "external" and c.teeth is not None]
            ring = [c.teeth for c in centrals if c.kind == "internal" and c.teeth is not None]
            if sun and ring:
                counts.append((planet, int(sun[0]) + int(ring[0])))
        if len(counts) < 2:
            continue
        first = numeric_value(counts[0][0].angle_deg, values, "planet position angle")
        for planet, total in counts[1:]:
            angle = numeric_value(planet.angle_deg, values, "planet position angle")
            turns = total * (angle - first) / 360.0
            if abs(turns - round(turns)) > 1e-9:
                raise ModelDefinitionError(
                    f"planet '{planet.name}' at {angle:g} deg cannot be assembled: (z_sun + z_ring) * "
                    f"angle / 360 = {turns:g} is not an integer (change the tooth counts or turn mesh phasing off)"
                )
