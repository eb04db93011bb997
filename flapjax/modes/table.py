r"""Modes from a table exported by an FE program (ABAQUS, COMSOL, ANSYS, ...).

File layout (CSV, `#` lines are comments; one column per mode after the first four)::

    kind,name,x,y,mode_1,mode_2,...
    frequency_hz,,,,31.5,88.2          # required: natural frequencies [Hz]
    damping_ratio,,,,0.01,0.02         # optional: modal damping ratios [-]
    shape,,0.010,0.000,0.0,0.0         # mode-shape values W_k(x, y) [any consistent unit]
    shape,,0.010,0.005,1.3e-3,-2.2e-3
    ...
    strain,gauge,,,-15.2,40.1          # optional: modal strain at a gauge, same scale as shape

`x` is the chordwise position in the wing frame (towards the leading edge) and `y` the spanwise
distance from the clamped root [m], as for gauges. Shapes may have any scale: with
`normalise="apply"` (default) each mode (and its strain rows) is scaled to unit generalised mass
$\int W_k^2\,dm = 1$ with the mass distribution of the `Wing`; `"check"` requires the table to be
mass-normalised already (to `NORMALISATION_TOL`); `"none"` takes it as is.

Interpolation onto the quadrature points, in the normalised coordinates
$s = y/L$, $\xi = (x - x_{te}(s))/c(s)$ (the planform mapped to the unit square):
a tensor-product cubic spline when the points form a grid in $(s, \xi)$ (the usual export of a
mapped mesh), a Clough-Tocher C1 interpolant of the scattered points otherwise, and a spanwise
spline alone when all points share one $\xi$ (a beam export). Points must cover the wing:
include the root, the tip, the leading and the trailing edge.

Mass integrals use, at each spanwise Gauss point, two chordwise points $x_{cg} \pm r$ with
$r^2 = \int x^2 dm/\mu - x_{cg}^2$ and half the mass each: exact for shapes linear along the
chord at each station. A gauge without a strain row gets
$-(z_g - z_{na})[W_{,y}(y_2) - W_{,y}(y_1)]/(y_2 - y_1)$ from the interpolated shape.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import jax.numpy as jnp
import numpy as np
from scipy.interpolate import CloughTocher2DInterpolator, CubicSpline

from .._checks import concrete
from .._io import csv_rows, excerpt, read_text, write_text
from ..errors import InputError
from ..params import REGISTRY
from ..wing import Wing
from .base import Modes, check_count, mode_character

NORMALISATION_TOL = 1e-3
NORMALISE = ("apply", "check", "none")


@dataclass(frozen=True)
class ModeTable:
    """A mode table in memory (numpy): `frequency_hz` (n,), `x`, `y` (P,) [m], `shape` (P, n),
    optional `damping_ratio` (n,) and `strain` {gauge: (n,)}."""

    frequency_hz: np.ndarray
    x: np.ndarray
    y: np.ndarray
    shape: np.ndarray
    damping_ratio: np.ndarray | None = None
    strain: dict = field(default_factory=dict)

    @property
    def count(self) -> int:
        return int(self.frequency_hz.size)


def _num(text, where):
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{where}: not a number: {excerpt(text, 12)}") from None
    if not math.isfinite(v):
        raise InputError(f"{where}: value must be finite, got {excerpt(text, 12)}")
    return v


def read_mode_table(path) -> ModeTable:
    """Read a mode table CSV (layout in the module docstring); errors name file and line."""
    path = Path(path)
    text = read_text(path, "mode table")  # regular UTF-8 files only: a FIFO never blocks
    rows = [(i + 1, r) for i, r in enumerate(csv_rows(text, path, "mode table"))
            if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise InputError(f"{path}: empty mode table")
    line, header = rows[0]
    header = [h.strip() for h in header]
    if header[:4] != ["kind", "name", "x", "y"] or len(header) < 5:
        # the offending header is not echoed: the path may name any file
        raise InputError(f"{path}:{line}: not a mode table: the header must be "
                          f"kind,name,x,y,mode_1,... (found {len(header)} fields)")
    n = len(header) - 4
    freq = damping = None
    xs, ys, shapes, strain = [], [], [], {}
    for line, r in rows[1:]:
        r = [c.strip() for c in r]
        where = f"{path}:{line}"
        if len(r) != n + 4:
            raise InputError(f"{where}: {len(r) - 4} mode values for {n} modes in the header")
        kind = r[0]
        vals = np.array([_num(v, where) for v in r[4:]])
        if kind == "frequency_hz":
            REGISTRY["modes.natural_frequency_hz"].check(vals, where, "frequency_hz")
            freq = vals
        elif kind == "damping_ratio":
            REGISTRY["modes.damping_ratio"].check(vals, where, "damping_ratio")
            damping = vals
        elif kind == "shape":
            xs.append(_num(r[2], where))
            ys.append(_num(r[3], where))
            shapes.append(vals)
        elif kind == "strain":
            if not r[1]:
                raise InputError(f"{where}: a strain row needs the gauge name")
            strain[r[1]] = vals
        else:
            raise InputError(f"{where}: unknown row kind in column 1 "
                              "(frequency_hz, damping_ratio, shape, strain)")
    if freq is None:
        raise InputError(f"{path}: no frequency_hz row")
    if len(shapes) < 4:
        raise InputError(f"{path}: {len(shapes)} shape rows; at least 4 points are needed")
    return ModeTable(frequency_hz=freq, x=np.array(xs), y=np.array(ys), shape=np.array(shapes),
                     damping_ratio=damping, strain=strain)


def write_mode_table(table: ModeTable, path) -> None:
    """Write `table` in the layout of the module docstring (atomically: no half-written file)."""
    n = table.count
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    out.write("# flapjax mode table: x chordwise, y from the clamped root [m]; "
              "one column per mode\n")
    w.writerow(["kind", "name", "x", "y"] + [f"mode_{k + 1}" for k in range(n)])
    w.writerow(["frequency_hz", "", "", ""] + [repr(float(v)) for v in table.frequency_hz])
    if table.damping_ratio is not None:
        w.writerow(["damping_ratio", "", "", ""] + [repr(float(v)) for v in table.damping_ratio])
    for x, y, row in zip(table.x, table.y, table.shape, strict=True):
        w.writerow(["shape", "", repr(float(x)), repr(float(y))] + [repr(float(v)) for v in row])
    for name, row in table.strain.items():
        w.writerow(["strain", name, "", ""] + [repr(float(v)) for v in row])
    write_text(path, out.getvalue())


class _Interpolant:
    """Interpolate every mode column in the normalised coordinates (s, xi)."""

    def __init__(self, s, xi, values, where):

        self.values = values
        us, uxi = np.unique(np.round(s, 9)), np.unique(np.round(xi, 9))
        if us.size < 3:
            raise InputError(f"{where}: the shape points span {us.size} spanwise positions; "
                              "at least 3 are needed")
        self.kind = None
        if uxi.size == 1:
            order = np.argsort(s)
            if np.unique(s).size != s.size:
                raise InputError(f"{where}: repeated shape points")
            self.kind = "span"
            self.f = CubicSpline(s[order], values[order], axis=0)
        elif us.size * uxi.size == s.size:
            grid = np.full((us.size, uxi.size, values.shape[1]), np.nan)
            i = np.searchsorted(us, np.round(s, 9))
            j = np.searchsorted(uxi, np.round(xi, 9))
            grid[i, j] = values
            if not np.all(np.isfinite(grid)):
                raise InputError(f"{where}: repeated shape points")
            self.kind = "grid"
            self.us, self.uxi, self.grid = us, uxi, grid
            self.cs = CubicSpline(us, grid, axis=0)
        else:
            try:
                self.f = CloughTocher2DInterpolator(np.column_stack([s, xi]), values)
            except Exception as e:  # qhull: collinear or too few points
                raise InputError(f"{where}: cannot triangulate the shape points ({e})".split(
                    "\n")[0]) from None
            self.kind = "scattered"
        self.lo, self.hi = (us[0], uxi[0]), (us[-1], uxi[-1])

    def __call__(self, s, xi):

        s, xi = np.asarray(s, float), np.asarray(xi, float)
        if self.kind == "span":
            out = self.f(s)
            outside = (s < self.lo[0] - 1e-9) | (s > self.hi[0] + 1e-9)
        elif self.kind == "grid":
            cols = self.cs(s)  # (P, nxi, n)
            out = np.empty((s.size, self.values.shape[1]))
            for p in range(s.size):
                out[p] = CubicSpline(self.uxi, cols[p], axis=0)(xi[p]) \
                    if self.uxi.size > 1 else cols[p, 0]
            outside = ((s < self.lo[0] - 1e-9) | (s > self.hi[0] + 1e-9)
                       | (xi < self.lo[1] - 1e-9) | (xi > self.hi[1] + 1e-9))
        else:
            out = self.f(np.column_stack([s, xi]))
            outside = ~np.all(np.isfinite(out), axis=1)
        return out, outside


def table_modes(
    wing: Wing,
    table,
    count: int | None = None,
    *,
    normalise: str = "apply",
    natural_frequency_hz=None,
    damping_ratio=None,
    quadrature_points: int = 48,
    chord_points: int = 3,
) -> Modes:
    """`Modes` of `wing` from a mode table (a `ModeTable` or a CSV path; see module docstring).

    **Arguments:**

    - `wing`: the `Wing` the table belongs to (planform, mass distribution, gauges).
    - `table`: `ModeTable` or path.
    - `count`: modes kept (the first `count` columns; default all).
    - `normalise`: `"apply"`, `"check"` or `"none"` (module docstring).
    - `natural_frequency_hz`, `damping_ratio`: optional measured values that replace the table's.
    - `quadrature_points`, `chord_points`: Gauss points along the span and across the chord.
    """
    where = str(table) if not isinstance(table, ModeTable) else "mode table"
    if not isinstance(table, ModeTable):
        table = read_mode_table(table)
    count = _check_table(table, count, normalise, where)
    L = concrete(wing.span)
    if L is None:
        raise InputError("table modes need a concrete wing")
    L = float(L)
    interp = _interpolant_on_wing(wing, table, count, L, where)
    area = _area_quadrature(wing, interp, L, quadrature_points, chord_points, where)
    mass = _mass_quadrature(wing, interp, L, area["sq"], area["wq"])
    scale = _normalisation(mass, count, normalise, where)
    return _assemble_modes(wing, table, interp, count, L, area, mass, scale, chord_points,
                           natural_frequency_hz, damping_ratio)


def _check_table(table: ModeTable, count, normalise: str, where: str) -> int:
    """The number of modes kept, after checking the table against the request."""
    if normalise not in NORMALISE:
        raise InputError(f"modes.normalise must be one of {', '.join(NORMALISE)}, "
                         f"got {normalise!r}")
    n_table = table.count
    count = n_table if count is None else check_count(count)
    if count > n_table:
        raise InputError(f"modes.count = {count} but {where} has {n_table} modes")
    if table.shape.shape[1] != n_table:
        raise InputError(f"{where}: {table.shape.shape[1]} shape columns for {n_table} "
                         "frequencies")
    if not np.all(np.isfinite(table.shape)):
        raise InputError(f"{where}: shape values must be finite (NaN or inf found)")
    return count


def _interpolant_on_wing(wing: Wing, table: ModeTable, count: int, L: float, where: str):
    """The shape interpolant in (span fraction, chord fraction), with every table point on
    the wing."""
    y, x = table.y, table.x
    s = y / L
    sec_pts = wing.section(jnp.asarray(np.clip(s, 0, 1)))
    c, le = np.asarray(sec_pts.chord), np.asarray(sec_pts.leading_edge)
    xi = (x - (le - c)) / c
    tol = 1e-6
    off = (s < -tol) | (s > 1 + tol) | (xi < -tol) | (xi > 1 + tol)
    if np.any(off):
        i = int(np.argmax(off))
        raise InputError(f"{where}: shape point (x={x[i]:g}, y={y[i]:g}) m lies off the wing "
                         f"(span {L:g} m, chord [{le[i] - c[i]:g}, {le[i]:g}] m there)")
    return _Interpolant(s, xi, table.shape[:, :count], where)


def _area_quadrature(wing: Wing, interp, L: float, quadrature_points: int,
                     chord_points: int, where: str) -> dict:
    """Gauss area quadrature: points, weights, shapes and chordwise slopes (unscaled)."""
    sg, wg = np.polynomial.legendre.leggauss(quadrature_points)
    sq, wq = 0.5 * (sg + 1), 0.5 * wg * L
    xg, wgc = np.polynomial.legendre.leggauss(chord_points)
    xiq = 0.5 * (xg + 1)
    sec = wing.section(jnp.asarray(sq))
    cq, leq = np.asarray(sec.chord), np.asarray(sec.leading_edge)
    S, XI = np.meshgrid(sq, xiq, indexing="ij")
    W, outside = interp(S.ravel(), XI.ravel())
    if np.any(outside):
        i = int(np.argmax(outside))
        raise InputError(f"{where}: the shape points do not cover the wing near "
                         f"s={S.ravel()[i]:.3g}, xi={XI.ravel()[i]:.3g} (fractions of span and "
                         "chord); include "
                         "points on the root, tip, leading and trailing edges")
    xq = (leq - cq)[:, None] + cq[:, None] * XI
    dxi = 1e-4
    Wp, _ = interp(S.ravel(), np.clip(XI.ravel() + dxi, 0, 1))
    Wn, _ = interp(S.ravel(), np.clip(XI.ravel() - dxi, 0, 1))
    span_xi = np.clip(XI.ravel() + dxi, 0, 1) - np.clip(XI.ravel() - dxi, 0, 1)
    W_dx = (Wp - Wn) / (span_xi * np.repeat(cq, chord_points))[:, None]
    aq = wq[:, None] * cq[:, None] * 0.5 * wgc[None, :]
    return {"sq": sq, "wq": wq, "cq": cq, "leq": leq, "S": S, "xq": xq, "aq": aq, "W": W,
            "W_dx": W_dx, "sec": sec}


def _mass_quadrature(wing: Wing, interp, L: float, sq, wq) -> dict:
    """Two mass points per station matching the section's mass moments 0, 1, 2."""
    sec = wing.section(jnp.asarray(sq))
    cq, leq = np.asarray(sec.chord), np.asarray(sec.leading_edge)
    mu, xcg, x2 = (np.asarray(v) for v in (sec.mass_per_length, sec.x_cg, sec.x2_moment))
    r = np.sqrt(np.maximum(x2 / mu - xcg**2, 0.0))
    xm = np.stack([xcg - r, xcg + r], axis=1)
    xim = np.clip((xm - (leq - cq)[:, None]) / cq[:, None], 0.0, 1.0)
    Wm, _ = interp(np.repeat(sq, 2), xim.ravel())
    dm = np.repeat(wq * mu / 2, 2)
    ym = np.repeat(float(concrete(wing.root_offset)) + L * sq, 2)
    return {"Wm": Wm, "dm": dm, "xm": xm.ravel(), "ym": ym}


def _normalisation(mass: dict, count: int, normalise: str, where: str) -> np.ndarray:
    """Per-mode scale factors that make the shapes mass-normalised (or ones)."""
    Wm, dm = mass["Wm"], mass["dm"]
    Mgen = (Wm * dm[:, None]).T @ Wm
    if normalise == "apply":
        return 1.0 / np.sqrt(np.diag(Mgen))
    if normalise == "check":
        err = np.max(np.abs(Mgen - np.eye(count)))
        if err > NORMALISATION_TOL:
            raise InputError(f"{where}: modes are not mass-normalised for this wing "
                             f"(max |M - I| = {err:.3g}); use modes.normalise = 'apply'")
    return np.ones(count)


def _gauge_rows(wing: Wing, table: ModeTable, interp, count: int, L: float, scale):
    """Modal strain at each gauge: the table's value, or -z curvature of the shapes."""
    rows = []
    for g in wing.gauges:
        if g.name in table.strain:
            rows.append(table.strain[g.name][:count] * scale)
            continue
        gy, gl, gx = (float(concrete(v)) for v in (g.y, g.length, g.x))
        s1, s2 = (gy - gl / 2) / L, (gy + gl / 2) / L
        secg = wing.section(jnp.asarray([s1, s2, gy / L]))
        cg, leg = np.asarray(secg.chord), np.asarray(secg.leading_edge)
        xig = np.clip((gx - (leg - cg)) / cg, 0.0, 1.0)
        hs = 1e-4

        def slope(sv, xv, hs=hs):
            lo, _ = interp(np.array([max(sv - hs, 0.0)]), np.array([xv]))
            hi, _ = interp(np.array([min(sv + hs, 1.0)]), np.array([xv]))
            return (hi[0] - lo[0]) / ((min(sv + hs, 1.0) - max(sv - hs, 0.0)) * L)

        zg = (float(secg.thickness[2]) / 2 + float(concrete(g.grid_height))) * (
            1.0 if g.side == "top" else -1.0)
        dist = zg - float(secg.z_na[2])
        curv = (slope(s2, xig[1]) - slope(s1, xig[0])) / gl
        rows.append(-dist * curv * scale * np.cos(float(concrete(g.angle))) ** 2)
    return np.stack(rows) if rows else np.zeros((0, count))


def _assemble_modes(wing, table, interp, count, L, area, mass, scale, chord_points,
                    natural_frequency_hz, damping_ratio) -> Modes:
    """The `Modes` from the scaled quadrature values."""
    cq, leq, S, xq, aq = area["cq"], area["leq"], area["S"], area["xq"], area["aq"]
    Wq = (area["W"] * scale).T  # (n, m)
    Wq_dx = (area["W_dx"] * scale).T
    Wm, dm = mass["Wm"] * scale, mass["dm"]
    S0 = (Wm * dm[:, None]).sum(0)
    Sy = (Wm * (dm * mass["ym"])[:, None]).sum(0)
    Sx = (Wm * (dm * mass["xm"])[:, None]).sum(0)
    tip_xi = np.clip((0.0 - (leq[-1] - cq[-1])) / cq[-1], 0.0, 1.0)
    tip, _ = interp(np.array([1.0]), np.array([tip_xi]))
    tip_shape = tip[0] * scale
    edge, _ = interp(np.array([1.0, 1.0]), np.array([0.0, 1.0]))  # trailing, leading edge
    tip_twist = (edge[1] - edge[0]) / cq[-1] * scale
    gauge_strain = _gauge_rows(wing, table, interp, count, L, scale)
    freq = table.frequency_hz[:count]
    zeta = np.zeros(count) if table.damping_ratio is None else table.damping_ratio[:count]
    modes = Modes(
        natural_frequency=jnp.asarray(2 * np.pi * freq),
        damping_ratio=jnp.asarray(zeta),
        x=jnp.asarray(xq.ravel()),
        y=jnp.asarray(float(concrete(wing.root_offset)) + L * S.ravel()),
        area=jnp.asarray(aq.ravel()),
        shape=jnp.asarray(Wq),
        mass_moment_0=jnp.asarray(S0), mass_moment_x=jnp.asarray(Sx),
        mass_moment_y=jnp.asarray(Sy),
        tip_shape=jnp.asarray(tip_shape),
        gauge_strain=jnp.asarray(gauge_strain),
        tip_twist=jnp.asarray(tip_twist),
        shape_dx=jnp.asarray(Wq_dx),
        chord=jnp.asarray(np.repeat(cq, chord_points)),
        leading_edge=jnp.asarray(np.repeat(leq, chord_points)),
        gauge_names=wing.gauge_names,
        character=mode_character(xq.ravel(), S.ravel(), aq.ravel(), Wq),
    )
    return modes.with_measured(natural_frequency_hz, damping_ratio)
