"""Fig. 9: dynamic factors of both meshes, cases I and II, at 550 Hz and 1155 Hz.

At each frequency the motion is computed from the static start and from the branch a down sweep arrives
on; the figure shows the one with the larger dynamic factor (the paper reports maxima), the JSON both.
"""

from __future__ import annotations

from common import arguments, down_sweep_state, write_json

from modelgen import load_model
from modelgen.plots import plot_load_sharing
from modelgen.solvers.integrate import IntegrationSettings
from modelgen.analyses.steady import simulate

PAPER = {("I", 550.0): (1.63, 0.98), ("I", 1155.0): (8.1, 7.83), ("II", 550.0): (1.32, 1.32), ("II", 1155.0): (8.2, 8.2)}


def main() -> None:
    args = arguments(__doc__.splitlines()[0])
    settings = IntegrationSettings(300, 10, 200)
    results, rows = {}, []
    for case in ("I", "II"):
        model = load_model("double-mesh-helical", {**args.overrides, "case": case})
        for f in (550.0, 1155.0):
            starts = {"static start": simulate(model, f, settings=settings),
                      "after a down sweep": simulate(model, f, settings=settings, state=down_sweep_state(model, f))}
            label, result = max(starts.items(), key=lambda kv: max(m.dynamic_factor_max for m in kv[1].summary.meshes))
            results[(case, f)] = (result, model.casadi)
            ours = tuple(m.dynamic_factor_max for m in result.summary.meshes)
            rows.append({"case": case, "f_hz": f, "paper": PAPER[(case, f)], "ours": ours, "shown": label,
                         "regimes": [m.regime for m in result.summary.meshes],
                         "starts": {k: {"dynamic_factor_max": [m.dynamic_factor_max for m in r.summary.meshes],
                                        "regimes": [m.regime for m in r.summary.meshes]} for k, r in starts.items()}})
            print(f"fig9 case {case} {f:g} Hz: DF ours {ours[0]:.3f} / {ours[1]:.3f} ({label}), "
                  f"paper {PAPER[(case, f)][0]} / {PAPER[(case, f)][1]}")
    plot_load_sharing(results, args.out / "fig9_dynamic_factors.png")
    write_json(args.out / "fig9.json", rows)


if __name__ == "__main__":
    main()
