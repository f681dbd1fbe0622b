"""Where the jumps live: the seed model's boundary in (frequency, kappa) and (frequency, zeta), cases I and II.

Usage: python studies/boundary_maps.py [--quick] [--workers 2]

For each case and parameter: the fold and period-doubling curves traced through their cusps and tongue tips
(`modelgen boundary`, harmonic balance for the folds, shooting for the period doublings), and on the same
axes the brute-force picture of a parameter map on Dask (`modelgen map --method sweep`: up and down sweeps
at every grid value; bars where the two sweeps settle on different motions). Writes
studies/output/boundary_maps.png and .json. Defaults of the seed model (Table 1, zeta 0.05, sine stiffness),
not the calibrated set, so that both parameters start inside their ranges.
"""

from __future__ import annotations

import time

import numpy as np
from common import arguments, write_json

import matplotlib.pyplot as plt
from modelgen import load_model
from modelgen.analyses.boundary import boundary
from modelgen.analyses.maps import GridAxis, MapSettings, parameter_map
from modelgen.records.results import boundary_data

STUDIES = {"kappa": (0.1, 0.3), "zeta": (0.02, 0.08)}


def options(parser) -> None:
    parser.add_argument("--workers", type=int, default=2)


def main() -> None:
    args = arguments(__doc__.splitlines()[0], calibrated=False, extra=options)
    fmin, fmax = (1200.0, 1700.0) if args.quick else (1000.0, 3400.0)
    count, df = (5, 10.0) if args.quick else (9, 10.0)
    fig, panels = plt.subplots(2, 2, figsize=(13, 9), squeeze=False)
    data = {}
    for row, case in enumerate(("I", "II")):
        model = load_model("double-mesh-helical", {**args.overrides, "case": case})
        for col, (name, (lo, hi)) in enumerate(STUDIES.items()):
            start = time.perf_counter()
            traced = boundary(model, name, lo, hi, model.omega_from_hz(fmin), model.omega_from_hz(fmax))
            t_boundary = time.perf_counter() - start
            axis = GridAxis(name, tuple(np.linspace(lo, hi, count)))
            settings = MapSettings(fmin, fmax, method="sweep", df=df, settle_periods=200, record_periods=4)
            brute = parameter_map("double-mesh-helical", [axis], settings, {**args.overrides, "case": case},
                                  workers=args.workers)
            ax = panels[row, col]
            grid = traced.grid(201)
            for kind, style in (("fold", dict(color="tab:blue", alpha=0.22)),
                                ("period-doubling", dict(facecolor="none", edgecolor="tab:purple", hatch="//",
                                                         lw=0))):
                bands = [traced.bands_at(q, kind) for q in grid]
                for k in range(max((len(b) for b in bands), default=0)):
                    b_lo = np.array([b[k][0] if len(b) > k else np.nan for b in bands])
                    b_hi = np.array([b[k][1] if len(b) > k else np.nan for b in bands])
                    ax.fill_betweenx(grid, b_lo, b_hi, where=np.isfinite(b_lo), **style,
                                     label=("traced: multi-valued" if kind == "fold" else "traced: period-doubled")
                                     if k == 0 else None)
            for curve in traced.curves:
                second = curve.kind == "fold" and curve.period > 1
                ax.plot([p.f_hz for p in curve.points], [p.value for p in curve.points],
                        color="tab:orange" if second else "tab:blue" if curve.kind == "fold" else "tab:purple",
                        ls="-." if second else "-" if curve.kind == "fold" else "--", lw=1.3,
                        label="fold of the period-2 branch" if second else None)
            for turn in traced.cusps + traced.tongue_tips:
                ax.plot(turn.f_hz, turn.value, "o" if turn.kind == "cusp" else "s", mfc="none", color="k", ms=7)
            step = (hi - lo) / (count - 1)
            for record in brute.records:
                q = axis.values[record["index"][0]]
                for b_lo, b_hi in record.get("bands_hz", []):
                    ax.plot([b_lo, b_hi], [q, q], color="tab:red", lw=3, alpha=0.8, solid_capstyle="butt",
                            label="sweeps differ (map)" if q == axis.values[0] or not ax.get_legend_handles_labels()
                            else None)
            ax.set_xlim(fmin, fmax)
            ax.set_ylim(lo - 0.3 * step, hi + 0.3 * step)
            ax.set_xlabel("mesh frequency [Hz]")
            ax.set_ylabel(name)
            ax.set_title(f"case {case}: ({name}); boundary {t_boundary:.0f} s, map of {count} sweeps "
                         f"{brute.seconds:.0f} s", fontsize=10)
            ax.grid(alpha=0.3)
            handles, labels = ax.get_legend_handles_labels()
            unique = dict(zip(labels, handles))
            ax.legend(unique.values(), unique.keys(), fontsize=7, loc="upper right")
            data[f"{case} {name}"] = {
                "boundary": {k: v for k, v in boundary_data(traced).items() if k != "start_response"},
                "boundary_seconds": t_boundary, "map_seconds": brute.seconds,
                "map": [{name: axis.values[r["index"][0]], "bands_hz": r.get("bands_hz", []), "status": r["status"]}
                        for r in brute.records],
            }
            cusps = ", ".join(f"{t.f_hz:.1f} Hz at {name} = {t.value:.5g}" for t in traced.cusps) or "none"
            tips = ", ".join(f"{t.f_hz:.1f} Hz at {name} = {t.value:.5g}" for t in traced.tongue_tips) or "none"
            print(f"case {case}, {name}: {len(traced.curves)} curves in {t_boundary:.1f} s; cusps {cusps}; "
                  f"tongue tips {tips}; map of {count} sweeps {brute.seconds:.1f} s", flush=True)
    fig.tight_layout()
    fig.savefig(args.out / "boundary_maps.png", dpi=120)
    plt.close(fig)
    write_json(args.out / "boundary_maps.json", data)


if __name__ == "__main__":
    main()
