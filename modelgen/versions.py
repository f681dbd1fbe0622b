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

    An imported module's ``__version__``, else the name of its ``<name>-<version>.dist-info`` directory on
    ``sys.path``, else importlib.metadata (eggs, unusual layouts).
    """
    module = sys.modules.get(package)
    if module is not None and isinstance(getattr(module, "__version__", None), str):
        return module.__version__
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
