r"""Named model parameters: one definition of each dotted name the user writes.

A *name* is a dotted path as it appears on the command line and in files: `aero.C`,
`kinematics.frequency_hz`, `modes.damping_ratio[1]`, `wing.layers.rod.thickness`. The
`REGISTRY` gives each known name a `Parameter`: the model leaf it addresses (SI), the factor
from its units to SI, its units, its physical range and the config key that holds it. The same
string then works everywhere:

- `--set NAME=VALUE` and config validation (`flapjax.config`): the range check of the config key;
- `--grid NAME=...` and `flapjax.sweep`: the model leaf and the range of the grid values;
- `--params NAME[=LO:HI]` and `flapjax.calibrate`: the leaf, its bounds and its unconstrained map;
- `[design] variable = NAME` (`flapjax.design`): a model leaf or a spanwise wing property,
  bounds in the units of the name.

Any other floating leaf of the model can still be addressed by its model path (SI, factor 1,
no range); names of derived leaves (`DERIVED`) are refused.

**Unconstrained maps** (`Transform`, as dynamax's bijectors): fitting and design work on an
unconstrained $u$. Positive parameters without bounds use $v = e^u$; bounded ones the scaled
logistic $v = l + (h - l)\,\sigma(u)$, or its log form $\ln v = \ln l + (\ln h - \ln l)\,
\sigma(u)$ for positive bounds spanning decades; a parameter with no range and no bounds is
linear, $v = u$.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._checks import concrete
from .errors import InputError

POSITIVE = "positive"
NON_NEGATIVE = "non-negative"


@dataclass(frozen=True)
class Parameter:
    """One named parameter.

    - `name`: the dotted name as the user writes it (`kinematics.amplitude_deg`);
    - `path`: the model leaf it sets (`kinematics.amplitude`, SI), or None for a property of the
      wing that is rebuilt into the modes (`wing.thickness`);
    - `factor`: SI value per unit of `units` (`pi/180` for degrees);
    - `units`: units of values given with this name;
    - `range`: `"positive"`, `"non-negative"`, `(lo, hi)` (inclusive, in `units`) or None;
    - `config`: the config key (`section.key`, its own units) that holds the same quantity;
    - `doc`: one line for listings.
    """

    name: str
    path: str | None
    factor: float = 1.0
    units: str = ""
    range: str | tuple[float, float] | None = None
    config: str | None = None
    doc: str = ""

    @property
    def rule(self) -> str:
        """The range in words (`positive`, `non-negative`, `in [0, 0.5]`)."""
        if isinstance(self.range, tuple):
            return f"in [{self.range[0]:g}, {self.range[1]:g}]"
        return self.range or "finite"

    def check(self, value, context: str = "", name: str | None = None):
        """Raise `InputError` unless every entry of `value` (units of the name) is finite and in
        range; return `value`. The message reads `[context: ]NAME must be RULE, got V`, with V
        the first offending entry."""
        name = name or self.name
        v = np.atleast_1d(np.asarray(value, dtype=float)).ravel()
        bad = ~np.isfinite(v)
        if self.range == POSITIVE:
            bad |= ~(v > 0)
        elif self.range == NON_NEGATIVE:
            bad |= ~(v >= 0)
        elif isinstance(self.range, tuple):
            bad |= ~((v >= self.range[0]) & (v <= self.range[1]))
        if np.any(bad):
            rule = self.rule if self.range else "finite"
            if self.range and not np.all(np.isfinite(v)):
                rule += " and finite"
            got = _fmt(value) if np.ndim(value) == 0 else f"{v[np.argmax(bad)]:g}"
            where = f"{context}: " if context else ""
            raise InputError(f"{where}{name} must be {rule}, got {got}")
        return value

    def transform(self, lower=None, upper=None, *, log: bool | None = None,
                  context: str = "bounds", name: str | None = None) -> Transform:
        """The unconstrained map for this parameter with optional bounds (units of the name,
        a number or an array each). Bounds are checked against the range; `log` chooses the
        log form for positive bounds (default: yes where the range is positive or
        non-negative)."""
        name = name or self.name
        if (lower is None) != (upper is None):
            raise InputError(f"{context} for {name!r} need both a lower and an upper value")
        signed = self.range in (POSITIVE, NON_NEGATIVE)
        if lower is None:
            if isinstance(self.range, tuple):
                return Transform("logistic", *self.range)
            return Transform("log" if signed else "linear")
        lo = np.asarray(lower, dtype=float)
        hi = np.asarray(upper, dtype=float)
        self.check(lo, f"{context} (lower)", name)
        self.check(hi, f"{context} (upper)", name)
        if np.any(lo >= hi):
            raise InputError(f"{context} for {name!r} must have lower < upper, got "
                             f"{_fmt(lower)}, {_fmt(upper)}")
        log = signed if log is None else log
        kind = "log-logistic" if log and np.all(lo > 0) else "logistic"
        return Transform(kind, _static(lo), _static(hi))


def _static(a):
    a = np.asarray(a, dtype=float)
    return float(a) if a.ndim == 0 else tuple(float(x) for x in a.ravel())


@dataclass(frozen=True)
class Transform:
    """A map from an unconstrained $u$ to a physical value (see the module docstring).

    `kind` is `"log"`, `"linear"`, `"logistic"` or `"log-logistic"`; `lo`, `hi` the bounds
    (a number or a tuple, one per entry) of the two logistic kinds. `to_physical` is a jax
    function (differentiable); `to_unconstrained` its inverse, clipped to within 1e-9 of the
    range of the logistic so that a value on a bound stays finite."""

    kind: str
    lo: float | tuple[float, ...] | None = None
    hi: float | tuple[float, ...] | None = None

    def _interval(self):
        lo, hi = jnp.asarray(self.lo, dtype=float), jnp.asarray(self.hi, dtype=float)
        if self.kind == "log-logistic":
            return jnp.log(lo), jnp.log(hi)
        return lo, hi

    def to_physical(self, u):
        u = jnp.asarray(u)
        if self.kind == "log":
            return jnp.exp(u)
        if self.kind == "linear":
            return u
        lo, hi = self._interval()
        x = lo + (hi - lo) * jax.nn.sigmoid(u)
        return jnp.exp(x) if self.kind == "log-logistic" else x

    def to_unconstrained(self, v):
        v = jnp.asarray(v, dtype=float)
        if self.kind == "log":
            return jnp.log(v)
        if self.kind == "linear":
            return v
        lo, hi = self._interval()
        x = jnp.log(v) if self.kind == "log-logistic" else v
        s = jnp.clip((x - lo) / (hi - lo), 1e-9, 1 - 1e-9)
        return jnp.log(s / (1 - s))


def to_physical(transform: Transform, u):
    """`transform.to_physical(u)`."""
    return transform.to_physical(u)


def to_unconstrained(transform: Transform, v):
    """`transform.to_unconstrained(v)`."""
    return transform.to_unconstrained(v)


def _fmt(v) -> str:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return repr(v) if isinstance(v, int) else f"{v:g}"
    a = np.asarray(v, dtype=float)
    if a.ndim == 0:
        return f"{float(a):g}"
    return "[" + ", ".join(f"{x:g}" for x in a.ravel()) + "]"


def _p(name, path, factor=1.0, units="", range=None, config=None, doc=""):
    return Parameter(name, path, factor, units, range, config if config else name, doc)


_DEG = math.pi / 180.0
#: the known names. Model leaves first (SI path, then the config-style alias in Hz or deg),
#: then the wing properties that are rebuilt into the modes (`path` None). `*` in a name
#: stands for a layer name.
REGISTRY: dict[str, Parameter] = {p.name: p for p in (
    _p("aero.C", "aero.C", 1.0, "1", NON_NEGATIVE, doc="drag coefficient of the normal force"),
    _p("aero.density", "aero.density", 1.0, "kg m-3", NON_NEGATIVE, doc="air density"),
    _p("kinematics.frequency", "kinematics.frequency", 1.0, "Hz", POSITIVE,
       "kinematics.frequency_hz", "flapping frequency"),
    _p("kinematics.frequency_hz", "kinematics.frequency", 1.0, "Hz", POSITIVE,
       doc="flapping frequency"),
    _p("kinematics.amplitude", "kinematics.amplitude", 1.0, "rad", NON_NEGATIVE,
       "kinematics.amplitude_deg", "flapping amplitude"),
    _p("kinematics.amplitude_deg", "kinematics.amplitude", _DEG, "deg", NON_NEGATIVE,
       doc="flapping amplitude"),
    _p("kinematics.flight_speed", "kinematics.flight_speed", 1.0, "m s-1", NON_NEGATIVE,
       "kinematics.flight_velocity",
       "flight speed of the body along its flight direction (body axes; 0 is hover)"),
    _p("kinematics.flight_velocity", None, 1.0, "m s-1", None,
       doc="flight velocity [U_x, U_y, U_z] of the body in body axes (config)"),
    _p("modes.damping_ratio", "modes.damping_ratio", 1.0, "1", NON_NEGATIVE,
       doc="modal viscous damping ratio"),
    _p("modes.natural_frequency", "modes.natural_frequency", 1.0, "rad s-1", POSITIVE,
       "modes.natural_frequency_hz", "natural frequency"),
    _p("modes.natural_frequency_hz", "modes.natural_frequency", 2 * math.pi, "Hz", POSITIVE,
       doc="natural frequency"),
    _p("modes.mass_proportional_damping", None, 1.0, "s-1", NON_NEGATIVE,
       doc="mass-proportional damping eta of C = eta M (004_...txt eq. 3.53)"),
    _p("aero.sign_width", None, 1.0, "m s-1", NON_NEGATIVE,
       doc="normal velocity over which sgn(v_z) of the quasi-steady force is smoothed"),
    _p("wing.span", None, 1.0, "m", POSITIVE, doc="span"),
    _p("wing.chord", None, 1.0, "m", POSITIVE, doc="chord (per station)"),
    _p("wing.thickness", None, 1.0, "m", POSITIVE, doc="plate thickness (per station)"),
    _p("wing.youngs_modulus", None, 1.0, "Pa", POSITIVE, doc="Young's modulus (per station)"),
    _p("wing.mass", None, 1.0, "kg", POSITIVE, doc="plate mass"),
    _p("wing.density", None, 1.0, "kg m-3", POSITIVE, doc="plate density (per station)"),
    _p("wing.root_offset", None, 1.0, "m", NON_NEGATIVE, doc="flapping axis to wing root"),
    _p("wing.layers.*.thickness", None, 1.0, "m", POSITIVE, doc="layer thickness"),
    _p("wing.layers.*.width", None, 1.0, "m", POSITIVE, doc="layer width"),
)}

#: leaves computed from the wing when the modes are built: setting them alone would break the
#: mass normalisation and the projected integrals.
DERIVED = ("modes.x", "modes.y", "modes.area", "modes.shape", "modes.mass_moment_0",
           "modes.mass_moment_x", "modes.mass_moment_y", "modes.tip_shape",
           "modes.gauge_strain", "modes.tip_twist", "modes.shape_dx", "modes.chord",
           "modes.leading_edge")

_PATH = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_-]*)*(\[\d+\])?$")
_LAYER = re.compile(r"^wing\.layers\.([^.\[\]]+)\.([A-Za-z_]+)$")


def lookup(name: str) -> Parameter | None:
    """The registered `Parameter` of `name` (an index `[k]` ignored; a layer name matched by
    `*`), with `name` and `config` spelled as given; None if the name is not registered."""
    base = name.split("[")[0]
    if base in REGISTRY:
        return REGISTRY[base]
    m = _LAYER.match(base)
    if m and f"wing.layers.*.{m.group(2)}" in REGISTRY:
        p = REGISTRY[f"wing.layers.*.{m.group(2)}"]
        return Parameter(base, p.path, p.factor, p.units, p.range, base, p.doc)
    return None


def check_leaf(name: str, value, label: str | None = None) -> None:
    """The range check of the registered `name` on a constructor's value (SI units of the
    model leaf), skipped where `value` is traced (under jit/vmap the leaf was checked where it
    entered). `label` names the value in the message (default `name`). Model classes call
    this, so each range is written once, in `REGISTRY`."""
    v = concrete(value)
    if v is not None:
        REGISTRY[name].check(v, name=label or name)


def parameter(name: str) -> Parameter:
    """The `Parameter` of any name: the registered one, or (for another model path) one with
    factor 1, no units and no range."""
    return lookup(name) or Parameter(name.split("[")[0], name.split("[")[0])


#: compatibility views of the registry (as `flapjax.sweeps` had them): config-style alias ->
#: (model path, factor to SI, units); model path -> units; model path -> range.
ALIASES = {n: (p.path, p.factor, p.units) for n, p in REGISTRY.items()
           if p.path is not None and p.path != n}
UNITS = {n: p.units for n, p in REGISTRY.items() if p.path == n}
CONSTRAINTS = {n: p.range for n, p in REGISTRY.items() if p.path == n}


def config_parameters() -> tuple[Parameter, ...]:
    """The registered parameters whose name is their config key (what `validate` checks)."""
    return tuple(p for p in REGISTRY.values() if p.config == p.name)


# -- model leaves -----------------------------------------------------------------------------

@dataclass(frozen=True)
class Axis:
    """A name resolved on a model: the name the user gave, the model path, the entry `index`
    (or None: every entry), the SI factor, the units of the name and its range."""

    name: str
    path: str
    index: int | None
    factor: float
    units: str
    range: str | tuple[float, float] | None = None

    @property
    def parameter(self) -> Parameter:
        return parameter(self.name)


def resolve(model, name: str, *, what: str = "sweep path") -> Axis:
    """Check that `name` addresses a floating array leaf of `model`; return its `Axis`."""
    if not isinstance(name, str) or not _PATH.match(name):
        raise InputError(f"{what} {name!r} is not a dotted path like aero.C")
    p = parameter(name)
    path = p.path
    if path is None and name.startswith("wing."):
        raise InputError(f"{what} {name!r} is a property of the wing, built into the modes; "
                         "change it with --set (or a design variable) and rebuild the model")
    if path is None:
        raise InputError(f"{what} {name!r} is a config setting used when the model is built; "
                         "change it with --set and rebuild the model")
    if path in DERIVED:
        raise InputError(f"{what} {name!r} is derived from the wing when the modes are "
                         "built; change the wing and rebuild the model instead")
    index = int(name[name.index("[") + 1 : -1]) if "[" in name else None
    if path in model.kinematics.period_fixed_paths:
        raise InputError(f"{what} {name!r}: with a body rotation the response period "
                         "1/gcd(f_f, f_r) is fixed when the model is built; rebuild the model "
                         "for each frequency instead")
    try:
        leaf = get(model, path)
    except AttributeError:
        raise InputError(f"unknown {what} {name!r}: the model has no {path}") from None
    if not (eqx.is_array(leaf) and jnp.issubdtype(leaf.dtype, jnp.floating)):
        raise InputError(f"{what} {name!r} is not a floating array leaf of the model")
    if index is not None and (leaf.ndim != 1 or index >= leaf.shape[0]):
        raise InputError(f"{what} {name!r}: index out of range for shape {leaf.shape}")
    if index is None and leaf.ndim > 1:
        raise InputError(f"{what} {name!r} addresses an array of shape {leaf.shape}")
    return Axis(name, path, index, p.factor, p.units, p.range)


def get(model, path: str):
    """The leaf of `model` at the dotted model `path` (no index, no alias)."""
    obj = model
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def current_value(model, axis: Axis) -> float:
    """The current value of `axis` on a concrete `model`, in the units of its name (the first
    entry of a vector leaf addressed without an index)."""
    leaf = np.asarray(get(model, axis.path), dtype=float)
    v = leaf if leaf.ndim == 0 else leaf[axis.index or 0]
    return float(v) / axis.factor


def set_value(model, axis: Axis, value):
    """`model` with the leaf of `axis` set to `value` (SI), keeping its shape."""
    leaf = get(model, axis.path)
    value = jnp.asarray(value, dtype=leaf.dtype)
    if axis.index is not None:
        new = leaf.at[axis.index].set(value)
    else:
        new = jnp.broadcast_to(value, leaf.shape)
    return eqx.tree_at(lambda m: get(m, axis.path), model, new)


__all__ = ["ALIASES", "CONSTRAINTS", "DERIVED", "REGISTRY", "UNITS", "Axis", "Parameter",
           "Transform", "config_parameters", "current_value", "get", "lookup", "parameter",
           "resolve", "set_value", "to_physical", "to_unconstrained"]
