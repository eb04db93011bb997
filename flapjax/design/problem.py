"""The design problem: a parametrised wing rebuilt into models at its operating points."""

from __future__ import annotations

import contextlib
import copy

import jax
import jax.numpy as jnp
import numpy as np

from .._compile import top_level, top_level_jit
from ..config import build_aero, build_kinematics, build_modes, build_wing, validate
from ..errors import InputError
from ..model import FlappingWing
from ..outputs import Case
from ..solve import steady_state
from .objectives import output_key
from .parametrisation import _on_stations

#: up to this many design variables the design's derivatives come from forward mode, one
#: tangent per variable (`DesignProblem.outputs`; `optimizer` module docstring, "Derivatives")
FORWARD_MAX_VARIABLES = 8


class Evaluation:
    """Everything an output may need at one design: `values` (the design variables),
    `wing`, `modes`, `models` (one `FlappingWing` per operating point) and, computed on first
    use, `solutions` (their steady states) and `series` (their loads over the period).
    `cases` holds one `flapjax.outputs.Case` per operating point, what registry outputs read."""

    def __init__(self, problem, values):
        self.problem = problem
        self.values = values
        self.wing = problem.wing(values)
        self.modes = problem.modes_of(self.wing)
        self.models = [problem.parametrisation.apply_model(problem.model_of(self.modes, kin),
                                                           values)
                       for kin in problem.kinematics]
        self._sol = None
        self.cases = [Case(m, wing=self.wing, solve=lambda i=i: self.solutions[i])
                      for i, m in enumerate(self.models)]

    @property
    def solutions(self):
        if self._sol is None:
            self._sol = [steady_state(m, throw=False, **self.problem.solver)
                         for m in self.models]
        return self._sol

    @property
    def series(self):
        return [c.series for c in self.cases]


def _concrete_eval():
    """`jax.ensure_compile_time_eval()` inside a trace (the base modes must be concrete), and
    nothing at the top level, where they are: under it, every constant that the jitted beam
    or plate core builds while it is traced is evaluated eagerly, one small compile each (the
    paper wing's problem took 5.4 s, 2.2 s of it tracing the beam core)."""
    return contextlib.nullcontext() if top_level() else jax.ensure_compile_time_eval()


class DesignProblem:
    """The wing of a config and how to rebuild its model at a design.

    **Arguments:** `cfg` (a validated config dict with `[modes] source = "beam"` or `"plate"`
    (finite elements, differentiable in every station value); measured
    natural frequencies in `[modes]` are dropped, as they would hide the design's effect),
    `parametrisation` (a `Spanwise`, or a `ModelLeaf`: then any modes source),
    `operating_points` (a list of dicts with `frequency_hz` and/or `amplitude_deg` overriding
    `[kinematics]`; default: the config's own point), and
    `steps_per_period` for the periodic solves (default: the config's `[solver]` or 128).
    """

    def __init__(self, cfg, parametrisation, operating_points=None, steps_per_period=None):


        cfg = copy.deepcopy(cfg)
        cfg.get("modes", {}).pop("natural_frequency_hz", None)
        validate(cfg)
        source = cfg["modes"].get("source", "cantilever")
        if parametrisation.rebuilds_wing and source not in ("beam", "plate"):
            raise InputError("design needs [modes] source = \"beam\" or \"plate\" (the modes "
                              "must follow the section properties)")
        self.cfg = cfg
        self.parametrisation = parametrisation
        wing = build_wing(cfg)
        stations = parametrisation.stations or (0.0, 1.0)
        self.base_wing = _on_stations(wing, stations) if parametrisation.rebuilds_wing else wing
        with _concrete_eval():  # the base modes, built once (1-2.5 s)
            base_modes = self.modes_of(self.base_wing)
        self._quadrature_y = np.asarray(base_modes.y)
        points = operating_points or [{}]
        self.operating_points = []
        self.kinematics = []
        for p in points:
            bad = set(p) - {"frequency_hz", "amplitude_deg"}
            if bad:
                raise InputError(f"operating point: unknown key {sorted(bad)[0]!r} "
                                  "(known: frequency_hz, amplitude_deg)")
            k = {**cfg["kinematics"], **p}
            self.operating_points.append({"frequency_hz": k["frequency_hz"],
                                          "amplitude_deg": k["amplitude_deg"]})
            self.kinematics.append(build_kinematics(k))
        self.aero = build_aero(cfg)
        with _concrete_eval():
            self.base_model = self.model_of(base_modes, self.kinematics[0])
        parametrisation.check(self.base_wing, self.base_model)  # the variable exists
        steps = steps_per_period or cfg.get("solver", {}).get("steps_per_period")
        self.solver = {"steps_per_period": int(steps)} if steps else {}

    @property
    def names(self):
        return self.parametrisation.names

    @property
    def quadrature_y(self) -> np.ndarray:
        """Spanwise positions [m] of the modes' area quadrature (the same at every design)."""
        return self._quadrature_y

    def initial(self):
        return self.parametrisation.initial(self.base_wing, self.base_model)

    def wing(self, values):
        return self.parametrisation.apply(self.base_wing, values)

    def modes_of(self, wing):

        return build_modes(self.cfg, wing)

    def model_of(self, modes, kinematics):

        return FlappingWing(modes=modes, kinematics=kinematics, aero=self.aero)

    def evaluate(self, values) -> Evaluation:
        return Evaluation(self, jnp.asarray(values, dtype=jnp.float64))

    def values(self, values, *objectives) -> tuple:
        """The values of `objectives` (`Objective`s) at the design `values` (SI, as
        `initial()`), as a tuple of scalar arrays: `Objective.value(evaluate(values))`,
        from the problem's compiled program of these outputs (`outputs`): with up to
        `FORWARD_MAX_VARIABLES` design variables the program `optimize` runs for an
        objective and constraints on the same outputs (in any order), so a probe before a
        study does not compile twice."""
        if not objectives:
            raise InputError("DesignProblem.values needs at least one Objective")
        per_point, _ = self.outputs(values, *(o.fn for o in objectives))
        return tuple(jnp.mean(v) for v in per_point)  # `Objective.value`: the mean

    def outputs(self, values, *fns) -> tuple:
        """(values, Jacobians) of the output functions `fns` (`Evaluation` -> one value per
        operating point, as `Objective.fn` and `Constraint.fn`) at the design `values`: a
        tuple of (P,) arrays, and with up to `FORWARD_MAX_VARIABLES` design variables a
        tuple of their (P, n) Jacobians by forward mode (one tangent per variable), else
        None. Compiled once per set of outputs (identified by registry name and options,
        `objectives.output_key`) and kept on the problem: every later call at other designs,
        from `values` or from `optimize`, reuses it (a top-level compile,
        `flapjax._compile.top_level_jit`)."""
        key = tuple(output_key(f) for f in fns)
        cache = self.__dict__.setdefault("_programs", {})
        if key not in cache:  # the functions are kept with it, so their ids stay theirs
            def per_point(v):
                ev = self.evaluate(v)  # one evaluation (one solve) for all of them
                return tuple(jnp.atleast_1d(f(ev)) for f in fns)

            if self.parametrisation.size <= FORWARD_MAX_VARIABLES:
                def program(v):
                    jac, out = jax.jacfwd(lambda v: (per_point(v),) * 2, has_aux=True)(v)
                    return out, jac
            else:
                def program(v):
                    return per_point(v), None
            cache[key] = (top_level_jit(program), fns)
        return cache[key][0](jnp.asarray(values, dtype=jnp.float64))
