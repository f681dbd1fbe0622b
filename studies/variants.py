"""Variant topologies: the same HB study on the single helical pair, the spur pair and the double-mesh train.

What the second load path changes: the pair carries the whole torque through one mesh (twice the
static mesh force of the train's nominal share), has no shaft twist and, for the spur pair, no axial motion.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
from common import arguments, frequency_range, write_json

from modelgen import load_model
from modelgen.analyses.hb import frequency_response
from modelgen.analyses.linear import natural_modes, static_equilibrium
from modelgen.numeric.codegen import virtual_machine



def main() -> None:
    args = arguments(__doc__.splitlines()[0])
    fmin, fmax = frequency_range(args.quick)
    fig, ax = plt.subplots(figsize=(9, 3.6))
    data = {}
    for name in ("double-mesh-helical", "helical-pair", "spur-pair"):
        model = load_model(name, args.overrides)
        mean, linear = virtual_machine(model.mean_casadi), virtual_machine(model.linear_casadi)
        p = mean.model.parameter_vector(0.0)
        static = static_equilibrium(mean, linear, p)
        modes = natural_modes(linear, p, len(model.reduced.rigid_body_modes), about=static.state)
        response = frequency_response(model, model.omega_from_hz(fmin), model.omega_from_hz(fmax))
        f = [pt.f_hz for pt in response.points]
        a = [pt.coordinates["u1"]["amplitude"] for pt in response.points]
        line, = ax.plot(f, a, label=name)
        for e in response.folds:
            ax.plot(e.f_hz, e.coordinates["u1"]["amplitude"], "o", mfc="none", color=line.get_color())
        data[name] = {"static_mesh_force_n": list(static.mesh_force_n),
                      "frequencies_hz": [round(float(x), 2) for x in modes.frequencies_hz],
                      "folds_hz": sorted(round(e.f_hz, 2) for e in response.folds),
                      "multivalued_bands_hz": [[round(lo, 1), round(hi, 1)] for lo, hi in response.multivalued_bands()],
                      "bifurcations": [(e.kind, round(e.f_hz, 2)) for e in response.bifurcations]}
        print(f"{name}: static {data[name]['static_mesh_force_n']}, modes {data[name]['frequencies_hz']}, "
              f"bands {data[name]['multivalued_bands_hz']}, other {data[name]['bifurcations']}")
    ax.set_xlabel("mesh frequency [Hz]")
    ax.set_ylabel("u1 amplitude / w")
    ax.set_title("mesh 1 response: double-mesh train against single pairs (HB H = 10; circles: folds)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.out / "variants.png", dpi=130)
    write_json(args.out / "variants.json", data)


if __name__ == "__main__":
    main()
