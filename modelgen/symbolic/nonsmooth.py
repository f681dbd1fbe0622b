"""Non-smooth SymPy terms of a user's Lagrangian, mapped to modelgen's clearance blocks or refused.

A researcher writes a dead zone the way a textbook does, with ``Piecewise``,
``Max``/``Min``, ``Abs``, ``Heaviside`` or ``sign``. SymPy differentiates such a
term into more ``Piecewise`` (or ``DiracDelta``), and the solvers would never
learn where the force changes slope. The blocks of
:mod:`modelgen.symbolic.functions` carry that knowledge: each ``Backlash``,
``BacklashEnergy`` or ``Contact`` of argument (u, w) gives two switching
functions u - w and u + w, at whose crossings the HB integrals are split and the
RK4 steps restarted (a one-sided ``Stop``/``StopEnergy`` gives one, u - w).
So before Lagrange's equations are formed, every term that
is non-smooth in the state or in time is rewritten into ``a * Block(u, w)``
(a smooth) when it is one, and refused otherwise with a message naming the term
and the blocks (a kink or jump in a velocity, such as Coulomb friction ``sign(x_dot)``,
is no block: the message suggests a smooth law).

A term is recognised by its pieces: rewritten as one ``Piecewise``, every pair
of its switching expressions s1, s2 whose difference is free of the state gives a
candidate u = (s1 + s2)/2, w = (s1 - s2)/2 (a single s: a stop, u its state part, s = u - w);
the amplitude a is the piece that
holds where u > w divided by the block's piece there, and must have no pole where that piece vanishes (a
jump such as ``Heaviside(x_dot)`` is no stop: its amplitude would divide by x_dot); the candidate is accepted
only if ``a * Block(u, w)`` equals the term at 400 sample states on all three
sides of the gap (to 1e-9, relative). A term that is non-smooth only in the
parameters is left as it is (the converter evaluates it once per parameter set).
"""

from __future__ import annotations

from dataclasses import replace
from itertools import combinations

import numpy as np
import sympy as sp
from sympy.core.relational import Relational

from ..process.errors import ModelDefinitionError
from .functions import NUMPY_MODULE, Backlash, BacklashEnergy, Contact, Stop, StopEnergy

NONSMOOTH_NODES = (sp.Piecewise, sp.Max, sp.Min, sp.Heaviside, sp.Abs, sp.sign)
BLOCK_HINT = (
    "write it with a block of modelgen.symbolic.functions: BacklashEnergy(u, w) (energy of a unit spring with "
    "clearance w, in the potential), Backlash(u, w) (its dead-zone force), Contact(u, w) (1 where |u| > w, "
    "0 in the gap), StopEnergy(u, w) / Stop(u, w) (a one-sided stop engaging at u = w)"
)
SPEED_HINT = (
    "the blocks of modelgen.symbolic.functions (BacklashEnergy(u, w), Backlash(u, w), Contact(u, w), "
    "StopEnergy(u, w), Stop(u, w)) are clearance and stop laws, continuous in the state or switching a damper"
)
SAMPLES = 400
TOLERANCE = 1e-9


def recognise_nonsmooth(spec):
    """The spec with every non-smooth term of T, V, D and Q written as a clearance block.

    Parameters
    ----------
    spec : LagrangianSpec
        A model as its author wrote it.

    Returns
    -------
    LagrangianSpec
        The same object when nothing needed rewriting (the built-in models), else a copy whose energies and
        forces use :class:`~modelgen.symbolic.functions.Backlash`, ``BacklashEnergy`` and ``Contact``.

    Raises
    ------
    ModelDefinitionError
        A term non-smooth in the state or in time that is no clearance block; the message names it.
    """
    recogniser = _Recogniser(spec)
    parts = {"kinetic": spec.kinetic, "potential": spec.potential, "dissipation": spec.dissipation}
    changed = {}
    for field, expr in parts.items():
        new = recogniser.rewrite(sp.sympify(expr), f"the {_WHERE[field]}")
        if new is not expr:
            changed[field] = new
    forces = tuple(recogniser.rewrite(sp.sympify(f), f"the force on {q}") for f, q in
                   zip(spec.forces, spec.coordinates))
    if any(new is not old for new, old in zip(forces, spec.forces)):
        changed["forces"] = forces
    return replace(spec, **changed) if changed else spec


_WHERE = {"kinetic": "kinetic energy", "potential": "potential energy", "dissipation": "dissipation function"}


class _Recogniser:
    def __init__(self, spec):
        self.spec = spec
        self.state = frozenset(spec.coordinates) | frozenset(spec.velocities)
        self.velocities = frozenset(spec.velocities)
        self.varying = self.state | {spec.time}
        definitions = dict(spec.definitions)
        self.definitions = definitions
        self.values = {s: float(spec.parameter_values[s.name]) for s in spec.parameters}

    def _nonsmooth(self, expr: sp.Basic) -> list[sp.Basic]:
        """The non-smooth nodes of ``expr`` that depend on the state or on time."""
        return [n for n in sp.sympify(expr).xreplace(self.definitions).atoms(*NONSMOOTH_NODES)
                if n.free_symbols & self.varying]

    def rewrite(self, expr: sp.Expr, where: str) -> sp.Expr:
        if not self._nonsmooth(expr):
            return expr
        return self._rewrite(expr.xreplace(self.definitions), where)

    def _rewrite(self, expr: sp.Expr, where: str) -> sp.Expr:
        if not self._nonsmooth(expr):
            return expr
        matched = self._match(expr)
        if matched is not None:
            return matched
        if isinstance(expr, NONSMOOTH_NODES) or not expr.args:
            self._refuse(expr, where)
        new = expr.func(*[self._rewrite(a, where) for a in expr.args])
        if self._nonsmooth(new):
            self._refuse(expr, where)
        return new

    def _refuse(self, expr: sp.Expr, where: str) -> None:
        innermost = min(self._nonsmooth(expr), key=lambda n: (sp.count_ops(n), sp.default_sort_key(n)))
        varying = innermost.free_symbols & self.varying
        if not varying & self.state:
            what = "non-smooth in time (write the excitation as a Fourier series)"
        elif varying <= self.velocities:
            what = ("a kink or jump in a velocity (Coulomb friction, for instance), which no block expresses: "
                    + SPEED_HINT)
            if isinstance(innermost, (sp.sign, sp.Abs)):
                eps, argument = sp.Symbol("eps", positive=True), innermost.args[0]
                smooth = sp.tanh(argument / eps) if isinstance(innermost, sp.sign) else sp.sqrt(argument**2 + eps**2)
                what += f"; write a smooth law instead, e.g. {sp.sstr(smooth)} with a small eps"
            else:
                what += "; write a smooth law instead (tanh of the velocity over a small eps for a jump)"
        else:
            what = f"not a clearance law; {BLOCK_HINT}"
        raise ModelDefinitionError(
            f"model '{self.spec.name}': the non-smooth term {sp.sstr(innermost)} in {where} is {what}"
        )

    # ------------------------------------------------------------------ matching one term

    def _match(self, expr: sp.Expr) -> sp.Expr | None:
        try:
            folded = sp.piecewise_fold(expr.rewrite(sp.Piecewise))
        except Exception:  # SymPy cannot fold some nestings; such a term is then matched by its parts
            return None
        if not isinstance(folded, sp.Piecewise):
            return None
        switches = self._switches(folded)
        pairs = [(s1, sign * s2) for s1, s2 in combinations(switches, 2) for sign in (1, -1)]
        for s1, s2 in pairs:
            half = sp.expand((s1 - s2) / 2)
            if half.free_symbols & self.varying or half == 0:
                continue
            u = sp.expand((s1 + s2) / 2)
            if not (u.free_symbols & self.state):
                continue
            w = -half if float(half.subs(self.values)) < 0 else half
            for block in (BacklashEnergy, Backlash, Contact):
                candidate = self._candidate(expr, folded, block, u, w)
                if candidate is not None:
                    return candidate
        for switch in switches:  # one switching function: a one-sided stop on either side
            for sign in (1, -1):
                oriented = sp.expand(sign * switch)
                u = sp.Add(*[t for t in sp.Add.make_args(oriented) if t.free_symbols & self.state])
                w = u - oriented
                if w.free_symbols & self.varying:
                    continue
                for block in (StopEnergy, Stop):
                    candidate = self._candidate(expr, folded, block, u, w)
                    if candidate is not None:
                        return candidate
        return None

    def _switches(self, folded: sp.Piecewise) -> list[sp.Expr]:
        """The expressions whose sign the conditions test, one per pair +-s."""
        found: list[sp.Expr] = []
        for relation in sorted(folded.atoms(Relational), key=sp.default_sort_key):
            s = sp.expand(relation.lhs - relation.rhs)
            if not (s.free_symbols & self.state) or s.has(*NONSMOOTH_NODES):
                continue
            if not any(sp.expand(s - f) == 0 or sp.expand(s + f) == 0 for f in found):
                found.append(s)
        return found

    def _candidate(self, expr, folded, block, u, w) -> sp.Expr | None:
        pieces = {BacklashEnergy: ((u - w) ** 2 / 2), Backlash: (u - w), Contact: sp.Integer(1),
                  StopEnergy: ((u - w) ** 2 / 2), Stop: (u - w)}
        samples = self._samples(u, w)
        if samples is None:
            return None
        point = samples["outside"]
        active = None
        for value, condition in folded.args:
            held = condition.xreplace(point) if condition is not sp.true else sp.true
            if held not in (sp.true, sp.false):
                held = sp.true if bool(sp.N(held)) else sp.false
            if held is sp.true:
                active = value
                break
        if active is None:
            return None
        amplitude = sp.cancel(active / pieces[block])
        if self._nonsmooth(amplitude) or amplitude == 0 or self._pole_at_switch(amplitude, pieces[block]):
            return None
        amplitude = sp.factor_terms(amplitude)
        candidate = amplitude * block(u, w)
        if not self._agrees(expr, candidate, samples["all"]):
            return None
        return candidate

    def _pole_at_switch(self, amplitude: sp.Expr, piece: sp.Expr) -> bool:
        """True if the amplitude divides by a factor of the block's piece (zero where the contact changes).

        ``Max(x, 0)`` equals ``(2 / x) * StopEnergy(x, 0)`` wherever it is sampled, but that amplitude is
        singular at the switch (0/0 in the generated code), and a jump such as ``Heaviside(x_dot)`` would
        pass as ``StopEnergy(x_dot, 0) * 2 / x_dot**2``; only a smooth amplitude makes a block.
        """
        denominator = sp.fraction(sp.together(amplitude))[1]
        if not denominator.free_symbols & self.state:
            return False
        try:
            common = sp.gcd(sp.expand(denominator), sp.expand(sp.fraction(sp.together(piece))[0]))
        except Exception:  # SymPy cannot take the gcd: the amplitude cannot be shown smooth, so it is not used
            return True
        return bool(common.free_symbols & self.state)

    def _samples(self, u, w) -> dict | None:
        """States on all three sides of the gap (|u| < w, u > w, u < -w), times and frequencies."""
        rng = np.random.default_rng(7)
        symbols = sorted(self.state, key=sp.default_sort_key)
        w_value = float(w.subs(self.values))
        scale = 3 * (abs(w_value) + 1)
        columns = {s: rng.uniform(-scale, scale, SAMPLES) for s in symbols}
        columns[self.spec.time] = rng.uniform(0, 10, SAMPLES)
        columns[self.spec.omega] = rng.uniform(0.2, 3, SAMPLES)
        u_values = self._evaluate(u, columns)
        if u_values is None:
            return None
        sides = [u_values > w_value, u_values < -w_value, np.abs(u_values) < w_value]
        if w_value > 0 and not all(np.count_nonzero(side) >= 10 for side in sides):
            return None
        outside = int(np.argmax(sides[0] & (u_values > w_value + 1e-3 * scale)))
        if not sides[0][outside]:
            return None
        point = {s: sp.Float(float(v[outside])) for s, v in columns.items()}
        point.update({s: sp.Float(v) for s, v in self.values.items()})
        return {"all": columns, "outside": point}

    def _evaluate(self, expr, columns) -> np.ndarray | None:
        symbols = list(columns) + list(self.values)
        try:
            function = sp.lambdify(symbols, expr, modules=[NUMPY_MODULE, "numpy"])
            with np.errstate(all="ignore"):
                value = function(*columns.values(), *self.values.values())
        except Exception:  # a term NumPy cannot evaluate cannot be checked, so it is not matched
            return None
        return np.broadcast_to(np.asarray(value, dtype=float), (SAMPLES,))

    def _agrees(self, expr, candidate, columns) -> bool:
        a, b = self._evaluate(expr, columns), self._evaluate(candidate, columns)
        if a is None or b is None or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            return False
        return bool(np.all(np.abs(a - b) <= TOLERANCE * (1 + np.abs(a))))
