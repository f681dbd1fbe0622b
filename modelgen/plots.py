"""Figures: steady response (time histories, phase portraits, dynamic factors, spectrum) and sweeps."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .analysis import coordinate_indices, mesh_indices  # noqa: E402


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_simulation(result, model_casadi, path: str | Path, periods_shown: int = 5) -> Path:
    """Time histories, phase portraits (paper Fig. 6 style), dynamic factors (Fig. 9 style), spectrum."""
    traj, summary, L = result.trajectory, result.summary, result.length_scale
    Y, t = traj.outputs, traj.times
    period = 2 * np.pi / traj.omega
    shown = t >= t[-1] - periods_shown * period
    tau_periods = (t[shown] - t[shown][0]) / period
    coords = coordinate_indices(model_casadi)
    names = [o.name for o in model_casadi.outputs]
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5))
    fig.suptitle(f"{result.model}: steady response at {summary.f_mesh_hz:.1f} Hz "
                 f"({summary.periodicity}; mesh regimes: "
                 + ", ".join(f"{m.name} {m.regime}" for m in summary.meshes) + ")", fontsize=11)

    ax = axes[0, 0]
    for name, i in coords.items():
        ax.plot(tau_periods, Y[shown, i] / L, label=name)
    ax.set_xlabel("time [mesh periods]")
    ax.set_ylabel("displacement / w")
    ax.set_title("time histories")
    ax.legend(fontsize=8, ncol=2)

    for ax, kind, title in ((axes[0, 1], "mesh", "mesh deflections"), (axes[0, 2], None, "shaft twists and axial")):
        for name, i in coords.items():
            output_kind = model_casadi.outputs[i].kind
            if (kind == "mesh") != (output_kind == "mesh"):
                continue
            rate = names.index(f"{name}_dot")
            ax.plot(Y[:, i] / L, Y[:, rate] / (L * result.omega_h), lw=0.8, label=name)
        if kind == "mesh":
            for _, iu, _, iw in mesh_indices(model_casadi):
                w = Y[0, iw] / L
                for edge in (-w, w):
                    ax.axvline(edge, color="0.6", ls=":", lw=0.8)
        ax.set_xlabel("displacement / w")
        ax.set_ylabel("velocity / (w omega_h)")
        ax.set_title(f"phase portraits: {title}")
        if ax.lines:
            ax.legend(fontsize=8)

    ax = axes[1, 0]
    nominal = summary.nominal_mesh_force_n
    for mesh, (name, _, ifo, _) in zip(summary.meshes, mesh_indices(model_casadi)):
        ax.plot(tau_periods, Y[shown, ifo] / nominal, label=f"{name} (max {mesh.dynamic_factor_max:.3g})")
    ax.set_xlabel("time [mesh periods]")
    ax.set_ylabel("dynamic factor")
    ax.set_title("dynamic factor: k(t) f(u) / nominal static mesh force")
    if summary.meshes:
        ax.legend(fontsize=8)

    ax = axes[1, 1]
    f = summary.spectrum_hz / max(summary.f_mesh_hz, 1e-300)
    for name, amplitude in summary.spectrum.items():
        ax.semilogy(f[1:], np.maximum(amplitude[1:], 1e-12), lw=0.9, label=name)
    ax.set_xlim(0, min(8, f[-1]))
    ax.set_xlabel("frequency / mesh frequency")
    ax.set_ylabel("amplitude / w")
    ax.set_title("spectrum")
    ax.legend(fontsize=8, ncol=2)

    ax = axes[1, 2]
    first = next(iter(coords.items()), None)
    if first is not None:
        name, i = first
        state_names = model_casadi.state_names
        if name in state_names:
            j = state_names.index(name)
            n = len(state_names) // 2
            ax.plot(traj.poincare[:, j], traj.poincare[:, n + j], "o", ms=4)
            ax.set_xlabel(f"{name} / w")
            ax.set_ylabel(f"{name}' (scaled)")
    ax.set_title("Poincare samples (one per mesh period)")
    fig.tight_layout()
    return _save(fig, path)


def plot_sweep(result, path: str | Path, coordinates: list[str] | None = None, measure: str = "max") -> Path:
    """Amplitude against mesh frequency (paper Fig. 5 style), up and down sweeps distinct, jumps marked."""
    names = coordinates or list(result.coordinate_names)
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.8 * len(names)), sharex=True, squeeze=False)
    styles = {"up": dict(color="tab:blue", marker="^", ms=3, lw=1.0, label="sweep up"),
              "down": dict(color="tab:red", marker="v", ms=3, lw=1.0, ls="--", label="sweep down")}
    for ax, name in zip(axes[:, 0], names):
        for branch in result.branches:
            columns = result.table(branch)
            ax.plot(columns["f_hz"], columns[f"{name}_{measure}"], **styles[branch.direction])
        for jump in result.jumps:
            if jump.coordinate == name:
                ax.axvspan(min(jump.f_from_hz, jump.f_to_hz), max(jump.f_from_hz, jump.f_to_hz),
                           color=styles[jump.direction]["color"], alpha=0.25)
        ax.set_ylabel(f"{name} {measure} / w")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[0, 0].set_title(f"{result.model}: frequency response by sweeping "
                         f"({result.settings.settle_periods} + {result.settings.record_periods} periods, "
                         f"{result.settings.steps_per_period} RK4 steps per period; shaded: jumps)")
    axes[-1, 0].set_xlabel("mesh frequency [Hz]")
    fig.tight_layout()
    return _save(fig, path)
