"""SymPy functions for non-smooth gear-mesh laws.

They are opaque to SymPy's simplifier and carry explicit derivatives, so the
Lagrange derivation never produces ``DiracDelta`` or ``Heaviside``. The CasADi
converter gives each one an explicit branch-free rule.
"""

from __future__ import annotations

import sympy as sp


class Backlash(sp.Function):
    """Dead-zone function f(u, w): u - w for u > w, 0 in the gap, u + w for u < -w."""

    nargs = 2

    @classmethod
    def eval(cls, u, w):
        if w.is_zero:
            return u
        return None

    def _latex(self, printer):
        u, w = (printer._print(a) for a in self.args)
        return rf"f\left({u}, {w}\right)"


class BacklashEnergy(sp.Function):
    """Potential of a unit-stiffness spring with clearance: integral of f(s, w) ds from 0 to u."""

    nargs = 2

    @classmethod
    def eval(cls, u, w):
        if w.is_zero:
            return u**2 / 2
        return None

    def fdiff(self, argindex=1):
        if argindex != 1:
            raise sp.ArgumentIndexError(self, argindex)
        return Backlash(*self.args)

    def _latex(self, printer):
        u, w = (printer._print(a) for a in self.args)
        return rf"F\left({u}, {w}\right)"


class Contact(sp.Function):
    """Contact indicator: 1 where |u| > w (teeth touch), 0 inside the gap."""

    nargs = 2

    @classmethod
    def eval(cls, u, w):
        if w.is_zero:
            return sp.Integer(1)
        return None

    def fdiff(self, argindex=1):
        # Piecewise constant: its derivative vanishes almost everywhere.
        return sp.Integer(0)

    def _latex(self, printer):
        u, w = (printer._print(a) for a in self.args)
        return rf"H\left(\left|{u}\right| - {w}\right)"


NONSMOOTH_FUNCTIONS = (Backlash, BacklashEnergy, Contact)


def in_contact(expr: sp.Expr) -> sp.Expr:
    """Replace every clearance law by its in-contact (zero-gap) form."""
    return expr.replace(Backlash, lambda u, w: u).replace(
        BacklashEnergy, lambda u, w: u**2 / 2
    ).replace(Contact, lambda u, w: sp.Integer(1))


def backlash_numpy(u, w):
    """Reference evaluation of the dead-zone law with NumPy (for lambdify)."""
    import numpy as np

    return np.where(u > w, u - w, np.where(u < -w, u + w, 0.0))


def backlash_energy_numpy(u, w):
    import numpy as np

    excess = np.maximum(np.abs(u) - w, 0.0)
    return 0.5 * excess**2


def contact_numpy(u, w):
    import numpy as np

    return np.where(np.abs(u) > w, 1.0, 0.0)


NUMPY_MODULE = {
    "Backlash": backlash_numpy,
    "BacklashEnergy": backlash_energy_numpy,
    "Contact": contact_numpy,
}
