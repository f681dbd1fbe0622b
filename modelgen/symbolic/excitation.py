"""External harmonic loads and the one base frequency every excitation of a model must share.

HB and shooting look for solutions of period 2 pi nu / Omega, so every
excitation of a model must be an integer multiple of Omega (p[0]). The meshes
already are (:mod:`modelgen.symbolic.meshing`). A harmonic torque or force has a
frequency of its own: ``order`` times the speed of its gear's shaft, or
``ratio`` times the mesh frequency, each an exact fraction (on a planetary set
only ``ratio``: its tooth counts give speeds relative to the carrier). Such frequencies are
*commensurate*: together with the mesh frequencies they have a greatest common
divisor, which becomes Omega, the base frequency; every mesh and every load then
varies at an integer multiple of it (a torque at 2/55 of the mesh frequency
makes Omega = mesh frequency / 55 and the meshes vary at 55 Omega). A ratio that
is no fraction with a denominator up to ``MAX_DENOMINATOR`` (an irrational
ratio, in practice) has no common period and is refused, as is a common period
beyond ``MAX_MULTIPLE`` base periods.

For a ``.py`` model, :func:`check_periodic` refuses time dependence other than
harmonics of integer multiples of Omega t, for the same reason.
"""

from __future__ import annotations

import math
from fractions import Fraction

from ..process.errors import ModelDefinitionError

MAX_DENOMINATOR = 1000
MAX_MULTIPLE = 10000


def exact_fraction(value, where: str) -> Fraction:
    """A positive frequency multiple given as an integer, a "p/q" string or a float that is such a fraction.

    Raises
    ------
    ModelDefinitionError
        Not positive, or a float that no fraction p/q with q <= MAX_DENOMINATOR equals (incommensurate).
    """
    try:
        if isinstance(value, bool):
            raise ValueError
        exact = Fraction(value) if isinstance(value, (int, str)) else None
        if exact is None:
            number = float(value)
            exact = Fraction(number).limit_denominator(MAX_DENOMINATOR)
            if not math.isclose(float(exact), number, rel_tol=1e-12, abs_tol=0.0):
                raise ModelDefinitionError(
                    f"{where}: the frequency multiple {number:.12g} is not commensurate with the mesh frequency "
                    f"(no fraction p/q with q <= {MAX_DENOMINATOR} equals it); HB and shooting need one base "
                    "frequency: give it as an exact fraction \"p/q\"")
    except (ValueError, ZeroDivisionError, TypeError):
        raise ModelDefinitionError(f"{where}: the frequency multiple must be a positive number or \"p/q\", "
                                   f"got {value!r}") from None
    if exact <= 0 or exact.denominator > MAX_DENOMINATOR:
        raise ModelDefinitionError(f"{where}: the frequency multiple must be positive with a denominator up to "
                                   f"{MAX_DENOMINATOR}, got {exact}")
    return exact


def epicyclic_members(top) -> set[str]:
    """Planets, carriers and the gears meshing with a planet: their tooth frequencies are in the carrier frame,
    so the tooth counts give speeds relative to the carrier, and the absolute speeds depend on which member
    is held."""
    planets = {g.name for g in top.gears if g.carrier is not None}
    members = planets | {g.name for g in top.gears if g.kind == "carrier"}
    for mesh in top.meshes:
        if mesh.gear_a in planets or mesh.gear_b in planets:
            members |= {mesh.gear_a, mesh.gear_b}
    return members


def shaft_speeds(top) -> dict[str, Fraction]:
    """Speed of every gear as a multiple of Omega, from the meshes' multiples (before a load rescales them)
    and the tooth counts; gears without a count (or not connected to a counted mesh) and the members of a
    planetary set (:func:`epicyclic_members`) are left out."""
    from .meshing import mesh_harmonics

    harmonics, _ = mesh_harmonics(top)
    epicyclic = epicyclic_members(top)
    speed: dict[str, Fraction] = {}
    for mesh in top.meshes:
        if mesh.gear_a in epicyclic or mesh.gear_b in epicyclic:
            continue
        for name in (mesh.gear_a, mesh.gear_b):
            teeth = top.gear(name).teeth
            if teeth:
                speed.setdefault(name, Fraction(harmonics[mesh.name], int(teeth)))
    changed = True
    while changed:  # gears on one shaft turn at one speed
        changed = False
        for shaft in top.shafts:
            for a, b in ((shaft.gear_a, shaft.gear_b), (shaft.gear_b, shaft.gear_a)):
                if a in speed and b not in speed:
                    speed[b], changed = speed[a], True
    return speed


LoadKey = tuple[str, int, int]   # ("torque" or "force", position in top.torques / top.forces, harmonic index)


def load_frequencies(top) -> dict[LoadKey, Fraction]:
    """Frequency of every load harmonic as a multiple of the mesh base frequency."""
    speeds = None
    frequencies = {}
    loads = [("torque", i, t.gear, t.gear, t.harmonics) for i, t in enumerate(top.torques)]
    bodies = {b.name: b for b in top.axial_bodies}
    loads += [("force", i, f.body, (bodies[f.body].gears[0] if bodies[f.body].gears else None)
               if f.direction == "axial" else f.body, f.harmonics) for i, f in enumerate(top.forces)]
    for kind, position, body, gear, harmonics in loads:
        for k, harmonic in enumerate(harmonics):
            where = f"topology '{top.name}': harmonic {k + 1} of the {kind} on '{body}'"
            if (harmonic.order is None) == (harmonic.ratio is None):
                raise ModelDefinitionError(f"{where}: give exactly one of order (of the shaft speed) and ratio "
                                           "(to the mesh frequency)")
            if harmonic.ratio is not None:
                frequencies[(kind, position, k)] = Fraction(harmonic.ratio)
                continue
            speeds = shaft_speeds(top) if speeds is None else speeds
            if gear not in speeds and gear in epicyclic_members(top):
                raise ModelDefinitionError(f"{where}: an order of the shaft speed is not defined on a member of a "
                                           "planetary set (its tooth counts give speeds relative to the carrier, "
                                           "and the absolute speeds depend on which member is held); use ratio "
                                           "(to the mesh frequency)")
            if gear not in speeds:
                raise ModelDefinitionError(f"{where}: an order of the shaft speed needs the tooth counts of the "
                                           f"meshes that drive '{gear}' (give teeth, or use ratio)")
            frequencies[(kind, position, k)] = Fraction(harmonic.order) * speeds[gear]
    return frequencies


def base_frequency(mesh_multiples: dict[str, int], loads: dict[LoadKey, Fraction],
                   top) -> tuple[dict[str, int], dict[LoadKey, int], str]:
    """The multiples of the common base frequency of meshes and loads, and a note (empty if Omega is unchanged).

    Raises
    ------
    ModelDefinitionError
        The common period exceeds ``MAX_MULTIPLE`` base periods.
    """
    if not loads:
        return mesh_multiples, {}, ""
    values = [Fraction(h) for h in mesh_multiples.values()] + list(loads.values())
    denominator = math.lcm(*(v.denominator for v in values))
    numerators = [int(v * denominator) for v in values]
    base = Fraction(math.gcd(*numerators), denominator)
    meshes = {name: int(Fraction(h) / base) for name, h in mesh_multiples.items()}
    multiples = {key: int(value / base) for key, value in loads.items()}
    largest = max([*meshes.values(), *multiples.values()])
    if largest > MAX_MULTIPLE:
        raise ModelDefinitionError(
            f"topology '{top.name}': the loads and meshes repeat together only every {largest} periods of their "
            f"fastest excitation (more than {MAX_MULTIPLE}); choose orders or ratios with a smaller common period")
    parts = [f"mesh '{name}' at {n} Omega" for name, n in meshes.items()]
    owner = {"torque": [t.gear for t in top.torques], "force": [f.body for f in top.forces]}
    parts += [f"{kind} on '{owner[kind][i]}' harmonic {k + 1} at {n} Omega" for (kind, i, k), n in multiples.items()]
    note = f"excitation frequencies: {', '.join(parts)}; Omega is their base frequency"
    if base != 1:
        top_multiple = max(meshes.values())
        note += (f" ({base} of the mesh frequency: to resolve the mesh, HB needs --harmonics >= {top_multiple} and "
                 f"RK4 {top_multiple} times its usual --steps-per-period)")
    return meshes, multiples, note


def check_periodic(spec) -> None:
    """Refuse a model whose time dependence is not 2 pi / Omega periodic: every sin/cos of time must have an
    argument a Omega t + b with an integer a (HB and shooting take Omega as the base frequency).

    Raises
    ------
    ModelDefinitionError
        Names the first offending harmonic and what to do.
    """
    import sympy as sp

    time, omega = spec.time, spec.omega
    pieces = [spec.kinetic, spec.potential, spec.dissipation, *spec.forces, *(v for _, v in spec.definitions)]
    for piece in pieces:
        piece = sp.sympify(piece)
        if not piece.has(time):
            continue
        for harmonic in sorted(piece.atoms(sp.sin, sp.cos), key=sp.default_sort_key):
            argument = sp.expand(harmonic.args[0])
            if not argument.has(time):
                continue
            rate = sp.diff(argument, time)
            multiple = sp.simplify(rate / omega)
            if multiple.free_symbols or rate.has(time):
                raise ModelDefinitionError(
                    f"model '{spec.name}': {harmonic} varies in time other than at a fixed multiple of Omega; the "
                    "solvers need excitations at multiples of the one base frequency Omega")
            if not (multiple.is_Integer or (multiple.is_Float and float(multiple).is_integer())):
                raise ModelDefinitionError(
                    f"model '{spec.name}': {harmonic} is at {multiple} Omega, not an integer multiple: HB and "
                    "shooting take Omega as the base frequency (write the model in a base frequency that every "
                    "excitation is a multiple of; an irrational ratio has none)")
