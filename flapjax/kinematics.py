r"""Rigid motion of the wing frame as pure functions of time.

A kinematics object gives the rotation $R(t)$ from wing axes to inertial axes and the position
$r_0(t)$ of the wing-frame origin (a point on the flapping axis). Angular velocity and
acceleration in wing axes, $\Omega^\times = R^\top\dot R$ and $\dot\Omega$, and the origin
acceleration $a_0 = R^\top\ddot r_0$ come from forward-mode autodiff (`jax.jvp`) of these
functions; nothing is differentiated by hand.
"""

from __future__ import annotations

import abc
import math
from fractions import Fraction

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._checks import check_positive, concrete
from .errors import InputError
from .params import check_leaf


def _f(x) -> Array:
    return jnp.asarray(x, dtype=jnp.float64)


class _Flight(eqx.Module):
    """Mixin of the flapping kinematics with the fields `flight_speed` (a leaf [m/s], default
    0) and `flight_direction` (static unit 3-vector in body axes, or None: hover, the default).

    Hover is a static choice (`flight_direction` None), so that the hover solve keeps its exact
    structure (the projected normal drag of `NormalDrag.prepare`); the speed then has no
    effect. Give a direction (config: `flight_velocity`, even [0, 0, 0]) to sweep or fit the
    speed."""

    @property
    def flight_velocity(self):
        if self.flight_direction is None:
            return None
        return self.flight_speed * jnp.asarray(self.flight_direction, dtype=jnp.float64)

    @property
    def flight_axis(self):
        return self.flight_direction

    def _check_flight(self):
        _flight_fields(self.flight_speed, self.flight_direction)


class _FlightOfFlapping(eqx.Module):
    """Mixin of the kinematics that wrap a `flapping` (body rotation, base excitation): the
    flight velocity, speed and axis are the flapping's, given in the axes of the body that
    carries it (so that `kinematics.flight_speed` addresses the flapping's leaf)."""

    @property
    def flight_velocity(self):
        return self.flapping.flight_velocity

    @property
    def flight_speed(self):
        """The flapping's `flight_speed` [m/s]."""
        return self.flapping.flight_speed

    @property
    def flight_axis(self):
        return self.flapping.flight_axis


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

    @abc.abstractmethod
    def stroke_angles(self, t) -> tuple[Array, Array, Array]:
        """(stroke or flapping angle, deviation, pitch) [rad] of the wing relative to its body at
        time t: what each kinematics provides to section outputs (feathering is measured
        against the stroke; the pitch is the rigid part of the feathering). Zero where the
        kinematics has no such rotation."""

    @property
    def translating(self) -> bool:
        """True if the origin moves (r0 not constant). Static; False unless overridden."""
        return False

    @property
    def flight_velocity(self) -> Array | None:
        """Flight velocity of the body in body axes [m/s] (3,), or None (hover, the default).

        The free stream seen by the wing is its opposite. It enters every aerodynamic velocity
        (as part of `FrameMotion.velocity`, read in wing axes through `body_rotation`) and no
        inertial load: the flight is steady (constant velocity in body axes)."""
        return None

    @property
    def flight_axis(self) -> tuple[float, float, float] | None:
        """Unit flight direction in body axes (static), or None in hover."""
        return None

    def body_rotation(self, t) -> Float[Array, "3 3"]:
        """Rotation from wing axes to body axes at time t (the flapping, pitching and
        deviation relative to the body). The body is the inertial frame unless a
        `BodyRotation` turns it, so the default is `rotation`."""
        return self.rotation(t)

    @property
    def single_axis(self) -> bool:
        """True if the rotation is about the fixed wing-frame x axis alone (static)."""
        return False

    @property
    def period_fixed_paths(self) -> tuple[str, ...]:
        """Model paths (`kinematics.frequency`, ...) that may not be swept or fitted on a built
        model, because the response period was fixed from them when it was built. Static;
        none unless overridden."""
        return ()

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
        return FrameMotion(omega=omega, omega_dot=omega_dot,
                           velocity=with_flight(kin, t, zero), acceleration=zero)

    def origin_vel(t):
        return jax.jvp(kin.origin, (t,), (jnp.ones_like(t),))[1]

    v0, a0 = jax.jvp(origin_vel, (t,), (jnp.ones_like(t),))
    R = kin.rotation(t)
    return FrameMotion(omega=omega, omega_dot=omega_dot,
                       velocity=with_flight(kin, t, jnp.sum(R * v0[:, None], axis=0)),
                       acceleration=jnp.sum(R * a0[:, None], axis=0))


def with_flight(kin: AbstractKinematics, t, velocity, rotation=None):
    """`velocity` (wing axes) plus the flight velocity read in wing axes,
    $R_{wb}^\top U_b$ with $R_{wb}$ = `kin.body_rotation(t)` (or `rotation`); unchanged in
    hover (no flight velocity)."""
    u = kin.flight_velocity
    if u is None:
        return velocity
    R = kin.body_rotation(t) if rotation is None else rotation
    return velocity + jnp.sum(R * u[:, None], axis=0)


def _flight_fields(flight_speed, flight_direction):
    """Check the speed (a registered leaf) and the direction (None, or a unit 3-vector)."""
    check_leaf("kinematics.flight_speed", flight_speed)
    if flight_direction is None:
        return
    d = np.asarray(flight_direction, dtype=float)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or abs(np.linalg.norm(d) - 1) > 1e-9:
        raise InputError(f"kinematics flight direction must be a unit 3-vector, got {d.tolist()}")


def flight_from_velocity(velocity) -> tuple[float, tuple | None]:
    """(flight_speed, flight_direction) of a flight velocity [U_x, U_y, U_z] in body axes
    [m/s]; None is hover (0, None); a zero velocity is the speed 0 along +x (the leading
    edge), which reproduces hover's numbers with the speed free to sweep."""
    if velocity is None:
        return 0.0, None
    v = np.asarray(velocity, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InputError(f"kinematics.flight_velocity must be 3 finite numbers [m/s], got "
                         f"{np.asarray(velocity).tolist()}")
    speed = float(np.linalg.norm(v))
    return speed, ((1.0, 0.0, 0.0) if speed == 0 else tuple(float(x) for x in v / speed))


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

    def stroke_angles(self, t):
        a = self.angle(t)
        return a, jnp.zeros_like(a), jnp.zeros_like(a)

    def rotation(self, t):
        return rot_x(self.angle(t))

    @property
    def single_axis(self) -> bool:
        return True

    def motion(self, t) -> FrameMotion:
        return self.phase_motion(t / self.period)

    def phase_motion(self, tau) -> FrameMotion:
        def rate(p):
            return jax.jvp(self.angle_of_phase, (p,), (jnp.ones_like(p),))[1]

        d1, d2 = jax.jvp(rate, (tau,), (jnp.ones_like(tau),))
        f = 1.0 / self.period
        alpha_dot, alpha_ddot = f * d1, f * f * d2
        zero = jnp.zeros((), dtype=alpha_dot.dtype)
        velocity = jnp.zeros(3, dtype=alpha_dot.dtype)
        if self.flight_velocity is not None:
            velocity = with_flight(self, None, velocity,
                                   rotation=rot_x(self.angle_of_phase(tau)))
        return FrameMotion(
            omega=jnp.stack([alpha_dot, zero, zero]),
            omega_dot=jnp.stack([alpha_ddot, zero, zero]),
            velocity=velocity,
            acceleration=jnp.zeros(3, dtype=alpha_dot.dtype),
        )


class Sinusoidal(_Flight, AbstractSingleAxis):
    r"""Single-axis flapping $\alpha(t) = A\sin(2\pi f t)$ about the wing-frame x axis.

    The x axis is the chordwise root axis (the flapping axis), so $\Omega = (\dot\alpha, 0, 0)$
    in wing axes, as in eq. 1 of `000_458aeb0ddcb5d5c1.txt`.

    **Arguments:**

    - `frequency`: flapping frequency f [1/s] (config and command line take Hz: same number).
    - `amplitude`: stroke amplitude A [rad] (config takes `amplitude_deg`).
    - `flight_speed`, `flight_direction`: the flight velocity of the body, speed [m/s] along
      the unit vector in body axes (+x is towards the leading edge); direction None (the
      default) is hover (config: `flight_velocity = [U_x, U_y, U_z]`). The body axes are the
      wing axes at rest.
    """

    frequency: Float[Array, ""] = eqx.field(converter=_f)
    amplitude: Float[Array, ""] = eqx.field(converter=_f)
    flight_speed: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    # static: a setting (the direction of flight); the speed is the swept/fitted leaf
    flight_direction: tuple[float, float, float] | None = eqx.field(static=True, default=None)

    def __check_init__(self):
        check_leaf("kinematics.frequency", self.frequency)
        check_leaf("kinematics.amplitude", self.amplitude)
        self._check_flight()

    def angle_of_phase(self, phase):
        return self.amplitude * jnp.sin(2 * jnp.pi * phase)

    @property
    def period(self):
        return 1.0 / self.frequency

    @property
    def reversal_phases(self):
        return (0.25, 0.75)


# ---- rotations ------------------------------------------------------------------------------
def rot_y(angle):
    c, s = jnp.cos(angle), jnp.sin(angle)
    one, zero = jnp.ones_like(angle), jnp.zeros_like(angle)
    return jnp.stack(
        [jnp.stack([c, zero, s]), jnp.stack([zero, one, zero]), jnp.stack([-s, zero, c])]
    )


def rot_z(angle):
    c, s = jnp.cos(angle), jnp.sin(angle)
    one, zero = jnp.ones_like(angle), jnp.zeros_like(angle)
    return jnp.stack(
        [jnp.stack([c, -s, zero]), jnp.stack([s, c, zero]), jnp.stack([zero, zero, one])]
    )


def rot_axis(axis, angle):
    """Rotation by `angle` about the unit vector `axis` (Rodrigues)."""
    k = axis / jnp.linalg.norm(axis)
    K = jnp.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return jnp.eye(3) + jnp.sin(angle) * K + (1.0 - jnp.cos(angle)) * (K @ K)


# ---- angle shapes: functions of the phase p = t/T ---------------------------------------------
class AbstractShape(eqx.Module):
    """A periodic angle [rad] (or length [m]) as a function of the phase p = t/T of its period."""

    @abc.abstractmethod
    def __call__(self, phase) -> Array:
        ...


class Harmonic(AbstractShape):
    r"""$a\sin(2\pi p + \delta) + c$ (`cosine=True`: $a\cos(2\pi p + \delta) + c$)."""

    amplitude: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    shift: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    offset: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    cosine: bool = eqx.field(static=True, default=False)
    #: fractions of the period where the motion reverses (static); `()`: from `shift`.
    reversals: tuple[float, ...] = eqx.field(static=True, default=())

    def __call__(self, phase):
        arg = 2 * jnp.pi * phase + self.shift
        return self.amplitude * (jnp.cos(arg) if self.cosine else jnp.sin(arg)) + self.offset


class Fourier(AbstractShape):
    r"""$c_0 + \sum_n [a_n\cos(2\pi n p) + b_n\sin(2\pi n p)]$, n = 1, 2, ..."""

    cos: Float[Array, " n"] = eqx.field(converter=_f, default=(0.0,))
    sin: Float[Array, " n"] = eqx.field(converter=_f, default=(0.0,))
    offset: Float[Array, ""] = eqx.field(converter=_f, default=0.0)

    def __call__(self, phase):
        na, nb = self.cos.shape[-1], self.sin.shape[-1]
        ka = jnp.arange(1, na + 1, dtype=jnp.float64)
        kb = jnp.arange(1, nb + 1, dtype=jnp.float64)
        return (self.offset + jnp.sum(self.cos * jnp.cos(2 * jnp.pi * ka * phase))
                + jnp.sum(self.sin * jnp.sin(2 * jnp.pi * kb * phase)))


class TriangularStroke(AbstractShape):
    r"""Smoothed triangular stroke $\Phi\,\arcsin(K\sin 2\pi p)/\arcsin K$ (Berman & Wang 2007):
    K -> 0 is a sinusoid, K -> 1 a triangle wave (constant-speed strokes). `0 < K < 1`."""

    amplitude: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    sharpness: Float[Array, ""] = eqx.field(converter=_f, default=0.9)
    reversals: tuple[float, ...] = eqx.field(static=True, default=(0.25, 0.75))

    def __check_init__(self):
        k = concrete(self.sharpness)
        if k is not None and not (0.0 < float(k) < 1.0):
            raise InputError(f"kinematics sharpness K must lie in (0, 1), got {float(k):g}")

    def __call__(self, phase):
        k = self.sharpness
        return self.amplitude * jnp.arcsin(k * jnp.sin(2 * jnp.pi * phase)) / jnp.arcsin(k)


class SquarePitch(AbstractShape):
    r"""Smoothed square-wave pitch $\alpha_m\tanh(C\cos(2\pi p + \delta))/\tanh C + c$: flat
    plateaus of $\pm\alpha_m$ joined by rotations of a duration that falls as C grows; the timing
    $\delta$ advances (> 0) or delays the rotation relative to the stroke reversal at p = 0.25,
    0.75 of a `sin` stroke (for $\delta = 0$ the rotation is centred on the reversal)."""

    amplitude: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    sharpness: Float[Array, ""] = eqx.field(converter=_f, default=3.0)
    timing: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    offset: Float[Array, ""] = eqx.field(converter=_f, default=0.0)

    def __check_init__(self):
        check_positive("kinematics pitch sharpness C", self.sharpness)

    def __call__(self, phase):
        c = self.sharpness
        return (self.amplitude * jnp.tanh(c * jnp.cos(2 * jnp.pi * phase + self.timing))
                / jnp.tanh(c) + self.offset)


class RotorPitch(AbstractShape):
    r"""Passive pitch of the flapping-wing rotor, `002_587c5dec4a8e472e.txt` eq. 2, integrated.

    The pitch is $\alpha_d$ during the downstroke (0 < p < 1/2 for the stroke
    $\phi = \tfrac12\Phi\cos 2\pi p$ of eq. 1) and $\alpha_u$ during the upstroke, and turns
    between them in a window of `duration` $\Delta t_r$ (fraction of the period) centred on each
    reversal (p = 0, 1/2) with the rate of eq. 2,
    $\dot\alpha \propto 1 - \cos(2\pi s)$, $s \in [0, 1]$ across the window:
    $\alpha = \alpha_0 + (\alpha_1 - \alpha_0)(s - \sin(2\pi s)/2\pi)$. Eq. 2 as printed writes
    the sign of each half-stroke as $(-1)^{(2\hat t + 0.5)}$, read here as the alternation of
    the rotation direction; the profile is C2 (rate and acceleration vanish at the window
    ends).
    """

    down: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    up: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    duration: Float[Array, ""] = eqx.field(converter=_f, default=0.2)

    def __check_init__(self):
        d = concrete(self.duration)
        if d is not None and not (0.0 < float(d) <= 0.5):
            raise InputError(f"kinematics pitch duration must lie in (0, 0.5], got {float(d):g}")

    def __call__(self, phase):
        p = jnp.mod(phase, 1.0)
        half = self.duration / 2

        def ramp(p_c, a0, a1):
            s = jnp.clip((p - p_c + half) / self.duration, 0.0, 1.0)
            return (a1 - a0) * (s - jnp.sin(2 * jnp.pi * s) / (2 * jnp.pi))

        # start of the period: centred on p = 0 the turn up -> down has its second half here
        base = self.up + ramp(0.0, self.up, self.down) + ramp(0.5, self.down, self.up) \
            + ramp(1.0, self.up, self.down)
        return base


# ---- composed kinematics ------------------------------------------------------------------------
class StrokeDeviationPitch(_Flight, AbstractKinematics):
    r"""Insect-like flapping: stroke $\phi$ about the wing-frame x axis (the stroke axis, as for
    `Sinusoidal`), deviation $\theta$ about z and pitch (feathering) $\alpha$ about the span
    axis y, each an `AbstractShape` of the phase $p = ft$:
    $R(t) = R_x(\phi)\,R_z(\theta)\,R_y(\alpha)$.

    At $\alpha = 0$ the wing faces its stroke motion (angle of attack 90 deg, as in the normal
    drag model); $\alpha = 90$ deg is edge-on. The pitch axis is the wing-frame y axis: put the
    leading edge at x = 0 (`Wing.leading_edge`) to pitch about it.

    **Arguments:** `frequency` [1/s]; `stroke`, `deviation`, `pitch`: shapes (None: zero);
    `flight_speed` [m/s] and `flight_direction` (body axes) as for `Sinusoidal`.
    """

    frequency: Float[Array, ""] = eqx.field(converter=_f)
    stroke: AbstractShape
    deviation: AbstractShape | None = None
    pitch: AbstractShape | None = None
    flight_speed: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    # static: a setting (the direction of flight); the speed is the swept/fitted leaf
    flight_direction: tuple[float, float, float] | None = eqx.field(static=True, default=None)

    def __check_init__(self):
        check_leaf("kinematics.frequency", self.frequency)
        self._check_flight()

    @property
    def period(self):
        return 1.0 / self.frequency

    @property
    def reversal_phases(self):
        st = self.stroke
        if isinstance(st, Harmonic) and not st.reversals:
            d = concrete(st.shift)
            if d is None:
                return ()
            p0 = (0.0 if st.cosine else 0.25) - float(d) / (2 * np.pi)
            return tuple(sorted(float(np.mod(p0 + k / 2, 1.0)) for k in (0, 1)))
        return getattr(st, "reversals", ())

    def angles(self, t):
        """(stroke, deviation, pitch) [rad] at time t."""
        p = t * self.frequency
        zero = jnp.zeros_like(p)
        return (self.stroke(p), zero if self.deviation is None else self.deviation(p),
                zero if self.pitch is None else self.pitch(p))

    def stroke_angles(self, t):
        return self.angles(t)

    def rotation(self, t):
        phi, theta, alpha = self.angles(t)
        return rot_x(phi) @ rot_z(theta) @ rot_y(alpha)


#: most flapping cycles in the response period of a body rotation (each is solved, so the
#: cost grows with it; 004_...txt's 10 Hz and 3 Hz give 10; beyond it the step count and its
#: phase denominators overflow).
MAX_CYCLES = 10_000


def _rational_gcd(a: float, b: float) -> float:

    fa, fb = Fraction(a).limit_denominator(10_000), Fraction(b).limit_denominator(10_000)
    num = math.gcd(fa.numerator * fb.denominator, fb.numerator * fa.denominator)
    return num / (fa.denominator * fb.denominator)


class BodyRotation(_FlightOfFlapping, AbstractKinematics):
    r"""Flapping on a rotating body: $R(t) = R_{body}(t)\,R_{flap}(t)$, $r_0 = R_{body} r_{0,flap}$.

    The body turns about the fixed `axis` (body = inertial axes; the wing frame at rest) by
    $\theta_b(t) = \Omega t$ (constant rate `rate` [rad/s], `004_...txt` eqs. 2.10-2.11) or
    $\theta_b = \Theta\sin(2\pi f_r t)$ (periodic, `amplitude` [rad] and `frequency` [1/s],
    eqs. 2.12-2.13; the rate is $\Theta 2\pi f_r\cos(2\pi f_r t)$, printed with a sine in eq. 2.13).
    The wing-frame angular velocity is $R_{flap}^T\Omega_b + \Omega_{flap}$ (from `jax.jvp`).

    `frame="wing"` instead holds the body rate fixed in wing axes,
    $\Omega = \Omega_{flap} + \dot\theta_b\,\hat a$ and $\dot\Omega = \dot\Omega_{flap} +
    \ddot\theta_b\,\hat a$ with $\hat a$ = `axis` read in wing axes: the approximation of the
    Euler-Lagrange model of `004_...txt` eq. 3.20, $\bar\omega = [\dot\phi, 0, \Omega_x]$, which
    ignores that the flapping turns the body-rate vector out of the wing's normal. It is there to
    compare with the thesis' analytic numbers (Table 5.1), not for physics: with the exact
    composition (`"inertial"`, the default) the twist forcing of a constant single-axis rotation
    cancels identically (Euler term against the gyroscopic term), see "Inertial sensing" in
    docs/validation.md. The rotation R(t) (gravity, outputs) is the exact one in both frames.

    The period is $1/\gcd(f_f, f_r)$ with $f_r = \Omega/2\pi$ for a constant rate (the body
    orientation, hence gravity, repeats then; `004_...txt`: 10 Hz and 3 Hz give 1 s): `cycles`
    flapping periods, fixed (static) when the kinematics is built from concrete frequencies
    (rational to 1e-4). Sweeping a frequency then keeps `cycles`; rebuild for another ratio.
    """

    flapping: AbstractKinematics
    axis: Float[Array, 3]
    rate: Float[Array, ""] | None
    amplitude: Float[Array, ""] | None
    frequency: Float[Array, ""] | None
    # static: flapping cycles per period of the response (f_f / gcd(f_f, f_r)), fixed when
    # the model is built so that the period is known inside compiled functions.
    cycles: int = eqx.field(static=True)
    frame: str = eqx.field(static=True)

    def __init__(self, flapping, axis=(1.0, 0.0, 0.0), rate=None, amplitude=None,
                 frequency=None, cycles=None, frame="inertial"):
        if frame not in ("inertial", "wing"):
            raise InputError(f"kinematics.body_rotation.frame must be inertial or wing, "
                              f"got {frame!r}")
        self.frame = frame
        self.flapping = flapping
        self.axis = _f(axis)
        self.rate = None if rate is None else _f(rate)
        self.amplitude = None if amplitude is None else _f(amplitude)
        self.frequency = None if frequency is None else _f(frequency)
        if (self.rate is None) == (self.amplitude is None and self.frequency is None):
            raise InputError("kinematics.body_rotation needs either rate (constant) or "
                              "amplitude and frequency (periodic)")
        if self.rate is None and (self.amplitude is None or self.frequency is None):
            raise InputError("kinematics.body_rotation periodic needs amplitude and frequency")
        check_positive("kinematics.body_rotation.frequency",
                       1.0 if self.frequency is None else self.frequency)
        if cycles is None:
            ff = concrete(1.0 / flapping.period)
            fr = concrete(abs(self.rate) / (2 * np.pi) if self.rate is not None
                          else self.frequency)
            if ff is None or fr is None:
                raise InputError("a body rotation needs concrete frequencies (its period, "
                                  "1/gcd(f_f, f_r), sets the solve)")
            cycles = 1 if float(fr) == 0.0 else int(round(float(ff) / _rational_gcd(
                float(ff), float(fr))))
        self.cycles = int(cycles)

    def __check_init__(self):
        constant = self.rate is not None
        periodic = self.amplitude is not None or self.frequency is not None
        if constant == periodic:
            raise InputError("kinematics.body_rotation needs either rate (constant) or "
                              "amplitude and frequency (periodic)")
        if periodic:
            if self.amplitude is None or self.frequency is None:
                raise InputError("kinematics.body_rotation periodic needs amplitude and frequency")
            check_positive("kinematics.body_rotation.frequency", self.frequency)
        ax = concrete(self.axis)
        if ax is not None and (ax.shape != (3,) or not np.all(np.isfinite(ax))
                               or np.linalg.norm(ax) == 0):
            raise InputError(f"kinematics.body_rotation.axis must be a non-zero 3-vector, "
                              f"got {ax.tolist()}")
        if not 1 <= self.cycles <= MAX_CYCLES:
            raise InputError(
                f"kinematics.body_rotation: the response period 1/gcd(f_f, f_r) holds "
                f"{self.cycles} flapping cycles (at most {MAX_CYCLES}); choose rates with a "
                "simpler ratio")

    def body_angle(self, t):
        if self.rate is not None:
            return self.rate * t
        return self.amplitude * jnp.sin(2 * jnp.pi * self.frequency * t)

    def rotation(self, t):
        return rot_axis(self.axis, self.body_angle(t)) @ self.flapping.rotation(t)

    def origin(self, t):
        return rot_axis(self.axis, self.body_angle(t)) @ self.flapping.origin(t)

    def motion(self, t) -> FrameMotion:
        if self.frame == "inertial":
            return motion_from_rotation(self, t)
        flap = self.flapping.motion(t)

        def rate(t):
            return jax.jvp(self.body_angle, (t,), (jnp.ones_like(t),))[1]

        th_d, th_dd = jax.jvp(rate, (t,), (jnp.ones_like(t),))
        a = self.axis / jnp.linalg.norm(self.axis)
        return FrameMotion(omega=flap.omega + th_d * a, omega_dot=flap.omega_dot + th_dd * a,
                           velocity=flap.velocity, acceleration=flap.acceleration)

    @property
    def translating(self):
        return self.flapping.translating

    def body_rotation(self, t):
        return self.flapping.rotation(t)

    @property
    def period(self):
        return self.cycles * self.flapping.period

    @property
    def period_fixed_paths(self):
        # the period 1/gcd(f_f, f_r) holds `cycles` flapping cycles, fixed when built
        if self.cycles == 1:
            return ()
        return ("kinematics.frequency", "kinematics.rate", "kinematics.flapping.frequency")

    def stroke_angles(self, t):
        return self.flapping.stroke_angles(t)

    @property
    def reversal_phases(self):
        n = self.cycles
        return tuple((j + p) / n for j in range(n) for p in self.flapping.reversal_phases)


class BaseExcitation(_FlightOfFlapping, AbstractKinematics):
    r"""Flapping with a heaving root: rotation of `flapping` and the origin moving along the
    inertial Z axis by `heave(p)` [m] (a shape of the flapping phase p = t/T). With
    `Sinusoidal` flapping $\phi_0\sin\omega t$ and `Harmonic(R_r)` heave, the displacement of a
    wing point is $(R_r + \phi_0 Z)\sin\omega t$ for small angles: eq. 2 of `003_...txt`."""

    flapping: AbstractKinematics
    heave: AbstractShape

    def rotation(self, t):
        return self.flapping.rotation(t)

    def origin(self, t):
        z = self.heave(t / self.flapping.period)
        return jnp.stack([jnp.zeros_like(z), jnp.zeros_like(z), z])

    @property
    def translating(self):
        return True

    @property
    def period(self):
        return self.flapping.period

    @property
    def reversal_phases(self):
        return self.flapping.reversal_phases

    def stroke_angles(self, t):
        return self.flapping.stroke_angles(t)


#: passive pitch of the flapping-wing rotor, `002_...txt` sect. 2.2 [rad].
ROTOR_PITCH_DOWN, ROTOR_PITCH_UP = -math.pi / 18, math.pi / 6


def flapping_rotor(frequency, stroke_amplitude, rotation_rate, *, pitch_down=ROTOR_PITCH_DOWN,
                   pitch_up=ROTOR_PITCH_UP, pitch_duration=0.2, flight_speed=0.0,
                   flight_direction=None) -> BodyRotation:
    r"""Flapping-wing rotor kinematics of `002_587c5dec4a8e472e.txt` eqs. 1-2: stroke
    $\phi = \tfrac12\Phi\cos(2\pi f t)$ (`stroke_amplitude` $\Phi$ [rad], peak to peak), the
    passive pitch `RotorPitch` ($\alpha_d$ = -10 deg, $\alpha_u$ = 30 deg in sect. 2.2;
    `pitch_duration` $\Delta t_r$ not given there, 0.2 assumed) about the span axis, and the rotor
    turning at `rotation_rate` [rad/s] about the vertical axis (the wing-frame z at rest).

    Conventions of the rotor (as in `002_...txt`): a positive `rotation_rate` moves the wing
    leading edge first, and a positive pitch is nose-up (leading edge above the trailing edge),
    so that the downstroke's nose-down -10 deg and the upstroke's nose-up 30 deg both push the
    wing forward (the passive rotation) and the pitch against the rotor's own flow gives lift.
    In wing axes (leading edge at +x, pitch about +y moves it down) both signs flip. The
    wing-frame motion, the lift (Z) and the yaw torque repeat every flapping cycle (a turn
    about Z changes neither, gravity included), so the response period is one flapping period
    (`cycles=1`) whatever the rotation rate."""
    flap = StrokeDeviationPitch(
        frequency=frequency,
        stroke=Harmonic(amplitude=0.5 * jnp.asarray(stroke_amplitude), cosine=True,
                        reversals=(0.0, 0.5)),
        pitch=RotorPitch(down=-jnp.asarray(pitch_down), up=-jnp.asarray(pitch_up),
                         duration=pitch_duration),
        flight_speed=flight_speed, flight_direction=flight_direction,
    )
    return BodyRotation(flapping=flap, axis=(0.0, 0.0, 1.0), rate=-jnp.asarray(rotation_rate),
                        cycles=1)
