"""Sweep throughput: ns per RK4 step for the compiled sweep against Python and SciPy baselines.

Usage: python benchmarks/bench_sweep.py [--frequencies 300] [--periods 220] [--steps 200] [--quick]

One run measures, on the seed model (double-mesh-helical, case I):
  * the compiled sweep (generated C period maps, one direction, one process);
  * up + down sweeps in parallel on two processes (wall time per step of the pair);
  * a plain C loop doing RK4 with the generated right-hand side (no period maps);
  * a NumPy right-hand side (SymPy lambdify) in a Python RK4 loop, on a subset;
  * scipy.integrate.solve_ivp (RK45, rtol 1e-8) with the NumPy right-hand side, on a subset.
Each compiled variant is repeated; the table gives median and min-max, and ratios to the compiled sweep.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from modelgen import load_model
from modelgen.numeric.codegen import find_compiler, generate_source
from modelgen.solvers.integrate import IntegrationSettings
from modelgen.analyses.sweep import frequency_grid, sweep_frequencies
from numpy_rhs import lambdified_rhs

C_RK4 = r"""
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <time.h>
#include "@PREFIX@.h"
#include "model_info.h"
static casadi_real w[8192]; static casadi_int iw[512];
static void f(double t, const double *x, const double *p, double *dx) {
    const casadi_real *arg[3] = {&t, x, p}; casadi_real *res[1] = {dx};
    @PREFIX@_rhs(arg, res, iw, w, 0);
}
int main(int argc, char **argv) {
    int nf = atoi(argv[1]), periods = atoi(argv[2]), N = atoi(argv[3]);
    double p[MODEL_N_PARAMS], x[MODEL_N_STATES] = {0}, k1[MODEL_N_STATES], k2[MODEL_N_STATES],
           k3[MODEL_N_STATES], k4[MODEL_N_STATES], y[MODEL_N_STATES];
    for (int i = 0; i < MODEL_N_PARAMS; ++i) p[i] = model_parameter_defaults[i];
    x[0] = x[1] = 1.01;
    struct timespec a, b; clock_gettime(CLOCK_MONOTONIC, &a);
    for (int j = 0; j < nf; ++j) {
        p[0] = 0.3 + 3.6 * j / nf;
        double h = 2 * M_PI / (p[0] * N);
        for (int k = 0; k < periods; ++k) {
            double t = 0;
            for (int s = 0; s < N; ++s) {
                f(t, x, p, k1);
                for (int i = 0; i < MODEL_N_STATES; ++i) y[i] = x[i] + 0.5 * h * k1[i];
                f(t + 0.5 * h, y, p, k2);
                for (int i = 0; i < MODEL_N_STATES; ++i) y[i] = x[i] + 0.5 * h * k2[i];
                f(t + 0.5 * h, y, p, k3);
                for (int i = 0; i < MODEL_N_STATES; ++i) y[i] = x[i] + h * k3[i];
                f(t + h, y, p, k4);
                for (int i = 0; i < MODEL_N_STATES; ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
                t += h;
            }
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    double seconds = (b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec);
    printf("%.6e %.6g\n", seconds / ((double)nf * periods * N), x[0]);
    return 0;
}
"""


def python_rk4(f, x, p, periods, N):
    h = 2 * np.pi / (p[0] * N)
    for _ in range(periods):
        t = 0.0
        for _ in range(N):
            k1 = f(t, x, p)
            k2 = f(t + h / 2, x + h / 2 * k1, p)
            k3 = f(t + h / 2, x + h / 2 * k2, p)
            k4 = f(t + h, x + h * k3, p)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += h
    return x


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frequencies", type=int, default=300)
    parser.add_argument("--periods", type=int, default=220)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="60 frequencies, 1 repeat")
    args = parser.parse_args()
    if args.quick:
        args.frequencies, args.repeats = 60, 1

    model = load_model("double-mesh-helical")
    settle, record_periods = args.periods - 20, 20
    settings = IntegrationSettings(settle, record_periods, args.steps)
    grid = frequency_grid(300, 3300, n=args.frequencies)
    model.period_maps(args.steps)  # compile outside the timing
    steps_one = args.frequencies * args.periods * args.steps
    rows = []

    times = []
    for _ in range(args.repeats):
        start = time.perf_counter()
        sweep_frequencies(model, grid, "up", settings)
        times.append((time.perf_counter() - start) / steps_one)
    rows.append(("compiled sweep, one direction", times))
    times = []
    for _ in range(args.repeats):
        start = time.perf_counter()
        sweep_frequencies(model, grid, "both", settings)
        times.append((time.perf_counter() - start) / (2 * steps_one))
    rows.append(("compiled sweep, up + down on 2 cores", times))

    compiler = find_compiler()
    if compiler:
        with tempfile.TemporaryDirectory() as tmp:
            generate_source(model.casadi).write(tmp)
            Path(tmp, "rk4.c").write_text(C_RK4.replace("@PREFIX@", model.casadi.c_name))
            exe = Path(tmp, "rk4")
            subprocess.run([compiler, "-O3", "-march=native", "-o", str(exe), str(Path(tmp, "rk4.c")),
                            str(Path(tmp, f"{model.casadi.c_name}.c")), "-lm"], check=True)
            times = [float(subprocess.run([str(exe), str(args.frequencies), str(args.periods), str(args.steps)],
                                          capture_output=True, text=True, check=True).stdout.split()[0])
                     for _ in range(args.repeats)]
        rows.append(("plain C RK4 loop on generated rhs", times))

    f = lambdified_rhs(model)
    p1 = model.casadi.parameter_vector(1.0)
    x0 = np.zeros(model.casadi.n_states)
    x0[:2] = 1.01
    subset_periods = 3
    start = time.perf_counter()
    python_rk4(f, x0, p1, subset_periods, args.steps)
    rows.append((f"NumPy rhs, Python RK4 ({subset_periods} periods)",
                 [(time.perf_counter() - start) / (subset_periods * args.steps)]))

    from scipy.integrate import solve_ivp

    start = time.perf_counter()
    solve_ivp(lambda t, x: f(t, x, p1), (0, subset_periods * 2 * np.pi), x0, method="RK45", rtol=1e-8, atol=1e-10)
    rows.append((f"solve_ivp RK45 rtol 1e-8 ({subset_periods} periods)",
                 [(time.perf_counter() - start) / (subset_periods * args.steps)]))

    base = float(np.median(rows[0][1]))
    print(f"seed model {model.name}: {args.frequencies} frequencies x {args.periods} periods x {args.steps} "
          f"RK4 steps = {steps_one:.3g} steps per direction; time per RK4 step (solve_ivp: per 1/{args.steps} period)")
    print(f"{'variant':<42} {'median [ns]':>12} {'min-max [ns]':>22} {'ratio':>8}")
    for name, values in rows:
        med = float(np.median(values))
        spread = f"{min(values) * 1e9:.0f}-{max(values) * 1e9:.0f}"
        print(f"{name:<42} {med * 1e9:12.1f} {spread:>22} {med / base:8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
