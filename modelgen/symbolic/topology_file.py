"""Topology files (TOML): a user's own gear train as a model definition.

Every numeric field becomes a parameter with a canonical name (``J_<gear>``,
``r_<gear>``, ``k_mesh_<mesh>``, ``w_<mesh>``...), so ``--set`` works on file
models exactly as on built-in ones. A string in a numeric field names an entry
of the file's ``[parameters]`` table, so several elements can share one value.
"""

from __future__ import annotations

import hashlib
import re
from fractions import Fraction
from pathlib import Path


from typing import TYPE_CHECKING

from ..catalog import ModelDefinition
from ..process.errors import ModelDefinitionError, ParameterError
from ..params import Parameter, ParameterTable, ParameterValues, positive, read_toml
from ..params import nonnegative as nonnegative_parameter

if TYPE_CHECKING:  # SymPy is imported only when the Lagrangian is built: a warm start reads the file alone
    from .lagrangian import LagrangianSpec

SECTIONS = {"name", "description", "parameters", "damping", "mesh_phasing", "gear", "carrier", "planet", "shaft",
            "axial_body", "bearing", "support", "mesh", "torque", "force"}
FIELDS = {
    "gear": ({"name", "inertia", "base_radius"}, {"teeth", "kind", "mass", "fixed"}),
    "carrier": ({"name", "inertia", "radius"}, {"mass", "fixed"}),
    "planet": ({"name", "carrier", "angle_deg", "inertia", "base_radius", "mass"}, {"teeth", "orbit_radius"}),
    "shaft": ({"name", "gears", "stiffness"}, {"radius", "damping_ratio", "coordinate"}),
    "axial_body": ({"name", "gears", "mass", "stiffness"}, {"damping_ratio", "coordinate"}),
    "bearing": ({"body", "stiffness"}, {"name", "to", "damping_ratio"}),
    "support": ({"body", "stiffness"}, {"name", "damping_ratio", "coordinate"}),
    "mesh": (
        {"name", "gears", "stiffness", "half_backlash"},
        {"helix_angle_deg", "hand", "kappa", "stiffness_model", "n_fourier", "phase", "damping_ratio",
         "damping", "coordinate", "pressure_angle_deg", "direction_deg", "flank", "harmonic"},
    ),
    "torque": ({"gear", "value"}, {"role", "harmonics"}),
    "force": ({"body", "value"}, {"harmonics", "direction"}),
}
HARMONIC_FIELDS = ({"amplitude"}, {"phase", "order", "ratio"})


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
        self.rows.append(nonnegative_parameter("zeta", zeta, "", "damping ratio of every spring"))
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
              default=None, strictly_positive=False, nonnegative=False, inherits: str | None = None) -> str:
        """Declare the parameter for one numeric field and return its name.

        Its bounds are the parameter table's, so they are checked for every value given, also where the model
        comes from the derivation cache and the topology's own checks do not run.
        """
        raw = entry.get(key, default)
        if isinstance(raw, str):
            if raw not in self.named:
                self.fail(f"{description}: '{raw}' is not in [parameters]")
            return self.named[raw].name
        if raw is None and inherits is None:
            self.fail(f"{description}: missing '{key}'")
        make = positive if strictly_positive else nonnegative_parameter if nonnegative else Parameter
        value = None if raw is None else self.number(raw, description)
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
        label = f"{section} '{entry.get('name', entry.get('gear', entry.get('body', i + 1)))}'"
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


def _flag(builder: _Builder, entry: dict, key: str, label: str) -> bool:
    value = entry.get(key, False)
    if not isinstance(value, bool):
        builder.fail(f"{label}: '{key}' must be true or false")
    return value


def _integer(builder: _Builder, entry: dict, key: str, label: str, default: int | None) -> int | None:
    value = entry.get(key, default)
    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
        builder.fail(f"{label}: {key} must be a positive integer, got {value!r}")
    return value


def _harmonics(builder: _Builder, entry: dict, label: str, amplitude: str, phase: str,
               unit: str) -> tuple[tuple[str, str, Fraction | None, Fraction | None], ...]:
    """Declare the parameters of a load's harmonics: (amplitude, phase, order, ratio) per harmonic."""
    from .excitation import exact_fraction

    items = entry.get("harmonics", [])
    if not isinstance(items, list) or not all(isinstance(item, dict) for item in items):
        builder.fail(f"{label}: 'harmonics' must be a list of tables, e.g. [{{ order = 2, amplitude = 10.0 }}]")
    made = []
    for k, item in enumerate(items, start=1):
        where = f"{label}, harmonic {k}"
        required, optional = HARMONIC_FIELDS
        if required - item.keys():
            builder.fail(f"{where}: missing amplitude")
        unknown = item.keys() - required - optional
        if unknown:
            builder.fail(f"{where}: unknown field(s) {', '.join(sorted(unknown))}")
        if ("order" in item) == ("ratio" in item):
            builder.fail(f"{where}: give exactly one of order (multiple of the shaft speed) and ratio "
                         "(multiple of the mesh frequency)")
        key = "order" if "order" in item else "ratio"
        multiple = exact_fraction(item[key], f"{builder.path}: {where}")
        a = builder.field(item, "amplitude", f"{amplitude}_{k}", unit, f"amplitude of {where}")
        p = builder.field(item, "phase", f"{phase}_{k}", "rad", f"phase of {where}", default=0.0)
        made.append((a, p, multiple if key == "order" else None, multiple if key == "ratio" else None))
    return tuple(made)


def _made(harmonics, s, T) -> tuple:
    return tuple(T.Harmonic(s(a), s(p), order, ratio) for a, p, order, ratio in harmonics)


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
    phasing = data.get("mesh_phasing", True)
    if not isinstance(phasing, bool):
        builder.fail("mesh_phasing must be true or false")
    makers = {kind: [] for kind in ("gear", "shaft", "axial", "bearing", "support", "mesh", "torque")}
    # each maker takes the symbol lookup of the resolved values and returns one topology element

    radius_of: dict[str, str] = {}
    for entry in _entries(builder, "gear"):
        g = _ident(entry["name"])
        label = f"gear '{g}'"
        J = builder.field(entry, "inertia", f"J_{g}", "kg m^2", f"inertia of gear '{g}'", strictly_positive=True)
        r = builder.field(entry, "base_radius", f"r_{g}", "m", f"base radius of gear '{g}'", strictly_positive=True)
        m = (builder.field(entry, "mass", f"m_{g}", "kg", f"mass of gear '{g}'", strictly_positive=True)
             if "mass" in entry else None)
        kind = str(entry.get("kind", "external"))
        if kind not in ("external", "internal"):
            builder.fail(f"{label}: kind must be 'external' or 'internal', got '{kind}'")
        teeth, fixed = _integer(builder, entry, "teeth", label, None), _flag(builder, entry, "fixed", label)
        radius_of[str(entry["name"])] = r
        makers["gear"].append(lambda s, T, n=str(entry["name"]), J=J, r=r, m=m, t=teeth, k=kind, f=fixed:
                              T.Gear(n, s(J), s(r), t, k, s(m) if m else None, fixed=f))
    for entry in _entries(builder, "carrier"):
        c = _ident(entry["name"])
        label = f"carrier '{c}'"
        J = builder.field(entry, "inertia", f"J_{c}", "kg m^2", f"inertia of carrier '{c}'", strictly_positive=True)
        r = builder.field(entry, "radius", f"r_{c}", "m", f"radius of the planet centres of carrier '{c}'",
                          strictly_positive=True)
        m = (builder.field(entry, "mass", f"m_{c}", "kg", f"mass of carrier '{c}'", strictly_positive=True)
             if "mass" in entry else None)
        fixed = _flag(builder, entry, "fixed", label)
        radius_of[str(entry["name"])] = r
        makers["gear"].append(lambda s, T, n=str(entry["name"]), J=J, r=r, m=m, f=fixed:
                              T.Gear(n, s(J), s(r), None, "carrier", s(m) if m else None, fixed=f))
    for entry in _entries(builder, "planet"):
        p = _ident(entry["name"])
        label = f"planet '{p}'"
        carrier = str(entry["carrier"])
        J = builder.field(entry, "inertia", f"J_{p}", "kg m^2", f"inertia of planet '{p}'", strictly_positive=True)
        r = builder.field(entry, "base_radius", f"r_{p}", "m", f"base radius of planet '{p}'", strictly_positive=True)
        m = builder.field(entry, "mass", f"m_{p}", "kg", f"mass of planet '{p}'", strictly_positive=True)
        angle = builder.field(entry, "angle_deg", f"angle_{p}_deg", "deg", f"position angle of planet '{p}'")
        if "orbit_radius" in entry:
            orbit = builder.field(entry, "orbit_radius", f"r_orbit_{p}", "m", f"orbit radius of planet '{p}'",
                                  strictly_positive=True)
        elif carrier in radius_of:
            orbit = radius_of[carrier]
        else:
            builder.fail(f"{label} names unknown carrier '{carrier}' (declare it in a [[carrier]] section)")
        teeth = _integer(builder, entry, "teeth", label, None)
        makers["gear"].append(lambda s, T, n=str(entry["name"]), J=J, r=r, m=m, t=teeth, c=carrier, a=angle, o=orbit:
                              T.Gear(n, s(J), s(r), t, "external", s(m), carrier=c, angle_deg=s(a),
                                   orbit_radius=s(o)))
    for entry in _entries(builder, "shaft"):
        sh = _ident(entry["name"])
        a, b = _two_gears(builder, entry, "shaft")
        k = builder.field(entry, "stiffness", f"k_shaft_{sh}", "N/m", f"stiffness of shaft '{sh}'", strictly_positive=True)
        if "radius" in entry:
            r = builder.field(entry, "radius", f"r_shaft_{sh}", "m", f"twist radius of shaft '{sh}'", strictly_positive=True)
        else:
            if a not in radius_of:
                builder.fail(f"shaft '{sh}' names unknown gear '{a}'")
            r = radius_of[a]
        z = builder.field(entry, "damping_ratio", f"zeta_shaft_{sh}", "", f"damping ratio of shaft '{sh}'",
                          nonnegative=True, inherits="zeta")
        makers["shaft"].append(lambda s, T, n=sh, a=a, b=b, k=k, r=r, z=z, e=entry:
                               T.Shaft(n, a, b, s(k), s(r), s(z), coordinate=str(e.get("coordinate", ""))))
    for entry in _entries(builder, "axial_body"):
        ab = _ident(entry["name"])
        m = builder.field(entry, "mass", f"m_{ab}", "kg", f"mass of axial body '{ab}'", strictly_positive=True)
        k = builder.field(entry, "stiffness", f"k_axial_{ab}", "N/m", f"axial stiffness of body '{ab}'", strictly_positive=True)
        z = builder.field(entry, "damping_ratio", f"zeta_axial_{ab}", "", f"damping ratio of body '{ab}'",
                          nonnegative=True, inherits="zeta")
        makers["axial"].append(lambda s, T, n=ab, m=m, k=k, z=z, e=entry:
                               T.AxialBody(n, s(m), s(k), tuple(map(str, e["gears"])), s(z),
                                         coordinate=str(e.get("coordinate", ""))))
    for entry in _entries(builder, "bearing"):
        bn = _ident(entry.get("name", entry["body"]))
        k = builder.field(entry, "stiffness", f"k_bearing_{bn}", "N/m", f"stiffness of bearing '{bn}'",
                          nonnegative=True)
        z = builder.field(entry, "damping_ratio", f"zeta_bearing_{bn}", "", f"damping ratio of bearing '{bn}'",
                          nonnegative=True, inherits="zeta")
        to = str(entry["to"]) if "to" in entry else None
        makers["bearing"].append(lambda s, T, n=bn, b=str(entry["body"]), k=k, z=z, t=to: T.Bearing(n, b, s(k), s(z), t))
    for entry in _entries(builder, "support"):
        sn = _ident(entry.get("name", entry["body"]))
        k = builder.field(entry, "stiffness", f"k_support_{sn}", "N m/rad", f"stiffness of support '{sn}'",
                          nonnegative=True)
        z = builder.field(entry, "damping_ratio", f"zeta_support_{sn}", "", f"damping ratio of support '{sn}'",
                          nonnegative=True, inherits="zeta")
        makers["support"].append(lambda s, T, n=sn, b=str(entry["body"]), k=k, z=z, e=entry:
                                 T.Support(n, b, s(k), s(z), coordinate=str(e.get("coordinate", ""))))
    for entry in _entries(builder, "mesh"):
        n = _ident(entry["name"])
        label = f"mesh '{n}'"
        terms = entry.get("n_fourier", 1)
        if isinstance(terms, bool) or not isinstance(terms, int) or terms < 1:
            builder.fail(f"mesh '{n}': n_fourier must be a positive integer, got {terms!r}")
        harmonic = _integer(builder, entry, "harmonic", label, None)
        a, b = _two_gears(builder, entry, "mesh")
        fields = (
            builder.field(entry, "helix_angle_deg", f"beta_deg_{n}", "deg", f"helix angle of mesh '{n}'", default=0.0),
            builder.field(entry, "stiffness", f"k_mesh_{n}", "N/m", f"mean stiffness of mesh '{n}'", strictly_positive=True),
            builder.field(entry, "kappa", f"kappa_{n}", "", f"stiffness variation of mesh '{n}'", default=0.0),
            builder.field(entry, "phase", f"phase_{n}", "rad", f"stiffness phase of mesh '{n}'", default=0.0),
            builder.field(entry, "half_backlash", f"w_{n}", "m", f"half backlash of mesh '{n}'", nonnegative=True),
            builder.field(entry, "damping_ratio", f"zeta_mesh_{n}", "", f"damping ratio of mesh '{n}'",
                          nonnegative=True, inherits="zeta"),
        )
        alpha = (builder.field(entry, "pressure_angle_deg", f"alpha_deg_{n}", "deg", f"pressure angle of mesh '{n}'")
                 if "pressure_angle_deg" in entry else None)
        direction = (builder.field(entry, "direction_deg", f"direction_deg_{n}", "deg",
                                   f"direction of the centre line of mesh '{n}'")
                     if "direction_deg" in entry else None)
        makers["mesh"].append(lambda s, T, n=n, a=a, b=b, f=fields, al=alpha, d=direction, h=harmonic, e=entry: T.Mesh(
            n, a, b, s(f[0]), str(e.get("hand", "right")), s(f[1]), s(f[2]), str(e.get("stiffness_model", "sine")),
            int(e.get("n_fourier", 1)), s(f[3]), s(f[4]), s(f[5]), str(e.get("damping", "viscous")),
            coordinate=str(e.get("coordinate", "")), pressure_angle_deg=s(al) if al else None,
            direction_deg=s(d) if d else None, flank=str(e.get("flank", "positive")), harmonic=h,
        ))
    for entry in _entries(builder, "torque"):
        g = _ident(entry["gear"])
        t = builder.field(entry, "value", f"T_{g}", "N m", f"torque on gear '{g}'")
        harmonics = _harmonics(builder, entry, f"torque on gear '{g}'", f"Ta_{g}", f"phi_{g}", "N m")
        makers["torque"].append(lambda s, T, n=str(entry["gear"]), t=t, e=entry, h=harmonics:
                                T.Torque(n, s(t), str(e.get("role", "other")), _made(h, s, T)))
    makers["force"] = []
    for entry in _entries(builder, "force"):
        direction = str(entry.get("direction", "axial"))
        b = _ident(entry["body"]) + ("" if direction == "axial" else f"_{_ident(direction)}")
        f = builder.field(entry, "value", f"F_{b}", "N", f"{direction} force on body '{entry['body']}'")
        harmonics = _harmonics(builder, entry, f"force on body '{b}'", f"Fa_{b}", f"phi_F_{b}", "N")
        makers["force"].append(lambda s, T, n=str(entry["body"]), f=f, h=harmonics, d=direction:
                               T.Force(n, s(f), _made(h, s, T), d))

    table = ParameterTable(tuple(builder.rows), model=name)

    def build(values: ParameterValues) -> LagrangianSpec:
        from . import topology as T
        from .derive import topology_to_lagrangian
        from .models import numeric_symbols

        made = {kind: tuple(make(values.symbol, T) for make in items) for kind, items in makers.items()}
        top = T.Topology(name, made["gear"], made["shaft"], made["axial"], made["mesh"], made["torque"],
                       made["bearing"], made["support"], phasing, made["force"])
        symbols, numbers = numeric_symbols(values)
        return topology_to_lagrangian(top, symbols, numbers, (f"topology file {path}",))

    source = "toml:" + hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return ModelDefinition(name, str(data.get("description", f"topology file {path.name}")), table, build,
                           source=source)
