"""The built-in models: names, parameter tables, and where their Lagrangians are built.

This module imports no SymPy: a model's parameters can be listed, resolved and
checked, and a derived model loaded from the cache, without it. The builders
(:mod:`modelgen.symbolic.models`) are imported only when a Lagrangian is needed.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

from .errors import ModelDefinitionError
from .params import Parameter, ParameterTable, ParameterValues, nonnegative, positive

if TYPE_CHECKING:
    from .symbolic.lagrangian import LagrangianSpec

_BUILD = "modelgen.symbolic.models"


@dataclass(frozen=True)
class ModelDefinition:
    """A named model: its parameters and how to build its Lagrangian."""

    name: str
    summary: str
    table: ParameterTable
    builder: "Callable[[ParameterValues], LagrangianSpec] | str"
    variant: Callable[[ParameterValues], str] = lambda values: ""
    source: str | None = None  # what identifies the definition in the derivation cache (a file's hash)

    @property
    def cache_identity(self) -> str | None:
        """Identity for :mod:`modelgen.numeric.model_cache`: built-ins by name, files by content; None: not cached."""
        if self.source is not None:
            return self.source
        return f"builtin:{self.name}" if BUILTIN.get(self.name) is self else None

    def build(self, values: ParameterValues) -> "LagrangianSpec":
        """The model's Lagrangian at these values (a builder given as ``"module:function"`` is imported now)."""
        builder = self.builder
        if isinstance(builder, str):
            module, _, function = builder.partition(":")
            builder = getattr(importlib.import_module(module), function)
        return builder(values)

    def instance_name(self, values: ParameterValues) -> str:
        """Name of one structural variant, e.g. ``double-mesh-helical-I``."""
        suffix = self.variant(values)
        return f"{self.name}-{suffix}" if suffix else self.name


# --------------------------------------------------------------------------- parameter tables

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
            _seed_table(), f"{_BUILD}:build_double_mesh", lambda v: _structural_suffix(v, "case"),
        ),
        ModelDefinition(
            "helical-pair", "one helical mesh, torsion + axial",
            _pair_table("helical-pair", True), f"{_BUILD}:build_helical_pair", _structural_suffix,
        ),
        ModelDefinition(
            "spur-pair", "one spur mesh, torsion only (the single-DOF clearance oscillator)",
            _pair_table("spur-pair", False), f"{_BUILD}:build_spur_pair", _structural_suffix,
        ),
        ModelDefinition(
            "duffing", "x'' + 2 zeta x' + x + gamma x^3 = F cos(Omega t)", DUFFING_TABLE, f"{_BUILD}:build_duffing",
        ),
        ModelDefinition(
            "clearance-oscillator", "x'' + 2 zeta x' + k(t) f(x) = Fm + Fa cos(Omega t), gap 1, k = 1 + kappa sin(Omega t)",
            CLEARANCE_TABLE, f"{_BUILD}:build_clearance",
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
