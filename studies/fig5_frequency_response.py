"""Fig. 5: frequency response of u1, u3, z1 (case I, w = 0.08 mm, T = 100 N m, kappa = 0.2).

HB continuation with stability and folds, the period-doubled branches that shooting switches onto at
the period doublings, and up and down sweeps underneath.
"""

from __future__ import annotations

from common import arguments, frequency_range, write_json

from modelgen import load_model
from modelgen.analyses.hb import frequency_response
from modelgen.analyses.shooting import shooting_response
from modelgen.plots import plot_response
from modelgen.solvers.integrate import IntegrationSettings
from modelgen.analyses.sweep import frequency_grid, sweep_frequencies
from modelgen.records.results import response_data


def main() -> None:
    args = arguments(__doc__.splitlines()[0])
    fmin, fmax = frequency_range(args.quick)
    model = load_model("double-mesh-helical", {**args.overrides, "case": "I"})
    lo, hi = model.omega_from_hz(fmin), model.omega_from_hz(fmax)
    response = frequency_response(model, lo, hi)
    doubled = shooting_response(model, lo, hi)[1:]
    sweep = sweep_frequencies(model, frequency_grid(fmin, fmax, df=20 if args.quick else 10), "both",
                              IntegrationSettings(200, 20, 200))
    plot_response(response, args.out / "fig5_frequency_response.png", ["u1", "u3", "z1"], sweep=sweep,
                  extra=tuple(doubled))
    write_json(args.out / "fig5_frequency_response.json",
               {"hb": response_data(response), "period_doubled": [response_data(r) for r in doubled],
                "sweep_bands_u1_hz": sweep.bands("u1"), "hb_bands_hz": response.multivalued_bands()})
    print("fig5: folds " + ", ".join(f"{e.f_hz:.1f} Hz" for e in response.folds)
          + "; other bifurcations " + ", ".join(f"{e.kind} {e.f_hz:.1f} Hz" for e in response.bifurcations))
    print("fig5: HB multi-valued " + ", ".join(f"{a:.1f}-{b:.1f} Hz" for a, b in response.multivalued_bands())
          + "; sweeps differ " + ", ".join(f"{a:.0f}-{b:.0f} Hz" for a, b in sweep.bands("u1")))
    for r in doubled:
        print(f"fig5: period-{r.nu} branch {min(p.f_hz for p in r.points):.1f}-{max(p.f_hz for p in r.points):.1f} Hz, "
              f"folds " + ", ".join(f"{e.f_hz:.1f}" for e in r.folds) + f" ({r.status})")


if __name__ == "__main__":
    main()
