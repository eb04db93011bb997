"""Design objectives and constraints on the outputs of `flapjax.outputs`."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ..errors import InputError
from ..outputs import OUTPUTS, get  # noqa: F401  (design.OUTPUTS is the registry)


def _output(name, options):
    """An output of the registry (`flapjax.outputs.OUTPUTS`) as a function of an `Evaluation`:
    the registry function applied at each operating point (one value per point)."""
    out = get(name)
    opts = out.bind(options)

    def fn(ev):
        out.validate(ev.models[0], ev.wing, opts)
        if "y" in opts:
            # the quadrature does not move with the design (same span and mesh): check the
            # station against its concrete points, which are traced here
            yu = ev.problem.quadrature_y
            if not (yu.min() <= opts["y"] <= yu.max()):
                raise InputError(f"feathering station y = {opts['y']:g} m is off the wing "
                                  f"[{yu.min():g}, {yu.max():g}] m")
        return jnp.stack([jnp.asarray(out.fn(case, **opts)) for case in ev.cases])

    key = ("output", name, tuple(sorted(options.items())))
    try:  # the output's identity: objectives and constraints on it share a compiled program
        hash(key)
        fn.key = key
    except TypeError:  # an option without a hash: the function's own (`output_key`)
        pass
    return fn


def output_key(fn):
    """What identifies the output function `fn` in `DesignProblem`'s compiled programs: the
    registry name and options of an output built here, else the function's identity."""
    return getattr(fn, "key", None) or ("function", id(fn))


class Objective:
    """An output to `sense` = "minimize" or "maximize", averaged over the operating points.
    `output` is a name in `flapjax.outputs.OUTPUTS` (with its `options`) or a function
    `ev -> array`."""

    def __init__(self, output, sense="minimize", **options):
        if sense not in ("minimize", "maximize"):
            raise InputError(f"objective sense must be minimize or maximize, got {sense!r}")
        self.name = output if isinstance(output, str) else getattr(output, "__name__", "custom")
        self.fn = _output(output, options) if isinstance(output, str) else output
        self.sense = sense
        self.options = options
        sensor = options.get("sensor")
        #: a gauge strain is a local measurement: a design may lower it by thickening the
        #: section under the gauge rather than the strain of the wing (issue 18)
        self.note = (f"a local measurement: the strain at gauge {sensor!r} only; a design can "
                     "lower it by stiffening the section under the gauge, so check the strain "
                     "at other stations (another gauge, or the tip deflection)"
                     if isinstance(sensor, str) and sensor not in ("tip", "tip_deflection",
                                                                   "twist", "tip_twist")
                     else "")

    def value(self, ev):
        """The objective in its own units (mean over the operating points)."""
        return jnp.mean(self.fn(ev))

    @staticmethod
    def reduce(per_point):
        """`value` from the output's values at the operating points, (P,) or (P, k): their
        mean over every entry, as `value`."""
        return np.mean(np.asarray(per_point))

    @staticmethod
    def reduce_jacobian(jacobian):
        """The derivative of `reduce` from the values' Jacobian (P[, k], n): the mean of its
        rows, (n,) (the mean is linear)."""
        j = np.asarray(jacobian)
        return j.reshape(-1, j.shape[-1]).mean(axis=0)

    def label(self):
        opts = ", ".join(f"{k}={v}" for k, v in self.options.items())
        return f"{self.sense} {self.name}" + (f" ({opts})" if opts else "")


class Constraint:
    """`lower <= output <= upper` at every operating point (either bound may be None)."""

    def __init__(self, output, lower=None, upper=None, **options):
        if lower is None and upper is None:
            raise InputError(f"constraint on {output!r} needs lower or upper")
        if lower is not None and upper is not None and lower >= upper:
            raise InputError(f"constraint on {output!r}: bounds reversed ({lower} >= {upper})")
        self.name = output if isinstance(output, str) else getattr(output, "__name__", "custom")
        self.fn = _output(output, options) if isinstance(output, str) else output
        self.lower, self.upper, self.options = lower, upper, options

    @property
    def bounds(self):
        return [b for b in (self.lower, self.upper) if b is not None]

    def violations(self, ev):
        """Normalised violations (> 0 violated) of each bound at each point."""
        return self.violations_of(self.fn(ev))

    def violations_of(self, value):
        v = jnp.atleast_1d(value)
        g = []
        if self.lower is not None:
            g.append((self.lower - v) / max(abs(self.lower), 1e-30))
        if self.upper is not None:
            g.append((v - self.upper) / max(abs(self.upper), 1e-30))
        return jnp.concatenate(g)

    def violation_rows(self, value, jacobian):
        """(`violations_of(value)`, its Jacobian) in numpy, from the output's values at the
        operating points (P,) and their Jacobian (P, n) along the design variables."""
        v = np.asarray(value).ravel()
        d = np.asarray(jacobian).reshape(v.size, -1)
        g, dg = [], []
        if self.lower is not None:
            s = max(abs(self.lower), 1e-30)
            g.append((self.lower - v) / s)
            dg.append(-d / s)
        if self.upper is not None:
            s = max(abs(self.upper), 1e-30)
            g.append((v - self.upper) / s)
            dg.append(d / s)
        return np.concatenate(g), np.concatenate(dg)

    def label(self):
        opts = ", ".join(f"{k}={v}" for k, v in self.options.items())
        lo = "" if self.lower is None else f"{self.lower:g} <= "
        hi = "" if self.upper is None else f" <= {self.upper:g}"
        return f"{lo}{self.name}{hi}" + (f" ({opts})" if opts else "")
