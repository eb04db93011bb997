r"""Solvers: transient response from rest, periodic steady state, Floquet multipliers.

Time is integrated in the phase variable $\tau = t/T$ ($T$ the flapping period) with a fixed
step $1/N$: the step grid is the same for every frequency, so a batch of models with different
frequencies shares one compiled function, and every stroke reversal (where the drag has a kink)
is a step boundary, so the Runge-Kutta method keeps its full order.

Periodic orbit (shooting on one period). Let $\Phi(z_0)$ be the one-period flow map. Integrating
the variational equation $\dot Z = (\partial f/\partial z) Z$, $Z(0) = I$, beside the state
(the tangent map is taken of the vector field by `jax.jvp`; for an explicit Runge-Kutta method
this is exactly the Jacobian of the discrete flow map, i.e. `jacfwd` of the flow map) gives the
monodromy matrix $M = \partial\Phi/\partial z_0$ in the same pass. A Newton step from a base
state $z_b$ is $\delta = (I - M)^{-1}(\Phi(z_b) - z_b)$ and the orbit is
$z(t) = z(t; z_b) + Z(t)\,\delta$.

- Models affine in the state (vacuum, linearised or one-way drag): with $z_b = 0$ this is exact,
  one augmented pass gives the orbit, and it is an explicit differentiable formula. A single
  solve takes that pass without integrating step after step: every Runge-Kutta step is an
  affine map, all N of them are computed at once and only composed in sequence
  (`_affine_period`); a batch integrates its lanes together (`_batched`). Both differentiate
  the orbit by the implicit function theorem along a plain pass from its start
  (`_affine_orbit`; `_affine_orbit_parallel` after the parallel pass: the steps' parameter
  tangents from the orbit's states, all at once, then their recurrence).
- Nonlinear models (exact two-way drag, quasi-steady): Newton iterations (with
  `stop_gradient`, never differentiated) converge $z_b \to z^*$, safeguarded: where a Newton
  step did not reduce the defect $|\Phi(z) - z|$ (a nonsmooth vector field, such as the
  sign changes of the quasi-steady forces, can make Newton cycle) the next step is the
  fixed-point step $z \leftarrow \Phi(z)$, which contracts by the largest Floquet multiplier
  for a stable orbit; one final augmented pass from $z^*$ gives the orbit. For quasi-steady
  strips (single solves) every variational pass is a plain pass that saves its stages, with the
  Jacobians at all stages evaluated at once afterwards (`_parallel_variational`), and the final
  pass is the Newton loop's last pass, from the last iterate, once its own correction is below
  100 `rtol` (`_stage_parallel_orbit`); a batch of them starts each lane's Newton iteration
  from the orbits of the lanes before it (`_mapped_lanes`).
  Because $\Phi(z^*) - z^* \approx 0$, the derivative of $z^* + \delta$ with respect to any
  parameter $\theta$ is $(I - M)^{-1}\partial\Phi/\partial\theta$: the implicit function theorem,
  not an unrolled Newton loop.
- Aerodynamic states (circulation lag): with one-way coupling the system is block-triangular
  (the states see the rigid motion only and obey a linear ODE), solved by two linear shooting
  passes without Newton (`_triangular_period`); with two-way coupling the Newton iteration
  takes plain passes with a Broyden-updated monodromy between variational ones, since the
  variational pass costs several plain ones there. The final augmented pass is as above.

Integration: by default the stages of the solver's Butcher tableau (Tsit5) are unrolled in a
`lax.scan` over the fixed steps (see `_integrate`); both `jax.grad` and `jax.jacfwd` work. Passing
a diffrax `adjoint` (or a solver without an explicit tableau) uses `diffrax.diffeqsolve` on the
same step grid instead: then reverse mode needs `RecursiveCheckpointAdjoint()` and forward mode
`ForwardMode()`. The two paths agree to round-off (tested).

Stability: the eigenvalues of $M$ are the Floquet multipliers. An orbit with a multiplier of
modulus above one is unstable (negative aerodynamic damping or parametric resonance); it is
flagged (`stable=False`, `status="unstable"`) and raises under `throw=True`.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
import os
from concurrent.futures import ThreadPoolExecutor
from fractions import Fraction

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Complex, Float, Int

from . import limits
from ._checks import concrete
from ._compile import top_level, top_level_jit
from .aero import QuasiSteady, materialised_angle_functions
from .errors import InputError
from .model import FlappingWing
from .signal import peak_to_peak


#: status codes of a steady-state solve, in order.
class RESULTS(enum.IntEnum):
    """Outcome of a periodic solve, carrying its message (the pattern of diffrax `RESULTS`).

    `SteadyState.status` holds the integer value (traced, so it batches); `RESULTS(status)`
    turns a concrete one back into the member, whose `message` says what happened. The CLI
    maps `ok` to exit 0 and the others to exit 1; sweeps store the value per point.
    """

    ok = 0, ""
    unstable = 1, ("the periodic orbit is unstable (a Floquet multiplier has modulus > 1); "
                   "use throw=False to inspect it")
    failed = 2, ("solve failed (non-finite state or Newton did not converge); try more "
                 "steps_per_period")
    nonlinear = 3, ("the periodic response is beyond the linear model's validity (tip "
                    "deflection amplitude above `LINEAR_DEFLECTION_LIMIT` of the span); set by "
                    "sweeps, reported as a warning by single solves")

    def __new__(cls, value: int, message: str):
        obj = int.__new__(cls, value)
        obj._value_ = value
        obj.message = message
        return obj


#: status names by value (`STATUS[status]`), from `RESULTS`.
STATUS = tuple(r.name for r in RESULTS)

DEFAULT_STEPS = 128

#: the modal model is linear (small deflection, small rotation): a tip deflection amplitude
#: (half the peak-to-peak) above this fraction of the span is outside its validity. Source of
#: the size: the elastica of a cantilever under an end load (Bisshopp & Drucker 1945,
#: Q. Appl. Math. 3, 272): where linear theory gives delta/L = 1/3 (P L^2 / EI = 1), the exact
#: deflection is 0.302 L, an error of 10 %; at 0.2 L the error is about 4 %.
LINEAR_DEFLECTION_LIMIT = 0.3


def deflection_ratio(model, tip_pp):
    """Tip deflection amplitude over the span: `tip_pp` / 2 / span, the span taken as the
    spread of the modes' quadrature points (jittable; batches)."""
    return 0.5 * tip_pp / jnp.ptp(model.modes.y, axis=-1)


#: the elastic twist of a section (the turn of its chord line, small-angle slope dW/dx) is
#: linear only while tan(theta) ~ theta: at 0.5 rad the slope overstates the angle by 9 %.
LINEAR_TWIST_LIMIT = 0.5


def validity_warnings(model, tip_pp, twist_pp=None) -> list[str]:
    """One-line warnings for a concrete solution outside the linear model's validity: the tip
    deflection amplitude above `LINEAR_DEFLECTION_LIMIT` of the span, or the elastic tip twist
    amplitude (`twist_pp` / 2 [rad], the slope of the tip's chord line) above
    `LINEAR_TWIST_LIMIT`."""
    out = []
    ratio = float(np.max(np.asarray(deflection_ratio(model, tip_pp))))
    if ratio > LINEAR_DEFLECTION_LIMIT:
        out.append(f"tip deflection amplitude {100 * ratio:.0f} % of the span exceeds the "
                   f"linear model's validity ({100 * LINEAR_DEFLECTION_LIMIT:.0f} %): the "
                   "response is not physical")
    if twist_pp is not None and 0.5 * float(np.max(twist_pp)) > LINEAR_TWIST_LIMIT:
        out.append(f"elastic tip twist amplitude {np.degrees(0.5 * float(np.max(twist_pp))):.0f}"
                   f" deg exceeds the small-rotation model's validity "
                   f"({np.degrees(LINEAR_TWIST_LIMIT):.0f} deg): the response is not physical")
    return out

#: the quasi-Newton iteration of models with aerodynamic states (see `_steady_core`) keeps
#: the (Broyden-updated) monodromy of its last variational pass while the defect falls at least
#: by this factor per plain pass; a slower step makes the next pass variational.
CHORD_CONTRACTION = 0.5

#: an orbit is unstable if a Floquet multiplier has modulus above 1 + STABILITY_TOL.
STABILITY_TOL = 1e-6
#: the final pass's relative Newton correction (`SteadyState.residual`) of a converged orbit is
#: at most RESIDUAL_FACTOR rtol + RESIDUAL_FLOOR (Newton stops on an estimate of it)
RESIDUAL_FACTOR = 100.0
RESIDUAL_FLOOR = 1e-14


def default_solver():
    """The default fixed-step integrator: Tsit5 (5th order, 7 stages, FSAL)."""
    return diffrax.Tsit5()


#: largest w_max h that the automatic step count of `steady_state` and `simulate` accepts.
MAX_OMEGA_STEP = 0.3


def auto_steps(model, base: int = DEFAULT_STEPS, max_omega_step: float = MAX_OMEGA_STEP, *,
               omega=None, period=None) -> int:
    """`base` steps per period, raised to the multiple of 4 (and of the stroke reversals'
    phase denominators, so that a step falls on each reversal) that keeps w_max T / N at most
    `max_omega_step`. At low flapping frequency the wing vibrates many times per flapping period
    and needs more steps.

    `omega` (fastest natural frequency [rad/s]) and `period` [s] default to the model's, when
    concrete (under tracing `base` is returned); a sweep passes the arrays of its grid points
    (with its own `base` and `max_omega_step`). The one step rule of `steady_state`,
    `simulate` and `sweep`.
    """
    w = concrete(model.modes.natural_frequency) if omega is None else np.asarray(omega, float)
    T = concrete(model.period) if period is None else np.asarray(period, float)
    if w is None or T is None:
        m = _step_multiple(model)
        return m * -(-base // m)
    if omega is None:  # the model's own: one row of frequencies per (batched) period
        w = np.max(w, axis=-1)
    with np.errstate(over="ignore", invalid="ignore"):
        wT = float(np.max(w * T))
    if omega is None and period is None:
        # the decay rate of aerodynamic states (circulation lag), if any, is resolved alike
        lam = model.aero.state_rate_bound(model.modes, model.kinematics)
        if lam is not None:
            wT = max(wT, lam * float(np.max(T)))
    need = max(wT / max_omega_step, float(base))
    m = _step_multiple(model)
    # refused before the integer conversion: 1e300 Hz would otherwise overflow it
    limits.check("solver.steps_per_period", need, detail=(
        f"the automatic step count for a fastest natural frequency of {np.max(w):.3g} rad/s "
        f"over a period of {np.max(T):.3g} s"))
    return m * int(np.ceil(need / m))


def _step_multiple(model) -> int:
    """The step counts that put a step on every stroke reversal are the multiples of this
    (and of 4): the least common multiple of the reversal phases' denominators."""
    dens = (Fraction(p).limit_denominator(10_000).denominator
            for p in model.kinematics.reversal_phases)
    return math.lcm(4, *dens)


def _check_steps(model: FlappingWing, steps: int) -> int:
    if not isinstance(steps, (int, np.integer)) or isinstance(steps, bool) or steps < 4:
        raise InputError(f"steps_per_period must be an integer >= 4, got {steps!r}")
    limits.check("solver.steps_per_period", steps)
    phases = model.kinematics.reversal_phases
    for p in phases:
        if abs(p * steps - round(p * steps)) > 1e-9:
            dens = (Fraction(q).limit_denominator(10_000).denominator for q in phases)
            multiple = math.lcm(*dens)
            raise InputError(
                f"steps_per_period={steps} does not put a step on the stroke reversal at "
                f"phase {p:g} of the period (use a multiple of {multiple})"
            )
    return int(steps)


def _phase_field(tau, z, system):
    # `system` is a `ReducedSystem` (integrals done once, outside the time loop).
    return system.phase_vector_field(tau, z)


def _augmented_field(tau, state, system):
    z, Z = state
    if system.has_jacobian:  # quasi-steady strips: the Jacobian, then one product
        dz, J = system.phase_jacobian(tau, z)
        return dz, J @ Z
    dz, jvp_fn = jax.linearize(lambda zz: _phase_field(tau, zz, system), z)
    dZ = jax.vmap(jvp_fn, in_axes=1, out_axes=1)(Z)
    return dz, dZ


def _state_field(tau, state, system):
    """(x_a, X) of the aerodynamic states alone, for a model with `states_decoupled` (their
    rate is affine in x_a and independent of (q, qdot), which are set to zero)."""
    xa, X = state
    zeros = jnp.zeros(system.natural_frequency.shape[-1])
    mo = system.kinematics.phase_motion(tau)
    rate = lambda x: system.period * system.aero.state_rate(  # noqa: E731
        system.modes, mo, zeros, zeros, x)
    dx, jvp_fn = jax.linearize(rate, xa)
    return dx, jax.vmap(jvp_fn, in_axes=1, out_axes=1)(X)


def _modal_field(tau, state, system):
    """(z, Z) with tangent columns along (q, qdot) only, for a model with `states_decoupled`:
    Z is (s, 2n), its rows of the aerodynamic states zero (they do not depend on q, qdot), and
    the tangent is taken with respect to (q, qdot) alone, so it does not pass through the
    nonlinear force (a function of the states, not of q, qdot)."""
    z, Z = state
    nq = Z.shape[1]
    n = nq // 2
    dz, jvp_fn = jax.linearize(
        lambda q, qd: system.phase_rate_of_parts(tau, q, qd, z[nq:]), z[:n], z[n:nq])
    return dz, jax.vmap(jvp_fn, in_axes=1, out_axes=1)(Z[:n], Z[n:nq])


def _batch_first(batched, *arrays):
    """Arrays saved by `_augmented_period` as (N+1, B, ...) with the batch axis first."""
    return tuple(jnp.moveaxis(a, 1, 0) for a in arrays) if batched else arrays


def _triangular_period(systems, n2, shape, *, steps, solver, adjoint, batched):
    r"""Orbit pass of a block-triangular model (`states_decoupled`): no Newton iteration.

    The aerodynamic states obey $\dot x_a = A(\tau)x_a + b(\tau)$, so one pass of their
    equations from $x_a = 0$ with $X = I$ gives $\Phi_a(0)$ and their monodromy $M_a$, and
    the periodic $x_a^* = (I - M_a)^{-1}\Phi_a(0)$ exactly. The modal equations are affine in
    $(q, \dot q)$ with a forcing of time and $x_a$: a pass of the whole state from
    $(0, x_a^*)$ with tangent columns along $(q, \dot q)$ only gives their monodromy $M_q$
    (and the orbit, corrected by `_finish`). The monodromy is
    $\begin{pmatrix}M_q & M_{qa}\\ 0 & M_a\end{pmatrix}$: its eigenvalues are those of $M_q$
    and $M_a$ whatever $M_{qa}$, and the correction along the $x_a$ columns is
    $(I - M_a)^{-1}(\Phi_a(x_a^*) - x_a^*)$, zero to round-off, so the $M_{qa}$ block (the
    costly tangent through the nonlinear force) is left at zero in the Z returned. Every step
    is an explicit differentiable formula (the derivative of the fixed point is that of the
    implicit function theorem). Returns (z_base, traj, Z) with the batch axis first."""
    lift = jax.vmap if batched else (lambda f: f)
    sa = n2 - systems.natural_frequency.shape[-1] * 2
    nq = n2 - sa
    aug = dict(steps=steps, solver=solver, adjoint=adjoint, batched=batched)
    xT, X = _augmented_period(systems, jnp.zeros(shape + (sa,)), save_steps=True,
                              field=_state_field, **aug)
    xT, X = _batch_first(batched, xT, X)
    xa0 = lift(lambda p, m: _solve(jnp.eye(sa) - m, p))(xT[..., -1, :], X[..., -1, :, :])
    z_base = jnp.concatenate([jnp.zeros(shape + (nq,)), xa0], axis=-1)
    traj, Zq = _augmented_period(systems, z_base, save_steps=True,
                                 columns=jnp.eye(n2)[:, :nq], field=_modal_field, **aug)
    traj, Zq = _batch_first(batched, traj, Zq)
    Za = jnp.concatenate([jnp.zeros(X.shape[:-2] + (nq, sa)), X], axis=-2)
    return z_base, traj, jnp.concatenate([Zq, Za], axis=-1)


def _integrate(field, y0, system, *, steps, periods, solver, adjoint, save_steps):
    """Integrate on the fixed phase grid tau_k = k/N. `system` is passed to `field` as args.

    With `adjoint=None` and an explicit Runge-Kutta solver (anything with a Butcher
    `tableau`, e.g. `diffrax.Tsit5()`), the stages of the solver's tableau are unrolled inside a
    `lax.scan` over the steps (`_unrolled_rk`): XLA then fuses the stage combinations, which
    is 1.6x faster than `diffeqsolve` on a batch (whose stage loop is a checkpointed while loop),
    gives identical results to round-off (tested), and supports both `jax.grad` and
    `jax.jacfwd`. Otherwise `diffrax.diffeqsolve` is used with the given adjoint.

    Returns the saved states with time first: (N periods + 1, ...) or (1, ...).
    """
    tableau = _explicit_tableau(solver, adjoint)
    if tableau is not None:
        return _unrolled_rk(field, y0, system, steps=steps, periods=periods,
                            tableau=tableau, save_steps=save_steps)
    n = int(periods) * steps
    grid = jnp.linspace(0.0, float(periods), n + 1)
    saveat = diffrax.SaveAt(t0=True, steps=True) if save_steps else diffrax.SaveAt(t1=True)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(field),
        solver,
        t0=0.0,
        t1=float(periods),
        dt0=None,
        y0=y0,
        args=system,
        stepsize_controller=diffrax.StepTo(ts=grid),
        saveat=saveat,
        max_steps=n,
        adjoint=diffrax.RecursiveCheckpointAdjoint() if adjoint is None else adjoint,
        throw=False,
    )
    return sol.ys


def _unrolled_rk(field, y0, system, *, steps, periods, tableau, save_steps):
    """Fixed-step explicit Runge-Kutta with the stages of `tableau` unrolled, in `lax.scan`;
    the stages in a loop instead (`_looped_rk_step`) where the force model asks for it
    (`AbstractAero.stage_loop`)."""
    looped = getattr(getattr(system, "aero", None), "stage_loop", False)
    step = (_looped_rk_step if looped else _rk_step)(field, system, tableau=tableau,
                                                       steps=steps)

    def body(y, k):
        y1 = step(k * (1.0 / steps), y)  # tau_k, exactly as k h
        return y1, (y1 if save_steps else None)

    n = int(periods) * steps
    yT, ys = jax.lax.scan(body, y0, jnp.arange(n, dtype=jnp.float64))
    if save_steps:
        return jax.tree.map(lambda y_, s: jnp.concatenate([y_[None], s]), y0, ys)
    return jax.tree.map(lambda y_: y_[None], yT)


#: the parallel pass of an affine model (`_affine_period`) holds N s (s + 1) numbers per
#: intermediate; above this many (32 MiB) the sequential pass is used instead
PARALLEL_MAX_ELEMENTS = 2**22


def _explicit_tableau(solver, adjoint):
    """The solver's Butcher tableau where the unrolled path applies, else None."""
    tableau = getattr(solver, "tableau", None)
    explicit = isinstance(tableau, diffrax.ButcherTableau) and tableau.a_diagonal is None
    return tableau if adjoint is None and explicit else None


def _affine_period(system, n2, *, steps, tableau):
    r"""(traj, Z) of one period of an affine model (one lane), as `_augmented_period` from
    $z = 0$ with $Z = I$ (shapes (N+1, s) and (N+1, s, s)), without a sequential pass of the
    vector field.

    For a vector field affine in the state, each explicit Runge-Kutta step is an affine map
    $z_{k+1} = S_k z_k + s_k$ (the same stages, evaluated at $z_k = 0$ with tangent columns
    $I$). The N maps are independent, so they are computed at once (vectorised over the steps:
    every stage of the method is one evaluation of the vector field over N phases), and only
    their running compositions, $Z_k = S_{k-1}\cdots S_0$ and $\varphi_k(0)$, are sequential:
    a loop of (s, s) products with nothing else in it (`_compositions`). Equal to the
    sequential pass to round-off (tested). Measured against the sequential pass, same
    process: the single-mode paper wing's steady solve 103 -> 28 us and its `jax.grad` 490 ->
    90 us (the derivative runs through vectorised code, not N steps of the vector field);
    the six-state vacuum beam of `mohren2015` (1720 steps) 10.4 -> 3.3 ms, its plate (38880
    steps) 507 -> 206 ms; compile no slower. (A parallel prefix, `associative_scan`, ran no
    faster and compiled 2x slower.) Used for single solves; a batch keeps the sequential
    pass with the lanes last (`_batched`), faster there (measured, 20 lanes). A steady
    solve differentiates its orbit by `_affine_orbit_parallel` instead of through this pass:
    the single-mode wing's `jax.grad` 116 -> 85 us against a forward solve of 35-37 us, same
    machine (the pull-back of the augmented steps' 1 + s columns and of the matrix loop
    became that of one column and a vector loop)."""
    return _affine_pass(system, n2, steps=steps, tableau=tableau)[:2]


def _affine_pass(system, n2, *, steps, tableau):
    """(traj, Z, S) of `_affine_period` with the step maps S (N, s, s) themselves."""
    step = _rk_step(_augmented_field, system, tableau=tableau, steps=steps)
    taus = jnp.arange(steps, dtype=jnp.float64) * (1.0 / steps)
    s, S = jax.vmap(lambda tau: step(tau, (jnp.zeros(n2), jnp.eye(n2))))(taus)

    Z, traj = _compositions(S, s)
    return (jnp.concatenate([jnp.zeros((1, n2)), traj]),
            jnp.concatenate([jnp.eye(n2)[None], Z]), S)


def _recurrence(S, F):
    """X_k = S_k X_{k-1} + F_k from X_{-1} = 0 (k = 0..N-1): S (N, n, n), F (N, n, m).

    One loop whose body is a product of tiny matrices written as a broadcast sum, so that XLA
    fuses it (a dot per product costs more per step). Linear in F: reverse mode transposes it
    into one backward loop of the same kind."""

    def body(X, maps):
        Sk, Fk = maps
        X = jnp.sum(Sk * X[None, :, :], axis=1) + Fk
        return X, X

    return jax.lax.scan(body, jnp.zeros(F.shape[1:]), (S[..., None], F))[1]


@jax.custom_jvp
def _compositions(S, s):
    """Running compositions of the affine maps z -> S_k z + s_k (k = 0..N-1) from (I, 0):
    (Z_k, t_k) = (S_k ... S_0, the image of 0), shapes (N, n, n), (N, n).

    The tangent is the same recurrence forced by the tangents of the maps,
    dZ_k = S_k dZ_{k-1} + dS_k Z_{k-1} and dt_k = S_k dt_{k-1} + dS_k t_{k-1} + ds_k, with the
    forcing computed for all k at once (`_compositions_jvp`): the derivative of the loop is then
    one loop like the value's (measured on the single-mode wing's 128 steps: the forward-mode
    derivative of the loop 74 -> 21 us against `jax.jvp` of the loop itself)."""
    n = s.shape[-1]
    # X = [Z | t] with the forcing [S_0 | s_0] at k = 0 and [0 | s_k] after
    X = _recurrence(S, jnp.concatenate([S.at[1:].set(0.0), s[..., None]], axis=-1))
    return X[..., :n], X[..., n]


@_compositions.defjvp
def _compositions_jvp(primals, tangents):
    S, s = primals
    dS, ds = tangents
    Z, t = _compositions(S, s)
    n = s.shape[-1]
    Zp = jnp.concatenate([jnp.eye(n)[None], Z[:-1]])  # Z_{k-1}
    tp = jnp.concatenate([jnp.zeros((1, n)), t[:-1]])
    F = jnp.sum(dS[..., :, :, None] * jnp.concatenate([Zp, tp[..., None]], -1)[..., None, :, :],
                axis=-2)
    X = _recurrence(S, F.at[..., n].add(ds))
    return (Z, t), (X[..., :n], X[..., n])


def _rk_step(field, system, *, tableau, steps):
    """One step `(tau, y) -> y1` of the explicit Runge-Kutta method of `tableau`, stages
    unrolled, step 1/`steps`."""
    c, a, b, used = _tableau_lists(tableau)
    h = 1.0 / steps

    def combine(y, coeffs, ks):
        terms = [(w, k) for w, k in zip(coeffs, ks, strict=False) if w and k is not None]
        return jax.tree.map(lambda y_, *kk: y_ + h * sum(w * k_ for (w, _), k_ in
                                                            zip(terms, kk, strict=True)),
                            y, *[k for _, k in terms]) if terms else y

    def step(tau, y):
        ks = []
        for i in range(len(b)):
            if not used[i]:
                ks.append(None)
                continue
            yi = y if i == 0 else combine(y, a[i - 1], ks)
            ks.append(field(tau + c[i] * h, yi, system))
        return combine(y, b, ks)

    return step


def _stage_step(field, system, *, tableau, steps):
    """One step `(tau, y) -> (y1, Y)` of the explicit Runge-Kutta method of `tableau`, as
    `_rk_step`, with Y the inputs of the used stages stacked on a leading axis (`_stage_nodes`
    gives their phases), the stages in a loop (`lax.fori_loop`) instead of unrolled: the same
    arithmetic (equal to round-off), the vector field compiled once instead of once per stage.
    For the quasi-steady strips' plain pass (`_stage_pass`), whose vector field is large:
    measured on `resonant_wing_model2` (128 steps), the pass alone compiles in 0.45 s instead
    of 1.9 s and runs in 2.8 ms instead of 2.1; in one process, the compile of a jitted steady
    solve, unrolled -> rolled: 4 plate modes 6.2 -> 3.4 s, 2 beam modes 4.1 -> 2.7 s, the
    rotor `pan2024_dw_a-beam` (6 elements) 6.0 -> 4.0 s, with run times within the machine's
    noise (31 / 29, 56 / 62, 24 / 21 ms) and orbits equal to 1e-15."""
    A, B, C = _stage_coefficients(tableau)
    h = 1.0 / steps

    def step(tau, y):
        def stage(r, KY):
            K, Y = KY
            yi = y + h * jnp.tensordot(A[r], K, axes=1)
            return K.at[r].set(field(tau + C[r] * h, yi, system)), Y.at[r].set(yi)

        zeros = jnp.zeros((B.shape[0],) + y.shape, y.dtype)
        K, Y = jax.lax.fori_loop(0, B.shape[0], stage, (zeros, zeros))
        return y + h * jnp.tensordot(B, K, axes=1), Y

    return step


def _looped_rk_step(field, system, *, tableau, steps):
    """`_rk_step` with the stages in a loop (`lax.fori_loop`), for a state of any pytree (the
    variational pass's (z, Z)): the same arithmetic as the unrolled stages (equal to
    round-off), the vector field compiled once instead of once per stage. Measured (2 CPU
    cores, one process each): the steady solve of the two-way `resonant_wing_model2-beam`
    with circulation lag (2 modes, 4 lag states, 280 steps, its tangent through the force
    along every column) compiles in 4.6 s instead of 12.3 s and runs in 736 ms against 747
    ms, the orbits equal to 1e-15."""
    A, B, C = _stage_coefficients(tableau)
    h = 1.0 / steps

    def step(tau, y):
        def stage(r, K):
            yi = jax.tree.map(lambda y_, K_: y_ + h * jnp.tensordot(A[r], K_, axes=1), y, K)
            k = field(tau + C[r] * h, yi, system)
            return jax.tree.map(lambda K_, k_: K_.at[r].set(k_), K, k)

        zeros = jax.tree.map(lambda y_: jnp.zeros((B.shape[0],) + y_.shape, y_.dtype), y)
        K = jax.lax.fori_loop(0, B.shape[0], stage, zeros)
        return jax.tree.map(lambda y_, K_: y_ + h * jnp.tensordot(B, K_, axes=1), y, K)

    return step


def _stage_coefficients(tableau):
    """(A, B, C) of the used stages of an explicit tableau (`_tableau_lists`): A (r, r) the
    stage weights below the diagonal, B (r,) the solution's, C (r,) the nodes."""
    c, a, b, used = _tableau_lists(tableau)
    idx = [i for i, u in enumerate(used) if u]
    A = np.zeros((len(idx), len(idx)))
    for r, i in enumerate(idx):
        for col, j in enumerate(idx):
            A[r, col] = a[i - 1][j] if i and j < len(a[i - 1]) else 0.0
    return (jnp.asarray(A), jnp.asarray([b[i] for i in idx]),
            jnp.asarray([c[i] for i in idx]))


def _tableau_lists(tableau):
    """(c, a, b, used) of an explicit tableau as Python floats: c with the first stage's 0, a
    the rows below the diagonal, `used[i]` whether stage i's derivative feeds the solution or
    a later stage (an FSAL stage that only feeds the error estimate is not)."""
    c = [0.0, *(float(x) for x in np.asarray(tableau.c))]
    a = [[float(x) for x in np.asarray(row)] for row in tableau.a_lower]
    b = [float(x) for x in np.asarray(tableau.b_sol)]
    used = [bool(b[i]) or any(len(row) > i and row[i] for row in a) for i in range(len(b))]
    return c, a, b, used


def _stage_nodes(tableau, steps):
    """The phases (N, stages) of the used stages of every step, as `_rk_step` evaluates them:
    tau_k + c_i h with tau_k = k (1/N)."""
    c, _, _, used = _tableau_lists(tableau)
    h = 1.0 / steps
    offsets = jnp.asarray([ci * h for ci, u in zip(c, used, strict=True) if u])
    return (jnp.arange(steps, dtype=jnp.float64) * (1.0 / steps))[:, None] + offsets


def _stage_jacobians(system, taus, Y):
    """The vector field's Jacobian d(dz/dtau)/dz (m, s, s) at the phases `taus` (m,) and states
    `Y` (m, s) of one lane (a system with `has_jacobian`), vectorised over all of them, with
    the strips' angle functions behind a fusion boundary (`aero.angle_functions`)."""
    with materialised_angle_functions():
        return jax.vmap(lambda t, y: system.phase_jacobian(t, y)[1])(taus, Y)


def _step_maps(J, tableau, steps):
    """The tangent maps S_k (N, s, s) of the N steps from the Jacobians J (N, stages, s, s) at
    their used stages: K_i = J_i (I + h sum_l a_il K_l), S_k = I + h sum_i b_i K_i, the
    Runge-Kutta step's derivative (the variational equation integrated by the same stages)."""
    _, a, b, used = _tableau_lists(tableau)
    h = 1.0 / steps
    eye = jnp.eye(J.shape[-1])

    def combine(coeffs, ks):
        terms = [w * k for w, k in zip(coeffs, ks, strict=False) if w and k is not None]
        return eye + h * sum(terms) if terms else None

    ks, j = [], 0
    for i in range(len(b)):
        if not used[i]:
            ks.append(None)
            continue
        X = combine(a[i - 1], ks) if i else None
        ks.append(J[:, j] if X is None else J[:, j] @ X)
        j += 1
    return combine(b, ks)


def _product(S):
    """S_{N-1} ... S_0 of S (N, s, s), by a balanced tree of batched products."""
    while S.shape[0] > 1:
        even = S.shape[0] - S.shape[0] % 2
        P = S[1:even:2] @ S[0:even:2]
        S = jnp.concatenate([P, S[even:]]) if even < S.shape[0] else P
    return S[0]


def _parallel_variational(systems, z, *, steps, tableau, batched, save_steps=False):
    r"""One period of (z, Z) from (z, I), as `_augmented_period`, with the tangent taken off
    the sequential loop.

    A plain pass (the state alone, lanes last when `batched`) saves the input of every used
    stage; the vector field's Jacobian at all of them is then one vectorised evaluation
    (`_stage_jacobians`), each step's tangent map follows from its stages (`_step_maps`), and
    the monodromy is their product (`_product`), or with `save_steps` their running
    compositions (`_compositions`). This is the Jacobian of the discrete flow map, as the
    sequential pass's, to round-off (tested). The loop then holds the state's arithmetic only,
    bound by its cost per operation on small arrays, and the tangent's arithmetic runs on
    arrays over all stages at once. Measured in one process against the sequential pass, one
    lane: `resonant_wing_model2` (4 plate modes, 40 strips, 128 steps) one variational pass
    14-22 -> 5.5-8 ms (the plain pass with the stages 2.8 ms, the 768 stage Jacobians 4 ms),
    its steady solve 140 -> 39 ms and the gradient of its mean square tip deflection 101 -> 34
    ms; its 4-mode beam (160 strips, 280 steps) 369 -> 195 ms; the 2-mode beam 136 -> 127 ms,
    then 70 -> 40 ms with the fusion boundary of `aero.angle_functions` (XLA:CPU had
    evaluated the strips' sines and cosines again in every consumer of their derivatives).
    The batched form (`batched`, lanes last, tested) was slower than a loop over single lanes
    (`_mapped_lanes`), so `_steady_core` uses it for single lanes only.

    Returns $(\Phi(z), M)$, shapes (s,), (s, s), or with `save_steps` the trajectory and
    tangent maps (N+1, s), (N+1, s, s); for a batch the batch axis is first."""
    y0 = z.T if batched else z
    zT, Y, ys = _stage_pass(systems, y0, steps=steps, tableau=tableau, batched=batched)

    def lane(system, Y):  # Y (N, stages, s): the step maps, then their product(s)
        S = _stage_step_maps(system, Y, steps=steps, tableau=tableau)
        return _running_maps(S) if save_steps else _product(S)

    lanes = (lambda f: jax.vmap(f)(systems, jnp.moveaxis(Y, -1, 0))) if batched else (
        lambda f: f(systems, Y))
    Z = lanes(lane)
    if not save_steps:
        return (zT.T if batched else zT), Z
    traj = jnp.concatenate([y0[None], ys])
    return (jnp.moveaxis(traj, -1, 0) if batched else traj), Z


def _stage_pass(systems, y0, *, steps, tableau, batched):
    """The plain pass of `_parallel_variational` from `y0` (s,) or (s, lanes): (y_N, the
    inputs of the used stages (N, stages, s[, lanes]), the states after each step (N, s[,
    lanes])), the stages in a loop (`_stage_step`)."""
    field = _batched(_phase_field) if batched else _phase_field
    step = _stage_step(field, systems, tableau=tableau, steps=steps)

    def body(y, k):
        y1, Y = step(k * (1.0 / steps), y)  # tau_k, exactly as k h
        return y1, (Y, y1)

    zT, (Y, ys) = jax.lax.scan(body, y0, jnp.arange(steps, dtype=jnp.float64))
    return zT, Y, ys


def _stage_step_maps(system, Y, *, steps, tableau):
    """The step maps (N, s, s) of one lane from its stage inputs Y (N, stages, s)."""
    taus = _stage_nodes(tableau, steps).reshape(-1)
    J = _stage_jacobians(system, taus, Y.reshape(-1, Y.shape[-1]))
    return _step_maps(J.reshape(Y.shape + Y.shape[-1:]), tableau, steps)


def _running_maps(S):
    """(I, S_0, S_1 S_0, ..., S_{N-1} ... S_0), shape (N+1, s, s) (`_compositions`)."""
    Z, _ = _compositions(S, jnp.zeros(S.shape[:-1]))
    return jnp.concatenate([jnp.eye(S.shape[-1])[None], Z])


@eqx.filter_custom_jvp
def _stage_parallel_orbit(systems, z_start, *, steps, solver, max_newton, rtol):
    r"""The periodic solve of one quasi-steady lane (`_stage_parallel`) from `z_start` (the
    state where Newton starts, never differentiated): (z_base, traj, Z, res, k), the start of
    the final pass, its trajectory and tangent maps (N+1, s), (N+1, s, s), the estimated
    remaining correction and the Newton passes before the final one.

    The final pass is the loop's last pass (`_stage_parallel_newton`), so the pass is compiled
    once, not once in the loop and again after it (measured on `resonant_wing_model2`: the
    pass alone compiles in 3.5-4 s, its plain loop in 2 s), and it is not made twice. Its
    derivative is the final pass's from its start held fixed (the implicit function theorem
    then acts in `_finish`): the rule iterates without keeping the running maps and
    differentiates the final pass itself. (`solver`, not its tableau, is the static argument:
    the tableau holds numpy arrays.)"""
    tableau = _explicit_tableau(solver, None)
    return _stage_parallel_newton(systems, z_start, steps=steps, tableau=tableau,
                                  max_newton=max_newton, rtol=rtol, final=True)


@_stage_parallel_orbit.def_jvp
def _stage_parallel_orbit_jvp(primals, tangents, *, steps, solver, max_newton, rtol):
    (systems, z_start), (dsystems, _) = primals, tangents
    tableau = _explicit_tableau(solver, None)
    z_base, res, k = _stage_parallel_newton(systems, z_start, steps=steps, tableau=tableau,
                                            max_newton=max_newton, rtol=rtol, final=False)

    def final(s):
        return _parallel_variational(s, z_base, steps=steps, tableau=tableau, batched=False,
                                     save_steps=True)

    # along the leaves with tangents only (the others' are symbolic zeros, `None`: dense zeros
    # would carry their derivatives through the pass)
    live = jax.tree.map(lambda t: t is not None, dsystems, is_leaf=lambda x: x is None)
    diff, rest = eqx.partition(systems, live)
    (traj, Z), (dtraj, dZ) = jax.jvp(lambda d: final(eqx.combine(d, rest)), (diff,),
                                     (eqx.filter(dsystems, live),))
    return (z_base, traj, Z, res, k), (None, dtraj, dZ, None, None)


def _stage_parallel_newton(systems, z_start, *, steps, tableau, max_newton, rtol, final):
    """The Newton loop of `_stage_parallel_orbit` (`_newton_update`, stopped parameters).

    The pass at an iterate is the final pass where its own Newton correction is accepted, at
    most `RESIDUAL_FACTOR` rtol + `RESIDUAL_FLOOR` (the bound that `_finish` checks), and the
    correction after it, estimated as in `_newton_update`, is below rtol: `_finish` then makes
    that correction along the pass's tangent maps, which leaves an error of second order in it
    (of order 1e-20 relative). That saves the pass from the corrected state, whose correction
    is at round-off (before: 6 passes on `resonant_wing_model2`, now 5; the orbits agree to
    1e-15). With `final`, the final pass keeps its trajectory and running tangent maps (a
    `lax.cond`): (z_base, traj, Z, res, k); without, (z_base, res, k). A start `z_start` other
    than zero whose defect is no smaller than rest's (the relative defect at z = 0 is 1) is
    dropped after its first pass, and Newton starts again from rest."""
    frozen = jax.lax.stop_gradient(systems)
    n2 = 2 * systems.natural_frequency.shape[-1]
    z0 = jnp.zeros(n2)
    z_start = jax.lax.stop_gradient(z_start)
    bound = RESIDUAL_FACTOR * rtol + RESIDUAL_FLOOR

    def body(c):
        z, res, z_prev, zT_prev, d_prev, picked, k, _, *kept = c
        zT, Y, ys = _stage_pass(frozen, z, steps=steps, tableau=tableau, batched=False)
        S = _stage_step_maps(frozen, Y, steps=steps, tableau=tableau)
        MT = _product(S)
        out = _newton_update(z, zT, MT, z_prev, zT_prev, d_prev, picked)
        accepted = ~out[5]
        corr = jnp.linalg.norm(out[0] - z) / (jnp.linalg.norm(out[0]) + 1e-300)
        # (`~(res > rtol)`: a NaN correction ends the iteration, as in `_steady_body`)
        done = ((accepted & (corr <= bound) & ~(out[1] > rtol)) | ~jnp.isfinite(out[1])
                | (k + 1 > max_newton))
        # a start no better than rest: Newton again from rest (after the first pass only)
        restart = (k == 0) & jnp.any(z != 0) & ~(out[4] < 1.0) & ~done
        fresh = (z0, jnp.asarray(jnp.inf), z0, z0, jnp.asarray(jnp.inf), jnp.asarray(False))
        nxt = jax.tree.map(lambda a, b: jnp.where(restart, a, b), fresh, out)
        # the final pass updates nothing: z is where it started
        inner = jax.tree.map(lambda a, b: jnp.where(done, a, b),
                             (z, out[1], z_prev, zT_prev, d_prev, picked), nxt)
        if final:  # the running maps of the final pass only
            Zs = jax.lax.cond(done, _running_maps, lambda S: jnp.zeros_like(kept[1]), S)
            kept = [jnp.concatenate([z[None], ys]), Zs]
        return (*inner, jnp.where(done, k, k + 1), done, *kept)

    inf = jnp.asarray(jnp.inf)
    no = jnp.asarray(False)
    init = (z_start, inf, z0, z0, inf, no, jnp.asarray(0), no)
    if final:
        init += (jnp.zeros((steps + 1, n2)), jnp.zeros((steps + 1, n2, n2)))
    out = jax.lax.while_loop(lambda c: ~c[7], body, init)
    z, res, k = out[0], out[1], out[6]
    return (z, out[8], out[9], res, k) if final else (z, res, k)


def _batched(field):
    """Lift a one-lane vector field to a batch of lanes sharing the phase grid.

    A batch of models is integrated as *one* ODE rather than by vmapping `diffeqsolve`: all
    lanes share the step grid, so the solver's control flow stays scalar and only the vector
    field is vectorised (several times faster on CPU than a vmapped while loop, which carries
    per-lane selects at every step). The batch is the *last* axis of the state, so that every
    elementwise operation runs over contiguous lanes (about 2x faster than batch-first, where
    the minor axis is the tiny state dimension).
    """

    def f(tau, y, systems):
        return jax.vmap(lambda s, yy: field(tau, yy, s), in_axes=(0, -1), out_axes=-1)(
            systems, y
        )

    return f


def _augmented_period(systems, z_base, *, steps, solver, adjoint, save_steps, batched,
                      columns=None, field=_augmented_field):
    """One period of (z, Z) from (z_base, `columns`) (default I: Z is then the monodromy).
    Returns arrays with time first; for a batch the batch axis is second: z (T, B, s),
    Z (T, B, s, c)."""
    n2 = z_base.shape[-1]
    cols = jnp.eye(n2) if columns is None else columns
    if batched:
        y0 = (z_base.T, jnp.broadcast_to(cols[:, :, None], cols.shape + (z_base.shape[0],)))
        field = _batched(field)
    else:
        y0 = (z_base, cols)
    ys = _integrate(
        field, y0, systems, steps=steps, periods=1, solver=solver, adjoint=adjoint,
        save_steps=save_steps,
    )
    if batched:
        ys = jax.tree.map(lambda a: jnp.moveaxis(a, -1, 1), ys)
    return ys


class SteadyState(eqx.Module):
    """One period of the periodic response.

    **Attributes:**

    - `model`: the `FlappingWing` that was solved.
    - `t`: sample times $t_j = jT/N$, j = 0..N-1 [s].
    - `z`: states $(q, \\dot q)$ at `t`, shape (N, 2n).
    - `multipliers`: Floquet multipliers (eigenvalues of the monodromy matrix), shape (2n,).
      Their derivative is taken at the fixed orbit (after Newton, the orbit's own dependence on
      the parameters is left out); `orbit_multipliers()`, `floquet_max_abs` and `floquet`
      carry the whole derivative.
    - `monodromy`: the monodromy matrix M of the final pass, shape (2n, 2n).
    - `stable`: every multiplier has modulus below 1 + `STABILITY_TOL` (1e-6).
    - `newton_steps`, `residual`: Newton iterations used and the last relative correction.
    - `status`: a `RESULTS` value (0 ok, 1 unstable, 2 failed; `RESULTS(int(status)).message`).

    From `steady_state_batch` every attribute carries a leading batch axis.
    """

    model: FlappingWing
    t: Float[Array, " N"]
    z: Float[Array, "N s"]
    multipliers: Complex[Array, " s"]
    stable: Bool[Array, ""]
    newton_steps: Int[Array, ""]
    residual: Float[Array, ""]
    status: Int[Array, ""]
    monodromy: Float[Array, "s s"] | None = None
    # static: (steps, solver, adjoint) of the final pass after Newton (None: affine models,
    # whose monodromy does not depend on the orbit)
    shift: tuple | None = eqx.field(static=True, default=None)
    # static: whether every leaf carries a leading batch axis (from steady_state_batch); it
    # selects how outputs are evaluated.
    batched: bool = eqx.field(static=True, default=False)

    @property
    def floquet_max_abs(self) -> Array:
        """Largest multiplier modulus, with the whole derivative (`orbit_multipliers`)."""
        return jnp.max(jnp.abs(self.orbit_multipliers()), axis=-1)

    def orbit_multipliers(self) -> Array:
        """`multipliers`, with the whole derivative: after Newton the monodromy depends on the
        orbit, which depends on the parameters, dM = dM/dtheta + dM/dz dz*/dtheta (without the
        second term: 1.6e-3 off on the exact drag, 149 % with circulation lag). Costs nothing
        undifferentiated; differentiated, the derivative of one variational pass."""
        if self.shift is None or self.monodromy is None:
            return self.multipliers
        steps, solver, adjoint = self.shift

        def lane(model, M, z0):
            return _eigvals(_shifted_monodromy(steps, solver, adjoint, M, z0, model.reduced()))

        if self.batched:
            return eqx.filter_vmap(lane)(self.model, self.monodromy, self.z[:, 0])
        return lane(self.model, self.monodromy, self.z[0])

    def output(self, sensor: str) -> Array:
        """Time series of a sensor over one period: gauge strain [microstrain] or 'tip' [m]."""
        if self.batched:
            return eqx.filter_vmap(lambda m, z: m.output(sensor, z))(self.model, self.z)
        return self.model.output(sensor, self.z)

    def harmonics(self, sensor: str, orders=(1, 3)) -> Array:
        """Peak-to-peak amplitude $2|c_n|$ of harmonics `orders` of a sensor.

        Gauge strain in microstrain (as Table 3 of `000_...txt`), tip deflection in m.
        """
        return peak_to_peak(self.output(sensor), orders)


def _solve(A, b):
    """A x = b; closed form (Cramer) for the 2x2 systems of a single mode, LAPACK otherwise.

    Batched LAPACK calls on tiny matrices cost more than the whole periodic solve of a lane.
    """
    if A.shape == (2, 2):
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        return jnp.stack([A[1, 1] * b[0] - A[0, 1] * b[1], A[0, 0] * b[1] - A[1, 0] * b[0]]) / det
    return jnp.linalg.solve(A, b)


def _broyden(M, z, zT, z_prev, zT_prev):
    """Broyden's (good) rank-one update of the monodromy estimate M from the step
    z_prev -> z of the period map (zT = Phi(z)): M + (dPhi - M dz) dz^T / |dz|^2."""
    dz, dF = z - z_prev, zT - zT_prev
    nn = dz @ dz
    return jnp.where(nn > 0, M + jnp.outer(dF - M @ dz, dz) / jnp.where(nn > 0, nn, 1.0), M)


def _newton_update(z, zT, MT, z_prev, zT_prev, d_prev, picked):
    """One safeguarded Newton update of the periodic solve (one lane) from the pass at `z`
    (zT = Phi(z), MT its monodromy): (z_next, res, z_prev, zT_prev, d_prev, picked)."""
    # Safeguarded Newton. The defect |Phi(z) - z| of a Newton iterate must be below
    # that of the last accepted iterate; where it is not (a nonsmooth vector field can
    # make Newton cycle) the iterate is rejected and the fixed-point step
    # z <- Phi(z_prev) is taken from the last accepted one instead. That step is
    # accepted unconditionally (`picked`), so the iteration cannot stall; it contracts
    # by the largest Floquet multiplier near a stable orbit.
    d = jnp.linalg.norm(zT - z) / (jnp.linalg.norm(zT) + 1e-300)
    accept = (d < d_prev) | picked
    z_newton = z + _solve(jnp.eye(z.shape[-1]) - MT, zT - z)
    z_next = jnp.where(accept, z_newton, zT_prev)
    # converged: the relative Newton correction that the *next* pass would make is
    # below rtol, or, for a rejected iterate at round-off level, its defect is. The next
    # correction is estimated as this one times the defect's last contraction rate
    # d / d_prev (Newton's rate falls as it converges); the final variational pass
    # (`_finish`) makes that correction, exactly, and reports it as `residual`, which
    # must then be below `RESIDUAL_FACTOR` rtol (the estimate is not a bound). This
    # saves the last Newton pass, whose correction was at round-off (the answers agree
    # to 1e-15: tested).
    corr = jnp.linalg.norm(z_newton - z) / (jnp.linalg.norm(z_newton) + 1e-300)
    # (no estimate after the safeguard's fixed-point step: its contraction says
    # nothing of Newton's, which the safeguard just found unreliable there)
    known = jnp.isfinite(d_prev) & (d_prev > 0) & ~picked
    rate = jnp.where(known, jnp.minimum(1.0, d / jnp.where(known, d_prev, 1.0)), 1.0)
    res = jnp.where(accept, corr * rate, d)
    keep = lambda a, b: jnp.where(accept, a, b)  # noqa: E731
    return z_next, res, keep(z, z_prev), keep(zT, zT_prev), keep(d, d_prev), ~accept


def _eigvals(M):
    """Eigenvalues; closed form for 2x2 (roots of l^2 - tr l + det), LAPACK otherwise."""
    if M.shape == (2, 2):
        half_tr = 0.5 * (M[0, 0] + M[1, 1])
        det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
        root = jnp.sqrt((half_tr * half_tr - det).astype(jnp.complex128))
        half_tr = half_tr.astype(jnp.complex128)
        return jnp.stack([half_tr - root, half_tr + root])
    return jnp.linalg.eigvals(M)


def _finish(model, z_base, traj, Z, newton_steps, newton_ok, *, steps, rtol, throw,
            shift=None, orbit_pass=None, maps=None):
    """Orbit, multipliers and status of one lane from an augmented pass (see module doc).
    `maps`: the step maps of the parallel affine pass (`_affine_pass`), whose orbit is then
    differentiated by `_affine_orbit_parallel`."""
    eye = jnp.eye(z_base.shape[-1])
    Phi, M = traj[-1], Z[-1]
    affine = model.aero.linear_in_state or model.aero.states_decoupled
    Zs, Ms = Z, M
    if affine and maps is not None:
        z = traj[:-1] + Z[:-1] @ _solve(eye - M, traj[-1])
        z = _affine_orbit_parallel(*orbit_pass, z, Z[:-1], M, maps, model.reduced())
    elif affine and orbit_pass is not None:
        # Affine in the state, from z_base = 0: the orbit's value is the exact step, and its
        # derivative is the implicit function theorem's along a plain pass from the orbit's
        # start (`_affine_orbit`), so that a gradient runs back through one state column,
        # not through the variational equation's 2n more.
        traj_s, Zs, Ms = jax.lax.stop_gradient((traj, Z, M))
        z = traj_s[:-1] + Zs[:-1] @ _solve(eye - Ms, traj_s[-1])
        z = _affine_orbit(*orbit_pass, z, Zs, Ms, model.reduced())
    elif not affine:
        # After Newton, z_base is the fixed point (to its tolerance), and the orbit's derivative
        # is the implicit function theorem's: dz_0 = (I - M)^-1 dPhi, dz_k = dtraj_k + Z_k dz_0.
        # The tangents of Z and M multiply the residual Phi - z_base, so they are dropped: the
        # orbit's gradient then runs back through the trajectory alone, not through the
        # variational equation (whose reverse pass needs the field's second derivatives). The
        # multipliers' whole derivative: `SteadyState.orbit_multipliers`. An affine model
        # starts at z_base = 0, far from the orbit: there the whole correction is kept.
        Zs, Ms = jax.lax.stop_gradient((Z, M))
    if not (affine and (orbit_pass is not None or maps is not None)):
        delta = _solve(eye - Ms, Phi - z_base)
        z = traj[:-1] + Zs[:-1] @ delta
    if affine:
        residual = jnp.zeros(())  # the affine step is exact; delta is the whole answer
    else:
        residual = jnp.linalg.norm(delta) / (jnp.linalg.norm(z[0]) + 1e-300)
    mult = _eigvals(M)  # derivative at the fixed orbit; `orbit_multipliers`: the whole one
    # A conservative (undamped) orbit has |mu| = 1 exactly; the integration error of |mu| is
    # 1e-10..1e-8 at the default steps, so growth below STABILITY_TOL per period counts as
    # neutral, not unstable.
    stable = jnp.max(jnp.abs(mult)) < 1.0 + STABILITY_TOL
    finite = jnp.all(jnp.isfinite(z)) & jnp.all(jnp.isfinite(mult))
    # the final pass's Newton correction (applied above) must be near the tolerance: the loop
    # stopped on an estimate of it (`newton_update`)
    ok = finite & newton_ok & (residual <= RESIDUAL_FACTOR * rtol + RESIDUAL_FLOOR)
    status = jnp.where(ok, jnp.where(stable, RESULTS.ok, RESULTS.unstable), RESULTS.failed)
    if throw:
        z = eqx.error_if(z, ~ok, "flapjax.steady_state: " + RESULTS.failed.message)
        z = eqx.error_if(z, ~stable, "flapjax.steady_state: " + RESULTS.unstable.message)
    t = model.period * jnp.arange(steps, dtype=jnp.float64) / steps
    return SteadyState(
        model=model, t=t, z=z, multipliers=mult, stable=stable, monodromy=M,
        shift=None if shift is None else (steps, shift["solver"], shift["adjoint"]),
        newton_steps=jnp.asarray(newton_steps), residual=residual, status=status,
    )


def _plain_period(systems, z, *, steps, solver, adjoint, batched):
    """Phi(z): one period of the state alone (lanes along the first axis when batched)."""
    y0 = z.T if batched else z
    field = _batched(_phase_field) if batched else _phase_field
    (zT,) = _integrate(field, y0, systems, steps=steps, periods=1, solver=solver,
                       adjoint=adjoint, save_steps=False)
    return zT.T if batched else zT


@functools.partial(jax.custom_jvp, nondiff_argnums=(0, 1, 2))
def _affine_orbit(steps, solver, adjoint, z, Z, M, system):
    r"""`z`, the periodic orbit (N, s) of a model affine in the state (one lane), with the
    implicit function theorem's derivative along a plain pass from its start $z_0$:
    $dz_k = \partial_\theta \varphi_k(z_0) + Z_k\,dz_0$, $dz_0 = (I - M)^{-1}
    \partial_\theta\Phi(z_0)$, with $\varphi_k$ the flow to step k ($\Phi = \varphi_N$) and
    `Z`, `M` the variational pass's tangent maps. Exact for an affine model (its $Z$ and $M$ do
    not depend on the state). The value is `z` itself; the tangents of `z`, `Z`, `M` are
    ignored (the caller stops them). Reverse mode then differentiates one column of state
    through the period instead of the variational pass's 1 + 2n."""
    return z


@_affine_orbit.defjvp
def _affine_orbit_jvp(steps, solver, adjoint, primals, tangents):
    z, Z, M, system = primals
    dsystem = tangents[3]
    z0 = jax.lax.stop_gradient(z[0])

    def trajectory(s):
        return _integrate(_phase_field, z0, s, steps=steps, periods=1, solver=solver,
                          adjoint=adjoint, save_steps=True)

    _, dtraj = jax.jvp(trajectory, (system,), (dsystem,))
    dz0 = _solve(jnp.eye(z.shape[-1]) - M, dtraj[-1])
    return z, dtraj[:-1] + Z[:-1] @ dz0


@functools.partial(jax.custom_jvp, nondiff_argnums=(0, 1, 2))
def _affine_orbit_parallel(steps, solver, adjoint, z, Z, M, S, system):
    r"""`z`, the periodic orbit (N, s) of a model affine in the state (one lane), as
    `_affine_orbit`, for the parallel pass (`_affine_pass`): the tangent of the plain pass from
    the orbit's start is the recurrence $e_{k+1} = S_k e_k + g_k$ from $e_0 = 0$, with
    $g_k = \partial_\theta \varphi(\tau_k, z_k)$ the parameter tangent of step k taken from
    the orbit's own state $z_k$ (all N steps at once, one state column, not the variational
    pass's 1 + s) and $S_k$ the steps' maps; then $dz_k = e_k + Z_k\,dz_0$,
    $dz_0 = (I - M)^{-1} e_N$. Reverse mode transposes that into one backward loop of vector
    products and the pull-back of the N steps. The first-order tangents of `z`, `Z` (here
    Z_0..Z_{N-1}), `M`, `S` are ignored, but the caller does not stop them: a second
    derivative differentiates this rule along their true tangents, so it is exact too (a
    Hessian against central differences of the gradient, tested; with them stopped it was
    wrong by a factor of 18). Measured, the unstopped inputs cost nothing at first order
    (`jax.grad` 2.4x and `jax.jacfwd` 2.0x the forward solve either way).
    (`_affine_orbit`, for batches, stops them: its second derivatives are not exact.)"""
    return z


@_affine_orbit_parallel.defjvp
def _affine_orbit_parallel_jvp(steps, solver, adjoint, primals, tangents):
    z, Z, M, S, system = primals
    dsystem = tangents[4]
    taus = jnp.arange(steps, dtype=jnp.float64) * (1.0 / steps)

    def steps_from_orbit(s):
        step = _rk_step(_phase_field, s, tableau=_explicit_tableau(solver, adjoint),
                        steps=steps)
        return jax.vmap(step)(taus, z)

    _, g = jax.jvp(steps_from_orbit, (system,), (dsystem,))
    e = _recurrence(S, g[..., None])[..., 0]  # e_1 .. e_N
    dz0 = _solve(jnp.eye(z.shape[-1]) - M, e[-1])
    return z, jnp.concatenate([jnp.zeros_like(e[:1]), e[:-1]]) + Z @ dz0


@functools.partial(jax.custom_jvp, nondiff_argnums=(0, 1, 2))
def _shifted_monodromy(steps, solver, adjoint, M, z0, system):
    """`M`, the monodromy of the final pass from the Newton root (one lane), with the whole
    derivative dM = dM/dtheta + dM/dz dz0: the root comes from stopped parameters, so the final
    pass gives the first term only. `z0` is the orbit's start, whose tangent is the fixed
    point's (implicit function theorem); the rule adds the derivative of a variational pass
    along it. `SteadyState.orbit_multipliers` calls it, so the cost (tracing and compiling that
    derivative) is paid only where the multipliers' derivative is wanted."""
    return M


@_shifted_monodromy.defjvp
def _shifted_monodromy_jvp(steps, solver, adjoint, primals, tangents):
    M, z0, system = primals
    dM, dz0, _ = tangents
    frozen = jax.lax.stop_gradient(system)
    _, dM_shift = jax.jvp(
        lambda z: _augmented_period(frozen, z, steps=steps, solver=solver, adjoint=adjoint,
                                    save_steps=False, batched=False)[1][0],
        (jax.lax.stop_gradient(z0),), (dz0,))
    return M, dM + dM_shift


def _strong(x):
    """`x` without JAX's weak type (an array made from a Python float, e.g. `jnp.deg2rad(12.0)`
    put in with `eqx.tree_at`): the compiled solve is keyed on it, so a weak leaf would
    compile the same model structure again."""
    if isinstance(x, jax.Array) and getattr(x, "weak_type", False):
        return jax.lax.convert_element_type(x, x.dtype)
    return x


def _steady(model, *, steps_per_period, solver, adjoint, max_newton, rtol, throw, batched):
    model = jax.tree.map(_strong, model)
    probe = _unbatch_probe(model) if batched else model
    if steps_per_period is None:
        steps_per_period = auto_steps(model)
    steps = _check_steps(probe, steps_per_period)
    solver = default_solver() if solver is None else solver
    kwargs = dict(steps=steps, solver=solver, adjoint=adjoint, max_newton=max_newton,
                  rtol=rtol, throw=throw)
    # (quasi-steady first: the shapes of `reduced()` cost a trace, 7 ms, which a normal-drag
    # batch of a few ms should not pay)
    if batched and isinstance(probe.aero, QuasiSteady) and top_level():
        threads = _lane_threads(_batch_size(model))
        if threads > 1 and _stage_parallel(jax.eval_shape(lambda m: m.reduced(), probe),
                                           solver, adjoint, steps):
            return _threaded_lanes(model, threads, **kwargs)
    return _steady_core(model, batched=batched, **kwargs)


#: a quasi-steady batch at the top level is shared among threads with at least this many lanes
#: each (`_threaded_lanes`)
MIN_LANES_PER_THREAD = 2


#: the group shapes and settings `_threaded_lanes` has compiled in this process
_COMPILED_GROUPS: set = set()


def _lane_threads(batch: int) -> int:
    """Threads for a batch of `batch` quasi-steady lanes: the cores this process may use, at
    most one per `MIN_LANES_PER_THREAD` lanes."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(cores, batch // MIN_LANES_PER_THREAD))


def _threaded_lanes(model, threads, **kwargs):
    """`_steady_core` of a batch of quasi-steady lanes (`_mapped_lanes`, a loop over single
    solves) in `threads` contiguous groups, one compiled call per group in its own thread:
    XLA releases the GIL and each call's loop runs on one core, so on `threads` cores the
    batch takes about 1/`threads` of the time. Each group continues along its own lanes (its
    first lane starts from rest); the groups have one shape (the last padded by repeating its
    last lane), so one compile serves them, and the result is the batch in its order. The
    first call of a shape runs its first group alone, then the others: calls that miss JAX's
    cache together compile together (measured: 1.5 s more than one compile, 2 cores)."""
    size = _batch_size(model)
    per = -(-size // threads)
    # the groups and the result are cut and joined in numpy: as eager JAX operations each leaf
    # shape would compile its own gather and concatenation (1-2 s on a first call)
    host = jax.tree.map(lambda x: np.asarray(x) if eqx.is_array(x) else x, model)
    parts = [jax.tree.map(lambda x, i=i: jnp.asarray(x[np.minimum(
        np.arange(i * per, (i + 1) * per), size - 1)]) if isinstance(x, np.ndarray) else x,
        host) for i in range(threads)]

    def group(part):
        return _steady_core(part, batched=True, **kwargs)

    try:
        key = (jax.tree.structure(parts[0]), tuple(
            (x.shape, x.dtype) for x in jax.tree.leaves(parts[0]) if eqx.is_array(x)),
            tuple(sorted(kwargs.items())))
        compiled = key in _COMPILED_GROUPS
    except TypeError:  # a setting without a hash: as a first call
        key, compiled = None, False
    first = [] if compiled else [group(parts[0])]
    if key is not None:
        _COMPILED_GROUPS.add(key)
    with ThreadPoolExecutor(threads, thread_name_prefix="flapjax-lanes") as pool:
        parts = first + list(pool.map(group, parts[len(first):]))
    return jax.tree.map(lambda *xs: jnp.asarray(np.concatenate([np.asarray(x) for x in xs])
                                                [:size]) if eqx.is_array(xs[0]) else xs[0],
                        *parts)


def _stage_parallel(system, solver, adjoint, steps) -> bool:
    """A single lane of `system` (a `ReducedSystem`) takes its variational passes by
    `_parallel_variational`: quasi-steady strips (`has_jacobian`), an explicit tableau on the
    default path, and the stage Jacobians (N stages s^2 numbers) within
    `PARALLEL_MAX_ELEMENTS`."""
    tableau = _explicit_tableau(solver, adjoint)
    if tableau is None or not system.has_jacobian:
        return False
    n2 = system.natural_frequency.shape[-1] * 2
    return steps * len(_stage_nodes(tableau, 1)[0]) * n2 * n2 <= PARALLEL_MAX_ELEMENTS


def _mapped_lanes(model, **kwargs):
    """`_steady_core` of a batch as a loop over its lanes (`jax.lax.scan`), each solved as a
    single model whose Newton iteration starts from a prediction by the lanes before it (a
    continuation along the batch): the last converged orbit's start, or its linear
    extrapolation from the one before where that predicted the last lane better (on a line
    through the parameters it does; on a grid whose fastest axis is short, at every turn of
    the path, it does not); rest for the first lane and after a failed one.
    `_stage_parallel_newton` drops a prediction no better than rest. The result carries the
    batch axis first, as the batched solve's."""
    dynamic, static = eqx.partition(model, eqx.is_array)
    out_static = []
    zero = jnp.zeros(_unbatch_probe(model).state_size)

    def lane(carry, d):
        last, before, known, linear = carry
        extrapolated = 2.0 * last - before
        start = jnp.where(linear, extrapolated, jnp.where(known >= 1, last, zero))
        sol = _steady_body(eqx.combine(d, static), batched=False, z_start=start, **kwargs)
        out, st = eqx.partition(sol, eqx.is_array)
        out_static.append(st)
        z = jax.lax.stop_gradient(sol.z[0])
        converged = sol.status != RESULTS.failed
        # for the next lane: the prediction that would have been closer for this one
        closer = jnp.linalg.norm(z - extrapolated) < jnp.linalg.norm(z - last)
        carry = (jnp.where(converged, z, zero), jnp.where(converged, last, zero),
                 jnp.where(converged, known + 1, 0), converged & (known >= 2) & closer)
        return carry, out

    init = (zero, zero, jnp.asarray(0), jnp.asarray(False))
    _, out = jax.lax.scan(lane, init, dynamic)
    return dataclasses.replace(eqx.combine(out, out_static[0]), batched=True)


@top_level_jit
def _steady_core(model, *, steps, solver, adjoint, max_newton, rtol, throw, batched):
    # One compiled function per model structure and settings: without the jit the Newton
    # `while_loop` closes over new Python functions on every call and recompiles each time.
    kwargs = dict(steps=steps, solver=solver, adjoint=adjoint, max_newton=max_newton,
                  rtol=rtol, throw=throw)
    if batched and _stage_parallel(_unbatch_probe(model).reduced(), solver, adjoint, steps):
        # Quasi-steady strips: a batch is a loop over single solves, each with the parallel
        # variational pass. Measured over 64 frequencies (50-70 Hz), per point, same process:
        # 4 plate modes 64 -> 30 ms, 2 beam modes 129 -> 95 ms against the batched sequential
        # pass (its lanes' Newton loop runs until the slowest lane converges, and every pass is
        # variational with the tangent in the loop); compile 10.5 -> 7.7 s, 7.4 -> 4.5 s.
        return _mapped_lanes(model, **kwargs)
    return _steady_body(model, batched=batched, **kwargs)


def _steady_body(model, *, steps, solver, adjoint, max_newton, rtol, throw, batched,
                 z_start=None):
    probe = _unbatch_probe(model) if batched else model
    lift = eqx.filter_vmap if batched else (lambda f: f)
    systems = lift(lambda m: m.reduced())(model)
    n2 = probe.state_size
    shape = (_batch_size(model),) if batched else ()
    z0 = jnp.zeros(shape + (n2,))
    aug = dict(steps=steps, solver=solver, batched=batched)

    triangular = probe.aero.states_decoupled
    tableau = _explicit_tableau(solver, adjoint)
    # quasi-steady strips, one lane: the variational passes' tangent off the sequential loop
    # (`_parallel_variational`). (Its batched form, lanes last with the stage Jacobians
    # vectorised over lanes too, measured slower than mapping single lanes, `_mapped_lanes`:
    # over 64 frequencies per point, 2 beam modes 168 ms against the sequential pass's 132
    # (160 strips: the stage Jacobians' arithmetic dominates), 4 beam modes compiled in 16 s.)
    stage_parallel = (not (batched or probe.aero.linear_in_state or triangular)
                      and _stage_parallel(systems, solver, adjoint, steps))
    if probe.aero.linear_in_state or triangular:
        z_base = z0
        newton_steps = jnp.ones(shape, dtype=int)
        newton_ok = jnp.ones(shape, dtype=bool)
    else:
        frozen = jax.tree.map(jax.lax.stop_gradient, systems)

        newton_update = _newton_update

        def cond(c):
            res, k = c[1], c[-1]
            return (k < max_newton) & jnp.any(res > rtol)

        def period(z):
            (zT,), (MT,) = _augmented_period(
                frozen, z, adjoint=adjoint, save_steps=False, **aug
            )
            return zT, MT

        def body(c):
            z, _, z_prev, zT_prev, d_prev, picked, k = c
            zT, MT = period(z)
            out = lift(newton_update)(z, zT, MT, z_prev, zT_prev, d_prev, picked)
            return (*out, k + 1)

        inf = jnp.full(shape, jnp.inf)
        picked0 = jnp.zeros(shape, dtype=bool)
        if stage_parallel:  # the Newton loop and the final pass in one
            z_base, traj, Z, res, k = _stage_parallel_orbit(
                systems, z0 if z_start is None else z_start, steps=steps, solver=solver,
                max_newton=max_newton, rtol=rtol)
        elif probe.aero.state_count(probe.modes) == 0:
            z_base, res, *_, k = jax.lax.while_loop(
                cond, body, (z0, inf, z0, z0, inf, picked0, jnp.array(0)))
        else:
            # Aerodynamic states (circulation lag, two-way): the variational pass costs several
            # times a plain one (its tangent runs through the nonlinear force over every
            # column), so the iteration is quasi-Newton: the monodromy of the last variational
            # pass, updated by Broyden's rank-one formula after each plain pass, while the
            # defect falls at least by `CHORD_CONTRACTION` per step; otherwise (and after a
            # rejected step) the next pass is variational again (a Newton step). (Quasi-steady
            # strips without states keep plain Newton: quasi-Newton halved their single solves
            # but led the free rotor of `passive_rotation_rate` to an unstable orbit.) Same
            # safeguard, same tolerance; the final variational pass below is exact (the orbit's
            # Newton correction, Floquet multipliers and implicit-function gradient).
            def plain(z):
                return _plain_period(frozen, z, steps=steps, solver=solver, adjoint=adjoint,
                                     batched=batched)

            # `max_newton` bounds the variational passes, and all passes together at 4x it.
            def chord_body(c):
                inner, MT, refresh, kv = c
                z, _, z_prev, zT_prev, d_prev, picked, k = inner
                variational = jnp.any(refresh)
                zT, MT = jax.lax.cond(variational, period, lambda zz: (plain(zz), MT), z)
                MT = jnp.where(variational, MT, lift(_broyden)(MT, z, zT, z_prev, zT_prev))
                out = lift(newton_update)(z, zT, MT, z_prev, zT_prev, d_prev, picked)
                d_new, rejected = out[4], out[5]
                slow = (d_new > CHORD_CONTRACTION * d_prev) & jnp.isfinite(d_prev)
                return (*out, k + 1), MT, rejected | slow, kv + variational.astype(kv.dtype)

            def chord_cond(c):
                inner, kv = c[0], c[-1]
                return ((kv < max_newton) & (inner[-1] < 4 * max_newton)
                        & jnp.any(inner[1] > rtol))

            M0 = jnp.broadcast_to(jnp.eye(n2), shape + (n2, n2))
            (z_base, res, *_, k), *_ = jax.lax.while_loop(
                chord_cond, chord_body,
                ((z0, inf, z0, z0, inf, picked0, jnp.array(0)), M0,
                 jnp.ones(shape, dtype=bool), jnp.array(0)))
        newton_steps = jnp.broadcast_to(k + 1, shape)
        newton_ok = res <= rtol

    parallel = (probe.aero.linear_in_state and not triangular and tableau is not None
                and not batched and steps * n2 * (n2 + 1) <= PARALLEL_MAX_ELEMENTS)
    if triangular:
        z_base, traj, Z = _triangular_period(systems, n2, shape, adjoint=adjoint, **aug)
    elif parallel:
        traj, Z, maps = _affine_pass(systems, n2, steps=steps, tableau=tableau)
    elif not stage_parallel:  # (otherwise traj, Z came with the root)
        traj, Z = _batch_first(batched, *_augmented_period(
            systems, z_base, adjoint=adjoint, save_steps=True, **aug))
    # after Newton the multipliers' whole derivative needs the orbit's shift
    # (`SteadyState.orbit_multipliers`)
    shift = (None if probe.aero.linear_in_state or triangular
             else dict(solver=solver, adjoint=adjoint))
    # an affine model's orbit is differentiated along one plain pass from its start
    # (`_affine_orbit`; after the parallel pass `_affine_orbit_parallel`, with its step maps)
    orbit_pass = ((steps, solver, adjoint) if probe.aero.linear_in_state and not triangular
                  else None)
    finish = lambda m, zb, tr, ZZ, ns, ok: _finish(  # noqa: E731
        m, zb, tr, ZZ, ns, ok, steps=steps, rtol=rtol, throw=throw, shift=shift,
        orbit_pass=orbit_pass, maps=maps if parallel else None)
    sol = lift(finish)(model, z_base, traj, Z, newton_steps, newton_ok)
    return dataclasses.replace(sol, batched=True) if batched else sol


def _batch_size(model) -> int:
    leaves = [x for x in jax.tree.leaves(model) if eqx.is_array(x)]
    sizes = {x.shape[0] if x.ndim else None for x in leaves}
    if len(sizes) != 1 or None in sizes:
        raise InputError(
            "steady_state_batch needs a model whose every array leaf has the same leading batch "
            "axis (build it with eqx.filter_vmap or flapjax.solve.stack_models)"
        )
    return sizes.pop()


def _unbatch_probe(model):
    """Lane 0 of a batched model (for static checks: shapes, reversal phases)."""
    return jax.tree.map(lambda x: x[0] if eqx.is_array(x) else x, model)


def stack_models(models) -> FlappingWing:
    """Stack a sequence of models with the same structure into one batched model."""
    return jax.tree.map(lambda *xs: jnp.stack(xs) if eqx.is_array(xs[0]) else xs[0], *models)


def steady_state(
    model: FlappingWing,
    *,
    steps_per_period: int | None = None,
    solver=None,
    adjoint=None,
    max_newton: int = 40,
    rtol: float = 1e-12,
    throw: bool = True,
) -> SteadyState:
    """Periodic steady-state response by shooting on one period (see module docstring).

    **Arguments:**

    - `model`: the `FlappingWing`.
    - `steps_per_period`: fixed steps per period N (static); must put a step boundary on every
      stroke reversal (a multiple of 4 for `Sinusoidal`). Default (None): 128, raised for
      concrete models so that w_max T / N <= 0.3 (`auto_steps`; 128 under tracing).
    - `solver`: a diffrax Runge-Kutta solver (default `Tsit5`).
    - `adjoint`: None (default): the tableau of `solver` unrolled in `lax.scan`, differentiable
      in both modes. A diffrax adjoint: `diffrax.diffeqsolve` with that adjoint
      (`RecursiveCheckpointAdjoint()` for `jax.grad`, `ForwardMode()` for `jax.jacfwd`).
    - `max_newton`, `rtol`: Newton iteration limit and tolerance (nonlinear models only;
      affine models need one exact step): Newton stops when the relative correction of the
      next pass, estimated from the last correction and the defect's contraction, is below
      `rtol`; the final pass makes that correction (`residual`), which must be below
      100 rtol + 1e-14 for `status` ok. (Quasi-steady strips: the last Newton pass is the
      final pass where its own correction is already below that bound and the estimate
      after it below `rtol`; the correction then leaves an error of second order in it.)
    - `throw`: raise (via `eqx.error_if`) if the solve failed or the orbit is unstable. With
      `throw=False` read `status` instead (what sweeps do).

    **Returns:** `SteadyState`.
    """
    return _steady(
        model, steps_per_period=steps_per_period, solver=solver, adjoint=adjoint,
        max_newton=max_newton, rtol=rtol, throw=throw, batched=False,
    )


def steady_state_batch(
    models: FlappingWing,
    *,
    steps_per_period: int | None = None,
    solver=None,
    adjoint=None,
    max_newton: int = 40,
    rtol: float = 1e-12,
    throw: bool = False,
) -> SteadyState:
    """`steady_state` of a batch of models in one integration (same results as a vmap).

    `models` is a `FlappingWing` whose array leaves all carry a leading batch axis of the same
    size (e.g. from `eqx.filter_vmap(build)(frequencies)` or `stack_models`). The batch is
    integrated as a single ODE on the shared phase grid. Returns a `SteadyState` whose
    attributes have the batch axis first. `throw` defaults to False: read `status`.

    Quasi-steady strips: the lanes are solved one after the other, each Newton iteration
    starting from a prediction by the lanes before it (the last orbit, or its linear
    extrapolation from the one before): order the lanes along a path through the parameters
    (a sweep's grid in its order is one) to save Newton passes. The orbits are those of
    single solves to the Newton tolerance; a prediction worse than rest is dropped after one
    pass. Called at the top level (not inside a `jit`, `vmap` or `grad`), such a batch is
    shared among the process's cores in contiguous groups of at least two lanes, one thread
    each (`MIN_LANES_PER_THREAD`; each group continues along its own lanes): 64 frequencies
    of `resonant_wing_model2` on 2 cores take 12 ms per point against 21 ms in one thread.
    """
    return _steady(
        models, steps_per_period=steps_per_period, solver=solver, adjoint=adjoint,
        max_newton=max_newton, rtol=rtol, throw=throw, batched=True,
    )


def floquet(model: FlappingWing, **kwargs) -> Complex[Array, " s"]:
    """Floquet multipliers of the periodic orbit (eigenvalues of the monodromy matrix)."""
    kwargs.setdefault("throw", False)
    return steady_state(model, **kwargs).orbit_multipliers()


class Transient(eqx.Module):
    """A transient response sampled at every step.

    **Attributes:** `model`, `t` [s] shape (K,), `z` states shape (K, 2n),
    `steps_per_period`.
    """

    model: FlappingWing
    t: Float[Array, " K"]
    z: Float[Array, "K s"]
    # static: fixes the slicing of the last period.
    steps_per_period: int = eqx.field(static=True)

    def output(self, sensor: str) -> Array:
        """Time series of a sensor: gauge strain [microstrain] or 'tip' [m]."""
        return self.model.output(sensor, self.z)

    def harmonics(self, sensor: str, orders=(1, 3)) -> Array:
        """Peak-to-peak harmonics of the last period (a transient is periodic only at the end)."""
        n = self.steps_per_period
        return peak_to_peak(self.model.output(sensor, self.z[-n - 1 : -1]), orders)


def simulate(
    model: FlappingWing,
    periods: int = 50,
    *,
    steps_per_period: int | None = None,
    z0=None,
    solver=None,
    adjoint=None,
) -> Transient:
    """Transient response from rest (or from `z0`) over a whole number of periods.

    **Arguments:**

    - `model`: the `FlappingWing`.
    - `periods`: number of flapping periods to integrate (static).
    - `steps_per_period`, `solver`, `adjoint`: as for `steady_state`.
    - `z0`: initial state (q, qdot), default rest.

    **Returns:** `Transient` with every step saved.
    """
    if steps_per_period is None:
        steps_per_period = auto_steps(model)
    steps = _check_steps(model, steps_per_period)
    if isinstance(periods, bool) or not isinstance(periods, (int, np.integer)) or periods < 1:
        raise InputError(f"periods must be a positive integer, got {periods!r}")
    solver = default_solver() if solver is None else solver
    y0 = jnp.zeros(model.state_size) if z0 is None else jnp.asarray(z0, dtype=jnp.float64)
    ys = _integrate(
        _phase_field, y0, model.reduced(), steps=steps, periods=periods, solver=solver,
        adjoint=adjoint,
        save_steps=True,
    )
    t = model.period * jnp.linspace(0.0, float(periods), periods * steps + 1)
    return Transient(model=model, t=t, z=ys, steps_per_period=steps)
