r"""Forces, power and section motion of a solved wing (time series over one period).

Definitions (wing axes x chordwise, y spanwise, z normal; inertial axes X, Y, Z with Z up):

- Aerodynamic force: the pressure acts along the deformed normal
  $n \approx (-W_{,x}, 0, 1)$ (the spanwise slope is dropped: it tilts the force along the span
  and produces no lift or thrust), so $F_w = \int p\,(-W_{,x}, 0, 1)\,dA$ in wing axes and
  $F = R(t)F_w$ in inertial axes. Lift is $F_Z$; the horizontal components are drag or thrust.
- Aerodynamic moment about the wing-frame origin (on the flapping axis), inertial axes:
  $M = R\int p\,r\times n\,dA$ with $r = (x, y, 0)$; $M_Z$ is the yaw torque that turns a
  flapping-wing rotor.
- On a rotating body (`BodyRotation`) the force in body axes, `force_body` $= R_{flap}F_w$,
  and for a constant rate the rotor drag $d = -F_{body}\cdot\hat v$ with $\hat v =
  \mathrm{sign}(\Omega)\,\hat a\times\hat y$ the direction in which the span axis travels
  (`002_...txt` eq. 3: "d is the horizontal drag force"; negative d is thrust that drives the
  rotor).
- Aerodynamic power, the rate of work of the wing on the air:
  $P_{aero} = -\int p\,u_n\,dA$ with $u_n$ the normal velocity of each point (rigid + elastic).
- Structural damping power $P_{damp} = \sum_k 2\zeta_k\omega_k\dot q_k^2$.
- Root torque about the flapping axis (single-axis flapping, $\Omega = (\dot\alpha, 0, 0)$): the
  drive applies $\tau = \dot H_x - M_{aero}$ with the angular momentum
  $H_x = \dot\alpha(I_{xx} + q\cdot q) + S^{(y)}\cdot\dot q$ (for mass-normalised modes
  $\int W^2 dm = q\cdot q$, $\int yW\,dm = S^{(y)}\cdot q$) and $M_{aero} = \int y\,p\,dA$.
  The input power is $P_{in} = \tau\dot\alpha$. From the modal equations,
  $\dot E = P_{in} - P_{aero} - P_{damp}$ with $E$ the kinetic plus elastic energy, so over a
  period $\langle P_{in}\rangle = \langle P_{aero}\rangle + \langle P_{damp}\rangle$ (tested).
  The rigid term needs $I_{xx} = \int y^2 dm$, which `loads` takes from the `Wing`; it drops out
  of every cycle average.
- Section motion at a span station $y_s$: flapping angle $\phi_s = \phi + \arctan(W(0,
  y_s)/y_s)$ (the rigid stroke plus the angle of the bending deflection over the lever arm) and
  feathering $\theta_s = \theta_{rigid} + \arctan W_{,x}(y_s)$ (rigid pitch plus the angle of
  the deformed chord line, leading edge to trailing edge), as in sect. 4 of
  `003_216a003558f2dc3b.txt`. The arctangents are the angles of the deformed lines; the slopes
  themselves are the small-angle values (within 1 % below 10 deg, 9 % high at 0.5 rad) and
  pass 90 deg where a linear model is driven far past its range (the resonant plate wing at
  its thrust peak: a chordwise slope of 2.1, i.e. 121 "deg", is a chord line at 65 deg).

Coefficients of `002_587c5dec4a8e472e.txt` eqs. 3-5: $C_l = \bar l/(\tfrac12\rho\bar U^2 S)$,
$C_d = \bar d/(\tfrac12\rho\bar U^2 S)$ with $\bar U = 2f\Phi R$; $P_f = \bar C_l/(\bar C_l -
\bar C_d)$ as printed (eq. 4); $S_P = \bar L/\bar P$ [N/W] (eq. 5).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from scipy.optimize import brentq

from ._checks import concrete
from ._compile import top_level_jit
from .aero import NormalDrag, QuasiSteady, Vacuum, rigid_normal_velocity
from .errors import InputError
from .kinematics import BodyRotation
from .signal import harmonic_coefficients
from .solve import steady_state


def pressure(model, motion, q, qdot, xa=None):
    """Aerodynamic pressure at the quadrature points [Pa] for any aero model of flapjax
    (`xa`: the aerodynamic states of a model that has them)."""
    aero = model.aero
    if isinstance(aero, Vacuum):
        return jnp.zeros_like(model.modes.y)
    if isinstance(aero, QuasiSteady):
        return aero.pressure(model.modes, motion, q, qdot, xa)
    if isinstance(aero, NormalDrag):
        return aero.pressure(model.modes, motion, qdot)
    raise InputError(f"loads are not available for the aero model {type(aero).__name__}")


def _instant(model, t, z, zdot, rigid_inertia):
    md = model.modes
    n = md.count
    q, qd, qdd = z[:n], z[n:2 * n], zdot[n:2 * n]
    xa = z[2 * n:] if z.shape[-1] > 2 * n else None  # aerodynamic states (circulation lag)
    mo = model.kinematics.motion(t)
    p = pressure(model, mo, q, qd, xa)
    dx = md.shape_dx if md.shape_dx is not None else jnp.zeros_like(md.shape)
    slope = q @ dx
    # in-plane (chordwise) force of the leading-edge suction, if the aero model has one
    tau = (model.aero.chordwise_traction(md, mo, q, qd, xa)
           if isinstance(model.aero, QuasiSteady) else None)
    suction = jnp.zeros(()) if tau is None else jnp.sum(md.area * tau)
    fw = jnp.stack([suction - jnp.sum(md.area * p * slope), jnp.zeros(()),
                    jnp.sum(md.area * p)])
    R = model.kinematics.rotation(t)
    # the normal velocity the pressure works on: the field it is projected on in the modal
    # force (`QuasiSteady.load_shape`), so that P_in = P_aero + P_damp over a period holds
    shape = (model.aero.projection_shape(md) if isinstance(model.aero, QuasiSteady)
             else md.shape)
    un = rigid_normal_velocity(md, mo) + qd @ shape
    # moment about the wing-frame origin: r x n with r = (x, y, 0), n = (-W_x, 0, 1)
    mw = jnp.stack([jnp.sum(md.area * p * md.y), -jnp.sum(md.area * p * md.x),
                    jnp.sum(md.area * p * md.y * slope)
                    - (0.0 if tau is None else jnp.sum(md.area * tau * md.y))])
    out = {
        "force_wing": fw,
        "force": R @ fw,
        "moment": R @ mw,
        "aero_power": -jnp.sum(md.area * p * un) - (
            0.0 if tau is None else jnp.sum(md.area * tau * (mo.velocity[0]
                                                             - mo.omega[2] * md.y))),
        "suction_force_wing": jnp.stack([suction, jnp.zeros(()), jnp.zeros(())]),
        "damping_power": jnp.sum(2 * md.damping_ratio * md.natural_frequency * qd**2),
        "aero_moment_x": jnp.sum(md.area * p * md.y),
    }
    kin = model.kinematics
    if isinstance(kin, BodyRotation):
        out["force_body"] = kin.flapping.rotation(t) @ fw
        if kin.rate is not None:
            # direction of travel of the span axis (body y) as the rotor turns
            v = jnp.sign(kin.rate) * jnp.cross(kin.axis / jnp.linalg.norm(kin.axis),
                                               jnp.array([0.0, 1.0, 0.0]))
            out["rotor_drag"] = -jnp.sum(out["force_body"] * v)
    if model.kinematics.single_axis:
        ad, add = mo.omega[0], mo.omega_dot[0]
        hdot = (add * (rigid_inertia + q @ q) + 2 * ad * (q @ qd)
                + md.mass_moment_y @ qdd)
        tau = hdot - out["aero_moment_x"]
        out["root_torque"] = tau
        out["input_power"] = tau * ad
    return out


@top_level_jit
def _series(model, t, z, ixx):
    system = model.reduced()
    zdot = jax.vmap(lambda ti, zi: system.vector_field(ti, zi))(t, z)
    return jax.vmap(lambda ti, zi, zd: _instant(model, ti, zi, zd, ixx))(t, z, zdot)


def rigid_inertia(wing, points: int = 64):
    r"""$I_{xx} = \int y^2\,dm$ of the wing about the flapping axis [kg m^2], by
    `points`-point Gauss-Legendre quadrature along the span. (Compiled: evaluated eagerly, the
    layered wing's sections took 1.8 s of small operations on first use.)"""
    return _rigid_inertia(wing, int(points))


@top_level_jit
def _rigid_inertia(wing, points):
    xg, wg = np.polynomial.legendre.leggauss(points)
    s = jnp.asarray(0.5 * (xg + 1))
    sec = wing.section(s)
    y = wing.root_offset + wing.span * s
    return wing.span * jnp.sum(0.5 * jnp.asarray(wg) * sec.mass_per_length * y**2)


def loads(sol, *, wing=None) -> dict:
    """Time series over the period of a `SteadyState` (one model, not a batch): `t` [s],
    `force` (N, 3) and `force_wing` (N, 3) [N], `moment` (N, 3) [N m], `aero_power`,
    `damping_power` [W], on a rotating body `force_body` (N, 3) [N] and, for a constant rate,
    `rotor_drag` [N] (module docstring); for single-axis flapping `root_torque` [N m] and
    `input_power` [W]; `mean` holds the cycle averages. `wing` (the `Wing`) supplies $I_{xx}$
    for the rigid part of the torque (which averages out; without it the torque is the
    elastic part and the aerodynamic moment)."""
    if sol.batched:
        raise InputError("loads takes one steady state, not a batch")
    model = sol.model
    ixx = 0.0 if wing is None else rigid_inertia(wing)
    series = {k: np.asarray(v) for k, v in _series(model, sol.t, sol.z, ixx).items()}
    series["t"] = np.asarray(sol.t)
    series["mean"] = {k: v.mean(axis=0) for k, v in series.items() if k != "t"}
    return series


def check_loads(model, what="loads") -> None:
    """One-line `InputError` unless the aero model of `model` gives a pressure (`pressure`):
    `Vacuum` (zero), `NormalDrag` or `QuasiSteady`."""
    if not isinstance(model.aero, (Vacuum, NormalDrag, QuasiSteady)):
        raise InputError(f"{what} needs an aero model with loads (quasi-steady, normal drag or "
                          f"vacuum), not {type(model.aero).__name__}")


def station_shapes(modes, y):
    r"""Bending $W_k(0, y_s)$ [kg$^{-1/2}$] and twist $W_{k,x}(y_s)$ [rad kg$^{-1/2}$] of each
    mode at the span station `y` [m] (module docstring): linear interpolation in y between the
    quadrature's spanwise points. $W(0, y)$ of each point's strip is $W - xW_{,x}$; in the beam
    model both are constant across the chord. Pure JAX (the points may be traced); a station
    off the quadrature raises an `InputError` where the points are concrete."""
    _check_station(modes, y)
    dx = modes.slope()
    w0 = modes.reference_shape()
    order = jnp.argsort(modes.y)
    yy = modes.y[order]
    at = jax.vmap(lambda row: jnp.interp(y, yy, row[order]))
    return at(w0), at(dx)


def _check_station(modes, y):
    ys, yc = concrete(modes.y), concrete(y)
    if ys is not None and yc is not None and not (ys.min() <= float(yc) <= ys.max()):
        raise InputError(f"section y = {float(yc):g} m lies outside the wing's quadrature "
                          f"[{ys.min():g}, {ys.max():g}] m")


def section_angles(model, t, z, y):
    r"""Flapping $\phi_s = \phi + \arctan(W(0, y_s)/y_s)$ and feathering $\theta_s =
    \theta_{rigid} + \arctan W_{,x}(y_s)$ [rad] of the section at `y` [m] at the times `t` with
    the states `z` (module docstring; `003_...txt` sect. 4): the rigid stroke and pitch are the
    kinematics' `stroke_angles`, the elastic parts the angles of the deformed span and chord
    lines. Pure JAX."""
    n = model.modes.count
    bend, twist = station_shapes(model.modes, y)
    stroke, _, pitch = jax.vmap(model.kinematics.stroke_angles)(t)
    q = z[:, :n]
    return stroke + jnp.arctan(q @ bend / y), pitch + jnp.arctan(q @ twist)


def section_motion(sol, y) -> dict:
    """Flapping and feathering of the section at the distance `y` [m] from the flapping axis
    (module docstring): time series `flapping`, `feathering` [rad], and the amplitude [deg]
    and phase of the fundamental, `feathering_lead_deg` (feathering ahead of flapping)."""
    if sol.batched:
        raise InputError("section_motion takes one steady state, not a batch")
    _check_station(sol.model.modes, y)
    flap, feather, flap_amp, feather_amp, lead = _section_motion(
        sol.model, sol.t, sol.z, jnp.asarray(y, dtype=float))
    return {"t": np.asarray(sol.t), "flapping": np.asarray(flap),
            "feathering": np.asarray(feather), "flapping_amplitude_deg": float(flap_amp),
            "feathering_amplitude_deg": float(feather_amp), "feathering_lead_deg": float(lead)}


@top_level_jit
def _section_motion(model, t, z, y):
    # one compiled function (eagerly, its small operations took 2 s on first use)
    flap, feather = section_angles(model, t, z, y)
    return flap, feather, *section_fundamentals(flap, feather)


def section_fundamentals(flapping, feathering):
    """Amplitudes [deg] of the fundamentals of the `flapping` and `feathering` series [rad]
    (one period, as `section_angles` gives them) and the lead [deg] of feathering ahead of
    flapping (NaN if flapping has no fundamental). Pure JAX, differentiable."""
    cf = harmonic_coefficients(flapping, (1,))[0]
    ct = harmonic_coefficients(feathering, (1,))[0]
    # |c_1| is the amplitude of the fundamental (x = A cos(wt + phi) -> c_1 = A e^{i phi})
    moving = jnp.abs(cf) > 0
    lead = jnp.where(moving, jnp.angle(ct / jnp.where(moving, cf, 1.0)), jnp.nan)
    return jnp.rad2deg(jnp.abs(cf)), jnp.rad2deg(jnp.abs(ct)), jnp.rad2deg(lead)


def rotor_coefficients(mean_lift, mean_drag, *, density, area, frequency, stroke_amplitude,
                       radius, input_power=None) -> dict:
    """C_l, C_d (`002_...txt` eq. 3 with U = 2 f Phi R), P_f (eq. 4) and S_P (eq. 5, if
    `input_power` [W] is given). Forces [N], area [m^2], `stroke_amplitude` Phi [rad]."""
    U = 2 * frequency * stroke_amplitude * radius
    q = 0.5 * density * U**2 * area
    cl, cd = mean_lift / q, mean_drag / q
    out = {"C_l": cl, "C_d": cd, "P_f": cl / (cl - cd), "U_ref": U}
    if input_power is not None:
        out["S_P"] = mean_lift / input_power
    return out


def motor_match(frequency, wing_torque, motor_speed, motor_torque, *, ratio=1.0) -> float:
    r"""Highest flapping frequency [Hz] at which a motor can drive the wing (`003_...txt`
    sect. 5, figs. 13-14).

    The wing needs the torque `wing_torque` [N m] at the flapping frequencies `frequency` [Hz]
    (e.g. the amplitude or RMS of `loads(...)["root_torque"]` over a sweep, at the crank). The
    motor delivers `motor_torque` [N m] at `motor_speed` [rev/s] (its torque-speed curve, falling
    with speed). With a gear/crank ratio `ratio` (motor revolutions per flapping cycle) the
    motor turns at `ratio * f` and delivers `ratio * motor_torque` at the flapping axis (no
    losses). The result is the first crossing, from below, of the available torque by the
    required one (linear interpolation between samples); `nan` if the motor never runs short
    in the range, and the lowest frequency if it cannot drive the wing at all.
    """
    f = np.asarray(frequency, dtype=float)
    need = np.asarray(wing_torque, dtype=float)
    ms, mt = np.asarray(motor_speed, dtype=float), np.asarray(motor_torque, dtype=float)
    if f.ndim != 1 or f.size < 2 or need.shape != f.shape or np.any(np.diff(f) <= 0):
        raise InputError("motor_match: frequency must be increasing with one wing torque each")
    if ms.ndim != 1 or ms.size < 2 or mt.shape != ms.shape or np.any(np.diff(ms) <= 0):
        raise InputError("motor_match: motor_speed must be increasing with one torque each")
    if ratio <= 0:
        raise InputError(f"motor_match: ratio must be positive, got {ratio!r}")
    avail = ratio * np.interp(ratio * f, ms, mt, right=0.0)
    margin = avail - need
    if margin[0] < 0:
        return float(f[0])
    below = np.nonzero(margin < 0)[0]
    if below.size == 0:
        return float("nan")
    i = below[0]
    return float(f[i - 1] + (f[i] - f[i - 1]) * margin[i - 1] / (margin[i - 1] - margin[i]))


def passive_rotation_rate(model, bracket, *, steps_per_period=None, xtol=1e-4, wing=None):
    r"""Rotation rate [rad/s] of a free flapping-wing rotor: the rate $\Omega$ at which the
    cycle-averaged aerodynamic moment about the rotation axis vanishes,
    $\langle M\cdot\hat a\rangle(\Omega) = 0$ (the mean inertial torque of a periodic motion is
    zero, so a rotor on a frictionless bearing settles there; `002_...txt` sect. 2.2).

    `model` has `BodyRotation` kinematics at a constant rate (its `rate` is replaced); `bracket`
    = (low, high) rates [rad/s] with the same sign convention, between which the mean moment
    changes sign. Brent's method on steady states (one compiled solve serves every rate: the
    rate is an array leaf). Without gravity the response in wing axes has the flapping period
    at any rate, which is what `flapping_rotor` builds (`cycles = 1`).

    **Returns:** dict with `rate` [rad/s], `rev_per_s`, `moment` (the residual mean moment
    [N m]) and `evaluations`.
    """


    kin = model.kinematics
    if not isinstance(kin, BodyRotation) or kin.rate is None:
        raise InputError("passive_rotation_rate needs BodyRotation kinematics at a constant rate")
    if model.gravity is not None and kin.cycles != 1:
        raise InputError("passive_rotation_rate: with gravity the period depends on the rate")
    axis = np.asarray(kin.axis) / np.linalg.norm(np.asarray(kin.axis))
    ixx = 0.0 if wing is None else rigid_inertia(wing)
    opts = {} if steps_per_period is None else {"steps_per_period": steps_per_period}
    calls = []

    def mean_moment(rate):
        m = eqx.tree_at(lambda mm: mm.kinematics.rate, model, jnp.asarray(float(rate)))
        sol = steady_state(m, **opts)
        series = _series(m, sol.t, sol.z, ixx)
        value = float(np.mean(np.asarray(series["moment"]) @ axis))
        calls.append((float(rate), value))
        return value

    lo, hi = (float(b) for b in bracket)
    m_lo, m_hi = mean_moment(lo), mean_moment(hi)
    if np.sign(m_lo) == np.sign(m_hi):
        raise InputError(f"passive_rotation_rate: the mean yaw moment has the same sign at both "
                          f"ends of the bracket ({m_lo:.3g} and {m_hi:.3g} N m at {lo:g} and "
                          f"{hi:g} rad/s); widen it")
    rate = brentq(mean_moment, lo, hi, xtol=xtol)
    return {"rate": rate, "rev_per_s": abs(rate) / (2 * np.pi), "moment": calls[-1][1],
            "evaluations": len(calls)}
