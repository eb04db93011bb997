r"""`FlappingWing`: where structure, kinematics and aerodynamics meet.

Modal equations (DESIGN.md), for mass-normalised modes $\int\phi_j\phi_k\,dm = \delta_{jk}$:

$$\ddot q_k + 2\zeta_k\omega_k\dot q_k + \omega_k^2 q_k - (\Omega_x^2 + \Omega_y^2)q_k
  = -\int\phi_k\,[a_{0,z} + \dot\Omega_x y - \dot\Omega_y x + \Omega_z(\Omega_x x + \Omega_y y)]\,dm
    + Q_k(t, q, \dot q).$$

Derivation: a point at $r = (x, y, W)$ in the rotating wing frame has the z acceleration
$\ddot W + (\dot\Omega\times r)_z + (\Omega\times(\Omega\times r))_z + a_{0,z}$, where
$(\dot\Omega\times r)_z = \dot\Omega_x y - \dot\Omega_y x$ and
$(\Omega\times(\Omega\times r))_z = \Omega_z(\Omega_x x + \Omega_y y) - (\Omega_x^2+\Omega_y^2)W$
(the Coriolis term $2\Omega\times\dot W e_z$ has no z part). Newton's law in z,
$\rho\,a_z = -\mathcal{L}W + p$, projected on $\phi_k$ gives the equation above. For single-axis
flapping $\Omega = (\dot\alpha, 0, 0)$ it reads

$$\ddot q_k + 2\zeta_k\omega_k\dot q_k + (\omega_k^2 - \dot\alpha^2)q_k
  = -\ddot\alpha\int y\,\phi_k\,dm + Q_k,$$

i.e. eq. 5 of `000_458aeb0ddcb5d5c1.txt` with the opposite sign of the inertial term: the
inertial load opposes the acceleration of each wing point, $\ddot\alpha y$, exactly as the
velocity of eq. 3, $\dot R_z = \dot\alpha y + \dot W$, implies. The paper's printed $+\ddot\alpha$
would make the inertial load and the drag of eq. 8 (which opposes $\dot\alpha y$) act as if
one of them had the wrong sign. Modal damping $\zeta_k$ is added after the fact, as in the paper.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from .aero import AbstractAero
from .kinematics import AbstractKinematics
from .modes import Modes
from .wing import TIP_DEFLECTION_NAMES, TIP_TWIST_NAMES


class FlappingWing(eqx.Module):
    """The reduced-order flexible flapping-wing model (one pytree).

    **Arguments:**

    - `modes`: `Modes` of the wing.
    - `kinematics`: an `AbstractKinematics` (e.g. `Sinusoidal`).
    - `aero`: an `AbstractAero` (`Vacuum`, `NormalDrag`).
    - `gravity`: optional gravitational acceleration g [m/s^2] along the inertial -Z axis;
      adds $\\int\\phi_k g_z\\,dm = g_z S^{(0)}_k$ with $g_z = -g R_{ZZ}(t)$ the wing-normal
      component ($R$ from the kinematics). None (default) leaves gravity out.

    The state is $z = (q, \\dot q)$, shape (2n,), followed by the aerodynamic model's
    augmented states (`aero.state_count`, e.g. the circulation lag of `QuasiSteady`), if any.
    """

    modes: Modes
    kinematics: AbstractKinematics
    aero: AbstractAero
    gravity: Float[Array, ""] | None = eqx.field(
        converter=lambda x: None if x is None else jnp.asarray(x, dtype=jnp.float64),
        default=None)

    @property
    def period(self) -> Array:
        return self.kinematics.period

    @property
    def state_size(self) -> int:
        return 2 * self.modes.count + self.aero.state_count(self.modes)

    def reduced(self) -> ReducedSystem:
        """The modal equations with every spanwise integral done once (see `ReducedSystem`)."""
        md = self.modes
        added = self.aero.added_mass_matrix(md)
        mass_inverse = None if added is None else jnp.linalg.inv(jnp.eye(md.count) + added)
        return ReducedSystem(
            natural_frequency=md.natural_frequency,
            damping_ratio=md.damping_ratio,
            mass_moment_0=md.mass_moment_0,
            mass_moment_x=md.mass_moment_x,
            mass_moment_y=md.mass_moment_y,
            modes=md,
            kinematics=self.kinematics,
            aero=self.aero.prepare(md, self.kinematics),
            gravity=self.gravity,
            mass_inverse=mass_inverse,
        )

    def acceleration(self, t, q, qdot, xa=None) -> Float[Array, " n"]:
        """Modal acceleration $\\ddot q$ [kg^{1/2} m/s^2] from the modal equations above
        (`xa`: the aerodynamic states, for a model that has them)."""
        return self.reduced().acceleration(t, q, qdot, xa)

    def vector_field(self, t, z, args=None):
        """dz/dt for diffrax: $z = (q, \\dot q)$."""
        return self.reduced().vector_field(t, z, args)

    # ---- outputs -------------------------------------------------------------------------
    def strain(self, z) -> Float[Array, "... g"]:
        """Strain at every gauge [-] (not microstrain) for states z (..., 2n)."""
        q = z[..., : self.modes.count]
        return q @ self.modes.gauge_strain.T

    def tip_deflection(self, z) -> Float[Array, ...]:
        """Deflection W at the wing tip on the strip line x = 0 [m]."""
        q = z[..., : self.modes.count]
        return q @ self.modes.tip_shape

    def tip_twist(self, z) -> Float[Array, ...]:
        """Twist of the tip section, dW/dx at the tip [rad] (small angles)."""
        q = z[..., : self.modes.count]
        if self.modes.tip_twist is None:
            return jnp.zeros(q.shape[:-1])
        return q @ self.modes.tip_twist

    def output(self, name: str, z) -> Array:
        """A named output for states z: a gauge name (strain, microstrain), 'tip' [m] or
        'twist' (tip twist [rad])."""
        if name in TIP_DEFLECTION_NAMES:
            return self.tip_deflection(z)
        if name in TIP_TWIST_NAMES:
            return self.tip_twist(z)
        return 1e6 * self.strain(z)[..., self.modes.gauge_index(name)]


class ReducedSystem(eqx.Module):
    """The modal equations ready to integrate: the spanwise integrals that do not depend on time
    are done once, so each evaluation of the vector field costs O(n^2), not O(n m).

    Rigid inertial load:
    $-\\int\\phi_k[a_{0,z} + \\dot\\Omega_x y - \\dot\\Omega_y x + \\Omega_z(\\Omega_x x
    + \\Omega_y y)]\\,dm = -a_{0,z} S^{(0)}_k - (\\dot\\Omega_x + \\Omega_z\\Omega_y) S^{(y)}_k
    - (\\Omega_z\\Omega_x - \\dot\\Omega_y) S^{(x)}_k$ with the mass moments
    $S^{(0)}_k = \\int\\phi_k\\,dm$, $S^{(x)}_k = \\int x\\,\\phi_k\\,dm$ and
    $S^{(y)}_k = \\int y\\,\\phi_k\\,dm$ held by `Modes`.
    """

    natural_frequency: Float[Array, " n"]
    damping_ratio: Float[Array, " n"]
    mass_moment_0: Float[Array, " n"]
    mass_moment_x: Float[Array, " n"]
    mass_moment_y: Float[Array, " n"]
    modes: Modes
    kinematics: AbstractKinematics
    aero: AbstractAero
    gravity: Float[Array, ""] | None = None
    # (I + M_a)^-1 when the aerodynamics has an added-mass matrix (two-way quasi-steady).
    mass_inverse: Float[Array, "n n"] | None = None

    @property
    def period(self):
        return self.kinematics.period

    def _gravity_z(self, t):
        if self.gravity is None:
            return None
        return -self.gravity * self.kinematics.rotation(t)[2, 2]

    def acceleration(self, t, q, qdot, xa=None):
        return self._acceleration(self.kinematics.motion(t), q, qdot, self._gravity_z(t), xa)

    def _acceleration(self, mo, q, qdot, gz=None, xa=None):
        w, wd = mo.omega, mo.omega_dot
        inertial = -(
            mo.acceleration[2] * self.mass_moment_0
            + (wd[0] + w[2] * w[1]) * self.mass_moment_y
            + (w[2] * w[0] - wd[1]) * self.mass_moment_x
        )
        stiffness = self.natural_frequency**2 - (w[0] ** 2 + w[1] ** 2)
        damping = 2.0 * self.damping_ratio * self.natural_frequency
        if xa is None:
            aero = self.aero.modal_force(self.modes, mo, q, qdot)
        else:
            aero = self.aero.modal_force(self.modes, mo, q, qdot, xa=xa)
        if gz is not None:
            inertial = inertial + gz * self.mass_moment_0
        acc = -damping * qdot - stiffness * q + inertial + aero
        if self.mass_inverse is not None:
            acc = self.mass_inverse @ acc
        return acc

    def vector_field(self, t, z, args=None):
        n = self.natural_frequency.shape[-1]
        if self.aero.state_count(self.modes) == 0:
            q, qdot = z[:n], z[n:]
            return jnp.concatenate([qdot, self.acceleration(t, q, qdot)])
        mo = self.kinematics.motion(t)
        return self._augmented_rate(mo, z, self._gravity_z(t))

    def _augmented_rate(self, mo, z, gz):
        # z = (q, qdot, xa): the modal equations and the aerodynamic states' own equations
        n = self.natural_frequency.shape[-1]
        q, qdot, xa = z[:n], z[n:2 * n], z[2 * n:]
        acc = self._acceleration(mo, q, qdot, gz, xa)
        return jnp.concatenate([qdot, acc, self.aero.state_rate(self.modes, mo, q, qdot, xa)])

    def phase_vector_field(self, tau, z, args=None):
        """dz/dtau = T dz/dt at the phase tau = t/T."""
        n = self.natural_frequency.shape[-1]
        if self.aero.state_count(self.modes) == 0:
            q, qdot = z[:n], z[n:]
            acc = self._acceleration(self.kinematics.phase_motion(tau), q, qdot,
                                     self._gravity_z(self.period * tau))
            return self.period * jnp.concatenate([qdot, acc])
        mo = self.kinematics.phase_motion(tau)
        return self.period * self._augmented_rate(mo, z, self._gravity_z(self.period * tau))
