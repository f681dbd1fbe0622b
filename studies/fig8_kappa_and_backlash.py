"""Fig. 8: influence of (a) the TVS coefficient kappa and (b) the backlash on the frequency response (case I)."""

from __future__ import annotations

from common import arguments, band_table, branch, fold_table, frequency_range, plot_variations, write_json


def main() -> None:
    args = arguments(__doc__.splitlines()[0])
    fmin, fmax = frequency_range(args.quick)
    kappa = {f"kappa = {k:g}": branch({**args.overrides, "kappa": k}, fmin, fmax) for k in (0.1, 0.2, 0.3)}
    backlash = {f"w = {w * 1e3:g} mm": branch({**args.overrides, "w": w}, fmin, fmax) for w in (0.04e-3, 0.08e-3, 0.16e-3)}
    plot_variations(kappa, "Fig. 8a: TVS coefficient", args.out / "fig8a_kappa.png")
    plot_variations(backlash, "Fig. 8b: half backlash (amplitude over each run's own w)", args.out / "fig8b_backlash.png")
    data = {"kappa_folds_hz": fold_table(kappa), "backlash_folds_hz": fold_table(backlash),
            "kappa_bands_hz": band_table(kappa), "backlash_bands_hz": band_table(backlash),
            # the linear region: u1 amplitude / w at the lowest frequency of each branch
            "kappa_u1_amplitude_at_fmin": {k: r.points[0].coordinates["u1"]["amplitude"] for k, r in kappa.items()},
            "fmin_hz": fmin}
    write_json(args.out / "fig8.json", data)
    print("fig8 folds:", data)


if __name__ == "__main__":
    main()
