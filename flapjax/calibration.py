r"""Calibrating model parameters (C, zeta, ...) against measured harmonics or waveforms.

`calibrate(model, data, params=["aero.C", "modes.damping_ratio"])` minimises

$$L(\theta) = \tfrac12\sum_r \left(\frac{\hat p_r(\theta) - p_r}{\sigma_r}\right)^2$$

over the named leaves, where $p_r$ is a measured peak-to-peak harmonic (row r of a harmonic
table: frequency, order, gauge and optional per-row conditions), $\hat p_r$ the steady-state
prediction, and $\sigma_r$ the row's standard deviation (1 microstrain if the table has none).
Positive parameters are optimised in log space, bounded ones through a scaled logistic map
(`flapjax.params.Transform`, whose range and bounds come from `flapjax.params.REGISTRY`);
the gradient goes through the periodic solve (implicit function theorem, `flapjax.solve`).

Procedure: `optax` (Adam by default) in the unconstrained coordinates, then Gauss-Newton
(Levenberg-Marquardt) steps with the exact residual Jacobian (`jax.jacfwd`). Standard errors from
the Gauss-Newton covariance $(J^\top J)^{-1}$ in the physical parameters, scaled by the reduced
chi-square $s^2 = 2L/(R - P)$ when the table has no standard deviations.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from .errors import InputError
from .outputs import OUTPUTS
from .params import Axis, Transform, current_value, resolve, set_value
from .signal import fit_sinusoids
from .solve import steady_state_batch

REQUIRED_COLUMNS = ("frequency_hz", "order", "pp_microstrain")


@dataclass
class HarmonicData:
    """Measured harmonics, one row each: `frequency_hz`, `order`, `pp` [microstrain p-p],
    `std` (or None), `gauge` (names or None: the model's first gauge), `conditions` (path ->
    per-row values in the units the path names, e.g. `kinematics.amplitude_deg`)."""

    frequency_hz: np.ndarray
    order: np.ndarray
    pp: np.ndarray
    std: np.ndarray | None = None
    gauge: list | None = None
    conditions: dict = field(default_factory=dict)

    def __len__(self):
        return len(self.pp)


@dataclass
class WaveformData:
    """A measured periodic waveform: times `t` [s] and `strain` [microstrain] of any number of
    periods at flapping frequency `frequency_hz`, optional per-sample `std`, `gauge` name and
    `conditions` (path -> value, units as the path names). The time origin is arbitrary: a time
    shift and a strain offset per waveform are fitted with the parameters (phase alignment)."""

    t: np.ndarray
    strain: np.ndarray
    frequency_hz: float
    std: float | np.ndarray | None = None
    gauge: str | None = None
    conditions: dict = field(default_factory=dict)


def read_table(path) -> HarmonicData:
    """Read a harmonic table CSV: columns `frequency_hz, order, pp_microstrain` and optionally
    `std_microstrain`, `gauge`, `amplitude_deg` and any sweep path (e.g. `aero.density`) as
    per-row conditions."""
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror}") from None
    if not rows:
        raise InputError(f"{path}: no data rows")
    cols = list(rows[0])
    for c in REQUIRED_COLUMNS:
        if c not in cols:
            raise InputError(f"{path}: missing column {c!r} (have: {', '.join(cols)})")

    def num(line, key, value):
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise InputError(f"{path}:{line}: {key} is not a number: {value!r}") from None
        if not math.isfinite(v):
            raise InputError(f"{path}:{line}: {key} is not finite: {value!r}")
        return v

    data = {c: [] for c in cols}
    for line, row in enumerate(rows, start=2):
        for c in cols:
            data[c].append(row[c] if c == "gauge" else num(line, c, row[c]))
    order = np.asarray(data["order"])
    if np.any(order != np.round(order)) or np.any(order < 1):
        raise InputError(f"{path}: order must be positive integers")
    conditions = {}
    for c in cols:
        if c in REQUIRED_COLUMNS or c in ("std_microstrain", "gauge"):
            continue
        key = "kinematics.amplitude_deg" if c == "amplitude_deg" else c
        conditions[key] = np.asarray(data[c])
    return HarmonicData(
        frequency_hz=np.asarray(data["frequency_hz"]), order=order.astype(int),
        pp=np.asarray(data["pp_microstrain"]),
        std=np.asarray(data["std_microstrain"]) if "std_microstrain" in cols else None,
        gauge=data.get("gauge"), conditions=conditions,
    )


@dataclass
class CalibrationResult:
    """Fitted values (physical units of the paths), standard errors, loss history,
    convergence, per-row predictions and residuals."""

    params: dict
    stderr: dict
    loss: float
    converged: bool
    history: list
    predicted: np.ndarray
    residuals: np.ndarray
    model: object
    message: str = ""
    #: the fit's own residual function and its Jacobian (jax.jacfwd) of the unconstrained
    #: coordinates `u` (parameters, then any alignment parameters), and the optimum `u`
    residual_fn: object = None
    jacobian_fn: object = None
    u: np.ndarray | None = None

    def as_dict(self) -> dict:
        return {"params": self.params, "stderr": self.stderr, "loss": self.loss,
                "converged": self.converged, "message": self.message,
                "iterations": len(self.history),
                "residuals": [float(r) for r in self.residuals]}


@dataclass(frozen=True)
class _Fitted:
    """A fitted leaf: its name, `Axis` and unconstrained map (in SI)."""

    name: str
    axis: Axis
    transform: Transform

    @property
    def kind(self) -> str:
        return self.transform.kind

    @property
    def lo(self):
        return self.transform.lo

    @property
    def hi(self):
        return self.transform.hi

    def to_physical(self, u):
        return self.transform.to_physical(u)

    def to_unconstrained(self, v):
        return self.transform.to_unconstrained(v)


def _params(model, names, bounds) -> tuple[_Fitted, ...]:
    """The fitted leaves: bounds (units of the name) checked against the parameter's range and
    turned into its unconstrained map (`flapjax.params.Parameter.transform`), then into SI."""
    out = []
    for name in names:
        axis = resolve(model, name)
        lo, hi = (bounds or {}).get(name, (None, None))
        t = axis.parameter.transform(lo, hi, name=name)
        if t.lo is not None:
            t = Transform(t.kind, t.lo * axis.factor, t.hi * axis.factor)
        out.append(_Fitted(name, axis, t))
    return tuple(out)


@dataclass
class _Problem:
    """What the optimiser needs: the residual (prediction - data)/sigma of the unconstrained
    coordinates `u` (parameters, then alignment parameters), its Jacobian, the loss and its
    gradient, the start vector of a start and the model built at `u`."""

    spec: tuple
    predict: object
    residual: object
    jacobian: object
    loss_fn: object
    loss_grad: object
    build: object
    extra0: list
    n_rows: int
    custom_loss: object
    has_std: bool


def calibrate(model, data: HarmonicData, params=("aero.C", "modes.damping_ratio"), *,
              loss="squared", bounds: dict | None = None, starts=None, optimizer=None,
              steps: int = 100, gauss_newton: int = 20, tol: float = 1e-10,
              steps_per_period: int = 128):
    """Fit `params` (dotted paths of floating leaves) of `model` to `data` (see module doc).

    **Arguments:**

    - `model`: the `FlappingWing` giving every fixed value and the starting point.
    - `data`: a `HarmonicData` (or a path to a harmonic table CSV).
    - `params`: names as for `flapjax.sweep` (`aero.C`, `modes.damping_ratio`, ...; see
      `flapjax.params`).
    - `loss`: `"squared"` (default: residuals (prediction - data)/std), `"relative"`
      (residuals (prediction - data)/data: every row weighs the same in relative terms, useful
      when harmonics span decades and no std is given), or a callable mapping the residual
      vector to a scalar (then only the optax stage runs; standard errors still come from the
      Gauss-Newton covariance of the squared residuals).
    - `bounds`: optional name -> (lower, upper) in the units of the name, inside the
      parameter's range (`flapjax.params.REGISTRY`).
    - `starts`: optional list of dicts name -> starting value; the best fit is kept.
    - `optimizer`: an `optax` optimizer in the unconstrained coordinates (default
      `optax.adam(0.05)`), run for `steps` iterations, then `gauss_newton` Levenberg-Marquardt
      iterations to the tolerance `tol` on the relative loss change.

    **Returns:** `CalibrationResult`.
    """
    data, waveforms, spec = _plan(model, data, params, bounds)
    if callable(loss):
        gauss_newton = 0
    problem = _build_problem(model, data, waveforms, spec, loss, steps_per_period)
    opt = optimizer if optimizer is not None else optax.adam(0.05)
    best = None
    for st in (starts or [None]):
        fit = _optimise(problem, _start_vector(model, problem, st), opt, steps, gauss_newton,
                        tol)
        if best is None or fit[1] < best[1]:
            best = fit
    return _assemble(problem, *best)


def _plan(model, data, params, bounds):
    """Check the inputs: (harmonic data or None, waveforms or None, fitted leaves)."""
    waveforms = None
    if isinstance(data, WaveformData):
        waveforms = [data]
    elif isinstance(data, (list, tuple)) and data and all(isinstance(w, WaveformData)
                                                         for w in data):
        waveforms = list(data)
    elif not isinstance(data, HarmonicData):
        data = read_table(data)
    if waveforms is None and len(data) == 0:
        raise InputError("no data rows to fit")
    names = (params,) if isinstance(params, str) else tuple(params)
    spec = _params(model, names, bounds)
    if not model.modes.gauge_names:
        raise InputError("the model has no gauge to compare with")
    return (None if waveforms is not None else data), waveforms, spec


def _build_problem(model, data, waveforms, spec, loss, steps_per_period) -> _Problem:
    """The residual, its Jacobian and the loss of the fit as compiled functions of `u`."""
    P = len(spec)
    gauges = model.modes.gauge_names

    def build(u):
        m = model
        for p, uk in zip(spec, u[:P], strict=True):
            m = set_value(m, p.axis, p.to_physical(uk))
        return m

    def condition_axes(conditions):
        axes = []
        for key in ("kinematics.frequency_hz", *conditions):  # the flapping frequency first
            axis = resolve(model, key)
            fitted = [p.name for p in spec if p.axis.path == axis.path]
            if fitted:
                raise InputError(f"{fitted[0]!r} is both fitted and a per-row condition "
                                 f"({key})")
            axes.append(axis)
        return axes

    def solve_cases(u, cond_axes, cases):
        base = build(u)

        def one(*vals):
            m = base
            for axis, v in zip(cond_axes, vals, strict=True):
                m = set_value(m, axis, v)
            return m

        return steady_state_batch(eqx.filter_vmap(one)(*cases), steps_per_period=steps_per_period)

    if waveforms is None:
        predict, meas, sig, extra0 = _table_problem(data, gauges, steps_per_period,
                                                    condition_axes, solve_cases)
    else:
        predict, meas, sig, extra0 = _waveform_problem(model, waveforms, gauges, steps_per_period,
                                                       condition_axes, solve_cases)
    custom_loss = None
    if callable(loss):
        custom_loss = loss
    elif loss == "relative":
        sig = jnp.abs(meas)
        if not bool(jnp.all(sig > 0)):
            raise InputError("loss='relative' needs non-zero data in every row")
    elif loss != "squared":
        raise InputError(f"loss must be 'squared', 'relative' or a callable, got {loss!r}")

    residual = jax.jit(lambda u: (predict(u) - meas) / sig)
    jac = jax.jit(jax.jacfwd(lambda u: (predict(u) - meas) / sig))

    def loss_fn(u):
        r = residual(u)
        return custom_loss(r) if custom_loss is not None else 0.5 * jnp.sum(r * r)

    has_std = (waveforms is None and data.std is not None) or (
        waveforms is not None and all(w.std is not None for w in waveforms))
    return _Problem(spec=spec, predict=predict, residual=residual, jacobian=jac,
                    loss_fn=loss_fn, loss_grad=jax.jit(jax.value_and_grad(loss_fn)),
                    build=build, extra0=list(extra0), n_rows=int(meas.shape[0]),
                    custom_loss=custom_loss, has_std=has_std)


def _start_vector(model, problem: _Problem, values):
    """The unconstrained start: `values` (name -> value in the units of the name) or the
    model's own, kept inside the bounds; then the alignment parameters."""
    u = []
    for p in problem.spec:
        v = values.get(p.name) if values else None
        v = current_value(model, p.axis) if v is None else float(v)
        v *= p.axis.factor
        if p.kind.startswith("log") and v <= 0:
            v = 1e-3 if p.lo is None else math.sqrt(p.lo * p.hi)
        if p.lo is not None:
            v = min(max(v, p.lo + 1e-9 * (p.hi - p.lo)), p.hi - 1e-9 * (p.hi - p.lo))
        u.append(p.to_unconstrained(v))
    return jnp.asarray(list(u) + list(problem.extra0), dtype=jnp.float64)


def _optimise(problem: _Problem, u, opt, steps, gauss_newton, tol):
    """optax steps, then Levenberg-Marquardt on the residual: (u, loss, converged, history)."""
    history = []
    # optax mixes Python scalars with int32 step counts: run it under standard promotion
    # so that it also works when a caller turned strict dtype promotion on
    with jax.numpy_dtype_promotion("standard"):
        state = opt.init(u)
        for _ in range(steps):
            val, g = problem.loss_grad(u)
            history.append(float(val))
            upd, state = opt.update(g, state, u)
            u = optax.apply_updates(u, upd)
    lam = 1e-3
    val = float(problem.loss_fn(u))
    # with a custom loss, converged means the loss settled over the last 10 optax steps
    converged = problem.custom_loss is not None and len(history) > 10 and abs(
        history[-10] - val) <= 1e-6 * max(abs(val), 1e-300)
    for _ in range(gauss_newton):
        r = np.asarray(problem.residual(u))
        J = np.asarray(problem.jacobian(u))
        A = J.T @ J
        g = J.T @ r
        damp = lam * np.diag(np.diag(A) + 1e-12 * (np.trace(A) + 1e-300))
        step = -np.linalg.lstsq(A + damp, g, rcond=None)[0]
        new = float(problem.loss_fn(u + step))
        history.append(val)
        if new <= val:
            rel = (val - new) / max(val, 1e-300)
            u, val, lam = u + step, new, lam / 10
            if rel < tol or np.linalg.norm(step) < 1e-10:
                converged = True
                break
        else:
            lam *= 10
            if lam > 1e8:
                break
    return u, val, converged, history


def _assemble(problem: _Problem, u, val, converged, history) -> CalibrationResult:
    """The result at the optimum `u`: physical values, Gauss-Newton standard errors."""
    spec, P = problem.spec, len(problem.spec)
    r = np.asarray(problem.residual(u))
    pred = np.asarray(problem.predict(u))
    # standard errors in physical units: J_phys = J_u (du/dtheta)
    J = np.asarray(problem.jacobian(u))
    dtheta = np.asarray(jax.jacfwd(lambda uu: jnp.stack(
        [p.to_physical(x) for p, x in zip(spec, uu[:P], strict=True)] + list(uu[P:])))(u))
    dof = problem.n_rows - len(u)
    s2 = 2 * val / dof if (not problem.has_std and dof > 0) else 1.0
    try:
        with np.errstate(divide="raise", invalid="raise"):
            Jp = J / np.diag(dtheta)[None, :]
        cov = s2 * np.linalg.inv(Jp.T @ Jp)
        se = np.sqrt(np.maximum(np.diag(cov), 0))[:P]
    except (np.linalg.LinAlgError, FloatingPointError):  # at a bound, or not identifiable
        se = np.full(P, np.inf)
    if dof <= 0:
        se = np.full(P, np.nan)
    message = "converged" if converged else (
        "did not converge: the loss was still changing after the Gauss-Newton iterations")
    return CalibrationResult(
        params={p.name: float(p.to_physical(uk)) / p.axis.factor
                for p, uk in zip(spec, u[:P], strict=True)},
        stderr={p.name: float(s) / p.axis.factor for p, s in zip(spec, se, strict=True)},
        loss=float(val), converged=bool(converged), history=history, predicted=pred,
        residuals=r, model=problem.build(u), message=message, residual_fn=problem.residual,
        jacobian_fn=problem.jacobian, u=np.asarray(u),
    )


def _table_problem(data, gauges, steps_per_period, condition_axes, solve_cases):
    gidx = np.zeros(len(data), dtype=int)
    if data.gauge is not None:
        for r, g in enumerate(data.gauge):
            if g not in gauges:
                raise InputError(f"data row {r + 2}: unknown gauge {g!r} (model: {gauges})")
            gidx[r] = gauges.index(g)
    orders = tuple(sorted(set(int(k) for k in data.order)))
    if max(orders) >= steps_per_period // 2:
        raise InputError(f"order {max(orders)} needs more than {steps_per_period} steps")
    oidx = np.array([orders.index(int(k)) for k in data.order])
    # rows with the same conditions share one periodic solve
    cond_axes = condition_axes(data.conditions)
    cond_vals = [data.frequency_hz * cond_axes[0].factor] + [
        np.asarray(v) * a.factor for a, v in zip(cond_axes[1:], data.conditions.values(),
                                                 strict=True)]
    unique, row_to_case = np.unique(np.stack(cond_vals, axis=1), axis=0, return_inverse=True)
    row_to_case = row_to_case.ravel()
    sigma = np.ones(len(data)) if data.std is None else np.asarray(data.std, dtype=float)
    if np.any(sigma <= 0):
        raise InputError("std_microstrain must be positive in every row")
    cases = tuple(jnp.asarray(unique[:, k]) for k in range(unique.shape[1]))

    def predict(u):
        sol = solve_cases(u, cond_axes, cases)
        # the registry's strain harmonics, (cases, gauges, orders), gauges in model order
        h = OUTPUTS["harmonics"].batch(sol, orders=orders)
        return h[row_to_case, gidx, oidx]

    return predict, jnp.asarray(data.pp), jnp.asarray(sigma), []


def _waveform_problem(model, waveforms, gauges, steps_per_period, condition_axes,
                      solve_cases):
    """Waveforms: the model's periodic strain, as a Fourier series of its first harmonics,
    evaluated at the measured times shifted by a fitted delay, plus a fitted offset."""

    K = steps_per_period // 2 - 1
    keys = list(waveforms[0].conditions)
    for w in waveforms:
        if list(w.conditions) != keys:
            raise InputError("every waveform must name the same conditions")
        if w.gauge is not None and w.gauge not in gauges:
            raise InputError(f"unknown gauge {w.gauge!r} (model: {gauges})")
        if len(w.t) < 8 or len(w.t) != len(w.strain):
            raise InputError("a waveform needs at least 8 samples and equal t/strain lengths")
    cond_axes = condition_axes(keys)
    cases = (jnp.asarray([w.frequency_hz * cond_axes[0].factor for w in waveforms]),) + tuple(
        jnp.asarray([w.conditions[k] * a.factor for w in waveforms])
        for k, a in zip(keys, cond_axes[1:], strict=True))
    gsel = [gauges.index(w.gauge) if w.gauge else 0 for w in waveforms]
    t_all = [np.asarray(w.t, float) for w in waveforms]
    meas = np.concatenate([np.asarray(w.strain, float) for w in waveforms])
    sig = np.concatenate([np.broadcast_to(1.0 if w.std is None else w.std, len(w.t))
                          for w in waveforms]).astype(float)
    n_w = len(waveforms)
    # alignment parameters: the 1w phase of each prediction on the measured time axis, started
    # at the measured 1w phase; then one strain offset per waveform
    extra0 = []
    for w, t in zip(waveforms, t_all, strict=True):
        c, _, _ = fit_sinusoids(t, w.strain, [w.frequency_hz])
        extra0.append(float(np.angle(c[0])))
    extra0 = extra0 + [0.0] * n_w
    k = jnp.arange(1, K + 1, dtype=jnp.float64)

    def predict(u):
        P = u.shape[0] - 2 * n_w
        sol = solve_cases(u, cond_axes, cases)
        series = {g: sol.output(g) for g in set(gauges[i] for i in gsel)}  # (W, N) each
        out = []
        for i, (w, t) in enumerate(zip(waveforms, t_all, strict=True)):
            x = series[gauges[gsel[i]]][i]
            X = jnp.fft.rfft(x) / x.shape[0]
            c = 2 * X[1 : K + 1]
            delay = (u[P + i] - jnp.angle(c[0])) / (2 * jnp.pi * w.frequency_hz)
            arg = 2 * jnp.pi * w.frequency_hz * (jnp.asarray(t)[:, None] + delay) * k[None, :]
            out.append(jnp.real(X[0]) + u[P + n_w + i] + jnp.sum(
                jnp.real(c)[None, :] * jnp.cos(arg) - jnp.imag(c)[None, :] * jnp.sin(arg), axis=1))
        return jnp.concatenate(out)

    return predict, jnp.asarray(meas), jnp.asarray(sig), extra0


__all__ = ["CalibrationResult", "HarmonicData", "WaveformData", "calibrate", "read_table"]
