"""Convergence of the harmonic-balance fold frequencies of the seed model in H and N.

Usage: python studies/hb_convergence.py [--quick]

The backlash force is non-smooth, so the AFT residual converges slowly in the
number of time samples N, and the Fourier series slowly in H. The study traces
case I over 1300-1500 Hz (the first multi-valued band) for a grid of (H, N),
prints both fold frequencies and the time taken, and writes the table to
studies/output/hb_convergence.json. The defaults of `modelgen hb` come from it.
"""

from __future__ import annotations

import json
import time

from common import arguments

from modelgen import load_model
from modelgen.analyses.hb import frequency_response



def main() -> None:
    args = arguments(__doc__.splitlines()[0], calibrated=False)
    model = load_model("double-mesh-helical", {**args.overrides, "case": "I"})
    lo, hi = model.omega_from_hz(1300), model.omega_from_hz(1500)
    grid = [(5, 128), (10, 64), (10, 128), (10, 256), (10, 512), (20, 256), (20, 512)]
    if args.quick:
        grid = [(10, 128), (10, 256)]
    rows = []
    print(f"{'H':>3} {'N':>5} {'status':>10} {'lower [Hz]':>12} {'upper [Hz]':>12} {'points':>7} {'time [s]':>9}")
    for H, N in grid:
        start = time.perf_counter()
        response = frequency_response(model, lo, hi, harmonics=H, samples=N)
        elapsed = time.perf_counter() - start
        folds = sorted(e.f_hz for e in response.folds)
        rows.append({"H": H, "N": N, "status": response.status, "message": response.message,
                     "folds_hz": folds, "points": len(response.points), "seconds": elapsed})
        bands = response.multivalued_bands()  # its edges are the jump points, fold clusters merged
        edges = [bands[0][0], bands[-1][1]] if bands else []
        rows[-1]["band_edges_hz"] = edges
        shown = [f"{f:12.3f}" for f in edges] + [f"{'-':>12}"] * (2 - len(edges))
        print(f"{H:>3} {N:>5} {response.status:>10} {' '.join(shown)} {len(response.points):>7} {elapsed:9.1f}")
    (args.out / "hb_convergence.json").write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
