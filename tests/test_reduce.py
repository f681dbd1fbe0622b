"""Reduction to relative coordinates, checked against hand-built physical-coordinate models.

The physical models here are written in NumPy directly from the paper's six
governing equations (and the textbook equations of a gear pair); modelgen's
reduced equations, evaluated with the CasADi virtual machine, must reproduce
y'' = A_y q'' with q'' = M^-1 F(q, q') at random physical states.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from modelgen.numeric.casadi_model import build_casadi_model
from modelgen.numeric.codegen import virtual_machine
from modelgen.pipeline import load_model
from modelgen.symbolic.functions import Backlash, BacklashEnergy, Contact
from modelgen.symbolic.reduce import time_averaged


def dead_zone(u, w):
    """Paper eq. (2)."""
    return np.where(u > w, u - w, np.where(u < -w, u + w, 0.0))


MODULES = {"Backlash": dead_zone}


# --------------------------------------------------------------------------- hand physical models


def seed_relative_matrix(P) -> np.ndarray:
    """Rows u1, u2, u3, u4, z1, z2 of the paper's definitions; columns theta_a1, a2, b1, b2, z1, z2."""
    b = np.radians(P["beta_deg"])
    c, s, r1, r2 = np.cos(b), np.sin(b), P["r1"], P["r2"]
    return np.array([
        [r1 * c, 0, r2 * c, 0, s, -s],
        [0, r1 * c, 0, r2 * c, -s, s],
        [r1, -r1, 0, 0, 0, 0],
        [0, 0, r2, -r2, 0, 0],
        [0, 0, 0, 0, 1, 0],
        [0, 0, 0, 0, 0, 1],
    ])


SEED_ROWS = ("u1", "u2", "u3", "u4", "z1", "z2")


def seed_accelerations(P, case: str, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """q'' of the paper's six equations, viscous mesh damping c_i u_i', mean + sine stiffness."""
    b = np.radians(P["beta_deg"])
    c, s = np.cos(b), np.sin(b)
    th, om = q[:4], qd[:4]
    z1, z2, v1, v2 = q[4], q[5], qd[4], qd[5]
    Ja1, Ja2, Jb1, Jb2 = P["J_a1"], P["J_a2"], P["J_b1"], P["J_b2"]
    r1, r2, k, ks, kz, w, zeta = P["r1"], P["r2"], P["k_mesh"], P["k_shaft"], P["k_axial"], P["w"], P["zeta"]
    u1 = th[0] * r1 * c + th[2] * r2 * c + z1 * s - z2 * s
    u2 = th[1] * r1 * c + th[3] * r2 * c - z1 * s + z2 * s
    u1d = om[0] * r1 * c + om[2] * r2 * c + v1 * s - v2 * s
    u2d = om[1] * r1 * c + om[3] * r2 * c - v1 * s + v2 * s
    k1 = k * (1 + P["kappa"] * np.sin(P["Omega"] * t + P["phase_1"]))
    k2 = k * (1 + P["kappa"] * np.sin(P["Omega"] * t + P["phase_2"]))
    c1 = 2 * zeta * np.sqrt(k * Ja1 * Jb1 / (Ja1 * r2**2 + Jb1 * r1**2))
    c2 = 2 * zeta * np.sqrt(k * Ja2 * Jb2 / (Ja2 * r2**2 + Jb2 * r1**2))
    ku1, ku2 = ks * r1**2, ks * r2**2
    cu1 = 2 * zeta * np.sqrt(ks * Ja1 * Ja2 / ((Ja1 + Ja2) * r1**2)) * r1**2
    cu2 = 2 * zeta * np.sqrt(ks * Jb1 * Jb2 / ((Jb1 + Jb2) * r2**2)) * r2**2
    cz1, cz2 = 2 * zeta * np.sqrt(kz * P["m1"]), 2 * zeta * np.sqrt(kz * P["m2"])
    F1 = c1 * u1d + k1 * dead_zone(u1, w)
    F2 = c2 * u2d + k2 * dead_zone(u2, w)
    T1, T2 = P["T1"], P["T1"] * r2 / r1
    return np.array([
        (T1 - cu1 * (om[0] - om[1]) - ku1 * (th[0] - th[1]) - r1 * F1 * c) / Ja1,
        (+cu1 * (om[0] - om[1]) + ku1 * (th[0] - th[1]) - r1 * F2 * c) / Ja2,
        ((T2 if case == "I" else 0) - cu2 * (om[2] - om[3]) - ku2 * (th[2] - th[3]) - r2 * F1 * c) / Jb1,
        ((0 if case == "I" else T2) + cu2 * (om[2] - om[3]) + ku2 * (th[2] - th[3]) - r2 * F2 * c) / Jb2,
        (-cz1 * v1 - kz * z1 - F1 * s + F2 * s) / P["m1"],
        (-cz2 * v2 - kz * z2 + F1 * s - F2 * s) / P["m2"],
    ])


def random_seed_parameters(rng) -> dict[str, float]:
    return {
        "beta_deg": rng.uniform(5, 35), "r1": rng.uniform(0.05, 0.15), "r2": rng.uniform(0.05, 0.15),
        "J_a1": rng.uniform(0.05, 0.15), "J_a2": rng.uniform(0.05, 0.15),
        "J_b1": rng.uniform(0.05, 0.15), "J_b2": rng.uniform(0.05, 0.15),
        "m1": rng.uniform(20, 50), "m2": rng.uniform(20, 50), "k_mesh": rng.uniform(3e8, 7e8),
        "k_shaft": rng.uniform(5e8, 2e9), "k_axial": rng.uniform(5e8, 2e9), "w": rng.uniform(5e-5, 1e-4),
        "T1": rng.uniform(-200, 200), "kappa": rng.uniform(0, 0.5), "zeta": rng.uniform(0.01, 0.1),
        "phase_1": rng.uniform(0, 6), "phase_2": rng.uniform(0, 6), "Omega": rng.uniform(100, 2e4),
    }


def random_seed_state(rng, P):
    """Physical state whose mesh deflections are of the order of the backlash."""
    scale = 2 * P["w"]
    q = np.concatenate([rng.normal(size=2) * scale / P["r1"], rng.normal(size=2) * scale / P["r2"],
                        rng.normal(size=2) * scale])
    qd = np.concatenate([rng.normal(size=4), rng.normal(size=2) * 0.1])
    return q, qd


def parameter_vector(casadi_model, values: dict[str, float]) -> np.ndarray:
    names = casadi_model.parameter_names
    missing = [n for n in names if n not in values]
    assert not missing, missing
    return np.array([values[n] for n in names], dtype=float)


def numeric(expr, values: dict[str, float]) -> float:
    expr = sp.sympify(expr)
    symbols = sorted(expr.free_symbols, key=lambda s: s.name)
    return float(sp.lambdify(symbols, expr, modules=[MODULES, "numpy"])(*[values[s.name] for s in symbols]))


# --------------------------------------------------------------------------- seed model structure


def test_seed_has_six_relative_coordinates_of_rank_five(seed_case_1):
    reduced = seed_case_1.reduced
    assert len(seed_case_1.spec.coordinates) == 6
    assert sorted(c.name for c in seed_case_1.spec.relative_coordinates) == sorted(SEED_ROWS)
    assert reduced.coordinate_rank == 5
    assert reduced.dimension() == 5
    assert seed_case_1.casadi.n_states == 10
    P = random_seed_parameters(np.random.default_rng(0))
    assert np.linalg.matrix_rank(seed_relative_matrix(P)) == 5


def test_seed_relative_coordinates_match_the_papers_definitions(seed_case_1):
    rng = np.random.default_rng(1)
    spec = seed_case_1.spec
    names = [q.name for q in spec.coordinates]
    assert names == ["theta_a1", "theta_a2", "theta_b1", "theta_b2", "z_1", "z_2"]
    for _ in range(5):
        P = random_seed_parameters(rng)
        q, _ = random_seed_state(rng, P)
        values = {**P, **dict(zip(names, q))}
        hand = dict(zip(SEED_ROWS, seed_relative_matrix(P) @ q))
        for item in spec.relative_coordinates:
            assert numeric(item.expr, values) == pytest.approx(hand[item.name], rel=1e-12, abs=1e-18)


def test_seed_has_one_rigid_body_mode(seed_case_1):
    modes = seed_case_1.reduced.rigid_body_modes
    assert len(modes) == 1
    rng = np.random.default_rng(2)
    for _ in range(3):
        P = random_seed_parameters(rng)
        A = seed_relative_matrix(P)
        mode = np.array([numeric(e, P) for e in modes[0]])
        expected = np.array([1.0, 1.0, -P["r1"] / P["r2"], -P["r1"] / P["r2"], 0.0, 0.0])
        assert np.allclose(A @ expected, 0, atol=1e-14)  # the hand mode is rigid
        # modelgen's mode is parallel to it and spans the null space of A
        assert np.allclose(mode / mode[0], expected, rtol=1e-12, atol=1e-14)
        null = scipy.linalg.null_space(A)
        assert null.shape[1] == 1
        assert abs(abs(null[:, 0] @ mode) - np.linalg.norm(mode)) < 1e-12 * np.linalg.norm(mode)


@pytest.mark.parametrize("fixture", ["seed_case_1", "seed_case_2"])
def test_seed_dependency_is_the_hand_derived_one(request, fixture):
    """u1 - u2 = cos(b) (u3 + u4) + 2 sin(b) (z1 - z2), from the definitions:
    u1 - u2 = cos(b) [r1 (th_a1 - th_a2) + r2 (th_b1 - th_b2)] + 2 sin(b) (z1 - z2)."""
    reduced = request.getfixturevalue(fixture).reduced
    assert len(reduced.dependencies) == 1
    dependency = reduced.dependencies[0]
    independent = set(reduced.state_names)
    assert dependency.coordinate in SEED_ROWS and dependency.coordinate not in independent
    assert {s.name for s in dependency.expression.free_symbols} <= independent | {"beta_deg"}
    rng = np.random.default_rng(3)
    for _ in range(10):
        P = random_seed_parameters(rng)
        q, _ = random_seed_state(rng, P)
        s = dict(zip(SEED_ROWS, seed_relative_matrix(P) @ q))
        b = np.radians(P["beta_deg"])
        # the hand relation holds for the hand definitions ...
        lhs = s["u1"] - s["u2"]
        rhs = np.cos(b) * (s["u3"] + s["u4"]) + 2 * np.sin(b) * (s["z1"] - s["z2"])
        assert lhs == pytest.approx(rhs, rel=1e-12, abs=1e-18)
        # ... and modelgen's stated dependency gives the dependent coordinate from the others
        got = numeric(dependency.expression, {**P, **s})
        assert got == pytest.approx(s[dependency.coordinate], rel=1e-10, abs=1e-16)


def test_seed_dependency_equation_text(seed_case_1):
    """The printed dependency states the hand relation: its right-hand side, parsed back from the text, gives the
    dependent coordinate of the paper's definitions from the independent ones at random states."""
    dependency = seed_case_1.reduced.dependencies[0]
    lhs, rhs = dependency.equation().split(" = ", 1)
    assert lhs == dependency.coordinate
    printed = sp.sympify(rhs)
    rng = np.random.default_rng(12)
    for _ in range(5):
        P = random_seed_parameters(rng)
        q, _ = random_seed_state(rng, P)
        s = dict(zip(SEED_ROWS, seed_relative_matrix(P) @ q))
        assert numeric(printed, {**P, **s}) == pytest.approx(s[lhs], rel=1e-10, abs=1e-16)


# --------------------------------------------------------------------------- seed reduced dynamics


@pytest.mark.parametrize("fixture, case", [("seed_case_1", "I"), ("seed_case_2", "II")])
def test_seed_reduced_accelerations_equal_projected_physical_ones(request, fixture, case):
    model = request.getfixturevalue(fixture)
    vm = virtual_machine(model.casadi)
    states = model.reduced.state_names
    n = len(states)
    rng = np.random.default_rng(4 + (case == "II"))
    in_gap = 0
    for _ in range(20):
        P = random_seed_parameters(rng)
        q, qd = random_seed_state(rng, P)
        t = rng.uniform(0, 1e-2)
        A = seed_relative_matrix(P)
        rows = [SEED_ROWS.index(name) for name in states]
        Ay = A[rows]
        expected = Ay @ seed_accelerations(P, case, t, q, qd)
        x = np.concatenate([Ay @ q, Ay @ qd])
        got = vm.evaluate("rhs", t, x, parameter_vector(model.casadi, P), form="si").ravel()
        assert np.allclose(got[:n], Ay @ qd, rtol=1e-14, atol=0)
        assert np.allclose(got[n:], expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
        in_gap += np.any(np.abs((A @ q)[:2]) < P["w"])
    assert in_gap > 2


def test_seed_reduced_outputs_reconstruct_the_dependent_coordinate(seed_case_1):
    vm = virtual_machine(seed_case_1.casadi)
    names = [o.name for o in seed_case_1.casadi.outputs]
    states = seed_case_1.reduced.state_names
    rng = np.random.default_rng(6)
    P = random_seed_parameters(rng)
    q, qd = random_seed_state(rng, P)
    A = seed_relative_matrix(P)
    Ay = A[[SEED_ROWS.index(s) for s in states]]
    out = vm.evaluate("outputs", 0.0, np.concatenate([Ay @ q, Ay @ qd]),
                      parameter_vector(seed_case_1.casadi, P), form="si").ravel()
    for row, name in enumerate(SEED_ROWS):
        assert out[names.index(name)] == pytest.approx((A @ q)[row], rel=1e-10, abs=1e-16)
        assert out[names.index(f"{name}_dot")] == pytest.approx((A @ qd)[row], rel=1e-10, abs=1e-14)
    # elastic mesh forces k(t) f(u) at t = 0
    for name, row, phase in (("Fe_u1", 0, "phase_1"), ("Fe_u2", 1, "phase_2")):
        k0 = P["k_mesh"] * (1 + P["kappa"] * np.sin(P[phase]))
        assert out[names.index(name)] == pytest.approx(k0 * dead_zone((A @ q)[row], P["w"]), rel=1e-10, abs=1e-9)


def test_scaled_form_is_the_papers_dimensionless_form(seed_case_1):
    """tau = omega_h t, x = u / w1, omega_h = sqrt(k_a / (2 m_a1)) with m_a1 = J_a1 / r1^2."""
    vm = virtual_machine(seed_case_1.casadi)
    rng = np.random.default_rng(7)
    P = random_seed_parameters(rng)
    p = parameter_vector(seed_case_1.casadi, P)
    omega_h = np.sqrt(P["k_mesh"] / (2 * P["J_a1"] / P["r1"] ** 2))
    L = P["w"]
    assert vm.scales(p) == pytest.approx((omega_h, L), rel=1e-13)
    n = seed_case_1.casadi.n_dof
    x_bar = rng.normal(size=2 * n) * 2
    tau = rng.uniform(0, 50)
    p_bar = p.copy()
    p_bar[0] = P["Omega"] / omega_h
    scaled = vm.evaluate("rhs", tau, x_bar, p_bar).ravel()
    x_si = np.concatenate([x_bar[:n] * L, x_bar[n:] * L * omega_h])
    si = vm.evaluate("rhs", tau / omega_h, x_si, p, form="si").ravel()
    expected = np.concatenate([si[:n] / (L * omega_h), si[n:] / (L * omega_h**2)])
    assert np.allclose(scaled, expected, rtol=1e-10, atol=1e-10 * np.abs(expected).max())


# --------------------------------------------------------------------------- one-mesh models


def spur_parameters(rng):
    return {"r1": rng.uniform(0.05, 0.15), "r2": rng.uniform(0.05, 0.15), "J1": rng.uniform(0.05, 0.15),
            "J2": rng.uniform(0.05, 0.15), "k_mesh": rng.uniform(3e8, 7e8), "w": rng.uniform(5e-5, 1e-4),
            "T1": rng.uniform(-200, 200), "kappa": rng.uniform(0, 0.5), "phase": rng.uniform(0, 6),
            "zeta": rng.uniform(0.01, 0.1), "Omega": rng.uniform(100, 2e4)}


def test_spur_pair_is_the_single_dof_clearance_oscillator(spur_pair):
    """Hand derivation: J1 th1'' = T1 - r1 F, J2 th2'' = T1 r2/r1 - r2 F, u = r1 th1 + r2 th2
    => u'' = (T1/r1 - k(t) f(u) - c u') / m_e, 1/m_e = r1^2/J1 + r2^2/J2, c = 2 zeta sqrt(k m_e)."""
    reduced = spur_pair.reduced
    assert reduced.state_names == ("u1",)
    assert reduced.dependencies == ()
    assert spur_pair.casadi.n_states == 2
    vm = virtual_machine(spur_pair.casadi)
    rng = np.random.default_rng(8)
    for _ in range(20):
        P = spur_parameters(rng)
        m_e = P["J1"] * P["J2"] / (P["J1"] * P["r2"] ** 2 + P["J2"] * P["r1"] ** 2)
        c = 2 * P["zeta"] * np.sqrt(P["k_mesh"] * m_e)
        t = rng.uniform(0, 1e-2)
        u, ud = rng.normal() * 2 * P["w"], rng.normal()
        k_t = P["k_mesh"] * (1 + P["kappa"] * np.sin(P["Omega"] * t + P["phase"]))
        expected = (P["T1"] / P["r1"] - k_t * dead_zone(u, P["w"]) - c * ud) / m_e
        got = vm.evaluate("rhs", t, [u, ud], parameter_vector(spur_pair.casadi, P), form="si").ravel()
        assert got[0] == pytest.approx(ud, rel=1e-15)
        assert got[1] == pytest.approx(expected, rel=1e-10, abs=1e-10 * abs(P["T1"] / P["r1"] / m_e))


def test_spur_pair_rigid_body_mode(spur_pair):
    (mode,) = spur_pair.reduced.rigid_body_modes
    P = {"r1": 0.07, "r2": 0.13}
    values = np.array([numeric(e, P) for e in mode])
    # u = r1 th1 + r2 th2 = 0 along (1, -r1/r2)
    assert values / values[0] == pytest.approx([1.0, -0.07 / 0.13], rel=1e-13)


def helical_pair_accelerations(P, t, q, qd):
    """Hand equations of a helical pair (p right hand), coordinates (th_p, th_g, z1, z2)."""
    b = np.radians(P["beta_deg"])
    c, s = np.cos(b), np.sin(b)
    r1, r2, J1, J2, m1, m2 = P["r1"], P["r2"], P["J1"], P["J2"], P["m1"], P["m2"]
    u = c * (r1 * q[0] + r2 * q[1]) + s * (q[2] - q[3])
    ud = c * (r1 * qd[0] + r2 * qd[1]) + s * (qd[2] - qd[3])
    m_e = J1 * J2 / (J1 * r2**2 + J2 * r1**2)
    k_t = P["k_mesh"] * (1 + P["kappa"] * np.sin(P["Omega"] * t + P["phase"]))
    F = k_t * dead_zone(u, P["w"]) + 2 * P["zeta"] * np.sqrt(P["k_mesh"] * m_e) * ud
    ka = P["k_axial"]
    return np.array([
        (P["T1"] - r1 * c * F) / J1,
        (P["T1"] * r2 / r1 - r2 * c * F) / J2,
        (-s * F - ka * q[2] - 2 * P["zeta"] * np.sqrt(ka * m1) * qd[2]) / m1,
        (s * F - ka * q[3] - 2 * P["zeta"] * np.sqrt(ka * m2) * qd[3]) / m2,
    ]), (u, ud)


def test_helical_pair_states_and_reduced_dynamics(helical_pair):
    reduced = helical_pair.reduced
    assert reduced.state_names == ("u1", "z1", "z2")
    assert reduced.dependencies == ()
    assert reduced.coordinate_rank == 3
    assert len(reduced.rigid_body_modes) == 1
    assert helical_pair.casadi.n_states == 6
    vm = virtual_machine(helical_pair.casadi)
    rng = np.random.default_rng(9)
    for _ in range(15):
        P = {**spur_parameters(rng), "beta_deg": rng.uniform(5, 35), "m1": rng.uniform(20, 50),
             "m2": rng.uniform(20, 50), "k_axial": rng.uniform(5e8, 2e9)}
        q = np.concatenate([rng.normal(size=2) * 2 * P["w"] / 0.1, rng.normal(size=2) * 2 * P["w"]])
        qd = rng.normal(size=4)
        t = rng.uniform(0, 1e-2)
        qdd, (u, ud) = helical_pair_accelerations(P, t, q, qd)
        b = np.radians(P["beta_deg"])
        Ay = np.array([[np.cos(b) * P["r1"], np.cos(b) * P["r2"], np.sin(b), -np.sin(b)],
                       [0, 0, 1, 0], [0, 0, 0, 1]])
        x = np.concatenate([Ay @ q, Ay @ qd])
        assert x[0] == pytest.approx(u) and x[3] == pytest.approx(ud)
        got = vm.evaluate("rhs", t, x, parameter_vector(helical_pair.casadi, P), form="si").ravel()
        expected = Ay @ qdd
        assert np.allclose(got[3:], expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


# --------------------------------------------------------------------------- time averaging


def _expanded(reduced):
    definitions = dict(reduced.spec.definitions)
    return [sp.sympify(a).xreplace(definitions) for a in reduced.accelerations]


@pytest.mark.parametrize("fixture", ["seed_case_1", "spur_pair", "clearance", "duffing"])
def test_time_averaged_has_no_time_dependence(request, fixture):
    reduced = request.getfixturevalue(fixture).reduced
    t = reduced.spec.time
    assert any(a.has(t) for a in _expanded(reduced))  # the full model does depend on time
    for contact in (False, True):
        averaged = time_averaged(reduced, contact_everywhere=contact)
        assert averaged.states == reduced.states
        for a in _expanded(averaged):
            assert not a.has(t)
        assert not any(sp.sympify(o.expr).xreplace(dict(averaged.spec.definitions)).has(t)
                       for o in averaged.outputs)


def test_time_averaged_in_contact_is_linear(seed_case_1):
    averaged = time_averaged(seed_case_1.reduced, contact_everywhere=True)
    variables = averaged.states + averaged.rates
    for a in _expanded(averaged):
        assert not a.has(Backlash, BacklashEnergy, Contact)
        for v in variables:
            assert not sp.diff(a, v).has(*variables)


def _period_average(vm, x, p, omega, samples=64):
    times = (np.arange(samples) + 0.37) * (2 * np.pi / omega) / samples
    return np.mean([vm.evaluate("rhs", t, x, p, form="si").ravel() for t in times], axis=0)


def test_time_averaged_equals_numerical_period_average_seed(seed_case_1):
    full = virtual_machine(seed_case_1.casadi)
    mean = virtual_machine(seed_case_1.mean_casadi)
    rng = np.random.default_rng(10)
    n = seed_case_1.casadi.n_dof
    for _ in range(3):
        P = random_seed_parameters(rng)
        p = parameter_vector(seed_case_1.casadi, P)
        x = np.concatenate([rng.normal(size=n) * 2 * P["w"], rng.normal(size=n) * 0.1])
        expected = _period_average(full, x, p, P["Omega"])
        got = mean.evaluate("rhs", 0.0, x, p, form="si").ravel()
        assert np.allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_time_averaged_square_stiffness_equals_numerical_period_average():
    model = load_model("spur-pair", {"stiffness": "square", "n_fourier": 3, "kappa": 0.4})
    full = virtual_machine(model.casadi)
    mean = virtual_machine(build_casadi_model(time_averaged(model.reduced), "spur-square-mean"))
    rng = np.random.default_rng(11)
    for _ in range(5):
        P = spur_parameters(rng)
        p = parameter_vector(model.casadi, P)
        x = np.array([rng.normal() * 2 * P["w"], rng.normal()])
        expected = _period_average(full, x, p, P["Omega"])
        got = mean.evaluate("rhs", 0.0, x, p, form="si").ravel()
        assert np.allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
        # and the mean is the mean-stiffness clearance oscillator
        m_e = P["J1"] * P["J2"] / (P["J1"] * P["r2"] ** 2 + P["J2"] * P["r1"] ** 2)
        c = 2 * P["zeta"] * np.sqrt(P["k_mesh"] * m_e)
        hand = (P["T1"] / P["r1"] - P["k_mesh"] * dead_zone(x[0], P["w"]) - c * x[1]) / m_e
        assert got[1] == pytest.approx(hand, rel=1e-9, abs=1e-9 * abs(P["T1"] / P["r1"] / m_e))


def test_time_averaged_textbook_forcing(clearance, duffing):
    """Period averages: Fm + Fa cos(Omega t) -> Fm, (1 + kappa sin) f(x) -> f(x), F cos(Omega t) -> 0."""
    c_mean = virtual_machine(clearance.mean_casadi)
    p = clearance.mean_casadi.parameter_vector(3.0, {"zeta": 0.05, "Fm": 0.2, "Fa": 0.7, "kappa": 0.5})
    for x, v in ((2.5, 0.3), (0.4, -1.0), (-1.7, 0.0)):
        got = c_mean.evaluate("rhs", 0.9, [x, v], p, form="si").ravel()[1]
        assert got == pytest.approx(0.2 - 2 * 0.05 * v - dead_zone(x, 1.0), rel=1e-13, abs=1e-15)
    d_mean = virtual_machine(duffing.mean_casadi)
    p = duffing.mean_casadi.parameter_vector(2.0, {"zeta": 0.05, "gamma": 0.3, "F": 5.0})
    for x, v in ((0.5, 0.2), (-1.2, 1.0)):
        got = d_mean.evaluate("rhs", 0.4, [x, v], p, form="si").ravel()[1]
        assert got == pytest.approx(-x - 0.3 * x**3 - 2 * 0.05 * v, rel=1e-13)


# --------------------------------------------------------------------------- reduction error paths and rank choice


def _chain_spec(name: str, relative: dict, potential, parameters=(), parameter_values=None):
    """Three unit masses x1, x2, x3 on a line, no external force, the given relative coordinates and potential."""
    from modelgen.symbolic.lagrangian import LagrangianSpec, NamedExpr

    t, omega = sp.Symbol("t", real=True), sp.Symbol("Omega", positive=True)
    q, v = CHAIN_Q, sp.symbols("x1:4_dot", real=True)
    return LagrangianSpec(name, t, omega, q, v, sum(vi**2 for vi in v) / 2, potential, sp.Integer(0),
                          (sp.Integer(0),) * 3, tuple(parameters), dict(parameter_values or {}),
                          relative_coordinates=tuple(NamedExpr(n, e, "mesh", "m", f"deflection {n}")
                                                     for n, e in relative.items()))


CHAIN_Q = sp.symbols("x1:4", real=True)
CHAIN_K = sp.Symbol("k", positive=True)


def _reduce_user_spec(spec):
    from modelgen.pipeline import Model, definition_from_lagrangian

    definition = definition_from_lagrangian(spec)
    return Model(definition, definition.table.resolve())


def _one_line_definition_error(spec) -> str:
    from modelgen.process.errors import ModelDefinitionError

    with pytest.raises(ModelDefinitionError) as excinfo:
        _reduce_user_spec(spec).reduced
    message = str(excinfo.value)
    assert message and "\n" not in message, message
    assert f"model '{spec.name}'" in message, message
    return message


def test_relative_coordinate_not_linear_in_the_coordinates_is_reported():
    """s2 = x2^2 - x3 has a state-dependent row in ds/dq: a one-line error, not a wrong reduction."""
    x1, x2, x3 = CHAIN_Q
    s1, s2 = x1 - x2, x2**2 - x3
    spec = _chain_spec("curved", {"s1": s1, "s2": s2}, CHAIN_K * (s1**2 + s2**2) / 2, (CHAIN_K,), {"k": 1.0})
    assert "relative coordinates must be linear in the coordinates" in _one_line_definition_error(spec)


def test_force_that_changes_along_a_rigid_body_motion_is_reported():
    """A spring k x1^2 / 2 to ground that no relative coordinate names: the rigid translation (1, 1, 1) of
    s1 = x1 - x2, s2 = x2 - x3 stretches it, so the reduced model would lose it."""
    x1, x2, x3 = CHAIN_Q
    s1, s2 = x1 - x2, x2 - x3
    spec = _chain_spec("grounded", {"s1": s1, "s2": s2}, CHAIN_K * (s1**2 + s2**2 + x1**2) / 2,
                       (CHAIN_K,), {"k": 1.0})
    assert "forces change along a rigid-body motion" in _one_line_definition_error(spec)


def test_dependency_that_fails_to_verify_is_reported():
    """s3 = x1 - x3 + d is affine: with d = 0.01 it is not the linear combination s1 + s2 that the rank analysis
    finds (its rows of ds/dq are dependent), so the dependency check must refuse it and name s3."""
    x1, x2, x3 = CHAIN_Q
    d = sp.Symbol("d", real=True)
    s1, s2 = x1 - x2, x2 - x3
    spec = _chain_spec("offset", {"s1": s1, "s2": s2, "s3": x1 - x3 + d}, CHAIN_K * (s1**2 + s2**2) / 2,
                       (CHAIN_K, d), {"k": 1.0, "d": 0.01})
    assert "dependency of s3 failed to verify" in _one_line_definition_error(spec)


def test_rank_choice_is_redone_when_a_parameter_value_changes_it():
    """s3 = x1 - x3 + a x2 with s1 = x1 - x2, s2 = x2 - x3: det [[1, -1, 0], [0, 1, -1], [1, a, -1]] = a (by hand),
    so at a = 0 s3 = s1 + s2 is dependent and the chain keeps its rigid translation, at a = 0.5 all three are
    independent and nothing is rigid. The model at a = 0.5 obtained from the one at a = 0 must be re-reduced."""
    x1, x2, x3 = CHAIN_Q
    a = sp.Symbol("a", real=True)
    relative = {"s1": x1 - x2, "s2": x2 - x3, "s3": x1 - x3 + a * x2}
    spec = _chain_spec("bent", relative, CHAIN_K * sum(e**2 for e in relative.values()) / 2, (CHAIN_K, a),
                       {"k": 1.0, "a": 0.0})
    flat = _reduce_user_spec(spec)
    assert flat.reduced.coordinate_rank == 2 and flat.rigid_body_mode_count == 1
    assert [d.coordinate for d in flat.reduced.dependencies] == ["s3"]
    bent = flat.with_values({"a": 0.5})
    assert bent.reduced.coordinate_rank == 3 and bent.rigid_body_mode_count == 0
    assert bent.reduced.dependencies == ()
    # and its frequencies are the hand eigenproblem's: K = k A^T A, M = I
    A = np.array([[1.0, -1.0, 0.0], [0.0, 1.0, -1.0], [1.0, 0.5, -1.0]])
    from modelgen.analyses.linear import modes

    expected = np.sqrt(np.linalg.eigvalsh(A.T @ A)) / (2 * np.pi)
    assert modes(bent).frequencies_hz == pytest.approx(expected, rel=1e-9)
