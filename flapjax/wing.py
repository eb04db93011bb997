"""Wing geometry, material and sensors.

Frames (DESIGN.md): x chordwise (towards the leading edge), y spanwise measured from the
flapping axis, z normal to the undeformed wing. The clamped root sits at y = `root_offset`; the
free part of the wing occupies y in [root_offset, root_offset + span] and x in [-chord/2, chord/2].
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._checks import ConfigError, check_nonnegative, check_positive, concrete

#: output names that a gauge may not take.
RESERVED_NAMES = ("tip", "tip_deflection")


def _f(x) -> Array:
    return jnp.asarray(x, dtype=jnp.float64)


class StrainGauge(eqx.Module):
    """A uniaxial spanwise strain gauge on the upper (+z) surface of the wing.

    **Arguments:**

    - `name`: label used for outputs (`sol.harmonics(name, ...)`).
    - `y`: position of the centre of the gauge grid, measured from the clamped root along the
      span [m].
    - `length`: grid length along the span [m]; the modelled strain is the average over the grid.
    """

    # static: a label, chooses which output row is returned, never traced.
    name: str = eqx.field(static=True)
    y: Float[Array, ""] = eqx.field(converter=_f)
    length: Float[Array, ""] = eqx.field(converter=_f)

    def __check_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError(f"gauges.name must be a non-empty string, got {self.name!r}")
        if self.name in RESERVED_NAMES:
            raise ConfigError(f"gauges.name {self.name!r} is reserved for the tip output")
        check_nonnegative(f"gauges[{self.name}].y", self.y)
        check_positive(f"gauges[{self.name}].length", self.length)


class Wing(eqx.Module):
    """Rectangular, uniform, cantilevered flat-plate wing.

    **Arguments:**

    - `span`: free (unclamped) length [m].
    - `chord`: chord (width) [m].
    - `thickness`: plate thickness [m].
    - `youngs_modulus`: Young's modulus [Pa].
    - `mass`: mass of the free part of the wing [kg].
    - `root_offset`: distance from the flapping axis to the clamped root [m] (>= 0).
    - `gauges`: tuple of `StrainGauge`.
    """

    span: Float[Array, ""] = eqx.field(converter=_f)
    chord: Float[Array, ""] = eqx.field(converter=_f)
    thickness: Float[Array, ""] = eqx.field(converter=_f)
    youngs_modulus: Float[Array, ""] = eqx.field(converter=_f)
    mass: Float[Array, ""] = eqx.field(converter=_f)
    root_offset: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    gauges: tuple[StrainGauge, ...] = ()

    def __check_init__(self):
        for key in ("span", "chord", "thickness", "youngs_modulus", "mass"):
            check_positive(f"wing.{key}", getattr(self, key))
        check_nonnegative("wing.root_offset", self.root_offset)
        names = [g.name for g in self.gauges]
        if len(set(names)) != len(names):
            raise ConfigError(f"gauges.name must be unique, got {names}")
        span = concrete(self.span)
        for g in self.gauges:
            y, length = concrete(g.y), concrete(g.length)
            if span is None or y is None or length is None:
                continue
            if y - length / 2 < -1e-12 or y + length / 2 > span + 1e-12:
                raise ConfigError(
                    f"gauges[{g.name}] grid [{y - length / 2:g}, {y + length / 2:g}] m "
                    f"lies off the wing (span {float(span):g} m from the clamped root)"
                )

    @property
    def bending_stiffness(self) -> Array:
        """EI of the plain rectangular section [N m^2]."""
        return self.youngs_modulus * self.chord * self.thickness**3 / 12.0

    @property
    def mass_per_length(self) -> Array:
        """mu = mass / span [kg/m]."""
        return self.mass / self.span

    @property
    def gauge_names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.gauges)
