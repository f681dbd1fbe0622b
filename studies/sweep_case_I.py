"""Frequency response of the seed model (case I) by up and down sweeps, in the style of the paper's Fig. 5.

Usage: python studies/sweep_case_I.py [--df 10] [--out studies/output]

Writes sweep_case_I.png, .csv and .json with the detected jumps. Uses only the
public API: modelgen.load_model, modelgen.analyses.sweep.sweep_frequencies.
"""

from __future__ import annotations

from common import arguments

from modelgen import load_model
from modelgen.plots import plot_sweep
from modelgen.process.progress import ProgressBar
from modelgen.solvers.integrate import IntegrationSettings
from modelgen.analyses.sweep import frequency_grid, sweep_frequencies
from modelgen.records.results import write_sweep


def main() -> None:
    args = arguments(__doc__.splitlines()[0], calibrated=False, quick=False,
                     extra=lambda parser: parser.add_argument("--df", type=float, default=10.0))
    out = args.out
    model = load_model("double-mesh-helical", {**args.overrides, "case": "I"})
    grid = frequency_grid(300, 3300, df=args.df)
    result = sweep_frequencies(model, grid, "both", IntegrationSettings(200, 20, 200), progress=ProgressBar("sweep up"))
    for suffix in (".csv", ".json"):
        write_sweep(result, out / f"sweep_case_I{suffix}")
    plot_sweep(result, out / "sweep_case_I.png", ["u1", "u3", "z1"], "amplitude")
    for jump in result.jumps:
        if jump.coordinate == "u1":
            print(f"jump ({jump.direction}) in u1: {jump.f_from_hz:.0f} -> {jump.f_to_hz:.0f} Hz, "
                  f"amplitude/w {jump.amplitude_from:.4f} -> {jump.amplitude_to:.4f}")


if __name__ == "__main__":
    main()
