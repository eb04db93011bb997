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
(Levenberg-Marquardt) steps with the exact residual Jacobian (`jax.jacfwd`). For the squared
(and relative) loss the optax steps take the gradient $J^\top r$ from the same compiled
Jacobian, and the residual alone too, so a fit traces and compiles the solve once, in forward
mode (a custom loss keeps a residual and a reverse-mode gradient of its own). Measured,
`flapjax fit` of the 22-row table of `benchmarks/cli_start.py` from process start,
alternating runs on one machine: tracing and lowering 4.8 -> 2.8 s, warm cache 10.0-10.7 ->
7.6-8.5 s, cold 17.6-17.9 -> 12.7-13.5 s; the optimum equal to 1e-15. Standard errors from
the Gauss-Newton covariance $(J^\top J)^{-1}$ in the physical parameters, scaled by the reduced
chi-square $s^2 = 2L/(R - P)$ when the table has no standard deviations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
from scipy.special import chdtr, chdtrc, chdtri  # chi^2 cdf, sf, isf (not scipy.stats: 0.5 s)

from ._io import csv_rows, excerpt, read_text, sniff_delimiter
from .errors import InputError, SolveError
from .outputs import OUTPUTS
from .params import REGISTRY, Axis, Transform, current_value, lookup, resolve, set_value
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
    per-row conditions.

    A file that is not a regular file (folder, FIFO, device), binary or not UTF-8 is refused
    before parsing (`flapjax._io.read_text`); an offending value is quoted in short.

    A table written by a spreadsheet reads too: semicolon- or tab-separated (found from the
    header line) with decimal commas, and comment lines (`#`) anywhere."""
    path = Path(path)
    text = read_text(path, "data table")
    lines = ["" if ln.lstrip().startswith("#") else ln for ln in text.splitlines()]
    first = next((i for i, ln in enumerate(lines) if ln.strip()), None)
    if first is None:
        raise InputError(f"{path}: no header line")
    sep = sniff_delimiter(lines[first]) or ","
    comma_decimal = sep != ","
    reader = csv_rows("\n".join(lines[first:]), path, "data table", first + 1, delimiter=sep)
    header = [h.strip() for h in next(reader, [])]
    if not any(header):
        raise InputError(f"{path}: no header line")
    for c in REQUIRED_COLUMNS:
        if c not in header:
            raise InputError(f"{path}: missing column {c!r} (have: "
                             f"{excerpt(', '.join(header), 80)})")
    if len(set(header)) != len(header):
        dup = next(h for h in header if header.count(h) > 1)
        raise InputError(f"{path}: column {excerpt(dup)} appears twice")

    def num(line, key, value):
        try:
            v = float(value.replace(",", ".") if comma_decimal else value)
        except (TypeError, ValueError):
            raise InputError(f"{path}:{line}: {key} is not a number: {excerpt(value)}") from None
        if not math.isfinite(v):
            raise InputError(f"{path}:{line}: {key} is not finite: {excerpt(value)}")
        return v

    data = {c: [] for c in header}
    for line, row in enumerate(reader, start=first + 2):
        if not row or all(not x.strip() for x in row):
            continue
        if len(row) != len(header):
            raise InputError(f"{path}:{line}: {len(row)} fields, expected {len(header)}: "
                             f"{excerpt(sep.join(row))}")
        for c, value in zip(header, row, strict=True):
            data[c].append(value.strip() if c == "gauge" else num(line, c, value))
    if not data[header[0]]:
        raise InputError(f"{path}: no data rows")
    cols = header
    order = np.asarray(data["order"])
    if np.any(order != np.round(order)) or np.any(order < 1):
        raise InputError(f"{path}: order must be positive integers")
    # the ranges of every numeric column before any solve (under vmap they would pass unseen)
    REGISTRY["kinematics.frequency_hz"].check(data["frequency_hz"], str(path), "frequency_hz")
    if np.any(np.asarray(data["pp_microstrain"]) < 0):
        raise InputError(f"{path}: pp_microstrain must be non-negative (a peak-to-peak value)")
    if "std_microstrain" in cols and np.any(np.asarray(data["std_microstrain"]) <= 0):
        raise InputError(f"{path}: std_microstrain must be positive")
    conditions = {}
    for c in cols:
        if c in REQUIRED_COLUMNS or c in ("std_microstrain", "gauge"):
            continue
        key = "kinematics.amplitude_deg" if c == "amplitude_deg" else c
        known = lookup(key)
        if known is not None:
            known.check(data[c], str(path), c)
        conditions[key] = np.asarray(data[c])
    return HarmonicData(
        frequency_hz=np.asarray(data["frequency_hz"]), order=order.astype(int),
        pp=np.asarray(data["pp_microstrain"]),
        std=np.asarray(data["std_microstrain"]) if "std_microstrain" in cols else None,
        gauge=data.get("gauge"), conditions=conditions,
    )


#: thresholds of the fit diagnostics (`CalibrationResult.warnings`).
DIAGNOSTICS = {
    # converged: the loss decrease a full Gauss-Newton step still promises, relative to max(1, L)
    "optimality": 1e-6,
    # a logistic-mapped parameter sits at a bound when sigma(u) is this close to 0 or 1
    "bound_fraction": 1e-6,
    # a log-mapped parameter (range >= 0) sits at its bound 0 (or runs away to infinity) when it
    # moved this many decades from its start
    "log_decades": 6.0,
    "correlation": 0.95,
    "condition": 1e8,
    # chi^2 "far from 1": outside the central 99 % of the chi^2_dof distribution
    "chi2_tail": 0.005,
}


@dataclass
class CalibrationResult:
    """Fitted values (physical units of the paths), standard errors, loss history,
    convergence, per-row predictions and residuals, and the fit diagnostics.

    `converged` is true only when the Gauss-Newton optimality measure `optimality` (the loss
    decrease a full Gauss-Newton step still promises) is below `DIAGNOSTICS["optimality"]`
    x max(1, loss) and no parameter sits at a bound. `warnings` lists, in words: a bound hit,
    no residual degrees of freedom (rows <= fitted parameters: null standard errors), strong
    correlation or a large condition number, chi^2/dof far from 1. `correlation` is the
    parameter correlation matrix (order of `params`), `rows` the per-row table (measured,
    predicted, std, normalised residual) of a harmonic fit."""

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
    warnings: list = field(default_factory=list)
    correlation: np.ndarray | None = None
    condition_number: float = float("nan")
    optimality: float = float("nan")
    dof: int = 0
    chi2: float = float("nan")
    at_bound: dict = field(default_factory=dict)
    rows: list = field(default_factory=list)
    #: for `flapjax.posterior`: the prediction of `u` (jax), the measured values and the
    #: per-row std of the residuals, the fitted leaves, the Gauss-Newton covariance of `u`
    #: (None if singular) and the standard-error scale s^2 applied to it
    predict_fn: object = None
    measured: np.ndarray | None = None
    sigma: np.ndarray | None = None
    spec: tuple = ()
    covariance_u: np.ndarray | None = None
    s2: float = 1.0

    def as_dict(self) -> dict:
        names = list(self.params)
        corr = None if self.correlation is None else [
            [float(x) for x in row] for row in np.asarray(self.correlation)]
        return {"params": self.params, "stderr": self.stderr, "loss": self.loss,
                "converged": self.converged, "message": self.message,
                "warnings": list(self.warnings),
                "iterations": len(self.history), "optimality": self.optimality,
                "dof": self.dof, "chi2": self.chi2,
                "chi2_per_dof": self.chi2 / self.dof if self.dof > 0 else None,
                "condition_number": self.condition_number,
                "at_bound": self.at_bound,
                "correlation": {"names": names, "matrix": corr},
                "residuals": [float(r) for r in self.residuals],
                "rows": self.rows}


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
    gradient, the start vector of a start and the model built at `u`. `jacobian_residual(u)`
    gives both (J, r) from one call."""

    spec: tuple
    predict: object
    residual: object
    jacobian: object
    jacobian_residual: object
    loss_fn: object
    loss_grad: object
    build: object
    extra0: list
    n_rows: int
    custom_loss: object
    has_std: bool
    measured: object = None
    sigma: object = None
    data: HarmonicData | None = None
    observations: list = field(default_factory=list)


def calibrate(model, data: HarmonicData, params=("aero.C", "modes.damping_ratio"), *,
              loss="squared", bounds: dict | None = None, starts=None, optimizer=None,
              steps: int = 100, gauss_newton: int = 20, tol: float = 1e-10,
              steps_per_period: int = 128, observations: dict | None = None):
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
    - `observations`: optional name -> (value, std) in the units of a fitted name: a direct
      measurement of that parameter (the damping ratio of a ring-down test, `flapjax.manifest`)
      added to the residuals as the row (theta - value)/std, i.e. a Gaussian prior.

    **Returns:** `CalibrationResult`.
    """
    data, waveforms, spec = _plan(model, data, params, bounds)
    if callable(loss):
        gauss_newton = 0
    problem = _build_problem(model, data, waveforms, spec, loss, steps_per_period,
                             _observations(spec, observations))
    opt = optimizer if optimizer is not None else optax.adam(0.05)
    best = None
    for st in (starts or [None]):
        u0 = _start_vector(model, problem, st)
        fit = _optimise(problem, u0, opt, steps, gauss_newton, tol)
        if best is None or fit[1] < best[1]:
            best = (*fit, u0)
    return _assemble(problem, *best)


def predict(model, data: HarmonicData, *, steps_per_period: int = 128) -> np.ndarray:
    """The model's prediction of every row of `data` (the rows' conditions applied), in the
    row's units: what `calibrate` compares with at the model's own parameter values."""
    data, _, _ = _plan(model, data, (), None)
    problem = _build_problem(model, data, None, (), "squared", steps_per_period)
    return np.asarray(problem.predict(jnp.zeros(0)))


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


def _observations(spec, observations) -> list:
    """(index of the fitted leaf, value [SI], std [SI], name) of each observation."""
    out = []
    names = [p.name for p in spec]
    for name, vs in (observations or {}).items():
        if name not in names:
            raise InputError(f"observation of {name!r}: not a fitted parameter ({names})")
        try:
            value, std = (float(x) for x in vs)
        except (TypeError, ValueError):
            raise InputError(f"observation of {name!r} must be (value, std), got "
                             f"{excerpt(vs)}") from None
        if not (math.isfinite(value) and math.isfinite(std) and std > 0):
            raise InputError(f"observation of {name!r}: value finite and std positive, got "
                             f"{value:g}, {std:g}")
        k = names.index(name)
        f = spec[k].axis.factor
        out.append((k, value * f, std * f, name))
    return out


def _build_problem(model, data, waveforms, spec, loss, steps_per_period,
                   observations=()) -> _Problem:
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
    if observations:
        base_predict = predict

        def predict(u):
            theta = [jnp.ravel(spec[k].to_physical(u[k]))[0] for k, *_ in observations]
            return jnp.concatenate([base_predict(u), jnp.stack(theta)])

        meas = jnp.concatenate([meas, jnp.asarray([o[1] for o in observations])])
        sig = jnp.concatenate([sig, jnp.asarray([o[2] for o in observations])])
    custom_loss = None
    if callable(loss):
        custom_loss = loss
    elif loss == "relative":
        sig = jnp.abs(meas)
        if not bool(jnp.all(sig > 0)):
            raise InputError("loss='relative' needs non-zero data in every row")
    elif loss != "squared":
        raise InputError(f"loss must be 'squared', 'relative' or a callable, got {loss!r}")

    def res(u):
        r = (predict(u) - meas) / sig
        return r, r

    # the Jacobian and the residual from one compiled forward-mode pass (P tangents)
    jac_res = jax.jit(jax.jacfwd(res, has_aux=True))
    jac = lambda u: jac_res(u)[0]  # noqa: E731
    # With the squared loss the residual alone comes from the same function (its P tangents
    # cost a few ms per call, a separate trace of the solve 1.2 s of every fit); a custom
    # loss differentiates the residual in reverse mode, so it keeps its own.
    residual = (jax.jit(lambda u: res(u)[0]) if custom_loss is not None
                else (lambda u: jac_res(u)[1]))

    def loss_fn(u):
        r = residual(u)
        return custom_loss(r) if custom_loss is not None else 0.5 * jnp.sum(r * r)

    if custom_loss is None:
        # the squared loss's gradient is J^T r: the Jacobian's compiled function serves the
        # optax steps too, so a fit traces and compiles the solve's derivative once, not once
        # in reverse mode for the optax steps and again in forward mode for Gauss-Newton
        def loss_grad(u):
            J, r = jac_res(u)
            return 0.5 * jnp.sum(r * r), J.T @ r
    else:
        loss_grad = jax.jit(jax.value_and_grad(loss_fn))

    has_std = (waveforms is None and data.std is not None) or (
        waveforms is not None and all(w.std is not None for w in waveforms))
    jac_r = jac_res if custom_loss is None else (lambda u: (jac(u), residual(u)))
    return _Problem(spec=spec, predict=predict, residual=residual, jacobian=jac,
                    jacobian_residual=jac_r,
                    loss_fn=loss_fn, loss_grad=loss_grad,
                    build=build, extra0=list(extra0), n_rows=int(meas.shape[0]),
                    custom_loss=custom_loss, has_std=has_std, measured=meas, sigma=sig,
                    data=data if waveforms is None else None, observations=list(observations))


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

        @jax.jit
        def update(g, state, u):  # one compiled call: eagerly, 100 optax steps took 0.25 s
            upd, state = opt.update(g, state, u)
            return optax.apply_updates(u, upd), state

        for _ in range(steps):
            val, g = problem.loss_grad(u)
            history.append(float(val))
            u, state = update(g, state, u)
    lam = 1e-3
    val = float(problem.loss_fn(u))
    # with a custom loss, converged means the loss settled over the last 10 optax steps
    converged = problem.custom_loss is not None and len(history) > 10 and abs(
        history[-10] - val) <= 1e-6 * max(abs(val), 1e-300)
    for _ in range(gauss_newton):
        J, r = (np.asarray(x) for x in problem.jacobian_residual(u))
        if not (np.all(np.isfinite(r)) and np.all(np.isfinite(J))):
            break  # _assemble names the point
        A = J.T @ J
        g = J.T @ r
        # the decrease the undamped Gauss-Newton step predicts, 0.5 g^T A^+ g: below tol
        # relative to the loss, the point is the optimum to the loss's tolerance (without it,
        # a step that round-off makes no better went on raising lam, up to 10 more passes)
        if 0.5 * g @ np.linalg.lstsq(A, g, rcond=None)[0] <= tol * max(val, 1e-300):
            converged = True
            break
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


def _assemble(problem: _Problem, u, val, lm_converged, history, u0) -> CalibrationResult:
    """The result at the optimum `u`: physical values, Gauss-Newton standard errors and the
    diagnostics (`CalibrationResult`)."""
    spec, P = problem.spec, len(problem.spec)
    J, r = (np.asarray(x) for x in problem.jacobian_residual(u))
    # predict(u) from the residual (p - m) / s: run eagerly, predict costs ~70 small kernels
    pred = np.asarray(problem.measured) + np.asarray(problem.sigma) * r
    # standard errors in physical units: J_phys = J_u (du/dtheta)
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(J))):
        at = ", ".join(f"{p.name} = {float(np.ravel(p.to_physical(uk))[0]) / p.axis.factor:.3g}"
                       for p, uk in zip(spec, u[:P], strict=True))
        raise SolveError(f"the fit reached a point where the model is not finite ({at}): "
                         "give narrower bounds or a start")
    dtheta = np.asarray(jax.jacfwd(lambda uu: jnp.stack(
        [p.to_physical(x) for p, x in zip(spec, uu[:P], strict=True)] + list(uu[P:])))(u))
    dof = problem.n_rows - len(u)
    s2 = 2 * val / dof if (not problem.has_std and dof > 0) else 1.0
    cov_u = cov = None
    try:
        with np.errstate(divide="raise", invalid="raise", over="raise"):
            Jp = J / np.diag(dtheta)[None, :]
            cov = s2 * np.linalg.inv(Jp.T @ Jp)
            cov_u = s2 * np.linalg.inv(J.T @ J)
        se = np.sqrt(np.maximum(np.diag(cov), 0))[:P]
    except (np.linalg.LinAlgError, FloatingPointError):  # at a bound, or not identifiable
        se = np.full(P, np.inf)
        cov = None
    if dof <= 0:
        se = np.full(P, np.nan)
    diag = _diagnose(problem, u, u0, r, J, cov, val, dof)
    converged = (lm_converged if problem.custom_loss is not None
                 else diag["optimality"] <= DIAGNOSTICS["optimality"] * max(1.0, val))
    converged = bool(converged) and not diag["at_bound"] and not diag["insensitive"]
    if converged:
        message = "converged"
    elif diag["insensitive"]:
        message = ("did not converge: " + ", ".join(diag["insensitive"])
                   + " does not change the predictions")
    elif diag["at_bound"]:
        message = ("did not converge: " + ", ".join(diag["at_bound"]) + " at a bound")
    else:
        message = (f"did not converge: a Gauss-Newton step still promises a loss decrease of "
                   f"{diag['optimality']:.3g}")
    if problem.custom_loss is not None and not converged and not diag["at_bound"]:
        message = "did not converge: the loss was still changing after the optax steps"
    params = {p.name: float(p.to_physical(uk)) / p.axis.factor
              for p, uk in zip(spec, u[:P], strict=True)}
    return CalibrationResult(
        params=params,
        stderr={p.name: float(s) / p.axis.factor for p, s in zip(spec, se, strict=True)},
        loss=float(val), converged=converged, history=history, predicted=pred,
        residuals=r, model=problem.build(u), message=message, residual_fn=problem.residual,
        jacobian_fn=problem.jacobian, u=np.asarray(u), warnings=diag["warnings"],
        correlation=diag["correlation"], condition_number=diag["condition"],
        optimality=diag["optimality"], dof=int(dof), chi2=diag["chi2"],
        at_bound=diag["at_bound"], rows=_rows(problem, pred, r),
        predict_fn=problem.predict, measured=np.asarray(problem.measured),
        sigma=np.asarray(problem.sigma), spec=spec, covariance_u=cov_u, s2=float(s2),
    )


def _diagnose(problem: _Problem, u, u0, r, J, cov, val, dof) -> dict:
    """Optimality, bound hits, correlation, condition number, chi^2 and the warnings."""
    spec, P = problem.spec, len(problem.spec)
    u, u0 = np.asarray(u, dtype=float), np.asarray(u0, dtype=float)
    warnings = []
    # optimality: the loss decrease of a full Gauss-Newton step, |P_J r|^2 / 2 (zero at a
    # stationary point of the squared residuals, whatever the scale of the parameters)
    step = np.linalg.lstsq(J, r, rcond=None)[0] if J.size else np.zeros(0)
    optimality = float(0.5 * np.sum((J @ step) ** 2))
    at_bound = {}
    for k, p in enumerate(spec):
        value = float(np.ravel(p.to_physical(u[k]))[0]) / p.axis.factor
        if p.kind in ("logistic", "log-logistic"):
            frac = float(jax.nn.sigmoid(u[k]))
            lo, hi = np.ravel(p.lo)[0] / p.axis.factor, np.ravel(p.hi)[0] / p.axis.factor
            if frac < DIAGNOSTICS["bound_fraction"]:
                at_bound[p.name] = f"lower bound {lo:g}"
            elif frac > 1 - DIAGNOSTICS["bound_fraction"]:
                at_bound[p.name] = f"upper bound {hi:g}"
        elif p.kind == "log":
            decades = (u[k] - u0[k]) / math.log(10)
            if decades < -DIAGNOSTICS["log_decades"]:
                at_bound[p.name] = "lower bound 0"
            elif decades > DIAGNOSTICS["log_decades"]:
                at_bound[p.name] = "upper bound infinity"
        if p.name in at_bound:
            warnings.append(f"{p.name} = {value:.3g} sits at its {at_bound[p.name]}: the data "
                            "do not determine it there (converged is false; give bounds, a "
                            "start or more rows)")
    # a parameter the predictions do not depend on (aero.C of a wing in vacuum) is not fitted,
    # whatever the optimality says
    norms = np.linalg.norm(J, axis=0) if J.size else np.zeros(0)
    scale = max(1.0, float(np.max(norms))) if norms.size else 1.0
    # (at a bound the logistic map's own slope vanishes: that is a bound hit, named above)
    insensitive = [p.name for k, p in enumerate(spec)
                   if p.name not in at_bound and not norms[k] > 1e-12 * scale]
    for name in insensitive:
        warnings.append(f"{name} does not change the predictions (zero sensitivity): the data "
                        "cannot determine it (converged is false)")
    if dof <= 0:
        extra = len(u) - P
        what = f"{len(u)} fitted parameters" + (f" ({extra} of them alignment)" if extra else "")
        warnings.append(f"no residual degrees of freedom: {problem.n_rows} rows for {what}; "
                        "the standard errors are null (need more rows than parameters)")
    corr, cond = None, float("nan")
    if cov is not None:
        sd = np.sqrt(np.maximum(np.diag(cov), 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            full = cov / np.outer(sd, sd)
        corr = full[:P, :P]
        cond = float(np.linalg.cond(full)) if np.all(np.isfinite(full)) else float("inf")
        names = [p.name for p in spec]
        for i in range(P):
            for j in range(i + 1, P):
                if abs(corr[i, j]) > DIAGNOSTICS["correlation"]:
                    warnings.append(f"strong correlation r({names[i]}, {names[j]}) = "
                                    f"{corr[i, j]:+.3f}: the data determine a combination "
                                    "of the two, not each")
    else:
        cond = float("inf")
    if cond > DIAGNOSTICS["condition"] and dof > 0:
        warnings.append(f"large condition number {cond:.3g} of the parameter correlation "
                        "matrix: the fit is nearly degenerate")
    chi2 = float(np.sum(r * r))
    if problem.has_std and problem.custom_loss is None and dof > 0:
        tail = DIAGNOSTICS["chi2_tail"]
        if chdtrc(dof, chi2) < tail or chdtr(dof, chi2) < tail:
            lo, hi = chdtri(dof, 1 - tail) / dof, chdtri(dof, tail) / dof
            why = ("the std underestimates the scatter, or the model misses the data"
                   if chi2 / dof > hi else "the std overestimates the scatter")
            warnings.append(f"chi^2/dof = {chi2 / dof:.3g}, outside [{lo:.2f}, {hi:.2f}] "
                            f"(99 % for {dof} dof): {why}; the standard errors are not "
                            "rescaled")
    return {"optimality": optimality, "at_bound": at_bound, "warnings": warnings,
            "correlation": corr, "condition": cond, "chi2": chi2, "insensitive": insensitive}


def _rows(problem: _Problem, pred, r) -> list:
    """The per-row table of a harmonic fit (empty for waveforms)."""
    data = problem.data
    if data is None:
        return []
    sig = np.asarray(problem.sigma)
    out = []
    for i in range(len(data)):
        row = {"frequency_hz": float(data.frequency_hz[i]), "order": int(data.order[i]),
               "gauge": None if data.gauge is None else data.gauge[i],
               "measured_pp": float(data.pp[i]), "predicted_pp": float(pred[i]),
               "std": float(sig[i]), "residual": float(r[i])}
        for key, v in data.conditions.items():
            row[key] = float(np.asarray(v)[i])
        out.append(row)
    for j, (k, value, std, name) in enumerate(problem.observations):
        i = len(data) + j
        f = problem.spec[k].axis.factor
        out.append({"observation": name, "measured": value / f, "predicted": float(pred[i]) / f,
                    "std": std / f, "residual": float(r[i])})
    return out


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


__all__ = ["DIAGNOSTICS", "CalibrationResult", "HarmonicData", "WaveformData", "calibrate",
           "predict", "read_table"]
