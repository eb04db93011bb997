"""The `Modes` container: what the modal equations need, on a fixed quadrature.

`Modes` holds everything the modal equations need, sampled once at fixed quadrature points so
that every integral in the vector field is a weighted sum. Its builders are the analytic
cantilever (`flapjax.modes.cantilever`), beam finite elements (`flapjax.modes.beam`) and external
mode tables (`flapjax.modes.table`).
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._checks import concrete
from ..errors import InputError
from ..params import check_leaf
from ..wing import Wing


class Modes(eqx.Module):
    """Modal description of the wing, sampled at fixed quadrature points.

    The shapes $W_k(x, y)$ are sampled at area quadrature points $(x_j, y_j)$ with weights
    $a_j$ [m^2], so $\\int p\\,W_k\\,dA \\approx \\sum_j a_j p_j W_k(x_j, y_j)$ (aerodynamic
    pressure). The rigid-body inertial load needs only three mass moments of each mode, which
    are stored exactly instead of a mass quadrature.

    **Arguments:**

    - `natural_frequency`: $\\omega_k$ [rad/s], shape (n,).
    - `damping_ratio`: viscous modal damping ratios $\\zeta_k$ [-], shape (n,).
    - `x`, `y`: quadrature points: chordwise position and spanwise distance from the flapping
      axis [m], shape (m,).
    - `area`: area weights [m^2], shape (m,).
    - `shape`: mass-normalised mode shapes $W_k(x_j, y_j)$ [kg$^{-1/2}$], shape (n, m).
    - `mass_moment_0`, `mass_moment_x`, `mass_moment_y`: $\\int W_k\\,dm$,
      $\\int x W_k\\,dm$, $\\int y W_k\\,dm$ [kg$^{1/2}$, kg$^{1/2}$ m, kg$^{1/2}$ m], shape (n,).
    - `tip_shape`: $W_k$ at the wing tip on x = 0 [kg$^{-1/2}$], shape (n,).
    - `gauge_strain`: modal strain $\\varepsilon_k$ at each gauge, strain per unit $q_k$
      [kg$^{-1/2}$], shape (g, n).
    - `gauge_names`: names of the gauges, in row order of `gauge_strain`.
    - `tip_twist`: twist $\\partial W_k/\\partial x$ of the tip section per unit $q_k$
      [rad kg$^{-1/2}$], shape (n,); zero for the analytic cantilever.
    - `shape_dx`: chordwise slope $\\partial W_k/\\partial x$ at the points [kg$^{-1/2}$],
      shape (n, m) (the local twist of the section); `chord`, `leading_edge`: local chord and x
      of the leading edge at the points [m], shape (m,). Used by strip-theory aerodynamics.
    - `character`: one word per mode, `"bending"`, `"torsion"` or `"coupled"` (see
      `mode_character`; plate modes also `"chordwise"` and `"in-plane"`).

    Modes that also move in the wing's plane (plate modes, `flapjax.modes.plate`) carry, with
    $\\phi_k = (U_k, V_k, W_k)$ the displacement field of mode k (mass-normalised,
    $\\int\\phi_j\\cdot\\phi_k\\,dm = \\delta_{jk}$):

    - `inplane_shape`: $(U_k, V_k)$ at the quadrature points [kg$^{-1/2}$], shape (n, 2, m).
    - `inplane_moment`: $\\int (U_k, V_k)\\,(1, x, y)\\,dm$, shape (n, 2, 3) [kg$^{1/2}$,
      kg$^{1/2}$ m, kg$^{1/2}$ m] (the z row is `mass_moment_0/x/y`).
    - `mass_coupling`: $B_{kj,il} = \\int\\phi_{k,i}\\,\\phi_{j,l}\\,dm$, shape (n, n, 3, 3) [-]
      (the rotating-frame couplings of the modal equation, `flapjax.model`).
    - `chord_line`: W of each strip's deformed chord line (leading edge to trailing edge)
      extended to x = 0, per point [kg$^{-1/2}$], shape (n, m); with `shape_dx` the chord
      line's slope, strip theory sees the section as that straight line (camber left out).

    All four are None for transverse-only modes (cantilever, beam, table), whose modal equation
    is then exactly the transverse one.

    - `strip_points` (static, default 1): the points come in consecutive groups of this many
      that lie on one strip, i.e. share `y`, `chord`, `leading_edge` and the strip's chord
      line (`reference_shape`, `slope`). Strip-theory aerodynamics then evaluates its
      (nonlinear) section forces once per strip instead of once per point
      (`flapjax.aero.strip_sections`); 1 (every point its own strip) is always correct.
    """

    natural_frequency: Float[Array, " n"]
    damping_ratio: Float[Array, " n"]
    x: Float[Array, " m"]
    y: Float[Array, " m"]
    area: Float[Array, " m"]
    shape: Float[Array, "n m"]
    mass_moment_0: Float[Array, " n"]
    mass_moment_x: Float[Array, " n"]
    mass_moment_y: Float[Array, " n"]
    tip_shape: Float[Array, " n"]
    gauge_strain: Float[Array, "g n"]
    tip_twist: Float[Array, " n"] | None = None
    shape_dx: Float[Array, "n m"] | None = None
    chord: Float[Array, " m"] | None = None
    leading_edge: Float[Array, " m"] | None = None
    inplane_shape: Float[Array, "n 2 m"] | None = None
    inplane_moment: Float[Array, "n 2 3"] | None = None
    mass_coupling: Float[Array, "n n 3 3"] | None = None
    chord_line: Float[Array, "n m"] | None = None
    # static: labels that select output rows; they never change inside a compiled function.
    gauge_names: tuple[str, ...] = eqx.field(static=True, default=())
    character: tuple[str, ...] = eqx.field(static=True, default=())
    strip_points: int = eqx.field(static=True, default=1)

    def __check_init__(self):
        check_leaf("modes.natural_frequency", self.natural_frequency)
        k = self.strip_points
        if not isinstance(k, int) or isinstance(k, bool) or k < 1 or self.y.shape[-1] % k:
            raise InputError(f"modes.strip_points must be a positive integer that divides the "
                             f"{self.y.shape[-1]} quadrature points, got {k!r}")
        if k > 1:
            for name in ("y", "chord", "leading_edge"):
                v = getattr(self, name)
                v = None if v is None else concrete(v)
                if v is None:
                    continue
                g = v.reshape(v.shape[:-1] + (-1, k))
                if np.any(g != g[..., :1]):
                    raise InputError(f"modes.strip_points = {k}: modes.{name} differs between "
                                     "the points of a strip")
        check_leaf("modes.damping_ratio", self.damping_ratio)
        if self.damping_ratio.shape != self.natural_frequency.shape:
            raise InputError(
                f"modes.damping_ratio has {self.damping_ratio.shape[-1:]} values for "
                f"{self.natural_frequency.shape[-1:]} modes"
            )

    @property
    def count(self) -> int:
        return self.natural_frequency.shape[-1]

    def integral_dA(self, p: Array) -> Array:
        """$\\int W_k p\\,dA$ for a pressure p [Pa] at the quadrature points; shape (n,)."""
        return self.shape @ (self.area * p)

    def slope(self) -> Array:
        """Chordwise slope of each strip's chord line at the points, $W_{k,x}$ [kg$^{-1/2}$],
        shape (n, m); zeros for modes without one."""
        return jnp.zeros_like(self.shape) if self.shape_dx is None else self.shape_dx

    def reference_shape(self) -> Array:
        r"""W of each point's strip chord line at x = 0 [kg$^{-1/2}$], shape (n, m): the
        strip's chord line is $W_{ref} + x\,W_{,x}$. `chord_line` where the modes carry one
        (plate modes, whose sections also camber), else $W - x W_{,x}$ (exact for beam modes,
        whose sections stay straight)."""
        if self.chord_line is not None:
            return self.chord_line
        return self.shape - self.x * self.slope()

    def gauge_index(self, name: str) -> int:
        try:
            return self.gauge_names.index(name)
        except ValueError:
            raise InputError(
                f"unknown sensor {name!r}; gauges are {list(self.gauge_names)}"
            ) from None

    def select(self, keep) -> Modes:
        """A copy with only the modes `keep` (0-based indices in the order of the modes,
        increasing, unique), e.g. the first bending and torsion modes and the first in-plane
        mode of a plate (`[modes] select`). Every per-mode field is sliced alike."""
        idx = check_select(keep, self.count)
        ix = jnp.asarray(idx)
        per_mode = ("natural_frequency", "damping_ratio", "shape", "mass_moment_0",
                    "mass_moment_x", "mass_moment_y", "tip_shape", "tip_twist", "shape_dx",
                    "inplane_shape", "inplane_moment", "chord_line")
        changes = {k: getattr(self, k)[ix] for k in per_mode if getattr(self, k) is not None}
        changes["gauge_strain"] = self.gauge_strain[:, ix]
        if self.mass_coupling is not None:
            changes["mass_coupling"] = self.mass_coupling[ix][:, ix]
        if self.character:
            changes["character"] = tuple(self.character[i] for i in idx)
        return dataclasses.replace(self, **changes)

    def with_measured(self, natural_frequency_hz=None, damping_ratio=None) -> Modes:
        """A copy with measured natural frequencies [Hz] and/or damping ratios substituted."""
        out = self
        n = self.count
        if natural_frequency_hz is not None:
            f = jnp.atleast_1d(jnp.asarray(natural_frequency_hz, dtype=jnp.float64))
            if f.shape != (n,):
                raise InputError(
                    f"modes.natural_frequency_hz has {f.shape[0]} values for modes.count = {n}"
                )
            check_leaf("modes.natural_frequency_hz", f)
            out = eqx.tree_at(lambda m: m.natural_frequency, out, 2 * jnp.pi * f)
        if damping_ratio is not None:
            out = eqx.tree_at(lambda m: m.damping_ratio, out, _damping(damping_ratio, n))
        return out


def _damping(damping_ratio, count: int) -> Array:
    zeta_c = concrete(damping_ratio)
    if zeta_c is not None and zeta_c.ndim >= 1 and zeta_c.shape != (count,):
        raise InputError(
            f"modes.damping_ratio has {zeta_c.size} values for modes.count = {count}"
        )
    zeta = jnp.broadcast_to(jnp.asarray(damping_ratio, dtype=jnp.float64), (count,))
    check_leaf("modes.damping_ratio", zeta)
    return zeta


def check_select(keep, count: int) -> tuple[int, ...]:
    try:
        idx = tuple(int(i) for i in keep)
        ok = all(float(i) == int(i) and not isinstance(i, bool) for i in keep)
    except (TypeError, ValueError):
        ok, idx = False, ()
    if not ok or not idx or list(idx) != sorted(set(idx)) or idx[0] < 0 or idx[-1] >= count:
        raise InputError(f"modes.select must list increasing, unique mode indices in "
                         f"0..{count - 1} (modes.count = {count}), got {keep!r}")
    return idx


def check_count(count) -> int:
    if not isinstance(count, (int, np.integer)) or isinstance(count, bool) or count < 1:
        raise InputError(f"modes.count must be a positive integer, got {count!r}")
    return int(count)


def mode_character(x, y, area, shape, threshold: float = 0.1,
                   inplane=None) -> tuple[str, ...]:
    """One word per mode from the chordwise variation of its shape (numpy, static).

    At each spanwise station (points sharing a y) the shape is split into its area-weighted
    chordwise mean (bending) and the rest (twist, chordwise bending). A mode whose twist part
    carries less than `threshold` of $\\int W^2 dA$ is `"bending"`, more than `1 - threshold`
    is `"torsion"`, otherwise `"coupled"`.

    With `inplane` (U, V) at the points (n, 2, m) (plate modes): a mode whose
    $\\int(U^2 + V^2)dA$ exceeds half of $\\int(U^2 + V^2 + W^2)dA$ is `"in-plane"`. Otherwise
    W is split per station into its mean (bending), its area-weighted least-squares linear part
    in x (torsion) and the rest (chordwise bending); the largest part names the mode when it
    carries more than `1 - threshold` of $\\int W^2 dA$; else `"chordwise"` when the chordwise
    part is the largest, `"coupled"` otherwise.
    """
    x, y, a, W = (np.asarray(v, dtype=float) for v in (x, y, area, shape))
    keys = np.round(y / (np.max(np.abs(y)) + 1e-300), 10)
    _, inv = np.unique(keys, return_inverse=True)
    if inplane is not None:
        return _plate_character(x, a, W, np.asarray(inplane, dtype=float), inv, threshold)
    out = []
    for Wk in W:
        total = np.sum(a * Wk**2)
        wsum = np.bincount(inv, a)
        mean = np.bincount(inv, a * Wk) / wsum
        twist = np.sum(a * (Wk - mean[inv]) ** 2)
        f = twist / total if total > 0 else 0.0
        out.append("bending" if f < threshold else "torsion" if f > 1 - threshold else "coupled")
    return tuple(out)


def _plate_character(x, a, W, UV, inv, threshold) -> tuple[str, ...]:
    wsum = np.bincount(inv, a)
    xm = np.bincount(inv, a * x) / wsum
    dx = x - xm[inv]
    sxx = np.bincount(inv, a * dx**2)
    out = []
    for Wk, Pk in zip(W, UV, strict=True):
        w2 = np.sum(a * Wk**2)
        p2 = np.sum(a * (Pk**2).sum(0))
        if p2 > 0.5 * (w2 + p2):
            out.append("in-plane")
            continue
        mean = np.bincount(inv, a * Wk) / wsum
        slope = np.bincount(inv, a * dx * Wk) / np.where(sxx > 0, sxx, 1.0)
        lin = slope[inv] * dx
        parts = np.array([np.sum(a * mean[inv] ** 2), np.sum(a * lin**2),
                          np.sum(a * (Wk - mean[inv] - lin) ** 2)]) / max(w2, 1e-300)
        names = ("bending", "torsion", "chordwise")
        k = int(np.argmax(parts))
        if parts[k] > 1 - threshold:
            out.append(names[k])
        else:
            out.append("chordwise" if k == 2 else "coupled")
    return tuple(out)


def gauge_strain_rows(wing: Wing, curvature_fn, twist_rate_fn) -> Array:
    """Modal strain per gauge (g, n) from the mean curvature and twist rate over each grid.

    `curvature_fn(g)` returns the mean of $-(z_g - z_{na}) w''$ over the grid of gauge g and
    `twist_rate_fn(g)` the mean of $\\theta'$ (each shape (n,)). The gauge reads
    $\\cos^2\\beta\\,\\varepsilon_{yy} + \\sin\\beta\\cos\\beta\\,\\gamma_{xy}$ with the
    Kirchhoff shear $\\gamma_{xy} = -2 z_g \\theta'$ at the grid height $z_g$ above the plate
    mid-plane.
    """
    rows = []
    for g in wing.gauges:
        eps = curvature_fn(g)
        c, s = jnp.cos(g.angle), jnp.sin(g.angle)
        if twist_rate_fn is None:
            rows.append(c**2 * eps)
        else:
            t = wing.section(jnp.atleast_1d(g.y / wing.span)).thickness[0]
            zg = (t / 2 + g.grid_height) * (1.0 if g.side == "top" else -1.0)
            rows.append(c**2 * eps + s * c * (-2.0 * zg * twist_rate_fn(g)))
    return jnp.stack(rows)
