"""Lines of action with moving centres, and internal meshes, against hand models.

References are closed forms: gear centres on isotropic bearings move across the
line of action without touching the mesh (frequency sqrt(k_b/m)); along it they
form a small eigenproblem with the two rotations; torque balances give the mesh
and bearing forces; an internal pair turns both gears the same way with ratio
r_p / r_ring.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from modelgen.analyses.linear import modes
from modelgen.process.errors import ModelDefinitionError
from modelgen.pipeline import Model, definition_from_lagrangian, load_model
from modelgen.symbolic.derive import topology_to_lagrangian
from modelgen.symbolic.models import numeric_symbols
from modelgen.symbolic.topology import Bearing, Gear, Mesh, Topology, Torque

PAIR = {"J1": 0.05, "J2": 0.11, "r1": 0.07, "r2": 0.12, "m1": 9.0, "m2": 21.0, "k_mesh": 4e8,
        "k_bearing_1": 6e8, "k_bearing_2": 9e8, "alpha_deg": 22.0, "T1": 80.0, "w": 5e-5}


def symbols(values: dict) -> dict[str, sp.Symbol]:
    return {name: sp.Symbol(name, positive=True) for name in values}


def model_of(top: Topology, values: dict) -> Model:
    s = symbols(values)
    spec = topology_to_lagrangian(top, tuple(s.values()), dict(values))
    definition = definition_from_lagrangian(spec)
    return Model(definition, definition.table.resolve())


@pytest.fixture(scope="module")
def lateral_pair() -> Model:
    return load_model("spur-pair-lateral", PAIR)


def test_lateral_pair_has_six_coordinates_and_one_rigid_body_mode(lateral_pair):
    assert [q.name for q in lateral_pair.spec.coordinates] == ["theta_p", "theta_g", "x_p", "y_p", "x_g", "y_g"]
    assert lateral_pair.reduced.state_names == ("u1", "b_p_x", "b_p_y", "b_g_x", "b_g_y")
    assert len(lateral_pair.reduced.rigid_body_modes) == 1


def test_lateral_pair_frequencies_are_the_hand_models(lateral_pair):
    """Across the line of action each gear rides on its bearing alone; along it the two translations
    s_i = d_i . n and the two rotations share the mesh spring on u = r1 th1 + r2 th2 + s1 - s2."""
    P = PAIR
    across = np.sqrt([P["k_bearing_1"] / P["m1"], P["k_bearing_2"] / P["m2"]]) / (2 * np.pi)
    a = np.array([P["r1"], P["r2"], 1.0, -1.0])
    K = P["k_mesh"] * np.outer(a, a) + np.diag([0.0, 0.0, P["k_bearing_1"], P["k_bearing_2"]])
    M = np.diag([P["J1"], P["J2"], P["m1"], P["m2"]])
    eigenvalues = scipy.linalg.eigh(K, M, eigvals_only=True)
    assert abs(eigenvalues[0]) < 1e-9 * eigenvalues[-1]
    along = np.sqrt(eigenvalues[1:]) / (2 * np.pi)
    np.testing.assert_allclose(modes(lateral_pair).frequencies_hz, np.sort(np.concatenate([across, along])),
                               rtol=1e-9)


def test_rigid_bearings_give_the_torsional_pair():
    """Without bearings the lateral pair's equations are the spur pair's, term for term."""
    values = load_model("spur-pair-lateral").values
    torsional = load_model("spur-pair")
    top = _lateral_pair_topology(values)
    rigid = dataclasses.replace(top, bearings=())
    symbols_, numbers = numeric_symbols(values)
    reduced = Model(definition_from_lagrangian(topology_to_lagrangian(rigid, symbols_, numbers)), values).reduced
    assert reduced.state_names == torsional.reduced.state_names == ("u1",)
    assert sp.simplify(reduced.accelerations[0] - torsional.reduced.accelerations[0]) == 0


def _lateral_pair_topology(values) -> Topology:
    s = values.symbol
    mesh = Mesh("1", "p", "g", sp.Integer(0), "right", s("k_mesh"), s("kappa"), "sine", 1, s("phase"), s("w"),
                s("zeta_mesh"), coordinate="u1", pressure_angle_deg=s("alpha_deg"))
    return Topology(
        "pair", (Gear("p", s("J1"), s("r1"), mass=s("m1")), Gear("g", s("J2"), s("r2"), mass=s("m2"))), (), (),
        (mesh,), (Torque("p", s("T1")), Torque("g", s("T1") * s("r2") / s("r1"))),
        bearings=(Bearing("1", "p", s("k_bearing_1"), s("zeta_bearing")),
                  Bearing("2", "g", s("k_bearing_2"), s("zeta_bearing"))),
    )


def test_stiff_bearings_approach_the_torsional_frequency():
    P = PAIR
    stiff = modes(load_model("spur-pair-lateral", {**P, "k_bearing_1": 1e15, "k_bearing_2": 1e15}))
    m_eff = P["J1"] * P["J2"] / (P["J1"] * P["r2"] ** 2 + P["J2"] * P["r1"] ** 2)
    torsional = np.sqrt(P["k_mesh"] / m_eff) / (2 * np.pi)
    assert stiff.frequencies_hz[0] == pytest.approx(torsional, rel=1e-5)


def test_bearing_forces_push_the_gears_apart_along_the_line_of_action(lateral_pair):
    """Pinion p driving positively (counter-clockwise), gear g along +x: the mesh force T1/r1 acts on g
    along n = (sin a, cos a), away from p and upwards, and on p the other way."""
    static = lateral_pair.static()
    P = PAIR
    force = P["T1"] / P["r1"]
    n = np.array([np.sin(np.radians(P["alpha_deg"])), np.cos(np.radians(P["alpha_deg"]))])
    c = static.coordinates
    np.testing.assert_allclose([c["b_p_x"], c["b_p_y"]], -force * n / P["k_bearing_1"], rtol=1e-9)
    np.testing.assert_allclose([c["b_g_x"], c["b_g_y"]], force * n / P["k_bearing_2"], rtol=1e-9)
    assert static.mesh_force_n == pytest.approx((force,), rel=1e-9)


def test_negative_flank_mirrors_the_line_of_action():
    """flank = negative: u = -(r1 th1 + r2 th2) + (d_p - d_g) . (sin a, -cos a), the radial part still separating."""
    values = load_model("spur-pair-lateral").values
    top = _lateral_pair_topology(values)
    top = dataclasses.replace(top, meshes=(dataclasses.replace(top.meshes[0], flank="negative"),))
    symbols_, numbers = numeric_symbols(values)
    spec = topology_to_lagrangian(top, symbols_, numbers)
    q = {c.name: c for c in spec.coordinates}
    s = values.symbol
    a = sp.pi * s("alpha_deg") / 180
    hand = (-(s("r1") * q["theta_p"] + s("r2") * q["theta_g"]) + (q["x_p"] - q["x_g"]) * sp.sin(a)
            - (q["y_p"] - q["y_g"]) * sp.cos(a))
    assert sp.simplify(spec.relative_coordinates[0].expr - hand) == 0


# --------------------------------------------------------------------------- internal mesh

INTERNAL = {"J_p": 0.02, "J_R": 0.4, "r_p": 0.04, "r_R": 0.11, "m_p": 4.0, "m_R": 12.0, "k": 3e8, "kb": 7e8,
            "alpha": 20.0, "T": 30.0, "w": 4e-5, "zeta": 0.05}


def internal_pair(load_sign: float, bearings: bool = False) -> Model:
    """Pinion p inside ring R, p's centre on +x of R's: the centre line from p to R points along 180 deg."""
    s = symbols(INTERNAL)
    zero = sp.Integer(0)
    mesh = Mesh("1", "p", "R", zero, "right", s["k"], zero, "sine", 1, zero, s["w"], s["zeta"],
                coordinate="u", pressure_angle_deg=s["alpha"], direction_deg=sp.Integer(180))
    top = Topology(
        "internal-pair",
        (Gear("p", s["J_p"], s["r_p"], mass=s["m_p"]), Gear("R", s["J_R"], s["r_R"], kind="internal", mass=s["m_R"])),
        (), (), (mesh,),
        (Torque("p", s["T"]), Torque("R", load_sign * s["T"] * s["r_R"] / s["r_p"])),
        bearings=(Bearing("p", "p", s["kb"], s["zeta"]), Bearing("R", "R", s["kb"], s["zeta"])) if bearings else (),
    )
    return model_of(top, INTERNAL)


def test_internal_mesh_deflection_and_same_sense_rotation():
    """u = r_p th_p - r_R th_R: both turning the same way at th_R / th_p = r_p / r_R leaves the mesh unstrained."""
    model = internal_pair(-1.0)
    spec = model.spec
    q = {c.name: c for c in spec.coordinates}
    s = symbols(INTERNAL)
    assert sp.simplify(spec.relative_coordinates[0].expr - (s["r_p"] * q["theta_p"] - s["r_R"] * q["theta_R"])) == 0
    (mode,) = model.reduced.rigid_body_modes
    ratio = sp.sympify(mode[1] / mode[0]).xreplace({s[k]: v for k, v in INTERNAL.items()})
    assert float(ratio) == pytest.approx(INTERNAL["r_p"] / INTERNAL["r_R"], rel=1e-12)


def test_internal_pair_frequency_and_statics():
    """k (r_p^2 / J_p + r_R^2 / J_R) as for an external pair; the ring's load, balancing the pinion's
    torque over the same-sense rigid rotation, is -T r_R / r_p, and the mesh carries T / r_p."""
    P = INTERNAL
    model = internal_pair(-1.0)
    f = np.sqrt(P["k"] * (P["r_p"] ** 2 / P["J_p"] + P["r_R"] ** 2 / P["J_R"])) / (2 * np.pi)
    assert modes(model).frequencies_hz == pytest.approx([f], rel=1e-9)
    assert model.static().mesh_force_n == pytest.approx((P["T"] / P["r_p"],), rel=1e-9)


def test_internal_mesh_force_pushes_the_pinion_towards_the_ring_centre():
    """On the pitch point (beyond p's centre, on +x) p pushes the ring outwards (+x) and along +y."""
    P = INTERNAL
    model = internal_pair(-1.0, bearings=True)
    c = model.static().coordinates
    force = P["T"] / P["r_p"]
    n = np.array([np.sin(np.radians(P["alpha"])), np.cos(np.radians(P["alpha"]))])
    np.testing.assert_allclose([c["b_p_x"], c["b_p_y"]], -force * n / P["kb"], rtol=1e-9)
    np.testing.assert_allclose([c["b_R_x"], c["b_R_y"]], force * n / P["kb"], rtol=1e-9)


def test_lateral_mesh_needs_a_pressure_angle():
    values = load_model("spur-pair-lateral").values
    top = _lateral_pair_topology(values)
    top = dataclasses.replace(top, meshes=(dataclasses.replace(top.meshes[0], pressure_angle_deg=None),))
    symbols_, numbers = numeric_symbols(values)
    with pytest.raises(ModelDefinitionError, match="needs a pressure angle"):
        topology_to_lagrangian(top, symbols_, numbers)
