"""Frequency responses of periodic solutions: one result type for every continuation method.

Harmonic balance and shooting both return a :class:`FrequencyResponse`: the
branch's points (with per-coordinate extremes, stability and the largest
Floquet multiplier), its located events (folds, period doublings, ...) and how
the continuation ended. :func:`package_branch` turns a solver's
:class:`~modelgen.solvers.continuation.Branch` into one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .process.errors import SolveError
from .measures import Band, contact_regime, coordinate_indices, mesh_indices, multivalued_bands
from .numeric.casadi_model import CasadiModel
from .pipeline import Model
from .solvers.continuation import Branch

Coordinates = dict[str, dict[str, float]]
Meshes = dict[str, dict[str, float | str]]
Measures = Callable[[np.ndarray, float, np.ndarray], tuple[Coordinates, Meshes]]


@dataclass(frozen=True)
class ResponsePoint:
    """One point of a frequency response: frequency, per-coordinate extremes and amplitudes, stability, largest Floquet
    multiplier and the solver's unknowns.
    """

    omega: float
    f_hz: float
    parameter: float | None
    coordinates: dict[str, dict[str, float]]
    stable: bool | None
    max_multiplier: float | None
    x: np.ndarray = field(repr=False)
    meshes: dict[str, dict[str, float | str]] = field(default_factory=dict, repr=False)  # force maximum, regime
    error: dict[str, float] | None = None  # a-posteriori error estimate (modelgen.solvers.accuracy)


@dataclass(frozen=True)
class ResponseEvent:
    """A located event of a branch (fold, period doubling, Neimark-Sacker or branch point) with the orbit there;
    ``located`` is False when only its bracket is known.
    """

    kind: str
    omega: float
    f_hz: float
    parameter: float | None
    coordinates: dict[str, dict[str, float]]
    max_multiplier: float | None
    located: bool = True                          # False: the location failed, the event lies in ``bracket``
    bracket: tuple[float, float] | None = None    # the continuation parameter at the ends of its step (Hz or value)
    x: np.ndarray | None = field(default=None, repr=False)  # the solver's unknowns at the event
    error: dict[str, float] | None = None  # a-posteriori error estimate of the orbit there


@dataclass(frozen=True)
class FrequencyResponse:
    """One continuation branch; ``harmonics`` is 0 for shooting, where ``samples`` holds the steps per period."""

    model: str
    harmonics: int
    samples: int
    nu: int
    parameter: str | None
    points: tuple[ResponsePoint, ...]
    events: tuple[ResponseEvent, ...]
    status: str
    message: str
    omega_h: float
    length_scale: float
    solver_branch: Branch | None = field(default=None, repr=False, compare=False)  # as the driver traced it
    tolerance: float | None = None  # the error the discretisation was chosen for (None: not asked)

    @property
    def max_error(self) -> float | None:
        """The largest error estimate over the points and events (None: not estimated)."""
        values = [e.error["error"] for e in (*self.points, *self.events) if e.error is not None]
        return max(values) if values else None

    @property
    def within_tolerance(self) -> bool | None:
        """Whether every estimate is within the tolerance (None: no tolerance or no estimate)."""
        worst = self.max_error
        return None if self.tolerance is None or worst is None else worst <= self.tolerance

    @property
    def interrupted(self) -> bool:
        """Whether a signal stopped the continuation (the branch is partial)."""
        return self.status == "interrupted"

    @property
    def folds(self) -> tuple[ResponseEvent, ...]:
        """The branch's folds (jump points)."""
        return tuple(e for e in self.events if e.kind == "fold")

    @property
    def bifurcations(self) -> tuple[ResponseEvent, ...]:
        """The branch's other events: period doublings, Neimark-Sacker and branch points."""
        return tuple(e for e in self.events if e.kind != "fold")

    def multivalued_bands(self) -> tuple[Band, ...]:
        """Frequency intervals [Hz] where this branch has at least three solutions (between its folds)."""
        if self.parameter is not None:
            raise SolveError("multi-valued bands are defined for frequency responses, not parameter continuation")
        return multivalued_bands(np.array([pt.f_hz for pt in self.points]), np.array([e.f_hz for e in self.folds]))


def coordinate_extremes(outputs: np.ndarray, index: dict[str, int], length: float) -> dict[str, dict[str, float]]:
    """Max, min, mean and amplitude (half the range) of each named coordinate over samples of one orbit, / L."""
    u = outputs[:, list(index.values())] / length
    highest, lowest, mean = u.max(axis=0).tolist(), u.min(axis=0).tolist(), u.mean(axis=0).tolist()
    return {name: {"max": highest[k], "min": lowest[k], "mean": mean[k], "amplitude": (highest[k] - lowest[k]) / 2}
            for k, name in enumerate(index)}


class OrbitMeasures:
    """What a response records of one orbit from samples of the model outputs along it: the extremes of every
    named coordinate (/ L) and, per mesh, the largest elastic force [N] and the contact regime."""

    def __init__(self, model: CasadiModel, length: float):
        self.index, self.meshes, self.length = coordinate_indices(model), mesh_indices(model), length

    def __call__(self, outputs: np.ndarray) -> tuple[Coordinates, Meshes]:
        meshes = {name: {"force_max_n": float(outputs[:, i_force].max()),
                         "regime": contact_regime(outputs[:, i_u], float(outputs[0, i_w]))}
                  for name, i_u, i_force, i_w in self.meshes}
        return coordinate_extremes(outputs, self.index, self.length), meshes


def package_branch(model: Model, branch: Branch, p: np.ndarray, index: int | None, measures: Measures,
                   harmonics: int, samples: int, nu: int, traced: Branch | None = None,
                   accuracy: Callable | None = None, tolerance: float | None = None) -> FrequencyResponse:
    """A solver branch as a frequency response: frequencies in Hz, coordinates measured along each orbit.

    ``index`` is the parameter-vector index of the continuation parameter (None: the frequency);
    ``measures(x, omega, p)`` gives the coordinate extremes and mesh measures of the orbit with unknowns x;
    ``traced`` the branch as the driver returned it, if ``branch`` was trimmed from it (what a resumed run goes
    on from); ``accuracy(x, omega, p)`` the error estimate of an orbit (an ``Accuracy``), if one is wanted.
    """
    omega_h, length = model.scales()

    def error(x, omega, q) -> dict[str, float] | None:
        return None if accuracy is None else accuracy(x, omega, q).as_dict()

    def args(lam: float) -> tuple[float, np.ndarray]:
        q = np.array(p, dtype=float)
        q[0 if index is None else index] = lam
        return float(q[0]), q

    def parameter(lam: float) -> float | None:
        return None if index is None else float(lam)

    points = []
    for pt in branch.points:
        omega, q = args(pt.lam)
        coordinates, meshes = measures(pt.x, omega, q)
        points.append(ResponsePoint(omega, model.hz_from_omega(omega), parameter(pt.lam), coordinates,
                                    pt.stable, pt.max_multiplier, pt.x, meshes, error(pt.x, omega, q)))
    def in_units(lam: float) -> float:
        return model.hz_from_omega(lam) if index is None else float(lam)

    events = []
    for ev in branch.events:
        omega, q = args(ev.point.lam)
        bracket = tuple(sorted(in_units(v) for v in ev.bracket)) if ev.bracket is not None else None
        events.append(ResponseEvent(ev.kind, omega, model.hz_from_omega(omega), parameter(ev.point.lam),
                                    measures(ev.point.x, omega, q)[0], ev.point.max_multiplier, ev.located, bracket,
                                    ev.point.x, error(ev.point.x, omega, q)))
    return FrequencyResponse(
        model=model.name, harmonics=harmonics, samples=samples, nu=nu,
        parameter=None if index is None else model.casadi.parameter_names[index],
        points=tuple(points), events=tuple(events), status=branch.status, message=branch.message,
        omega_h=omega_h, length_scale=length, solver_branch=traced or branch, tolerance=tolerance,
    )
