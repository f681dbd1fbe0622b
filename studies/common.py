"""Shared bits of the study scripts: output folder, quick mode, HB branches over parameter variations."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from modelgen import load_model  # noqa: E402
from modelgen.harmonic import frequency_response  # noqa: E402
from modelgen.response import omega_from_hz  # noqa: E402

OUT = Path(__file__).resolve().parent / "output"


def arguments(description: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--quick", action="store_true", help="narrower ranges and coarser steps")
    parser.add_argument("--out", default=str(OUT))
    args = parser.parse_args()
    args.out = Path(args.out)
    args.out.mkdir(parents=True, exist_ok=True)
    return args


def frequency_range(quick: bool) -> tuple[float, float]:
    return (1000.0, 2000.0) if quick else (300.0, 3300.0)


def branch(overrides: dict, fmin: float, fmax: float):
    """HB frequency response (H = 10, N = 256) of the seed model with some parameters changed."""
    model = load_model("double-mesh-helical", overrides)
    return frequency_response(model, omega_from_hz(model, fmin), omega_from_hz(model, fmax))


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


def write_json(path: Path, data) -> None:
    path.write_text(json.dumps(data, indent=2))
