"""simulate / sweep / loadshare: the API and the CLI on the seed and textbook models."""

from __future__ import annotations

import json

import numpy as np
import pytest

from modelgen import load_model
from modelgen.cli import main
from modelgen.errors import SolveError
from modelgen.solvers.integrate import IntegrationSettings
from modelgen.analyses.steady import simulate
from modelgen.analyses.sweep import frequency_grid, sweep_frequencies

QUICK = IntegrationSettings(settle_periods=40, record_periods=4, steps_per_period=100)


def test_simulate_seed_static_share_and_dynamic_factor_consistency(seed_case_1):
    result = simulate(seed_case_1, f_hz=550.0, settings=QUICK)
    s = result.summary
    r1, beta = 0.1, np.radians(15.0)
    nominal = 100.0 / (r1 * np.cos(beta)) / 2  # moment balance: total static mesh load / 2 meshes
    assert s.nominal_mesh_force_n == pytest.approx(nominal, rel=1e-10)
    for mesh in s.meshes:
        assert mesh.dynamic_factor_max == pytest.approx(mesh.force_max_n / nominal, rel=1e-12)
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


def test_cli_simulate_json_keys(capsys, tmp_path):
    plot = tmp_path / "sim.png"
    code, out, _ = _run(capsys, ["simulate", "double-mesh-helical", "--fm", "550", "--settle-periods", "20",
                                 "--record-periods", "2", "--steps-per-period", "80", "--json", "--plot", str(plot)])
    assert code == 0
    data = json.loads(out)
    for key in ("u_max", "u_min", "dynamic_factor_max", "contact_regime"):
        assert key in data
    assert set(data["u_max"]) == {"u1", "u2", "u3", "u4", "z1", "z2"}
    assert set(data["dynamic_factor_max"]) == {"u1", "u2"}
    assert plot.stat().st_size > 10_000


def test_cli_sweep_writes_files_and_jumps_key(capsys, tmp_path):
    out_csv = tmp_path / "sweep.csv"
    code, out, _ = _run(capsys, ["sweep", "duffing", "--set", "gamma=0.3", "--set", "zeta=0.02",
                                 "--fmin", "0.13", "--fmax", "0.32", "--n", "12", "--settle-periods", "60",
                                 "--record-periods", "2", "--steps-per-period", "60", "--json",
                                 "--out", str(out_csv), "--plot", str(tmp_path / "sweep.png")])
    assert code == 0
    data = json.loads(out)
    assert "jumps" in data and set(data["branches"]) == {"up", "down"}
    # the JSON bands are where the two branches in the same file differ
    up, down = data["branches"]["up"], data["branches"]["down"]
    differs = [f for f, a, b in zip(up["f_hz"], up["x_amplitude"], down["x_amplitude"][::-1]) if abs(a - b) > 0.1]
    (band,) = data["multivalued_bands"]["x"]
    assert differs and band[0] <= min(differs) and max(differs) <= band[1]
    rows = [row for row in out_csv.read_text().splitlines() if not row.startswith("#")]
    assert rows[0].startswith("direction,f_hz") and len(rows) == 1 + 2 * 12
    assert rows[0].endswith(",state_x,state_x_dot")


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
    assert err.startswith("modelgen: error:") and err.count("\n") == 1


def test_cli_divergence_reports_frequency_and_time(capsys):
    code, _, err = _run(capsys, ["simulate", "duffing", "--set", "gamma=-1", "--set", "zeta=0", "--set", "F=5",
                                 "--omega", "1", "--steps-per-period", "40"])
    assert code != 0 and "Hz" in err and "t <=" in err and err.count("\n") == 1
