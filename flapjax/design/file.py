"""Design files (TOML): variable, operating points, objective, constraints, optimiser."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import optax

from ..errors import InputError
from ..params import lookup
from .objectives import Constraint, Objective
from .parametrisation import ModelLeaf, Spanwise
from .problem import DesignProblem

DESIGN_KEYS = {
    "design": {"variable", "stations", "lower", "upper"},
    "objective": None,  # output name, sense, and the output's options
    "constraints": None,
    "operating_points": {"frequency_hz", "amplitude_deg"},
    "optimizer": {"name", "learning_rate", "steps", "penalty", "inner", "steps_per_period"},
}
_OPTIMIZERS = {"adam": optax.adam, "sgd": optax.sgd, "adamw": optax.adamw}


def load_design(source, cfg) -> tuple[DesignProblem, Objective, list, dict]:
    """Parse a design file (TOML path or dict) for the config `cfg`: returns the problem,
    objective, constraints and keyword arguments for `optimize`. Layout::

        [design]          variable = "wing.thickness" | "wing.layers.NAME.thickness" | ...
                          (spanwise; `wing.` may be left out), or a model parameter such as
                          "aero.C" or "kinematics.frequency_hz" (`flapjax.params`),
                          stations = [0, 0.5, 1] (spanwise only; omit for one uniform value),
                          lower, upper (units of the variable's name: SI for the wing, Hz
                          for `kinematics.frequency_hz`; a number or one per station)
        [objective]       output = NAME (see OUTPUTS), sense = "minimize" | "maximize",
                          and the output's options (sensor, order, mode, axis, frame, y)
        [[constraints]]   output = NAME, lower and/or upper, options
        [[operating_points]]  frequency_hz, amplitude_deg (robust design: the objective is
                          averaged over them, the constraints hold at each)
        [optimizer]       name = "adam" | "sgd" | "adamw", learning_rate, steps, penalty,
                          inner, steps_per_period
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
    kwargs = {}
    name = opt.pop("name", "adam")
    if name not in _OPTIMIZERS:
        raise InputError(f"optimizer.name must be one of {', '.join(_OPTIMIZERS)}, got {name!r}")
    lr = float(opt.pop("learning_rate", 0.1))
    steps = int(opt.pop("steps", 100))
    kwargs["optimizer"] = _OPTIMIZERS[name](optax.cosine_decay_schedule(lr, steps, alpha=0.01))
    kwargs["steps"] = steps
    kwargs.update(opt)
    return problem, objective, constraints, kwargs


_MODEL_SECTIONS = ("aero", "kinematics", "modes")


def _check_optimizer(opt: dict) -> None:
    """Types and ranges of the [optimizer] keys, before any model is built."""
    for key in ("steps", "inner", "steps_per_period"):
        v = opt.get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise InputError(f"optimizer.{key} must be a positive integer, got {v!r}")
    for key in ("learning_rate", "penalty"):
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
