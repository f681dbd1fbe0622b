"""Time integration on compiled period maps: steady response, frequency sweeps, adaptive reference.

Works on the scaled form only (p[0] = Omega / omega_h, period T = 2 pi / p[0]).
Knows states, parameters and outputs, not gear trains.
"""

from __future__ import annotations

import os
import signal
import sys
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

from ..process import interrupt
from ..process.errors import SolveError
from ..numeric.codegen import LoadedModel
from .rk4 import IntegrationError, PeriodMaps, check_steps


@dataclass(frozen=True)
class IntegrationSettings:
    """Periods to settle and to record, RK4 steps per excitation period; ``events``: restart the steps at every
    contact change (fourth order across the backlash kinks) instead of fixed steps straddling them."""

    settle_periods: int = 200
    record_periods: int = 20
    steps_per_period: int = 200
    events: bool = False

    def __post_init__(self) -> None:
        check_steps(self.steps_per_period)
        if self.record_periods < 1:
            raise SolveError(f"record periods must be at least 1, got {self.record_periods}")
        if self.settle_periods < 0:
            raise SolveError(f"settle periods must be non-negative, got {self.settle_periods}")


@dataclass(frozen=True)
class Trajectory:
    """Recorded steady-state motion: step times (scaled), states, outputs, period-end samples."""

    omega: float
    times: np.ndarray  # (K,)
    states: np.ndarray  # (K, n)
    outputs: np.ndarray  # (K, n_out)
    poincare: np.ndarray  # (R, n): state at the end of each recorded period
    settle_periods: int
    record_periods: int
    steps_per_period: int

    @property
    def final_state(self) -> np.ndarray:
        """The state at the end of the last recorded period."""
        return self.poincare[-1]


def advance(maps: PeriodMaps, x0, p, periods: int) -> np.ndarray:
    """State after ``periods`` excitation periods (one call of the kernel)."""
    return maps.advance(x0, p, periods)


def settle(maps: PeriodMaps, x0, p, max_periods: int, tolerance: float = 1e-7, chunk: int = 10) -> np.ndarray:
    """State on the attracting periodic orbit: ``chunk`` periods at a time until the last period map moves the
    state by less than ``tolerance`` (relative), at most ``max_periods`` periods (a start for Newton: a
    period-1 orbit is reached in tens of periods where a fixed settle would integrate hundreds)."""
    x = np.array(x0, dtype=float)
    done = 0
    while done < max_periods:
        step = min(chunk, max_periods - done)
        before = maps.advance(x, p, step - 1)
        x = maps.advance(before, p, 1)
        done += step
        if np.max(np.abs(x - before)) <= tolerance * (1 + np.max(np.abs(x))):
            break
    return x


def record(maps: PeriodMaps, x0, p, settle: int, periods: int) -> Trajectory:
    """Settle, then record every step of ``periods`` periods."""
    if periods < 1:
        raise SolveError("record periods must be at least 1")
    if settle < 0:
        raise SolveError("settle periods must be non-negative")
    x = maps.advance(x0, p, settle)
    times, states, outputs = maps.trajectory(x, p, periods)
    N = maps.steps_per_period
    return Trajectory(
        omega=float(p[0]), times=times, states=states, outputs=outputs, poincare=states[N::N],
        settle_periods=settle, record_periods=periods, steps_per_period=N,
    )


@dataclass(frozen=True)
class SweepPoint:
    """Summary of the recorded motion at one frequency: per-output extremes and RMS.

    ``stored``: the summary columns as a result file holds them, for a finished point read back to resume a
    sweep (its statistics are then NaN: only the columns and the final state were kept).
    """

    omega: float
    output_max: np.ndarray
    output_min: np.ndarray
    output_mean: np.ndarray
    output_rms: np.ndarray
    poincare: np.ndarray = field(repr=False)
    stored: Mapping[str, float] | None = field(default=None, repr=False, compare=False)

    @classmethod
    def of(cls, trajectory: Trajectory) -> "SweepPoint":
        """The sweep point of a recorded trajectory: extremes, mean and RMS of every output, and its Poincare samples.
        """
        Y = trajectory.outputs
        return cls(trajectory.omega, Y.max(axis=0), Y.min(axis=0), Y.mean(axis=0),
                   np.sqrt(np.mean(Y**2, axis=0)), trajectory.poincare)

    @classmethod
    def measure(cls, maps: PeriodMaps, x0, p, settle: int, periods: int) -> "SweepPoint":
        """Settle and record the statistics in one kernel call (no trajectory is kept)."""
        _, stats, samples = maps.statistics(x0, p, settle, periods)
        return cls(float(p[0]), stats[0], stats[1], stats[2], stats[3], samples)


@dataclass(frozen=True)
class SweepBranch:
    """One sweep direction; ``error`` holds the message if it stopped early, ``interrupted`` the reason if a
    signal stopped it (points kept in both cases)."""

    direction: str
    points: tuple[SweepPoint, ...]
    error: str | None = None
    interrupted: str | None = None


def sweep(maps: PeriodMaps, p, omegas: Sequence[float], x0, settle: int, periods: int,
          direction: str = "up", progress: Callable[[int, int, float], None] | None = None,
          done: Sequence[SweepPoint] = (), stop: Callable[[], str | None] = interrupt.reason) -> SweepBranch:
    """Sweep the excitation frequency, each point starting from the previous final state.

    ``done``: the first points of this direction, finished before (a resumed sweep goes on from the last one's
    final state). ``stop()`` is asked before every frequency; a reason ends the branch as interrupted.
    """
    if periods < 1:
        raise SolveError("record periods must be at least 1")
    omegas = list(omegas) if direction == "up" else list(omegas)[::-1]
    points = list(done)
    x = np.asarray(points[-1].poincare[-1] if points else x0, dtype=float)
    p = np.array(p, dtype=float)
    for i in range(len(points), len(omegas)):
        why = stop()
        if why:
            return SweepBranch(direction, tuple(points), interrupted=why)
        p[0] = omegas[i]
        try:
            point = SweepPoint.measure(maps, x, p, settle, periods)
        except IntegrationError as exc:
            return SweepBranch(direction, tuple(points), str(exc))
        points.append(point)
        interrupt.keep()
        x = point.poincare[-1]
        if progress is not None:
            progress(i + 1, len(omegas), float(omegas[i]))
    return SweepBranch(direction, tuple(points))


def _sweep_child(connection, stop_event, parent: int, job: dict) -> None:
    """The down sweep in the forked process: stops between frequencies when the parent asks, is gone, or this
    process gets SIGTERM (a batch system signals every process of the job)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole process group; the parent decides
    terminated: list[int] = []
    signal.signal(signal.SIGTERM, lambda signum, frame: terminated.append(signum))

    def stop() -> str | None:
        if terminated:
            return "the down sweep's process got SIGTERM"
        return "stopped by the parent process" if stop_event.is_set() or os.getppid() != parent else None

    try:
        result = sweep(**job, stop=stop)
    except Exception as exc:  # the parent reports it as this branch's error
        result = SweepBranch(job["direction"], (), f"{type(exc).__name__}: {exc}")
    try:
        connection.send(result)
    except (BrokenPipeError, OSError):
        pass  # the parent is gone
    connection.close()


def sweep_both(maps: PeriodMaps, p, omegas, x0, settle: int, periods: int,
               progress: Callable[[int, int, float], None] | None = None,
               parallel: bool = True, done: dict[str, Sequence[SweepPoint]] | None = None,
               stop: Callable[[], str | None] = interrupt.reason) -> tuple[SweepBranch, SweepBranch]:
    """Up and down sweeps; the down sweep runs in a second process where fork is available.

    When ``stop()`` gives a reason both directions end after their current frequency, with their points.
    """
    done = done or {}
    jobs = {d: dict(maps=maps, p=np.array(p, dtype=float), omegas=list(omegas), x0=np.asarray(x0), settle=settle,
                    periods=periods, direction=d, done=tuple(done.get(d, ()))) for d in ("up", "down")}
    import multiprocessing  # here: a run that sweeps in one process does not pay for its import

    can_fork = parallel and sys.platform != "win32" and "fork" in multiprocessing.get_all_start_methods()
    if not can_fork:
        return sweep(**jobs["up"], progress=progress, stop=stop), sweep(**jobs["down"], stop=stop)
    context = multiprocessing.get_context("fork")
    receiver, sender = context.Pipe(duplex=False)
    stop_event = context.Event()
    child = context.Process(target=_sweep_child, args=(sender, stop_event, os.getpid(), jobs["down"]), daemon=True)
    child.start()
    sender.close()
    try:
        up = sweep(**jobs["up"], progress=progress, stop=stop)
        down = _receive(receiver, child, stop_event, stop)
    finally:
        stop_event.set()
        child.join(timeout=10)
        if child.is_alive():
            child.terminate()
            child.join()
    why = stop()
    if why and down.interrupted:  # the child stopped because this process was asked to
        down = SweepBranch(down.direction, down.points, down.error, why)
    return up, down


def _receive(receiver, child, stop_event, stop: Callable[[], str | None]) -> SweepBranch:
    """The down branch from the child, passing a stop request on while waiting for it."""
    while not receiver.poll(0.05):
        if stop():
            stop_event.set()
        if not child.is_alive() and not receiver.poll(0):
            return SweepBranch("down", (), f"the down sweep's process ended unexpectedly (exit code {child.exitcode})")
    try:
        return receiver.recv()
    except EOFError:
        child.join(timeout=10)
        return SweepBranch("down", (), f"the down sweep's process ended unexpectedly (exit code {child.exitcode})")


def integrate_adaptive(loaded: LoadedModel, p, x0, t_end: float, t_eval=None, rtol: float = 1e-11,
                       atol: float = 1e-13):
    """Reference solution with SciPy's DOP853 on the compiled scaled right-hand side."""
    from scipy.integrate import solve_ivp

    rhs = loaded.function("rhs")
    p = np.asarray(p, dtype=float)

    def f(t, x):
        return np.array(rhs(t, x, p), dtype=float).ravel()

    solution = solve_ivp(f, (0.0, t_end), np.asarray(x0, dtype=float), method="DOP853", rtol=rtol, atol=atol,
                         t_eval=t_eval)
    if not solution.success:
        raise SolveError(f"adaptive integration failed: {solution.message}")
    return solution
