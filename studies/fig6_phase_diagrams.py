"""Fig. 6: phase diagrams at 550 Hz and 1155 Hz (case I).

550 Hz lies in the linear region, 1155 Hz in the paper's multi-valued band: there the motion is shown
both from the static start and on the branch a down sweep arrives on (the paper's Fig. 6b).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from common import arguments, down_sweep_state, write_json

from modelgen import load_model
from modelgen.solvers.integrate import IntegrationSettings
from modelgen.analyses.steady import simulate


def main() -> None:
    args = arguments(__doc__.splitlines()[0])
    model = load_model("double-mesh-helical", {**args.overrides, "case": "I"})
    settings = IntegrationSettings(300, 5, 400)
    runs = {"550 Hz": simulate(model, 550.0, settings=settings),
            "1155 Hz, static start": simulate(model, 1155.0, settings=settings),
            "1155 Hz, after a down sweep": simulate(model, 1155.0, settings=settings,
                                                    state=down_sweep_state(model, 1155.0))}
    names = [o.name for o in model.casadi.outputs]
    fig, axes = plt.subplots(len(runs), 3, figsize=(13, 3.4 * len(runs)))
    summary = {}
    for row, (label, result) in zip(axes, runs.items()):
        Y, L, wh = result.trajectory.outputs, result.length_scale, result.omega_h
        for ax, group in zip(row, (("u1", "u2"), ("u3", "u4"), ("z1", "z2"))):
            for name in group:
                i, j = names.index(name), names.index(f"{name}_dot")
                ax.plot(Y[:, i] / L, Y[:, j] / (L * wh), lw=0.8, label=name)
            ax.set_title(f"{label}: {' and '.join(group)}", fontsize=9)
            ax.set_xlabel("displacement / w")
            ax.set_ylabel("velocity / (w omega_h)")
            ax.legend(fontsize=8)
        summary[label] = {"regimes": {m.name: m.regime for m in result.summary.meshes},
                          "dynamic_factor_max": {m.name: m.dynamic_factor_max for m in result.summary.meshes},
                          "periodicity": result.summary.periodicity,
                          "u3_amplitude": float(np.ptp(Y[:, names.index("u3")]) / (2 * L)),
                          "z1_changes_sign": bool(np.ptp(np.sign(Y[:, names.index("z1")])) > 0),
                          "z1_z2_correlation": float(np.corrcoef(Y[:, names.index("z1")], Y[:, names.index("z2")])[0, 1])}
    fig.suptitle(f"Fig. 6: phase diagrams, case I ({model.name}; {args.overrides or 'defaults'})", fontsize=10)
    fig.tight_layout()
    fig.savefig(args.out / "fig6_phase_diagrams.png", dpi=130)
    write_json(args.out / "fig6_phase_diagrams.json", summary)
    for label, s in summary.items():
        print(f"fig6 {label}: {s['regimes']}, DF {s['dynamic_factor_max']}, {s['periodicity']}, "
              f"u3 amplitude/w {s['u3_amplitude']:.3g}, z1 changes sign: {s['z1_changes_sign']}, "
              f"corr(z1, z2) = {s['z1_z2_correlation']:.3f}")


if __name__ == "__main__":
    main()
