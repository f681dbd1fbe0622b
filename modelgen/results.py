"""Result files: JSON-ready dictionaries, CSV and NPZ writers for simulations and sweeps."""

from __future__ import annotations

import csv
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from .measures import DYNAMIC_FACTOR_DEFINITION
from .errors import ModelgenError


def simulation_data(result) -> dict:
    s = result.summary
    meshes = {m.name: m for m in s.meshes}
    return {
        "model": result.model,
        "f_mesh_hz": s.f_mesh_hz,
        "omega": s.omega,
        "omega_h": result.omega_h,
        "length_scale_m": result.length_scale,
        "settings": asdict(result.settings),
        "u_max": s.u_max,
        "u_min": s.u_min,
        "u_rms": {k: v["rms"] for k, v in s.coordinates.items()},
        "u_mean": {k: v["mean"] for k, v in s.coordinates.items()},
        "coordinates_unit": "dimensionless: divided by the length scale L (half backlash of the first mesh)",
        "contact_regime": {k: m.regime for k, m in meshes.items()},
        "separation_fraction": {k: m.separation_fraction for k, m in meshes.items()},
        "dynamic_factor_max": {k: m.dynamic_factor_max for k, m in meshes.items()},
        "mesh_force_max_n": {k: m.force_max_n for k, m in meshes.items()},
        "static_mesh_force_n": {k: m.static_force_n for k, m in meshes.items()},
        "static_load_share": {k: m.static_share for k, m in meshes.items()},
        "dynamic_load_share": {k: {"mean": m.share_mean, "min": m.share_min, "max": m.share_max}
                               for k, m in meshes.items()},
        "nominal_mesh_force_n": s.nominal_mesh_force_n,
        "dynamic_factor_definition": DYNAMIC_FACTOR_DEFINITION,
        "periodicity": s.periodicity,
        "period": s.period,
        "poincare": result.trajectory.poincare.tolist(),
    }


def sweep_data(result) -> dict:
    branches = {}
    for branch in result.branches:
        columns = result.table(branch)
        branches[branch.direction] = {
            "error": branch.error,
            "points": len(branch.points),
            **{key: value.tolist() for key, value in columns.items()},
        }
    return {
        "model": result.model,
        "settings": asdict(result.settings),
        "omega_h": result.omega_h,
        "length_scale_m": result.length_scale,
        "coordinates": list(result.coordinate_names),
        "coordinates_unit": "dimensionless: divided by the length scale L (half backlash of the first mesh)",
        "branches": branches,
        "jumps": [asdict(j) for j in result.jumps],
        "multivalued_bands": _sweep_bands(result),
    }


def _sweep_bands(result) -> dict[str, list[list[float]]]:
    directions = {b.direction for b in result.branches}
    if directions != {"up", "down"}:
        return {}
    return {name: [list(b) for b in result.bands(name)] for name in result.coordinate_names}


def write_sweep(result, path: str | Path) -> Path:
    """Write a sweep as .json, .csv (one row per direction and frequency) or .npz."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".json":
        path.write_text(json.dumps(sweep_data(result), indent=2))
    elif path.suffix == ".csv":
        with path.open("w", newline="") as handle:
            writer = None
            for branch in result.branches:
                columns = result.table(branch)
                if writer is None:
                    writer = csv.writer(handle)
                    writer.writerow(["direction", *columns])
                for row in zip(*columns.values()):
                    writer.writerow([branch.direction, *(f"{v:.10g}" for v in row)])
    elif path.suffix == ".npz":
        arrays = {}
        for branch in result.branches:
            for key, value in result.table(branch).items():
                arrays[f"{branch.direction}_{key}"] = value
        np.savez(path, **arrays)
    else:
        raise ModelgenError(f"unknown output format '{path.suffix}' (use .json, .csv or .npz)")
    return path


def _event_data(event, first: str | None) -> dict:
    data = {"type": event.kind, "f_hz": event.f_hz, "omega": event.omega,
            "amplitudes": {k: v["amplitude"] for k, v in event.coordinates.items()},
            "max_multiplier": event.max_multiplier, "located": event.located}
    if not event.located:
        data["bracket"] = list(event.bracket) if event.bracket is not None else None
    if event.parameter is not None:
        data["parameter_value"] = event.parameter
    if first is not None:
        data["amplitude"] = event.coordinates[first]["amplitude"]
        data["coordinate"] = first
    return data


def response_data(response) -> dict:
    """JSON of a continuation branch: points, folds, other bifurcations."""
    first = next(iter(response.points[0].coordinates)) if response.points else None
    branch = []
    for pt in response.points:
        entry = {"f_hz": pt.f_hz, "omega": pt.omega,
                 "amplitudes": {k: v["amplitude"] for k, v in pt.coordinates.items()},
                 "max": {k: v["max"] for k, v in pt.coordinates.items()},
                 "min": {k: v["min"] for k, v in pt.coordinates.items()},
                 "stable": pt.stable, "max_multiplier": pt.max_multiplier, "meshes": pt.meshes}
        if pt.parameter is not None:
            entry["parameter_value"] = pt.parameter
        branch.append(entry)
    return {
        "model": response.model,
        "method": "harmonic balance + pseudo-arclength continuation" if response.harmonics else
                  "shooting + pseudo-arclength continuation",
        "harmonics": response.harmonics, "samples": response.samples, "nu": response.nu,
        "parameter": response.parameter or "Omega",
        "omega_h": response.omega_h, "length_scale_m": response.length_scale,
        "coordinates_unit": "dimensionless: divided by the length scale L (half backlash of the first mesh)",
        "status": response.status, "message": response.message,
        "branch": branch,
        "folds": [_event_data(e, first) for e in response.folds],
        "multivalued_bands_hz": [list(b) for b in response.multivalued_bands()] if response.parameter is None else None,
        "bifurcations": [_event_data(e, first) for e in response.bifurcations],
    }


def boundary_data(result, grid: int = 41) -> dict:
    """JSON of a boundary: the curves (points with f_hz and the parameter value), cusps, bands per value."""
    name = result.parameter
    curves = []
    for curve in result.curves:
        curves.append({
            "type": curve.kind, "period": curve.period, "method": curve.method, "start_hz": curve.start_hz,
            "status": curve.status,
            "message": curve.message,
            "points": [{"f_hz": pt.f_hz, "omega": pt.omega, name: pt.value} for pt in curve.points],
            "turning_points": [{"type": t.kind, "f_hz": t.f_hz, name: t.value, "located": t.located}
                               for t in curve.turns],
        })
    bands = [{"value": float(q), "multivalued_hz": [list(b) for b in result.bands_at(q)],
              "period_doubling_hz": [list(b) for b in result.bands_at(q, "period-doubling")],
              "period_two_folds_hz": list(result.period_two_folds_at(q))}
             for q in result.grid(grid)]
    return {
        "model": result.model, "parameter": name, "range": [result.value_min, result.value_max],
        "start_value": result.start_value, "method": result.method, "omega_h": result.omega_h,
        "curves": curves,
        "cusps": [{"f_hz": t.f_hz, name: t.value, "located": t.located} for t in result.cusps],
        "tongue_tips": [{"f_hz": t.f_hz, name: t.value, "located": t.located} for t in result.tongue_tips],
        "bands": bands,
        "start_response": response_data(result.start),
    }
