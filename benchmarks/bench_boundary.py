"""Where the jumps live, three ways: the traced boundary against grids of continuations and of sweeps.

Usage: python benchmarks/bench_boundary.py [--count 21] [--fmin 1000] [--fmax 1700]

One run on the seed model (case I), kappa 0.1-0.3, the first multi-valued band:

* `boundary`: the fold curve traced through its cusp (HB, and shooting);
* a grid of `count` one-parameter continuations (HB), as a map on 1 and on 2 local Dask workers;
* a grid of `count` up + down sweeps at 5 Hz, as a map on 2 workers.

Prints the times, the ratios to the boundary, the map's speed-up from 1 to 2 workers, and how far the
grids' band edges are from the traced curve (continuations: the same folds; sweeps: within their step).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from modelgen import load_model
from modelgen.analyses.boundary import boundary
from modelgen.analyses.maps import GridAxis, MapSettings, parameter_map


def edges_error(result, traced) -> float:
    """Largest distance [Hz] between a grid point's band edges and the traced band at its kappa."""
    worst = 0.0
    for record in result.records:
        if record["status"] != "ok" or not record["bands_hz"]:
            continue
        value = result.axes[0].values[record["index"][0]]
        bands = traced.bands_at(value)
        if not bands:
            return float("inf")
        (lo, hi), (a, b) = bands[0], record["bands_hz"][0]
        worst = max(worst, abs(a - lo), abs(b - hi))
    return worst


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=21)
    parser.add_argument("--fmin", type=float, default=1000.0)
    parser.add_argument("--fmax", type=float, default=1700.0)
    args = parser.parse_args()
    model = load_model("double-mesh-helical")
    model.kernel()
    lo, hi = model.omega_from_hz(args.fmin), model.omega_from_hz(args.fmax)
    rows = []
    traced = {}
    for method in ("hb", "shoot"):
        start = time.perf_counter()
        traced[method] = boundary(model, "kappa", 0.1, 0.3, lo, hi, method=method)
        rows.append((f"boundary ({method})", time.perf_counter() - start, ""))
    axis = [GridAxis("kappa", tuple(np.linspace(0.1, 0.3, args.count)))]
    grids = {}
    for name, settings, workers in (
            (f"{args.count} HB continuations, 1 worker", MapSettings(args.fmin, args.fmax, "hb"), 1),
            (f"{args.count} HB continuations, 2 workers", MapSettings(args.fmin, args.fmax, "hb"), 2),
            (f"{args.count} up+down sweeps 5 Hz, 2 workers", MapSettings(args.fmin, args.fmax, "sweep", df=5), 2)):
        start = time.perf_counter()
        grids[name] = parameter_map("double-mesh-helical", axis, settings, workers=workers)
        error = edges_error(grids[name], traced["hb"])
        rows.append((name, time.perf_counter() - start, f"band edges within {error:.3f} Hz of the curve"))
    base = rows[0][1]
    print(f"seed model {model.name}, kappa 0.1-0.3, {args.fmin:g}-{args.fmax:g} Hz")
    print(f"{'method':<44} {'time [s]':>9} {'/ boundary':>10}")
    for name, seconds, note in rows:
        print(f"{name:<44} {seconds:9.1f} {seconds / base:10.1f}  {note}")
    one, two = (grids[n] for n in list(grids)[:2])
    print(f"map speed-up from 1 to 2 workers: {one.seconds / two.seconds:.2f}")
    (cusp,) = traced["hb"].cusps
    print(f"cusp (HB): kappa = {cusp.value:.6f} at {cusp.f_hz:.3f} Hz; shooting: kappa = "
          f"{traced['shoot'].cusps[0].value:.6f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
