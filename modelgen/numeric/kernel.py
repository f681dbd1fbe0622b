"""The integration kernel of a model: RK4 in the excitation phase, events, variational equations, batches.

One compiled library per model instance serves time integration, sweeps,
shooting and harmonic balance. Its model functions are CasADi-generated; the
loops around them (``templates/kernel.c``) are C that modelgen writes once for
every model, so nothing is unrolled over the steps of a period: the library
of the seed model is about 340 kB and compiles in about 3 s, whatever the
number of steps, harmonics or segments, which are run-time arguments.

Integration runs in the phase ``s = Omega t`` of the scaled model, with
``dx/ds = g(s, x, p) = f(s / Omega, x, p) / Omega``: one excitation period is
``s in [0, 2 pi)`` whatever Omega, so the Omega-derivative of a period map is
the parameter derivative of g alone. Everything in an RK4 step that depends on
the parameters only is hoisted into coefficients ``c(p)`` computed once per
call (``casadi.extract_parametric``).

Functions generated (prefix ``<c_name>_k``):

``coef(p) -> (c, cm, cs, csm)``, ``coef_dir(p, dp) -> (dcs, dcsm)``
    the hoisted coefficients of the steps and of the stages, those of the stages' derivative along dp;
``step(s, x, ds, c, p) -> x+``
    one RK4 step;
``stage_var(s, x, cs, p, dcs, dp) -> (g, g_x, g_dir)``
    the phase-form right-hand side at one RK4 stage, its Jacobian (the nonzeros of one pattern shared
    with the smooth-piece form ``stage_mode_var``) and its derivative along (dp, dcs): the loops carry the
    sensitivities through the four stages of a step (see ``templates/kernel.c``), which costs the
    Jacobian's nonzeros times the state count per stage instead of a symbolic step Jacobian, whose code
    grows with the square of the state count and takes minutes to optimise for a planetary set;
``switch(x, p)``, ``switch_jac(x, p)``, ``switch_dir(x, p, dp)``
    the switching functions of the clearance laws (see ``CasadiModel.switch_names``);
``rhs``, ``jac``, ``fwd``, ``out`` (t, x, p, ...)
    the scaled right-hand side, its dense Jacobian, a directional derivative and
    the outputs, in model time (harmonic balance, saltation, outputs); the library
    evaluates the first three as cores ``rhs_core``, ``jac_core``, ``fwd_core`` on
    coefficients ``batch_coef(p, dp)`` computed once per batch (3-5x faster per node).

The loops of ``templates/kernel.c`` also hold the harmonic-balance residual (crossings, Gauss pieces,
right-hand side at the nodes and projection in one call).

Without a C compiler, :class:`PythonKernel` runs the same algorithms on the
CasADi virtual machine (much slower).
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Mapping

import numpy as np

from ..process.errors import BuildError, SolveError
from .casadi_model import CasadiModel
from .codegen import TEMPLATE_DIR, cached_library, compile_source, compiler_or_warn, generate_c, load_or_rebuild
from .roots import illinois_update, secant

if TYPE_CHECKING:  # CasADi builds a kernel and runs the Python one; a compiled kernel runs without it
    import casadi as ca

BATCH_RHS, BATCH_JAC, BATCH_FWD, BATCH_OUTPUTS, BATCH_SWITCH, BATCH_SWITCH_JAC, BATCH_JAC_MODE, BATCH_RHS_MODE = range(8)
# the functions compiled into the library; "rhs", "jac" and "fwd" (p as an argument) serve the Python kernel, the
# library evaluates them as cores on coefficients computed once per call ("batch_coef")
ROLES = ("coef", "coef_dir", "step", "stage_var", "step_mode", "stage_mode_var", "switch", "switch_jac", "switch_dir",
         "batch_coef", "rhs_core", "jac_core", "fwd_core", "out", "rhs_mode", "jac_mode")


class KernelError(SolveError):
    """An integration that failed inside the kernel; says where (step, switching function)."""

    def __init__(self, message: str, code: int, switch: str | None, step: int):
        super().__init__(message)
        self.code, self.switch, self.step = code, switch, step


@dataclass(frozen=True)
class KernelFunctions:
    """The CasADi functions of a kernel (SX), by role."""

    model: CasadiModel
    prefix: str
    functions: Mapping[str, ca.Function] = field(repr=False)

    @property
    def n_coefficients(self) -> int:
        """Number of coefficients c(p) hoisted out of the steps (the first output of ``coef``)."""
        return self.functions["coef"].size1_out(0)

    @property
    def n_mode_coefficients(self) -> int:
        """Number of coefficients of the per-contact-mode functions (the second output of ``coef``)."""
        return self.functions["coef"].size1_out(1)

    @property
    def n_stage_coefficients(self) -> tuple[int, int]:
        """Hoisted coefficients of the stage functions: the state-dependent and the smooth-piece form."""
        return self.functions["coef"].size1_out(2), self.functions["coef"].size1_out(3)

    @property
    def stage_pattern(self) -> tuple[list[int], list[int]]:
        """Rows and columns of the stage Jacobian's nonzeros, in the order the stage functions give them."""
        return self.functions["stage_var"].sparsity_out(1).get_triplet()


# (fraction of the step at which a stage is evaluated, its weight in the step) of the classical RK4
RK4_STAGES = ((0.0, 1 / 6), (0.5, 1 / 3), (0.5, 1 / 3), (1.0, 1 / 6))


def _rk4(g, s, x, ds):
    k1 = g(s, x)
    k2 = g(s + ds / 2, x + ds / 2 * k1)
    k3 = g(s + ds / 2, x + ds / 2 * k2)
    k4 = g(s + ds, x + ds * k3)
    return x + ds / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _hoisted(expr, p):
    """Split an expression into a core on coefficient symbols c and the coefficients c(p)."""
    import casadi as ca

    core, symbols, parametric = ca.extract_parametric(expr, p, {"extract_trivial": False})
    c = ca.vertcat(*symbols) if symbols else ca.SX.sym("c", 0)
    return core, c, (ca.vertcat(*parametric) if parametric else ca.SX(0, 1))


def kernel_prefix(model: CasadiModel) -> str:
    """The C name prefix of a model's integration-kernel functions."""
    return f"{model.c_name}_k"


def build_kernel_functions(model: CasadiModel) -> KernelFunctions:
    """SX functions of the kernel for one model (scaled form, phase variable)."""
    import casadi as ca

    n, n_p, n_sw = model.n_states, len(model.parameter_names), model.n_switches
    prefix = kernel_prefix(model)
    rhs, outputs = model.function("rhs"), model.function("outputs")
    rhs_mode = model.functions[f"{model.c_name}_rhs_mode"]
    switch = model.functions[f"{model.c_name}_switch"]
    s, ds = ca.SX.sym("s"), ca.SX.sym("ds")
    x, p, dp, m = ca.SX.sym("x", n), ca.SX.sym("p", n_p), ca.SX.sym("dp", n_p), ca.SX.sym("m", n_sw)

    # dx/ds = g(s, x) = f(s / Omega, x, p) / Omega: a step on the state-dependent right-hand side, and one on a
    # smooth piece; the stages of both, each with its own hoisted coefficients, for the variational equations
    def g(s_, x_):
        return rhs(s_ / p[0], x_, p) / p[0]

    def g_mode(s_, x_):
        return rhs_mode(s_ / p[0], x_, p, m) / p[0]

    core, c, coef = _hoisted(_rk4(g, s, x, ds), p)
    core_m, cm, coef_m = _hoisted(_rk4(g_mode, s, x, ds), p)
    stage, cs, coef_s = _hoisted(g(s, x), p)
    stage_m, csm, coef_sm = _hoisted(g_mode(s, x), p)
    dcs, dcsm = ca.SX.sym("dcs", cs.numel()), ca.SX.sym("dcsm", csm.numel())
    pattern = ca.jacobian(stage, x).sparsity() + ca.jacobian(stage_m, x).sparsity()

    def variation(expr, coefficients, seed):
        J = ca.project(ca.jacobian(expr, x), pattern)
        direction = ca.jtimes(expr, p, dp) + (ca.jtimes(expr, coefficients, seed) if coefficients.numel() else 0)
        return [ca.cse(ca.densify(expr)), ca.cse(J), ca.cse(ca.densify(direction))]

    def along(expr):
        return ca.cse(ca.densify(ca.jtimes(expr, p, dp)))

    t, dt, dx = ca.SX.sym("t"), ca.SX.sym("dt"), ca.SX.sym("dx", n)
    f, f_m, sw = rhs(t, x, p), rhs_mode(t, x, p, m), switch(x, p)
    # the batches of harmonic balance: what depends on (p, dp) alone is computed once per call, not per node
    f_x = ca.densify(ca.jacobian(f, x))
    f_dir = ca.densify(ca.jtimes(f, ca.vertcat(t, x, p), ca.vertcat(dt, dx, dp)))
    core_b, cb, coef_b = _hoisted(ca.vertcat(ca.densify(f), ca.vec(f_x), f_dir), ca.vertcat(p, dp))
    f_core, f_x_core, f_dir_core = ca.vertsplit(core_b, [0, n, n + n * n, 2 * n + n * n])
    fns = {
        "coef": ca.Function(f"{prefix}_coef", [p], [ca.cse(v) for v in (coef, coef_m, coef_s, coef_sm)]),
        "coef_dir": ca.Function(f"{prefix}_coef_dir", [p, dp], [along(coef_s), along(coef_sm)]),
        "step": ca.Function(f"{prefix}_step", [s, x, ds, c, p], [ca.cse(core)]),
        "stage_var": ca.Function(f"{prefix}_stage_var", [s, x, cs, p, dcs, dp], variation(stage, cs, dcs)),
        "step_mode": ca.Function(f"{prefix}_step_mode", [s, x, ds, cm, p, m], [ca.cse(core_m)]),
        "stage_mode_var": ca.Function(f"{prefix}_stage_mode_var", [s, x, csm, p, dcsm, dp, m],
                                      variation(stage_m, csm, dcsm)),
        "switch": ca.Function(f"{prefix}_switch", [x, p], [ca.cse(ca.densify(sw))]),
        "switch_jac": ca.Function(f"{prefix}_switch_jac", [x, p], [ca.cse(ca.densify(ca.jacobian(sw, x)))]),
        "switch_dir": ca.Function(f"{prefix}_switch_dir", [x, p, dp], [ca.cse(ca.densify(ca.jtimes(sw, p, dp)))]),
        "rhs": ca.Function(f"{prefix}_rhs", [t, x, p], [ca.cse(ca.densify(f))]),
        "jac": ca.Function(f"{prefix}_jac", [t, x, p], [ca.cse(f_x)]),
        "fwd": ca.Function(f"{prefix}_fwd", [t, x, p, dt, dx, dp], [ca.cse(f_dir)]),
        "batch_coef": ca.Function(f"{prefix}_batch_coef", [p, dp], [ca.cse(ca.densify(coef_b))]),
        "rhs_core": ca.Function(f"{prefix}_rhs_core", [t, x, p, cb], [ca.cse(ca.densify(f_core))]),
        "jac_core": ca.Function(f"{prefix}_jac_core", [t, x, p, cb],
                                [ca.cse(ca.densify(ca.reshape(f_x_core, n, n)))]),
        "fwd_core": ca.Function(f"{prefix}_fwd_core", [t, x, dt, dx, p, dp, cb], [ca.cse(ca.densify(f_dir_core))]),
        "out": ca.Function(f"{prefix}_out", [t, x, p], [ca.cse(ca.densify(outputs(t, x, p)))]),
        "rhs_mode": ca.Function(f"{prefix}_rhs_mode", [t, x, p, m], [ca.cse(ca.densify(f_m))]),
        "jac_mode": ca.Function(f"{prefix}_jac_mode", [t, x, p, m], [ca.cse(ca.densify(ca.jacobian(f_m, x)))]),
    }
    return KernelFunctions(model, prefix, fns)


def kernel_source(functions: KernelFunctions) -> bytes:
    """The C translation unit of a kernel: the CasADi-generated functions, then the kernel loops."""
    model, fns = functions.model, functions.functions
    ordered = [fns[role] for role in ROLES]
    generated = generate_c(functions.prefix, ordered)[f"{functions.prefix}.c"].decode()
    sizes = {
        "SZ_ARG": max(f.sz_arg() for f in ordered), "SZ_RES": max(f.sz_res() for f in ordered),
        "SZ_IW": max(max(f.sz_iw() for f in ordered), 1), "SZ_W": max(max(f.sz_w() for f in ordered), 1),
    }
    rows, cols = functions.stage_pattern
    n_cs, n_csm = functions.n_stage_coefficients
    text = (TEMPLATE_DIR / "kernel.c").read_text()
    replacements = {
        "@MODEL@": model.name, "@P@": functions.prefix, "@NX@": str(model.n_states),
        "@NP@": str(len(model.parameter_names)), "@NC@": str(functions.n_coefficients),
        "@NCM@": str(functions.n_mode_coefficients), "@NCS@": str(n_cs), "@NCSM@": str(n_csm),
        "@NCB@": str(fns["batch_coef"].size1_out(0)),
        "@NSW@": str(model.n_switches), "@NOUT@": str(len(model.outputs)),
        "@DISCONT@": "1" if model.discontinuous else "0", "@JNZ@": str(len(rows)),
        "@JROW@": _c_array(rows), "@JCOL@": _c_array(cols),
        **{f"@{key}@": str(value) for key, value in sizes.items()},
    }
    for key, value in replacements.items():
        text = text.replace(key, value)
    return (generated + text).encode()


def _c_array(values) -> str:
    """Integers as the body of a C array initialiser, twenty to a line (0 for an empty array)."""
    values = [str(int(v)) for v in values] or ["0"]
    return ",\n    ".join(", ".join(values[i:i + 20]) for i in range(0, len(values), 20))


class _Library:
    """ctypes bindings of a compiled kernel library."""

    def __init__(self, path: Path, prefix: str):
        try:
            self.lib = ctypes.CDLL(str(path))
        except OSError as exc:
            raise BuildError(f"loading {path.name} failed: {exc}") from None
        # arrays are passed as raw addresses (ndarray.ctypes.data): much cheaper than data_as
        dp, i64, i32, ip = ctypes.c_void_p, ctypes.c_long, ctypes.c_int, ctypes.c_void_p
        d = ctypes.c_double
        self.advance = self._bind(f"{prefix}_mg_advance", [dp, dp, d, d, i64, i32, i64, dp, ip])
        self.record = self._bind(f"{prefix}_mg_record", [dp, dp, d, d, i64, i32, dp, dp, ip])
        self.stats = self._bind(f"{prefix}_mg_stats", [dp, dp, d, i64, i64, i32, i64, dp, dp, ip])
        self.segment = self._bind(f"{prefix}_mg_segment", [dp, dp, dp, d, d, i64, i32, dp, dp, ip])
        self.batch = self._bind(f"{prefix}_mg_batch", [i32, i64, dp, dp, dp, dp, dp, dp, dp, dp])
        self.hb_residual = self._bind(f"{prefix}_mg_hb_residual", [i32, d, dp, dp, dp, dp, i32, dp, i32, i32, i32,
                                                                   dp, dp, i64, i32, dp])

    def _bind(self, name: str, argtypes):
        try:
            function = getattr(self.lib, name)
        except AttributeError:
            raise BuildError(f"the kernel library has no function {name}") from None
        function.argtypes, function.restype = argtypes, ctypes.c_int
        return function


def _ptr(array: np.ndarray | None):
    return None if array is None else array.ctypes.data


def _vector(values, size: int, what: str) -> np.ndarray:
    array = np.ascontiguousarray(values, dtype=float).ravel()
    if array.shape != (size,):
        raise SolveError(f"{what} needs {size} values, got {array.size}")
    return array


class OnKernel:
    """For solvers that evaluate a model through ``self.kernel``: the model and the backend it runs on."""

    kernel: "Kernel | PythonKernel"

    @property
    def model(self) -> CasadiModel:
        """The CasADi model the kernel was built from."""
        return self.kernel.model

    @property
    def backend(self) -> str:
        """The kernel's backend: ``c`` (compiled) or ``vm`` (its Python twin on the CasADi virtual machine)."""
        return self.kernel.backend


class Kernel:
    """The compiled kernel of one model (``backend == "c"``) or its Python twin (``"vm"``).

    All states are scaled states of the model; phases ``s`` are in radians of
    the excitation (one period is 2 pi); ``p`` is the model's parameter vector
    with ``p[0] = Omega / omega_h``.
    """

    backend = "c"

    def __init__(self, model: CasadiModel, library: Path | None):
        self.model = model
        self.prefix = kernel_prefix(model)
        self.n = self.model.n_states
        self.n_outputs = len(self.model.outputs)
        self.library = library
        self._lib = _Library(library, self.prefix) if library is not None else None

    # ------------------------------------------------------------------ errors

    def _check(self, info: np.ndarray, p: np.ndarray, what: str) -> None:
        code = int(info[0])
        if code == 0:
            return
        switch = self.model.switch_names[int(info[1])] if code == 1 and self.model.n_switches else None
        step = int(info[2])
        where = f"{what} at Omega/omega_h = {p[0]:.8g}, step {step}"
        if code == 1:
            message = f"event location failed: cannot bracket the crossing {switch} ({where})"
        elif code == 2:
            message = f"too many contact changes within one step ({where}); use more steps per period"
        else:
            message = f"non-finite state (NaN or overflow) ({where})"
        raise KernelError(message, code, switch, step)

    # ------------------------------------------------------------------ integration

    def advance(self, x0, p, s0: float, ds: float, n_steps: int, events: bool = False,
                sample_every: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """State after ``n_steps`` steps of size ``ds`` from phase ``s0``, and every ``sample_every``-th state."""
        x = _vector(x0, self.n, "the state").copy()
        p = _vector(p, len(self.model.parameter_names), "the parameter vector")
        count = n_steps // sample_every if sample_every > 0 else 0
        samples = np.zeros((max(count, 1), self.n))
        info = np.zeros(3, dtype=np.intc)
        self._lib.advance(_ptr(p), _ptr(x), float(s0), float(ds), int(n_steps), int(events), int(sample_every),
                          _ptr(samples), info.ctypes.data)
        self._check(info, p, "integration")
        return x, samples[:count]

    def record(self, x0, p, s0: float, ds: float, n_steps: int, events: bool = False,
               outputs: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """States (and outputs) at the ``n_steps + 1`` grid points."""
        x = _vector(x0, self.n, "the state").copy()
        p = _vector(p, len(self.model.parameter_names), "the parameter vector")
        states = np.zeros((n_steps + 1, self.n))
        out = np.zeros((n_steps + 1, self.n_outputs)) if outputs else None
        info = np.zeros(3, dtype=np.intc)
        self._lib.record(_ptr(p), _ptr(x), float(s0), float(ds), int(n_steps), int(events), _ptr(states), _ptr(out),
                         info.ctypes.data)
        self._check(info, p, "integration")
        return states, out

    def stats(self, x0, p, ds: float, settle_steps: int, record_steps: int, events: bool = False,
              sample_every: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Settle, then (max, min, sum, sum of squares) of every output over the recorded grid points.

        Returns the final state, the (4, n_outputs) statistics and the states every ``sample_every`` steps.
        """
        x = _vector(x0, self.n, "the state").copy()
        p = _vector(p, len(self.model.parameter_names), "the parameter vector")
        stats = np.zeros((4, self.n_outputs))
        count = record_steps // sample_every if sample_every > 0 else 0
        samples = np.zeros((max(count, 1), self.n))
        info = np.zeros(3, dtype=np.intc)
        self._lib.stats(_ptr(p), _ptr(x), float(ds), int(settle_steps), int(record_steps), int(events),
                        int(sample_every), _ptr(stats), _ptr(samples), info.ctypes.data)
        self._check(info, p, "integration")
        return x, stats, samples[:count]

    def segment(self, x0, p, dp, s0: float, ds: float, n_steps: int,
                events: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """End state, its Jacobian Phi = dx_end/dx0 and its derivative along the parameter direction dp."""
        x = _vector(x0, self.n, "the state").copy()
        p = _vector(p, len(self.model.parameter_names), "the parameter vector")
        dp = _vector(dp, len(p), "the parameter direction")
        Phi = np.zeros((self.n, self.n), order="F")
        sig = np.zeros(self.n)
        info = np.zeros(3, dtype=np.intc)
        self._lib.segment(_ptr(p), _ptr(dp), _ptr(x), float(s0), float(ds), int(n_steps), int(events),
                          _ptr(Phi), _ptr(sig), info.ctypes.data)
        self._check(info, p, "integration")
        return x, Phi, sig

    # ------------------------------------------------------------------ harmonic balance

    def hb_residual(self, H: int, w: float, X, p, constants: tuple[int, ...], n_uniform: int, bandwidth: int,
                    capacity: int, residual: bool = True):
        """The harmonic-balance residual with the integrals split at the crossings of affine switching
        functions (the algorithm of :meth:`modelgen.solvers.hb.HarmonicBalance.residual`), in one call.

        ``constants``: addresses of s0 and G of the switching functions, the number of grid points and the
        address of their basis (arrays the caller keeps alive), and the Gauss-Legendre rules
        (:class:`modelgen.solvers.hb.GaussRules`, extended here when a piece first needs one). Returns (R or
        None, nodes, weights, crossings, switching function of each crossing).
        """
        m = 2 * H + 1
        nm = self.n // 2 * m
        X = _vector(X, nm, "the harmonic-balance unknowns")
        p = _vector(p, len(self.model.parameter_names), "the parameter vector")
        out = np.empty(nm + 2 + 4 * capacity + nm + 3 * m)
        s0, G, n_grid, grid, rules = constants
        while True:
            code = self._lib.hb_residual(H, w, X.ctypes.data, p.ctypes.data, s0, G, n_grid, grid, n_uniform,
                                         bandwidth, rules.count, rules.x_addresses, rules.w_addresses, capacity,
                                         residual, out.ctypes.data)
            if code != 5:
                break
            rules.rule(int(out[nm]))  # a Gauss rule no piece needed before
        if code:
            what = {1: "the contact changes of the orbit could not be located",
                    2: "more contact changes or nodes than the buffers hold",
                    4: "a piece between contact changes needs a Gauss rule beyond the table"}[code]
            raise SolveError(f"harmonic balance: {what} at Omega/omega_h = {p[0]:.8g}")
        n_nodes, n_cross = int(out[nm]), int(out[nm + 1])
        nodes = out[nm + 2:]
        crossings = nodes[2 * capacity:]
        return (out[:nm] if residual else None, nodes[:n_nodes], nodes[capacity:capacity + n_nodes],
                crossings[:n_cross], crossings[capacity:capacity + n_cross].astype(int))

    # ------------------------------------------------------------------ batches

    def _batch_shape(self, which: int) -> tuple[int, ...]:
        if not hasattr(self, "_shapes"):
            n, n_sw = self.n, self.model.n_switches
            self._shapes = {BATCH_RHS: (n,), BATCH_JAC: (n, n), BATCH_FWD: (n,), BATCH_OUTPUTS: (self.n_outputs,),
                            BATCH_SWITCH: (n_sw,), BATCH_SWITCH_JAC: (n_sw, n), BATCH_JAC_MODE: (n, n),
                            BATCH_RHS_MODE: (n,)}
        return self._shapes[which]

    def batch(self, which: int, t, X, p, dt=None, dX=None, dp=None, indicators=None) -> np.ndarray:
        """Model functions at M points (t_j, X_j) in model time; see the module docstring.

        ``indicators`` (M x n_switches, values 0 or 1): the smooth piece for BATCH_JAC_MODE and BATCH_RHS_MODE.
        """
        t = np.ascontiguousarray(t, dtype=float).reshape(-1)
        M = len(t)
        X = np.ascontiguousarray(X, dtype=float).reshape(M, self.n)
        p = np.ascontiguousarray(p, dtype=float)
        if p.shape != (len(self.model.parameter_names),):
            raise SolveError(f"the parameter vector needs {len(self.model.parameter_names)} values, got {p.size}")
        shape = self._batch_shape(which)
        n_sw = self.model.n_switches
        if which in (BATCH_JAC_MODE, BATCH_RHS_MODE) and n_sw == 0:
            return self.batch(BATCH_JAC if which == BATCH_JAC_MODE else BATCH_RHS, t, X, p)
        if which in (BATCH_SWITCH, BATCH_SWITCH_JAC) and n_sw == 0:
            return np.zeros((M, *shape))
        out = np.empty((M, shape[0] * shape[1] if len(shape) == 2 else shape[0]))
        if which == BATCH_FWD:
            dt = np.ascontiguousarray(dt, dtype=float).ravel()
            dX = np.ascontiguousarray(dX, dtype=float).reshape(M, self.n)
            dp = _vector(dp, len(p), "the parameter direction")
        if which in (BATCH_JAC_MODE, BATCH_RHS_MODE):
            indicators = np.ascontiguousarray(indicators, dtype=float).reshape(M, n_sw)
        self._lib.batch(which, M, _ptr(t), _ptr(X), _ptr(p), _ptr(dt), _ptr(dX), _ptr(dp), _ptr(indicators),
                        _ptr(out))
        if len(shape) == 2:  # column-major per point
            return out.reshape(M, shape[1], shape[0]).transpose(0, 2, 1)
        return out


class PythonKernel(Kernel):
    """The kernel's algorithms on the CasADi virtual machine: no compiler needed, much slower."""

    backend = "vm"

    def __init__(self, functions: KernelFunctions):
        super().__init__(functions.model, None)
        self.functions = functions
        fns = functions.functions
        self.fns = fns
        self._steps_cache: dict[int, ca.Function] = {}

    def _coefficients(self, p, dp=None) -> dict[str, np.ndarray | None]:
        c, cm, cs, csm = (np.array(v, dtype=float).ravel() for v in self.fns["coef"](p))
        dcs, dcsm = (None, None) if dp is None else \
            (np.array(v, dtype=float).ravel() for v in self.fns["coef_dir"](p, dp))
        return {"c": c, "cm": cm, "cs": cs, "csm": csm, "dcs": dcs, "dcsm": dcsm}

    def _switch(self, x, p) -> np.ndarray:
        return np.array(self.fns["switch"](x, p), dtype=float).ravel()

    def _grid_step(self, state, s, x, ds, var=None):
        """One grid step, events located as in the C kernel (state holds p, coefficients, modes)."""
        p, dp, mode = state["p"], state["dp"], state["mode"]

        def plain(s_, x_, h):
            if not state["events"]:
                return np.array(self.fns["step"](s_, x_, h, state["c"], p), dtype=float).ravel()
            return np.array(self.fns["step_mode"](s_, x_, h, state["cm"], p, (mode > 0).astype(float)),
                            dtype=float).ravel()

        def stage(s_, x_):
            if not state["events"]:
                out = self.fns["stage_var"](s_, x_, state["cs"], p, state["dcs"], dp)
            else:
                out = self.fns["stage_mode_var"](s_, x_, state["csm"], p, state["dcsm"], dp, (mode > 0).astype(float))
            return np.array(out[0]).ravel(), out[1].full(), np.array(out[2]).ravel()

        def with_var(s_, x_, h):
            """The sensitivities (Phi, sig) carried through the stages of one RK4 step, as the C kernel does."""
            Phi, sig = var[0].copy(), var[1].copy()
            g = P = q = None
            for a, w in RK4_STAGES:
                xs, Ps, qs = (x_, var[0], var[1]) if g is None else \
                    (x_ + a * h * g, var[0] + a * h * P, var[1] + a * h * q)
                g, J, G = stage(s_ + a * h, xs)
                P, q = J @ Ps, J @ qs + G
                Phi, sig = Phi + w * h * P, sig + w * h * q
            var[:] = [Phi, sig]

        if not state["events"]:
            xe = plain(s, x, ds)
            if var is not None:
                with_var(s, x, ds)
            return xe
        rem, sc = ds, s
        for _ in range(4 * len(mode) + 9):
            xe = plain(sc, x, rem)
            sw1 = self._switch(xe, p)
            crossing = [i for i in range(len(mode)) if sw1[i] != 0 and np.sign(sw1[i]) != mode[i]]
            if not crossing:
                if var is not None:
                    with_var(sc, x, rem)
                return xe
            sw0 = self._switch(x, p)
            best = None
            for i in crossing:
                fa = sw0[i] if sw0[i] * mode[i] > 0 else mode[i] * 1e-300
                th, _ = _illinois(lambda th: self._switch(plain(sc, x, th * rem), p)[i], fa, sw1[i])
                if th is None:
                    raise KernelError(f"event location failed: cannot bracket the crossing "
                                      f"{self.model.switch_names[i]} (integration at Omega/omega_h = {p[0]:.8g})",
                                      1, self.model.switch_names[i], 0)
                if best is None or th < best[0]:
                    best = (th, i)
            th, which = best
            h = th * rem
            xb = plain(sc, x, h)
            if var is not None:
                with_var(sc, x, h)
            x = xb
            old = (mode > 0).astype(float)
            mode[which] = -mode[which]
            sw = self._switch(x, p)
            for i in range(len(mode)):
                if i != which and sw[i] != 0 and np.sign(sw[i]) != mode[i]:
                    mode[i] = -mode[i]
            if var is not None and self.model.discontinuous:
                self._saltation(which, sc + h, old, (mode > 0).astype(float), xb, p, dp, var)
            sc, rem = sc + h, rem - h
            if rem <= 1e-15 * ds:
                return x
        raise KernelError(f"too many contact changes within one step (Omega/omega_h = {p[0]:.8g})", 2, None, 0)

    def _saltation(self, i, s, old, new, xb, p, dp, var):
        t = s / p[0]
        fm = np.array(self.fns["rhs_mode"](t, xb, p, old)).ravel()
        fp = np.array(self.fns["rhs_mode"](t, xb, p, new)).ravel()
        grad = np.array(self.fns["switch_jac"](xb, p))[i]
        dsdl = float(np.array(self.fns["switch_dir"](xb, p, dp)).ravel()[i]) if dp is not None else 0.0
        denom = grad @ fm
        if abs(denom) < 1e-300:
            return
        jump = (fp - fm) / denom
        var[0] = var[0] + np.outer(jump, grad @ var[0])
        var[1] = var[1] + jump * (grad @ var[1] + dsdl)

    def _state(self, p, dp, events, x):
        events = bool(events) and self.model.n_switches > 0
        mode = np.where(self._switch(x, p) >= 0, 1.0, -1.0) if events else np.zeros(0)
        return {"p": p, **self._coefficients(p, dp), "dp": dp, "mode": mode, "events": events}

    def _fixed_steps(self, n_steps: int) -> ca.Function:
        """n_steps fixed RK4 steps as one virtual-machine call: z = [s; x] accumulated."""
        import casadi as ca

        if n_steps not in self._steps_cache:
            z, ds = ca.MX.sym("z", self.n + 1), ca.MX.sym("ds")
            c, p = ca.MX.sym("c", self.functions.n_coefficients), ca.MX.sym("p", len(self.model.parameter_names))
            one = ca.Function("one", [z, ds, c, p], [ca.vertcat(z[0] + ds, self.fns["step"](z[0], z[1:], ds, c, p))])
            self._steps_cache[n_steps] = one.mapaccum("steps", n_steps, [0], [0])
        return self._steps_cache[n_steps]

    def _run(self, x, p, s0, ds, n_steps, events, visit=None, var=None, dp=None):
        state = self._state(p, dp, events, x)
        if not state["events"] and var is None and n_steps > 0:
            Z = np.array(self._fixed_steps(n_steps)(np.concatenate([[s0], x]), ds, state["c"], p), dtype=float)
            states = Z[1:].T
            bad = np.flatnonzero(~np.all(np.isfinite(states), axis=1))
            if len(bad):
                j = int(bad[0])
                raise KernelError(f"non-finite state (NaN or overflow) (integration at Omega/omega_h = "
                                  f"{p[0]:.8g}, step {j})", 3, None, j)
            if visit is not None:
                for j, xj in enumerate(states):
                    visit(j + 1, xj)
            return states[-1]
        for j in range(n_steps):
            x = self._grid_step(state, s0 + j * ds, x, ds, var)
            if not np.all(np.isfinite(x)):
                raise KernelError(f"non-finite state (NaN or overflow) (integration at Omega/omega_h = "
                                  f"{p[0]:.8g}, step {j})", 3, None, j)
            if visit is not None:
                visit(j + 1, x)
        return x

    def advance(self, x0, p, s0, ds, n_steps, events=False, sample_every=0):
        x = _vector(x0, self.n, "the state")
        p = _vector(p, len(self.model.parameter_names), "the parameter vector")
        samples = []

        def visit(j, xj):
            if sample_every > 0 and j % sample_every == 0:
                samples.append(xj)

        x = self._run(x, p, s0, ds, n_steps, events, visit)
        return x, np.array(samples).reshape(-1, self.n)

    def record(self, x0, p, s0, ds, n_steps, events=False, outputs=True):
        x = _vector(x0, self.n, "the state")
        p = _vector(p, len(self.model.parameter_names), "the parameter vector")
        states = [x]
        self._run(x, p, s0, ds, n_steps, events, lambda j, xj: states.append(xj))
        states = np.array(states)
        if not outputs:
            return states, None
        phases = s0 + ds * np.arange(n_steps + 1)
        out = self.batch(BATCH_OUTPUTS, phases / p[0], states, p)
        return states, out

    def stats(self, x0, p, ds, settle_steps, record_steps, events=False, sample_every=0):
        x = _vector(x0, self.n, "the state")
        p = _vector(p, len(self.model.parameter_names), "the parameter vector")
        x = self._run(x, p, 0.0, ds, settle_steps, events)
        states, out = self.record(x, p, settle_steps * ds, ds, record_steps, events)
        stats = np.array([out.max(axis=0), out.min(axis=0), out.sum(axis=0), (out**2).sum(axis=0)])
        samples = states[sample_every::sample_every] if sample_every > 0 else np.zeros((0, self.n))
        return states[-1], stats, samples

    def segment(self, x0, p, dp, s0, ds, n_steps, events=True):
        x = _vector(x0, self.n, "the state")
        p = _vector(p, len(self.model.parameter_names), "the parameter vector")
        dp = _vector(dp, len(p), "the parameter direction")
        var = [np.eye(self.n), np.zeros(self.n)]
        x = self._run(x, p, s0, ds, n_steps, events, var=var, dp=dp)
        return x, var[0], var[1]

    def batch(self, which, t, X, p, dt=None, dX=None, dp=None, indicators=None):
        t = np.asarray(t, dtype=float).ravel()
        X = np.asarray(X, dtype=float).reshape(len(t), self.n)
        M = len(t)
        n_sw = self.model.n_switches
        if which in (BATCH_JAC_MODE, BATCH_RHS_MODE) and n_sw == 0:
            return self.batch(BATCH_JAC if which == BATCH_JAC_MODE else BATCH_RHS, t, X, p)
        if which in (BATCH_SWITCH, BATCH_SWITCH_JAC) and n_sw == 0:
            return np.zeros((M, *self._batch_shape(which)))
        name = {BATCH_RHS: "rhs", BATCH_JAC: "jac", BATCH_FWD: "fwd", BATCH_OUTPUTS: "out",
                BATCH_SWITCH: "switch", BATCH_SWITCH_JAC: "switch_jac", BATCH_JAC_MODE: "jac_mode",
                BATCH_RHS_MODE: "rhs_mode"}[which]
        function = self.fns[name].map(M)
        if which in (BATCH_JAC_MODE, BATCH_RHS_MODE):
            result = function(t[None, :], X.T, p, np.asarray(indicators, dtype=float).reshape(M, n_sw).T)
        elif which == BATCH_FWD:
            result = function(t[None, :], X.T, p, np.asarray(dt, dtype=float).ravel()[None, :],
                              np.asarray(dX, dtype=float).reshape(M, self.n).T, dp)
        elif which in (BATCH_SWITCH, BATCH_SWITCH_JAC):
            result = function(X.T, p)
        else:
            result = function(t[None, :], X.T, p)
        result = np.array(result, dtype=float)
        if which in (BATCH_JAC, BATCH_SWITCH_JAC, BATCH_JAC_MODE):  # horzcat of the per-point matrices
            rows = result.shape[0]
            return result.reshape(rows, M, -1).transpose(1, 0, 2)
        return result.T


def _illinois(F, fa: float, fb: float, a: float = 0.0, b: float = 1.0):
    """Bracketing root of F on (a, b] with F(a) = fa, F(b) = fb of opposite signs: (new-side end, old-side end)."""
    side = 0
    for _ in range(200):
        th = secant(a, fa, b, fb)
        ft = F(th)
        if not np.isfinite(ft):
            return None, None
        a, fa, b, fb, side = illinois_update(a, fa, b, fb, th, ft, side)
        if b - a <= 1e-13 or fb == 0:
            return b, a
    return None, None


def load_kernel(model: CasadiModel, warn=None, identity: str | None = None) -> Kernel:
    """Generate, compile (cached) and load the kernel of a model; the Python kernel if there is no compiler.

    With ``identity`` (a key that determines the model's equations, see :mod:`modelgen.numeric.model_cache`)
    a library compiled before is found without generating its source again. A library that fails to load is
    rebuilt once.
    """
    if not compiler_or_warn(warn):
        return PythonKernel(build_kernel_functions(model))
    prefix = kernel_prefix(model)

    def build() -> Path:
        return compile_source(prefix, kernel_source(build_kernel_functions(model)), alias=identity, warn=warn)

    library = cached_library(prefix, identity) if identity else None
    return load_or_rebuild(library or build(), lambda path: Kernel(model, path), build, warn)
