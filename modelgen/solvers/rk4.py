"""Fixed-step RK4 period maps as CasADi graphs, generated as C.

One RK4 step advances the augmented state z = [t; x]. Everything in the step
that depends on the parameters only (the step size h = 2 pi / (Omega N),
damping coefficients, trigonometric functions of the helix angle...) is
extracted once per call (``casadi.extract_parametric``), so the inner loop
evaluates only state-dependent work. ``mapaccum`` repeats the step N times per
mesh period and the period map M times, so one call of compiled C advances
many periods and no Python runs per step.

Functions (all on the scaled form, p[0] = Omega / omega_h):

``<c>_period(x0, p) -> x_T``
    one excitation period from t = 0 (the flow is T-periodic, so every period
    can start at t = 0);
``<c>_periods(x0, p) -> X``
    ``block`` periods; column k is the state after period k + 1 (Poincare samples);
``<c>_monodromy(x0, p) -> (x_T, M)``
    one period and its Jacobian with respect to x0 (the monodromy matrix);
``<c>_trajectory(x0, p) -> (Z, Y)``
    one period with every step: Z = [t; x] at the N + 1 step times, Y the
    model outputs there.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import casadi as ca
import numpy as np

from ..errors import SolveError
from ..numeric.casadi_model import CasadiModel
from ..numeric.codegen import compile_source, compiler_or_warn, generate_c, load_functions

MIN_STEPS_PER_PERIOD = 20
DEFAULT_BLOCK = 10


@dataclass(frozen=True)
class PeriodMaps:
    """RK4 period maps of one model at a fixed number of steps per period."""

    model: CasadiModel
    steps_per_period: int
    block: int
    c_name: str
    functions: Mapping[str, ca.Function] = field(repr=False)
    backend: str = "vm"

    def name(self, role: str) -> str:
        return f"{self.c_name}_{role}"

    def period(self, x0, p) -> np.ndarray:
        return np.array(self.functions[self.name("period")](x0, p), dtype=float).ravel()

    def periods(self, x0, p) -> np.ndarray:
        """States after each of ``block`` periods, shape (block, n)."""
        return np.array(self.functions[self.name("periods")](x0, p), dtype=float).T

    def monodromy(self, x0, p) -> tuple[np.ndarray, np.ndarray]:
        """State after one period and the monodromy matrix d x_T / d x0 (AD through the RK4 steps)."""
        xT, M = self.functions[self.name("monodromy")](x0, p)
        return np.array(xT, dtype=float).ravel(), np.array(M, dtype=float)

    def trajectory(self, x0, p) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Times (N+1,), states (N+1, n) and outputs (N+1, n_out) over one period."""
        Z, Y = self.functions[self.name("trajectory")](x0, p)
        Z, Y = np.array(Z, dtype=float), np.array(Y, dtype=float)
        return Z[0], Z[1:].T, Y.T


def check_steps(steps_per_period: int) -> None:
    if int(steps_per_period) != steps_per_period or steps_per_period < MIN_STEPS_PER_PERIOD:
        raise SolveError(f"steps per period must be an integer >= {MIN_STEPS_PER_PERIOD}, got {steps_per_period}")


def rk4_step(model: CasadiModel, steps_per_period: int, c_name: str) -> tuple[ca.Function, ca.Function]:
    """One RK4 step of z = [t; x] with h = 2 pi / (Omega N), split into hoisted coefficients c(p) and step(z, c, p)."""
    rhs = model.function("rhs")
    n, n_p = model.n_states, len(model.parameter_names)
    z = ca.SX.sym("z", n + 1)
    p = ca.SX.sym("p", n_p)
    t, x = z[0], z[1:]
    h = 2 * np.pi / (p[0] * int(steps_per_period))
    k1 = rhs(t, x, p)
    k2 = rhs(t + h / 2, x + h / 2 * k1, p)
    k3 = rhs(t + h / 2, x + h / 2 * k2, p)
    k4 = rhs(t + h, x + h * k3, p)
    step_expr = ca.vertcat(t + h, x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    core, symbols, parametric = ca.extract_parametric(step_expr, p, {"extract_trivial": False})
    c = ca.vertcat(*symbols) if symbols else ca.SX.sym("c", 0)
    coefficients = ca.Function(f"{c_name}_coefficients", [p], [ca.vertcat(*parametric) if parametric else ca.SX(0, 1)])
    # Bare parameters stay in the core; only computed parametric parts are hoisted.
    step = ca.Function(f"{c_name}_step", [z, c, p], [ca.cse(core)])
    return coefficients, step


def build_period_maps(model: CasadiModel, steps_per_period: int, block: int = DEFAULT_BLOCK) -> PeriodMaps:
    """CasADi period maps (evaluated by the virtual machine until compiled)."""
    check_steps(steps_per_period)
    N = int(steps_per_period)
    outputs = model.function("outputs")
    n, n_p = model.n_states, len(model.parameter_names)
    c_name = f"{model.c_name}_rk4_{N}"
    coefficients, step = rk4_step(model, N, c_name)
    accumulate = step.mapaccum(f"{c_name}_steps", N)

    x0, pm = ca.MX.sym("x0", n), ca.MX.sym("p", n_p)
    cm = coefficients(pm)
    Z = accumulate(ca.vertcat(0, x0), cm, pm)
    period = ca.Function(f"{c_name}_period", [x0, pm], [Z[1:, -1]], ["x0", "p"], ["xT"])
    periods = period.mapaccum(f"{c_name}_periods", int(block))
    periods = ca.Function(f"{c_name}_periods", [x0, pm], [periods(x0, pm)], ["x0", "p"], ["X"])
    xT = Z[1:, -1]
    monodromy = ca.Function(f"{c_name}_monodromy", [x0, pm], [xT, ca.jacobian(xT, x0)], ["x0", "p"], ["xT", "M"])
    Z_full = ca.horzcat(ca.vertcat(0, x0), Z)
    Y = outputs.map(N + 1)(Z_full[0, :], Z_full[1:, :], pm)
    trajectory = ca.Function(f"{c_name}_trajectory", [x0, pm], [Z_full, Y], ["x0", "p"], ["Z", "Y"])
    functions = {f.name(): f for f in (period, periods, trajectory, monodromy)}
    return PeriodMaps(model, N, int(block), c_name, functions)


def compile_period_maps(maps: PeriodMaps) -> PeriodMaps:
    """Generate C for the period maps, compile (cached) and load them."""
    if not compiler_or_warn():
        return maps
    names = [maps.name(r) for r in ("period", "periods", "trajectory", "monodromy")]
    files = generate_c(maps.c_name, [maps.functions[n] for n in names])
    library = compile_source(maps.c_name, files[f"{maps.c_name}.c"])
    return PeriodMaps(maps.model, maps.steps_per_period, maps.block, maps.c_name,
                      load_functions(names, library), backend="c")
