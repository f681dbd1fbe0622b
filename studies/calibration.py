"""Calibration on the Dask map: which damping and stiffness come closest to the paper's reported numbers?

Targets (Section 4 of the paper): the multi-valued bands of u1 in case I, about 1125-1730 Hz and
2610-2750 Hz, seen by up/down RK4 sweeps as in the paper; the maximum dynamic factors at 550 Hz
(case I 1.63 / 0.98, case II 1.32) and at 1155 Hz (case I 8.1 / 7.83, case II 8.2).

The grid: the mesh damping ratio zeta_mesh, the support damping ratio (zeta, which the shafts and axial
supports follow), a scale of the mean mesh stiffness (k_mesh) and the stiffness model (sine, square
wave with 1 or 3 terms). For every grid point, one task of a parameter map (`modelgen map`, Dask) per
case does what the paper did: up and down sweeps at 5 Hz, the bands of u1 where they differ, the
dynamic factors at 550 and 1155 Hz on both sweeps' branches (the larger is the 'maximum'). Two misfits:
the RMS relative error of the paper's four band edges (each paper band matched with the band of ours
that overlaps it most) and the RMS relative error of the six dynamic factors. The score is their mean.
"""

from __future__ import annotations

import json
import time

import numpy as np
from common import arguments, write_json

import matplotlib.pyplot as plt
from modelgen.analyses.maps import GridAxis, MapSettings, parameter_map
from modelgen.solvers.integrate import IntegrationSettings

PAPER_BANDS = ((1125.0, 1730.0), (2610.0, 2750.0))
PAPER_DF = {"I 550": (1.63, 0.98), "II 550": (1.32,), "I 1155": (8.1, 7.83), "II 1155": (8.2,)}
SWEEP = IntegrationSettings(settle_periods=200, record_periods=10, steps_per_period=200)
K_MESH = 5e8  # Table 1
STIFFNESS = {"sine": ("sine", 1), "square1": ("square", 1), "square2": ("square", 2), "square3": ("square", 3)}


def overlap(a, b) -> float:
    return max(0.0, min(a[1], b[1]) - max(a[0], b[0]))


def band_misfit(ours) -> float:
    """RMS relative error of the four band edges of the paper.

    Each paper band is matched with the band of ours that overlaps it most (or, if none overlaps, the
    nearest); its two edges are compared with the paper's. A paper band without any band of ours
    counts as an error of 1 on both edges.
    """
    errors = []
    for band in PAPER_BANDS:
        if not ours:
            errors += [1.0, 1.0]
            continue
        match = max(ours, key=lambda b: (overlap(b, band), -abs(0.5 * (b[0] + b[1]) - 0.5 * sum(band))))
        errors += [abs(match[0] / band[0] - 1), abs(match[1] / band[1] - 1)]
    return float(np.sqrt(np.mean(np.square(errors))))


def df_misfit(row: dict) -> float:
    """RMS relative error of the six dynamic factors."""
    ours = {"I 550": row["df_I_550"], "II 550": row["df_II_550"][:1],
            "I 1155": row["df_I_1155"], "II 1155": row["df_II_1155"][:1]}
    errors = [o / p - 1 for key in PAPER_DF for o, p in zip(ours[key], PAPER_DF[key])]
    return float(np.sqrt(np.mean(np.square(errors))))


def score(row: dict) -> dict:
    row["band_misfit"] = band_misfit([tuple(b) for b in row["bands_I"]])
    row["df_misfit"] = df_misfit(row)
    row["score"] = 0.5 * (row["band_misfit"] + row["df_misfit"])
    return row


def evaluate(stiffness: str, zetas_mesh, zetas_support, k_scales, fmin: float, fmax: float, df: float,
             overrides: dict, workers: int) -> list[dict]:
    """One map per case over (zeta_mesh, zeta, k_mesh) for one stiffness model; rows of the calibration grid."""
    kind, terms = STIFFNESS[stiffness]
    axes = [GridAxis("zeta_mesh", tuple(zetas_mesh)), GridAxis("zeta", tuple(zetas_support)),
            GridAxis("k_mesh", tuple(K_MESH * k for k in k_scales))]
    settings = MapSettings(fmin, fmax, method="sweep", df=df, settle_periods=SWEEP.settle_periods,
                           record_periods=SWEEP.record_periods, probe_hz=(550.0, 1155.0))
    maps = {}
    for case in ("I", "II"):
        fixed = {**overrides, "stiffness": kind, "n_fourier": terms, "case": case}
        maps[case] = parameter_map("double-mesh-helical", axes, settings, fixed, workers=workers)
        failed = maps[case].failed
        if failed:
            print(f"{len(failed)} tasks failed, e.g. {failed[0]['error']}")
    rows = []
    for rec_I, rec_II in zip(maps["I"].records, maps["II"].records):
        if rec_I["status"] != "ok" or rec_II["status"] != "ok":
            continue
        i, j, k = rec_I["index"]
        at_I, at_II = rec_I["dynamic_factor_at"], rec_II["dynamic_factor_at"]
        rows.append(score({
            "stiffness": stiffness, "zeta_mesh": zetas_mesh[i], "zeta": zetas_support[j], "k_scale": k_scales[k],
            "bands_I": rec_I["bands_hz"],
            "df_I_550": [at_I["550"]["u1"], at_I["550"]["u2"]], "df_II_550": [at_II["550"]["u1"]],
            "df_I_1155": [at_I["1155"]["u1"], at_I["1155"]["u2"]], "df_II_1155": [at_II["1155"]["u1"]],
        }))
    return rows, {case: m.seconds for case, m in maps.items()}


def sensitivity(rows: list[dict], best: dict) -> dict:
    """Change of each target quantity per +0.01 of zeta_mesh and of zeta, and per +10 % of k_mesh, around the
    best fit (neighbouring grid points, the other grid values held)."""
    keys = ("df_I_550", "df_II_550", "df_I_1155", "df_II_1155", "band_misfit", "df_misfit")
    result = {}
    for name, unit in (("zeta_mesh", 0.01), ("zeta", 0.01), ("k_scale", 0.1)):
        same = sorted((r for r in rows if r["stiffness"] == best["stiffness"] and
                       all(r[o] == best[o] for o in ("zeta_mesh", "zeta", "k_scale") if o != name)),
                      key=lambda r: r[name])
        i = next(k for k, r in enumerate(same) if r is best)
        lo, hi = same[max(i - 1, 0)], same[min(i + 1, len(same) - 1)]
        if lo is hi:
            continue
        step = (hi[name] - lo[name]) / unit

        def slope(key):
            a, b = lo[key], hi[key]
            return [(y - x) / step for x, y in zip(a, b)] if isinstance(a, list) else (b - a) / step

        result[name] = {key: slope(key) for key in keys} | {"between": [lo[name], hi[name]]}
    return result


def plot(rows: list[dict], path) -> None:
    """Misfits over the grid: bands against DFs for every grid point, and the best bands beside the paper's."""
    fig, (ax_score, ax_bands) = plt.subplots(1, 2, figsize=(14, 5), gridspec_kw={"width_ratios": [1, 1]})
    for j, name in enumerate(STIFFNESS):
        mine = [r for r in rows if r["stiffness"] == name and r["band_misfit"] > 0 and r["df_misfit"] > 0]
        if mine:
            ax_score.scatter([r["band_misfit"] for r in mine], [r["df_misfit"] for r in mine], s=18, color=f"C{j}",
                             label=name)
    best = sorted(rows, key=lambda r: r["score"])[:8]
    for lo, hi in PAPER_BANDS:
        ax_bands.axvspan(lo, hi, color="0.85", zorder=0)
    for k, r in enumerate(best):
        for lo, hi in r["bands_I"]:
            ax_bands.plot([lo, max(hi, lo + 5)], [k, k], color="tab:blue", lw=4)
    ax_bands.set_yticks(range(len(best)))
    ax_bands.set_yticklabels([f"{r['stiffness']}, zeta_mesh {r['zeta_mesh']:g}, zeta {r['zeta']:g}, "
                              f"k x {r['k_scale']:g}" for r in best], fontsize=7)
    ax_bands.invert_yaxis()
    ax_bands.set_xlabel("mesh frequency [Hz]")
    ax_bands.set_title("bands of u1, case I, of the 8 best grid points (grey: paper)", fontsize=10)
    ax_score.set_xlabel("band misfit")
    ax_score.set_ylabel("dynamic-factor misfit")
    ax_score.set_xscale("log")
    ax_score.set_yscale("log")
    ax_score.grid(alpha=0.3, which="both")
    ax_score.legend(fontsize=8)
    ax_score.set_title("every grid point (zeta_mesh x zeta x k_mesh)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def options(parser) -> None:
    parser.add_argument("--rescore", action="store_true",
                        help="recompute the misfits of the grid in calibration.json without new runs")
    parser.add_argument("--workers", type=int, default=2, help="local Dask workers")


def table(rows: list[dict], count: int = 12) -> None:
    print(f"{'stiffness':>9} {'zeta_mesh':>9} {'zeta':>5} {'k x':>4} {'bands of u1, case I [Hz]':>34} "
          f"{'DF 550 I':>11} {'II':>5} {'DF 1155 I':>11} {'II':>5} {'bands':>6} {'DF':>6}")
    for r in sorted(rows, key=lambda r: r["score"])[:count]:
        bands = ", ".join(f"{lo:.0f}-{hi:.0f}" for lo, hi in r["bands_I"]) or "none"
        print(f"{r['stiffness']:>9} {r['zeta_mesh']:9.3f} {r['zeta']:5.3f} {r['k_scale']:4.2f} {bands:>34} "
              f"{r['df_I_550'][0]:5.2f}/{r['df_I_550'][1]:5.2f} {r['df_II_550'][0]:5.2f} "
              f"{r['df_I_1155'][0]:5.2f}/{r['df_I_1155'][1]:5.2f} {r['df_II_1155'][0]:5.2f} "
              f"{r['band_misfit']:6.3f} {r['df_misfit']:6.3f}")


def main() -> None:
    args = arguments(__doc__.splitlines()[0], calibrated=False, extra=options)
    path = args.out / "calibration.json"
    if args.rescore:
        saved = json.loads(path.read_text())
        rows = [score(r) for r in saved["grid"]]
        timing = saved.get("seconds", {})
    else:
        if args.quick:
            zm, zs, ks, models, (fmin, fmax, df) = (0.03, 0.05), (0.04,), (1.0,), ("sine",), (550.0, 2000.0, 5.0)
        else:
            zm, zs, ks = (0.02, 0.03, 0.04, 0.05, 0.06), (0.02, 0.04, 0.06), (0.8, 1.0, 1.2)
            models, (fmin, fmax, df) = ("sine", "square1", "square3"), (300.0, 3300.0, 5.0)
        rows, timing, start = [], {}, time.perf_counter()
        for name in models:
            found, seconds = evaluate(name, zm, zs, ks, fmin, fmax, df, args.overrides, args.workers)
            rows += found
            timing[name] = seconds
            print(f"{name}: {len(found)} grid points, maps of cases I/II {seconds['I']:.0f}/{seconds['II']:.0f} s, "
                  f"{time.perf_counter() - start:.0f} s in all", flush=True)
    table(rows)
    print(f"paper: bands {PAPER_BANDS}, DF {PAPER_DF}")
    best = {key: min(rows, key=lambda r: r[key]) for key in ("score", "band_misfit", "df_misfit")}
    for key, label in (("score", "mean of the two misfits"), ("band_misfit", "bands only"), ("df_misfit", "DFs only")):
        b = best[key]
        print(f"best, {label}: {b['stiffness']}, zeta_mesh {b['zeta_mesh']:g}, zeta {b['zeta']:g}, "
              f"k_mesh x {b['k_scale']:g} (band misfit {b['band_misfit']:.3f}, DF misfit {b['df_misfit']:.3f})")
    plot(rows, args.out / "calibration.png")
    write_json(path, {"grid": rows, "best": best["score"], "best_bands": best["band_misfit"],
                      "best_dynamic_factors": best["df_misfit"], "sensitivity": sensitivity(rows, best["score"]),
                      "seconds": timing, "settings": {"overrides": args.overrides}})


if __name__ == "__main__":
    main()
