"""Parameter tables: names, validation, per-element inheritance, --set parsing and parameter files."""

from __future__ import annotations

import numpy as np
import pytest

from modelgen.process.errors import ModelgenError, ParameterError
from modelgen.analyses.linear import natural_modes, static_equilibrium
from modelgen.numeric.codegen import virtual_machine
from modelgen.params import (
    Parameter, ParameterTable, load_parameter_file, nonnegative, parse_assignments, positive,
)
from modelgen.pipeline import load_model
from modelgen.symbolic.models import get_builtin

SEED = get_builtin("double-mesh-helical").table


def one_line(excinfo, *fragments):
    message = str(excinfo.value)
    assert isinstance(excinfo.value, ModelgenError)
    assert message and "\n" not in message, message
    for fragment in fragments:
        assert fragment in message, (fragment, message)


# --------------------------------------------------------------------------- names and values


@pytest.mark.parametrize("model", ["double-mesh-helical", "helical-pair", "spur-pair", "duffing",
                                   "clearance-oscillator"])
def test_unknown_parameter_is_named(model):
    with pytest.raises(ParameterError) as excinfo:
        load_model(model, {"k_mesh_typo": 1.0})
    one_line(excinfo, "'k_mesh_typo'", model)


def test_unknown_parameter_lists_the_known_ones():
    with pytest.raises(ParameterError) as excinfo:
        get_builtin("spur-pair").table.resolve({"J3": 0.1})
    one_line(excinfo, "'J3'", "J1", "J2", "k_mesh")


@pytest.mark.parametrize("model, name, raw, fragment", [
    ("spur-pair", "k_mesh", "abc", "needs a number"),
    ("spur-pair", "k_mesh", None, "needs a number"),
    ("spur-pair", "k_mesh", "0", "> 0"),
    ("spur-pair", "k_mesh", -5e8, "> 0"),
    ("spur-pair", "J1", "0", "> 0"),
    ("spur-pair", "w", "-1e-5", ">= 0"),
    ("spur-pair", "zeta", -0.01, ">= 0"),
    ("spur-pair", "kappa", "1", "< 1"),
    ("spur-pair", "kappa", "-0.1", ">= 0"),
    ("spur-pair", "T1", "nan", "finite"),
    ("spur-pair", "T1", "inf", "finite"),
    ("helical-pair", "beta_deg", "90", "< 90"),
    ("helical-pair", "beta_deg", "-1", ">= 0"),
    ("helical-pair", "m1", "0", "> 0"),
    ("double-mesh-helical", "case", "III", "I, II"),
    ("double-mesh-helical", "k_mesh_2", "-1", "> 0"),
    ("double-mesh-helical", "kappa_1", "1.5", "< 1"),
    ("spur-pair", "stiffness", "triangle", "sine, square"),
    ("spur-pair", "mesh_damping", "coulomb", "viscous, contact"),
    ("spur-pair", "n_fourier", "2.5", "integer"),
    ("spur-pair", "n_fourier", "0", ">= 1"),
])
def test_bad_values_are_rejected_with_the_parameter_named(model, name, raw, fragment):
    with pytest.raises(ParameterError) as excinfo:
        load_model(model, {name: raw})
    one_line(excinfo, f"'{name}'", fragment)


@pytest.mark.parametrize("name, raw, expected", [
    ("k_mesh", "7.5e8", 7.5e8), ("T1", "-40", -40.0), ("w", "0", 0.0), ("kappa", "0.999", 0.999),
    ("n_fourier", "3", 3), ("n_fourier", 4.0, 4), ("stiffness", "square", "square"),
])
def test_good_values_are_converted(name, raw, expected):
    values = get_builtin("spur-pair").table.resolve({name: raw})
    assert values[name] == expected and type(values[name]) is type(expected)


def test_inherited_value_is_validated_against_the_childs_bounds():
    table = ParameterTable((
        Parameter("a", -1.0, "", "unbounded parent"),
        positive("b", None, "", "positive child", inherits="a"),
    ), model="toy")
    with pytest.raises(ParameterError) as excinfo:
        table.resolve({})
    one_line(excinfo, "'b'", "> 0")
    assert table.resolve({"b": 2.0})["b"] == 2.0
    assert table.resolve({"a": 3.0})["b"] == 3.0


def test_parameter_without_default_must_be_set():
    table = ParameterTable((nonnegative("c", None, "", "no default"),), model="toy")
    with pytest.raises(ParameterError) as excinfo:
        table.resolve({})["c"]
    one_line(excinfo, "'c'")


def test_duplicate_parameter_names_are_rejected():
    with pytest.raises(ParameterError):
        ParameterTable((Parameter("a", 1.0, "", ""), Parameter("a", 2.0, "", "")))


# --------------------------------------------------------------------------- inheritance


def test_per_element_parameters_follow_the_global_value():
    values = SEED.resolve({})
    for child, parent in (("k_mesh_1", "k_mesh"), ("k_mesh_2", "k_mesh"), ("w_1", "w"), ("kappa_2", "kappa"),
                          ("k_shaft_a", "k_shaft"), ("k_axial_2", "k_axial"), ("zeta_mesh_1", "zeta")):
        assert values[child] == values[parent]
        assert values.symbol(child) == values.symbol(parent)
        assert not values.is_set(child)
    moved = SEED.resolve({"k_mesh": 7e8, "zeta": 0.02})
    assert moved["k_mesh_1"] == moved["k_mesh_2"] == 7e8
    assert moved["zeta_mesh_1"] == moved["zeta_shaft"] == moved["zeta_axial"] == 0.02


def test_setting_one_element_changes_only_that_element():
    values = SEED.resolve({"k_mesh_1": 3e8})
    assert values["k_mesh_1"] == 3e8
    assert values["k_mesh_2"] == values["k_mesh"] == 5e8
    assert values.symbol("k_mesh_1").name == "k_mesh_1"
    assert values.symbol("k_mesh_2").name == "k_mesh"
    # an intermediate level: zeta_mesh_1 -> zeta_mesh -> zeta
    chained = SEED.resolve({"zeta": 0.02, "zeta_mesh": 0.07})
    assert chained["zeta_mesh_1"] == chained["zeta_mesh_2"] == 0.07
    assert chained["zeta_shaft"] == 0.02


def test_numeric_values_by_name():
    numeric = SEED.resolve({"k_mesh_2": 6e8}).numeric()
    assert numeric["k_mesh_1"] == 5e8 and numeric["k_mesh_2"] == 6e8
    assert "case" not in numeric and "stiffness" not in numeric


# --------------------------------------------------------------------------- inheritance in a built model


def seed_matrices(P):
    """Hand-assembled M, K (all meshes in contact) in (th_a1, th_a2, th_b1, th_b2, z1, z2)."""
    b = np.radians(P["beta_deg"])
    c, s, r1, r2 = np.cos(b), np.sin(b), P["r1"], P["r2"]
    A = np.array([
        [r1 * c, 0, r2 * c, 0, s, -s], [0, r1 * c, 0, r2 * c, -s, s],
        [r1, -r1, 0, 0, 0, 0], [0, 0, r2, -r2, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1],
    ])
    k = np.array([P["k1"], P["k2"], P["k_shaft"], P["k_shaft"], P["k_axial"], P["k_axial"]])
    M = np.diag([P["J_a1"], P["J_a2"], P["J_b1"], P["J_b2"], P["m1"], P["m2"]])
    return M, A.T @ np.diag(k) @ A, A, k


def hand_mesh_forces(P, case):
    """Static mesh forces with both meshes in contact, th_a1 = 0 fixing the rigid rotation."""
    _, K, A, k = seed_matrices(P)
    Q = np.zeros(6)
    Q[0] = P["T1"]
    Q[2 if case == "I" else 3] = P["T1"] * P["r2"] / P["r1"]
    rhs = Q + P["w"] * (k[0] * A[0] + k[1] * A[1])
    K_fixed = K.copy()
    K_fixed[0] = np.eye(6)[0]
    rhs[0] = 0.0  # replace the a1 equation (implied by the others: the loads balance) by th_a1 = 0
    u = A @ np.linalg.solve(K_fixed, rhs)
    assert np.all(u[:2] > P["w"])
    return k[:2] * (u[:2] - P["w"])


TABLE_1 = {"beta_deg": 15.0, "r1": 0.1, "r2": 0.1, "J_a1": 0.09, "J_a2": 0.09, "J_b1": 0.09, "J_b2": 0.09,
           "m1": 36.0, "m2": 36.0, "k_shaft": 1e9, "k_axial": 1e9, "w": 8e-5, "T1": 100.0}


@pytest.fixture(scope="module")
def seed_stiff_mesh_1():
    return load_model("double-mesh-helical", {"case": "II", "k_mesh_1": "1e9"})


def test_element_override_enters_the_parameter_vector(seed_stiff_mesh_1):
    names = seed_stiff_mesh_1.casadi.parameter_names
    defaults = dict(zip(names, seed_stiff_mesh_1.casadi.parameter_defaults))
    assert defaults["k_mesh_1"] == 1e9
    assert defaults["k_mesh"] == 5e8  # mesh 2 still follows the global value
    assert "k_mesh_2" not in names
    assert seed_stiff_mesh_1.parameters()["k_mesh_1"] == 1e9


def test_element_override_changes_only_that_mesh_in_statics(seed_stiff_mesh_1):
    """Case II shares equally when the meshes are equal; a stiffer mesh 1 takes more, as the hand
    statics with k1 = 1e9, k2 = 5e8 say."""
    model = seed_stiff_mesh_1
    mean, linear = virtual_machine(model.mean_casadi), virtual_machine(model.linear_casadi)
    for k_global in (5e8, 8e8):  # the global value now moves mesh 2 only
        p = model.mean_casadi.parameter_vector(0.0, {"k_mesh": k_global})
        result = static_equilibrium(mean, linear, p)
        expected = hand_mesh_forces({**TABLE_1, "k1": 1e9, "k2": k_global}, "II")
        assert np.allclose(result.mesh_force_n, expected, rtol=1e-9)
        assert result.load_share[0] > 0.5


def test_element_override_changes_only_that_mesh_in_modes(seed_stiff_mesh_1):
    model = seed_stiff_mesh_1
    p = model.linear_casadi.parameter_vector(0.0)
    modes = natural_modes(virtual_machine(model.linear_casadi), p, 1)
    M, K, _, _ = seed_matrices({**TABLE_1, "k1": 1e9, "k2": 5e8})
    import scipy.linalg

    eigenvalues = scipy.linalg.eigh(K, M, eigvals_only=True)[1:]
    assert np.allclose(np.sort(modes.frequencies_hz), np.sqrt(eigenvalues) / (2 * np.pi), rtol=1e-9)


# --------------------------------------------------------------------------- --set parsing


def test_parse_assignments():
    assert parse_assignments(["k_mesh=1e9", " T1 = -50 ", "case=II"]) == {"k_mesh": "1e9", "T1": "-50", "case": "II"}
    assert parse_assignments(["label=a=b"]) == {"label": "a=b"}
    assert parse_assignments([]) == {}


@pytest.mark.parametrize("item", ["k_mesh", "=1e9", "k_mesh=", " = ", "", "k_mesh:1e9"])
def test_parse_assignments_errors(item):
    with pytest.raises(ParameterError) as excinfo:
        parse_assignments(["T1=1", item])
    one_line(excinfo, "NAME=VALUE", f"'{item}'")


def test_assignments_go_through_validation():
    with pytest.raises(ParameterError) as excinfo:
        load_model("spur-pair", parse_assignments(["k_mesh=-3"]))
    one_line(excinfo, "'k_mesh'")


# --------------------------------------------------------------------------- parameter files


def test_parameter_file_with_a_parameters_table(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text('[parameters]\nk_mesh = { value = 7e8, unit = "N/m" }\nT1 = 50\ncase = "II"\n')
    assert load_parameter_file(path) == {"k_mesh": 7e8, "T1": 50, "case": "II"}


def test_plain_parameter_file_and_precedence(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text("# overrides\nk_mesh = 7e8\nT1 = 50.0\nstiffness = \"square\"\nn_fourier = 3\n")
    assert load_parameter_file(path) == {"k_mesh": 7e8, "T1": 50.0, "stiffness": "square", "n_fourier": 3}
    model = load_model("spur-pair", {"T1": "80"}, parameter_file=path)
    assert model.values["k_mesh"] == 7e8          # from the file
    assert model.values["T1"] == 80.0             # the command line wins over the file
    assert model.values["n_fourier"] == 3
    assert model.name == "spur-pair-square3"


@pytest.mark.parametrize("text, fragment", [
    ("k_mesh = [1, 2]\n", "'k_mesh'"),
    ("flag = true\n", "'flag'"),
    ("[parameters]\nk_mesh = { unit = \"N/m\" }\n", "'k_mesh'"),
    ("k_mesh = \n", "malformed TOML"),
])
def test_bad_parameter_files(tmp_path, text, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as excinfo:
        load_parameter_file(path)
    one_line(excinfo, fragment, "bad.toml")


def test_missing_parameter_file(tmp_path):
    with pytest.raises(ParameterError) as excinfo:
        load_parameter_file(tmp_path / "nope.toml")
    one_line(excinfo, "nope.toml")


def test_parameter_file_values_are_validated(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text("k_mesh = -1\n")
    with pytest.raises(ParameterError) as excinfo:
        load_model("spur-pair", parameter_file=path)
    one_line(excinfo, "'k_mesh'")
    path.write_text("gamma = 0.3\n")
    with pytest.raises(ParameterError) as excinfo:
        load_model("spur-pair", parameter_file=path)
    one_line(excinfo, "'gamma'")
