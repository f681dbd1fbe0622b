"""A second thread for the work of a continuation step that does not depend on the main thread's.

A step's midpoint check needs the multipliers of the midpoint (a monodromy matrix: compiled RK4 periods),
which do not wait on the factors of the step's end point; where the problem computes its multipliers apart
from its Jacobian (harmonic balance: ``independent_monitor``), neither do the end point's own. The kernel
and LAPACK release the GIL, so on a machine with a second core these multipliers are computed on a second
thread while the main one corrects and factors. What is handed over is a pure function of its arguments, so
the branch is the same to the bit as the one traced on one thread (tested).
"""

from __future__ import annotations

import os
import threading
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from concurrent.futures import Future


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def available(problem, monitor) -> bool:
    """Whether a branch of ``problem`` with this ``monitor`` may get a second thread: the problem may be
    evaluated from two threads at once (``concurrent_calls``), the machine has a second core, and the branch
    is traced on the main thread (a continuation inside a Dask worker's thread shares the cores with the
    worker's other tasks)."""
    return (monitor is not None and bool(getattr(problem, "concurrent_calls", False)) and _cores() > 1
            and threading.current_thread() is threading.main_thread())


class Overlap:
    """One worker thread; jobs run in the order submitted."""

    def __init__(self):
        from concurrent.futures import ThreadPoolExecutor  # here: a warm start without it is 10 ms shorter

        self._pool = ThreadPoolExecutor(1, thread_name_prefix="modelgen-overlap")

    def submit(self, function, *arguments) -> Future:
        """Run ``function(*arguments)`` on the worker; its result (or exception) comes from the future."""
        return self._pool.submit(function, *arguments)

    def close(self) -> None:
        """Drop the jobs not started and wait for the running one."""
        self._pool.shutdown(wait=True, cancel_futures=True)
