"""The clearance blocks: SymPy functions for non-smooth laws, a public API for user models.

They are opaque to SymPy's simplifier and carry explicit derivatives, so the
Lagrange derivation never produces ``DiracDelta`` or ``Heaviside``. The CasADi
converter gives each one an explicit branch-free rule, and each block of
argument (u, w) gives the solvers two switching functions u - w and u + w: HB
splits its Fourier integrals at their crossings, RK4 restarts its steps there
(event location), so a kink costs no accuracy.

Use them in a ``.py`` model's Lagrangian (``from modelgen import BacklashEnergy``).
A dead zone written with ``Piecewise``, ``Max``/``Min``, ``Abs`` or ``Heaviside``
is recognised as one of these blocks at ``derive``; any other non-smooth term is
refused there (:mod:`modelgen.symbolic.nonsmooth`).
"""

from __future__ import annotations

import sympy as sp


class Backlash(sp.Function):
    """Dead-zone force of a unit spring with clearance: f(u, w) = u - w for u > w, 0 in the gap, u + w for u < -w.

    Parameters
    ----------
    u : sympy.Expr
        The deflection (any expression of the coordinates).
    w : sympy.Expr
        The half clearance, w >= 0 (``Backlash(u, 0)`` is u).

    Examples
    --------
    A generalized force of stiffness k through a gap of +-w on coordinate x:

    >>> import sympy as sp
    >>> from modelgen import Backlash
    >>> x, k, w = sp.symbols("x k w", positive=True)
    >>> force = -k * Backlash(x, w)           # in LagrangianSpec(forces=(force,), ...)
    >>> Backlash(x, 0)
    x
    """

    nargs = 2

    @classmethod
    def eval(cls, u, w):
        """Without clearance (``w`` zero) the deflection itself; otherwise left unevaluated."""
        if w.is_zero:
            return u
        return None

    def _latex(self, printer):
        u, w = (printer._print(a) for a in self.args)
        return rf"f\left({u}, {w}\right)"


class BacklashEnergy(sp.Function):
    """Potential of a unit spring with clearance: F(u, w) = (|u| - w)^2 / 2 outside the gap, 0 inside.

    Its derivative in u is :class:`Backlash`, so Lagrange's equations of ``k * BacklashEnergy(u, w)`` in the
    potential give the dead-zone force ``-k * Backlash(u, w) * du/dq``. This is the block the built-in gear
    meshes use (with k the time-varying mesh stiffness).

    Parameters
    ----------
    u : sympy.Expr
        The deflection (any expression of the coordinates).
    w : sympy.Expr
        The half clearance, w >= 0 (``BacklashEnergy(u, 0)`` is u**2/2).

    Examples
    --------
    The clearance oscillator's potential, a unit gap and a stiffness varying at the excitation frequency:

    >>> import sympy as sp
    >>> from modelgen import BacklashEnergy
    >>> from modelgen.symbolic.derive import OMEGA, TIME
    >>> x, kappa = sp.symbols("x kappa", real=True)
    >>> potential = (1 + kappa * sp.sin(OMEGA * TIME)) * BacklashEnergy(x, 1)
    >>> sp.diff(BacklashEnergy(x, 1), x)
    Backlash(x, 1)
    """

    nargs = 2

    @classmethod
    def eval(cls, u, w):
        """Without clearance (``w`` zero) ``u**2 / 2``; otherwise left unevaluated."""
        if w.is_zero:
            return u**2 / 2
        return None

    def fdiff(self, argindex=1):
        """The derivative in ``u``: :class:`Backlash`."""
        if argindex != 1:
            raise sp.ArgumentIndexError(self, argindex)
        return Backlash(*self.args)

    def _latex(self, printer):
        u, w = (printer._print(a) for a in self.args)
        return rf"F\left({u}, {w}\right)"


class Contact(sp.Function):
    """Contact indicator: 1 where |u| > w (teeth touch), 0 inside the gap.

    Multiplying a damper by it gives damping only in contact (the right-hand side then jumps at the
    contact changes; HB adds the boundary terms of the moving integration limits).

    Parameters
    ----------
    u : sympy.Expr
        The deflection.
    w : sympy.Expr
        The half clearance, w >= 0 (``Contact(u, 0)`` is 1).

    Examples
    --------
    A Rayleigh dissipation function with damping c only while the gap is closed:

    >>> import sympy as sp
    >>> from modelgen import Contact
    >>> x, x_dot, c = sp.symbols("x x_dot c", real=True)
    >>> dissipation = Contact(x, 1) * c * x_dot**2 / 2
    >>> Contact(x, 0)
    1
    """

    nargs = 2

    @classmethod
    def eval(cls, u, w):
        """Without clearance (``w`` zero) always in contact (1); otherwise left unevaluated."""
        if w.is_zero:
            return sp.Integer(1)
        return None

    def fdiff(self, argindex=1):
        # Piecewise constant: its derivative vanishes almost everywhere.
        """Zero: the indicator is piecewise constant."""
        return sp.Integer(0)

    def _latex(self, printer):
        u, w = (printer._print(a) for a in self.args)
        return rf"H\left(\left|{u}\right| - {w}\right)"


class Stop(sp.Function):
    """Force of a one-sided stop: s(u, w) = u - w for u > w, 0 below (a unit spring that engages beyond w).

    A stop on the other side is ``Stop(-u, w)``. Its switching function is u - w alone.

    Parameters
    ----------
    u : sympy.Expr
        The deflection (any expression of the coordinates).
    w : sympy.Expr
        Where the stop engages.

    Examples
    --------
    An impact oscillator: a unit spring, and a stop of stiffness k at x = 1:

    >>> import sympy as sp
    >>> from modelgen.symbolic.functions import Stop
    >>> x, k = sp.symbols("x k", real=True)
    >>> force = -x - k * Stop(x, 1)          # in LagrangianSpec(forces=(force,), ...)
    """

    nargs = 2

    def _latex(self, printer):
        u, w = (printer._print(a) for a in self.args)
        return rf"s\left({u}, {w}\right)"


class StopEnergy(sp.Function):
    """Potential of a one-sided stop: S(u, w) = (u - w)^2 / 2 for u > w, 0 below; its derivative is :class:`Stop`.

    Parameters
    ----------
    u : sympy.Expr
        The deflection.
    w : sympy.Expr
        Where the stop engages.

    Examples
    --------
    >>> import sympy as sp
    >>> from modelgen.symbolic.functions import StopEnergy
    >>> x, k = sp.symbols("x k", real=True)
    >>> potential = x**2 / 2 + k * StopEnergy(x, 1)
    >>> sp.diff(StopEnergy(x, 1), x)
    Stop(x, 1)
    """

    nargs = 2

    def fdiff(self, argindex=1):
        """The derivative in ``u``: :class:`Stop`."""
        if argindex != 1:
            raise sp.ArgumentIndexError(self, argindex)
        return Stop(*self.args)

    def _latex(self, printer):
        u, w = (printer._print(a) for a in self.args)
        return rf"S\left({u}, {w}\right)"


NONSMOOTH_FUNCTIONS = (Backlash, BacklashEnergy, Contact, Stop, StopEnergy)


def in_contact(expr: sp.Expr) -> sp.Expr:
    """Replace every clearance law by its in-contact (zero-gap) form (a stop: engaged)."""
    return expr.replace(Backlash, lambda u, w: u).replace(
        BacklashEnergy, lambda u, w: u**2 / 2
    ).replace(Contact, lambda u, w: sp.Integer(1)).replace(Stop, lambda u, w: u).replace(
        StopEnergy, lambda u, w: u**2 / 2)


def backlash_numpy(u, w):
    """Reference evaluation of the dead-zone law with NumPy (for lambdify)."""
    import numpy as np

    return np.where(u > w, u - w, np.where(u < -w, u + w, 0.0))


def backlash_energy_numpy(u, w):
    """Reference evaluation of :class:`BacklashEnergy` with NumPy."""
    import numpy as np

    excess = np.maximum(np.abs(u) - w, 0.0)
    return 0.5 * excess**2


def contact_numpy(u, w):
    """Reference evaluation of :class:`Contact` with NumPy."""
    import numpy as np

    return np.where(np.abs(u) > w, 1.0, 0.0)


def stop_numpy(u, w):
    """Reference evaluation of :class:`Stop` with NumPy."""
    import numpy as np

    return np.maximum(u - w, 0.0)


def stop_energy_numpy(u, w):
    """Reference evaluation of :class:`StopEnergy` with NumPy."""
    import numpy as np

    return 0.5 * np.maximum(u - w, 0.0) ** 2


NUMPY_MODULE = {
    "Backlash": backlash_numpy,
    "BacklashEnergy": backlash_energy_numpy,
    "Contact": contact_numpy,
    "Stop": stop_numpy,
    "StopEnergy": stop_energy_numpy,
}
