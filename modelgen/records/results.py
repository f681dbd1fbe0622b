"""Result files: JSON-ready dictionaries, CSV and NPZ writers and readers for simulations, sweeps, branches.

Every file is written atomically and carries its provenance (see
:mod:`modelgen.records.provenance`) and, if it is partial, why: JSON under
``provenance`` and ``partial``, CSV in ``# provenance: {...}`` and
``# partial: ...`` header lines, NPZ as the arrays ``provenance`` (JSON text)
and ``partial``. A sweep stores the scaled state at the end of each frequency
(``state_*``, where the next frequency starts) at full precision, and a
continuation its solver record (``continuation``), so ``--resume`` can go on
from a partial file.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..process.atomic import atomic_file
from ..measures import DYNAMIC_FACTOR_DEFINITION
from ..process.errors import ModelgenError


def simulation_data(result) -> dict:
    """The JSON data of a :class:`~modelgen.analyses.steady.SimulationResult` (what ``modelgen simulate --json``
    prints).
    """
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


def sweep_partial(result) -> str | None:
    """Why a sweep is partial ('interrupted by SIGINT: up 37 of 601 frequencies, ...'), None if it is not."""
    reasons = [b.interrupted for b in result.branches if b.interrupted]
    if not reasons:
        return None
    counts = ", ".join(f"{b.direction} {len(b.points)} of {len(result.f_hz)} frequencies" for b in result.branches)
    return f"{reasons[0]}: {counts}"


def _branch_status(branch) -> dict:
    return {"points": len(branch.points), "error": branch.error, "interrupted": branch.interrupted}


def sweep_data(result, provenance: dict | None = None) -> dict:
    """The JSON data of a :class:`~modelgen.analyses.sweep.SweepResult`, with its provenance."""
    branches = {}
    for branch in result.branches:
        columns = result.table(branch)
        branches[branch.direction] = {
            **_branch_status(branch),
            **{key: value.tolist() for key, value in columns.items()},
            "state": [[float(v) for v in pt.poincare[-1]] for pt in branch.points],
        }
    return {
        "model": result.model,
        "partial": sweep_partial(result),
        "settings": asdict(result.settings),
        "omega_h": result.omega_h,
        "length_scale_m": result.length_scale,
        "coordinates": list(result.coordinate_names),
        "coordinates_unit": "dimensionless: divided by the length scale L (half backlash of the first mesh)",
        "branches": branches,
        "state_names": list(result.state_names),
        "state_unit": "scaled state at the end of the recorded periods, where the next frequency starts",
        "jumps": [asdict(j) for j in result.jumps],
        "multivalued_bands": _sweep_bands(result),
        "provenance": provenance,
    }


def _sweep_bands(result) -> dict[str, list[list[float]]]:
    directions = {b.direction for b in result.branches}
    if directions != {"up", "down"}:
        return {}
    return {name: [list(b) for b in result.bands(name)] for name in result.coordinate_names}


def write_json(data: dict, path: str | Path) -> Path:
    """Write a result dictionary as JSON, atomically; a ``continuation`` record (solver data, long) compactly."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    readable = {k: v for k, v in data.items() if k != "continuation"}
    text = json.dumps(readable, indent=1)
    if "continuation" in data:
        text = text[:-2] + ',\n "continuation": ' + json.dumps(data["continuation"], separators=(",", ":")) + "\n}"
    with atomic_file(path, "w") as handle:
        handle.write(text + "\n")
    return path


def _csv_header(title: str, partial: str | None, extra: dict[str, Any], provenance: dict | None) -> list[str]:
    lines = [f"# {title}"]
    if partial:
        lines.append(f"# partial: {partial}")
    lines += [f"# {key}: {json.dumps(value)}" for key, value in extra.items()]
    if provenance is not None:
        lines.append(f"# provenance: {json.dumps(provenance)}")
    return lines


def write_sweep(result, path: str | Path, provenance: dict | None = None) -> Path:
    """Write a sweep as .json, .csv (one row per direction and frequency) or .npz, atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = sweep_partial(result)
    state_columns = [f"state_{name}" for name in result.state_names]
    if path.suffix == ".json":
        return write_json(sweep_data(result, provenance), path)
    if path.suffix == ".csv":
        header = _csv_header(f"modelgen sweep of {result.model}: one row per direction and frequency; coordinates "
                             "divided by the length scale L; state_* the scaled state at the end of the recorded "
                             "periods (where the next frequency starts)", partial,
                             {"branches": {b.direction: _branch_status(b) for b in result.branches}}, provenance)
        with atomic_file(path, "w", newline="") as handle:
            handle.write("\n".join(header) + "\n")
            writer = csv.writer(handle)
            for i, branch in enumerate(result.branches):
                columns = result.table(branch)
                if i == 0:
                    writer.writerow(["direction", *columns, *state_columns])
                states = [pt.poincare[-1] for pt in branch.points]
                for row, state in zip(zip(*columns.values()), states):
                    writer.writerow([branch.direction, *(f"{v:.10g}" for v in row), *(repr(float(v)) for v in state)])
        return path
    if path.suffix == ".npz":
        arrays = {}
        for branch in result.branches:
            for key, value in result.table(branch).items():
                arrays[f"{branch.direction}_{key}"] = value
            arrays[f"{branch.direction}_state"] = np.array([pt.poincare[-1] for pt in branch.points]).reshape(
                len(branch.points), len(result.state_names))
        arrays["state_names"] = np.array(result.state_names)
        arrays["branches"] = np.array(json.dumps({b.direction: _branch_status(b) for b in result.branches}))
        return write_npz(path, arrays, partial, provenance)
    raise ModelgenError(f"unknown output format '{path.suffix}' (use .json, .csv or .npz)")


def write_npz(path: str | Path, arrays: dict[str, np.ndarray], partial: str | None, provenance: dict | None) -> Path:
    """Arrays as .npz, with ``partial`` and ``provenance`` (JSON text) beside them, atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_file(path) as handle:
        np.savez(handle, **arrays, partial=np.array(partial or ""), provenance=np.array(json.dumps(provenance)))
    return path


def write_rows(path: str | Path, title: str, rows: list[dict], partial: str | None, provenance: dict | None) -> Path:
    """Rows of a table as CSV with the header lines, atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_file(path, "w", newline="") as handle:
        handle.write("\n".join(_csv_header(title, partial, {}, provenance)) + "\n")
        if rows:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    return path


# --------------------------------------------------------------------------- reading


@dataclass(frozen=True)
class StoredResult:
    """A result file read back: its provenance, why it is partial (None: complete) and its data.

    ``data`` has the shape of the JSON output; for a sweep CSV or NPZ it is the shape of :func:`sweep_data`'s
    ``branches`` (per direction: status and columns), for a CSV of rows ``{"rows": [...]}``.
    """

    path: Path
    provenance: dict | None
    partial: str | None
    data: dict


def read_result(path: str | Path) -> StoredResult:
    """Read a result file written by modelgen (.json, .csv, .npz, a map's .nc); one-line errors for anything else."""
    path = Path(path)
    try:
        if path.suffix == ".json":
            data = json.loads(path.read_text())
            if not isinstance(data, dict):
                raise ValueError("not a JSON object")
            return StoredResult(path, data.get("provenance"), data.get("partial"), data)
        if path.suffix == ".csv":
            return _read_csv(path)
        if path.suffix == ".npz":
            return _read_npz(path)
        if path.suffix == ".nc":
            return _read_netcdf(path)
    except FileNotFoundError:
        raise ModelgenError(f"{path}: no such file") from None
    except (OSError, ValueError, KeyError, UnicodeDecodeError) as exc:
        raise ModelgenError(f"{path}: not a readable modelgen result ({exc})") from None
    raise ModelgenError(f"{path}: unknown result format '{path.suffix}' (.json, .csv, .npz or .nc)")


def _read_csv(path: Path) -> StoredResult:
    text = path.read_text()
    header: dict[str, str] = {}
    body = []
    for line in text.splitlines():
        if line.startswith("# ") and ": " in line:
            key, value = line[2:].split(": ", 1)
            header[key] = value
        elif not line.startswith("#"):
            body.append(line)
    provenance = json.loads(header["provenance"]) if "provenance" in header else None
    rows = list(csv.DictReader(io.StringIO("\n".join(body))))
    if "branches" not in header:
        return StoredResult(path, provenance, header.get("partial"), {"rows": rows})
    branches: dict[str, dict] = {d: {**status} for d, status in json.loads(header["branches"]).items()}
    for row in rows:
        columns = branches[row.pop("direction")]
        for key, value in row.items():
            columns.setdefault(key, []).append(float(value))
    for columns in branches.values():
        names = [k for k in columns if k.startswith("state_")]
        states = [columns.pop(k) for k in names]
        columns["state"] = [list(v) for v in zip(*states)]
    return StoredResult(path, provenance, header.get("partial"), {"branches": branches, "state_names":
                        [k[len("state_"):] for k in rows[0] if k.startswith("state_")] if rows else []})


def _read_netcdf(path: Path) -> StoredResult:
    """A map's NetCDF file: its variables and coordinates as lists, provenance and partial from its attributes."""
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as dataset:
        data = {name: dataset[name].values.tolist() for name in [*dataset.coords, *dataset.data_vars]}
        attrs = dict(dataset.attrs)
    return StoredResult(path, json.loads(attrs.get("provenance", "null")), attrs.get("partial") or None, data)


def _read_npz(path: Path) -> StoredResult:
    with np.load(path, allow_pickle=False) as archive:
        arrays = {key: archive[key] for key in archive.files}
    provenance = json.loads(str(arrays.pop("provenance")))
    partial = str(arrays.pop("partial")) or None
    data: dict[str, Any] = {key: value.tolist() for key, value in arrays.items()}
    if "branches" in arrays:
        branches = {d: {**status} for d, status in json.loads(str(arrays["branches"])).items()}
        for key, value in arrays.items():
            direction, _, column = key.partition("_")
            if direction in branches and column:
                branches[direction][column] = value.tolist()
        data = {"branches": branches, "state_names": arrays["state_names"].tolist()}
    return StoredResult(path, provenance, partial, data)


def _event_data(event, first: str | None) -> dict:
    data = {"type": event.kind, "f_hz": event.f_hz, "omega": event.omega,
            "amplitudes": {k: v["amplitude"] for k, v in event.coordinates.items()},
            "max_multiplier": event.max_multiplier, "located": event.located}
    if event.error is not None:
        data["error"] = event.error
    if not event.located:
        data["bracket"] = list(event.bracket) if event.bracket is not None else None
    if event.parameter is not None:
        data["parameter_value"] = event.parameter
    if first is not None:
        data["amplitude"] = event.coordinates[first]["amplitude"]
        data["coordinate"] = first
    return data


def response_data(response) -> dict:
    """JSON of a continuation branch: points, folds, other bifurcations (and how the branch ended)."""
    first = next(iter(response.points[0].coordinates)) if response.points else None
    branch = []
    for pt in response.points:
        entry = {"f_hz": pt.f_hz, "omega": pt.omega,
                 "amplitudes": {k: v["amplitude"] for k, v in pt.coordinates.items()},
                 "max": {k: v["max"] for k, v in pt.coordinates.items()},
                 "min": {k: v["min"] for k, v in pt.coordinates.items()},
                 "stable": pt.stable, "max_multiplier": pt.max_multiplier, "meshes": pt.meshes}
        if pt.error is not None:
            entry["error"] = pt.error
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
        "accuracy": accuracy_data(response),
    }


def accuracy_data(response) -> dict | None:
    """The branch's error estimates: the largest, where it is, and whether the tolerance was met."""
    worst = response.max_error
    if worst is None:
        return None
    where = max((e for e in (*response.points, *response.events) if e.error is not None),
                key=lambda e: e.error["error"])
    return {"max_error": worst, "at_f_hz": where.f_hz, "tolerance": response.tolerance,
            "within_tolerance": response.within_tolerance,
            "estimate": "HB: the harmonics the series lacks, from the time-domain residual of the equations of "
                        "motion on a fine grid (largest over the period, relative to the largest coordinate)"
                        if response.harmonics else
                        "shooting: RK4 error of the period by step doubling (relative to the largest state)"}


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
