r"""Rigid motion of the wing frame as pure functions of time.

A kinematics object gives the rotation $R(t)$ from wing axes to inertial axes and the position
$r_0(t)$ of the wing-frame origin (a point on the flapping axis). Angular velocity and
acceleration in wing axes, $\Omega^\times = R^\top\dot R$ and $\dot\Omega$, and the origin
acceleration $a_0 = R^\top\ddot r_0$ come from forward-mode autodiff (`jax.jvp`) of these
functions; nothing is differentiated by hand.
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._checks import check_nonnegative, check_positive


def _f(x) -> Array:
    return jnp.asarray(x, dtype=jnp.float64)


def rot_x(angle):
    c, s = jnp.cos(angle), jnp.sin(angle)
    one, zero = jnp.ones_like(angle), jnp.zeros_like(angle)
    return jnp.stack(
        [jnp.stack([one, zero, zero]), jnp.stack([zero, c, -s]), jnp.stack([zero, s, c])]
    )


class FrameMotion(eqx.Module):
    """Rigid motion of the wing frame at one instant, in wing axes (SI units)."""

    omega: Float[Array, 3]  # angular velocity [rad/s]
    omega_dot: Float[Array, 3]  # angular acceleration [rad/s^2]
    velocity: Float[Array, 3]  # origin velocity [m/s]
    acceleration: Float[Array, 3]  # origin acceleration [m/s^2]


class AbstractKinematics(eqx.Module):
    """Rigid wing-frame motion. Subclasses define `rotation`, `origin` and `period`."""

    @abc.abstractmethod
    def rotation(self, t) -> Float[Array, "3 3"]:
        """R(t): wing axes -> inertial axes."""

    def origin(self, t) -> Float[Array, 3]:
        """r0(t): wing-frame origin in inertial axes [m]. Fixed at zero unless overridden."""
        return jnp.zeros(3) * t

    @property
    @abc.abstractmethod
    def period(self) -> Array:
        """Period of the motion [s]."""

    @property
    def translating(self) -> bool:
        """True if the origin moves (r0 not constant). Static; False unless overridden."""
        return False

    @property
    def reversal_phases(self) -> tuple[float, ...]:
        """Fractions of the period at which the stroke reverses (the drag has a kink there).

        Fixed-step solvers put a step boundary on each of them. Static.
        """
        return ()

    def motion(self, t) -> FrameMotion:
        """Angular velocity/acceleration and origin velocity/acceleration in wing axes."""
        return motion_from_rotation(self, t)

    def phase_motion(self, tau) -> FrameMotion:
        """`motion` at the phase tau = t/T (in periods), in physical units.

        Periodic kinematics written as functions of the phase evaluate their transcendental
        functions of tau alone, so in a batch of lanes sharing the phase grid they are computed
        once per stage instead of once per lane.
        """
        return self.motion(self.period * tau)


def motion_from_rotation(kin: AbstractKinematics, t) -> FrameMotion:
    """`FrameMotion` of any kinematics from `jax.jvp` of its rotation R(t) and origin r0(t):
    $\\Omega^\\times = R^\\top\\dot R$, $\\dot\\Omega$ by a second jvp, $v_0 = R^\\top\\dot r_0$,
    $a_0 = R^\\top\\ddot r_0$."""
    # Products are written elementwise rather than as 3x3 matmuls: under vmap a batched
    # 3x3 dot is far slower on CPU than the fused elementwise form.
    def omega_fn(t):
        R, Rdot = jax.jvp(kin.rotation, (t,), (jnp.ones_like(t),))
        return jnp.stack([
            jnp.sum(R[:, 2] * Rdot[:, 1]),
            jnp.sum(R[:, 0] * Rdot[:, 2]),
            jnp.sum(R[:, 1] * Rdot[:, 0]),
        ])

    omega, omega_dot = jax.jvp(omega_fn, (t,), (jnp.ones_like(t),))
    if not kin.translating:
        zero = jnp.zeros(3, dtype=omega.dtype)
        return FrameMotion(omega=omega, omega_dot=omega_dot, velocity=zero,
                           acceleration=zero)

    def origin_vel(t):
        return jax.jvp(kin.origin, (t,), (jnp.ones_like(t),))[1]

    v0, a0 = jax.jvp(origin_vel, (t,), (jnp.ones_like(t),))
    R = kin.rotation(t)
    return FrameMotion(omega=omega, omega_dot=omega_dot,
                       velocity=jnp.sum(R * v0[:, None], axis=0),
                       acceleration=jnp.sum(R * a0[:, None], axis=0))


class AbstractSingleAxis(AbstractKinematics):
    r"""Rotation by an angle $\alpha$ about the fixed wing-frame x axis (the root chord axis),
    given as a function of the phase $p = t/T$ of the period $T$.

    For a fixed axis, $R^\top\dot R = \dot\alpha\,e_x^\times$, so $\Omega = (\dot\alpha, 0, 0)$ and
    $\dot\Omega = (\ddot\alpha, 0, 0)$, with $\dot\alpha = T^{-1} d\alpha/dp$ and
    $\ddot\alpha = T^{-2} d^2\alpha/dp^2$ from `jax.jvp` of the angle. This equals
    `motion_from_rotation` (tested) but avoids differentiating 3x3 matrices inside the time loop.
    """

    @abc.abstractmethod
    def angle_of_phase(self, phase) -> Array:
        """Flapping angle [rad] at the phase `phase` = t/T (periods)."""

    def angle(self, t) -> Array:
        """Flapping angle alpha(t) [rad]."""
        return self.angle_of_phase(t / self.period)

    def rotation(self, t):
        return rot_x(self.angle(t))

    def motion(self, t) -> FrameMotion:
        return self.phase_motion(t / self.period)

    def phase_motion(self, tau) -> FrameMotion:
        def rate(p):
            return jax.jvp(self.angle_of_phase, (p,), (jnp.ones_like(p),))[1]

        d1, d2 = jax.jvp(rate, (tau,), (jnp.ones_like(tau),))
        f = 1.0 / self.period
        alpha_dot, alpha_ddot = f * d1, f * f * d2
        zero = jnp.zeros((), dtype=alpha_dot.dtype)
        return FrameMotion(
            omega=jnp.stack([alpha_dot, zero, zero]),
            omega_dot=jnp.stack([alpha_ddot, zero, zero]),
            velocity=jnp.zeros(3, dtype=alpha_dot.dtype),
            acceleration=jnp.zeros(3, dtype=alpha_dot.dtype),
        )


class Sinusoidal(AbstractSingleAxis):
    r"""Single-axis flapping $\alpha(t) = A\sin(2\pi f t)$ about the wing-frame x axis.

    The x axis is the chordwise root axis (the flapping axis), so $\Omega = (\dot\alpha, 0, 0)$
    in wing axes, as in eq. 1 of `000_458aeb0ddcb5d5c1.txt`.

    **Arguments:**

    - `frequency`: flapping frequency f [1/s] (config and command line take Hz: same number).
    - `amplitude`: stroke amplitude A [rad] (config takes `amplitude_deg`).
    """

    frequency: Float[Array, ""] = eqx.field(converter=_f)
    amplitude: Float[Array, ""] = eqx.field(converter=_f)

    def __check_init__(self):
        check_positive("kinematics.frequency", self.frequency)
        check_nonnegative("kinematics.amplitude", self.amplitude)

    def angle_of_phase(self, phase):
        return self.amplitude * jnp.sin(2 * jnp.pi * phase)

    @property
    def period(self):
        return 1.0 / self.frequency

    @property
    def reversal_phases(self):
        return (0.25, 0.75)
