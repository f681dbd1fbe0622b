"""Fig. 9: dynamic factors of both meshes, cases I and II, at 550 Hz and 1155 Hz."""

from __future__ import annotations

from common import arguments, write_json

from modelgen import load_model
from modelgen.plots import plot_load_sharing
from modelgen.response import IntegrationSettings, simulate

PAPER = {("I", 550.0): (1.63, 0.98), ("I", 1155.0): (8.1, 7.83), ("II", 550.0): (1.32, 1.32), ("II", 1155.0): (8.2, 8.2)}


def main() -> None:
    args = arguments(__doc__.splitlines()[0])
    results, rows = {}, []
    for case in ("I", "II"):
        model = load_model("double-mesh-helical", {"case": case})
        for f in (550.0, 1155.0):
            result = simulate(model, f, settings=IntegrationSettings(300, 10, 200))
            results[(case, f)] = (result, model.casadi)
            ours = tuple(m.dynamic_factor_max for m in result.summary.meshes)
            rows.append({"case": case, "f_hz": f, "paper": PAPER[(case, f)], "ours": ours,
                         "regimes": [m.regime for m in result.summary.meshes]})
            print(f"fig9 case {case} {f:g} Hz: DF ours {ours[0]:.3f} / {ours[1]:.3f}, "
                  f"paper {PAPER[(case, f)][0]} / {PAPER[(case, f)][1]}")
    plot_load_sharing(results, args.out / "fig9_dynamic_factors.png")
    write_json(args.out / "fig9.json", rows)


if __name__ == "__main__":
    main()
