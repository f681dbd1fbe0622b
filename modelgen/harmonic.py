"""Frequency responses by harmonic balance and arclength continuation: the API behind ``modelgen hb``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .analysis import Band, coordinate_indices, multivalued_bands
from .errors import SolveError
from .pipeline import Model
from .solvers.continuation import Branch, Settings, continue_branch
from .solvers.hb import HarmonicBalance, build_harmonic_balance, compile_harmonic_balance, from_time_series
from .response import rest_state
from .solvers.integrate import advance
from .solvers.stability import hill_exponents, multipliers_from_exponents

EVENT_KINDS = ("fold", "period-doubling", "neimark-sacker", "branch-point")


class HBProblem:
    """R(X, lam) = 0 with lam the excitation frequency or one named parameter (Omega fixed)."""

    def __init__(self, hb: HarmonicBalance, p: np.ndarray, parameter_index: int | None = None):
        self.hb, self.p, self.index = hb, np.array(p, dtype=float), parameter_index
        self._last = (None, None)  # the corrector, tangent and monitor ask for the same point in turn

    def _args(self, lam: float):
        p = self.p.copy()
        if self.index is None:
            return lam, p
        p[self.index] = lam
        return p[0], p

    def residual(self, x, lam):
        omega, p = self._args(lam)
        return self.hb.residual(x, omega, p)

    def jacobian(self, x, lam):
        key = (np.asarray(x, dtype=float).tobytes(), float(lam))
        if self._last[0] == key:
            return self._last[1]
        omega, p = self._args(lam)
        R, JX, Jw = self.hb.jacobians(x, omega, p)
        result = (R, JX, Jw if self.index is None else self.hb.parameter_jacobian(x, omega, p)[:, self.index])
        self._last = (key, result)
        return result

    def multipliers(self, x, lam) -> np.ndarray:
        omega, p = self._args(lam)
        _, JX, _ = self.jacobian(x, lam)
        delta1 = self.hb.hill_damping(x, omega, p)
        exponents = hill_exponents(JX, delta1, self.hb.n_dof, self.hb.harmonics, omega / self.hb.nu)
        return multipliers_from_exponents(exponents, omega / self.hb.nu)


@dataclass(frozen=True)
class ResponsePoint:
    omega: float
    f_hz: float
    parameter: float | None
    coordinates: dict[str, dict[str, float]]
    stable: bool | None
    max_multiplier: float | None
    x: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class ResponseEvent:
    kind: str
    omega: float
    f_hz: float
    parameter: float | None
    coordinates: dict[str, dict[str, float]]
    max_multiplier: float | None


@dataclass(frozen=True)
class FrequencyResponse:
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

    @property
    def folds(self) -> tuple[ResponseEvent, ...]:
        return tuple(e for e in self.events if e.kind == "fold")

    @property
    def bifurcations(self) -> tuple[ResponseEvent, ...]:
        return tuple(e for e in self.events if e.kind != "fold")

    def multivalued_bands(self) -> tuple[Band, ...]:
        """Frequency intervals [Hz] where this branch has at least three solutions (between its folds)."""
        if self.parameter is not None:
            raise SolveError("multi-valued bands are defined for frequency responses, not parameter continuation")
        return multivalued_bands(np.array([pt.f_hz for pt in self.points]), np.array([e.f_hz for e in self.folds]))


class _Measures:
    """Extremes of every named coordinate over one period, from the Fourier series on a fine grid."""

    def __init__(self, model: Model, hb: HarmonicBalance, samples: int = 128):
        self.model, self.hb = model, hb
        self.theta = 2 * np.pi * np.arange(samples) / samples
        self.outputs = model.casadi.function("outputs").map(samples)
        self.index = coordinate_indices(model.casadi)
        self.length = model.scales()[1]

    def __call__(self, x, omega, p) -> dict[str, dict[str, float]]:
        states = self.hb.states_at(x, omega, self.theta)
        times = self.theta / (omega / self.hb.nu)
        Y = np.array(self.outputs(times[None, :], states.T, p), dtype=float)
        result = {}
        for name, i in self.index.items():
            u = Y[i] / self.length
            result[name] = {"max": float(u.max()), "min": float(u.min()), "mean": float(u.mean()),
                            "amplitude": float((u.max() - u.min()) / 2)}
        return result


def starting_guess(model: Model, hb: HarmonicBalance, omega: float, p: np.ndarray, settle: int = 400,
                   steps: int | None = None) -> np.ndarray:
    """HB unknowns from the steady state reached by time integration (period nu)."""
    steps = steps or max(400, 4 * hb.samples)
    maps = model.period_maps(steps)
    q = np.array(p, dtype=float)
    q[0] = omega
    x = advance(maps, rest_state(model), q, settle)
    samples = []
    for _ in range(hb.nu):
        _, X, _ = maps.trajectory(x, q)
        samples.append(X[:-1])
        x = X[-1]
    return from_time_series(np.vstack(samples), model.casadi.n_dof, hb.harmonics)


def harmonic_balance(model: Model, harmonics: int, samples: int | None = None, nu: int = 1,
                     compiled: bool = True) -> HarmonicBalance:
    key = (int(harmonics), samples, int(nu), compiled)
    cache = model.__dict__.setdefault("_harmonic_balance", {})
    if key not in cache:
        hb = build_harmonic_balance(model.casadi, harmonics, samples, nu)
        cache[key] = compile_harmonic_balance(hb) if compiled else hb
    return cache[key]


def frequency_response(model: Model, omega_min: float, omega_max: float, harmonics: int = 10,
                       samples: int | None = None, nu: int = 1, ds: float | None = None,
                       ds_max: float | None = None,
                       max_steps: int = 5000, direction: str = "up", stability: bool = True,
                       progress: Callable[[int, float], None] | None = None,
                       start: np.ndarray | None = None, compiled: bool = True) -> FrequencyResponse:
    """HB branch in the scaled excitation frequency from omega_min to omega_max (or back)."""
    if not (np.isfinite(omega_min) and np.isfinite(omega_max)) or omega_min <= 0 or omega_min >= omega_max:
        raise SolveError(f"need 0 < omega_min < omega_max, got {omega_min:g}, {omega_max:g}")
    hb = harmonic_balance(model, harmonics, samples, nu, compiled)
    p = model.casadi.parameter_vector(omega_min)
    lam0 = omega_min if direction == "up" else omega_max
    x0 = start if start is not None else starting_guess(model, hb, lam0, p)
    problem = HBProblem(hb, p)
    ds_max = ds_max if ds_max is not None else default_step(omega_min, omega_max)
    ds = min(ds if ds is not None else ds_max, ds_max)
    settings = Settings(lam_min=omega_min, lam_max=omega_max, ds=ds, ds_max=ds_max, max_steps=max_steps)
    branch = continue_branch(problem, x0, lam0, settings, 1 if direction == "up" else -1,
                             problem.multipliers if stability else None, progress)
    return _package(model, hb, branch, p, None)


def parameter_response(model: Model, name: str, value_min: float, value_max: float, omega: float,
                       harmonics: int = 10, samples: int | None = None, nu: int = 1, ds: float = 0.03,
                       ds_max: float = 0.03, max_steps: int = 5000, stability: bool = True,
                       progress=None, compiled: bool = True) -> FrequencyResponse:
    """HB branch in one named parameter at a fixed scaled excitation frequency."""
    names = model.casadi.parameter_names
    if name not in names[1:]:
        raise SolveError(f"'{name}' is not a numeric parameter of {model.name} (have {', '.join(names[1:])})")
    if not value_min < value_max:
        raise SolveError(f"need {name} min < max, got {value_min:g}, {value_max:g}")
    index = names.index(name)
    hb = harmonic_balance(model, harmonics, samples, nu, compiled)
    p = model.casadi.parameter_vector(omega, {name: value_min})
    scale = max(abs(value_min), abs(value_max))
    # Start from the steady state of the model at value_min.
    start_model = load_model_like(model, {name: value_min})
    x0 = starting_guess(start_model, harmonic_balance(start_model, harmonics, samples, nu, compiled), omega, p)
    problem = HBProblem(hb, p, index)
    settings = Settings(lam_min=value_min, lam_max=value_max, ds=min(ds, ds_max), ds_max=ds_max, max_steps=max_steps,
                        lam_scale=scale)
    branch = continue_branch(problem, x0, value_min, settings, 1, problem.multipliers if stability else None,
                             progress)
    return _package(model, hb, branch, p, index)


def default_step(lam_min: float, lam_max: float) -> float:
    """Largest arclength step: 0.03 (scaled units), or a hundredth of a narrower range for a smooth figure."""
    return min(0.03, (lam_max - lam_min) / 100)


def load_model_like(model: Model, overrides: dict) -> Model:
    """The same model definition with some parameter values changed."""
    explicit = dict(model.values.explicit)
    explicit.update(overrides)
    return Model(model.definition, model.definition.table.resolve(explicit))


def _package(model: Model, hb: HarmonicBalance, branch: Branch, p, index) -> FrequencyResponse:
    measures = _Measures(model, hb)
    omega_h, length = model.scales()

    def args(lam):
        q = np.array(p, dtype=float)
        if index is None:
            q[0] = lam
        else:
            q[index] = lam
        return q[0], q

    points = []
    for pt in branch.points:
        omega, q = args(pt.lam)
        points.append(ResponsePoint(
            omega=float(omega), f_hz=float(omega * omega_h / (2 * np.pi)),
            parameter=None if index is None else float(pt.lam), coordinates=measures(pt.x, omega, q),
            stable=pt.stable, max_multiplier=pt.max_multiplier, x=pt.x,
        ))
    events = []
    for ev in branch.events:
        omega, q = args(ev.point.lam)
        events.append(ResponseEvent(
            kind=ev.kind, omega=float(omega), f_hz=float(omega * omega_h / (2 * np.pi)),
            parameter=None if index is None else float(ev.point.lam), coordinates=measures(ev.point.x, omega, q),
            max_multiplier=ev.point.max_multiplier,
        ))
    return FrequencyResponse(
        model=model.name, harmonics=hb.harmonics, samples=hb.samples, nu=hb.nu,
        parameter=None if index is None else model.casadi.parameter_names[index],
        points=tuple(points), events=tuple(events), status=branch.status, message=branch.message,
        omega_h=omega_h, length_scale=length,
    )
