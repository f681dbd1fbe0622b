"""The built-in planetary set against Lin and Parker's published example, closed forms and symmetry.

References:
- J. Lin and R. G. Parker, "Analytical characterization of the unique properties of
  planetary gear free vibration", ASME J. Vib. Acoust. 121 (1999) 316-321: the example
  system and its natural frequencies (shared/benchmarks/lin_parker_1999.md), the mesh
  deflections delta_sn, delta_rn, and the planet-mode eigenproblem (central members at rest);
- R. G. Parker and J. Lin, "Mesh phasing relationships in planetary and epicyclic gears",
  ASME J. Mech. Des. 126 (2004): the relative phases of the planets' meshes;
- the purely torsional planetary model (rigid bearings, fixed ring), assembled here by hand.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from modelgen.analyses.linear import modes
from modelgen.cli import main
from modelgen.process.errors import ModelDefinitionError
from modelgen.pipeline import definition_from_lagrangian, load_model, Model
from modelgen.reporting import modes_data
from modelgen.symbolic.derive import topology_to_lagrangian
from modelgen.symbolic.models import numeric_symbols
from modelgen.symbolic.planetary import planetary_topology

# Lin and Parker (1999), example system: I/r^2 [kg], diameters [mm] (base circles; carrier: planet centres)
I_OVER_R2 = {"sun": 0.39, "ring": 3.0, "carrier": 6.29, "planet": 0.61}
DIAMETER_MM = {"sun": 77.4, "ring": 275.0, "carrier": 176.8, "planet": 100.3}
LIN_PARKER = {
    **{f"m_{k}": m for k, m in {"sun": 0.4, "ring": 2.35, "carrier": 5.43, "planet": 0.66}.items()},
    **{f"r_{k}": d / 2000 for k, d in DIAMETER_MM.items()},
    **{f"J_{k}": I_OVER_R2[k] * (DIAMETER_MM[k] / 2000) ** 2 for k in I_OVER_R2},
    "k_sun_planet": 5e8, "k_ring_planet": 5e8, "alpha_sun_deg": 24.6, "alpha_ring_deg": 24.6,
    "k_bearing_sun": 1e8, "k_bearing_ring": 1e8, "k_bearing_carrier": 1e8, "k_bearing_planet": 1e8,
    "k_torsion_sun": 0.0, "k_torsion_carrier": 0.0, "k_torsion_ring": 1e9 * (DIAMETER_MM["ring"] / 2000) ** 2,
}
# Their table [Hz]: rotational modes (single), translational (each twice), planet modes (each N - 3 times).
PUBLISHED = {
    3: ((1475.7, 1930.3, 2658.3, 7462.8, 11775.3), (743.2, 1102.4, 1896.0, 2276.4, 6986.3, 9647.9), ()),
    4: ((1536.6, 1970.6, 2625.7, 7773.6, 13071.1), (727.0, 1091.0, 1892.8, 2342.5, 7189.9, 10437.6),
        (1808.2, 5963.8, 6981.7)),
    5: ((1567.4, 2006.1, 2614.8, 8065.4, 14253.1), (710.0, 1072.0, 1888.1, 2425.3, 7382.4, 11172.3),
        (1808.2, 5963.8, 6981.7)),
}


@pytest.fixture(scope="module")
def lin_parker() -> dict[int, tuple[Model, object]]:
    """The example system with three, four and five planets, derived once, and its modes."""
    sets = {}
    for n in PUBLISHED:
        model = load_model("planetary", {**LIN_PARKER, "n_planets": n})
        sets[n] = (model, modes(model))
    return sets


def expected_modes(n: int) -> list[tuple[float, str]]:
    rotational, translational, planet = PUBLISHED[n]
    rows = [(f, "rotational") for f in rotational] + [(f, "translational") for f in translational] * 2
    rows += [(f, "planet") for f in planet] * (n - 3)
    return sorted(rows)


@pytest.mark.heavy
@pytest.mark.parametrize("n", sorted(PUBLISHED))
def test_lin_parker_1999_frequencies_types_and_multiplicities(lin_parker, n):
    _, result = lin_parker[n]
    expected = expected_modes(n)
    assert result.rigid_body_modes == 1
    assert len(result.frequencies_hz) == len(expected) == 3 * (n + 3) - 1
    published = np.array([f for f, _ in expected])
    error = np.abs(result.frequencies_hz - published) / published
    assert error.max() < 1e-3, f"max relative error {error.max():.2e}"
    assert list(result.mode_types) == [kind for _, kind in expected]
    wanted = {"rotational": 1, "translational": 2, "planet": n - 3}
    assert list(result.multiplicities) == [wanted[kind] for _, kind in expected]


def test_rigid_body_mode_is_the_reducer_rotation(lin_parker):
    """Ring held, sun and carrier free: theta_sun / theta_carrier = r_c (cos a_s + cos a_r) / r_s."""
    model, _ = lin_parker[3]
    (mode,) = model.reduced.rigid_body_modes
    values = {p: model.spec.parameter_values[p.name] for p in model.spec.parameters}
    shape = {q.name: float(sp.sympify(v).xreplace(values)) for q, v in zip(model.spec.coordinates, mode)}
    P = LIN_PARKER
    ratio = P["r_carrier"] * 2 * np.cos(np.radians(24.6)) / P["r_sun"]
    assert shape["theta_sun"] == pytest.approx(ratio * shape["theta_carrier"], rel=1e-12)
    assert shape["theta_ring"] == 0.0
    for n in (1, 2, 3):
        assert shape[f"eta_p{n}"] == pytest.approx(P["r_carrier"] * shape["theta_carrier"], rel=1e-12)
        assert shape[f"zeta_p{n}"] == 0.0
    assert all(shape[f"{axis}_{m}"] == 0.0 for axis in "xy" for m in ("sun", "ring", "carrier"))


@pytest.mark.parametrize("n", [4, 5])
def test_planet_modes_solve_the_planet_only_eigenproblem(lin_parker, n):
    """In a planet mode the central members rest: one planet on its two meshes and its bearing."""
    P = LIN_PARKER
    a = np.radians(24.6)
    sun = np.array([-np.sin(a), -np.cos(a), 1.0])   # delta_sn in (zeta, eta, u_n)
    ring = np.array([np.sin(a), -np.cos(a), -1.0])  # delta_rn
    K = P["k_sun_planet"] * np.outer(sun, sun) + P["k_ring_planet"] * np.outer(ring, ring)
    K += P["k_bearing_planet"] * np.diag([1.0, 1.0, 0.0])
    M = np.diag([P["m_planet"], P["m_planet"], I_OVER_R2["planet"]])
    closed_form = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)) / (2 * np.pi)
    _, result = lin_parker[n]
    planet = result.frequencies_hz[np.array(result.mode_types) == "planet"]
    np.testing.assert_allclose(planet, np.repeat(closed_form, n - 3), rtol=1e-9)


@pytest.mark.parametrize("n", [3, 4, 5])
def test_translational_modes_come_in_exact_pairs(lin_parker, n):
    _, result = lin_parker[n]
    translational = result.frequencies_hz[np.array(result.mode_types) == "translational"]
    np.testing.assert_allclose(translational[0::2], translational[1::2], rtol=1e-9)
    assert np.all(np.diff(translational[0::2]) > 1.0)  # distinct pairs, not one cluster


def _model_of(top, values) -> Model:
    symbols, numbers = numeric_symbols(values)
    return Model(definition_from_lagrangian(topology_to_lagrangian(top, symbols, numbers)), values)


@pytest.mark.heavy
def test_unequal_spacing_splits_the_translational_pairs():
    """The pairs are a symmetry property: move one planet and they split."""
    values = load_model("planetary", {**LIN_PARKER, "n_planets": 3, "mesh_phasing": "off"}).values
    top = planetary_topology(values, "uneven")
    gears = tuple(dataclasses.replace(g, angle_deg=sp.Integer(100)) if g.name == "p2" else g for g in top.gears)
    result = modes(_model_of(dataclasses.replace(top, gears=gears), values))
    f = result.frequencies_hz
    assert np.min(np.abs(np.diff(f)) / f[1:]) > 1e-4
    assert "mixed" in result.mode_types


@pytest.mark.heavy
@pytest.mark.parametrize("n", [3, 4])
def test_rigid_bearings_and_fixed_ring_give_the_torsional_planetary_model(n):
    """Hand model: u_s, u_c, u_1..u_N with delta_sn = u_s + u_n - u_c cos a_s, delta_rn = -u_n - u_c cos a_r;
    the planets ride on the carrier (translational mass N m_p on u_c)."""
    P = {**LIN_PARKER, "alpha_ring_deg": 21.0, "k_ring_planet": 4e8}
    model = load_model("planetary", {**P, "n_planets": n, "bearings": "rigid", "ring": "fixed"})
    result = modes(model)
    a_s, a_r = np.radians(P["alpha_sun_deg"]), np.radians(P["alpha_ring_deg"])
    K = np.zeros((n + 2, n + 2))
    for j in range(n):
        sun, ring = np.zeros(n + 2), np.zeros(n + 2)
        sun[[0, 1, 2 + j]] = [1.0, -np.cos(a_s), 1.0]
        ring[[1, 2 + j]] = [-np.cos(a_r), -1.0]
        K += P["k_sun_planet"] * np.outer(sun, sun) + P["k_ring_planet"] * np.outer(ring, ring)
    M = np.diag([I_OVER_R2["sun"], I_OVER_R2["carrier"] + n * P["m_planet"]] + [I_OVER_R2["planet"]] * n)
    eigenvalues = scipy.linalg.eigh(K, M, eigvals_only=True)
    assert abs(eigenvalues[0]) < 1e-9 * eigenvalues[-1]  # the rigid rotation
    np.testing.assert_allclose(result.frequencies_hz, np.sqrt(eigenvalues[1:]) / (2 * np.pi), rtol=1e-9)
    assert result.rigid_body_modes == 1 and len(model.reduced.states) == n + 1
    planet = np.sqrt((P["k_sun_planet"] + P["k_ring_planet"]) / I_OVER_R2["planet"]) / (2 * np.pi)
    kinds = np.array(result.mode_types)
    np.testing.assert_allclose(result.frequencies_hz[kinds == "planet"], [planet] * (n - 1), rtol=1e-9)
    assert list(kinds).count("rotational") == 2


def test_mesh_deflections_are_lin_and_parkers(lin_parker):
    """Lin and Parker's mesh deflections, with psi_sn = psi_n - a_s and psi_rn = psi_n + a_r:
    delta_sn = -x_s sin(psi_sn) + y_s cos(psi_sn) - zeta_n sin(a_s) - eta_n cos(a_s) + u_s + u_n,
    delta_rn = -x_r sin(psi_rn) + y_r cos(psi_rn) + zeta_n sin(a_r) - eta_n cos(a_r) + u_r - u_n."""
    model, _ = lin_parker[3]
    spec = model.spec
    c = {q.name: q for q in spec.coordinates}
    s = {p.name: p for p in spec.parameters}
    a_s, a_r = sp.pi * s["alpha_sun_deg"] / 180, sp.pi * s["alpha_ring_deg"] / 180
    u = {m: s[f"r_{m}"] * c[f"theta_{m}"] for m in ("sun", "ring")}
    definitions = dict(spec.definitions)
    derived = {r.name: r.expr.xreplace(definitions) for r in spec.relative_coordinates}
    for n in (1, 2, 3):
        psi = 2 * sp.pi * (n - 1) / 3
        zeta, eta, u_n = c[f"zeta_p{n}"], c[f"eta_p{n}"], s["r_planet"] * c[f"theta_p{n}"]
        delta_s = (-c["x_sun"] * sp.sin(psi - a_s) + c["y_sun"] * sp.cos(psi - a_s) - zeta * sp.sin(a_s)
                   - eta * sp.cos(a_s) + u["sun"] + u_n)
        delta_r = (-c["x_ring"] * sp.sin(psi + a_r) + c["y_ring"] * sp.cos(psi + a_r) + zeta * sp.sin(a_r)
                   - eta * sp.cos(a_r) + u["ring"] - u_n)
        assert sp.simplify(sp.expand_trig(derived[f"u_sp{n}"] - delta_s)) == 0
        assert sp.simplify(sp.expand_trig(derived[f"u_rp{n}"] - delta_r)) == 0


def test_static_load_sharing_of_equally_spaced_planets(lin_parker):
    """Sun torque balance: N r_s F_s = T_sun; planet moment balance: F_r = F_s."""
    model, _ = lin_parker[3]
    static = model.static()
    forces = dict(zip(static.mesh_names, static.mesh_force_n))
    hand = 100.0 / (3 * LIN_PARKER["r_sun"])
    for name in ("u_sp1", "u_sp2", "u_sp3", "u_rp1", "u_rp2", "u_rp3"):
        assert forces[name] == pytest.approx(hand, rel=1e-9)


@pytest.mark.heavy
def test_one_planet_statics_with_unequal_pressure_angles():
    """Torque balances hold whatever the geometry: r_s F_s = T_sun, r_p F_s = r_p F_r."""
    model = load_model("planetary", {"n_planets": 1, "alpha_ring_deg": 20.0, "T_sun": 40.0})
    forces = dict(zip(model.static().mesh_names, model.static().mesh_force_n))
    r_sun = model.values["r_sun"]
    assert forces["u_sp1"] == pytest.approx(40.0 / r_sun, rel=1e-9)
    assert forces["u_rp1"] == pytest.approx(40.0 / r_sun, rel=1e-9)


# One planet: 12 physical coordinates; springs: 2 meshes, 2 x 3 central bearings, 2 planet bearing
# directions, 1 ring support, all independent, so rigid-body modes = 12 - springs.
@pytest.mark.heavy
@pytest.mark.parametrize("overrides, rigid", [
    ({}, 12 - 11),                                        # ring held: the reducer's rotation
    ({"k_torsion_ring": 0.0}, 12 - 10),                   # and the whole set turning together
    ({"k_torsion_ring": 0.0, "k_torsion_sun": 1e4}, 12 - 11),
    ({"k_torsion_ring": 0.0, "k_bearing_sun": 0.0, "k_bearing_ring": 0.0, "k_bearing_carrier": 0.0}, 12 - 4),
])
def test_zero_supports_are_rigid_body_modes(overrides, rigid):
    model = load_model("planetary", {"n_planets": 1, **overrides})
    assert len(model.reduced.rigid_body_modes) == rigid
    n = len(model.spec.coordinates)
    assert model.reduced.coordinate_rank == n - rigid
    result = modes(model)  # with free members there is no static equilibrium; the modes still follow
    assert len(result.frequencies_hz) == n - rigid and np.all(result.frequencies_hz > 1.0)


def _stiffness_functions(model: Model) -> dict[str, callable]:
    spec = model.spec
    out = {}
    for key, value in spec.definitions:
        if isinstance(key, sp.core.function.AppliedUndef):
            expr = value.xreplace({p: spec.parameter_values[p.name] for p in spec.parameters})
            out[key.func.__name__.removeprefix("k_")] = sp.lambdify((spec.time, spec.omega), expr)
    return out


@pytest.mark.heavy
@pytest.mark.parametrize("n, z_sun, z_ring", [(5, 27, 93), (4, 30, 90), (3, 26, 94)])
def test_mesh_phasing_is_parker_and_lins(n, z_sun, z_ring):
    """Mesh n lags mesh 1 by gamma_sn = frac(Z_s psi_n / 2 pi) mesh periods on the sun and by
    gamma_rn = frac(-Z_r psi_n / 2 pi) on the ring (sun turning positively relative to the carrier);
    equal spacing with (Z_s + Z_r) / N integer makes both the same."""
    model = load_model("planetary", {"n_planets": n, "z_sun": z_sun, "z_ring": z_ring, "phase_ring_planet": 0.4})
    k = _stiffness_functions(model)
    omega, period = 2 * np.pi * 900.0, 1 / 900.0
    t = np.linspace(0.0, 3 * period, 17)
    for j in range(2, n + 1):
        psi = 2 * np.pi * (j - 1) / n
        gamma_s = (z_sun * psi / (2 * np.pi)) % 1
        gamma_r = (-z_ring * psi / (2 * np.pi)) % 1
        np.testing.assert_allclose(k[f"u_sp{j}"](t, omega), k["u_sp1"](t - gamma_s * period, omega), rtol=1e-12)
        np.testing.assert_allclose(k[f"u_rp{j}"](t, omega), k["u_rp1"](t - gamma_r * period, omega), rtol=1e-12)
        assert min(abs(gamma_s - gamma_r), 1 - abs(gamma_s - gamma_r)) < 1e-12
    off = _stiffness_functions(load_model("planetary", {"n_planets": n, "z_sun": z_sun, "z_ring": z_ring,
                                                        "mesh_phasing": "off"}))
    for j in range(2, n + 1):
        np.testing.assert_allclose(off[f"u_sp{j}"](t, omega), off["u_sp1"](t, omega), rtol=1e-12)


@pytest.mark.heavy
def test_planets_that_cannot_be_assembled_are_rejected(capsys):
    with pytest.raises(ModelDefinitionError, match="divisible by 7"):
        load_model("planetary", {"n_planets": 7}).spec
    assert len(load_model("planetary", {"n_planets": 7, "mesh_phasing": "off"}).spec.coordinates) == 30
    assert main(["derive", "planetary", "--set", "n_planets=7"]) == 2
    message = capsys.readouterr().err.strip()
    assert "\n" not in message and "z_sun + z_ring divisible by 7" in message


def test_modes_json_repeats_repeated_frequencies_and_gives_types(lin_parker):
    model, result = lin_parker[4]
    data = modes_data(model, result)
    assert len(data["frequencies_hz"]) == len(data["mode_types"]) == len(data["multiplicities"]) == 20
    assert {kind: data["mode_types"].count(kind) for kind in set(data["mode_types"])} == {
        "rotational": 5, "translational": 12, "planet": 3}
    assert data["frequencies_hz"][0] == data["frequencies_hz"][1] and data["multiplicities"][0] == 2


@pytest.mark.heavy
def test_example_topology_file_is_the_builtin_three_planet_set(lin_parker):
    from pathlib import Path

    import modelgen

    path = Path(modelgen.__file__).parent / "examples" / "planetary_three.toml"
    result = modes(load_model(str(path)))
    _, builtin = lin_parker[3]
    np.testing.assert_allclose(result.frequencies_hz, builtin.frequencies_hz, rtol=1e-6)
    assert result.mode_types == builtin.mode_types


BUILTIN_NAMES = (
    "n_planets alpha_sun_deg alpha_ring_deg m_sun m_ring m_carrier m_planet J_sun J_ring J_carrier J_planet "
    "r_sun r_ring r_planet r_carrier k_sun_planet k_ring_planet k_bearing_sun k_bearing_ring k_bearing_carrier "
    "k_bearing_planet k_torsion_sun k_torsion_ring k_torsion_carrier"
).split()


def test_builtin_parameter_names_are_the_issues():
    """Scripts rely on these names (issue 11)."""
    from modelgen.catalog import get_builtin

    table = get_builtin("planetary").table
    assert all(name in table for name in BUILTIN_NAMES)


@pytest.mark.heavy
@pytest.mark.skipif(shutil.which("make") is None or shutil.which("gcc") is None, reason="needs make and gcc")
def test_exported_c_example_integrates_the_loaded_model(tmp_path):
    """The stand-alone RK4 example of a one-planet set ends where RK4 on the loaded functions ends."""
    from modelgen.numeric.codegen import generate_source, virtual_machine

    model = load_model("planetary", {"n_planets": 1})
    generate_source(model.casadi).write(tmp_path)
    env = {**os.environ, "CC": "gcc"}
    build = subprocess.run(["make"], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(tmp_path / "simulate"), "1000", "2", "50"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    last = [line for line in run.stdout.splitlines() if not line.startswith("#")][-1].split()
    printed = np.array([float(v) for v in last[1:1 + model.casadi.n_states]])

    loaded = virtual_machine(model.casadi)
    p = model.casadi.parameter_vector(model.omega_from_hz(1000.0))
    h = 2 * np.pi / p[0] / 50
    x, t = np.zeros(model.casadi.n_states), 0.0

    def f(t, x):
        return loaded.evaluate("rhs", t, x, p).ravel()

    for _ in range(100):
        k1 = f(t, x)
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        x, t = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), t + h
    np.testing.assert_allclose(printed, x, rtol=1e-7, atol=1e-8 * np.abs(x).max())
