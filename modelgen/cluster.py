"""Dask clients for maps: a local cluster bound to this machine, or a scheduler given by its address.

A local cluster's scheduler, workers and dashboard listen on 127.0.0.1 only
(the dashboard on a free port; reach it from another machine through an SSH
tunnel). A remote scheduler is reached at its ``tcp://`` or ``tls://`` address;
for ``tls://`` the certificates come from Dask's own configuration
(``distributed.comm.tls.*``: ``~/.config/dask/*.yaml`` or ``DASK_DISTRIBUTED__COMM__TLS__...``).

Every worker must run the client's versions of modelgen, CasADi, SymPy and
NumPy: the equations a worker derives and the numbers it computes depend on
them. :func:`check_workers` asks every worker before any task is submitted and
refuses the map naming the workers that differ; a worker that joins later is
checked again by each task (:func:`version_mismatch`), which then fails with
the same message instead of computing.
"""

from __future__ import annotations

import signal
import threading
from typing import Mapping

from .process.errors import ModelgenError

PACKAGES = ("modelgen", "casadi", "sympy", "numpy")


def local_versions() -> dict[str, str | None]:
    """The versions a worker must share with the client."""
    from . import __version__
    from .process.versions import installed_version

    return {"modelgen": __version__, **{p: installed_version(p) for p in PACKAGES[1:]}}


def version_mismatch(expected: Mapping[str, str | None], found: Mapping[str, str | None] | None = None) -> str | None:
    """'modelgen 0.1.0 where the client has 0.2.0, ...' for the packages that differ, None if none does."""
    found = local_versions() if found is None else found
    differ = [f"{p} {found.get(p)} where the client has {expected.get(p)}" for p in PACKAGES
              if found.get(p) != expected.get(p)]
    return ", ".join(differ) or None


def check_workers(client, expected: Mapping[str, str | None] | None = None) -> int:
    """Refuse a cluster with a worker whose versions differ from the client's (one line, naming each such
    worker); the number of workers otherwise."""
    expected = local_versions() if expected is None else expected
    try:
        found = client.run(local_versions, on_error="return")
    except Exception as exc:  # the scheduler could not ask them at all
        raise ModelgenError(f"cannot ask the workers for their versions ({type(exc).__name__}: {exc})") from None
    info = client.scheduler_info().get("workers", {})
    refused = []
    for address, versions in sorted(found.items()):
        name = info.get(address, {}).get("name", address)
        worker = f"worker {name} ({address})" if str(name) != address else f"worker {address}"
        if isinstance(versions, BaseException):  # it cannot run modelgen's code: no modelgen there
            refused.append(f"{worker} cannot run modelgen ({type(versions).__name__}: {versions})")
            continue
        differ = version_mismatch(expected, versions)
        if differ:
            refused.append(f"{worker} has {differ}")
    if refused:
        raise ModelgenError("refused: " + "; ".join(refused) + " (install the client's versions on every worker)")
    return len(found)


def connect(workers: int, scheduler: str | None, timeout: float, processes: bool = True,
            wait_for_workers: float = 60.0):
    """(client, local cluster or None): a client of ``scheduler``, or of a new local cluster of ``workers``
    single-threaded processes (``processes=False``: threads of this process).

    The client is not made Dask's default: a map leaves the caller's own client and Dask configuration as they
    were, also when its scheduler goes away and the client cannot close cleanly.
    """
    from distributed import Client

    if scheduler:
        _check_tls(scheduler)
        try:
            client = Client(scheduler, timeout=f"{timeout}s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise ModelgenError(f"cannot reach the Dask scheduler at {scheduler} within {timeout:g} s "
                                f"({type(exc).__name__}{': ' + str(exc) if scheduler.startswith('tls') else ''})"
                                ) from None
        except (TypeError, ValueError) as exc:  # a malformed address
            raise ModelgenError(f"cannot connect to the Dask scheduler at {scheduler}: {exc}") from None
        try:
            client.wait_for_workers(1, timeout=wait_for_workers)
        except TimeoutError:
            client.close()
            raise ModelgenError(f"the Dask scheduler at {scheduler} has no workers (waited {wait_for_workers:g} s; "
                                "start some with 'dask worker')") from None
        return client, None
    return _local(workers, processes)


def _check_tls(scheduler: str) -> None:
    """A ``tls://`` address needs the client's certificates in Dask's configuration: say so in one line (a Client
    made without them fails in its constructor and complains again when it is collected)."""
    if not scheduler.startswith("tls://"):
        return
    from distributed.security import Security

    try:
        context = Security().get_connection_args("client").get("ssl_context")
    except (OSError, ValueError) as exc:  # a configured file that is missing or not a certificate
        raise ModelgenError(f"cannot use the TLS certificates of Dask's configuration for {scheduler}: {exc}") from None
    if context is None:
        raise ModelgenError(f"cannot connect to {scheduler}: no TLS certificates in Dask's configuration "
                            "(distributed.comm.tls.ca-file, distributed.comm.tls.client.cert and .key)")


def _local(workers: int, processes: bool):
    from distributed import Client, LocalCluster

    if int(workers) != workers or workers < 1:
        raise ModelgenError(f"--workers must be a positive integer, got {workers}")
    # the worker processes inherit SIGINT ignored: Ctrl-C reaches every process of a terminal's job, and
    # only this one decides what to keep (a worker that got it would die and lose its task)
    main = processes and threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        # the dashboard on localhost at a free port: None does not turn it off (dask/distributed#8136), 8787
        # may be taken, and ":0" would listen on every interface
        where = {"host": "127.0.0.1"} if processes else {}  # threads talk in-process, not over TCP
        cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=processes,
                               dashboard_address="127.0.0.1:0", silence_logs=50, **where)
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)
    return Client(cluster, set_as_default=False), cluster
