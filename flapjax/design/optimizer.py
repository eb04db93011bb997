"""The augmented-Lagrangian optimiser and its result."""

from __future__ import annotations

import dataclasses
import math
import sys
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from ..errors import InputError, SolveError
from .objectives import Objective
from .problem import DesignProblem


@dataclasses.dataclass
class DesignResult:
    """Outcome of `optimize`.

    - `names`, `values` (final design, SI), `initial` (the baseline design);
    - `objective`, `baseline_objective` (the objective's own units) and `improvement` (relative,
      positive = better);
    - `constraints`: label -> dict(value (per operating point), lower, upper, satisfied);
    - `sensitivity`: d objective / d variable at the final design (objective units per SI
      unit), and `relative_sensitivity`, d ln|J| / d ln v;
    - `history`: per step `objective`, `max_violation`, `values`;
    - `converged`: the last `inner` steps moved the design by less than `xtol` (relative) and
      the constraints hold to `ctol`.
    """

    names: list[str]
    values: np.ndarray
    initial: np.ndarray
    objective: float
    baseline_objective: float
    improvement: float
    constraints: dict
    sensitivity: np.ndarray
    relative_sensitivity: np.ndarray
    history: dict
    converged: bool
    problem: DesignProblem
    objective_label: str
    seconds: float

    @property
    def feasible(self) -> bool:
        return all(c["satisfied"] for c in self.constraints.values())

    def wing(self):
        """The optimal `Wing`."""
        return self.problem.wing(jnp.asarray(self.values))

    def summary(self) -> dict:
        """A JSON-ready summary."""
        return {
            "objective": self.objective_label,
            "baseline": self.baseline_objective, "optimum": self.objective,
            "improvement": self.improvement, "feasible": self.feasible,
            "converged": self.converged, "steps": len(self.history["objective"]),
            "seconds": self.seconds,
            "variables": {n: {"initial": float(a), "optimum": float(b), "sensitivity": float(s),
                              "relative_sensitivity": float(r)}
                          for n, a, b, s, r in zip(self.names, self.initial, self.values,
                                                   self.sensitivity,
                                                   self.relative_sensitivity, strict=True)},
            "constraints": {k: {"value": [float(x) for x in v["value"]], "lower": v["lower"],
                                "upper": v["upper"], "satisfied": v["satisfied"]}
                            for k, v in self.constraints.items()},
        }


def optimize(problem: DesignProblem, objective: Objective, constraints=(), *, optimizer=None,
             steps: int = 100, learning_rate: float = 0.1, penalty: float = 100.0,
             inner: int = 10, multiplier_updates: bool = True, xtol: float = 1e-4,
             ctol: float = 1e-3, progress: bool = True, initial=None) -> DesignResult:
    """Minimise (or maximise) `objective` over the design variables of `problem` subject to
    `constraints` (module docstring: augmented Lagrangian, normalised objective).

    **Arguments:**

    - `optimizer`: an optax `GradientTransformation` acting on the unconstrained variables
      (default `optax.adam(learning_rate)` with a cosine decay to 1 % over `steps`).
    - `steps`: gradient steps; `penalty` $\\mu$; `inner`: steps between multiplier updates.
    - `progress`: a line on stderr every tenth of the run (step, objective, worst violation).
    - `initial`: starting design (SI), default the config's wing.

    One compiled value-and-gradient function serves the whole run.
    """
    if not isinstance(steps, int) or steps < 1:
        raise InputError(f"optimizer steps must be a positive integer, got {steps!r}")
    if penalty <= 0 or inner < 1:
        raise InputError("optimizer penalty must be positive and inner at least 1")
    param = problem.parametrisation
    constraints = tuple(constraints)
    v0 = problem.initial() if initial is None else np.asarray(initial, dtype=float)
    if v0.shape != (param.size,):
        raise InputError(f"initial design must have {param.size} values, got {v0.shape}")
    sign = -1.0 if objective.sense == "maximize" else 1.0
    t0 = time.perf_counter()
    evaluate = _compiled_merit(problem, objective, constraints, sign)

    n_g = sum(len(c.bounds) * len(problem.kinematics) for c in constraints)
    lam = jnp.zeros(n_g)
    mu = jnp.asarray(float(penalty))
    J0, g0, _, _, _ = evaluate(jnp.asarray(v0), lam, mu, jnp.asarray(1.0))
    J0 = float(J0)
    if not math.isfinite(J0):
        raise InputError("the objective is not finite at the initial design")
    scale = jnp.asarray(max(abs(J0), 1e-30))
    if optimizer is None:
        optimizer = optax.adam(optax.cosine_decay_schedule(learning_rate, steps, alpha=0.01))
    xi, lam, mu, hist, converged = _descend(
        evaluate, param, optimizer, param.to_unconstrained(v0), lam, mu, scale,
        steps=steps, inner=inner, multiplier_updates=multiplier_updates, xtol=xtol, ctol=ctol,
        progress=progress, name=objective.name)
    result = _result(problem, objective, constraints, evaluate, xi, lam, mu, scale, v0, J0,
                     sign, hist, converged, ctol, t0)
    if progress:
        print(f"design: {objective.name} {J0:.6g} -> {result.objective:.6g} "
              f"({100 * result.improvement:+.1f} %), "
              f"{'feasible' if result.feasible else 'CONSTRAINTS VIOLATED'}, "
              f"{result.seconds:.1f} s", file=sys.stderr, flush=True)
    return result


def _compiled_merit(problem, objective, constraints, sign):
    """One compiled forward pass with two pullbacks that serves every step: the gradient of
    the merit function (cotangents sign/|J0| on J and dL/dg = max(0, lam + mu g) on g) and the
    objective's own gradient (the sensitivity). It is kept on the problem, so further runs
    with the same objective and constraints (other starts) reuse the compiled function."""

    def raw(values):
        ev = problem.evaluate(values)
        J = objective.value(ev)
        vals = tuple(jnp.atleast_1d(c.fn(ev)) for c in constraints)
        g = (jnp.concatenate([c.violations_of(v) for c, v in zip(constraints, vals,
                                                                  strict=True)])
             if constraints else jnp.zeros(0))
        return J, g, vals

    key = (id(objective), tuple(id(c) for c in constraints))
    cache = problem.__dict__.setdefault("_compiled", {})
    if key not in cache:  # the objects are kept with it, so their ids stay theirs
        cache[key] = (eqx.filter_jit(_pullbacks(raw, sign)), objective, constraints)
    return cache[key][0]


def _descend(evaluate, param, optimizer, xi, lam, mu, scale, *, steps, inner,
             multiplier_updates, xtol, ctol, progress, name):
    """The optax loop on the unconstrained variables, with the multiplier and penalty
    updates every `inner` steps; returns the final variables, multipliers, penalty, history
    and whether the relative move and the worst violation fell under `xtol` and `ctol`."""

    @eqx.filter_jit
    def update(xi, state, g_merit):
        # chain rule through v = l + (u - l) sigmoid(xi); optax mixes int step counters with
        # floats, so trace it under standard promotion
        _, dv = jax.jvp(param.to_physical, (xi,), (jnp.ones_like(xi),))
        grad = g_merit * dv
        with jax.numpy_dtype_promotion("standard"):
            updates, state = optimizer.update(grad, state, xi)
            new = optax.apply_updates(xi, updates)
        return new, state, jnp.all(jnp.isfinite(grad))

    with jax.numpy_dtype_promotion("standard"):
        state = optimizer.init(xi)
    hist = {"objective": [], "max_violation": [], "values": []}
    report = max(1, steps // 10)
    prev_violation = np.inf
    converged = False
    last = np.asarray(param.to_physical(xi))
    for k in range(steps):
        v = param.to_physical(xi)
        J, g, _, g_merit, _ = evaluate(v, lam, mu, scale)
        xi_next, state, finite = update(xi, state, g_merit)
        if not bool(finite):
            raise SolveError(f"design step {k}: non-finite gradient (the solve failed at this "
                             "design; narrow the bounds or lower the rate)")
        xi = xi_next
        g = np.asarray(g)
        hist["objective"].append(float(J))
        hist["max_violation"].append(float(np.max(g)) if g.size else 0.0)
        hist["values"].append(np.asarray(v))
        if progress and (k % report == 0 or k == steps - 1):
            print(f"design step {k + 1}/{steps}: {name} = {float(J):.6g}, worst "
                  f"violation {hist['max_violation'][-1]:+.2e}", file=sys.stderr, flush=True)
        if (k + 1) % inner == 0:
            if multiplier_updates and g.size:
                lam = jnp.maximum(0.0, lam + mu * jnp.asarray(g))
                worst = hist["max_violation"][-1]
                if worst > ctol and worst > 0.25 * prev_violation:
                    mu = jnp.minimum(2.0 * mu, 1e6)  # not falling fast enough: stiffen
                prev_violation = worst
            vn = np.asarray(param.to_physical(xi))
            moved = float(np.max(np.abs(vn - last) / np.abs(last)))
            last = vn
            converged = moved < xtol and hist["max_violation"][-1] < ctol
    return xi, lam, mu, hist, converged


def _result(problem, objective, constraints, evaluate, xi, lam, mu, scale, v0, J0, sign,
            hist, converged, ctol, t0) -> DesignResult:
    """The `DesignResult` at the final design: constraint values, sensitivities, history."""
    param = problem.parametrisation
    v_final = np.asarray(param.to_physical(xi))
    J, g, vals, _, sens = evaluate(jnp.asarray(v_final), lam, mu, scale)
    sens = np.asarray(sens)
    cons = {}
    for c, val in zip(constraints, vals, strict=True):
        ok = bool(np.all(np.asarray(c.violations_of(val)) <= ctol))
        cons[c.label()] = {"value": np.asarray(val), "lower": c.lower, "upper": c.upper,
                           "satisfied": ok}
    J = float(J)
    scale = float(scale)
    improvement = sign * (J0 - J) / scale
    return DesignResult(
        names=param.names, values=v_final, initial=np.asarray(v0), objective=J,
        baseline_objective=J0, improvement=improvement, constraints=cons,
        sensitivity=sens, relative_sensitivity=sens * v_final / (abs(J) if J else 1.0),
        history={k: np.asarray(v) for k, v in hist.items()}, converged=converged,
        problem=problem, objective_label=objective.label(),
        seconds=time.perf_counter() - t0)


def _pullbacks(raw, sign):
    def evaluate(values, lam, mu, scale):
        (J, g, vals), pullback = jax.vjp(raw, values)
        zero_vals = jax.tree.map(jnp.zeros_like, vals)
        w = jnp.maximum(0.0, lam + mu * g)
        (g_merit,) = pullback((sign / scale, w, zero_vals))
        (g_obj,) = pullback((jnp.ones_like(J), jnp.zeros_like(g), zero_vals))
        return J, g, vals, g_merit, g_obj
    return evaluate
