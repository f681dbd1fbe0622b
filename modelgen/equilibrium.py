"""Static equilibrium of a model under its period-averaged loads.

Works on loaded model functions only: the time-averaged model, started from the
time-averaged, in-contact (linear) model, both in the scaled form, where the
unknowns are of order one. The model's rest state (the start of every time
integration and periodic solve) is this equilibrium.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .process.errors import SolveError
from .numeric.codegen import LoadedModel


@dataclass(frozen=True)
class StaticResult:
    """Static equilibrium under the mean loads.

    ``coordinates`` holds every named relative coordinate in SI units;
    ``mesh_force_n`` the elastic mesh forces k_m f(u) in mesh order.
    """

    state_names: tuple[str, ...]
    state: np.ndarray
    length_scale: float
    coordinates: dict[str, float]
    mesh_names: tuple[str, ...]
    mesh_force_n: tuple[float, ...]
    newton_iterations: int

    @property
    def load_share(self) -> tuple[float, ...]:
        """Each mesh's share of the summed static mesh forces (zeros if they sum to zero)."""
        total = sum(self.mesh_force_n)
        if total == 0:
            return tuple(0.0 for _ in self.mesh_force_n)
        return tuple(f / total for f in self.mesh_force_n)

    @property
    def nominal_mesh_force_n(self) -> float:
        """Equal-share static force: total static mesh load divided by the number of meshes."""
        return sum(self.mesh_force_n) / len(self.mesh_force_n) if self.mesh_force_n else 0.0

    def to_data(self) -> dict:
        """JSON-ready form (floats as Python writes them, so :meth:`from_data` gives the same numbers to the bit)."""
        return {"state_names": list(self.state_names), "state": [float(v) for v in self.state],
                "length_scale": float(self.length_scale), "coordinates": dict(self.coordinates),
                "mesh_names": list(self.mesh_names), "mesh_force_n": list(self.mesh_force_n),
                "newton_iterations": int(self.newton_iterations)}

    @classmethod
    def from_data(cls, data: dict) -> "StaticResult":
        """The result from :meth:`to_data`'s dictionary, the same numbers to the bit."""
        return cls(state_names=tuple(str(n) for n in data["state_names"]),
                   state=np.array(data["state"], dtype=float), length_scale=float(data["length_scale"]),
                   coordinates={str(k): float(v) for k, v in data["coordinates"].items()},
                   mesh_names=tuple(str(n) for n in data["mesh_names"]),
                   mesh_force_n=tuple(float(f) for f in data["mesh_force_n"]),
                   newton_iterations=int(data["newton_iterations"]))


def split(loaded: LoadedModel) -> int:
    """Number of generalised coordinates of a loaded model: the state is (positions, rates), split at this index."""
    return loaded.model.n_dof


def _mesh_outputs(loaded: LoadedModel) -> list[int]:
    return [i for i, o in enumerate(loaded.model.outputs) if o.kind == "mesh_elastic_force"]


def coordinate_outputs(loaded: LoadedModel) -> list[int]:
    """Indices of the outputs that are coordinates (mesh, shaft, axial, bearing, support and user coordinates), not
    rates.
    """
    rates = {o.name for o in loaded.model.outputs if o.kind.endswith("_rate") or o.kind == "rate"}
    kinds = {"mesh", "shaft", "axial", "bearing", "support", "coordinate", "user"}
    return [i for i, o in enumerate(loaded.model.outputs) if o.kind in kinds and o.name not in rates]


def static_equilibrium(mean: LoadedModel, linear: LoadedModel, p: np.ndarray,
                       tolerance: float = 1e-12, max_iterations: int = 50) -> StaticResult:
    """Newton on y'' = 0 (velocities zero) of the time-averaged model.

    The start is the equilibrium of the in-contact linear model. Where the
    true Jacobian is singular (a mesh inside its gap, as at that start, where
    the static deflections are far smaller than the backlash) the in-contact
    stiffness is used instead; the dead-zone law is piecewise linear, so the
    iteration ends in a few steps once the contact pattern is right.
    """
    n = split(mean)
    x = np.zeros(2 * n)
    a0 = linear.evaluate("rhs", 0.0, x, p).ravel()[n:]
    K = linear.evaluate("jac_x", 0.0, x, p)[n:, :n]
    try:
        y = _shift_into_contact(mean, p, np.linalg.solve(K, -a0))
    except np.linalg.LinAlgError:
        raise SolveError("static equilibrium: the in-contact stiffness is singular "
                         "(a rotation or centre without support: the train is not restrained)") from None
    for iteration in range(1, max_iterations + 1):
        x[:n] = y
        residual = mean.evaluate("rhs", 0.0, x, p).ravel()[n:]
        jacobian = mean.evaluate("jac_x", 0.0, x, p)[n:, :n]
        if not np.all(np.isfinite(residual)):
            raise SolveError(f"static equilibrium: non-finite residual at Newton iteration {iteration}")
        if np.linalg.matrix_rank(jacobian) < n:
            jacobian = K
        step = np.linalg.solve(jacobian, -residual)
        y = y + step
        if np.max(np.abs(step)) <= tolerance * max(1.0, np.max(np.abs(y))):
            break
    else:
        raise SolveError(f"static equilibrium: Newton did not converge in {max_iterations} iterations")
    x[:n] = y
    residual = mean.evaluate("rhs", 0.0, x, p).ravel()[n:]
    if np.max(np.abs(residual)) > 1e-8 * max(1.0, np.max(np.abs(a0))):
        raise SolveError("static equilibrium: no equilibrium found (is the train restrained?)")
    _, length = mean.scales(p)
    outputs = mean.evaluate("outputs", 0.0, x, p).ravel()
    names = [o.name for o in mean.model.outputs]
    coordinates = {names[i]: float(outputs[i]) for i in coordinate_outputs(mean)}
    mesh_idx = _mesh_outputs(mean)
    return StaticResult(
        state_names=mean.model.state_names[:n],
        state=y * length,
        length_scale=length,
        coordinates=coordinates,
        mesh_names=tuple(names[i].removeprefix("Fe_") for i in mesh_idx),
        mesh_force_n=tuple(float(outputs[i]) for i in mesh_idx),
        newton_iterations=iteration,
    )


def _shift_into_contact(mean: LoadedModel, p: np.ndarray, y_linear: np.ndarray) -> np.ndarray:
    """Move each mesh of the linear solution out of its gap by its half backlash.

    Static deflections are often far smaller than the backlash, so the linear
    solution lies inside every gap, where the dead zone gives no force and no
    stiffness. The shifted state keeps the linear solution's elastic deflections.
    """
    n = split(mean)
    outputs = mean.model.outputs
    coords = coordinate_outputs(mean)
    names = [o.name for o in outputs]
    half = {names[i].removeprefix("w_"): i for i, o in enumerate(outputs) if o.kind == "mesh_half_backlash"}
    if not half:
        return y_linear

    def coordinate_values(y: np.ndarray) -> np.ndarray:
        return mean.evaluate("outputs", 0.0, np.concatenate([y, np.zeros(n)]), p).ravel()

    base = coordinate_values(np.zeros(n))
    R = np.column_stack([coordinate_values(e)[coords] - base[coords] for e in np.eye(n)])
    target = coordinate_values(y_linear)
    goal = target[coords].copy()
    for row, index in enumerate(coords):
        if names[index] in half:
            goal[row] += np.sign(target[index]) * target[half[names[index]]]
    return np.linalg.lstsq(R, goal - base[coords], rcond=None)[0]
