"""What linear analysis reads from the SymPy reduction, kept in the derivation cache.

``modes`` types the modes of a planetary set from the physical mode shapes, which
need the reduction's maps (q = B y + N phi, the mass matrix M) and the bodies'
radii; ``static`` labels the deflections with the units of the reduced
coordinates. All of it is symbolic in the parameters, so it is stored once per
derivation key, as the model's functions are: the maps as a serialised CasADi
function of p = [Omega, parameters...], the names and units as JSON. A warm run
evaluates the maps at its own values and needs no SymPy. The cold run evaluates
the same function, so cold and warm runs give the same numbers to the bit.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Mapping

import numpy as np

from . import model_cache

if TYPE_CHECKING:
    from ..equilibrium import StaticResult
    from ..pipeline import Model
    from ..symbolic.reduce import ReducedModel

STAGE = "linear-info"
VERSION = 1  # of this stage's layout


@dataclass(frozen=True)
class Body:
    """One rigid body of a gear train, as the mode types read it (see ``BodyCoordinates``)."""

    name: str
    role: str  # "planet", "carrier" or "gear"
    rotation: str | None  # name of its angle coordinate (None if held)
    translations: tuple[str, ...]  # names of its centre's coordinates


@dataclass(frozen=True)
class ModeMaps:
    """The reduction's maps at one set of parameter values (SI)."""

    physical: np.ndarray  # B: q = B y + N phi
    rigid: np.ndarray  # N: rigid-body modes as columns
    mass: np.ndarray  # M: mass matrix in the physical coordinates
    radii: Mapping[str, float]  # base radius of each body that rotates


@dataclass(frozen=True)
class LinearInfo:
    """Names, units and maps of one derivation, independent of the parameter values."""

    coordinate_units: Mapping[str, str]  # unit of each reduced (relative or independent) coordinate
    physical_coordinates: tuple[str, ...]
    bodies: tuple[Body, ...]
    parameter_names: tuple[str, ...]  # p[1:] of the maps function
    maps_function: object | None  # CasADi Function p -> [B; N; M; radii] (row-major), None without planets
    rigid_body_modes: int
    independent: int  # number of independent coordinates (columns of B)

    @property
    def planetary(self) -> bool:
        """Whether the model has planets (a carrier with planet bodies)."""
        return any(b.role == "planet" for b in self.bodies)

    def maps(self, values) -> ModeMaps:
        """B, N, M and the radii at ``values`` (a :class:`~modelgen.params.ParameterValues`)."""
        if self.maps_function is None:
            raise ValueError("this model has no planets: its maps were not stored")
        p = np.array([0.0] + [float(values[name]) for name in self.parameter_names])
        flat = np.array(self.maps_function(p), dtype=float).ravel()
        n, d, r = len(self.physical_coordinates), self.independent, self.rigid_body_modes
        rotating = [b.name for b in self.bodies if b.rotation is not None]
        sizes = np.cumsum([n * d, n * r, n * n])
        B, N, M, radii = np.split(flat, sizes)
        return ModeMaps(B.reshape(n, d), N.reshape(n, r), M.reshape(n, n),
                        dict(zip(rotating, map(float, radii))))


def linear_info(model: "Model") -> LinearInfo:
    """The model's :class:`LinearInfo`, from the derivation cache when it is there (else built and stored)."""
    if "_linear_info" in model.__dict__:
        return model.__dict__["_linear_info"]
    key = model.derivation_key
    info = None
    if key is not None:
        data = model_cache.load(key, STAGE)
        info = _from_data(data) if data is not None else None
    if info is None:
        info, data = _build(model.reduced)
        if key is not None:
            model_cache.store(key, STAGE, data)
    model.__dict__["_linear_info"] = info
    return info


def _build(reduced: "ReducedModel") -> tuple[LinearInfo, dict]:
    spec = reduced.spec
    bodies = tuple(Body(b.name, b.role, b.rotation, tuple(b.translations)) for b in spec.bodies)
    function = _maps_function(reduced) if any(b.role == "planet" for b in bodies) else None
    data = {
        "format": model_cache.FORMAT, "version": VERSION,
        "coordinate_units": [[c.name, c.unit] for c in reduced.coordinates],
        "physical_coordinates": [q.name for q in spec.coordinates],
        "bodies": [[b.name, b.role, b.rotation, list(b.translations)] for b in bodies],
        "parameter_names": [s.name for s in spec.parameters],
        "maps": function.serialize() if function is not None else None,
        "rigid_body_modes": len(reduced.rigid_body_modes),
        "independent": reduced.dimension(),
    }
    return _from_data(data, function), data


def _maps_function(reduced: "ReducedModel"):
    """p -> [B; N; M; radii of the rotating bodies], each matrix row by row."""
    import casadi as ca
    import sympy as sp

    from .to_casadi import SympyToCasadi

    spec = reduced.spec
    params = list(spec.parameters)
    p = ca.SX.sym("p", 1 + len(params))
    symbols = {spec.omega: p[0], **{s: p[1 + i] for i, s in enumerate(params)}}
    convert = SympyToCasadi(symbols, dict(spec.definitions), parameters=set(params) | {spec.omega})
    n = len(spec.coordinates)
    rigid = sp.Matrix([list(m) for m in reduced.rigid_body_modes]).T if reduced.rigid_body_modes else sp.zeros(n, 0)
    entries = []
    for matrix in (reduced.physical_map, rigid, reduced.symbolic.mass_matrix):
        entries += [matrix[i, j] for i in range(matrix.rows) for j in range(matrix.cols)]
    entries += [b.radius for b in spec.bodies if b.rotation is not None]
    return ca.Function("mode_maps", [p], [convert.vector(entries)], ["p"], ["maps"])


def _from_data(data: dict, function=None) -> LinearInfo | None:
    """The stored info (the maps deserialised when there are planets); None if the data is unusable."""
    try:
        if data.get("version") != VERSION:
            return None
        maps = function
        if maps is None and data["maps"] is not None:
            import casadi as ca

            maps = ca.Function.deserialize(data["maps"])
        return LinearInfo(
            coordinate_units={str(name): str(unit) for name, unit in data["coordinate_units"]},
            physical_coordinates=tuple(data["physical_coordinates"]),
            bodies=tuple(Body(str(n), str(r), rot, tuple(t)) for n, r, rot, t in data["bodies"]),
            parameter_names=tuple(data["parameter_names"]),
            maps_function=maps,
            rigid_body_modes=int(data["rigid_body_modes"]),
            independent=int(data["independent"]),
        )
    except (KeyError, TypeError, ValueError, RuntimeError, AttributeError):
        return None


def stored_static(model: "Model", compute: "Callable[[], StaticResult]") -> "StaticResult":
    """The static equilibrium at the model's values from the derivation cache's small results, else computed
    (``compute``) and kept there: a warm ``static``, ``simulate`` or ``loadshare`` then starts neither CasADi
    nor its virtual machine for a Newton solve whose answer is known. A failed solve is not kept."""
    from ..equilibrium import StaticResult

    key = model.derivation_key
    if key is None:
        return compute()
    parameters = hashlib.sha256(model.mean_casadi.parameter_vector(0.0).tobytes()).hexdigest()[:24]
    data = model_cache.load_value(key, parameters, "static")
    if isinstance(data, dict):
        try:
            return StaticResult.from_data(data)
        except (KeyError, TypeError, ValueError, AttributeError):
            pass
    result = compute()
    model_cache.store_value(key, parameters, "static", result.to_data())
    return result
