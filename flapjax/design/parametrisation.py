"""Design variables: spanwise distributions of a section property of the wing."""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import InputError
from ..wing import Wing

_WING_TARGETS = ("thickness", "youngs_modulus", "chord")
_LAYER_TARGETS = ("thickness", "width")


def _floats(x) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in np.atleast_1d(np.asarray(x, dtype=float)))
    except (TypeError, ValueError):
        raise InputError(f"design bounds must be numbers, got {x!r}") from None


class Spanwise(eqx.Module):
    """Design variables: a spanwise distribution of one section property.

    - `target`: `"thickness"` (plate), `"youngs_modulus"`, or `"layers.NAME.thickness"` /
      `"layers.NAME.width"` (a leading-edge beam, rod or patch) [SI units].
    - `stations`: control stations (fractions of the span, increasing, 0 first and 1 last), or
      None for one uniform value.
    - `lower`, `upper`: bounds [SI], a number or one per station.
    """

    target: str = eqx.field(static=True)
    stations: tuple[float, ...] | None = eqx.field(static=True)
    lower: tuple[float, ...] = eqx.field(static=True, converter=_floats)
    upper: tuple[float, ...] = eqx.field(static=True, converter=_floats)

    def __check_init__(self):
        parts = self.target.split(".")
        ok = (len(parts) == 1 and parts[0] in _WING_TARGETS) or (
            len(parts) == 3 and parts[0] == "layers" and parts[2] in _LAYER_TARGETS)
        if not ok:
            raise InputError(
                f"design variable {self.target!r} is not known (use one of "
                f"{', '.join(_WING_TARGETS)}, or layers.NAME.thickness / layers.NAME.width)")
        if self.stations is not None:
            s = np.asarray(self.stations, dtype=float)
            if s.size < 2 or s[0] != 0.0 or s[-1] != 1.0 or np.any(np.diff(s) <= 0):
                raise InputError(f"design.stations must increase from 0 to 1, got {s.tolist()}")
        n = self.size
        for name in ("lower", "upper"):
            v = np.asarray(getattr(self, name))
            if v.size not in (1, n) or not np.all(np.isfinite(v)) or np.any(v <= 0):
                raise InputError(f"design.{name} must be positive, one value or one per "
                                  f"station ({n}), got {v.tolist()}")
        lo, hi = self.bounds()
        if np.any(lo >= hi):
            raise InputError(f"design bounds reversed or empty: lower {list(self.lower)} "
                              f">= upper {list(self.upper)}")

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

    def to_physical(self, xi):
        lo, hi = self.bounds()
        return lo + (hi - lo) * jax.nn.sigmoid(xi)

    def to_unconstrained(self, v):
        lo, hi = self.bounds()
        r = np.clip((np.asarray(v, dtype=float) - lo) / (hi - lo), 1e-9, 1 - 1e-9)
        return jnp.asarray(np.log(r / (1 - r)))

    # -- reading and writing the wing --
    def _field(self, wing):
        parts = self.target.split(".")
        if len(parts) == 1:
            return getattr(wing, parts[0])
        return getattr(_layer(wing, parts[1]), parts[2])

    def initial(self, wing) -> np.ndarray:
        """The wing's current values at the control stations, at least 2 % of the range
        inside the bounds."""
        field = np.asarray(self._field(wing), dtype=float)
        if field.ndim == 0 or field.size == 1:
            v = np.full(self.size, float(field.reshape(-1)[0]))
        elif self.stations is None:
            v = np.array([float(np.mean(field))])
        else:
            v = np.interp(self.stations, np.asarray(wing.stations), field)
        lo, hi = self.bounds()
        # a start on a bound would saturate the sigmoid (no gradient): keep 2 % inside
        return np.clip(v, lo + 0.02 * (hi - lo), hi - 0.02 * (hi - lo))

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
        parts = self.target.split(".")
        if len(parts) == 1:
            return dataclasses.replace(wing, **{parts[0]: values})
        layers = tuple(dataclasses.replace(la, **{parts[2]: values}) if la.name == parts[1]
                       else la for la in wing.layers)
        return dataclasses.replace(wing, layers=layers)


def _layer(wing, name):
    for la in wing.layers:
        if la.name == name:
            return la
    raise InputError(f"design variable layers.{name}: the wing has no layer {name!r} (layers: "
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
