"""Continuation driver: turning points, bifurcation location against independent computations (period doubling
at the Mathieu tongue, Neimark-Sacker on the forced van der Pol oscillator), branch points, loud failure."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from modelgen import load_model
from modelgen.process.errors import SolveError
from modelgen.analyses.hb import frequency_response, harmonic_balance
from modelgen.analyses.shooting import shooting_response
from modelgen.measures import multivalued_bands
from modelgen.solvers.continuation import Settings, continue_branch, continue_through

from oracles import mathieu_multipliers, multiplier_crossing, van_der_pol_flow

ZETA, KAPPA, FM = 0.02, 0.3, 2.0


@pytest.mark.heavy
def test_period_doubling_at_the_mathieu_tongue_boundaries():
    """Clearance oscillator pressed into contact (Fm = 2 > gap): its stability is that of the Mathieu equation.

    Near W = 2 the principal parametric resonance destabilises the forced periodic solution through a
    multiplier -1 at both tongue edges; SciPy's monodromy plus Brent's method gives them independently.
    """
    model = load_model("clearance-oscillator", {"zeta": ZETA, "kappa": KAPPA, "Fm": FM, "Fa": 0.0})
    response = frequency_response(model, 1.6, 2.4, harmonics=6, samples=64, ds=0.01, ds_max=0.01)
    doublings = [e for e in response.events if e.kind == "period-doubling"]
    assert len(doublings) == 2

    def edge(omega):
        mu = mathieu_multipliers(omega, ZETA, KAPPA)
        return np.max(np.abs(mu)) - 1

    exact = sorted([brentq(edge, 1.7, 2.0, xtol=1e-12), brentq(edge, 2.0, 2.3, xtol=1e-12)])
    located = sorted(e.omega for e in doublings)
    assert np.allclose(located, exact, rtol=1e-6), (located, exact)
    inside = [pt for pt in response.points if exact[0] + 1e-3 < pt.omega < exact[1] - 1e-3]
    outside = [pt for pt in response.points if pt.omega < exact[0] - 1e-3 or pt.omega > exact[1] + 1e-3]
    assert inside and not any(pt.stable for pt in inside)
    assert outside and all(pt.stable for pt in outside)


class Circle:
    """x^2 + lam^2 = 1: a branch with two turning points at lam = +-1 (x = 0)."""

    def residual(self, x, lam):
        return np.array([x[0] ** 2 + lam**2 - 1])

    def jacobian(self, x, lam):
        return self.residual(x, lam), np.array([[2 * x[0]]]), np.array([2 * lam])


def test_turning_points_are_passed_and_located():
    branch = continue_branch(Circle(), np.array([-1.0]), 0.0, Settings(-2, 2, ds=0.05, ds_max=0.1, max_steps=200))
    folds = [e for e in branch.events if e.kind == "fold"]
    assert len(folds) >= 2
    for fold in folds[:2]:
        assert abs(fold.point.lam) == pytest.approx(1.0, abs=1e-9)
        assert abs(fold.point.x[0]) < 1e-4


def test_no_fold_is_sought_within_the_fold_window_of_the_start():
    """From lam = 0.999 on the circle the turn at lam = 1 lies within a window of 0.01: it is passed, not
    reported, and the turn at lam = -1 beyond it still is."""
    start = np.array([-np.sqrt(1 - 0.999**2)])
    branch = continue_branch(Circle(), start, 0.999, Settings(-2, 2, ds=0.002, ds_max=0.05, max_steps=400,
                                                              fold_window=0.01))
    folds = [e.point.lam for e in branch.events if e.kind == "fold"]
    assert max(pt.x[0] for pt in branch.points) > 0.5  # the branch went round the turn at lam = 1
    assert folds and folds[0] == pytest.approx(-1.0, abs=1e-9)
    assert not any(abs(lam - 1) < 1e-3 for lam in folds)
    plain = continue_branch(Circle(), start, 0.999, Settings(-2, 2, ds=0.002, ds_max=0.05, max_steps=400))
    assert [e.point.lam for e in plain.events if e.kind == "fold"][0] == pytest.approx(1.0, abs=1e-9)


class Arctangent:
    """arctan(x) = lam/100: Newton on arctan from |x| > 1.39 moves further away with every step."""

    def __init__(self):
        self.jacobians = 0

    def residual(self, x, lam):
        return np.array([np.arctan(x[0]) - lam / 100])

    def jacobian(self, x, lam):
        self.jacobians += 1
        return self.residual(x, lam), np.array([[1 / (1 + x[0] ** 2)]]), np.array([-0.01])


def test_the_corrector_gives_up_on_newton_at_its_first_growing_step():
    from modelgen.solvers.continuation import _Corrector

    problem = Arctangent()
    corrector = _Corrector(problem, Settings(-1, 1))
    tangent = np.array([0.0, 1.0])  # the hyperplane lam = 0 through the predictor: solution x = 0
    assert corrector.correct(np.array([2.0, 0.0]), tangent) is None
    assert problem.jacobians == 2  # the step from x = 2 grows: no third iteration
    u, _ = corrector.correct(np.array([0.5, 0.0]), tangent)
    assert abs(u[0]) < 1e-12


class CubicS:
    """lam = x^3 - 3 x: an S with folds at x = +-1, lam = -+2."""

    def residual(self, x, lam):
        return np.array([x[0] ** 3 - 3 * x[0] - lam])

    def jacobian(self, x, lam):
        return self.residual(x, lam), np.array([[3 * x[0] ** 2 - 3]]), np.array([-1.0])


def test_folds_of_an_s_are_located_with_long_steps():
    settings = Settings(-30, 30, ds=2.0, ds_max=2.0, max_steps=400)
    branch = continue_branch(CubicS(), np.array([-3.0]), -18.0, settings)
    folds = sorted(e.point.lam for e in branch.events if e.kind == "fold")
    assert folds == pytest.approx([-2.0, 2.0], abs=1e-8)
    assert min(abs(pt.x[0]) for pt in branch.points) < 1.0  # the middle (unstable) part was traced, not skipped


@pytest.mark.parametrize("x_start", [-1.8793852415718, 1.5320888862380])
def test_a_start_inside_the_s_is_moved_out_until_the_branch_crosses_it_whole(x_start):
    """lam = x^3 - 3 x from lam = -1, inside the S: started on its lower arm the branch turns at lam = 2 and
    leaves where it started; started on its upper arm it meets no fold. Either way the start is moved out and
    the branch holds both folds and the three solutions between them."""
    settings = Settings(-1.0, 30.0, ds=0.5, ds_max=2.0, max_steps=400)

    def start(lam: float) -> np.ndarray:
        roots = np.roots([1.0, 0.0, -3.0, -lam])
        real = roots[np.abs(roots.imag) < 1e-9].real
        return np.array([real[np.argmin(np.abs(real - x_start))]])

    branch = continue_through(CubicS(), start, settings)
    folds = sorted(e.point.lam for e in branch.events if e.kind == "fold")
    assert folds == pytest.approx([-2.0, 2.0], abs=1e-8)
    lams = np.array([pt.lam for pt in branch.points])
    (band,) = multivalued_bands(lams, np.array(folds))
    assert band == pytest.approx((-2.0, 2.0), abs=1e-8)
    assert branch.points[0].lam < -2.0 and lams[-1] > 30.0


def cubic_lower_arm(lam: float) -> np.ndarray:
    """The solution of x^3 - 3 x = lam on the S's lower arm (x < -1)."""
    return np.array([min(r.real for r in np.roots([1.0, 0.0, -3.0, -lam]) if abs(r.imag) < 1e-9)])


def test_a_range_inside_the_s_is_traced_through_the_folds_beyond_both_its_ends():
    """lam = x^3 - 3 x over [-1.8, 1.8], which lies inside the S (folds at lam = -+2): from its lower arm the branch
    leaves through the far end, turns at lam = 2, comes back across the range, turns at lam = -2 beyond the
    start and crosses the range a third time: every lam of the range has its three solutions on the branch."""
    settings = Settings(-1.8, 1.8, ds=0.05, ds_max=0.2, max_steps=400)
    branch = continue_through(CubicS(), cubic_lower_arm, settings)
    folds = sorted(e.point.lam for e in branch.events if e.kind == "fold")
    assert folds == pytest.approx([-2.0, 2.0], abs=1e-8)
    lams = np.array([pt.lam for pt in branch.points])
    for lam in (-1.7, 0.0, 1.7):
        crossed = np.nonzero(np.diff(np.sign(lams - lam)))[0]
        assert len(crossed) == 3
        xs = sorted(branch.points[k].x[0] for k in crossed)
        assert xs == pytest.approx(sorted(np.roots([1.0, 0.0, -3.0, -lam]).real), abs=0.5)
    assert multivalued_bands(lams, np.array(folds))[0][0] == pytest.approx(-1.8)
    assert lams[-1] > 1.8 and branch.status == "completed"


def test_a_branch_interrupted_in_an_excursion_or_its_probe_resumes_to_the_uninterrupted_one():
    """Interrupted before any step, inside the range, beyond either end (in an excursion or in the probe that
    decides on it) and in the last probe: resumed, the branch is the uninterrupted one, points, events and message."""
    settings = Settings(-1.8, 1.8, ds=0.05, ds_max=0.2, max_steps=400)
    whole = continue_through(CubicS(), cubic_lower_arm, settings)
    asked = 0

    def counting() -> None:
        nonlocal asked
        asked += 1

    continue_through(CubicS(), cubic_lower_arm, settings, stop=counting)
    where = set()
    for k in range(0, asked, 3):
        calls = iter(range(10**6))  # a signal, once it came, stays (as interrupt.reason does)
        part = continue_through(CubicS(), cubic_lower_arm, settings, stop=lambda: "test" if next(calls) >= k else None)
        assert part.status == "interrupted"
        where.add(np.sign(np.trunc(part.points[-1].lam / 1.8)))  # -1, 0, 1: beyond the low end, inside, beyond
        resumed = continue_through(CubicS(), cubic_lower_arm, settings, resume=part)
        assert [pt.lam for pt in resumed.points] == [pt.lam for pt in whole.points]
        assert [(e.kind, e.point.lam) for e in resumed.events] == [(e.kind, e.point.lam) for e in whole.events]
        assert resumed.message == whole.message == "left the range [-1.8, 1.8]"
    assert where == {-1.0, 0.0, 1.0}


def test_a_start_outside_the_s_is_traced_as_it_is():
    settings = Settings(-30.0, 30.0, ds=0.5, ds_max=2.0, max_steps=400)
    through = continue_through(CubicS(), lambda lam: np.array([-3.0]), settings)
    plain = continue_branch(CubicS(), np.array([-3.0]), -30.0, settings)
    assert [pt.lam for pt in through.points] == [pt.lam for pt in plain.points]


class Monitored(Circle):
    """The circle with a constant multiplier, counting the monitor's calls."""

    def __init__(self):
        self.calls = 0

    def multipliers(self, x, lam):
        self.calls += 1
        return np.array([0.5 + 0.0j])


def test_the_monitor_is_dropped_after_the_first_point_refused_and_a_resume_drops_it_there_too():
    settings = Settings(-2, 2, ds=0.05, ds_max=0.1, max_steps=60)
    keep = lambda point: point.lam < 0.5  # noqa: E731
    problem = Monitored()
    whole = continue_branch(problem, np.array([-1.0]), 0.0, settings, 1, problem.multipliers, keep_monitoring=keep)
    first = next(k for k, pt in enumerate(whole.points) if pt.lam >= 0.5)
    assert all(pt.multipliers is not None for pt in whole.points[:first + 1])
    assert first + 1 < len(whole.points) and all(pt.multipliers is None for pt in whole.points[first + 1:])
    assert problem.calls == first + 1  # no multipliers asked for a point after it

    def stop_at_step(k: int):
        asked = iter(range(10**6))
        return lambda: "test" if next(asked) == k else None

    for steps in (first - 3, first + 4):  # interrupted before the monitor is dropped, and after
        part = continue_branch(problem, np.array([-1.0]), 0.0, settings, 1, problem.multipliers,
                               stop=stop_at_step(steps), keep_monitoring=keep)
        resumed = continue_branch(problem, None, 0.0, settings, 1, problem.multipliers, resume=part,
                                  keep_monitoring=keep)
        assert part.status == "interrupted" and len(resumed.points) == len(whole.points)
        for a, b in zip(resumed.points, whole.points):
            assert np.array_equal(a.x, b.x) and a.lam == b.lam and (a.multipliers is None) == (b.multipliers is None)


class Wavering(Circle):
    """The circle with one real multiplier whose modulus wavers about the unit circle along lam: the multiplier
    guards refuse steps now and then, and period doublings mark where it crosses -1."""

    def __init__(self):
        self.jacobians = 0

    def jacobian(self, x, lam):
        self.jacobians += 1
        return super().jacobian(x, lam)

    def multipliers(self, x, lam):
        return np.array([-(1 + 0.3 * np.sin(40 * lam)) + 0.0j])


def test_the_multiplier_guards_first_or_the_factors_first_give_the_same_branch(monkeypatch):
    """Of the multiplier guards and the factorisation the cheaper runs first: the branch, its events and its
    step sizes are the same either way, and with the multipliers first a step they refuse costs no Jacobian."""
    import modelgen.solvers.continuation as driver

    settings = Settings(-2, 2, ds=0.05, ds_max=0.2, max_steps=300, geometric=True)
    runs = {}
    for first in (True, False):
        monkeypatch.setattr(driver._Costs, "cheaper", lambda self, a, b, first=first: first)
        problem = Wavering()
        branch = continue_branch(problem, np.array([-1.0]), 0.0, settings, 1, problem.multipliers)
        runs[first] = (branch, problem.jacobians)
    (a, jacobians_a), (b, jacobians_b) = runs[True], runs[False]
    assert len(a.points) == len(b.points) > 20 and len([e for e in a.events if e.kind == "period-doubling"]) >= 4
    for p, q in zip(a.points, b.points):
        assert np.array_equal(p.x, q.x) and p.lam == q.lam and np.array_equal(p.multipliers, q.multipliers)
    assert [(e.kind, e.point.lam) for e in a.events] == [(e.kind, e.point.lam) for e in b.events]
    assert a.state.ds == b.state.ds and jacobians_a < jacobians_b


class Broken:
    """A residual with no solution beyond lam = 0.5: continuation must stall there and keep what it had."""

    def residual(self, x, lam):
        return np.array([x[0] - lam if lam < 0.5 else x[0] ** 2 + 1])

    def jacobian(self, x, lam):
        if lam < 0.5:
            return self.residual(x, lam), np.array([[1.0]]), np.array([-1.0])
        return self.residual(x, lam), np.array([[2 * x[0]]]), np.array([0.0])


def test_failure_is_loud_and_the_partial_branch_is_kept():
    branch = continue_branch(Broken(), np.array([0.0]), 0.0, Settings(-1, 2, ds=0.05, ds_max=0.05))
    assert branch.status == "stalled"
    assert "lam = 0.4" in branch.message or "lam = 0.5" in branch.message
    assert len(branch.points) >= 8 and max(pt.lam for pt in branch.points) < 0.5


def test_empty_range_is_rejected():
    with pytest.raises(SolveError):
        Settings(1.0, 1.0)


class Transcritical:
    """x (lam - x) = 0: the branches x = 0 and x = lam cross at the origin, a simple branch point."""

    def residual(self, x, lam):
        return np.array([x[0] * (lam - x[0])])

    def jacobian(self, x, lam):
        return self.residual(x, lam), np.array([[lam - 2 * x[0]]]), np.array([x[0]])


def test_branch_point_from_the_bordered_determinant():
    branch = continue_branch(Transcritical(), np.array([0.0]), -1.0, Settings(-1, 1, ds=0.07, ds_max=0.07))
    points = [e for e in branch.events if e.kind == "branch-point"]
    assert len(points) == 1 and abs(points[0].point.lam) < 1e-9 and points[0].located
    assert not [e for e in branch.events if e.kind == "fold"]


def test_folds_are_not_branch_points():
    branch = continue_branch(Circle(), np.array([-1.0]), 0.0, Settings(-2, 2, ds=0.05, ds_max=0.1, max_steps=200))
    assert [e.kind for e in branch.events][:2] == ["fold", "fold"]
    assert not [e for e in branch.events if e.kind == "branch-point"]


class HoleNearFold(Circle):
    """The circle, with a residual that fails (NaN) just around the turning point at lam = 1 (|x| < 0.01):
    the steps of size 0.1 pass over the hole, the trial points that locate the fold fall into it."""

    def residual(self, x, lam):
        if abs(x[0]) < 0.01 and lam > 0:
            return np.array([np.nan])
        return super().residual(x, lam)

    def jacobian(self, x, lam):
        R = self.residual(x, lam)
        return R, np.array([[2 * x[0]]]), np.array([2 * lam])


def test_an_event_that_cannot_be_located_is_marked_with_its_bracket():
    """The corrector fails inside the step that holds the fold: the event is kept, marked as not located,
    with the lam values of the two points around it, instead of being reported at the last trial point."""
    branch = continue_branch(HoleNearFold(), np.array([-1.0]), 0.0, Settings(-2, 2, ds=0.1, ds_max=0.1, max_steps=60))
    fold = next(e for e in branch.events if e.kind == "fold")
    assert not fold.located
    lo, hi = sorted(fold.bracket)
    assert lo < 1 - 1e-3 and hi <= 1.0 and abs(fold.point.lam - 1) > 1e-6  # not at the fold, and said so
    located = [e for e in branch.events if e.kind == "fold" and e.located]
    assert located and abs(abs(located[0].point.lam) - 1) < 1e-9  # the other turning point is located


VAN_DER_POL = '''
"""x'' - eps (1 - x^2) x' + x = eps g cos(Omega t): the damping is a negative Rayleigh dissipation."""
import sympy as sp
from modelgen import LagrangianSpec
from modelgen.symbolic.derive import OMEGA, TIME

x, x_dot = sp.symbols("x x_dot", real=True)
eps, g = sp.symbols("eps g", real=True)
MODEL = LagrangianSpec(
    name="forced-van-der-pol", time=TIME, omega=OMEGA, coordinates=(x,), velocities=(x_dot,),
    kinetic=x_dot**2 / 2, potential=x**2 / 2, dissipation=-eps * (1 - x**2) * x_dot**2 / 2,
    forces=(eps * g * sp.cos(OMEGA * TIME),), parameters=(eps, g), parameter_values={"eps": 0.1, "g": 2.0},
)
'''


@pytest.fixture(scope="module")
def van_der_pol(tmp_path_factory):
    path = tmp_path_factory.mktemp("user-model") / "van_der_pol.py"
    path.write_text(VAN_DER_POL)
    return load_model(str(path))


@pytest.mark.heavy
@pytest.mark.parametrize("method", ["shoot", "hb"])
@pytest.mark.parametrize("direction, lo, hi", [("up", 1.0, 1.15), ("down", 0.85, 1.0)])
def test_torus_birth_of_the_forced_van_der_pol_oscillator(van_der_pol, method, direction, lo, hi):
    """eps = 0.1, g = 2 (a user .py Lagrangian): the entrained orbit of Omega = 1 loses stability on each side
    through one Neimark-Sacker point, where SciPy's multipliers (DOP853 flow, orbit by fsolve) leave the unit
    circle as a complex pair (brentq). Averaging (x = r cos(Omega t - phi), detuning s = (Omega^2 - 1)/(eps
    Omega)) puts the torus birth where r^2 = 2 with g^2 / Omega^2 = 2 (1/4 + s^2), |s| > 1/2, up to O(eps^2)."""
    eps, g = 0.1, 2.0
    if method == "shoot":
        (response,) = shooting_response(van_der_pol, lo, hi, direction=direction, switch=False, ds_max=0.01)
    else:
        response = frequency_response(van_der_pol, lo, hi, harmonics=7, direction=direction, ds_max=0.01)
    assert response.status == "completed"
    (event,) = response.events
    assert event.kind == "neimark-sacker" and event.located
    x0 = event.x[:2] if method == "shoot" else harmonic_balance(van_der_pol, 7).states_at(event.x, event.omega,
                                                                                           np.zeros(1))[0]
    exact = multiplier_crossing(lambda x, w: van_der_pol_flow(x, w, eps, g), event.omega, x0, 1e-4,
                                "neimark-sacker")
    assert event.omega == pytest.approx(exact, rel=1e-6 if method == "shoot" else 1e-5)

    def averaging(omega):
        return 2 * (0.25 + ((omega**2 - 1) / (eps * omega)) ** 2) - g**2 / omega**2

    assert event.omega == pytest.approx(brentq(averaging, lo, hi), abs=eps**2 / 2)
    assert event.coordinates["x"]["amplitude"] == pytest.approx(np.sqrt(2), rel=eps**2 / 2)
    assert all(pt.stable == (abs(pt.omega - 1) < abs(event.omega - 1)) for pt in response.points
               if abs(pt.omega - event.omega) > 1e-3)


def test_linearization_gives_the_tangent_determinant_and_solves_of_the_bordered_matrix():
    """One factorisation with the previous tangent as the last row: everything the next step needs must equal
    what the bordered matrix with the new tangent gives directly (NumPy's solve and determinant)."""
    from modelgen.solvers.continuation import _Corrector

    class Random:
        def __init__(self, n, seed):
            rng = np.random.default_rng(seed)
            self.J, self.Jl = rng.standard_normal((n, n)), rng.standard_normal(n)

        def jacobian(self, x, lam):
            return np.zeros(len(x)), self.J, self.Jl

    for seed, n in [(0, 3), (1, 40)]:
        rng = np.random.default_rng(100 + seed)
        corrector = _Corrector(Random(n, seed), Settings(-1, 1))
        previous = rng.standard_normal(n + 1)
        previous /= np.linalg.norm(previous)
        linear = corrector.linearize(np.zeros(n + 1), previous)
        A = np.hstack([corrector.problem.J, corrector.problem.Jl[:, None]])
        t = linear.tangent
        assert np.linalg.norm(A @ t) < 1e-12 and abs(np.linalg.norm(t) - 1) < 1e-14 and t @ previous > 0
        M = np.vstack([A, t])
        sign, logdet = np.linalg.slogdet(M)
        assert linear.bordered[0] == sign and linear.bordered[1] == pytest.approx(logdet, rel=1e-12)
        b = rng.standard_normal(n + 1)
        assert np.allclose(linear.solve(b), np.linalg.solve(M, b), rtol=1e-10, atol=1e-12)
        kept = corrector.linearize(np.zeros(n + 1), previous, keep=True)
        assert np.allclose(kept.tangent, previous, rtol=0, atol=1e-15)
        assert np.allclose(kept.solve(b), np.linalg.solve(np.vstack([A, previous]), b), rtol=1e-10, atol=1e-12)


def _duffing_first_harmonic_folds(zeta: float, gamma: float, force: float) -> list[float]:
    """Folds of the one-harmonic Duffing response in closed form: the amplitude a and Omega^2 = s satisfy
    ((1 - s) a + 3/4 gamma a^3)^2 + 4 zeta^2 s a^2 = F^2, a quadratic in s; the folds are the extrema of
    Omega(a) on its upper root."""
    def omega(a: float) -> float:
        c = 1 + 0.75 * gamma * a * a
        b = (4 * zeta**2 - 2 * c) * a * a
        discriminant = b * b - 4 * a * a * (c * c * a * a - force**2)
        return float(np.sqrt((-b + np.sqrt(discriminant)) / (2 * a * a))) if discriminant >= 0 else np.nan

    a = np.linspace(1.0, 3.0, 4001)
    w = np.array([omega(v) for v in a])  # NaN beyond the largest amplitude
    d = np.diff(w)
    turns = [i for i in range(len(d) - 1) if np.isfinite(d[i] + d[i + 1]) and d[i] * d[i + 1] < 0]
    slope = lambda v: omega(v + 1e-7) - omega(v - 1e-7)  # noqa: E731
    return sorted(omega(brentq(slope, a[i], a[i + 2], xtol=1e-14)) for i in turns)


@pytest.mark.parametrize("ds_max", [0.3, 1.0])
def test_a_fold_pair_closer_than_the_step_cap_is_found(ds_max):
    """A hysteresis loop 8e-4 wide in Omega (Duffing, F just above the onset of the jump) with a step cap of
    the whole range: both folds are found, at their closed-form one-harmonic values."""
    exact = _duffing_first_harmonic_folds(0.05, 0.1, 0.17)
    assert len(exact) == 2 and 5e-4 < exact[1] - exact[0] < 1e-3
    response = frequency_response(load_model("duffing", {"F": 0.17}), 0.8, 1.4, harmonics=1, ds_max=ds_max)
    assert sorted(e.omega for e in response.folds) == pytest.approx(exact, rel=1e-10)


@pytest.mark.heavy
def test_the_seed_period_doubling_stretch_is_found_with_a_large_step_cap(seed_case_1):
    """The seed's 3193-3277 Hz period-doubling stretch, which a step cap of 0.3 once stepped over: the guards on
    the multipliers refuse the steps that would, and every event equals the default cap's to 1e-6."""
    model = seed_case_1
    lo, hi = model.omega_from_hz(300), model.omega_from_hz(3300)
    events = {}
    for ds_max in (None, 0.3):
        response = frequency_response(model, lo, hi, ds_max=ds_max, tol=None)
        events[ds_max] = {kind: sorted(e.f_hz for e in response.events if e.kind == kind)
                          for kind in ("fold", "period-doubling")}
    assert [len(events[0.3][kind]) for kind in ("fold", "period-doubling")] == [2, 2], events
    for kind in ("fold", "period-doubling"):
        assert events[0.3][kind] == pytest.approx(events[None][kind], rel=1e-6), (kind, events)
