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

**Plate tables** (modes that also move in the wing's plane, e.g. `plate_mode_table`, or a shell
export): besides the `shape` rows of W, rows of kind `shape_u` and `shape_v` give the in-plane
displacements U (along x, chordwise) and V (along y, spanwise) of the mid-plane at the same
points, same scale::

    shape_u,,0.010,0.005,2.1e-5,0.93
    shape_v,,0.010,0.005,-4.0e-6,0.12

Either no point or every `shape` point has both (each at the x, y of a `shape` row, in any
order). A table without them reads as before (transverse modes). U and V are interpolated as W
is and give the in-plane fields of `Modes` (`inplane_shape`, `inplane_moment`, `mass_coupling`,
`chord_line`), so the modal equation of a plate table is the in-plane one of `flapjax.model`:

- normalisation: $\int (U_k^2 + V_k^2 + W_k^2)\,dm = 1$ (with `"apply"`; `"check"` checks it);
- mass integrals (normalisation, `mass_moment_*`, $\int (U_k, V_k)(1, x, y)\,dm$ and
  $B_{kj,il} = \int\phi_{k,i}\phi_{j,l}\,dm$, $\phi = (U, V, W)$) with `PLATE_MASS_POINTS`
  = 4 Gauss-Legendre points across the chord instead of the two points above (which cannot
  see a chordwise-bending mode: $W \propto (x - x_{cg})^2 - r^2$ vanishes at $x_{cg} \pm r$).
  A plate's chordwise mass is the uniform plate plus its layers (rods, strips, patches), so
  the rule puts the largest uniform share of the section's mass that its moments 0, 1, 2 allow
  on the Gauss points and the rest as a point mass at its centre (whose variance is then
  zero): exact for a uniform plate (for shapes up to cubic along the chord) and for a uniform
  plate with one rod; for a strip or a patch the rest is lumped at its centre. The laminate's
  mass offset and rotary inertia, which the plate FE keeps, are left out (the table has the
  mid-plane only). A
  table written by `plate_mode_table` is mass-normalised by the FE itself: read it with
  `normalise = "none"` to keep the FE's scale (`"apply"` rescales by the interpolated shapes'
  norm, within interpolation accuracy of 1);
- each spanwise strip's deformed chord line is the line through W at the leading and the trailing
  edge (`shape_dx` its slope, `chord_line` its value at x = 0), as the plate modes have it.
"""

from __future__ import annotations

import csv
import dataclasses
import importlib
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from .._checks import concrete
from .._io import csv_rows, excerpt, read_text, write_text
from ..errors import InputError
from ..params import REGISTRY
from ..wing import Wing
from .base import Modes, check_count, mode_character


def _interpolate():
    """`scipy.interpolate`, imported at the first table read: it takes 0.35 s to import (2
    CPU cores), which every `flapjax` process paid through `flapjax.config` before."""
    return importlib.import_module("scipy.interpolate")

NORMALISATION_TOL = 1e-3
NORMALISE = ("apply", "check", "none")


@dataclass(frozen=True)
class ModeTable:
    """A mode table in memory (numpy): `frequency_hz` (n,), `x`, `y` (P,) [m], `shape` (P, n),
    optional `damping_ratio` (n,), `strain` {gauge: (n,)} and `inplane` (P, 2, n), the in-plane
    displacements (U, V) at the points of a plate table (module docstring)."""

    frequency_hz: np.ndarray
    x: np.ndarray
    y: np.ndarray
    shape: np.ndarray
    damping_ratio: np.ndarray | None = None
    strain: dict = field(default_factory=dict)
    inplane: np.ndarray | None = None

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
    uv = {"shape_u": {}, "shape_v": {}}  # (x, y) -> (line, values)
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
        elif kind in uv:
            key = (_num(r[2], where), _num(r[3], where))
            if key in uv[kind]:
                raise InputError(f"{where}: repeated {kind} point")
            uv[kind][key] = vals
        elif kind == "strain":
            if not r[1]:
                raise InputError(f"{where}: a strain row needs the gauge name")
            strain[r[1]] = vals
        else:
            raise InputError(f"{where}: unknown row kind in column 1 "
                              "(frequency_hz, damping_ratio, shape, shape_u, shape_v, strain)")
    if freq is None:
        raise InputError(f"{path}: no frequency_hz row")
    if len(shapes) < 4:
        raise InputError(f"{path}: {len(shapes)} shape rows; at least 4 points are needed")
    return ModeTable(frequency_hz=freq, x=np.array(xs), y=np.array(ys), shape=np.array(shapes),
                     damping_ratio=damping, strain=strain,
                     inplane=_inplane_rows(uv, xs, ys, path))


def _inplane_rows(uv: dict, xs, ys, path):
    """(P, 2, n) U, V at the shape points from the `shape_u`/`shape_v` rows, or None."""
    if not uv["shape_u"] and not uv["shape_v"]:
        return None
    points = list(zip(xs, ys, strict=True))
    if len(set(points)) != len(points):
        raise InputError(f"{path}: repeated shape points")
    out = []
    for kind in ("shape_u", "shape_v"):
        rows = uv[kind]
        missing = [p for p in points if p not in rows]
        if missing:
            raise InputError(f"{path}: no {kind} row at the shape point (x={missing[0][0]:g}, "
                             f"y={missing[0][1]:g}) m; a plate table gives shape_u and shape_v "
                             "at every shape point")
        if len(rows) != len(points):
            extra = next(p for p in rows if p not in set(points))
            raise InputError(f"{path}: {kind} row at (x={extra[0]:g}, y={extra[1]:g}) m, "
                             "where there is no shape row")
        out.append(np.stack([rows[p] for p in points]))
    return np.stack(out, axis=1)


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
    if table.inplane is not None:
        for c, kind in enumerate(("shape_u", "shape_v")):
            for x, y, row in zip(table.x, table.y, table.inplane[:, c], strict=True):
                w.writerow([kind, "", repr(float(x)), repr(float(y))]
                           + [repr(float(v)) for v in row])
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
            self.f = _interpolate().CubicSpline(s[order], values[order], axis=0)
        elif us.size * uxi.size == s.size:
            grid = np.full((us.size, uxi.size, values.shape[1]), np.nan)
            i = np.searchsorted(us, np.round(s, 9))
            j = np.searchsorted(uxi, np.round(xi, 9))
            grid[i, j] = values
            if not np.all(np.isfinite(grid)):
                raise InputError(f"{where}: repeated shape points")
            self.kind = "grid"
            # knots at the points' own coordinates (the rounding above only groups them)
            ks, kxi = np.zeros(us.size), np.zeros(uxi.size)
            ks[i], kxi[j] = s, xi
            self.us, self.uxi, self.grid = ks, kxi, grid
            self.cs = _interpolate().CubicSpline(ks, grid, axis=0)
        else:
            try:
                self.f = _interpolate().CloughTocher2DInterpolator(np.column_stack([s, xi]), values)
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
            # the chordwise spline is linear in its data: its cardinal functions at each xi
            # (one spline of the identity) weight the columns, as a spline per point would
            spline = _interpolate().CubicSpline(self.uxi, np.eye(self.uxi.size), axis=0)
            basis = spline(xi)  # (P, nxi)
            out = np.einsum("pj,pjn->pn", basis, cols)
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
    inplane = None
    if table.inplane is None:
        mass = _mass_quadrature(wing, interp, L, area["sq"], area["wq"])
    else:
        mass = _mass_quadrature_plate(wing, interp, L, area["sq"], area["wq"], where)
    if table.inplane is not None:  # a plate table: U, V interpolated as W is
        uv = _interpolant_on_wing(wing, table, count, L, where,
                                  values=table.inplane[:, :, :count].reshape(-1, 2 * count))
        inplane = {"area": uv(area["S"].ravel(), area["XI"].ravel())[0],
                   "mass": uv(mass["sm"], mass["xim"])[0]}
    scale = _normalisation(mass, count, normalise, where, inplane)
    modes = _assemble_modes(wing, table, interp, count, L, area, mass, scale, chord_points,
                            natural_frequency_hz, damping_ratio)
    return modes if inplane is None else _with_inplane(modes, interp, count, area, mass,
                                                       inplane, scale, chord_points)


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
    if table.inplane is not None:
        if np.shape(table.inplane) != (table.shape.shape[0], 2, n_table):
            raise InputError(f"{where}: inplane must be (points, 2, modes) = "
                             f"{(table.shape.shape[0], 2, n_table)}, got "
                             f"{np.shape(table.inplane)}")
        if not np.all(np.isfinite(table.inplane)):
            raise InputError(f"{where}: shape_u/shape_v values must be finite "
                             "(NaN or inf found)")
    return count


def _interpolant_on_wing(wing: Wing, table: ModeTable, count: int, L: float, where: str,
                         values=None):
    """The shape interpolant in (span fraction, chord fraction), with every table point on
    the wing (of the first `count` W columns, or of `values` (P, k) at the table's points)."""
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
    return _Interpolant(s, xi, table.shape[:, :count] if values is None else values, where)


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
    return {"sq": sq, "wq": wq, "cq": cq, "leq": leq, "S": S, "XI": XI, "xq": xq, "aq": aq,
            "W": W, "W_dx": W_dx, "sec": sec}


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
    return {"Wm": Wm, "dm": dm, "xm": xm.ravel(), "ym": ym, "xim": xim.ravel()}


#: chordwise Gauss-Legendre mass points of a plate table (module docstring).
PLATE_MASS_POINTS = 4


def _chord_mass_rule(te, c, mu, xcg, x2):
    """Per station (arrays (S,)): positions x (S, P + 2) [m] and masses per unit span (S, P + 2)
    [kg/m] of a positive chordwise mass rule matching the section's moments 0, 1, 2: the
    largest uniform share alpha mu that the moments allow, on `PLATE_MASS_POINTS` Gauss points
    across the chord, and the rest as a point mass at its centre (the last two points, half
    each; zero for a plain plate). Exact for a uniform plate with a rod (module docstring)."""
    g, gw = np.polynomial.legendre.leggauss(PLATE_MASS_POINTS)
    xi, gw = 0.5 * (g + 1), 0.5 * gw  # on [0, 1], sum 1
    x = te[:, None] + c[:, None] * xi[None, :]  # (S, P)
    # the rest's variance times its mass^2 / mu^2, (a - alpha b)(1 - alpha) - (x_cg - alpha xm)^2,
    # is a - x_cg^2 >= 0 at alpha = 0 and <= 0 at 1: alpha is its smallest root in [0, 1]
    xm = te + c / 2
    a, b = x2 / mu, xm**2 + c**2 / 12
    A2, B1, C0 = c**2 / 12, a + b - 2 * xcg * xm, np.maximum(a - xcg**2, 0.0)
    alpha = np.clip((B1 - np.sqrt(np.maximum(B1**2 - 4 * A2 * C0, 0.0))) / (2 * A2), 0.0, 1.0)
    rest = (1 - alpha) * mu
    has = rest > 1e-12 * mu
    safe = np.where(has, rest, 1.0)
    xr = np.where(has, (mu * xcg - alpha * mu * xm) / safe, xcg)
    rr = np.where(has, np.sqrt(np.maximum((x2 - alpha * mu * b) / safe - xr**2, 0.0)), 0.0)
    w = alpha[:, None] * mu[:, None] * gw[None, :]
    wr = np.where(has, rest / 2, 0.0)
    xs = np.concatenate([x, (xr - rr)[:, None], (xr + rr)[:, None]], axis=1)
    return xs, np.concatenate([w, wr[:, None], wr[:, None]], axis=1)


def _mass_quadrature_plate(wing: Wing, interp, L: float, sq, wq, where: str) -> dict:
    """`_chord_mass_rule` points at every spanwise station (a plate table)."""
    sec = wing.section(jnp.asarray(sq))
    cq, leq = np.asarray(sec.chord), np.asarray(sec.leading_edge)
    mu, xcg, x2 = (np.asarray(v) for v in (sec.mass_per_length, sec.x_cg, sec.x2_moment))
    xs, w = _chord_mass_rule(leq - cq, cq, mu, xcg, x2)
    xim = np.clip((xs - (leq - cq)[:, None]) / cq[:, None], 0.0, 1.0).ravel()
    sm = np.repeat(sq, xs.shape[1])
    Wm, _ = interp(sm, xim)
    dm = (wq[:, None] * w).ravel()
    ym = float(concrete(wing.root_offset)) + L * sm
    return {"Wm": Wm, "dm": dm, "xm": xs.ravel(), "ym": ym, "xim": xim, "sm": sm}


def _normalisation(mass: dict, count: int, normalise: str, where: str,
                   inplane=None) -> np.ndarray:
    """Per-mode scale factors that make the shapes mass-normalised (or ones); with `inplane`
    (a plate table) the norm is that of (U, V, W)."""
    Wm, dm = mass["Wm"], mass["dm"]
    Mgen = (Wm * dm[:, None]).T @ Wm
    if inplane is not None:
        UVm = inplane["mass"]
        UVm = UVm.reshape(dm.size, 2, count)  # columns U_1..U_n, V_1..V_n
        Mgen = Mgen + np.einsum("p,pck,pcj->kj", dm, UVm, UVm)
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


def _with_inplane(modes: Modes, interp, count, area, mass, inplane, scale,
                  chord_points) -> Modes:
    """The in-plane fields of a plate table's `Modes` (module docstring): U, V at the points,
    their mass moments, the couplings B and each strip's chord line."""
    m = area["aq"].size
    # columns U_1..U_n, V_1..V_n (the interpolant's order)
    UVq = inplane["area"].reshape(m, 2, count).transpose(2, 1, 0) * scale[:, None, None]
    UVm = inplane["mass"].reshape(-1, 2, count).transpose(0, 2, 1) * scale[None, :, None]
    Wm, dm = mass["Wm"] * scale, mass["dm"]
    phi = np.concatenate([UVm, Wm[:, :, None]], axis=2)  # (M, n, 3): U, V, W
    fields = np.stack([np.ones_like(dm), mass["xm"], mass["ym"]], axis=1)  # (M, 3)
    moment = np.einsum("p,pnc,pf->ncf", dm, UVm, fields)
    coupling = np.einsum("p,pki,pjl->kjil", dm, phi, phi)
    sq, cq, leq = area["sq"], area["cq"], area["leq"]
    ends, _ = interp(np.repeat(sq, 2), np.tile([1.0, 0.0], sq.size))  # leading, trailing edge
    ends = ends.reshape(sq.size, 2, count) * scale
    slope = (ends[:, 0] - ends[:, 1]) / cq[:, None]  # (stations, n)
    line0 = ends[:, 0] - leq[:, None] * slope
    per_pt = lambda a: jnp.asarray(np.repeat(a, chord_points, axis=0).T)  # noqa: E731
    character = mode_character(np.asarray(modes.x), np.asarray(modes.y),
                               np.asarray(modes.area), np.asarray(modes.shape), inplane=UVq)
    return dataclasses.replace(
        modes, inplane_shape=jnp.asarray(UVq), inplane_moment=jnp.asarray(moment),
        mass_coupling=jnp.asarray(coupling), shape_dx=per_pt(slope), chord_line=per_pt(line0),
        character=character)
