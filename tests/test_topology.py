"""Topology validation and TOML topology files.

Every invalid description must raise a ModelgenError subclass with a one-line
message that names the offending element; the example topology file must give
the same reduced dynamics as the built-in seed model; a user's own file must
give the closed-form behaviour of the train it describes.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

import modelgen
from modelgen.process.errors import ModelDefinitionError, ModelgenError
from modelgen.analyses.linear import natural_modes, static_equilibrium
from modelgen.numeric.codegen import virtual_machine
from modelgen.pipeline import load_model
from modelgen.symbolic.derive import topology_to_lagrangian
from modelgen.symbolic.topology import AxialBody, Gear, Mesh, Shaft, Topology, Torque
from modelgen.symbolic.topology_file import load_topology_definition

EXAMPLE = Path(modelgen.__file__).parent / "examples" / "double_mesh_helical.toml"

SYM = {name: sp.Symbol(name, real=True) for name in
       ("J1", "J2", "J3", "r1", "r2", "r3", "m1", "m2", "k", "ks", "ka", "w", "beta", "kappa", "zeta", "phase", "T")}
GOOD = {"J1": 0.09, "J2": 0.05, "J3": 0.07, "r1": 0.1, "r2": 0.07, "r3": 0.05, "m1": 36.0, "m2": 20.0, "k": 5e8,
        "ks": 1e9, "ka": 1e9, "w": 8e-5, "beta": 15.0, "kappa": 0.2, "zeta": 0.05, "phase": 0.0, "T": 100.0}


def values(**changes) -> dict[sp.Symbol, float]:
    merged = {**GOOD, **changes}
    return {SYM[name]: value for name, value in merged.items()}


def mesh(name="m", a="p", b="g", **kw) -> Mesh:
    s = SYM
    fields = dict(helix_angle_deg=s["beta"], hand="right", stiffness=s["k"], kappa=s["kappa"],
                  stiffness_model="sine", n_fourier=1, phase=s["phase"], half_backlash=s["w"],
                  damping_ratio=s["zeta"])
    fields.update(kw)
    return Mesh(name, a, b, **fields)


def topology(**changes) -> Topology:
    """A valid helical pair on a shaft: gears p, g (meshing), q (on g's shaft), two axial bodies."""
    s = SYM
    fields = dict(
        name="test-train",
        gears=(Gear("p", s["J1"], s["r1"]), Gear("g", s["J2"], s["r2"]), Gear("q", s["J3"], s["r3"])),
        shafts=(Shaft("s", "g", "q", s["ks"], s["r2"], s["zeta"]),),
        axial_bodies=(AxialBody("A", s["m1"], s["ka"], ("p",), s["zeta"]),
                      AxialBody("B", s["m2"], s["ka"], ("g", "q"), s["zeta"])),
        meshes=(mesh(),),
        torques=(Torque("p", s["T"]), Torque("q", s["T"] * s["r2"] / s["r1"])),
    )
    fields.update(changes)
    return Topology(**fields)


def assert_one_line_error(excinfo, *fragments):
    message = str(excinfo.value)
    assert isinstance(excinfo.value, ModelgenError)
    assert message and "\n" not in message, message
    for fragment in fragments:
        assert fragment in message, (fragment, message)


# --------------------------------------------------------------------------- Python API validation


def model_of(top: Topology):
    """A Model of a Python-API topology at the GOOD values (no derivation cache: a .py-style definition)."""
    from modelgen.pipeline import Model, definition_from_lagrangian

    params = tuple(SYM.values())
    definition = definition_from_lagrangian(topology_to_lagrangian(top, params, {s.name: GOOD[s.name] for s in params}))
    return Model(definition, definition.table.resolve())


def hand_test_train(hand: float = 1.0, **changes) -> tuple[np.ndarray, np.ndarray]:
    """M and K of ``topology()`` in (th_p, th_g, th_q, z_A, z_B), written from its definition
    (docs/reference/conventions.md, "Sign conventions"): mesh u = cos(b)(r1 th_p + r2 th_g)
    + h sin(b)(z_A - z_B), shaft u_s = r2 (th_g - th_q), axial springs ka on z_A and z_B."""
    g = {**GOOD, **changes}
    b = np.radians(g["beta"])
    mesh_row = np.array([np.cos(b) * g["r1"], np.cos(b) * g["r2"], 0.0, hand * np.sin(b), -hand * np.sin(b)])
    twist_row = g["r2"] * np.array([0.0, 1.0, -1.0, 0.0, 0.0])
    K = (g["k"] * np.outer(mesh_row, mesh_row) + g["ks"] * np.outer(twist_row, twist_row)
         + g["ka"] * np.diag([0.0, 0.0, 0.0, 1.0, 1.0]))
    M = np.diag([g["J1"], g["J2"], g["J3"], g["m1"], g["m2"]])
    return M, K


def elastic_frequencies_hz(M: np.ndarray, K: np.ndarray, rigid: int) -> np.ndarray:
    """Natural frequencies of the hand eigenproblem K v = w^2 M v without its ``rigid`` zero eigenvalues."""
    eigenvalues = scipy.linalg.eigh(K, M, eigvals_only=True)
    assert np.all(np.abs(eigenvalues[:rigid]) < 1e-9 * eigenvalues[-1])
    assert np.all(eigenvalues[rigid:] > 1e-9 * eigenvalues[-1])
    return np.sqrt(eigenvalues[rigid:]) / (2 * np.pi)


def test_valid_topology_passes_and_derives():
    """Three gears, a shaft and an axial body with two gears: coordinates, one rigid-body mode (th_p = 1,
    th_g = th_q = -r1/r2) and the four natural frequencies of the hand-built eigenproblem."""
    top = topology()
    top.validate(values())
    params = tuple(SYM.values())
    spec = topology_to_lagrangian(top, params, {s.name: GOOD[s.name] for s in params})
    assert [q.name for q in spec.coordinates] == ["theta_p", "theta_g", "theta_q", "z_A", "z_B"]
    model = model_of(top)
    assert model.rigid_body_mode_count == 1
    assert model.reduced.dependencies == ()
    M, K = hand_test_train()
    rigid = np.array([1.0, -GOOD["r1"] / GOOD["r2"], -GOOD["r1"] / GOOD["r2"], 0.0, 0.0])
    assert np.allclose(K @ rigid, 0, atol=1e-12 * np.abs(K).max())
    from modelgen.analyses.linear import modes

    assert modes(model).frequencies_hz == pytest.approx(elastic_frequencies_hz(M, K, 1), rel=1e-9)


def test_mesh_written_with_its_gears_swapped_and_the_hand_flipped():
    """Mesh g-p with g left-handed is the same mesh as p-g with p right-handed: u = cos(b)(r_g th_g + r_p th_p)
    - sin(b)(z_B - z_A). Same frequencies (the hand eigenproblem) and the closed-form statics of both:
    F = T_p / (r1 cos b), z_A = -F sin(b) / ka = -z_B, u_s = -T_q / (r2 ks)."""
    from modelgen.analyses.linear import modes

    written = {"as p-g, right": topology(), "as g-p, left": topology(meshes=(mesh(a="g", b="p", hand="left"),))}
    M, K = hand_test_train()
    expected_hz = elastic_frequencies_hz(M, K, 1)
    g = GOOD
    b = np.radians(g["beta"])
    force = g["T"] / (g["r1"] * np.cos(b))
    for label, top in written.items():
        model = model_of(top)
        assert modes(model).frequencies_hz == pytest.approx(expected_hz, rel=1e-9), label
        static = model.static()
        assert static.mesh_force_n == pytest.approx((force,), rel=1e-10), label
        assert static.coordinates["z_A"] == pytest.approx(-force * np.sin(b) / g["ka"], rel=1e-9), label
        assert static.coordinates["z_B"] == pytest.approx(force * np.sin(b) / g["ka"], rel=1e-9), label
        assert static.coordinates["u_s"] == pytest.approx(-g["T"] * g["r2"] / g["r1"] / (g["r2"] * g["ks"]),
                                                          rel=1e-9), label


@pytest.mark.parametrize("which, unknown", [("a", "x"), ("b", "gear7")])
def test_mesh_naming_an_unknown_gear(which, unknown):
    bad = mesh(a=unknown) if which == "a" else mesh(b=unknown)
    with pytest.raises(ModelDefinitionError) as excinfo:
        topology(meshes=(bad,)).validate(values())
    assert_one_line_error(excinfo, f"'{unknown}'", "mesh 'm'")


def test_shaft_and_torque_naming_unknown_gears():
    s = SYM
    with pytest.raises(ModelDefinitionError) as excinfo:
        topology(shafts=(Shaft("s", "g", "nope", s["ks"], s["r2"], s["zeta"]),)).validate(values())
    assert_one_line_error(excinfo, "'nope'", "shaft 's'")
    with pytest.raises(ModelDefinitionError) as excinfo:
        topology(torques=(Torque("ghost", s["T"]),)).validate(values())
    assert_one_line_error(excinfo, "'ghost'")


def test_train_that_is_not_connected():
    with pytest.raises(ModelDefinitionError) as excinfo:
        topology(shafts=()).validate(values())  # gear q is then linked to nothing
    assert_one_line_error(excinfo, "not connected", "q")


def test_gear_meshing_with_itself_and_duplicate_names():
    with pytest.raises(ModelDefinitionError) as excinfo:
        topology(meshes=(mesh(b="p"),)).validate(values())
    assert_one_line_error(excinfo, "itself")
    s = SYM
    with pytest.raises(ModelDefinitionError) as excinfo:
        topology(gears=(Gear("p", s["J1"], s["r1"]), Gear("p", s["J2"], s["r2"]))).validate(values())
    assert_one_line_error(excinfo, "duplicate")


def test_gear_on_two_axial_bodies():
    s = SYM
    bodies = (AxialBody("A", s["m1"], s["ka"], ("p", "g"), s["zeta"]),
              AxialBody("B", s["m2"], s["ka"], ("g", "q"), s["zeta"]))
    with pytest.raises(ModelDefinitionError) as excinfo:
        topology(axial_bodies=bodies).validate(values())
    assert_one_line_error(excinfo, "'g'", "'A'", "'B'")


@pytest.mark.parametrize("name, bad, fragment", [
    ("J1", 0.0, "inertia of gear 'p'"),
    ("J3", -0.1, "inertia of gear 'q'"),
    ("r2", 0.0, "base radius of gear 'g'"),
    ("m2", 0.0, "mass of axial body 'B'"),
    ("m1", -3.0, "mass of axial body 'A'"),
    ("k", 0.0, "stiffness of mesh 'm'"),
    ("k", -5e8, "stiffness of mesh 'm'"),
    ("ks", -1.0, "stiffness of shaft 's'"),
    ("ka", 0.0, "axial stiffness of body"),
    ("w", -1e-6, "half backlash of mesh 'm'"),
    ("zeta", -0.01, "damping ratio"),
    ("beta", 90.0, "helix angle of mesh 'm'"),
    ("beta", 120.0, "helix angle of mesh 'm'"),
    ("beta", -1.0, "helix angle of mesh 'm'"),
    ("kappa", 1.0, "kappa of mesh 'm'"),
])
def test_physical_ranges(name, bad, fragment):
    with pytest.raises(ModelDefinitionError) as excinfo:
        topology().validate(values(**{name: bad}))
    assert_one_line_error(excinfo, fragment)


@pytest.mark.parametrize("name, edge", [("w", 0.0), ("beta", 0.0), ("beta", 89.9), ("zeta", 0.0), ("kappa", 0.0)])
def test_range_edges_that_are_allowed(name, edge):
    """Edge values pass validation and the model derived there has the hand eigenproblem's frequencies."""
    topology().validate(values(**{name: edge}))
    from modelgen.analyses.linear import modes

    model = model_of(topology()).with_values({name: edge})
    M, K = hand_test_train(**{name: edge})
    assert modes(model).frequencies_hz == pytest.approx(elastic_frequencies_hz(M, K, 1), rel=1e-8)


def test_undeclared_symbol_in_a_field():
    stray = sp.Symbol("mystery")
    bad = topology(gears=(Gear("p", stray, SYM["r1"]),) + topology().gears[1:])
    with pytest.raises(ModelDefinitionError) as excinfo:
        bad.validate(values())
    assert_one_line_error(excinfo, "mystery")


@pytest.mark.parametrize("field, value, fragment", [
    ("hand", "up", "hand"), ("stiffness_model", "triangle", "stiffness model"),
    ("damping", "coulomb", "damping"), ("n_fourier", 0, "n_fourier"),
])
def test_bad_mesh_options(field, value, fragment):
    with pytest.raises(ModelDefinitionError) as excinfo:
        topology(meshes=(dataclasses.replace(mesh(), **{field: value}),)).validate(values())
    assert_one_line_error(excinfo, fragment)


# --------------------------------------------------------------------------- TOML files


SPUR_TOML = """
name = "my-spur"

[parameters]
k = {{ value = {k}, unit = "N/m" }}

[[gear]]
name = "p"
inertia = {J1}
base_radius = {r1}

[[gear]]
name = "g"
inertia = {J2}
base_radius = {r2}

[[mesh]]
name = "1"
gears = ["p", "g"]
stiffness = "k"
half_backlash = {w}
damping_ratio = {zeta}

[[torque]]
gear = "p"
value = {T}
role = "input"

[[torque]]
gear = "g"
value = {T2}
role = "load"
"""
SPUR = dict(k=4e8, J1=0.05, J2=0.12, r1=0.06, r2=0.11, w=5e-5, zeta=0.04, T=60.0)


def spur_file(tmp_path: Path, text: str | None = None, **changes) -> Path:
    numbers = {**SPUR, **changes}
    numbers["T2"] = numbers["T"] * numbers["r2"] / numbers["r1"]
    path = tmp_path / "spur.toml"
    path.write_text(text if text is not None else SPUR_TOML.format(**numbers))
    return path


def test_user_spur_pair_file(tmp_path):
    """A spur pair from a file: one DOF, f = sqrt(k/m_e)/(2 pi), damping ratio zeta, static k (u - w) = T/r1."""
    model = load_model(str(spur_file(tmp_path)))
    assert model.reduced.state_names == ("u_1",)
    assert {"J_p", "J_g", "r_p", "r_g", "k", "w_1", "zeta_mesh_1", "T_p", "T_g"} <= set(model.casadi.parameter_names)
    mean, linear = virtual_machine(model.mean_casadi), virtual_machine(model.linear_casadi)
    p = model.mean_casadi.parameter_vector(0.0)
    m_e = SPUR["J1"] * SPUR["J2"] / (SPUR["J1"] * SPUR["r2"] ** 2 + SPUR["J2"] * SPUR["r1"] ** 2)
    modes = natural_modes(linear, p, 1)
    assert modes.frequencies_hz == pytest.approx([np.sqrt(SPUR["k"] / m_e) / (2 * np.pi)], rel=1e-12)
    assert modes.damping_ratios == pytest.approx([SPUR["zeta"]], rel=1e-10)
    static = static_equilibrium(mean, linear, p)
    assert static.mesh_force_n == pytest.approx((SPUR["T"] / SPUR["r1"],), rel=1e-10)
    assert static.coordinates["u_1"] == pytest.approx(SPUR["w"] + SPUR["T"] / (SPUR["r1"] * SPUR["k"]), rel=1e-10)


def test_user_file_parameters_can_be_overridden(tmp_path):
    path = spur_file(tmp_path)
    model = load_model(str(path), {"k": "9e8", "J_p": "0.08"})
    m_e = 0.08 * SPUR["J2"] / (0.08 * SPUR["r2"] ** 2 + SPUR["J2"] * SPUR["r1"] ** 2)
    modes = natural_modes(virtual_machine(model.linear_casadi), model.linear_casadi.parameter_vector(0.0), 1)
    assert modes.frequencies_hz == pytest.approx([np.sqrt(9e8 / m_e) / (2 * np.pi)], rel=1e-12)


GEAR_SHAFT_TOML = """
[[gear]]
name = "p"
inertia = 0.04
base_radius = 0.05

[[gear]]
name = "g"
inertia = 0.2
base_radius = 0.12

[[gear]]
name = "q"
inertia = 0.03
base_radius = 0.03

[[mesh]]
name = "1"
gears = ["p", "g"]
stiffness = 4e8
half_backlash = 5e-5

[[shaft]]
name = "s"
gears = ["g", "q"]
stiffness = 6e8

[[torque]]
gear = "p"
value = 30.0

[[torque]]
gear = "q"
value = 72.0
"""


def test_file_shaft_twist_radius_defaults_to_its_first_gear(tmp_path):
    """Shaft g-q without a radius: u_s = r_g (th_g - th_q), torsional stiffness k_s r_g^2.
    Hand model in (th_p, th_g, th_q): K = k a a^T + k_s b b^T, a = (r_p, r_g, 0), b = r_g (0, 1, -1)."""
    path = tmp_path / "three.toml"
    path.write_text(GEAR_SHAFT_TOML)
    model = load_model(str(path))
    a = np.array([0.05, 0.12, 0.0])
    b = 0.12 * np.array([0.0, 1.0, -1.0])
    K = 4e8 * np.outer(a, a) + 6e8 * np.outer(b, b)
    M = np.diag([0.04, 0.2, 0.03])
    eigenvalues = scipy.linalg.eigh(K, M, eigvals_only=True)
    assert abs(eigenvalues[0]) < 1e-9 * eigenvalues[-1]
    mean, linear = virtual_machine(model.mean_casadi), virtual_machine(model.linear_casadi)
    p = model.mean_casadi.parameter_vector(0.0)
    modes = natural_modes(linear, p, 1)
    assert np.sort(modes.frequencies_hz) == pytest.approx(np.sqrt(eigenvalues[1:]) / (2 * np.pi), rel=1e-9)
    static = static_equilibrium(mean, linear, p)
    # statics of gear q: T_q - dV/dth_q = T_q + k_s r_g u_s = 0, so u_s = -T_q / (r_g k_s);
    # of gear p: the mesh force is T_p / r_p
    assert static.mesh_force_n == pytest.approx((30.0 / 0.05,), rel=1e-10)
    assert static.coordinates["u_s"] == pytest.approx(-72.0 / (0.12 * 6e8), rel=1e-10)


HELICAL_TOML = """
[[gear]]
name = "p"
inertia = 0.05
base_radius = 0.06

[[gear]]
name = "g"
inertia = 0.12
base_radius = 0.11

[[axial_body]]
name = "A"
gears = ["p"]
mass = 15.0
stiffness = 8e8

[[axial_body]]
name = "B"
gears = ["g"]
mass = 30.0
stiffness = 1.2e9

[[mesh]]
name = "1"
gears = ["p", "g"]
helix_angle_deg = 20.0
hand = "{hand}"
stiffness = 4e8
half_backlash = 5e-5

[[torque]]
gear = "p"
value = 60.0

[[torque]]
gear = "g"
value = 110.0
"""


@pytest.mark.parametrize("hand, h", [("right", 1.0), ("left", -1.0)])
def test_file_hand_gives_the_mirror_image_axial_coupling(tmp_path, hand, h):
    """Helical pair on two axial bodies, gear p right- or left-handed. Hand model in (th_p, th_g, z_A, z_B):
    u = cos(b)(r_p th_p + r_g th_g) + h sin(b)(z_A - z_B), K = k a a^T + diag(0, 0, k_A, k_B); statics
    F = T_p / (r_p cos b), z_A = -h F sin(b) / k_A, z_B = +h F sin(b) / k_B: the left hand mirrors the axial
    displacements, the frequencies are the same."""
    path = tmp_path / f"{hand}.toml"
    path.write_text(HELICAL_TOML.format(hand=hand))
    model = load_model(str(path))
    b = np.radians(20.0)
    a = np.array([np.cos(b) * 0.06, np.cos(b) * 0.11, h * np.sin(b), -h * np.sin(b)])
    K = 4e8 * np.outer(a, a) + np.diag([0.0, 0.0, 8e8, 1.2e9])
    M = np.diag([0.05, 0.12, 15.0, 30.0])
    from modelgen.analyses.linear import modes

    assert modes(model).frequencies_hz == pytest.approx(elastic_frequencies_hz(M, K, 1), rel=1e-9)
    static = model.static()
    force = 60.0 / (0.06 * np.cos(b))
    assert static.mesh_force_n == pytest.approx((force,), rel=1e-10)
    assert static.coordinates["z_A"] == pytest.approx(-h * force * np.sin(b) / 8e8, rel=1e-9)
    assert static.coordinates["z_B"] == pytest.approx(h * force * np.sin(b) / 1.2e9, rel=1e-9)


TWO_LOOP_GEARS = {"a1": (0.02, 0.05), "a2": (0.03, 0.05), "a3": (0.025, 0.05),
                  "b1": (0.10, 0.08), "b2": (0.12, 0.08), "b3": (0.09, 0.08)}  # inertia, base radius
TWO_LOOP_SHAFTS = {"a12": ("a1", "a2", 9e8), "a23": ("a2", "a3", 7e8), "b12": ("b1", "b2", 6e8),
                   "b23": ("b2", "b3", 8e8)}
TWO_LOOP_MESHES = {"1": 4e8, "2": 5e8, "3": 3e8}  # mesh i: a_i with b_i


def two_loop_file(tmp_path: Path) -> Path:
    """Shafts a (a1-a2-a3) and b (b1-b2-b3) joined by three spur meshes a_i-b_i: three parallel load paths,
    two independent loops."""
    text = 'name = "two-loops"\n'
    for name, (inertia, radius) in TWO_LOOP_GEARS.items():
        text += f'[[gear]]\nname = "{name}"\ninertia = {inertia}\nbase_radius = {radius}\n'
    for name, (a, b, k) in TWO_LOOP_SHAFTS.items():
        text += f'[[shaft]]\nname = "{name}"\ngears = ["{a}", "{b}"]\nstiffness = {k}\n'
    for name, k in TWO_LOOP_MESHES.items():
        text += f'[[mesh]]\nname = "{name}"\ngears = ["a{name}", "b{name}"]\nstiffness = {k}\nhalf_backlash = 5e-5\n'
    text += '[[torque]]\ngear = "a1"\nvalue = 50.0\n[[torque]]\ngear = "b3"\nvalue = 80.0\n'
    path = tmp_path / "loops.toml"
    path.write_text(text)
    return path


def two_loop_relative_matrix() -> tuple[list[str], np.ndarray]:
    """Rows u_1, u_2, u_3 (r_a th_a + r_b th_b), u_a12, ... (twist r_first (th_first - th_second)) by hand."""
    names = list(TWO_LOOP_GEARS)
    rows, labels = [], []
    for mesh_name in TWO_LOOP_MESHES:
        row = np.zeros(6)
        for gear in (f"a{mesh_name}", f"b{mesh_name}"):
            row[names.index(gear)] = TWO_LOOP_GEARS[gear][1]
        rows.append(row)
        labels.append(f"u_{mesh_name}")
    for shaft, (a, b, _) in TWO_LOOP_SHAFTS.items():
        row = np.zeros(6)
        row[names.index(a)], row[names.index(b)] = TWO_LOOP_GEARS[a][1], -TWO_LOOP_GEARS[a][1]
        rows.append(row)
        labels.append(f"u_{shaft}")
    return labels, np.array(rows)


def test_two_independent_loops_rank_dependencies_and_frequencies(tmp_path):
    """Seven relative coordinates on six rotations of a connected train: one rigid rotation, rank 6 - 1 = 5,
    7 - 5 = 2 dependencies (one per loop). Meshes are preferred, then shafts in order, so u_b12 and u_b23 are
    dependent: u_1 - u_2 = u_a12 + u_b12 and u_2 - u_3 = u_a23 + u_b23 (equal radii on each shaft).
    Frequencies: the hand eigenproblem K = sum k a a^T, M = diag(J)."""
    model = load_model(str(two_loop_file(tmp_path)))
    reduced = model.reduced
    labels, A = two_loop_relative_matrix()
    assert np.linalg.matrix_rank(A) == 5  # the hand count, confirmed
    assert reduced.coordinate_rank == 5
    assert len(reduced.rigid_body_modes) == 1
    assert reduced.state_names == ("u_1", "u_2", "u_3", "u_a12", "u_a23")
    assert [d.coordinate for d in reduced.dependencies] == ["u_b12", "u_b23"]
    values = dict(model.spec.parameter_values)
    rng = np.random.default_rng(21)
    for _ in range(3):
        s = dict(zip(labels, A @ rng.normal(size=6) * 1e-4))
        assert s["u_b12"] == pytest.approx(s["u_1"] - s["u_2"] - s["u_a12"], rel=1e-12)
        assert s["u_b23"] == pytest.approx(s["u_2"] - s["u_3"] - s["u_a23"], rel=1e-12)
        for dependency in reduced.dependencies:
            expr = dependency.expression
            got = float(expr.subs({sym: values.get(sym.name, s.get(sym.name)) for sym in expr.free_symbols}))
            assert got == pytest.approx(s[dependency.coordinate], rel=1e-9, abs=1e-15), dependency.coordinate
    stiffness = [*TWO_LOOP_MESHES.values(), *(k for _, _, k in TWO_LOOP_SHAFTS.values())]
    K = sum(k * np.outer(row, row) for k, row in zip(stiffness, A))
    M = np.diag([inertia for inertia, _ in TWO_LOOP_GEARS.values()])
    from modelgen.analyses.linear import modes

    assert modes(model).frequencies_hz == pytest.approx(elastic_frequencies_hz(M, K, 1), rel=1e-9)


def _raises_on_build(path: Path):
    with pytest.raises(ModelgenError) as excinfo:
        load_model(str(path)).spec
    return excinfo


def test_malformed_toml(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('name = "x"\n[[gear]\nname = "p"\n')
    with pytest.raises(ModelDefinitionError) as excinfo:
        load_topology_definition(path)
    assert_one_line_error(excinfo, "malformed TOML", "broken.toml")


def test_missing_topology_file(tmp_path):
    with pytest.raises(ModelgenError) as excinfo:
        load_model(str(tmp_path / "absent.toml"))
    assert_one_line_error(excinfo, "absent.toml")


def test_unknown_field(tmp_path):
    text = SPUR_TOML.format(**SPUR, T2=1.0).replace("base_radius = 0.06", "base_radius = 0.06\nradius = 0.06")
    with pytest.raises(ModelDefinitionError) as excinfo:
        load_model(str(spur_file(tmp_path, text)))
    assert_one_line_error(excinfo, "unknown field", "radius", "gear 'p'")


def test_unknown_section(tmp_path):
    text = SPUR_TOML.format(**SPUR, T2=1.0) + '\n[[clutch]]\nname = "b"\n'
    with pytest.raises(ModelDefinitionError) as excinfo:
        load_model(str(spur_file(tmp_path, text)))
    assert_one_line_error(excinfo, "unknown section", "clutch")


def test_missing_required_field(tmp_path):
    text = SPUR_TOML.format(**SPUR, T2=1.0).replace("half_backlash = 5e-05\n", "")
    assert "half_backlash" not in text
    with pytest.raises(ModelDefinitionError) as excinfo:
        load_model(str(spur_file(tmp_path, text)))
    assert_one_line_error(excinfo, "missing", "half_backlash")


def test_reference_to_an_undeclared_parameter(tmp_path):
    text = SPUR_TOML.format(**SPUR, T2=1.0).replace('stiffness = "k"', 'stiffness = "k_typo"')
    with pytest.raises(ModelDefinitionError) as excinfo:
        load_model(str(spur_file(tmp_path, text)))
    assert_one_line_error(excinfo, "k_typo")


def test_non_numeric_field(tmp_path):
    text = SPUR_TOML.format(**SPUR, T2=1.0).replace("inertia = 0.05", "inertia = true")
    with pytest.raises(ModelDefinitionError) as excinfo:
        load_model(str(spur_file(tmp_path, text)))
    assert_one_line_error(excinfo, "inertia", "number")


MINIMAL_BODY = """
[[gear]]
name = "p"
inertia = 0.05
base_radius = 0.06

[[gear]]
name = "g"
inertia = 0.12
base_radius = 0.11

[[mesh]]
name = "1"
gears = ["p", "g"]
stiffness = 4e8
half_backlash = 5e-5
"""


@pytest.mark.parametrize("text, fragment", [
    ('[damping]\nzeta = "abc"\n' + MINIMAL_BODY, "zeta"),
    ("damping = 0.05\n" + MINIMAL_BODY, "damping"),
    ("parameters = 5\n" + MINIMAL_BODY, "parameters"),
    ('name = "x"\ngear = [1, 2]\n', "gear"),
    ('torque = ["p"]\n' + MINIMAL_BODY, "torque"),
], ids=["zeta-not-a-number", "damping-not-a-table", "parameters-not-a-table", "gear-not-tables",
        "torque-not-tables"])
def test_misshapen_sections_give_one_line_errors(tmp_path, text, fragment):
    """Wrongly typed sections must be reported, not crash with a Python exception."""
    path = tmp_path / "shape.toml"
    path.write_text(text)
    with pytest.raises(ModelgenError) as excinfo:
        load_model(str(path)).spec
    assert_one_line_error(excinfo, fragment)


def test_minimal_body_is_valid(tmp_path):
    """A file of two gears and a mesh, everything else by default: the spur pair's one DOF, its closed-form
    frequency sqrt(k / m_e) / (2 pi), 1/m_e = r_p^2/J_p + r_g^2/J_g, and the default damping ratio 0.05."""
    path = tmp_path / "ok.toml"
    path.write_text(MINIMAL_BODY)
    model = load_model(str(path))
    assert [q.name for q in model.spec.coordinates] == ["theta_p", "theta_g"]
    assert model.reduced.state_names == ("u_1",)
    m_e = 1 / (0.06**2 / 0.05 + 0.11**2 / 0.12)
    modes = natural_modes(virtual_machine(model.linear_casadi), model.linear_casadi.parameter_vector(0.0), 1)
    assert modes.frequencies_hz == pytest.approx([np.sqrt(4e8 / m_e) / (2 * np.pi)], rel=1e-12)
    assert modes.damping_ratios == pytest.approx([0.05], rel=1e-10)


@pytest.mark.parametrize("value", ['"three"', "2.5", "true"])
def test_file_n_fourier_must_be_an_integer(tmp_path, value):
    """The built-in models reject n_fourier = 2.5 ('needs an integer'); a file must not truncate it silently."""
    text = SPUR_TOML.format(**SPUR, T2=1.0).replace(
        'stiffness = "k"', f'stiffness = "k"\nstiffness_model = "square"\nn_fourier = {value}')
    assert_one_line_error(_raises_on_build(spur_file(tmp_path, text)), "n_fourier")


def test_file_mesh_naming_an_unknown_gear(tmp_path):
    text = SPUR_TOML.format(**SPUR, T2=1.0).replace('gears = ["p", "g"]', 'gears = ["p", "x"]')
    assert_one_line_error(_raises_on_build(spur_file(tmp_path, text)), "'x'")


def test_file_train_not_connected(tmp_path):
    text = SPUR_TOML.format(**SPUR, T2=1.0) + '\n[[gear]]\nname = "idle"\ninertia = 0.1\nbase_radius = 0.1\n'
    assert_one_line_error(_raises_on_build(spur_file(tmp_path, text)), "not connected", "idle")


@pytest.mark.parametrize("changes, fragment", [
    ({"J1": -0.05}, "inertia of gear 'p'"),
    ({"J2": 0.0}, "inertia of gear 'g'"),
    ({"k": 0.0}, "stiffness of mesh '1'"),
    ({"w": -1e-5}, "half backlash of mesh '1'"),
])
def test_file_physical_ranges(tmp_path, changes, fragment):
    assert_one_line_error(_raises_on_build(spur_file(tmp_path, **changes)), fragment)


@pytest.mark.parametrize("angle", [90.0, 95.0, -3.0])
def test_file_helix_angle_out_of_range(tmp_path, angle):
    text = SPUR_TOML.format(**SPUR, T2=1.0).replace('stiffness = "k"', f'stiffness = "k"\nhelix_angle_deg = {angle}')
    assert_one_line_error(_raises_on_build(spur_file(tmp_path, text)), "helix angle")


def test_file_set_override_out_of_range(tmp_path):
    with pytest.raises(ModelgenError) as excinfo:
        load_model(str(spur_file(tmp_path)), {"J_p": "-1"}).spec
    assert_one_line_error(excinfo, "J_p")


# --------------------------------------------------------------------------- the example file


BUILTIN_TO_FILE = {"m1": "m_1", "m2": "m_2", "T1": "T_a1"}


@pytest.fixture(scope="module")
def example_model():
    return load_model(str(EXAMPLE))


def test_example_file_gives_the_builtin_reduced_dynamics(seed_case_1, example_model):
    """Scaled rhs and outputs of the example file and of the built-in case I agree at random
    states and random parameter values (parameter vectors mapped by name)."""
    file_model = example_model
    builtin, from_file = seed_case_1.casadi, file_model.casadi
    assert file_model.reduced.state_names == seed_case_1.reduced.state_names
    assert [d.coordinate for d in file_model.reduced.dependencies] == ["u4"]
    vm_builtin, vm_file = virtual_machine(builtin), virtual_machine(from_file)
    rng = np.random.default_rng(12)
    n = builtin.n_dof
    out_builtin = [o.name for o in builtin.outputs]
    out_file = [o.name for o in from_file.outputs]
    assert set(out_builtin) == set(out_file)
    order = [out_file.index(name) for name in out_builtin]
    for _ in range(10):
        P = {
            "Omega": rng.uniform(0.2, 3.0), "beta_deg": rng.uniform(5, 35), "r1": rng.uniform(0.05, 0.15),
            "r2": rng.uniform(0.05, 0.15), "J_a1": rng.uniform(0.05, 0.15), "J_a2": rng.uniform(0.05, 0.15),
            "J_b1": rng.uniform(0.05, 0.15), "J_b2": rng.uniform(0.05, 0.15), "m1": rng.uniform(20, 50),
            "m2": rng.uniform(20, 50), "k_mesh": rng.uniform(3e8, 7e8), "k_shaft": rng.uniform(5e8, 2e9),
            "k_axial": rng.uniform(5e8, 2e9), "w": rng.uniform(5e-5, 1e-4), "T1": rng.uniform(-200, 200),
            "kappa": rng.uniform(0, 0.5), "zeta": rng.uniform(0.01, 0.1), "phase_1": rng.uniform(0, 6),
            "phase_2": rng.uniform(0, 6),
        }
        mapped = {BUILTIN_TO_FILE.get(k, k): v for k, v in P.items()}
        mapped["T_b1"] = P["T1"] * P["r2"] / P["r1"]  # the built-in load torque T1 r2 / r1 on b1
        p_builtin = np.array([P[name] for name in builtin.parameter_names])
        p_file = np.array([mapped[name] for name in from_file.parameter_names])
        x = rng.normal(size=2 * n) * 2
        tau = rng.uniform(0, 20)
        a = vm_builtin.evaluate("rhs", tau, x, p_builtin).ravel()
        b = vm_file.evaluate("rhs", tau, x, p_file).ravel()
        assert np.allclose(a, b, rtol=1e-10, atol=1e-10 * np.abs(a).max())
        oa = vm_builtin.evaluate("outputs", tau, x, p_builtin).ravel()
        ob = vm_file.evaluate("outputs", tau, x, p_file).ravel()[order]
        assert np.allclose(oa, ob, rtol=1e-10, atol=1e-10 * np.abs(oa).max())
        assert vm_builtin.scales(p_builtin) == pytest.approx(vm_file.scales(p_file), rel=1e-13)


# Table 1 ("Parameters of double-mesh helical gear train") of the double-mesh helical gear paper
# (/work/shared/paper/), in SI: beta = 15 deg; k_a = 5e8 N/m (mesh), k_u = k_z = 1e9 N/m (shaft, axial);
# J_a1 = J_a2 = J_b1 = J_b2 = 0.09 kg m^2; r1 = r2 = 100 mm; m1 = m2 = 36 kg. The half backlash, torques and
# stiffness variation are the conditions of its Fig. 5: w1 = w2 = 0.08 mm, T1 = T2 = 100 N m, kappa = 0.2.
PAPER_TABLE_1 = {"beta_deg": 15.0, "k_mesh": 5e8, "k_shaft": 1e9, "k_axial": 1e9, "J_a1": 0.09, "J_a2": 0.09,
                 "J_b1": 0.09, "J_b2": 0.09, "r1": 100e-3, "r2": 100e-3, "m_1": 36.0, "m_2": 36.0}
PAPER_FIG_5 = {"w": 0.08e-3, "T_a1": 100.0, "T_b1": 100.0, "kappa": 0.2}


def test_example_file_defaults_are_table_1(seed_case_1, example_model):
    """The example file's and the built-in model's defaults are the paper's Table 1 (and Fig. 5 conditions)."""
    from_file = dict(zip(example_model.casadi.parameter_names, example_model.casadi.parameter_defaults))
    builtin = dict(zip(seed_case_1.casadi.parameter_names, seed_case_1.casadi.parameter_defaults))
    file_to_builtin = {v: k for k, v in BUILTIN_TO_FILE.items()}
    for name, value in {**PAPER_TABLE_1, **PAPER_FIG_5}.items():
        assert from_file[name] == pytest.approx(value, rel=1e-15), name
        if name != "T_b1":  # the built-in load torque is T1 r2 / r1, not a parameter
            assert builtin[file_to_builtin.get(name, name)] == pytest.approx(value, rel=1e-15), name
    teeth = [int(line.split("=")[1]) for line in EXAMPLE.read_text().splitlines() if line.startswith("teeth")]
    assert teeth == [55, 55, 55, 55]  # Table 1: Z_a1 = Z_a2 = Z_b1 = Z_b2 = 55


# --------------------------------------------------------------------------- planetary sets and lateral motion

PLANET_TOML = """
name = "one-planet"
mesh_phasing = false

[[gear]]
name = "sun"
inertia = 5.8e-4
base_radius = 0.0387
mass = 0.4

[[gear]]
name = "ring"
kind = "internal"
inertia = 0.0567
base_radius = {r_ring}
mass = 2.35

[[carrier]]
name = "carrier"
inertia = 0.049
radius = 0.0884
mass = 5.43

[[planet]]
name = "p1"
carrier = "carrier"
angle_deg = 0
inertia = 1.5e-3
base_radius = 0.05
mass = 0.66

[[planet]]
name = "p2"
carrier = "carrier"
angle_deg = {angle_2}
inertia = 1.5e-3
base_radius = 0.05
mass = 0.66

[[bearing]]
body = "sun"
stiffness = {k_sun}

[[bearing]]
body = "p1"
to = "carrier"
stiffness = 1e8

[[bearing]]
body = "p2"
to = "{p2_on}"
stiffness = 1e8

[[support]]
body = "ring"
stiffness = 1.9e7

[[mesh]]
name = "sp1"
gears = ["sun", "p1"]
stiffness = 5e8
half_backlash = 5e-5
pressure_angle_deg = {alpha}

[[mesh]]
name = "sp2"
gears = ["sun", "p2"]
stiffness = 5e8
half_backlash = 5e-5
pressure_angle_deg = 24.6

[[mesh]]
name = "rp1"
gears = ["ring", "p1"]
stiffness = 5e8
half_backlash = 5e-5
pressure_angle_deg = 24.6

[[mesh]]
name = "rp2"
gears = ["ring", "p2"]
stiffness = 5e8
half_backlash = 5e-5
pressure_angle_deg = 24.6
"""
PLANET = dict(r_ring=0.1375, angle_2=180, k_sun=1e8, p2_on="carrier", alpha=24.6)


def planet_file(tmp_path: Path, text: str | None = None, **changes) -> Path:
    path = tmp_path / "planets.toml"
    path.write_text(text if text is not None else PLANET_TOML.format(**{**PLANET, **changes}))
    return path


def test_planetary_file_reads_and_reduces(tmp_path):
    model = load_model(str(planet_file(tmp_path)))
    names = [q.name for q in model.spec.coordinates]
    assert names[:5] == ["theta_sun", "theta_ring", "theta_carrier", "theta_p1", "theta_p2"]
    assert {"x_sun", "y_sun", "zeta_p1", "eta_p1", "zeta_p2", "eta_p2"} <= set(names)
    assert "x_carrier" not in names  # no bearing: the carrier's centre is fixed
    assert len(model.reduced.rigid_body_modes) == 1
    assert {"k_bearing_sun", "k_support_ring", "angle_p2_deg", "alpha_deg_sp1"} <= set(model.casadi.parameter_names)


def test_planet_position_is_a_parameter(tmp_path):
    base = load_model(str(planet_file(tmp_path)))
    moved = load_model(str(planet_file(tmp_path)), {"angle_p2_deg": 150})
    u = {c.name: c.expr for c in moved.spec.relative_coordinates}
    assert u["u_sp2"].xreplace(dict(moved.spec.definitions)).has(sp.Symbol("angle_p2_deg", real=True))
    assert base.values["angle_p2_deg"] == 180 and moved.values["angle_p2_deg"] == 150


@pytest.mark.parametrize("change, fragment", [
    ({"angle_2": 360}, "same position angle"),
    ({"angle_2": 0}, "same position angle"),
    ({"r_ring": 0.04}, "does not fit inside ring"),
    ({"alpha": 0}, "pressure angle of mesh 'sp1' must be in (0, 45) degrees"),
    ({"alpha": 45}, "(0, 45) degrees"),
    ({"alpha": 52.0}, "(0, 45) degrees"),
    ({"k_sun": -1e8}, "stiffness of bearing 'sun' must be non-negative"),
    ({"p2_on": "nowhere"}, "bearing 'p2' is mounted on unknown body 'nowhere'"),
    ({"p2_on": "sun"}, "planet 'p2' must be mounted on its carrier 'carrier'"),
])
def test_bad_planetary_files(tmp_path, change, fragment):
    with pytest.raises(ModelgenError) as excinfo:
        load_model(str(planet_file(tmp_path, **change))).spec
    assert_one_line_error(excinfo, fragment)


@pytest.mark.parametrize("edit, fragment", [
    (lambda t: t.replace('carrier = "carrier"\nangle_deg = 0', 'angle_deg = 0'), "planet 'p1': missing carrier"),
    (lambda t: t.replace('name = "p1"\ncarrier = "carrier"', 'name = "p1"\ncarrier = "sun"'),
     "planet 'p1': 'sun' is not a carrier"),
    (lambda t: t.replace('name = "p1"\ncarrier = "carrier"', 'name = "p1"\ncarrier = "hub"'),
     "planet 'p1' names unknown carrier 'hub'"),
    (lambda t: t.replace('body = "sun"\nstiffness', 'body = "moon"\nstiffness'), "names unknown body 'moon'"),
    (lambda t: t.replace('name = "sun"\ninertia', 'name = "sun"\nkind = "internal"\ninertia').replace(
        'gears = ["sun", "p1"]', 'gears = ["ring", "sun"]'), "pairs two internal gears"),
    (lambda t: t.replace('name = "sun"\ninertia', 'name = "sun"\nkind = "ring"\ninertia'),
     "kind must be 'external' or 'internal'"),
    (lambda t: t.replace('name = "sun"\ninertia', 'name = "sun"\nfixed = "yes"\ninertia'), "must be true or false"),
    (lambda t: t.replace('gears = ["sun", "p1"]', 'gears = ["sun", "carrier"]'), "is a carrier and has no teeth"),
    (lambda t: t.replace('[[mesh]]\nname = "sp1"', '[[mesh]]\nharmonic = 0\nname = "sp1"'),
     "harmonic must be a positive integer"),
    (lambda t: t.replace("mesh_phasing = false", "mesh_phasing = 1"), "mesh_phasing must be true or false"),
])
def test_bad_planetary_file_structure(tmp_path, edit, fragment):
    with pytest.raises(ModelgenError) as excinfo:
        load_model(str(planet_file(tmp_path, edit(PLANET_TOML.format(**PLANET))))).spec
    assert_one_line_error(excinfo, fragment)


def test_topology_whose_only_motion_is_rigid(tmp_path):
    """Two held gears cannot deflect their mesh; a shaft between held gears cannot twist."""
    text = SPUR_TOML.format(**SPUR, T2=1.0).replace('[[torque]]\ngear = "p"\nvalue = 60.0\nrole = "input"\n', "")
    text = text.replace('[[torque]]\ngear = "g"\nvalue = 1.0\nrole = "load"\n', "")
    held = text.replace('name = "p"\ninertia', 'name = "p"\nfixed = true\ninertia').replace(
        'name = "g"\ninertia', 'name = "g"\nfixed = true\ninertia')
    with pytest.raises(ModelgenError) as excinfo:
        load_model(str(spur_file(tmp_path, held))).spec
    assert_one_line_error(excinfo, "mesh '1' cannot deflect: both gears are held")
    top = topology(gears=(Gear("p", SYM["J1"], SYM["r1"]), Gear("g", SYM["J2"], SYM["r2"], fixed=True),
                          Gear("q", SYM["J3"], SYM["r3"], fixed=True)),
                   torques=(Torque("p", SYM["T"]),))
    with pytest.raises(ModelDefinitionError) as excinfo:
        top.validate(values())
    assert_one_line_error(excinfo, "shaft 's' cannot twist: both gears are held")


def test_a_coordinate_that_cannot_change_is_reported():
    """The rank analysis rejects a named relative coordinate that no motion changes."""
    from modelgen.pipeline import Model, definition_from_lagrangian
    from modelgen.symbolic.lagrangian import LagrangianSpec, NamedExpr

    x, v = sp.Symbol("x", real=True), sp.Symbol("x_dot", real=True)
    k = sp.Symbol("k", positive=True)
    spec = LagrangianSpec("rigid", sp.Symbol("t", real=True), sp.Symbol("Omega", positive=True), (x,), (v,),
                          v**2 / 2, k * x**2 / 2, sp.Integer(0), (sp.Integer(0),), (k,), {"k": 1.0},
                          relative_coordinates=(NamedExpr("s", sp.Integer(0) * x, "mesh", "m", "stretch of spring s"),))
    definition = definition_from_lagrangian(spec)
    with pytest.raises(ModelDefinitionError) as excinfo:
        Model(definition, definition.table.resolve()).reduced
    assert_one_line_error(excinfo, "stretch of spring s cannot change")


def test_a_dependency_on_equal_parameter_values_is_reported(tmp_path):
    """Per-mesh pressure angles that happen to be equal keep the reducer's rigid rotation; the dependency
    that follows holds at those values only, and derive says so."""
    model = load_model(str(planet_file(tmp_path)))
    assert any("holds at these parameter values" in note for note in model.reduced.notes)
    assert len(load_model(str(planet_file(tmp_path)), {"alpha_deg_sp2": 20.0}).reduced.rigid_body_modes) == 0


def test_rank_choice_at_unequal_parameter_values_survives_the_derivation_cache(tmp_path, monkeypatch):
    """Equal pressure angles keep the set's rigid rotation; with alpha_sp2 = 20 deg there is none and the set
    has one more state. A cold cache gives that; a cache warmed by the equal-angle model must give the same."""
    monkeypatch.setenv("MODELGEN_CACHE_DIR", str(tmp_path / "cache"))
    path = planet_file(tmp_path)
    equal = load_model(str(path))
    assert equal.rigid_body_mode_count == 1
    equal_states = equal.casadi.n_states
    unequal = load_model(str(path), {"alpha_deg_sp2": 20.0})
    own_states = 2 * len(unequal.reduced.states)  # derived here, no cache involved
    assert len(unequal.reduced.rigid_body_modes) == 0 and own_states == equal_states + 2
    assert unequal.rigid_body_mode_count == 0
    assert unequal.casadi.n_states == own_states


def test_planet_position_without_a_carrier():
    top = topology(gears=(Gear("p", SYM["J1"], SYM["r1"], angle_deg=sp.Integer(30)),
                          Gear("g", SYM["J2"], SYM["r2"]), Gear("q", SYM["J3"], SYM["r3"])))
    with pytest.raises(ModelDefinitionError) as excinfo:
        top.validate(values())
    assert_one_line_error(excinfo, "gear 'p' has a position on a carrier but no carrier")


def test_builtin_bearing_stiffness_must_not_be_negative(capsys):
    from modelgen.cli import main

    assert main(["modes", "planetary", "--set", "k_bearing_ring=-1e8"]) == 2
    message = capsys.readouterr().err.strip()
    assert "\n" not in message and "k_bearing_ring" in message and ">= 0" in message
