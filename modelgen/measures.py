"""Response measures of gear trains from recorded motion.

Dynamic factor of mesh i: the largest elastic mesh force k_i(t) f(u_i) over the
recorded periods divided by the nominal static mesh force, i.e. the total
static load along the lines of action divided by the number of meshes (the
normalisation the paper's 0.98 < 1 on the lightly loaded mesh points to).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .equilibrium import StaticResult
from .numeric.casadi_model import CasadiModel
from .solvers.integrate import Trajectory

COORDINATE_KINDS = ("mesh", "shaft", "axial", "bearing", "support", "coordinate")
DYNAMIC_FACTOR_DEFINITION = (
    "dynamic factor = max over the recorded periods of the elastic mesh force k(t) f(u) "
    "divided by the nominal static mesh force (total static mesh load / number of meshes)"
)
REGIMES = ("no separation", "single-sided impact", "double-sided impact")


def coordinate_indices(model: CasadiModel) -> dict[str, int]:
    """Output index of every named coordinate (states and dependent ones)."""
    return {o.name: i for i, o in enumerate(model.outputs) if o.kind in COORDINATE_KINDS}


def mesh_indices(model: CasadiModel) -> list[tuple[str, int, int, int]]:
    """(mesh coordinate, deflection index, elastic force index, half-backlash index) per mesh."""
    names = {o.name: i for i, o in enumerate(model.outputs)}
    return [(o.name, names[o.name], names[f"Fe_{o.name}"], names[f"w_{o.name}"])
            for o in model.outputs if o.kind == "mesh"]


def contact_regime(deflection: np.ndarray, half_backlash: float) -> str:
    """No separation, single-sided impact (drive flank only) or double-sided impact (back flank too)."""
    if half_backlash <= 0:
        return "no separation"
    side = 1.0 if np.mean(deflection) >= 0 else -1.0
    r = side * deflection / half_backlash
    if r.min() > 1.0:
        return REGIMES[0]
    if r.min() >= -1.0:
        return REGIMES[1]
    return REGIMES[2]


def periodicity(samples: np.ndarray, tolerance: float = 1e-6) -> tuple[int | None, str]:
    """Smallest n with samples[k + n] = samples[k] over the record (period-n motion)."""
    R = len(samples)
    scale = max(np.abs(samples).max(), 1e-300)
    for n in range(1, R // 2 + 1):
        if np.max(np.abs(samples[n:] - samples[:-n])) <= tolerance * scale:
            return n, f"period-{n}"
    return None, f"no period up to {R // 2} in {R} recorded periods (quasi-periodic, chaotic or not settled)"


@dataclass(frozen=True)
class MeshResponse:
    """The response of one mesh over the recorded periods: contact regime, dynamic factor, force extremes, static force
    and share, separation fraction.
    """

    name: str
    regime: str
    dynamic_factor_max: float
    force_max_n: float
    force_min_n: float
    static_force_n: float
    static_share: float
    separation_fraction: float
    share_mean: float
    share_min: float
    share_max: float


@dataclass(frozen=True)
class ResponseSummary:
    """Steady response at one frequency; coordinates are divided by the length scale."""

    omega: float
    f_mesh_hz: float
    length_scale: float
    coordinates: dict[str, dict[str, float]]
    meshes: tuple[MeshResponse, ...]
    nominal_mesh_force_n: float
    period: int | None
    periodicity: str
    spectrum_hz: np.ndarray
    spectrum: dict[str, np.ndarray]

    @property
    def u_max(self) -> dict[str, float]:
        """Largest value of each coordinate over the recorded periods (divided by the length scale)."""
        return {k: v["max"] for k, v in self.coordinates.items()}

    @property
    def u_min(self) -> dict[str, float]:
        """Smallest value of each coordinate over the recorded periods (divided by the length scale)."""
        return {k: v["min"] for k, v in self.coordinates.items()}


def summarize(model: CasadiModel, trajectory: Trajectory, omega_h: float, length: float,
              static: StaticResult | None) -> ResponseSummary:
    """All response measures of one recorded trajectory."""
    Y = trajectory.outputs
    coords = {}
    for name, i in coordinate_indices(model).items():
        u = Y[:, i] / length
        coords[name] = {"max": float(u.max()), "min": float(u.min()), "mean": float(u.mean()),
                        "rms": float(np.sqrt(np.mean(u**2))), "amplitude": float((u.max() - u.min()) / 2)}
    nominal = static.nominal_mesh_force_n if static else float("nan")
    meshes = []
    indices = mesh_indices(model)
    total = np.sum([Y[:, ifo] for _, _, ifo, _ in indices], axis=0) if indices else None
    for k, (name, iu, ifo, iw) in enumerate(indices):
        u, force, w = Y[:, iu], Y[:, ifo], float(Y[0, iw])
        with np.errstate(invalid="ignore", divide="ignore"):
            share = np.where(total > 0, force / total, np.nan)
        static_force = static.mesh_force_n[k] if static else float("nan")
        static_share = static.load_share[k] if static else float("nan")
        meshes.append(MeshResponse(
            name=name, regime=contact_regime(u, w),
            dynamic_factor_max=float(force.max() / nominal) if static and nominal else float("nan"),
            force_max_n=float(force.max()), force_min_n=float(force.min()),
            static_force_n=static_force, static_share=static_share,
            separation_fraction=float(np.mean(np.abs(u) <= w)),
            share_mean=float(np.nanmean(share)) if np.any(np.isfinite(share)) else float("nan"),
            share_min=float(np.nanmin(share)) if np.any(np.isfinite(share)) else float("nan"),
            share_max=float(np.nanmax(share)) if np.any(np.isfinite(share)) else float("nan"),
        ))
    # Spectrum over whole recorded periods (the last sample closes the record, drop it).
    samples = Y[:-1]
    dt_model = trajectory.times[1] - trajectory.times[0]
    freqs = np.fft.rfftfreq(len(samples), d=dt_model / omega_h)
    spectrum = {}
    for name, i in coordinate_indices(model).items():
        signal = samples[:, i] / length
        spectrum[name] = 2 * np.abs(np.fft.rfft(signal - signal.mean())) / len(signal)
    period, text = periodicity(trajectory.poincare)
    return ResponseSummary(
        omega=trajectory.omega, f_mesh_hz=trajectory.omega * omega_h / (2 * np.pi), length_scale=length,
        coordinates=coords, meshes=tuple(meshes), nominal_mesh_force_n=nominal, period=period,
        periodicity=text, spectrum_hz=freqs, spectrum=spectrum,
    )


@dataclass(frozen=True)
class Jump:
    """An amplitude discontinuity of a sweep between two neighbouring frequencies, in one direction and coordinate."""

    direction: str
    f_from_hz: float
    f_to_hz: float
    coordinate: str
    amplitude_from: float
    amplitude_to: float


def detect_jumps(direction: str, f_hz: np.ndarray, amplitude: np.ndarray, coordinate: str,
                 relative: float = 0.1, factor: float = 2.5) -> list[Jump]:
    """Amplitude discontinuities between neighbouring frequencies of one sweep.

    A step counts as a jump when it exceeds ``relative`` times the range of the
    amplitude over the sweep and ``factor`` times each neighbouring step: a
    steep but smooth resonance flank has neighbouring steps of similar size.
    """
    if len(amplitude) < 3:
        return []
    steps = np.abs(np.diff(amplitude))
    span = amplitude.max() - amplitude.min()
    if span <= 0:
        return []
    jumps = []
    for i, step in enumerate(steps):
        neighbours = [steps[j] for j in (i - 1, i + 1) if 0 <= j < len(steps)]
        if step > relative * span and step > factor * max(neighbours):
            jumps.append(Jump(direction, float(f_hz[i]), float(f_hz[i + 1]), coordinate,
                              float(amplitude[i]), float(amplitude[i + 1])))
    return jumps


Band = tuple[float, float]


def hysteresis_bands(f_hz: np.ndarray, first: np.ndarray, second: np.ndarray, relative: float = 0.05,
                     floor: float = 0.01) -> tuple[Band, ...]:
    """Frequency intervals where two sweeps over one grid settle on different motions.

    This is the multi-valued band as a pair of up/down sweeps sees it (the
    paper's criterion). A grid point counts when the two amplitudes differ by
    more than ``relative`` times the larger of them and by more than ``floor``
    times the largest amplitude of either sweep. Each band runs from its first
    to its last differing grid point; the true edge lies within one step outside.
    """
    f_hz, first, second = (np.asarray(a, dtype=float) for a in (f_hz, first, second))
    if not f_hz.shape == first.shape == second.shape:
        raise ValueError("the frequencies and both amplitude arrays need the same length")
    gap = np.abs(first - second)
    scale = max(float(np.max(np.abs(first), initial=0.0)), float(np.max(np.abs(second), initial=0.0)))
    differs = (gap > relative * np.maximum(np.abs(first), np.abs(second))) & (gap > floor * scale)
    # runs of True: rising and falling edges of the padded mask
    edges = np.flatnonzero(np.diff(np.concatenate([[0], differs.astype(int), [0]])))
    return tuple((float(f_hz[a]), float(f_hz[b - 1])) for a, b in zip(edges[::2], edges[1::2]))


def multivalued_bands(f_along_branch: np.ndarray, fold_f: np.ndarray) -> tuple[Band, ...]:
    """Frequency intervals that a continuation branch crosses at least three times.

    ``f_along_branch`` is the frequency at successive points of the branch and
    ``fold_f`` the located fold frequencies, which with the branch's two ends
    (a branch that starts or ends inside a stretch of several solutions) are the
    only places the count of crossings can change; adjacent multi-valued
    intervals are merged.
    """
    f = np.asarray(f_along_branch, dtype=float)
    ends = {float(f[0]), float(f[-1])} if len(f) else set()
    # not np.unique: it imports numpy.ma
    edges = sorted({float(v) for v in np.asarray(fold_f, dtype=float).ravel()} | ends)
    bands: list[list[float]] = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        middle = 0.5 * (lo + hi)
        crossings = np.count_nonzero(np.diff(np.sign(f - middle)) != 0)
        if crossings >= 3:
            if bands and bands[-1][1] == lo:
                bands[-1][1] = float(hi)
            else:
                bands.append([float(lo), float(hi)])
    return tuple((lo, hi) for lo, hi in bands)
