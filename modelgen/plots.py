"""Figures: steady response (time histories, phase portraits, dynamic factors, spectrum) and sweeps."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .process.atomic import atomic_file  # noqa: E402
from .measures import coordinate_indices, mesh_indices  # noqa: E402
from .process.timings import timed  # noqa: E402


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_file(path) as handle:
            fig.savefig(handle, dpi=130, bbox_inches="tight", format=path.suffix.lstrip(".") or None)
    finally:
        plt.close(fig)
    return path


@timed("output")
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
    gear = bool(mesh_indices(model_casadi))  # gear words; a model without meshes: Omega, its own units
    words = {"time": "time [mesh periods]" if gear else "time [periods]",
             "x": "displacement / w" if gear else "displacement", "v": "velocity / (w omega_h)" if gear else "velocity",
             "f": "frequency / mesh frequency" if gear else "frequency / Omega",
             "a": "amplitude / w" if gear else "amplitude", "per": " / w" if gear else "",
             "period": "mesh period" if gear else "period"}
    where = f"{summary.f_mesh_hz:.1f} Hz" if gear or model_casadi.has_scaling else f"Omega = {summary.omega:.6g}"
    regimes = f"; mesh regimes: {', '.join(f'{m.name} {m.regime}' for m in summary.meshes)}" if summary.meshes else ""
    fig.suptitle(f"{result.model}: steady response at {where} ({summary.periodicity}{regimes})", fontsize=11)

    ax = axes[0, 0]
    mesh_names = {o.name for o in model_casadi.outputs if o.kind == "mesh"}
    for name, i in coords.items():
        if name in mesh_names or not mesh_names:
            ax.plot(tau_periods, Y[shown, i] / L, label=name)
    ax.set_xlabel(words["time"])
    ax.set_ylabel(words["x"])
    ax.set_title("time histories" + (" of the mesh deflections" if mesh_names else ""))
    ax.legend(fontsize=8, ncol=2)

    for ax, kind, title in ((axes[0, 1], "mesh", "mesh deflections"), (axes[0, 2], None, "shaft twists and axial")):
        for name, i in coords.items():
            output_kind = model_casadi.outputs[i].kind
            if (kind == "mesh") != (output_kind == "mesh"):
                continue
            rate = names.index(f"{name}_dot")
            ax.plot(Y[:, i] / L, Y[:, rate] / (L * result.omega_h), lw=0.8, label=name)
        if kind == "mesh" and ax.lines:
            low, high = ax.get_xlim()
            edges = {round(s * Y[0, iw] / L, 12) for _, _, _, iw in mesh_indices(model_casadi) for s in (-1, 1)}
            for k, edge in enumerate(sorted(e for e in edges if low <= e <= high)):
                ax.axvline(edge, color="0.6", ls=":", lw=0.8, label="contact edge |u| = w" if k == 0 else None)
            ax.set_xlim(low, high)
        ax.set_xlabel(words["x"])
        ax.set_ylabel(words["v"])
        ax.set_title(f"phase portraits: {title}")
        if ax.lines:
            ax.legend(fontsize=8)

    ax = axes[1, 0]
    nominal = summary.nominal_mesh_force_n
    for mesh, (name, _, ifo, _) in zip(summary.meshes, mesh_indices(model_casadi)):
        ax.plot(tau_periods, Y[shown, ifo] / nominal, label=f"{name} (max {mesh.dynamic_factor_max:.3g})")
    ax.set_xlabel(words["time"])
    ax.set_ylabel("dynamic factor")
    ax.set_title("dynamic factor: k(t) f(u) / nominal static mesh force")
    if summary.meshes:
        ax.legend(fontsize=8)

    ax = axes[1, 1]
    f = summary.spectrum_hz / max(summary.f_mesh_hz, 1e-300)
    for name, amplitude in summary.spectrum.items():
        ax.semilogy(f[1:], np.maximum(amplitude[1:], 1e-12), lw=0.9, label=name)
    ax.set_xlim(0, min(8, f[-1]))
    ax.set_xlabel(words["f"])
    ax.set_ylabel(words["a"])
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
            px, py = traj.poincare[:, j], traj.poincare[:, n + j]
            ax.plot(px, py, "o", ms=4)
            for values, setter in ((px, ax.set_xlim), (py, ax.set_ylim)):
                centre = 0.5 * (values.max() + values.min())
                half = max(0.6 * (values.max() - values.min()), 1e-3 * abs(centre), 1e-9)
                setter(centre - half, centre + half)
            ax.ticklabel_format(useOffset=False)
            ax.set_xlabel(f"{name}{words['per']}")
            ax.set_ylabel(f"{name}' (scaled)")
    ax.set_title(f"Poincare samples (one per {words['period']})")
    fig.tight_layout()
    return _save(fig, path)


@timed("output")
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


@timed("output")
def plot_load_sharing(results: dict, path: str | Path, periods_shown: int = 3) -> Path:
    """Dynamic factors of every mesh over a few periods; one panel per (case, frequency), paper Fig. 9 style."""
    keys = list(results)
    cases = sorted({case for case, _ in keys})
    freqs = sorted({f for _, f in keys})
    fig, axes = plt.subplots(len(cases), len(freqs), figsize=(5.5 * len(freqs), 3.6 * len(cases)), squeeze=False)
    for r, case in enumerate(cases):
        for c, f in enumerate(freqs):
            ax = axes[r, c]
            result, model_casadi = results[(case, f)]
            traj, summary = result.trajectory, result.summary
            period = 2 * np.pi / traj.omega
            shown = traj.times >= traj.times[-1] - periods_shown * period
            t = (traj.times[shown] - traj.times[shown][0]) / period
            for mesh, (name, _, ifo, _) in zip(summary.meshes, mesh_indices(model_casadi)):
                ax.plot(t, traj.outputs[shown, ifo] / summary.nominal_mesh_force_n,
                        label=f"{name}: max {mesh.dynamic_factor_max:.3g}, share {mesh.share_mean:.3f}")
            ax.set_title(f"case {case}, {f:g} Hz ({', '.join(m.regime for m in summary.meshes)})", fontsize=9)
            ax.set_xlabel("time [mesh periods]")
            ax.set_ylabel("dynamic factor")
            ax.legend(fontsize=8)
            ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


@timed("output")
def plot_response(response, path: str | Path, coordinates: list[str] | None = None, measure: str = "amplitude",
                  sweep=None, extra=(), wording=None) -> Path:
    """Continuation branch: stable solid, unstable dashed, folds and bifurcations marked, optional sweep overlay.

    ``wording`` (:func:`modelgen.wording.wording_for`): a model without meshes or scales is drawn over Omega, its
    coordinates in their own units; without it, over the mesh frequency in Hz, lengths / L.
    """
    names = coordinates or list(response.points[0].coordinates)
    parameter = response.parameter
    neutral = wording is not None and not wording.scaled
    x_of = (lambda pt: pt.parameter) if parameter is not None else (lambda pt: pt.omega) if neutral else \
        (lambda pt: pt.f_hz)
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.8 * len(names)), sharex=True, squeeze=False)
    markers = {"fold": ("o", "k"), "period-doubling": ("s", "tab:purple"), "neimark-sacker": ("D", "tab:green"),
               "branch-point": ("x", "tab:orange")}
    for ax, name in zip(axes[:, 0], names):
        if sweep is not None:
            for branch in sweep.branches:
                columns = sweep.table(branch)
                ax.plot(columns["f_hz"], columns[f"{name}_{measure}"], ".", ms=3, alpha=0.6,
                        color="tab:blue" if branch.direction == "up" else "tab:red", label=f"sweep {branch.direction}")
        colours = ["k", "tab:brown", "tab:cyan", "tab:olive", "tab:pink"]
        for number, branch in enumerate((response, *extra)):
            xs = np.array([x_of(pt) for pt in branch.points])
            ys = np.array([pt.coordinates[name][measure] for pt in branch.points])
            stable = np.array([bool(pt.stable) if pt.stable is not None else True for pt in branch.points])
            colour = colours[min(number, len(colours) - 1)] if branch.nu == response.nu or number == 0 else \
                colours[min(int(np.log2(max(branch.nu, 1))) + 1, len(colours) - 1)]
            start = 0
            for i in range(1, len(xs) + 1):
                if i == len(xs) or stable[i] != stable[start]:
                    segment = slice(start, min(i + 1, len(xs)))
                    name_of = (f"harmonic balance, H = {branch.harmonics}" if branch.harmonics
                               else f"shooting, period {branch.nu}")
                    label = name_of if number and start == 0 else None
                    ax.plot(xs[segment], ys[segment], color=colour, lw=1.3, ls="-" if stable[start] else "--",
                            label=label)
                    start = i
        for kind, (marker, color) in markers.items():
            events = [e for b in (response, *extra) for e in b.events if e.kind == kind]
            if events:
                ex = [x_of(e) for e in events]
                ax.plot(ex, [e.coordinates[name][measure] for e in events], marker, color=color, ms=6,
                        mfc="none" if kind == "fold" else color, label=kind)
        ax.set_ylabel(wording.per_length(measure, name) if neutral else f"{name} {measure} / L")
        ax.grid(alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    from matplotlib.lines import Line2D

    handles += [Line2D([], [], color="k", ls="-"), Line2D([], [], color="k", ls="--")]
    labels += ["stable", "unstable"]
    unique = dict(zip(labels, handles))
    axes[0, 0].legend(unique.values(), unique.keys(), fontsize=8)
    method = (f"harmonic balance H = {response.harmonics}, N = {response.samples}" if response.harmonics
              else f"shooting, {response.samples} RK4 steps per period")
    axes[0, 0].set_title(f"{response.model}: {method}" + (f", nu = {response.nu}" if response.nu > 1 else ""))
    axis = wording.axis() if wording is not None else "mesh frequency [Hz]"
    axes[-1, 0].set_xlabel(axis if parameter is None else parameter)
    fig.tight_layout()
    return _save(fig, path)


@timed("output")
def plot_boundary(result, path: str | Path, wording=None, omega_h: float = 1.0) -> Path:
    """The (frequency, parameter) plane: fold curves with the multi-valued region shaded, period-doubling curves
    with their region hatched, cusps and tongue tips marked; a model without meshes or scales (``wording``) over
    Omega = 2 pi f / omega_h, else over the mesh frequency in Hz."""
    neutral = wording is not None and not wording.scaled
    scale = 2 * np.pi / omega_h if neutral else 1.0
    fig, ax = plt.subplots(figsize=(9, 5.5))
    grid = result.grid(201)
    for kind, style in (("fold", dict(color="tab:blue", alpha=0.25)),
                        ("period-doubling", dict(facecolor="none", edgecolor="tab:purple", hatch="//", lw=0))):
        bands = [result.bands_at(q, kind) for q in grid]
        for k in range(max((len(b) for b in bands), default=0)):
            lo = np.array([b[k][0] if len(b) > k else np.nan for b in bands])
            hi = np.array([b[k][1] if len(b) > k else np.nan for b in bands])
            label = ("multi-valued (jumps)" if kind == "fold" else "period-doubled (parametric resonance)") \
                if k == 0 else None
            ax.fill_betweenx(grid, lo * scale, hi * scale, where=np.isfinite(lo) & np.isfinite(hi), label=label, **style)
    labelled = set()
    for curve in result.curves:
        if curve.kind == "fold" and curve.period > 1:
            style, name = dict(color="tab:orange", lw=1.4, ls="-."), f"fold of the period-{curve.period} branch"
        elif curve.kind == "fold":
            style, name = dict(color="tab:blue", lw=1.6), "fold curve"
        else:
            style, name = dict(color="tab:purple", lw=1.4, ls="--"), "period-doubling curve"
        label = None if name in labelled else name
        labelled.add(name)
        ax.plot([pt.f_hz * scale for pt in curve.points], [pt.value for pt in curve.points], label=label, **style)
    for turns, marker, label in ((result.cusps, "o", "cusp"), (result.tongue_tips, "s", "tongue tip")):
        if turns:
            ax.plot([t.f_hz * scale for t in turns], [t.value for t in turns], marker, color="k", mfc="none", ms=8,
                    label=label)
    ax.axhline(result.start_value, color="0.5", lw=0.8, ls=":", label=f"start, {result.parameter} = "
                                                                       f"{result.start_value:g}")
    ax.set_ylim(result.value_min, result.value_max)
    ax.set_xlabel(wording.axis() if neutral else "mesh frequency [Hz]")
    ax.set_ylabel(result.parameter)
    ax.set_title(f"{result.model}: where the jumps live ({'harmonic balance' if result.method == 'hb' else 'shooting'})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return _save(fig, path)


@timed("output")
def plot_map(result, path: str | Path) -> Path:
    """One grid axis: the multi-valued bands and the folds against the parameter, and the dynamic factors;
    two axes: maps of the multi-valued width and of the largest dynamic factor."""
    ds = result.dataset()
    axes = result.axes
    if len(axes) == 1:
        name = axes[0].name
        q = np.array(axes[0].values)
        fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [2, 1]})
        step = np.min(np.diff(q)) if len(q) > 1 else 1.0
        for k in range(ds.sizes.get("band", 0)):
            lo, hi = ds["band_lo_hz"].values[:, k], ds["band_hi_hz"].values[:, k]
            for qi, a, b in zip(q, lo, hi):
                if np.isfinite(a):
                    left.add_patch(plt.Rectangle((a, qi - 0.4 * step), b - a, 0.8 * step, color="tab:blue",
                                                 alpha=0.35, lw=0))
        for k in range(ds.sizes.get("fold", 0)):
            left.plot(ds["fold_hz"].values[:, k], q, "o", color="k", mfc="none", ms=4, label="fold" if k == 0 else None)
        for k in range(ds.sizes.get("period_doubling", 0)):
            left.plot(ds["period_doubling_hz"].values[:, k], q, "s", color="tab:purple", ms=3,
                      label="period doubling" if k == 0 else None)
        failed = [qi for qi, st in zip(q, ds["status"].values) if st != "ok"]
        if failed:
            left.plot([result.settings.f_min] * len(failed), failed, "x", color="tab:red", label="failed task")
        left.set_xlim(result.settings.f_min, result.settings.f_max)
        left.set_ylim(q.min() - step, q.max() + step)
        left.set_xlabel("mesh frequency [Hz]")
        left.set_ylabel(name)
        left.set_title(f"{result.model}: multi-valued bands ({result.settings.method}, shaded)", fontsize=10)
        left.grid(alpha=0.3)
        if left.get_legend_handles_labels()[0]:
            left.legend(fontsize=8)
        for mesh in ds["mesh"].values:
            right.plot(q, ds["dynamic_factor"].sel(mesh=mesh).values, "o-", ms=3, label=f"mesh {mesh}")
        right.set_xlabel(name)
        right.set_ylabel("largest dynamic factor")
        right.grid(alpha=0.3)
        if len(ds["mesh"]):
            right.legend(fontsize=8)
    else:
        (a, b) = axes
        fig, panels = plt.subplots(1, 2, figsize=(12, 4.8))
        width = ds["multivalued_width_hz"].values
        factor = ds["dynamic_factor"].max("mesh").values if ds.sizes.get("mesh") else np.full(width.shape, np.nan)
        for ax, values, title in ((panels[0], width, "multi-valued width [Hz]"),
                                  (panels[1], factor, "largest dynamic factor")):
            image = ax.pcolormesh(np.array(b.values), np.array(a.values), values, shading="nearest", cmap="viridis")
            fig.colorbar(image, ax=ax, label=title)
            ax.set_xlabel(b.name)
            ax.set_ylabel(a.name)
            ax.set_title(f"{result.model}: {title}", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)
