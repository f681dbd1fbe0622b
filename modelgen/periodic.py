"""Old import path of :mod:`modelgen.analyses.shooting`, kept as a re-export for one release."""

from .analyses.shooting import shooting_for, shooting_response, shooting_start  # noqa: F401
