"""Shooting: Floquet multipliers against SciPy, Mathieu band, Duffing folds against HB, period-doubling cascades
(clearance oscillator against SciPy's multipliers, the seed model's period-2 branch), multiple shooting."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from modelgen import load_model
from modelgen.process.errors import SolveError
from modelgen.analyses.hb import frequency_response
from modelgen.analyses.shooting import shooting_for, shooting_response
from modelgen.solvers.integrate import advance, integrate_adaptive
from modelgen.solvers.shooting import ShootingProblem, check_shooting, spread_over_segments

from oracles import clearance_flow, mathieu_multipliers, multiplier_crossing

ZETA, KAPPA, FM = 0.02, 0.3, 2.0
CASCADE = {"zeta": 0.05, "Fm": 0.2, "Fa": 0.6, "kappa": 0.0}


@pytest.fixture(scope="module")
def pressed():
    """Clearance oscillator pressed into contact: its variational equation is the damped Mathieu equation."""
    return load_model("clearance-oscillator", {"zeta": ZETA, "kappa": KAPPA, "Fm": FM, "Fa": 0.0})


@pytest.mark.parametrize("segments", [1, 4])
def test_multipliers_match_scipy_mathieu(pressed, segments):
    shooting = shooting_for(pressed, 400, segments, 1)
    for omega in (1.5, 1.95, 2.05, 2.6):
        p = pressed.casadi.parameter_vector(omega)
        problem = ShootingProblem(shooting, p)
        x0 = spread_over_segments(shooting, np.array([FM + 1, 0.0]), omega, p)
        # the periodic solution itself does not matter for a linear variational equation
        mu = np.sort_complex(problem.multipliers(x0, omega))
        assert np.allclose(mu, np.sort_complex(mathieu_multipliers(omega, ZETA, KAPPA)), atol=1e-8)


def test_principal_parametric_band(pressed):
    responses = shooting_response(pressed, 1.6, 2.4, steps=400, switch=False)
    doublings = sorted(e.omega for e in responses[0].events if e.kind == "period-doubling")

    def edge(omega):
        return np.max(np.abs(mathieu_multipliers(omega, ZETA, KAPPA))) - 1

    exact = [brentq(edge, 1.7, 2.0, xtol=1e-12), brentq(edge, 2.0, 2.3, xtol=1e-12)]
    assert np.allclose(doublings, exact, rtol=1e-6)


@pytest.mark.heavy
def test_duffing_folds_agree_with_harmonic_balance_at_large_h():
    model = load_model("duffing", {"zeta": 0.05, "gamma": 0.1, "F": 0.3})
    shot = shooting_response(model, 0.5, 2.5, steps=400, switch=False)[0]
    hb = frequency_response(model, 0.5, 2.5, harmonics=15, samples=64)
    f_shoot = sorted(e.omega for e in shot.folds)
    f_hb = sorted(e.omega for e in hb.folds)
    assert len(f_shoot) == len(f_hb) == 2
    assert np.allclose(f_shoot, f_hb, rtol=1e-6)


@pytest.mark.heavy
def test_fold_converges_at_fourth_order_in_the_steps():
    """Smooth model: the shooting fold frequency error falls as N^-4 (reference N = 800)."""
    model = load_model("duffing", {"zeta": 0.05, "gamma": 0.1, "F": 0.3})
    def upper_fold(N):
        response = shooting_response(model, 1.1, 1.3, steps=N, switch=False, ds_max=0.005)[0]
        return max(e.omega for e in response.folds)
    reference = upper_fold(800)
    steps = [40, 80, 160]
    errors = [abs(upper_fold(N) - reference) for N in steps]
    slope = -np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert slope > 3.5, (errors, slope)


@pytest.mark.heavy
def test_period_doubling_cascade_with_branch_switching():
    """Strongly forced clearance oscillator: period 1 -> 2 -> 4. The period doublings of the period-1 and
    period-2 branches are where the multipliers of SciPy's flow (DOP853 with its variational equation, orbits
    by fsolve) cross -1, found by brentq within 1e-6 of each; the period-2 orbit is confirmed in the time
    domain."""
    model = load_model("clearance-oscillator", CASCADE)
    responses = shooting_response(model, 0.7, 1.3, steps=300)
    periods = [r.nu for r in responses]
    assert 2 in periods and 4 in periods
    period2 = next(r for r in responses if r.nu == 2)
    for response in (responses[0], period2):
        doublings = [e for e in response.events if e.kind == "period-doubling"]
        assert doublings and all(e.located for e in doublings)
        for event in doublings:
            def flow(x, omega):
                return clearance_flow(x, omega, response.nu, CASCADE["zeta"], CASCADE["Fm"], CASCADE["Fa"])

            exact = multiplier_crossing(flow, event.omega, event.x[:2], 1e-6, "period-doubling")
            assert event.omega == pytest.approx(exact, rel=1e-8), (response.nu, event.omega, exact)
    stable = [pt for pt in period2.points if pt.stable]
    assert stable
    pt = stable[len(stable) // 2]
    p = model.casadi.parameter_vector(pt.omega)
    x0 = pt.x[:2]
    # closure checked by an independent integrator (DOP853, tight tolerances), not the shooting's own RK4 map
    T = 2 * np.pi / pt.omega
    solution = integrate_adaptive(model.vm(), p, x0, 2 * T, t_eval=[T, 2 * T], rtol=1e-12, atol=1e-12)
    after_one, after_two = solution.y[:, 0], solution.y[:, 1]
    assert np.max(np.abs(after_two - x0)) < 1e-7          # closes after two excitation periods
    assert np.max(np.abs(after_one - x0)) > 1e-3          # but not after one: a genuine period-2 orbit
    maps = model.period_maps(300, events=True)
    settled = advance(maps, x0 + np.array([1e-3, -1e-3]), p, 400)
    assert np.max(np.abs(settled - x0)) < 1e-6 or np.max(np.abs(settled - after_one)) < 1e-6  # attracting


@pytest.mark.parametrize("args", [(10, 1, 1), (200, 0, 1), (200, 3, 1), (200, 1, 0)])
def test_bad_shooting_settings(args):
    with pytest.raises(SolveError):
        check_shooting(*args)


@pytest.mark.heavy
def test_switched_branch_starts_at_its_period_doubling():
    """The period-2 branch is traced from its PD onwards, even with a large continuation step.

    A full step along the unit Floquet vector used to land far along the new branch (0.008 in Omega and
    4 % in amplitude from the PD at ds_max = 0.1), skipping the period-4 doubling next to the PD.
    """
    model = load_model("clearance-oscillator", CASCADE)
    parent, child = shooting_response(model, 0.7, 1.3, steps=300, ds_max=0.1, max_switches=1)
    pd = next(e for e in parent.events if e.kind == "period-doubling")
    first = child.points[0]
    assert abs(first.omega - pd.omega) < 1e-3
    assert first.coordinates["x"]["amplitude"] == pytest.approx(pd.coordinates["x"]["amplitude"], rel=0.01)
    assert not any(abs(e.omega - pd.omega) < 1e-3 for e in child.folds)  # the pitchfork tip is not a fold


@pytest.fixture(scope="module")
def seed_folds_window(seed_case_1):
    """Case I between 1370 and 1450 Hz: the branch passes both folds of the multi-valued band."""
    return seed_case_1, seed_case_1.omega_from_hz(1370), seed_case_1.omega_from_hz(1450)


@pytest.mark.heavy
def test_seed_fold_converges_at_fourth_order_with_event_location_and_second_without(seed_folds_window):
    """The lower fold (1383.8 Hz), where the teeth start to separate, against steps per period. Reference: the
    same shooting at 3200 steps (its error is below 1e-11 by the fitted N^-4 law)."""
    model, lo, hi = seed_folds_window

    def lower_fold(N, events):
        response = shooting_response(model, lo, hi, steps=N, switch=False, events=events, ds_max=0.004)[0]
        folds = sorted(e.omega for e in response.folds)
        # with the contact changes located, one fold per jump, never a cluster; with fixed steps across them
        # the period map is only piecewise smooth, and steps short enough resolve its kinks as clusters of
        # folds (within 1e-3 in Omega here): two clusters, the lowest fold is the lower jump's
        if events:
            assert len(folds) == 2, (N, events, folds)
        clusters = 1 + sum(b - a > 1e-3 for a, b in zip(folds, folds[1:]))
        assert clusters == 2, (N, events, folds)
        return folds[0]

    reference = lower_fold(3200, True)
    steps = np.array([100, 140, 200, 280, 400, 560, 800])
    slopes = {}
    for events in (True, False):
        errors = np.array([abs(lower_fold(N, events) - reference) for N in steps])
        slopes[events] = -np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert 3.6 < slopes[True] < 4.4, slopes
    assert 1.3 < slopes[False] < 2.7, slopes


@pytest.mark.heavy
def test_each_jump_is_one_fold_at_kappa_022():
    """The issue's example: with kappa = 0.22 fixed-step shooting reported three folds at 1311.77-1311.85 Hz."""
    model = load_model("double-mesh-helical", {"kappa": 0.22})
    response = shooting_response(model, model.omega_from_hz(800), model.omega_from_hz(1700), switch=False)[0]
    folds = sorted(e.f_hz for e in response.folds)
    assert len(folds) == 2, folds
    assert folds[0] == pytest.approx(1311.82, abs=0.02) and folds[1] == pytest.approx(1411.84, abs=0.02)
    hb = frequency_response(model, model.omega_from_hz(1300), model.omega_from_hz(1420), harmonics=20)
    assert np.allclose(sorted(e.f_hz for e in hb.folds), folds, rtol=2e-6)  # a second method agrees


def test_multiple_shooting_finds_the_single_shooting_folds(seed_folds_window):
    """Four segments of 50 RK4 steps chain into the same period map as one of 200: the same folds and the same
    stability at every point, by a problem four times the size with its own Jacobian."""
    model, lo, hi = seed_folds_window
    single, multiple = (shooting_response(model, lo, hi, segments=s, switch=False, ds_max=0.004)[0] for s in (1, 4))
    a, b = (sorted(e.f_hz for e in r.folds) for r in (single, multiple))
    assert len(a) == len(b) == 2 and np.allclose(a, b, rtol=1e-9), (a, b)
    assert not [e for e in multiple.events if e.kind != "fold"]
    n = model.casadi.n_states
    assert all(len(pt.x) == 4 * n for pt in multiple.points)
    unstable = [pt.f_hz for pt in multiple.points if not pt.stable]
    assert unstable and all(a[0] - 1e-6 <= f <= a[1] + 1e-6 for f in unstable)  # the middle branch, no other


@pytest.mark.heavy
def test_seed_period_two_branch_is_born_and_ends_at_the_period_doublings(seed_case_1):
    """Case I, 3100-3300 Hz: the branch switched at the first period doubling (near 3193 Hz) is a genuine
    period-2 orbit of the model's flow, checked with SciPy's DOP853 instead of the shooting's RK4 map (it closes
    after two excitation periods, not after one), and it ends where it meets its parent again: a branch point
    at the parent's other period doubling (near 3277 Hz)."""
    model = seed_case_1
    parent, child = shooting_response(model, model.omega_from_hz(3100), model.omega_from_hz(3300), max_switches=1)
    born, other = sorted(e.f_hz for e in parent.events if e.kind == "period-doubling")
    assert child.nu == 2 and child.points[0].f_hz == pytest.approx(born, rel=1e-8)
    assert child.message.startswith("reached a branch-point") and child.points[-1].f_hz == pytest.approx(other, rel=1e-8)
    n = model.casadi.n_states
    loaded = model.compiled()
    for pt in child.points[len(child.points) // 4:: len(child.points) // 4][:3]:
        p = model.casadi.parameter_vector(pt.omega)
        x0, T = pt.x[:n], 2 * np.pi / pt.omega
        after = integrate_adaptive(loaded, p, x0, 2 * T, t_eval=[T, 2 * T], rtol=1e-12, atol=1e-12).y.T
        scale = np.max(np.abs(x0))
        assert np.max(np.abs(after[1] - x0)) < 1e-8 * scale, pt.f_hz   # closes after two periods
        assert np.max(np.abs(after[0] - x0)) > 1e-3 * scale, pt.f_hz   # but not after one
