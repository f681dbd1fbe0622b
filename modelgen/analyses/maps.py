"""Parameter maps on Dask: one frequency response per grid point, the API behind ``modelgen map``.

A composite analysis. Each grid point is one task, a pure function of (model
reference, parameter overrides, settings) that returns a small record: the
multi-valued bands, the fold and period-doubling frequencies, the largest
dynamic factor of each mesh over the range and the fraction of the range in
each contact regime, read off a continuation (harmonic balance or shooting)
or, with ``method="sweep"``, off up and down sweeps. Tasks run on
``dask.distributed``: a local cluster of single-threaded worker processes, or
an existing cluster given by its scheduler address (:mod:`modelgen.cluster`).
A task carries the model itself (:mod:`.model_payload`), so a worker needs no
file of the client's: it derives and compiles the model once into its own
cache and says in the point's record which backend it used. For a local
cluster the model is derived and compiled in the client first, and the
workers find it in the shared cache. A task that fails is recorded with its
reason and never takes the others with it (a task that kills every worker it
runs on fails with Dask's KilledWorker); each task is deterministic, so the
map does not depend on the number of workers. Results go to an
``xarray.Dataset`` (coordinates: the grid parameters) written as NetCDF, and
to a flat CSV, both with their provenance.

A signal (see :mod:`modelgen.process.interrupt`) stops the map after the task that
finishes next: the unfinished tasks are cancelled and recorded as "not run",
the finished ones kept; a scheduler that goes away ends the map the same way.
Local workers ignore SIGINT, so Ctrl-C, which a terminal sends to every
process of the job, reaches only this process. A map's NetCDF file is what
``resume=`` (:func:`stored_records`) goes on from: the points it has are kept,
the others computed. What the tasks need in memory is checked up front, for
all local workers at once.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from ..process import interrupt
from ..process.atomic import atomic_file
from ..process.errors import ModelgenError, SolveError
from ..measures import REGIMES
from ..params import Value
from ..cluster import check_workers, connect, local_versions, version_mismatch
from ..records.results import write_rows
from .model_payload import ModelPayload, payload_for, prepare

METHODS = ("hb", "shoot", "sweep")


@dataclass(frozen=True)
class GridAxis:
    """One axis of a parameter map: the parameter's name and its values."""

    name: str
    values: tuple[float, ...]


def parse_grid(text: str) -> GridAxis:
    """``NAME=START:STOP:COUNT`` (COUNT values from START to STOP), or ``NAME=V1,V2,...``."""
    name, sep, spec = text.partition("=")
    name = name.strip()
    if not sep or not name or not spec.strip():
        raise ModelgenError(f"--grid expects NAME=START:STOP:COUNT or NAME=V1,V2,..., got '{text}'")
    try:
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
            if count < 1:
                raise ModelgenError(f"--grid {name}: a grid needs at least one point, got {count}")
            values = np.linspace(start, stop, count) if count > 1 else np.array([start])
        else:
            values = np.array([float(v) for v in spec.split(",")])
    except ValueError:
        raise ModelgenError(f"--grid {name}: cannot read '{spec}' (NAME=START:STOP:COUNT or NAME=V1,V2,...)") from None
    if not np.all(np.isfinite(values)):
        raise ModelgenError(f"--grid {name}: values must be finite")
    return GridAxis(name, tuple(float(v) for v in values))


@dataclass(frozen=True)
class MapSettings:
    """What every task computes: the frequency range [Hz] and the method with its discretisation."""

    f_min: float
    f_max: float
    method: str = "hb"
    harmonics: int = 10
    steps_per_period: int = 200
    df: float = 5.0                   # sweep step [Hz]
    settle_periods: int = 200
    record_periods: int = 20
    probe_hz: tuple[float, ...] = ()  # frequencies at which to report the dynamic factors too

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ModelgenError(f"method must be one of {', '.join(METHODS)}, got '{self.method}'")
        if not 0 < self.f_min < self.f_max:
            raise ModelgenError(f"need 0 < fmin < fmax, got {self.f_min:g}, {self.f_max:g}")


@dataclass(frozen=True)
class MapTask:
    """One grid point: a pure description that crosses the wire (the model itself, numbers, strings)."""

    index: tuple[int, ...]
    payload: ModelPayload
    overrides: Mapping[str, Value]
    settings: MapSettings
    versions: Mapping[str, str | None] = field(default_factory=dict)  # the client's (see modelgen.cluster)


def run_task(task: MapTask) -> dict:
    """Compute one grid point; never raises (a failure is a record with its reason)."""
    start = time.perf_counter()
    worker = _worker_name()
    differ = version_mismatch(task.versions) if task.versions else None
    try:
        if differ:
            raise ModelgenError(f"refused: worker {worker} has {differ} (install the client's versions there)")
        record = _compute(task)
        record.update(status="ok", error="")
    except ModelgenError as exc:
        record = {"status": "failed", "error": str(exc)}
    except Exception as exc:  # a task's own bug must not stop the map; say what it was
        record = {"status": "failed", "error": f"internal error: {type(exc).__name__}: {exc}"}
    record["index"] = task.index
    record["seconds"] = time.perf_counter() - start
    record["worker"] = worker
    record.setdefault("backend", "")
    record.setdefault("prepare_seconds", float("nan"))
    return record


def _worker_name() -> str:
    """The Dask worker running this task (its name, else its address); "client" outside a worker."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return "client"
    return str(worker.name) if worker.name is not None else str(worker.address)


def _compute(task: MapTask) -> dict:
    """One grid point: its model made ready on this worker, then its frequency response."""
    s = task.settings
    prepared = prepare(task.payload, task.overrides)
    model = prepared.model
    nominal = model.static().nominal_mesh_force_n
    record = _solve(model, s, nominal)
    record.update(backend=prepared.backend, prepare_seconds=prepared.seconds)
    return record


def _solve(model, s: MapSettings, nominal: float) -> dict:
    from .hb import frequency_response
    from .shooting import shooting_response
    from .sweep import frequency_grid, sweep_frequencies
    from ..solvers.integrate import IntegrationSettings

    if s.method == "sweep":
        sweep = sweep_frequencies(model, frequency_grid(s.f_min, s.f_max, df=s.df), "both",
                                  IntegrationSettings(s.settle_periods, s.record_periods, s.steps_per_period),
                                  parallel=False)
        failed = [b.error for b in sweep.branches if b.error]
        if failed:
            raise SolveError(failed[0])
        return _from_sweep(model, sweep, nominal, s.probe_hz)
    lo, hi = model.omega_from_hz(s.f_min), model.omega_from_hz(s.f_max)
    if s.method == "hb":
        response = frequency_response(model, lo, hi, harmonics=s.harmonics)
    else:
        response = shooting_response(model, lo, hi, steps=s.steps_per_period, switch=False)[0]
    if response.status in ("stalled", "newton-failed", "interrupted"):
        raise SolveError(f"continuation {response.status}: {response.message}")
    return _from_response(response, nominal, s.probe_hz)


def _regime_fractions(f: np.ndarray, regimes: list[str]) -> dict[str, float]:
    """Fraction of the frequency range in each contact regime (each point weighs its share of the range)."""
    if len(f) < 2:
        return {r: float("nan") for r in REGIMES}
    weights = np.gradient(f)
    total = weights.sum()
    return {r: float(sum(w for w, g in zip(weights, regimes) if g == r) / total) for r in REGIMES}


def _probe_response(stable, meshes, nominal: float, f_hz: float) -> dict[str, float]:
    """Largest dynamic factor of each mesh at f_hz over the stable solutions there (linear between the points
    of each stable stretch of the branch that crosses f_hz)."""
    found = {m: float("nan") for m in meshes}
    for a, b in zip(stable, stable[1:]):
        if min(a.f_hz, b.f_hz) <= f_hz <= max(a.f_hz, b.f_hz) and a.f_hz != b.f_hz:
            s = (f_hz - a.f_hz) / (b.f_hz - a.f_hz)
            for m in meshes:
                value = ((1 - s) * a.meshes[m]["force_max_n"] + s * b.meshes[m]["force_max_n"]) / nominal
                found[m] = value if not np.isfinite(found[m]) else max(found[m], value)
    return found


def _from_response(response, nominal: float, probes: tuple[float, ...] = ()) -> dict:
    stable = [pt for pt in response.points if pt.stable]
    meshes = sorted(stable[0].meshes) if stable and stable[0].meshes else []
    dynamic = {m: max(pt.meshes[m]["force_max_n"] for pt in stable) / nominal for m in meshes} if nominal else {}
    runs, run = [], []  # consecutive stable points (a stretch of the branch between instabilities)
    for pt in response.points:
        if pt.stable:
            run.append(pt)
        elif run:
            runs.append(run)
            run = []
    runs.append(run)
    at = {}
    for f in probes:
        values = [_probe_response(r, meshes, nominal, f) for r in runs if len(r) > 1]
        at[f"{f:g}"] = {m: float(np.nanmax([v[m] for v in values])) if values and
                        np.any(np.isfinite([v[m] for v in values])) else float("nan") for m in meshes}
    # the regime along the frequency axis, over the stable solutions (both of them inside a multi-valued band)
    ordered = sorted(stable, key=lambda pt: pt.f_hz)
    regimes = [_worst(pt.meshes) for pt in ordered]
    return {
        "fold_hz": sorted(e.f_hz for e in response.folds),
        "period_doubling_hz": sorted(e.f_hz for e in response.events if e.kind == "period-doubling"),
        "bands_hz": [list(b) for b in response.multivalued_bands()],
        "dynamic_factor": dynamic,
        "regime_fraction": _regime_fractions(np.array([pt.f_hz for pt in ordered]), regimes),
        "dynamic_factor_at": at,
        "points": len(response.points),
    }


def _worst(meshes: dict) -> str:
    """The most severe contact regime among the meshes of one orbit."""
    found = [m["regime"] for m in meshes.values()]
    return max(found, key=REGIMES.index) if found else REGIMES[0]


def _from_sweep(model, sweep, nominal: float, probes: tuple[float, ...] = ()) -> dict:
    from ..measures import contact_regime, mesh_indices

    index = mesh_indices(model.casadi)
    dynamic, regimes_by_f = {}, {}
    at = {f"{f:g}": {name: float("nan") for name, *_ in index} for f in probes}
    for branch in sweep.branches:
        for pt in branch.points:
            worst = REGIMES[0]
            f_pt = pt.omega * sweep.omega_h / (2 * np.pi)
            probe = next((f"{f:g}" for f in probes if abs(f - f_pt) < 1e-6 * f), None)
            for name, i_u, i_force, i_w in index:
                dynamic[name] = max(dynamic.get(name, 0.0), float(pt.output_max[i_force]) / nominal)
                if probe is not None:  # the larger of the two sweeps' branches there
                    at[probe][name] = float(np.nanmax([at[probe][name], pt.output_max[i_force] / nominal]))
                regime = contact_regime(np.array([pt.output_min[i_u], pt.output_max[i_u]]), float(pt.output_max[i_w]))
                worst = max(worst, regime, key=REGIMES.index)
            f = round(pt.omega * sweep.omega_h / (2 * np.pi), 9)
            regimes_by_f[f] = max(regimes_by_f.get(f, REGIMES[0]), worst, key=REGIMES.index)
    first = sweep.coordinate_names[0]
    f = np.array(sorted(regimes_by_f))
    return {
        "fold_hz": [], "period_doubling_hz": [],
        "jumps_hz": sorted(0.5 * (j.f_from_hz + j.f_to_hz) for j in sweep.jumps if j.coordinate == first),
        "bands_hz": [list(b) for b in sweep.bands(first)],
        "dynamic_factor": dynamic,
        "regime_fraction": _regime_fractions(f, [regimes_by_f[v] for v in f]),
        "dynamic_factor_at": at,
        "points": int(sum(len(b.points) for b in sweep.branches)),
    }


@dataclass(frozen=True)
class MapResult:
    """What :func:`parameter_map` returns: one record per grid point (in C order over the axes), the workers used, and
    whether it was interrupted.
    """

    model: str
    axes: tuple[GridAxis, ...]
    settings: MapSettings
    records: tuple[dict, ...] = field(repr=False)  # in grid order (C order over the axes)
    workers: int
    seconds: float
    interrupted: str | None = None  # why a signal (or a lost scheduler) stopped it; its unfinished tasks: "not run"
    resumed: int = 0                # points taken from an earlier run's file, not computed again

    @property
    def partial(self) -> str | None:
        """Why the map is partial ('interrupted by SIGINT: 5 of 12 grid points done'), None if it is not."""
        if self.interrupted is None:
            return None
        done = sum(r["status"] != "not run" for r in self.records)
        return f"{self.interrupted}: {done} of {len(self.records)} grid points done"

    def numerics(self) -> dict:
        """What computed the points, from their records: each backend with its count of points, the workers,
        and how long each worker took to get the model ready (:meth:`prepared`)."""
        backends: dict[str, int] = {}
        for r in self.records:
            if r.get("backend"):
                backends[r["backend"]] = backends.get(r["backend"], 0) + 1
        return {"backend": ", ".join(sorted(backends)) or "none (no point computed)",
                "points_by_backend": backends,
                "workers": sorted({r["worker"] for r in self.records if r.get("worker")}),
                "prepared": self.prepared()}

    def prepared(self) -> dict[str, dict]:
        """Per worker that computed points in this run: its tasks, its backend, the longest time a task spent
        getting the model ready (deriving and compiling it into the worker's cache on first use) and the
        longest of the others' (loading it from there)."""
        times: dict[str, list[float]] = {}
        backend: dict[str, set[str]] = {}
        for r in self.records:
            if r.get("worker") and np.isfinite(r.get("prepare_seconds", float("nan"))):
                times.setdefault(r["worker"], []).append(float(r["prepare_seconds"]))
                backend.setdefault(r["worker"], set()).add(r.get("backend") or "none")
        found = {}
        for worker, seconds in sorted(times.items()):
            seconds = sorted(seconds, reverse=True)
            found[worker] = {"tasks": len(seconds), "backend": ", ".join(sorted(backend[worker])),
                             "slowest_s": seconds[0], "others_max_s": seconds[1] if len(seconds) > 1 else None}
        return found

    @property
    def failed(self) -> list[dict]:
        """The records of the grid points whose task failed, each with its reason."""
        return [r for r in self.records if r["status"] == "failed"]

    def dataset(self, provenance: dict | None = None):
        """The map as an xarray Dataset: coordinates are the grid parameters; ``provenance`` (JSON text) and
        ``partial`` among its attributes."""
        import xarray as xr

        shape = tuple(len(a.values) for a in self.axes)
        dims = tuple(a.name for a in self.axes)
        ok = [r for r in self.records if r["status"] == "ok"]
        n_fold = max((len(r["fold_hz"]) for r in ok), default=0)
        n_pd = max((len(r["period_doubling_hz"]) for r in ok), default=0)
        n_band = max((len(r["bands_hz"]) for r in ok), default=0)
        meshes = sorted({m for r in ok for m in r["dynamic_factor"]})

        def array(extra: int | None, get) -> np.ndarray:
            """A variable on the grid (``extra`` None) or with one more dimension of that length, NaN-padded."""
            out = np.full(shape + (() if extra is None else (extra,)), np.nan)
            for r in self.records:
                if r["status"] == "ok":
                    value = get(r)
                    if extra is None:
                        out[r["index"]] = value
                    elif len(value):
                        out[r["index"]][: len(value)] = value
            return out

        band_lo = array(n_band, lambda r: [b[0] for b in r["bands_hz"]])
        band_hi = array(n_band, lambda r: [b[1] for b in r["bands_hz"]])
        n_jump = max((len(r.get("jumps_hz", [])) for r in ok), default=0)
        # which worker computed a point and how long it spent preparing its model stay in the records (and the
        # JSON output): they differ from run to run, and a file's variables are what `modelgen rerun` compares
        status, error, backend = (np.full(shape, "", dtype=object) for _ in range(3))
        for r in self.records:
            status[r["index"]], error[r["index"]] = r["status"], r["error"] or ""
            backend[r["index"]] = r.get("backend", "")
        ds = xr.Dataset(
            {
                "fold_hz": (dims + ("fold",), array(n_fold, lambda r: r["fold_hz"]),
                            {"long_name": "fold frequencies (jump points)", "units": "Hz"}),
                "period_doubling_hz": (dims + ("period_doubling",), array(n_pd, lambda r: r["period_doubling_hz"]),
                                       {"units": "Hz"}),
                "band_lo_hz": (dims + ("band",), band_lo, {"long_name": "multi-valued band, lower edge", "units": "Hz"}),
                "band_hi_hz": (dims + ("band",), band_hi, {"long_name": "multi-valued band, upper edge", "units": "Hz"}),
                "multivalued_width_hz": (dims, np.nansum(band_hi - band_lo, axis=-1) if n_band else np.zeros(shape),
                                         {"units": "Hz"}),
                "dynamic_factor": (dims + ("mesh",), array(len(meshes), lambda r: [r["dynamic_factor"].get(m, np.nan)
                                                                                  for m in meshes]),
                                   {"long_name": "largest dynamic factor over the range (stable solutions)"}),
                "regime_fraction": (dims + ("regime",), array(len(REGIMES), lambda r: [r["regime_fraction"][g]
                                                                                      for g in REGIMES]),
                                    {"long_name": "fraction of the frequency range in each contact regime"}),
                "dynamic_factor_at": (dims + ("probe", "mesh"), self._probes(shape, meshes),
                                      {"long_name": "largest dynamic factor at the probe frequencies"}),
                "jump_hz": (dims + ("jump",), array(n_jump, lambda r: r.get("jumps_hz", [])),
                            {"long_name": "jumps of the sweeps (mid-step frequency)", "units": "Hz"}),
                "points": (dims, array(None, lambda r: r["points"]), {"long_name": "solutions computed"}),
                "status": (dims, status.astype(str)),
                "error": (dims, error.astype(str)),
                "seconds": (dims, array(None, lambda r: r["seconds"])),
                "backend": (dims, backend.astype(str), {"long_name": "compiled C or CasADi's virtual machine"}),
            },
            coords={**{a.name: (a.name, np.array(a.values)) for a in self.axes}, "mesh": meshes,
                    "regime": list(REGIMES), "probe": np.array(self.settings.probe_hz, dtype=float)},
            attrs={"model": self.model, "method": self.settings.method, "f_min_hz": self.settings.f_min,
                   "f_max_hz": self.settings.f_max, "harmonics": self.settings.harmonics,
                   "steps_per_period": self.settings.steps_per_period, "workers": self.workers,
                   "partial": self.partial or "", "provenance": json.dumps(provenance)},
        )
        for r in self.records:  # the seconds of failed tasks too
            ds["seconds"].values[r["index"]] = r["seconds"]
        return ds

    def _probes(self, shape, meshes) -> np.ndarray:
        out = np.full(shape + (len(self.settings.probe_hz), len(meshes)), np.nan)
        for r in self.records:
            if r["status"] == "ok":
                for k, f in enumerate(self.settings.probe_hz):
                    out[r["index"]][k] = [r["dynamic_factor_at"][f"{f:g}"].get(m, np.nan) for m in meshes]
        return out

    def write_netcdf(self, path: str | Path, provenance: dict | None = None) -> Path:
        """NetCDF-4 (HDF5) through h5netcdf, written to a temporary name and moved into place."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        dataset = self.dataset(provenance)
        with atomic_file(path) as handle:
            handle.write(dataset.to_netcdf(engine="h5netcdf"))
        return path

    def write_csv(self, path: str | Path, provenance: dict | None = None) -> Path:
        """One row per grid point: the grid values, status, folds, bands, dynamic factors, regime fractions;
        ``# partial:`` and ``# provenance:`` header lines."""
        meshes = sorted({m for r in self.records if r["status"] == "ok" for m in r["dynamic_factor"]})
        rows = []
        for r in self.records:
            ok = r["status"] == "ok"
            row = {a.name: a.values[i] for a, i in zip(self.axes, r["index"])}
            row.update(status=r["status"],
                       fold_hz=";".join(f"{f:.6f}" for f in r.get("fold_hz", [])),
                       period_doubling_hz=";".join(f"{f:.6f}" for f in r.get("period_doubling_hz", [])),
                       bands_hz=";".join(f"{a:.4f}-{b:.4f}" for a, b in r.get("bands_hz", [])))
            row.update({f"dynamic_factor_{m}": f"{r['dynamic_factor'].get(m, float('nan')):.6g}" if ok else ""
                        for m in meshes})
            row.update({f"regime_{g.replace(' ', '_')}": f"{r['regime_fraction'][g]:.6g}" if ok else ""
                        for g in REGIMES})
            row.update(seconds=f"{r['seconds']:.3f}", error=r["error"])
            rows.append(row)
        return write_rows(path, f"modelgen map of {self.model} by {self.settings.method}: one row per grid point",
                          rows, self.partial, provenance)


def stored_records(path: str | Path, axes: Sequence[GridAxis], settings: MapSettings) -> list[dict | None]:
    """The records of a map's NetCDF file in grid order, as the tasks returned them (None for the points it
    lacks: not run, failed), checked against this map's grid (one line naming the difference)."""
    import xarray as xr

    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            ds = ds.load()
    except FileNotFoundError:
        raise ModelgenError(f"{path}: no such file") from None
    except (OSError, ValueError) as exc:
        raise ModelgenError(f"cannot resume from {path}: not a map's NetCDF file ({exc})") from None
    if "status" not in ds or "provenance" not in ds.attrs:
        raise ModelgenError(f"cannot resume from {path}: it holds no map written by modelgen")
    names = [a.name for a in axes]
    if list(ds["status"].dims) != names:
        raise ModelgenError(f"cannot resume from {path}: its grid axes are {', '.join(ds['status'].dims)}, "
                            f"this map's {', '.join(names)}")
    for axis in axes:
        stored = [float(v) for v in ds[axis.name].values]
        if stored != list(axis.values):
            raise ModelgenError(f"cannot resume from {path}: its {axis.name} grid is {stored}, this map's "
                                f"{list(axis.values)}")
    if ds.attrs.get("method") != settings.method:
        raise ModelgenError(f"cannot resume from {path}: it was made by {ds.attrs.get('method')}, "
                            f"this map uses {settings.method}")
    meshes = [str(m) for m in ds["mesh"].values]
    records: list[dict | None] = []

    def finite(values) -> list[float]:
        return [float(v) for v in np.atleast_1d(values) if np.isfinite(v)]

    for index in np.ndindex(*ds["status"].shape):
        if str(ds["status"].values[index]) != "ok":
            records.append(None)
            continue
        lo, hi = np.atleast_1d(ds["band_lo_hz"].values[index]), np.atleast_1d(ds["band_hi_hz"].values[index])
        factor = ds["dynamic_factor"].values[index]
        record = {
            "fold_hz": finite(ds["fold_hz"].values[index]),
            "period_doubling_hz": finite(ds["period_doubling_hz"].values[index]),
            "bands_hz": [[float(a), float(b)] for a, b in zip(lo, hi) if np.isfinite(a)],
            "dynamic_factor": {m: float(v) for m, v in zip(meshes, factor) if np.isfinite(v)},
            "regime_fraction": {str(g): float(v) for g, v in zip(ds["regime"].values,
                                                                  ds["regime_fraction"].values[index])},
            "dynamic_factor_at": {f"{f:g}": {m: float(v) for m, v in zip(meshes, row)}
                                  for f, row in zip(settings.probe_hz, ds["dynamic_factor_at"].values[index])},
            "points": int(ds["points"].values[index]),
            "status": "ok", "error": "", "index": tuple(int(i) for i in index),
            "seconds": float(ds["seconds"].values[index]), "prepare_seconds": float("nan"),
            "backend": str(ds["backend"].values[index]), "worker": "",
        }
        if settings.method == "sweep":
            record["jumps_hz"] = finite(ds["jump_hz"].values[index])
        records.append(record)
    return records


def map_tasks(reference: str, axes: Sequence[GridAxis], overrides: Mapping[str, Value] | None,
              parameter_file: str | None, settings: MapSettings,
              payload: ModelPayload | None = None) -> list[MapTask]:
    """One task per grid point, each carrying the model (``payload``: read from ``reference`` and
    ``parameter_file`` if not given); every value checked against the model's parameters first."""
    if len(axes) < 1:
        raise ModelgenError("a map needs at least one --grid axis")
    if len({a.name for a in axes}) != len(axes):
        raise ModelgenError("the grid axes must be different parameters")
    payload = payload if payload is not None else payload_for(reference, parameter_file)
    model = payload.model(overrides)
    for axis in axes:
        parameter = model.definition.table[axis.name]  # unknown names: a ParameterError
        for value in axis.values:
            parameter.parse(value)
    versions = local_versions()
    tasks = []
    for index in np.ndindex(*(len(a.values) for a in axes)):
        values = {a.name: a.values[i] for a, i in zip(axes, index)}
        tasks.append(MapTask(tuple(int(i) for i in index), payload, {**(overrides or {}), **values}, settings,
                             versions))
    return tasks


def parameter_map(reference: str, axes: Sequence[GridAxis], settings: MapSettings,
                  overrides: Mapping[str, Value] | None = None, parameter_file: str | None = None,
                  workers: int = 2, scheduler: str | None = None, connect_timeout: float = 5.0,
                  progress: Callable[[int, int, float], None] | None = None, processes: bool = True,
                  stop: Callable[[], str | None] = interrupt.reason, payload: ModelPayload | None = None,
                  resume: Sequence[dict | None] = (),
                  submitted: Callable[[object], None] | None = None) -> MapResult:
    """Run every grid point as a Dask task (a local cluster of ``workers`` processes, or ``scheduler``).

    ``processes=False`` runs the local workers as threads of this process (for tests and debugging). When
    ``stop()`` gives a reason the tasks not finished yet are cancelled (see the module docstring).
    ``payload``: the model as the client read it (see :mod:`modelgen.analyses.model_payload`), read from
    ``reference`` and ``parameter_file`` if not given. ``resume``: the records of an earlier run of the same
    map in grid order (:func:`stored_records`); its finished points are kept and only the others computed.
    ``submitted`` is called with the map's ``distributed.Client`` once the tasks are with the scheduler.
    """
    start = time.perf_counter()
    tasks = map_tasks(reference, axes, overrides, parameter_file, settings, payload)
    records: list[dict | None] = [None] * len(tasks)
    for i, record in enumerate(resume):
        if record is not None and record.get("status") == "ok":
            records[i] = record
    todo = [i for i, r in enumerate(records) if r is None]
    first = tasks[0].payload.model(tasks[0].overrides)
    name = first.name
    kept = len(tasks) - len(todo)
    if not todo:
        return MapResult(name, tuple(axes), settings, tuple(records), 0, time.perf_counter() - start, None, kept)
    if scheduler is None:  # derive and compile once here: local workers find both in the shared cache
        first.kernel()
    check_memory(first, settings, 1 if scheduler else int(workers))
    quiet = _quiet_dask()
    client, cluster = connect(workers, scheduler, connect_timeout, processes)
    why, used = None, 0
    try:
        used = check_workers(client, tasks[0].versions)
        from distributed import as_completed

        futures = client.map(run_task, [tasks[i] for i in todo], pure=False)
        if submitted is not None:
            submitted(client)
        position = {f.key: i for i, f in zip(todo, futures)}
        done = len(tasks) - len(todo)
        for future in as_completed(futures, loop=client.loop):  # not the default client: none is set
            i = position[future.key]
            try:
                records[i] = future.result()
            except Exception as exc:  # the worker died (a crash in compiled code, killed, ...) or the scheduler
                lost = _lost(exc, client, scheduler)
                if lost:
                    why = lost
                    break
                records[i] = {"status": "failed", "error": _task_lost(exc), "index": tasks[i].index,
                              "seconds": float("nan"), "worker": "", "backend": "", "prepare_seconds": float("nan")}
            done += 1
            interrupt.keep()
            if progress is not None:
                progress(done, len(tasks), float(i))
            why = stop()
            if why:
                client.cancel(futures)
                break
        if why is None or not why.startswith("the Dask scheduler"):
            used = len(client.scheduler_info()["workers"])
    finally:
        _close(client, cluster)
        quiet()
    for i, task in enumerate(tasks):
        if records[i] is None:
            records[i] = {"status": "not run", "error": why, "index": task.index, "seconds": float("nan"),
                          "worker": "", "backend": "", "prepare_seconds": float("nan")}
    return MapResult(name, tuple(axes), settings, tuple(records), used, time.perf_counter() - start, why, kept)


def dashboard_link(client) -> str | None:
    """The address of a client's dashboard (None without one)."""
    try:
        return client.dashboard_link
    except Exception:  # no dashboard (dashboard_address=None on the scheduler, bokeh missing)
        return None


def _lost(exc: Exception, client, scheduler: str | None) -> str | None:
    """Why the map cannot go on, if ``exc`` says that the scheduler went away (None for one lost task)."""
    from concurrent.futures import CancelledError

    gone = getattr(exc, "reason", None) == "scheduler-connection-lost" or client.status in ("closing", "closed")
    if isinstance(exc, CancelledError) and (gone or client.status != "running"):
        return f"the Dask scheduler {scheduler or '(local)'} went away"
    return None


def _task_lost(exc: Exception) -> str:
    """A task that Dask gave up on, in one line: KilledWorker says the task killed every worker that ran it."""
    from distributed import KilledWorker

    if isinstance(exc, KilledWorker):  # the scheduler's own allowed-failures, as it says
        allowed = getattr(exc, "allowed_failures", None)
        if not isinstance(allowed, int):
            import dask

            allowed = dask.config.get("distributed.scheduler.allowed-failures")
        last = getattr(getattr(exc, "last_worker", None), "address", "")
        return (f"task lost: it killed every worker that ran it ({allowed + 1} workers, the last {last}; "
                "Dask's distributed.scheduler.allowed-failures); see the workers' logs")
    return f"task lost: {type(exc).__name__}: {exc}"


def _quiet_dask() -> Callable[[], None]:
    """Keep Dask's log records (tracebacks of a lost connection, retries) off the terminal during a map; the
    map reports what happened in its own words. Returns the undo."""
    import logging

    loggers = [logging.getLogger(n) for n in ("distributed", "distributed.client", "distributed.comm",
                                              "distributed.core", "distributed.batched", "tornado")]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL)

    def undo() -> None:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)
    return undo


def _close(client, cluster) -> None:
    """Close the client (at once if its scheduler is gone: it would otherwise try to reconnect) and a local
    cluster."""
    try:
        client.close(timeout=2)
    except Exception:  # a client whose scheduler went away can fail to close cleanly; nothing is left to keep
        pass
    if cluster is not None:
        cluster.close()


def check_memory(model, settings: MapSettings, concurrent: int) -> None:
    """Refuse up front a map whose tasks cannot fit in memory: one alone, or ``concurrent`` of them at once
    (one per local worker)."""
    from ..process.memory import format_bytes, require
    from ..solvers import hb, shooting

    casadi = model.casadi
    if settings.method == "hb":
        H, varying = settings.harmonics, hb.varying_entries(casadi)
        hb.check_discretisation(H, hb.default_samples(max(H, 1)))
        hb.check_memory(casadi.n_dof, H, hb.default_samples(H), casadi.n_switches, varying=varying)
        each = hb.memory_estimate(casadi.n_dof, H, hb.default_samples(H), casadi.n_switches, varying=varying)
    elif settings.method == "shoot":
        n, n_out = casadi.n_states, len(casadi.outputs)
        shooting.check_shooting(settings.steps_per_period, 1, 1)
        shooting.check_memory(n, n_out, settings.steps_per_period, 1, 1)
        each = shooting.memory_estimate(n, n_out, settings.steps_per_period, 1, 1)
    else:
        return  # a sweep keeps a few numbers per frequency, not an orbit
    require(each * concurrent, f"a map of {concurrent} {settings.method} tasks at once (about "
            f"{format_bytes(each)} each)", "use fewer --workers")
