"""Old import path of :mod:`modelgen.analyses.hb`, kept as a re-export for one release."""

from .analyses.hb import frequency_response, harmonic_balance, parameter_response, starting_guess  # noqa: F401
from .responses import FrequencyResponse, ResponseEvent, ResponsePoint  # noqa: F401
from .solvers.continuation import default_step  # noqa: F401
from .solvers.hb import HBProblem  # noqa: F401
