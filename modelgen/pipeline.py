"""The pipeline in one place: model source -> SymbolicModel -> ReducedModel -> CasadiModel -> loaded functions.

A *model reference* is a built-in name (``modelgen models``), a topology file
(``.toml``) or a Python file (``.py``) that defines ``MODEL``: a
:class:`~modelgen.symbolic.models.ModelDefinition` or a
:class:`~modelgen.symbolic.lagrangian.LagrangianSpec`.
"""

from __future__ import annotations

import hashlib
import importlib.util
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Mapping

import numpy as np

from typing import TYPE_CHECKING

from .catalog import ModelDefinition, get_builtin
from .equilibrium import StaticResult, static_equilibrium
from .process.errors import ModelDefinitionError, SolveError
from .numeric.casadi_model import CasadiModel, build_casadi_model
from .numeric.codegen import LoadedModel, load_compiled, virtual_machine
from .params import ParameterTable, ParameterValues, Value, load_parameter_file
from .process.timings import part

if TYPE_CHECKING:  # SymPy is imported only when a model is derived
    from .symbolic.lagrangian import LagrangianSpec, SymbolicModel
    from .symbolic.reduce import ReducedModel


def resolve_definition(reference: str) -> ModelDefinition:
    """Find a model definition by built-in name or file path."""
    path = Path(reference)
    if reference.endswith(".toml"):
        from .symbolic.topology_file import load_topology_definition

        return load_topology_definition(path)
    if reference.endswith(".py"):
        from .numeric.model_cache import python_definition

        return python_definition(path, _load_python_model)
    return get_builtin(reference)


def _load_python_model(path: Path) -> ModelDefinition:
    if not path.exists():
        raise ModelDefinitionError(f"{path}: no such file")
    spec = importlib.util.spec_from_file_location(f"modelgen_user_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # a user's file can fail in any way; report it in one line
        raise ModelDefinitionError(f"{path}: {type(exc).__name__}: {exc}") from None
    from .symbolic.lagrangian import LagrangianSpec

    model = getattr(module, "MODEL", None)
    if isinstance(model, ModelDefinition):
        return model
    if isinstance(model, LagrangianSpec):
        return definition_from_lagrangian(model)
    raise ModelDefinitionError(f"{path}: define MODEL as a LagrangianSpec or a ModelDefinition")


def definition_from_lagrangian(spec: LagrangianSpec, summary: str = "user Lagrangian model") -> ModelDefinition:
    """Wrap a fixed Lagrangian so its parameter values can still be overridden."""
    from .params import Parameter

    table = ParameterTable(
        tuple(Parameter(s.name, spec.parameter_values[s.name], "", "user parameter") for s in spec.parameters),
        model=spec.name,
    )

    def build(values: ParameterValues) -> LagrangianSpec:
        from dataclasses import replace

        return replace(spec, parameter_values={s.name: float(values[s.name]) for s in spec.parameters})

    return ModelDefinition(spec.name, summary, table, build)


@dataclass(frozen=True)
class Model:
    """One model instance with resolved parameters; each stage is computed once, on demand."""

    definition: ModelDefinition
    values: ParameterValues

    @property
    def name(self) -> str:
        """Name of this model instance, e.g. ``double-mesh-helical-I``."""
        return self.definition.instance_name(self.values)

    @cached_property
    def spec(self) -> LagrangianSpec:
        """The Lagrangian specification built from the definition at these values."""
        with part("load"):
            return self.definition.build(self.values)

    @cached_property
    def symbolic(self) -> SymbolicModel:
        """The derived equations of motion (SymPy, physical coordinates)."""
        from .symbolic.derive import derive

        with part("load"):
            return derive(self.spec)

    @cached_property
    def reduced(self) -> ReducedModel:
        """The equations reduced to independent relative coordinates."""
        from .symbolic.reduce import reduce

        with part("load"):
            return reduce(self.symbolic)

    @cached_property
    def derivation_key(self) -> str | None:
        """Key of the derived equations in the cache (None: this model is derived every time)."""
        from .numeric.model_cache import derivation_key

        return derivation_key(self.definition, self.values)

    def _stage(self, stage: str, build) -> CasadiModel:
        """A numeric model from the derivation cache, or built (from SymPy) and stored there."""
        with part("load"):
            return self._load_stage(stage, build)

    def _load_stage(self, stage: str, build) -> CasadiModel:
        from .numeric import model_cache

        key = self.derivation_key
        if key is not None:
            data = model_cache.load(key, stage)
            model = model_cache.casadi_from_data(data, self.values) if data is not None else None
            if model is not None:
                return model
        model = build()
        if key is not None:
            model_cache.store(key, stage, model_cache.casadi_to_data(model))
        return model

    @cached_property
    def casadi(self) -> CasadiModel:
        """The CasADi functions of the reduced model (from the derived-model cache when there)."""
        return self._stage("casadi", lambda: build_casadi_model(self.reduced, self.name))

    @cached_property
    def mean_casadi(self) -> CasadiModel:
        """Time-averaged model (mean mesh stiffness), clearances kept: for statics."""
        return self._stage("mean", lambda: build_casadi_model(_time_averaged(self.reduced), self.name + "-mean"))

    @cached_property
    def linear_casadi(self) -> CasadiModel:
        """Time-averaged, in-contact model: linear, for natural frequencies and modes."""
        return self._stage("linear", lambda: build_casadi_model(_time_averaged(self.reduced, contact_everywhere=True),
                                                                 self.name + "-linear"))

    @cached_property
    def rigid_body_mode_count(self) -> int:
        """Number of rigid-body modes the reduction removed (from the cache when the model is cached)."""
        from .numeric import model_cache

        key = self.derivation_key
        data = model_cache.load(key, "summary") if key is not None else None
        if data is not None and isinstance(data.get("rigid_body_modes"), int):
            return data["rigid_body_modes"]
        count = len(self.reduced.rigid_body_modes)
        if key is not None:
            model_cache.store(key, "summary", {"format": model_cache.FORMAT, "rigid_body_modes": count})
        return count

    def compiled(self, warn=None) -> LoadedModel:
        """Generated C, compiled and loaded (virtual machine if there is no compiler)."""
        casadi = self.casadi
        with part("setup"):
            return load_compiled(casadi, warn=warn)

    def kernel(self, compiled: bool = True):
        """The model's integration kernel (:mod:`modelgen.numeric.kernel`): compiled C, cached.

        Without a compiler (or with ``compiled=False``) the same algorithms run on the CasADi virtual machine.
        """
        from .numeric.kernel import PythonKernel, build_kernel_functions, load_kernel

        key = "_kernel" if compiled else "_kernel_vm"
        if key not in self.__dict__:
            casadi = self.casadi
            with part("setup"):
                self.__dict__[key] = load_kernel(casadi, identity=self.derivation_key) if compiled else \
                    PythonKernel(build_kernel_functions(casadi))
        return self.__dict__[key]

    def period_maps(self, steps_per_period: int = 200, compiled: bool = True, events: bool = False):
        """RK4 period maps of the scaled model on its kernel (``events``: steps restarted at contact changes)."""
        from .solvers.rk4 import PeriodMaps

        return PeriodMaps(self.kernel(compiled), int(steps_per_period), events=bool(events))

    def static(self) -> StaticResult:
        """Static equilibrium under the period-averaged loads (cached)."""
        if "_static" not in self.__dict__:
            from .numeric.linear_cache import stored_static

            def compute() -> StaticResult:
                mean, linear = virtual_machine(self.mean_casadi), virtual_machine(self.linear_casadi)
                return static_equilibrium(mean, linear, mean.model.parameter_vector(0.0))

            self.__dict__["_static"] = stored_static(self, compute)
        return self.__dict__["_static"]

    def rest_state(self) -> np.ndarray:
        """Scaled state at rest in the static equilibrium (zero if the model has none)."""

        def compute() -> list[float]:
            x = np.zeros(self.casadi.n_states)
            try:
                static = self.static()
            except SolveError:
                return x.tolist()
            x[: self.casadi.n_dof] = static.state / static.length_scale
            return x.tolist()

        if "_rest_state" not in self.__dict__:
            self.__dict__["_rest_state"] = self._at_values("rest_state", compute)
        return np.array(self.__dict__["_rest_state"], dtype=float)

    def _at_values(self, name: str, compute):
        """A small deterministic result at the model's parameter values (JSON), from the derivation cache when it
        is there: the scales and the rest state come from CasADi's virtual machine, which a warm run of the
        compiled kernel would otherwise import and start for them alone (about 30 ms)."""
        from .numeric import model_cache

        key = self.derivation_key
        if key is None:
            return compute()
        parameters = hashlib.sha256(self.casadi.parameter_vector(0.0).tobytes()).hexdigest()[:24]
        value = model_cache.load_value(key, parameters, name)
        if value is None:
            value = compute()
            model_cache.store_value(key, parameters, name, value)
        return value

    def initial_state(self, state=None) -> np.ndarray:
        """A given scaled initial state, checked, or the rest state."""
        if state is None:
            return self.rest_state()
        x = np.asarray(state, dtype=float)
        n = self.casadi.n_states
        if x.shape != (n,):
            raise SolveError(f"initial state needs {n} values ({', '.join(self.casadi.state_names)})")
        return x

    def scales(self) -> tuple[float, float]:
        """(omega_h [rad/s], length scale [m]) at the model's parameter values."""
        if "_scales" not in self.__dict__:
            scales = self._at_values("scales", lambda: list(virtual_machine(self.casadi).scales(
                self.casadi.parameter_vector(0.0))))
            self.__dict__["_scales"] = (float(scales[0]), float(scales[1]))
        return self.__dict__["_scales"]

    def omega_from_hz(self, f_hz: float) -> float:
        """Scaled excitation frequency Omega / omega_h of a mesh frequency in Hz."""
        if not np.isfinite(f_hz) or f_hz <= 0:
            raise SolveError(f"frequencies must be positive, got {f_hz:g} Hz")
        return 2 * np.pi * f_hz / self.scales()[0]

    def hz_from_omega(self, omega: float) -> float:
        """Mesh frequency in Hz of a scaled excitation frequency."""
        return float(omega * self.scales()[0] / (2 * np.pi))

    def with_values(self, overrides: Mapping[str, Value]) -> "Model":
        """The same model definition with some parameter values changed."""
        explicit = dict(self.values.explicit)
        explicit.update(overrides)
        return Model(self.definition, self.definition.table.resolve(explicit))

    def vm(self) -> LoadedModel:
        """The model's functions on CasADi's virtual machine (no compiler needed)."""
        return virtual_machine(self.casadi)

    def parameters(self) -> dict[str, float]:
        """Numeric parameter values by name, as the generated functions take them."""
        return {s.name: self.spec.parameter_values[s.name] for s in self.spec.parameters}


def _time_averaged(reduced, contact_everywhere: bool = False):
    from .symbolic.reduce import time_averaged

    return time_averaged(reduced, contact_everywhere=contact_everywhere)


def load_model(
    reference: str,
    overrides: Mapping[str, Value] | None = None,
    parameter_file: str | Path | None = None,
) -> Model:
    """Resolve a model reference and its parameters (file first, then overrides)."""
    with part("load"):
        definition = resolve_definition(reference)
        merged: dict[str, Value] = {}
        if parameter_file is not None:
            merged.update(load_parameter_file(parameter_file))
        merged.update(overrides or {})
        return Model(definition, definition.table.resolve(merged))
