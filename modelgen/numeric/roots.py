"""The Illinois variant of regula falsi, one bracket update at a time (events on a step, events on a branch)."""

from __future__ import annotations


def illinois_update(a: float, fa: float, b: float, fb: float, s: float, fs: float,
                    side: int) -> tuple[float, float, float, float, int]:
    """Shrink the bracket [a, b] (values fa, fb of opposite signs) with the trial s, fs.

    The end that stays twice in a row has its value halved, which keeps the
    convergence superlinear where plain regula falsi would stall on one side.
    Returns (a, fa, b, fb, side).
    """
    if fs == 0 or (fs > 0) == (fb > 0):
        if side == -1:
            fa /= 2
        return a, fa, s, fs, -1
    if side == 1:
        fb /= 2
    return s, fs, b, fb, 1


def secant(a: float, fa: float, b: float, fb: float) -> float:
    """The regula-falsi trial in (a, b), or the midpoint where it falls outside."""
    s = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
    return s if a < s < b else 0.5 * (a + b)
