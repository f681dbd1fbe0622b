"""The values a gear geometry determines for the built-in models (see :mod:`modelgen.gears.binding`).

Per mesh: the pair geometry, its ISO 6336-1 stiffnesses and the stiffness curve
over a mesh period from the chosen source; the model then takes the base radii,
``k_mesh = k_mean``, ``kappa`` and the unit wave's Fourier coefficients. The
planetary set meshes the sun with each planet at the sun mesh's working centre
distance (which sets the carrier radius) and the ring with each planet at the
same distance; the planet's tip is the one shortened for its sun mesh.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

from ..process.errors import ParameterError
from ..params import ParameterValues
from .binding import MAX_TERMS, Binding
from .geometry import GearPairGeometry, GearPairInput, GeometryError, pair_geometry
from .iso6336 import IsoStiffness, iso_stiffness
from .stiffness import MeshStiffness, mesh_stiffness


@dataclass(frozen=True)
class MeshReport:
    """Everything computed for one mesh of a geometry-defined model."""

    name: str
    geometry: GearPairGeometry
    iso: IsoStiffness
    curve: MeshStiffness
    source: str
    terms: int
    k_mean: float

    @property
    def kappa(self) -> float:
        """Relative stiffness variation of the mesh's stiffness curve."""
        return self.curve.kappa


@dataclass(frozen=True)
class GeometryReport:
    """The gear geometry and stiffness of every mesh of a model set from its drawing (one :class:`MeshReport` per
    mesh).
    """

    meshes: tuple[MeshReport, ...]


def opposite_hand_phase(geom: GearPairGeometry) -> float:
    """Phase of the seed train's second mesh (the other hand) after the first, in radians of the mesh cycle.

    The two helices are taken as aligned where the halves meet (a double-helical pair). With the contact at
    axial position y shifted by ``y tan(beta_b)`` along the line of action, one hand's stiffness is the mean
    of the pair curve over the window [x - 2 pi eps_beta, x] and the other's over [x, x + 2 pi eps_beta]:
    the second is the first advanced by ``2 pi eps_beta`` (modulo 2 pi). Set ``phase_2`` for another clocking.
    """
    return 2 * math.pi * (geom.eps_beta % 1.0)


def _pair_input(values: ParameterValues, **kw) -> GearPairInput:
    a_w = float(values["a_w"])
    common = dict(
        m_n=float(values["m_n"]), alpha_n_deg=float(values["alpha_n_deg"]), b=float(values["b"]),
        h_aP=float(values["h_aP"]), h_fP=float(values["h_fP"]), rho_fP=float(values["rho_fP"]),
        a_w=a_w if a_w > 0 else None, E=float(values["E"]), nu=float(values["nu"]),
    )
    common.update(kw)
    return GearPairInput(**common)


@functools.lru_cache(maxsize=64)
def _mesh(name: str, data: GearPairInput, source: str, terms: int | None) -> MeshReport:
    try:
        geom = pair_geometry(data)
        iso = iso_stiffness(geom)
        curve = mesh_stiffness(geom, source, iso=iso)
    except GeometryError as exc:
        raise GeometryError(f"{name}: {exc}") from None
    n = curve.terms_for() if terms is None else terms
    k_mean = iso.k_mean if source == "iso6336" else curve.k_mean
    if not curve.kappa < 1.0:
        raise GeometryError(f"{name}: the stiffness varies by kappa = {curve.kappa:.3g} >= 1 of its mean")
    return MeshReport(name, geom, iso, curve, source, n, k_mean)


def _terms(values: ParameterValues) -> int | None:
    if not values.is_set("n_fourier"):
        return None
    n = int(values["n_fourier"])
    if n > MAX_TERMS:
        raise ParameterError(f"a geometry's stiffness wave keeps at most {MAX_TERMS} Fourier terms, "
                             f"n_fourier = {n} asked for more")
    return n


def _waves(prefix: str, report: MeshReport, terms: int) -> dict[str, float]:
    out = {f"{prefix}_{c}{n}": 0.0 for n in range(1, MAX_TERMS + 1) for c in ("a", "b")}
    for n, (a, b) in enumerate(report.curve.wave(terms), start=1):
        out[f"{prefix}_a{n}"], out[f"{prefix}_b{n}"] = a, b
    return out


def geometry_values(binding: Binding, values: ParameterValues) -> tuple[dict[str, float | int], GeometryReport]:
    """Derived parameter values and the per-mesh report behind them."""
    source = str(values["mesh_stiffness"])
    terms = _terms(values)
    if binding.kind == "pair":
        beta = float(values["beta_deg"]) if binding.helical else 0.0
        data = _pair_input(values, z1=int(values["z1"]), z2=int(values["z2"]), x1=float(values["x1"]),
                           x2=float(values["x2"]), beta_deg=beta)
        report = _mesh("mesh", data, source, terms)
        derived: dict[str, float | int] = {
            "r1": report.geometry.rb1, "r2": report.geometry.rb2, "k_mesh": report.k_mean,
            "kappa": report.kappa, "n_fourier": report.terms, **_waves("wave", report, report.terms),
        }
        if "phase_2" in values.table and not values.is_set("phase_2"):
            derived["phase_2"] = float(values["phase_1"]) + opposite_hand_phase(report.geometry)
        return derived, GeometryReport((report,))
    if source == "pem":
        raise ParameterError("mesh_stiffness=pem covers external meshes only: the ring-planet meshes of a "
                             "planetary set need mesh_stiffness=iso6336")
    z_sun, z_ring, z_planet = int(values["z_sun"]), int(values["z_ring"]), int(values["z_planet"])
    sun = _mesh("sun-planet mesh", _pair_input(values, z1=z_sun, z2=z_planet, x1=float(values["x_sun"]),
                                               x2=float(values["x_planet"])), source, terms)
    ring_data = _pair_input(values, z1=z_planet, z2=z_ring, x1=float(values["x_planet"]),
                            x2=float(values["x_ring"]), internal=True, a_w=sun.geometry.a_w,
                            k1_mn=sun.geometry.tip_alteration)
    ring = _mesh("ring-planet mesh", ring_data, source, terms)
    n = max(sun.terms, ring.terms)
    sun, ring = (r if r.terms == n else MeshReport(r.name, r.geometry, r.iso, r.curve, r.source, n, r.k_mean)
                 for r in (sun, ring))
    derived = {
        "r_sun": sun.geometry.rb1, "r_planet": sun.geometry.rb2, "r_ring": ring.geometry.rb2,
        "r_carrier": sun.geometry.a_w,
        "alpha_sun_deg": math.degrees(sun.geometry.alpha_wt), "alpha_ring_deg": math.degrees(ring.geometry.alpha_wt),
        "k_sun_planet": sun.k_mean, "k_ring_planet": ring.k_mean,
        "kappa_sun_planet": sun.kappa, "kappa_ring_planet": ring.kappa, "n_fourier": n,
        **_waves("wave_sun", sun, n), **_waves("wave_ring", ring, n),
    }
    return derived, GeometryReport((sun, ring))
