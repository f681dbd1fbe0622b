"""Planetary set, backlash at every mesh, phased mesh stiffness: HB, shooting and sweeps on one figure.

Usage: python studies/planetary_response.py [--quick] [--harmonics 10] [--samples 256] [--steps 200] [--df 5]

The built-in `planetary` with three planets (Lin and Parker's example system),
tooth counts 27/93 so that the planets' meshes vary in phase (Z_s / N an
integer: the mesh excitation drives the rotational modes), sun-ring phase
pi/2 of each planet, kappa = 0.4 and zeta = 0.01, across the first rotational
mode (1475.7 Hz): the ring meshes lose contact there and the response folds.
Prints sizes (states, HB unknowns), the time of each method, the folds of HB
and shooting, the jumps of the up and down sweeps and where the swept motion
is not period-1 (HB and shooting trace period-1 orbits only); writes
planetary_response.png and .json to --out (default studies/output).
"""

from __future__ import annotations

import json
import sys
import time

import matplotlib.pyplot as plt
import numpy as np

from common import arguments

from modelgen import load_model
from modelgen.analyses.hb import frequency_response
from modelgen.analyses.shooting import shooting_response
from modelgen.analyses.sweep import frequency_grid, sweep_frequencies
from modelgen.solvers.integrate import IntegrationSettings

CASE = {"n_planets": 3, "z_sun": 27, "z_ring": 93, "phase_ring_planet": np.pi / 2, "kappa": 0.4, "zeta": 0.01}
COORDINATES = ("u_sp1", "u_rp1")


def options(parser) -> None:
    parser.add_argument("--harmonics", type=int, default=10)
    parser.add_argument("--samples", type=int, default=256)
    parser.add_argument("--steps", type=int, default=200, help="RK4 steps per period (shooting, sweeps)")
    parser.add_argument("--df", type=float, default=5.0, help="sweep step [Hz]")
    parser.add_argument("--ds-max", type=float, default=1e-3,
                        help="largest continuation step (scaled units; the default, a hundredth of the scaled "
                             "range, is 2e-4 here: omega_h = 25318 rad/s makes the range narrow)")


def progress(label: str, model):
    """A line on stderr every 25 continuation steps."""
    def report(step: int, omega: float) -> None:
        if step % 25 == 0:
            print(f"  {label}: step {step}, {model.hz_from_omega(omega):.2f} Hz", file=sys.stderr, flush=True)
    return report


def timed(label: str, timings: dict, run):
    start = time.perf_counter()
    result = run()
    timings[label] = time.perf_counter() - start
    print(f"{label}: {timings[label]:.1f} s", flush=True)
    return result


def main() -> None:
    args = arguments(__doc__.splitlines()[0], calibrated=False, extra=options)
    fmin, fmax = (1420.0, 1500.0) if args.quick else (1380.0, 1540.0)
    timings: dict[str, float] = {}
    model = load_model("planetary", {**CASE, **args.overrides})
    timed("derive + reduce", timings, lambda: model.reduced)
    n = model.casadi.n_dof
    sizes = {"physical coordinates": len(model.spec.coordinates), "states": 2 * n,
             "HB unknowns": n * (2 * args.harmonics + 1), "shooting unknowns": 2 * n}
    print(", ".join(f"{k}: {v}" for k, v in sizes.items()))
    lo, hi = model.omega_from_hz(fmin), model.omega_from_hz(fmax)
    sweep = timed("sweeps up + down", timings, lambda: sweep_frequencies(
        model, frequency_grid(fmin, fmax, df=args.df), "both", IntegrationSettings(300, 10, args.steps)))
    hb = timed("harmonic balance", timings, lambda: frequency_response(
        model, lo, hi, harmonics=args.harmonics, samples=args.samples, ds_max=args.ds_max,
        progress=progress("HB", model)))
    shot = timed("shooting", timings, lambda: shooting_response(
        model, lo, hi, steps=args.steps, switch=False, ds_max=args.ds_max, progress=progress("shooting", model))[0])

    report = {"model": model.name, "case": CASE, "range_hz": [fmin, fmax], "sizes": sizes, "timings_s": timings,
              "harmonics": args.harmonics, "samples": args.samples, "steps_per_period": args.steps,
              "ds_max": args.ds_max}
    for label, response in (("hb", hb), ("shooting", shot)):
        folds = sorted(e.f_hz for e in response.folds)
        print(f"{label}: {response.status} ({response.message}); {len(response.points)} points; "
              f"folds at {', '.join(f'{f:.2f}' for f in folds) or 'none'} Hz")
        report[label] = {"status": response.status, "message": response.message, "points": len(response.points),
                         "folds_hz": folds, "bands_hz": [list(b) for b in response.multivalued_bands()],
                         "bifurcations": [(e.kind, e.f_hz) for e in response.bifurcations]}
    report["sweep_not_period_1_hz"] = not_period_one(model, sweep)
    for direction, frequencies in report["sweep_not_period_1_hz"].items():
        print(f"sweep {direction}: motion not period-1 (Poincare samples spread > {SPREAD:g} of the state) at "
              f"{', '.join(f'{f:.0f}' for f in frequencies) or 'no frequency'} Hz")
    jumps = [(j.direction, j.coordinate, j.f_from_hz, j.f_to_hz) for j in sweep.jumps if j.coordinate in COORDINATES]
    for j in jumps:
        print(f"sweep {j[0]} jumps in {j[1]} between {j[2]:.1f} and {j[3]:.1f} Hz")
    report["sweep_jumps"] = jumps
    plot(model, hb, shot, sweep, args.out / "planetary_response.png")
    (args.out / "planetary_response.json").write_text(json.dumps(report, indent=2, default=float))
    print(f"wrote {args.out / 'planetary_response.png'} and .json")


SPREAD = 1e-4


def not_period_one(model, sweep) -> dict[str, list[float]]:
    """Sweep frequencies whose recorded end-of-period states differ (quasi-periodic or longer-period motion)."""
    n = model.casadi.n_dof
    result = {}
    for direction in ("up", "down"):
        frequencies = []
        for pt in sweep.branch(direction).points:
            samples = np.array(pt.poincare)[:, :n]
            if np.abs(samples - samples[0]).max() > SPREAD * np.abs(samples).max():
                frequencies.append(model.hz_from_omega(pt.omega))
        result[direction] = frequencies
    return result


def plot(model, hb, shot, sweep, path) -> None:
    fig, axes = plt.subplots(len(COORDINATES), 1, figsize=(8, 3.2 * len(COORDINATES)), sharex=True)
    for ax, name in zip(axes, COORDINATES):
        for response, label in ((shot, "shooting"), (hb, "HB")):
            f = np.array([pt.f_hz for pt in response.points])
            a = np.array([pt.coordinates[name]["amplitude"] for pt in response.points])
            stable = np.array([pt.stable is not False for pt in response.points])
            if label == "HB":  # lines on top of the shooting points, stable solid, unstable dashed
                ax.plot(f, np.where(stable, a, np.nan), "C0-", lw=1.6, label="HB stable", zorder=3)
                ax.plot(f, np.where(stable, np.nan, a), "C0--", lw=1.2, label="HB unstable", zorder=3)
            else:
                ax.plot(f[::8], a[::8], "o", color="C3", ms=4, mfc="none", mew=0.8, alpha=0.7,
                        label="shooting (every 8th point)")
            for e in response.folds:
                ax.plot(e.f_hz, e.coordinates[name]["amplitude"], "ko", ms=4, zorder=4)
        for direction, marker, color in (("up", "^", "C2"), ("down", "v", "C1")):
            table = sweep.table(sweep.branch(direction))
            ax.plot(table["f_hz"], table[f"{name}_amplitude"], marker, color=color, ms=4, mfc="none",
                    label=f"sweep {direction}")
        ax.set_ylabel(f"{name} amplitude / w")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=3)
    axes[0].set_title(f"{model.name}: in-phase meshes, zeta = 0.01, kappa = 0.4 (black dots: folds)", fontsize=10)
    axes[-1].set_xlabel("mesh frequency [Hz]")
    fig.tight_layout()
    fig.savefig(path, dpi=130)


if __name__ == "__main__":
    main()
