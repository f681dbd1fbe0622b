"""Calibration: which damping ratio and stiffness model come closest to the paper's reported numbers?

Targets (Section 4 of the paper): the multi-valued bands of u1 in case I, about 1125-1730 Hz and
2610-2750 Hz, seen by up/down RK4 sweeps as in the paper; the maximum dynamic factors at 550 Hz
(case I 1.63 / 0.98, case II 1.32) and at 1155 Hz (case I 8.1 / 7.83, case II 8.2).

For every (zeta, stiffness model) of the grid: up and down sweeps of cases I and II, the bands of u1
where the two sweeps differ, the dynamic factors at 550 Hz from the static equilibrium and at 1155 Hz
on each sweep's branch (the larger is the 'maximum'). Two misfits: the band misfit is the measure of
the symmetric difference between our bands and the paper's divided by the measure of the paper's
bands (0 = identical, 1 = disjoint and as wide); the DF misfit is the RMS of the relative errors of the
six dynamic factors. The score is their mean.
"""

from __future__ import annotations

import json
import time

import numpy as np
from common import arguments, write_json

import matplotlib.pyplot as plt
from modelgen import load_model
from modelgen.solvers.integrate import IntegrationSettings
from modelgen.analyses.steady import simulate
from modelgen.analyses.sweep import frequency_grid, sweep_frequencies

PAPER_BANDS = ((1125.0, 1730.0), (2610.0, 2750.0))
PAPER_DF = {"I 550": (1.63, 0.98), "II 550": (1.32,), "I 1155": (8.1, 7.83), "II 1155": (8.2,)}
SWEEP = IntegrationSettings(settle_periods=200, record_periods=10, steps_per_period=200)
POINT = IntegrationSettings(settle_periods=300, record_periods=10, steps_per_period=200)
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


def evaluate(zeta: float, stiffness: str, fmin: float, fmax: float, df: float, overrides: dict) -> dict:
    kind, terms = STIFFNESS[stiffness]
    grid = frequency_grid(fmin, fmax, df=df)
    row: dict = {"zeta": zeta, "stiffness": stiffness}
    for case in ("I", "II"):
        model = load_model("double-mesh-helical", {**overrides, "zeta": zeta, "stiffness": kind,
                                                  "n_fourier": terms, "case": case})
        sweep = sweep_frequencies(model, grid, "both", SWEEP)
        row[f"bands_{case}"] = [list(b) for b in sweep.bands("u1")]
        at_550 = simulate(model, 550.0, settings=POINT).summary.meshes
        row[f"df_{case}_550"] = [m.dynamic_factor_max for m in at_550]
        on_branches = {}
        for direction in ("up", "down"):
            meshes = simulate(model, 1155.0, settings=POINT, state=sweep.state_at(direction, 1155.0)).summary.meshes
            on_branches[direction] = {"df": [m.dynamic_factor_max for m in meshes], "regime": [m.regime for m in meshes]}
        row[f"df_{case}_1155_branches"] = on_branches
        row[f"df_{case}_1155"] = list(np.max([b["df"] for b in on_branches.values()], axis=0))
    return score(row)


def sensitivity(rows: list[dict], best: dict) -> dict:
    """Change of each target quantity per +0.01 in zeta around the best fit (same stiffness model)."""
    same = sorted((r for r in rows if r["stiffness"] == best["stiffness"]), key=lambda r: r["zeta"])
    i = next(k for k, r in enumerate(same) if r["zeta"] == best["zeta"])
    lo, hi = same[max(i - 1, 0)], same[min(i + 1, len(same) - 1)]
    if lo is hi:
        return {}
    dz = (hi["zeta"] - lo["zeta"]) / 0.01
    keys = ("df_I_550", "df_II_550", "df_I_1155", "df_II_1155")
    result = {k: [(b - a) / dz for a, b in zip(lo[k], hi[k])] for k in keys}
    result["band_misfit"] = (hi["band_misfit"] - lo["band_misfit"]) / dz
    result["df_misfit"] = (hi["df_misfit"] - lo["df_misfit"]) / dz
    result["between"] = [lo["zeta"], hi["zeta"]]
    return result


def plot(rows: list[dict], zetas, path) -> None:
    """Bands against zeta beside the paper's, the dynamic factors against zeta, and both misfits."""
    fig, (ax_bands, ax_df, ax_score) = plt.subplots(1, 3, figsize=(17, 4.8), gridspec_kw={"width_ratios": [3, 2, 2]})
    names = list(STIFFNESS)
    width = 0.8 * min(np.diff(zetas)) if len(zetas) > 1 else 0.01
    for lo, hi in PAPER_BANDS:
        ax_bands.axhspan(lo, hi, color="0.85", zorder=0)
    for j, name in enumerate(names):
        offset = (j - (len(names) - 1) / 2) * width / len(names)
        mine = sorted((r for r in rows if r["stiffness"] == name), key=lambda r: r["zeta"])
        for k, r in enumerate(mine):
            for i, (lo, hi) in enumerate(r["bands_I"]):
                ax_bands.plot([r["zeta"] + offset] * 2, [lo, max(hi, lo + 5)], color=f"C{j}", lw=3,
                              label=name if k == 0 and i == 0 else None)
        z = [r["zeta"] for r in mine]
        ax_df.plot(z, [r["df_I_550"][0] for r in mine], "o-", color=f"C{j}", label=f"{name}, 550 Hz")
        ax_df.plot(z, [r["df_I_1155"][0] for r in mine], "s--", color=f"C{j}", label=f"{name}, 1155 Hz")
        ax_score.plot(z, [r["band_misfit"] for r in mine], "o-", color=f"C{j}", label=f"{name} bands")
        ax_score.plot(z, [r["df_misfit"] for r in mine], "s--", color=f"C{j}", label=f"{name} DF")
    ax_bands.set_xlim(min(zetas) - width, max(zetas) + width)
    ax_bands.set_ylabel("mesh frequency [Hz]")
    ax_bands.set_title("multi-valued bands of u1, case I (up/down sweeps); grey: paper", fontsize=10)
    for value in (PAPER_DF["I 550"][0], PAPER_DF["I 1155"][0]):
        ax_df.axhline(value, color="0.5", lw=1, ls=":")
    ax_df.set_ylabel("dynamic factor, case I mesh 1")
    ax_df.set_yscale("log")
    ax_df.set_title("maximum DF, case I mesh 1; dotted: paper (1.63, 8.1)", fontsize=10)
    ax_score.set_ylabel("misfit")
    ax_score.set_yscale("log")
    ax_score.set_title("band misfit (solid) and DF misfit (dashed)", fontsize=10)
    for ax in (ax_bands, ax_df, ax_score):
        ax.set_xlabel("damping ratio zeta")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def rescore_option(parser) -> None:
    parser.add_argument("--rescore", action="store_true",
                        help="recompute the misfits of the grid in calibration.json without new runs")


def table(rows: list[dict]) -> None:
    print(f"{'zeta':>6} {'stiffness':>9} {'bands of u1, case I [Hz]':>34} {'DF 550 I':>11} {'II':>5} "
          f"{'DF 1155 I':>11} {'II':>5} {'bands':>6} {'DF':>6}")
    for r in rows:
        bands = ", ".join(f"{lo:.0f}-{hi:.0f}" for lo, hi in r["bands_I"]) or "none"
        print(f"{r['zeta']:6.3f} {r['stiffness']:>9} {bands:>34} {r['df_I_550'][0]:5.2f}/{r['df_I_550'][1]:5.2f} "
              f"{r['df_II_550'][0]:5.2f} {r['df_I_1155'][0]:5.2f}/{r['df_I_1155'][1]:5.2f} {r['df_II_1155'][0]:5.2f} "
              f"{r['band_misfit']:6.3f} {r['df_misfit']:6.3f}")


def main() -> None:
    args = arguments(__doc__.splitlines()[0], calibrated=False, extra=rescore_option)
    path = args.out / "calibration.json"
    if args.rescore:
        saved = json.loads(path.read_text())
        rows, (fmin, fmax, df) = [score(r) for r in saved["grid"]], saved["settings"]["sweep"]
        zetas = sorted({r["zeta"] for r in rows})
    else:
        if args.quick:
            zetas, models, (fmin, fmax, df) = (0.03, 0.05), ("sine", "square3"), (900.0, 3300.0, 10.0)
        else:
            zetas, models = (0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05, 0.06, 0.08, 0.1), tuple(STIFFNESS)
            fmin, fmax, df = 300.0, 3300.0, 5.0
        combos = [(z, m) for m in models for z in zetas]
        rows, start = [], time.perf_counter()
        for k, (zeta, name) in enumerate(combos, 1):
            rows.append(evaluate(zeta, name, fmin, fmax, df, args.overrides))
            print(f"[{k}/{len(combos)}] zeta {zeta:g} {name}: bands {rows[-1]['bands_I']}, "
                  f"{time.perf_counter() - start:.0f} s", flush=True)
    table(rows)
    print(f"paper: bands {PAPER_BANDS}, DF {PAPER_DF}")
    best = {key: min(rows, key=lambda r: r[key]) for key in ("score", "band_misfit", "df_misfit")}
    for key, label in (("score", "mean of the two misfits"), ("band_misfit", "bands only"), ("df_misfit", "DFs only")):
        b = best[key]
        print(f"best, {label}: zeta {b['zeta']:g}, {b['stiffness']} (band misfit {b['band_misfit']:.3f}, "
              f"DF misfit {b['df_misfit']:.3f})")
    plot(rows, zetas, args.out / "calibration.png")
    write_json(path, {"grid": rows, "best": best["score"], "best_bands": best["band_misfit"],
                      "best_dynamic_factors": best["df_misfit"], "sensitivity": sensitivity(rows, best["score"]),
                      "settings": {"sweep": [fmin, fmax, df], "overrides": args.overrides}})


if __name__ == "__main__":
    main()
