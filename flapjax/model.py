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

**Modes that also move in the plane** (plate modes, $\phi_k = (U_k, V_k, W_k)$, mass-normalised
$\int\phi_j\cdot\phi_k\,dm = \delta_{jk}$). A point at $r = r_0 + u$, $r_0 = (x, y, 0)$,
$u = \sum_j\phi_j q_j$, has the absolute acceleration (wing-frame components)

$$a = a_0 + \dot\Omega\times r + \Omega\times(\Omega\times r) + 2\Omega\times\dot u
  + \ddot u.$$

Projecting $\rho a = -\mathcal{L}u + p$ on $\phi_k$, with the mass tensors
$B_{kj,il} = \int\phi_{k,i}\phi_{j,l}\,dm$ and moments $S_{k,ia} = \int\phi_{k,i}\rho_a\,dm$,
$\rho = (1, x, y)$, and the identities $\phi_k\cdot(\omega\times\phi_j) =
\epsilon_{iml}\,\omega_m\,\phi_{k,i}\phi_{j,l}$ and
$\phi_k\cdot(\Omega\times(\Omega\times\phi_j)) = (\Omega\cdot\phi_k)(\Omega\cdot\phi_j)
- |\Omega|^2\phi_k\cdot\phi_j$:

$$\ddot q + 2\zeta\omega\dot q + \omega^2 q + [G(\dot\Omega) + C(\Omega)]\,q
  + 2G(\Omega)\,\dot q = -F(a_0, \Omega, \dot\Omega) + Q,$$

$G_{kj}(\omega) = \epsilon_{iml}\,\omega_m B_{kj,il}$ (antisymmetric: the gyroscopic coupling
$2\Omega\times\dot u$ and the Euler term $\dot\Omega\times u$),
$C_{kj}(\Omega) = \Omega_i\Omega_l B_{kj,il} - |\Omega|^2\delta_{kj}$ (centrifugal), and the
rigid load $F_k = \int\phi_k\cdot[a_0 + \dot\Omega\times r_0 + \Omega\times(\Omega\times r_0)]\,dm
= a_{0,i}S_{k,i1} + \epsilon_{imn}\dot\Omega_m S_{k,in} + \Omega_i\Omega_n S_{k,in}
- |\Omega|^2 (S_{k,xx} + S_{k,yy})$ (n over x, y). Gravity adds $\int\phi_k\cdot g\,dm$ with
$g$ in wing axes. For transverse-only modes ($U = V = 0$: $B_{kj,zz} = \delta_{kj}$, every other
component zero) $G = 0$, $C = -(\Omega_x^2 + \Omega_y^2)I$ and $F$ is the z load above: the
equation is exactly the transverse one, which is what the code evaluates for modes without
`mass_coupling` (tested to round-off against the general form, and the general form against a
point-mass evaluation of $a$).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .aero import AbstractAero
from .kinematics import AbstractKinematics
from .modes import Modes
from .wing import TIP_DEFLECTION_NAMES, TIP_TWIST_NAMES

#: the Levi-Civita symbol eps_{ijk}.
_LEVI_CIVITA = np.zeros((3, 3, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _LEVI_CIVITA[_i, _j, _k], _LEVI_CIVITA[_i, _k, _j] = 1.0, -1.0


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
        moments = gyro = None
        if md.mass_coupling is not None:
            z_row = jnp.stack([md.mass_moment_0, md.mass_moment_x, md.mass_moment_y], -1)
            moments = jnp.concatenate([md.inplane_moment, z_row[:, None, :]], axis=1)
            gyro = jnp.einsum("iml,kjil->mkj", _LEVI_CIVITA, md.mass_coupling)
        return ReducedSystem(
            moments=moments, gyroscopic=gyro,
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
    # in-plane modes only: S_{k,ia} (n, 3, 3) and eps_{iml} B_{kj,il} (3, n, n) (module doc)
    moments: Float[Array, "n 3 3"] | None = None
    gyroscopic: Float[Array, "3 n n"] | None = None

    @property
    def period(self):
        return self.kinematics.period

    def _gravity_z(self, t):
        if self.gravity is None:
            return None
        if self.moments is not None:  # the whole vector in wing axes: -g R^T e_Z
            return -self.gravity * self.kinematics.rotation(t)[2, :]
        return -self.gravity * self.kinematics.rotation(t)[2, 2]

    def acceleration(self, t, q, qdot, xa=None):
        return self._acceleration(self.kinematics.motion(t), q, qdot, self._gravity_z(t), xa)

    def _aero_force(self, mo, q, qdot, xa, force):
        if force is not None:  # given (held fixed: the linear part's Jacobian)
            return force
        if xa is None:
            return self.aero.modal_force(self.modes, mo, q, qdot)
        return self.aero.modal_force(self.modes, mo, q, qdot, xa=xa)

    def _acceleration(self, mo, q, qdot, gz=None, xa=None, force=None):
        if self.moments is not None:
            return self._acceleration_3d(mo, q, qdot, gz, xa, force)
        w, wd = mo.omega, mo.omega_dot
        inertial = -(
            mo.acceleration[2] * self.mass_moment_0
            + (wd[0] + w[2] * w[1]) * self.mass_moment_y
            + (w[2] * w[0] - wd[1]) * self.mass_moment_x
        )
        stiffness = self.natural_frequency**2 - (w[0] ** 2 + w[1] ** 2)
        damping = 2.0 * self.damping_ratio * self.natural_frequency
        aero = self._aero_force(mo, q, qdot, xa, force)
        if gz is not None:
            inertial = inertial + gz * self.mass_moment_0
        acc = -damping * qdot - stiffness * q + inertial + aero
        if self.mass_inverse is not None:
            acc = self.mass_inverse @ acc
        return acc

    def _acceleration_3d(self, mo, q, qdot, g=None, xa=None, force=None):
        # modes with in-plane parts: the general modal equation of the module docstring
        w, wd, a0 = mo.omega, mo.omega_dot, mo.acceleration
        S, B = self.moments, self.modes.mass_coupling
        Sr = S[:, :, 1:]  # int phi_k,i (x, y) dm: r0 has no z component
        rigid = (S[:, :, 0] @ a0
                 + jnp.einsum("imn,m,kin->k", _LEVI_CIVITA[:, :, :2], wd, Sr)
                 + jnp.einsum("i,n,kin->k", w, w[:2], Sr)
                 - (w @ w) * (Sr[:, 0, 0] + Sr[:, 1, 1]))
        if g is not None:
            rigid = rigid - S[:, :, 0] @ g
        n = q.shape[-1]
        coupling = (jnp.einsum("m,mkj->kj", wd, self.gyroscopic)
                    + jnp.einsum("i,l,kjil->kj", w, w, B) - (w @ w) * jnp.eye(n))
        gyro = 2.0 * jnp.einsum("m,mkj->kj", w, self.gyroscopic)
        damping = 2.0 * self.damping_ratio * self.natural_frequency
        aero = self._aero_force(mo, q, qdot, xa, force)
        acc = (-damping * qdot - self.natural_frequency**2 * q - coupling @ q - gyro @ qdot
               - rigid + aero)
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
        return self._rate_of_parts(mo, z[:n], z[n:2 * n], z[2 * n:], gz)

    def _rate_of_parts(self, mo, q, qdot, xa, gz):
        acc = self._acceleration(mo, q, qdot, gz, xa)
        return jnp.concatenate([qdot, acc, self.aero.state_rate(self.modes, mo, q, qdot, xa)])

    def phase_rate_of_parts(self, tau, q, qdot, xa):
        """`phase_vector_field` of a model with aerodynamic states from the parts
        (q, qdot, xa) of the state: a tangent along (q, qdot) alone then has no x_a part
        (a concatenated state would carry zeros through the force)."""
        mo = self.kinematics.phase_motion(tau)
        return self.period * self._rate_of_parts(mo, q, qdot, xa,
                                                 self._gravity_z(self.period * tau))

    @property
    def has_jacobian(self) -> bool:
        """`phase_jacobian` is available (static): no aerodynamic states and an aerodynamic
        model with `force_jacobian` (quasi-steady strips)."""
        return self.aero.state_count(self.modes) == 0 and self.aero.has_force_jacobian

    def phase_jacobian(self, tau, z):
        """(dz/dtau, its Jacobian d(dz/dtau)/dz (2n, 2n)) for `has_jacobian`. The force and
        its Jacobian come from `force_jacobian`; the rest of the modal equation is linear in
        (q, qdot) given the force, and its Jacobian is taken with the force held fixed, then
        the force's added through the same (I + M_a)^-1."""
        n = self.natural_frequency.shape[-1]
        q, qdot = z[:n], z[n:]
        mo = self.kinematics.phase_motion(tau)
        gz = self._gravity_z(self.period * tau)
        force, Fq, Fqd = self.aero.force_jacobian(self.modes, mo, q, qdot)
        acc_of = lambda a, b: self._acceleration(mo, a, b, gz, force=force)  # noqa: E731
        Aq, Aqd = jax.jacfwd(acc_of, argnums=(0, 1))(q, qdot)
        if self.mass_inverse is not None:
            Fq, Fqd = self.mass_inverse @ Fq, self.mass_inverse @ Fqd
        J = jnp.block([[jnp.zeros((n, n)), jnp.eye(n)], [Aq + Fq, Aqd + Fqd]])
        return self.period * jnp.concatenate([qdot, acc_of(q, qdot)]), self.period * J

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
