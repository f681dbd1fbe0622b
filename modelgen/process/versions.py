"""Installed package versions, without importing the package or importlib.metadata.

Every run keys its caches and records its provenance by the versions of CasADi, NumPy and SymPy; importing
importlib.metadata costs about 15 ms and CasADi about 12 ms at every start, while a warm run needs neither.
"""

from __future__ import annotations

import functools
import os
import sys


@functools.lru_cache(maxsize=None)
def installed_version(package: str) -> str | None:
    """The version of an installed distribution (None if it is not installed).

    From the name of its ``<name>-<version>.dist-info`` directory on ``sys.path`` (whether or not the package
    is imported, so that a cache key does not depend on it), else importlib.metadata (eggs, unusual layouts).
    """
    prefix = package.replace("-", "_").lower() + "-"
    for entry in sys.path:
        try:
            names = os.listdir(entry or ".")
        except OSError:
            continue
        for name in names:
            if name.endswith(".dist-info") and name.lower().startswith(prefix):
                return name[len(prefix):-len(".dist-info")]
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(package)
    except PackageNotFoundError:
        return None
