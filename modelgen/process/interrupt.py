"""SIGINT and SIGTERM that keep what is finished.

A long command runs inside :func:`handling`. Until it has finished something
worth keeping, a signal interrupts at once (:class:`Interrupted`, a kind of
KeyboardInterrupt). Once a loop has finished its first point it calls
:func:`keep`; from then on the first signal only sets a flag, which the loops
(sweeps, the continuation driver, load sharing) poll between points through
:func:`reason`: they stop with what they have, and the command writes it,
marked as partial. A second signal interrupts at once.

Outside :func:`handling` (the Python API) no handler is installed and
:func:`reason` is always None: Ctrl-C raises KeyboardInterrupt as usual.
"""

from __future__ import annotations

import signal
from contextlib import contextmanager
from typing import Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """A signal that arrived before anything was finished (or a second one)."""

    def __init__(self, signum: int):
        super().__init__(signal_name(signum))
        self.signum = signum


class _State:
    active = False     # inside handling()
    keeping = False    # something is finished: defer the first signal
    signum: int | None = None


def signal_name(signum: int) -> str:
    """The name of a signal number, e.g. ``SIGINT`` for 2."""
    return signal.Signals(signum).name


def exit_code(signum: int) -> int:
    """The shell's convention for a process ended by a signal: 128 + its number (130 SIGINT, 143 SIGTERM)."""
    return 128 + int(signum)


def _handler(signum: int, frame) -> None:
    if _State.keeping and _State.signum is None:
        _State.signum = signum
        return
    raise Interrupted(signum)


@contextmanager
def handling() -> Iterator[None]:
    """Install the handlers for SIGINT and SIGTERM for the duration of one command."""
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    _State.active, _State.keeping, _State.signum = True, False, None
    for s in SIGNALS:
        signal.signal(s, _handler)
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        _State.active, _State.keeping, _State.signum = False, False, None


def active() -> bool:
    """Inside :func:`handling`: the handlers are installed."""
    return _State.active


def keep() -> None:
    """Something is finished: from now on the first signal asks the loops to stop instead of raising."""
    if _State.active:
        _State.keeping = True


def requested() -> int | None:
    """The signal number that asked to stop, if one did."""
    return _State.signum


def reason() -> str | None:
    """'interrupted by SIGINT' (or SIGTERM) once a signal asked to stop, else None."""
    return None if _State.signum is None else f"interrupted by {signal_name(_State.signum)}"
