r"""The design optimisers, the KKT residual that decides convergence, several starts, and the
result.

**Problem.** Minimise $s\,J(v)/|J_{ref}|$ ($s = -1$ to maximise, $J_{ref}$ the objective at the
config's design) over the design variables $v$ in their box $[l, u]$, subject to normalised
constraints $g_i(v) \le 0$ (`Constraint.violations_of`: e.g. $(f_{min} - f)/f_{min}$, one per
bound and operating point). The solvers work on the box-scaled variables
$x = (v - l)/(u - l) \in [0, 1]^n$ (or, for Adam, on an unconstrained $\xi$ with
$x = \sigma(\xi)$).

**Augmented Lagrangian** (Powell-Hestenes-Rockafellar; Nocedal & Wright, *Numerical
Optimization*, 2nd ed., sect. 17.4, eq. 17.65 for inequalities):
$M(x; \lambda, \mu) = sJ/|J_{ref}| + \sum_i [\max(0, \lambda_i + \mu g_i)^2 - \lambda_i^2]/(2\mu)$.
Its gradient is that of the Lagrangian $L = sJ/|J_{ref}| + \sum_i \tilde\lambda_i g_i$ at the
first-order multiplier estimate $\tilde\lambda_i = \max(0, \lambda_i + \mu g_i) \ge 0$. After each
inner minimisation $\lambda \leftarrow \tilde\lambda$, and $\mu$ grows tenfold (up to $10^8$) when
the worst violation has not fallen to a quarter.

**Inner solvers** (`method`):

- `"lbfgsb"`: L-BFGS-B (Byrd, Lu, Nocedal & Zhu 1995; `scipy.optimize.minimize`, which is
  already a dependency) on $M$ over the box $[0, 1]^n$: a quasi-Newton method whose bounds are
  exact (variables reach them and stay), superlinear on smooth problems. Each inner solve stops
  when its projected gradient is below `tol / 10`. `steps` is the budget of objective-and-
  gradient evaluations over the whole run (default 500).
- `"adam"`: optax Adam with a cosine-decayed rate on $\xi$, the multipliers updated every `inner`
  steps: for noisy or large problems, where a line search is wasted. `steps` gradient steps
  (default 100); it stops early when the KKT residual falls under `tol`.
- `"auto"` (default): L-BFGS-B for up to `AUTO_LBFGSB_MAX_SIZE` (20) variables (the spanwise
  designs here have 1-10), Adam above; a custom optax `optimizer=` means Adam's loop.

**KKT residual** (first-order optimality of the scaled problem, Nocedal & Wright thm. 12.1), at
$x$ with $\tilde\lambda$:
$r = \max(\|P_{[0,1]}(x - \nabla_x L) - x\|_\infty,\ \max_i |\tilde\lambda_i g_i|,\
\max(0, \max_i g_i),\ \max(0, -\min_i \tilde\lambda_i))$: the projected gradient of the
Lagrangian on the box, complementarity, primal feasibility and the multiplier signs. Because
$J$ is divided by $|J_{ref}|$, $x$ spans the box and $g$ is relative, all four are
dimensionless: a projected gradient of $10^{-5}$ means that moving a free variable across its
whole box changes $J$ by at most $10^{-5} |J_{ref}|$ to first order. `converged` is $r \le$
`tol` (default $10^{-5}$); the runs stop on it, not on a step count.

**Active set.** A variable is at a bound when $x_i \le 10^{-9}$ or $x_i \ge 1 - 10^{-9}$; a
constraint (bound, operating point) is active when $\tilde\lambda_i > 0$ or
$g_i \ge -10\,$`tol`.

**Derivatives.** Every evaluation returns $J$, $g$ and two gradients: the merit's,
$\nabla_v L = (s/|J_{ref}|)\nabla_v J + \sum_i \tilde\lambda_i \nabla_v g_i$, and the
objective's own (the sensitivity reported). With up to `FORWARD_MAX_VARIABLES` (8) design
variables they come from forward mode, the Jacobian of $(J, g)$ by one tangent per variable
(`jax.jacfwd`), combined with the weights outside it; above, from reverse mode, two pull-backs
of one forward pass. Both equal to round-off; forward mode skips the transposed program, so it
compiles in 63-80 % of the time (measured, 2 CPU cores: the paper wing's merit 8.3 -> 5.3 s,
the rotor strip's 16.6 -> 12.5 s, the resonant rod's 11.1 -> 8.8 s, the rotor with 6 stations
14.6 -> 10.0 s), while an evaluation costs 0.65-1.25x reverse mode's (paper 1.11 -> 0.72 ms,
rotor 29.0 -> 29.9 ms, rod, 2 variables, 20.4 -> 25.7 ms, rotor with 6 stations 27.9 -> 32.9
ms): for the tens to hundreds of evaluations of a study, the compile is the larger cost.
The forward-mode program is the problem's program of the outputs (`DesignProblem.outputs`:
the objective's and the constraints' values at each operating point and their Jacobians),
and the mean over the points, the normalised violations and the weights are applied to its
rows in numpy: the bounds are not compiled in, and `DesignProblem.values` of the same outputs
(a probe before a study) runs the same program (notebook 06's rotor: its probe and its study
compiled 5-6 s less in one process than with two programs).

**Several starts.** `starts = N` runs the start (the config's design or `initial`) and N - 1
Latin-hypercube draws in the box (seeded by `seed`), one after another with the one compiled
function; every local optimum found is reported (`DesignResult.local_optima`: objective, design,
KKT residual, active set, the starts that reached it), and the result is the best feasible
converged one (else the best feasible, else the least infeasible).
"""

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
import scipy.optimize

from .._compile import top_level_jit
from ..errors import InputError, SolveError
from .objectives import Objective
from .problem import FORWARD_MAX_VARIABLES, DesignProblem

METHODS = ("auto", "lbfgsb", "adam")
#: "auto" uses L-BFGS-B up to this many design variables, Adam above
AUTO_LBFGSB_MAX_SIZE = 20
_AT_BOUND = 1e-9
_MU_MAX = 1e8
_STEER = 0.05  # an inner solve ending more infeasible than this (and than it began) is undone
_TRUST0 = 0.25  # initial half-width of the inner solves' trust box (fraction of the box)
_SAME_OPTIMUM = 1e-3  # box fraction: two starts ending closer than this found one optimum


@dataclasses.dataclass
class DesignResult:
    """Outcome of `optimize`.

    - `names`, `values` (final design, SI), `initial` (its start);
    - `objective`, `baseline_objective` (at the config's design; the objective's own units) and
      `improvement` (relative, positive = better);
    - `constraints`: label -> dict(value (per operating point), lower, upper, satisfied (to
      `ctol`), multiplier (per operating point and bound));
    - `converged`: the KKT residual `kkt["residual"]` is at most `tolerance`;
    - `kkt`: `residual` and its parts `projected_gradient`, `complementarity`,
      `feasibility`, `multiplier_sign` (module docstring), and `tolerance`;
    - `active`: the bounds and constraints active at the design (module docstring);
    - `sensitivity`: d objective / d variable at the final design (objective units per SI
      unit), and `relative_sensitivity`, d ln|J| / d ln v;
    - `history`: per evaluation `objective`, `max_violation`, `values`;
    - `method`, `evaluations` (objective-and-gradient evaluations over all starts);
    - `starts`: one dict per start (start, design, objective, KKT residual, converged,
      feasible, active); `local_optima`: the distinct designs they reached, best first.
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
    kkt: dict = dataclasses.field(default_factory=dict)
    active: list = dataclasses.field(default_factory=list)
    method: str = "lbfgsb"
    evaluations: int = 0
    starts: list = dataclasses.field(default_factory=list)
    local_optima: list = dataclasses.field(default_factory=list)
    objective_note: str = ""

    @property
    def feasible(self) -> bool:
        return all(c["satisfied"] for c in self.constraints.values())

    @property
    def tolerance(self) -> float:
        return self.kkt.get("tolerance", math.nan)

    def wing(self):
        """The optimal `Wing`."""
        return self.problem.wing(jnp.asarray(self.values))

    def summary(self) -> dict:
        """A JSON-ready summary."""
        out = {
            "objective": self.objective_label,
            "baseline": self.baseline_objective, "optimum": self.objective,
            "improvement": self.improvement, "feasible": self.feasible,
            "converged": self.converged, "kkt": dict(self.kkt), "active": list(self.active),
            "method": self.method, "steps": len(self.history["objective"]),
            "evaluations": self.evaluations, "seconds": self.seconds,
            "variables": {n: {"initial": float(a), "optimum": float(b), "sensitivity": float(s),
                              "relative_sensitivity": float(r)}
                          for n, a, b, s, r in zip(self.names, self.initial, self.values,
                                                   self.sensitivity,
                                                   self.relative_sensitivity, strict=True)},
            "constraints": {k: {"value": [float(x) for x in v["value"]], "lower": v["lower"],
                                "upper": v["upper"], "satisfied": v["satisfied"],
                                "multiplier": [float(x) for x in v["multiplier"]]}
                            for k, v in self.constraints.items()},
        }
        if self.objective_note:
            out["objective_note"] = self.objective_note
        if len(self.starts) > 1:
            out["starts"] = [_jsonable(s) for s in self.starts]
            out["local_optima"] = [_jsonable(o) for o in self.local_optima]
        return out


def _jsonable(d: dict) -> dict:
    return {k: (np.asarray(v).tolist() if isinstance(v, np.ndarray) else v) for k, v in d.items()}


def optimize(problem: DesignProblem, objective: Objective, constraints=(), *,
             method: str = "auto", optimizer=None, steps: int | None = None,
             learning_rate: float = 0.1, penalty: float = 100.0, inner: int = 10,
             multiplier_updates: bool = True, tol: float = 1e-5, ctol: float = 1e-3,
             starts: int = 1, seed: int = 0, progress: bool = True,
             initial=None) -> DesignResult:
    """Minimise (or maximise) `objective` over the design variables of `problem` subject to
    `constraints` (module docstring: augmented Lagrangian, inner solvers, KKT residual).

    **Arguments:**

    - `method`: `"auto"` (L-BFGS-B up to 20 variables, else Adam), `"lbfgsb"` or `"adam"`.
    - `optimizer`: an optax `GradientTransformation` on the unconstrained variables (Adam's
      loop; default `optax.adam(learning_rate)` with a cosine decay to 1 % over `steps`).
    - `steps`: L-BFGS-B: evaluations budget per start (default 500); Adam: gradient steps
      (default 100). `penalty`: the initial $\\mu$; `inner`: Adam steps between multiplier
      updates; `multiplier_updates=False`: a quadratic penalty (L-BFGS-B then raises $\\mu$).
    - `tol`: KKT tolerance (`converged` means residual <= `tol`); `ctol`: the violation up to
      which a constraint counts as satisfied.
    - `starts`, `seed`: the start and `starts - 1` Latin-hypercube starts in the box.
    - `progress`: lines on stderr; `initial`: the start (SI), default the config's wing.

    One compiled value-and-gradient function serves every step and start.
    """
    if method not in METHODS:
        raise InputError(f"optimizer method must be one of {', '.join(METHODS)}, got {method!r}")
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int)
                              or steps < 1):
        raise InputError(f"optimizer steps must be a positive integer, got {steps!r}")
    if penalty <= 0 or inner < 1:
        raise InputError("optimizer penalty must be positive and inner at least 1")
    if not (tol > 0 and math.isfinite(tol)):
        raise InputError(f"optimizer tolerance must be a positive number, got {tol!r}")
    if isinstance(starts, bool) or not isinstance(starts, int) or starts < 1:
        raise InputError(f"design starts must be a positive integer, got {starts!r}")
    param = problem.parametrisation
    if method == "auto":
        method = "adam" if optimizer is not None or param.size > AUTO_LBFGSB_MAX_SIZE \
            else "lbfgsb"
    if steps is None:
        steps = 500 if method == "lbfgsb" else 100
    constraints = tuple(constraints)
    lo, hi = (np.asarray(b, dtype=float) for b in param.bounds())
    base = problem.initial()
    v0 = base if initial is None else np.asarray(initial, dtype=float)
    if v0.shape != (param.size,):
        raise InputError(f"initial design must have {param.size} values, got {v0.shape}")
    if np.any(v0 < lo) or np.any(v0 > hi):
        raise InputError(f"initial design {v0.tolist()} is outside the bounds "
                         f"[{lo.tolist()}, {hi.tolist()}]")
    sign = -1.0 if objective.sense == "maximize" else 1.0
    t0 = time.perf_counter()
    evaluate = _compiled_merit(problem, objective, constraints, sign)
    n_g = sum(len(c.bounds) * len(problem.kinematics) for c in constraints)
    lam0 = jnp.zeros(n_g)
    J_ref = float(evaluate(jnp.asarray(base), lam0, jnp.asarray(1.0), jnp.asarray(1.0))[0])
    if not math.isfinite(J_ref):
        raise InputError("the objective is not finite at the initial design")
    scale = max(abs(J_ref), 1e-30)
    run = _Run(evaluate, lo, hi, scale, sign, n_g, tol, progress, objective.name)
    x_starts = [(v0 - lo) / (hi - lo)] + list(_latin_hypercube(starts - 1, param.size, seed))
    outcomes = []
    for k, x_start in enumerate(x_starts):
        if progress and starts > 1:
            print(f"design start {k + 1}/{starts}: {np.asarray(lo + (hi - lo) * x_start)}",
                  file=sys.stderr, flush=True)
        if method == "lbfgsb":
            p = _lbfgsb(run, x_start, penalty, steps, multiplier_updates)
        else:
            opt = optimizer or optax.adam(
                optax.cosine_decay_schedule(learning_rate, steps, alpha=0.01))
            p = _adam(run, opt, x_start, penalty, steps, inner, multiplier_updates)
        outcomes.append(_outcome(run, p, x_start, constraints, problem, ctol))
    best = _best(outcomes, sign)
    result = _result(problem, objective, constraints, run, outcomes, best, J_ref, sign, ctol,
                     method, t0)
    if progress:
        print(f"design: {objective.name} {J_ref:.6g} -> {result.objective:.6g} "
              f"({100 * result.improvement:+.1f} %), "
              f"{'feasible' if result.feasible else 'CONSTRAINTS VIOLATED'}, "
              f"{'converged' if result.converged else 'NOT CONVERGED'} (KKT residual "
              f"{result.kkt['residual']:.2e}, tolerance {tol:g}), {result.evaluations} "
              f"evaluations, {result.seconds:.1f} s", file=sys.stderr, flush=True)
    return result


def _compiled_merit(problem, objective, constraints, sign):
    """One function that serves every step: J, g, the gradient of the merit function (weights
    sign/|J_ref| on J and dM/dg = max(0, lam + mu g) on g) and the objective's own gradient
    (the sensitivity). With up to `FORWARD_MAX_VARIABLES` variables, the problem's compiled
    program of the outputs and their forward-mode Jacobian (`DesignProblem.outputs`, the one
    `DesignProblem.values` runs: a probe of the same outputs before the study compiles it),
    weighted in numpy (`_tangents`); else one compiled function of two pull-backs of one
    forward pass, kept on the problem, so further runs with the same objective and
    constraints reuse it."""
    if problem.parametrisation.size <= FORWARD_MAX_VARIABLES:
        return _tangents(problem, objective, constraints, sign)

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
        cache[key] = (top_level_jit(_pullbacks(raw, sign)), objective, constraints)
    return cache[key][0]


def _tangents(problem, objective, constraints, sign):
    """`_pullbacks`' function by forward mode: the outputs' values and Jacobians from the
    problem's compiled program (`DesignProblem.outputs`, one tangent per design variable),
    the objective's mean over the operating points, the constraints' normalised violations
    and the merit's weights on their rows in numpy (module docstring, "Derivatives"). The
    bounds are not compiled in: studies with other bounds on the same outputs reuse the
    program."""
    fns = (objective.fn, *(c.fn for c in constraints))

    def evaluate(values, lam, mu, scale):
        vals, jacs = problem.outputs(values, *fns)
        vals = tuple(np.asarray(v) for v in vals)
        J, dJ = objective.reduce(vals[0]), objective.reduce_jacobian(jacs[0])
        rows = [c.violation_rows(v, d) for c, v, d in zip(constraints, vals[1:], jacs[1:],
                                                          strict=True)]
        n = dJ.shape[-1]
        g = np.concatenate([r[0] for r in rows]) if rows else np.zeros(0)
        dg = np.concatenate([r[1] for r in rows]) if rows else np.zeros((0, n))
        w = np.maximum(0.0, np.asarray(lam) + float(mu) * g)
        return J, g, vals[1:], sign / float(scale) * dJ + w @ dg, dJ
    return evaluate


def _pullbacks(raw, sign):
    def evaluate(values, lam, mu, scale):
        (J, g, vals), pullback = jax.vjp(raw, values)
        zero_vals = jax.tree.map(jnp.zeros_like, vals)
        w = jnp.maximum(0.0, lam + mu * g)
        (g_merit,) = pullback((sign / scale, w, zero_vals))
        (g_obj,) = pullback((jnp.ones_like(J), jnp.zeros_like(g), zero_vals))
        return J, g, vals, g_merit, g_obj
    return evaluate


@dataclasses.dataclass
class _Point:
    """One evaluation at the box-scaled design `x` with multipliers `lam` and penalty `mu`."""

    x: np.ndarray
    J: float
    g: np.ndarray
    vals: tuple
    merit: float
    grad: np.ndarray  # d merit / dx = d L(x, lam_tilde) / dx
    grad_J: np.ndarray  # d J / dv (SI)
    lam_tilde: np.ndarray


class _Run:
    """The scaled problem of one `optimize` call: evaluations (counted, recorded) and the KKT
    residual (module docstring)."""

    def __init__(self, evaluate, lo, hi, scale, sign, n_g, tol, progress, name):
        self.evaluate, self.lo, self.hi, self.width = evaluate, lo, hi, hi - lo
        self.scale, self.sign, self.n_g, self.tol = scale, sign, n_g, tol
        self.progress, self.name = progress, name
        self.evaluations = 0
        self.failed = 0  # line-search trials where the solve failed (treated as uphill)
        self.history = {"objective": [], "max_violation": [], "values": []}

    def at(self, x, lam, mu, *, may_fail=False) -> _Point | None:
        x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
        v = self.lo + self.width * x
        J, g, vals, g_merit, g_obj = self.evaluate(jnp.asarray(v), jnp.asarray(lam),
                                                   jnp.asarray(mu), jnp.asarray(self.scale))
        J, g = float(J), np.asarray(g, dtype=float)
        g_merit = np.asarray(g_merit, dtype=float)
        self.evaluations += 1
        if not (math.isfinite(J) and np.all(np.isfinite(g)) and np.all(np.isfinite(g_merit))):
            self.failed += 1
            if may_fail:
                return None
            raise SolveError(f"design evaluation {self.evaluations}: non-finite objective or "
                             f"gradient at {v.tolist()} (the solve failed at this design; "
                             "narrow the bounds)")
        lam_t = np.maximum(0.0, lam + mu * g)
        merit = self.sign * J / self.scale + float(np.sum(lam_t**2 - lam**2)) / (2 * mu)
        self.history["objective"].append(J)
        self.history["max_violation"].append(float(np.max(g)) if g.size else 0.0)
        self.history["values"].append(v)
        return _Point(x, J, g, vals, merit, g_merit * self.width, np.asarray(g_obj), lam_t)

    def kkt(self, p: _Point) -> dict:
        pg = float(np.max(np.abs(np.clip(p.x - p.grad, 0.0, 1.0) - p.x))) if p.x.size else 0.0
        lam, g = p.lam_tilde, p.g
        parts = {
            "projected_gradient": pg,
            "complementarity": float(np.max(np.abs(lam * g))) if g.size else 0.0,
            "feasibility": float(max(0.0, np.max(g))) if g.size else 0.0,
            "multiplier_sign": float(max(0.0, -np.min(lam))) if g.size else 0.0,
        }
        return {"residual": max(parts.values()), **parts, "tolerance": self.tol}

    def report(self, what, p, kkt):
        if self.progress:
            print(f"design {what}: {self.name} = {p.J:.6g}, worst violation "
                  f"{self.history['max_violation'][-1]:+.2e}, KKT residual {kkt['residual']:.2e}"
                  f" ({self.evaluations} evaluations)", file=sys.stderr, flush=True)


def _lbfgsb(run: _Run, x, penalty, budget, multiplier_updates):
    """Augmented Lagrangian with L-BFGS-B inner solves on the unit box (module docstring);
    returns the last outer iteration's `_Point`."""
    lam = np.zeros(run.n_g)
    mu = float(penalty)
    start = run.evaluations
    prev_feas, prev_kkt, last, p, stalled = math.inf, math.inf, None, None, 0
    radius = _TRUST0
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    for outer in range(100):
        left = budget - (run.evaluations - start)
        if left < 1:
            return p if p is not None else run.at(x, lam, mu)
        cache = {}
        # inexact inner solves while the multipliers are far off: the projected-gradient
        # tolerance follows the last KKT residual down to tol / 10
        gtol = max(0.1 * run.tol, min(1e-3, 0.1 * prev_kkt))

        def fun(x, lam=lam, mu=mu, cache=cache):
            p = run.at(x, lam, mu, may_fail=bool(cache))
            if p is None:
                # the solve failed at this trial design: a large finite value sends the line
                # search back (L-BFGS-B stops at once on an infinite one)
                worst = max(q.merit for q in cache.values())
                return worst + 100.0 * (1.0 + abs(worst)), np.zeros_like(x)
            cache[np.asarray(x).tobytes()] = p
            return p.merit, p.grad

        # a box trust region around the inner solve: it keeps a line search from leaping
        # across the whole box into another basin (or a region where the solve fails);
        # doubled each time the inner solution stops on it
        trust = list(zip(np.maximum(0.0, x - radius), np.minimum(1.0, x + radius), strict=True))
        x_prev = x
        res = scipy.optimize.minimize(
            fun, x, jac=True, method="L-BFGS-B", bounds=trust,
            options={"maxfun": left, "maxiter": left, "gtol": gtol, "ftol": 1e-15,
                     "maxcor": 20})
        x = np.clip(res.x, 0.0, 1.0)
        p = cache.get(x.tobytes()) or run.at(x, lam, mu)
        p_before = cache.get(x_prev.tobytes()) or run.at(x_prev, lam, mu)
        feas_before = run.kkt(p_before)["feasibility"]
        edge = [(a > 0.0 and xi <= a) or (b < 1.0 and xi >= b)
                for xi, (a, b) in zip(x, trust, strict=True)]
        on_edge = any(edge) and np.max(np.abs(x - x_prev)) >= 0.999 * radius
        if on_edge:
            radius = min(1.0, 2.0 * radius)
        kkt = run.kkt(p)
        run.report(f"outer iteration {outer + 1}", p, kkt)
        if kkt["residual"] <= run.tol:
            break
        feas, prev_kkt = kkt["feasibility"], kkt["residual"]
        if feas > max(_STEER, 2.0 * feas_before) and mu < _MU_MAX:
            # steering: the inner solve traded the constraints for the objective (the merit
            # was not bounded below at this penalty): go back and raise the penalty
            x, p, mu = x_prev, p_before, min(10.0 * mu, _MU_MAX)
            continue
        if multiplier_updates:
            lam = p.lam_tilde
        if feas > run.tol and (feas > 0.25 * prev_feas or not multiplier_updates):
            mu = min(10.0 * mu, _MU_MAX)
        # no move while the violation does not fall: a locally infeasible point (e.g. a
        # corner of the box against the constraint), which more penalty will not change
        moved = last is None or float(np.max(np.abs(x - last[0]))) > 1e-12
        stalled = 0 if moved or feas < 0.99 * prev_feas else stalled + 1
        prev_feas = feas
        if stalled >= 3 or (not moved and not on_edge and np.array_equal(lam, last[1])
                            and mu == last[2]):
            break
        last = (x.copy(), lam.copy(), mu)
    return p


def _adam(run: _Run, optimizer, x, penalty, steps, inner, multiplier_updates):
    """The optax loop on $\\xi = \\mathrm{logit}(x)$ with the multiplier and penalty updates
    every `inner` steps; it stops early when the KKT residual is under the tolerance.
    Returns the `_Point` of the last step taken."""
    lam = np.zeros(run.n_g)
    mu = float(penalty)
    xi = jnp.asarray(np.log(np.clip(x, 0.02, 0.98) / (1 - np.clip(x, 0.02, 0.98))))

    @eqx.filter_jit
    def update(xi, state, grad_x):
        # chain rule through x = sigmoid(xi); optax mixes int step counters with floats, so
        # trace it under standard promotion
        s = jax.nn.sigmoid(xi)
        grad = grad_x * s * (1 - s)
        with jax.numpy_dtype_promotion("standard"):
            updates, state = optimizer.update(grad, state, xi)
            new = optax.apply_updates(xi, updates)
        return new, state

    with jax.numpy_dtype_promotion("standard"):
        state = optimizer.init(xi)
    report = max(1, steps // 10)
    prev_violation = math.inf
    for k in range(steps):
        p = run.at(np.asarray(jax.nn.sigmoid(xi)), lam, mu)
        if k == steps - 1:
            break  # the design evaluated last is the result
        xi, state = update(xi, state, jnp.asarray(p.grad))
        if run.progress and (k % report == 0 or k == steps - 1):
            run.report(f"step {k + 1}/{steps}", p, run.kkt(p))
        if (k + 1) % inner == 0:
            if run.kkt(p)["residual"] <= run.tol:
                break
            worst = run.history["max_violation"][-1]
            if multiplier_updates and p.g.size:
                lam = p.lam_tilde
                if worst > run.tol and worst > 0.25 * prev_violation:
                    mu = min(2.0 * mu, 1e6)  # not falling fast enough: stiffen
                prev_violation = worst
    return p


def _latin_hypercube(n, d, seed):
    """`n` points in [0, 1]^d, one in each of the n strata of every coordinate."""
    rng = np.random.default_rng(seed)
    if n < 1:
        return np.zeros((0, d))
    u = (np.argsort(rng.random((d, n)), axis=1).T + rng.random((n, d))) / n
    return u


def _outcome(run, p, x_start, constraints, problem, ctol) -> dict:
    """The design reached from one start: KKT residual, active set, feasibility."""
    kkt = run.kkt(p)
    active = [f"{n} at {'lower' if xi <= _AT_BOUND else 'upper'} bound"
              for n, xi in zip(problem.names, p.x, strict=True)
              if xi <= _AT_BOUND or xi >= 1 - _AT_BOUND]
    labels = _constraint_rows(constraints, len(problem.kinematics))
    active += [lab for lab, li, gi in zip(labels, p.lam_tilde, p.g, strict=True)
               if li > 0 or gi >= -10 * run.tol]
    feasible = not p.g.size or bool(np.max(p.g) <= ctol)
    return {"point": p, "kkt": kkt, "active": active, "feasible": feasible,
            "converged": kkt["residual"] <= run.tol, "start": run.lo + run.width * x_start}


def _constraint_rows(constraints, n_points):
    """One label per entry of g: per constraint, each bound at each operating point."""
    rows = []
    for c in constraints:
        for which, b in (("lower", c.lower), ("upper", c.upper)):
            if b is None:
                continue
            for i in range(n_points):
                at = f" at operating point {i + 1}" if n_points > 1 else ""
                rows.append(f"{c.label()} ({which} bound{at})")
    return rows


def _best(outcomes, sign) -> int:
    """The best feasible converged start, else the best feasible, else the least infeasible."""
    def key(i):
        o = outcomes[i]
        p = o["point"]
        worst = float(np.max(p.g)) if p.g.size else 0.0
        return (not o["feasible"], not o["converged"], 0.0 if o["feasible"] else worst,
                sign * p.J)

    return min(range(len(outcomes)), key=key)


def _result(problem, objective, constraints, run, outcomes, best, J_ref, sign, ctol, method,
            t0) -> DesignResult:
    """The `DesignResult` at the best start's design: constraint values and multipliers,
    sensitivities, KKT residual, active set, history, every start and local optimum."""
    param = problem.parametrisation
    o = outcomes[best]
    p = o["point"]
    v_final = run.lo + run.width * p.x
    cons, k = {}, 0
    n_pts = len(problem.kinematics)
    for c, val in zip(constraints, p.vals, strict=True):
        n = len(c.bounds) * n_pts
        ok = bool(np.all(np.asarray(c.violations_of(val)) <= ctol))
        cons[c.label()] = {"value": np.asarray(val), "lower": c.lower, "upper": c.upper,
                           "satisfied": ok, "multiplier": p.lam_tilde[k:k + n]}
        k += n
    sens = p.grad_J
    starts = [{"start": oc["start"], "values": run.lo + run.width * oc["point"].x,
               "objective": oc["point"].J, "kkt_residual": oc["kkt"]["residual"],
               "converged": oc["converged"], "feasible": oc["feasible"],
               "active": oc["active"]} for oc in outcomes]
    optima = []
    for i, oc in enumerate(outcomes):
        for opt in optima:
            if np.max(np.abs(oc["point"].x - opt["_x"])) < _SAME_OPTIMUM:
                opt["starts"].append(i)
                break
        else:
            optima.append({"_x": oc["point"].x, "values": starts[i]["values"],
                           "objective": oc["point"].J, "kkt_residual": oc["kkt"]["residual"],
                           "converged": oc["converged"], "feasible": oc["feasible"],
                           "active": oc["active"], "starts": [i]})
    for opt in optima:
        del opt["_x"]
    optima.sort(key=lambda d: (not d["feasible"], sign * d["objective"]))
    J = p.J
    return DesignResult(
        names=param.names, values=v_final, initial=np.asarray(o["start"]), objective=J,
        baseline_objective=J_ref, improvement=sign * (J_ref - J) / run.scale, constraints=cons,
        sensitivity=sens, relative_sensitivity=sens * v_final / (abs(J) if J else 1.0),
        history={k: np.asarray(v) for k, v in run.history.items()}, converged=o["converged"],
        problem=problem, objective_label=objective.label(),
        seconds=time.perf_counter() - t0, kkt=o["kkt"], active=o["active"], method=method,
        evaluations=run.evaluations, starts=starts, local_optima=optima,
        objective_note=getattr(objective, "note", ""))
