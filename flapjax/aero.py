r"""Aerodynamic modal forces.

The modal force is the virtual work of the pressure, $Q_k = \int p\,\phi_k\,dA$
(eqs. 10-13 of `000_458aeb0ddcb5d5c1.txt`), evaluated at the quadrature points of `Modes`.

The normal velocity of a wing point relative to still air (z component, wing axes) is
$u_n = u_r + \dot W$ with the rigid part $u_r = (\Omega\times r)_z + v_{0,z}
= \Omega_x y - \Omega_y x + v_{0,z}$, evaluated on the strip reference line x = 0 (the pressure is
assumed uniform along the chord, as in the paper).
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import Literal

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from .errors import InputError
from .kinematics import FrameMotion
from .modes import Modes
from .params import check_leaf


def _f(x) -> Array:
    return jnp.asarray(x, dtype=jnp.float64)


class AbstractAero(eqx.Module):
    """An aerodynamic model: the modal force $Q_k(t, q, \\dot q)$."""

    @abc.abstractmethod
    def modal_force(self, modes: Modes, motion: FrameMotion, q, qdot) -> Float[Array, " n"]:
        """Aerodynamic modal force $Q_k = \\int p\\,\\phi_k\\,dA$ [N kg^{-1/2}], shape (n,)."""

    @property
    @abc.abstractmethod
    def linear_in_state(self) -> bool:
        """True when Q is affine in (q, qdot): one Newton step gives the periodic orbit."""

    def added_mass_matrix(self, modes: Modes):
        """Modal added mass (n, n) moved to the left-hand side, or None (default)."""
        return None

    def prepare(self, modes: Modes, kinematics) -> AbstractAero:
        """An equivalent model with time-independent spanwise integrals done once.

        Called once per solve, outside the time loop. The default is the model itself.
        """
        return self


def rigid_normal_velocity(modes: Modes, motion: FrameMotion) -> Array:
    """u_r = (Omega x r)_z + v0_z = Omega_x y - Omega_y x + v0_z at the quadrature points [m/s]."""
    return motion.omega[0] * modes.y - motion.omega[1] * modes.x + motion.velocity[2]


class Vacuum(AbstractAero):
    """No aerodynamic load: Q = 0."""

    def modal_force(self, modes, motion, q, qdot):
        return jnp.zeros_like(qdot)

    @property
    def linear_in_state(self):
        return True


class NormalDrag(AbstractAero):
    r"""Quasi-steady normal drag $p = -\tfrac12\rho C u_n|u_n|$ (eq. 7 of `000_...txt`).

    **Arguments:**

    - `C`: drag (general aerodynamic) coefficient [-].
    - `density`: fluid density $\rho_f$ [kg/m^3]; 0 is vacuum.
    - `coupling`: `"two-way"` keeps the elastic velocity $\dot W$ in $u_n$; `"one-way"` uses the
      rigid velocity only (the force $Q_A$ of eq. 13, a function of time alone).
    - `linearised`: if True (the paper), $u_n|u_n|$ is expanded to first order in $\dot W$:
      $u_r|u_r| + 2|u_r|\dot W$, which gives $Q_{A,k}$ and the aerodynamic damping
      $Q_{\zeta,k}$ of eq. 13 (the paper's $\mathrm{sgn}(\dot R)$ is the sign of $u_r$). If False,
      $p = -\tfrac12\rho C u_n|u_n|$ with the full $u_n$ and no term dropped.
    """

    C: Float[Array, ""] = eqx.field(converter=_f)
    density: Float[Array, ""] = eqx.field(converter=_f)
    # static: choose code paths (which terms exist), never swept continuously.
    coupling: Literal["two-way", "one-way"] = eqx.field(static=True, default="two-way")
    linearised: bool = eqx.field(static=True, default=True)

    def __check_init__(self):
        check_leaf("aero.C", self.C)
        check_leaf("aero.density", self.density)
        if self.coupling not in ("two-way", "one-way"):
            raise InputError(
                f"aero.coupling must be 'two-way' or 'one-way', got {self.coupling!r}"
            )
        if not isinstance(self.linearised, bool):
            raise InputError(f"aero.linearised must be true or false, got {self.linearised!r}")

    @property
    def linear_in_state(self):
        return self.linearised or self.coupling == "one-way"

    def pressure(self, modes: Modes, motion: FrameMotion, qdot) -> Array:
        """Pressure at the quadrature points [Pa] (positive along +z)."""
        ur = rigid_normal_velocity(modes, motion)
        k = -0.5 * self.density * self.C
        if self.coupling == "one-way":
            return k * ur * jnp.abs(ur)
        wdot = qdot @ modes.shape
        if self.linearised:
            return k * (ur * jnp.abs(ur) + 2.0 * jnp.abs(ur) * wdot)
        un = ur + wdot
        return k * un * jnp.abs(un)

    def modal_force(self, modes, motion, q, qdot):
        return modes.integral_dA(self.pressure(modes, motion, qdot))

    def prepare(self, modes, kinematics):
        # Separable when u_r = Omega_x y (no translation of the origin) and the pressure is
        # polynomial in Wdot: u_r|u_r| = Omega_x|Omega_x| y^2 and |u_r| = |Omega_x| y (y >= 0).
        if (kinematics.translating or not kinematics.single_axis or not self.linear_in_state
                or kinematics.flight_velocity is not None):
            return self
        k = -0.5 * self.density * self.C
        w = modes.area
        forcing = k * modes.shape @ (w * modes.y**2)
        if self.coupling == "one-way":
            damping = jnp.zeros((modes.count, modes.count))
        else:
            damping = 2.0 * k * (modes.shape * (w * modes.y)) @ modes.shape.T
        return ProjectedNormalDrag(forcing=forcing, damping=damping)


class ProjectedNormalDrag(AbstractAero):
    r"""`NormalDrag` (linearised or one-way) projected on the modes, for rotation-only motion.

    $Q_k = a_k\,\Omega_x|\Omega_x| + |\Omega_x|\sum_r B_{kr}\dot q_r$ with
    $a_k = -\tfrac12\rho C\int y^2 W_k\,dA$ ($Q_{A,k}$ of eq. 13 of `000_...txt`) and
    $B_{kr} = -\rho C\int y\,W_k W_r\,dA$ ($Q_{\zeta,k}$, the aerodynamic damping).
    Built by `NormalDrag.prepare`; not meant to be constructed by hand.
    """

    forcing: Float[Array, " n"]
    damping: Float[Array, "n n"]

    def modal_force(self, modes, motion, q, qdot):
        wx = motion.omega[0]
        return self.forcing * wx * jnp.abs(wx) + jnp.abs(wx) * (self.damping @ qdot)

    @property
    def linear_in_state(self):
        return True


# ---- quasi-steady strip theory --------------------------------------------------------------
def dickinson_lift(alpha):
    r"""$C_L(\alpha) = 0.225 + 1.58\sin(2.13\alpha - 7.2)$, alpha in degrees inside
    (`004_...txt` eq. 1.10, the fit of Dickinson et al. 1999); `alpha` in radians."""
    a = jnp.rad2deg(alpha)
    return 0.225 + 1.58 * jnp.sin(jnp.deg2rad(2.13 * a - 7.2))


def dickinson_drag(alpha):
    r"""$C_D(\alpha) = 1.92 - 1.55\cos(2.04\alpha - 9.82)$, alpha in degrees inside
    (`004_...txt` eq. 1.11); `alpha` in radians."""
    a = jnp.rad2deg(alpha)
    return 1.92 - 1.55 * jnp.cos(jnp.deg2rad(2.04 * a - 9.82))


def dickinson_center_of_pressure(alpha):
    r"""Centre of pressure of the translational force, fraction of the chord from the leading
    edge: $0.82\alpha/\pi + 0.05$ (Dickinson, Lehmann & Sane 1999, Science 284, a fit to the
    same robotic-wing data as eqs. 1.10-1.11; not in the source documents)."""
    return 0.82 * alpha / jnp.pi + 0.05


class StripState(eqx.Module):
    """Section kinematics at the quadrature points (each an array over the points).

    `vx`, `vz`: chordwise and normal velocity of the section's reference point (wing-frame
    x = 0, the pitch axis) relative to still air [m/s], `vz` measured against the (twisted)
    chord; `speed` $U = \\sqrt{v_x^2 + v_z^2}$; `alpha`: angle of attack in $[0, \\pi/2]$ [rad];
    `pitch_rate`: rotation rate of the section about the span axis [rad/s]; `accel_mid`:
    normal acceleration of the mid-chord point from the rigid motion [m/s^2]; `chord`,
    `x_le`, `x_mid` [m]; `axis_fraction`: position of the pitch axis from the leading edge
    [fraction of the chord].
    """

    vx: Array
    vz: Array
    speed: Array
    alpha: Array
    pitch_rate: Array
    accel_mid: Array
    chord: Array
    x_le: Array
    x_mid: Array
    axis_fraction: Array


def strip_state(modes: Modes, motion: FrameMotion, q, qdot, two_way: bool) -> StripState:
    """Per-point section kinematics (see `StripState`) for the strip-theory terms."""
    if modes.chord is None or modes.leading_edge is None:
        raise InputError("quasi-steady aerodynamics needs modes with chord and leading-edge "
                          "data (cantilever, beam or table modes built by flapjax)")
    w, wd, v0, a0 = motion.omega, motion.omega_dot, motion.velocity, motion.acceleration
    y, c, le = modes.y, modes.chord, modes.leading_edge
    xm = le - c / 2
    vx = v0[0] - w[2] * y
    vz = v0[2] + w[0] * y
    pitch = jnp.broadcast_to(w[1], y.shape)
    if two_way:
        dx = modes.shape_dx if modes.shape_dx is not None else jnp.zeros_like(modes.shape)
        w_ref = qdot @ (modes.shape - modes.x * dx)  # W' at x = 0
        twist = q @ dx
        twist_rate = qdot @ dx
        vz = vz + w_ref - twist * vx
        pitch = pitch - twist_rate
    speed = jnp.sqrt(vx**2 + vz**2)
    alpha = jnp.arctan2(jnp.abs(vz), jnp.abs(vx))
    accel = a0[2] + wd[0] * y - wd[1] * xm + w[2] * (w[0] * xm + w[1] * y)
    return StripState(vx=vx, vz=vz, speed=speed, alpha=alpha, pitch_rate=pitch,
                      accel_mid=accel, chord=c, x_le=le, x_mid=xm, axis_fraction=le / c)


class AbstractStripTerm(eqx.Module):
    """One term of `QuasiSteady`: a normal force per unit span and its centre of pressure."""

    @abc.abstractmethod
    def normal_force(self, s: StripState, density) -> tuple[Array, Array]:
        """(force per unit span along +z [N/m], x of its centre of pressure [m])."""

    def added_mass_density(self, s_chord) -> Array | None:
        """Added mass per unit span at mid-chord [kg/m] (None if the term has none)."""
        return None


class Translational(AbstractStripTerm):
    r"""Translational (leading-edge-vortex) force normal to the wing, `004_...txt` eq. 1.9 per
    strip: $F' = -\mathrm{sgn}(v_z)\tfrac12\rho c U^2\sqrt{C_L^2(\alpha) + C_D^2(\alpha)}$,
    at the centre of pressure `center_of_pressure(alpha)` (fraction of the chord from the
    leading edge). Any coefficient functions of alpha [rad] may replace the defaults.

    `sign_width` [m/s] (default 0: eq. 1.9 as printed) replaces $\mathrm{sgn}(v_z)$ by
    $\tanh(v_z/w)$. Eq. 1.9 keeps $|F'| = 0.39\,\tfrac12\rho c U^2$ at $\alpha = 0$ (the
    $C_D(0)$ of eq. 1.11), so the force jumps when $v_z$ changes sign; a two-way wing can then
    chatter about $v_z = 0$ and the periodic solve does not converge (the flapping rotor
    above 6 rev/s). A width of a few cm/s, small against the section speeds, removes it.
    Static (a setting, not a fitted parameter)."""

    lift: Callable = eqx.field(static=True, default=dickinson_lift)
    drag: Callable = eqx.field(static=True, default=dickinson_drag)
    center_of_pressure: Callable = eqx.field(static=True, default=dickinson_center_of_pressure)
    sign_width: float = eqx.field(static=True, default=0.0)

    def normal_force(self, s, density):
        cn = jnp.sqrt(self.lift(s.alpha) ** 2 + self.drag(s.alpha) ** 2)
        if self.sign_width > 0:
            # eq. 1.9 keeps |F| = 0.39 q c at alpha = 0 (C_D(0) of eq. 1.11), so the force
            # jumps when v_z changes sign; a two-way wing can then chatter about v_z = 0 and
            # the periodic solve does not converge. tanh(v_z / width) smooths the jump.
            sgn = jnp.tanh(s.vz / self.sign_width)
        else:
            sgn = jnp.sign(s.vz)
        f = -sgn * 0.5 * density * s.chord * s.speed**2 * cn
        return f, s.x_le - self.center_of_pressure(s.alpha) * s.chord


class Rotational(AbstractStripTerm):
    r"""Rotational-circulation force, `004_...txt` eqs. 1.13-1.14 per strip:
    $F' = -C_{rot}\rho U c^2\,\omega_y$ with $C_{rot} = \pi(0.75 - \hat x_0)$, $\hat x_0$ the
    pitch axis from the leading edge (fraction of the chord). Sign: thin-airfoil theory, the
    rotation's normal velocity at the three-quarter chord point, $\omega_y(0.75 - \hat x_0)c$,
    acts like a normal velocity of the plate; the force opposes it. At the quarter chord."""

    def normal_force(self, s, density):
        c_rot = jnp.pi * (0.75 - s.axis_fraction)
        return -c_rot * density * s.speed * s.chord**2 * s.pitch_rate, s.x_le - 0.25 * s.chord


class AddedMass(AbstractStripTerm):
    r"""Added mass of the accelerated air, `004_...txt` eq. 1.8 per strip:
    $F' = -\rho\tfrac{\pi}{4}c^2 a_{mid}$, the non-circulatory normal force of a thin plate from
    the normal acceleration of its mid-chord. The elastic part $\ddot W$ (two-way) enters as the
    added-mass matrix $\rho\tfrac{\pi}{4}\int c^2 W_j W_k\,dy$ on the left-hand side."""

    def normal_force(self, s, density):
        return -density * jnp.pi / 4 * s.chord**2 * s.accel_mid, s.x_mid

    def added_mass_density(self, chord):
        return jnp.pi / 4 * chord**2


class QuasiSteady(AbstractAero):
    r"""Quasi-steady strip-theory aerodynamics: a sum of `terms` (default: `Translational`,
    `Rotational`, `AddedMass`), `004_...txt` eqs. 1.6-1.14.

    Each strip (spanwise quadrature station) moves with the rigid motion plus, in the two-way
    model, the elastic velocity at its pitch axis (x = 0), its elastic twist (which tilts the
    chord against the flow) and twist rate (which adds to the pitch rate). Each term's force per
    unit span is spread over the chord as a linear pressure with the term's centre of
    pressure as centroid, $p(x) = F'/c\,[1 + 12(x_{cp} - x_m)(x - x_m)/c^2]$, and projected on the
    modes ($Q_k = \int p W_k dA$, exact for shapes linear along the chord).

    **Arguments:** `density` [kg/m^3]; `terms`; `coupling` `"two-way"` or `"one-way"`.
    """

    density: Float[Array, ""] = eqx.field(converter=_f)
    terms: tuple = (Translational(), Rotational(), AddedMass())
    coupling: Literal["two-way", "one-way"] = eqx.field(static=True, default="two-way")

    def __check_init__(self):
        check_leaf("aero.density", self.density)
        if self.coupling not in ("two-way", "one-way"):
            raise InputError(
                f"aero.coupling must be 'two-way' or 'one-way', got {self.coupling!r}")

    @property
    def linear_in_state(self):
        return False

    def pressure(self, modes, motion, q, qdot):
        """Pressure at the quadrature points [Pa] along +z."""
        s = strip_state(modes, motion, q, qdot, self.coupling == "two-way")
        p = jnp.zeros_like(s.chord)
        for term in self.terms:
            f, xcp = term.normal_force(s, self.density)
            p = p + f / s.chord * (1.0 + 12.0 * (xcp - s.x_mid) * (modes.x - s.x_mid)
                                   / s.chord**2)
        return p

    def modal_force(self, modes, motion, q, qdot):
        return modes.integral_dA(self.pressure(modes, motion, q, qdot))

    def added_mass_matrix(self, modes):
        """$\\rho\\int m_a(y) W_j(x_m) W_k(x_m)\\,dy$ for the two-way model (None otherwise)."""
        if self.coupling != "two-way":
            return None
        dens = [t.added_mass_density(modes.chord) for t in self.terms]
        dens = [d for d in dens if d is not None]
        if not dens:
            return None
        dx = modes.shape_dx if modes.shape_dx is not None else jnp.zeros_like(modes.shape)
        xm = modes.leading_edge - modes.chord / 2
        w_mid = modes.shape + (xm - modes.x) * dx  # W at mid-chord of each strip
        # area weights / chord = spanwise weight of each point (points of a strip share it)
        wy = modes.area / modes.chord
        return self.density * (w_mid * (wy * sum(dens))) @ w_mid.T
