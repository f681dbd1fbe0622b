"""simulate / sweep / loadshare: the API and the CLI on the seed and textbook models."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from modelgen import load_model
from modelgen.cli import main
from modelgen.process.errors import SolveError
from modelgen.numeric.codegen import NO_COMPILER
from modelgen.solvers.integrate import IntegrationSettings
from modelgen.analyses.steady import simulate
from modelgen.analyses.sweep import frequency_grid, sweep_frequencies

from test_reduce import dead_zone, seed_accelerations, seed_relative_matrix  # the hand-built train

QUICK = IntegrationSettings(settle_periods=40, record_periods=4, steps_per_period=100)


@pytest.mark.heavy
def test_simulate_seed_mesh_forces_and_dynamic_factors_against_the_hand_built_train(seed_case_1):
    """550 Hz, case I: the largest elastic mesh force k(t) f(u) over the recorded periods against the paper's six
    equations written out by hand in physical coordinates (tests/test_reduce.py), integrated by SciPy's DOP853
    from the static equilibrium over the same 40 + 4 periods and sampled at the same instants (the difference
    is the error of 100 RK4 steps per period, 6e-6); the dynamic factor is that force over the nominal static
    force from the moment balance."""
    result = simulate(seed_case_1, f_hz=550.0, settings=QUICK)
    s = result.summary
    r1, beta = 0.1, np.radians(15.0)
    nominal = 100.0 / (r1 * np.cos(beta)) / 2  # moment balance: total static mesh load / 2 meshes
    assert s.nominal_mesh_force_n == pytest.approx(nominal, rel=1e-10)
    P = {"beta_deg": 15.0, "r1": 0.1, "r2": 0.1, "J_a1": 0.09, "J_a2": 0.09, "J_b1": 0.09, "J_b2": 0.09, "m1": 36.0,
         "m2": 36.0, "k_mesh": 5e8, "k_shaft": 1e9, "k_axial": 1e9, "w": 8e-5, "T1": 100.0, "kappa": 0.2,
         "zeta": 0.05, "phase_1": 0.0, "phase_2": 0.0, "Omega": 2 * np.pi * 550.0}
    A = seed_relative_matrix(P)
    # static equilibrium with both meshes in contact: K q = Q + k w (grad u1 + grad u2), a least-squares solution
    stiffness = np.array([P["k_mesh"], P["k_mesh"], P["k_shaft"], P["k_shaft"], P["k_axial"], P["k_axial"]])
    K = A.T @ (stiffness[:, None] * A)
    Q = np.array([P["T1"], 0, P["T1"] * P["r2"] / P["r1"], 0, 0, 0]) + P["k_mesh"] * P["w"] * (A[0] + A[1])
    q0 = np.linalg.lstsq(K, Q, rcond=None)[0]
    period = 2 * np.pi / P["Omega"]
    times = QUICK.settle_periods * period + result.trajectory.times / result.omega_h
    hand = solve_ivp(lambda t, y: np.concatenate([y[6:], seed_accelerations(P, "I", t, y[:6], y[6:])]),
                     (0, times[-1]), np.concatenate([q0, np.zeros(6)]), method="DOP853", rtol=1e-10, atol=1e-16,
                     t_eval=times)
    deflections = A @ hand.y[:6]
    for row, mesh in enumerate(s.meshes):
        force = P["k_mesh"] * (1 + P["kappa"] * np.sin(P["Omega"] * times)) * dead_zone(deflections[row], P["w"])
        assert mesh.force_max_n == pytest.approx(force.max(), rel=2e-5), mesh.name
        assert mesh.force_min_n == pytest.approx(force.min(), rel=2e-5), mesh.name
        assert mesh.dynamic_factor_max == pytest.approx(force.max() / nominal, rel=2e-5)
        assert mesh.regime == "no separation"  # 550 Hz is in the linear region: u stays above w
    assert s.coordinates["u1"]["min"] > 1.0
    # u4 is not a state: it follows from the stated dependency at every recorded sample
    Y, names = result.trajectory.outputs, result.output_names
    u = {n: Y[:, names.index(n)] for n in ("u1", "u2", "u3", "u4", "z1", "z2")}
    assert np.allclose(u["u1"] - u["u2"], np.cos(beta) * (u["u3"] + u["u4"]) + 2 * np.sin(beta) * (u["z1"] - u["z2"]),
                       atol=1e-15)


def test_case_two_shares_load_equally_in_motion(seed_case_2):
    result = simulate(seed_case_2, f_hz=550.0, settings=QUICK)
    first, second = result.summary.meshes
    assert first.dynamic_factor_max == pytest.approx(second.dynamic_factor_max, rel=1e-9)
    assert first.share_mean == pytest.approx(0.5, abs=1e-9)


@pytest.mark.heavy
def test_linear_regime_sweep_matches_closed_form_frequency_response():
    """Duffing with gamma = 0: max x = F / sqrt((1 - W^2)^2 + (2 zeta W)^2) at every frequency."""
    model = load_model("duffing", {"gamma": 0.0, "zeta": 0.1, "F": 0.2})
    omegas = np.linspace(0.5, 1.5, 31)
    # frequencies are mesh frequencies in Hz; for a dimensionless model omega_h = 1, so f = W / (2 pi)
    result = sweep_frequencies(model, omegas / (2 * np.pi), "up", IntegrationSettings(80, 2, 200), parallel=False)
    table = result.table(result.branches[0])
    exact = 0.2 / np.hypot(1 - omegas**2, 0.2 * omegas)
    # the maximum over 200 samples per period misses the true peak by at most 1 - cos(pi / 200);
    # RK4 at 200 steps per period adds a truncation error below 1e-7 (it falls as N^-4)
    sampling = 1 - np.cos(np.pi / 200)
    assert np.all(table["x_max"] <= exact * (1 + 1e-7))
    assert np.all(table["x_max"] >= exact * (1 - sampling - 1e-7))
    assert result.jumps == ()


def test_sweep_both_directions_find_the_duffing_hysteresis():
    """Hardening Duffing: the up sweep stays on the upper branch past the lower fold, so up and down differ."""
    model = load_model("duffing", {"gamma": 0.3, "zeta": 0.02, "F": 0.3})
    f = np.linspace(0.8, 2.0, 25) / (2 * np.pi)
    result = sweep_frequencies(model, f, "both", IntegrationSettings(150, 2, 100))
    up, down = (result.table(result.branch(d)) for d in ("up", "down"))
    assert np.max(np.abs(up["x_amplitude"] - down["x_amplitude"][::-1])) > 0.5
    directions = {j.direction for j in result.jumps if j.coordinate == "x"}
    assert directions == {"up", "down"}
    up_jump = next(j for j in result.jumps if j.direction == "up")
    down_jump = next(j for j in result.jumps if j.direction == "down")
    assert up_jump.amplitude_from > up_jump.amplitude_to      # falls off the upper branch
    assert down_jump.amplitude_from < down_jump.amplitude_to  # jumps up onto it
    assert down_jump.f_to_hz < up_jump.f_from_hz              # the hysteresis loop has width


@pytest.mark.heavy
def test_sweep_band_lies_between_the_hb_folds():
    """Hardening Duffing: the band where up and down sweeps differ is the HB branch's multi-valued band."""
    from modelgen.analyses.hb import frequency_response

    model = load_model("duffing", {"gamma": 0.3, "zeta": 0.05, "F": 0.3})
    omega = np.linspace(0.8, 2.0, 61)
    result = sweep_frequencies(model, omega / (2 * np.pi), "both", IntegrationSettings(200, 2, 100))
    (sweep_band,) = result.bands("x")
    hb = frequency_response(model, 0.8, 2.0, harmonics=5, samples=32)
    (hb_band,) = hb.multivalued_bands()
    to_hz = 1 / (2 * np.pi)
    step = (omega[1] - omega[0]) * to_hz
    assert hb_band[0] - 1e-9 <= sweep_band[0] <= hb_band[0] + step + 1e-9   # down sweep jumps at the lower fold
    assert hb_band[1] - 2 * step <= sweep_band[1] <= hb_band[1] + 1e-9     # up sweep falls near the upper fold
    with pytest.raises(SolveError, match="no 'up' branch"):
        sweep_frequencies(model, omega[:5] / (2 * np.pi), "down", QUICK).bands("x")


@pytest.mark.parametrize("args", [
    dict(fmin=100, fmax=50, df=1), dict(fmin=-1, fmax=50, df=1), dict(fmin=10, fmax=50, df=0),
    dict(fmin=10, fmax=50, n=1),
])
def test_bad_frequency_grids(args):
    with pytest.raises(SolveError):
        frequency_grid(args["fmin"], args["fmax"], args.get("df"), args.get("n"))


def test_bad_settings():
    with pytest.raises(SolveError):
        IntegrationSettings(steps_per_period=19)
    with pytest.raises(SolveError):
        IntegrationSettings(record_periods=0)


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.heavy
def test_cli_simulate_json_is_the_api_result(capsys, tmp_path, seed_case_1):
    """Every coordinate's extremes, the mesh forces and the dynamic factors in the JSON are those of the Python
    API for the same settings (the API's are checked against the hand-built train above)."""
    plot = tmp_path / "sim.png"
    code, out, _ = _run(capsys, ["simulate", "double-mesh-helical", "--fm", "550", "--settle-periods", "20",
                                 "--record-periods", "2", "--steps-per-period", "80", "--json", "--plot", str(plot)])
    assert code == 0
    data = json.loads(out)
    expected = simulate(seed_case_1, f_hz=550.0, settings=IntegrationSettings(20, 2, 80)).summary
    assert set(data["u_max"]) == {"u1", "u2", "u3", "u4", "z1", "z2"}
    for name, values in expected.coordinates.items():
        assert data["u_max"][name] == pytest.approx(values["max"], rel=1e-12, abs=1e-15)
        assert data["u_min"][name] == pytest.approx(values["min"], rel=1e-12, abs=1e-15)
    assert set(data["dynamic_factor_max"]) == {"u1", "u2"}
    for mesh in expected.meshes:
        assert data["mesh_force_max_n"][mesh.name] == pytest.approx(mesh.force_max_n, rel=1e-12)
        assert data["dynamic_factor_max"][mesh.name] == pytest.approx(mesh.dynamic_factor_max, rel=1e-12)
        assert data["contact_regime"][mesh.name] == mesh.regime
    assert plot.stat().st_size > 10_000


def test_cli_sweep_files_are_the_api_result(capsys, tmp_path):
    """Hardening Duffing swept both ways: the JSON branches, the CSV rows and the jumps are the Python API's for the
    same settings, and the multi-valued band is where the two branches differ."""
    out_csv = tmp_path / "sweep.csv"
    code, out, _ = _run(capsys, ["sweep", "duffing", "--set", "gamma=0.3", "--set", "zeta=0.02",
                                 "--fmin", "0.13", "--fmax", "0.32", "--n", "12", "--settle-periods", "60",
                                 "--record-periods", "2", "--steps-per-period", "60", "--json",
                                 "--out", str(out_csv), "--plot", str(tmp_path / "sweep.png")])
    assert code == 0
    data = json.loads(out)
    assert set(data["branches"]) == {"up", "down"}
    api = sweep_frequencies(load_model("duffing", {"gamma": 0.3, "zeta": 0.02}), frequency_grid(0.13, 0.32, n=12),
                            "both", IntegrationSettings(60, 2, 60), parallel=False)
    rows = [row.split(",") for row in out_csv.read_text().splitlines() if not row.startswith("#")]
    header, rows = rows[0], rows[1:]
    assert header[:2] == ["direction", "f_hz"] and header[-2:] == ["state_x", "state_x_dot"] and len(rows) == 2 * 12
    for direction in ("up", "down"):
        table = api.table(api.branch(direction))
        branch = data["branches"][direction]
        assert branch["f_hz"] == pytest.approx(list(table["f_hz"]), rel=1e-12)
        assert branch["x_amplitude"] == pytest.approx(list(table["x_amplitude"]), rel=1e-12)
        csv = [row for row in rows if row[0] == direction]
        assert [float(r[header.index("x_amplitude")]) for r in csv] == pytest.approx(list(table["x_amplitude"]), rel=1e-9)
    assert [(j["direction"], j["f_from_hz"], j["f_to_hz"]) for j in data["jumps"]] == \
        [(j.direction, pytest.approx(j.f_from_hz), pytest.approx(j.f_to_hz)) for j in api.jumps]
    assert api.jumps
    # the JSON bands are where the two branches in the same file differ
    up, down = data["branches"]["up"], data["branches"]["down"]
    differs = [f for f, a, b in zip(up["f_hz"], up["x_amplitude"], down["x_amplitude"][::-1]) if abs(a - b) > 0.1]
    (band,) = data["multivalued_bands"]["x"]
    assert differs and band[0] <= min(differs) and max(differs) <= band[1]


@pytest.mark.parametrize("argv", [
    ["sweep", "duffing", "--fmin", "2", "--fmax", "1", "--n", "5"],
    ["sweep", "duffing", "--fmin", "0", "--fmax", "1", "--n", "5"],
    ["simulate", "duffing", "--fm", "-3"],
    ["simulate", "duffing", "--fm", "1", "--steps-per-period", "10"],
    ["simulate", "duffing", "--fm", "1", "--record-periods", "0"],
    ["simulate", "duffing", "--fm", "1", "--out", "x.txt"],
    ["simulate", "duffing", "--fm", "1", "--state", "1,2,3"],
])
def test_cli_bad_dynamics_input_is_one_line(capsys, argv):
    code, _, err = _run(capsys, argv)
    assert code != 0
    err = err.removeprefix(NO_COMPILER + "\n")  # a machine without a C compiler is told once, then the error
    assert err.startswith("modelgen: error:") and err.count("\n") == 1


@pytest.mark.heavy
def test_cli_divergence_reports_frequency_and_time(capsys):
    code, _, err = _run(capsys, ["simulate", "duffing", "--set", "gamma=-1", "--set", "zeta=0", "--set", "F=5",
                                 "--omega", "1", "--steps-per-period", "40"])
    assert code != 0 and "Hz" in err and "t <=" in err and err.count("\n") == 1
