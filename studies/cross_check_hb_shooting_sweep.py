"""Seed model, case I, 1300-1500 Hz: harmonic balance, shooting and sweeps on one figure.

Usage: python studies/cross_check_hb_shooting_sweep.py [--df 2]

Prints the fold frequencies of both continuation methods and their relative
difference, the stability agreement along the branch (shooting's monodromy
multipliers against those of harmonic balance at the same frequencies on the same branch
part), and the jump intervals of up and down sweeps. Writes
studies/output/cross_check.png and .json.
"""

from __future__ import annotations

import json

import numpy as np

from common import arguments

from modelgen import load_model
from modelgen.analyses.hb import frequency_response
from modelgen.analyses.shooting import shooting_response
from modelgen.plots import plot_response
from modelgen.solvers.integrate import IntegrationSettings
from modelgen.analyses.sweep import frequency_grid, sweep_frequencies


def main() -> None:
    args = arguments(__doc__.splitlines()[0], calibrated=False, quick=False,
                     extra=lambda parser: parser.add_argument("--df", type=float, default=2.0))
    out = args.out
    model = load_model("double-mesh-helical", {**args.overrides, "case": "I"})
    lo, hi = model.omega_from_hz(1300), model.omega_from_hz(1500)
    hb = frequency_response(model, lo, hi)
    shot = shooting_response(model, lo, hi, steps=200, switch=False)[0]
    sweep = sweep_frequencies(model, frequency_grid(1300, 1500, df=args.df), "both", IntegrationSettings(300, 10, 200))
    plot_response(shot, out / "cross_check.png", ["u1", "u3", "z1"], sweep=sweep, extra=(hb,))

    f_hb = sorted(e.f_hz for e in hb.folds)
    f_sh = sorted(e.f_hz for e in shot.folds)
    print(f"folds HB (H={hb.harmonics}, N={hb.samples}): {', '.join(f'{f:.3f}' for f in f_hb)} Hz")
    print(f"folds shooting (200 steps): {', '.join(f'{f:.3f}' for f in f_sh)} Hz")
    # jump points: the edges of the multi-valued bands (a cluster of folds at one grazing point is one edge)
    edges_hb = [f for band in hb.multivalued_bands() for f in band]
    edges_sh = [f for band in shot.multivalued_bands() for f in band]
    print(f"band edges HB: {', '.join(f'{f:.3f}' for f in edges_hb)} Hz; shooting: "
          f"{', '.join(f'{f:.3f}' for f in edges_sh)} Hz")
    differences = [abs(a - b) / b for a, b in zip(edges_hb, edges_sh)] if len(edges_hb) == len(edges_sh) else []
    print("relative differences: " + ", ".join(f"{100 * d:.4f} %" for d in differences))
    # Stability: compare the two methods at the shooting points, on the HB point of the same branch part.
    agree = total = 0
    hb_f = np.array([pt.f_hz for pt in hb.points])
    hb_a = np.array([pt.coordinates["u1"]["amplitude"] for pt in hb.points])
    for pt in shot.points:
        near = np.flatnonzero(np.abs(hb_f - pt.f_hz) < 1.0)
        if len(near) == 0:
            continue
        best = near[np.argmin(np.abs(hb_a[near] - pt.coordinates["u1"]["amplitude"]))]
        if abs(hb_a[best] - pt.coordinates["u1"]["amplitude"]) > 0.05 * pt.coordinates["u1"]["amplitude"]:
            continue
        total += 1
        agree += hb.points[best].stable == pt.stable
    print(f"stability agrees at {agree} of {total} matched points")
    for jump in sweep.jumps:
        if jump.coordinate == "u1":
            print(f"sweep {jump.direction:>4}: jump between {jump.f_from_hz:.1f} and {jump.f_to_hz:.1f} Hz")
    data = {"folds_hb_hz": f_hb, "folds_shooting_hz": f_sh, "band_edges_hb_hz": edges_hb,
            "band_edges_shooting_hz": edges_sh, "relative_differences": differences,
            "stability_agreement": [agree, total],
            "jumps": [vars(j) for j in sweep.jumps if j.coordinate == "u1"]}
    (out / "cross_check.json").write_text(json.dumps(data, indent=2))


if __name__ == "__main__":
    main()
