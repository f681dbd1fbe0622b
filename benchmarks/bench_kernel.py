"""RK4 step of the generated kernel against a hand-written C RK4 of the same equations, in one run.

Usage: python benchmarks/bench_kernel.py [--frequencies 60] [--periods 220] [--steps 200] [--repeats 3]

The hand-written program (benchmarks/handwritten_rk4.c, written from the equations `modelgen derive` prints,
compiled with the kernel's flags -O3 -march=native) and the generated kernel (fixed steps, the path of
brute-force sweeps; and with event location, the path of shooting) integrate the seed model (case I,
Table 1 defaults) over the same frequencies, periods and steps from the same start, carrying the state from
one frequency to the next. Prints ns per RK4 step (median and min-max over the repeats), the ratios to the
hand-written step, and how far the final states of both programs are apart.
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
from modelgen.numeric.codegen import COMPILE_FLAGS, find_compiler


def generated(kernel, model, frequencies: int, periods: int, steps: int, events: bool) -> tuple[float, np.ndarray]:
    omega_h, length = model.scales()
    x = np.zeros(model.casadi.n_states)
    x[:2] = 1.01  # u1 = u2 = 1.01 w, as in the hand-written program (w = L)
    p = model.casadi.parameter_vector(1.0)
    start = time.perf_counter()
    for j in range(frequencies):
        p[0] = 0.3 + 3.6 * j / frequencies
        x, _ = kernel.advance(x, p, 0.0, 2 * np.pi / steps, periods * steps, events)
    seconds = time.perf_counter() - start
    n = model.casadi.n_dof
    si = np.concatenate([x[:n] * length, x[n:] * length * omega_h])
    return seconds / (frequencies * periods * steps), si


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frequencies", type=int, default=60)
    parser.add_argument("--periods", type=int, default=220)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    compiler = find_compiler()
    if compiler is None:
        print("no C compiler: nothing to compare")
        return 1
    model = load_model("double-mesh-helical")
    kernel = model.kernel()
    rows: dict[str, list[float]] = {"hand-written C RK4": [], "generated kernel, fixed steps": [],
                                    "generated kernel, event location": []}
    finals = {}
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp, "handwritten_rk4")
        flags = [f for f in COMPILE_FLAGS if f not in ("-fPIC", "-shared")]
        subprocess.run([compiler, *flags, str(Path(__file__).with_name("handwritten_rk4.c")), "-o", str(exe), "-lm"],
                       check=True)
        command = [str(exe), str(args.frequencies), str(args.periods), str(args.steps)]
        for _ in range(args.repeats):
            out = subprocess.run(command, capture_output=True, text=True, check=True).stdout.split()
            rows["hand-written C RK4"].append(float(out[0]))
            finals["hand-written C RK4"] = np.array([float(v) for v in out[1:]])
            for events, name in ((False, "generated kernel, fixed steps"), (True, "generated kernel, event location")):
                seconds, final = generated(kernel, model, args.frequencies, args.periods, args.steps, events)
                rows[name].append(seconds)
                finals[name] = final
    base = float(np.median(rows["hand-written C RK4"]))
    print(f"seed model {model.name}: {args.frequencies} frequencies x {args.periods} periods x {args.steps} RK4 "
          f"steps, {args.repeats} repeats, {' '.join(flags)}")
    print(f"{'variant':<36} {'median [ns]':>12} {'min-max [ns]':>16} {'ratio':>7} {'final state vs hand-written':>28}")
    reference = finals["hand-written C RK4"]
    for name, values in rows.items():
        med = float(np.median(values))
        spread = f"{min(values) * 1e9:.0f}-{max(values) * 1e9:.0f}"
        gap = np.max(np.abs(finals[name] - reference) / np.maximum(np.abs(reference), 1e-30 + 1e-12 * np.abs(reference).max()))
        print(f"{name:<36} {med * 1e9:12.1f} {spread:>16} {med / base:7.2f} {gap:28.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
