"""The scaled right-hand side of a model as a SymPy-lambdify/NumPy function: the Python baseline of the benchmarks."""

from __future__ import annotations

import numpy as np
import sympy as sp

from modelgen.symbolic.functions import NUMPY_MODULE


def lambdified_rhs(model):
    """f(tau, x, p) -> x' for the scaled form, p = [Omega/omega_h, parameters...], from the reduced equations."""
    cm, reduced, spec = model.casadi, model.reduced, model.spec
    n = reduced.dimension()
    defaults = np.array(cm.parameter_defaults)
    values = {s: v for s, v in zip(spec.parameters, defaults[1:])}
    omega_h = float(spec.scaling.time_scale.subs(values))
    length = float(spec.scaling.length_scale.subs(values))
    tau, xs = sp.Symbol("tau"), sp.symbols(f"x0:{2 * n}")
    psyms = sp.symbols(f"p0:{len(cm.parameter_names)}")
    subs = {spec.time: tau / omega_h, spec.omega: psyms[0] * omega_h}
    subs.update({s: xs[i] * length for i, s in enumerate(reduced.states)})
    subs.update({s: xs[n + i] * length * omega_h for i, s in enumerate(reduced.rates)})
    subs.update({s: ps for s, ps in zip(spec.parameters, psyms[1:])})
    accel = [a.xreplace(dict(spec.definitions)).xreplace(subs) / (length * omega_h**2) for a in reduced.accelerations]
    f = sp.lambdify((tau, xs, psyms), [xs[n + i] for i in range(n)] + accel, modules=[NUMPY_MODULE, "numpy"])
    return lambda t, x, p: np.array(f(t, x, p), dtype=float)
