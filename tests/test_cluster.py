"""Maps on Dask clusters that share nothing with the client: workers in another directory with their own cache,
versions checked, worker loss, a scheduler that goes away, TLS, what listens where."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from modelgen.analyses import maps
from modelgen.analyses.maps import MapSettings, parameter_map, parse_grid
from modelgen.cli import main
from modelgen.cluster import local_versions, version_mismatch
from modelgen.process.errors import ModelgenError

pytestmark = pytest.mark.heavy  # every test runs the compiled kernel on Dask workers

# A spur pair as a user writes it: the built-in spur-pair's defaults (k 5e8 N/m, J 0.09 kg m^2, r 0.1 m, w 80 um)
SPUR_TOML = """
name = "user-spur-pair"
[parameters]
kappa = { value = 0.2, description = "stiffness variation" }
[damping]
zeta = 0.05
[[gear]]
name = "p"
inertia = 0.09
base_radius = 0.1
[[gear]]
name = "g"
inertia = 0.09
base_radius = 0.1
[[mesh]]
name = "m"
gears = ["p", "g"]
stiffness = 5e8
kappa = "kappa"
half_backlash = 8e-5
[[torque]]
gear = "p"
value = 100.0
role = "input"
[[torque]]
gear = "g"
value = 100.0
role = "load"
"""
# the built-in spur pair under a user's name, from a .py file of the user's
SPUR_PY = """
from dataclasses import replace
from modelgen.catalog import get_builtin

MODEL = replace(get_builtin("spur-pair"), name="user-spur-pair-py")
"""
SETTINGS = MapSettings(1300, 2000, method="hb", harmonics=6)
AXES = [parse_grid("kappa=0.15,0.2,0.25")]
SAME = ("fold_hz", "period_doubling_hz", "bands_hz", "dynamic_factor", "regime_fraction", "points")


def _start(args: list[str], cwd: Path, env: dict) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", *args], cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def _wait_for_file(path: Path, seconds: float = 60) -> None:
    end = time.monotonic() + seconds
    while not (path.exists() and path.stat().st_size):
        if time.monotonic() > end:
            raise TimeoutError(f"{path} did not appear")
        time.sleep(0.05)


def _stop(*processes: subprocess.Popen | None) -> None:
    for process in processes:
        if process is not None and process.poll() is None:
            process.terminate()
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()


class _Remote:
    """A `dask scheduler` and a `dask worker` started as processes in their own directory with their own, empty
    modelgen cache (MODELGEN_CACHE_DIR): the worker sees none of the client's files."""

    def __init__(self, where: Path, cache: Path | None = None, env: dict | None = None):
        self.where = where
        self.env = {**os.environ, "MODELGEN_CACHE_DIR": str(cache or where / "cache"), **(env or {})}
        file = where / "scheduler.json"
        self.scheduler = _start(["distributed.cli.dask_scheduler", "--scheduler-file", str(file), "--host",
                                 "127.0.0.1", "--port", "0", "--no-dashboard"], where, self.env)
        _wait_for_file(file)
        self.address = json.loads(file.read_text())["address"]
        self.workers = [self.add_worker("far-worker")]

    def add_worker(self, name: str, *extra: str) -> subprocess.Popen:
        worker = _start(["distributed.cli.dask_worker", self.address, "--name", name, "--nthreads", "1",
                         "--host", "127.0.0.1", "--no-dashboard", *extra], self.where, self.env)
        return worker

    def close(self) -> None:
        _stop(*self.workers, self.scheduler)


@pytest.fixture(scope="module")
def remote(tmp_path_factory):
    cluster = _Remote(tmp_path_factory.mktemp("cluster-host"))
    yield cluster
    cluster.close()


def _same_records(a, b) -> None:
    for x, y in zip(a.records, b.records, strict=True):
        assert x["index"] == y["index"] and x["status"] == y["status"] == "ok", (x, y)
        for key in SAME:
            assert x[key] == y[key], (key, x[key], y[key])


def test_a_user_topology_and_py_model_map_on_a_worker_that_shares_nothing(remote, tmp_path):
    """The client's files go away once the tasks are submitted; the worker derives and compiles each model once
    into its own cache and gives the local map's numbers, to the bit."""
    files = {"toml": tmp_path / "my_pair.toml", "py": tmp_path / "my_pair.py"}
    files["toml"].write_text(SPUR_TOML)
    files["py"].write_text(SPUR_PY)
    params = tmp_path / "params.toml"  # a parameter file of the client's goes with the tasks too
    for kind, path in files.items():
        params.write_text("zeta = 0.06\n")
        local = parameter_map(str(path), AXES, SETTINGS, workers=1, processes=False, parameter_file=str(params))

        def remove(client, path=path) -> None:
            path.unlink()
            params.unlink()

        far = parameter_map(str(path), AXES, SETTINGS, scheduler=remote.address, parameter_file=str(params),
                            submitted=remove)
        assert not path.exists() and not params.exists()
        _same_records(local, far)
        assert {r["worker"] for r in far.records} == {"far-worker"}
        assert {r["backend"] for r in far.records} == {"compiled C"}
        prepare = sorted(r["prepare_seconds"] for r in far.records)
        # one task derived and compiled (seconds: SymPy, the C compiler), the two after it found both in the cache
        assert prepare[-1] > 0.3 and prepare[1] < 0.2 * prepare[-1], (kind, prepare)
        # and the map's provenance says so, per worker
        assert far.numerics()["prepared"] == {"far-worker": {"tasks": 3, "backend": "compiled C",
                                                             "slowest_s": prepare[-1], "others_max_s": prepare[1]}}
        print(f"{kind}: first task prepared its model in {prepare[-1]:.2f} s, the others in "
              f"{prepare[0]:.3f}, {prepare[1]:.3f} s")
    cache = remote.where / "cache"
    assert any((cache / "payloads").rglob("my_pair.toml")) and any((cache / "payloads").rglob("my_pair.py"))
    # the topology file and the .py model (the built-in definition) describe the same spur pair
    builtin = parameter_map("spur-pair", AXES, SETTINGS, {"zeta": 0.06}, workers=1, processes=False)
    for a, b in zip(builtin.records, far.records):
        assert a["fold_hz"] == b["fold_hz"] and a["bands_hz"] == b["bands_hz"]


def test_a_worker_with_another_version_is_refused_by_name(remote, tmp_path):
    """One worker with an older modelgen, one that cannot import modelgen's code: both named, no task run."""
    preload, broken = tmp_path / "older_modelgen.py", tmp_path / "no_modelgen.py"
    preload.write_text("import modelgen\nmodelgen.__version__ = '0.0.1'\n")
    broken.write_text("import sys\nsys.modules['modelgen.cluster'] = None  # as where modelgen is missing\n")
    old = [remote.add_worker("old-worker", "--preload", str(preload)),
           remote.add_worker("bare-worker", "--preload", str(broken))]
    try:
        from distributed import Client

        with Client(remote.address, timeout="10s") as client:
            client.wait_for_workers(3, timeout=60)
        with pytest.raises(ModelgenError) as info:
            parameter_map("spur-pair", AXES, SETTINGS, scheduler=remote.address)
        message = str(info.value)
        assert message.startswith("refused: ") and len(message.splitlines()) == 1
        assert re.search(r"worker old-worker \(tcp://127\.0\.0\.1:\d+\) has modelgen 0\.0\.1 where the client "
                         r"has ", message), message
        assert re.search(r"worker bare-worker \(tcp://127\.0\.0\.1:\d+\) cannot run modelgen \(.*modelgen\.cluster",
                         message), message
        assert "far-worker" not in message
    finally:
        _stop(*old)


def test_a_task_on_a_worker_with_other_versions_refuses_to_compute():
    """A worker that joins after the versions were asked: each task checks them again and fails by name."""
    from dataclasses import replace

    (task,) = maps.map_tasks("spur-pair", [parse_grid("kappa=0.2")], None, None, SETTINGS)
    mine = task.versions["sympy"]
    record = maps.run_task(replace(task, versions={**task.versions, "sympy": "0.0"}))
    assert record["status"] == "failed" and "fold_hz" not in record
    assert record["error"] == (f"refused: worker client has sympy {mine} where the client has 0.0 "
                               "(install the client's versions there)")


def test_a_worker_without_a_c_compiler_runs_the_virtual_machine_and_says_so(tmp_path):
    """A worker whose PATH has no C compiler (and its own empty cache): the points say 'virtual machine', and
    they are the compiled local map's (the same equations evaluated by CasADi's interpreter, 1e-9)."""
    empty = tmp_path / "bin"
    empty.mkdir()
    env = {"PATH": str(empty), "CC": ""}
    settings = MapSettings(1300, 1700, method="sweep", df=25, settle_periods=30, record_periods=2,
                           steps_per_period=64)
    cluster = _Remote(tmp_path, env=env)
    try:
        far = parameter_map("spur-pair", AXES, settings, scheduler=cluster.address)
    finally:
        cluster.close()
    local = parameter_map("spur-pair", AXES, settings, workers=1, processes=False)
    assert {r["backend"] for r in local.records} == {"compiled C"}
    assert {r["backend"] for r in far.records} == {"virtual machine"}
    assert far.numerics()["backend"] == "virtual machine"
    for a, b in zip(local.records, far.records, strict=True):
        assert a["status"] == b["status"] == "ok", (a, b)
        assert a["points"] == b["points"] and a["regime_fraction"] == b["regime_fraction"]
        assert np.allclose(a["jumps_hz"], b["jumps_hz"], rtol=1e-9, atol=0)
        assert np.allclose(np.ravel(a["bands_hz"]), np.ravel(b["bands_hz"]), rtol=1e-9, atol=0)
        for mesh, value in a["dynamic_factor"].items():
            assert b["dynamic_factor"][mesh] == pytest.approx(value, rel=1e-9)


@pytest.mark.parametrize("named", [True, False])
def test_a_payload_carries_the_file_and_needs_it_no_more(tmp_path, monkeypatch, named):
    """What a task carries: the file's bytes, built into the same definition (name, cache identity) wherever
    it lands; an unnamed topology file keeps its file's stem as the model's name."""
    import pickle

    from modelgen.analyses.model_payload import payload_for
    from modelgen.process.errors import ModelDefinitionError
    from modelgen.pipeline import resolve_definition

    path = tmp_path / "my_pair.toml"
    path.write_text(SPUR_TOML if named else SPUR_TOML.replace('name = "user-spur-pair"\n', "", 1))
    original = resolve_definition(str(path))
    payload = pickle.loads(pickle.dumps(payload_for(str(path))))
    path.unlink()
    monkeypatch.setenv("MODELGEN_CACHE_DIR", str(tmp_path / "elsewhere"))
    definition = payload.definition()
    assert definition.name == original.name == ("user-spur-pair" if named else "my_pair")
    assert definition.source == original.source  # the same derivation-cache identity: the file's content
    assert [p.name for p in definition.table] == [p.name for p in original.table]
    with pytest.raises(ModelDefinitionError, match=r"^nowhere\.toml: no such file$"):
        payload_for("nowhere.toml")


def test_version_differences_are_named():
    mine = local_versions()
    assert version_mismatch(mine, mine) is None
    assert version_mismatch(mine, {**mine, "casadi": "3.5.5"}) == f"casadi 3.5.5 where the client has {mine['casadi']}"


def test_a_scheduler_that_goes_away_keeps_the_finished_points_and_the_map_resumes(tmp_path, monkeypatch, capsys):
    """The scheduler is killed after the first point: one line says so, the file is partial; --resume on a
    local cluster computes the rest, and the result is the uninterrupted map's."""
    cluster = _Remote(tmp_path, Path(os.environ["MODELGEN_CACHE_DIR"]))  # the client's cache: no derivation
    from modelgen.process import progress as progress_module

    real = progress_module.ProgressBar.__call__
    calls = []

    def kill_after_first(self, done, total, value):
        calls.append(done)
        if len(calls) == 1:
            cluster.scheduler.kill()
            cluster.scheduler.wait()
        return real(self, done, total, value)

    out, whole = tmp_path / "map.nc", tmp_path / "whole.nc"
    command = ["map", "spur-pair", "--grid", "kappa=0.15:0.25:5", "--fmin", "1300", "--fmax", "2000",
               "--harmonics", "6", "--json"]
    try:
        monkeypatch.setattr(progress_module.ProgressBar, "__call__", kill_after_first)
        code = main([*command, "--scheduler", cluster.address, "--out", str(out)])
    finally:
        cluster.close()
    err = capsys.readouterr().err.strip()
    assert code == 1 and len(err.splitlines()) == 1, err
    assert "went away" in err and f"--resume {out}" in err
    import xarray as xr

    with xr.open_dataset(out, engine="h5netcdf") as ds:
        status = [str(s) for s in ds["status"].values]
    assert 1 <= status.count("ok") < 5 and "not run" in status
    monkeypatch.setattr(progress_module.ProgressBar, "__call__", real)
    assert main([*command, "--workers", "1", "--resume", str(out)]) == 0
    uninterrupted = parameter_map("spur-pair", [parse_grid("kappa=0.15:0.25:5")], SETTINGS, workers=1,
                                  processes=False)
    _assert_same_map(out, uninterrupted.write_netcdf(whole))


def _assert_same_map(a: Path, b: Path) -> None:
    """Two map files hold the same numbers to the bit (times, workers and provenance aside)."""
    import xarray as xr

    skip = ["seconds"]  # how long each point took differs from run to run
    with xr.open_dataset(a, engine="h5netcdf") as x, xr.open_dataset(b, engine="h5netcdf") as y:
        assert x.drop_vars(skip).equals(y.drop_vars(skip))
        assert x.attrs["partial"] == y.attrs["partial"] == ""


def _kill_a_busy_worker(client, killed: list) -> None:
    """Kill (SIGKILL) a worker process of the map's own local cluster while it runs a task, once."""
    if killed:
        return
    pids = client.run(os.getpid)
    busy = [address for address, tasks in client.processing().items() if tasks]
    os.kill(pids[busy[0]], signal.SIGKILL)
    killed.append(busy[0])
    # the local cluster's scheduler, workers and dashboard listen on localhost only
    sockets = client.cluster.scheduler.http_server._sockets.values()
    hosts = {s.getsockname()[0] for s in sockets}
    hosts |= {a.split("://")[1].rsplit(":", 1)[0] for a in [client.scheduler.address, *pids]}
    killed.append(sorted(hosts))


def test_a_killed_worker_loses_no_point_and_every_point_arrives_once():
    killed, clients, arrived = [], [], []

    def progress(done, total, value) -> None:
        arrived.append((done, value))
        _kill_a_busy_worker(clients[0], killed)

    axes = [parse_grid("kappa=0.15:0.25:5")]
    result = parameter_map("spur-pair", axes, SETTINGS, workers=2, submitted=clients.append, progress=progress)
    assert len(killed) == 2 and killed[1] == ["127.0.0.1"]
    # each grid point's result came back once: five arrivals, five different points
    assert [done for done, _ in arrived] == [1, 2, 3, 4, 5]
    assert sorted(value for _, value in arrived) == [0, 1, 2, 3, 4]
    assert sorted(r["index"] for r in result.records) == [(i,) for i in range(5)]
    reference = parameter_map("spur-pair", axes, SETTINGS, workers=1, processes=False)
    _same_records(reference, result)


def test_a_task_that_kills_every_worker_is_reported_failed_with_its_reason(tmp_path):
    import dask

    killer = tmp_path / "killer.py"
    killer.write_text(SPUR_PY + "\nimport os\ntry:\n    from distributed import get_worker\n    get_worker()\n"
                                "except ValueError:\n    pass\nelse:\n    os._exit(13)\n")
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        result = parameter_map(str(killer), [parse_grid("kappa=0.2")], SETTINGS, workers=1)
    (record,) = result.records
    assert record["status"] == "failed"
    assert record["error"].startswith("task lost: it killed every worker that ran it (2 workers")


def test_a_map_against_a_tls_scheduler_with_certificates_from_the_dask_config(tmp_path):
    """Self-signed certificates made here; the client finds them in Dask's configuration, as a user's would."""
    import dask
    from distributed import LocalCluster
    from distributed.security import Security

    made = Security.temporary()
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    cert.write_text(made.tls_ca_file)
    key.write_text(made.tls_client_key)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tls://", security=made,
                      dashboard_address="127.0.0.1:0") as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tls://")
        with pytest.raises(ModelgenError, match="no TLS certificates in Dask's configuration"):
            parameter_map("spur-pair", AXES, SETTINGS, scheduler=address, connect_timeout=3)
        with dask.config.set({"distributed.comm.tls.ca-file": str(tmp_path / "missing.pem"),
                              "distributed.comm.tls.client.cert": str(cert)}):
            with pytest.raises(ModelgenError, match="cannot use the TLS certificates of Dask's configuration"):
                parameter_map("spur-pair", AXES, SETTINGS, scheduler=address, connect_timeout=3)
        config = {"distributed.comm.tls.ca-file": str(cert), "distributed.comm.tls.client.cert": str(cert),
                  "distributed.comm.tls.client.key": str(key), "distributed.comm.require-encryption": True}
        with dask.config.set(config):
            result = parameter_map("spur-pair", AXES, SETTINGS, scheduler=address)
    reference = parameter_map("spur-pair", AXES, SETTINGS, workers=1, processes=False)
    _same_records(reference, result)
