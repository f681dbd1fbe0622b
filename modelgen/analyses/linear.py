"""Linear analysis, the API behind ``modelgen static`` and ``modelgen modes``.

Static mesh forces and load share (the equilibrium itself lives with the model,
:mod:`modelgen.equilibrium`), natural frequencies and mode shapes of the
time-averaged, in-contact model, and for planetary sets the type of each mode.

Mode types of a planetary set (Lin and Parker, J. Vib. Acoust. 121, 1999),
read from the physical mode shape (mass-orthogonal to the rigid-body modes,
rotations as r*theta):

- rotational: the central members (sun, ring, carrier) only rotate and every
  planet moves alike in its own frame;
- translational: the central members only translate;
- planet: the central members do not move.

With equally spaced planets rotational modes are single, translational modes
come in degenerate pairs and planet modes have multiplicity N - 3; a shape
that fits none of the three (unequal spacing, N < 3) is "mixed".
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Mapping

import numpy as np

from ..equilibrium import StaticResult, coordinate_outputs, split, static_equilibrium
from ..process.errors import SolveError
from ..numeric.codegen import LoadedModel, virtual_machine
from ..numeric.linear_cache import Body, LinearInfo, ModeMaps, linear_info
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
    multiplicities: tuple[int, ...] = ()
    mode_types: tuple[str | None, ...] = ()
    vectors: np.ndarray | None = None  # (n_modes, n_states): eigenvectors in the independent coordinates (SI)


def linear_models(model: Model) -> tuple[LoadedModel, LoadedModel]:
    """The time-averaged and the in-contact linear model, on the virtual machine.

    Linear analysis needs a handful of evaluations: the virtual machine is faster than compiling.
    """
    return virtual_machine(model.mean_casadi), virtual_machine(model.linear_casadi)


def statics(model: Model) -> StaticResult:
    """Static equilibrium under the period-averaged loads (mesh forces, load share, deflections)."""
    return model.static()


MULTIPLICITY_TOLERANCE = 1e-6  # relative: frequencies this close count as one repeated frequency
SHAPE_TOLERANCE = 1e-5  # relative to the shape's norm: parts this small count as zero


def modes(model: Model, static: StaticResult | None = None) -> "ModesResult":
    """Natural frequencies and mode shapes about the static equilibrium (types for a planetary set)."""
    _, linear = linear_models(model)
    p = linear.model.parameter_vector(0.0)
    if static is None:
        try:
            static = model.static()
        except SolveError:  # no equilibrium (a driven rigid-body mode): the in-contact model is affine anyway
            static = None
    result = natural_modes(linear, p, model.rigid_body_mode_count,
                           about=static.state if static is not None else None)
    info = linear_info(model)
    if info.planetary:
        result = replace(result, mode_types=planetary_mode_types(info, info.maps(model.values), result.vectors))
    return result


def planetary_mode_types(info: LinearInfo, maps: ModeMaps, vectors: np.ndarray) -> tuple[str, ...]:
    """Rotational, translational, planet or mixed for each mode (module docstring)."""
    B, N, M = maps.physical, maps.rigid, maps.mass
    names = list(info.physical_coordinates)
    types = []
    for y in vectors:
        q = B @ y
        if N.shape[1]:
            q = q - N @ np.linalg.solve(N.T @ M @ N, N.T @ M @ q)
        parts = {b.name: _body_motion(b, q, names, maps.radii) for b in info.bodies}
        scale = np.linalg.norm(np.concatenate([v for pair in parts.values() for v in pair])) * SHAPE_TOLERANCE
        central = [parts[b.name] for b in info.bodies if b.role != "planet"]
        planets = [np.concatenate(parts[b.name]) for b in info.bodies if b.role == "planet"]
        rotates = any(np.linalg.norm(r) > scale for r, _ in central)
        translates = any(np.linalg.norm(t) > scale for _, t in central)
        alike = all(np.linalg.norm(v - planets[0]) <= scale for v in planets)
        if not rotates and not translates:
            types.append("planet")
        elif not translates and alike:
            types.append("rotational")
        elif not rotates:
            types.append("translational")
        else:
            types.append("mixed")
    return tuple(types)


def _body_motion(body: Body, q: np.ndarray, names: list[str],
                 radii: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """(rotation as r*theta, translations) of one body in a physical shape."""
    rotation = np.zeros(1)
    if body.rotation is not None:
        rotation = np.array([radii[body.name] * q[names.index(body.rotation)]])
    translation = np.array([q[names.index(t)] for t in body.translations])
    return rotation, translation


def multiplicities(frequencies: np.ndarray) -> tuple[int, ...]:
    """For each frequency, how many frequencies (itself included) coincide with it."""
    counts = []
    for f in frequencies:
        close = np.abs(frequencies - f) <= MULTIPLICITY_TOLERANCE * max(abs(f), 1e-12)
        counts.append(int(np.count_nonzero(close)))
    return tuple(counts)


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
        multiplicities=multiplicities(frequencies),
        vectors=vectors.T.copy(),
    )
