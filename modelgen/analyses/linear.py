"""Linear analysis, the API behind ``modelgen static`` and ``modelgen modes``.

Static mesh forces and load share (the equilibrium itself lives with the model,
:mod:`modelgen.equilibrium`), natural frequencies and mode shapes of the
time-averaged, in-contact model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..equilibrium import StaticResult, coordinate_outputs, split, static_equilibrium
from ..errors import SolveError
from ..numeric.codegen import LoadedModel, virtual_machine
from ..pipeline import Model

__all__ = ["ModesResult", "StaticResult", "modes", "natural_modes", "static_equilibrium", "statics"]


@dataclass(frozen=True)
class ModesResult:
    """Natural frequencies and mode shapes of the linear, mean-stiffness model."""

    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray  # (n_modes, n_coordinates), each row scaled to max |entry| = 1
    coordinate_names: tuple[str, ...]
    rigid_body_modes: int


def linear_models(model: Model) -> tuple[LoadedModel, LoadedModel]:
    """The time-averaged and the in-contact linear model, on the virtual machine.

    Linear analysis needs a handful of evaluations: the virtual machine is faster than compiling.
    """
    return virtual_machine(model.mean_casadi), virtual_machine(model.linear_casadi)


def statics(model: Model) -> StaticResult:
    """Static equilibrium under the period-averaged loads (mesh forces, load share, deflections)."""
    return model.static()


def modes(model: Model, static: StaticResult | None = None) -> "ModesResult":
    """Natural frequencies and mode shapes about the static equilibrium."""
    _, linear = linear_models(model)
    p = linear.model.parameter_vector(0.0)
    static = static if static is not None else model.static()
    return natural_modes(linear, p, model.rigid_body_mode_count, about=static.state)


def natural_modes(linear: LoadedModel, p: np.ndarray, rigid_body_modes: int = 0,
                  about: np.ndarray | None = None) -> ModesResult:
    """Eigen-analysis of y'' = -K (y - y0) - C y' (SI form), linearised about ``about`` (SI y0).

    For gear trains ``linear`` is the in-contact, mean-stiffness model, which is
    affine, so the point does not matter; for other models pass the static state.
    """
    n = split(linear)
    p_si = np.array(p, dtype=float)
    omega_h, length = linear.scales(p)
    p_si[0] = p[0] * omega_h
    x0 = np.zeros(2 * n) if about is None else np.concatenate([about, np.zeros(n)])
    jac = linear.evaluate("jac_x", 0.0, x0, p_si, form="si")
    K, C = -jac[n:, :n], -jac[n:, n:]
    eigenvalues, vectors = np.linalg.eig(K)
    if np.any(np.abs(eigenvalues.imag) > 1e-8 * np.abs(eigenvalues).max()):
        raise SolveError("modes: the stiffness operator has complex eigenvalues (non-conservative coupling)")
    eigenvalues, vectors = eigenvalues.real, vectors.real
    order = np.argsort(eigenvalues)
    eigenvalues, vectors = eigenvalues[order], vectors[:, order]
    if np.any(eigenvalues < -1e-9 * max(1.0, np.abs(eigenvalues).max())):
        raise SolveError("modes: negative stiffness eigenvalue (the in-contact model is unstable)")
    frequencies = np.sqrt(np.clip(eigenvalues, 0, None)) / (2 * np.pi)

    state_matrix = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -C]])
    damped = np.linalg.eigvals(state_matrix)
    damped = damped[damped.imag >= 0]
    damped = damped[np.argsort(np.abs(damped))][:n]
    ratios = np.array([-d.real / abs(d) if abs(d) > 0 else 0.0 for d in damped])

    coordinate_idx = coordinate_outputs(linear)
    names = tuple(linear.model.outputs[i].name for i in coordinate_idx)
    base = linear.evaluate("outputs", 0.0, np.zeros(2 * n), p_si, form="si").ravel()[coordinate_idx]
    shapes = []
    for k in range(n):
        x = np.concatenate([vectors[:, k], np.zeros(n)])
        shape = linear.evaluate("outputs", 0.0, x, p_si, form="si").ravel()[coordinate_idx] - base
        peak = shape[np.argmax(np.abs(shape))]
        shapes.append(shape / peak if peak != 0 else shape)
    return ModesResult(
        frequencies_hz=frequencies,
        damping_ratios=ratios,
        shapes=np.array(shapes),
        coordinate_names=names,
        rigid_body_modes=rigid_body_modes,
    )
