"""A-posteriori error estimates of periodic solutions, point by point along a branch.

Harmonic balance makes the residual vanish on the harmonics 0..H only; what is
left of the equations of motion on the reconstructed orbit is the part of the
force above H. Its time-domain residual r = y'' - g(tau, y, y') on a grid much
finer than the quadrature's, relative to the largest force (acceleration) on the
orbit, says how far the truncated series is from an orbit of the equations. Above
H the dynamics are dominated by inertia, so the harmonics the series lacks are
about r_k / -(k w)^2: that displacement, largest over the period and relative to
the orbit's largest coordinate, is the leading part of the orbit's error; twice
it is the estimate (``error``), which bounds the true error with a margin of
about 2.
The energy of the top harmonic against all oscillating ones (``tail``) says
whether the series has converged.

Shooting's orbit is an exact fixed point of the RK4 period map; its error is
RK4's own. Step doubling (the period with twice the steps from the same start)
estimates the global error of one period, (x_N - x_2N) 16/15 for a fourth-order
method, relative to the orbit's largest state; x_N is the start itself.

Both estimates are dimensionless, so one tolerance (``--tol``) applies to either.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..numeric.kernel import BATCH_RHS
from .hb import HarmonicBalance
from .shooting import Shooting


@dataclass(frozen=True)
class Accuracy:
    """The error estimate of one periodic solution: ``error`` is what a tolerance is compared with."""

    error: float
    residual: float | None = None  # HB: max |y'' - g| / max |g| on the fine grid
    tail: float | None = None      # HB: RMS amplitude of harmonic H over that of harmonics 1..H

    def as_dict(self) -> dict:
        """The estimates that are known, as a dictionary for JSON."""
        return {k: v for k, v in {"error": self.error, "residual": self.residual, "tail": self.tail}.items()
                if v is not None}


class HBAccuracy:
    """Residual of the equations of motion on the orbit of an HB solution, on ``oversampling`` times as many
    phases as the series has coefficients (the orbit synthesised there by FFT)."""

    def __init__(self, hb: HarmonicBalance, oversampling: int = 16):
        H = hb.harmonics
        self.hb = hb
        M = max(256, oversampling * (2 * H + 1))
        self.theta = 2 * np.pi * np.arange(M) / M
        self.k = np.maximum(np.arange(M // 2 + 1), 1).astype(float)

    def _synthesis(self, C: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The series, its first and second phase derivatives on the grid, by inverse FFTs (no dense basis:
        at H = 400 that would be three 12816 x 801 matrices)."""
        M, H = len(self.theta), self.hb.harmonics
        spectrum = np.zeros((M // 2 + 1, C.shape[1]), dtype=complex)
        spectrum[0] = M * C[0]
        spectrum[1:H + 1] = 0.5 * M * (C[1::2] - 1j * C[2::2])
        k = np.arange(M // 2 + 1)[:, None]
        return (np.fft.irfft(spectrum, n=M, axis=0), np.fft.irfft(1j * k * spectrum, n=M, axis=0),
                np.fft.irfft(-(k**2) * spectrum, n=M, axis=0))

    def __call__(self, X, omega: float, p) -> Accuracy:
        hb, n = self.hb, self.hb.n_dof
        C = hb.coefficients(X)
        w = omega / hb.nu
        y, dy, ddy = self._synthesis(C)
        states = np.hstack([y, w * dy])
        q = np.array(p, dtype=float)
        q[0] = omega
        g = hb.kernel.batch(BATCH_RHS, self.theta / w, states, q)[:, n:]
        r = w**2 * ddy - g
        scale = float(np.max(np.abs(g)))
        residual = float(np.max(np.abs(r))) / scale if scale > 0 else 0.0
        spectrum = np.fft.rfft(r, axis=0)
        spectrum[:hb.harmonics + 1] = 0.0  # the balanced harmonics (zero up to the quadrature's rounding)
        spectrum /= -(w * self.k[:, None]) ** 2
        missing = np.fft.irfft(spectrum, n=len(self.theta), axis=0)
        size = float(np.max(np.abs(states[:, :n])))
        # twice the leading-order amplitude: what the series lacks also feeds back, through the force, into
        # the balanced harmonics (on the clearance oscillator the missing part alone is 99 % of the true error)
        error = 2 * float(np.max(np.abs(missing))) / size if size > 0 else 0.0
        oscillating = float(np.sum(C[1:] ** 2))
        top = float(np.sum(C[-2:] ** 2))
        tail = float(np.sqrt(top / oscillating)) if oscillating > 0 and hb.harmonics > 0 else 0.0
        return Accuracy(error, residual, tail)


class Remembered:
    """An error estimate that keeps what it gave for each orbit, by the array of its unknowns and its frequency
    (the parameters' other entries must not change between calls): a watched branch is estimated at every
    point as it is traced, and again when it is packaged."""

    def __init__(self, estimate):
        self.estimate = estimate
        self._known: dict[int, tuple] = {}  # id(x) -> (x, omega, Accuracy); x kept so that its id stays its own

    def __call__(self, x, omega: float, p) -> Accuracy:
        known = self._known.get(id(x))
        if known is not None and known[0] is x and known[1] == omega:
            return known[2]
        result = self.estimate(x, omega, p)
        self._known[id(x)] = (x, omega, result)
        return result


class ShootingAccuracy:
    """RK4 error of a shooting solution by step doubling over its nu periods (segments chained)."""

    def __init__(self, shooting: Shooting):
        self.shooting = shooting

    def __call__(self, x, omega: float, p) -> Accuracy:
        s = self.shooting
        n = s.n_states
        q = np.array(p, dtype=float)
        q[0] = omega
        x0 = np.asarray(x, dtype=float)[:n]
        steps = s.steps_per_period * s.nu
        # on the branch the N-step map returns x0 itself (to the corrector's tolerance): only the 2N-step
        # period is integrated
        fine = s.kernel.advance(x0, q, 0.0, np.pi / s.steps_per_period, 2 * steps, s.events)[0]
        scale = max(float(np.max(np.abs(x0))), 1e-300)
        return Accuracy(float(np.max(np.abs(x0 - fine))) * 16 / 15 / scale)

