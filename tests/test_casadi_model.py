"""CasADi model functions: generated C, the CasADi virtual machine and SymPy agree.

References, all independent of the CasADi graph under test:

* a direct SymPy evaluation of the reduced accelerations (definitions
  substituted with ``xreplace``, ``lambdify`` with NumPy);
* for the seed train, a hand-written physical-coordinate model (NumPy, below)
  mapped to the relative coordinates by their defining formulas;
* closed forms for the Duffing and clearance oscillators and for the scales;
* central finite differences for the Jacobians.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from modelgen.numeric.codegen import find_compiler
from modelgen.pipeline import load_model

from oracles import sympy_accelerations

MODELS = ["seed_case_1", "seed_case_2", "seed_variant", "duffing", "clearance"]
SEED = ["seed_case_1", "seed_case_2", "seed_variant"]
VARIANT = {"case": "II", "stiffness": "square", "n_fourier": 3, "mesh_damping": "contact"}


# --------------------------------------------------------------------------- references


def deadzone(u, w):
    """f(u, w): u - w above the gap, 0 in it, u + w below (written out independently)."""
    return np.where(u > w, u - w, np.where(u < -w, u + w, 0.0))


def closed_form_scales(name: str, prm: dict) -> tuple[float, float]:
    """omega_h = sqrt(k_m / (2 m_a1)) with m_a1 = J_a1 / r1^2 and L = w (the paper's choice); 1, 1 otherwise."""
    if name in SEED:
        return math.sqrt(prm["k_mesh"] * prm["r1"] ** 2 / (2 * prm["J_a1"])), prm["w"]
    return 1.0, 1.0


class SeedByHand:
    """The double-mesh helical train in physical coordinates, written out from the paper's model.

    q = (theta_a1, theta_a2, theta_b1, theta_b2, z1, z2). Mesh deflections
    u1 = cos b (r1 th_a1 + r2 th_b1) + sin b (z1 - z2) (a1 right hand),
    u2 = cos b (r1 th_a2 + r2 th_b2) - sin b (z1 - z2) (a2 left hand), shaft
    twists u3 = r1 (th_a1 - th_a2), u4 = r2 (th_b1 - th_b2); mesh stiffness
    k_m (1 + kappa sin(Omega t + phase)), dead-zone law f(u, w); viscous damping
    c = 2 zeta sqrt(k m_eff) on every spring (m_eff as in the derivation notes);
    input T1 on a1 and load T1 r2 / r1 on b1 (case I) or b2 (case II), both in
    the positive (tooth-compressing) sense. Variants: the sine replaced by the
    N-term Fourier series of a unit square wave, 4/pi sum sin((2k-1) x)/(2k-1);
    mesh damping acting only in contact (|u| > w).
    """

    def __init__(self, case: str, prm: dict, square_terms: int = 0, contact_damping: bool = False):
        self.case, self.prm = case, prm
        self.square_terms, self.contact_damping = square_terms, contact_damping
        P = prm
        b = math.radians(P["beta_deg"])
        cb, sb, r1, r2 = math.cos(b), math.sin(b), P["r1"], P["r2"]
        self.grad = {  # d(coordinate)/dq, rows of the linear maps
            "u1": np.array([cb * r1, 0, cb * r2, 0, sb, -sb]),
            "u2": np.array([0, cb * r1, 0, cb * r2, -sb, sb]),
            "u3": np.array([r1, -r1, 0, 0, 0, 0]),
            "u4": np.array([0, 0, r2, -r2, 0, 0]),
            "z1": np.array([0, 0, 0, 0, 1.0, 0]),
            "z2": np.array([0, 0, 0, 0, 0, 1.0]),
        }
        J = [P["J_a1"], P["J_a2"], P["J_b1"], P["J_b2"]]
        self.mass = np.array(J + [P["m1"], P["m2"]])
        zeta = P["zeta"]
        self.c = {
            "u1": 2 * zeta * math.sqrt(P["k_mesh"] * J[0] * J[2] / (J[0] * r2**2 + J[2] * r1**2)),
            "u2": 2 * zeta * math.sqrt(P["k_mesh"] * J[1] * J[3] / (J[1] * r2**2 + J[3] * r1**2)),
            "u3": 2 * zeta * math.sqrt(P["k_shaft"] * J[0] * J[1] / ((J[0] + J[1]) * r1**2)),
            "u4": 2 * zeta * math.sqrt(P["k_shaft"] * J[2] * J[3] / ((J[2] + J[3]) * r2**2)),
            "z1": 2 * zeta * math.sqrt(P["k_axial"] * P["m1"]),
            "z2": 2 * zeta * math.sqrt(P["k_axial"] * P["m2"]),
        }
        self.torque = np.zeros(6)
        self.torque[0] = P["T1"]
        self.torque[2 if case == "I" else 3] = P["T1"] * r2 / r1

    def stiffness(self, t, omega, mesh):
        P = self.prm
        phase = omega * t + P[f"phase_{mesh}"]
        if self.square_terms:
            wave = 4 / math.pi * sum(math.sin((2 * k - 1) * phase) / (2 * k - 1) for k in range(1, self.square_terms + 1))
        else:
            wave = math.sin(phase)
        return P["k_mesh"] * (1 + P["kappa"] * wave)

    def mesh_damping(self, name, s, sd):
        on = not self.contact_damping or abs(s[name]) > self.prm["w"]
        return self.c[name] * sd[name] if on else 0.0

    def coordinates(self, q):
        return {name: float(g @ q) for name, g in self.grad.items()}

    def forces(self, t, omega, q, qd):
        P = self.prm
        s, sd = self.coordinates(q), self.coordinates(qd)
        force = self.torque.copy()
        for mesh, name in (("1", "u1"), ("2", "u2")):
            force -= (self.stiffness(t, omega, mesh) * deadzone(s[name], P["w"]) + self.mesh_damping(name, s, sd)) * self.grad[name]
        for name, k in (("u3", P["k_shaft"]), ("u4", P["k_shaft"]), ("z1", P["k_axial"]), ("z2", P["k_axial"])):
            force -= (k * s[name] + self.c[name] * sd[name]) * self.grad[name]
        return force

    def accelerations(self, t, omega, q, qd):
        return self.forces(t, omega, q, qd) / self.mass

    def outputs(self, t, omega, q, qd):
        P = self.prm
        s, sd = self.coordinates(q), self.coordinates(qd)
        out = dict(s)
        out.update({f"{k}_dot": v for k, v in sd.items()})
        for mesh, name in (("1", "u1"), ("2", "u2")):
            k = self.stiffness(t, omega, mesh)
            out[f"w_{name}"] = P["w"]
            out[f"k_{name}"] = k
            out[f"Fe_{name}"] = k * float(deadzone(s[name], P["w"]))
            out[f"F_{name}"] = out[f"Fe_{name}"] + self.mesh_damping(name, s, sd)
        for name, k in (("u3", P["k_shaft"]), ("u4", P["k_shaft"]), ("z1", P["k_axial"]), ("z2", P["k_axial"])):
            out[f"F_{name}"] = k * s[name] + self.c[name] * sd[name]
        return out


# --------------------------------------------------------------------------- fixtures and sampling


@pytest.fixture(scope="module")
def seed_variant():
    """Case II with the 3-term square-wave stiffness and damping only in contact."""
    return load_model("double-mesh-helical", VARIANT)


@pytest.fixture(scope="module", params=MODELS)
def case(request):
    """(fixture name, model, compiled C, virtual machine, SymPy reference), compiled once per module.

    Without a C compiler ``compiled`` is the virtual machine (the fallback), checked against SymPy alike."""
    model = request.getfixturevalue(request.param)
    compiled = model.compiled()
    assert compiled.backend == ("c" if find_compiler() else "vm")
    return request.param, model, compiled, model.vm(), sympy_accelerations(model)


def random_parameters(name, model, rng, omega_over_omega_h=None):
    """p = [Omega, parameters...] with every parameter moved off its default (layout checked by name)."""
    cm = model.casadi
    values = {}
    for name, default in zip(cm.parameter_names[1:], cm.parameter_defaults[1:]):
        if default == 0:
            values[name] = float(rng.uniform(0.05, 0.6))
        else:
            values[name] = default * float(rng.uniform(0.8, 1.2))
    omega_h, _ = closed_form_scales(name, values)
    ratio = omega_over_omega_h if omega_over_omega_h is not None else float(rng.uniform(0.3, 2.0))
    p = cm.parameter_vector(ratio * omega_h, values)
    return p, values


def random_state(name, model, values, rng, margin=0.2):
    """SI state with every position at least ``margin`` L away from the clearance kinks |s| = L."""
    omega_h, length = closed_form_scales(name, values)
    n = model.casadi.n_dof
    positions = []
    while len(positions) < n:
        s = float(rng.uniform(-3.0, 3.0))
        if abs(abs(s) - 1.0) > margin:
            positions.append(s * length)
    rates = rng.normal(size=n) * length * omega_h
    return np.concatenate([positions, rates])


def evaluate(loaded, role, t, x, p, form="si"):
    return np.array(loaded.function(role, form)(t, x, p), dtype=float).squeeze()


def assert_vectors_close(actual, expected, rtol, what=""):
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    scale = np.max(np.abs(expected))
    assert np.all(np.isfinite(actual))
    assert np.max(np.abs(actual - expected)) <= rtol * scale, (
        f"{what}: max |diff| = {np.max(np.abs(actual - expected)):.3e}, scale {scale:.3e}\n{actual}\n{expected}")


# --------------------------------------------------------------------------- C == VM == SymPy


def test_compiled_vm_and_sympy_agree_in_si_form(case):
    name, model, compiled, vm, reference = case
    rng = np.random.default_rng(1)
    n = model.casadi.n_dof
    for _ in range(6):
        p, values = random_parameters(name, model, rng)
        x = random_state(name, model, values, rng)
        t = float(rng.uniform(0, 0.01 if name in SEED else 30.0))
        expected = reference(t, x, p)
        from_c = evaluate(compiled, "rhs", t, x, p)
        from_vm = evaluate(vm, "rhs", t, x, p)
        np.testing.assert_array_equal(from_c[:n], x[n:])
        assert_vectors_close(from_c[n:], expected[n:], 1e-12, f"{name} C vs SymPy")
        assert_vectors_close(from_vm[n:], expected[n:], 1e-12, f"{name} VM vs SymPy")
        assert_vectors_close(from_c, from_vm, 1e-12, f"{name} C vs VM")


def test_argument_layout_is_documented_by_name(case):
    """p[0] is Omega, the rest follow the spec's parameters; x = [states; rates]."""
    name, model, *_ = case
    cm = model.casadi
    assert cm.parameter_names == ("Omega",) + tuple(s.name for s in model.spec.parameters)
    assert cm.state_names == tuple(model.reduced.state_names) + tuple(f"{s}_dot" for s in model.reduced.state_names)
    assert cm.n_states == 2 * len(model.reduced.states)
    p = cm.parameter_vector(7.5, {cm.parameter_names[-1]: 0.125})
    assert p[0] == 7.5 and p[-1] == 0.125
    assert list(p[1:-1]) == [model.spec.parameter_values[s] for s in cm.parameter_names[1:-1]]


@pytest.mark.parametrize("fixture", SEED)
def test_seed_model_against_hand_written_physical_model(fixture, request):
    """C rhs and outputs in relative coordinates == the physical model mapped by the coordinates' definitions."""
    model = request.getfixturevalue(fixture)
    compiled = model.compiled()
    case_name = "I" if fixture == "seed_case_1" else "II"
    variant = dict(square_terms=3, contact_damping=True) if fixture == "seed_variant" else {}
    names = model.reduced.state_names
    assert sorted(names) == sorted(["u1", "u2", "u3", "z1", "z2"]), names
    rng = np.random.default_rng(2)
    n = len(names)
    checked = 0
    while checked < 6:
        p, values = random_parameters(fixture, model, rng)
        hand = SeedByHand(case_name, values, **variant)
        omega_h, w = closed_form_scales(fixture, values)
        q = rng.normal(size=6) * np.array([w / 0.1] * 4 + [w] * 2) * 2
        s = hand.coordinates(q)
        if min(abs(abs(s["u1"]) - w), abs(abs(s["u2"]) - w)) < 0.2 * w:
            continue
        qd = rng.normal(size=6) * np.array([w * omega_h / 0.1] * 4 + [w * omega_h] * 2)
        t = float(rng.uniform(0, 0.01))
        A = np.array([hand.grad[k] for k in names])
        x = np.concatenate([A @ q, A @ qd])
        expected = A @ hand.accelerations(t, p[0], q, qd)
        got = evaluate(compiled, "rhs", t, x, p)
        np.testing.assert_array_equal(got[:n], x[n:])
        assert_vectors_close(got[n:], expected, 1e-11, f"{fixture} accelerations vs physical model")

        out = evaluate(compiled, "outputs", t, x, p)
        reference = hand.outputs(t, p[0], q, qd)
        for i, info in enumerate(model.casadi.outputs):
            ref = reference[info.name]
            assert abs(out[i] - ref) <= 1e-11 * max(abs(ref), 1e-300) + 1e-13 * w, (info.name, out[i], ref)
        checked += 1


def test_scales_match_closed_form(case):
    name, model, compiled, vm, _ = case
    rng = np.random.default_rng(3)
    for _ in range(3):
        p, values = random_parameters(name, model, rng)
        expected = closed_form_scales(name, values)
        for loaded in (compiled, vm):
            np.testing.assert_allclose(loaded.scales(p), expected, rtol=1e-14)
    assert model.casadi.has_scaling == (name in SEED)


# --------------------------------------------------------------------------- scaled form


def test_scaled_form_is_the_si_form_in_dimensionless_variables(case):
    """tau = omega_h t, x_bar = x / L, rates / (L omega_h), Omega_bar = Omega / omega_h."""
    name, model, compiled, vm, _ = case
    rng = np.random.default_rng(4)
    n = model.casadi.n_dof
    for _ in range(5):
        p, values = random_parameters(name, model, rng)
        x = random_state(name, model, values, rng)
        t = float(rng.uniform(0, 0.01 if name in SEED else 30.0))
        omega_h, length = compiled.scales(p)
        state_scale = np.array([length] * n + [length * omega_h] * n)
        rate_scale = np.array([length * omega_h] * n + [length * omega_h**2] * n)
        tau, x_bar = omega_h * t, x / state_scale
        p_bar = p.copy()
        p_bar[0] = p[0] / omega_h
        for loaded in (compiled, vm):
            f_si = evaluate(loaded, "rhs", t, x, p)
            f_bar = evaluate(loaded, "rhs", tau, x_bar, p_bar, form="scaled")
            assert_vectors_close(f_bar * rate_scale, f_si, 1e-12, f"{name} scaled rhs")
            # the dimensionless equations are O(1) where the state is
            assert np.max(np.abs(f_bar)) < 1e3
            out_si = evaluate(loaded, "outputs", t, x, p)
            out_bar = evaluate(loaded, "outputs", tau, x_bar, p_bar, form="scaled")
            np.testing.assert_allclose(out_bar, out_si, rtol=1e-12, atol=1e-12 * np.max(np.abs(out_si)))
            J_si = evaluate(loaded, "jac_x", t, x, p)
            J_bar = evaluate(loaded, "jac_x", tau, x_bar, p_bar, form="scaled")
            expected = J_si * state_scale[None, :] / rate_scale[:, None]
            np.testing.assert_allclose(J_bar, expected, rtol=1e-11, atol=1e-11 * np.max(np.abs(expected)))


# --------------------------------------------------------------------------- Jacobians


def central_differences(f, z, steps):
    columns = []
    for j, h in enumerate(steps):
        dz = np.zeros_like(z)
        dz[j] = h
        columns.append((f(z + dz) - f(z - dz)) / (2 * h))
    return np.column_stack(columns)


def assert_jacobian(J, J_fd, magnitudes, rtol, what):
    """Row by row, entries weighted by the size of their variable; zero rows must be zero."""
    weighted, weighted_fd = J * magnitudes[None, :], J_fd * magnitudes[None, :]
    for i in range(J.shape[0]):
        scale = np.max(np.abs(weighted[i]))
        error = np.max(np.abs(weighted[i] - weighted_fd[i]))
        assert error <= rtol * scale + 1e-300, f"{what}: row {i}: error {error:.3e}, scale {scale:.3e}"


@pytest.mark.parametrize("form", ["si", "scaled"])
def test_jacobians_match_central_differences(case, form):
    name, model, compiled, _, _ = case
    rng = np.random.default_rng(5)
    n = model.casadi.n_dof
    for _ in range(3):
        p, values = random_parameters(name, model, rng)
        x = random_state(name, model, values, rng, margin=0.3)
        t = float(rng.uniform(0, 0.01 if name in SEED else 30.0))
        omega_h, length = closed_form_scales(name, values)
        if form == "scaled":
            x = x / np.array([length] * n + [length * omega_h] * n)
            t = omega_h * t
            p[0] /= omega_h
            x_magnitude = np.ones(2 * n)
        else:
            x_magnitude = np.array([length] * n + [length * omega_h] * n)
        p_magnitude = np.where(p != 0, np.abs(p), 1.0)

        J_x = evaluate(compiled, "jac_x", t, x, p, form)
        J_p = evaluate(compiled, "jac_p", t, x, p, form).reshape(2 * n, len(p))
        J_x = J_x.reshape(2 * n, 2 * n)
        # steps far smaller than the distance (>= 0.3 L) to the nearest kink
        fd_x = central_differences(lambda z: evaluate(compiled, "rhs", t, z, p, form), x, 1e-5 * x_magnitude)
        fd_p = central_differences(lambda z: evaluate(compiled, "rhs", t, x, z, form), p, 1e-6 * p_magnitude)
        assert_jacobian(J_x, fd_x, x_magnitude, 1e-7, f"{name} jac_x ({form})")
        assert_jacobian(J_p, fd_p, p_magnitude, 1e-7, f"{name} jac_p ({form})")
        # the first n rows are the kinematic identity
        np.testing.assert_array_equal(J_x[:n], np.hstack([np.zeros((n, n)), np.eye(n)]))
        np.testing.assert_array_equal(J_p[:n], 0.0)


def test_jacobian_of_clearance_oscillator_is_piecewise_constant_in_x(clearance):
    """d x''/d x = -(1 + kappa sin(Omega t)) outside the gap and exactly 0 inside: no delta at the kinks."""
    vm = clearance.vm()
    p = clearance.casadi.parameter_vector(1.3, {"kappa": 0.4, "zeta": 0.05})
    t = 0.7
    k = 1 + 0.4 * math.sin(1.3 * t)
    for x, expected in [(-2.0, -k), (-1.000001, -k), (-0.999999, 0.0), (0.0, 0.0), (0.999999, 0.0),
                        (1.000001, -k), (3.0, -k)]:
        J = evaluate(vm, "jac_x", t, np.array([x, 0.2]), p)
        np.testing.assert_allclose(J, [[0.0, 1.0], [expected, -0.1]], rtol=1e-15, atol=0)


# --------------------------------------------------------------------------- closed forms


def test_duffing_rhs_is_the_closed_form(duffing):
    compiled = duffing.compiled()
    vm = duffing.vm()
    rng = np.random.default_rng(6)
    for _ in range(20):
        zeta, gamma, F, omega = rng.uniform(0.0, 0.5), rng.uniform(-1, 1), rng.uniform(-2, 2), rng.uniform(0.1, 3)
        x, xd, t = rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(0, 50)
        p = duffing.casadi.parameter_vector(omega, {"zeta": zeta, "gamma": gamma, "F": F})
        terms = [F * math.cos(omega * t), -2 * zeta * xd, -x, -gamma * x**3]
        expected = sum(terms)
        for loaded in (compiled, vm):
            for form in ("si", "scaled"):
                f = evaluate(loaded, "rhs", t, np.array([x, xd]), p, form)
                assert f[0] == xd
                assert abs(f[1] - expected) <= 8 * np.finfo(float).eps * sum(abs(v) for v in terms)
                J = evaluate(loaded, "jac_x", t, np.array([x, xd]), p, form)
                np.testing.assert_allclose(J, [[0, 1], [-1 - 3 * gamma * x**2, -2 * zeta]], rtol=1e-14, atol=1e-15)
                Jp = evaluate(loaded, "jac_p", t, np.array([x, xd]), p, form)
                expected_p = [-F * t * math.sin(omega * t), -2 * xd, -x**3, math.cos(omega * t)]
                np.testing.assert_allclose(Jp[1], expected_p, rtol=1e-13, atol=1e-14 * (1 + abs(F * t)))
                np.testing.assert_array_equal(Jp[0], 0.0)
                out = evaluate(loaded, "outputs", t, np.array([x, xd]), p, form)
                np.testing.assert_allclose(out, [x, xd, x + gamma * x**3], rtol=1e-15, atol=1e-15)


def test_clearance_oscillator_rhs_is_the_closed_form(clearance):
    compiled = clearance.compiled()
    rng = np.random.default_rng(7)
    for _ in range(20):
        zeta, Fm, Fa, kappa, omega = (rng.uniform(0, 0.5), rng.uniform(-1, 1), rng.uniform(-1, 1),
                                      rng.uniform(0, 0.9), rng.uniform(0.1, 3))
        x, xd, t = rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(0, 50)
        p = clearance.casadi.parameter_vector(omega, {"zeta": zeta, "Fm": Fm, "Fa": Fa, "kappa": kappa})
        stiffness = 1 + kappa * math.sin(omega * t)
        expected = Fm + Fa * math.cos(omega * t) - 2 * zeta * xd - stiffness * float(deadzone(x, 1.0))
        f = evaluate(compiled, "rhs", t, np.array([x, xd]), p)
        assert f[0] == xd
        assert abs(f[1] - expected) <= 1e-14 * (1 + abs(expected) + abs(x))
