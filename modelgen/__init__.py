"""modelgen: symbolic-to-numeric model generator for the nonlinear dynamics of gear trains.

Typical use::

    from modelgen import load_model
    model = load_model("double-mesh-helical", {"case": "II"})
    model.reduced.dependencies      # stated dependencies among relative coordinates
    loaded = model.compiled()       # generated C, compiled and loaded
"""

from .errors import ModelgenError
from .pipeline import Model, load_model, resolve_definition
from .symbolic.functions import Backlash, BacklashEnergy, Contact
from .symbolic.lagrangian import LagrangianSpec

__all__ = [
    "Backlash", "BacklashEnergy", "Contact", "LagrangianSpec", "Model", "ModelgenError",
    "load_model", "resolve_definition",
]
__version__ = "0.1.0"
