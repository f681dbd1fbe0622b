"""Whole frequency response of the seed model: HB continuation against a brute-force sweep.

Usage: python benchmarks/bench_hb.py [--harmonics 10] [--samples 256] [--df 5] [--fmin 300] [--fmax 3300]

Both in one run on case I: the HB branch with stability and every fold located
(compile time excluded, reported apart), and up + down sweeps at df Hz
(200 + 20 periods, 200 RK4 steps, two processes). Prints both wall times,
their ratio and the fold frequencies next to the sweep's jump intervals.
"""

from __future__ import annotations

import argparse
import sys
import time

from modelgen import load_model
from modelgen.analyses.hb import frequency_response, harmonic_balance
from modelgen.solvers.integrate import IntegrationSettings
from modelgen.analyses.sweep import frequency_grid, sweep_frequencies


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--harmonics", type=int, default=10)
    parser.add_argument("--samples", type=int, default=256)
    parser.add_argument("--df", type=float, default=5.0)
    parser.add_argument("--fmin", type=float, default=300.0)
    parser.add_argument("--fmax", type=float, default=3300.0)
    args = parser.parse_args()
    model = load_model("double-mesh-helical")

    start = time.perf_counter()
    harmonic_balance(model, args.harmonics, args.samples)
    model.period_maps(200)
    compile_seconds = time.perf_counter() - start

    start = time.perf_counter()
    response = frequency_response(model, model.omega_from_hz(args.fmin), model.omega_from_hz(args.fmax),
                                  harmonics=args.harmonics, samples=args.samples)
    hb_seconds = time.perf_counter() - start

    start = time.perf_counter()
    sweep = sweep_frequencies(model, frequency_grid(args.fmin, args.fmax, df=args.df), "both",
                              IntegrationSettings(200, 20, 200))
    sweep_seconds = time.perf_counter() - start

    print(f"seed model {model.name}, {args.fmin:g}-{args.fmax:g} Hz")
    print(f"compile (HB residual + RK4 maps, cached afterwards): {compile_seconds:.1f} s")
    print(f"HB continuation H = {args.harmonics}, N = {args.samples}: {hb_seconds:.1f} s, "
          f"{len(response.points)} points, {response.status}: {response.message}")
    print(f"sweep up + down at {args.df:g} Hz: {sweep_seconds:.1f} s")
    print(f"ratio sweep / HB: {sweep_seconds / hb_seconds:.2f}")
    for event in response.events:
        print(f"  HB {event.kind:>16} at {event.f_hz:9.3f} Hz")
    for jump in sweep.jumps:
        if jump.coordinate == "u1":
            print(f"  sweep {jump.direction:>4} jump in u1 between {jump.f_from_hz:.0f} and {jump.f_to_hz:.0f} Hz")
    return 0


if __name__ == "__main__":
    sys.exit(main())
