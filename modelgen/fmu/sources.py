"""The C sources of an FMU: the model's integration kernel, the static equilibrium and the FMI 2.0 glue.

The kernel's unit is the one ``modelgen simulate`` compiles (:func:`modelgen.numeric.kernel.kernel_source`),
byte for byte: right-hand side, outputs, switching functions and the RK4 loop with the contact changes
located (and the variational equations of shooting, which an FMU does not call). One more unit holds CasADi functions of the time-averaged model for the static equilibrium (the
states start there, as ``simulate`` starts) and the FMI functions (``templates/fmi2.c``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Mapping

import numpy as np

from ..equilibrium import coordinate_outputs
from ..process.errors import BuildError
from ..numeric.codegen import generate_c
from ..numeric.kernel import build_kernel_functions, kernel_prefix, kernel_source
from .variables import FIXED, FIXED_INTEGER, FIXED_STRING, FmuLayout

HERE = Path(__file__).parent
TEMPLATE = HERE / "templates" / "fmi2.c"
HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


@dataclass(frozen=True)
class FmuSources:
    """The files of ``sources/`` by name; ``units`` are the C files to compile, in link order."""

    files: Mapping[str, bytes] = field(repr=False)
    units: tuple[str, ...]


def _static_functions(model, prefix: str):
    """SX functions of the static equilibrium (scaled form) and the scales, named ``<prefix>_...``."""
    import casadi as ca

    full, mean, linear = model.casadi, model.mean_casadi, model.linear_casadi
    for other in (mean, linear):
        if other.parameter_names != full.parameter_names or other.n_dof != full.n_dof:
            raise BuildError("the FMU cannot express this model: its time-averaged model has other parameters "
                             "or coordinates than the model itself")
    n = full.n_dof
    p, y = ca.SX.sym("p", len(full.parameter_names)), ca.SX.sym("y", n)
    zero = ca.SX.zeros(n)
    a_linear = linear.function("rhs")(0, ca.vertcat(y, zero), p)[n:]
    K = ca.substitute(ca.jacobian(a_linear, y), y, zero)
    a0 = ca.substitute(a_linear, y, zero)
    a = mean.function("rhs")(0, ca.vertcat(y, zero), p)[n:]
    out = mean.function("outputs")(0, ca.vertcat(y, zero), p)
    names = [o.name for o in mean.outputs]
    coords = coordinate_outputs(SimpleNamespace(model=mean))
    half = {names[i].removeprefix("w_"): i for i, o in enumerate(mean.outputs) if o.kind == "mesh_half_backlash"}
    forces = [i for i, o in enumerate(mean.outputs) if o.kind == "mesh_elastic_force"]
    c = ca.vertcat(*[out[i] for i in coords]) if coords else ca.SX(0, 1)
    w = ca.vertcat(*[out[half[names[i]]] if names[i] in half else ca.SX(0) for i in coords]) if coords \
        else ca.SX(0, 1)
    fe = ca.vertcat(*[out[i] for i in forces]) if forces else ca.SX(0, 1)
    R = ca.jacobian(c, y)
    dense = ca.densify
    functions = [
        ca.Function(f"{prefix}_scales", [p], [dense(full.functions[f"{full.c_name}_scales"](p))]),
        ca.Function(f"{prefix}_linear", [p], [ca.cse(dense(a0)), ca.cse(dense(K))]),
        ca.Function(f"{prefix}_mean", [y, p], [ca.cse(dense(a)), ca.cse(dense(ca.jacobian(a, y)))]),
        ca.Function(f"{prefix}_coordinates", [y, p], [ca.cse(dense(c)), ca.cse(dense(w)), ca.cse(dense(R)),
                                                      ca.cse(dense(fe))]),
    ]
    if half:
        R_value = np.array(functions[3](np.zeros(n), np.array(full.parameter_defaults))[2], dtype=float)
        if R_value.shape[0] < n or np.linalg.matrix_rank(R_value) < n:
            raise BuildError("the FMU cannot express this model: its named coordinates do not determine the "
                             "reduced state, which the static equilibrium needs")
    return functions, len(coords), len(forces), bool(half)


def _renamed(function, name: str):
    """The same SX function under another name."""
    import casadi as ca

    inputs = [ca.SX.sym(function.name_in(i), function.sparsity_in(i)) for i in range(function.n_in())]
    return ca.Function(name, inputs, function.call(inputs))


def _c_list(values, quote: bool = False) -> str:
    if not values:
        return "0" if not quote else '""'
    if quote:
        return ", ".join('"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"' for v in values)
    return ", ".join(str(v) for v in values)


def generate_sources(model, layout: FmuLayout, guid_text: str | None = None) -> FmuSources:
    """All files of ``sources/``; with ``guid_text`` None the GUID placeholder stays (see :func:`with_guid`)."""
    casadi = model.casadi
    kernel = build_kernel_functions(casadi)
    k = kernel_prefix(casadi)
    files: dict[str, bytes] = {f"{k}.c": kernel_source(kernel)}  # as simulate compiles it
    names = [f"{k}.c"]
    prefix = f"{casadi.c_name}_fmu"
    functions, n_coords, n_mesh, has_half = _static_functions(model, prefix)
    functions.append(_renamed(kernel.functions["rhs"], f"{prefix}_rhs"))  # the kernel library has its cores only
    used = functions + [kernel.functions[role] for role in ("out", "switch")]
    glue = generate_c(prefix, functions)[f"{prefix}.c"].decode()
    variables = layout.variables
    replacements = {
        "@MODEL@": casadi.name, "@MI@": layout.identifier, "@K@": k, "@F@": prefix,
        "@GUID@": guid_text or "@GUID@",
        "@NX@": str(casadi.n_states), "@ND@": str(casadi.n_dof), "@NP@": str(len(casadi.parameter_names)),
        "@NOUT@": str(len(casadi.outputs)), "@NSW@": str(casadi.n_switches), "@NCOORD@": str(n_coords),
        "@NMESH@": str(n_mesh), "@HAS_HALF@": "1" if has_half else "0", "@NVR@": str(len(variables)),
        "@FSZ_ARG@": str(max(f.sz_arg() for f in used)), "@FSZ_RES@": str(max(f.sz_res() for f in used)),
        "@FSZ_IW@": str(max(f.sz_iw() for f in used)), "@FSZ_W@": str(max(f.sz_w() for f in used)),
        "@VR_ROLE@": _c_list([v.role for v in variables]), "@VR_INDEX@": _c_list([v.index for v in variables]),
        "@VR_NAME@": _c_list([v.name for v in variables], quote=True),
        "@P_START@": _c_list([repr(float(v)) for v in layout.parameter_start]),
        "@FIXED_REAL@": _c_list([repr(float(v.start)) for v in variables if v.role == FIXED]),
        "@FIXED_INTEGER@": _c_list([int(v.start) for v in variables if v.role == FIXED_INTEGER]),
        "@FIXED_STRING@": _c_list([v.start for v in variables if v.role == FIXED_STRING], quote=True),
        "@F_START@": repr(float(layout.f_mesh_hz)), "@STEPS_START@": str(layout.steps_per_period),
    }
    text = TEMPLATE.read_text()
    for key, value in replacements.items():
        text = text.replace(key, value)
    files[f"{prefix}.c"] = (glue + text).encode()
    names.append(f"{prefix}.c")
    for header in HEADERS:
        files[header] = (HERE / "headers" / header).read_bytes()
    files["Makefile"] = _makefile(layout.identifier, names).encode()
    return FmuSources(files, tuple(names))


def with_guid(sources: FmuSources, guid_text: str) -> FmuSources:
    """The same sources with the GUID filled in (it is a digest of the sources without it)."""
    files = {name: content.replace(b"@GUID@", guid_text.encode()) for name, content in sources.files.items()}
    return FmuSources(files, sources.units)


def _makefile(identifier: str, units: list[str]) -> str:
    return "\n".join([
        f"# Build the FMU's shared library from these sources (written by modelgen):",
        f"#   make && cp {identifier}$(SUFFIX) ../binaries/<platform>/",
        "CC ?= cc",
        "CFLAGS ?= -O2",
        "SUFFIX ?= .so",
        f"SOURCES = {' '.join(units)}",
        "",
        f"{identifier}$(SUFFIX): $(SOURCES)",
        "\t$(CC) $(CFLAGS) -fPIC -fvisibility=hidden -shared -o $@ $(SOURCES) -lm",
        "",
    ])
