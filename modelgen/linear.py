"""Old import path of :mod:`modelgen.analyses.linear` and :mod:`modelgen.equilibrium`, kept for one release."""

from .analyses.linear import ModesResult, natural_modes  # noqa: F401
from .equilibrium import StaticResult, static_equilibrium  # noqa: F401
