"""Integration kernel: compiled C against its Python twin, event location, variational equations, errors."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from modelgen import load_model

from modelgen.numeric.kernel import (BATCH_JAC, BATCH_JAC_MODE, BATCH_SWITCH, KernelError, PythonKernel,
                                     build_kernel_functions)
from modelgen.solvers.integrate import integrate_adaptive


@pytest.fixture(scope="module")
def separating(seed_case_1):
    """The seed model settled at 1420 Hz on its lower branch, where mesh 2 loses contact once per period."""
    kernel = seed_case_1.kernel()
    p = seed_case_1.casadi.parameter_vector(seed_case_1.omega_from_hz(1420))
    x, _ = kernel.advance(seed_case_1.rest_state(), p, 0.0, 2 * np.pi / 400, 400 * 400, events=True)
    states, _ = kernel.record(x, p, 0.0, 2 * np.pi / 400, 400, events=True, outputs=False)
    switches = kernel.batch(BATCH_SWITCH, np.zeros(len(states)), states, p)
    assert np.any(np.sign(switches) != np.sign(switches[0])), "the orbit must cross a contact surface"
    return seed_case_1, kernel, x, p


def test_compiled_kernel_matches_its_python_twin(separating):
    model, kernel, x, p = separating
    twin = model.kernel(compiled=False)
    dp = np.zeros(len(p))
    dp[0] = 1.0
    for events in (False, True):
        xc, Phi_c, sig_c = kernel.segment(x, p, dp, 0.0, 2 * np.pi / 100, 100, events)
        xp, Phi_p, sig_p = twin.segment(x, p, dp, 0.0, 2 * np.pi / 100, 100, events)
        assert np.allclose(xc, xp, rtol=0, atol=1e-12)
        assert np.allclose(Phi_c, Phi_p, rtol=0, atol=1e-10)
        assert np.allclose(sig_c, sig_p, rtol=0, atol=1e-10)


def test_event_location_gives_fourth_order_across_the_contact_changes(separating):
    """One period map against DOP853 at tight tolerances: N^-4 with the steps restarted at each crossing,
    only about N^-2 without (a fixed step straddles each kink)."""
    model, kernel, x, p = separating
    reference = integrate_adaptive(model.compiled(), p, x, 2 * np.pi / p[0], rtol=1e-13, atol=1e-13).y[:, -1]
    steps = np.array([100, 200, 400, 800])

    def slope(events):
        errors = [np.max(np.abs(kernel.advance(x, p, 0.0, 2 * np.pi / N, N, events)[0] - reference)) for N in steps]
        return -np.polyfit(np.log(steps), np.log(errors), 1)[0], errors

    with_events, errors = slope(True)
    fixed, errors_fixed = slope(False)
    assert 3.6 < with_events < 4.4, errors
    assert fixed < 3.0, errors_fixed
    assert errors[1] < 0.05 * errors_fixed[1]


@pytest.mark.heavy
@pytest.mark.parametrize("damping", ["viscous", "contact"])
def test_variational_equations_match_finite_differences_across_contact_changes(damping):
    """Phi = dx_T/dx0 and dx_T/dOmega of the event-located flow against central differences. With damping in
    contact only, the right-hand side jumps at each crossing and the saltation matrices carry the difference."""
    model = load_model("double-mesh-helical", {"mesh_damping": damping})
    kernel = model.kernel()
    p = model.casadi.parameter_vector(model.omega_from_hz(1420))
    x, _ = kernel.advance(model.rest_state(), p, 0.0, 2 * np.pi / 200, 200 * 300, events=True)
    dp = np.zeros(len(p))
    dp[0] = 1.0
    N, h = 200, 1e-7

    def end(x0, q):
        return kernel.segment(x0, q, dp, 0.0, 2 * np.pi / N, N, True)[0]

    _, Phi, sig = kernel.segment(x, p, dp, 0.0, 2 * np.pi / N, N, True)
    fd = np.column_stack([(end(x + h * e, p) - end(x - h * e, p)) / (2 * h) for e in np.eye(len(x))])
    assert np.max(np.abs(fd - Phi)) < 1e-6 * np.max(np.abs(Phi))
    up, down = p.copy(), p.copy()
    up[0] += h
    down[0] -= h
    assert np.max(np.abs((end(x, up) - end(x, down)) / (2 * h) - sig)) < 1e-6 * np.max(np.abs(sig))
    if damping == "contact":  # the saltation matters: the product of the pieces' step Jacobians alone misses it
        without = PythonKernel(build_kernel_functions(replace(model.casadi, discontinuous=False)))
        _, Phi_without, _ = without.segment(x, p, dp, 0.0, 2 * np.pi / N, N, True)
        assert np.max(np.abs(fd - Phi_without)) > 1e-3 * np.max(np.abs(Phi))


def test_piecewise_jacobian_is_the_derivative_of_its_piece(separating):
    """On a smooth piece (indicators given) the Jacobian is that piece's, whichever side the state lies on."""
    model, kernel, x, p = separating
    indicators = (kernel.batch(BATCH_SWITCH, np.zeros(1), x[None], p) > 0).astype(float)
    J_piece = kernel.batch(BATCH_JAC_MODE, np.zeros(1), x[None], p, indicators=indicators)[0]
    J_state = kernel.batch(BATCH_JAC, np.zeros(1), x[None], p)[0]
    assert np.allclose(J_piece, J_state, rtol=1e-13, atol=1e-13)  # the state is on that piece
    flipped = indicators.copy()
    flipped[0, 0] = 1 - flipped[0, 0]  # mesh 1 on the other side of +w: its stiffness terms change
    J_other = kernel.batch(BATCH_JAC_MODE, np.zeros(1), x[None], p, indicators=flipped)[0]
    assert np.max(np.abs(J_other - J_state)) > 1e-2 * np.max(np.abs(J_state))


def test_kernel_failures_name_where_they_happened(separating):
    model, kernel, x, p = separating
    with pytest.raises(KernelError, match=r"crossing u1 = \+w .*Omega/omega_h = .*step 17"):
        kernel._check(np.array([1, 0, 17], dtype=np.intc), p, "integration")
    with pytest.raises(KernelError, match="non-finite state"):
        bad = x.copy()
        bad[0] = np.nan
        kernel.advance(bad, p, 0.0, 2 * np.pi / 50, 50)
