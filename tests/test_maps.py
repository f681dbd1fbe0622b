"""Parameter maps on Dask: grids, records against the traced boundary, worker independence, failures, a real
scheduler and worker, files."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time

import numpy as np
import pytest

from modelgen.analyses import maps
from modelgen.analyses.boundary import boundary
from modelgen.analyses.maps import GridAxis, MapSettings, parameter_map, parse_grid
from modelgen.cli import main
from modelgen.process.errors import ModelgenError

SETTINGS = MapSettings(1300, 1500, method="shoot")


def test_grid_parsing():
    assert parse_grid("kappa=0.1:0.3:3") == GridAxis("kappa", (0.1, 0.2, 0.3))
    assert parse_grid("zeta=0.04,0.05") == GridAxis("zeta", (0.04, 0.05))
    for bad in ("kappa", "kappa=0.1:0.3", "kappa=0.1:0.3:0", "kappa=a:b:3", "=0.1:0.2:2"):
        with pytest.raises(ModelgenError):
            parse_grid(bad)


def test_grid_values_are_checked_against_the_model():
    with pytest.raises(ModelgenError, match="unknown parameter"):
        maps.map_tasks("double-mesh-helical", [parse_grid("kapa=0.1:0.2:2")], None, None, SETTINGS)
    with pytest.raises(ModelgenError, match="kappa"):
        maps.map_tasks("double-mesh-helical", [parse_grid("kappa=0.5:1.5:3")], None, None, SETTINGS)
    with pytest.raises(ModelgenError, match="zeta"):
        maps.map_tasks("double-mesh-helical", [parse_grid("zeta=-0.1:0.1:3")], None, None, SETTINGS)


@pytest.fixture(scope="module")
def sweep_map():
    """Brute force on a coarse kappa grid: up and down sweeps at 5 Hz over 1250-1520 Hz on two workers."""
    settings = MapSettings(1250, 1520, method="sweep", df=5, settle_periods=150, record_periods=4)
    return parameter_map("double-mesh-helical", [parse_grid("kappa=0.16:0.22:3")], settings, workers=2)


@pytest.mark.heavy
def test_sweep_bands_lie_inside_the_traced_boundary(sweep_map, seed_case_1):
    """The map's multi-valued bands (where the sweeps differ) sit between the fold curves, up to the 5 Hz step."""
    model = seed_case_1
    traced = boundary(model, "kappa", 0.12, 0.26, model.omega_from_hz(1300), model.omega_from_hz(1500),
                      method="shoot")
    assert not sweep_map.failed
    for record in sweep_map.records:
        value = sweep_map.axes[0].values[record["index"][0]]
        (edges,) = traced.bands_at(value)
        (band,) = record["bands_hz"]
        assert edges[0] - 1e-9 <= band[0] <= edges[0] + 5 + 1e-9, (value, band, edges)
        assert edges[1] - 5 - 1e-9 <= band[1] <= edges[1] + 1e-9, (value, band, edges)


@pytest.mark.heavy
def test_results_do_not_depend_on_the_number_of_workers():
    axes = [parse_grid("kappa=0.18:0.22:3")]
    one = parameter_map("double-mesh-helical", axes, SETTINGS, workers=1)
    two = parameter_map("double-mesh-helical", axes, SETTINGS, workers=2)
    assert one.workers == 1 and two.workers == 2
    for a, b in zip(one.records, two.records):
        assert a["index"] == b["index"] and a["status"] == b["status"] == "ok"
        assert a["fold_hz"] == b["fold_hz"] and a["bands_hz"] == b["bands_hz"]
        assert a["dynamic_factor"] == b["dynamic_factor"]


@pytest.mark.heavy
def test_a_failed_task_is_listed_and_never_loses_the_others(monkeypatch, tmp_path):
    real = maps._compute

    def sometimes(task):
        if task.index == (1,):
            raise ModelgenError("this grid point fails on purpose")
        return real(task)

    monkeypatch.setattr(maps, "_compute", sometimes)  # the workers are threads here, so they see the patch
    result = parameter_map("double-mesh-helical", [parse_grid("kappa=0.18:0.22:3")], SETTINGS, workers=2,
                           processes=False)
    assert [r["status"] for r in result.records] == ["ok", "failed", "ok"]
    assert result.records[1]["error"] == "this grid point fails on purpose"
    assert all(len(r["fold_hz"]) == 2 for r in (result.records[0], result.records[2]))
    ds = result.dataset()
    assert list(ds["status"].values) == ["ok", "failed", "ok"]
    assert np.isnan(ds["fold_hz"].values[1]).all() and np.isfinite(ds["fold_hz"].values[0]).all()
    path = result.write_netcdf(tmp_path / "map.nc")
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as back:
        assert np.allclose(back["fold_hz"].values[0], result.records[0]["fold_hz"])
        assert str(back["error"].values[1]) == "this grid point fails on purpose"
    lines = (result.write_csv(tmp_path / "map.csv")).read_text().splitlines()
    rows = [line for line in lines if not line.startswith("#")]  # after the title, partial, provenance lines
    assert rows[0].startswith("kappa,status,fold_hz") and len(rows) == 4 and ",failed," in rows[2]


@pytest.mark.heavy
def test_a_map_on_a_separately_started_scheduler_and_worker(tmp_path, capsys):
    """What a user does with a real cluster: `dask scheduler` and `dask worker` processes, then --scheduler; the
    text says how long the worker took to get the model ready."""
    file = tmp_path / "scheduler.json"
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--scheduler-file",
                                  str(file), "--port", "0", "--no-dashboard"], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    worker = None
    try:
        for _ in range(200):
            if file.exists() and file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(file.read_text())["address"]
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file", str(file),
                                   "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        out = tmp_path / "map.csv"
        code = main(["map", "double-mesh-helical", "--grid", "kappa=0.19,0.21", "--fmin", "1300", "--fmax", "1500",
                     "--method", "shoot", "--scheduler", address, "--csv", str(out)])
        assert code == 0
        text = capsys.readouterr().out
        assert re.search(r"^  worker \S+ \(compiled C\): 2 task\(s\); model ready in \d+\.\d\d s on the slowest, "
                         r"at most \d+\.\d{3} s on the other 1$", text, re.M), text
        rows = [line for line in out.read_text().splitlines() if not line.startswith("#")]
        assert len(rows) == 3 and all(",ok," in row for row in rows[1:])
    finally:
        for process in (worker, scheduler):
            if process is not None:
                process.terminate()
                process.wait(timeout=30)


@pytest.mark.heavy
def test_an_unreachable_scheduler_is_a_one_line_error_within_seconds(capsys):
    start = time.perf_counter()
    code = main(["map", "double-mesh-helical", "--grid", "kappa=0.19,0.21", "--fmin", "1300", "--fmax", "1500",
                 "--scheduler", "tcp://127.0.0.1:9"])
    err = capsys.readouterr().err
    assert code == 2 and "cannot reach the Dask scheduler" in err and len(err.strip().splitlines()) == 1
    assert time.perf_counter() - start < 20


def _same_map_files(a, b) -> None:
    """Two map files hold the same numbers to the bit (times, workers and provenance aside)."""
    import xarray as xr

    skip = ["seconds"]  # how long each point took differs from run to run
    with xr.open_dataset(a, engine="h5netcdf") as x, xr.open_dataset(b, engine="h5netcdf") as y:
        assert x.drop_vars(skip).equals(y.drop_vars(skip))
        assert x.attrs["partial"] == y.attrs["partial"] == ""


@pytest.mark.heavy
def test_a_map_interrupted_by_sigint_resumes_to_the_uninterrupted_result(tmp_path, monkeypatch, capsys):
    """SIGINT after the first point: exit 130, the file partial; --resume computes only the missing points and
    gives the uninterrupted map to the bit. A file of another grid or range is refused naming the difference."""
    import os
    import signal

    from modelgen.process import progress as progress_module

    real = progress_module.ProgressBar.__call__
    seen = []

    def interrupt_once(self, done, total, value):
        seen.append(done)
        if len(seen) == 1:
            os.kill(os.getpid(), signal.SIGINT)
        return real(self, done, total, value)

    out = tmp_path / "map.nc"
    command = ["map", "spur-pair", "--grid", "kappa=0.15:0.25:4", "--fmin", "1300", "--fmax", "2000",
               "--harmonics", "6", "--workers", "1", "--json"]
    monkeypatch.setattr(progress_module.ProgressBar, "__call__", interrupt_once)
    assert main([*command, "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert "interrupted by SIGINT: 1 of 4 grid points done" in err and f"--resume {out}" in err
    seen.clear()
    monkeypatch.setattr(progress_module.ProgressBar, "__call__", lambda self, *a: seen.append(a[0]))
    assert main([*command, "--resume", str(out)]) == 0
    assert seen == [2, 3, 4]  # the kept point is not computed again
    whole = parameter_map("spur-pair", [parse_grid("kappa=0.15:0.25:4")], MapSettings(1300, 2000, harmonics=6),
                          workers=1, processes=False)
    _same_map_files(out, whole.write_netcdf(tmp_path / "whole.nc"))
    capsys.readouterr()
    for change, named in ((["--grid", "kappa=0.15:0.25:5"], "settings.grid"), (["--fmax", "1900"], "settings.fmax"),
                          (["--method", "shoot"], "settings.method")):
        other = [*command, *change] if change[0] != "--grid" else [*command[:2], *change, *command[4:]]
        assert main([*other, "--resume", str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"modelgen: error: cannot resume from {out}: it was made with other settings: ")
        assert named in err and len(err.splitlines()) == 1
    hb = tmp_path / "hb.json"
    assert main([*command, "--resume", str(hb)]) == 2  # not there: the map's own kind of file is asked for
    assert capsys.readouterr().err.strip() == f"modelgen: error: --resume must end in .nc, got '{hb}'"
    assert main(["hb", "spur-pair", "--fmin", "1300", "--fmax", "1400", "--harmonics", "6", "--json",
                 "--out", str(hb)]) == 0
    capsys.readouterr()
    assert main([*command, "--resume", str(hb)]) == 2  # another command's result: whose it is
    assert capsys.readouterr().err.strip() == (f"modelgen: error: cannot resume from {hb}: it holds the result of "
                                               "'modelgen hb', not of 'modelgen map'")
    assert main([*command, "--set", "zeta=0.06", "--resume", str(out)]) == 2  # another model's parameters
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"modelgen: error: cannot resume from {out}: it was made with other settings: "
                          "models[0].parameters.zeta: 0.05 -> 0.06") and len(err.splitlines()) == 1
