"""The gear-geometry parameters of the built-in models, and the values a geometry determines.

With ``stiffness=geometry`` a model's base radii, mean mesh stiffness, stiffness
variation ``kappa`` and the Fourier coefficients of its stiffness wave are
computed from the drawing (module, tooth counts, angles, face width, shifts,
basic rack, centre distance, material) when the parameters are resolved: they
are *derived* values, not user settings, so setting one of them as well is an
error that names the conflict, and so is a geometry input without
``stiffness=geometry``. The geometry inputs never enter the equations
(:meth:`GeometryTable.skipped_symbols`): the derived numbers do, as ordinary
parameters, so one derivation serves every geometry with the same number of
Fourier terms.

This module imports neither NumPy nor SymPy (the catalogue imports it); the
computation is in :mod:`modelgen.gears.derived`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

from ..process.errors import ParameterError
from ..params import Parameter, ParameterTable, ParameterValues, Value, nonnegative, positive

MAX_TERMS = 10  # Fourier terms a geometry-defined stiffness wave can have (modelgen.gears.stiffness.MAX_TERMS)
ANGLE = dict(lower=0.0, lower_open=True, upper=45.0, upper_open=True)


def _material_and_rack() -> list[Parameter]:
    return [
        Parameter("alpha_n_deg", 20.0, "deg", "normal pressure angle of the basic rack (geometry)", **ANGLE),
        positive("h_aP", 1.0, "", "addendum of the basic rack over m_n (ISO 53 profile A: 1; geometry)"),
        positive("h_fP", 1.25, "", "dedendum of the basic rack over m_n (ISO 53 profile A: 1.25; geometry)"),
        nonnegative("rho_fP", 0.38, "", "root radius of the basic rack over m_n (ISO 53 profile A: 0.38; geometry)"),
        nonnegative("a_w", 0.0, "m", "working centre distance (0: the zero-backlash distance of the shifts; geometry)"),
        positive("E", 2.06e11, "Pa", "Young's modulus of the gears (steel; geometry)"),
        Parameter("nu", 0.3, "", "Poisson's ratio of the gears (geometry)", lower=0.0, upper=0.5, upper_open=True),
        Parameter("mesh_stiffness", "iso6336", "", "source of the stiffness from a geometry: iso6336 (ISO 6336-1 "
                  "mean, contact-ratio waveform) or pem (potential-energy method)", kind="choice",
                  choices=("iso6336", "pem")),
    ]


def pair_inputs() -> list[Parameter]:
    """Geometry inputs of a pinion-gear pair (the seed train's two meshes share them)."""
    # Defaults: 55/55 teeth of module 3.75 mm put the base radii of the seed paper (0.1 m at beta = 15 deg).
    return [
        positive("m_n", 0.00375, "m", "normal module (geometry)"),
        Parameter("z1", 55, "", "teeth of the pinion (geometry)", kind="int", lower=3),
        Parameter("z2", 55, "", "teeth of the gear (geometry)", kind="int", lower=3),
        positive("b", 0.025, "m", "face width (geometry)"),
        Parameter("x1", 0.0, "", "profile shift coefficient of the pinion (geometry)"),
        Parameter("x2", 0.0, "", "profile shift coefficient of the gear (geometry)"),
        *_material_and_rack(),
    ]


def planetary_inputs() -> list[Parameter]:
    """Geometry inputs of a spur planetary set (z_sun and z_ring are the model's own tooth counts)."""
    return [
        positive("m_n", 0.003, "m", "normal module of all gears (geometry)"),
        Parameter("z_planet", 34, "", "teeth of a planet (geometry)", kind="int", lower=3),
        positive("b", 0.03, "m", "face width of every mesh (geometry)"),
        Parameter("x_sun", 0.0, "", "profile shift coefficient of the sun (geometry)"),
        Parameter("x_planet", 0.0, "", "profile shift coefficient of the planets (geometry)"),
        Parameter("x_ring", 0.0, "", "profile shift coefficient of the ring, ISO 21771 sign (geometry)"),
        *_material_and_rack(),
    ]


def wave_names(prefix: str = "wave") -> list[str]:
    """Names of the Fourier coefficients of a unit stiffness wave: ``<prefix>_a1``, ``<prefix>_b1``, ... up to
    MAX_TERMS.
    """
    return [f"{prefix}_{c}{n}" for n in range(1, MAX_TERMS + 1) for c in ("a", "b")]


def wave_parameters(prefix: str = "wave", label: str = "") -> list[Parameter]:
    """Parameter declarations (default 0, set from the geometry) of the coefficients named by :func:`wave_names`."""
    rows = []
    for n in range(1, MAX_TERMS + 1):
        for c, kind in (("a", "cos"), ("b", "sin")):
            rows.append(Parameter(f"{prefix}_{c}{n}", 0.0, "", f"{kind}({n} x) coefficient of the unit stiffness "
                                  f"wave{label} (set from the geometry)"))
    return rows


@dataclass(frozen=True)
class Binding:
    """Which model a table belongs to: ``pair`` (spur/helical pair, seed train) or ``planetary``."""

    kind: str
    helical: bool
    determined: tuple[str, ...]
    waves: tuple[str, ...] = ("wave",)


@dataclass(frozen=True)
class DerivedValues(ParameterValues):
    """Resolved values where those a gear geometry determines are filled in (not counted as set)."""

    derived: Mapping[str, Value] = field(default_factory=dict)
    # the modelgen.gears.derived.GeometryReport behind the values
    report: object = field(default=None, compare=False, repr=False)

    def __getitem__(self, name: str) -> Value:
        if name not in self.explicit and name in self.derived:
            self.table[name]  # unknown names still fail as usual
            return self.derived[name]
        return super().__getitem__(name)

    def symbol_name(self, name: str) -> str:
        """A derived value is carried by its own symbol (not by the parameter it would inherit from)."""
        if name not in self.explicit and name in self.derived:
            return name
        return super().symbol_name(name)


@dataclass(frozen=True)
class GeometryTable(ParameterTable):
    """A parameter table whose models accept ``stiffness=geometry``."""

    binding: Binding | None = None

    def inputs(self) -> tuple[str, ...]:
        """Names of the table's parameters that describe the drawing (pair or planetary inputs)."""
        names = {p.name for p in (pair_inputs() if self.binding.kind == "pair" else planetary_inputs())}
        return tuple(p.name for p in self.parameters if p.name in names)

    def wave_parameter_names(self) -> tuple[str, ...]:
        """Names of the stiffness-wave coefficients that the geometry sets."""
        return tuple(n for prefix in self.binding.waves for n in wave_names(prefix))

    def skipped_symbols(self, values: ParameterValues) -> set[str]:
        """Real parameters that are not symbols of the equations: the geometry inputs always, the wave
        coefficients unless the stiffness comes from a geometry."""
        skipped = set(self.inputs())
        if values["stiffness"] != "geometry":
            skipped |= set(self.wave_parameter_names())
        return skipped

    def resolve(self, overrides: Mapping[str, Value] | None = None) -> ParameterValues:
        """Resolve the values as :class:`~modelgen.params.ParameterTable` does, then, with ``stiffness=geometry``, set
        the radii, stiffness and wave from the drawing; drawing inputs without it, or values the geometry sets given
        as well, are one-line errors naming them.
        """
        values = super().resolve(overrides)
        geometry = values["stiffness"] == "geometry"
        # A value equal to the one it would have anyway (a file written by `modelgen params --toml`) is no
        # conflict; any other value is, and is named.
        if not geometry:
            stray = [n for n in (*self.inputs(), *self.wave_parameter_names())
                     if values.is_set(n) and not _same(values[n], self[n].default)]
            if stray:
                raise ParameterError(
                    f"parameter '{stray[0]}' belongs to a gear geometry: it needs --set stiffness=geometry"
                )
            return values
        from .derived import geometry_values

        plain = ParameterValues(self, MappingProxyType(
            {n: v for n, v in values.explicit.items() if n not in self.binding.determined
             and n not in self.wave_parameter_names()}))
        derived, report = geometry_values(self.binding, plain)
        conflicts = [n for n in (*self.binding.determined, *self.wave_parameter_names())
                     if values.is_set(n) and not _same(values[n], derived.get(n, self[n].default))]
        if conflicts:
            listing = ", ".join(f"{n} (it gives {derived.get(n, self[n].default):.6g})" for n in conflicts)
            raise ParameterError(
                f"stiffness=geometry computes {listing} from the gear geometry: do not set "
                f"{'it' if len(conflicts) == 1 else 'them'} as well"
            )
        return DerivedValues(self, values.explicit, MappingProxyType(derived), report)


def _same(a: Value, b: Value | None) -> bool:
    if isinstance(a, str) or isinstance(b, str) or b is None:
        return a == b
    return abs(float(a) - float(b)) <= 1e-12 * max(abs(float(a)), abs(float(b)))


def with_geometry(table: ParameterTable, binding: Binding) -> GeometryTable:
    """``table`` with "geometry" among its stiffness choices and the geometry and wave parameters appended."""
    rows = []
    for p in table.parameters:
        if p.name == "stiffness":
            p = Parameter(p.name, p.default, p.unit, "mesh stiffness variation: sine, square (Fourier series) or "
                          "geometry (from the gear drawing: see mesh_stiffness)", kind="choice",
                          choices=(*p.choices, "geometry"))
        rows.append(p)
    have = {p.name for p in rows}
    extra = pair_inputs() if binding.kind == "pair" else planetary_inputs()
    rows += [p for p in extra if p.name not in have]
    for prefix in binding.waves:
        label = "" if prefix == "wave" else f" of the {prefix.split('_')[1]}-planet meshes"
        rows += wave_parameters(prefix, label)
    return GeometryTable(tuple(rows), model=table.model, binding=binding)
