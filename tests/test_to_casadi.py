"""SympyToCasadi: every conversion rule against SymPy's own numeric evaluation.

Each expression is converted to CasADi SX, wrapped in a ``ca.Function`` and
evaluated by the virtual machine; the reference value is SymPy's ``subs`` +
``evalf`` (or ``lambdify`` with NumPy and modelgen's NUMPY_MODULE for the
clearance laws, which SymPy cannot evaluate itself), plus, for the clearance
laws, their closed forms written out here.
"""

from __future__ import annotations

import inspect
import math

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from modelgen.process.errors import ConversionError
from modelgen.numeric.to_casadi import SympyToCasadi
from modelgen.symbolic.functions import NUMPY_MODULE, Backlash, BacklashEnergy, Contact

X, Y, Z = sp.symbols("x y z", real=True)
W = sp.Symbol("w", positive=True)
SYMBOLS = (X, Y, Z, W)


def _sx_symbols():
    return {s: ca.SX.sym(s.name) for s in SYMBOLS}


def casadi_function(expr, definitions=None):
    sx = _sx_symbols()
    converted = SympyToCasadi(sx, definitions)(expr)
    return ca.Function("f", [sx[s] for s in SYMBOLS], [converted])


def casadi_value(expr, point):
    f = casadi_function(expr)
    args = [point.get(s, 0.0) for s in SYMBOLS]
    return float(f(*args))


def sympy_value(expr, point):
    """SymPy's own evaluation (exact substitution, then evalf)."""
    value = sp.sympify(expr).subs({s: sp.nsimplify(v) if isinstance(v, int) else sp.Float(v, 30)
                                   for s, v in point.items()})
    value = value.evalf(30)
    if value is sp.nan:
        return math.nan
    return float(value)


def lambdify_value(expr, point):
    f = sp.lambdify(SYMBOLS, expr, modules=[NUMPY_MODULE, "numpy"])
    return float(f(*[point.get(s, 0.0) for s in SYMBOLS]))


def assert_same(actual, expected, rtol=1e-13, atol=1e-14):
    if math.isnan(expected):
        assert math.isnan(actual), f"expected NaN, got {actual}"
        return
    assert math.isfinite(actual), f"expected {expected}, got {actual}"
    assert abs(actual - expected) <= atol + rtol * abs(expected), f"{actual} != {expected}"


# Points on both sides of every kink used below (0, +-1, +-w) and generic ones.
POINTS = [
    {X: 0.7, Y: -1.3, Z: 2.1, W: 0.5},
    {X: -0.7, Y: 1.3, Z: -2.1, W: 0.5},
    {X: 1e-9, Y: -1e-9, Z: 0.3, W: 1.0},
    {X: -1e-9, Y: 1e-9, Z: -0.3, W: 1.0},
    {X: 3.25, Y: 0.0, Z: -0.0625, W: 2.0},
    {X: -3.25, Y: 2.5, Z: 0.0625, W: 3.0},
]


# --------------------------------------------------------------------------- arithmetic and elementary functions


SMOOTH = [
    X + Y + Z + 3,
    X - 2 * Y,
    X * Y * Z,
    sp.Rational(3, 7) * X * Y,
    X / Y,
    X**2 + Y**3 + Z**4,          # repeated multiplication
    X**5 - Z**7,                  # constpow, odd power, negative bases included
    X**-1 + Y**-2,                # 1/x and a negative power
    Z**-3,                        # negative odd power of a negative base
    X**17 + Y**-11,               # large integer powers
    sp.sin(X) + sp.cos(Y) + sp.tan(Z),
    sp.asin(X / 4) + sp.acos(Y / 4) + sp.atan(Z),
    sp.sinh(X) + sp.cosh(Y) + sp.tanh(Z),
    sp.exp(X) * sp.exp(-Y),
    sp.E**Z,
    sp.atan2(Y, X) + sp.atan2(X, Z),
    sp.floor(X) + sp.ceiling(Y),
    sp.pi * X + sp.E,
    sp.Float("2.5") * X + sp.Integer(-4),
]


# Generic points for the smooth rules: no base is zero, signs vary, tiny and large magnitudes.
SMOOTH_POINTS = [
    {X: 0.7, Y: -1.3, Z: 2.1, W: 0.5},
    {X: -0.7, Y: 1.3, Z: -2.1, W: 0.5},
    {X: 1e-9, Y: -1e-9, Z: 0.3, W: 1.0},
    {X: -3.25, Y: 2.5, Z: -0.0625, W: 3.0},
]


@pytest.mark.parametrize("expr", SMOOTH, ids=[sp.sstr(e) for e in SMOOTH])
@pytest.mark.parametrize("point", range(len(SMOOTH_POINTS)))
def test_smooth_rules_match_sympy(expr, point):
    values = SMOOTH_POINTS[point]
    assert_same(casadi_value(expr, values), sympy_value(expr, values))


POSITIVE = [
    sp.sqrt(X),
    1 / sp.sqrt(X),
    X ** sp.Rational(3, 2),
    X ** sp.Rational(1, 3),
    X ** sp.Rational(-5, 4),
    sp.log(X),
    sp.log(X, 2),
    X**Y,                          # symbolic exponent
    sp.sqrt(X**2 + Y**2),
]


@pytest.mark.parametrize("expr", POSITIVE, ids=[sp.sstr(e) for e in POSITIVE])
@pytest.mark.parametrize("x", [1e-6, 0.3, 1.0, 7.5, 1e6])
def test_powers_and_logs_of_positive_bases(expr, x):
    point = {X: x, Y: -1.7, Z: 0.0, W: 1.0}
    assert_same(casadi_value(expr, point), sympy_value(expr, point))


def test_sqrt_uses_sqrt_not_a_general_power():
    """sqrt of a negative number is NaN in both; sqrt(0) is exactly 0, 0**-1/2 is inf."""
    assert math.isnan(casadi_value(sp.sqrt(X), {X: -4.0}))
    assert casadi_value(sp.sqrt(X), {X: 0.0}) == 0.0
    assert casadi_value(sp.sqrt(X), {X: 2.0}) == math.sqrt(2.0)
    assert casadi_value(1 / sp.sqrt(X), {X: 4.0}) == 0.5


@pytest.mark.parametrize("n", [-13, -7, -4, -3, -2, -1, 2, 3, 4, 5, 6, 9, 24])
@pytest.mark.parametrize("x", [-1.75, -0.5, 0.5, 1.3])
def test_integer_powers_with_negative_bases(n, x):
    expected = x**n
    assert_same(casadi_value(X**n, {X: x}), expected, rtol=4e-15 * abs(n), atol=0)
    assert_same(casadi_value(X**n, {X: x}), sympy_value(X**n, {X: x}), rtol=4e-15 * abs(n), atol=0)


# --------------------------------------------------------------------------- non-smooth functions


NONSMOOTH = [
    sp.Abs(X) + sp.Abs(Y - 1),
    sp.sign(X) + 2 * sp.sign(Y) + 4 * sp.sign(Z),
    sp.Min(X, Y, Z),
    sp.Max(X, Y, Z),
    sp.Min(X, Y, Z, W) + sp.Max(X, 0.25),
    sp.Max(X, 2 * Y, -Z) - sp.Min(X + 1, Y),
    sp.Heaviside(X),
    sp.Heaviside(X, 0),
    sp.Heaviside(X, 1),
    sp.Heaviside(Y, sp.Rational(1, 4)),
    sp.Heaviside(X - W, Z),           # symbolic value at the jump
]


@pytest.mark.parametrize("expr", NONSMOOTH, ids=[sp.sstr(e) for e in NONSMOOTH])
@pytest.mark.parametrize("point", range(len(POINTS)))
def test_nonsmooth_functions_match_sympy(expr, point):
    values = POINTS[point]
    assert_same(casadi_value(expr, values), sympy_value(expr, values))


@pytest.mark.parametrize("expr", [sp.Abs(X), sp.sign(X), sp.Heaviside(X), sp.Heaviside(X, 0), sp.Heaviside(X, 1),
                                  sp.Heaviside(X, sp.Rational(3, 10)), sp.Min(X, 0, Y), sp.Max(X, 0, Y)])
@pytest.mark.parametrize("x", [-1.0, -1e-300, 0.0, 1e-300, 1.0])
def test_values_at_and_next_to_the_jump(expr, x):
    point = {X: x, Y: 0.5}
    assert_same(casadi_value(expr, point), sympy_value(expr, point), rtol=0, atol=0)


def test_heaviside_closed_form():
    for x in (-2.0, 0.0, 3.0):
        assert casadi_value(sp.Heaviside(X), {X: x}) == (0.0 if x < 0 else 1.0 if x > 0 else 0.5)
    for x in (-2.0, 0.0, 3.0):
        assert casadi_value(sp.Heaviside(X, Y), {X: x, Y: 0.125}) == (0.0 if x < 0 else 1.0 if x > 0 else 0.125)


# --------------------------------------------------------------------------- Piecewise and logic


PIECEWISE = [
    sp.Piecewise((X**2, X > 0), (-X, True)),
    sp.Piecewise((1, X >= 0), (2, True)),
    sp.Piecewise((1, X < Y), (2, X <= Z), (3, True)),
    sp.Piecewise((1, sp.Eq(Y, 0)), (2, sp.Ne(X, 0.7)), (3, True)),
    sp.Piecewise((X, sp.And(X > 0, Y < 1)), (Y, sp.Or(X < -1, Z > 2)), (Z, True)),
    sp.Piecewise((10, sp.And(X > -1, Y > -2, Z < 3)), (20, sp.Or(X > 3, Y > 2, Z < -2)), (30, True)),
    sp.Piecewise((1, sp.Not(sp.And(X > 0, Y > 0))), (2, True)),
    sp.Piecewise((1, sp.Or(sp.Not(sp.And(X > 0, Z > 0)), Y > 1)), (2, True)),
    sp.Piecewise((sp.log(X), X > 0), (0, True)),      # the untaken branch is NaN
    sp.Piecewise((X, X > 0)),                         # no otherwise branch: NaN where no condition holds
    sp.Piecewise((X, X > 1), (Y, X < -1)),
]


@pytest.mark.parametrize("expr", PIECEWISE, ids=[sp.sstr(e) for e in PIECEWISE])
@pytest.mark.parametrize("point", range(len(POINTS)))
def test_piecewise_matches_sympy(expr, point):
    values = POINTS[point]
    assert_same(casadi_value(expr, values), sympy_value(expr, values))


@pytest.mark.parametrize("x, expected", [(2.0, 2.0), (1e-12, 1e-12), (0.0, math.nan), (-3.0, math.nan)])
def test_piecewise_without_otherwise_is_nan_outside(x, expected):
    expr = sp.Piecewise((X, X > 0))
    assert_same(casadi_value(expr, {X: x}), expected, rtol=0, atol=0)
    assert_same(sympy_value(expr, {X: x}), expected, rtol=0, atol=0)


def test_untaken_nan_branch_does_not_leak():
    expr = sp.Piecewise((sp.log(X), X > 0), (0, True))
    assert casadi_value(expr, {X: -1.0}) == 0.0
    expr = sp.Piecewise((sp.sqrt(X), X >= 0), (sp.sqrt(-X), True))
    assert casadi_value(expr, {X: -9.0}) == 3.0


def test_boolean_constants():
    assert casadi_value(sp.true, {}) == 1.0
    assert casadi_value(sp.false, {}) == 0.0


# --------------------------------------------------------------------------- clearance laws


def backlash_closed_form(u, w):
    return u - w if u > w else (u + w if u < -w else 0.0)


def backlash_energy_closed_form(u, w):
    excess = max(abs(u) - w, 0.0)
    return excess**2 / 2


def contact_closed_form(u, w):
    return 1.0 if abs(u) > w else 0.0


CLEARANCE_POINTS = [(u, w) for w in (0.5, 1.0, 8e-5) for u in
                    (-3 * w, -w * (1 + 1e-9), -w * (1 - 1e-9), -0.3 * w, 0.0, 0.3 * w, w * (1 - 1e-9), w * (1 + 1e-9),
                     2.5 * w)]


@pytest.mark.parametrize("u, w", CLEARANCE_POINTS)
def test_clearance_laws(u, w):
    point = {X: u, W: w}
    cases = [
        (Backlash(X, W), backlash_closed_form(u, w)),
        (BacklashEnergy(X, W), backlash_energy_closed_form(u, w)),
        (Contact(X, W), contact_closed_form(u, w)),
    ]
    for expr, closed in cases:
        got = casadi_value(expr, point)
        assert_same(got, closed, rtol=1e-15, atol=1e-300)
        assert_same(got, lambdify_value(expr, point), rtol=1e-15, atol=1e-300)


def test_clearance_laws_inside_larger_expressions():
    k = sp.Symbol("k_u1")
    expr = (1 + Z * sp.sin(Y)) * Backlash(X, W) + 3 * BacklashEnergy(X - Y, W) * Contact(X, W)
    sx = _sx_symbols()
    convert = SympyToCasadi(sx, {k: 2 * X})
    f = ca.Function("f", [sx[s] for s in SYMBOLS], [convert(expr + k)])
    for point in POINTS:
        args = [point[s] for s in SYMBOLS]
        assert_same(float(f(*args)), lambdify_value(expr + 2 * X, point))


def test_backlash_derivative_is_piecewise_constant():
    """d/du f(u, w) = 0 in the gap and 1 outside; d/dw = -sign(u) outside. No DiracDelta anywhere."""
    u, w = ca.SX.sym("u"), ca.SX.sym("w")
    convert = SympyToCasadi({X: u, W: w})
    f = convert(Backlash(X, W))
    energy = convert(BacklashEnergy(X, W))
    contact = convert(Contact(X, W))
    dfdu = ca.Function("dfdu", [u, w], [ca.jacobian(f, u), ca.jacobian(f, w)])
    denergy = ca.Function("dE", [u, w], [ca.jacobian(energy, u)])
    dcontact = ca.Function("dH", [u, w], [ca.jacobian(contact, u)])
    for width in (0.5, 8e-5):
        for ratio in (-3.0, -1.0001, -0.9999, -0.5, 0.0, 0.5, 0.9999, 1.0001, 3.0):
            value = ratio * width
            du, dw = (float(v) for v in dfdu(value, width))
            outside = abs(ratio) > 1
            assert du == (1.0 if outside else 0.0)
            assert dw == (-math.copysign(1.0, ratio) if outside else 0.0)
            # dE/du is the dead-zone force itself, dH/du vanishes
            assert_same(float(denergy(value, width)), backlash_closed_form(value, width), rtol=1e-15, atol=1e-300)
            assert float(dcontact(value, width)) == 0.0
    # the SymPy side gives the same derivative of the energy without DiracDelta
    assert sp.diff(BacklashEnergy(X, W), X) == Backlash(X, W)
    assert not sp.diff(BacklashEnergy(X, W), X).has(sp.DiracDelta, sp.Heaviside)


# --------------------------------------------------------------------------- definitions and symbols


def test_definitions_are_expanded_recursively():
    c = sp.Symbol("c_u1", positive=True)
    k = sp.Function("k_u1")(Z)
    sx = _sx_symbols()
    convert = SympyToCasadi(sx, {c: 2 * sp.sqrt(W) * Y, k: 1 + c * sp.sin(Z)})
    expr = k * X + c
    f = ca.Function("f", [sx[s] for s in SYMBOLS], [convert(expr)])
    for point in POINTS:
        expanded = (1 + 2 * sp.sqrt(W) * Y * sp.sin(Z)) * X + 2 * sp.sqrt(W) * Y
        assert_same(float(f(*[point[s] for s in SYMBOLS])), sympy_value(expanded, point))


def test_memoised_conversion_returns_the_same_graph():
    sx = _sx_symbols()
    convert = SympyToCasadi(sx)
    expr = sp.sin(X) * Backlash(Y, W)
    first = convert(expr)
    assert convert(expr) is first
    vector = convert.vector([X, expr])
    assert vector.shape == (2, 1)
    assert convert.vector([]).shape == (0, 1)


@pytest.mark.skipif("parameters" not in inspect.signature(SympyToCasadi).parameters,
                    reason="this SympyToCasadi has no parameter grouping")
def test_grouping_parametric_factors_keeps_values():
    """Declaring W, Z parameters regroups sums and products; the values must not change."""
    c = sp.Symbol("c_u1", positive=True)
    k = sp.Function("k_u1")(X)
    definitions = {c: 2 * sp.sqrt(W) * Z, k: W * (1 + Z * sp.sin(X))}
    exprs = [
        X * W * Y * Z * sp.cos(W) + W**2 + Z - X,
        k * Backlash(X, W) * Z / W + c * Y + sp.sin(W) * X**3 * sp.exp(Z),
        sp.Piecewise((W * Z * X, X > W), (Z + W + Y, True)) * (W + Z + 1),
        3 + W + sp.pi * Z + X * (W + Z),
    ]
    sx = _sx_symbols()
    plain = SympyToCasadi(sx, definitions)
    grouped = SympyToCasadi(sx, definitions, parameters={W, Z})
    args = [sx[s] for s in SYMBOLS]
    for expr in exprs:
        f_plain = ca.Function("a", args, [plain(expr)])
        f_grouped = ca.Function("b", args, [grouped(expr)])
        for point in POINTS:
            values = [point[s] for s in SYMBOLS]
            reference = lambdify_value(expr.xreplace(definitions).xreplace(definitions), point)
            assert_same(float(f_grouped(*values)), reference)
            assert_same(float(f_plain(*values)), reference)


# --------------------------------------------------------------------------- unknown nodes


f_undefined = sp.Function("mystery")

UNKNOWN = [
    (sp.gamma(X), "gamma"),
    (sp.Derivative(sp.sin(X) * Y**2, X, evaluate=False), "Derivative"),
    (sp.Derivative(Backlash(X, W), X), "Derivative"),
    (X + sp.Symbol("undeclared_q"), "undeclared_q"),
    (sp.sin(f_undefined(X)), "mystery"),
    (sp.DiracDelta(X), "DiracDelta"),
    (sp.besselj(0, X), "besselj"),
    (X * sp.I, "I"),
    (X + sp.oo, "oo"),
    (sp.EulerGamma * X, "EulerGamma"),
    (sp.Piecewise((sp.zeta(X), X > 0), (1, True)), "zeta"),
]


@pytest.mark.parametrize("expr, name", UNKNOWN, ids=[n for _, n in UNKNOWN])
def test_unknown_nodes_raise_conversion_error_naming_the_node(expr, name):
    with pytest.raises(ConversionError) as info:
        casadi_function(expr)
    message = str(info.value)
    assert name in message
    assert "\n" not in message


def test_undeclared_symbol_in_a_definition_is_reported():
    c = sp.Symbol("c_x")
    sx = _sx_symbols()
    convert = SympyToCasadi(sx, {c: X * sp.Symbol("hidden_param")})
    with pytest.raises(ConversionError, match="hidden_param"):
        convert(c + Y)


def test_symbol_with_other_assumptions_is_not_confused_with_declared_one():
    """x (real) is declared; a plain Symbol('x') is another symbol and must be rejected."""
    with pytest.raises(ConversionError, match="x"):
        casadi_function(sp.Symbol("x") + Y)


def test_numpy_reference_module_matches_closed_forms():
    """The NumPy reference used throughout the tests is itself right (vectorised)."""
    u = np.array([-2.0, -1.0 - 1e-12, -0.5, 0.0, 0.5, 1.0 + 1e-12, 2.0])
    np.testing.assert_array_equal(NUMPY_MODULE["Backlash"](u, 1.0), [backlash_closed_form(v, 1.0) for v in u])
    np.testing.assert_array_equal(NUMPY_MODULE["BacklashEnergy"](u, 1.0),
                                  [backlash_energy_closed_form(v, 1.0) for v in u])
    np.testing.assert_array_equal(NUMPY_MODULE["Contact"](u, 1.0), [contact_closed_form(v, 1.0) for v in u])


def test_one_sided_stop_blocks_against_their_case_by_case_definition():
    """Stop(u, w) = u - w above w, 0 below; StopEnergy its integral; the CasADi slope is 1 engaged, 0 free."""
    from modelgen.symbolic.functions import Stop, StopEnergy

    u, w = sp.symbols("u w", real=True)
    cu, cw = ca.SX.sym("u"), ca.SX.sym("w")
    convert = SympyToCasadi({u: cu, w: cw})
    force = ca.Function("f", [cu, cw], [convert(Stop(u, w)), ca.jacobian(convert(Stop(u, w)), cu)])
    energy = ca.Function("e", [cu, cw], [convert(StopEnergy(u, w))])
    for value, gap in ((-2.0, 0.5), (0.3, 0.5), (0.5, 0.5), (0.9, 0.5), (3.0, -1.0)):
        engaged = value > gap
        f, slope = (float(v) for v in force(value, gap))
        assert f == ((value - gap) if engaged else 0.0)
        if value != gap:                       # at the kink itself CasADi's fmax takes the mean slope
            assert slope == (1.0 if engaged else 0.0)
        assert float(energy(value, gap)) == pytest.approx((value - gap) ** 2 / 2 if engaged else 0.0, abs=1e-15)
        assert NUMPY_MODULE["Stop"](value, gap) == f
    assert sp.diff(StopEnergy(u, w), u) == Stop(u, w)
