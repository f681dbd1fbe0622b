"""Jump points of the seed model: harmonic-balance folds against up and down sweeps (1300-1500 Hz).

Usage: python studies/hb_jumps_vs_sweeps.py [--df 2] [--harmonics 10] [--samples N]

Case I, zeta = 0.05, sine stiffness: the paper's first multi-valued region. The
sweep only sees stable solutions and jumps somewhere past each fold; the HB
branch gives the folds themselves and the unstable middle branch. Writes
studies/output/hb_jumps_vs_sweeps.png and .json and prints the comparison.
"""

from __future__ import annotations

import json

from common import arguments

from modelgen import load_model
from modelgen.analyses.hb import frequency_response
from modelgen.plots import plot_response
from modelgen.solvers.integrate import IntegrationSettings
from modelgen.analyses.sweep import frequency_grid, sweep_frequencies
from modelgen.records.results import response_data, sweep_data


def main() -> None:
    def options(parser):
        parser.add_argument("--df", type=float, default=2.0)
        parser.add_argument("--harmonics", type=int, default=10)
        parser.add_argument("--samples", type=int, default=None)

    args = arguments(__doc__.splitlines()[0], calibrated=False, extra=options, quick=False)
    out = args.out
    model = load_model("double-mesh-helical", {**args.overrides, "case": "I"})
    response = frequency_response(model, model.omega_from_hz(1300), model.omega_from_hz(1500),
                                  harmonics=args.harmonics, samples=args.samples)
    sweep = sweep_frequencies(model, frequency_grid(1300, 1500, df=args.df), "both", IntegrationSettings(300, 10, 200))
    plot_response(response, out / "hb_jumps_vs_sweeps.png", ["u1", "u3", "z1"], sweep=sweep)
    folds = sorted(e.f_hz for e in response.folds)
    jumps = [j for j in sweep.jumps if j.coordinate == "u1"]
    print(f"HB (H = {response.harmonics}, N = {response.samples}): {response.status}; folds at "
          + ", ".join(f"{f:.2f} Hz" for f in folds))
    for jump in jumps:
        print(f"sweep {jump.direction:>4}: jump between {jump.f_from_hz:.1f} and {jump.f_to_hz:.1f} Hz")
    verdict = {}
    up = [j for j in jumps if j.direction == "up"]
    down = [j for j in jumps if j.direction == "down"]
    if len(folds) == 2 and up and down:
        verdict = {
            "up_jump_after_upper_fold": min(up[0].f_from_hz, up[0].f_to_hz) - args.df <= folds[1] <= max(up[0].f_from_hz, up[0].f_to_hz),
            "down_jump_before_lower_fold": folds[0] <= max(down[0].f_from_hz, down[0].f_to_hz),
        }
        print("folds bracket the jumps:", verdict)
    data = {"hb": response_data(response), "sweep": sweep_data(sweep), "verdict": verdict}
    (out / "hb_jumps_vs_sweeps.json").write_text(json.dumps(data, indent=2))


if __name__ == "__main__":
    main()
