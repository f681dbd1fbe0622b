"""Compile time and speed of the kernel: one -O3 unit against separate units (large ones at -O1).

Usage: python benchmarks/bench_compile.py [--models planetary:5,double-mesh-helical] [--repeat 3]

For each model: the size of the generated C, the wall time to compile it as one -O3 translation unit
and as the kernel builds it (the step Jacobians in their own units, compiled in parallel, a unit of more
than 1 MB at -O1), and the time of one period of the variational equations (``Kernel.segment``, the
shooting Jacobian) with each library, median of --repeat runs, in the same run. A private cache.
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
    parser.add_argument("--models", default="planetary:5,double-mesh-helical")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    os.environ["MODELGEN_CACHE_DIR"] = tempfile.mkdtemp(prefix="bench-compile-")

    from modelgen import load_model
    from modelgen.numeric import codegen
    from modelgen.numeric.codegen import COMPILE_FLAGS, compile_source
    from modelgen.numeric.kernel import Kernel, build_kernel_functions, kernel_prefix, kernel_source

    large = codegen.LARGE_UNIT
    print(f"{'model':24s} {'C [MB]':>7s} {'one -O3 unit':>13s} {'split':>8s} {'ratio':>6s} "
          f"{'period, -O3':>12s} {'split':>8s} {'ratio':>6s}")
    for entry in args.models.split(","):
        name, _, planets = entry.partition(":")
        model = load_model(name, {"n_planets": int(planets)} if planets else {})
        casadi = model.casadi
        units = kernel_source(build_kernel_functions(casadi))
        prefix = kernel_prefix(casadi)
        one = _one_unit(units)
        compile_times, libraries = {}, {}
        for label, source, flags in (("one", one, COMPILE_FLAGS), ("split", units, COMPILE_FLAGS)):
            codegen.LARGE_UNIT = 10**12 if label == "one" else large  # the single unit stays at -O3
            start = time.perf_counter()
            # a distinct flag spelling keeps the two libraries apart in the cache
            libraries[label] = compile_source(prefix, source, flags + (f"-DMG_BENCH_{label.upper()}",))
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
        size = sum(len(u) for u in units) / 1e6
        print(f"{model.name:24s} {size:7.2f} {compile_times['one']:12.1f}s {compile_times['split']:7.1f}s "
              f"{compile_times['one'] / compile_times['split']:6.2f} {period['one'] * 1e3:10.2f}ms "
              f"{period['split'] * 1e3:6.2f}ms {period['split'] / period['one']:6.2f}", flush=True)


def _one_unit(units: tuple[bytes, ...]) -> bytes:
    """The units as one translation unit (the prototypes in the first are harmless before the definitions)."""
    return b"\n".join(units)


if __name__ == "__main__":
    main()
