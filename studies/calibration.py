"""Calibration: which damping ratio and stiffness model come closest to the paper's reported numbers?

The paper reports multi-valued bands of u1 at about 1125-1730 Hz and 2610-2750 Hz and maximum dynamic
factors at 550 Hz of 1.63 / 0.98 (case I) and 1.32 (case II). For each (zeta, stiffness model) of the grid
the script finds the HB folds (300-3300 Hz) and the 550 Hz dynamic factors and prints them beside the
paper's values with a relative misfit of the dynamic factors.
"""

from __future__ import annotations

import numpy as np
from common import arguments, write_json

from modelgen import load_model
from modelgen.harmonic import frequency_response
from modelgen.response import IntegrationSettings, omega_from_hz, simulate

PAPER_DF = (1.63, 0.98, 1.32)


def main() -> None:
    args = arguments(__doc__.splitlines()[0])
    zetas = (0.02, 0.05) if args.quick else (0.01, 0.02, 0.03, 0.05)
    stiffness = (("sine", 1), ("square", 3))
    rows = []
    print(f"{'zeta':>5} {'stiffness':>9} {'folds [Hz]':>40} {'DF I m1':>8} {'DF I m2':>8} {'DF II':>6} {'DF misfit':>9}")
    for zeta in zetas:
        for kind, terms in stiffness:
            overrides = {"zeta": zeta, "stiffness": kind, "n_fourier": terms}
            model = load_model("double-mesh-helical", {**overrides, "case": "I"})
            response = frequency_response(model, omega_from_hz(model, 300), omega_from_hz(model, 3300))
            folds = sorted(round(e.f_hz, 1) for e in response.folds)
            settings = IntegrationSettings(300, 10, 400)
            case_1 = simulate(model, 550.0, settings=settings).summary.meshes
            case_2 = simulate(load_model("double-mesh-helical", {**overrides, "case": "II"}), 550.0,
                              settings=settings).summary.meshes
            ours = (case_1[0].dynamic_factor_max, case_1[1].dynamic_factor_max, case_2[0].dynamic_factor_max)
            misfit = float(np.sqrt(np.mean([(o / p - 1) ** 2 for o, p in zip(ours, PAPER_DF)])))
            rows.append({"zeta": zeta, "stiffness": f"{kind}{terms}", "folds_hz": folds, "status": response.status,
                         "df_550": ours, "df_misfit": misfit})
            print(f"{zeta:5.2f} {kind + str(terms):>9} {str(folds):>40} {ours[0]:8.3f} {ours[1]:8.3f} {ours[2]:6.3f} "
                  f"{100 * misfit:8.1f}%", flush=True)
    print(f"paper: bands 1125-1730 and 2610-2750 Hz, DF {PAPER_DF}")
    write_json(args.out / "calibration.json", rows)


if __name__ == "__main__":
    main()
