"""FMI 2.0 export (modelgen.fmu), checked with an importer no one here wrote: FMPy.

Co-Simulation runs the kernel's RK4 with the contact changes located, so at the same parameters and steps it
must give what ``modelgen simulate --events`` gives (to rounding). Model Exchange is checked against an
independent solve: SciPy's DOP853 on the model's SI right-hand side from the other generated library (the
codegen one, not the kernel), restarted at every contact change it finds in the model's outputs.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import simulate_fmu  # noqa: E402
from fmpy.model_description import read_model_description  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from modelgen.analyses.steady import simulate  # noqa: E402
from modelgen.cli import main  # noqa: E402
from modelgen.process.errors import BuildError, ModelgenError  # noqa: E402
from modelgen.fmu import export_fmu  # noqa: E402
from modelgen.measures import mesh_indices  # noqa: E402
from modelgen.pipeline import load_model  # noqa: E402
from modelgen.solvers.integrate import IntegrationSettings  # noqa: E402

SETTLE, RECORD, STEPS = 200, 20, 200  # modelgen simulate's defaults


@pytest.fixture(scope="module")
def seed_fmu(tmp_path_factory, seed_case_1):
    return export_fmu(seed_case_1, tmp_path_factory.mktemp("fmu") / "seed.fmu", f_mesh_hz=550.0)


@pytest.fixture(scope="module")
def planetary_fmu(tmp_path_factory):
    """Lin and Parker's three-planet set on rigid bearings (the torsional model: it compiles in seconds; the
    elastic-bearing set exports the same way, its export time is in docs/benchmarks.md)."""
    model = load_model("planetary", {"bearings": "rigid"})
    return model, export_fmu(model, tmp_path_factory.mktemp("fmu") / "planetary.fmu")


def _co_simulation(path, f_hz: float, names, start=None, settle=SETTLE, record=RECORD, steps=STEPS):
    """FMPy Co-Simulation with a communication step of one inner step; the recorded periods' samples."""
    period = 1.0 / f_hz
    result = simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=(settle + record) * period,
                          output_interval=period / steps, output=list(names),
                          start_values={"f_mesh_hz": f_hz, "steps_per_period": steps, **(start or {})})
    assert len(result) == (settle + record) * steps + 1
    return {name: result[name][settle * steps:] for name in names}, result


def _simulate(model, f_hz: float, settle=SETTLE, record=RECORD, steps=STEPS):
    return simulate(model, f_hz=f_hz, settings=IntegrationSettings(settle, record, steps, events=True))


def _compare_steady(model, path, f_hz: float, start=None, settle=SETTLE, record=RECORD):
    """u1 peak to peak and dynamic factors of FMPy's Co-Simulation and of modelgen simulate, as pairs."""
    meshes = [name for name, *_ in mesh_indices(model.casadi)]
    names = [meshes[0]] + [f"Fe_{m}" for m in meshes] + ["F_static_nominal"]
    recorded, _ = _co_simulation(path, f_hz, names, start, settle, record)
    reference = _simulate(model, f_hz, settle, record)
    summary = reference.summary
    u = recorded[meshes[0]] / reference.length_scale
    coordinate = summary.coordinates[meshes[0]]
    pairs = [(u.max() - u.min(), coordinate["max"] - coordinate["min"])]
    nominal = recorded["F_static_nominal"][-1]
    pairs += [(recorded[f"Fe_{m.name}"].max() / nominal, m.dynamic_factor_max) for m in summary.meshes]
    pairs.append((nominal, summary.nominal_mesh_force_n))
    return np.array(pairs)


# ---------------------------------------------------------------------------------------------- description


def test_fmpy_validates_the_fmu(seed_fmu, seed_case_1):
    assert validate_fmu(str(seed_fmu.path)) == []
    description = read_model_description(str(seed_fmu.path))
    variables = {v.name: v for v in description.modelVariables}
    coordinates = seed_case_1.reduced.state_names  # as modelgen derive prints them
    states = [u.variable.derivative.name for u in description.derivatives]
    assert states == [*coordinates, *(f"{c}_dot" for c in coordinates)]
    assert variables["der(u1)"].derivative is variables["u1"]
    assert variables["u1"].unit == "m" and variables["u1_dot"].unit == "m/s"
    assert description.numberOfEventIndicators == 4  # u1 -+ w, u2 -+ w
    assert variables["T1"].causality == "input"
    assert variables["k_mesh"].causality == "parameter" and variables["k_mesh"].variability == "tunable"
    assert variables["k_mesh"].unit == "N/m" and float(variables["k_mesh"].start) == 5e8
    assert variables["k_mesh_1"].causality == "calculatedParameter"  # follows k_mesh
    assert variables["case"].variability == "fixed" and variables["case"].start == "I"
    assert variables["f_mesh_hz"].unit == "Hz" and float(variables["f_mesh_hz"].start) == 550.0
    assert {"u1", "u2", "Fe_u1", "Fe_u2", "F_u1", "u4"} <= {u.variable.name for u in description.outputs}
    assert description.defaultExperiment is not None
    with zipfile.ZipFile(seed_fmu.path) as archive:
        names = set(archive.namelist())
    assert f"binaries/linux64/{description.coSimulation.modelIdentifier}.so" in names or sys.platform != "linux"
    assert {"sources/fmi2Functions.h", "sources/Makefile"} <= names


# ---------------------------------------------------------------------------------------------- Co-Simulation


@pytest.mark.parametrize("f_hz", [550.0, 1410.0])  # 1410 Hz: inside the multi-valued band
def test_co_simulation_equals_simulate(seed_fmu, seed_case_1, f_hz):
    pairs = _compare_steady(seed_case_1, seed_fmu.path, f_hz)
    np.testing.assert_allclose(pairs[:, 0], pairs[:, 1], rtol=1e-6)


def test_a_parameter_set_through_fmpy_acts_as_set(seed_fmu, seed_case_1):
    changes = {"kappa": 0.25, "T1": 150.0}
    changed = seed_case_1.with_values(changes)
    pairs = _compare_steady(changed, seed_fmu.path, 1410.0, start=changes, settle=100, record=10)
    np.testing.assert_allclose(pairs[:, 0], pairs[:, 1], rtol=1e-6)
    default = _compare_steady(seed_case_1, seed_fmu.path, 1410.0, settle=100, record=10)
    assert np.all(np.abs(default[:, 1] / pairs[:, 1] - 1) > 1e-2)  # the change matters


def test_states_start_at_the_static_equilibrium(seed_fmu, seed_case_1):
    """The FMU's Newton (C) against modelgen's (NumPy), at a torque set through FMPy."""
    changed = seed_case_1.with_values({"T1": 150.0})
    names = list(changed.casadi.state_names)
    result = simulate_fmu(str(seed_fmu.path), fmi_type="CoSimulation", stop_time=1e-6, output_interval=1e-6,
                          output=names, start_values={"T1": 150.0})
    _, length = changed.scales()
    expected = changed.rest_state() * length
    np.testing.assert_allclose([result[n][0] for n in names], expected, rtol=1e-10, atol=1e-12 * length)


def test_a_structural_parameter_cannot_be_set(seed_fmu):
    with pytest.raises(Exception, match="fmi2Error|failed|status"):
        simulate_fmu(str(seed_fmu.path), fmi_type="CoSimulation", stop_time=1e-4, start_values={"case": "II"})


# ---------------------------------------------------------------------------------------------- Model Exchange


def _scipy_reference(model, f_hz: float, times: np.ndarray) -> np.ndarray:
    """States at ``times`` by DOP853 on the SI right-hand side, restarted at each contact change."""
    from scipy.integrate import solve_ivp

    loaded = model.compiled()
    rhs, outputs = loaded.function("rhs", "si"), loaded.function("outputs", "si")
    p = model.casadi.parameter_vector(2 * np.pi * f_hz)
    omega_h, length = model.scales()
    n = model.casadi.n_dof
    x = model.rest_state().copy()
    x[:n] *= length
    x[n:] *= length * omega_h
    meshes = mesh_indices(model.casadi)

    def fun(t, y):
        return np.array(rhs(t, y, p)).ravel()

    def switch(k, sign):
        def event(t, y):
            out = np.array(outputs(t, y, p)).ravel()
            return out[meshes[k][1]] - sign * out[meshes[k][3]]
        event.terminal = True
        return event

    events = [switch(k, s) for k in range(len(meshes)) for s in (1, -1)]
    scale = np.r_[np.full(n, length), np.full(n, length * omega_h)]
    t, end, states = 0.0, times[-1], [x]
    done = 1
    while t < end:
        sol = solve_ivp(fun, (t, end), x, method="DOP853", rtol=1e-10, atol=1e-10 * scale, events=events,
                        dense_output=True)
        t_stop = sol.t[-1]
        inside = (times[done:] <= t_stop) if sol.status == 1 else np.ones(len(times) - done, bool)
        chosen = times[done:][inside]
        states += [sol.sol(s) for s in chosen]
        done += len(chosen)
        # restart just past the crossing, so that the same event does not stop the next solve at once
        t = t_stop
        x = sol.y[:, -1]
        if sol.status == 1:
            t_next = min(t + 1e-12 * (1 + abs(t)), end)
            x = x + (t_next - t) * fun(t, x)
            t = t_next
    return np.array(states)


@pytest.mark.parametrize("f_hz", [550.0, 1410.0])
def test_model_exchange_matches_scipy(seed_fmu, seed_case_1, f_hz):
    """At the FMU's default tolerance (1e-8: FMPy's own 1e-5 leaves errors of 1e-3 of the state scales)."""
    model = seed_case_1
    names = list(model.casadi.state_names)
    period = 1.0 / f_hz
    result = simulate_fmu(str(seed_fmu.path), fmi_type="ModelExchange", stop_time=10 * period,
                          output_interval=period / 50, output=names, start_values={"f_mesh_hz": f_hz})
    keep = np.r_[True, np.diff(result["time"]) > 0]  # FMPy records both sides of an event
    times = result["time"][keep]
    fmu_states = np.column_stack([result[n][keep] for n in names])
    reference = _scipy_reference(model, f_hz, times)
    omega_h, length = model.scales()
    n = model.casadi.n_dof
    scale = np.r_[np.full(n, length), np.full(n, length * omega_h)]
    assert np.max(np.abs(fmu_states - reference) / scale) < 1e-4
    u1 = reference[:, 0]
    assert np.max(np.abs(fmu_states[:, 0] - u1)) < 1e-4 * np.max(np.abs(u1))
    if f_hz == 1410.0:  # the transient separates the teeth: the solve met contact changes
        assert np.any(np.diff(result["time"]) == 0)


# ---------------------------------------------------------------------------------------------- planetary


def test_planetary_set_exported_and_run(planetary_fmu):
    model, fmu = planetary_fmu
    assert validate_fmu(str(fmu.path)) == []
    f_hz = fmu.layout.f_mesh_hz
    pairs = _compare_steady(model, fmu.path, f_hz, settle=30, record=5)
    np.testing.assert_allclose(pairs[:, 0], pairs[:, 1], rtol=1e-6)


# ---------------------------------------------------------------------------------------------- bad input


def test_output_path_must_be_an_fmu_in_a_writable_directory(tmp_path, spur_pair, capsys):
    for bad, message in [(tmp_path / "model.zip", "must name a .fmu file"),
                         (tmp_path / "missing" / "model.fmu", "does not exist"),
                         (Path("/proc/model.fmu"), "not writable")]:
        with pytest.raises(ModelgenError, match=message):
            export_fmu(spur_pair, bad)
    assert main(["export", "spur-pair", "--fmu", str(tmp_path / "model.zip")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("modelgen: error: --fmu must name a .fmu file")
    assert list(tmp_path.iterdir()) == []


def test_a_failing_compiler_leaves_no_fmu(tmp_path, spur_pair, monkeypatch, capsys):
    target = tmp_path / "old.fmu"
    target.write_bytes(b"the FMU of before")
    monkeypatch.setenv("CC", "false")
    with pytest.raises(BuildError, match="building the FMU failed: compiling .* exited with status 1"):
        export_fmu(spur_pair, target)
    assert target.read_bytes() == b"the FMU of before"
    assert main(["export", "spur-pair", "--json", "--fmu", str(tmp_path / "new.fmu")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "building the FMU failed" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.fmu"]


# ---------------------------------------------------------------------------------------------- portability


@pytest.mark.skipif(os.environ.get("MODELGEN_TEST_FMU_VENV") != "1",
                    reason="creates a virtual environment and installs FMPy from PyPI: set MODELGEN_TEST_FMU_VENV=1")
def test_the_fmu_runs_where_modelgen_is_not_installed(seed_fmu, tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    subprocess.run([str(python), "-m", "pip", "install", "--quiet", "fmpy"], check=True)
    rebuilt = tmp_path / "rebuilt"
    with zipfile.ZipFile(seed_fmu.path) as archive:
        archive.extractall(rebuilt)
    for library in (rebuilt / "binaries").rglob("*"):
        if library.is_file():
            library.unlink()
    script = textwrap.dedent(f"""
        import importlib.util, json
        assert importlib.util.find_spec("modelgen") is None
        from fmpy import simulate_fmu
        from fmpy.build import build_platform_binary
        build_platform_binary({str(rebuilt)!r})  # from sources/ as the description lists them (CMake)
        runs = []
        for fmu in ({str(seed_fmu.path)!r}, {str(rebuilt)!r}):
            r = simulate_fmu(fmu, fmi_type="CoSimulation", stop_time=20 / 1410, output_interval=1 / 1410 / 200,
                             output=["u1"], start_values={{"f_mesh_hz": 1410.0}})
            runs.append([float(r["u1"].min()), float(r["u1"].max())])
        print(json.dumps(runs))
    """)
    out = subprocess.run([str(python), "-c", script], check=True, capture_output=True, text=True, cwd=tmp_path)
    shipped, rebuilt_run = json.loads(out.stdout.strip().splitlines()[-1])
    here, _ = _co_simulation(seed_fmu.path, 1410.0, ["u1"], settle=0, record=20)
    np.testing.assert_allclose(shipped, [here["u1"].min(), here["u1"].max()], rtol=1e-12)
    np.testing.assert_allclose(rebuilt_run, shipped, rtol=1e-9)  # other flags: rounding only
