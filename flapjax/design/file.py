"""Design files (TOML): variable, operating points, objective, constraints, optimiser; and the
optimised design written back as a plain config (`design_config`)."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import optax

from .. import limits
from ..config import apply_set, validate
from ..errors import InputError
from ..params import lookup
from .objectives import Constraint, Objective
from .parametrisation import ModelLeaf, Spanwise
from .problem import DesignProblem

DESIGN_KEYS = {
    "design": {"variable", "stations", "lower", "upper", "start", "starts", "seed"},
    "objective": None,  # output name, sense, and the output's options
    "constraints": None,
    "operating_points": {"frequency_hz", "amplitude_deg"},
    "optimizer": {"name", "learning_rate", "steps", "penalty", "inner", "steps_per_period",
                  "tolerance"},
}
_OPTIMIZERS = {"adam": optax.adam, "sgd": optax.sgd, "adamw": optax.adamw}
_METHODS = ("auto", "lbfgsb")  # the optax ones above run Adam's loop


def load_design(source, cfg) -> tuple[DesignProblem, Objective, list, dict]:
    """Parse a design file (TOML path or dict) for the config `cfg`: returns the problem,
    objective, constraints and keyword arguments for `optimize`. Layout::

        [design]          variable = "wing.thickness" | "wing.layers.NAME.thickness" | ...
                          (spanwise; `wing.` may be left out), or a model parameter such as
                          "aero.C" or "kinematics.frequency_hz" (`flapjax.params`),
                          stations = [0, 0.5, 1] (spanwise only; omit for one uniform value),
                          lower, upper (units of the variable's name: SI for the wing, Hz
                          for `kinematics.frequency_hz`; a number or one per station),
                          start (the first start, same units; default the config's own
                          values), starts = N (that start and N - 1 Latin-hypercube starts
                          in the bounds; every local optimum is reported), seed (of the
                          draws, default 0)
        [objective]       output = NAME (see OUTPUTS), sense = "minimize" | "maximize",
                          and the output's options (sensor, order, mode, axis, frame, y)
        [[constraints]]   output = NAME, lower and/or upper, options
        [[operating_points]]  frequency_hz, amplitude_deg (robust design: the objective is
                          averaged over them, the constraints hold at each)
        [optimizer]       name = "auto" (default: "lbfgsb" up to 20 variables, else
                          "adam") | "lbfgsb" | "adam" | "sgd" | "adamw", tolerance (of the
                          KKT residual, default 1e-5), steps (L-BFGS-B: evaluations budget per
                          start, default 500; optax: steps, default 100), penalty, inner and
                          learning_rate (optax only), steps_per_period
    """
    if isinstance(source, dict):
        d = source
    else:
        path = Path(source)
        if not path.is_file():
            raise InputError(f"design file not found: {path}")
        try:
            d = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as e:
            raise InputError(f"design file {path}: {e}") from None
        except UnicodeDecodeError:
            raise InputError(f"design file {path}: not a UTF-8 text file") from None
    for section in d:
        if section not in DESIGN_KEYS:
            raise InputError(f"unknown design section {section!r} (known: "
                              f"{', '.join(DESIGN_KEYS)})")
    for section in ("design", "objective"):
        if section not in d:
            raise InputError(f"design file needs a [{section}] table")
    des = d["design"]
    bad = set(des) - DESIGN_KEYS["design"]
    if bad:
        raise InputError(f"unknown design key design.{sorted(bad)[0]} (known: "
                          f"{', '.join(sorted(DESIGN_KEYS['design']))})")
    for key in ("variable", "lower", "upper"):
        if key not in des:
            raise InputError(f"missing design key design.{key}")
    param = _variable(des, d.get("operating_points"))
    opt = dict(d.get("optimizer", {}))
    bad = set(opt) - DESIGN_KEYS["optimizer"]
    if bad:
        raise InputError(f"unknown design key optimizer.{sorted(bad)[0]} (known: "
                          f"{', '.join(sorted(DESIGN_KEYS['optimizer']))})")
    _check_optimizer(opt)
    kwargs = _starts(des, param)
    points = d.get("operating_points")
    problem = DesignProblem(cfg, param, operating_points=points,
                            steps_per_period=opt.pop("steps_per_period", None))
    obj = dict(d["objective"])
    if "output" not in obj:
        raise InputError("missing design key objective.output")
    objective = Objective(obj.pop("output"), obj.pop("sense", "minimize"), **obj)
    constraints = []
    for i, c in enumerate(d.get("constraints", [])):
        c = dict(c)
        if "output" not in c:
            raise InputError(f"missing design key constraints[{i}].output")
        constraints.append(Constraint(c.pop("output"), c.pop("lower", None),
                                      c.pop("upper", None), **c))
    name = opt.pop("name", "auto")
    if name not in _METHODS + tuple(_OPTIMIZERS):
        raise InputError(f"optimizer.name must be one of "
                          f"{', '.join(_METHODS + tuple(_OPTIMIZERS))}, got {name!r}")
    lr = float(opt.pop("learning_rate", 0.1))
    if "tolerance" in opt:
        kwargs["tol"] = float(opt.pop("tolerance"))
    if name in _OPTIMIZERS:
        steps = int(opt.pop("steps", 100))
        kwargs["optimizer"] = _OPTIMIZERS[name](
            optax.cosine_decay_schedule(lr, steps, alpha=0.01))
        kwargs.update(method="adam", steps=steps)
    else:
        kwargs["method"] = name
        if "steps" in opt:
            kwargs["steps"] = int(opt.pop("steps"))
    kwargs.update(opt)
    return problem, objective, constraints, kwargs


def _starts(des, param) -> dict:
    """`initial`, `starts` and `seed` for `optimize` from design.start / starts / seed."""
    out = {}
    for key in ("starts", "seed"):
        v = des.get(key)
        if v is not None:
            low = 1 if key == "starts" else 0
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                kind = "a positive" if key == "starts" else "a non-negative"
                raise InputError(f"design.{key} must be {kind} integer, got {v!r}")
            if key == "starts":
                limits.check("design starts", v, where="design.starts")
            out[key] = v
    start = des.get("start")
    if start is not None:
        vals = start if isinstance(start, list) else [start]
        if not vals or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                               and math.isfinite(v) for v in vals):
            raise InputError(f"design.start must be a number or a list of numbers, got "
                             f"{start!r}")
        v = np.broadcast_to(np.asarray(vals, dtype=float), (param.size,)) \
            if len(vals) in (1, param.size) else None
        if v is None:
            raise InputError(f"design.start must have one value or one per station "
                             f"({param.size}), got {len(vals)}")
        lo, hi = param.bounds()
        bad = np.flatnonzero((v < lo) | (v > hi))
        if bad.size:
            i = int(bad[0])
            raise InputError(f"design.start: {param.names[i]} = {v[i]:g} is outside its "
                              f"bounds [{lo[i]:g}, {hi[i]:g}]")
        out["initial"] = v.copy()
    return out


_MODEL_SECTIONS = ("aero", "kinematics", "modes")


def _check_optimizer(opt: dict) -> None:
    """Types and ranges of the [optimizer] keys, before any model is built."""
    for key in ("steps", "inner", "steps_per_period"):
        v = opt.get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise InputError(f"optimizer.{key} must be a positive integer, got {v!r}")
    for key in ("steps", "inner"):
        if opt.get(key) is not None:
            limits.check("optimizer steps", opt[key], where=f"optimizer.{key}")
    if opt.get("steps_per_period") is not None:
        limits.check("solver.steps_per_period", opt["steps_per_period"],
                     where="optimizer.steps_per_period")
    for key in ("learning_rate", "penalty", "tolerance"):
        v = opt.get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))
                              or not math.isfinite(v) or v <= 0):
            raise InputError(f"optimizer.{key} must be a positive finite number, got {v!r}")


def _stations(des) -> tuple[float, ...] | None:
    s = des.get("stations")
    if s is None:
        return None
    if not isinstance(s, list) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in s):
        raise InputError(f"design.stations must be a list of numbers from 0 to 1, got {s!r}")
    return tuple(float(v) for v in s)


def _variable(des, points):
    """The parametrisation of `[design]`: a `ModelLeaf` for a model parameter, else a
    `Spanwise` wing property."""
    name = des["variable"]
    if not isinstance(name, str):
        raise InputError(f"design.variable must be a string, got {name!r}")
    p = lookup(name)
    if (p is not None and p.path is not None) or name.split(".")[0] in _MODEL_SECTIONS:
        if des.get("stations") is not None:
            raise InputError(f"design.stations: the model parameter {name!r} has one value")
        key = {"kinematics.frequency": "frequency_hz",
               "kinematics.amplitude": "amplitude_deg"}.get(p.path if p else name)
        if key and any(key in pt for pt in points or []):
            raise InputError(f"design variable {name!r} is also set by operating_points.{key}")
        return ModelLeaf(target=name, lower=des["lower"], upper=des["upper"])
    return Spanwise(target=name, stations=_stations(des),
                    lower=des["lower"], upper=des["upper"])


def design_config(result) -> dict:
    """The design of a `DesignResult` as a plain config dict (`flapjax.config.to_toml` writes
    it; every command reads it).

    It is the problem's config with the optimised wing written out station by station (the
    union of the wing's and the design's stations, the density per station, as the design
    evaluated it), or with the optimised model parameter set (`ModelLeaf`), the operating
    point's flapping frequency and amplitude, and the design's `steps_per_period` in
    `[solver]`: `flapjax steady` on it reproduces the design's outputs. With several operating
    points the first one is written."""
    problem = result.problem
    cfg = copy.deepcopy(problem.cfg)
    par = problem.parametrisation
    if par.rebuilds_wing:
        cfg["wing"] = _wing_section(problem.wing(np.asarray(result.values)))
    else:
        cfg = apply_set(cfg, f"{par.target}={float(result.values[0])!r}")
    point = problem.operating_points[0]
    cfg["kinematics"].update(frequency_hz=float(point["frequency_hz"]),
                             amplitude_deg=float(point["amplitude_deg"]))
    if problem.solver:
        cfg.setdefault("solver", {})["steps_per_period"] = problem.solver["steps_per_period"]
    return validate(cfg)


def _number(a):
    a = np.asarray(a, dtype=float)
    return float(a) if a.ndim == 0 else [float(x) for x in a.reshape(-1)]


def _wing_section(wing) -> dict:
    """The `[wing]` table of a `Wing` (each per-station value a list, floats exact)."""
    w = {"span": _number(wing.span), "stations": _number(wing.stations),
         "chord": _number(wing.chord), "thickness": _number(wing.thickness),
         "youngs_modulus": _number(wing.youngs_modulus), "density": _number(wing.density),
         "root_offset": _number(wing.root_offset), "poisson_ratio": _number(wing.poisson_ratio)}
    for key in ("leading_edge", "shear_modulus"):
        if getattr(wing, key) is not None:
            w[key] = _number(getattr(wing, key))
    layers = []
    for la in wing.layers:
        d = {"name": la.name, "thickness": _number(la.thickness),
             "youngs_modulus": _number(la.youngs_modulus), "density": _number(la.density),
             "start": _number(la.start), "end": _number(la.end),
             "poisson_ratio": _number(la.poisson_ratio), "shape": la.shape, "side": la.side}
        for key in ("width", "x", "shear_modulus"):
            if getattr(la, key) is not None:
                d[key] = _number(getattr(la, key))
        layers.append(d)
    if layers:
        w["layers"] = layers
    return w
