"""Command line: ``modelgen.cli.main`` in-process, plus a few real ``python -m modelgen`` runs.

Numbers are checked against independent sources: the closed-form relative
coordinates of the paper's train, a hand-assembled physical stiffness matrix
(statics and natural frequencies, solved with NumPy here), and closed forms
for the one-mesh spur pair.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize
import scipy.special
import sympy as sp

import modelgen.pipeline
from modelgen.analyses.hb import frequency_response
from modelgen.analyses.shooting import shooting_response
from modelgen.cli import main
from modelgen.numeric.codegen import find_compiler, generate_source
from modelgen.pipeline import load_model

from oracles import duffing_single_harmonic_folds

REPO = Path(__file__).resolve().parents[1]
SEED = "double-mesh-helical"
PHYSICAL = ["theta_a1", "theta_a2", "theta_b1", "theta_b2", "z_1", "z_2"]
DEFAULTS = dict(beta_deg=15.0, r1=0.1, r2=0.1, J_a1=0.09, J_a2=0.09, J_b1=0.09, J_b2=0.09, m1=36.0, m2=36.0,
                k_mesh=5e8, k_shaft=1e9, k_axial=1e9, w=8e-5, T1=100.0)  # the paper's data


# --------------------------------------------------------------------------- helpers

_MEMO: dict = {}


@pytest.fixture(autouse=True)
def shared_models(monkeypatch, seed_case_1, seed_case_2):
    """Let CLI calls on the same built-in model and overrides share one derivation (as the session fixtures do)."""
    real = modelgen.pipeline.load_model
    _MEMO.setdefault((SEED, (("case", "I"),)), seed_case_1)
    _MEMO.setdefault((SEED, (("case", "II"),)), seed_case_2)

    def load_model(reference, overrides=None, parameter_file=None):
        if parameter_file is not None or reference.endswith((".toml", ".py")):
            return real(reference, overrides, parameter_file)
        key = (reference, tuple(sorted((overrides or {}).items())))
        if key not in _MEMO:
            _MEMO[key] = real(reference, overrides, parameter_file)
        return _MEMO[key]

    monkeypatch.setattr(modelgen.pipeline, "load_model", load_model)


def run(capsys, *argv):
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def run_json(capsys, *argv):
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0, err
    return json.loads(out)


def assert_one_line_error(code, out, err, *fragments):
    assert code != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got:\n{err}"
    assert lines[0].startswith("modelgen: error: "), lines[0]
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


class SeedTrain:
    """The paper's train assembled by hand: coordinate gradients, stiffness, inertia, loads (q order = PHYSICAL)."""

    def __init__(self, case: str, P: dict = DEFAULTS):
        b = math.radians(P["beta_deg"])
        cb, sb, r1, r2 = math.cos(b), math.sin(b), P["r1"], P["r2"]
        self.P, self.case = P, case
        self.grad = {
            "u1": np.array([cb * r1, 0, cb * r2, 0, sb, -sb]),
            "u2": np.array([0, cb * r1, 0, cb * r2, -sb, sb]),
            "u3": np.array([r1, -r1, 0, 0, 0, 0]),
            "u4": np.array([0, 0, r2, -r2, 0, 0]),
            "z1": np.array([0, 0, 0, 0, 1.0, 0]),
            "z2": np.array([0, 0, 0, 0, 0, 1.0]),
        }
        self.k = {"u1": P["k_mesh"], "u2": P["k_mesh"], "u3": P["k_shaft"], "u4": P["k_shaft"],
                  "z1": P["k_axial"], "z2": P["k_axial"]}
        self.K = sum(self.k[n] * np.outer(g, g) for n, g in self.grad.items())
        self.M = np.array([P["J_a1"], P["J_a2"], P["J_b1"], P["J_b2"], P["m1"], P["m2"]])
        self.Q = np.zeros(6)
        self.Q[0] = P["T1"]
        self.Q[2 if case == "I" else 3] = P["T1"] * r2 / r1

    def static(self):
        """Both meshes in contact (u > w): K q = Q + k w (grad u1 + grad u2); min-norm solution."""
        w = self.P["w"]
        rhs = self.Q + w * (self.k["u1"] * self.grad["u1"] + self.k["u2"] * self.grad["u2"])
        q = np.linalg.lstsq(self.K, rhs, rcond=None)[0]
        assert np.allclose(self.K @ q, rhs, atol=1e-9 * np.abs(rhs).max()), "loads not balanced"
        s = {n: float(g @ q) for n, g in self.grad.items()}
        assert s["u1"] > w and s["u2"] > w, "assumed contact does not hold"
        forces = [self.k["u1"] * (s["u1"] - w), self.k["u2"] * (s["u2"] - w)]
        return forces, s

    def frequencies_hz(self):
        scale = 1 / np.sqrt(self.M)
        eigenvalues = np.linalg.eigvalsh(self.K * np.outer(scale, scale))
        return np.sqrt(np.clip(eigenvalues, 0, None)) / (2 * math.pi)


def _numeric_expr(text: str, extra: dict | None = None):
    """Parse a printed expression; every name becomes a plain symbol, parameters take the paper's values."""
    expr = sp.sympify(text)
    values = {s: DEFAULTS[s.name] for s in expr.free_symbols if s.name in DEFAULTS}
    return expr.subs(values).subs(extra or {})


# --------------------------------------------------------------------------- models, params


def test_models_lists_the_builtins(capsys):
    code, out, err = run(capsys, "models")
    assert code == 0 and err == ""
    names = ["double-mesh-helical", "helical-pair", "spur-pair", "spur-pair-lateral", "two-stage-reducer",
             "planetary", "duffing", "clearance-oscillator"]
    for name in names:
        assert name in out
    data = run_json(capsys, "models")
    assert [m["name"] for m in data["models"]] == names
    assert all(m["summary"] for m in data["models"])


def test_params_text_and_json(capsys):
    code, out, err = run(capsys, "params", SEED)
    assert code == 0 and err == ""
    assert "k_mesh" in out and "N/m" in out and "(follows k_mesh)" in out
    data = run_json(capsys, "params", SEED, "--set", "k_mesh=3e8", "--set", "k_mesh_2=4e8")
    rows = {r["name"]: r for r in data["parameters"]}
    assert rows["k_mesh"]["value"] == 3e8 and rows["k_mesh"]["set"]
    assert rows["k_mesh_1"]["value"] == 3e8 and not rows["k_mesh_1"]["set"]  # inherits the global value
    assert rows["k_mesh_2"]["value"] == 4e8 and rows["k_mesh_2"]["set"]
    assert rows["k_mesh"]["default"] == 5e8
    assert rows["case"]["choices"] == ["I", "II"]
    assert data["model"] == "double-mesh-helical-I"


def test_params_toml_round_trip(capsys, tmp_path):
    overrides = ["--set", "case=II", "--set", "k_mesh=3e8", "--set", "w_2=1e-4", "--set", "n_fourier=3",
                 "--set", "stiffness=square", "--set", "phase_1=0.25"]
    code, out, err = run(capsys, "params", SEED, "--toml", *overrides)
    assert code == 0 and err == ""
    path = tmp_path / "p.toml"
    path.write_text(out)
    parsed = tomllib.loads(out)
    assert parsed["case"] == "II" and parsed["k_mesh"] == 3e8 and parsed["w_2"] == 1e-4 and parsed["n_fourier"] == 3
    expected = run_json(capsys, "params", SEED, *overrides)
    again = run_json(capsys, "params", SEED, "--params", str(path))
    assert again["model"] == expected["model"] == "double-mesh-helical-II-square3"
    assert {r["name"]: r["value"] for r in again["parameters"]} == {r["name"]: r["value"] for r in expected["parameters"]}
    # --set wins over the file
    later = run_json(capsys, "params", SEED, "--params", str(path), "--set", "k_mesh=2e8")
    assert {r["name"]: r["value"] for r in later["parameters"]}["k_mesh"] == 2e8


def test_params_toml_round_trip_keeps_inheritance(capsys, tmp_path):
    """A file written by `params --toml` must describe the same model: per-mesh values keep following the
    global ones they inherit (the table's documented rule), instead of being pinned by the file."""
    code, out, err = run(capsys, "params", SEED, "--toml", "--set", "case=II")
    assert code == 0
    path = tmp_path / "defaults.toml"
    path.write_text(out)
    plain = {r["name"]: r for r in run_json(capsys, "params", SEED, "--set", "case=II")["parameters"]}
    again = {r["name"]: r for r in run_json(capsys, "params", SEED, "--params", str(path))["parameters"]}
    inherited = sorted(n for n, r in plain.items() if r["inherits"] and not r["set"])
    assert inherited, "the seed model has inherited per-element parameters"
    pinned = [n for n in inherited if again[n]["set"]]
    assert not pinned, f"`params --toml` output pins inherited parameters: {', '.join(pinned)}"
    moved = {r["name"]: r["value"] for r in
             run_json(capsys, "params", SEED, "--params", str(path), "--set", "k_mesh=3e8")["parameters"]}
    assert moved["k_mesh_1"] == moved["k_mesh_2"] == 3e8


# --------------------------------------------------------------------------- derive


def test_derive_json_structure_and_coordinates(capsys):
    data = run_json(capsys, "derive", SEED, "--set", "case=I")
    assert sorted(data["physical_coordinates"]) == sorted(PHYSICAL)
    assert data["rigid_body_modes"] == 1          # the free rotation of the whole train
    assert data["coordinate_rank"] == 5           # 6 physical coordinates - 1 rigid-body mode
    assert isinstance(data["relative_coordinates"], dict)
    assert sorted(data["relative_coordinates"]) == ["u1", "u2", "u3", "u4", "z1", "z2"]
    independent = data["independent_coordinates"]
    assert len(independent) == 5 and set(independent) < set(data["relative_coordinates"])
    assert all(isinstance(d, str) for d in data["dependencies"]) and len(data["dependencies"]) == 1

    train = SeedTrain("I")
    rng = np.random.default_rng(0)
    q = rng.normal(size=6)
    by_name = dict(zip(PHYSICAL, q))
    closed = {n: float(g @ q) for n, g in train.grad.items()}
    for name, text in data["relative_coordinates"].items():
        value = float(_numeric_expr(text, {sp.Symbol(k): v for k, v in by_name.items()}))
        assert value == pytest.approx(closed[name], rel=1e-12, abs=1e-15), name
    # the stated dependency holds for the closed-form coordinates
    (dependency,) = data["dependencies"]
    lhs, rhs = (side.strip() for side in dependency.split("=", 1))
    assert lhs not in independent
    value = float(_numeric_expr(rhs, {sp.Symbol(k): closed[k] for k in independent}))
    assert value == pytest.approx(closed[lhs], rel=1e-12)
    # the rigid-body mode changes no relative coordinate
    (shape,) = data["rigid_body_mode_shapes"]
    mode = np.array([float(_numeric_expr(shape[n])) for n in PHYSICAL])
    assert np.max(np.abs(mode)) > 0
    for name, g in train.grad.items():
        assert abs(g @ mode) < 1e-14, name


def test_derive_text_and_latex(capsys):
    code, out, err = run(capsys, "derive", SEED, "--set", "case=I")
    assert code == 0 and err == ""
    assert "rigid-body modes: 1" in out and "dependencies:" in out and "u4 =" in out
    code, out, err = run(capsys, "derive", SEED, "--set", "case=I", "--latex")
    assert code == 0 and err == ""
    block = out[out.index(r"\begin{align}"):out.index(r"\end{align}")]
    assert block.count("&=") == 6                     # one equation per physical coordinate
    assert r"\ddot{\theta_{a1}}" in block and r"\ddot{z_{1}}" in block
    assert "_ddot" not in block and "**" not in block


# --------------------------------------------------------------------------- modes, static


@pytest.mark.heavy
@pytest.mark.parametrize("case", ["I", "II"])
def test_modes_match_hand_assembled_eigenproblem(capsys, case):
    data = run_json(capsys, "modes", SEED, "--set", f"case={case}")
    frequencies = data["frequencies_hz"]
    assert data["rigid_body_modes"] == 1
    assert len(frequencies) == 5
    assert frequencies == sorted(frequencies)
    expected = SeedTrain(case).frequencies_hz()
    assert expected[0] < 1e-3 * expected[1]  # the rigid-body mode, left out by modelgen
    np.testing.assert_allclose(frequencies, expected[1:], rtol=1e-9)


def test_modes_of_the_spur_pair_closed_form(capsys):
    data = run_json(capsys, "modes", "spur-pair")
    k, r, J = 5e8, 0.1, 0.09
    assert data["rigid_body_modes"] == 1
    (f,) = data["frequencies_hz"]
    assert f == pytest.approx(math.sqrt(k * (r**2 / J + r**2 / J)) / (2 * math.pi), rel=1e-12)


@pytest.mark.parametrize("case", ["I", "II"])
def test_static_mesh_forces(capsys, case):
    data = run_json(capsys, "static", SEED, "--set", f"case={case}")
    forces, shares = data["mesh_force_n"], data["load_share"]
    assert len(forces) == 2 and len(shares) == 2
    # torque balance on shaft a: T1 = r1 cos(beta) (F1 + F2)
    total = DEFAULTS["T1"] / (DEFAULTS["r1"] * math.cos(math.radians(15.0)))
    assert sum(forces) == pytest.approx(total, rel=1e-10)
    assert data["nominal_mesh_force_n"] == pytest.approx(total / 2, rel=1e-10)
    # second method: the physical stiffness equations with both meshes in contact
    expected_forces, coordinates = SeedTrain(case).static()
    np.testing.assert_allclose(forces, expected_forces, rtol=1e-9)
    np.testing.assert_allclose(shares, np.array(expected_forces) / sum(expected_forces), rtol=1e-9)
    for name, value in coordinates.items():
        assert data["deflections"][name] == pytest.approx(value, rel=1e-8, abs=1e-9 * DEFAULTS["w"]), name
    if case == "II":  # symmetric load path: equal shares
        np.testing.assert_allclose(shares, [0.5, 0.5], rtol=1e-9)
    dimensionless = run_json(capsys, "static", SEED, "--set", f"case={case}", "--dimensionless")
    for name, value in coordinates.items():
        assert dimensionless["deflections"][name] == pytest.approx(value / DEFAULTS["w"], rel=1e-8, abs=1e-9)


def test_zero_backlash_is_accepted_and_analysed(capsys):
    """w = 0 passes validation (w >= 0) and is a plain linear mesh: modes and statics have closed forms."""
    k, r, J, T1 = 5e8, 0.1, 0.09, 100.0
    code, out, err = run(capsys, "modes", "spur-pair", "--set", "w=0", "--json")
    assert code == 0, err
    (f,) = json.loads(out)["frequencies_hz"]
    assert f == pytest.approx(math.sqrt(k * 2 * r**2 / J) / (2 * math.pi), rel=1e-12)
    code, out, err = run(capsys, "static", "spur-pair", "--set", "w=0", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert data["mesh_force_n"][0] == pytest.approx(T1 / r, rel=1e-12)
    assert data["deflections"]["u1"] == pytest.approx(T1 / (r * k), rel=1e-12)


def test_static_spur_pair_closed_form(capsys):
    data = run_json(capsys, "static", "spur-pair", "--set", "T1=250")
    (force,) = data["mesh_force_n"]
    assert force == pytest.approx(250 / 0.1, rel=1e-12)
    assert data["load_share"] == [1.0]
    assert data["deflections"]["u1"] == pytest.approx(8e-5 + 2500 / 5e8, rel=1e-12)
    code, out, err = run(capsys, "static", "spur-pair", "--set", "T1=250")
    assert code == 0 and "2500.0000" in out


# --------------------------------------------------------------------------- codegen


def test_codegen_out_and_check(capsys, tmp_path, spur_pair):
    out_dir = tmp_path / "gen"
    code, out, err = run(capsys, "codegen", "spur-pair", "--out", str(out_dir))
    assert code == 0 and err == ""
    expected = generate_source(spur_pair.casadi).files
    assert sorted(p.name for p in out_dir.iterdir()) == sorted(expected)
    for name, content in expected.items():
        assert (out_dir / name).read_bytes() == content

    code, out, err = run(capsys, "codegen", "spur-pair", "--out", str(out_dir), "--check")
    assert code == 0 and "up to date" in out

    main_c = out_dir / "main.c"
    main_c.write_bytes(main_c.read_bytes() + b"/* edited */\n")
    code, out, err = run(capsys, "codegen", "spur-pair", "--out", str(out_dir), "--check")
    assert code == 1 and "main.c" in out and "spur_pair.c" not in out
    data = json.loads(run(capsys, "codegen", "spur-pair", "--out", str(out_dir), "--check", "--json")[1])
    assert data["stale"] == ["main.c"]
    (out_dir / "spur_pair.h").unlink()
    code, out, err = run(capsys, "codegen", "spur-pair", "--out", str(out_dir), "--check", "--json")
    assert code == 1 and sorted(json.loads(out)["stale"]) == ["main.c", "spur_pair.h"]
    code, out, err = run(capsys, "codegen", "spur-pair", "--out", str(tmp_path / "missing"), "--check")
    assert code == 1


@pytest.mark.heavy
@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_codegen_build(capsys, tmp_path):
    data = run_json(capsys, "codegen", "spur-pair", "--out", str(tmp_path / "gen"), "--build")
    assert data["backend"] == "c"
    assert Path(data["library"]).exists()


# --------------------------------------------------------------------------- errors


BAD_TOPOLOGY = """
name = "bad-train"
[[gear]]
name = "a"
inertia = 0.1
base_radius = 0.05
[[gear]]
name = "b"
inertia = 0.1
base_radius = 0.05
[[mesh]]
name = "1"
gears = ["a", "c"]
stiffness = 1e8
half_backlash = 1e-5
"""

GOOD_TOPOLOGY = BAD_TOPOLOGY.replace('["a", "c"]', '["a", "b"]')


def test_error_unknown_model(capsys):
    assert_one_line_error(*run(capsys, "params", "no-such-model"), "no-such-model")


def test_error_unknown_parameter(capsys):
    assert_one_line_error(*run(capsys, "params", "spur-pair", "--set", "nosuch=1"), "nosuch")


def test_error_set_without_equals(capsys):
    assert_one_line_error(*run(capsys, "params", "spur-pair", "--set", "k_mesh"), "NAME=VALUE", "k_mesh")


def test_error_bad_choice(capsys):
    assert_one_line_error(*run(capsys, "derive", SEED, "--set", "case=III"), "case", "III")


def test_error_not_a_number(capsys):
    assert_one_line_error(*run(capsys, "params", "spur-pair", "--set", "k_mesh=stiff"), "k_mesh", "stiff")


def test_error_malformed_toml(capsys, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("k_mesh = = 3\n")
    assert_one_line_error(*run(capsys, "params", "spur-pair", "--params", str(path)), str(path), "TOML")


def test_error_negative_backlash(capsys):
    assert_one_line_error(*run(capsys, "derive", SEED, "--set", "w=-1"), "'w'", "-1")
    assert_one_line_error(*run(capsys, "static", "spur-pair", "--set", "w=-1e-5"), "'w'")


def test_error_helix_angle_90(capsys):
    assert_one_line_error(*run(capsys, "derive", SEED, "--set", "beta_deg=90"), "beta_deg", "90")


def test_error_topology_mesh_with_unknown_gear(capsys, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BAD_TOPOLOGY)
    assert_one_line_error(*run(capsys, "derive", str(path)), "unknown gear 'c'")


def test_error_topology_negative_backlash(capsys, tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(GOOD_TOPOLOGY)
    code, out, err = run(capsys, "derive", str(path), "--json")
    assert code == 0, err
    assert json.loads(out)["rigid_body_modes"] == 1
    assert_one_line_error(*run(capsys, "derive", str(path), "--set", "w_1=-1e-5"), "backlash")


def test_error_missing_params_file(capsys, tmp_path):
    missing = tmp_path / "nope.toml"
    assert_one_line_error(*run(capsys, "params", "spur-pair", "--params", str(missing)), str(missing))


def test_error_params_file_is_a_directory(capsys, tmp_path):
    assert_one_line_error(*run(capsys, "params", "spur-pair", "--params", str(tmp_path)), str(tmp_path))


def test_error_params_file_not_utf8(capsys, tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('k_mesh = 3e8  # r\xe9glage\n'.encode("latin-1"))
    assert_one_line_error(*run(capsys, "params", "spur-pair", "--params", str(path)), str(path))


def test_error_missing_topology_file(capsys, tmp_path):
    assert_one_line_error(*run(capsys, "derive", str(tmp_path / "none.toml")), "none.toml")


# --------------------------------------------------------------------------- real processes


@pytest.mark.heavy
def test_python_m_modelgen_exit_codes_and_stderr(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(BAD_TOPOLOGY)
    commands = {
        "models": ["models"],
        "choice": ["params", SEED, "--set", "case=III"],
        "topology": ["derive", str(bad)],
    }
    processes = {
        key: subprocess.Popen([sys.executable, "-m", "modelgen", *argv], cwd=REPO, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        for key, argv in commands.items()
    }
    results = {key: (*p.communicate(timeout=120), p.returncode) for key, p in processes.items()}

    out, err, code = results["models"]
    assert code == 0 and err == "" and "double-mesh-helical" in out
    for key, fragment in (("choice", "III"), ("topology", "unknown gear 'c'")):
        out, err, code = results[key]
        assert code == 2, (key, code, err)
        assert out == ""
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("modelgen: error: ") and fragment in lines[0], err
        assert "Traceback" not in err


# --- harmonic balance from the command line ---------------------------------------------------------------

@pytest.mark.heavy
def test_hb_json_on_duffing_against_the_closed_form_and_the_api(capsys):
    """H = 1: the folds are those of the one-harmonic closed form (the double roots of its amplitude cubic), and
    the branch is the Python API's for the same settings."""
    code = main(["hb", "duffing", "--set", "gamma=0.1", "--omega-min", "0.5", "--omega-max", "2.0",
                 "--harmonics", "1", "--samples", "16", "--json"])
    out = capsys.readouterr().out
    assert code == 0
    data = json.loads(out)
    assert data["harmonics"] == 1 and data["samples"] == 16 and data["status"] == "completed"
    exact = duffing_single_harmonic_folds(0.05, 0.1, 0.3, 0.5, 2.0)
    assert len(exact) == 2
    assert np.allclose(sorted(f["omega"] for f in data["folds"]), exact, rtol=1e-9)
    api = frequency_response(load_model("duffing", {"gamma": 0.1}), 0.5, 2.0, harmonics=1, samples=16)
    assert len(data["branch"]) == len(api.points)
    for point, expected in zip(data["branch"], api.points):
        assert point["omega"] == pytest.approx(expected.omega, rel=1e-12)
        assert point["amplitudes"]["x"] == pytest.approx(expected.coordinates["x"]["amplitude"], rel=1e-12)
        assert point["stable"] == expected.stable


@pytest.mark.heavy
def test_hb_down_finds_the_folds_of_the_upward_branch(capsys, seed_case_1):
    """--down traces the seed model's band from 1450 Hz towards 1370 Hz: the same two folds as upward."""
    data = run_json(capsys, "hb", SEED, "--fmin", "1370", "--fmax", "1450", "--down")
    f = [pt["f_hz"] for pt in data["branch"]]
    assert f[0] == pytest.approx(1450, rel=1e-12) and f[-1] < 1370
    model = seed_case_1
    up = frequency_response(model, model.omega_from_hz(1370), model.omega_from_hz(1450))
    assert np.allclose(sorted(e["f_hz"] for e in data["folds"]), sorted(e.f_hz for e in up.folds), rtol=1e-9)
    assert len(data["folds"]) == 2 and not data["bifurcations"]


@pytest.mark.parametrize("argv", [
    ["hb", "duffing", "--omega-min", "0.5", "--omega-max", "2", "--harmonics", "0"],
    ["hb", "duffing", "--omega-min", "0.5", "--omega-max", "2", "--harmonics", "5", "--samples", "10"],
    ["hb", "duffing", "--omega-min", "2", "--omega-max", "1"],
    ["hb", "duffing"],
])
def test_hb_bad_input_is_one_line(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err
    assert code != 0 and err.startswith("modelgen: error:") and err.count("\n") == 1


# --- shooting from the command line -----------------------------------------------------------------------

@pytest.mark.heavy
def test_shoot_json_is_the_api_result_with_the_hb_folds(capsys):
    """The shooting branch is the API's for the same settings, and its folds are those of HB at H = 15 (an
    independent discretisation) to the error of 100 RK4 steps per period."""
    code = main(["shoot", "duffing", "--set", "gamma=0.1", "--omega-min", "0.8", "--omega-max", "1.6",
                 "--steps-per-period", "100", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["steps_per_period"] == 100 and data["switched_branches"] == []
    model = load_model("duffing", {"gamma": 0.1})
    (api,) = shooting_response(model, 0.8, 1.6, steps=100)
    assert [pt["omega"] for pt in data["branch"]] == pytest.approx([pt.omega for pt in api.points], rel=1e-12)
    assert [pt["max"]["x"] for pt in data["branch"]] == pytest.approx([pt.coordinates["x"]["max"] for pt in api.points],
                                                                      rel=1e-12)
    hb = frequency_response(model, 0.8, 1.6, harmonics=15, samples=64)
    assert np.allclose(sorted(f["omega"] for f in data["folds"]), sorted(e.omega for e in hb.folds), rtol=1e-6)
    assert len(data["folds"]) == 2


# --- user models (.py) from the command line --------------------------------------------------------------

PENDULUM = str(REPO / "modelgen" / "examples" / "pendulum_lagrangian.py")


@pytest.mark.heavy
def test_the_pendulum_example_through_the_cli(capsys):
    """theta'' + 2 zeta theta' + sin(theta) = F cos(W t) (zeta = 0.05): small oscillations at sqrt(g/l) = 1, i.e.
    1/(2 pi) Hz with damping ratio zeta. With one harmonic, theta = A cos(W t - phi) and sin(A cos x) has the
    fundamental 2 J1(A) cos x, so the branch obeys (2 J1(A) - W^2 A)^2 + (2 zeta W A)^2 = F^2: its fold is that
    closed form's; and the mean's balance J0(A) sin(a0) = 0 lets a branch with a0 != 0 cross it where
    J0(A) = 0, the branch point at the first zero of J0."""
    modes = run_json(capsys, "modes", PENDULUM)
    assert modes["frequencies_hz"] == pytest.approx([1 / (2 * math.pi)], rel=1e-12)
    assert modes["damping_ratios"] == pytest.approx([0.05], rel=1e-12)
    data = run_json(capsys, "hb", PENDULUM, "--set", "F=0.2", "--omega-min", "0.5", "--omega-max", "1.5",
                    "--harmonics", "1", "--samples", "64")
    zeta, F = 0.05, 0.2

    def fold(z):
        """The balance and its derivative in A (J1' = J0 - J1 / A), both zero at a fold."""
        omega, A = z
        j0, j1 = scipy.special.j0(A), scipy.special.j1(A)
        stiffness = 2 * j1 - omega**2 * A
        return [stiffness**2 + (2 * zeta * omega * A) ** 2 - F**2,
                2 * stiffness * (2 * (j0 - j1 / A) - omega**2) + 2 * (2 * zeta * omega) ** 2 * A]

    (located,) = data["folds"]
    omega, A = scipy.optimize.fsolve(fold, [located["omega"], located["amplitude"]], xtol=1e-12)
    assert np.allclose(fold([omega, A]), 0, atol=1e-12)
    assert located["omega"] == pytest.approx(omega, rel=1e-8)
    (branch_point,) = [e for e in data["bifurcations"] if e["type"] == "branch-point"]
    # amplitudes are half the range of 128 samples of the orbit: low by at most 1 - cos(pi / 128)
    assert branch_point["amplitude"] == pytest.approx(scipy.special.jn_zeros(0, 1)[0], rel=3.1e-4)


STALLING = """
import sympy as sp
from modelgen import LagrangianSpec
from modelgen.symbolic.derive import OMEGA, TIME

x, x_dot = sp.symbols("x x_dot", real=True)
zeta, F = sp.Symbol("zeta", nonnegative=True), sp.Symbol("F", real=True)
MODEL = LagrangianSpec(
    name="forcing-ends-at-1.5", time=TIME, omega=OMEGA, coordinates=(x,), velocities=(x_dot,),
    kinetic=x_dot**2 / 2, potential=x**2 / 2, dissipation=zeta * x_dot**2,
    forces=(F * sp.sqrt(sp.Rational(3, 2) - OMEGA) * sp.cos(OMEGA * TIME),), parameters=(zeta, F),
    parameter_values={"zeta": 0.1, "F": 0.2},
)
"""


@pytest.mark.heavy
def test_a_stalled_continuation_exits_1_and_keeps_its_branch(capsys, tmp_path):
    """A user model whose forcing F sqrt(1.5 - W) has no value beyond W = 1.5: the continuation stalls there,
    exit code 1 and one line on stderr, and the branch up to 1.5 is kept on stdout and in --out, each point the
    closed-form steady state of x'' + 2 zeta x' + x = F sqrt(1.5 - W) cos(W t)."""
    model = tmp_path / "stalling.py"
    model.write_text(STALLING)
    out = tmp_path / "partial.json"
    code, stdout, err = run(capsys, "hb", str(model), "--omega-min", "0.5", "--omega-max", "2", "--harmonics", "3",
                            "--json", "--out", str(out))
    assert code == 1
    assert err.count("\n") == 1 and err.startswith("modelgen: error: continuation stalled") and "partial branch kept" in err
    data = json.loads(stdout)
    assert data["status"] == "stalled" and json.loads(out.read_text())["branch"] == data["branch"]
    omega = np.array([pt["omega"] for pt in data["branch"]])
    assert len(omega) > 50 and omega[0] == 0.5 and np.all(np.diff(omega) > 0) and 1.5 - 1e-3 < omega[-1] <= 1.5
    exact = 0.2 * np.sqrt(1.5 - omega) / np.hypot(1 - omega**2, 0.2 * omega)
    amplitude = np.array([pt["amplitudes"]["x"] for pt in data["branch"]])
    # half the range of 128 samples is low by at most 1 - cos(pi / 128); the corrector accepts residuals to 1e-7.
    # Within 1e-6 of W = 1.5 the exact amplitude changes by more than that over the corrector's tolerance in W
    # (d sqrt(1.5 - W) / dW is unbounded), so the comparison stops there.
    away = 1.5 - omega > 1e-6
    assert np.count_nonzero(~away) < 10
    amplitude, exact = amplitude[away], exact[away]
    assert np.all(amplitude <= exact + 1e-7) and np.all(amplitude >= exact * np.cos(np.pi / 128) - 1e-7)


@pytest.mark.parametrize("argv", [
    ["shoot", "duffing", "--omega-min", "0.5", "--omega-max", "2", "--steps-per-period", "10"],
    ["shoot", "duffing", "--omega-min", "0.5", "--omega-max", "2", "--segments", "3"],
    ["shoot", "duffing", "--omega-min", "2", "--omega-max", "1"],
])
def test_shoot_bad_input_is_one_line(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err
    assert code != 0 and err.startswith("modelgen: error:") and err.count("\n") == 1
