"""Matplotlib figures (the non-interactive Agg backend outside notebooks; every function returns
the Figure)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ._io import atomic_write, check_destination
from .errors import InputError
from .solve import RESULTS


def _plt():
    # lazy: matplotlib costs ~0.5 s to import, and only plotting commands need it
    import matplotlib

    if "ipykernel" not in sys.modules:  # a notebook keeps its inline backend (figures show)
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy, as above

    return plt


def _figure():
    fig, ax = _plt().subplots(figsize=(6.4, 4.2), layout="constrained")
    return fig, ax


def _finish(ax, xlabel, ylabel, title=None, legend=True):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(fontsize=8)


def _select(ds, var, gauge, order):
    """`ds[var]` at one gauge (default the first) and one harmonic order, where it has them."""
    da = ds[var]
    if "gauge" in da.dims:
        da = da.sel(gauge=gauge) if gauge is not None else da.isel(gauge=0)
    if "order" in da.dims:
        da = da.sel(order=order)
    return da


def harmonics_vs_frequency(freq_hz, curves: dict, *, title: str, markers: dict | None = None,
                           styles: dict | None = None):
    """Peak-to-peak strain of harmonics against flapping frequency (style of Figs. 7-8 of
    `000_458aeb0ddcb5d5c1.txt`).

    **Arguments:**

    - `freq_hz`: flapping frequencies [Hz].
    - `curves`: label -> peak-to-peak values [microstrain], same length as `freq_hz`.
    - `title`: figure title.
    - `markers`: optional label -> (x [Hz], y [microstrain]) points drawn as symbols.
    - `styles`: optional label -> matplotlib format string (e.g. "C0--").
    """
    fig, ax = _figure()
    default = ["-", "--", "-.", ":"]
    for i, (label, values) in enumerate(curves.items()):
        fmt = (styles or {}).get(label, default[i % 4])
        ax.plot(freq_hz, values, fmt, lw=1.8, label=label)
    for label, (x, y) in (markers or {}).items():
        ax.plot(x, y, "D", ms=6, label=label)
    _finish(ax, "flapping frequency [Hz]", r"strain magnitude [$\mu\varepsilon$ peak-to-peak]",
            title)
    return fig


def wingbeat(phase, series: dict, *, title: str):
    """Strain over one wingbeat (style of Fig. 9 of `000_...txt`).

    **Arguments:** `phase` (fraction of the wingbeat, 0..1), `series` label -> strain
    [microstrain], `title`.
    """
    fig, ax = _figure()
    for label, values in series.items():
        ax.plot(np.append(phase, 1.0), np.append(values, values[0]), lw=1.8, label=label)
    _finish(ax, "wingbeat fraction [-]", r"strain [$\mu\varepsilon$]", title)
    return fig


def mode_shapes(modes, wing=None, *, title: str | None = None):
    """Mode shapes W_k(x, y) of `modes` over the planform, one panel per mode (at most 6),
    titled with the natural frequency [Hz] and the character of each mode.

    At each spanwise station the chordwise samples are fitted by a polynomial (degree up to 2;
    exact for the beam shapes, linear along the chord) and drawn across the chord of `wing`
    (default: the span of the samples). Modes that also move in the plane (plate modes, plate
    tables) are drawn by `plate_mode_shapes`."""

    if getattr(modes, "inplane_shape", None) is not None:
        return plate_mode_shapes(modes, wing, title=title)
    n = min(modes.count, 6)
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    fig, axes = _plt().subplots(rows, cols, figsize=(3.2 * cols, 3.4 * rows),
                                layout="constrained", squeeze=False)
    x, y = np.asarray(modes.x), np.asarray(modes.y)
    ys, inv = np.unique(np.round(y, 12), return_inverse=True)
    frac = np.linspace(0.0, 1.0, 25)
    if wing is not None:
        sec = wing.section(np.clip((ys - float(wing.root_offset)) / float(wing.span), 0, 1))
        te = np.asarray(sec.leading_edge) - np.asarray(sec.chord)
        le = np.asarray(sec.leading_edge)
    else:
        te = np.array([x[inv == i].min() for i in range(ys.size)])
        le = np.array([x[inv == i].max() for i in range(ys.size)])
    X = te[:, None] + (le - te)[:, None] * frac[None, :]
    f = np.asarray(modes.natural_frequency) / (2 * np.pi)
    mesh = None
    for k, ax in enumerate(axes.ravel()):
        if k >= n:
            ax.set_visible(False)
            continue
        Wk = np.asarray(modes.shape[k])
        G = np.empty_like(X)
        for i in range(ys.size):
            xi, wi = x[inv == i], Wk[inv == i]
            deg = min(np.unique(np.round(xi, 12)).size - 1, 2)
            G[i] = np.polyval(np.polyfit(xi, wi, deg), X[i]) if deg > 0 else wi.mean()
        G = G / (np.max(np.abs(G)) or 1.0)
        Y = np.broadcast_to(ys[:, None], X.shape)
        mesh = ax.pcolormesh(X * 1e3, Y * 1e3, G, cmap="RdBu_r", vmin=-1, vmax=1,
                             shading="gouraud")
        ax.contour(X * 1e3, Y * 1e3, G, levels=[0.0], colors="k", linewidths=0.6)
        ch = f", {modes.character[k]}" if modes.character else ""
        ax.set_title(f"mode {k + 1}: {f[k]:.1f} Hz{ch}", fontsize=9)
        ax.set_xlabel("x (chordwise) [mm]")
        ax.set_ylabel("y (from flapping axis) [mm]")
        ax.set_aspect("equal")
    fig.colorbar(mesh, ax=axes.ravel().tolist(), shrink=0.8, label="W / max|W| (0: black)")
    if title:
        fig.suptitle(title)
    return fig


#: most panels `plate_mode_shapes` draws (the lowest modes).
PLATE_PANELS = 12


def _strip_grid(x, y, values):
    """Points of strips (points sharing a y) as (ny, nx) grids sorted in y and x, or None when
    the strips do not all hold the same number of points."""
    keys = np.round(y / (np.max(np.abs(y)) or 1.0), 10)
    ys, inv, counts = np.unique(keys, return_inverse=True, return_counts=True)
    if np.any(counts != counts[0]) or counts[0] < 2 or ys.size < 2:
        return None
    order = np.lexsort((x, inv))
    shape = (ys.size, int(counts[0]))
    return [np.asarray(v)[..., order].reshape(np.shape(v)[:-1] + shape) for v in
            (x, y, *values)]


def _outline(modes, wing):
    """The planform's outline (x, y) [m] from the strips' leading edges and chords, extended
    linearly to the root and the tip of `wing` (numpy only: no new section evaluation), or
    None where the modes carry no chord."""
    if wing is None or modes.leading_edge is None or modes.chord is None:
        return None
    y = np.asarray(modes.y, dtype=float)
    ys, first = np.unique(np.round(y, 12), return_index=True)
    le, c = np.asarray(modes.leading_edge)[first], np.asarray(modes.chord)[first]
    ends = [float(wing.root_offset), float(wing.root_offset) + float(wing.span)]
    if ys.size >= 2:
        le, c = (np.interp(np.r_[ends[0], ys, ends[1]], ys, v, left=np.nan, right=np.nan)
                 for v in (le, c))
        for v, src in ((le, np.asarray(modes.leading_edge)[first]),
                       (c, np.asarray(modes.chord)[first])):
            v[0] = src[0] - (src[1] - src[0]) * (ys[0] - ends[0]) / (ys[1] - ys[0])
            v[-1] = src[-1] + (src[-1] - src[-2]) * (ends[1] - ys[-1]) / (ys[-1] - ys[-2])
        ys = np.r_[ends[0], ys, ends[1]]
    return (np.concatenate([le, (le - c)[::-1], le[:1]]),
            np.concatenate([ys, ys[::-1], ys[:1]]))


def _to_edges(X, Y, F, le, c, wing):
    """Strip grids (ny, nx) with x ascending, and fields F (..., ny, nx), extended linearly from
    the outermost quadrature points to each strip's trailing and leading edge (`le`, `c` per
    point) and to the root and the tip of `wing`, so that the contours fill the planform."""

    def lin(a0, a1, t0, t1, t):
        return a0 + (a1 - a0) * (t - t0) / (t1 - t0)

    te, lead = (le - c)[:, 0], le[:, 0]
    X2 = np.concatenate([te[:, None], X, lead[:, None]], axis=1)
    F2 = np.concatenate([lin(F[..., :1], F[..., 1:2], X[:, :1], X[:, 1:2], te[:, None]), F,
                         lin(F[..., -2:-1], F[..., -1:], X[:, -2:-1], X[:, -1:],
                             lead[:, None])], axis=-1)
    Y2 = np.concatenate([Y[:, :1], Y, Y[:, :1]], axis=1)
    if Y.shape[0] < 2:
        return X2, Y2, F2
    root = float(wing.root_offset)
    y0, y1 = root, root + float(wing.span)
    rows = [lin(A[..., :1, :], A[..., 1:2, :], Y2[:1, :1], Y2[1:2, :1], y0) for A in (X2, F2)]
    tips = [lin(A[..., -2:-1, :], A[..., -1:, :], Y2[-2:-1, :1], Y2[-1:, :1], y1)
            for A in (X2, F2)]
    X3 = np.concatenate([rows[0], X2, tips[0]], axis=0)
    F3 = np.concatenate([rows[1], F2, tips[1]], axis=-2)
    Y3 = np.concatenate([np.full((1, Y2.shape[1]), y0), Y2, np.full((1, Y2.shape[1]), y1)], 0)
    return X3, Y3, F3


def plate_mode_shapes(modes, wing=None, *, title: str | None = None):
    """Plate mode shapes as filled contours over the planform (x chordwise, y spanwise), one
    panel per mode (the lowest `PLATE_PANELS`), titled with the natural frequency [Hz] and the
    character of each mode (`flapjax.modes.mode_character`).

    Each panel draws the displacement component that carries most of the mode's
    area integral of its square: W for transverse modes (bending, torsion, chordwise bending), U
    (chordwise) or V (spanwise) for in-plane modes, named in the title, scaled by its largest
    magnitude, with contour lines every 0.2 and the nodal line (0) in black. The outline is the
    planform of `wing` (leading and trailing edges, root and tip), where given."""

    plt = _plt()
    n = min(modes.count, PLATE_PANELS)
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.4 * rows),
                             layout="constrained", squeeze=False)
    x, y, a = (np.asarray(v, dtype=float) for v in (modes.x, modes.y, modes.area))
    W, UV = np.asarray(modes.shape, dtype=float), np.asarray(modes.inplane_shape, dtype=float)
    comps = np.concatenate([UV, W[:, None, :]], axis=1)  # (n, 3, m): U, V, W
    grid = _strip_grid(x, y, [comps])
    if grid is not None and wing is not None and modes.leading_edge is not None:
        grid = _to_edges(*grid, *_strip_grid(x, y, [np.asarray(modes.leading_edge),
                                                   np.asarray(modes.chord)])[2:], wing)
    f = np.asarray(modes.natural_frequency) / (2 * np.pi)
    levels = np.linspace(-1.0, 1.0, 11)
    filled = None
    outline = _outline(modes, wing)
    for k, ax in enumerate(axes.ravel()):
        if k >= n:
            ax.set_visible(False)
            continue
        energy = (a * comps[k] ** 2).sum(axis=1)
        c = 2 if energy[2] >= 0.5 * energy.sum() else int(np.argmax(energy[:2]))
        field = comps[k, c] / (np.max(np.abs(comps[k, c])) or 1.0)
        if grid is not None:
            X, Y, G = grid[0], grid[1], grid[2][k, c]
            G = G / (np.max(np.abs(G)) or 1.0)
            filled = ax.contourf(X * 1e3, Y * 1e3, G, levels=levels, cmap="RdBu_r",
                                 extend="neither")
            ax.contour(X * 1e3, Y * 1e3, G, levels=levels[levels != 0], colors="0.3",
                       linewidths=0.4)
            ax.contour(X * 1e3, Y * 1e3, G, levels=[0.0], colors="k", linewidths=0.8)
        else:
            filled = ax.tricontourf(x * 1e3, y * 1e3, field, levels=levels, cmap="RdBu_r")
        if outline is not None:
            ax.plot(outline[0] * 1e3, outline[1] * 1e3, color="k", linewidth=0.8)
        ch = f", {modes.character[k]}" if modes.character else ""
        ax.set_title(f"mode {k + 1}: {f[k]:.1f} Hz{ch} ({'UVW'[c]})", fontsize=9)
        ax.set_xlabel("x (chordwise) [mm]")
        ax.set_ylabel("y (span) [mm]")
        ax.set_aspect("equal")
    fig.colorbar(filled, ax=axes.ravel().tolist(), shrink=0.8,
                 label="displacement / max (0: black)")
    if title:
        fig.suptitle(title)
    return fig


def design(result, *, title: str | None = None):
    """The optimal spanwise distribution against the baseline, and the objective's history."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9.0, 3.6), layout="constrained")
    par = result.problem.parametrisation
    if not par.rebuilds_wing:  # one model parameter (a ModelLeaf): its value over the steps
        a1.plot(np.arange(1, len(result.history["values"]) + 1),
                np.asarray(result.history["values"]).reshape(-1, par.size)[:, 0])
        a1.set_xlabel("step")
        a1.set_ylabel(par.target)
    else:  # the spanwise distribution, baseline and optimum
        _design_distribution(a1, result, par)
    a2.plot(np.arange(1, len(result.history["objective"]) + 1), result.history["objective"])
    a2.set_xlabel("step")
    a2.set_ylabel(result.objective_label)
    if title:
        fig.suptitle(title)
    return fig


def _design_distribution(a1, result, par) -> None:
    s = np.linspace(0.0, 1.0, 101)
    stations = par.stations if par.stations is not None else (0.0, 1.0)
    for values, label, style in ((result.initial, "baseline", "--"),
                                 (result.values, "optimum", "-")):
        wing = result.problem.wing(np.asarray(values))
        field = np.asarray(par._field(wing), dtype=float)
        ws = np.asarray(wing.stations, dtype=float)
        a1.plot(s, np.interp(s, ws, field) if field.size > 1 else np.full_like(s, field),
                style, label=label)
    if par.stations is not None:
        a1.plot(stations, result.values, "o", color="C1")
    a1.set_xlabel("span fraction [-]")
    a1.set_ylabel(f"{par.target} [SI]")
    a1.legend()


def save(fig, path) -> None:
    """Write a figure through the safe writer (`flapjax._io.atomic_write`) and close it; the
    image type is the file's suffix (`.png`, `.pdf`, ...)."""

    path = Path(path)
    try:
        atomic_write(path, lambda fh: fig.savefig(fh, format=path.suffix.lstrip(".") or None,
                                                  dpi=120))
    finally:
        _plt().close(fig)


def check_writable(path, *, image: bool = False) -> None:
    """Raise `InputError` now if `path` cannot be written (`flapjax._io.check_destination`:
    not a regular file, missing or read-only folder) or, with `image`, is of an unknown image
    type, so that a long computation does not end in a failed write."""

    path = check_destination(path)
    if image:
        plt = _plt()
        fig = plt.figure()
        kinds = fig.canvas.get_supported_filetypes()
        plt.close(fig)
        if path.suffix.lstrip(".").lower() not in kinds:
            raise InputError(f"{path}: unsupported image type {path.suffix!r} "
                              f"(use one of {', '.join(sorted(kinds))})")


def _label(ds, name):
    units = ds[name].attrs.get("units", "")
    return f"{name} [{units}]" if units else name


def sweep_lines(ds, x: str, *, hue: str | None = None, var: str = "strain_pp", gauge=None,
                order: int = 1, title: str | None = None):
    """A sweep output against coordinate `x`, one line per value of coordinate `hue`
    (the style of Figs. 7-8 of `000_...txt`). Unstable or failed points are drawn hollow."""
    da = _select(ds, var, gauge, order)
    other = [d for d in da.dims if d not in (x, hue)]
    if other:
        raise InputError(f"select the other swept dimensions first: {other}")
    fig, ax = _figure()
    hues = ds[hue].values if hue else [None]
    for h in hues:
        line = da.sel({hue: h}) if hue else da
        ok = (ds["status"].sel({hue: h}) if hue else ds["status"]).values == RESULTS.ok
        label = f"{hue} = {h:g}" if hue else None
        (ln,) = ax.plot(ds[x].values, np.where(ok, line.values, np.nan), lw=1.6, label=label)
        if not ok.all():
            ax.plot(ds[x].values[~ok], line.values[~ok], "o", mfc="none", color=ln.get_color())
    unit = da.attrs.get("units", "")
    ylabel = (f"{var}" + (f" (order {order})" if "order" in ds[var].dims else "")
              + (f" [{unit}]" if unit else ""))
    _finish(ax, _label(ds, x), ylabel, title, legend=bool(hue))
    return fig


def sweep_map(ds, x: str, y: str, *, var: str = "strain_pp", gauge=None, order: int = 1,
              title: str | None = None, log: bool = False):
    """A 2-D map of a sweep output over coordinates `x` and `y`; unstable points hatched in
    black, failed points in red."""
    plt = _plt()
    da = _select(ds, var, gauge, order).transpose(y, x)
    status = ds["status"].transpose(y, x).values
    fig, ax = plt.subplots(figsize=(6.4, 4.6), layout="constrained")
    if log:
        with np.errstate(divide="ignore", invalid="ignore"):
            values = np.where(da.values > 0, np.log10(np.where(da.values > 0, da.values, 1.0)),
                              np.nan)
    else:
        values = da.values
    mesh = ax.pcolormesh(ds[x].values, ds[y].values, values, shading="auto", cmap="viridis")
    unit = da.attrs.get("units", "")
    fig.colorbar(mesh, ax=ax, label=("log10 " if log else "") + var + (f" [{unit}]" if unit
                                                                        else ""))
    unstable = (status == RESULTS.unstable).astype(float)
    if np.any(unstable):
        ax.contourf(ds[x].values, ds[y].values, unstable, levels=[0.5, 1.5],
                    colors="none", hatches=["xx"])
        ax.contour(ds[x].values, ds[y].values, unstable, levels=[0.5],
                   colors="k", linewidths=1.0)
    if np.any(status == RESULTS.failed):
        yy, xx = np.nonzero(status == RESULTS.failed)
        ax.plot(ds[x].values[xx], ds[y].values[yy], "r.", ms=3, label="solver failure")
        ax.legend(fontsize=8)
    ax.set_xlabel(_label(ds, x))
    ax.set_ylabel(_label(ds, y))
    ax.set_title(title or (f"{var}; hatched: unstable" if np.any(unstable) else var))
    return fig


def stability_map(ds, x: str, y: str, *, title: str | None = None):
    """Largest Floquet multiplier modulus over two swept coordinates; |mu| = 1 contour in black
    (inside it the periodic response is unstable)."""
    return sweep_map(ds, x, y, var="floquet_max_abs", title=title or
                     "max |Floquet multiplier| (hatched: unstable)")


def ringdown_decays(t, x, decays, *, title: str | None = None):
    """Every decay of a ring-down analysis (`flapjax.ringdown.fit_decays`): the record's
    samples over each decay and the fitted model, one panel per decay, titled with f_n and
    zeta, or with the reason a rejected decay is not a result."""
    plt = _plt()
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    n = max(len(decays), 1)
    cols = min(n, 4)
    rows = -(-n // cols)
    # a fixed layout: constrained layout takes seconds on a few dozen panels
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.4 * rows + 0.4), squeeze=False)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.5 / (2.4 * rows + 0.4) + 0.02,
                        top=1 - 0.5 / (2.4 * rows + 0.4) - 0.02, wspace=0.3, hspace=0.45)
    for ax in axes.flat[len(decays):]:
        ax.set_visible(False)
    for k, (ax, d) in enumerate(zip(axes.flat, decays, strict=False)):
        sel = (t >= d.start) & (t <= d.stop)
        ax.plot(t[sel], x[sel], "-", lw=0.4, color="0.5", label="record")
        if d.params:
            ax.plot(t[sel], d.evaluate(t[sel]), "-", lw=0.8,
                    color="C0" if d.accepted else "C3", label="fit")
        head = (f"{k + 1}: f_n {d.natural_frequency_hz:.3f} Hz, zeta {d.damping_ratio:.4f}"
                if d.accepted else f"{k + 1}: rejected: {d.reason}")
        ax.set_title(head if len(head) < 60 else head[:57] + "...", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=6)
    fig.supxlabel("time [s]", fontsize=8)
    fig.supylabel("signal", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    return fig
