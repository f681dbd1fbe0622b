"""Compile time and speed of the kernel at -O3 and at -O1 (what a unit beyond ``LARGE_UNIT`` gets).

Usage: python benchmarks/bench_compile.py [--models planetary:5,planetary:3,double-mesh-helical] [--repeat 5]

For each model: the size of the generated C, the wall time to compile it at -O3 and at -O1, and the time
of one period of the variational equations (``Kernel.segment`` over 200 RK4 steps with the contact
changes located, the shooting Jacobian and the HB monodromy) with each library, median of --repeat runs,
in the same run. A private cache.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", default="planetary:5,planetary:3,double-mesh-helical")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    os.environ["MODELGEN_CACHE_DIR"] = tempfile.mkdtemp(prefix="bench-compile-")

    from modelgen import load_model
    from modelgen.numeric import codegen
    from modelgen.numeric.codegen import COMPILE_FLAGS, compile_source
    from modelgen.numeric.kernel import Kernel, build_kernel_functions, kernel_prefix, kernel_source

    print(f"{'model':24s} {'C [MB]':>7s} {'compile -O3':>12s} {'-O1':>7s} {'ratio':>6s} "
          f"{'period -O3':>11s} {'-O1':>8s} {'ratio':>6s}")
    for entry in args.models.split(","):
        name, _, planets = entry.partition(":")
        model = load_model(name, {"n_planets": int(planets)} if planets else {})
        casadi = model.casadi
        source = kernel_source(build_kernel_functions(casadi))
        prefix = kernel_prefix(casadi)
        compile_times, libraries = {}, {}
        for label, flags in (("O3", COMPILE_FLAGS), ("O1", tuple("-O1" if f == "-O3" else f for f in COMPILE_FLAGS))):
            codegen.LARGE_UNIT = 10**12  # the flags as given
            start = time.perf_counter()
            libraries[label] = compile_source(prefix, source, flags)
            compile_times[label] = time.perf_counter() - start
        p = casadi.parameter_vector(model.omega_from_hz(1000.0))
        x0 = model.rest_state()
        period = {}
        for label, library in libraries.items():
            kernel = Kernel(casadi, library)
            runs = []
            for _ in range(args.repeat):
                start = time.perf_counter()
                kernel.segment(x0, p, np.zeros_like(p), 0.0, 2 * np.pi / 200, 200)
                runs.append(time.perf_counter() - start)
            period[label] = statistics.median(runs)
        print(f"{model.name:24s} {len(source) / 1e6:7.2f} {compile_times['O3']:11.1f}s {compile_times['O1']:6.1f}s "
              f"{compile_times['O3'] / compile_times['O1']:6.2f} {period['O3'] * 1e3:9.2f}ms "
              f"{period['O1'] * 1e3:6.2f}ms {period['O1'] / period['O3']:6.2f}", flush=True)


if __name__ == "__main__":
    main()
