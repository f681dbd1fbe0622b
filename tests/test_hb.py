"""Harmonic balance: closed forms (Duffing single-harmonic), Liouville, Hill vs monodromy, time integration,
period-2 orbits (nu = 2) against SciPy, parameter derivatives, the seed model against shooting."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import fsolve

from modelgen import load_model
from modelgen.process.errors import SolveError
from modelgen.analyses.hb import frequency_response, harmonic_balance, parameter_response
from modelgen.analyses.shooting import shooting_response
from modelgen.solvers.hb import HBProblem
from modelgen.solvers.hb import build_harmonic_balance, check_discretisation, fourier_matrices, from_time_series
from modelgen.solvers.hb import gauss_nodes
from modelgen.numeric.codegen import find_compiler
from modelgen.solvers.integrate import advance
from modelgen.solvers.stability import sort_multipliers

from oracles import clearance_flow, multiplier_crossing, periodic_orbit

ZETA, GAMMA, F = 0.05, 0.1, 0.3


@pytest.fixture(scope="module")
def duffing_model():
    return load_model("duffing", {"zeta": ZETA, "gamma": GAMMA, "F": F})


@pytest.fixture(scope="module")
def duffing_h1(duffing_model):
    """One harmonic, Hill's method: the multipliers of the truncated system itself, which pass 1 at its folds."""
    return frequency_response(duffing_model, 0.5, 2.5, harmonics=1, samples=16, ds=0.02, ds_max=0.02,
                              stability_method="hill")


def single_harmonic(omega, A):
    """Closed-form one-term HB of x'' + 2 zeta x' + x + gamma x^3 = F cos(W t): G(W, A) = 0."""
    return A**2 * ((1 - omega**2 + 0.75 * GAMMA * A**2) ** 2 + (2 * ZETA * omega) ** 2) - F**2


@pytest.mark.heavy
def test_duffing_h1_points_satisfy_the_closed_form(duffing_h1):
    assert duffing_h1.status == "completed"
    for pt in duffing_h1.points:
        A = pt.coordinates["x"]["amplitude"]
        # the 128-sample maximum of a pure cosine is exact at the sample on its crest only up to
        # (1 - cos(pi/128)); use the Fourier coefficients instead
        a, b = pt.x[1], pt.x[2]
        assert np.hypot(a, b) == pytest.approx(A, rel=4e-4)
        assert abs(single_harmonic(pt.omega, np.hypot(a, b))) < 1e-10


def test_duffing_h1_folds_match_the_closed_form(duffing_h1):
    folds = duffing_h1.folds
    assert len(folds) == 2

    def fold_system(z):
        omega, A = z
        eps = 1e-7
        dG_dA = (single_harmonic(omega, A + eps) - single_harmonic(omega, A - eps)) / (2 * eps)
        return [single_harmonic(omega, A), dG_dA]

    for fold in folds:
        guess = [fold.omega * 1.01, fold.coordinates["x"]["amplitude"] * 1.02]
        omega, A = fsolve(fold_system, guess, xtol=1e-13)
        assert abs(single_harmonic(omega, A)) < 1e-12
        assert fold.omega == pytest.approx(omega, rel=1e-8)
    # unstable exactly on the middle branch, where G falls with A (the closed form's saddles), stable elsewhere
    eps = 1e-7
    for pt in duffing_h1.points:
        A = np.hypot(pt.x[1], pt.x[2])
        slope = (single_harmonic(pt.omega, A + eps) - single_harmonic(pt.omega, A - eps)) / (2 * eps)
        assert pt.stable == (slope > 0), (pt.omega, A, slope)
    assert any(not pt.stable for pt in duffing_h1.points)
    for fold in folds:
        assert fold.max_multiplier == pytest.approx(1.0, abs=1e-6)


@pytest.mark.heavy
def test_default_sample_count_projects_a_cubic_exactly(duffing_model):
    """The default N (no crossings here, so the uniform rule) must resolve x^3 of an H-harmonic orbit: its
    integrand harmonics reach 4H. With N = 2H + 1 the third harmonic of x^3 aliases onto the mean at
    H = 1, and the orbit gets a spurious offset; the closed form has none and G(W, A) = 0 on every point."""
    response = frequency_response(duffing_model, 0.5, 2.5, harmonics=1, ds=0.02, ds_max=0.02)
    assert response.status == "completed"
    for pt in response.points:
        assert abs(pt.x[0]) < 1e-12
        assert abs(single_harmonic(pt.omega, np.hypot(pt.x[1], pt.x[2]))) < 1e-10


def test_hill_and_orbit_monodromy_obey_liouville_and_match_the_flow(duffing_model):
    """det(monodromy) = exp(-2 zeta T) for this damping; Hill's method and the variational equation along the
    HB orbit (H = 7) against the monodromy of the RK4 flow (2000 steps) started on the orbit."""
    response = frequency_response(duffing_model, 0.8, 1.6, harmonics=7, samples=64, ds=0.03, ds_max=0.03)
    hb = build_harmonic_balance(duffing_model.kernel(), 7, 64, stability_steps=400)
    hill_problem = HBProblem(harmonic_balance(duffing_model, 7, 64, stability="hill"),
                             duffing_model.casadi.parameter_vector(1.0))
    maps = duffing_model.period_maps(2000)
    checked = 0
    for pt in response.points[:: max(1, len(response.points) // 6)]:
        p = duffing_model.casadi.parameter_vector(pt.omega)
        hill = hill_problem.multipliers(pt.x, pt.omega)
        orbit = hb.multipliers(pt.x, pt.omega, p)
        T = 2 * np.pi / pt.omega
        assert np.prod(hill).real == pytest.approx(np.exp(-2 * ZETA * T), rel=1e-7)
        assert np.prod(orbit).real == pytest.approx(np.exp(-2 * ZETA * T), rel=1e-7)
        x0 = hb.states_at(pt.x, pt.omega, np.array([0.0]))[0]
        xT, M = maps.monodromy(x0, p)
        assert np.max(np.abs(xT - x0)) < 1e-6  # the HB orbit is periodic in the time domain too
        flow = sort_multipliers(np.linalg.eigvals(M))
        assert np.allclose(sort_multipliers(hill), flow, atol=1e-6)
        assert np.allclose(sort_multipliers(orbit), flow, atol=1e-6)
        checked += 1
    assert checked >= 5


@pytest.mark.heavy
def test_large_h_agrees_with_time_integration_on_the_clearance_oscillator():
    model = load_model("clearance-oscillator", {"zeta": 0.05, "Fm": 0.1, "Fa": 0.15, "kappa": 0.0})
    response = frequency_response(model, 0.6, 1.4, harmonics=25, samples=512, ds=0.02, ds_max=0.02)
    hb = harmonic_balance(model, 25, 512)
    maps = model.period_maps(800)
    compared = 0
    for pt in response.points[::max(1, len(response.points) // 12)]:
        if not pt.stable:
            continue
        p = model.casadi.parameter_vector(pt.omega)
        # start on the HB orbit, slightly off it, and let the flow settle: a stable HB solution attracts it
        start = hb.states_at(pt.x, pt.omega, np.array([0.0]))[0] * 1.01
        x = advance(maps, start, p, 300)
        _, X, _ = maps.trajectory(x, p)
        assert X[:, 0].max() == pytest.approx(pt.coordinates["x"]["max"], abs=2e-3)
        compared += 1
    assert compared >= 3


@pytest.mark.heavy
def test_period_two_orbits_with_nu_2_against_scipy():
    """Clearance oscillator of the shooting cascade (tests/test_shooting.py), 1.02-1.06: HB in harmonics of
    Omega/2 traces the period-2 branch. Its orbits are period 2 under SciPy's flow (DOP853: they close after two
    excitation periods to the truncation error, not after one), and its period doublings (to period 4) are where
    the multipliers of SciPy's period-2 orbits cross -1 (brentq), to that error (H = 20: 5e-5 in Omega)."""
    zeta, Fm, Fa = 0.05, 0.2, 0.6
    model = load_model("clearance-oscillator", {"zeta": zeta, "Fm": Fm, "Fa": Fa, "kappa": 0.0})

    def flow(periods):
        return lambda x, omega: clearance_flow(x, omega, periods, zeta, Fm, Fa)

    # the start: SciPy's period-2 orbit at Omega = 1.02 (from a state near it), sampled by the model's RK4
    x0, _ = periodic_orbit(lambda x: flow(2)(x, 1.02), [-1.52, 0.20])
    _, X, _ = model.period_maps(400, events=True).trajectory(x0, model.casadi.parameter_vector(1.02), periods=2)
    H = 20
    response = frequency_response(model, 1.02, 1.06, harmonics=H, nu=2, start=from_time_series(X[:-1], 1, H),
                                  ds_max=0.003)
    assert response.status == "completed" and response.nu == 2
    doublings = [e for e in response.events if e.kind == "period-doubling"]
    assert len(doublings) == 2 and len(response.events) == 2
    hb = harmonic_balance(model, H, nu=2)
    for event in doublings:
        guess = hb.states_at(event.x, event.omega, np.zeros(1))[0]
        exact = multiplier_crossing(flow(2), event.omega, guess, 2e-4, "period-doubling")
        assert event.omega == pytest.approx(exact, rel=1e-4)
    for pt in response.points[:: len(response.points) // 4]:
        start = hb.states_at(pt.x, pt.omega, np.zeros(1))[0]
        assert np.max(np.abs(flow(2)(start, pt.omega)[0] - start)) < 5e-3   # the truncation error of the rates
        assert np.max(np.abs(flow(1)(start, pt.omega)[0] - start)) > 0.1


@pytest.mark.parametrize("name", ["beta_deg", "k_mesh", "k_axial", "w", "T1", "kappa", "zeta", "phase_1"])
def test_parameter_derivative_matches_finite_differences(seed_case_1, name):
    """dR/dp, the column of parameter continuation (``hb --param``) and of the fold curves, against central
    differences of the residual, at unknowns whose mesh deflections cross the backlash four times a period
    (the split points move with p)."""
    model = seed_case_1
    hb = build_harmonic_balance(model.kernel(), 3, 32)
    X = np.random.default_rng(2).normal(size=hb.n_unknowns) * 0.01
    X[0], X[1], X[7], X[9] = 1.05, 0.3, 1.05, -0.25   # u1 and u2 oscillate about the contact at |u| = w
    p = model.casadi.parameter_vector(1.3)
    assert len(hb.crossings(X, 1.3, p)[0]) == 4
    index = model.casadi.parameter_names.index(name)
    _, _, column = hb.jacobians(X, 1.3, p, parameter=index)
    h = 1e-6 * abs(p[index]) if p[index] else 1e-6
    up, down = p.copy(), p.copy()
    up[index] += h
    down[index] -= h
    fd = (hb.residual(X, 1.3, up) - hb.residual(X, 1.3, down)) / (2 * h)
    assert np.max(np.abs(column)) > 0
    assert np.max(np.abs(column - fd)) < 1e-6 * np.max(np.abs(column))


@pytest.mark.heavy
def test_continuation_in_a_parameter_of_the_time_scale_stays_at_its_frequency(seed_case_1):
    """k_mesh sets omega_h: continued at a fixed scaled Omega, the physical frequency moved with sqrt(k_mesh)
    while the points were reported at the fixed one. At both folds of the branch in k_mesh at 1420 Hz, a
    frequency response of the model with that k_mesh (a continuation in the frequency) has a fold at 1420 Hz."""
    model = seed_case_1
    response = parameter_response(model, "k_mesh", 4.5e8, 5.5e8, model.omega_from_hz(1420))
    assert response.status == "completed"
    folds = [e.parameter for e in response.folds]
    assert len(folds) == 2 and len(response.events) == 2
    for value in folds:
        at = model.with_values({"k_mesh": value})
        found = [e.f_hz for e in frequency_response(at, at.omega_from_hz(1350), at.omega_from_hz(1480)).folds]
        assert min(abs(f - 1420) for f in found) < 1e-7 * 1420, (value, found)


def test_fourier_round_trip():
    H, N = 4, 32
    Q, P, D = fourier_matrices(H, N)
    assert np.allclose(P @ Q, np.eye(2 * H + 1))
    coefficients = np.random.default_rng(1).normal(size=(2 * H + 1, 2))
    theta = 2 * np.pi * np.arange(N) / N
    y = Q @ coefficients
    # derivative matrix against the analytic derivative of the series
    dy = np.zeros_like(y)
    for k in range(1, H + 1):
        dy += -k * np.sin(k * theta)[:, None] * coefficients[2 * k - 1] + k * np.cos(k * theta)[:, None] * coefficients[2 * k]
    assert np.allclose(Q @ D @ coefficients, dy)
    states = np.hstack([y, dy])
    assert np.allclose(from_time_series(states, 2, H), coefficients.T.ravel())


@pytest.mark.parametrize("H, N, nu", [(0, 16, 1), (3, 6, 1), (3, 16, 0), (2.5, 16, 1)])
def test_bad_discretisation_is_rejected(H, N, nu):
    with pytest.raises(SolveError):
        check_discretisation(H, N, nu)


def test_jacobians_match_finite_differences(seed_case_1):
    hb = build_harmonic_balance(seed_case_1.kernel(), 3, 32)
    rng = np.random.default_rng(2)
    X = rng.normal(size=hb.n_unknowns) * 0.01
    X[0] = X[7] = 1.05   # mean mesh deflections in contact (|u| > w), away from the kinks
    p = seed_case_1.casadi.parameter_vector(1.3)
    R, JX, Jw = hb.jacobians(X, 1.3, p)
    eps = 1e-7
    fd = np.column_stack([(hb.residual(X + eps * e, 1.3, p) - hb.residual(X - eps * e, 1.3, p)) / (2 * eps)
                          for e in np.eye(len(X))])
    assert np.max(np.abs(JX - fd)) < 1e-6 * np.max(np.abs(JX))
    fd_w = (hb.residual(X, 1.3 + eps, p) - hb.residual(X, 1.3 - eps, p)) / (2 * eps)
    assert np.max(np.abs(Jw - fd_w)) < 1e-6 * np.max(np.abs(Jw))


@pytest.mark.heavy
def test_seed_hb_band_matches_the_sweeps_over_the_whole_range():
    """Case I, zeta 0.04, square-wave stiffness, k_z = 2e9 N/m (the axial mode sits inside the band).

    Over 300-3300 Hz with the default step the continuation used to step over this band's folds onto the
    upper branch (no fold found); the band must equal the one where up and down sweeps differ (5 Hz grid).
    """
    from modelgen.solvers.integrate import IntegrationSettings
    from modelgen.analyses.sweep import frequency_grid, sweep_frequencies

    model = load_model("double-mesh-helical", {"case": "I", "zeta": 0.04, "stiffness": "square", "n_fourier": 1,
                                               "k_axial": 2e9})
    response = frequency_response(model, model.omega_from_hz(300), model.omega_from_hz(3300))
    (hb_band,) = response.multivalued_bands()
    sweep = sweep_frequencies(model, frequency_grid(1000, 1500, df=5), "both", IntegrationSettings(200, 4, 200))
    (sweep_band,) = sweep.bands("u1")
    assert hb_band[0] - 1e-9 <= sweep_band[0] <= hb_band[0] + 5 + 1e-9
    assert hb_band[1] - 5 - 1e-9 <= sweep_band[1] <= hb_band[1] + 1e-9


@pytest.fixture(scope="module")
def seed_band(seed_case_1):
    """Folds of the seed model (case I, defaults) by event-located shooting at 800 steps: the reference."""
    model = seed_case_1
    lo, hi = model.omega_from_hz(1370), model.omega_from_hz(1450)
    shot = shooting_response(model, lo, hi, steps=800, switch=False, ds_max=0.004)[0]
    return model, lo, hi, sorted(e.f_hz for e in shot.folds)


@pytest.mark.heavy
@pytest.mark.parametrize("H", [5, 8, 12, 20])
def test_seed_jump_points_are_single_folds_at_every_h(seed_band, H):
    """Exact integrals between the contact changes: no fold clusters at grazing, at any H from 5 up."""
    model, lo, hi, reference = seed_band
    response = frequency_response(model, lo, hi, harmonics=H)
    folds = sorted(e.f_hz for e in response.folds)
    assert len(folds) == 2, folds
    assert not [e for e in response.events if e.kind != "fold"]
    assert np.allclose(folds, reference, rtol=1e-4)  # the 0.01 % the band edges must meet


@pytest.mark.heavy
def test_seed_fold_error_falls_with_the_harmonics(seed_band):
    """Convergence in H towards the shooting folds (an independent discretisation)."""
    model, lo, hi, reference = seed_band
    errors = []
    for H in (5, 10, 20):
        folds = sorted(e.f_hz for e in frequency_response(model, lo, hi, harmonics=H).folds)
        errors.append(max(abs(a - b) / b for a, b in zip(folds, reference)))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 2e-7, errors


def test_the_continuation_lands_on_the_same_folds_with_lapack_factors_and_with_numpys_inverse(seed_band,
                                                                                               monkeypatch):
    """The driver's linear algebra in two implementations (LU factors through ctypes, NumPy's inverse): the
    branch is the same to the corrector's tolerance, so the folds agree far below their 0.01 %."""
    from modelgen.solvers import lapack

    model, lo, hi, _ = seed_band
    if not lapack.available():
        pytest.skip("no LAPACK symbols in NumPy's BLAS library here")
    factored = sorted(e.f_hz for e in frequency_response(model, lo, hi, stability=False).folds)
    monkeypatch.setattr(lapack, "_lapack", lambda: None)
    inverted = sorted(e.f_hz for e in frequency_response(model, lo, hi, stability=False).folds)
    assert len(factored) == 2 and np.allclose(factored, inverted, rtol=1e-9, atol=0)


@pytest.mark.heavy
def test_quadrature_nodes_do_not_change_the_answer(seed_band):
    """Beyond the integrand's bandwidth N only sets the rounding: the folds at N = 42 and N = 160 agree."""
    model, lo, hi, _ = seed_band
    a = sorted(e.f_hz for e in frequency_response(model, lo, hi, harmonics=10, samples=42).folds)
    b = sorted(e.f_hz for e in frequency_response(model, lo, hi, harmonics=10, samples=160).folds)
    assert np.allclose(a, b, rtol=1e-9)


@pytest.mark.heavy
def test_seed_folds_and_period_doublings_agree_with_shooting_over_the_whole_range(seed_case_1):
    """Case I, defaults, 300-3300 Hz: HB (default H) and shooting find the same two folds and the two period
    doublings near 3193 and 3277 Hz (the parametric band near twice the in-phase mode), to 2e-6."""
    model = seed_case_1
    lo, hi = model.omega_from_hz(300), model.omega_from_hz(3300)
    hb = frequency_response(model, lo, hi)
    shot = shooting_response(model, lo, hi, switch=False)[0]
    for kind, count in (("fold", 2), ("period-doubling", 2)):
        a = sorted(e.f_hz for e in hb.events if e.kind == kind)
        b = sorted(e.f_hz for e in shot.events if e.kind == kind)
        assert len(a) == len(b) == count, (kind, a, b)
        assert np.allclose(a, b, rtol=2e-6), (kind, a, b)
    assert [round(f) for f in sorted(e.f_hz for e in hb.bifurcations)] == [3193, 3277]
    # stability agrees point by point where the branches overlap (between the folds: the unstable middle branch)
    unstable = [pt.f_hz for pt in hb.points if pt.stable is False and pt.f_hz < 3000]
    folds = sorted(e.f_hz for e in hb.folds)
    assert unstable and all(folds[0] - 1e-6 <= f <= folds[1] + 1e-6 for f in unstable)


@pytest.mark.parametrize("bandwidth", [5, 21, 41, 81])
def test_gauss_rule_of_a_piece_integrates_its_highest_harmonic_exactly(bandwidth):
    """The node count of a piece between contact changes against the closed-form integral of cos(K theta + phi)
    over pieces of every length up to a whole period."""
    for length in np.linspace(0.01, 2 * np.pi, 37):
        q = gauss_nodes(bandwidth, length)
        assert q % 8 == 0 and q >= 12
        xi, wi = np.polynomial.legendre.leggauss(q)
        a, phi = 0.3, 0.7
        theta = a + 0.5 * length * (xi + 1)
        numeric = 0.5 * length * wi @ np.cos(bandwidth * theta + phi)
        exact = (np.sin(bandwidth * (a + length) + phi) - np.sin(bandwidth * a + phi)) / bandwidth
        assert abs(numeric - exact) < 1e-13 * max(1.0, length)


def test_no_root_bound_never_excludes_a_polynomial_that_crosses_zero():
    """The test that skips the crossing search (|a_0| above the summed amplitudes) against a dense sampling:
    every polynomial whose samples change sign is kept, and the bound is the sum, not the largest amplitude
    (1.5 + cos theta + sin 2 theta crosses zero although each amplitude is below 1.5)."""
    from modelgen.solvers.hb import _may_vanish, basis

    H = 6
    rng = np.random.default_rng(5)
    coeff = rng.normal(size=(2 * H + 1, 400)) * np.r_[1.0, np.repeat(1.0 / np.arange(1, H + 1), 2)][:, None]
    coeff[0] *= 4  # about half of them stay off zero
    crafted = np.zeros(2 * H + 1)
    crafted[0], crafted[1], crafted[4] = 1.5, 1.0, 1.0
    coeff = np.column_stack([coeff, crafted])
    values = basis(H, np.linspace(0, 2 * np.pi, 20001)) @ coeff
    crosses = (values.min(axis=0) < 0) & (values.max(axis=0) > 0)
    kept = _may_vanish(coeff)
    assert crosses[-1] and kept[-1]
    assert np.all(kept[crosses])
    assert 50 < np.count_nonzero(~kept) < 350   # the bound does skip most of the polynomials that stay off zero


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
@pytest.mark.parametrize("harmonics", [3, 10, 20])
def test_compiled_residual_is_the_numpy_reference(seed_case_1, duffing_model, harmonics):
    """The kernel's one-call residual (crossings, Gauss pieces, right-hand side, projection in C) against the
    NumPy algorithm on the CasADi virtual machine: the same crossings and nodes and the same residual to
    rounding, at unknowns whose deflections cross the backlash four times a period, at unknowns that stay in
    contact (the uniform rule) and on a model without clearances."""
    m = 2 * harmonics + 1
    crossing = np.random.default_rng(2).normal(size=5 * m) * 0.01
    crossing[0], crossing[1], crossing[m], crossing[m + 2] = 1.05, 0.3, 1.05, -0.25
    in_contact = np.zeros(5 * m)
    in_contact[0], in_contact[m], in_contact[1] = 1.05, 1.05, 0.01
    cases = [(seed_case_1, crossing, 4), (seed_case_1, in_contact, 0),
             (duffing_model, np.random.default_rng(3).normal(size=m), 0)]
    for model, X, expected_crossings in cases:
        compiled = build_harmonic_balance(model.kernel(), harmonics)
        reference = build_harmonic_balance(model.kernel(compiled=False), harmonics)
        assert compiled.in_c and not reference.in_c
        p = model.casadi.parameter_vector(1.3)
        fast, slow = compiled.quadrature(X, 1.3, p), reference.quadrature(X, 1.3, p)
        assert len(fast.crossings) == len(slow.crossings) == expected_crossings
        assert np.array_equal(fast.switches, slow.switches)
        assert np.allclose(fast.crossings, slow.crossings, rtol=0, atol=1e-13)
        assert len(fast.theta) == len(slow.theta)
        assert np.allclose(fast.theta, slow.theta, rtol=0, atol=1e-13)
        assert np.allclose(fast.weights, slow.weights, rtol=0, atol=1e-15)
        R_fast, R_slow = compiled.residual(X, 1.3, p), reference.residual(X, 1.3, p)
        assert np.max(np.abs(R_fast - R_slow)) < 1e-13 * np.max(np.abs(R_slow))


@pytest.mark.parametrize("harmonics", [1, 4, 12])
def test_projected_jacobian_is_the_node_sum_of_its_definition(harmonics):
    """The Jacobian projection (constant entries at once, varying ones through the product-to-sum identities)
    against sum_j P_kj (gy_j E_jl + w gv_j (E D)_jl) summed node by node, on Gauss pieces between made-up
    crossings, with sample Jacobians of which some entries vary, some are constant."""
    from modelgen.solvers.hb import basis, derivative_matrix, projected_jacobian

    n, m = 3, 2 * harmonics + 1
    rng = np.random.default_rng(7)
    pieces = np.sort(rng.uniform(0, 2 * np.pi, 3))
    theta, weights = [], []
    for lo, hi in zip(pieces, np.append(pieces[1:], pieces[0] + 2 * np.pi)):
        x, wq = np.polynomial.legendre.leggauss(gauss_nodes(4 * harmonics + 1, hi - lo))
        theta.append(0.5 * (lo + hi) + 0.5 * (hi - lo) * x)
        weights.append(0.5 * (hi - lo) * wq)
    theta, weights = np.concatenate(theta), np.concatenate(weights)
    E = basis(harmonics, theta)
    ED, w = E @ derivative_matrix(harmonics), 1.7
    scale = np.r_[1 / (2 * np.pi), np.full(2 * harmonics, 1 / np.pi)]
    P = scale[:, None] * (E * weights[:, None]).T
    G = np.repeat(rng.normal(size=(1, n, 2 * n)), len(theta), axis=0)
    G[:, 0, 1] += np.cos(3 * theta) * np.exp(np.sin(theta))       # varying entries of both kinds
    G[:, 2, 0] += np.abs(np.sin(theta))
    G[:, 1, n + 2] += np.sin(2 * theta + 0.3) ** 2
    G[:, 0, n + 1] += np.where(np.cos(theta) > 0.2, 1.0, 0.0)
    expected = np.zeros((n, m, n, m))
    for j in range(len(theta)):
        expected += (P[:, j][None, :, None, None] * G[j, :, :n][:, None, :, None] * E[j][None, None, None, :]
                     + w * P[:, j][None, :, None, None] * G[j, :, n:][:, None, :, None] * ED[j][None, None, None, :])
    projected = projected_jacobian(G[:, :, :n], G[:, :, n:], P, E, ED, w, theta, weights)
    assert np.max(np.abs(projected - expected.reshape(n * m, n * m))) < 1e-12 * np.max(np.abs(expected))


def test_basis_is_cos_and_sin_of_each_multiple():
    from modelgen.solvers.hb import basis

    theta = np.random.default_rng(4).uniform(-1, 8, 50)
    for H in (1, 7, 32, 33, 90):
        k = np.arange(1, H + 1)
        E = basis(H, theta)
        assert E.shape == (50, 2 * H + 1) and np.all(E[:, 0] == 1)
        assert np.max(np.abs(E[:, 1::2] - np.cos(np.outer(theta, k)))) < 1e-13
        assert np.max(np.abs(E[:, 2::2] - np.sin(np.outer(theta, k)))) < 1e-13


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_compiled_residual_matches_the_reference_with_many_contact_changes(seed_case_1):
    """Random unknowns up to amplitudes far beyond the backlash (tens of contact changes a period, up to the
    2H roots a switching function can have) at random frequencies: the kernel's residual is the NumPy one."""
    rng = np.random.default_rng(11)
    most = 0
    for H in (2, 7, 15):
        compiled = build_harmonic_balance(seed_case_1.kernel(), H)
        reference = build_harmonic_balance(seed_case_1.kernel(compiled=False), H)
        m = 2 * H + 1
        for _ in range(10):
            X = rng.normal(size=compiled.n_unknowns) * rng.choice([0.3, 1.0, 3.0])
            X[0] += 1.0
            X[m] += 1.0
            p = seed_case_1.casadi.parameter_vector(rng.uniform(0.4, 3.9))
            R_fast, R_slow = compiled.residual(X, p[0], p), reference.residual(X, p[0], p)
            assert np.max(np.abs(R_fast - R_slow)) < 1e-13 * np.max(np.abs(R_slow))
            most = max(most, len(compiled.quadrature(X, p[0], p).crossings))
    assert most >= 40


LIGHT_PLANETARY = {"n_planets": 3, "z_sun": 27, "z_ring": 93, "phase_ring_planet": np.pi / 2, "kappa": 0.4,
                   "zeta": 0.01}


@pytest.mark.heavy
def test_neimark_sacker_points_of_a_lightly_damped_planetary_set_agree_with_shooting():
    """The three-planet set at zeta = 0.01, 1500 down to 1466 Hz: eight Neimark-Sacker and two period-doubling
    points, some pairs 0.006 Hz apart, where the multipliers barely leave the unit circle. HB at H = 10 (orbit
    error about 1e-3) puts every one where shooting does to 2e-6: its multipliers are those of the RK4 orbit
    nearest to the HB orbit (taken from the HB state, they were 7e-5 off). Both are within 1e-5 of shooting
    with 800 steps a period."""
    model = load_model("planetary", LIGHT_PLANETARY)
    lo, hi = model.omega_from_hz(1466), model.omega_from_hz(1500)
    shot = shooting_response(model, lo, hi, switch=False, tol=None, direction="down")[0]
    hb = frequency_response(model, lo, hi, harmonics=10, tol=None, direction="down")
    # the converged reference: shooting with four times the steps (its events move by about 1e-6)
    reference = shooting_response(model, lo, hi, steps=800, switch=False, tol=None, direction="down")[0]
    for kind, count in (("neimark-sacker", 8), ("period-doubling", 2)):
        a, b, c = (sorted(e.f_hz for e in r.events if e.kind == kind) for r in (hb, shot, reference))
        assert len(a) == len(b) == len(c) == count, (kind, a, b, c)
        assert np.allclose(a, b, rtol=2e-6, atol=0), (kind, a, b)
        assert np.allclose(a, c, rtol=1e-5, atol=0) and np.allclose(b, c, rtol=1e-5, atol=0), (kind, a, b, c)
