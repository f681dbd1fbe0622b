"""The built-in models: names, parameter tables, and where their Lagrangians are built.

This module imports no SymPy: a model's parameters can be listed, resolved and
checked, and a derived model loaded from the cache, without it. The builders
(:mod:`modelgen.symbolic.models`) are imported only when a Lagrangian is needed.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

from .process.errors import ModelDefinitionError
from .gears.binding import Binding, with_geometry
from .params import Parameter, ParameterTable, ParameterValues, fraction, nonnegative, positive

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
    Parameter("n_fourier", 1, "", "number of Fourier terms of the square-wave stiffness (stiffness=geometry: of its "
              "wave; unset, the fewest that keep 95% of the wave's variance, at most 10)", kind="int", lower=1),
    Parameter("mesh_damping", "viscous", "", "mesh damping: viscous on the deflection rate, or only in contact",
              kind="choice", choices=("viscous", "contact")),
    nonnegative("zeta", 0.05, "", "damping ratio of every spring (c = 2 zeta sqrt(k m_eff))"),
    nonnegative("zeta_mesh", None, "", "damping ratio of the meshes", inherits="zeta"),
    nonnegative("zeta_shaft", None, "", "damping ratio of the shafts", inherits="zeta"),
    nonnegative("zeta_axial", None, "", "damping ratio of the axial supports", inherits="zeta"),
)


def _ripple(gear: str) -> tuple[Parameter, ...]:
    """An input torque fluctuation T1_ripple cos(ripple_order omega_in t + ripple_phase) (none at order 0)."""
    return (
        Parameter("ripple_order", 0, "", f"order of an input torque ripple on gear {gear}, a multiple of its shaft "
                  "speed (0: none; Omega becomes the base frequency of mesh and ripple)", kind="int", lower=0),
        Parameter("T1_ripple", 0.0, "N m", f"amplitude of the input torque ripple on gear {gear}"),
        Parameter("ripple_phase", 0.0, "rad", "phase of the input torque ripple"),
    )


def _per_mesh(label: str) -> list[Parameter]:
    """Per-mesh overrides k_mesh_i, kappa_i, w_i, phase_i, zeta_mesh_i of meshes 1 and 2 ("mesh 1", "stage 1")."""
    rows = []
    for i in ("1", "2"):
        rows += [
            positive(f"k_mesh_{i}", None, "N/m", f"mean stiffness of {label} {i}", inherits="k_mesh"),
            fraction(f"kappa_{i}", None, f"stiffness variation of {label} {i}", inherits="kappa"),
            nonnegative(f"w_{i}", None, "m", f"half backlash of {label} {i}", inherits="w"),
            Parameter(f"phase_{i}", 0.0, "rad", f"phase of the stiffness variation of {label} {i}"),
            nonnegative(f"zeta_mesh_{i}", None, "", f"damping ratio of {label} {i}", inherits="zeta_mesh"),
        ]
    return rows


def _seed_table() -> ParameterTable:
    per_mesh = _per_mesh("mesh")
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
            fraction("kappa", 0.2, "stiffness variation coefficient k_v/k_a"),
            *MESH_COMMON,
            *per_mesh,
            *_ripple("a1"),
            positive("k_shaft_a", None, "N/m", "stiffness of shaft a (a1-a2)", inherits="k_shaft"),
            positive("k_shaft_b", None, "N/m", "stiffness of shaft b (b1-b2)", inherits="k_shaft"),
            positive("k_axial_1", None, "N/m", "axial stiffness of body 1", inherits="k_axial"),
            positive("k_axial_2", None, "N/m", "axial stiffness of body 2", inherits="k_axial"),
        ),
        model="double-mesh-helical",
    )


def _pair_gears() -> tuple[Parameter, ...]:
    """Base radii and inertias of a pinion and a gear."""
    return (
        positive("r1", 0.1, "m", "base radius of the pinion"),
        positive("r2", 0.1, "m", "base radius of the gear"),
        positive("J1", 0.09, "kg m^2", "moment of inertia of the pinion"),
        positive("J2", 0.09, "kg m^2", "moment of inertia of the gear"),
    )


def _pair_table(model: str, helical: bool) -> ParameterTable:
    rows = [
        *_pair_gears(),
        positive("k_mesh", 5e8, "N/m", "mean mesh stiffness"),
        nonnegative("w", 8e-5, "m", "half backlash"),
        Parameter("T1", 100.0, "N m", "input torque on the pinion"),
        fraction("kappa", 0.2, "stiffness variation coefficient"),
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


def _lateral_pair_table() -> ParameterTable:
    rows = [
        *_pair_gears(),
        positive("m1", 16.0, "kg", "mass of the pinion"),
        positive("m2", 16.0, "kg", "mass of the gear"),
        positive("k_mesh", 5e8, "N/m", "mean mesh stiffness"),
        Parameter("alpha_deg", 20.0, "deg", "pressure angle", lower=0.0, lower_open=True, upper=45.0, upper_open=True),
        nonnegative("k_bearing", 1e9, "N/m", "isotropic bearing stiffness of both gears (0: floating)"),
        nonnegative("w", 8e-5, "m", "half backlash"),
        Parameter("T1", 100.0, "N m", "input torque on the pinion"),
        fraction("kappa", 0.2, "stiffness variation coefficient"),
        Parameter("phase", 0.0, "rad", "phase of the stiffness variation"),
        *MESH_COMMON,
        nonnegative("zeta_bearing", None, "", "damping ratio of the bearings", inherits="zeta"),
        nonnegative("k_bearing_1", None, "N/m", "bearing stiffness of the pinion", inherits="k_bearing"),
        nonnegative("k_bearing_2", None, "N/m", "bearing stiffness of the gear", inherits="k_bearing"),
    ]
    return ParameterTable(tuple(rows), model="spur-pair-lateral")


def _two_stage_table() -> ParameterTable:
    # Defaults: stage 1 module 3 mm (20/60 teeth), stage 2 module 4 mm (30/60), pressure angle 20 deg,
    # steel discs 30 and 40 mm wide; a 40 mm intermediate shaft, 150 mm long.
    rows = [Parameter(f"z{i}", z, "", f"teeth of gear {i}", kind="int", lower=1)
            for i, z in zip(range(1, 5), (20, 60, 30, 60))]
    rows += [positive(f"r{i}", r, "m", f"base radius of gear {i}")
             for i, r in zip(range(1, 5), (0.028191, 0.084572, 0.056382, 0.112763))]
    rows += [positive(f"J{i}", J, "kg m^2", f"moment of inertia of gear {i}")
             for i, J in zip(range(1, 5), (3.0e-4, 2.43e-2, 6.4e-3, 0.102))]
    rows += [
        positive("k_mesh", 4.5e8, "N/m", "mean mesh stiffness"),
        positive("k_shaft", 1.9e7, "N/m", "intermediate shaft stiffness on the twist r2 (theta_2 - theta_3)"),
        nonnegative("w", 5e-5, "m", "half backlash"),
        Parameter("T1", 50.0, "N m", "input torque on gear 1"),
        fraction("kappa", 0.2, "stiffness variation coefficient"),
        *MESH_COMMON,
        *_per_mesh("stage"),
        *_ripple("1"),
    ]
    return ParameterTable(tuple(rows), model="two-stage-reducer")


def _planetary_table() -> ParameterTable:
    # Defaults: the example system of Lin and Parker (1999), I/r^2 and diameters turned into J and radii;
    # ring torsional support 1e9 N/m on u = r theta, i.e. 1e9 r_ring^2 N m/rad.
    angle = dict(lower=0.0, lower_open=True, upper=45.0, upper_open=True)
    rows = [
        Parameter("n_planets", 3, "", "number of planets, equally spaced", kind="int", lower=1),
        Parameter("bearings", "elastic", "", "bearings: elastic (lateral motion) or rigid (centres fixed)",
                  kind="choice", choices=("elastic", "rigid")),
        Parameter("ring", "supported", "", "ring rotation: on its torsional support, or fixed",
                  kind="choice", choices=("supported", "fixed")),
        Parameter("alpha_sun_deg", 24.6, "deg", "pressure angle of the sun-planet meshes", **angle),
        Parameter("alpha_ring_deg", 24.6, "deg", "pressure angle of the ring-planet meshes", **angle),
        positive("m_sun", 0.4, "kg", "mass of the sun"),
        positive("m_ring", 2.35, "kg", "mass of the ring"),
        positive("m_carrier", 5.43, "kg", "mass of the carrier"),
        positive("m_planet", 0.66, "kg", "mass of a planet"),
        positive("J_sun", 0.39 * 0.0387**2, "kg m^2", "moment of inertia of the sun"),
        positive("J_ring", 3.0 * 0.1375**2, "kg m^2", "moment of inertia of the ring"),
        positive("J_carrier", 6.29 * 0.0884**2, "kg m^2", "moment of inertia of the carrier"),
        positive("J_planet", 0.61 * 0.05015**2, "kg m^2", "moment of inertia of a planet"),
        positive("r_sun", 0.0387, "m", "base radius of the sun"),
        positive("r_ring", 0.1375, "m", "base radius of the ring"),
        positive("r_planet", 0.05015, "m", "base radius of a planet"),
        positive("r_carrier", 0.0884, "m", "radius of the planet centres"),
        positive("k_sun_planet", 5e8, "N/m", "mean stiffness of the sun-planet meshes"),
        positive("k_ring_planet", 5e8, "N/m", "mean stiffness of the ring-planet meshes"),
        nonnegative("k_bearing_sun", 1e8, "N/m", "bearing stiffness of the sun (isotropic; 0: floating)"),
        nonnegative("k_bearing_ring", 1e8, "N/m", "bearing stiffness of the ring (isotropic; 0: floating)"),
        nonnegative("k_bearing_carrier", 1e8, "N/m", "bearing stiffness of the carrier (isotropic; 0: floating)"),
        nonnegative("k_bearing_planet", 1e8, "N/m", "bearing stiffness of each planet on the carrier (isotropic)"),
        nonnegative("k_torsion_sun", 0.0, "N m/rad", "torsional support of the sun (0: free)"),
        nonnegative("k_torsion_ring", 1e9 * 0.1375**2, "N m/rad", "torsional support of the ring (0: free)"),
        nonnegative("k_torsion_carrier", 0.0, "N m/rad", "torsional support of the carrier (0: free)"),
        Parameter("z_sun", 26, "", "teeth of the sun (mesh phasing)", kind="int", lower=1),
        Parameter("z_ring", 94, "", "teeth of the ring (mesh phasing)", kind="int", lower=1),
        Parameter("mesh_phasing", "on", "", "planet mesh phases from the tooth counts (Parker and Lin 2004)",
                  kind="choice", choices=("on", "off")),
        Parameter("T_sun", 100.0, "N m", "input torque on the sun (the carrier carries the load)"),
        nonnegative("w", 5e-5, "m", "half backlash of every mesh"),
        fraction("kappa", 0.2, "stiffness variation of every mesh"),
        *MESH_COMMON,
        nonnegative("zeta_bearing", None, "", "damping ratio of the bearings", inherits="zeta"),
        nonnegative("zeta_torsion", None, "", "damping ratio of the torsional supports", inherits="zeta"),
    ]
    for kind in ("sun", "ring"):
        rows += [
            nonnegative(f"w_{kind}_planet", None, "m", f"half backlash of the {kind}-planet meshes", inherits="w"),
            fraction(f"kappa_{kind}_planet", None, f"stiffness variation of the {kind}-planet meshes",
                     inherits="kappa"),
            Parameter(f"phase_{kind}_planet", 0.0, "rad", f"stiffness phase of the first planet's {kind} mesh"),
            nonnegative(f"zeta_{kind}_planet", None, "", f"damping ratio of the {kind}-planet meshes",
                        inherits="zeta_mesh"),
        ]
    return ParameterTable(tuple(rows), model="planetary")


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
        fraction("kappa", 0.0, "stiffness variation coefficient"),
    ),
    model="clearance-oscillator",
)


def _structural_suffix(values: ParameterValues, lead: str | None = None) -> str:
    parts = [str(values[lead])] if lead else []
    if values["stiffness"] == "square":
        parts.append(f"square{values['n_fourier']}")
    if values["stiffness"] == "geometry":
        parts.append(f"geometry{values['n_fourier']}")
    if values["mesh_damping"] == "contact":
        parts.append("contact")
    if "ripple_order" in values.table and values["ripple_order"]:
        parts.append(f"ripple{values['ripple_order']}")
    return "-".join(parts)


def _planetary_suffix(values: ParameterValues) -> str:
    parts = [str(values["n_planets"])]
    parts += ["rigid"] if values["bearings"] == "rigid" else []
    parts += ["fixed-ring"] if values["ring"] == "fixed" else []
    parts += ["unphased"] if values["mesh_phasing"] == "off" else []
    parts += [_structural_suffix(values)]
    return "-".join(p for p in parts if p)


# What stiffness=geometry determines in each model (modelgen.gears.binding): setting it as well is an error.
PAIR_GEOMETRY = Binding("pair", True, ("r1", "r2", "k_mesh", "kappa"))
SPUR_GEOMETRY = Binding("pair", False, ("r1", "r2", "k_mesh", "kappa"))
SEED_GEOMETRY = Binding("pair", True, ("r1", "r2", "k_mesh", "kappa", "k_mesh_1", "k_mesh_2", "kappa_1", "kappa_2"))
PLANETARY_GEOMETRY = Binding(
    "planetary", False,
    ("r_sun", "r_ring", "r_planet", "r_carrier", "alpha_sun_deg", "alpha_ring_deg", "k_sun_planet", "k_ring_planet",
     "kappa", "kappa_sun_planet", "kappa_ring_planet"),
    waves=("wave_sun", "wave_ring"),
)

BUILTIN: dict[str, ModelDefinition] = {
    d.name: d
    for d in (
        ModelDefinition(
            "double-mesh-helical",
            "double-mesh helical gear train of the paper (gears a1, a2 | b1, b2; torsion + axial; cases I, II)",
            with_geometry(_seed_table(), SEED_GEOMETRY), f"{_BUILD}:build_double_mesh",
            lambda v: _structural_suffix(v, "case"),
        ),
        ModelDefinition(
            "helical-pair", "one helical mesh, torsion + axial",
            with_geometry(_pair_table("helical-pair", True), PAIR_GEOMETRY), f"{_BUILD}:build_helical_pair", _structural_suffix,
        ),
        ModelDefinition(
            "spur-pair", "one spur mesh, torsion only (the single-DOF clearance oscillator)",
            with_geometry(_pair_table("spur-pair", False), SPUR_GEOMETRY), f"{_BUILD}:build_spur_pair", _structural_suffix,
        ),
        ModelDefinition(
            "spur-pair-lateral", "one spur mesh, gear centres on isotropic bearings: torsion + x, y (6 DOF)",
            _lateral_pair_table(), f"{_BUILD}:build_spur_pair_lateral", _structural_suffix,
        ),
        ModelDefinition(
            "two-stage-reducer",
            "two-stage parallel-axis reducer (1-2 | 3-4, intermediate shaft 2-3); each stage at its tooth frequency",
            _two_stage_table(), f"{_BUILD}:build_two_stage", _structural_suffix,
        ),
        ModelDefinition(
            "planetary",
            "planetary set (Lin and Parker 1999): sun, ring, carrier with x, y, rotation; N planets; bearings, phasing",
            with_geometry(_planetary_table(), PLANETARY_GEOMETRY), "modelgen.symbolic.planetary:build_planetary", _planetary_suffix,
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
    """The built-in model of this name; an unknown name is a :class:`~modelgen.process.errors.ModelDefinitionError` listing the
    known ones.
    """
    try:
        return BUILTIN[name]
    except KeyError:
        raise ModelDefinitionError(
            f"unknown model '{name}' (built-in: {', '.join(BUILTIN)}; or give a .toml or .py file)"
        ) from None
