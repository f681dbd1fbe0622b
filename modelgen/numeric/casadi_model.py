"""CasADi SX graphs of a reduced model: right-hand side, Jacobians, outputs.

Two forms share one graph. The SI form has state x = [y; y'] in SI units, time
t in seconds and p = [Omega (rad/s), parameters...]. The scaled form (the
paper's dimensionless equations) has tau = omega_h t, x_bar = x / L (rates by
L omega_h) and p_bar = [Omega / omega_h, parameters...]; its outputs are SI.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # SymPy is needed to build a model, not to use one (and CasADi not for a compiled one)
    import casadi as ca
    import sympy as sp

    from ..symbolic.reduce import ReducedModel

FORMS = ("scaled", "si")
FUNCTION_ROLES = ("rhs", "jac_x", "jac_p", "jac_t", "outputs")


@dataclass(frozen=True)
class OutputInfo:
    """One output of a model's ``outputs`` function: its name, kind (mesh, shaft, rate, ...), unit and description."""

    name: str
    kind: str
    unit: str
    description: str = ""


@dataclass(frozen=True)
class CasadiModel:
    """Numeric model: CasADi functions plus the metadata that explains their arguments."""

    name: str
    c_name: str
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    parameter_names: tuple[str, ...]
    parameter_defaults: tuple[float, ...]
    outputs: tuple[OutputInfo, ...]
    functions: Mapping[str, ca.Function] = field(repr=False)
    has_scaling: bool = True
    switch_names: tuple[str, ...] = ()
    discontinuous: bool = False

    @property
    def n_switches(self) -> int:
        """Number of switching functions (two per clearance: contact on either flank)."""
        return len(self.switch_names)

    @property
    def n_states(self) -> int:
        """Number of states (coordinates and their rates)."""
        return len(self.state_names)

    @property
    def n_dof(self) -> int:
        """Number of independent coordinates (half the states)."""
        return len(self.state_names) // 2

    def function_name(self, role: str, form: str = "scaled") -> str:
        """Name of the generated function of ``role`` (``rhs``, ``jac_x``, ...) in the ``scaled`` or ``si`` form."""
        suffix = "" if form == "scaled" else "_si"
        return f"{self.c_name}_{role}{suffix}"

    def function(self, role: str, form: str = "scaled") -> ca.Function:
        """The CasADi function of ``role`` in the ``scaled`` or ``si`` form."""
        return self.functions[self.function_name(role, form)]

    def parameter_vector(self, omega: float, values: Mapping[str, float] | None = None) -> np.ndarray:
        """p = [Omega, parameters...] with defaults for parameters not given."""
        p = np.array(self.parameter_defaults, dtype=float)
        p[0] = omega
        for name, value in (values or {}).items():
            p[self.parameter_names.index(name)] = float(value)
        return p

    def output_index(self, name: str) -> int:
        """Position of the output ``name`` in the outputs vector."""
        return [o.name for o in self.outputs].index(name)


def c_identifier(name: str) -> str:
    """A C identifier made from a model name: characters other than letters, digits and ``_`` become ``_``, a leading
    digit gets ``m_``.
    """
    ident = re.sub(r"[^0-9A-Za-z_]", "_", name)
    return ident if not ident[0].isdigit() else f"m_{ident}"


def build_casadi_model(reduced: "ReducedModel", instance_name: str | None = None) -> CasadiModel:
    """Convert a reduced model into SX functions in both forms."""
    import casadi as ca

    from .to_casadi import SympyToCasadi

    spec = reduced.spec
    name = instance_name or reduced.name
    prefix = c_identifier(name)
    n = reduced.dimension()
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 2 * n)
    params = list(spec.parameters)
    p = ca.SX.sym("p", 1 + len(params))
    symbols = {spec.time: t, spec.omega: p[0]}
    symbols.update({s: x[i] for i, s in enumerate(reduced.states)})
    symbols.update({s: x[n + i] for i, s in enumerate(reduced.rates)})
    symbols.update({s: p[1 + i] for i, s in enumerate(params)})
    convert = SympyToCasadi(symbols, dict(spec.definitions), parameters=set(params) | {spec.omega})

    accel = convert.vector(reduced.accelerations)
    rhs_si = ca.vertcat(x[n:], accel)
    info, exprs = [], []
    for item in reduced.coordinates:
        info.append(OutputInfo(item.name, item.kind, item.unit, item.description))
        exprs.append(item.expr)
    for item in reduced.coordinate_rates:
        info.append(OutputInfo(item.name, item.kind, item.unit, item.description))
        exprs.append(item.expr)
    for item in reduced.outputs:
        info.append(OutputInfo(item.name, item.kind, item.unit, item.description))
        exprs.append(item.expr)
    out_si = convert.vector(exprs)
    omega_h = convert(spec.scaling.time_scale)
    length = convert(spec.scaling.length_scale)

    names = ["t", "x", "p"]
    fns: dict[str, ca.Function] = {}

    def add(role: str, form: str, expr) -> None:
        fname = f"{prefix}_{role}" + ("" if form == "scaled" else "_si")
        fns[fname] = ca.Function(fname, [t, x, p], [ca.cse(expr)], names, [role])

    add("rhs", "si", rhs_si)
    add("jac_x", "si", ca.jacobian(rhs_si, x))
    add("jac_p", "si", ca.jacobian(rhs_si, p))
    add("jac_t", "si", ca.jacobian(rhs_si, t))
    add("outputs", "si", out_si)

    scaled_accel, scaled_outputs, scaled_symbols, scaled = _scaled_equations(reduced, exprs)
    symbols = {scaled_symbols[0]: t, scaled_symbols[1]: p[0]}
    symbols.update({s: x[i] for i, s in enumerate(scaled_symbols[2])})
    symbols.update({s: p[1 + i] for i, s in enumerate(params)})
    convert_scaled = SympyToCasadi(symbols, parameters=set(params) | {scaled_symbols[1]})
    rhs_scaled = ca.vertcat(x[n:], convert_scaled.vector(scaled_accel))
    add("rhs", "scaled", rhs_scaled)
    add("jac_x", "scaled", ca.jacobian(rhs_scaled, x))
    add("jac_p", "scaled", ca.jacobian(rhs_scaled, p))
    add("jac_t", "scaled", ca.jacobian(rhs_scaled, t))
    add("outputs", "scaled", convert_scaled.vector(scaled_outputs))
    scales = f"{prefix}_scales"
    fns[scales] = ca.Function(scales, [p], [ca.vertcat(omega_h, length)], ["p"], ["scales"])
    switch_names, switch_exprs, mode_accel, indicators, discontinuous = _switching_functions(
        reduced, scaled, scaled_accel)
    fns[f"{prefix}_switch"] = ca.Function(f"{prefix}_switch", [x, p],
                                          [ca.cse(convert_scaled.vector(switch_exprs))], ["x", "p"], ["s"])
    m = ca.SX.sym("m", len(indicators))
    convert_mode = SympyToCasadi({**symbols, **{ind: m[i] for i, ind in enumerate(indicators)}},
                                 parameters=set(params) | {scaled_symbols[1]})
    fns[f"{prefix}_rhs_mode"] = ca.Function(f"{prefix}_rhs_mode", [t, x, p, m],
                                            [ca.cse(ca.vertcat(x[n:], convert_mode.vector(mode_accel)))],
                                            ["t", "x", "p", "m"], ["rhs"])

    defaults = [1.0] + [float(spec.parameter_values[s.name]) for s in params]
    state_names = tuple(reduced.state_names) + tuple(f"{s}_dot" for s in reduced.state_names)
    return CasadiModel(
        name=name,
        c_name=prefix,
        state_names=state_names,
        state_units=tuple(reduced.state_units) + tuple(f"{u}/s" if u else "" for u in reduced.state_units),
        parameter_names=("Omega",) + tuple(s.name for s in params),
        parameter_defaults=tuple(defaults),
        outputs=tuple(info),
        functions=MappingProxyType(fns),
        has_scaling=not spec.scaling.is_identity,
        switch_names=switch_names,
        discontinuous=discontinuous,
    )


def _switching_functions(reduced: "ReducedModel", scaled, scaled_accel) -> tuple[tuple[str, ...], list, list, bool]:
    """Where the clearance laws switch, and the accelerations of each smooth piece.

    For every Backlash or Contact(u, w) the switching functions are (u - w) / L
    and (u + w) / L. Between their zero crossings the right-hand side is smooth,
    so integrators restart their steps and harmonic balance splits its integrals
    there. The mode-wise accelerations take indicators m_i = [s_i > 0] as inputs
    in place of the clearance laws (Backlash = (u - w) m_a + (u + w) (1 - m_b)),
    which extends each smooth piece across its switching surfaces: the RK4
    stages of a step that ends on a switching surface stay on one piece.
    ``discontinuous`` is True if a Contact indicator (damping only in contact)
    makes the right-hand side jump, not only its slope.

    Returns (names, switching functions, mode-wise accelerations with the
    indicator symbols ``m_0, m_1, ...``, discontinuous), all in the scaled form.
    """
    import sympy as sp

    from ..symbolic.functions import Backlash, Contact, Stop

    spec = reduced.spec
    definitions = dict(spec.definitions)
    atoms, stop_atoms = set(), set()
    for a in reduced.accelerations:
        expanded = sp.sympify(a).xreplace(definitions)
        atoms |= expanded.atoms(Backlash, Contact)
        stop_atoms |= expanded.atoms(Stop)
    atoms = {a for a in atoms if not a.args[1].is_zero}
    clearances = sorted({(sp.sstr(a.args[0]), sp.sstr(a.args[1])): (a.args[0], a.args[1]) for a in atoms}.items())
    stops = sorted({(sp.sstr(a.args[0]), sp.sstr(a.args[1])): (a.args[0], a.args[1]) for a in stop_atoms}.items())
    length = spec.scaling.length_scale
    names, exprs, replacements = [], [], {}
    count = 2 * len(clearances) + len(stops)
    indicators = sp.symbols(f"m_0:{count}", real=True) if count else ()
    for k, ((u_text, _), (u, w)) in enumerate(clearances):
        names += [f"{u_text} = +w", f"{u_text} = -w"]
        exprs += [scaled((u - w) / length), scaled((u + w) / length)]
        m_a, m_b = indicators[2 * k], indicators[2 * k + 1]
        u_s, w_s = scaled(u), scaled(w)
        replacements[scaled(Backlash(u, w))] = (u_s - w_s) * m_a + (u_s + w_s) * (1 - m_b)
        replacements[scaled(Contact(u, w))] = m_a + (1 - m_b)
    for k, ((u_text, w_text), (u, w)) in enumerate(stops):  # a one-sided stop switches once: u - w
        names.append(f"{u_text} = {w_text} (stop)")
        exprs.append(scaled((u - w) / length))
        replacements[scaled(Stop(u, w))] = (scaled(u) - scaled(w)) * indicators[2 * len(clearances) + k]
    mode_accel = [a.xreplace(replacements) for a in scaled_accel]
    leftover = set().union(*(a.atoms(Backlash, Contact, Stop) for a in mode_accel)) if mode_accel else set()
    if any(isinstance(a, Stop) or not a.args[1].is_zero for a in leftover):
        raise ValueError("internal: a clearance law was not replaced in the mode-wise accelerations")
    discontinuous = any(isinstance(a, Contact) for a in atoms)
    return tuple(names), exprs, mode_accel, indicators, discontinuous


def _scaled_equations(reduced: "ReducedModel", outputs: "list[sp.Expr]"):
    """Accelerations and outputs in tau = omega_h t, x / L, Omega / omega_h, written in SymPy.

    Substituting before conversion lets each term's parameter factors (now
    including the scales) form one hoistable coefficient.
    """
    import sympy as sp

    spec = reduced.spec
    omega_h, length = spec.scaling.time_scale, spec.scaling.length_scale
    tau, omega_bar = sp.Symbol("tau", real=True), sp.Symbol("Omega_bar", positive=True)
    states = [sp.Symbol(f"{s.name}_bar", real=True) for s in reduced.states + reduced.rates]
    n = reduced.dimension()
    mapping = {spec.time: tau / omega_h, spec.omega: omega_bar * omega_h}
    mapping.update({s: length * states[i] for i, s in enumerate(reduced.states)})
    mapping.update({s: length * omega_h * states[n + i] for i, s in enumerate(reduced.rates)})
    definitions = dict(spec.definitions)

    def scaled(expr: sp.Expr) -> sp.Expr:
        return sp.sympify(expr).xreplace(definitions).xreplace(mapping)

    accel = [
        sp.Add(*[scaled(term) / (length * omega_h**2) for term in sp.Add.make_args(a)])
        for a in reduced.accelerations
    ]
    return accel, [scaled(o) for o in outputs], (tau, omega_bar, states), scaled


def all_function_names(model: CasadiModel) -> list[str]:
    """Names in a fixed order (the order of the generated C file)."""
    names = [model.function_name(role, form) for form in FORMS for role in FUNCTION_ROLES]
    return names + [f"{model.c_name}_scales"]
