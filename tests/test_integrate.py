"""RK4 period maps and integrators against closed forms and an adaptive reference."""

from __future__ import annotations

import numpy as np
import pytest

from modelgen import load_model
from modelgen.process.errors import SolveError
from modelgen.numeric.codegen import find_compiler
from modelgen.solvers.integrate import IntegrationError, advance, integrate_adaptive, record, sweep
from modelgen.solvers.rk4 import build_period_maps, compile_period_maps


@pytest.fixture(scope="module")
def duffing_model():
    return load_model("duffing", {"gamma": 0.5, "zeta": 0.05, "F": 0.4})


def test_rk4_converges_at_fourth_order_on_duffing(duffing_model):
    """Error of one period map against a tight DOP853 solution falls as N^-4."""
    omega = 1.3
    p = duffing_model.casadi.parameter_vector(omega)
    x0 = np.array([0.3, -0.2])
    T = 2 * np.pi / omega
    reference = integrate_adaptive(duffing_model.vm(), p, x0, T, rtol=1e-13, atol=1e-15).y[:, -1]
    steps = [20, 40, 80, 160]
    errors = []
    for N in steps:
        maps = build_period_maps(duffing_model.casadi, N)
        errors.append(np.linalg.norm(maps.period(x0, p) - reference))
    slope = -np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert 3.8 < slope < 4.3, (errors, slope)


def test_linear_oscillator_matches_closed_form_steady_state():
    """x'' + 2 zeta x' + x = F cos(Omega t): amplitude F / sqrt((1 - W^2)^2 + (2 zeta W)^2)."""
    zeta, F, omega = 0.1, 0.5, 0.8
    model = load_model("duffing", {"gamma": 0.0, "zeta": zeta, "F": F})
    maps = build_period_maps(model.casadi, 400)
    p = model.casadi.parameter_vector(omega)
    trajectory = record(maps, np.zeros(2), p, settle=60, periods=2)
    x = trajectory.states[:, 0]
    amplitude = F / np.hypot(1 - omega**2, 2 * zeta * omega)
    phase = np.arctan2(2 * zeta * omega, 1 - omega**2)
    exact = amplitude * np.cos(omega * trajectory.times - phase)
    assert np.max(np.abs(x - exact)) < 1e-8 * amplitude


def test_free_clearance_oscillator_period_closed_form():
    """Undamped unit oscillator with half gap b started at rest at A > b: T = 2 pi + 4 b / (A - b)."""
    model = load_model("clearance-oscillator", {"zeta": 0, "Fm": 0, "Fa": 0, "kappa": 0})
    A, b = 3.0, 1.0
    maps = build_period_maps(model.casadi, 4000)
    p = model.casadi.parameter_vector(1.0)  # Omega only sets the step: h = 2 pi / 4000
    trajectory = record(maps, np.array([A, 0.0]), p, settle=0, periods=3)
    t, v = trajectory.times, trajectory.states[:, 1]
    # Velocity changes sign from + to - at every maximum of x; interpolate the crossings.
    idx = np.flatnonzero((v[:-1] > 0) & (v[1:] <= 0))
    crossings = t[idx] - v[idx] * (t[idx + 1] - t[idx]) / (v[idx + 1] - v[idx])
    periods = np.diff(np.concatenate([[0.0], crossings]))
    expected = 2 * np.pi + 4 * b / (A - b)
    assert len(periods) >= 2
    assert np.allclose(periods, expected, rtol=1e-4), (periods, expected)


@pytest.mark.heavy
def test_seed_model_fixed_step_agrees_with_adaptive_in_contact(seed_case_1):
    """550 Hz, meshes in contact: 200 RK4 steps per period against DOP853 at rtol 1e-11."""
    model = seed_case_1
    omega_h, _ = model.scales()
    omega = 2 * np.pi * 550 / omega_h
    p = model.casadi.parameter_vector(omega)
    static = model.static()
    x0 = np.zeros(model.casadi.n_states)
    x0[:5] = static.state / static.length_scale
    maps = compile_period_maps(build_period_maps(model.casadi, 200))
    periods = 10
    fixed = advance(maps, x0, p, periods)
    adaptive = integrate_adaptive(model.compiled(), p, x0, periods * 2 * np.pi / omega).y[:, -1]
    scale = np.abs(adaptive).max()
    assert np.max(np.abs(fixed - adaptive)) < 1e-7 * scale
    # and the motion stayed in contact (it is the smooth regime the check is meant for)
    trajectory = record(maps, x0, p, 0, periods)
    u1 = trajectory.outputs[:, model.casadi.output_index("u1")]
    assert u1.min() > model.scales()[1]


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_compiled_and_virtual_machine_period_maps_agree(seed_case_2):
    maps = build_period_maps(seed_case_2.casadi, 100)
    compiled = compile_period_maps(maps)
    assert compiled.backend == "c"
    p = seed_case_2.casadi.parameter_vector(1.1)
    x0 = np.random.default_rng(3).normal(size=seed_case_2.casadi.n_states)
    assert np.allclose(compiled.periods(x0, p), maps.periods(x0, p), rtol=1e-12, atol=1e-12)


def test_trajectory_outputs_are_the_model_outputs(seed_case_1):
    maps = build_period_maps(seed_case_1.casadi, 50)
    p = seed_case_1.casadi.parameter_vector(0.9)
    x0 = np.random.default_rng(5).normal(size=10)
    t, X, Y = maps.trajectory(x0, p)
    vm = seed_case_1.vm()
    for k in (0, 17, 50):
        assert np.allclose(Y[k], vm.evaluate("outputs", t[k], X[k], p).ravel(), rtol=1e-12, atol=1e-14)
    assert t[-1] == pytest.approx(2 * np.pi / 0.9, rel=1e-12)


def test_divergence_is_reported_with_where_it_happened():
    model = load_model("duffing", {"gamma": -1.0, "zeta": 0.0, "F": 5.0})
    maps = build_period_maps(model.casadi, 50)
    p = model.casadi.parameter_vector(1.0)
    with pytest.raises(IntegrationError) as info:
        advance(maps, np.zeros(2), p, 200)
    assert "period" in str(info.value) and info.value.period_index >= 1


def test_sweep_keeps_partial_results_when_it_diverges():
    """Undamped softening Duffing: fine at Omega = 0.3, escapes to infinity at 0.5."""
    model = load_model("duffing", {"gamma": -1.0, "zeta": 0.0, "F": 0.25})
    maps = build_period_maps(model.casadi, 50)
    p = model.casadi.parameter_vector(0.3)
    branch = sweep(maps, p, [0.3, 0.5, 0.8], np.zeros(2), 30, 2, "up")
    assert len(branch.points) == 1 and branch.points[0].omega == 0.3
    assert branch.error is not None and "Omega = 0.5" in branch.error


def test_too_few_steps_rejected(duffing_model):
    with pytest.raises(SolveError):
        build_period_maps(duffing_model.casadi, 10)


def test_period_maps_fall_back_to_the_virtual_machine_with_a_warning(monkeypatch, capsys, duffing_model):
    """Without a compiler the period maps run on CasADi's virtual machine, say so, and still give the flow: DOP853's
    to the error of 200 RK4 steps, and the compiled maps' result to rounding where there is a compiler (the
    period maps' VM path; the kernel's Python twin is compared in tests/test_kernel.py)."""
    import modelgen.numeric.codegen as codegen

    p = duffing_model.casadi.parameter_vector(1.0)
    x0 = np.array([0.1, 0.0])
    maps = build_period_maps(duffing_model.casadi, 200)
    compiled = compile_period_maps(maps).period(x0, p) if codegen.find_compiler() is not None else None
    monkeypatch.setattr(codegen, "find_compiler", lambda: None)
    fallback = compile_period_maps(maps)
    assert fallback.backend == "vm"
    assert "no C compiler" in capsys.readouterr().err
    end = fallback.period(x0, p)
    reference = integrate_adaptive(duffing_model.vm(), p, x0, 2 * np.pi, rtol=1e-13, atol=1e-15).y[:, -1]
    assert np.max(np.abs(end - reference)) < 2e-7  # RK4 at 200 steps: 5e-8
    if compiled is not None:
        assert np.allclose(end, compiled, rtol=1e-13, atol=1e-15)


def test_settle_stops_on_the_periodic_orbit_and_not_before(duffing):
    """The settled state is a fixed point of the period map (to the tolerance), reached in fewer periods than
    the limit; with a limit below that it returns after exactly the limit, as a fixed settle would."""
    from modelgen.solvers.integrate import advance, settle

    maps = duffing.period_maps(200)
    p = duffing.casadi.parameter_vector(1.2)
    integrated = []

    class Counting:
        def advance(self, x0, q, periods):
            integrated.append(periods)
            return maps.advance(x0, q, periods)

    x = settle(Counting(), duffing.rest_state(), p, 400, tolerance=1e-9)
    assert sum(integrated) < 400
    assert np.max(np.abs(advance(maps, x, p, 1) - x)) <= 2e-9 * (1 + np.max(np.abs(x)))
    assert np.max(np.abs(advance(maps, duffing.rest_state(), p, 400) - x)) < 1e-7
    short = settle(maps, duffing.rest_state(), p, 7, tolerance=1e-9)
    assert np.allclose(short, advance(maps, duffing.rest_state(), p, 7), rtol=0, atol=1e-12)
