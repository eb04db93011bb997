"""Design variables: spanwise distributions of a section property of the wing (`Spanwise`), or
one named leaf of the model (`ModelLeaf`: `aero.C`, `kinematics.frequency_hz`, ...). Names,
units and ranges are those of `flapjax.params`; each variable lives in its bounds through the
scaled logistic map `flapjax.params.Transform("logistic", lower, upper)`."""

from __future__ import annotations

import abc
import dataclasses
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..errors import InputError
from ..params import Transform, current_value, lookup, parameter, resolve, set_value
from ..wing import Wing

_WING_TARGETS = ("thickness", "youngs_modulus", "chord")
_LAYER_TARGETS = ("thickness", "width")


def _floats(x) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in np.atleast_1d(np.asarray(x, dtype=float)))
    except (TypeError, ValueError):
        raise InputError(f"design bounds must be numbers, got {x!r}") from None


def _check_bounds(target, lower, upper, n):
    """Bounds of a design variable: one value or `n`, in the range of the parameter named
    `target` (`flapjax.params`), lower below upper."""
    param = parameter(target)
    for key, v in (("lower", lower), ("upper", upper)):
        v = np.asarray(v)
        if v.size not in (1, n):
            raise InputError(f"design.{key} must be one value or one per station ({n}), got "
                             f"{v.tolist()}")
        param.check(v, f"design.{key}", target)
    lo, hi = (np.broadcast_to(np.asarray(b), (n,)) for b in (lower, upper))
    if np.any(lo >= hi):
        raise InputError(f"design bounds reversed or empty: lower {list(lower)} "
                         f">= upper {list(upper)}")


class AbstractParametrisation(eqx.Module):
    """Design variables $v$ (in the units of their names) inside bounds, mapped to an
    unconstrained $\\xi$ and applied to the wing (rebuilt into the modes) and to the model."""

    #: whether the design changes the wing (then the modes must follow it: beam modes)
    rebuilds_wing: eqx.AbstractClassVar[bool]

    @property
    @abc.abstractmethod
    def size(self) -> int: ...

    @property
    @abc.abstractmethod
    def names(self) -> list[str]: ...

    @abc.abstractmethod
    def bounds(self): ...

    @abc.abstractmethod
    def check(self, wing, model) -> None:
        """Raise `InputError` unless the variable exists on `wing` / `model`."""

    @abc.abstractmethod
    def initial(self, wing, model=None) -> np.ndarray: ...

    @abc.abstractmethod
    def apply(self, wing, v): ...

    @abc.abstractmethod
    def apply_model(self, model, v): ...

    def transform(self) -> Transform:
        lo, hi = self.bounds()
        return Transform("logistic", tuple(lo.tolist()), tuple(hi.tolist()))

    def to_physical(self, xi):
        return self.transform().to_physical(xi)

    def to_unconstrained(self, v):
        return self.transform().to_unconstrained(v)


def _clip_inside(v, lo, hi):
    # a start on a bound would saturate the sigmoid (no gradient): keep 2 % inside
    return np.clip(v, lo + 0.02 * (hi - lo), hi - 0.02 * (hi - lo))


class ModelLeaf(AbstractParametrisation):
    """One named leaf of the model as the design variable (`aero.C`,
    `kinematics.frequency_hz`, `modes.damping_ratio[0]`, ...; see `flapjax.params`), with
    `lower`, `upper` in the units of the name. It is set on the model at every operating
    point after the model is built (so it overrides an operating point's own value)."""

    target: str = eqx.field(static=True)
    lower: tuple[float, ...] = eqx.field(static=True, converter=_floats)
    upper: tuple[float, ...] = eqx.field(static=True, converter=_floats)
    stations: ClassVar[None] = None
    rebuilds_wing: ClassVar[bool] = False

    def __check_init__(self):
        p = lookup(self.target)
        if p is not None and p.path is None:
            raise InputError(f"design variable {self.target!r} is a wing property: use it as a "
                             "spanwise variable")
        _check_bounds(self.target, self.lower, self.upper, 1)

    @property
    def size(self) -> int:
        return 1

    @property
    def names(self) -> list[str]:
        return [self.target]

    def bounds(self):
        return np.asarray(self.lower[:1], dtype=float), np.asarray(self.upper[:1], dtype=float)

    def check(self, wing, model) -> None:
        resolve(model, self.target, what="design variable")

    def initial(self, wing, model=None) -> np.ndarray:
        """The model's current value, at least 2 % of the range inside the bounds."""
        axis = resolve(model, self.target, what="design variable")
        return _clip_inside(np.array([current_value(model, axis)]), *self.bounds())

    def apply(self, wing, v):
        return wing

    def apply_model(self, model, v):
        axis = resolve(model, self.target, what="design variable")
        return set_value(model, axis, jnp.asarray(v)[0] * axis.factor)


class Spanwise(AbstractParametrisation):
    """Design variables: a spanwise distribution of one section property.

    - `target`: `"wing.thickness"` (plate), `"wing.youngs_modulus"`, `"wing.chord"`, or
      `"wing.layers.NAME.thickness"` / `"wing.layers.NAME.width"` (a leading-edge beam, rod or
      patch) [SI units]; the names without `wing.` are accepted too.
    - `stations`: control stations (fractions of the span, increasing, 0 first and 1 last), or
      None for one uniform value.
    - `lower`, `upper`: bounds [SI], a number or one per station.
    """

    target: str = eqx.field(static=True)
    stations: tuple[float, ...] | None = eqx.field(static=True)
    lower: tuple[float, ...] = eqx.field(static=True, converter=_floats)
    upper: tuple[float, ...] = eqx.field(static=True, converter=_floats)
    rebuilds_wing: ClassVar[bool] = True

    def __check_init__(self):
        parts = self._parts
        ok = (len(parts) == 1 and parts[0] in _WING_TARGETS) or (
            len(parts) == 3 and parts[0] == "layers" and parts[2] in _LAYER_TARGETS)
        if not ok:
            raise InputError(
                f"design variable {self.target!r} is not known (use one of "
                f"{', '.join('wing.' + t for t in _WING_TARGETS)}, wing.layers.NAME.thickness / "
                "wing.layers.NAME.width, or a model parameter such as aero.C or "
                "kinematics.frequency_hz)")
        if self.stations is not None:
            s = np.asarray(self.stations, dtype=float)
            if s.size < 2 or s[0] != 0.0 or s[-1] != 1.0 or np.any(np.diff(s) <= 0):
                raise InputError(f"design.stations must increase from 0 to 1, got {s.tolist()}")
        _check_bounds("wing." + ".".join(parts), self.lower, self.upper, self.size)

    @property
    def _parts(self) -> list[str]:
        """The target without its optional `wing.` prefix, split at the dots."""
        parts = self.target.split(".")
        return parts[1:] if parts[0] == "wing" else parts

    @property
    def size(self) -> int:
        return 1 if self.stations is None else len(self.stations)

    @property
    def names(self) -> list[str]:
        if self.stations is None:
            return [self.target]
        return [f"{self.target}@{s:g}" for s in self.stations]

    def bounds(self):
        n = self.size
        return (np.broadcast_to(np.asarray(self.lower), (n,)).copy(),
                np.broadcast_to(np.asarray(self.upper), (n,)).copy())

    def check(self, wing, model=None) -> None:
        self._field(wing)

    def apply_model(self, model, v):
        return model

    # -- reading and writing the wing --
    def _field(self, wing):
        parts = self._parts
        if len(parts) == 1:
            return getattr(wing, parts[0])
        return getattr(_layer(wing, parts[1]), parts[2])

    def initial(self, wing, model=None) -> np.ndarray:
        """The wing's current values at the control stations, at least 2 % of the range
        inside the bounds."""
        field = np.asarray(self._field(wing), dtype=float)
        if field.ndim == 0 or field.size == 1:
            v = np.full(self.size, float(field.reshape(-1)[0]))
        elif self.stations is None:
            v = np.array([float(np.mean(field))])
        else:
            v = np.interp(self.stations, np.asarray(wing.stations), field)
        return _clip_inside(v, *self.bounds())

    def apply(self, wing, v):
        """The wing with the designed property `v` (one value per control station)."""
        v = jnp.asarray(v)
        if self.stations is None:
            field = self._field(wing)
            # a uniform scale of the (possibly tapered) distribution, normalised at its mean
            base = jnp.asarray(field)
            values = base * (v[0] / jnp.mean(base))
        else:
            values = jnp.interp(jnp.asarray(wing.stations), jnp.asarray(self.stations), v)
        parts = self._parts
        if len(parts) == 1:
            return dataclasses.replace(wing, **{parts[0]: values})
        layers = tuple(dataclasses.replace(la, **{parts[2]: values}) if la.name == parts[1]
                       else la for la in wing.layers)
        return dataclasses.replace(wing, layers=layers)


def _layer(wing, name):
    for la in wing.layers:
        if la.name == name:
            return la
    raise InputError(f"design variable wing.layers.{name}: the wing has no layer {name!r} (layers: "
                      f"{', '.join(la.name for la in wing.layers) or 'none'})")


def _on_stations(wing, stations):
    """The same wing with its per-station values resampled (linearly, so unchanged) onto the
    union of its stations and `stations`; the mass given as a density."""

    old = None if wing.stations is None else np.asarray(wing.stations, dtype=float)
    new = np.asarray(stations, dtype=float)
    if old is not None:
        new = np.union1d(old, new)
    k = new.size

    def resample(v):
        if v is None:
            return None
        a = np.asarray(v, dtype=float)
        if a.ndim == 0 or a.size == 1:
            return np.full(k, float(a.reshape(-1)[0]))
        return np.interp(new, old, a)

    density = wing.density if wing.density is not None else wing.plate_density()
    layers = tuple(dataclasses.replace(
        la, thickness=resample(la.thickness),
        width=None if la.width is None else resample(la.width),
        x=None if la.x is None else resample(la.x)) for la in wing.layers)
    fields = {f.name: getattr(wing, f.name) for f in dataclasses.fields(Wing)}
    fields.update(stations=new, chord=resample(wing.chord), thickness=resample(wing.thickness),
                  youngs_modulus=resample(wing.youngs_modulus), density=resample(density),
                  mass=None, layers=layers,
                  leading_edge=None if wing.leading_edge is None else resample(wing.leading_edge))
    return Wing(**fields)
