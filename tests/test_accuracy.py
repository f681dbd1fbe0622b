"""A-posteriori error estimates: they fall with H and with the RK4 steps at the rates the methods predict,
and they bound the true error of the orbit against a converged reference computed by the other method."""

from __future__ import annotations

import numpy as np
import pytest

from modelgen import load_model
from modelgen.analyses.hb import harmonic_balance, starting_guess
from modelgen.analyses.shooting import shooting_for
from modelgen.process.errors import SolveError
from modelgen.solvers.accuracy import Accuracy, HBAccuracy, Remembered, ShootingAccuracy
from modelgen.solvers.hb import HBProblem, basis
from modelgen.solvers.shooting import ShootingProblem
from modelgen.solvers.tolerance import check_tolerance, more_resolution

OMEGA = 1.0  # the clearance oscillator below loses contact twice a period here


@pytest.fixture(scope="module")
def clearance():
    return load_model("clearance-oscillator", {"zeta": 0.05, "Fm": 0.1, "Fa": 0.15, "kappa": 0.0})


def newton(problem, x, lam, iterations=30):
    for _ in range(iterations):
        R, J, _ = problem.jacobian(x, lam)
        dx = np.linalg.solve(J, -R)
        x = x + dx
        if np.max(np.abs(dx)) < 1e-13 * (1 + np.max(np.abs(x))):
            return x
    raise AssertionError("Newton did not converge")


def hb_orbit(model, H):
    hb = harmonic_balance(model, H)
    p = model.casadi.parameter_vector(OMEGA)
    X = newton(HBProblem(hb, p), starting_guess(model, hb, OMEGA, p), OMEGA)
    return hb, X, p


def shooting_orbit(model, steps, start):
    shooting = shooting_for(model, steps, 1, 1)
    p = model.casadi.parameter_vector(OMEGA)
    return shooting, newton(ShootingProblem(shooting, p), start, OMEGA), p


@pytest.fixture(scope="module")
def reference(clearance):
    """The orbit by shooting with 3200 RK4 steps a period (contact changes located): error about 1e-13."""
    hb, X, p = hb_orbit(clearance, 16)
    start = hb.states_at(X, OMEGA, np.zeros(1))[0]
    shooting, x0, p = shooting_orbit(clearance, 3200, start)
    _, states, _ = clearance.period_maps(3200, events=True).trajectory(x0, p)
    return x0, states[:-1, 0]  # the coordinate at 3200 equal phases


def test_hb_estimate_falls_as_h_cubed_and_bounds_the_true_error(clearance, reference):
    _, y_ref = reference
    theta = 2 * np.pi * np.arange(len(y_ref)) / len(y_ref)
    estimates, errors = [], []
    for H in (8, 16, 32):
        hb, X, p = hb_orbit(clearance, H)
        assert len(hb.crossings(X, OMEGA, p)[0]) == 2  # the orbit does lose contact: a kinked force
        estimates.append(HBAccuracy(hb)(X, OMEGA, p).error)
        y = basis(H, theta) @ hb.coefficients(X)[:, 0]
        errors.append(np.max(np.abs(y - y_ref)) / np.max(np.abs(y_ref)))
    rates = np.log2(np.array(estimates[:-1]) / np.array(estimates[1:]))
    assert np.all((rates > 2.5) & (rates < 3.5)), rates
    for estimate, error in zip(estimates, errors):
        assert error <= estimate <= 2.5 * error, (estimate, error)


def test_shooting_estimate_falls_as_steps_to_the_fourth_and_bounds_the_true_error(clearance, reference):
    x_ref, _ = reference
    estimates, errors = [], []
    for steps in (50, 100, 200):
        shooting, x0, p = shooting_orbit(clearance, steps, x_ref)
        estimates.append(ShootingAccuracy(shooting)(x0, OMEGA, p).error)
        errors.append(np.max(np.abs(x0 - x_ref)) / np.max(np.abs(x_ref)))
    rates = np.log2(np.array(estimates[:-1]) / np.array(estimates[1:]))
    assert np.all((rates > 3.5) & (rates < 4.5)), rates
    for estimate, error in zip(estimates, errors):
        assert error <= estimate <= 2.5 * error, (estimate, error)


def test_resolution_follows_the_rate_within_its_bounds():
    # error 8 times the tolerance at rate 3: twice the harmonics, with the margin of 1.25
    assert more_resolution(10, 8e-5, 1e-5, 3.0, 160) == 25
    assert more_resolution(10, 1.01e-5, 1e-5, 3.0, 160) == 13   # at least 1.25 times
    assert more_resolution(10, 1.0, 1e-5, 3.0, 160) == 40       # at most 4 times
    assert more_resolution(100, 1.0, 1e-5, 3.0, 160) == 160     # the limit
    assert more_resolution(160, 1.0, 1e-5, 3.0, 160) is None


@pytest.mark.parametrize("tol", [0.0, -1e-5, float("nan"), float("inf")])
def test_a_tolerance_that_is_not_positive_is_refused(tol):
    with pytest.raises(SolveError, match="tolerance"):
        check_tolerance(tol)


def test_the_rate_probed_at_the_worst_orbit_is_the_rate_of_the_whole_branch(seed_case_1):
    """--tol raises H at the rate the branch's worst orbit shows between H and a probe H' (that orbit solved
    again with H' harmonics): on the seed's jump band it equals the rate of the branch's largest estimate
    traced at both H (5 and 10), to 15 %."""
    from modelgen.analyses.hb import _observed_rate, frequency_response

    model = seed_case_1
    lo, hi = model.omega_from_hz(1300), model.omega_from_hz(1500)
    coarse, fine = (frequency_response(model, lo, hi, harmonics=H, stability=False) for H in (5, 10))
    whole = np.log(coarse.max_error / fine.max_error) / np.log(2)
    p = model.casadi.parameter_vector(lo)
    probed = _observed_rate(model, harmonic_balance(model, 5), coarse, p, 10, None, 1, True)
    assert 2.0 < whole < 4.5 and probed == pytest.approx(whole, rel=0.15), (probed, whole)


def test_a_try_beyond_the_tolerance_goes_on_without_stability_and_the_retrace_has_it_everywhere(seed_case_1,
                                                                                                 monkeypatch):
    """With --tol a try that will be traced again (a point beyond the tolerance) drops its stability from that
    point on; the try that is kept has multipliers at every point and gives the folds of a direct trace at
    its H."""
    from collections import Counter

    from modelgen.analyses.hb import frequency_response
    from modelgen.solvers.hb import HarmonicBalance

    model = seed_case_1
    lo, hi = model.omega_from_hz(1300), model.omega_from_hz(1500)
    calls: Counter = Counter()
    multipliers = HarmonicBalance.multipliers

    def counted(self, X, omega, p):
        calls[self.harmonics] += 1
        return multipliers(self, X, omega, p)

    monkeypatch.setattr(HarmonicBalance, "multipliers", counted)
    adapted = frequency_response(model, lo, hi, harmonics=3, tol=1e-5)
    coarse_calls = calls[3]
    coarse = frequency_response(model, lo, hi, harmonics=3, tol=None)
    H = adapted.harmonics
    assert H > 3 and adapted.within_tolerance
    assert all(pt.stable is not None for pt in adapted.points)
    assert coarse_calls < 0.5 * (calls[3] - coarse_calls) and coarse.max_error > 1e-5
    direct = frequency_response(model, lo, hi, harmonics=H, tol=None)
    assert np.allclose([e.omega for e in adapted.folds], [e.omega for e in direct.folds], rtol=1e-9, atol=0)


def test_a_try_at_the_harmonic_limit_keeps_its_stability(seed_case_1):
    """No finer try can follow one at max_harmonics: it is traced once, with stability at every point, and
    says that it is not within the tolerance."""
    from modelgen.analyses.hb import frequency_response

    model = seed_case_1
    lo, hi = model.omega_from_hz(1300), model.omega_from_hz(1500)
    limited = frequency_response(model, lo, hi, harmonics=3, tol=1e-5, max_harmonics=3)
    plain = frequency_response(model, lo, hi, harmonics=3, tol=None)
    assert limited.harmonics == 3 and limited.within_tolerance is False
    assert all(pt.stable is not None for pt in limited.points)
    assert [pt.omega for pt in limited.points] == [pt.omega for pt in plain.points]


def test_a_tolerance_run_interrupted_in_either_try_resumes_to_the_uninterrupted_result(seed_case_1):
    """Interrupted in the try that dropped its stability, or in the finer try after it, and resumed (with
    the H the interrupted try had, as the command line does): the result is the uninterrupted one, to the
    bit."""
    import signal

    from modelgen.analyses.hb import frequency_response
    from modelgen.process import interrupt

    model = seed_case_1
    lo, hi = model.omega_from_hz(1300), model.omega_from_hz(1500)
    counts: list[int] = []
    whole = frequency_response(model, lo, hi, harmonics=3, tol=1e-5, progress=lambda k, lam: counts.append(k))
    first_try = next(i for i in range(1, len(counts)) if counts[i] < counts[i - 1])  # the finer try restarts
    assert whole.harmonics > 3 and first_try > 20
    for stop_at in (first_try // 2, first_try + 20):
        calls = iter(range(1, 10**6))

        def progress(k, lam):
            if next(calls) == stop_at:
                interrupt._State.signum = signal.SIGINT

        with interrupt.handling():
            part = frequency_response(model, lo, hi, harmonics=3, tol=1e-5, progress=progress)
        assert part.status == "interrupted"
        if stop_at < first_try:  # interrupted after the first try dropped its stability
            assert part.harmonics == 3 and any(pt.stable is None for pt in part.points)
        resumed = frequency_response(model, lo, hi, harmonics=part.harmonics, tol=1e-5, resume=part.solver_branch)
        assert resumed.harmonics == whole.harmonics and len(resumed.points) == len(whole.points)
        for a, b in zip(resumed.points, whole.points):
            assert np.array_equal(a.x, b.x) and a.stable == b.stable
        assert [e.omega for e in resumed.events] == [e.omega for e in whole.events]


def test_a_remembered_estimate_is_computed_once_per_orbit_and_again_for_another():
    asked = []

    def estimate(x, omega, p):
        asked.append((x.copy(), omega))
        return Accuracy(float(np.sum(x)) * omega)

    remembered = Remembered(estimate)
    x, y = np.array([1.0, 2.0]), np.array([1.0, 2.0])
    first = remembered(x, 2.0, None)
    assert remembered(x, 2.0, None) is first and len(asked) == 1  # the same orbit: kept
    assert remembered(y, 2.0, None).error == first.error and len(asked) == 2  # another array: estimated
    assert remembered(x, 3.0, None).error == 9.0 and len(asked) == 3  # another frequency: estimated
