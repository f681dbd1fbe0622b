"""The second thread of a continuation (modelgen.solvers.overlap): where the multipliers are computed beside
the factors, the branch is the one traced on one thread, to the bit."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import modelgen.solvers.continuation as driver
import modelgen.solvers.overlap as overlap
from modelgen.analyses.hb import frequency_response, harmonic_balance
from modelgen.analyses.shooting import shooting_response
from modelgen.numeric.codegen import find_compiler
from modelgen.process.errors import SolveError
from modelgen.solvers.continuation import Settings, continue_branch
from modelgen.solvers.hb import HBProblem
from modelgen.solvers.shooting import ShootingProblem, build_shooting


class Wavering:
    """x^2 + lam^2 = 1 with one real multiplier whose modulus wavers about the unit circle along lam (guards
    refuse steps, midpoints are checked, period doublings are located), recording the threads it ran on."""

    concurrent_calls = True

    def __init__(self, fails_beyond: float = np.inf, independent: bool = True):
        self.threads: set[str] = set()
        self.fails_beyond = fails_beyond
        self.independent_monitor = independent  # False: only the midpoints' multipliers go to the second thread

    def residual(self, x, lam):
        return np.array([x[0] ** 2 + lam**2 - 1])

    def jacobian(self, x, lam):
        return self.residual(x, lam), np.array([[2 * x[0]]]), np.array([2 * lam])

    def multipliers(self, x, lam):
        self.threads.add(threading.current_thread().name)
        if lam > self.fails_beyond:
            raise SolveError(f"no multipliers at lam = {lam:.6f}")
        return np.array([-(1 + 0.3 * np.sin(40 * lam)) + 0.0j])


def _trace(problem, threads: bool, monkeypatch):
    monkeypatch.setattr(overlap, "_cores", lambda: 2)
    monkeypatch.setattr(driver, "OVERLAP_FROM", 0.0)
    if not threads:
        monkeypatch.setattr(driver, "available", lambda problem, monitor: False)
    settings = Settings(-2, 2, ds=0.05, ds_max=0.2, max_steps=300, geometric=True)
    try:
        return continue_branch(problem, np.array([-1.0]), 0.0, settings, 1, problem.multipliers)
    finally:
        monkeypatch.undo()


@pytest.mark.parametrize("independent", [True, False])
def test_a_branch_with_its_multipliers_on_a_second_thread_is_the_single_threaded_one(monkeypatch, independent):
    single, double = Wavering(independent=independent), Wavering(independent=independent)
    a, b = _trace(single, False, monkeypatch), _trace(double, True, monkeypatch)
    assert single.threads == {threading.main_thread().name}
    assert any(name.startswith("modelgen-overlap") for name in double.threads)  # the second thread was used
    assert len(a.points) == len(b.points) > 20
    assert len([e for e in a.events if e.kind == "period-doubling"]) >= 4
    for p, q in zip(a.points, b.points):
        assert np.array_equal(p.x, q.x) and p.lam == q.lam and np.array_equal(p.multipliers, q.multipliers)
    assert [(e.kind, e.point.lam) for e in a.events] == [(e.kind, e.point.lam) for e in b.events]
    assert a.state.ds == b.state.ds and a.status == b.status


def test_a_monitor_that_fails_on_the_second_thread_fails_as_on_one(monkeypatch):
    outcomes = []
    for threads in (False, True):
        try:
            branch = _trace(Wavering(fails_beyond=0.3), threads, monkeypatch)
            outcomes.append(("branch", len(branch.points), branch.status))
        except SolveError as error:
            outcomes.append(("error", str(error)))
    assert outcomes[0] == outcomes[1]
    assert outcomes[0][0] == "error" and "no multipliers at lam = 0.3" in outcomes[0][1]


def test_no_second_thread_off_the_main_thread_or_without_a_second_core(monkeypatch):
    problem = Wavering()
    monkeypatch.setattr(overlap, "_cores", lambda: 2)
    assert overlap.available(problem, problem.multipliers)
    assert not overlap.available(problem, None)
    seen = []
    worker = threading.Thread(target=lambda: seen.append(overlap.available(problem, problem.multipliers)))
    worker.start()
    worker.join()
    assert seen == [False]  # a Dask worker's thread: its cores are the worker's other tasks'
    monkeypatch.setattr(overlap, "_cores", lambda: 1)
    assert not overlap.available(problem, problem.multipliers)


def test_the_virtual_machine_keeps_one_thread(duffing):
    p = duffing.casadi.parameter_vector(1.0)
    assert not HBProblem(harmonic_balance(duffing, 3, compiled=False), p).concurrent_calls
    assert not ShootingProblem(build_shooting(duffing.kernel(False)), p).concurrent_calls
    assert HBProblem(harmonic_balance(duffing, 3), p).concurrent_calls == (find_compiler() is not None)


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
@pytest.mark.parametrize("method", ["hb", "shoot"])
def test_the_seed_branch_with_multipliers_on_a_second_thread_is_the_single_threaded_one(seed_case_1, monkeypatch,
                                                                                         method):
    """Both folds of the seed (1383.8 and 1436.0 Hz) and the unstable branch between them, the monodromies on
    the second thread (HB: of the points and the midpoints; shooting: of the midpoints, its points' come with
    their Jacobians): the same points, multipliers and events to the bit."""
    model = seed_case_1
    lo, hi = model.omega_from_hz(1350), model.omega_from_hz(1460)
    problem = HBProblem if method == "hb" else ShootingProblem
    runs, threads = [], []
    original = problem.multipliers

    def recording(self, x, lam):
        threads.append(threading.current_thread().name)
        return original(self, x, lam)

    for use in (False, True):
        monkeypatch.setattr(overlap, "_cores", lambda: 2)
        monkeypatch.setattr(driver, "OVERLAP_FROM", 0.0)
        monkeypatch.setattr(problem, "multipliers", recording)
        if not use:
            monkeypatch.setattr(driver, "available", lambda problem, monitor: False)
        if method == "hb":
            runs.append(frequency_response(model, lo, hi, tol=None))
        else:
            runs.append(shooting_response(model, lo, hi, tol=None, switch=False)[0])
        monkeypatch.undo()
    a, b = runs
    assert sum(name.startswith("modelgen-overlap") for name in threads) > 20
    assert len([e for e in a.events if e.kind == "fold"]) == 2
    assert len(a.points) == len(b.points) == len(a.solver_branch.points)
    for p, q in zip(a.solver_branch.points, b.solver_branch.points):
        assert np.array_equal(p.x, q.x) and p.lam == q.lam and np.array_equal(p.multipliers, q.multipliers)
    assert [(e.kind, e.omega) for e in a.events] == [(e.kind, e.omega) for e in b.events]
