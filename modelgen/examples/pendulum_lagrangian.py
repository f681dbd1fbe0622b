"""A user's own model as a SymPy Lagrangian: a damped, harmonically driven pendulum.

    theta'' + 2 zeta theta' + sin(theta) = F cos(Omega t)

Run it through the same pipeline as the built-in models:

    modelgen derive modelgen/examples/pendulum_lagrangian.py
    modelgen modes modelgen/examples/pendulum_lagrangian.py
"""

import sympy as sp

from modelgen import LagrangianSpec
from modelgen.symbolic.derive import OMEGA, TIME

theta, theta_dot = sp.symbols("theta theta_dot", real=True)
zeta, F = sp.Symbol("zeta", nonnegative=True), sp.Symbol("F", real=True)

MODEL = LagrangianSpec(
    name="driven-pendulum",
    time=TIME,
    omega=OMEGA,
    coordinates=(theta,),
    velocities=(theta_dot,),
    kinetic=theta_dot**2 / 2,
    potential=1 - sp.cos(theta),
    dissipation=zeta * theta_dot**2,
    forces=(F * sp.cos(OMEGA * TIME),),
    parameters=(zeta, F),
    parameter_values={"zeta": 0.05, "F": 0.1},
    coordinate_units=("rad",),
)
