"""Topology files (TOML): a user's own gear train as a model definition.

Every numeric field becomes a parameter with a canonical name (``J_<gear>``,
``r_<gear>``, ``k_mesh_<mesh>``, ``w_<mesh>``...), so ``--set`` works on file
models exactly as on built-in ones. A string in a numeric field names an entry
of the file's ``[parameters]`` table, so several elements can share one value.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path


from ..errors import ModelDefinitionError, ParameterError
from ..params import Parameter, ParameterTable, ParameterValues, nonnegative, positive, read_toml
from .lagrangian import LagrangianSpec
from .models import ModelDefinition, numeric_symbols
from .derive import topology_to_lagrangian
from .topology import AxialBody, Gear, Mesh, Shaft, Topology, Torque

SECTIONS = {"name", "description", "parameters", "damping", "gear", "shaft", "axial_body", "mesh", "torque"}
FIELDS = {
    "gear": ({"name", "inertia", "base_radius"}, {"teeth"}),
    "shaft": ({"name", "gears", "stiffness"}, {"radius", "damping_ratio", "coordinate"}),
    "axial_body": ({"name", "gears", "mass", "stiffness"}, {"damping_ratio", "coordinate"}),
    "mesh": (
        {"name", "gears", "stiffness", "half_backlash"},
        {"helix_angle_deg", "hand", "kappa", "stiffness_model", "n_fourier", "phase", "damping_ratio",
         "damping", "coordinate"},
    ),
    "torque": ({"gear", "value"}, {"role"}),
}


def _ident(name: str) -> str:
    return re.sub(r"[^0-9A-Za-z_]", "_", str(name))


class _Builder:
    """Collects parameter declarations while reading the file."""

    def __init__(self, path: Path, data: dict):
        self.path = path
        self.data = data
        self.rows: list[Parameter] = []
        self.named: dict[str, Parameter] = {}
        damping = data.get("damping", {})
        if not isinstance(damping, dict):
            self.fail("[damping] must be a table")
        zeta = self.number(damping.get("zeta", 0.05), "[damping] zeta")
        if zeta < 0:
            self.fail(f"[damping] zeta must be non-negative, got {zeta:g}")
        self.rows.append(nonnegative("zeta", zeta, "", "damping ratio of every spring"))
        parameters = data.get("parameters", {})
        if not isinstance(parameters, dict):
            self.fail("[parameters] must be a table")
        for name, entry in parameters.items():
            entry = entry if isinstance(entry, dict) else {"value": entry}
            if "value" not in entry:
                self.fail(f"parameter '{name}' needs a value")
            row = Parameter(_ident(name), self.number(entry["value"], f"parameter '{name}'"),
                            str(entry.get("unit", "")), str(entry.get("description", "user parameter")))
            self.rows.append(row)
            self.named[name] = row

    def fail(self, message: str):
        raise ModelDefinitionError(f"{self.path}: {message}")

    def number(self, value, where: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(f"{where} must be a number")
        return float(value)

    def field(self, entry: dict, key: str, pname: str, unit: str, description: str, *,
              default=None, strictly_positive=False, inherits: str | None = None) -> str:
        """Declare the parameter for one numeric field and return its name."""
        raw = entry.get(key, default)
        if isinstance(raw, str):
            if raw not in self.named:
                self.fail(f"{description}: '{raw}' is not in [parameters]")
            return self.named[raw].name
        if raw is None and inherits is None:
            self.fail(f"{description}: missing '{key}'")
        make = positive if strictly_positive else Parameter
        value = None if raw is None else self.number(raw, description)
        if make is Parameter:
            row = Parameter(pname, value, unit, description, inherits=inherits if raw is None else None)
        else:
            row = make(pname, value, unit, description, inherits=inherits if raw is None else None)
        self.rows.append(row)
        return pname


def _entries(builder: _Builder, section: str) -> list[dict]:
    entries = builder.data.get(section, [])
    if not isinstance(entries, list):
        builder.fail(f"'{section}' must be an array of tables ([[{section}]])")
    required, optional = FIELDS[section]
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict):
            builder.fail(f"'{section}' must be an array of tables ([[{section}]]), entry {i + 1} is not a table")
        label = f"{section} '{entry.get('name', entry.get('gear', i + 1))}'"
        missing = required - entry.keys()
        if missing:
            builder.fail(f"{label}: missing {', '.join(sorted(missing))}")
        unknown = entry.keys() - required - optional
        if unknown:
            builder.fail(f"{label}: unknown field(s) {', '.join(sorted(unknown))}")
    return entries


def _two_gears(builder: _Builder, entry: dict, section: str) -> tuple[str, str]:
    gears = entry["gears"]
    if not isinstance(gears, list) or len(gears) != 2:
        builder.fail(f"{section} '{entry['name']}': 'gears' must list two gear names")
    return str(gears[0]), str(gears[1])


def load_topology_definition(path: str | Path) -> ModelDefinition:
    """Read a topology file into a model definition."""
    path = Path(path)
    try:
        data = read_toml(path)
    except ParameterError as exc:
        raise ModelDefinitionError(str(exc)) from None
    unknown = data.keys() - SECTIONS
    if unknown:
        raise ModelDefinitionError(f"{path}: unknown section(s) {', '.join(sorted(unknown))}")
    builder = _Builder(path, data)
    name = str(data.get("name", path.stem))
    recipe = []  # element constructors that take the resolved symbol lookup

    for entry in _entries(builder, "gear"):
        g = _ident(entry["name"])
        J = builder.field(entry, "inertia", f"J_{g}", "kg m^2", f"inertia of gear '{g}'", strictly_positive=True)
        r = builder.field(entry, "base_radius", f"r_{g}", "m", f"base radius of gear '{g}'", strictly_positive=True)
        recipe.append(("gear", str(entry["name"]), (J, r), entry))
    gear_radius = {e[1]: e[2][1] for e in recipe}
    for entry in _entries(builder, "shaft"):
        s = _ident(entry["name"])
        a, b = _two_gears(builder, entry, "shaft")
        k = builder.field(entry, "stiffness", f"k_shaft_{s}", "N/m", f"stiffness of shaft '{s}'", strictly_positive=True)
        if "radius" in entry:
            r = builder.field(entry, "radius", f"r_shaft_{s}", "m", f"twist radius of shaft '{s}'", strictly_positive=True)
        else:
            if a not in gear_radius:
                builder.fail(f"shaft '{s}' names unknown gear '{a}'")
            r = gear_radius[a]
        z = builder.field(entry, "damping_ratio", f"zeta_shaft_{s}", "", f"damping ratio of shaft '{s}'", inherits="zeta")
        recipe.append(("shaft", s, (a, b, k, r, z), entry))
    for entry in _entries(builder, "axial_body"):
        b = _ident(entry["name"])
        m = builder.field(entry, "mass", f"m_{b}", "kg", f"mass of axial body '{b}'", strictly_positive=True)
        k = builder.field(entry, "stiffness", f"k_axial_{b}", "N/m", f"axial stiffness of body '{b}'", strictly_positive=True)
        z = builder.field(entry, "damping_ratio", f"zeta_axial_{b}", "", f"damping ratio of body '{b}'", inherits="zeta")
        recipe.append(("axial", b, (m, k, z), entry))
    for entry in _entries(builder, "mesh"):
        n = _ident(entry["name"])
        terms = entry.get("n_fourier", 1)
        if isinstance(terms, bool) or not isinstance(terms, int) or terms < 1:
            builder.fail(f"mesh '{n}': n_fourier must be a positive integer, got {terms!r}")
        a, b = _two_gears(builder, entry, "mesh")
        fields = (
            builder.field(entry, "helix_angle_deg", f"beta_deg_{n}", "deg", f"helix angle of mesh '{n}'", default=0.0),
            builder.field(entry, "stiffness", f"k_mesh_{n}", "N/m", f"mean stiffness of mesh '{n}'", strictly_positive=True),
            builder.field(entry, "kappa", f"kappa_{n}", "", f"stiffness variation of mesh '{n}'", default=0.0),
            builder.field(entry, "phase", f"phase_{n}", "rad", f"stiffness phase of mesh '{n}'", default=0.0),
            builder.field(entry, "half_backlash", f"w_{n}", "m", f"half backlash of mesh '{n}'"),
            builder.field(entry, "damping_ratio", f"zeta_mesh_{n}", "", f"damping ratio of mesh '{n}'", inherits="zeta"),
        )
        recipe.append(("mesh", n, (a, b, *fields), entry))
    for entry in _entries(builder, "torque"):
        g = _ident(entry["gear"])
        t = builder.field(entry, "value", f"T_{g}", "N m", f"torque on gear '{g}'")
        recipe.append(("torque", str(entry["gear"]), (t,), entry))

    table = ParameterTable(tuple(builder.rows), model=name)

    def build(values: ParameterValues) -> LagrangianSpec:
        s = values.symbol
        gears, shafts, bodies, meshes, torques = [], [], [], [], []
        for kind, label, names, entry in recipe:
            if kind == "gear":
                gears.append(Gear(label, s(names[0]), s(names[1]), entry.get("teeth")))
            elif kind == "shaft":
                a, b, k, r, z = names
                shafts.append(Shaft(label, a, b, s(k), s(r), s(z), coordinate=str(entry.get("coordinate", ""))))
            elif kind == "axial":
                m, k, z = names
                bodies.append(AxialBody(label, s(m), s(k), tuple(map(str, entry["gears"])), s(z),
                                        coordinate=str(entry.get("coordinate", ""))))
            elif kind == "mesh":
                a, b, beta, k, kappa, phase, w, z = names
                meshes.append(Mesh(
                    label, a, b, s(beta), str(entry.get("hand", "right")), s(k), s(kappa),
                    str(entry.get("stiffness_model", "sine")), int(entry.get("n_fourier", 1)), s(phase), s(w),
                    s(z), str(entry.get("damping", "viscous")), coordinate=str(entry.get("coordinate", "")),
                ))
            else:
                torques.append(Torque(label, s(names[0]), str(entry.get("role", "other"))))
        top = Topology(name, tuple(gears), tuple(shafts), tuple(bodies), tuple(meshes), tuple(torques))
        symbols, numbers = numeric_symbols(values)
        return topology_to_lagrangian(top, symbols, numbers, (f"topology file {path}",))

    source = "toml:" + hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return ModelDefinition(name, str(data.get("description", f"topology file {path.name}")), table, build,
                           source=source)
