"""Derived equations of motion against hand-derived ones.

Every expected expression here is written by hand from the physics (the
Lagrangian of a helical pair, the paper's six governing equations with viscous
mesh damping, the Fourier series of a unit square wave); modelgen's result is
compared with it symbolically or at random points with independent NumPy
implementations of the clearance laws.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from modelgen.process.errors import ModelDefinitionError
from modelgen.pipeline import load_model
from modelgen.symbolic.derive import derive, topology_to_lagrangian
from modelgen.symbolic.functions import Backlash, BacklashEnergy, Contact, NUMPY_MODULE
from modelgen.symbolic.lagrangian import LagrangianSpec, derive_lagrange
from modelgen.symbolic.topology import AxialBody, Gear, Mesh, Topology, Torque

RNG_SEED = 20240601


# --------------------------------------------------------------------------- independent helpers


def dead_zone(u, w):
    """Paper eq. (2), written out case by case."""
    u = np.asarray(u, dtype=float)
    out = np.zeros_like(u)
    out = np.where(u > w, u - w, out)
    out = np.where(u < -w, u + w, out)
    return out


def dead_zone_energy(u, w):
    """Integral of the dead zone from 0 to u: (|u| - w)^2 / 2 outside the gap."""
    u = np.asarray(u, dtype=float)
    return np.where(np.abs(u) > w, 0.5 * (np.abs(u) - w) ** 2, 0.0)


def contact_indicator(u, w):
    u = np.asarray(u, dtype=float)
    return np.where(np.abs(u) > w, 1.0, 0.0)


class HandF(sp.Function):
    """Hand-made stand-in for the clearance potential: dF/du = HandDeadZone."""

    nargs = 2

    def fdiff(self, argindex=1):
        if argindex != 1:
            raise sp.ArgumentIndexError(self, argindex)
        return HandDeadZone(*self.args)


class HandDeadZone(sp.Function):
    nargs = 2


class HandContact(sp.Function):
    nargs = 2


HAND_MODULES = {
    # modelgen's laws and the hand-written ones evaluate through the same
    # test-local NumPy code, which follows the paper's definitions.
    "Backlash": dead_zone,
    "BacklashEnergy": dead_zone_energy,
    "Contact": contact_indicator,
    "HandDeadZone": dead_zone,
    "HandF": dead_zone_energy,
    "HandContact": contact_indicator,
}


def evaluator(exprs):
    """Compile SymPy expressions once; the result maps values by symbol name to an array."""
    exprs = [sp.sympify(e) for e in exprs]
    symbols = sorted(set().union(*(e.free_symbols for e in exprs)), key=lambda s: s.name)
    fn = sp.lambdify(symbols, exprs, modules=[HAND_MODULES, "numpy"])

    def call(values: dict[str, float]) -> np.ndarray:
        missing = [s.name for s in symbols if s.name not in values]
        assert not missing, f"no value for {missing}"
        return np.array(fn(*[values[s.name] for s in symbols]), dtype=float)

    return call


def evaluate(expr, values: dict[str, float]) -> float:
    """Evaluate one SymPy expression with symbol values given by name."""
    return float(evaluator([expr])(values)[0])


def symbol_table(spec: LagrangianSpec) -> dict[str, sp.Symbol]:
    """The model's own symbols by name (so symbolic differences can cancel)."""
    table = {s.name: s for s in spec.parameters}
    table.update({s.name: s for s in spec.coordinates + spec.velocities})
    table[spec.time.name] = spec.time
    table[spec.omega.name] = spec.omega
    return table


def hand_to_modelgen(expr):
    return expr.replace(HandDeadZone, Backlash).replace(HandF, BacklashEnergy).replace(HandContact, Contact)


# --------------------------------------------------------------------------- helical pair


def helical_pair_hand(S, contact_damping: bool = False):
    """Lagrange's equations of a helical pair, derived here from T, V, D and the torques.

    Returns (mass matrix, generalized forces) with M q'' = F, coordinates
    (theta_p, theta_g, z_1, z_2).
    """
    th_p, th_g, z1, z2 = S["theta_p"], S["theta_g"], S["z_1"], S["z_2"]
    v_p, v_g, v1, v2 = S["theta_p_dot"], S["theta_g_dot"], S["z_1_dot"], S["z_2_dot"]
    J1, J2, m1, m2 = S["J1"], S["J2"], S["m1"], S["m2"]
    r1, r2 = S["r1"], S["r2"]
    k, ka, w, T1 = S["k_mesh"], S["k_axial"], S["w"], S["T1"]
    kappa, phase, t, Om = S["kappa"], S["phase"], S["t"], S["Omega"]
    zm = S["zeta_mesh"] if "zeta_mesh" in S else S["zeta"]
    za = S["zeta_axial"] if "zeta_axial" in S else S["zeta"]
    b = sp.pi * S["beta_deg"] / 180

    q = [th_p, th_g, z1, z2]
    qd = [v_p, v_g, v1, v2]
    u = sp.cos(b) * (r1 * th_p + r2 * th_g) + sp.sin(b) * (z1 - z2)
    u_dot = sum(sp.diff(u, qi) * vi for qi, vi in zip(q, qd))
    k_t = k * (1 + kappa * sp.sin(Om * t + phase))
    m_e = J1 * J2 / (J1 * r2**2 + J2 * r1**2)
    c = 2 * zm * sp.sqrt(k * m_e)
    c_z1, c_z2 = 2 * za * sp.sqrt(ka * m1), 2 * za * sp.sqrt(ka * m2)

    T = (J1 * v_p**2 + J2 * v_g**2 + m1 * v1**2 + m2 * v2**2) / 2
    V = k_t * HandF(u, w) + ka * z1**2 / 2 + ka * z2**2 / 2
    gate = HandContact(u, w) if contact_damping else 1
    D = gate * c * u_dot**2 / 2 + c_z1 * v1**2 / 2 + c_z2 * v2**2 / 2
    Q = [T1, T1 * r2 / r1, 0, 0]

    M = sp.Matrix(4, 4, lambda i, j: sp.diff(T, qd[i], qd[j]))
    # T depends on the velocities only: d/dt dT/dq' = M q'', dT/dq = 0.
    F = sp.Matrix([Q[i] - sp.diff(V, q[i]) - sp.diff(D, qd[i]) for i in range(4)])

    # The same equations written out in Newton's form, as a check of the above.
    Fm = k_t * HandDeadZone(u, w) + gate * c * u_dot
    newton = sp.Matrix([
        T1 - r1 * sp.cos(b) * Fm,
        T1 * r2 / r1 - r2 * sp.cos(b) * Fm,
        -sp.sin(b) * Fm - ka * z1 - c_z1 * v1,
        sp.sin(b) * Fm - ka * z2 - c_z2 * v2,
    ])
    assert sp.expand(F - newton) == sp.zeros(4, 1)
    return M, F


def random_point(rng, names, w_value):
    """Random parameter values and a state whose mesh deflection straddles the gap."""
    values = {
        "J1": rng.uniform(0.05, 0.15), "J2": rng.uniform(0.05, 0.15),
        "m1": rng.uniform(20, 50), "m2": rng.uniform(20, 50),
        "r1": rng.uniform(0.05, 0.15), "r2": rng.uniform(0.05, 0.15),
        "k_mesh": rng.uniform(3e8, 7e8), "k_axial": rng.uniform(5e8, 2e9),
        "w": w_value, "T1": rng.uniform(-200, 200), "kappa": rng.uniform(0, 0.5),
        "phase": rng.uniform(0, 2 * np.pi), "beta_deg": rng.uniform(5, 35),
        "zeta": rng.uniform(0.01, 0.1), "zeta_mesh": rng.uniform(0.01, 0.1),
        "zeta_axial": rng.uniform(0.01, 0.1),
        "t": rng.uniform(0, 1e-2), "Omega": rng.uniform(100, 2e4),
    }
    scale = 2 * w_value
    values.update({
        "theta_p": rng.normal() * scale / values["r1"], "theta_g": rng.normal() * scale / values["r2"],
        "z_1": rng.normal() * scale, "z_2": rng.normal() * scale,
        "theta_p_dot": rng.normal(), "theta_g_dot": rng.normal(),
        "z_1_dot": rng.normal() * 0.1, "z_2_dot": rng.normal() * 0.1,
    })
    return values


@pytest.fixture(scope="module")
def helical_pair_damping_split():
    """Helical pair with separate mesh and axial damping ratios (distinct symbols)."""
    return load_model("helical-pair", {"zeta_mesh": 0.03, "zeta_axial": 0.07}).symbolic


def test_helical_pair_mass_matrix_is_diagonal_inertia(helical_pair):
    model = helical_pair.symbolic.expand_definitions()
    S = symbol_table(model.spec)
    assert [q.name for q in model.spec.coordinates] == ["theta_p", "theta_g", "z_1", "z_2"]
    M_hand, _ = helical_pair_hand(S)
    assert sp.simplify(model.mass_matrix - M_hand) == sp.zeros(4, 4)


def test_helical_pair_forces_equal_hand_lagrange_symbolically(helical_pair):
    model = helical_pair.symbolic.expand_definitions()
    S = symbol_table(model.spec)
    _, F_hand = helical_pair_hand(S)
    difference = (model.forces - F_hand.applyfunc(hand_to_modelgen)).applyfunc(sp.expand)
    assert difference.applyfunc(sp.simplify) == sp.zeros(4, 1)


@pytest.mark.parametrize("damping", ["viscous", "contact"])
def test_helical_pair_forces_equal_hand_lagrange_numerically(damping):
    overrides = {"zeta_mesh": 0.03, "zeta_axial": 0.07, "mesh_damping": damping}
    model = load_model("helical-pair", overrides).symbolic.expand_definitions()
    S = symbol_table(model.spec)
    assert {"zeta_mesh", "zeta_axial"} <= set(S)
    _, F_hand = helical_pair_hand(S, contact_damping=(damping == "contact"))
    rng = np.random.default_rng(RNG_SEED)
    deflection = evaluator([model.spec.relative_coordinates[0].expr])
    model_forces, hand_forces = evaluator(model.forces), evaluator(F_hand)
    in_gap = out_of_gap = 0
    for _ in range(40):
        values = random_point(rng, S, w_value=8e-5)
        u = deflection(values)[0]
        in_gap += abs(u) < values["w"]
        out_of_gap += abs(u) > values["w"]
        got, want = model_forces(values), hand_forces(values)
        assert np.allclose(got, want, rtol=1e-10, atol=1e-10 * np.abs(want).max())
    assert in_gap > 3 and out_of_gap > 3  # both branches of the dead zone were exercised


def test_helical_pair_contact_damping_vanishes_in_the_gap():
    model = load_model("helical-pair", {"mesh_damping": "contact", "T1": 0.0}).symbolic.expand_definitions()
    S = symbol_table(model.spec)
    values = random_point(np.random.default_rng(1), S, 8e-5)
    values.update({"theta_p": 0.0, "theta_g": 0.0, "z_1": 0.0, "z_2": 0.0, "T1": 0.0})
    # Inside the gap with contact-only damping, the only forces are the axial supports.
    got = evaluator(model.forces)(values)
    c1 = 2 * values["zeta"] * np.sqrt(values["k_axial"] * values["m1"])
    c2 = 2 * values["zeta"] * np.sqrt(values["k_axial"] * values["m2"])
    want = np.array([0.0, 0.0, -c1 * values["z_1_dot"], -c2 * values["z_2_dot"]])
    assert np.allclose(got, want, rtol=1e-12, atol=1e-9)


def test_helical_pair_mesh_deflection_definition(helical_pair):
    spec = helical_pair.spec
    S = symbol_table(spec)
    b = sp.pi * S["beta_deg"] / 180
    u_hand = sp.cos(b) * (S["r1"] * S["theta_p"] + S["r2"] * S["theta_g"]) + sp.sin(b) * (S["z_1"] - S["z_2"])
    (u1,) = [c for c in spec.relative_coordinates if c.name == "u1"]
    assert sp.simplify(u1.expr - u_hand) == 0


# --------------------------------------------------------------------------- helix hand


def _pair_topology(hand: str):
    J1, J2, r1, r2, m1, m2, k, ka, w, beta, kappa, zeta, phase, T = sp.symbols(
        "J1 J2 r1 r2 m1 m2 k ka w beta kappa zeta phase T", positive=True
    )
    params = (J1, J2, r1, r2, m1, m2, k, ka, w, beta, kappa, zeta, phase, T)
    values = dict(J1=0.09, J2=0.05, r1=0.1, r2=0.07, m1=36.0, m2=20.0, k=5e8, ka=1e9, w=8e-5, beta=20.0,
                  kappa=0.2, zeta=0.05, phase=0.3, T=100.0)
    top = Topology(
        name=f"pair-{hand}",
        gears=(Gear("p", J1, r1), Gear("g", J2, r2)),
        shafts=(),
        axial_bodies=(AxialBody("A", m1, ka, ("p",), zeta), AxialBody("B", m2, ka, ("g",), zeta)),
        meshes=(Mesh("m", "p", "g", beta, hand, k, kappa, "sine", 1, phase, w, zeta),),
        torques=(Torque("p", T), Torque("g", T * r2 / r1)),
    )
    return top, params, values


@pytest.mark.parametrize("hand, sign", [("right", 1), ("left", -1)])
def test_mesh_deflection_axial_sign_follows_helix_hand(hand, sign):
    top, params, values = _pair_topology(hand)
    spec = topology_to_lagrangian(top, params, values)
    S = {s.name: s for s in params + spec.coordinates}
    b = sp.pi * S["beta"] / 180
    expected = sp.cos(b) * (S["r1"] * S["theta_p"] + S["r2"] * S["theta_g"]) + sign * sp.sin(b) * (S["z_A"] - S["z_B"])
    assert sp.simplify(spec.relative_coordinates[0].expr - expected) == 0


def test_swapping_hand_flips_the_axial_mesh_force():
    """A rotational preload pushes body A one way for a right hand and the other for a left hand."""
    results = {}
    for hand in ("right", "left"):
        top, params, values = _pair_topology(hand)
        model = derive(topology_to_lagrangian(top, params, values)).expand_definitions()
        point = {**values, "t": 0.0, "Omega": 1.0, "theta_p": 5e-3, "theta_g": 0.0, "z_A": 0.0, "z_B": 0.0,
                 "theta_p_dot": 0.0, "theta_g_dot": 0.0, "z_A_dot": 0.0, "z_B_dot": 0.0}
        results[hand] = list(evaluator(model.forces)(point))
    b = np.radians(values["beta"])
    u = np.cos(b) * values["r1"] * 5e-3
    assert u > values["w"]
    mesh_force = values["k"] * (1 + values["kappa"] * np.sin(values["phase"])) * (u - values["w"])
    # force on z_A = -dV/dz_A = -k(t) f(u) du/dz_A with du/dz_A = +-sin(beta)
    assert results["right"][2] == pytest.approx(-np.sin(b) * mesh_force, rel=1e-12)
    assert results["left"][2] == pytest.approx(+np.sin(b) * mesh_force, rel=1e-12)
    assert results["right"][3] == pytest.approx(+np.sin(b) * mesh_force, rel=1e-12)
    # the torsional equations do not depend on the hand at z = 0
    assert results["right"][:2] == pytest.approx(results["left"][:2], rel=1e-12)


# --------------------------------------------------------------------------- the seed model vs the paper


SEED_NAMES = {
    # element -> parameter name, when every per-element override is set explicitly
    "k1": "k_mesh_1", "k2": "k_mesh_2", "kap1": "kappa_1", "kap2": "kappa_2", "w1": "w_1", "w2": "w_2",
    "zm1": "zeta_mesh_1", "zm2": "zeta_mesh_2", "ka": "k_shaft_a", "kb": "k_shaft_b",
    "kz1": "k_axial_1", "kz2": "k_axial_2", "zs": "zeta_shaft", "zz": "zeta_axial",
}
SEED_SHARED = {
    "k1": "k_mesh", "k2": "k_mesh", "kap1": "kappa", "kap2": "kappa", "w1": "w", "w2": "w",
    "zm1": "zeta", "zm2": "zeta", "ka": "k_shaft", "kb": "k_shaft", "kz1": "k_axial", "kz2": "k_axial",
    "zs": "zeta", "zz": "zeta",
}


def paper_equations(S, names, case: str):
    """The paper's six governing equations (Section 3) with viscous mesh damping c_i u_i'.

    Returns the forces F with M q'' = F, q = (theta_a1, theta_a2, theta_b1, theta_b2, z1, z2).
    k'_u (torsional) = k_u r^2 since the paper's k_u in N/m acts on u3 = r1 (theta_a1 - theta_a2).
    """
    P = {key: S[name] for key, name in names.items()}
    th = [S["theta_a1"], S["theta_a2"], S["theta_b1"], S["theta_b2"]]
    om = [S["theta_a1_dot"], S["theta_a2_dot"], S["theta_b1_dot"], S["theta_b2_dot"]]
    z1, z2, v1, v2 = S["z_1"], S["z_2"], S["z_1_dot"], S["z_2_dot"]
    J = [S["J_a1"], S["J_a2"], S["J_b1"], S["J_b2"]]
    m1, m2, r1, r2, T1 = S["m1"], S["m2"], S["r1"], S["r2"], S["T1"]
    t, Om = S["t"], S["Omega"]
    b = sp.pi * S["beta_deg"] / 180
    c, s = sp.cos(b), sp.sin(b)

    u1 = th[0] * r1 * c + th[2] * r2 * c + z1 * s - z2 * s
    u2 = th[1] * r1 * c + th[3] * r2 * c - z1 * s + z2 * s
    u1d = om[0] * r1 * c + om[2] * r2 * c + v1 * s - v2 * s
    u2d = om[1] * r1 * c + om[3] * r2 * c - v1 * s + v2 * s
    k1t = P["k1"] * (1 + P["kap1"] * sp.sin(Om * t + S["phase_1"]))
    k2t = P["k2"] * (1 + P["kap2"] * sp.sin(Om * t + S["phase_2"]))
    c1 = 2 * P["zm1"] * sp.sqrt(P["k1"] * J[0] * J[2] / (J[0] * r2**2 + J[2] * r1**2))
    c2 = 2 * P["zm2"] * sp.sqrt(P["k2"] * J[1] * J[3] / (J[1] * r2**2 + J[3] * r1**2))
    ku1, ku2 = P["ka"] * r1**2, P["kb"] * r2**2  # k'_u1, k'_u2
    cu1 = 2 * P["zs"] * sp.sqrt(P["ka"] * J[0] * J[1] / ((J[0] + J[1]) * r1**2)) * r1**2
    cu2 = 2 * P["zs"] * sp.sqrt(P["kb"] * J[2] * J[3] / ((J[2] + J[3]) * r2**2)) * r2**2
    cz1, cz2 = 2 * P["zz"] * sp.sqrt(P["kz1"] * m1), 2 * P["zz"] * sp.sqrt(P["kz2"] * m2)
    F1 = c1 * u1d + k1t * HandDeadZone(u1, P["w1"])
    F2 = c2 * u2d + k2t * HandDeadZone(u2, P["w2"])
    T2 = T1 * r2 / r1
    rhs = [T1, 0, T2 if case == "I" else 0, 0 if case == "I" else T2, 0, 0]
    lhs_without_inertia = [
        cu1 * (om[0] - om[1]) + ku1 * (th[0] - th[1]) + r1 * F1 * c,
        -cu1 * (om[0] - om[1]) - ku1 * (th[0] - th[1]) + r1 * F2 * c,
        cu2 * (om[2] - om[3]) + ku2 * (th[2] - th[3]) + r2 * F1 * c,
        -cu2 * (om[2] - om[3]) - ku2 * (th[2] - th[3]) + r2 * F2 * c,
        cz1 * v1 + P["kz1"] * z1 + F1 * s - F2 * s,
        cz2 * v2 + P["kz2"] * z2 - F1 * s + F2 * s,
    ]
    M = sp.diag(*J, m1, m2)
    return M, sp.Matrix([rhs[i] - lhs_without_inertia[i] for i in range(6)]), (u1, u2)


def seed_point(rng, w_values):
    values = {
        "J_a1": rng.uniform(0.05, 0.15), "J_a2": rng.uniform(0.05, 0.15),
        "J_b1": rng.uniform(0.05, 0.15), "J_b2": rng.uniform(0.05, 0.15),
        "m1": rng.uniform(20, 50), "m2": rng.uniform(20, 50),
        "r1": rng.uniform(0.05, 0.15), "r2": rng.uniform(0.05, 0.15),
        "beta_deg": rng.uniform(5, 35), "T1": rng.uniform(-200, 200),
        "phase_1": rng.uniform(0, 6), "phase_2": rng.uniform(0, 6),
        "t": rng.uniform(0, 1e-2), "Omega": rng.uniform(100, 2e4),
    }
    for names in (SEED_NAMES, SEED_SHARED):
        for key, name in names.items():
            if name in values:
                continue
            if key.startswith("k"):
                values[name] = rng.uniform(3e8, 2e9) if not key.startswith("kap") else rng.uniform(0, 0.5)
            elif key.startswith("w"):
                values[name] = w_values
            else:
                values[name] = rng.uniform(0.01, 0.1)
    scale = 2 * w_values
    for g, r in (("a1", "r1"), ("a2", "r1"), ("b1", "r2"), ("b2", "r2")):
        values[f"theta_{g}"] = rng.normal() * scale / values[r]
        values[f"theta_{g}_dot"] = rng.normal()
    for z in ("z_1", "z_2"):
        values[z] = rng.normal() * scale
        values[f"{z}_dot"] = rng.normal() * 0.1
    return values


@pytest.fixture(scope="module")
def seed_per_element():
    """The seed model with every per-element parameter set, so mesh 1 and mesh 2 have distinct symbols."""
    overrides = {"k_mesh_1": 4e8, "k_mesh_2": 6e8, "kappa_1": 0.1, "kappa_2": 0.3, "w_1": 7e-5, "w_2": 9e-5,
                 "zeta_mesh_1": 0.04, "zeta_mesh_2": 0.06, "k_shaft_a": 9e8, "k_shaft_b": 1.1e9,
                 "k_axial_1": 8e8, "k_axial_2": 1.2e9, "zeta_shaft": 0.03, "zeta_axial": 0.07}
    return {case: load_model("double-mesh-helical", {**overrides, "case": case}).symbolic for case in ("I", "II")}


@pytest.mark.parametrize("case", ["I", "II"])
def test_seed_equations_equal_the_papers_numerically(seed_per_element, case):
    model = seed_per_element[case].expand_definitions()
    S = symbol_table(model.spec)
    assert [q.name for q in model.spec.coordinates] == ["theta_a1", "theta_a2", "theta_b1", "theta_b2", "z_1", "z_2"]
    assert set(SEED_NAMES.values()) <= set(S)
    M_hand, F_hand, _ = paper_equations(S, SEED_NAMES, case)
    assert sp.simplify(model.mass_matrix - M_hand) == sp.zeros(6, 6)
    rng = np.random.default_rng(RNG_SEED + (case == "II"))
    model_forces, hand_forces = evaluator(model.forces), evaluator(F_hand)
    for _ in range(25):
        values = seed_point(rng, 8e-5)
        got, want = model_forces(values), hand_forces(values)
        assert np.allclose(got, want, rtol=1e-10, atol=1e-10 * np.abs(want).max())


@pytest.mark.parametrize("fixture", ["seed_case_1", "seed_case_2"])
def test_seed_equations_with_shared_parameters_equal_the_papers(request, fixture):
    model = request.getfixturevalue(fixture).symbolic.expand_definitions()
    case = "I" if fixture == "seed_case_1" else "II"
    S = symbol_table(model.spec)
    _, F_hand, _ = paper_equations(S, SEED_SHARED, case)
    difference = (model.forces - F_hand.applyfunc(hand_to_modelgen)).applyfunc(sp.expand)
    assert difference.applyfunc(sp.simplify) == sp.zeros(6, 1)


def test_seed_mesh_deflections_are_the_papers(seed_case_1):
    spec = seed_case_1.spec
    S = symbol_table(spec)
    _, _, (u1, u2) = paper_equations(S, SEED_SHARED, "I")
    exprs = {c.name: c.expr for c in spec.relative_coordinates}
    assert sp.simplify(exprs["u1"] - u1) == 0
    assert sp.simplify(exprs["u2"] - u2) == 0
    assert sp.simplify(exprs["u3"] - S["r1"] * (S["theta_a1"] - S["theta_a2"])) == 0
    assert sp.simplify(exprs["u4"] - S["r2"] * (S["theta_b1"] - S["theta_b2"])) == 0


def _mesh_law_coefficient(force: sp.Expr, deflection: sp.Expr) -> sp.Expr:
    """Coefficient of Backlash(deflection, .) in a force (zero if absent)."""
    laws = [a for a in force.atoms(Backlash) if sp.simplify(a.args[0] - deflection) == 0]
    assert len(laws) <= 1
    return sp.expand(force).coeff(laws[0]) if laws else sp.Integer(0)


def test_seed_axial_equations_carry_opposite_helix_terms(seed_case_1):
    """Paper: m1 z1'' + ... + k1 f(u1) sin(b) - k2 f(u2) sin(b) = 0 (and the reverse for z2)."""
    model = seed_case_1.symbolic
    S = symbol_table(model.spec)
    _, _, (u1, u2) = paper_equations(S, SEED_SHARED, "I")
    sb = sp.sin(sp.pi * S["beta_deg"] / 180)
    k1, k2 = sp.Function("k_u1")(S["t"]), sp.Function("k_u2")(S["t"])
    F = model.forces  # right-hand side: the paper's left-hand terms with the opposite sign
    assert sp.simplify(_mesh_law_coefficient(F[4], u1) - (-sb * k1)) == 0
    assert sp.simplify(_mesh_law_coefficient(F[4], u2) - (+sb * k2)) == 0
    assert sp.simplify(_mesh_law_coefficient(F[5], u1) - (+sb * k1)) == 0
    assert sp.simplify(_mesh_law_coefficient(F[5], u2) - (-sb * k2)) == 0
    cb = sp.cos(sp.pi * S["beta_deg"] / 180)
    assert sp.simplify(_mesh_law_coefficient(F[0], u1) + S["r1"] * cb * k1) == 0
    assert _mesh_law_coefficient(F[0], u2) == 0
    assert sp.simplify(_mesh_law_coefficient(F[3], u2) + S["r2"] * cb * k2) == 0
    assert _mesh_law_coefficient(F[3], u1) == 0


@pytest.mark.parametrize("fixture, load_row", [("seed_case_1", 2), ("seed_case_2", 3)])
def test_seed_external_torques_sit_on_the_right_gears(request, fixture, load_row):
    model = request.getfixturevalue(fixture).symbolic
    S = symbol_table(model.spec)
    rhs = [eq.rhs for eq in model.equations()]
    expected = [S["T1"], 0, 0, 0, 0, 0]
    expected[load_row] = S["T1"] * S["r2"] / S["r1"]
    assert [sp.simplify(a - b) for a, b in zip(rhs, expected)] == [0] * 6


# --------------------------------------------------------------------------- stiffness series


def square_wave_partial_sum(x, n_terms: int, grid: int = 400_000):
    """Partial Fourier sum of sign(sin x), coefficients computed by quadrature (not from the formula)."""
    s = (np.arange(grid) + 0.5) * 2 * np.pi / grid  # midpoints; the jumps sit on cell edges
    wave = np.sign(np.sin(s))
    total = np.zeros_like(np.asarray(x, dtype=float))
    for k in range(1, 2 * n_terms):  # harmonics 1 .. 2N-1, even ones come out ~0
        a_k = np.mean(wave * np.cos(k * s)) * 2
        b_k = np.mean(wave * np.sin(k * s)) * 2
        total = total + a_k * np.cos(k * x) + b_k * np.sin(k * x)
    return total


@pytest.mark.parametrize("n_terms", [1, 3, 7])
def test_square_stiffness_is_the_square_waves_fourier_series(n_terms):
    spec = load_model("spur-pair", {"stiffness": "square", "n_fourier": n_terms}).spec
    (k_def,) = [v for k, v in spec.definitions if str(k) == "k_u1(t)"]
    rng = np.random.default_rng(n_terms)
    values = {"k_mesh": 5e8, "kappa": 0.3, "phase": 0.7, "Omega": 2.0e3}
    times = rng.uniform(0, 1e-2, size=30)
    got = evaluator([k_def])({**values, "t": times})[0]
    x = values["Omega"] * times + values["phase"]
    want = values["k_mesh"] * (1 + values["kappa"] * square_wave_partial_sum(x, n_terms))
    assert np.allclose(got, want, rtol=1e-8)


def test_square_stiffness_series_approaches_the_square_wave():
    spec = load_model("spur-pair", {"stiffness": "square", "n_fourier": 200}).spec
    (k_def,) = [v for k, v in spec.definitions if str(k) == "k_u1(t)"]
    values = {"k_mesh": 1.0, "kappa": 0.5, "phase": 0.0, "Omega": 1.0}
    # away from the jumps the series tends to sign(sin x): k -> 1 +- kappa
    for x, expected in ((np.pi / 2, 1.5), (1.0, 1.5), (3 * np.pi / 2, 0.5), (4.0, 0.5)):
        assert evaluate(k_def, {**values, "t": x}) == pytest.approx(expected, abs=5e-3)


def test_sine_stiffness(spur_pair):
    (k_def,) = [v for k, v in spur_pair.spec.definitions if str(k) == "k_u1(t)"]
    values = {"k_mesh": 5e8, "kappa": 0.2, "phase": 0.4, "Omega": 3.0e3, "t": 1.3e-3}
    assert evaluate(k_def, values) == pytest.approx(5e8 * (1 + 0.2 * np.sin(3.0e3 * 1.3e-3 + 0.4)), rel=1e-13)


# --------------------------------------------------------------------------- no distributions, no derivatives


@pytest.mark.parametrize("overrides", [
    {}, {"mesh_damping": "contact"}, {"stiffness": "square", "n_fourier": 3}, {"case": "II"},
])
def test_no_dirac_delta_or_unevaluated_derivative(overrides):
    model = load_model("double-mesh-helical", overrides).symbolic
    pieces = list(model.forces) + list(model.mass_matrix)
    pieces += list(model.expand_definitions().forces)
    pieces += [v for _, v in model.spec.definitions] + [o.expr for o in model.spec.outputs]
    for piece in pieces:
        assert not sp.sympify(piece).has(sp.DiracDelta, sp.Derivative, sp.Heaviside, sp.Subs), piece


def test_reduced_model_has_no_dirac_delta_or_derivative(seed_case_1):
    reduced = seed_case_1.reduced
    for piece in list(reduced.accelerations) + [o.expr for o in reduced.outputs]:
        assert not sp.sympify(piece).has(sp.DiracDelta, sp.Derivative, sp.Heaviside, sp.Subs)


def test_numpy_clearance_laws_follow_the_paper():
    u = np.linspace(-3, 3, 601)
    w = 1.2
    piecewise = np.array([x - w if x > w else (x + w if x < -w else 0.0) for x in u])
    assert np.array_equal(NUMPY_MODULE["Backlash"](u, w), piecewise)
    energy = np.array([0.5 * (abs(x) - w) ** 2 if abs(x) > w else 0.0 for x in u])
    assert np.allclose(NUMPY_MODULE["BacklashEnergy"](u, w), energy, rtol=0, atol=1e-15)
    assert np.array_equal(NUMPY_MODULE["Contact"](u, w), (np.abs(u) > w).astype(float))
    x, wx = sp.symbols("x w_x", positive=True)
    assert sp.diff(BacklashEnergy(x, wx), x) == Backlash(x, wx)
    assert Backlash(x, 0) == x and BacklashEnergy(x, 0) == x**2 / 2


# --------------------------------------------------------------------------- Lagrange's equations in general


def test_derive_lagrange_with_configuration_dependent_inertia():
    """Particle on a radial spring in polar coordinates: M = diag(m, m r^2),
    F_r = m r th'^2 - k (r - L), F_th = -2 m r r' th' (hand derivation)."""
    r, th, rd, thd = sp.symbols("r th r_dot th_dot", real=True)
    m, k, L = sp.symbols("m k L", positive=True)
    t, Om = sp.Symbol("t", real=True), sp.Symbol("Omega", positive=True)
    spec = LagrangianSpec(
        name="polar", time=t, omega=Om, coordinates=(r, th), velocities=(rd, thd),
        kinetic=m * (rd**2 + r**2 * thd**2) / 2, potential=k * (r - L) ** 2 / 2, dissipation=sp.Integer(0),
        forces=(sp.Integer(0), sp.Integer(0)), parameters=(m, k, L),
        parameter_values={"m": 1.0, "k": 2.0, "L": 0.5},
    )
    model = derive_lagrange(spec)
    assert sp.simplify(model.mass_matrix - sp.diag(m, m * r**2)) == sp.zeros(2, 2)
    expected = sp.Matrix([m * r * thd**2 - k * (r - L), -2 * m * r * rd * thd])
    assert sp.simplify(model.forces - expected) == sp.zeros(2, 1)


def test_undeclared_symbol_is_rejected():
    x, xd = sp.symbols("x x_dot", real=True)
    stray = sp.Symbol("stray")
    with pytest.raises(ModelDefinitionError, match="stray"):
        LagrangianSpec(
            name="bad", time=sp.Symbol("t", real=True), omega=sp.Symbol("Omega", positive=True),
            coordinates=(x,), velocities=(xd,), kinetic=xd**2 / 2, potential=stray * x**2,
            dissipation=sp.Integer(0), forces=(sp.Integer(0),), parameters=(), parameter_values={},
        )
