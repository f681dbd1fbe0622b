"""Static equilibrium and natural modes against independent physical-coordinate analyses.

Mass, stiffness and damping matrices are assembled here by hand in the six
physical coordinates (theta_a1, theta_a2, theta_b1, theta_b2, z1, z2) from the
paper's equations; scipy's generalized eigen-solver and a NumPy linear solve
give the reference frequencies, damping ratios, mode shapes, deflections and
mesh forces.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from modelgen.analyses.linear import natural_modes, static_equilibrium
from modelgen.numeric.codegen import virtual_machine
from modelgen.params import parse_assignments
from modelgen.pipeline import load_model

SEED_ROWS = ("u1", "u2", "u3", "u4", "z1", "z2")
SEED_DEFAULTS = {
    "beta_deg": 15.0, "r1": 0.1, "r2": 0.1, "J_a1": 0.09, "J_a2": 0.09, "J_b1": 0.09, "J_b2": 0.09,
    "m1": 36.0, "m2": 36.0, "k_mesh": 5e8, "k_shaft": 1e9, "k_axial": 1e9, "w": 8e-5, "T1": 100.0,
    "kappa": 0.2, "zeta": 0.05, "phase_1": 0.0, "phase_2": 0.0,
}  # Table 1 of the paper, plus w = 0.08 mm, T1 = 100 N m, kappa = 0.2 (Fig. 5) and zeta = 0.05
SEED_ASYMMETRIC = {
    **SEED_DEFAULTS, "beta_deg": 22.0, "r1": 0.08, "r2": 0.13, "J_a1": 0.07, "J_a2": 0.11, "J_b1": 0.15,
    "J_b2": 0.06, "m1": 30.0, "m2": 45.0, "k_mesh": 4.2e8, "k_shaft": 1.4e9, "k_axial": 0.8e9,
    "w": 6e-5, "T1": 150.0, "zeta": 0.03,
}


# --------------------------------------------------------------------------- hand physical model


def relative_matrix(P) -> np.ndarray:
    b = np.radians(P["beta_deg"])
    c, s, r1, r2 = np.cos(b), np.sin(b), P["r1"], P["r2"]
    return np.array([
        [r1 * c, 0, r2 * c, 0, s, -s],   # u1 (paper)
        [0, r1 * c, 0, r2 * c, -s, s],   # u2
        [r1, -r1, 0, 0, 0, 0],           # u3 = r1 (th_a1 - th_a2)
        [0, 0, r2, -r2, 0, 0],           # u4 = r2 (th_b1 - th_b2)
        [0, 0, 0, 0, 1, 0],              # z1
        [0, 0, 0, 0, 0, 1],              # z2
    ])


def element(P, name, fallback):
    return P.get(name, P[fallback])


def physical_matrices(P):
    """M, K, C in physical coordinates with every mesh in contact at mean stiffness.

    V = sum_j k_j s_j^2 / 2 over the relative coordinates s = A q, so K = A^T diag(k) A;
    the same for the dampers (c_j = 2 zeta sqrt(k_j m_eff,j), modelgen's stated convention).
    """
    A = relative_matrix(P)
    Ja1, Ja2, Jb1, Jb2, r1, r2, zeta = P["J_a1"], P["J_a2"], P["J_b1"], P["J_b2"], P["r1"], P["r2"], P["zeta"]
    k1, k2 = element(P, "k_mesh_1", "k_mesh"), element(P, "k_mesh_2", "k_mesh")
    ka, kb = element(P, "k_shaft_a", "k_shaft"), element(P, "k_shaft_b", "k_shaft")
    kz1, kz2 = element(P, "k_axial_1", "k_axial"), element(P, "k_axial_2", "k_axial")
    k = np.array([k1, k2, ka, kb, kz1, kz2])
    m_eff = np.array([
        Ja1 * Jb1 / (Ja1 * r2**2 + Jb1 * r1**2), Ja2 * Jb2 / (Ja2 * r2**2 + Jb2 * r1**2),
        Ja1 * Ja2 / ((Ja1 + Ja2) * r1**2), Jb1 * Jb2 / ((Jb1 + Jb2) * r2**2), P["m1"], P["m2"],
    ])
    c = 2 * zeta * np.sqrt(k * m_eff)
    M = np.diag([Ja1, Ja2, Jb1, Jb2, P["m1"], P["m2"]])
    return M, A.T @ np.diag(k) @ A, A.T @ np.diag(c) @ A, A, k


def hand_frequencies(P):
    M, K, _, _, _ = physical_matrices(P)
    eigenvalues, vectors = scipy.linalg.eigh(K, M)
    assert abs(eigenvalues[0]) < 1e-9 * eigenvalues[-1]  # the rigid-body rotation
    return np.sqrt(eigenvalues[1:]) / (2 * np.pi), vectors[:, 1:]


def hand_statics(P, case: str, contact=(True, True)):
    """Static deflections, the rigid rotation fixed by th_a1 = 0.

    Mesh j in positive contact: V_j = k_j (u_j - w_j)^2 / 2, so K q = Q + sum_j k_j w_j a_j.
    In negative contact (T1 < 0) u_j + w_j replaces u_j - w_j; a mesh inside its gap
    (contact[j] False) contributes nothing.
    """
    M, _, _, A, k = physical_matrices(P)
    w = np.array([element(P, "w_1", "w"), element(P, "w_2", "w")])
    k_active = k.copy()
    k_active[:2] *= np.array(contact, dtype=float)
    K = A.T @ np.diag(k_active) @ A
    sign = np.sign(P["T1"])
    Q = np.zeros(6)
    Q[0] = P["T1"]
    Q[2 if case == "I" else 3] = P["T1"] * P["r2"] / P["r1"]
    b = Q + sign * (k_active[0] * w[0] * A[0] + k_active[1] * w[1] * A[1])
    e0 = np.eye(6)[0]
    system = np.block([[K, e0[:, None]], [e0[None, :], np.zeros((1, 1))]])
    solution = np.linalg.solve(system, np.concatenate([b, [0.0]]))
    q, multiplier = solution[:6], solution[6]
    assert abs(multiplier) < 1e-9 * abs(P["T1"])  # the loads are balanced: no reaction needed
    s = A @ q
    for j in range(2):  # the assumed contact pattern is the actual one
        assert (sign * s[j] > w[j]) if contact[j] else (abs(s[j]) < w[j])
    forces = np.where(contact, k[:2] * (s[:2] - sign * w), 0.0)
    return dict(zip(SEED_ROWS, s)), forces


def analyse(model, values=None):
    mean, linear = virtual_machine(model.mean_casadi), virtual_machine(model.linear_casadi)
    assert model.mean_casadi.parameter_names == model.linear_casadi.parameter_names
    p = model.mean_casadi.parameter_vector(0.0, values)
    return mean, linear, p


def modes_of(model, values=None):
    _, linear, p = analyse(model, values)
    return natural_modes(linear, p, rigid_body_modes=len(model.reduced.rigid_body_modes))


def statics_of(model, values=None):
    mean, linear, p = analyse(model, values)
    return static_equilibrium(mean, linear, p)


# --------------------------------------------------------------------------- seed: natural modes


@pytest.mark.parametrize("values", [SEED_DEFAULTS, SEED_ASYMMETRIC], ids=["table1", "asymmetric"])
def test_seed_frequencies_equal_physical_eigen_analysis(seed_case_1, values):
    modes = modes_of(seed_case_1, values)
    expected, _ = hand_frequencies(values)
    assert modes.frequencies_hz.shape == (5,)
    assert np.allclose(np.sort(modes.frequencies_hz), expected, rtol=1e-9, atol=0)


def test_seed_case_II_has_the_same_modes(seed_case_1, seed_case_2):
    expected, _ = hand_frequencies(SEED_ASYMMETRIC)
    assert np.allclose(np.sort(modes_of(seed_case_2, SEED_ASYMMETRIC).frequencies_hz), expected, rtol=1e-9)


def test_seed_damping_ratios_equal_physical_state_space_analysis(seed_case_1):
    P = SEED_ASYMMETRIC
    M, K, C, _, _ = physical_matrices(P)
    Minv = np.linalg.inv(M)
    state = np.block([[np.zeros((6, 6)), np.eye(6)], [-Minv @ K, -Minv @ C]])
    eigenvalues = np.linalg.eigvals(state)
    scale = np.abs(eigenvalues).max()
    oscillatory = eigenvalues[(eigenvalues.imag > 0) & (np.abs(eigenvalues) > 1e-6 * scale)]
    oscillatory = oscillatory[np.argsort(np.abs(oscillatory))]
    assert len(oscillatory) == 5
    expected = -oscillatory.real / np.abs(oscillatory)
    modes = modes_of(seed_case_1, P)
    assert np.allclose(modes.damping_ratios, expected, rtol=1e-7, atol=1e-10)


def test_seed_mode_shapes_equal_physical_eigenvectors(seed_case_1):
    P = SEED_ASYMMETRIC
    frequencies, vectors = hand_frequencies(P)
    assert np.all(np.diff(frequencies) > 1e-3 * frequencies[1:])  # distinct, so shapes are unique
    modes = modes_of(seed_case_1, P)
    order = np.argsort(modes.frequencies_hz)
    A = relative_matrix(P)
    rows = [SEED_ROWS.index(name) for name in modes.coordinate_names]
    assert sorted(modes.coordinate_names) == sorted(SEED_ROWS)
    for k in range(5):
        shape = (A @ vectors[:, k])[rows]
        shape = shape / shape[np.argmax(np.abs(shape))]
        assert np.allclose(modes.shapes[order[k]], shape, atol=1e-7)


@pytest.mark.parametrize("fixture, n_modes", [("seed_case_1", 5), ("helical_pair", 3)])
def test_axial_in_phase_mode(request, fixture, n_modes):
    """z1 = z2 with no rotation leaves every mesh deflection unchanged: f = sqrt(k_z/m)/(2 pi)."""
    model = request.getfixturevalue(fixture)
    modes = modes_of(model)
    assert len(modes.frequencies_hz) == n_modes
    expected = np.sqrt(1e9 / 36.0) / (2 * np.pi)
    match = np.flatnonzero(np.isclose(modes.frequencies_hz, expected, rtol=1e-9))
    assert len(match) == 1
    shape = dict(zip(modes.coordinate_names, modes.shapes[match[0]]))
    assert shape["z1"] == pytest.approx(1.0, abs=1e-9) and shape["z2"] == pytest.approx(1.0, abs=1e-9)
    assert all(abs(v) < 1e-7 for name, v in shape.items() if name not in ("z1", "z2"))


def test_helical_pair_frequencies_equal_physical_eigen_analysis(helical_pair):
    values = {"beta_deg": 25.0, "r1": 0.06, "r2": 0.14, "J1": 0.04, "J2": 0.2, "m1": 20.0, "m2": 50.0,
              "k_mesh": 6e8, "k_axial": 7e8}
    b = np.radians(values["beta_deg"])
    a = np.array([np.cos(b) * values["r1"], np.cos(b) * values["r2"], np.sin(b), -np.sin(b)])
    K = values["k_mesh"] * np.outer(a, a) + values["k_axial"] * np.diag([0, 0, 1, 1])
    M = np.diag([values["J1"], values["J2"], values["m1"], values["m2"]])
    eigenvalues = scipy.linalg.eigh(K, M, eigvals_only=True)
    assert abs(eigenvalues[0]) < 1e-9 * eigenvalues[-1]
    expected = np.sqrt(eigenvalues[1:]) / (2 * np.pi)
    assert np.allclose(np.sort(modes_of(helical_pair, values).frequencies_hz), expected, rtol=1e-9)


# --------------------------------------------------------------------------- one-DOF closed forms


def test_spur_pair_natural_frequency_and_damping(spur_pair):
    """u'' + (c/m_e) u' + (k/m_e) u = ...: f = sqrt(k/m_e)/(2 pi), damping ratio zeta."""
    values = {"r1": 0.07, "r2": 0.12, "J1": 0.05, "J2": 0.2, "k_mesh": 3e8, "zeta": 0.08}
    m_e = 0.05 * 0.2 / (0.05 * 0.12**2 + 0.2 * 0.07**2)
    modes = modes_of(spur_pair, values)
    assert modes.frequencies_hz == pytest.approx([np.sqrt(3e8 / m_e) / (2 * np.pi)], rel=1e-12)
    assert modes.damping_ratios == pytest.approx([0.08], rel=1e-10)
    m_e = 0.09 * 0.09 / (0.09 * 0.1**2 + 0.09 * 0.1**2)  # defaults
    assert modes_of(spur_pair).frequencies_hz == pytest.approx([np.sqrt(5e8 / m_e) / (2 * np.pi)], rel=1e-12)


@pytest.mark.parametrize("fixture", ["duffing", "clearance"])
def test_textbook_oscillators_have_unit_natural_frequency(request, fixture):
    """x'' + 2 zeta x' + x (+ ...) = ...: omega_n = 1 rad/s, damping ratio zeta."""
    model = request.getfixturevalue(fixture)
    modes = modes_of(model, {"zeta": 0.07})
    assert modes.frequencies_hz == pytest.approx([1 / (2 * np.pi)], rel=1e-12)
    assert modes.damping_ratios == pytest.approx([0.07], rel=1e-10)


# --------------------------------------------------------------------------- seed: statics


@pytest.mark.parametrize("values", [SEED_DEFAULTS, SEED_ASYMMETRIC], ids=["table1", "asymmetric"])
def test_case_II_shares_the_load_equally(seed_case_2, values):
    """Input a1, load b2: both paths are one mesh and one shaft in series, so by symmetry
    F1 = F2 (and the axial forces F sin(beta) cancel)."""
    result = statics_of(seed_case_2, values)
    assert result.mesh_names == ("u1", "u2")
    assert result.load_share[0] == pytest.approx(0.5, abs=1e-9)
    assert result.load_share[1] == pytest.approx(0.5, abs=1e-9)
    _, forces = hand_statics(values, "II")
    assert forces[0] / forces.sum() == pytest.approx(0.5, abs=1e-12)  # the hand solution agrees


@pytest.mark.parametrize("fixture", ["seed_case_1", "seed_case_2"])
@pytest.mark.parametrize("values", [SEED_DEFAULTS, SEED_ASYMMETRIC], ids=["table1", "asymmetric"])
def test_total_static_mesh_force_balances_the_input_torque(request, fixture, values):
    """Moment balance of shaft a (gears a1 + a2): T1 = r1 cos(beta) (F1 + F2)."""
    result = statics_of(request.getfixturevalue(fixture), values)
    total = values["T1"] / (values["r1"] * np.cos(np.radians(values["beta_deg"])))
    assert sum(result.mesh_force_n) == pytest.approx(total, rel=1e-9)
    assert result.nominal_mesh_force_n == pytest.approx(total / 2, rel=1e-9)


@pytest.mark.parametrize("fixture, case", [("seed_case_1", "I"), ("seed_case_2", "II")])
@pytest.mark.parametrize("values", [
    SEED_DEFAULTS, SEED_ASYMMETRIC, {**SEED_ASYMMETRIC, "T1": -80.0},
], ids=["table1", "asymmetric", "reversed-torque"])
def test_static_solution_equals_hand_statics(request, fixture, case, values):
    result = statics_of(request.getfixturevalue(fixture), values)
    deflections, forces = hand_statics(values, case)
    assert np.allclose(result.mesh_force_n, forces, rtol=1e-9)
    assert result.load_share[0] == pytest.approx(forces[0] / forces.sum(), abs=1e-9)
    scale = max(abs(v) for v in deflections.values())
    for name in SEED_ROWS:
        assert result.coordinates[name] == pytest.approx(deflections[name], rel=1e-9, abs=1e-9 * scale)


def test_mesh_with_a_larger_backlash_stays_in_its_gap():
    """w_2 = 1 mm: mesh 2 never closes under the static load, so mesh 1 carries everything,
    F1 = T1 / (r1 cos(beta)), and the shafts are not twisted."""
    model = load_model("double-mesh-helical", {"w_2": "1e-3"})
    P = {**SEED_DEFAULTS, "w_1": 8e-5, "w_2": 1e-3}
    result = statics_of(model)
    deflections, forces = hand_statics(P, "I", contact=(True, False))
    assert forces[0] == pytest.approx(100.0 / (0.1 * np.cos(np.radians(15.0))), rel=1e-12)
    assert result.mesh_force_n == pytest.approx(tuple(forces), rel=1e-9, abs=1e-9)
    assert result.load_share == pytest.approx((1.0, 0.0), abs=1e-12)
    for name in SEED_ROWS:
        assert result.coordinates[name] == pytest.approx(deflections[name], rel=1e-9, abs=1e-15)


def test_case_I_shares_the_load_unequally(seed_case_1):
    """Mesh 2 carries load through two shafts in series, so mesh 1 takes more (paper, Section 4.3)."""
    result = statics_of(seed_case_1)
    _, forces = hand_statics(SEED_DEFAULTS, "I")
    assert result.load_share[0] > 0.5
    assert result.load_share[0] == pytest.approx(forces[0] / forces.sum(), abs=1e-9)


# --------------------------------------------------------------------------- textbook statics


@pytest.mark.parametrize("Fm", [0.1, 0.35, -0.25])
def test_clearance_oscillator_static_deflection(clearance, Fm):
    """Mean equation f(x) = Fm with gap 1, unit stiffness: x = Fm + sign(Fm)."""
    result = statics_of(clearance, {"Fm": Fm, "Fa": 0.6, "kappa": 0.4})
    assert result.state == pytest.approx([Fm + np.sign(Fm)], rel=1e-12)
    assert result.coordinates["x"] == pytest.approx(Fm + np.sign(Fm), rel=1e-12)


@pytest.mark.parametrize("F", [0.3, 4.0])
def test_duffing_static_deflection_is_zero(duffing, F):
    """x + gamma x^3 = <F cos(Omega t)> = 0 has the single real root x = 0 for gamma > 0."""
    result = statics_of(duffing, {"F": F, "gamma": 0.5})
    assert result.state == pytest.approx([0.0], abs=1e-14)


def test_spur_pair_static_mesh_force():
    """Moment balance on the pinion: k (u - w) = T1 / r1, so u = w + T1 / (r1 k)."""
    model = load_model("spur-pair")
    result = statics_of(model, {"T1": 60.0, "r1": 0.08, "k_mesh": 4e8, "w": 5e-5})
    assert result.mesh_force_n == pytest.approx((60.0 / 0.08,), rel=1e-10)
    assert result.coordinates["u1"] == pytest.approx(5e-5 + 60.0 / (0.08 * 4e8), rel=1e-10)


# --------------------------------------------------------------------------- --set style overrides


def test_spur_pair_override_moves_the_frequency_as_sqrt_k():
    overrides = parse_assignments(["k_mesh=1e9", "J1=0.05", "r2=0.12"])
    model = load_model("spur-pair", overrides)
    m_e = 0.05 * 0.09 / (0.05 * 0.12**2 + 0.09 * 0.1**2)
    assert modes_of(model).frequencies_hz == pytest.approx([np.sqrt(1e9 / m_e) / (2 * np.pi)], rel=1e-12)


def test_seed_stiffness_override_scales_every_frequency(seed_case_1):
    """Every stiffness times 4 (inertia unchanged): K -> 4 K, so each frequency doubles."""
    stiff = load_model("double-mesh-helical", parse_assignments(["k_mesh=2e9", "k_shaft=4e9", "k_axial=4e9"]))
    base = np.sort(modes_of(seed_case_1).frequencies_hz)
    scaled = np.sort(modes_of(stiff).frequencies_hz)
    assert np.allclose(scaled, 2 * base, rtol=1e-9)
    expected, _ = hand_frequencies({**SEED_DEFAULTS, "k_mesh": 2e9, "k_shaft": 4e9, "k_axial": 4e9})
    assert np.allclose(scaled, expected, rtol=1e-9)
    # and the axial in-phase mode sits at sqrt(4e9 / 36) / (2 pi)
    assert np.any(np.isclose(scaled, np.sqrt(4e9 / 36.0) / (2 * np.pi), rtol=1e-9))
