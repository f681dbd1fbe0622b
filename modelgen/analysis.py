"""Old import path of :mod:`modelgen.measures`, kept as a re-export for one release."""

from .measures import *  # noqa: F401,F403
from .measures import (Band, Jump, MeshResponse, ResponseSummary, contact_regime, coordinate_indices,  # noqa: F401
                       detect_jumps, hysteresis_bands, mesh_indices, multivalued_bands, periodicity, summarize)
