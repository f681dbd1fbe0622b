"""Where a command's time goes: seconds per part, for the ``timings`` of every JSON result and ``--verbose``.

Parts are measured where they happen, whichever command runs them: ``load``
(the model's definition and its derived stages, from the cache or SymPy),
``setup`` (the generated C compiled or loaded, the integrators and solvers
set up), ``output`` (result records, text, files and figures). A part entered
inside another pauses the outer one, so every second is counted once (a model
derived lazily in the middle of a solve is ``load``, not ``solve``). ``solve``
is the rest of the command's time: the analysis itself. ``startup`` is the
interpreter's start and the imports before the command began (from the
process start time where the system gives it), ``total`` their sum.
"""

from __future__ import annotations

import functools
import os
import time
from contextlib import contextmanager

PARTS = ("startup", "load", "setup", "solve", "output")
COUNT_STARTUP = False  # set by the ``modelgen`` command (the process is the command); not in-process calls


class Stopwatch:
    """Seconds per part since :meth:`reset`; parts nest (the inner one pauses the outer)."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Start again: every part at zero, the clock at now."""
        self.began = time.perf_counter()
        self.seconds = {part: 0.0 for part in PARTS if part not in ("startup", "solve")}
        self._stack: list[tuple[str, float]] = []
        self.startup = _since_process_start() if COUNT_STARTUP else None

    @contextmanager
    def part(self, name: str):
        """Count the time inside this ``with`` block to the part ``name`` (nested parts pause the outer one)."""
        now = time.perf_counter()
        if self._stack:
            outer, since = self._stack[-1]
            self.seconds[outer] += now - since
        self._stack.append((name, now))
        try:
            yield
        finally:
            name, since = self._stack.pop()
            now = time.perf_counter()
            self.seconds[name] = self.seconds.get(name, 0.0) + now - since
            if self._stack:
                self._stack[-1] = (self._stack[-1][0], now)

    def snapshot(self) -> dict[str, float]:
        """Seconds per part so far (an open part counted up to now), rounded to the microsecond."""
        seconds = dict(self.seconds)
        now = time.perf_counter()
        if self._stack:
            name, since = self._stack[-1]
            seconds[name] = seconds.get(name, 0.0) + now - since
        command = now - self.began
        result = {"startup": self.startup} if self.startup is not None else {}
        result.update({part: seconds.get(part, 0.0) for part in ("load", "setup")})
        result["solve"] = max(command - sum(seconds.values()), 0.0)
        result["output"] = seconds.get("output", 0.0)
        result["total"] = command + (self.startup or 0.0)
        return {key: round(value, 6) for key, value in result.items()}


def _since_process_start() -> float | None:
    """Seconds from the process's start to now (Linux /proc; None elsewhere)."""
    try:
        with open("/proc/self/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
        with open("/proc/uptime") as uptime:
            up = float(uptime.read().split()[0])
        start = int(fields[19]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None
    return max(up - start, 0.0)


WATCH = Stopwatch()


def part(name: str):
    """Context manager: count the time inside as ``name`` (see :class:`Stopwatch`)."""
    return WATCH.part(name)


def timed(name: str):
    """Decorator: count every call of the function as ``name``."""

    def decorate(function):
        @functools.wraps(function)
        def wrapper(*args, **kwargs):
            with WATCH.part(name):
                return function(*args, **kwargs)

        return wrapper

    return decorate


def text(seconds: dict[str, float]) -> str:
    """One line for ``--verbose``: ``timings: load 0.012 s, setup 0.031 s, ...``."""
    return "timings: " + ", ".join(f"{part} {value:.3f} s" for part, value in seconds.items())
