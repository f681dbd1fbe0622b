"""Tolerances of the error estimates, and the resolution a tolerance asks for (no NumPy: the command line
reads the default when it builds its parser)."""

from __future__ import annotations

import math

from ..process.errors import SolveError

# The default of ``--tol``: the largest a-posteriori error estimate (relative to the orbit's largest
# coordinate) a branch may have at any point before its discretisation is refined. Events are far more
# accurate than the orbit's worst point: at 1e-4 the folds of the three-planet set (HB at H = 36, shooting at
# 200 steps a period) are within 3e-6 of shooting's at 800 steps; 1e-5 takes HB there beyond H = 40 and
# minutes.
DEFAULT_TOL = 1e-4


def check_tolerance(tol: float | None) -> None:
    """A tolerance is a positive finite number (or None: no adaptation)."""
    if tol is not None and not (math.isfinite(tol) and tol > 0):
        raise SolveError(f"the tolerance must be a positive number, got {tol:g}")


def more_resolution(current: int, error: float, tol: float, rate: float, limit: int) -> int | None:
    """The next harmonics (or steps per period) for an estimate ``error`` that falls as resolution^-rate:
    the predicted resolution with a margin of 1.25, at least 1.25 and at most 4 times ``current``; None once
    ``limit`` is reached."""
    if current >= limit:
        return None
    factor = 1.25 * (error / tol) ** (1 / rate)
    return int(min(limit, max(math.ceil(1.25 * current), min(math.ceil(factor * current), 4 * current))))
