"""Time per right-hand-side evaluation: generated C, CasADi virtual machine, SymPy lambdify.

Usage: python benchmarks/bench_rhs.py [--model NAME] [--repeats R]

All variants run in one process on the same random states; the table gives the
median time per evaluation over R repeats, the spread (min-max) and the ratio to
the generated C called from a C loop. The machine is shared and noisy: compare
ratios within one run, not absolute times across runs.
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
from numpy_rhs import lambdified_rhs

C_LOOP = r"""
#include <stdio.h>
#include <time.h>
#include "@PREFIX@.h"
#include "model_info.h"
int main(int argc, char **argv) {
    long n = atol(argv[1]);
    static casadi_real w[4096]; static casadi_int iw[256];
    double x[MODEL_N_STATES], p[MODEL_N_PARAMS], xdot[MODEL_N_STATES], t = 0.1, acc = 0;
    for (int i = 0; i < MODEL_N_PARAMS; ++i) p[i] = model_parameter_defaults[i];
    p[0] = 1.0;
    for (int i = 0; i < MODEL_N_STATES; ++i) x[i] = 0.5 + 0.1 * i;
    const casadi_real *arg[3] = {&t, x, p}; casadi_real *res[1] = {xdot};
    struct timespec a, b; clock_gettime(CLOCK_MONOTONIC, &a);
    for (long k = 0; k < n; ++k) { x[0] += 1e-12; @PREFIX@_rhs(arg, res, iw, w, 0); acc += xdot[0]; }
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("%.6e %.17g\n", ((b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec)) / n, acc);
    return 0;
}
"""


def per_call(fn, states, repeats: int) -> list[float]:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for x in states:
            fn(x)
        times.append((time.perf_counter() - start) / len(states))
    return times


def c_loop_times(model, repeats: int, n: int) -> list[float] | None:
    compiler = find_compiler()
    if compiler is None:
        return None
    generated = generate_source(model.casadi)
    with tempfile.TemporaryDirectory() as tmp:
        generated.write(tmp)
        Path(tmp, "bench.c").write_text(C_LOOP.replace("@PREFIX@", model.casadi.c_name))
        exe = Path(tmp, "bench")
        subprocess.run([compiler, "-O3", "-march=native", "-include", "stdlib.h", "-o", str(exe),
                        str(Path(tmp, "bench.c")), str(Path(tmp, f"{model.casadi.c_name}.c")), "-lm"], check=True)
        return [float(subprocess.run([str(exe), str(n)], capture_output=True, text=True, check=True).stdout.split()[0])
                for _ in range(repeats)]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="double-mesh-helical")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--calls", type=int, default=2000, help="Python-level calls per repeat")
    args = parser.parse_args()

    model = load_model(args.model)
    cm = model.casadi
    rng = np.random.default_rng(0)
    states = [rng.normal(size=cm.n_states) for _ in range(args.calls)]
    p = cm.parameter_vector(1.0)
    compiled, vm = model.compiled(), model.vm()
    f_c, f_vm = compiled.function("rhs"), vm.function("rhs")

    f_np = lambdified_rhs(model)
    check = np.array(f_np(0.1, states[0], p), dtype=float)
    reference = np.array(f_c(0.1, states[0], p), dtype=float).ravel()
    assert np.allclose(check, reference, rtol=1e-9, atol=1e-12), "lambdify and C disagree"

    rows = [
        ("generated C, C loop", c_loop_times(model, args.repeats, 2_000_000)),
        ("generated C via casadi.external", per_call(lambda x: f_c(0.1, x, p), states, args.repeats)),
        ("CasADi virtual machine (SX)", per_call(lambda x: f_vm(0.1, x, p), states, args.repeats)),
        ("SymPy lambdify / NumPy", per_call(lambda x: f_np(0.1, x, p), states, args.repeats)),
    ]
    base = float(np.median(rows[0][1])) if rows[0][1] else float(np.median(rows[1][1]))
    print(f"model {model.name}: {cm.n_states} states, {f_vm.n_instructions()} SX instructions in rhs")
    print(f"{'variant':<34} {'median [ns]':>12} {'min-max [ns]':>22} {'ratio':>8}")
    for name, times in rows:
        if not times:
            print(f"{name:<34} {'(no compiler)':>12}")
            continue
        med = float(np.median(times))
        spread = f"{min(times) * 1e9:.1f}-{max(times) * 1e9:.1f}"
        print(f"{name:<34} {med * 1e9:12.1f} {spread:>22} {med / base:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
