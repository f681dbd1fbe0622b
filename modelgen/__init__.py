"""modelgen: symbolic-to-numeric model generator for the nonlinear dynamics of gear trains.

Typical use::

    from modelgen import load_model
    model = load_model("double-mesh-helical", {"case": "II"})
    model.reduced.dependencies      # stated dependencies among relative coordinates
    loaded = model.compiled()       # generated C, compiled and loaded
"""

from .process.errors import ModelgenError
from .pipeline import Model, load_model, resolve_definition

_SYMBOLIC = {"Backlash": "functions", "BacklashEnergy": "functions", "Contact": "functions",
             "Stop": "functions", "StopEnergy": "functions", "LagrangianSpec": "lagrangian"}


def __getattr__(name: str):
    """The SymPy-based names are imported on first use, so ``import modelgen`` stays light."""
    if name in _SYMBOLIC:
        import importlib

        return getattr(importlib.import_module(f".symbolic.{_SYMBOLIC[name]}", __name__), name)
    raise AttributeError(f"module 'modelgen' has no attribute '{name}'")

__all__ = [
    "Backlash", "BacklashEnergy", "Contact", "LagrangianSpec", "Model", "ModelgenError", "Stop", "StopEnergy",
    "load_model", "resolve_definition",
]
__version__ = "0.1.0"
