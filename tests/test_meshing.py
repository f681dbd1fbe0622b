"""Mesh frequencies from tooth counts: the two-stage reducer, against kinematics done by hand.

Stage 1 (teeth z1/z2) meshes at z1 n_in, stage 2 (z3/z4) at z3 n_in z1/z2, so their ratio is
z2/z3; Omega is the largest frequency both are integer multiples of.
"""

from __future__ import annotations

from math import gcd

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from modelgen.analyses.linear import modes
from modelgen.process.errors import ModelDefinitionError
from modelgen.pipeline import load_model
from modelgen.symbolic.meshing import mesh_harmonics
from modelgen.symbolic.models import two_stage_topology
from modelgen.symbolic.topology import Gear, Mesh, Shaft, Topology


@pytest.fixture(scope="module")
def reducer():
    return load_model("two-stage-reducer")


def stiffness(model, name):
    spec = model.spec
    values = {p: spec.parameter_values[p.name] for p in spec.parameters}
    value = dict(spec.definitions)[sp.Function(f"k_{name}")(spec.time)]
    return sp.lambdify((spec.time, spec.omega), value.xreplace(values))


def test_each_stage_meshes_at_its_own_tooth_frequency(reducer):
    z = [reducer.values[f"z{i}"] for i in range(1, 5)]
    ratio = z[1] / z[2]  # f_stage1 / f_stage2 = (z1 n) / (z3 n z1 / z2)
    assert ratio == 2
    omega = 2 * np.pi * 500.0
    t = np.linspace(0, 1e-3, 11)
    k1, k2 = stiffness(reducer, "u1"), stiffness(reducer, "u2")
    stage_period = {"u1": 2 * np.pi / (omega * ratio), "u2": 2 * np.pi / omega}
    np.testing.assert_allclose(k1(t + stage_period["u1"], omega), k1(t, omega), rtol=1e-12)
    np.testing.assert_allclose(k2(t + stage_period["u2"], omega), k2(t, omega), rtol=1e-12)
    assert not np.allclose(k2(t + stage_period["u1"], omega), k2(t, omega))


def test_the_reduced_equations_have_period_two_pi_over_omega(reducer):
    reduced = reducer.reduced
    spec = reduced.spec
    values = {p: spec.parameter_values[p.name] for p in spec.parameters}
    args = (spec.time, spec.omega, *reduced.states, *reduced.rates)
    from modelgen.symbolic.functions import NUMPY_MODULE

    exprs = [sp.sympify(a).xreplace(dict(spec.definitions)).xreplace(values) for a in reduced.accelerations]
    f = sp.lambdify(args, exprs, modules=[NUMPY_MODULE, "numpy"])
    rng = np.random.default_rng(3)
    state = rng.normal(size=2 * len(reduced.states)) * 1e-4
    omega = 2 * np.pi * 437.0
    for t in (0.0, 1.3e-4, 7.7e-4):
        np.testing.assert_allclose(f(t + 2 * np.pi / omega, omega, *state), f(t, omega, *state), rtol=1e-10)


@pytest.mark.parametrize("teeth", [(17, 51, 23, 69), (20, 60, 30, 60), (19, 41, 41, 83)])
def test_harmonics_are_the_tooth_frequency_ratio_in_lowest_terms(teeth):
    _, z2, z3, _ = teeth
    model = load_model("two-stage-reducer", {f"z{i}": z for i, z in zip(range(1, 5), teeth)})
    harmonics, _ = mesh_harmonics(two_stage_topology(model.values))
    g = gcd(z2, z3)
    assert harmonics == {"1": z2 // g, "2": z3 // g}


def test_a_train_whose_tooth_counts_lock_is_rejected():
    """a1-a2 and b1-b2 on shafts; meshes a1-b1 (20/40) and a2-b2 (30/30) would turn b1 and b2 at different speeds."""
    s = sp.Symbol("x", positive=True)
    mesh = lambda name, a, b: Mesh(name, a, b, sp.Integer(0), "right", s, sp.Integer(0), "sine", 1,  # noqa: E731
                                   sp.Integer(0), s, s)
    top = Topology("locked", (Gear("a1", s, s, 20), Gear("a2", s, s, 30), Gear("b1", s, s, 40), Gear("b2", s, s, 30)),
                   (Shaft("a", "a1", "a2", s, s, s), Shaft("b", "b1", "b2", s, s, s)), (),
                   (mesh("1", "a1", "b1"), mesh("2", "a2", "b2")), ())
    with pytest.raises(ModelDefinitionError, match="would lock"):
        mesh_harmonics(top)


def test_reducer_modes_and_statics_are_the_hand_models(reducer):
    """Four rotations; u1 = r1 th1 + r2 th2, u2 = r3 th3 + r4 th4, shaft twist u3 = r2 (th2 - th3)."""
    P = {name: reducer.values[name] for name in ("r1", "r2", "r3", "r4", "J1", "J2", "J3", "J4", "k_shaft", "T1")}
    k_mesh = reducer.values["k_mesh"]
    A = np.array([[P["r1"], P["r2"], 0, 0], [0, 0, P["r3"], P["r4"]], [0, P["r2"], -P["r2"], 0]])
    K = A.T @ np.diag([k_mesh, k_mesh, P["k_shaft"]]) @ A
    M = np.diag([P["J1"], P["J2"], P["J3"], P["J4"]])
    eigenvalues = scipy.linalg.eigh(K, M, eigvals_only=True)
    np.testing.assert_allclose(modes(reducer).frequencies_hz, np.sqrt(eigenvalues[1:]) / (2 * np.pi), rtol=1e-9)
    forces = reducer.static().mesh_force_n
    np.testing.assert_allclose(forces, [P["T1"] / P["r1"], P["T1"] * P["r2"] / (P["r1"] * P["r3"])], rtol=1e-9)
