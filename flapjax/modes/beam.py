r"""Beam finite-element modes of a wing whose section varies along the span (pure JAX).

Model: a cantilevered Euler-Bernoulli bending + St-Venant torsion beam along the elastic axis,

$$W(x, y, t) = w(y, t) + (x - x_{ea}(y))\,\theta(y, t),$$

with the section properties of `Wing.section` (EI, GJ, mu, x_cg, x_ea, I_ea). Kinetic and strain
energies per unit length,

$$T = \tfrac12[\mu\dot w^2 + 2\mu(x_{cg} - x_{ea})\dot w\dot\theta + I_{ea}\dot\theta^2],\qquad
U = \tfrac12[EI\,w''^2 + GJ\,\theta'^2],$$

so an offset between the mass centre and the elastic axis couples bending and twist through the
mass matrix. Elements: Hermite cubics for w (nodal w, w') and linear Lagrange for theta, three
DOFs per node; 4-point Gauss quadrature per element (exact for EI cubic in y, i.e. a linearly
tapered thickness, and for the mass terms of a linear mu). The root node is clamped
(w = w' = theta = 0). The mesh is uniform with nodes moved or added at the ends of every layer and
every gauge grid, so that section jumps and gauge averages fall on element boundaries.

Eigenproblem $K v = \lambda M v$: with the Cholesky factor $M = LL^T$, $A = L^{-1}KL^{-T}$ is
symmetric, $A u = \lambda u$ by `eigh`, and $v = L^{-T}u$ is mass-normalised ($v^T M v = 1$)
by construction. Every step is differentiable in every section property.

**Repeated eigenvalues.** The derivative of an eigenvector is
$dv_i = \sum_{j\ne i} v_j\,(v_j^T dA\, v_i)/(\lambda_i - \lambda_j)$, which is undefined when
two eigenvalues coincide (a bending and a torsion mode crossing while a design changes). Our
`eigh` drops the terms whose gap is below `DEGENERATE_GAP` times the pair's eigenvalues:
within a degenerate cluster the basis is then held fixed (any rotation of it is an equally
valid set of modes), and every quantity that depends on the cluster only through its span
(the sum of the modal responses, the eigenvalues themselves) has the correct derivative; the
derivative of one vector of an exactly repeated pair is not defined and is not claimed. A
warning is issued when two of the retained modes are within `DEGENERATE_GAP` of each other.
"""

from __future__ import annotations

import dataclasses
import warnings

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np

from .._checks import concrete
from .._compile import top_level_jit
from ..errors import InputError
from ..wing import Wing
from .base import Modes, check_count, gauge_strain_rows, mode_character
from .table import ModeTable

#: relative eigenvalue gap below which two modes are treated as degenerate.
DEGENERATE_GAP = 1e-9
_XG, _WG = np.polynomial.legendre.leggauss(4)
_XI = 0.5 * (_XG + 1.0)  # Gauss points on [0, 1]
_WI = 0.5 * _WG


@jax.custom_jvp
def safe_eigh(a):
    """`jnp.linalg.eigh` whose derivative ignores degenerate pairs (see the module docstring)."""
    w, v = jnp.linalg.eigh(a)
    return w, v


@safe_eigh.defjvp
def _safe_eigh_jvp(primals, tangents):
    (a,), (da,) = primals, tangents
    w, v = safe_eigh(a)
    da = 0.5 * (da + jnp.swapaxes(da, -1, -2))
    vdv = jnp.swapaxes(v, -1, -2) @ da @ v
    dw = jnp.diagonal(vdv, axis1=-2, axis2=-1)
    gap = w[..., None, :] - w[..., :, None]
    # relative to the pair's own eigenvalues (the spectrum's largest would make distinct low
    # modes "degenerate" when stiff DOFs sit far above them)
    scale = jnp.maximum(jnp.abs(w)[..., None, :], jnp.abs(w)[..., :, None])
    ok = jnp.abs(gap) > DEGENERATE_GAP * scale
    F = jnp.where(ok, 1.0 / jnp.where(ok, gap, 1.0), 0.0)
    dv = v @ (F * vdv)
    return (w, v), (dw, dv)


def _hermite(xi):
    """Hermite cubic N, dN/dxi, d2N/dxi2 on [0, 1] for (w_a, w'_a h, w_b, w'_b h); (4, ...)."""
    N = np.stack([1 - 3 * xi**2 + 2 * xi**3, xi - 2 * xi**2 + xi**3,
                  3 * xi**2 - 2 * xi**3, -(xi**2) + xi**3])
    dN = np.stack([-6 * xi + 6 * xi**2, 1 - 4 * xi + 3 * xi**2, 6 * xi - 6 * xi**2,
                   -2 * xi + 3 * xi**2])
    d2N = np.stack([-6 + 12 * xi, -4 + 6 * xi, 6 - 12 * xi, -2 + 6 * xi])
    return N, dN, d2N


def beam_mesh(wing: Wing, elements: int) -> np.ndarray:
    """Node positions (fractions of the span) for `elements` elements, with nodes at the ends
    of every layer and every gauge grid (numpy; the positions must be concrete)."""
    if not isinstance(elements, (int, np.integer)) or isinstance(elements, bool) or elements < 1:
        raise InputError(f"modes.elements must be a positive integer, got {elements!r}")
    span = concrete(wing.span)
    extra = []
    for la in wing.layers:
        extra += [concrete(la.start), concrete(la.end)]
    for g in wing.gauges:
        y, length = concrete(g.y), concrete(g.length)
        if y is None or length is None or span is None:
            extra.append(None)
        else:
            extra += [(y - length / 2) / span, (y + length / 2) / span]
    if any(e is None for e in extra):
        raise InputError("beam modes need concrete layer extents and gauge positions "
                          "(they set the mesh); do not batch them")
    nodes = np.linspace(0.0, 1.0, int(elements) + 1)
    h = 1.0 / elements
    for p in sorted(float(e) for e in extra):
        p = min(max(p, 0.0), 1.0)
        i = int(np.argmin(np.abs(nodes - p)))
        if abs(nodes[i] - p) < 1e-12:
            continue
        if 0 < i < len(nodes) - 1 and abs(nodes[i] - p) < 0.3 * h and not _pinned(nodes[i], extra):
            nodes[i] = p
        else:
            nodes = np.sort(np.append(nodes, p))
    return np.unique(nodes)


def _pinned(node, extra) -> bool:
    return any(abs(node - float(e)) < 1e-12 for e in extra)


TORSION = ("st-venant", "plate")


def _layout(torsion: str):
    """(DOFs per node, DOFs clamped at the root, positions of w, w', theta, theta' in a node)."""
    if torsion == "st-venant":
        return 3, 3, (0, 1, 2, None)
    return 4, 4, (0, 1, 2, 3)


def _assemble(wing: Wing, nodes, torsion: str = "st-venant") -> dict:
    """Section properties at the Gauss points, interpolation rows and K, M on the mesh `nodes`.

    `torsion="st-venant"`: linear twist elements, U = GJ theta'^2 / 2, theta' free at the root.
    `torsion="plate"`: Hermite twist elements with the Kirchhoff-plate energy of
    W = w + (x - x_ea) theta, U = [GJ theta'^2 + E Gamma theta''^2] / 2 with
    E Gamma = sum_i (EI)_i [(x_i - x_ea)^2 + w_i^2/12] (each part's share of EI times its
    chordwise second moment about the elastic axis; E t^3 c^3 / 144 for a plain plate), and the
    warping restrained at the clamp (theta' = 0), so twist also bends the chordwise fibres:
    W_yy = w'' + (x - x_ea) theta''.
    """
    nodes = np.asarray(nodes, dtype=float)
    nd, _, pos = _layout(torsion)
    ne = len(nodes) - 1
    ndof = nd * (ne + 1)
    L = wing.span
    h_frac = np.diff(nodes)  # (E,)
    s = nodes[:-1, None] + h_frac[:, None] * _XI[None, :]  # (E, G)
    sec = wing.section(jnp.asarray(s))
    h = L * jnp.asarray(h_frac)[:, None]  # element length [m], (E, 1)
    wgt = h * jnp.asarray(_WI)[None, :]  # (E, G) [m]
    G = len(_XI)

    N, dN, d2N = _hermite(_XI)  # (4, G)
    scale = np.array([1.0, 0.0, 1.0, 0.0])[:, None]
    hh = h[..., None]  # (E, 1, 1)

    def hermite(Nk, power):  # (E, 4, G): slopes scaled by h, derivatives by h^-power
        return (jnp.asarray(Nk * scale)[None] + jnp.asarray(Nk * (1 - scale))[None] * hh) \
            / hh**power

    def rows(values, which):
        """(E, G, 2 nd) rows: `values` (E, k, G) placed at the element DOFs of `which`."""
        out = jnp.zeros((ne, G, 2 * nd))
        for j, (node, dof) in enumerate(which):
            out = out.at[:, :, node * nd + dof].set(values[:, j, :])
        return out

    wdofs = [(0, pos[0]), (0, pos[1]), (1, pos[0]), (1, pos[1])]
    Bw = rows(hermite(N, 0), wdofs)
    Bwpp = rows(hermite(d2N, 2), wdofs)
    if torsion == "st-venant":
        tdofs = [(0, pos[2]), (1, pos[2])]
        lin = jnp.broadcast_to(jnp.asarray(np.stack([1 - _XI, _XI]))[None], (ne, 2, G))
        dlin = jnp.broadcast_to(jnp.asarray(np.stack([-np.ones(G), np.ones(G)]))[None],
                                (ne, 2, G)) / hh
        Bt, Btp = rows(lin, tdofs), rows(dlin, tdofs)
        Btpp = jnp.zeros_like(Bt)
    else:
        tdofs = [(0, pos[2]), (0, pos[3]), (1, pos[2]), (1, pos[3])]
        Bt, Btp, Btpp = (rows(hermite(Nk, k), tdofs) for k, Nk in enumerate((N, dN, d2N)))
    e = sec.x_cg - sec.x_ea

    def outer(c, a, b):
        return jnp.einsum("eg,egi,egj->eij", wgt * c, a, b)

    Ke = outer(sec.EI, Bwpp, Bwpp) + outer(sec.GJ, Btp, Btp)
    if torsion == "plate":
        Ke = Ke + outer(sec.warping, Btpp, Btpp)
    Me = (outer(sec.mass_per_length, Bw, Bw)
          + outer(sec.mass_per_length * e, Bw, Bt) + outer(sec.mass_per_length * e, Bt, Bw)
          + outer(sec.polar_moment, Bt, Bt))
    idx = nd * np.arange(ne)[:, None] + np.arange(2 * nd)[None, :]
    clamp = _layout(torsion)[1]
    K = jnp.zeros((ndof, ndof)).at[idx[:, :, None], idx[:, None, :]].add(Ke)[clamp:, clamp:]
    M = jnp.zeros((ndof, ndof)).at[idx[:, :, None], idx[:, None, :]].add(Me)[clamp:, clamp:]
    return dict(nodes=nodes, ne=ne, ndof=ndof, idx=idx, sec=sec, s=s, wgt=wgt, K=K, M=M,
                Bw=Bw, Bwpp=Bwpp, Bt=Bt, Btp=Btp, Btpp=Btpp, e=e, nd=nd, pos=pos, clamp=clamp)


def beam_modes(
    wing: Wing,
    count: int = 1,
    *,
    elements: int = 40,
    natural_frequency_hz=None,
    damping_ratio=0.0,
    chord_points: int = 2,
    torsion: str = "st-venant",
) -> Modes:
    """Modes of `wing` from the bending-torsion beam finite-element model (module docstring).

    **Arguments:**

    - `wing`: the `Wing` (any sections and layers).
    - `count`: number of modes kept (lowest natural frequencies).
    - `elements`: number of beam elements (before nodes are added at layer and gauge ends).
    - `natural_frequency_hz`, `damping_ratio`: optional measured values that replace the FE
      natural frequencies (the FE shapes are kept) and set the modal damping.
    - `chord_points`: Gauss points across the chord at each spanwise point of the area
      quadrature (2 integrate the linear-in-x shapes of this model exactly).
    - `torsion`: `"st-venant"` (default; beams and rods) or `"plate"`: the Kirchhoff-plate
      twist energy with the warping restrained at the clamp (see `_assemble`), for plates,
      whose twist then also bends the chordwise fibres and gives a left-right strain
      difference at gauges off the elastic axis.

    **Returns:** `Modes` sampled at 4 Gauss points per element along the span times
    `chord_points` across the chord; modal strain at each gauge is the bending strain
    $-(z_g - z_{na})w''$ averaged over the grid (the composite neutral axis of the section under
    the gauge, the grid at $z_g = t/2 + h_g$) combined with the Kirchhoff shear strain
    $-2z_g\\theta'$ for gauges at an angle to the span.
    """
    count = check_count(count)
    if not isinstance(chord_points, int) or chord_points < 1:
        raise InputError(f"modes.chord_points must be a positive integer, got {chord_points!r}")
    if torsion not in TORSION:
        raise InputError(f"modes.torsion must be one of {', '.join(TORSION)}, got {torsion!r}")
    nodes = beam_mesh(wing, elements)
    nd = _layout(torsion)[0]
    if count > nd * (len(nodes) - 1):
        raise InputError(f"modes.count = {count} exceeds the {nd * (len(nodes) - 1)} beam "
                          "DOFs; raise modes.elements")
    masks = _gauge_elements(wing, nodes)
    modes, _ = _beam_core(wing, count, chord_points, tuple(float(v) for v in nodes), masks,
                          torsion)
    c_shape = concrete(modes.shape)
    if c_shape is not None:
        character = mode_character(modes.x, modes.y, modes.area, c_shape)
        modes = Modes(**{f.name: getattr(modes, f.name) for f in dataclasses.fields(modes)
                         if f.name != "character"}, character=character)
    _warn_degenerate(modes.natural_frequency)
    return modes.with_measured(natural_frequency_hz, damping_ratio)


@top_level_jit
def _beam_core(wing, count, chord_points, nodes, masks, torsion="st-venant"):
    asm = _assemble(wing, nodes, torsion)
    idx, nd, pos, clamp = asm["idx"], asm["nd"], asm["pos"], asm["clamp"]
    sec, s, wgt, K, M = asm["sec"], asm["s"], asm["wgt"], asm["K"], asm["M"]
    Bw, Bwpp, Bt, Btp, e = asm["Bw"], asm["Bwpp"], asm["Bt"], asm["Btp"], asm["e"]
    Btpp = asm["Btpp"]
    L = wing.span
    Lc = jnp.linalg.cholesky(M)
    A = jsl.solve_triangular(Lc, jsl.solve_triangular(Lc, K, lower=True).T, lower=True)
    lam, U = safe_eigh(0.5 * (A + A.T))
    V = jsl.solve_triangular(Lc.T, U[:, :count], lower=False)  # (free DOFs, n)
    lam = lam[:count]
    d = jnp.concatenate([jnp.zeros((clamp, count)), V])  # full DOF vectors (ndof, n)
    de = d[idx]  # (E, 2 nd, n)

    # deterministic sign: W at the leading edge of the tip is positive.
    tip = wing.section(jnp.ones(1))
    w_tip, th_tip = d[-nd + pos[0]], d[-nd + pos[2]]
    sgn = jnp.where(w_tip + (tip.leading_edge[0] - tip.x_ea[0]) * th_tip >= 0, 1.0, -1.0)
    de = de * sgn
    w_tip, th_tip = w_tip * sgn, th_tip * sgn

    w = jnp.einsum("egi,ein->egn", Bw, de)  # (E, G, n)
    th = jnp.einsum("egi,ein->egn", Bt, de)
    w_pp = jnp.einsum("egi,ein->egn", Bwpp, de)
    th_p = jnp.einsum("egi,ein->egn", Btp, de)
    th_pp = jnp.einsum("egi,ein->egn", Btpp, de)

    # area quadrature: Gauss points along the span x chord_points across the chord.
    xc, wc = np.polynomial.legendre.leggauss(chord_points)
    xq = (sec.leading_edge - sec.chord / 2)[..., None] + sec.chord[..., None] / 2 * xc  # (E,G,C)
    aq = wgt[..., None] * sec.chord[..., None] / 2 * wc
    yq = wing.root_offset + L * jnp.asarray(s)
    Wq = w[:, :, None, :] + (xq - sec.x_ea[..., None])[..., None] * th[:, :, None, :]
    shape = Wq.reshape(-1, count).T
    shape_dx = jnp.broadcast_to(th[:, :, None, :], Wq.shape).reshape(-1, count).T
    chord_pts = jnp.broadcast_to(sec.chord[..., None], xq.shape).reshape(-1)
    le_pts = jnp.broadcast_to(sec.leading_edge[..., None], xq.shape).reshape(-1)
    y_pts = jnp.broadcast_to(yq[..., None], xq.shape).reshape(-1)

    mu = sec.mass_per_length
    wm = (wgt * mu)[..., None]
    S0 = jnp.sum(wm * (w + e[..., None] * th), axis=(0, 1))
    Sy = jnp.sum(wm * yq[..., None] * (w + e[..., None] * th), axis=(0, 1))
    Sx = jnp.sum(wgt[..., None] * (mu * sec.x_cg)[..., None] * w
                 + wgt[..., None] * (sec.x2_moment - sec.x_ea * mu * sec.x_cg)[..., None] * th,
                 axis=(0, 1))
    tip_shape = w_tip + (0.0 - tip.x_ea[0]) * th_tip

    if wing.gauges:
        inside = dict(zip(wing.gauge_names, masks, strict=True))

        def curvature(g):
            m = jnp.asarray(inside[g.name])[:, None]
            zg = (sec.thickness / 2 + g.grid_height) * (1.0 if g.side == "top" else -1.0)
            dist = zg - sec.z_na
            # W_yy at the gauge's chordwise position: w'' + (x_g - x_ea) theta''
            wyy = w_pp + (g.x - sec.x_ea)[..., None] * th_pp
            return jnp.sum((m * wgt * -dist)[..., None] * wyy, axis=(0, 1)) / g.length

        def twist_rate(g):
            m = jnp.asarray(inside[g.name])[:, None]
            return jnp.sum((m * wgt)[..., None] * th_p, axis=(0, 1)) / g.length

        gauge_strain = gauge_strain_rows(wing, curvature, twist_rate)
    else:
        gauge_strain = jnp.zeros((0, count))

    modes = Modes(
        natural_frequency=jnp.sqrt(lam),
        damping_ratio=jnp.zeros(count),
        x=xq.reshape(-1), y=y_pts, area=aq.reshape(-1), shape=shape,
        mass_moment_0=S0, mass_moment_x=Sx, mass_moment_y=Sy,
        tip_shape=tip_shape, gauge_strain=gauge_strain, tip_twist=th_tip,
        shape_dx=shape_dx, chord=chord_pts, leading_edge=le_pts,
        gauge_names=wing.gauge_names, strip_points=chord_points,
    )
    return modes, d * sgn


def beam_matrices(wing: Wing, elements: int = 40, torsion: str = "st-venant"):
    """Stiffness and mass matrices (K, M) of the clamped beam (root DOFs removed), DOFs
    (w, w', theta) per node (and theta' with `torsion="plate"`) from root to tip; the same
    assembly as `beam_modes`."""
    asm = _assemble(wing, beam_mesh(wing, elements), torsion)
    return asm["K"], asm["M"]


def beam_mode_table(wing: Wing, count: int = 1, *, elements: int = 40, chord_points: int = 3,
                    torsion: str = "st-venant"):
    """The beam modes of `wing` as a `ModeTable` (mass-normalised shapes at every node times
    `chord_points` equally spaced chordwise positions from trailing to leading edge, the FE
    frequencies and the modal strain at every gauge), e.g. to write with `write_mode_table`."""
    count = check_count(count)
    nodes = beam_mesh(wing, elements)
    masks = _gauge_elements(wing, nodes)
    modes, d = _beam_core(wing, count, 2, tuple(float(v) for v in nodes), masks, torsion)
    sec = wing.section(jnp.asarray(nodes))
    nd, _, pos = _layout(torsion)
    w, th = np.asarray(d[pos[0]::nd]), np.asarray(d[pos[2]::nd])  # (nodes, n)
    c, le, xea = (np.asarray(v) for v in (sec.chord, sec.leading_edge, sec.x_ea))
    frac = np.linspace(0.0, 1.0, chord_points)
    x = (le - c)[:, None] + c[:, None] * frac[None, :]  # (nodes, C)
    W = w[:, None, :] + (x - xea[:, None])[..., None] * th[:, None, :]
    y = np.broadcast_to(float(concrete(wing.span)) * nodes[:, None], x.shape)
    strain = {name: np.asarray(modes.gauge_strain[i]) for i, name in enumerate(wing.gauge_names)}
    return ModeTable(frequency_hz=np.asarray(modes.natural_frequency) / (2 * np.pi),
                     x=x.ravel(), y=y.ravel(), shape=W.reshape(-1, count), strain=strain)


def _gauge_elements(wing: Wing, nodes: np.ndarray) -> tuple:
    """Masks (E,) of the elements under each gauge grid, in gauge order, as hashable tuples
    (the mesh has nodes at the grid ends)."""
    span = float(concrete(wing.span))
    out = []
    for g in wing.gauges:
        y, length = float(concrete(g.y)), float(concrete(g.length))
        s1, s2 = (y - length / 2) / span, (y + length / 2) / span
        m = (nodes[:-1] >= s1 - 1e-12) & (nodes[1:] <= s2 + 1e-12)
        out.append(tuple(float(v) for v in m))
    return tuple(out)


def _warn_degenerate(lam) -> None:
    lc = concrete(lam)
    if lc is None or lc.size < 2:
        return
    gaps = np.diff(lc) / np.max(np.abs(lc))
    if np.any(gaps < DEGENERATE_GAP):
        warnings.warn(
            "two retained beam modes have (nearly) equal natural frequencies; their individual "
            "shapes are not unique and their derivatives are not defined", stacklevel=3)
