"""Sizes before allocation: what the machine can give, and a clear refusal of what it cannot."""

from __future__ import annotations

import os
from pathlib import Path

from .errors import SolveError


def available_bytes() -> int:
    """Memory this process can still allocate: MemAvailable (Linux), else the physical memory, capped by
    an address-space limit (``ulimit -v``) if one is set."""
    available = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                available = int(line.split()[1]) * 1024
                break
    except (OSError, ValueError, IndexError):
        pass
    if available is None:
        try:
            available = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (AttributeError, OSError, ValueError):
            available = 1 << 62  # unknown: refuse nothing
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY:
            available = min(available, soft)
    except (ImportError, OSError, ValueError):
        pass
    return available


def format_bytes(n: float) -> str:
    """'320 GB' (decimal units, three digits)."""
    if n < 1000:
        return f"{n:.0f} bytes"
    for unit in ("kB", "MB", "GB", "TB"):
        n /= 1000
        if n < 1000:
            return f"{n:.3g} {unit}"
    return f"{n / 1000:.3g} PB"


def require(needed: float, what: str, hint: str = "") -> None:
    """Refuse (SolveError) a computation that needs more memory than is available.

    ``what`` describes the sizes (it starts the message), ``hint`` says what would fit.
    """
    available = available_bytes()
    if needed > available:
        raise SolveError(f"{what} needs about {format_bytes(needed)} of memory, {format_bytes(available)} "
                         f"available{'; ' + hint if hint else ''}")
