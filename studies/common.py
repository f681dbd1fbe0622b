"""Shared bits of the study scripts: output folder, quick mode, HB branches over parameter variations."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from modelgen import load_model  # noqa: E402
from modelgen.params import load_parameter_file, parse_assignments  # noqa: E402
from modelgen.analyses.hb import frequency_response  # noqa: E402
from modelgen.solvers.integrate import IntegrationSettings  # noqa: E402
from modelgen.analyses.sweep import frequency_grid, sweep_frequencies  # noqa: E402

OUT = Path(__file__).resolve().parent / "output"
# Damping ratio and stiffness model fitted by calibration.py (studies/README.md, "Calibration"); the figure
# scripts start from them. The same file works on the command line: modelgen ... --params studies/calibrated.toml
CALIBRATED = load_parameter_file(Path(__file__).resolve().parent / "calibrated.toml")


def arguments(description: str, calibrated: bool = True, extra=None, quick: bool = True) -> argparse.Namespace:
    """Command line of a study: --quick, --out, and --set NAME=VALUE on top of the calibrated parameters.

    ``extra(parser)`` adds a script's own options; ``calibrated=False`` starts from the model defaults and
    ``quick=False`` leaves out --quick for a script without a quick mode.
    """
    parser = argparse.ArgumentParser(description=description)
    if extra is not None:
        extra(parser)
    if quick:
        parser.add_argument("--quick", action="store_true", help="narrower ranges and coarser steps")
    parser.add_argument("--out", default=str(OUT))
    parser.add_argument("--set", dest="assignments", action="append", default=[], metavar="NAME=VALUE",
                        help="change a parameter of the seed model (repeatable)")
    args = parser.parse_args()
    args.out = Path(args.out)
    args.out.mkdir(parents=True, exist_ok=True)
    args.overrides = {**(CALIBRATED if calibrated else {}), **parse_assignments(args.assignments)}
    return args


def frequency_range(quick: bool) -> tuple[float, float]:
    return (1000.0, 2000.0) if quick else (300.0, 3300.0)


def branch(overrides: dict, fmin: float, fmax: float):
    """HB frequency response (H = 10, N = 256) of the seed model with some parameters changed."""
    model = load_model("double-mesh-helical", overrides)
    return frequency_response(model, model.omega_from_hz(fmin), model.omega_from_hz(fmax))


def down_sweep_state(model, f_hz: float, f_start: float = 1500.0):
    """State on the branch a down sweep (5 Hz steps from f_start) reaches at f_hz (the large-amplitude branch)."""
    sweep = sweep_frequencies(model, frequency_grid(f_hz, f_start, df=5.0), "down", IntegrationSettings(200, 2, 200))
    return sweep.state_at("down", f_hz)


def plot_variations(responses: dict, title: str, path: Path, coordinates=("u1", "u3", "z1")) -> None:
    """One panel per coordinate, one line per parameter value; unstable parts dashed, folds circled."""
    fig, axes = plt.subplots(len(coordinates), 1, figsize=(9, 2.8 * len(coordinates)), sharex=True)
    for label, response in responses.items():
        for ax, name in zip(axes, coordinates):
            f = [pt.f_hz for pt in response.points]
            a = [pt.coordinates[name]["amplitude"] for pt in response.points]
            line, = ax.plot(f, a, lw=1.2, label=label)
            unstable = [i for i, pt in enumerate(response.points) if pt.stable is False]
            if unstable:
                ax.plot([f[i] for i in unstable], [a[i] for i in unstable], ".", ms=2, color=line.get_color())
            for e in response.folds:
                ax.plot(e.f_hz, e.coordinates[name]["amplitude"], "o", mfc="none", color=line.get_color())
            ax.set_ylabel(f"{name} amplitude / w")
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title(title + " (HB, H = 10; dots: unstable; circles: folds)", fontsize=10)
    axes[-1].set_xlabel("mesh frequency [Hz]")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def fold_table(responses: dict) -> dict:
    return {label: sorted(round(e.f_hz, 2) for e in r.folds) for label, r in responses.items()}


def band_table(responses: dict) -> dict:
    """Multi-valued bands [Hz] of each branch (between its folds)."""
    return {label: [[round(lo, 1), round(hi, 1)] for lo, hi in r.multivalued_bands()] for label, r in responses.items()}


def write_json(path: Path, data) -> None:
    path.write_text(json.dumps(data, indent=2))
