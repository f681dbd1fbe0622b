"""The variables of an FMU of one model instance: names, causality, units, start values, C roles.

The continuous states are the model's reduced coordinates and their rates in SI units, named as
``modelgen derive`` prints them (``u1``, ..., ``u1_dot``, ...), with derivatives ``der(u1)``, ... Every real
parameter that is an input of the generated functions is a tunable parameter (a torque, described as one, is
an input instead); a parameter that follows another one (``k_mesh_1`` follows ``k_mesh`` unless set) is a
calculated parameter; a structural parameter (a choice, an integer, a real the equations of this instance do
not contain) keeps its exported value, because changing it needs a new derivation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ..process.errors import BuildError

# roles of Real variables on the C side (fmu.c): what the value reference reads or writes
STATE, DERIVATIVE, OUTPUT, PARAMETER, FREQUENCY, CALCULATED, FIXED, STATIC_FORCE = range(8)
# roles of the other types
STEPS, EVENTS, FIXED_INTEGER, FIXED_STRING = range(8, 12)

DEFAULT_STEPS_PER_PERIOD = 200


@dataclass(frozen=True)
class Variable:
    """One ScalarVariable of ``modelDescription.xml`` and its role in the C glue.

    ``role`` and ``index`` tell the C code where the value lives: the state or output index, the position in
    the parameter vector ``p`` of the generated functions, or the position in a table of fixed values.
    ``derivative`` is the 1-based index of the state a derivative belongs to.
    """

    name: str
    type: str
    reference: int
    causality: str
    variability: str
    initial: str | None
    start: float | int | bool | str | None
    unit: str
    description: str
    role: int
    index: int
    derivative: int | None = None
    nominal: float | None = None


@dataclass(frozen=True)
class FmuLayout:
    """All variables of the FMU (in value-reference order, which is their order in the description)."""

    model_name: str
    identifier: str
    variables: tuple[Variable, ...]
    n_states: int
    n_event_indicators: int
    parameter_start: tuple[float, ...]
    f_mesh_hz: float
    steps_per_period: int

    def index_of(self, variable: Variable) -> int:
        """1-based index in ModelVariables (ModelStructure refers to variables by it)."""
        return variable.reference + 1

    @property
    def outputs(self) -> list[Variable]:
        """The FMU's output variables."""
        return [v for v in self.variables if v.causality == "output"]


def _is_torque(parameter) -> bool:
    return parameter.unit.replace("*", " ") in ("N m", "Nm") and "torque" in parameter.description.lower()


def _derivative_unit(unit: str) -> str:
    if not unit:
        return ""
    return unit[:-2] + "/s^2" if unit.endswith("/s") else unit + "/s"


def build_layout(model, f_mesh_hz: float | None = None,
                 steps_per_period: int = DEFAULT_STEPS_PER_PERIOD) -> FmuLayout:
    """The variables of the FMU of ``model`` (a :class:`modelgen.pipeline.Model`).

    ``f_mesh_hz``: start value of the mesh frequency (default: Omega = omega_h, the model's own default);
    ``steps_per_period``: start value of the Co-Simulation inner step (RK4 steps per excitation period).
    """
    casadi = model.casadi
    omega_h, length = model.scales()
    if f_mesh_hz is None:
        f_mesh_hz = omega_h / (2 * math.pi)
    if not math.isfinite(f_mesh_hz) or f_mesh_hz <= 0:
        raise BuildError(f"the mesh frequency must be positive, got {f_mesh_hz:g} Hz")
    if int(steps_per_period) != steps_per_period or steps_per_period < 1:
        raise BuildError(f"steps per period must be a positive integer, got {steps_per_period}")
    table = model.definition.table
    values = model.values
    n = casadi.n_states
    n_dof = casadi.n_dof
    variables: list[Variable] = []

    def add(**fields) -> Variable:
        variable = Variable(reference=len(variables), **fields)
        variables.append(variable)
        return variable

    output_kinds = {o.name: o for o in casadi.outputs}
    for i, name in enumerate(casadi.state_names):
        info = output_kinds.get(name)
        is_mesh = info is not None and info.kind == "mesh"
        add(name=name, type="Real", causality="output" if is_mesh else "local", variability="continuous",
            initial="calculated", start=None, unit=casadi.state_units[i],
            description=(info.description if info and info.description else
                         f"rate of {name.removesuffix('_dot')}" if i >= n_dof else "reduced coordinate"),
            role=STATE, index=i, nominal=length if i < n_dof else length * omega_h)
    for i, name in enumerate(casadi.state_names):
        add(name=f"der({name})", type="Real", causality="local", variability="continuous", initial=None,
            start=None, unit=_derivative_unit(casadi.state_units[i]), description="", role=DERIVATIVE, index=i,
            derivative=i + 1)
    states = set(casadi.state_names)
    for k, info in enumerate(casadi.outputs):
        if info.name in states:
            continue
        add(name=info.name, type="Real", causality="output", variability="continuous", initial="calculated",
            start=None, unit=info.unit, description=info.description, role=OUTPUT, index=k)
    add(name="f_mesh_hz", type="Real", causality="parameter", variability="tunable", initial="exact",
        start=float(f_mesh_hz), unit="Hz" if casadi.has_scaling else "",
        description="mesh (excitation) frequency: Omega = 2 pi f_mesh_hz, excitation phase Omega t (a change "
                    "during a run moves the phase with it)", role=FREQUENCY, index=0)

    p_index = {name: i for i, name in enumerate(casadi.parameter_names)}
    start = list(float(v) for v in casadi.parameter_defaults)
    start[0] = 0.0
    seen = set()
    for parameter in table:
        name = parameter.name
        if name in p_index and values.symbol_name(name) == name:
            value = float(values[name])
            start[p_index[name]] = value
            seen.add(name)
            torque = _is_torque(parameter)
            add(name=name, type="Real", causality="input" if torque else "parameter",
                variability="continuous" if torque else "tunable", initial=None if torque else "exact",
                start=value, unit=parameter.unit, description=parameter.description, role=PARAMETER,
                index=p_index[name])
    for name in casadi.parameter_names[1:]:  # inputs of the functions that the table does not declare
        if name not in seen and name not in table:
            add(name=name, type="Real", causality="parameter", variability="tunable", initial="exact",
                start=start[p_index[name]], unit="", description="model parameter", role=PARAMETER,
                index=p_index[name])
    fixed_reals: list[float] = []
    fixed_integers: list[int] = []
    fixed_strings: list[str] = []
    calculated, fixed = [], []
    for parameter in table:
        name = parameter.name
        if name in seen:
            continue
        parent = values.symbol_name(name)
        if parameter.kind == "real" and parent != name and parent in p_index:
            calculated.append((parameter, parent))
        else:
            fixed.append(parameter)
    for parameter, parent in calculated:
        add(name=parameter.name, type="Real", causality="calculatedParameter", variability="tunable",
            initial="calculated", start=None, unit=parameter.unit,
            description=f"{parameter.description}; equals {parent} (export with --set {parameter.name}=... "
                        "to make it a parameter of its own)",
            role=CALCULATED, index=p_index[parent])
    if any(o.kind == "mesh_elastic_force" for o in casadi.outputs):
        add(name="F_static_nominal", type="Real", causality="local", variability="fixed", initial="calculated",
            start=None, unit="N",
            description="nominal static mesh force at initialization (total static mesh load / number of "
                        "meshes): the dynamic factor of a mesh is max Fe_<mesh> / F_static_nominal",
            role=STATIC_FORCE, index=0)
    add(name="steps_per_period", type="Integer", causality="parameter", variability="tunable", initial="exact",
        start=int(steps_per_period), unit="",
        description="Co-Simulation: RK4 steps per excitation period (the inner step is 1 / (f_mesh_hz "
                    "steps_per_period)), as modelgen simulate --steps-per-period",
        role=STEPS, index=0)
    add(name="events", type="Boolean", causality="parameter", variability="tunable", initial="exact", start=True,
        unit="", description="Co-Simulation: locate every contact change inside a step and restart the step "
                             "there, as modelgen simulate --events",
        role=EVENTS, index=0)
    note = " (structural: fixed at export; re-export with --set to change it)"
    for parameter in fixed:
        value = values[parameter.name]
        if parameter.kind == "choice":
            add(name=parameter.name, type="String", causality="parameter", variability="fixed", initial="exact",
                start=str(value), unit="", description=parameter.description + note, role=FIXED_STRING,
                index=len(fixed_strings))
            fixed_strings.append(str(value))
        elif parameter.kind == "int":
            add(name=parameter.name, type="Integer", causality="parameter", variability="fixed", initial="exact",
                start=int(value), unit="", description=parameter.description + note, role=FIXED_INTEGER,
                index=len(fixed_integers))
            fixed_integers.append(int(value))
        else:
            add(name=parameter.name, type="Real", causality="parameter", variability="fixed", initial="exact",
                start=float(value), unit=parameter.unit,
                description=parameter.description + " (fixed at export: not an input of the generated equations; "
                                                     "export again with --set to change it)",
                role=FIXED, index=len(fixed_reals))
            fixed_reals.append(float(value))
    # a parameter named like a coordinate or output (the teeth count z1 beside the axial coordinate z1) is
    # exported as parameters.<name>
    taken = {v.name for v in variables if v.role in (STATE, DERIVATIVE, OUTPUT)}
    variables = [replace(v, name=f"parameters.{v.name}",
                         description=f"{v.description} (the model's parameter {v.name}; renamed: a coordinate "
                                     "or output has its name)")
                 if v.role not in (STATE, DERIVATIVE, OUTPUT) and v.name in taken else v for v in variables]
    names = [v.name for v in variables]
    duplicates = sorted({x for x in names if names.count(x) > 1})
    if duplicates:
        raise BuildError(f"the FMU cannot name its variables: {', '.join(duplicates)} is both a parameter and a "
                         "coordinate or output of the model")
    return FmuLayout(model.name, casadi.c_name, tuple(variables), n, casadi.n_switches, tuple(start),
                     float(f_mesh_hz), int(steps_per_period))
