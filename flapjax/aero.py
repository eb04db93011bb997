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
from typing import Literal

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._checks import ConfigError, check_nonnegative
from .kinematics import FrameMotion
from .structure import Modes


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

    - `C`: drag (general aerodynamic) coefficient [-] (alias of `drag_coefficient`).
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
        check_nonnegative("aero.C", self.C)
        check_nonnegative("aero.density", self.density)
        if self.coupling not in ("two-way", "one-way"):
            raise ConfigError(
                f"aero.coupling must be 'two-way' or 'one-way', got {self.coupling!r}"
            )
        if not isinstance(self.linearised, bool):
            raise ConfigError(f"aero.linearised must be true or false, got {self.linearised!r}")

    @property
    def drag_coefficient(self):
        return self.C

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
        if kinematics.translating or not kinematics.single_axis or not self.linear_in_state:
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
