"""External harmonic torques and forces: frequencies, one base frequency, and the steady response.

Independent sources: the closed-form steady response of a linear single-mesh train to a harmonic input torque
(the mesh equation m_e u'' + c u' + k (u - w) = m_e (r_p T_p / J_p + r_g T_g / J_g), solved by hand for a
cosine), then, where the teeth separate, three methods against each other (time integration to the steady
state, harmonic balance, shooting). Frequencies from the tooth counts by hand (shaft speed = mesh frequency /
teeth).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from modelgen.analyses.hb import frequency_response, harmonic_balance
from modelgen.analyses.shooting import shooting_response
from modelgen.cli import main
from modelgen.process.errors import ModelDefinitionError
from modelgen.pipeline import load_model
from modelgen.solvers.hb import basis
from modelgen.solvers.integrate import settle
from modelgen.symbolic.excitation import exact_fraction

J, R, K, W, ZETA, T0 = 0.09, 0.1, 5e8, 8e-5, 0.05, 100.0

PAIR = """
name = "pair-torque"
[damping]
zeta = 0.05
[[gear]]
name = "p"
inertia = 0.09
base_radius = 0.1
teeth = 20
[[gear]]
name = "g"
inertia = 0.09
base_radius = 0.1
teeth = 40
[[mesh]]
name = "1"
gears = ["p", "g"]
stiffness = 5e8
half_backlash = 8e-5
[[torque]]
gear = "p"
value = 100.0
role = "input"
harmonics = [{ order = 2, amplitude = AMPLITUDE, phase = 0.3 }]
[[torque]]
gear = "g"
value = 100.0
role = "load"
"""


def pair(tmp_path, amplitude: float, name: str = "pair.toml", text: str = PAIR):
    path = tmp_path / name
    path.write_text(text.replace("AMPLITUDE", repr(amplitude)))
    return load_model(str(path))


def closed_form(nu: float, amplitude: float, t: float = 0.0) -> tuple[float, float]:
    """u(t) and u'(t) [m] of the steady response to T_p = T0 + Ta cos(nu t + 0.3), the teeth always in contact."""
    m_e = 1 / (R**2 / J + R**2 / J)
    c = 2 * ZETA * math.sqrt(K * m_e)
    mean = W + m_e * (R * T0 / J + R * T0 / J) / K
    force = m_e * R * amplitude / J
    # u = mean + Re(U e^{i(nu t + 0.3)}), U = force / (k - m_e nu^2 + i c nu)
    U = force / complex(K - m_e * nu**2, c * nu)
    phasor = U * complex(math.cos(nu * t + 0.3), math.sin(nu * t + 0.3))
    rate = U * 1j * nu * complex(math.cos(nu * t + 0.3), math.sin(nu * t + 0.3))
    return mean + phasor.real, rate.real


def hb_state_at_zero(model, omega: float, harmonics: int = 3) -> np.ndarray:
    response = frequency_response(model, omega, omega * 1.001, harmonics=harmonics, stability=False, max_steps=3)
    first = response.points[0]
    hb = harmonic_balance(model, harmonics)
    return hb.states_at(first.x, first.omega, np.zeros(1))[0], first.omega


def test_torque_order_sets_the_base_frequency_from_the_tooth_counts(tmp_path):
    model = pair(tmp_path, 20.0)
    # order 2 of the pinion's speed (mesh frequency / 20 teeth) is 1/10 of the mesh frequency: the base
    note = [n for n in model.spec.notes if n.startswith("excitation frequencies")][0]
    assert "mesh '1' at 10 Omega" in note and "torque on 'p' harmonic 1 at 1 Omega" in note


def test_harmonic_torque_response_matches_the_linear_closed_form(tmp_path):
    model = pair(tmp_path, 20.0)                     # 20 N m on 100 N m: the teeth never separate
    omega_h, length = model.scales()
    for omega in (1.3, 2.4):                          # below and above the mesh resonance (2 omega_h)
        nu = omega * omega_h                          # the torque varies at 1 Omega
        state, omega = hb_state_at_zero(model, omega)
        u, rate = closed_form(nu, 20.0)
        assert state[0] * length == pytest.approx(u, rel=1e-10)
        assert state[1] * length * omega_h == pytest.approx(rate, rel=1e-8, abs=1e-12 * abs(nu * u))
        maps = model.period_maps(400, events=True)
        x = settle(maps, model.rest_state(), model.casadi.parameter_vector(omega), 2000, tolerance=1e-12)
        assert x[0] * length == pytest.approx(u, rel=1e-9)   # RK4, 400 steps per period (measured 1e-11)


def test_with_contact_loss_simulate_hb_and_shooting_agree(tmp_path):
    model = pair(tmp_path, 150.0)                    # 150 N m on 100 N m: the teeth separate every period
    omega = 1.9
    p = model.casadi.parameter_vector(omega)
    maps = model.period_maps(800, events=True)
    x_sim = settle(maps, model.rest_state(), p, 3000, tolerance=1e-12)
    _, states, _ = maps.trajectory(x_sim, p)
    assert states[:, 0].min() < 1.0                  # u / w below 1: the gap opens
    shot = shooting_response(model, omega, omega * 1.001, steps=800, max_steps=2, switch=False)[0].points[0]
    scale = np.abs(x_sim).max()
    assert np.abs(shot.x[:2] - x_sim).max() <= 1e-9 * scale    # the same RK4 steps (measured 2e-13)
    # HB of a clipped orbit converges to it with the harmonics (measured 1.6e-6 at H = 20, 4.3e-7 at 40)
    errors = [np.abs(hb_state_at_zero(model, omega, harmonics=H)[0] - x_sim).max() / scale for H in (20, 40)]
    assert errors[1] < errors[0] and errors[1] <= 2e-6


def test_commensurate_ratios_and_incommensurate_ones():
    assert exact_fraction(2, "t") == 2 and exact_fraction("2/55", "t") == Fraction(2, 55)
    assert exact_fraction(0.25, "t") == Fraction(1, 4)
    with pytest.raises(ModelDefinitionError, match="not commensurate"):
        exact_fraction(math.sqrt(2), "torque 'p'")
    with pytest.raises(ModelDefinitionError, match="positive"):
        exact_fraction(-1, "torque 'p'")


@pytest.mark.parametrize("change, message", [
    (("harmonics = [{ order = 2,", "harmonics = [{ ratio = 0.7071067811865476,"), "not commensurate"),
    (('gear = "p"\nvalue = 100.0\nrole = "input"', 'gear = "q"\nvalue = 100.0\nrole = "input"'),
     "unknown gear 'q'"),
    (("[[torque]]\ngear = \"g\"", "[[force]]\nbody = \"g\"\nvalue = 1.0\n[[torque]]\ngear = \"g\""),
     "no axial body"),
    (("order = 2,", "order = 2, ratio = 1,"), "exactly one of order"),
    (("order = 2,", "order = 1.4142135623730951,"), "1.41421356237 is not commensurate"),
    # 997/999 of the pinion's speed (mesh / 20): base = mesh / 19980, beyond MAX_MULTIPLE periods
    (("order = 2,", 'order = "997/999",'), "repeat together only every 19980 periods"),
])
def test_bad_excitation_is_a_one_line_error(tmp_path, capsys, change, message):
    path = tmp_path / "bad.toml"
    path.write_text(PAIR.replace("AMPLITUDE", "20.0").replace(*change))
    assert main(["derive", str(path)]) != 0
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and err.startswith("modelgen: error:")


def test_py_model_forced_off_a_multiple_of_omega_is_refused(tmp_path, capsys):
    path = tmp_path / "half.py"
    path.write_text(
        "import sympy as sp\nfrom modelgen import LagrangianSpec\nfrom modelgen.symbolic.derive import OMEGA, TIME\n"
        "x, v = sp.symbols('x x_dot', real=True)\n"
        "MODEL = LagrangianSpec(name='half', time=TIME, omega=OMEGA, coordinates=(x,), velocities=(v,),"
        " kinetic=v**2/2, potential=x**2/2, dissipation=v**2/20,"
        " forces=(sp.cos(OMEGA*TIME) + sp.cos(sp.sqrt(2)*OMEGA*TIME),), parameters=(), parameter_values={})\n")
    assert main(["derive", str(path)]) != 0
    err = capsys.readouterr().err.strip()
    assert "sqrt(2) Omega, not an integer multiple" in err and len(err.splitlines()) == 1


def test_builtin_seed_model_with_an_input_torque_ripple():
    """11th order of the input shaft speed, 55 teeth: the ripple at 1/5 of the mesh frequency, Omega = that."""
    import sympy as sp

    from modelgen.symbolic.derive import OMEGA, TIME

    spec = load_model("double-mesh-helical", {"ripple_order": 11, "T1_ripple": 20.0}).spec
    T1, Ta, phase = sp.symbols("T1 T1_ripple ripple_phase", real=True)
    force = spec.forces[[q.name for q in spec.coordinates].index("theta_a1")]
    assert sp.simplify(force - (T1 + Ta * sp.cos(OMEGA * TIME + phase))) == 0
    stiffness = dict(spec.definitions)[sp.Function("k_u1")(TIME)]
    assert stiffness.has(sp.sin(5 * OMEGA * TIME)) or any(
        sp.diff(a.args[0], TIME) == 5 * OMEGA for a in stiffness.atoms(sp.sin))
    plain = load_model("double-mesh-helical").spec
    assert plain.forces[[q.name for q in plain.coordinates].index("theta_a1")] == T1


LATERAL = """
name = "lateral-force"
[[gear]]
name = "p"
inertia = 0.09
base_radius = 0.1
mass = 16.0
teeth = 20
[[gear]]
name = "g"
inertia = 0.09
base_radius = 0.1
mass = 16.0
teeth = 40
[[bearing]]
body = "p"
stiffness = 1e9
BEARING_G
[[mesh]]
name = "1"
gears = ["p", "g"]
stiffness = 5e8
half_backlash = 8e-5
pressure_angle_deg = 20.0
[[torque]]
gear = "p"
value = 100.0
[[torque]]
gear = "g"
value = 100.0
[[force]]
body = "BODY"
direction = "DIRECTION"
value = 5.0
harmonics = [{ order = 1, amplitude = 50.0, phase = 0.2 }]
"""


def test_a_lateral_force_on_a_bearing_acts_on_its_translation_at_the_shaft_order(tmp_path):
    """An unbalance-like force at once per pinion revolution: 1/20 of the mesh frequency, on y_p only."""
    import sympy as sp

    from modelgen.symbolic.derive import OMEGA, TIME

    path = tmp_path / "lateral.toml"
    path.write_text(LATERAL.replace("BODY", "p").replace("DIRECTION", "y").replace("BEARING_G", ""))
    spec = load_model(str(path)).spec
    names = [q.name for q in spec.coordinates]
    F, Fa, phi = sp.symbols("F_p_y Fa_p_y_1 phi_F_p_y_1", real=True)
    assert sp.simplify(spec.forces[names.index("y_p")] - (F + Fa * sp.cos(OMEGA * TIME + phi))) == 0
    assert spec.forces[names.index("x_p")] == 0
    note = [n for n in spec.notes if n.startswith("excitation frequencies")][0]
    assert "mesh '1' at 20 Omega" in note and "force on 'p' harmonic 1 at 1 Omega" in note


@pytest.mark.parametrize("body, direction, message", [
    ("g", "x", "whose centre is fixed"),          # g has no bearing
    ("p", "r", "needs direction x or y"),
    ("q", "x", "unknown body 'q'"),
    ("p", "axial", "no axial body"),
])
def test_bad_lateral_forces_are_one_line_errors(tmp_path, capsys, body, direction, message):
    path = tmp_path / "bad.toml"
    path.write_text(LATERAL.replace("BODY", body).replace("DIRECTION", direction).replace("BEARING_G", ""))
    assert main(["derive", str(path)]) != 0
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_the_torque_fluctuation_example_runs_at_a_fifth_of_the_mesh_frequency(capsys):
    """modelgen/examples/double_mesh_torque_fluctuation.toml: order 11 of a 55-tooth input gear is mesh / 5."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "modelgen" / "examples" / "double_mesh_torque_fluctuation.toml"
    note = [n for n in load_model(str(path)).spec.notes if n.startswith("excitation frequencies")][0]
    assert "mesh '1' at 5 Omega" in note and "mesh '2' at 5 Omega" in note
    assert "torque on 'a1' harmonic 1 at 1 Omega" in note and "--harmonics >= 5" in note
    assert "5 times its usual --steps-per-period" in note


@pytest.mark.parametrize("gear, harmonic, message", [
    ("sun", "order = 1", "not defined on a member of a planetary set"),
    ("carrier", "order = 1", "not defined on a member of a planetary set"),
    ("carrier", 'ratio = "1/2"', None),
])
def test_planetary_members_take_ratio_not_a_shaft_order(tmp_path, capsys, gear, harmonic, message):
    """The tooth counts of a planetary set give speeds relative to the carrier (the sun's mesh frequency is
    Z_s |omega_s - omega_c|), not the shaft speeds an order refers to: an order there is refused, a ratio works."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "modelgen" / "examples" / "planetary_three.toml").read_text()
    old = {"sun": '{ gear = "sun", value = 100.0, role = "input" }',
           "carrier": '{ gear = "carrier", value = -415.3823, role = "load" }'}[gear]
    assert old in text
    path = tmp_path / "planetary.toml"
    path.write_text(text.replace(old, old[:-2] + f", harmonics = [{{ {harmonic}, amplitude = 10.0 }}] }}"))
    if message is None:
        note = [n for n in load_model(str(path)).spec.notes if n.startswith("excitation frequencies")][0]
        assert "mesh 'sp1' at 2 Omega" in note and "torque on 'carrier' harmonic 1 at 1 Omega" in note
        return
    assert main(["derive", str(path)]) != 0
    err = capsys.readouterr().err.strip()
    assert message in err and "use ratio" in err and len(err.splitlines()) == 1
