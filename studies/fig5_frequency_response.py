"""Fig. 5: frequency response of u1, u3, z1 (case I, w = 0.08 mm, T = 100 N m, kappa = 0.2).

HB continuation with stability and folds, overlaid on up and down sweeps.
"""

from __future__ import annotations

from common import arguments, frequency_range, write_json

from modelgen import load_model
from modelgen.harmonic import frequency_response
from modelgen.plots import plot_response
from modelgen.response import IntegrationSettings, frequency_grid, omega_from_hz, sweep_frequencies
from modelgen.results import response_data


def main() -> None:
    args = arguments(__doc__.splitlines()[0])
    fmin, fmax = frequency_range(args.quick)
    model = load_model("double-mesh-helical", {"case": "I"})
    response = frequency_response(model, omega_from_hz(model, fmin), omega_from_hz(model, fmax))
    sweep = sweep_frequencies(model, frequency_grid(fmin, fmax, df=20 if args.quick else 10), "both",
                              IntegrationSettings(200, 20, 200))
    plot_response(response, args.out / "fig5_frequency_response.png", ["u1", "u3", "z1"], sweep=sweep)
    write_json(args.out / "fig5_frequency_response.json", response_data(response))
    print("fig5: folds " + ", ".join(f"{e.f_hz:.1f} Hz" for e in response.folds)
          + "; other bifurcations " + ", ".join(f"{e.kind} {e.f_hz:.1f} Hz" for e in response.bifurcations))


if __name__ == "__main__":
    main()
