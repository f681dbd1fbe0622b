"""Built-in models and the registry that lists them.

A model definition couples a parameter table with a builder that turns resolved
parameter values into a :class:`LagrangianSpec`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import sympy as sp

from ..errors import ModelDefinitionError
from ..params import Parameter, ParameterTable, ParameterValues, nonnegative, positive
from .derive import OMEGA, TIME, topology_to_lagrangian
from .functions import BacklashEnergy
from .lagrangian import LagrangianSpec, NamedExpr
from .topology import AxialBody, Gear, Mesh, Shaft, Topology, Torque


@dataclass(frozen=True)
class ModelDefinition:
    """A named model: its parameters and how to build its Lagrangian."""

    name: str
    summary: str
    table: ParameterTable
    builder: Callable[[ParameterValues], LagrangianSpec]
    variant: Callable[[ParameterValues], str] = lambda values: ""

    def build(self, values: ParameterValues) -> LagrangianSpec:
        return self.builder(values)

    def instance_name(self, values: ParameterValues) -> str:
        """Name of one structural variant, e.g. ``double-mesh-helical-I``."""
        suffix = self.variant(values)
        return f"{self.name}-{suffix}" if suffix else self.name


def numeric_symbols(values: ParameterValues) -> tuple[tuple[sp.Symbol, ...], dict[str, float]]:
    """Symbols of all real parameters in table order, and their values."""
    symbols, numbers = [], {}
    for parameter in values.table:
        if parameter.kind != "real":
            continue
        symbol = values.symbol(parameter.name)
        if symbol not in symbols:
            symbols.append(symbol)
            numbers[symbol.name] = float(values[symbol.name])
    return tuple(symbols), numbers


# --------------------------------------------------------------------------- gear trains

MESH_COMMON = (
    Parameter("stiffness", "sine", "", "mesh stiffness variation: sine or square (Fourier series)",
              kind="choice", choices=("sine", "square")),
    Parameter("n_fourier", 1, "", "number of Fourier terms of the square-wave stiffness", kind="int", lower=1),
    Parameter("mesh_damping", "viscous", "", "mesh damping: viscous on the deflection rate, or only in contact",
              kind="choice", choices=("viscous", "contact")),
    nonnegative("zeta", 0.05, "", "damping ratio of every spring (c = 2 zeta sqrt(k m_eff))"),
    nonnegative("zeta_mesh", None, "", "damping ratio of the meshes", inherits="zeta"),
    nonnegative("zeta_shaft", None, "", "damping ratio of the shafts", inherits="zeta"),
    nonnegative("zeta_axial", None, "", "damping ratio of the axial supports", inherits="zeta"),
)


def _seed_table() -> ParameterTable:
    per_mesh = []
    for i in ("1", "2"):
        per_mesh += [
            positive(f"k_mesh_{i}", None, "N/m", f"mean stiffness of mesh {i}", inherits="k_mesh"),
            Parameter(f"kappa_{i}", None, "", f"stiffness variation of mesh {i}", inherits="kappa",
                      lower=0.0, upper=1.0, upper_open=True),
            nonnegative(f"w_{i}", None, "m", f"half backlash of mesh {i}", inherits="w"),
            Parameter(f"phase_{i}", 0.0, "rad", f"phase of the stiffness variation of mesh {i}"),
            nonnegative(f"zeta_mesh_{i}", None, "", f"damping ratio of mesh {i}", inherits="zeta_mesh"),
        ]
    return ParameterTable(
        (
            Parameter("case", "I", "", "load arrangement: I (input a1, load b1) or II (input a1, load b2)",
                      kind="choice", choices=("I", "II")),
            Parameter("beta_deg", 15.0, "deg", "helix angle", lower=0.0, upper=90.0, upper_open=True),
            positive("r1", 0.1, "m", "base radius of gears a1, a2"),
            positive("r2", 0.1, "m", "base radius of gears b1, b2"),
            positive("J_a1", 0.09, "kg m^2", "moment of inertia of gear a1"),
            positive("J_a2", 0.09, "kg m^2", "moment of inertia of gear a2"),
            positive("J_b1", 0.09, "kg m^2", "moment of inertia of gear b1"),
            positive("J_b2", 0.09, "kg m^2", "moment of inertia of gear b2"),
            positive("m1", 36.0, "kg", "axial mass of body 1 (gears a1, a2)"),
            positive("m2", 36.0, "kg", "axial mass of body 2 (gears b1, b2)"),
            positive("k_mesh", 5e8, "N/m", "mean mesh stiffness k_a"),
            positive("k_shaft", 1e9, "N/m", "shaft stiffness k_u on the twist r (theta_1 - theta_2)"),
            positive("k_axial", 1e9, "N/m", "axial support stiffness k_z"),
            nonnegative("w", 8e-5, "m", "half backlash"),
            Parameter("T1", 100.0, "N m", "input torque on gear a1"),
            Parameter("kappa", 0.2, "", "stiffness variation coefficient k_v/k_a",
                      lower=0.0, upper=1.0, upper_open=True),
            *MESH_COMMON,
            *per_mesh,
            positive("k_shaft_a", None, "N/m", "stiffness of shaft a (a1-a2)", inherits="k_shaft"),
            positive("k_shaft_b", None, "N/m", "stiffness of shaft b (b1-b2)", inherits="k_shaft"),
            positive("k_axial_1", None, "N/m", "axial stiffness of body 1", inherits="k_axial"),
            positive("k_axial_2", None, "N/m", "axial stiffness of body 2", inherits="k_axial"),
        ),
        model="double-mesh-helical",
    )


def _mesh(values: ParameterValues, name: str, a: str, b: str, hand: str, beta, suffix: str, coord: str) -> Mesh:
    s = values.symbol
    return Mesh(
        name=name, gear_a=a, gear_b=b, helix_angle_deg=beta, hand=hand,
        stiffness=s(f"k_mesh{suffix}"), kappa=s(f"kappa{suffix}"),
        stiffness_model=str(values["stiffness"]), n_fourier=int(values["n_fourier"]),
        phase=s(f"phase{suffix}"), half_backlash=s(f"w{suffix}"),
        damping_ratio=s(f"zeta_mesh{suffix}"), damping=str(values["mesh_damping"]), coordinate=coord,
    )


def _finish(top: Topology, values: ParameterValues, notes: tuple[str, ...] = ()) -> LagrangianSpec:
    symbols, numbers = numeric_symbols(values)
    return topology_to_lagrangian(top, symbols, numbers, notes)


def build_double_mesh(values: ParameterValues) -> LagrangianSpec:
    s = values.symbol
    r1, r2 = s("r1"), s("r2")
    load_gear = "b1" if values["case"] == "I" else "b2"
    top = Topology(
        name=f"double-mesh-helical-{values['case']}",
        gears=tuple(Gear(g, s(f"J_{g}"), r1 if g[0] == "a" else r2, 55) for g in ("a1", "a2", "b1", "b2")),
        shafts=(
            Shaft("a", "a1", "a2", s("k_shaft_a"), r1, s("zeta_shaft"), coordinate="u3"),
            Shaft("b", "b1", "b2", s("k_shaft_b"), r2, s("zeta_shaft"), coordinate="u4"),
        ),
        axial_bodies=(
            AxialBody("1", s("m1"), s("k_axial_1"), ("a1", "a2"), s("zeta_axial"), coordinate="z1"),
            AxialBody("2", s("m2"), s("k_axial_2"), ("b1", "b2"), s("zeta_axial"), coordinate="z2"),
        ),
        meshes=(
            _mesh(values, "1", "a1", "b1", "right", s("beta_deg"), "_1", "u1"),
            _mesh(values, "2", "a2", "b2", "left", s("beta_deg"), "_2", "u2"),
        ),
        torques=(Torque("a1", s("T1"), "input"), Torque(load_gear, s("T1") * r2 / r1, "load")),
    )
    note = f"case {values['case']}: input torque T1 on a1, load torque T1*r2/r1 on {load_gear}"
    return _finish(top, values, (note,))


def _pair_table(model: str, helical: bool) -> ParameterTable:
    rows = [
        positive("r1", 0.1, "m", "base radius of the pinion"),
        positive("r2", 0.1, "m", "base radius of the gear"),
        positive("J1", 0.09, "kg m^2", "moment of inertia of the pinion"),
        positive("J2", 0.09, "kg m^2", "moment of inertia of the gear"),
        positive("k_mesh", 5e8, "N/m", "mean mesh stiffness"),
        nonnegative("w", 8e-5, "m", "half backlash"),
        Parameter("T1", 100.0, "N m", "input torque on the pinion"),
        Parameter("kappa", 0.2, "", "stiffness variation coefficient", lower=0.0, upper=1.0, upper_open=True),
        Parameter("phase", 0.0, "rad", "phase of the stiffness variation"),
        *MESH_COMMON,
    ]
    if helical:
        rows[4:4] = [
            Parameter("beta_deg", 15.0, "deg", "helix angle", lower=0.0, upper=90.0, upper_open=True),
            positive("m1", 36.0, "kg", "axial mass of the pinion"),
            positive("m2", 36.0, "kg", "axial mass of the gear"),
            positive("k_axial", 1e9, "N/m", "axial support stiffness"),
        ]
    return ParameterTable(tuple(rows), model=model)


def _pair(values: ParameterValues, helical: bool, name: str) -> LagrangianSpec:
    s = values.symbol
    mesh = Mesh(
        name="1", gear_a="p", gear_b="g", helix_angle_deg=s("beta_deg") if helical else sp.Integer(0),
        hand="right", stiffness=s("k_mesh"), kappa=s("kappa"), stiffness_model=str(values["stiffness"]),
        n_fourier=int(values["n_fourier"]), phase=s("phase"), half_backlash=s("w"),
        damping_ratio=s("zeta_mesh"), damping=str(values["mesh_damping"]), coordinate="u1",
    )
    bodies = ()
    if helical:
        bodies = (
            AxialBody("1", s("m1"), s("k_axial"), ("p",), s("zeta_axial"), coordinate="z1"),
            AxialBody("2", s("m2"), s("k_axial"), ("g",), s("zeta_axial"), coordinate="z2"),
        )
    top = Topology(
        name=name,
        gears=(Gear("p", s("J1"), s("r1")), Gear("g", s("J2"), s("r2"))),
        shafts=(),
        axial_bodies=bodies,
        meshes=(mesh,),
        torques=(Torque("p", s("T1"), "input"), Torque("g", s("T1") * s("r2") / s("r1"), "load")),
    )
    return _finish(top, values)


# --------------------------------------------------------------------------- textbook models

X = sp.Symbol("x", real=True)
XD = sp.Symbol("x_dot", real=True)


def _textbook(values: ParameterValues, name: str, potential, dissipation, force) -> LagrangianSpec:
    symbols, numbers = numeric_symbols(values)
    outputs = (NamedExpr("restoring_force", sp.diff(potential, X), "force", "", "restoring force dV/dx"),)
    return LagrangianSpec(
        name=name, time=TIME, omega=OMEGA, coordinates=(X,), velocities=(XD,),
        kinetic=XD**2 / 2, potential=potential, dissipation=dissipation, forces=(force,),
        parameters=symbols, parameter_values=numbers, coordinate_units=("",), coordinate_latex=("x",),
        outputs=outputs,
    )


def build_duffing(values: ParameterValues) -> LagrangianSpec:
    s = values.symbol
    return _textbook(
        values, "duffing", X**2 / 2 + s("gamma") * X**4 / 4, s("zeta") * XD**2,
        s("F") * sp.cos(OMEGA * TIME),
    )


def build_clearance(values: ParameterValues) -> LagrangianSpec:
    s = values.symbol
    stiffness = 1 + s("kappa") * sp.sin(OMEGA * TIME)
    return _textbook(
        values, "clearance-oscillator", stiffness * BacklashEnergy(X, sp.Integer(1)), s("zeta") * XD**2,
        s("Fm") + s("Fa") * sp.cos(OMEGA * TIME),
    )


DUFFING_TABLE = ParameterTable(
    (
        nonnegative("zeta", 0.05, "", "damping ratio"),
        Parameter("gamma", 0.1, "", "cubic stiffness coefficient"),
        Parameter("F", 0.3, "", "forcing amplitude"),
    ),
    model="duffing",
)
CLEARANCE_TABLE = ParameterTable(
    (
        nonnegative("zeta", 0.05, "", "damping ratio"),
        Parameter("Fm", 0.1, "", "mean force"),
        Parameter("Fa", 0.1, "", "alternating force amplitude"),
        Parameter("kappa", 0.0, "", "stiffness variation coefficient", lower=0.0, upper=1.0, upper_open=True),
    ),
    model="clearance-oscillator",
)


def _structural_suffix(values: ParameterValues, lead: str | None = None) -> str:
    parts = [str(values[lead])] if lead else []
    if values["stiffness"] == "square":
        parts.append(f"square{values['n_fourier']}")
    if values["mesh_damping"] == "contact":
        parts.append("contact")
    return "-".join(parts)


BUILTIN: dict[str, ModelDefinition] = {
    d.name: d
    for d in (
        ModelDefinition(
            "double-mesh-helical",
            "double-mesh helical gear train of the paper (gears a1, a2 | b1, b2; torsion + axial; cases I, II)",
            _seed_table(), build_double_mesh, lambda v: _structural_suffix(v, "case"),
        ),
        ModelDefinition(
            "helical-pair", "one helical mesh, torsion + axial",
            _pair_table("helical-pair", True), lambda v: _pair(v, True, "helical-pair"), _structural_suffix,
        ),
        ModelDefinition(
            "spur-pair", "one spur mesh, torsion only (the single-DOF clearance oscillator)",
            _pair_table("spur-pair", False), lambda v: _pair(v, False, "spur-pair"), _structural_suffix,
        ),
        ModelDefinition(
            "duffing", "x'' + 2 zeta x' + x + gamma x^3 = F cos(Omega t)", DUFFING_TABLE, build_duffing,
        ),
        ModelDefinition(
            "clearance-oscillator", "x'' + 2 zeta x' + k(t) f(x) = Fm + Fa cos(Omega t), gap 1, k = 1 + kappa sin(Omega t)",
            CLEARANCE_TABLE, build_clearance,
        ),
    )
}


def get_builtin(name: str) -> ModelDefinition:
    try:
        return BUILTIN[name]
    except KeyError:
        raise ModelDefinitionError(
            f"unknown model '{name}' (built-in: {', '.join(BUILTIN)}; or give a .toml or .py file)"
        ) from None
