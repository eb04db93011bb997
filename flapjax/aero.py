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
import contextlib
import contextvars
import dataclasses
import functools
import math
from collections.abc import Callable
from typing import ClassVar, Literal

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._checks import concrete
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

    @property
    def states_decoupled(self) -> bool:
        r"""True when the model is block-triangular in the state: the aerodynamic states obey
        an ODE that is affine in themselves and driven by the rigid motion alone (no
        $q, \dot q$), and the modal force depends on the states but not on $(q, \dot q)$
        (one-way coupling). The periodic solve then finds the states' orbit by one linear
        shooting pass and the modal orbit by a second (no Newton iteration). Default False."""
        return False

    def state_count(self, modes: Modes) -> int:
        r"""Number of augmented aerodynamic states (static; 0, the default, for memoryless
        models). They follow $(q, \dot q)$ in the state vector."""
        return 0

    def state_rate(self, modes: Modes, motion: FrameMotion, q, qdot, xa) -> Array:
        """Time derivative of the augmented aerodynamic states (models with states only)."""
        raise NotImplementedError(f"{type(self).__name__} has no aerodynamic states")

    @property
    def has_force_jacobian(self) -> bool:
        """`force_jacobian` is available (static): the variational equation then uses it
        instead of a tangent through the force along every column."""
        return False

    def force_jacobian(self, modes: Modes, motion: FrameMotion, q, qdot):
        """(Q, dQ/dq, dQ/dqdot) [(n,), (n, n), (n, n)] where `has_force_jacobian`."""
        raise NotImplementedError

    #: the solvers integrate its vector field with the Runge-Kutta stages in a loop, compiled
    #: once, instead of unrolled, compiled once per stage (`solve._looped_rk_step`): for
    #: models whose field is hundreds of operations (`QuasiSteady`), where the unrolled
    #: stages cost compile time and no run time. Default False: the small fields of the
    #: normal-drag models fuse across the unrolled stages.
    stage_loop: ClassVar[bool] = False

    def state_rate_bound(self, modes: Modes, kinematics) -> float | None:
        """Largest decay rate of the aerodynamic states [1/s] for the automatic step count of
        the solvers (concrete models only), or None (no states, the default)."""
        return None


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
#: set (at trace time) while a Jacobian is evaluated vectorised over many stages at once
#: (`solve._stage_jacobians`): `angle_functions` then materialises the strips' coefficients
#: and their slopes before the derivative uses them
_MATERIALISE = contextvars.ContextVar("flapjax_materialise_angle_functions", default=False)


@contextlib.contextmanager
def materialised_angle_functions():
    """Within this context (at trace time), the derivative of `angle_functions` computes the
    functions and their slopes behind a fusion boundary, once per strip and stage."""
    token = _MATERIALISE.set(True)
    try:
        yield
    finally:
        _MATERIALISE.reset(token)


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def _materialised(fn, x):
    """`fn(x)` (a pytree of arrays) computed behind a fusion boundary: inside a while loop
    whose single trip XLA cannot count at compile time (one trip unless the first element of
    `x` is NaN; then none, and the result is NaN), so its results are written to memory once
    and every consumer reads them there. Its derivative is `fn`'s, without the loop (which
    reverse mode could not transpose)."""
    first = x.ravel()[0]
    trips = jnp.where(first == first, 1, 0)
    nans = jax.tree.map(lambda a: jnp.full(a.shape, jnp.nan, a.dtype), jax.eval_shape(fn, x))

    def body(c):
        return c[0] + 1, fn(x)

    return jax.lax.while_loop(lambda c: c[0] < trips, body, (jnp.asarray(0), nans))[1]


@_materialised.defjvp
def _materialised_jvp(fn, primals, tangents):
    return _materialised(fn, *primals), jax.jvp(fn, primals, tangents)[1]


def angle_functions(fns, alpha):
    """`tuple(f(alpha) for f in fns)`: functions of the strips' angle of attack (lift and drag
    coefficients, centre of pressure), elementwise, with the derivative rule of
    `_angle_functions` (the context's flag is read where the forces are traced, and passed on
    as a static argument so that every trace of the rule sees its own)."""
    return _angle_functions(tuple(fns), _MATERIALISE.get(), alpha)


@functools.partial(jax.custom_jvp, nondiff_argnums=(0, 1))
def _angle_functions(fns, materialise, alpha):
    return tuple(f(alpha) for f in fns)


@_angle_functions.defjvp
def _angle_functions_jvp(fns, materialise, primals, tangents):
    # Under `materialised_angle_functions` the values and slopes are computed once behind a
    # fusion boundary: otherwise XLA:CPU fuses the sines and cosines into every consumer of the
    # derivative and evaluates them there again (counted in the compiled Jacobian of the
    # two-mode resonant beam, vectorised over 768 stages: 7 sines and 7 cosines per strip
    # where the value needs one of each). Inside a time loop the boundary costs more than it
    # saves (a loop per stage), so it is used only where the Jacobian is vectorised.
    (alpha,), (dalpha,) = primals, tangents

    def evaluate(a):
        pairs = [jax.jvp(f, (a,), (jnp.ones_like(a),)) for f in fns]
        return tuple(v for v, _ in pairs), tuple(d for _, d in pairs)

    values, slopes = _materialised(evaluate, alpha) if materialise else evaluate(alpha)
    return values, tuple(d * dalpha for d in slopes)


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
    #: angle of the attached/separated blend `attached_fraction` [rad]: None is `alpha`; with
    #: the separation lag of `QuasiSteady` the delayed angle of Leishman & Beddoes (1989)
    separation_alpha: Array | None = None

    @property
    def blend_alpha(self) -> Array:
        """The angle the attached fraction is evaluated at."""
        return self.alpha if self.separation_alpha is None else self.separation_alpha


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
        dvz, dpitch = elastic_section_motion(modes, vx, q, qdot)
        vz = vz + dvz
        pitch = pitch + dpitch
    accel = a0[2] + wd[0] * y - wd[1] * xm + w[2] * (w[0] * xm + w[1] * y)
    return section_state(vx, vz, pitch, accel, c, le)


def elastic_section_motion(modes, vx, q, qdot):
    r"""The two-way model's elastic part of each section's normal velocity and pitch rate,
    $(\dot W_{ref} - W_{,x}v_x, -\dot W_{,x})$: the chord line's velocity at x = 0 and its
    twist, which tilts the chord against the chordwise flow $v_x$ [m/s, rad/s]."""
    dx = modes.slope()
    w_ref = qdot @ modes.reference_shape()  # W' of the chord line at x = 0
    return w_ref - (q @ dx) * vx, -(qdot @ dx)


def section_state(vx, vz, pitch, accel, chord, leading_edge) -> StripState:
    """`StripState` from the section's velocity (vx, vz) [m/s], pitch rate [rad/s], mid-chord
    normal acceleration [m/s^2], chord and leading-edge x [m]."""
    return StripState(vx=vx, vz=vz, speed=jnp.sqrt(vx**2 + vz**2),
                      alpha=jnp.arctan2(jnp.abs(vz), jnp.abs(vx)), pitch_rate=pitch,
                      accel_mid=accel, chord=chord, x_le=leading_edge,
                      x_mid=leading_edge - chord / 2, axis_fraction=leading_edge / chord)


class AbstractStripTerm(eqx.Module):
    """One term of `QuasiSteady`: a normal force per unit span and its centre of pressure."""

    #: the term is circulatory: with circulation lag it sees the effective (lagged) flow
    circulatory: ClassVar[bool] = False

    @abc.abstractmethod
    def normal_force(self, s: StripState, density) -> tuple[Array, Array]:
        """(force per unit span along +z [N/m], x of its centre of pressure [m])."""

    @property
    def lagged(self) -> bool:
        """The term sees the lagged flow of the circulation lag (circulatory terms)."""
        return self.circulatory

    def strip_forces(self, s: StripState, sc: StripState, density) -> list:
        """[(force per unit span along +z [N/m], x of its centre of pressure [m]), ...] given
        the quasi-steady strip state `s` and the effective one `sc` of the circulation lag
        (the same object without it). The default: `normal_force` of `sc` for a circulatory
        term, of `s` otherwise."""
        return [self.normal_force(sc if self.circulatory else s, density)]

    def added_mass_density(self, s_chord) -> Array | None:
        """Added mass per unit span at mid-chord [kg/m] (None if the term has none)."""
        return None

    def chordwise_force(self, s: StripState, density) -> Array | None:
        """Force per unit span along +x, in the wing plane [N/m] (None if the term has none)."""
        return None


def attached_fraction(alpha, stall_angle, stall_width):
    r"""Weight $f(\alpha)$ of attached flow in the blend of `Translational` and
    `LeadingEdgeSuction`: 1 below $\alpha_s - \Delta$, 0 above $\alpha_s + \Delta$, the C1
    smoothstep $1 - (3x^2 - 2x^3)$, $x = (\alpha - \alpha_s + \Delta)/2\Delta$, between. It plays
    the part of the Kirchhoff separation point of Leishman & Beddoes (1989, J. Am. Helicopter
    Soc. 34(3)), where the suction is lost as the leading edge separates and the normal force
    goes over to that of the separated (leading-edge-vortex) flow; the stall angle and width
    are settings, not fitted here."""
    x = jnp.clip((alpha - stall_angle + stall_width) / (2.0 * stall_width), 0.0, 1.0)
    return 1.0 - x * x * (3.0 - 2.0 * x)


def lifting_line_efficiency(y, chord, half_span, *, terms: int = 40, lift_slope=2 * math.pi):
    r"""Span efficiency $e = 1/(1 + \delta)$ of the induced drag $C_{D,i} = C_L^2/(\pi e A)$ of
    an untwisted planar wing (or mirrored flapping pair) in steady flow, from Prandtl's lifting
    line solved by Glauert's method (Anderson, Fundamentals of Aerodynamics, sect. 5.3.2, eqs.
    5.52-5.61): the circulation $\Gamma = 2bV\sum A_n\sin n\theta$, $y = \tfrac b2\cos\theta$,
    odd $n$ (a symmetric load), collocated at `terms` stations of $\theta \in (0, \pi/2]$ from
    the monoplane equation multiplied through by $c\,a_0\sin\theta$,
    $\sum_n A_n\sin n\theta\,(4b\sin\theta + n a_0 c) = \alpha a_0 c\sin\theta$, which holds
    where the chord vanishes (a gap between a pair's roots); $\delta = \sum_{n \ge 3} n
    (A_n/A_1)^2$. `y` [m] (increasing, from 0 on the symmetry plane), `chord` [m] at `y` (linear
    between them, 0 outside), `half_span` b/2 [m]; `lift_slope` a_0 of the sections [1/rad].
    An elliptic planform gives e = 1 (tested, and a rectangular wing against a discrete
    horseshoe-vortex lifting line). NumPy, for a planform's constant."""
    y, c = np.asarray(y, dtype=float), np.asarray(chord, dtype=float)
    b = 2.0 * float(half_span)
    theta = np.arange(1, terms + 1) * (np.pi / 2) / terms
    n = 2 * np.arange(terms) + 1
    cc = np.interp(b / 2 * np.cos(theta), y, c, left=0.0, right=0.0)
    sn = np.sin(np.outer(theta, n))
    M = sn * (4 * b * np.sin(theta)[:, None] + lift_slope * cc[:, None] * n[None, :])
    A = np.linalg.solve(M, lift_slope * cc * np.sin(theta))
    return float(1.0 / (1.0 + np.sum(n[1:] * (A[1:] / A[0]) ** 2)))


def finite_span_factor(aspect_ratio):
    r"""Ratio of a finite wing's lift slope to $2\pi$, Helmbold's (1942) lifting-line formula
    $a/2\pi = A/(2 + \sqrt{A^2 + 4})$ (Anderson, Fundamentals of Aerodynamics, eq. 5.81
    for low aspect ratio; $A \to \infty$ gives 1, large A $A/(A + 2)$ of Prandtl's lifting
    line). For a flapping pair A is that of the pair, $(2R)^2/2S$. None: 1 (strip theory)."""
    if aspect_ratio is None:
        return 1.0
    a = float(aspect_ratio)
    return a / (2.0 + math.sqrt(a * a + 4.0))


#: default `sign_width` of the config [m/s] (`aero.sign_width`): the width over which
#: $\mathrm{sgn}(v_z)$ of eq. 1.9 is smoothed as $\tanh(v_z/w)$. Chosen for smooth periodic
#: solves, measured by `validation/sign_width.py`: the flapping rotor DW-A converges at 8 rev/s
#: (eq. 1.9 as printed does not: Newton cycles about v_z = 0 and stops after 41 iterations) in 5
#: Newton steps, at 4 rev/s in 6 instead of 8, while its mean lift moves by +0.075 % and the
#: resonant wing's thrust at 60 and 70 Hz by < 1e-9 (relative). 0.02 m/s is too narrow
#: (17 steps at 4 rev/s), 0.1 m/s moves the lift by 0.18 %. It is 1-2 % of the section speeds
#: of insect-scale wings (a few m/s); a much slower or faster wing may want it scaled.
SIGN_WIDTH = 0.05

#: default stall angle and half-width of the attached/separated blend [rad]: attached flow up
#: to 10 deg, fully separated (eqs. 1.10-1.11, the leading-edge vortex) from 30 deg.
STALL_ANGLE, STALL_WIDTH = float(np.deg2rad(20.0)), float(np.deg2rad(10.0))


class Translational(AbstractStripTerm):
    r"""Translational (leading-edge-vortex) force normal to the wing, `004_...txt` eq. 1.9 per
    strip: $F' = -\mathrm{sgn}(v_z)\tfrac12\rho c U^2\sqrt{C_L^2(\alpha) + C_D^2(\alpha)}$,
    at the centre of pressure `center_of_pressure(alpha)` (fraction of the chord from the
    leading edge). Any coefficient functions of alpha [rad] may replace the defaults.

    `sign_width` [m/s] (default 0 here: eq. 1.9 as printed; a config's default is `SIGN_WIDTH` =
    0.05 m/s, chosen for smooth periodic solves) replaces $\mathrm{sgn}(v_z)$ by $\tanh(v_z/w)$.
    Eq. 1.9 keeps $|F'| = 0.39\,\tfrac12\rho c U^2$ at $\alpha = 0$ (the $C_D(0)$ of eq. 1.11),
    so the force jumps when $v_z$ changes sign; a two-way wing can then chatter about $v_z = 0$
    and the periodic solve does not converge (the flapping rotor above 6 rev/s). A width of a
    few cm/s, small against the section speeds, removes it.
    Static (a setting, not a fitted parameter)."""

    circulatory: ClassVar[bool] = True
    lift: Callable = eqx.field(static=True, default=dickinson_lift)
    drag: Callable = eqx.field(static=True, default=dickinson_drag)
    center_of_pressure: Callable = eqx.field(static=True, default=dickinson_center_of_pressure)
    sign_width: float = eqx.field(static=True, default=0.0)
    #: blend with attached flow (`attached=True`, config: the "suction" term):
    #: $C_N = f C_{N,att} + (1 - f)\sqrt{C_L^2 + C_D^2}$ with the thin-airfoil (Polhamus 1966,
    #: NASA TN D-3767, potential part) normal force $C_{N,att} = 2\pi\sin\alpha\cos\alpha$
    #: acting at the quarter chord, and $f$ = `attached_fraction(alpha, stall_angle,
    #: stall_width)`. The normal force then vanishes at zero angle (no jump at $v_z = 0$).
    attached: bool = eqx.field(static=True, default=False)
    stall_angle: float = eqx.field(static=True, default=STALL_ANGLE)
    stall_width: float = eqx.field(static=True, default=STALL_WIDTH)
    #: $\kappa$ = `finite_span_factor(A)`: the attached normal force $\kappa 2\pi\sin\alpha
    #: \cos\alpha$ of a wing of aspect ratio A (1: strip theory, no tip loss)
    span_factor: float = eqx.field(static=True, default=1.0)

    def _sign(self, vz):
        if self.sign_width > 0:
            # eq. 1.9 keeps |F| = 0.39 q c at alpha = 0 (C_D(0) of eq. 1.11), so the force
            # jumps when v_z changes sign; a two-way wing can then chatter about v_z = 0 and
            # the periodic solve does not converge. tanh(v_z / width) smooths the jump.
            return jnp.tanh(vz / self.sign_width)
        return jnp.sign(vz)

    def _separated(self, s, density):
        """Eq. 1.9 with eqs. 1.10-1.11: (force per unit span, centre of pressure)."""
        cl, cd, xc = angle_functions((self.lift, self.drag, self.center_of_pressure), s.alpha)
        cn = jnp.sqrt(cl**2 + cd**2)
        xcp = s.x_le - xc * s.chord
        return -self._sign(s.vz) * 0.5 * density * s.chord * s.speed**2 * cn, xcp

    def _attached(self, s, density):
        """Thin-airfoil normal force at the quarter chord (force per unit span, x)."""
        cn = self.span_factor * 2.0 * jnp.pi * jnp.sin(s.alpha) * jnp.cos(s.alpha)
        return (-self._sign(s.vz) * 0.5 * density * s.chord * s.speed**2 * cn,
                s.x_le - 0.25 * s.chord)

    def normal_force(self, s, density):
        if not self.attached:
            return self._separated(s, density)
        f = attached_fraction(s.blend_alpha, self.stall_angle, self.stall_width)
        fa, xa = self._attached(s, density)
        fs, xs = self._separated(s, density)
        # centre of pressure of the blend: moments of the two parts
        force = f * fa + (1 - f) * fs
        return force, (f * fa * xa + (1 - f) * fs * xs) / jnp.where(force == 0, 1.0, force)

    @property
    def lagged(self):
        """Only the attached part of the blend is lagged: without it, nothing."""
        return self.attached

    def strip_forces(self, s, sc, density):
        r"""The two parts of the blend at their own flow: the attached (circulatory,
        thin-airfoil) part $f\,C_{N,att}$ at the effective flow `sc` of the circulation lag,
        the separated (leading-edge-vortex) part $(1 - f)\sqrt{C_L^2 + C_D^2}$ of eqs.
        1.10-1.11 at the quasi-steady flow `s`: Wagner's function is attached-flow theory,
        and the force of the leading-edge vortex of a wing started at high angle builds up
        within about two chords of travel, without the Wagner delay of attached flow
        (Dickinson & Goetz 1993, J. Exp. Biol. 174, 45-64; the same split as the
        Leishman-Beddoes model, whose vortex lift is not lagged by the Wagner states,
        Leishman & Beddoes 1989). Without the blend (`attached=False`) the whole force is
        the separated one: no lag. $f$ is evaluated at `sc.blend_alpha` (the effective
        angle, or the delayed angle of the separation lag)."""
        fs, xs = self._separated(s, density)
        if not self.attached:
            return [(fs, xs)]
        f = attached_fraction(sc.blend_alpha, self.stall_angle, self.stall_width)
        fa, xa = self._attached(sc, density)
        return [(f * fa, xa), ((1 - f) * fs, xs)]


class LeadingEdgeSuction(AbstractStripTerm):
    r"""Leading-edge suction of attached flow: a chordwise force per unit span towards the
    edge that leads (the direction of the section's chordwise motion, $\mathrm{sgn}\,v_x$),
    $F'_x = \mathrm{sgn}(v_x)\,\eta f(\alpha)\,\tfrac12\rho c U^2\,2\pi\sin^2\alpha$.

    $2\pi\sin^2\alpha = C_{N,att}\tan\alpha$ is the suction that cancels the pressure drag of
    the attached normal force in steady 2-D flow (Polhamus 1966, NASA TN D-3767: $K_p
    \sin^2\alpha$ with $K_p = 2\pi$); with circulation lag, $\alpha$ is the effective angle
    and this is the attached chord force $C_C = C_{N\alpha}\alpha_E^2$ of Leishman & Beddoes
    (1989). $f(\alpha)$ = `attached_fraction`: the suction is lost as the leading edge
    separates (its momentum then goes into the leading-edge vortex, which eqs. 1.10-1.11 of
    `004_...txt` hold). `efficiency` $\eta$ is the recovery factor (1 for a thin plate in
    potential flow; Leishman & Beddoes use 0.95 for airfoils). The force lies in the wing
    plane: it does no work on transverse modes and enters the force outputs only."""

    circulatory: ClassVar[bool] = True
    stall_angle: float = eqx.field(static=True, default=STALL_ANGLE)
    stall_width: float = eqx.field(static=True, default=STALL_WIDTH)
    efficiency: float = eqx.field(static=True, default=1.0)
    #: $\kappa$ of a finite wing (`finite_span_factor`, Helmbold's slope for the aspect ratio
    #: $A = 4\kappa/(1 - \kappa^2)$, its inverse): the attached force is then normal to the
    #: flow the downwash leaves, turned by the induced angle $\alpha_i = C_{N,att}/(\pi A)$
    #: (elliptic loading, Anderson, Fundamentals of Aerodynamics, eqs. 5.43 and 5.62: the
    #: Trefftz-plane induced drag $C_L^2/\pi A$ of any wing of that span and lift), and the
    #: suction is $C_{N,att}\tan(\alpha - \alpha_i)$, $C_{N,att} = 2\pi\kappa\sin\alpha
    #: \cos\alpha$, so $\alpha_i = \tfrac12(1 - \kappa^2)\sin\alpha\cos\alpha$; the
    #: difference from $C_{N,att}\tan\alpha$ is the induced drag $C_L\alpha_i$ (1: 2-D).
    #: Prandtl's $\kappa = A/(A + 2)$ would give $\alpha - \alpha_i = \kappa\alpha$ at small
    #: angles; with Helmbold's low-aspect-ratio slope that shortcut overstates the induced drag
    #: by $2/(1 + \kappa)$ - 1, 19 % at A = 5.
    span_factor: float = eqx.field(static=True, default=1.0)
    #: span efficiency $e$ of the planform's loading (`aero.span_efficiency`, default 1:
    #: elliptic): $\alpha_i = C_{N,att}/(\pi e A)$; `lifting_line_efficiency` computes it
    span_efficiency: float = eqx.field(static=True, default=1.0)

    def normal_force(self, s, density):
        return jnp.zeros_like(s.chord), s.x_mid

    def chordwise_force(self, s, density):
        f = attached_fraction(s.blend_alpha, self.stall_angle, self.stall_width)
        k = self.span_factor
        sc = jnp.sin(s.alpha) * jnp.cos(s.alpha)
        induced = 0.5 * (1.0 - k * k) * sc / self.span_efficiency
        cs = self.efficiency * f * k * 2.0 * jnp.pi * sc * jnp.tan(s.alpha - induced)
        return jnp.sign(s.vx) * 0.5 * density * s.chord * s.speed**2 * cs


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


class PitchAddedMass(AbstractStripTerm):
    r"""The non-circulatory force of a pitching plate in a chordwise stream, Theodorsen's
    $\pi\rho b^2 U\dot\alpha$ (Theodorsen 1935, NACA Report 496, eq. for $L$; Bisplinghoff,
    Ashley & Halfman 1955, ch. 5: it acts at the three-quarter chord). In wing axes the
    pitch rate $\omega_y$ makes the normal velocity vary along the chord, $-\omega_y x$, and the
    stream $-v_x$ over the plate turns this into the apparent normal acceleration
    $v_x\omega_y$, so $F' = -\rho\tfrac{\pi}{4}c^2\,v_x\omega_y$ (eq. 1.8 of `004_...txt`
    carries the rest of the added mass, $a_{mid}$). Not in the default terms."""

    def normal_force(self, s, density):
        return -density * jnp.pi / 4 * s.chord**2 * s.vx * s.pitch_rate, s.x_le - 0.75 * s.chord


def _angle(vz, vx):
    """arctan(|vz|/|vx|) in [0, pi/2], 0 with a zero derivative where both vanish (the
    separation-lag state starts at 0, and a stroke reversal has vx = 0 on a step: plain
    arctan2 has a NaN derivative there, which the variational equation would carry)."""
    num, den = jnp.abs(vz), jnp.abs(vx)
    zero = (num == 0) & (den == 0)
    return jnp.where(zero, 0.0, jnp.arctan2(jnp.where(zero, 1.0, num), jnp.where(zero, 1.0, den)))


#: Jones' (1938, NACA Report 681) two-exponential fit of the Wagner function,
#: $\phi(s) = 1 - A_1 e^{-b_1 s} - A_2 e^{-b_2 s}$, s = U t / b (semichords travelled).
JONES_A = (0.165, 0.335)
JONES_B = (0.0455, 0.3)
#: time constants of the separation delay [semichords]: the leading-edge pressure lag T_p and
#: the separation-point lag T_f of Leishman & Beddoes (1989, J. Am. Helicopter Soc. 34(3),
#: 3-17; Leishman 2006, Principles of Helicopter Aerodynamics, sect. 9.14: T_p = 1.7,
#: T_f = 3.0 for the NACA 0012 at low Mach number). Literature values, not fitted here.
LB_TP, LB_TF = 1.7, 3.0


@eqx.filter_jit
def _max_section_rate(modes, kinematics):
    """max U/b of the rigid motion over 64 phases of the period [1/s] (compiled: evaluated
    eagerly it cost more than the periodic solve it sizes)."""
    zeros = jnp.zeros(modes.count)

    def rate(tau):
        s = strip_state(modes, kinematics.phase_motion(tau), zeros, zeros, False)
        return jnp.max(s.speed / (0.5 * s.chord))

    return jnp.max(jax.vmap(rate)(jnp.linspace(0.0, 1.0, 65)[:-1]))


class StripSections(eqx.Module):
    r"""The strips of `Modes` (`Modes.strip_points` consecutive points each) with the
    quadrature folded into matrices, so that the strip forces (nonlinear in the section
    kinematics, which are the same at every point of a strip) are evaluated once per strip.

    A strip force $F_s$ with centre of pressure $x_{cp}$, spread over the chord as the linear
    pressure $p_j = F_s/c\,[1 + 12(x_{cp} - x_m)(x_j - x_m)/c^2]$ (`QuasiSteady`), gives the
    modal force $Q_k = \sum_j \Phi_{kj}a_jp_j = \sum_s N_{ks}F_s + \sum_s
    M_{ks}F_s(x_{cp,s} - x_{m,s})$ with $N_{ks} = \sum_{j\in s}\Phi_{kj}a_j/c_j$ and
    $M_{ks} = \sum_{j\in s}12\,\Phi_{kj}a_j(x_j - x_{m,j})/c_j^3$ (`normal`, `moment`); a
    chordwise force per unit span $F_{x,s}$ spread uniformly gives $\sum_s T_{ks}F_{x,s}$,
    $T_{ks} = \sum_{j\in s}U_{kj}a_j/c_j$ (`inplane`). The same sums as the per-point
    evaluation, regrouped (equal to round-off). Built once per solve by
    `QuasiSteady.prepare`. Attributes as `Modes` (per strip), and the Galerkin basis of the
    lag states at the strips and its projector summed over each strip (`lag_basis`,
    `lag_projector`)."""

    y: Float[Array, " s"]
    chord: Float[Array, " s"]
    leading_edge: Float[Array, " s"]
    shape_dx: Float[Array, "n s"]
    chord_ref: Float[Array, "n s"]
    normal: Float[Array, "n s"]
    moment: Float[Array, "n s"]
    inplane: Float[Array, "n s"] | None = None
    lag_basis: Float[Array, "K s"] | None = None
    lag_projector: Float[Array, "K s"] | None = None

    def slope(self):
        return self.shape_dx

    def reference_shape(self):
        return self.chord_ref


def strip_sections(modes: Modes, load_shape: Array, lag_projection=None) -> StripSections:
    """`StripSections` of `modes` (see there), the pressure projected on `load_shape`
    (n, m) (`QuasiSteady.projection_shape`); `lag_projection` (P, G) at the points, if any."""
    k = modes.strip_points

    def first(a):  # the value of each strip (its first point)
        return a[..., ::k]

    def total(a):  # the sum over each strip's points
        return jnp.sum(a.reshape(a.shape[:-1] + (-1, k)), axis=-1)

    c, xm = modes.chord, modes.leading_edge - modes.chord / 2
    wa = modes.area / c
    inplane = None
    if modes.inplane_shape is not None:
        inplane = total(modes.inplane_shape[..., 0, :] * wa[..., None, :])
    basis = projector = None
    if lag_projection is not None:
        basis, projector = first(lag_projection[0]), total(lag_projection[1])
    return StripSections(
        y=first(modes.y), chord=first(c), leading_edge=first(modes.leading_edge),
        shape_dx=first(modes.slope()), chord_ref=first(modes.reference_shape()),
        normal=total(load_shape * wa[..., None, :]),
        moment=total(load_shape * (12.0 * wa * (modes.x - xm) / c**2)[..., None, :]),
        inplane=inplane, lag_basis=basis, lag_projector=projector)


def jacobian_tensors(st: StripSections) -> tuple[Float[Array, "nn f"], Float[Array, "nn 2f"]]:
    r"""The constant matrix that maps the per-strip derivatives of the strip forces to the
    modal force's Jacobian, $[\partial Q/\partial q; \partial Q/\partial\dot q]$ flattened
    (2 n^2,), in one product (`QuasiSteady.force_jacobian`).

    With $J_{v,ks} = \sum_f C^f_{ks}\,\partial F^f_s/\partial v_z$ and $J_{p,ks}$ alike
    along the pitch rate ($C^f$ = `normal`, `moment`, `inplane` for the force, its moment and
    the chordwise force), $\partial Q_k/\partial q_j = -\sum_s J_{v,ks} v_{x,s} W_{,x,js}$ and
    $\partial Q_k/\partial\dot q_j = \sum_s J_{v,ks} W_{ref,js} - J_{p,ks} W_{,x,js}$
    (`elastic_section_motion`). Columns: $(v_x\,\partial_v F^f, \partial_v F^f,
    \partial_p F^f)$ for each f, rows as the flattened (q, qdot) blocks."""
    folds = [st.normal, st.moment] + ([st.inplane] if st.inplane is not None else [])
    dx, ref = st.slope(), st.reference_shape()
    n = dx.shape[0]
    outer = lambda c, b: (c[:, None, :] * b[None, :, :]).reshape(n * n, -1)  # noqa: E731
    a = jnp.concatenate([outer(c, dx) for c in folds], axis=1)
    b = jnp.concatenate([outer(c, ref) for c in folds], axis=1)
    return -a, jnp.concatenate([b, -a], axis=1)


class QuasiSteady(AbstractAero):
    r"""Quasi-steady strip-theory aerodynamics: a sum of `terms` (default: `Translational`,
    `Rotational`, `AddedMass`), `004_...txt` eqs. 1.6-1.14.

    Each strip (spanwise quadrature station) moves with the rigid motion plus, in the two-way
    model, the elastic velocity at its pitch axis (x = 0), its elastic twist (which tilts the
    chord against the flow) and twist rate (which adds to the pitch rate). Each term's force per
    unit span is spread over the chord as a linear pressure with the term's centre of
    pressure as centroid, $p(x) = F'/c\,[1 + 12(x_{cp} - x_m)(x - x_m)/c^2]$, and projected on the
    modes ($Q_k = \int p W_k dA$, exact for shapes linear along the chord).

    **Circulation lag** (`circulation_lag=True`): the circulatory terms (`Translational`,
    `LeadingEdgeSuction`) see the effective normal velocity of Wagner's indicial response
    instead of the quasi-steady one, through Jones' two-state approximation
    $\phi(s) = 1 - A_1 e^{-b_1 s} - A_2 e^{-b_2 s}$ ($A = 0.165, 0.335$; $b = 0.0455, 0.3$; s
    the semichords travelled; Jones 1938, NACA Report 681; Leishman, Principles of Helicopter
    Aerodynamics, 2006, sect. 8.14) at every quadrature point:

    $$\dot x_i = -b_i\frac{U}{b}x_i + w,\quad
      w_e = (1 - A_1 - A_2)\,w + \frac{U}{b}(A_1 b_1 x_1 + A_2 b_2 x_2),$$

    with $b = c/2$, U the section speed and $w = v_z + d\,\omega_y$ the quasi-steady normal
    velocity at the three-quarter chord ($d = c(0.75 - \hat x_0)$, the pitch-rate part that
    `Rotational` carries; $d = 0$ without that term). For harmonic motion of reduced frequency
    $k = \omega b/U$ this gives $w_e/w = 1 - \sum_i A_i\,ik/(ik + b_i)$, Jones' approximation
    of Theodorsen's $C(k)$, and $w_e \to w$ (quasi-steady) as $k \to 0$. The attached part
    of the translational force and the suction are evaluated at the effective normal
    velocity $v_{z,e} = w_e - d\,\omega_y$ (its angle and speed); `Rotational` keeps the
    quasi-steady $d\,\omega_y$, so in attached flow the circulatory normal force is
    $-\pi\rho U c\,w_e$, Theodorsen's $2\pi\rho U b\,C(k)\,w_{3/4}$. The added-mass terms
    are non-circulatory and have no lag (Theodorsen 1935). The states follow $(q, \dot q)$
    in the state vector: a pair per quadrature point ($2m$; `lag_functions=None`), or, with
    `lag_functions` = K, a Galerkin projection of the state fields $x_i(y)$ on the Legendre
    polynomials $P_0..P_{K-1}$ of the span coordinate, $x_i = \sum_j a_{ij}P_j(y)$, $M\dot a_i =
    \int P (w - b_i\tfrac{U}{b}x_i) \,dy$ with $M = \int P P^T dy$ on the quadrature (2K states;
    exact for a uniform span, and the cost of the periodic solve grows with the state count).

    The lag acts on the attached (circulatory) flow only: the attached part of the
    `Translational` blend and the suction; the separated (leading-edge-vortex) part of the
    blend, and the whole `Translational` force without the blend, keep the quasi-steady flow
    (see `Translational.strip_forces`). Without an attached-flow term (the `Translational`
    blend with `attached=True`, `LeadingEdgeSuction`) there is nothing to lag:
    `circulation_lag` is then refused (InputError).

    **Separation delay** (`separation_lag=True`, needs `circulation_lag`): the angle at which
    the attached fraction $f$ of the blend is evaluated is delayed like the separation of
    Leishman & Beddoes (1989): the effective normal velocity $v_{z,e}$ passes a first-order
    lag of $T_p$ = 1.7 semichords (their leading-edge pressure lag) and a second of $T_f$ =
    3.0 (their separation-point lag), $\dot x_3 = \tfrac{U}{bT_p}(v_{z,e} - x_3)$,
    $\dot x_4 = \tfrac{U}{bT_f}(x_3 - x_4)$, and $f = f(\arctan|x_4|/|v_x|)$. Leishman and
    Beddoes lag the separation point $f'(\alpha')$ itself by $T_f$; lagging its argument
    instead keeps the states linear in the flow (so the spanwise Galerkin projection below
    applies) and is the same to first order in the oscillation about a mean. In a fast
    oscillation the flow then stays attached to larger angles and separates later, as in
    dynamic stall; as $k \to 0$, $x_4 \to v_{z,e}$ and $f$ is the static blend. Two more
    state fields (4 in all).

    **Arguments:** `density` [kg/m^3]; `terms`; `coupling` `"two-way"` or `"one-way"`;
    `circulation_lag` (static, default False); `separation_lag` (static, default False);
    `lag_functions` (static, default 2: a linear spanwise variation of the lag, within 0.05 %
    of one pair per point on the forward-flight plate of `validation/plate.py`);
    `load_shape` (static): the displacement field the strip pressure is projected on,
    $Q_k = \int p\,\Phi_k\,dA$. `"surface"` (default): the mode's own $W_k$. `"chord-line"`:
    each strip's straight chord line $W_{ref,k} + xW_{,x,k}$, the same line the strip's
    kinematics see (`Modes.reference_shape`, `slope`), so loads and kinematics are one
    Galerkin pair (virtual work of the strip model). The two agree for beam modes, whose
    sections stay straight. Plate modes camber: with `"surface"` a strip force computed from
    the chord line does work on camber it does not see, so the aerodynamic operator need not
    dissipate; the rotor wing's film modes (`pan2024_dw_a`) then diverge two-way
    (status 2 at 80 to 1280 steps per period), and solve with `"chord-line"` (Floquet
    multiplier 0.02). The added mass (`added_mass_matrix`) is the chord line's in both.
    """

    density: Float[Array, ""] = eqx.field(converter=_f)
    terms: tuple = (Translational(), Rotational(), AddedMass())
    coupling: Literal["two-way", "one-way"] = eqx.field(static=True, default="two-way")
    circulation_lag: bool = eqx.field(static=True, default=False)
    lag_functions: int | None = eqx.field(static=True, default=2)
    separation_lag: bool = eqx.field(static=True, default=False)
    load_shape: Literal["surface", "chord-line"] = eqx.field(static=True, default="surface")
    # (P, G): Legendre basis at the points (K, m) and the Galerkin projector M^-1 P W (K, m),
    # set by `prepare` (computed on the fly otherwise)
    lag_projection: tuple | None = None
    #: the strips with the quadrature folded in (`StripSections`), set by `prepare` (the
    #: modal force is then evaluated per strip; per point otherwise)
    strips: StripSections | None = None
    #: the Runge-Kutta stages in a loop (`AbstractAero.stage_loop`): the strip forces are
    #: hundreds of operations per stage
    stage_loop: ClassVar[bool] = True

    def __check_init__(self):
        check_leaf("aero.density", self.density)
        if self.coupling not in ("two-way", "one-way"):
            raise InputError(
                f"aero.coupling must be 'two-way' or 'one-way', got {self.coupling!r}")
        if not isinstance(self.circulation_lag, bool):
            raise InputError(
                f"aero.circulation_lag must be true or false, got {self.circulation_lag!r}")
        if not isinstance(self.separation_lag, bool):
            raise InputError(
                f"aero.separation_lag must be true or false, got {self.separation_lag!r}")
        if self.load_shape not in ("surface", "chord-line"):
            raise InputError(f"aero.load_shape must be 'surface' or 'chord-line', got "
                             f"{self.load_shape!r}")
        if self.circulation_lag and not any(t.lagged for t in self.terms):
            raise InputError("aero.circulation_lag lags the attached flow, and no term has "
                             "any: add 'suction' to aero.terms (the translational force alone "
                             "is the separated, quasi-steady one)")
        if self.separation_lag and not self.circulation_lag:
            raise InputError("aero.separation_lag delays the separation of the lagged "
                             "(attached) flow; it needs aero.circulation_lag = true")
        k = self.lag_functions
        if k is not None and (not isinstance(k, int) or isinstance(k, bool) or k < 1):
            raise InputError(f"aero.lag_functions must be a positive integer, got {k!r}")

    @property
    def linear_in_state(self):
        return False

    @property
    def states_decoupled(self):
        # one-way: the strip states see the rigid motion only, so U/b and the quasi-steady w
        # are functions of time and the Jones (and separation-delay) equations are linear in
        # the states; the force is a function of time and the states alone
        return self.circulation_lag and self.coupling == "one-way"

    def _galerkin(self, modes):
        return (self.circulation_lag and self.lag_functions is not None
                and self.lag_functions < modes.y.shape[-1])

    def state_count(self, modes):
        if not self.circulation_lag:
            return 0
        return self._groups * (self.lag_functions if self._galerkin(modes)
                               else modes.y.shape[-1])

    @property
    def _groups(self):
        """State fields: Jones' two, and the two of the separation lag."""
        return 4 if self.separation_lag else 2

    def _projection(self, modes):
        if self.lag_projection is not None:
            return self.lag_projection
        y = modes.y
        lo, hi = jnp.min(y), jnp.max(y)
        eta = 2.0 * (y - lo) / jnp.where(hi > lo, hi - lo, 1.0) - 1.0
        P = [jnp.ones_like(eta), eta]
        for j in range(1, self.lag_functions - 1):  # Bonnet's recursion
            P.append(((2 * j + 1) * eta * P[j] - j * P[j - 1]) / (j + 1))
        P = jnp.stack(P[: self.lag_functions])
        W = modes.area / modes.chord
        G = jnp.linalg.solve((P * W) @ P.T, P * W)
        return P, G

    def state_rate_bound(self, modes, kinematics):
        """$b_2 \\max U/b$ of the rigid motion over 64 phases of the period (None without the
        lag or when the model is traced or batched)."""
        if not self.circulation_lag or modes.y.ndim != 1:
            return None
        r = concrete(_max_section_rate(modes, kinematics))
        fastest = max(JONES_B[1], 1.0 / LB_TP) if self.separation_lag else JONES_B[1]
        return None if r is None else fastest * float(np.max(r))

    def prepare(self, modes, kinematics):
        out = self
        if self._galerkin(modes):
            out = dataclasses.replace(out, lag_projection=self._projection(modes))
        per_point_states = self.circulation_lag and not self._galerkin(modes)
        if modes.chord is None or modes.leading_edge is None or per_point_states:
            return out  # (no strip data: `strip_state` says so; a lag pair per point)
        return dataclasses.replace(out, strips=strip_sections(
            modes, self.projection_shape(modes), out.lag_projection))

    def _point_states(self, modes, xa):
        """(x_1, x_2[, x_3, x_4]) at the quadrature points from the state vector."""
        g = self._groups
        h = xa.shape[-1] // g
        xs = tuple(xa[..., i * h:(i + 1) * h] for i in range(g))
        if isinstance(modes, StripSections):  # `modes` are the strips of `prepare`
            return tuple(x @ modes.lag_basis for x in xs)
        if self._galerkin(modes):
            P, _ = self._projection(modes)
            return tuple(x @ P for x in xs)
        return xs

    def _lag_arm(self, s):
        if any(isinstance(t, Rotational) for t in self.terms):
            return s.chord * (0.75 - s.axis_fraction)
        return jnp.zeros_like(s.chord)

    def _lag(self, modes, s, xa):
        """(quasi-steady 3/4-chord velocity w, U/b, effective strip state of the circulatory
        terms, the states at the points) from the Jones states `xa`."""
        if xa is None:
            raise InputError("QuasiSteady with circulation_lag needs the aerodynamic states "
                             "(the state vector beyond (q, qdot))")
        xs = self._point_states(modes, xa)
        x1, x2 = xs[:2]
        (a1, a2), (b1, b2) = JONES_A, JONES_B
        d = self._lag_arm(s)
        w = s.vz + d * s.pitch_rate
        rate = s.speed / (0.5 * s.chord)
        we = (1.0 - a1 - a2) * w + rate * (a1 * b1 * x1 + a2 * b2 * x2)
        vz = we - d * s.pitch_rate
        eff = StripState(vx=s.vx, vz=vz, speed=jnp.sqrt(s.vx**2 + vz**2),
                         alpha=jnp.arctan2(jnp.abs(vz), jnp.abs(s.vx)),
                         pitch_rate=s.pitch_rate, accel_mid=s.accel_mid, chord=s.chord,
                         x_le=s.x_le, x_mid=s.x_mid, axis_fraction=s.axis_fraction,
                         separation_alpha=(_angle(xs[3], s.vx) if self.separation_lag
                                           else None))
        return w, rate, eff, xs

    def strip_states(self, modes, motion, q, qdot, xa=None):
        """(quasi-steady strip state, the one the circulatory terms see)."""
        s = strip_state(modes, motion, q, qdot, self.coupling == "two-way")
        if not self.circulation_lag:
            return s, s
        return s, self._lag(modes, s, xa)[2]

    def state_rate(self, modes, motion, q, qdot, xa):
        if self.strips is not None:
            modes = self.strips
        s = strip_state(modes, motion, q, qdot, self.coupling == "two-way")
        w, rate, eff, xs = self._lag(modes, s, xa)
        b1, b2 = JONES_B
        r = [w - b1 * rate * xs[0], w - b2 * rate * xs[1]]
        if self.separation_lag:  # the two first-order lags of the separation delay
            r += [rate / LB_TP * (eff.vz - xs[2]), rate / LB_TF * (xs[2] - xs[3])]
        if isinstance(modes, StripSections):
            r = [modes.lag_projector @ ri for ri in r]
        elif self._galerkin(modes):
            _, G = self._projection(modes)
            r = [G @ ri for ri in r]
        return jnp.concatenate(r, axis=-1)

    def pressure(self, modes, motion, q, qdot, xa=None):
        """Pressure at the quadrature points [Pa] along +z."""
        s, sc = self.strip_states(modes, motion, q, qdot, xa)
        p = jnp.zeros_like(s.chord)
        for term in self.terms:
            for f, xcp in term.strip_forces(s, sc, self.density):
                p = p + f / s.chord * (1.0 + 12.0 * (xcp - s.x_mid) * (modes.x - s.x_mid)
                                       / s.chord**2)
        return p

    def chordwise_traction(self, modes, motion, q, qdot, xa=None):
        """Chordwise force per unit area along +x [Pa] (the suction spread over the chord), or
        None when no term has one."""
        s, sc = self.strip_states(modes, motion, q, qdot, xa)
        out = None
        for term in self.terms:
            f = term.chordwise_force(sc if term.circulatory else s, self.density)
            if f is not None:
                out = f / s.chord if out is None else out + f / s.chord
        return out

    def projection_shape(self, modes) -> Array:
        """The field the pressure is projected on (`load_shape`), shape (n, m)."""
        if self.load_shape == "chord-line":
            return modes.reference_shape() + modes.x * modes.slope()
        return modes.shape

    def modal_force(self, modes, motion, q, qdot, xa=None):
        if self.strips is not None:
            return self._strip_modal_force(self.strips, motion, q, qdot, xa)
        force = self.projection_shape(modes) @ (modes.area * self.pressure(modes, motion, q,
                                                                             qdot, xa))
        if modes.inplane_shape is not None:  # the suction does work on the in-plane U_k
            tx = self.chordwise_traction(modes, motion, q, qdot, xa)
            if tx is not None:
                force = force + modes.inplane_shape[:, 0, :] @ (modes.area * tx)
        return force

    def _strip_parts(self, s, sc):
        """Per strip: (normal force [N/m], its moment about mid-chord [N], chordwise force
        [N/m] or None) of all terms."""
        force = moment = 0.0
        for term in self.terms:
            for f, xcp in term.strip_forces(s, sc, self.density):
                force = force + f
                moment = moment + f * (xcp - s.x_mid)
        fx = [term.chordwise_force(sc if term.circulatory else s, self.density)
              for term in self.terms]
        fx = [f for f in fx if f is not None]
        return force, moment, (sum(fx) if fx else None)

    def _fold(self, st, force, moment, fx):
        out = st.normal @ force + st.moment @ moment
        if st.inplane is not None and fx is not None:
            out = out + st.inplane @ fx
        return out

    def _strip_modal_force(self, st, motion, q, qdot, xa):
        """`modal_force` per strip (`StripSections`): the same sums, regrouped."""
        s, sc = self.strip_states(st, motion, q, qdot, xa)
        return self._fold(st, *self._strip_parts(s, sc))

    @property
    def has_force_jacobian(self):
        return self.strips is not None and not self.circulation_lag

    def force_jacobian(self, modes, motion, q, qdot):
        r"""(Q, dQ/dq, dQ/dqdot) per strip, without circulation lag. The state enters a
        strip's forces only through its normal velocity and pitch rate
        (`elastic_section_motion`), so the Jacobian is $\partial Q/\partial(q, \dot q) =
        \sum_s J_{v,s}\,\partial v_{z,s}/\partial(q, \dot q) + J_{p,s}\,\partial\omega_s/
        \partial(q, \dot q)$ with $J_{v,s}$, $J_{p,s}$ the derivatives of the folded strip
        forces (`StripSections`) along the two per-strip directions: two tangents of S values
        instead of one of S values per column of the variational equation (whose primal
        transcendentals, f64 sin, cos and atan2 at 15-30 ns each on CPU, XLA evaluated again
        in every column's fusion)."""
        st = self.strips
        n = q.shape[-1]
        s0 = strip_state(st, motion, jnp.zeros(n), jnp.zeros(n), False)
        two_way = self.coupling == "two-way"
        vz, pitch = s0.vz, s0.pitch_rate
        if two_way:
            dvz, dpitch = elastic_section_motion(st, s0.vx, q, qdot)
            vz, pitch = vz + dvz, pitch + dpitch

        def parts(vz, pitch):
            s = section_state(s0.vx, vz, pitch, s0.accel_mid, st.chord, st.leading_edge)
            force, moment, fx = self._strip_parts(s, s)
            return force, moment, (jnp.zeros_like(force) if fx is None else fx)

        (force, moment, fx), lin = jax.linearize(parts, vz, pitch)
        one, zero = jnp.ones_like(vz), jnp.zeros_like(vz)
        Q = self._fold(st, force, moment, fx)
        if not two_way:
            return Q, jnp.zeros((n, n)), jnp.zeros((n, n))
        dv, dp = lin(one, zero), lin(zero, one)
        dx, ref = st.slope(), st.reference_shape()
        if n <= 2:
            # (n, S) products: XLA fuses the strips' transcendentals into each and evaluates
            # them n times over, which is cheaper than the concatenation below for n <= 2
            Jv = self._fold_columns(st, *dv)
            Jp = self._fold_columns(st, *dp)
            return Q, -(Jv * s0.vx) @ dx.T, Jv @ ref.T - Jp @ dx.T
        # Both Jacobians by two products with the strips' constant tensors
        # (`jacobian_tensors`); measured per variational pass: plate, 4 modes 10.5 -> 7.7 ms;
        # beam, 4 modes 5 % faster; beam, 2 modes 15 -> 27 ms, hence the branch above
        k = len(dv) if st.inplane is not None else 2
        a, b = jacobian_tensors(st)
        Fq = a @ jnp.concatenate([d * s0.vx for d in dv[:k]])
        Fqd = b @ jnp.concatenate([*dv[:k], *dp[:k]])
        return Q, Fq.reshape(n, n), Fqd.reshape(n, n)

    def _fold_columns(self, st, force, moment, fx):
        """(n, S): the strip-wise derivative of the folded force."""
        out = st.normal * force + st.moment * moment
        if st.inplane is not None:
            out = out + st.inplane * fx
        return out

    def added_mass_matrix(self, modes):
        """$\\rho\\int m_a(y) W_j(x_m) W_k(x_m)\\,dy$ for the two-way model (None otherwise)."""
        if self.coupling != "two-way":
            return None
        dens = [t.added_mass_density(modes.chord) for t in self.terms]
        dens = [d for d in dens if d is not None]
        if not dens:
            return None
        xm = modes.leading_edge - modes.chord / 2
        w_mid = modes.reference_shape() + xm * modes.slope()  # W at mid-chord of each strip
        # area weights / chord = spanwise weight of each point (points of a strip share it)
        wy = modes.area / modes.chord
        return self.density * (w_mid * (wy * sum(dens))) @ w_mid.T
