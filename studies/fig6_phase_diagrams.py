"""Fig. 6: phase diagrams at 550 Hz and 1155 Hz (case I), from the static start and, at 1155 Hz, from the upper branch.

The paper's 1155 Hz lies in its multi-valued band; with our defaults the band is 1384-1436 Hz, so the
second row starts on the large-amplitude branch found by a down sweep to show the separated motion too.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from common import arguments, write_json

from modelgen import load_model
from modelgen.response import IntegrationSettings, frequency_grid, simulate, sweep_frequencies


def main() -> None:
    args = arguments(__doc__.splitlines()[0])
    model = load_model("double-mesh-helical", {"case": "I"})
    settings = IntegrationSettings(300, 5, 400)
    runs = {"550 Hz": simulate(model, 550.0, settings=settings), "1155 Hz": simulate(model, 1155.0, settings=settings)}
    # Upper branch: sweep down from 1500 Hz to 1390 Hz and start from its last state.
    down = sweep_frequencies(model, frequency_grid(1390, 1500, df=10), "down", IntegrationSettings(200, 2, 200))
    upper_state = down.branches[0].points[-1].poincare[-1]
    runs["1390 Hz, upper branch"] = simulate(model, 1390.0, settings=settings, state=upper_state)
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
                          "z1_z2_correlation": float(np.corrcoef(Y[:, names.index("z1")], Y[:, names.index("z2")])[0, 1])}
    fig.tight_layout()
    fig.savefig(args.out / "fig6_phase_diagrams.png", dpi=130)
    write_json(args.out / "fig6_phase_diagrams.json", summary)
    for label, s in summary.items():
        print(f"fig6 {label}: {s['regimes']}, DF {s['dynamic_factor_max']}, corr(z1, z2) = {s['z1_z2_correlation']:.3f}")


if __name__ == "__main__":
    main()
