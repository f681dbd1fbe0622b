"""Whole frequency response of the seed model: shooting continuation, HB continuation and the brute-force sweep.

Usage: python benchmarks/bench_shooting.py [--fmin 300] [--fmax 3300] [--df 5]

One run, case I: shooting (200 RK4 steps per period, single shooting, monodromy multipliers, no branch
switching), HB (H = 10, N = 256, Hill), up + down sweeps at df Hz on two cores. Compile times are excluded
and printed apart. Prints wall times, ratios and the fold frequencies of both continuation methods.
"""

from __future__ import annotations

import argparse
import sys
import time

from modelgen import load_model
from modelgen.analyses.hb import frequency_response, harmonic_balance
from modelgen.analyses.shooting import shooting_for, shooting_response
from modelgen.solvers.integrate import IntegrationSettings
from modelgen.analyses.sweep import frequency_grid, sweep_frequencies


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmin", type=float, default=300.0)
    parser.add_argument("--fmax", type=float, default=3300.0)
    parser.add_argument("--df", type=float, default=5.0)
    args = parser.parse_args()
    model = load_model("double-mesh-helical")
    lo, hi = model.omega_from_hz(args.fmin), model.omega_from_hz(args.fmax)
    start = time.perf_counter()
    shooting_for(model, 200, 1, 1)
    harmonic_balance(model, 10, 256)
    model.period_maps(200)
    print(f"compile (cached afterwards): {time.perf_counter() - start:.1f} s")
    rows = []
    start = time.perf_counter()
    shot = shooting_response(model, lo, hi, steps=200, switch=False)[0]
    rows.append(("shooting continuation", time.perf_counter() - start, shot))
    start = time.perf_counter()
    hb = frequency_response(model, lo, hi, harmonics=10, samples=256)
    rows.append(("HB continuation", time.perf_counter() - start, hb))
    start = time.perf_counter()
    sweep_frequencies(model, frequency_grid(args.fmin, args.fmax, df=args.df), "both", IntegrationSettings(200, 20, 200))
    sweep_seconds = time.perf_counter() - start
    print(f"{'method':<24} {'time [s]':>9} {'points':>7} {'sweep/method':>13}  folds [Hz]")
    for name, seconds, response in rows:
        folds = ", ".join(f"{e.f_hz:.3f}" for e in response.folds)
        print(f"{name:<24} {seconds:9.1f} {len(response.points):7d} {sweep_seconds / seconds:13.2f}  {folds}")
    print(f"{'sweep up+down ' + format(args.df, 'g') + ' Hz':<24} {sweep_seconds:9.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
