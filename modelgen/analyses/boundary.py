"""Where the jumps live: fold and period-doubling curves in (frequency, parameter), the API behind ``modelgen boundary``.

A composite analysis: frequency responses (harmonic balance or shooting) at
the starting value of the parameter and at both ends of its range find the
folds and period doublings; each not yet on a traced curve is continued in the
parameter as a curve of the minimally augmented system
(:mod:`modelgen.solvers.bifurcation`), folds on the chosen discretisation,
period doublings by shooting. Cusps are the turning points of
fold curves in the parameter, where two curves meet and the multi-valued band
is born or dies; a period-doubling curve turns at the tip of its
parametric-resonance tongue. The multi-valued band at each parameter value is
read off the fold curves: the fold frequencies there, sorted, bound the band
in pairs (the band lies between the two folds of one jump).

A signal (see :mod:`modelgen.process.interrupt`) stops a boundary at the next
continuation point: the frequency responses and curves finished so far are
kept, with a record (:meth:`BoundaryResult.resume_record`) that
``resume=`` goes on from. A resumed boundary replays the same decisions: a
stored frequency response is taken as it is (an interrupted one continued
from its last point, bit for bit), a stored curve taken instead of traced,
and a curve that was interrupted is traced again from its start (its
bordering vectors change along the curve, so it cannot go on from the middle).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from ..process import interrupt
from ..process.errors import ModelgenError, SolveError
from ..pipeline import Model
from ..responses import FrequencyResponse
from ..solvers.bifurcation import BifurcationCurve
from ..solvers.continuation import Branch, Settings, continue_branch
from ..solvers.hb import HBTwoParameter
from ..solvers.shooting import ShootingTwoParameter
from .hb import frequency_response, harmonic_balance, time_scale
from .shooting import shooting_for, shooting_response

METHODS = ("hb", "shoot")


@dataclass(frozen=True)
class CurvePoint:
    """One point of a fold or period-doubling curve: frequency, scaled frequency, parameter value and the curve's slope
    d f_hz / d value there.
    """

    f_hz: float
    omega: float
    value: float
    slope: float = np.nan  # d f_hz / d value along the curve (from its tangent; infinite at a turning point)


@dataclass(frozen=True)
class Turn:
    """A turning point of a curve in the parameter: a cusp (fold curves) or a tongue tip (period doubling)."""

    kind: str
    f_hz: float
    omega: float
    value: float
    located: bool = True


@dataclass(frozen=True)
class Curve:
    """One traced curve in (frequency, parameter): its kind, the method that traced it, its points, turning points and
    how the tracing ended.
    """

    kind: str          # "fold" or "period-doubling"
    method: str        # the discretisation that traced it: "hb" or "shoot"
    start_hz: float
    points: tuple[CurvePoint, ...]
    turns: tuple[Turn, ...]
    status: str
    message: str
    period: int = 1    # the orbit's period in excitation periods (2: a fold of a period-doubled branch)

    def frequencies_at(self, value: float) -> list[float]:
        """Frequencies [Hz] where the curve crosses a parameter value: cubic Hermite interpolation between its
        points with the slopes of the curve's tangent (linear next to a turning point)."""
        q = np.array([pt.value for pt in self.points])
        f = np.array([pt.f_hz for pt in self.points])
        m = np.array([pt.slope for pt in self.points])
        found = []
        for i in range(len(q) - 1):
            lo, hi = q[i], q[i + 1]
            if lo == hi or not min(lo, hi) <= value <= max(lo, hi) or (value == hi and i + 1 < len(q) - 1):
                continue
            h, s = hi - lo, (value - lo) / (hi - lo)
            linear = f[i] + s * (f[i + 1] - f[i])
            if not (np.isfinite(m[i]) and np.isfinite(m[i + 1])) or max(abs(m[i]), abs(m[i + 1])) * abs(h) > \
                    4 * abs(f[i + 1] - f[i]) + 1e-9:
                found.append(float(linear))
                continue
            h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
            found.append(float(h00 * f[i] + h10 * h * m[i] + h01 * f[i + 1] + h11 * h * m[i + 1]))
        return found


@dataclass(frozen=True)
class BoundaryResult:
    """What :func:`boundary` returns: the starting frequency response, the traced curves with their cusps and tongue
    tips, and the bands they bound.
    """

    model: str
    parameter: str
    value_min: float
    value_max: float
    start_value: float
    method: str
    start: FrequencyResponse = field(repr=False)
    curves: tuple[Curve, ...]
    omega_h: float
    interrupted: str | None = None  # why a signal stopped it (the curves not finished then are missing)
    responses: tuple[tuple[tuple[int, Any], ...], ...] = field(default=(), repr=False)  # (nu, solver branch)

    @property
    def partial(self) -> str | None:
        """Why the boundary is partial ('interrupted by SIGINT: 2 curves and 3 frequency responses done')."""
        if self.interrupted is None:
            return None
        done = sum(1 for group in self.responses if group and group[-1][1].status != "interrupted")
        return f"{self.interrupted}: {len(self.curves)} curve(s) and {done} frequency response(s) done"

    def resume_record(self) -> dict:
        """What ``boundary(..., resume=BoundaryResume.from_record(record))`` goes on from (JSON)."""
        from ..solvers.records import branch_record

        return {"responses": [[{"nu": nu, "branch": branch_record(b)} for nu, b in group]
                              for group in self.responses],
                "curves": [asdict(c) for c in self.curves]}

    @property
    def cusps(self) -> tuple[Turn, ...]:
        """Turning points of the period-1 fold curves in the parameter: where a multi-valued band is born or dies."""
        return tuple(t for c in self.curves if c.kind == "fold" and c.period == 1 for t in c.turns)

    @property
    def tongue_tips(self) -> tuple[Turn, ...]:
        """Turning points of the period-doubling curves: the tips of the parametric-resonance tongues."""
        return tuple(t for c in self.curves if c.kind == "period-doubling" for t in c.turns)

    def bands_at(self, value: float, kind: str = "fold") -> tuple[tuple[float, float], ...]:
        """Frequency intervals [Hz] bounded by the period-1 curves of ``kind`` at one parameter value, in pairs."""
        f = sorted(x for c in self.curves if c.kind == kind and c.period == 1 for x in c.frequencies_at(value))
        return tuple((f[i], f[i + 1]) for i in range(0, len(f) - 1, 2))

    def period_two_folds_at(self, value: float) -> tuple[float, ...]:
        """Folds [Hz] of the period-doubled branches at one parameter value: where the branch born at a
        subcritical period doubling turns, so below it the jumps reach (a sweep's second band)."""
        return tuple(sorted(x for c in self.curves if c.kind == "fold" and c.period == 2
                            for x in c.frequencies_at(value)))

    def grid(self, count: int = 41) -> np.ndarray:
        """``count`` parameter values evenly spaced over the traced range (where the bands are reported)."""
        return np.linspace(self.value_min, self.value_max, count)


@dataclass(frozen=True)
class BoundaryResume:
    """What an interrupted boundary had finished: its frequency responses in the order they were computed (each
    a group of (nu, solver branch): a seed, or the period-doubled branches) and its curves in the order traced."""

    responses: tuple[tuple[tuple[int, Any], ...], ...] = ()
    curves: tuple[Curve, ...] = ()

    @classmethod
    def from_record(cls, record: Any, where: str = "the file") -> "BoundaryResume":
        """What a boundary run goes on from, read from the record its ``--out`` file holds; a record of anything else
        is a one-line error naming ``where``.
        """
        from ..solvers.records import branch_from_record

        if not isinstance(record, dict) or "responses" not in record or "curves" not in record:
            raise ModelgenError(f"cannot resume from {where}: it holds no boundary record (resume from the file "
                                "written by --out)")
        try:
            responses = tuple(tuple((int(r["nu"]), branch_from_record(r["branch"])) for r in group)
                              for group in record["responses"])
            curves = tuple(_curve(c) for c in record["curves"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelgenError(f"cannot resume from {where}: its boundary record is damaged "
                                f"({type(exc).__name__}: {exc})") from None
        except ModelgenError as exc:
            raise ModelgenError(f"cannot resume from {where}: {exc}") from None
        return cls(responses, curves)


def _curve(data: dict) -> Curve:
    points = tuple(CurvePoint(*(float(p[k]) for k in ("f_hz", "omega", "value", "slope"))) for p in data["points"])
    turns = tuple(Turn(str(t["kind"]), float(t["f_hz"]), float(t["omega"]), float(t["value"]), bool(t["located"]))
                  for t in data["turns"])
    return Curve(str(data["kind"]), str(data["method"]), float(data["start_hz"]), points, turns,
                 str(data["status"]), str(data["message"]), int(data["period"]))


class _Stopped(Exception):
    """A signal stopped a continuation: the boundary ends with what it has."""


def _check_range(model: Model, name: str, value_min: float, value_max: float) -> tuple[int, float]:
    names = model.casadi.parameter_names
    if name not in names[1:]:
        raise SolveError(f"'{name}' is not a numeric parameter of {model.name} (have {', '.join(names[1:])})")
    if not (np.isfinite(value_min) and np.isfinite(value_max)) or value_min >= value_max:
        raise SolveError(f"need {name} min < max, got {value_min:g}, {value_max:g}")
    parameter = model.definition.table[name]
    for value in (value_min, value_max):
        parameter.parse(value)  # the model's valid range: a one-line ParameterError outside it
    index = names.index(name)
    if time_scale(model, index) is not None:
        raise SolveError(f"{name} sets the time scale omega_h, and the curves are traced in the scaled frequency: "
                         f"their frequencies in Hz would be wrong; map {name} instead (modelgen map)")
    start = float(model.casadi.parameter_defaults[index])
    if not value_min <= start <= value_max:
        raise SolveError(f"the starting value {name} = {start:g} lies outside [{value_min:g}, {value_max:g}]; "
                         f"set it inside with --set {name}=...")
    return index, start


def _trace(curve: BifurcationCurve, y0: np.ndarray, start: float, value_min: float, value_max: float,
           max_steps: int, progress) -> tuple[list, list, str, str]:
    """Continue a curve both ways from its start; points in parameter order along the curve."""
    scale = max(abs(value_min), abs(value_max))
    settings = Settings(lam_min=value_min, lam_max=value_max, ds=0.005, ds_max=0.02, max_steps=max_steps,
                        lam_scale=scale, close_loops=True)
    halves: list[Branch] = []
    for direction in (-1, 1):
        halves.append(continue_branch(curve, y0, start, settings, direction, progress=progress))
    down, up = halves
    points = list(reversed(down.points[1:])) + list(up.points)
    # events of the down half are in reversed order along the joined curve
    events = list(down.events) + list(up.events)
    failed = [b for b in halves if not b.ok]
    status = failed[0].status if failed else "completed"
    message = "; ".join(f"{'down' if b is down else 'up'}: {b.message}" for b in halves)
    return points, events, status, message


def _slope(model: Model, tangent: np.ndarray, scale: float) -> float:
    """d f_hz / d value from a curve tangent (its last entries: d Omega, d value / scale)."""
    dq = tangent[-1] * scale
    return model.hz_from_omega(tangent[-2]) / dq if abs(dq) > 1e-12 else np.inf


def _near_curve(curve: Curve, f_hz: float, value: float, tolerance: float) -> bool:
    return any(abs(f - f_hz) <= tolerance * f_hz for f in curve.frequencies_at(value))


def boundary(model: Model, parameter: str, value_min: float, value_max: float, omega_min: float,
             omega_max: float, method: str = "hb", harmonics: int = 10, steps: int = 200,
             max_steps: int = 2000, progress: Callable[[int, float], None] | None = None,
             resume: BoundaryResume | None = None) -> BoundaryResult:
    """Fold and period-doubling curves of a model in (frequency, ``parameter``) over [value_min, value_max].

    ``resume``: what an interrupted run with the same arguments had finished (see the module docstring).
    """
    if method not in METHODS:
        raise SolveError(f"method must be one of {', '.join(METHODS)}, got '{method}'")
    index, start = _check_range(model, parameter, value_min, value_max)
    stored = resume or BoundaryResume()
    responses: list[tuple[tuple[int, Any], ...]] = []
    curves: list[Curve] = []

    first: list[FrequencyResponse] = []  # the response at the starting value

    def kept(group: Sequence) -> None:
        """Keep a group of responses (their solver branches); stop if the last one was interrupted."""
        first.extend([] if first else group[:1])
        responses.append(tuple((r.nu, r.solver_branch) for r in group))
        if group[-1].status == "interrupted":
            raise _Stopped(group[-1].message)

    def one_parameter(at: Model):
        lo, hi = omega_min, omega_max
        previous = stored_group()
        if method == "hb":
            seed = frequency_response(at, lo, hi, harmonics=harmonics, progress=progress,
                                      resume=previous[0][1] if previous else None)
        else:
            seed = shooting_response(at, lo, hi, steps=steps, switch=False, progress=progress, resume=previous)[0]
        kept([seed])
        return seed

    p = model.casadi.parameter_vector(omega_min)
    fold_base = HBTwoParameter(harmonic_balance(model, harmonics), p, index) if method == "hb" else None
    shoot_base = ShootingTwoParameter(shooting_for(model, steps, 1, 1), p, index)
    fold_base = fold_base or shoot_base
    scale = max(abs(value_min), abs(value_max))

    def trace(kind: str, base, x: np.ndarray, omega: float, value: float, start_hz: float, period: int,
              traced_by: str) -> None:
        if len(curves) < len(stored.curves):  # traced by the interrupted run: the same curve, in the same order
            curves.append(stored.curves[len(curves)])
            return
        y0 = np.concatenate([x, [omega]])
        curve = BifurcationCurve(base, kind, y0, value)
        points, events, status, message = _trace(curve, y0, value, value_min, value_max, max_steps, progress)
        pts = tuple(CurvePoint(model.hz_from_omega(pt.x[-1]), float(pt.x[-1]), float(pt.lam),
                               _slope(model, pt.tangent, scale)) for pt in points)
        turns = tuple(Turn("cusp" if kind == "fold" else "tongue tip", model.hz_from_omega(e.point.x[-1]),
                           float(e.point.x[-1]), float(e.point.lam), e.located)
                      for e in events if e.kind == "fold")
        if status == "interrupted":
            raise _Stopped(message)
        curves.append(Curve(kind, traced_by, start_hz, pts, turns, status, message, period))

    def known(kind: str, period: int, f_hz: float, value: float) -> bool:
        return any(c.kind == kind and c.period == period and _near_curve(c, f_hz, value, 1e-3) for c in curves)

    def stored_group() -> Sequence:
        return stored.responses[len(responses)] if len(responses) < len(stored.responses) else ()

    def seeds_and_curves() -> None:
        # Seeds: the starting value, then the ends of the range, for curves that never reach the starting value.
        for value in (start, value_min, value_max):
            at = model if value == start else model.with_values({parameter: value})
            seed = one_parameter(at)
            for kind in ("fold", "period-doubling"):
                base = fold_base if kind == "fold" else shoot_base
                for event in [e for e in seed.events if e.kind == kind and e.located]:
                    if known(kind, 1, event.f_hz, value):
                        continue  # on a curve traced already (from another seed, through a cusp or tongue tip)
                    x = event.x
                    if kind == "period-doubling" and method == "hb":  # the HB orbit as a shooting start
                        x = harmonic_balance(model, harmonics).states_at(event.x, event.omega, np.zeros(1))[0]
                    trace(kind, base, x, event.omega, value, event.f_hz, 1, method if kind == "fold" else "shoot")
        # The period-doubled branches born at the starting value's period doublings, and the curves of their folds.
        if any(e.kind == "period-doubling" for e in first[0].events):
            doubled = ShootingTwoParameter(shooting_for(model, steps, 1, 2), p, index)
            branches = shooting_response(model, omega_min, omega_max, steps=steps, max_switches=2,
                                         progress=progress, resume=stored_group())
            kept(branches)
            for branch in (b for b in branches[1:] if b.nu == 2):
                for event in (e for e in branch.folds if e.located and not known("fold", 2, e.f_hz, start)):
                    trace("fold", doubled, event.x, event.omega, start, event.f_hz, 2, "shoot")

    why = None
    try:
        seeds_and_curves()
    except _Stopped:
        why = interrupt.reason() or "interrupted"
    return BoundaryResult(model.name, parameter, float(value_min), float(value_max), start, method, first[0],
                          tuple(curves), model.scales()[0], why, tuple(responses))
