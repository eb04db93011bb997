r"""Wing geometry, material and sensors.

Frames (DESIGN.md): x chordwise (towards the leading edge), y spanwise measured from the
flapping axis, z normal to the undeformed wing. The clamped root sits at y = `root_offset`; the
free part of the wing occupies y in [root_offset, root_offset + span]. At the spanwise fraction
$s = (y - y_{root})/L$ the section spans x in [x_le(s) - c(s), x_le(s)]; the default leading
edge x_le = c/2 centres the chord on x = 0.

Sections that vary along the span are given at `stations` (fractions of the span, 0 and 1
included); every per-station quantity is linear in between. A section is the plate (thickness t,
modulus E, density rho) plus any `Layer`s bonded to it (a leading-edge beam or rod, a membrane,
a strain-gauge patch). `Wing.section(s)` gives the composite beam properties:

- neutral-axis height $z_{na} = \sum E_i A_i z_i / \sum E_i A_i$ (plate mid-plane z = 0; a layer
  on the top surface has its centroid at $z_i = t/2 + h_i/2$);
- bending stiffness $EI = \sum E_i [I_i + A_i (z_i - z_{na})^2]$ (plane sections across the
  whole section, Euler-Bernoulli);
- torsional stiffness $GJ = \sum G_i J_i$ (St-Venant, each part about its own centroid;
  $J = a b^3[1/3 - 0.21 (b/a)(1 - b^4/(12 a^4))]$ for an $a \times b$ rectangle, Roark table
  10.1, $\pi d^4/32$ for a rod), a lower bound for bonded parts;
- mass per length $\mu = \sum \rho_i A_i$, mass centre $x_{cg} = \sum \rho_i A_i x_i / \mu$;
- elastic axis $x_{ea} = \sum (EI)_i x_i / \sum (EI)_i$, the flexural centre of parallel members
  that share a transverse load in proportion to their bending stiffness;
- polar mass moment about the elastic axis
  $I_{ea} = \sum \rho_i A_i [r_i^2 + (x_i - x_{ea})^2 + (z_i - z_{na})^2]$ with
  $r_i^2 = (w_i^2 + h_i^2)/12$ (rectangle) or $d^2/8$ (rod).
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._checks import check_finite, check_nonnegative, check_positive, concrete
from .errors import InputError
from .params import check_leaf

#: names of the tip outputs of `FlappingWing.output`; a gauge may not take them.
TIP_DEFLECTION_NAMES = ("tip", "tip_deflection")
TIP_TWIST_NAMES = ("twist", "tip_twist")
RESERVED_NAMES = TIP_DEFLECTION_NAMES + TIP_TWIST_NAMES
SIDES = ("top", "bottom", "mid")
SHAPES = ("rect", "round")


def _f(x) -> Array:
    return jnp.asarray(x, dtype=jnp.float64)


def _opt(x):
    return None if x is None else jnp.asarray(x, dtype=jnp.float64)


class StrainGauge(eqx.Module):
    """A uniaxial strain gauge bonded to the wing.

    **Arguments:**

    - `name`: label used for outputs (`sol.harmonics(name, ...)`).
    - `y`: position of the centre of the gauge grid, measured from the clamped root along the
      span [m].
    - `length`: grid length along the span [m]; the modelled strain is the average over the grid.
    - `x`: chordwise position of the grid centre in the wing frame [m] (default 0).
    - `angle`: direction of the grid measured from the span axis towards +x [rad] (default 0,
      spanwise). The gauge reads $\\cos^2\\beta\\,\\varepsilon_{yy} + \\sin\\beta\\cos\\beta\\,
      \\gamma_{xy}$.
    - `grid_height`: height of the grid above the bonded surface of the plate [m] (default 0:
      the grid of a bonded foil gauge lies on its thin backing, under the encapsulation).
    - `side`: `"top"` (+z surface, default) or `"bottom"`.
    """

    # static: a label, chooses which output row is returned, never traced.
    name: str = eqx.field(static=True)
    y: Float[Array, ""] = eqx.field(converter=_f)
    length: Float[Array, ""] = eqx.field(converter=_f)
    x: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    angle: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    grid_height: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    side: str = eqx.field(static=True, default="top")

    def __check_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"gauges.name must be a non-empty string, got {self.name!r}")
        if self.name in RESERVED_NAMES:
            raise InputError(f"gauges.name {self.name!r} is reserved for the tip output")
        check_nonnegative(f"gauges[{self.name}].y", self.y)
        check_positive(f"gauges[{self.name}].length", self.length)
        check_finite(f"gauges[{self.name}].x", self.x)
        check_finite(f"gauges[{self.name}].angle", self.angle)
        check_nonnegative(f"gauges[{self.name}].grid_height", self.grid_height)
        if self.side not in ("top", "bottom"):
            raise InputError(f"gauges[{self.name}].side must be top or bottom, got {self.side!r}")


class Layer(eqx.Module):
    """A part bonded to the plate: a leading-edge beam or rod, a membrane, a gauge patch.

    Per-station quantities (`thickness`, `width`, `x`) are a number or one value per wing
    station.

    **Arguments:**

    - `name`: label (used in error messages).
    - `thickness`: height of the part normal to the plate [m]; the diameter of a `"round"` rod.
    - `youngs_modulus`: [Pa]. `density`: [kg/m^3].
    - `width`: chordwise width [m]; `None` covers the local chord (a membrane). Ignored for rods.
    - `x`: chordwise position of the part's centre in the wing frame [m]; `None` centres it on
      the local chord.
    - `start`, `end`: spanwise extent as fractions of the span (default 0 and 1).
    - `shear_modulus`: [Pa]; default $E/(2(1+\\nu))$ with `poisson_ratio` (default 0.3).
    - `shape`: `"rect"` (default) or `"round"`.
    - `side`: `"top"` (default), `"bottom"` or `"mid"` (embedded at the mid-plane).
    """

    name: str = eqx.field(static=True)
    thickness: Float[Array, "*k"] = eqx.field(converter=_f)
    youngs_modulus: Float[Array, ""] = eqx.field(converter=_f)
    density: Float[Array, ""] = eqx.field(converter=_f)
    width: Float[Array, "*k"] | None = eqx.field(converter=_opt, default=None)
    x: Float[Array, "*k"] | None = eqx.field(converter=_opt, default=None)
    start: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    end: Float[Array, ""] = eqx.field(converter=_f, default=1.0)
    shear_modulus: Float[Array, ""] | None = eqx.field(converter=_opt, default=None)
    poisson_ratio: Float[Array, ""] = eqx.field(converter=_f, default=0.3)
    shape: str = eqx.field(static=True, default="rect")
    side: str = eqx.field(static=True, default="top")

    def __check_init__(self):
        key = f"wing.layers[{self.name}]"
        check_leaf("wing.layers.*.thickness", self.thickness, f"{key}.thickness")
        check_positive(f"{key}.youngs_modulus", self.youngs_modulus)
        check_nonnegative(f"{key}.density", self.density)
        if self.width is not None:
            check_leaf("wing.layers.*.width", self.width, f"{key}.width")
        if self.shear_modulus is not None:
            check_positive(f"{key}.shear_modulus", self.shear_modulus)
        nu = concrete(self.poisson_ratio)
        if nu is not None and not (-1.0 < float(nu) < 0.5):
            raise InputError(f"{key}.poisson_ratio must lie in (-1, 0.5), got {float(nu):g}")
        if self.shape not in SHAPES:
            raise InputError(f"{key}.shape must be one of {', '.join(SHAPES)}, got {self.shape!r}")
        if self.side not in SIDES:
            raise InputError(f"{key}.side must be one of {', '.join(SIDES)}, got {self.side!r}")
        s0, s1 = concrete(self.start), concrete(self.end)
        if s0 is not None and s1 is not None and not (0.0 <= s0 < s1 <= 1.0):
            raise InputError(
                f"{key}.start/end must satisfy 0 <= start < end <= 1 (fractions of the span), "
                f"got {float(s0):g}, {float(s1):g}"
            )

    @property
    def shear(self) -> Array:
        if self.shear_modulus is not None:
            return self.shear_modulus
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))


class Section(NamedTuple):
    """Composite beam section properties at spanwise fractions s (each an array like s)."""

    chord: Array  # [m]
    leading_edge: Array  # x of the leading edge [m]
    thickness: Array  # plate thickness [m]
    EI: Array  # bending stiffness [N m^2]
    GJ: Array  # torsional stiffness [N m^2]
    mass_per_length: Array  # [kg/m]
    x_cg: Array  # chordwise mass centre [m]
    x_ea: Array  # elastic axis [m]
    z_na: Array  # neutral-axis height above the plate mid-plane [m]
    polar_moment: Array  # polar mass moment per length about the elastic axis [kg m]
    x2_moment: Array  # int x^2 dm per length [kg m]
    warping: Array  # E Gamma: sum (EI)_i [(x_i - x_ea)^2 + w_i^2/12] [N m^4]


def _torsion_constant_rect(w, h):
    a, b = jnp.maximum(w, h), jnp.minimum(w, h)
    r = b / a
    return a * b**3 * (1.0 / 3.0 - 0.21 * r * (1.0 - r**4 / 12.0))


class Wing(eqx.Module):
    """A cantilevered wing: plate planform and material per spanwise station, layers, gauges.

    Per-station arguments (`chord`, `thickness`, `youngs_modulus`, `density`, `leading_edge`)
    are a number (uniform) or one value per entry of `stations`.

    **Arguments:**

    - `span`: free (unclamped) length [m].
    - `chord`: chord [m].
    - `thickness`: plate thickness [m].
    - `youngs_modulus`: plate Young's modulus [Pa].
    - `mass`: mass of the free part of the plate [kg] (layers add their own); give this or
      `density`.
    - `density`: plate density [kg/m^3]; give this or `mass`.
    - `root_offset`: distance from the flapping axis to the clamped root [m] (>= 0).
    - `gauges`: tuple of `StrainGauge`.
    - `stations`: spanwise fractions (0 first, 1 last, increasing) for per-station values.
    - `leading_edge`: x of the leading edge [m] (default: chord/2, the chord centred on x = 0).
    - `shear_modulus` [Pa] or `poisson_ratio` (default 0.3, $G = E/(2(1+\\nu))$) of the plate.
    - `layers`: tuple of `Layer`.
    """

    span: Float[Array, ""] = eqx.field(converter=_f)
    chord: Float[Array, "*k"] = eqx.field(converter=_f)
    thickness: Float[Array, "*k"] = eqx.field(converter=_f)
    youngs_modulus: Float[Array, "*k"] = eqx.field(converter=_f)
    mass: Float[Array, ""] | None = eqx.field(converter=_opt, default=None)
    root_offset: Float[Array, ""] = eqx.field(converter=_f, default=0.0)
    gauges: tuple[StrainGauge, ...] = ()
    density: Float[Array, "*k"] | None = eqx.field(converter=_opt, default=None)
    stations: Float[Array, " k"] | None = eqx.field(converter=_opt, default=None)
    leading_edge: Float[Array, "*k"] | None = eqx.field(converter=_opt, default=None)
    shear_modulus: Float[Array, ""] | None = eqx.field(converter=_opt, default=None)
    poisson_ratio: Float[Array, ""] = eqx.field(converter=_f, default=0.3)
    layers: tuple[Layer, ...] = ()

    def __check_init__(self):
        for key in ("span", "chord", "thickness", "youngs_modulus", "root_offset"):
            check_leaf(f"wing.{key}", getattr(self, key))
        if self.mass is None and self.density is None:
            raise InputError("wing needs wing.mass or wing.density")
        if self.mass is not None and self.density is not None:
            raise InputError("wing.mass and wing.density are both given; give one")
        if self.mass is not None:
            check_leaf("wing.mass", self.mass)
        if self.density is not None:
            check_leaf("wing.density", self.density)
        if self.shear_modulus is not None:
            check_positive("wing.shear_modulus", self.shear_modulus)
        nu = concrete(self.poisson_ratio)
        if nu is not None and not (-1.0 < float(nu) < 0.5):
            raise InputError(f"wing.poisson_ratio must lie in (-1, 0.5), got {float(nu):g}")
        k = self._check_stations()
        for key in ("chord", "thickness", "youngs_modulus", "density", "leading_edge"):
            self._check_station_array(f"wing.{key}", getattr(self, key), k)
        for layer in self.layers:
            for key in ("thickness", "width", "x"):
                self._check_station_array(f"wing.layers[{layer.name}].{key}",
                                          getattr(layer, key), k)
        names = [g.name for g in self.gauges]
        if len(set(names)) != len(names):
            raise InputError(f"gauges.name must be unique, got {names}")
        lnames = [la.name for la in self.layers]
        if len(set(lnames)) != len(lnames):
            raise InputError(f"wing.layers names must be unique, got {lnames}")
        self._check_geometry()

    def _check_stations(self) -> int | None:
        if self.stations is None:
            return None
        s = concrete(self.stations)
        if s is None:
            return int(self.stations.shape[-1])
        if s.ndim != 1 or s.size < 2:
            raise InputError(f"wing.stations must list at least 2 fractions, got {s.tolist()}")
        if not np.all(np.isfinite(s)) or abs(s[0]) > 1e-12 or abs(s[-1] - 1) > 1e-12:
            raise InputError(f"wing.stations must run from 0 to 1, got {s.tolist()}")
        if np.any(np.diff(s) <= 0):
            raise InputError(f"wing.stations must be increasing, got {s.tolist()}")
        return s.size

    @staticmethod
    def _check_station_array(key, value, k):
        if value is None or jnp.ndim(value) == 0:
            return
        if k is None:
            raise InputError(f"{key} has {jnp.shape(value)[-1]} values but wing.stations "
                              "is not given")
        if jnp.ndim(value) != 1 or jnp.shape(value)[-1] != k:
            raise InputError(f"{key} has {jnp.shape(value)[-1:]} values for {k} wing.stations")

    def _check_geometry(self):
        span = concrete(self.span)
        if span is None:
            return
        s = np.linspace(0, 1, 201)
        st = None if self.stations is None else concrete(self.stations)
        if self.stations is not None and st is None:
            return
        if st is not None:
            s = np.union1d(s, st)

        def at(v):
            c = concrete(v)
            if c is None:
                return None
            return np.full_like(s, float(c)) if c.ndim == 0 else np.interp(s, st, c)

        chord = at(self.chord)
        le = chord / 2 if self.leading_edge is None else at(self.leading_edge)
        if chord is None or le is None:
            return
        te = le - chord
        for layer in self.layers:
            s0, s1 = concrete(layer.start), concrete(layer.end)
            inside = (s >= s0 - 1e-12) & (s <= s1 + 1e-12)
            if layer.shape == "round":
                w = at(layer.thickness)
            else:
                w = chord if layer.width is None else at(layer.width)
            xc = (le + te) / 2 if layer.x is None else at(layer.x)
            if w is None or xc is None:
                continue
            bad = inside & ((xc + w / 2 > le + 1e-9) | (xc - w / 2 < te - 1e-9))
            if np.any(bad):
                i = int(np.argmax(bad))
                raise InputError(
                    f"wing.layers[{layer.name}] lies outside the chord at station {s[i]:.4g} "
                    f"(part [{xc[i] - w[i] / 2:.4g}, {xc[i] + w[i] / 2:.4g}] m, chord "
                    f"[{te[i]:.4g}, {le[i]:.4g}] m)"
                )
        for g in self.gauges:
            y, length, gx = concrete(g.y), concrete(g.length), concrete(g.x)
            if y is None or length is None or gx is None:
                continue
            if y - length / 2 < -1e-12 or y + length / 2 > span + 1e-12:
                raise InputError(
                    f"gauges[{g.name}] grid [{y - length / 2:g}, {y + length / 2:g}] m "
                    f"lies off the wing (span {float(span):g} m from the clamped root)"
                )
            si = y / span
            lei, tei = np.interp(si, s, le), np.interp(si, s, te)
            if gx > lei + 1e-12 or gx < tei - 1e-12:
                raise InputError(
                    f"gauges[{g.name}].x = {float(gx):g} m lies off the chord "
                    f"[{tei:g}, {lei:g}] m at y = {float(y):g} m"
                )

    # ---- per-station interpolation -------------------------------------------------------
    @property
    def uniform(self) -> bool:
        """True for a plain uniform plate (no layers, no per-station values)."""
        per_station = any(
            v is not None and jnp.ndim(v) > 0
            for v in (self.chord, self.thickness, self.youngs_modulus, self.density,
                      self.leading_edge)
        )
        return not per_station and not self.layers

    def _interp(self, value, s):
        if jnp.ndim(value) == 0:
            return jnp.broadcast_to(value, jnp.shape(s)).astype(jnp.float64)
        return jnp.interp(s, self.stations, value)

    def plate_density(self) -> Array:
        """Plate density [kg/m^3]: given, or `mass` over the plate volume."""
        if self.density is not None:
            return self.density
        if self.stations is None:
            return self.mass / (self.span * self.chord * self.thickness)
        # volume = L int c t ds with c, t linear between stations (exact Simpson per interval).
        s = self.stations
        c, t = self._interp(self.chord, s), self._interp(self.thickness, s)
        ds = jnp.diff(s)
        integrand = (c[:-1] * t[:-1] + c[1:] * t[1:]) / 3 + (c[:-1] * t[1:] + c[1:] * t[:-1]) / 6
        return self.mass / (self.span * jnp.sum(ds * integrand))

    def section(self, s) -> Section:
        """Composite section properties at spanwise fractions `s` (array) [SI units]."""
        s = jnp.asarray(s, dtype=jnp.float64)
        c = self._interp(self.chord, s)
        t = self._interp(self.thickness, s)
        E = self._interp(self.youngs_modulus, s)
        rho = self._interp(self.plate_density(), s)
        le = c / 2 if self.leading_edge is None else self._interp(self.leading_edge, s)
        G = (self.shear_modulus if self.shear_modulus is not None
             else E / (2.0 * (1.0 + self.poisson_ratio)))
        G = jnp.broadcast_to(G, s.shape)
        # parts: (E, G, rho, A, I_own, J, z, x, r2) with an activity mask.
        parts = [(jnp.ones_like(s), E, G, rho, c * t, c * t**3 / 12,
                  _torsion_constant_rect(c, t), jnp.zeros_like(s), le - c / 2,
                  (c**2 + t**2) / 12)]
        for la in self.layers:
            h = self._interp(la.thickness, s)
            active = ((s >= la.start - 1e-12) & (s <= la.end + 1e-12)).astype(jnp.float64)
            if la.shape == "round":
                A, Iown, J, r2 = jnp.pi * h**2 / 4, jnp.pi * h**4 / 64, jnp.pi * h**4 / 32, h**2 / 8
            else:
                w = c if la.width is None else self._interp(la.width, s)
                A, Iown = w * h, w * h**3 / 12
                J, r2 = _torsion_constant_rect(w, h), (w**2 + h**2) / 12
            z = {"top": (t + h) / 2, "bottom": -(t + h) / 2, "mid": jnp.zeros_like(s)}[la.side]
            x = le - c / 2 if la.x is None else self._interp(la.x, s)
            parts.append((active, la.youngs_modulus, la.shear, la.density, A, Iown, J, z, x, r2))
        EA = sum(a * Ei * A for a, Ei, _, _, A, *_ in parts)
        z_na = sum(a * Ei * A * z for a, Ei, _, _, A, _, _, z, _, _ in parts) / EA
        EIs = [a * Ei * (Io + A * (z - z_na) ** 2) for a, Ei, _, _, A, Io, _, z, _, _ in parts]
        EI = sum(EIs)
        x_ea = sum(e * p[8] for e, p in zip(EIs, parts, strict=True)) / EI
        GJ = sum(a * Gi * J for a, _, Gi, _, _, _, J, _, _, _ in parts)
        ms = [a * r * A for a, _, _, r, A, *_ in parts]
        mu = sum(ms)
        x_cg = sum(m * p[8] for m, p in zip(ms, parts, strict=True)) / mu
        ip = sum(m * (p[9] + (p[8] - x_ea) ** 2 + (p[7] - z_na) ** 2)
                 for m, p in zip(ms, parts, strict=True))
        # chordwise width of each part (the diameter of a rod)
        widths = [c] + [self._interp(la.thickness, s) if la.shape == "round"
                        else (c if la.width is None else self._interp(la.width, s))
                        for la in self.layers]
        warping = sum(ei * ((p[8] - x_ea) ** 2 + wd**2 / 12)
                      for ei, p, wd in zip(EIs, parts, widths, strict=True))
        # chordwise second moment: a part of width w about its centre adds m w^2/12 (rect) or
        # m d^2/16 (rod), plus m x^2.
        rods = [False] + [la.shape == "round" for la in self.layers]
        x2 = sum(m * (wd**2 / (16 if rod else 12) + p[8] ** 2)
                 for m, p, wd, rod in zip(ms, parts, widths, rods, strict=True))
        return Section(chord=c, leading_edge=le, thickness=t, EI=EI, GJ=GJ,
                       mass_per_length=mu, x_cg=x_cg, x_ea=x_ea, z_na=z_na,
                       polar_moment=ip, x2_moment=x2, warping=warping)

    # ---- uniform-plate shortcuts (the analytic cantilever) --------------------------------
    @property
    def bending_stiffness(self) -> Array:
        """EI of the plain rectangular plate section [N m^2] (uniform wings)."""
        return self.youngs_modulus * self.chord * self.thickness**3 / 12.0

    @property
    def mass_per_length(self) -> Array:
        """Plate mass per length [kg/m] (uniform wings)."""
        return self.plate_density() * self.chord * self.thickness

    @property
    def total_mass(self) -> Array:
        """Mass of the free part of the wing, plate and layers [kg] (Gauss quadrature)."""
        xg, wg = np.polynomial.legendre.leggauss(8)
        edges = np.linspace(0.0, 1.0, 65)
        s = jnp.asarray(((edges[:-1, None] + edges[1:, None]) + np.diff(edges)[:, None] * xg)
                        .ravel() / 2)
        w = jnp.asarray((np.diff(edges)[:, None] * wg / 2).ravel())
        return self.span * jnp.sum(w * self.section(s).mass_per_length)

    @property
    def gauge_names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.gauges)
