"""A researcher's own ``.py`` models against the built-in textbook models they restate.

The built-ins (``duffing``, ``clearance-oscillator`` in :mod:`modelgen.catalog`) are an independent
formulation of the same equations: a cubic spring written by hand, a dead zone written as a SymPy
``Piecewise`` and the same with the ``BacklashEnergy`` block. The folds of their HB branches must agree with
the built-ins' to 1e-12. Non-smooth terms that are no clearance law are refused in one line naming them.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from modelgen.analyses.hb import frequency_response
from modelgen.cli import main
from modelgen.process.errors import ModelDefinitionError
from modelgen.pipeline import load_model
from modelgen.symbolic.derive import OMEGA, TIME, derive
from modelgen.symbolic.functions import Backlash, BacklashEnergy, Contact, NUMPY_MODULE, Stop
from modelgen.symbolic.lagrangian import LagrangianSpec

EXAMPLES = Path(__file__).resolve().parents[1] / "modelgen" / "examples"
X, XD = sp.symbols("x x_dot", real=True)
ZETA, W = sp.Symbol("zeta", positive=True), sp.Symbol("w", positive=True)


def one_dof(potential=0, dissipation=None, force=0) -> LagrangianSpec:
    return LagrangianSpec(
        name="t", time=TIME, omega=OMEGA, coordinates=(X,), velocities=(XD,), kinetic=XD**2 / 2,
        potential=potential, dissipation=ZETA * XD**2 if dissipation is None else dissipation, forces=(force,),
        parameters=(ZETA, W), parameter_values={"zeta": 0.05, "w": 0.5})


def restoring(spec: LagrangianSpec) -> sp.Expr:
    """The force on x without the viscous term, from modelgen's derivation."""
    return sp.expand(derive(spec).forces[0] + 2 * ZETA * XD)


@pytest.mark.parametrize("user, builtin, direction", [
    ("duffing_user.py", "duffing", "up"),
    ("clearance_piecewise.py", "clearance-oscillator", "up"),
    ("clearance_block.py", "clearance-oscillator", "up"),
])
def test_user_model_folds_equal_the_builtin(user, builtin, direction):
    mine, theirs = load_model(str(EXAMPLES / user)), load_model(builtin)
    assert mine.casadi.n_switches == theirs.casadi.n_switches
    a = frequency_response(mine, 0.5, 2.5, harmonics=6, direction=direction)
    b = frequency_response(theirs, 0.5, 2.5, harmonics=6, direction=direction)
    assert len(a.folds) == len(b.folds) >= 1
    for fa, fb in zip(a.folds, b.folds):
        assert abs(fa.omega - fb.omega) <= 1e-12
        assert abs(fa.coordinates["x"]["amplitude"] - fb.coordinates["x"]["amplitude"]) <= 1e-12


@pytest.mark.parametrize("term, expected", [
    # the textbook dead zone, its energy in three spellings, and the force spelled as a clip
    (sp.Piecewise(((X - W) ** 2 / 2, X > W), ((X + W) ** 2 / 2, X < -W), (0, True)), -Backlash(X, W)),
    (3 * sp.Max(sp.Abs(X) - W, 0) ** 2 / 2, -3 * Backlash(X, W)),
    ((1 + sp.cos(OMEGA * TIME)) * sp.Piecewise(((X - 1) ** 2 / 2, X >= 1), ((X + 1) ** 2 / 2, X <= -1), (0, True)),
     -(1 + sp.cos(OMEGA * TIME)) * Backlash(X, 1)),
])
def test_dead_zone_energies_become_the_block(term, expected):
    assert sp.expand(restoring(one_dof(potential=term)) - sp.expand(expected)) == 0


def test_dead_zone_forces_and_contact_damping_become_blocks():
    clip = -(X - sp.Max(-W, sp.Min(W, X)))
    assert sp.expand(restoring(one_dof(force=clip)) + Backlash(X, W)) == 0
    with_sign = -sp.sign(X) * sp.Max(sp.Abs(X) - W, 0)          # the dead zone spelled with sign
    assert sp.expand(restoring(one_dof(force=with_sign)) + Backlash(X, W)) == 0
    piecewise = sp.Piecewise((ZETA * XD**2, sp.Abs(X) > W), (0, True))
    heaviside = ZETA * XD**2 * sp.Heaviside(sp.Abs(X) - W)
    for dissipation in (piecewise, heaviside):
        force = derive(one_dof(potential=X**2 / 2, dissipation=dissipation)).forces[0]
        assert sp.expand(force - (-X - 2 * ZETA * XD * Contact(X, W))) == 0


def test_recognised_block_evaluates_like_the_written_term():
    """The rewritten energy equals the user's Piecewise at states on all sides of the gap (NumPy, case by case)."""
    rewritten = derive(one_dof(potential=sp.Piecewise(((X - W) ** 2 / 2, X > W), ((X + W) ** 2 / 2, X < -W),
                                                    (0, True)))).spec.potential
    u = np.linspace(-2, 2, 41)
    by_hand = np.where(u > 0.5, (u - 0.5) ** 2 / 2, np.where(u < -0.5, (u + 0.5) ** 2 / 2, 0.0))
    f = sp.lambdify([X, W], rewritten, modules=[NUMPY_MODULE, "numpy"])
    np.testing.assert_allclose(f(u, 0.5), by_hand, atol=1e-15)
    assert rewritten.atoms(BacklashEnergy)


@pytest.mark.parametrize("kind, spec, named, remedy", [
    ("Max of two ramps", lambda: one_dof(potential=sp.Max(X, 2 * X - W) ** 2), "Max(x, -w + 2*x)",
     "BacklashEnergy(u, w) (energy"),
    ("relay on a displacement", lambda: one_dof(potential=X**2 / 2, force=-sp.sign(X)), "sign(x)",
     "BacklashEnergy(u, w) (energy"),
    ("V-shaped potential", lambda: one_dof(potential=sp.Abs(X)), "Abs(x)", "BacklashEnergy(u, w) (energy"),
    ("Coulomb friction", lambda: one_dof(potential=X**2 / 2, force=-sp.sign(XD)), "sign(x_dot)",
     "tanh(x_dot/eps)"),
    ("quadratic drag", lambda: one_dof(potential=X**2 / 2, force=-sp.Abs(XD) * XD), "Abs(x_dot)",
     "sqrt(eps**2 + x_dot**2)"),
    ("a force jumping with the velocity", lambda: one_dof(potential=X**2 / 2, force=-sp.Heaviside(XD)),
     "Heaviside(x_dot)", "smooth law"),
    ("the same as a Piecewise", lambda: one_dof(potential=X**2 / 2, force=sp.Piecewise((-1, XD > 0), (1, True))),
     "x_dot > 0", "smooth law"),
    ("square-wave forcing", lambda: one_dof(potential=X**2 / 2, force=sp.sign(sp.sin(OMEGA * TIME))),
     "sign(sin(Omega*t))", "non-smooth in time"),
])
def test_unsupported_nonsmooth_terms_are_refused_at_derive(kind, spec, named, remedy):
    """Terms that are no clearance or stop law: the one-line message names the term and what to write instead
    (a block for a displacement, a smooth law for a velocity: no block has a jump)."""
    with pytest.raises(ModelDefinitionError) as info:
        derive(spec())
    message = str(info.value)
    assert named in message and remedy in message and "\n" not in message
    if "x_dot" in named:
        assert "velocity" in message and "BacklashEnergy(u, w)" in message


@pytest.mark.parametrize("force, block", [
    (-sp.Max(X, 0), -Stop(X, 0)),
    (-sp.Min(X + W, 0), Stop(-X, W)),
    (-sp.Heaviside(X - W) * (X - W), -Stop(X, W)),
])
def test_stop_forces_become_the_stop_block_with_a_smooth_amplitude(force, block):
    """A stop force is Stop(u, w) itself, not an energy block divided by u - w (0/0 at the switch)."""
    assert sp.expand(restoring(one_dof(force=force)) - block) == 0


def test_cli_refuses_an_unsupported_term_in_one_line(tmp_path, capsys):
    path = tmp_path / "friction.py"
    path.write_text(textwrap.dedent("""
        import sympy as sp
        from modelgen import LagrangianSpec
        from modelgen.symbolic.derive import OMEGA, TIME
        x, v = sp.symbols("x x_dot", real=True)
        MODEL = LagrangianSpec(name="friction", time=TIME, omega=OMEGA, coordinates=(x,), velocities=(v,),
                               kinetic=v**2 / 2, potential=x**2 / 2, dissipation=v**2 / 20,
                               forces=(sp.cos(OMEGA * TIME) - sp.sign(v) / 10,), parameters=(), parameter_values={})
    """))
    assert main(["derive", str(path)]) != 0
    err = capsys.readouterr().err.strip()
    assert err.startswith("modelgen: error:") and "sign(x_dot)" in err and len(err.splitlines()) == 1


def test_one_sided_stop_with_max_is_the_stop_block_and_hb_agrees_with_shooting():
    """The impact oscillator x'' + 2 zeta x' + x + k max(x - g, 0) = F cos(Omega t): HB with the stop's crossings
    and event-located shooting (a second method) give the same folds."""
    from modelgen.analyses.shooting import shooting_response
    from modelgen.symbolic.functions import Stop

    model = load_model(str(EXAMPLES / "impact_oscillator.py"))
    assert model.symbolic.forces[0].has(Stop) and model.casadi.n_switches == 1
    hb = frequency_response(model, 1.1, 1.5, harmonics=20)
    shot = shooting_response(model, 1.1, 1.5, switch=False)[0]
    assert len(hb.folds) == len(shot.folds) == 2
    for a, b in zip(sorted(f.omega for f in hb.folds), sorted(f.omega for f in shot.folds)):
        assert a == pytest.approx(b, rel=1e-6)


def test_every_block_is_public_and_its_docstring_example_runs():
    """The blocks are modelgen's public API for non-smooth laws: importable from ``modelgen``, each with an
    Examples section that runs as written."""
    import doctest

    import modelgen
    from modelgen.symbolic import functions

    for name in ("Backlash", "BacklashEnergy", "Contact", "Stop", "StopEnergy"):
        block = getattr(modelgen, name)
        assert block is getattr(functions, name) and name in modelgen.__all__
        assert ">>>" in block.__doc__.partition("Examples\n    --------\n")[2]
    result = doctest.testmod(functions, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted >= 10
