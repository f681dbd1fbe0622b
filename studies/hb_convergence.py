"""Convergence of the harmonic-balance fold frequencies of the seed model in H and N, against shooting.

Usage: python studies/hb_convergence.py [--quick]

The Fourier integrals of the HB residual are split at the contact changes and
each smooth piece is integrated exactly (to rounding) for integrand harmonics
below N, so N only has to exceed the integrand's bandwidth, and the error left
is the truncation in H. The study traces case I over 1300-1500 Hz (the first
multi-valued band) for a grid of (H, N), prints both fold frequencies, their
number (one per jump point: no clusters), their relative error against
event-located shooting at 800 steps per period (an independent method) and the
time taken, and writes studies/output/hb_convergence.json. The defaults of
`modelgen hb` come from it.
"""

from __future__ import annotations

import json
import time

from common import arguments

from modelgen import load_model
from modelgen.analyses.hb import frequency_response
from modelgen.analyses.shooting import shooting_response


def main() -> None:
    args = arguments(__doc__.splitlines()[0], calibrated=False)
    model = load_model("double-mesh-helical", {**args.overrides, "case": "I"})
    lo, hi = model.omega_from_hz(1300), model.omega_from_hz(1500)
    reference = sorted(e.f_hz for e in shooting_response(model, lo, hi, steps=800, switch=False)[0].folds)
    grid = [(3, None), (5, None), (5, 64), (7, None), (10, 22), (10, None), (10, 160), (15, None), (20, None),
            (30, None), (40, None)]
    if args.quick:
        grid = [(5, None), (10, None), (20, None)]
    rows = []
    print(f"shooting (800 steps, events): folds {reference[0]:.5f}, {reference[1]:.5f} Hz")
    print(f"{'H':>3} {'N':>5} {'folds':>5} {'lower [Hz]':>12} {'upper [Hz]':>12} {'max rel. error':>15} "
          f"{'points':>7} {'time [s]':>9}")
    for H, N in grid:
        start = time.perf_counter()
        response = frequency_response(model, lo, hi, harmonics=H, samples=N)
        elapsed = time.perf_counter() - start
        folds = sorted(e.f_hz for e in response.folds)
        error = max(abs(a - b) / b for a, b in zip(folds, reference)) if len(folds) == 2 else None
        rows.append({"H": H, "N": response.samples, "status": response.status, "folds_hz": folds,
                     "relative_error": error, "points": len(response.points), "seconds": elapsed})
        shown = " ".join(f"{f:12.5f}" for f in folds[:2]) if len(folds) >= 2 else f"{'-':>12} {'-':>12}"
        err = f"{error:15.2e}" if error is not None else f"{'-':>15}"
        print(f"{H:>3} {response.samples:>5} {len(folds):>5} {shown} {err} {len(response.points):>7} {elapsed:9.2f}")
    (args.out / "hb_convergence.json").write_text(json.dumps({"shooting_folds_hz": reference, "rows": rows},
                                                             indent=2))


if __name__ == "__main__":
    main()
