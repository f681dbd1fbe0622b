"""Dynamic factors and load share of every mesh over load cases and frequencies: the API behind ``modelgen loadshare``.

A composite analysis: one steady response (:func:`~modelgen.analyses.steady.simulate`)
per load case and mesh frequency.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

from ..process import interrupt
from ..numeric.casadi_model import CasadiModel
from ..params import Value
from ..pipeline import load_model
from ..solvers.integrate import IntegrationSettings
from .steady import SimulationResult, simulate


@dataclass(frozen=True)
class LoadShareRow:
    """One mesh at one case and mesh frequency: contact regime, largest dynamic factor and static and dynamic load
    share.
    """

    case: str
    f_mesh_hz: float
    mesh: str
    regime: str
    dynamic_factor_max: float
    static_share: float
    share_mean: float
    share_min: float
    share_max: float


@dataclass(frozen=True)
class LoadShareResult:
    """What :func:`load_sharing` returns: one row per (case, frequency, mesh) and the simulations they were read from.
    """

    model: str
    rows: tuple[LoadShareRow, ...]
    simulations: Mapping[tuple[str, float], tuple[SimulationResult, CasadiModel]]  # with the model that made it
    models: tuple = ()                 # the model instance of each case (pipeline.Model)
    interrupted: str | None = None     # why a signal stopped it before every (case, frequency) was done


def load_sharing(reference: str, cases: Sequence[str], f_hz: Sequence[float],
                 overrides: Mapping[str, Value] | None = None, parameter_file: str | Path | None = None,
                 settings: IntegrationSettings = IntegrationSettings(),
                 stop: Callable[[], str | None] = interrupt.reason) -> LoadShareResult:
    """Steady response of each load case (the model's ``case`` parameter) at each mesh frequency.

    ``stop()`` is asked before every simulation; a reason ends the run with the rows finished so far.
    """
    rows, simulations, models = [], {}, []
    for case in cases:
        model = load_model(reference, {**(overrides or {}), "case": case}, parameter_file)
        models.append(model)
        for f in f_hz:
            why = stop()
            if why:
                return LoadShareResult(reference, tuple(rows), simulations, tuple(models), why)
            result = simulate(model, f_hz=f, settings=settings)
            simulations[(case, f)] = (result, model.casadi)
            for m in result.summary.meshes:
                rows.append(LoadShareRow(case, f, m.name, m.regime, m.dynamic_factor_max, m.static_share,
                                         m.share_mean, m.share_min, m.share_max))
            interrupt.keep()
    return LoadShareResult(reference, tuple(rows), simulations, tuple(models))
