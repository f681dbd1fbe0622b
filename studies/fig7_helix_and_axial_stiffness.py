"""Fig. 7: influence of (a) the helix angle and (b) the axial stiffness on the frequency response (case I)."""

from __future__ import annotations

from common import arguments, band_table, branch, fold_table, frequency_range, plot_variations, write_json


def main() -> None:
    args = arguments(__doc__.splitlines()[0])
    fmin, fmax = frequency_range(args.quick)
    helix = {f"beta = {b:g} deg": branch({**args.overrides, "beta_deg": b}, fmin, fmax) for b in (10, 15, 20)}
    axial = {f"k_z = {k:g} N/m": branch({**args.overrides, "k_axial": k}, fmin, fmax) for k in (5e8, 1e9, 2e9)}
    plot_variations(helix, "Fig. 7a: helix angle", args.out / "fig7a_helix_angle.png")
    plot_variations(axial, "Fig. 7b: axial stiffness", args.out / "fig7b_axial_stiffness.png")
    data = {"helix_folds_hz": fold_table(helix), "axial_folds_hz": fold_table(axial),
            "helix_bands_hz": band_table(helix), "axial_bands_hz": band_table(axial)}
    write_json(args.out / "fig7.json", data)
    print("fig7 folds:", data)


if __name__ == "__main__":
    main()
