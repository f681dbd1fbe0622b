"""Involute gear-pair geometry in the transverse plane: radii, working pressure angle, contact ratios.

Conventions are those of ISO 21771 (and DIN 3960): lengths in metres, angles in
radians inside, profile shift coefficients ``x`` in units of the normal module.
An internal (ring) gear is given with a positive tooth count and ``internal=True``;
inside, as in ISO 21771, its tooth count, diameters and centre distance carry a
negative sign so that one set of formulas serves both kinds of pair (a positive
``x2`` then moves the ring's tip circle towards its axis).

The working centre distance is either given or the zero-backlash distance of the
shifts (``inv alpha_wt = inv alpha_t + 2 tan(alpha_n) (x1 + x2) / (z1 + z2)``). On an
external pair the tips are shortened by the tip alteration ``k m_n = a_w - a -
(x1 + x2) m_n`` when it is negative, which keeps the bottom clearance of the basic
rack (what KISSsoft prints as "tip alteration"). Every check below raises a
one-line :class:`GeometryError` naming the cause; nothing is clipped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..process.errors import ParameterError


class GeometryError(ParameterError):
    """Gear data that do not describe a working involute pair."""


def involute(angle: float) -> float:
    """inv(alpha) = tan(alpha) - alpha."""
    return math.tan(angle) - angle


def inverse_involute(value: float) -> float:
    """The angle in [0, pi/2) whose involute is ``value`` (Newton steps kept inside a shrinking bracket)."""
    if value < 0.0:
        raise GeometryError(f"no pressure angle has the involute {value:g} < 0")
    if value == 0.0:
        return 0.0
    lo, hi = 0.0, math.pi / 2
    angle = min((3.0 * value) ** (1.0 / 3.0), 1.5)  # inv(a) ~ a^3 / 3 for small a
    for _ in range(200):
        f = involute(angle) - value
        if f > 0:
            hi = angle
        else:
            lo = angle
        step = f / math.tan(angle) ** 2
        new = angle - step
        if not lo < new < hi:
            new = 0.5 * (lo + hi)
        if abs(new - angle) < 1e-16 * max(1.0, angle) or hi - lo < 1e-15:
            return new
        angle = new
    return angle


@dataclass(frozen=True)
class GearPairInput:
    """The drawing of one gear pair (SI units; ``h_aP``, ``h_fP``, ``rho_fP`` in units of ``m_n``).

    ``a_w`` None (or 0) takes the zero-backlash centre distance of the shifts. ``internal`` makes
    gear 2 a ring gear. ``E``, ``nu``: Young's modulus and Poisson's ratio of both gears.
    ``k1_mn``, ``k2_mn``: tip alterations (m) that override the one from the centre distance, e.g. a
    planet whose tip was shortened for its sun mesh, meshing with the ring.
    """

    m_n: float
    z1: int
    z2: int
    alpha_n_deg: float = 20.0
    beta_deg: float = 0.0
    b: float = 0.02
    x1: float = 0.0
    x2: float = 0.0
    h_aP: float = 1.0
    h_fP: float = 1.25
    rho_fP: float = 0.38
    a_w: float | None = None
    E: float = 2.06e11
    nu: float = 0.3
    internal: bool = False
    k1_mn: float | None = None
    k2_mn: float | None = None


@dataclass(frozen=True)
class GearPairGeometry:
    """Derived transverse geometry of a pair (radii are positive, in metres; angles in radians).

    Positions along the line of action are measured from T1, the point where it touches the
    pinion's base circle: ``s_A`` the start and ``s_E`` the end of the path of contact.
    """

    data: GearPairInput
    alpha_n: float
    beta: float
    alpha_t: float
    alpha_wt: float
    beta_b: float
    a: float
    a_w: float
    tip_alteration: float
    r1: float
    r2: float
    rb1: float
    rb2: float
    rw1: float
    rw2: float
    ra1: float
    ra2: float
    rf1: float
    rf2: float
    p_bt: float
    s_A: float
    s_E: float
    eps_alpha: float
    eps_beta: float
    z_n1: float
    z_n2: float

    @property
    def eps_gamma(self) -> float:
        """Total contact ratio: transverse plus overlap, eps_alpha + eps_beta."""
        return self.eps_alpha + self.eps_beta

    @property
    def p_bn(self) -> float:
        """Normal base pitch."""
        return math.pi * self.data.m_n * math.cos(self.alpha_n)

    @property
    def line_of_action(self) -> float:
        """Length T1T2 of the line of action between the two base-circle tangent points."""
        return self.a_w * math.sin(self.alpha_wt)

    def half_angle(self, gear: int, radius: float) -> float:
        """Half the angular tooth thickness (transverse) at ``radius`` on gear 1 or 2 (ISO 21771)."""
        d = self.data
        z, x, rb = (d.z1, d.x1, self.rb1) if gear == 1 else (d.z2, d.x2, self.rb2)
        alpha_y = math.acos(min(1.0, rb / radius))
        base = (math.pi / 2 + 2 * x * math.tan(self.alpha_n)) / z + involute(self.alpha_t)
        if gear == 2 and d.internal:
            return (math.pi / 2 + 2 * x * math.tan(self.alpha_n)) / z - involute(self.alpha_t) + involute(alpha_y)
        return base - involute(alpha_y)

    def tooth_thickness(self, gear: int, radius: float) -> float:
        """Transverse arc tooth thickness at ``radius``."""
        return 2 * radius * self.half_angle(gear, radius)


def _check_input(g: GearPairInput) -> None:
    if not g.m_n > 0:
        raise GeometryError(f"normal module m_n must be > 0, got {g.m_n:g} m")
    if not g.b > 0:
        raise GeometryError(f"face width b must be > 0, got {g.b:g} m")
    if not 0.0 < g.alpha_n_deg < 45.0:
        raise GeometryError(f"normal pressure angle alpha_n_deg must be in (0, 45) degrees, got {g.alpha_n_deg:g}")
    if not 0.0 <= g.beta_deg < 45.0:
        raise GeometryError(f"helix angle beta_deg of a geometry must be in [0, 45) degrees, got {g.beta_deg:g}")
    for name, z in (("z1", g.z1), ("z2", g.z2)):
        if int(z) != z or z < 3:
            raise GeometryError(f"tooth count {name} must be an integer >= 3, got {z}")
    if g.internal and g.z2 - g.z1 < 1:
        raise GeometryError(f"ring gear: z2 = {g.z2} must exceed the pinion's z1 = {g.z1}")
    for name, value in (("h_aP", g.h_aP), ("h_fP", g.h_fP)):
        if not value > 0:
            raise GeometryError(f"basic rack {name} must be > 0 (in units of m_n), got {value:g}")
    if not 0 <= g.rho_fP:
        raise GeometryError(f"basic rack root radius rho_fP must be >= 0, got {g.rho_fP:g}")
    alpha = math.radians(g.alpha_n_deg)
    limit = (math.pi / 4 - g.h_fP * math.tan(alpha)) * math.cos(alpha) / (1 - math.sin(alpha))
    if g.rho_fP > limit + 1e-12:
        raise GeometryError(f"basic rack root radius rho_fP = {g.rho_fP:g} exceeds the largest that fits, {limit:.4g}")
    if not g.E > 0 or not 0 <= g.nu < 0.5:
        raise GeometryError(f"material needs E > 0 and 0 <= nu < 0.5, got E = {g.E:g} Pa, nu = {g.nu:g}")


def _check_undercut(g: GearPairInput, alpha_t: float, beta: float) -> None:
    """A generating rack whose tip line passes below the interference point cuts the root away (undercut)."""
    for name, z, x in (("pinion (z1)", g.z1, g.x1), ("gear (z2)", g.z2, g.x2)):
        if name.startswith("gear") and g.internal:
            continue  # a ring is cut by a pinion-type tool, not a rack
        x_min = g.h_fP - g.rho_fP * (1 - math.sin(math.radians(g.alpha_n_deg))) \
            - z * math.sin(alpha_t) ** 2 / (2 * math.cos(beta))
        if x < x_min - 1e-9:
            raise GeometryError(
                f"{name} = {z} teeth is undercut: its profile shift {x:g} is below the limit {x_min:.4f} "
                f"(raise x{name[-2]} to at least {x_min:.4f} or use more teeth)"
            )


def pair_geometry(g: GearPairInput) -> GearPairGeometry:
    """The transverse geometry of a pair, with the checks that it meshes (undercut, pointed tips,
    interference, reachable centre distance, contact ratio >= 1)."""
    _check_input(g)
    alpha_n, beta = math.radians(g.alpha_n_deg), math.radians(g.beta_deg)
    alpha_t = math.atan(math.tan(alpha_n) / math.cos(beta))
    beta_b = math.atan(math.tan(beta) * math.cos(alpha_t))
    sign = -1 if g.internal else 1
    z1, z2 = g.z1, sign * g.z2
    m_t = g.m_n / math.cos(beta)
    d1, d2 = z1 * m_t, z2 * m_t
    a = (d1 + d2) / 2
    inv_w = involute(alpha_t) + 2 * math.tan(alpha_n) * (g.x1 + g.x2) / (z1 + z2)
    if inv_w <= 0:
        raise GeometryError(
            f"profile shifts x1 + x2 = {g.x1 + g.x2:g} leave no working pressure angle (inv alpha_wt = {inv_w:.3g})"
        )
    alpha_w0 = inverse_involute(inv_w)
    a_w0 = a * math.cos(alpha_t) / math.cos(alpha_w0)
    if g.a_w is None or g.a_w == 0:
        a_w, alpha_wt = a_w0, alpha_w0
    else:
        a_w = sign * g.a_w
        # closer (external) or farther (internal) than the zero-backlash distance jams the teeth;
        # shifts printed to 4 decimals put a_w0 within 1e-4 m_n of the design value
        short = abs(a_w0) - abs(a_w) if not g.internal else abs(a_w) - abs(a_w0)
        if short > 1e-3 * g.m_n:
            raise GeometryError(
                f"centre distance a_w = {g.a_w * 1e3:.4f} mm cannot be reached: with z1 = {g.z1}, z2 = {g.z2}, "
                f"x1 = {g.x1:g}, x2 = {g.x2:g} the teeth meet without backlash at {abs(a_w0) * 1e3:.4f} mm"
            )
        alpha_wt = math.acos(a * math.cos(alpha_t) / a_w)
    k_tip = 0.0
    if not g.internal:
        k_tip = min(0.0, (a_w - a) / g.m_n - (g.x1 + g.x2))
    k1 = k_tip * g.m_n if g.k1_mn is None else g.k1_mn
    k2 = k_tip * g.m_n if g.k2_mn is None else g.k2_mn
    da1 = d1 + 2 * (g.m_n * (g.h_aP + g.x1) + k1)
    da2 = d2 + 2 * (g.m_n * (g.h_aP + g.x2) + k2)
    df1 = d1 - 2 * g.m_n * (g.h_fP - g.x1)
    df2 = d2 - 2 * g.m_n * (g.h_fP - g.x2)
    db1, db2 = d1 * math.cos(alpha_t), d2 * math.cos(alpha_t)
    if abs(da2) <= abs(db2):
        raise GeometryError(f"ring tip circle ({abs(da2) * 1e3:.3f} mm) lies inside its base circle: no involute")
    if df1 <= 0 or abs(df2) <= 0:
        raise GeometryError("a root circle diameter is not positive: the module is too large for the tooth count")
    _check_undercut(g, alpha_t, beta)
    p_bt = math.pi * m_t * math.cos(alpha_t)
    line = abs(a_w) * math.sin(alpha_wt)
    tip1 = math.sqrt((da1 / 2) ** 2 - (db1 / 2) ** 2)
    tip2 = math.sqrt((da2 / 2) ** 2 - (db2 / 2) ** 2)
    s_E = tip1
    s_A = line - tip2 if not g.internal else tip2 - line
    geom = GearPairGeometry(
        data=g, alpha_n=alpha_n, beta=beta, alpha_t=alpha_t, alpha_wt=alpha_wt, beta_b=beta_b,
        a=abs(a), a_w=abs(a_w), tip_alteration=k_tip * g.m_n,
        r1=d1 / 2, r2=abs(d2) / 2, rb1=db1 / 2, rb2=abs(db2) / 2,
        rw1=db1 / 2 / math.cos(alpha_wt), rw2=abs(db2) / 2 / math.cos(alpha_wt),
        ra1=da1 / 2, ra2=abs(da2) / 2, rf1=df1 / 2, rf2=abs(df2) / 2,
        p_bt=p_bt, s_A=s_A, s_E=s_E, eps_alpha=(s_E - s_A) / p_bt,
        eps_beta=g.b * math.sin(beta) / (math.pi * g.m_n),
        z_n1=g.z1 / (math.cos(beta_b) ** 2 * math.cos(beta)),
        z_n2=(math.inf if g.internal else g.z2 / (math.cos(beta_b) ** 2 * math.cos(beta))),
    )
    _check_tips(geom)
    _check_contact(geom)
    return geom


def _check_tips(geom: GearPairGeometry) -> None:
    for gear, name, radius in ((1, "pinion", geom.ra1), (2, "ring" if geom.data.internal else "gear", geom.ra2)):
        thickness = geom.tooth_thickness(gear, radius)
        if thickness <= 0:
            raise GeometryError(
                f"the {name}'s tooth is pointed: its transverse thickness at the tip circle is "
                f"{thickness * 1e3:.3f} mm (reduce x{gear} or the addendum h_aP)"
            )


def _check_contact(geom: GearPairGeometry) -> None:
    line = geom.line_of_action
    if geom.s_A < 0:
        raise GeometryError(
            f"the {'ring' if geom.data.internal else 'gear'}'s tip cuts into the pinion below its base circle "
            f"(involute interference, {-geom.s_A * 1e3:.3f} mm beyond T1): raise x1 or lower the addendum"
        )
    if not geom.data.internal and geom.s_E > line:
        raise GeometryError(
            f"the pinion's tip cuts into the gear below its base circle (involute interference, "
            f"{(geom.s_E - line) * 1e3:.3f} mm beyond T2): raise x2 or lower the addendum"
        )
    if geom.eps_alpha < 1.0:
        raise GeometryError(
            f"transverse contact ratio eps_alpha = {geom.eps_alpha:.4f} < 1: the pair loses contact between teeth "
            "(lower the centre distance or the shifts, or raise the addendum)"
        )
