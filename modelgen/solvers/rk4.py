"""RK4 period maps of a model on its integration kernel (:mod:`modelgen.numeric.kernel`).

A period of the excitation is N RK4 steps in the phase s = Omega t (step
2 pi / N); the flow is T-periodic, so every period can start at s = 0. With
``events`` every contact change of a clearance (a switching function crossing
zero) is located inside its step and the step restarted there, which keeps the
fourth order across the kinks of the backlash force; without, the kinks are
crossed with fixed steps (second order there, and the speed of brute-force
sweeps). Whole periods, trajectories and sweep statistics run in C; no Python
runs per step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..process.errors import SolveError
from ..numeric.casadi_model import CasadiModel
from ..numeric.kernel import (BATCH_OUTPUTS, Kernel, KernelError, OnKernel, PythonKernel, build_kernel_functions,
                             load_kernel)

MIN_STEPS_PER_PERIOD = 20
DEFAULT_BLOCK = 10


class IntegrationError(SolveError):
    """Non-finite state (or a failed event location) during integration; carries where it happened."""

    def __init__(self, message: str, omega: float, period_index: int):
        super().__init__(message)
        self.omega = omega
        self.period_index = period_index


def check_steps(steps_per_period: int) -> None:
    """Refuse a number of RK4 steps per period that is not an integer of at least MIN_STEPS_PER_PERIOD."""
    if int(steps_per_period) != steps_per_period or steps_per_period < MIN_STEPS_PER_PERIOD:
        raise SolveError(f"steps per period must be an integer >= {MIN_STEPS_PER_PERIOD}, got {steps_per_period}")


@dataclass(frozen=True)
class PeriodMaps(OnKernel):
    """Period maps of one model at N steps per period, on a compiled (or Python) kernel."""

    kernel: Kernel
    steps_per_period: int
    block: int = DEFAULT_BLOCK
    events: bool = False

    def __post_init__(self) -> None:
        check_steps(self.steps_per_period)

    @property
    def step(self) -> float:
        """The RK4 step in the excitation phase (2 pi over the steps per period)."""
        return 2 * np.pi / self.steps_per_period

    def _run(self, action, p, periods_before: int = 0):
        try:
            return action()
        except KernelError as exc:
            period = periods_before + exc.step // self.steps_per_period + 1
            omega = float(p[0])
            if exc.code == 3:
                t = period * 2 * np.pi / omega
                message = (f"non-finite state (NaN or overflow) at Omega = {omega:.6g} within period {period}, "
                           f"model time t <= {t:.6g}")
            else:
                message = f"{exc} (period {period})"
            raise IntegrationError(message, omega, period) from None

    def advance(self, x0, p, periods: int) -> np.ndarray:
        """State after ``periods`` excitation periods."""
        if periods == 0:
            return np.array(x0, dtype=float)
        N = self.steps_per_period
        return self._run(lambda: self.kernel.advance(x0, p, 0.0, self.step, N * periods, self.events)[0], p)

    def period(self, x0, p) -> np.ndarray:
        """The state after one excitation period from x0 at parameters p."""
        return self.advance(x0, p, 1)

    def periods(self, x0, p, count: int | None = None) -> np.ndarray:
        """States after each of ``count`` (default ``block``) periods, shape (count, n)."""
        count = self.block if count is None else count
        N = self.steps_per_period
        return self._run(lambda: self.kernel.advance(x0, p, 0.0, self.step, N * count, self.events, N)[1], p)

    def monodromy(self, x0, p) -> tuple[np.ndarray, np.ndarray]:
        """State after one period and the monodromy matrix d x_T / d x0 (product of the step Jacobians)."""
        dp = np.zeros(len(p))
        xT, Phi, _ = self._run(lambda: self.kernel.segment(x0, p, dp, 0.0, self.step, self.steps_per_period,
                                                            self.events), p)
        return xT, np.array(Phi)

    def trajectory(self, x0, p, periods: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Model times (K,), states (K, n) and outputs (K, n_out) at the N periods + 1 grid points."""
        N = self.steps_per_period
        states, outputs = self._run(lambda: self.kernel.record(x0, p, 0.0, self.step, N * periods, self.events), p)
        times = self.step * np.arange(N * periods + 1) / float(p[0])
        return times, states, outputs

    def statistics(self, x0, p, settle: int, periods: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Settle, then (max, min, mean, rms) of every output over the recorded grid points and the period-end states.

        Returns the final state, a (4, n_out) array and the (periods, n) Poincare samples.
        """
        N = self.steps_per_period
        x, stats, samples = self._run(
            lambda: self.kernel.stats(x0, p, self.step, N * settle, N * periods, self.events, N), p)
        count = N * periods + 1
        mean = stats[2] / count
        rms = np.sqrt(np.maximum(stats[3] / count, 0.0))
        return x, np.array([stats[0], stats[1], mean, rms]), samples

    def outputs(self, times, states, p) -> np.ndarray:
        """Model outputs at given model times and states."""
        return self.kernel.batch(BATCH_OUTPUTS, times, states, p)


def build_period_maps(model: CasadiModel, steps_per_period: int, block: int = DEFAULT_BLOCK,
                      events: bool = False) -> PeriodMaps:
    """Period maps on the Python kernel (CasADi virtual machine): no compiler needed."""
    check_steps(steps_per_period)
    return PeriodMaps(PythonKernel(build_kernel_functions(model)), int(steps_per_period), int(block), events)


def compile_period_maps(maps: PeriodMaps) -> PeriodMaps:
    """The same period maps on the compiled kernel (the Python one, with a warning, if there is no compiler)."""
    kernel = load_kernel(maps.model)
    return PeriodMaps(kernel, maps.steps_per_period, maps.block, maps.events)
