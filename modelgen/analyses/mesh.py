"""The ``mesh`` analysis: per mesh of a geometry-defined model, its geometry, ISO 6336-1 stiffnesses and the
time-varying stiffness the model uses (mean, variation, harmonics, one period of samples), and its figure."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..process.errors import ParameterError


@dataclass(frozen=True)
class MeshEntry:
    """One mesh of the model as the analysis reports it (``report`` is a gears.derived.MeshReport)."""

    name: str
    report: object
    phase: float  # the model's phase of this mesh's stiffness (rad)


def mesh_entries(model) -> tuple[MeshEntry, ...]:
    """The model's meshes with the geometry behind each (one-line error if the model has none)."""
    report = getattr(model.values, "report", None)
    if report is None:
        raise ParameterError(
            f"model '{model.name}' has no gear geometry: run it with --set stiffness=geometry "
            "(built-in spur-pair, helical-pair, double-mesh-helical, planetary)"
        )
    values = model.values
    names = [p.name for p in values.table]
    if "phase_1" in names:  # the seed train: both meshes share one geometry, each has its phase
        mesh = report.meshes[0]
        return tuple(MeshEntry(n, mesh, float(values[f"phase_{n}"])) for n in ("1", "2"))
    if "phase" in names:
        return (MeshEntry("1", report.meshes[0], float(values["phase"])),)
    return tuple(MeshEntry(m.name.split()[0], m, float(values[f"phase_{m.name.split('-')[0]}_planet"]))
                 for m in report.meshes)


def line_load(model, entry: MeshEntry) -> float | None:
    """Nominal tangential force per face width at the working pitch circle, N/mm, from the input torque: T1 on
    the pinion (the seed train: all of T1 through mesh 1, as in case I), T_sun shared by the planets."""
    names = [p.name for p in model.values.table]
    g = entry.report.geometry
    if "T1" in names:
        force = abs(float(model.values["T1"])) / g.rw1
    elif "T_sun" in names and entry.name.startswith("sun"):
        force = abs(float(model.values["T_sun"])) / (int(model.values["n_planets"]) * g.rw1)
    elif "T_sun" in names:  # a planet's ring mesh carries the tangential force of its sun mesh
        sun = model.values.report.meshes[0].geometry
        force = abs(float(model.values["T_sun"])) / (int(model.values["n_planets"]) * sun.rw1)
    else:
        return None
    return force / (g.data.b * 1e3)


def mesh_data(model) -> dict:
    """JSON of ``modelgen mesh``: stiffnesses per unit face width in N/(mm um), k in N/m, lengths in m."""
    meshes = []
    for entry in mesh_entries(model):
        r = entry.report
        g, iso, curve = r.geometry, r.iso, r.curve
        meshes.append({
            "name": entry.name,
            "source": r.source,
            "eps_alpha": g.eps_alpha, "eps_beta": g.eps_beta, "eps_gamma": g.eps_gamma,
            "base_radii": [g.rb1, g.rb2], "working_pitch_radii": [g.rw1, g.rw2],
            "reference_radii": [g.r1, g.r2], "tip_radii": [g.ra1, g.ra2], "root_radii": [g.rf1, g.rf2],
            "centre_distance": g.a_w, "working_pressure_angle_deg": math.degrees(g.alpha_wt),
            "base_helix_angle_deg": math.degrees(g.beta_b), "base_pitch": g.p_bt,
            "tip_alteration": g.tip_alteration, "internal": g.data.internal,
            "mesh_frequency_hz_per_rpm": g.data.z1 / 60.0,
            "iso_factors": {k: getattr(iso, k) for k in ("q_prime", "c_th", "C_M", "C_R", "C_B", "cos_beta",
                                                         "E_factor")},
            "c_prime": iso.c_prime, "c_gamma_alpha": iso.c_gamma_alpha, "c_gamma_beta": iso.c_gamma_beta,
            "line_load_n_per_mm": line_load(model, entry),
            "k_iso": iso.k_mean, "k_mean": r.k_mean, "k_curve_mean": curve.k_mean, "kappa": curve.kappa,
            "terms": r.terms, "variance_kept": curve.variance_kept(r.terms), "slices": curve.slices,
            "phase": entry.phase,
            "harmonics": [{"n": n, "cos": float(a), "sin": float(b)}
                          for n, (a, b) in enumerate(zip(curve.cos, curve.sin), start=1)],
            "samples": {"phase": curve.phase.tolist(), "k": curve.k.tolist(), "pairs": curve.pairs.tolist()},
        })
    return {"model": model.name, "meshes": meshes}


def mesh_text(data: dict) -> str:
    """The text ``modelgen mesh`` prints, from :func:`mesh_data`'s dictionary."""
    lines = [f"model {data['model']}: mesh geometry and stiffness"]
    for m in data["meshes"]:
        f = m["iso_factors"]
        kind = "ring" if m["internal"] else "gear"
        lines += [
            f"mesh {m['name']} ({'internal' if m['internal'] else 'external'}; stiffness from {m['source']}):",
            f"  base radii {m['base_radii'][0] * 1e3:.3f} / {m['base_radii'][1] * 1e3:.3f} mm, working pitch radii "
            f"{m['working_pitch_radii'][0] * 1e3:.3f} / {m['working_pitch_radii'][1] * 1e3:.3f} mm, "
            f"a_w {m['centre_distance'] * 1e3:.3f} mm, alpha_wt {m['working_pressure_angle_deg']:.3f} deg",
            f"  tip radii {m['tip_radii'][0] * 1e3:.3f} / {m['tip_radii'][1] * 1e3:.3f} mm (pinion / {kind}), "
            f"base pitch {m['base_pitch'] * 1e3:.4f} mm, tip alteration {m['tip_alteration'] * 1e3:.3f} mm",
            f"  eps_alpha {m['eps_alpha']:.4f}, eps_beta {m['eps_beta']:.4f}, eps_gamma {m['eps_gamma']:.4f}; "
            f"mesh frequency {m['mesh_frequency_hz_per_rpm']:.4g} Hz per rpm of its first gear"
            + (" (relative to the carrier)" if "planet" in m["name"] else ""),
            f"  ISO 6336-1 method B: q' {f['q_prime']:.5f} mm um/N, c'_th {f['c_th']:.3f}, C_M {f['C_M']:.3f}, "
            f"C_R {f['C_R']:.3f}, C_B {f['C_B']:.4f}, cos(beta) {f['cos_beta']:.4f}, E/E_st {f['E_factor']:.3f}",
            f"  c' {m['c_prime']:.3f}, c_gamma_alpha {m['c_gamma_alpha']:.3f}, c_gamma_beta {m['c_gamma_beta']:.3f} "
            f"N/(mm um); k = c_gamma_alpha b = {m['k_iso']:.4e} N/m",
            *_iso_notes(m),
            f"  time-varying stiffness ({m['slices']} slice{'s' if m['slices'] > 1 else ''}): mean {m['k_mean']:.4e} "
            f"N/m (curve mean {m['k_curve_mean']:.4e}), kappa {m['kappa']:.4f}, "
            f"{m['terms']} Fourier term{'s' if m['terms'] > 1 else ''} keep{'' if m['terms'] > 1 else 's'} "
            f"{100 * m['variance_kept']:.1f}% of its variance",
            "  harmonics of k/k_mean - 1 (n: amplitude): " + ", ".join(
                f"{h['n']}: {math.hypot(h['cos'], h['sin']):.4f}" for h in m["harmonics"][:6]),
        ]
    return "\n".join(lines)


def _iso_notes(m: dict) -> list[str]:
    """Where ISO 6336-1's own conditions are not met (nothing is changed: the values above are the formulas')."""
    notes = []
    if m["eps_alpha"] < 1.2:
        notes.append(f"  note: eps_alpha {m['eps_alpha']:.3f} < 1.2, below the range ISO 6336-1 states for "
                     "c_gamma_alpha = c'(0.75 eps_alpha + 0.25)")
    load = m["line_load_n_per_mm"]
    if load is not None and load < 100.0:
        notes.append(f"  note: line load F_t/b = {load:.1f} N/mm at the input torque, below 100 N/mm where ISO 6336-1 "
                     "lowers c' for light loads (not applied: the model is linear in the load)")
    return notes


def plot_mesh(data: dict, path: str | Path) -> Path:
    """k over two mesh periods per mesh, the model's truncated series over it, contact zones shaded."""
    from ..plots import _save, plt

    meshes = data["meshes"]
    fig, axes = plt.subplots(len(meshes), 1, figsize=(9, 3.2 * len(meshes)), squeeze=False)
    for ax, m in zip(axes[:, 0], meshes):
        x = np.asarray(m["samples"]["phase"]) / (2 * np.pi)
        k = np.asarray(m["samples"]["k"])
        pairs = np.asarray(m["samples"]["pairs"])
        xx = np.concatenate([x, x + 1])
        kk, pp = np.concatenate([k, k]), np.concatenate([pairs, pairs])
        n = np.arange(1, m["terms"] + 1)
        a = np.array([h["cos"] for h in m["harmonics"]])[: m["terms"]]
        b = np.array([h["sin"] for h in m["harmonics"]])[: m["terms"]]
        series = m["k_curve_mean"] * (1 + np.cos(2 * np.pi * xx[:, None] * n) @ a
                                      + np.sin(2 * np.pi * xx[:, None] * n) @ b)
        top = int(pp.max())
        for count in range(int(pp.min()), top + 1):
            shade = pp == count
            ax.fill_between(xx, 0, 1, where=shade, transform=ax.get_xaxis_transform(), step="post",
                            alpha=0.08 + 0.1 * (count - pp.min()), color="tab:blue", lw=0,
                            label=f"{count} pair{'s' if count > 1 else ''} in contact (mid face)")
        ax.plot(xx, kk / 1e6, color="k", lw=1.2, label=f"k ({m['source']})")
        ax.plot(xx, series / 1e6, color="tab:red", lw=1, ls="--", label=f"model: {m['terms']} Fourier terms")
        ax.axhline(m["k_mean"] / 1e6, color="tab:green", lw=0.8, label=f"mean {m['k_mean']:.3e} N/m")
        ax.set_xlabel("mesh periods (1 = one base pitch)")
        ax.set_ylabel("k [N/um]")
        ax.set_title(f"{data['model']}, mesh {m['name']}: eps_alpha {m['eps_alpha']:.3f}, "
                     f"eps_beta {m['eps_beta']:.3f}, kappa {m['kappa']:.3f}", fontsize=10)
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return _save(fig, path)
