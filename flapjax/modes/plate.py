r"""Plate (flat-shell) finite-element modes of a wing's planform (pure JAX, float64).

**Mesh.** A structured quad mesh of the planform of `Wing`: `elements` rows along the span (node
rows at fixed spanwise fractions s, with extra rows at the station breaks, layer ends and gauge
grid ends, as `beam_mesh` does) times `chord_elements` columns across the chord. Node (i, j) of
row i (fraction $s_i$) sits at $x = x_{le}(s_i) - c(s_i)\,\eta_j$, $y = y_{root} + s_i L$, with
$\eta_j$ the chord fractions from the leading edge (0) to the trailing edge (1) ($j/n_c$, with
lines moved or added at the chordwise edges of rect layers). Each row takes its own leading edge
and chord, so tapered and curved planforms work. `PlateMesh` holds the node coordinates (N, 2),
the quads (E, 4) (counter-clockwise in x-y: natural $\xi$ towards +x, the leading edge, natural
$\eta$ towards the tip) and the root nodes. Node index = i (n_c + 1) + j.

**DOFs (fixed; `flapjax.modes.stiffener` codes against it).** Six per node, in this order:
$[u, v, w, r_x, r_y, r_z]$: displacements along x (chordwise), y (span), z (normal) and the
right-handed rotations about x, y, z. Global DOF of node n, component c: 6 n + c. A point at height
z above the reference plane (the plate mid-plane) moves by
$(U, V, W) = (u + z\,r_y,\; v - z\,r_x,\; w)$, so Kirchhoff's normal gives $r_x = w_{,y}$,
$r_y = -w_{,x}$. The plate gives no stiffness to $r_z$ (no drilling stiffness); those DOFs are
removed unless a caller's contribution makes them active.

**Element.** Bilinear isoparametric flat-shell quad (2 x 2 Gauss):

- bending + transverse shear: MITC4 (Bathe & Dvorkin 1985, Int. J. Numer. Meth. Eng. 21:367),
  Reissner-Mindlin with the covariant transverse shear strains interpolated from the edge
  mid-points (tying points (0, +-1) for $\gamma_{\xi z}$, (+-1, 0) for $\gamma_{\eta z}$). Chosen
  over DKT/DKQ because it is isoparametric (tapered, curved quads are exact in geometry), shares
  the bilinear interpolation and the 2 x 2 rule with the membrane, does not lock in shear at
  t/c = 0.005 (the assumed shear field has no spurious shear in pure bending), passes the patch
  test and is the standard thin/thick shell quad (ADINA, Abaqus S4-family). The shear stiffness
  is $\kappa G t$ with $\kappa = 5/6$; for thin wings its effect on frequencies is $O((t/a)^2)$.
- membrane: plane stress, QM6 (Taylor, Beresford & Wilson 1976, Int. J. Numer. Meth. Eng.
  10:1211): Q4 plus Wilson's incompatible modes $1 - \xi^2$, $1 - \eta^2$ in u and v, their
  derivatives taken with the centre Jacobian and scaled by $\det J_0/\det J$ (passes the patch
  test on distorted quads), condensed statically per element. Exact in pure in-plane bending on
  rectangles, so the in-plane cantilever needs no fine chordwise mesh (plain Q4 locks there).
- laminate: per Gauss point the A, B, D matrices about the plate mid-plane, the plate plus every
  `wing.layers` entry with `shape="rect"` whose extent covers the element's centroid (layer
  `x` +- `width`/2, `start`..`end`; centroid height $z_i = \pm(t + h_i)/2$ for top/bottom, 0 for
  mid, as in `Wing.section`): $A = \sum Q_i h_i$, $B = \sum Q_i h_i z_i$,
  $D = \sum Q_i (h_i^3/12 + h_i z_i^2)$, $Q_i$ the isotropic plane-stress matrix
  ($Q_{66} = G_i$). B couples membrane and bending for an asymmetric laminate (a gauge patch on
  one side), so the mid-plane reference is exact and the neutral surface is implied.
  `shape="round"` layers (rods) are not plate layers: they are beams, added by `extra`
  (`flapjax.modes.stiffener`).
- mass: consistent, from the 3-D field above: per area $m_0 = \sum\rho_i h_i$,
  $m_1 = \sum\rho_i h_i z_i$, $m_2 = \sum\rho_i(h_i^3/12 + h_i z_i^2)$ (in-plane and normal
  translational mass, the offset of an asymmetric laminate's mass, rotary inertia). The mass
  matrix is split by displacement component, $M = \sum_i M_{ii}$ with
  $M_{il} = \int N_i^T N_l\,dm$ ($N_i$ the rows of the interpolation of component i), which
  gives the modal mass couplings exactly (below).

**Supports.** `root="clamped"` (default) clamps all six DOFs of the nodes at s = 0;
`root="free"` leaves them free (a support then comes from `extra`, e.g. a rod stub).

**Extra contributions (stiffeners, stubs).** `extra` is a callable `extra(mesh) -> Extra`
evaluated inside the trace with the plate's `PlateMesh`; it returns an `Extra` (a NamedTuple):
`mesh` (the same or an extended `PlateMesh`: plate nodes first, appended nodes after, quads
unchanged), `K`, `M` (6 N' x 6 N' jnp arrays added to the plate's, padded), `clamp` (numpy bool
(6 N',) of DOFs to clamp, or None), `active` (numpy bool (6 N',) of DOFs that the contribution
stiffens, or None: then the $r_z$ of plate nodes stay inactive and every DOF of appended nodes is
active) and `M_split` (optional (3, 3, 6 N', 6 N') component split of its M, see above; None
takes the translational blocks of its M, exact for masses whose rotary inertia is negligible).

**Eigen-solve.** The rotational DOFs carry only the small rotary inertia $m_2 \sim \rho t^3/12$
while their shear stiffness is $\kappa G t$: their eigenvalues are $O((a/t)^4)$ times the first
one, which would cost a direct `eigh` of the whole system about 1e-6 of relative accuracy at
t/a = 0.005. So the rotations are condensed statically (Guyan): with $X = -K_{rr}^{-1}K_{rt}$,
$T = [I; X]$, $K_r = T^T K T$, $M_r = T^T M T$ over the translational DOFs (exact for massless
rotations; the rotary inertia then enters to first order, a relative frequency error of
$O((t/h)^2 \cdot (\omega/\omega_{shear})^2)$, far below 1e-6). Then `safe_eigh` of
$L^{-1}K_r L^{-T}$ ($M_r = LL^T$), as `flapjax.modes.beam`: every step is differentiable in
every station value. Mode vectors $v = T v_t$ satisfy $v^T M v = \delta$. The solve's derivative is
not the chain rule through the Cholesky factors and triangular inverses (2.7-3.5x the solve in
reverse mode) but the eigenproblem's own (`_solve_jvp`: the condensation's derivative, then
the modal expansion over all eigenpairs, Fox & Kapoor 1968), O(n^2) per kept mode, 1.2x the
solve.

**Modes.** The area quadrature runs along the strips of the mesh: `span_points` Gauss points in
$\eta$ per element row times `chord_points` Gauss points in $\xi$ per chordwise element (a strip
is a line $\eta$ = const, at one y, across all chordwise elements). At each point: `shape` = the
bilinear w, `inplane_shape` = the bilinear (u, v) of the mid-plane, `chord`, `leading_edge` of
the strip (linear between node rows), and the strip's deformed chord line (leading edge to
trailing edge): slope `shape_dx` $= (W_{le} - W_{te})/c$ (x grows towards the leading edge, so
$W \approx W_{ref} + x\,\partial W/\partial x$ as the beam modes have it) and `chord_line`
$= W_{le} - x_{le}\,$`shape_dx` (its value at x = 0). Mass integrals are exact for the discrete
model: with $g$ the DOF vector of the field whose component i is f(x, y) (1, x or y: exact in the
bilinear interpolation, rotations 0), $\int\phi_{k,i} f\,dm = v_k^T M_{ii}\,g$ (`mass_moment_*`
for i = z, `inplane_moment` for x, y) and $B_{kj,il} = v_k^T M_{il} v_j$ (`mass_coupling`),
evaluated element by element. `tip_shape`: W of the tip row at x = 0; `tip_twist`: the tip chord
line's slope. `gauge_strain`: $\varepsilon = \varepsilon^0 + z\,\kappa$ (membrane with the
recovered incompatible modes, plus bending) at $z = \pm(t/2 + h_g)$ from the plate mid-plane, read
as $\cos^2\beta\,\varepsilon_{yy} + \sin^2\beta\,\varepsilon_{xx} + \sin\beta\cos\beta\,
\gamma_{xy}$, averaged along the grid (3 Gauss points per element row under the grid, at the
gauge's x). Sign: W of the tip's leading-edge node is positive (for in-plane modes, whose W
there is ~0, u + v of that node).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np
from jaxtyping import Array

from .. import limits
from .._checks import concrete
from .._compile import top_level_jit
from ..errors import InputError
from ..wing import Wing
from .base import Modes, check_count, mode_character
from .beam import DEGENERATE_GAP, _warn_degenerate, safe_eigh

#: DOFs per node and their names, in order.
NDOF = 6
DOF_NAMES = ("u", "v", "w", "rx", "ry", "rz")
SHEAR_CORRECTION = 5.0 / 6.0
ROOTS = ("clamped", "free")
#: default mesh: elements along the span, across the chord.
PLATE_ELEMENTS, PLATE_CHORD_ELEMENTS = 20, 6
#: most plate elements (dense K and M of 6 N DOFs: about 1 GB at this size); `limits.lifted`
#: (`--allow-large`) lifts it.
MAX_PLATE_ELEMENTS = 1500

_XG2 = np.array([-1.0, 1.0]) / np.sqrt(3.0)
_XI_NODE = np.array([-1.0, 1.0, 1.0, -1.0])
_ETA_NODE = np.array([-1.0, -1.0, 1.0, 1.0])


@dataclasses.dataclass(frozen=True)
class PlateMesh:
    """Structured plate mesh (module docstring).

    - `nodes`: (N, 2) x, y of the nodes [m] (jnp; may be traced); plate nodes first.
    - `quads`: (E, 4) node indices of the plate quads, counter-clockwise in x-y (numpy).
    - `root`: indices of the nodes at s = 0 (numpy).
    - `s`: (rows + 1,) spanwise fractions of the node rows; `eta`: (cols + 1,) chord fractions
      from the leading edge (numpy).
    - `plate_nodes`: number of plate nodes (nodes beyond it were appended by `extra`).
    """

    nodes: Array
    quads: np.ndarray
    root: np.ndarray
    s: np.ndarray
    eta: np.ndarray
    plate_nodes: int

    @property
    def rows(self) -> int:
        return len(self.s) - 1

    @property
    def cols(self) -> int:
        return len(self.eta) - 1

    def node(self, i, j):
        """Index of the node of row i (spanwise) and column j (0 at the leading edge)."""
        return np.asarray(i) * (self.cols + 1) + np.asarray(j)

    def dof(self, node, component):
        """Global DOF index of `component` (0..5 or a name of `DOF_NAMES`) of `node`."""
        c = DOF_NAMES.index(component) if isinstance(component, str) else component
        return NDOF * np.asarray(node) + c


class Extra(NamedTuple):
    """What an `extra` callable returns (module docstring)."""

    mesh: PlateMesh
    K: Array
    M: Array
    clamp: np.ndarray | None = None
    active: np.ndarray | None = None
    M_split: Array | None = None


# ---- mesh ---------------------------------------------------------------------------------

def _insert(nodes: np.ndarray, points, h: float) -> np.ndarray:
    """Nodes of a uniform grid with each point moved to (if within 0.3 h) or added."""
    nodes = nodes.copy()
    pts = sorted(min(max(float(p), 0.0), 1.0) for p in points)
    for p in pts:
        i = int(np.argmin(np.abs(nodes - p)))
        if abs(nodes[i] - p) < 1e-12:
            continue
        pinned = any(abs(nodes[i] - q) < 1e-12 for q in pts)
        if 0 < i < len(nodes) - 1 and abs(nodes[i] - p) < 0.3 * h and not pinned:
            nodes[i] = p
        else:
            nodes = np.sort(np.append(nodes, p))
    return np.unique(nodes)


def _positive_int(key, value):
    if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1:
        raise InputError(f"modes.{key} must be a positive integer, got {value!r}")
    return int(value)


def check_plate_size(elements, chord_elements) -> None:
    """One-line `InputError` for a mesh size that is not a positive integer or too large."""
    elements = _positive_int("elements", elements)
    chord_elements = _positive_int("chord_elements", chord_elements)
    if elements * chord_elements > MAX_PLATE_ELEMENTS and not limits.is_lifted():
        raise InputError(
            f"modes.elements x modes.chord_elements = {elements} x {chord_elements} exceeds "
            f"the limit of {MAX_PLATE_ELEMENTS} plate elements (dense matrices); "
            "--allow-large lifts it")


def mesh_lines(wing: Wing, elements: int = PLATE_ELEMENTS,
               chord_elements: int = PLATE_CHORD_ELEMENTS):
    """Spanwise fractions of the node rows and chord fractions of the node columns (numpy):
    uniform, with lines at station breaks, layer ends, gauge grid ends and (chordwise) the edges
    of rect layers at their mid-extent (the values must be concrete)."""
    check_plate_size(elements, chord_elements)
    span = concrete(wing.span)
    extra = []
    if wing.stations is not None:
        st = concrete(wing.stations)
        extra += [None] if st is None else list(st[1:-1])
    for la in wing.layers:
        extra += [concrete(la.start), concrete(la.end)]
    for g in wing.gauges:
        y, length = concrete(g.y), concrete(g.length)
        if y is None or length is None or span is None:
            extra.append(None)
        else:
            extra += [(y - length / 2) / span, (y + length / 2) / span]
    if any(e is None for e in extra):
        raise InputError("plate modes need concrete stations, layer extents and gauge positions "
                         "(they set the mesh); do not batch them")
    s = _insert(np.linspace(0.0, 1.0, elements + 1), extra, 1.0 / elements)
    cuts = []
    for la in wing.layers:
        if la.shape != "rect" or la.width is None:
            continue
        sm = np.atleast_1d(0.5 * (float(concrete(la.start)) + float(concrete(la.end))))
        # eager on concrete geometry even inside a trace (a design's traced thickness)
        with jax.ensure_compile_time_eval():
            c, le = (concrete(v) for v in _planform(wing, jnp.asarray(sm)))
            w = concrete(_at(wing, la.width, jnp.asarray(sm)))
            xc = (le - c / 2 if la.x is None
                  else concrete(_at(wing, la.x, jnp.asarray(sm))))
        if any(v is None for v in (c, le, w, xc)):
            continue
        cuts += [float((le[0] - (xc[0] + w[0] / 2)) / c[0]),
                 float((le[0] - (xc[0] - w[0] / 2)) / c[0])]
    eta = _insert(np.linspace(0.0, 1.0, chord_elements + 1), cuts, 1.0 / chord_elements)
    return s, eta


def _planform(wing: Wing, s):
    """Chord and leading edge at spanwise fractions s, as `Wing.section` has them."""
    c = _at(wing, wing.chord, s)
    le = c / 2 if wing.leading_edge is None else _at(wing, wing.leading_edge, s)
    return c, le


def plate_mesh(wing: Wing, s: np.ndarray, eta: np.ndarray) -> PlateMesh:
    """The `PlateMesh` on node rows `s` and columns `eta` (see `mesh_lines`)."""
    c, le = _planform(wing, jnp.asarray(s))
    x = le[:, None] - c[:, None] * jnp.asarray(eta)[None, :]
    y = jnp.broadcast_to((wing.root_offset + wing.span * jnp.asarray(s))[:, None], x.shape)
    nr, nc = len(s) - 1, len(eta) - 1
    i, j = np.meshgrid(np.arange(nr), np.arange(nc), indexing="ij")
    n = lambda a, b: a * (nc + 1) + b  # noqa: E731
    quads = np.stack([n(i, j + 1), n(i, j), n(i + 1, j), n(i + 1, j + 1)], -1).reshape(-1, 4)
    nodes = jnp.stack([x.reshape(-1), y.reshape(-1)], -1)
    return PlateMesh(nodes=nodes, quads=quads, root=np.arange(nc + 1), s=np.asarray(s),
                     eta=np.asarray(eta), plate_nodes=(nr + 1) * (nc + 1))


# ---- element kernels ----------------------------------------------------------------------

def _shape(xi, eta):
    """Bilinear N (..., 4) and dN/d(xi, eta) (..., 2, 4) at natural points (numpy)."""
    xi, eta = np.asarray(xi, float)[..., None], np.asarray(eta, float)[..., None]
    N = 0.25 * (1 + xi * _XI_NODE) * (1 + eta * _ETA_NODE)
    dN = np.stack([0.25 * _XI_NODE * (1 + eta * _ETA_NODE),
                   0.25 * _ETA_NODE * (1 + xi * _XI_NODE)], -2)
    return N, dN


def _shape_j(xi, eta):
    """`_shape` for traced points: N (..., 4), dN (..., 2, 4)."""
    xi, eta = xi[..., None], eta[..., None]
    N = 0.25 * (1 + xi * _XI_NODE) * (1 + eta * _ETA_NODE)
    dN = jnp.stack([0.25 * _XI_NODE * (1 + eta * _ETA_NODE),
                    0.25 * _ETA_NODE * (1 + xi * _XI_NODE)], -2)
    return N, dN


def _jac(dN, X):
    """J[r, c] = d x_c / d xi_r for dN (..., 2, 4) and element coordinates X (E, 4, 2)."""
    return jnp.einsum("...ra,...ac->...rc", dN, X)


def _inv2(J):
    det = J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0]
    inv = jnp.stack([jnp.stack([J[..., 1, 1], -J[..., 0, 1]], -1),
                     jnp.stack([-J[..., 1, 0], J[..., 0, 0]], -1)], -2) / det[..., None, None]
    return inv, det


def _strain_tables():
    """Constant tables of the strain rows (numpy): T_mb (2 d/dx d/dy, 6 rows, 4 nodes, 24 DOFs)
    for membrane strains (rows 0-2) and curvatures (3-5); the MITC4 covariant shear rows at the
    tying points, cov = C_w + x_,r C_x + y_,r C_y (each (4, 24)); T_i (2, 3, 2 modes, 4)."""
    T = np.zeros((2, 6, 4, NDOF))
    # eps_xx = u,x; eps_yy = v,y; gamma_xy = u,y + v,x
    T[0, 0, :, 0] = T[1, 1, :, 1] = T[1, 2, :, 0] = T[0, 2, :, 1] = 1.0
    # beta_x = r_y, beta_y = -r_x: k_xx = ry,x; k_yy = -rx,y; k_xy = ry,y - rx,x
    T[0, 3, :, 4] = T[1, 5, :, 4] = 1.0
    T[1, 4, :, 3] = T[0, 5, :, 3] = -1.0
    T_mb = np.zeros((2, 6, 4, 4 * NDOF))
    for a in range(4):
        T_mb[:, :, a, NDOF * a:NDOF * (a + 1)] = T[:, :, a, :]
    # MITC4: gamma_xi z tied at A (0, 1), C (0, -1); gamma_eta z at D (1, 0), B (-1, 0);
    # gamma_r = w,r + beta_x x,r + beta_y y,r
    tie = np.array([[0.0, 1.0], [0.0, -1.0], [1.0, 0.0], [-1.0, 0.0]])
    Nt, dNt = _shape(tie[:, 0], tie[:, 1])
    r_of = np.array([0, 0, 1, 1])
    Cw, Cx, Cy = (np.zeros((4, 4, NDOF)) for _ in range(3))
    Cw[:, :, 2] = dNt[np.arange(4), r_of]
    Cx[:, :, 4] = Nt
    Cy[:, :, 3] = -Nt
    T_i = np.zeros((2, 3, 2, 4))  # alpha = (u1, u2, v1, v2)
    for k in range(2):
        T_i[0, 0, k, k] = T_i[1, 2, k, k] = 1.0  # eps_xx = P,x a_u; gamma_xy += P,y a_u
        T_i[1, 1, k, 2 + k] = T_i[0, 2, k, 2 + k] = 1.0  # eps_yy = P,y a_v; gamma += P,x a_v
    return T_mb, Cw.reshape(4, -1), Cx.reshape(4, -1), Cy.reshape(4, -1), r_of, dNt, T_i


_T_MB, _C_W, _C_X, _C_Y, _R_OF, _DN_TIE, _T_I = _strain_tables()
_DN_CENTRE = _shape(0.0, 0.0)[1]


def _strain_rows(X, xi, eta):
    """Strain-displacement rows at natural points (xi, eta) (each (E, P)) of elements X (E,4,2).

    Returns Bmb (E, P, 6, 24) membrane strains and curvatures, Bs (E, P, 2, 24) MITC4
    transverse shear, Bi (E, P, 3, 4) incompatible membrane modes, det J (E, P), N (E, P, 4)."""
    N, dN = _shape_j(xi, eta)  # (E,P,4), (E,P,2,4)
    J = _jac(dN, X[:, None])
    Jinv, det = _inv2(J)
    dNx = jnp.einsum("...cr,...ra->...ca", Jinv, dN)  # (E,P,2,4) d/dx, d/dy
    Bmb = jnp.einsum("epca,ckaj->epkj", dNx, _T_MB)
    Jt = _jac(_DN_TIE[None], X[:, None])  # (E, 4 tying points, 2, 2)
    xr = Jt[:, np.arange(4), _R_OF, 0]  # x,r at each tying point (E, 4)
    yr = Jt[:, np.arange(4), _R_OF, 1]
    cov = _C_W[None] + xr[..., None] * _C_X[None] + yr[..., None] * _C_Y[None]  # (E, 4, 24)
    e1, x1 = eta[..., None], xi[..., None]
    g_xi = 0.5 * (1 + e1) * cov[:, None, 0] + 0.5 * (1 - e1) * cov[:, None, 1]
    g_eta = 0.5 * (1 + x1) * cov[:, None, 2] + 0.5 * (1 - x1) * cov[:, None, 3]
    Bs = jnp.einsum("epcr,eprk->epck", Jinv, jnp.stack([g_xi, g_eta], -2))
    # QM6 incompatible modes P = (1 - xi^2, 1 - eta^2): derivatives with the centre Jacobian,
    # scaled by det J0 / det J (Taylor et al. 1976).
    J0inv, det0 = _inv2(_jac(_DN_CENTRE[None], X))  # (E,2,2), (E,)
    dP = jnp.stack([jnp.stack([-2 * xi, jnp.zeros_like(xi)], -1),
                    jnp.stack([jnp.zeros_like(eta), -2 * eta], -1)], -2)  # (E,P,2 r,2 modes)
    dPx = jnp.einsum("ecr,eprk->epck", J0inv, dP) * (det0[:, None] / det)[..., None, None]
    Bi = jnp.einsum("epck,cjkm->epjm", dPx, _T_I)
    return Bmb, Bs, Bi, det, N


def _spd_solve(A, B):
    """A^-1 B for a batch of small SPD matrices A (..., n, n) by Gauss-Jordan elimination
    without pivoting (unrolled elementwise operations: far cheaper to compile than a batched
    LU, and exact in exact arithmetic for SPD A)."""
    n = A.shape[-1]
    for i in range(n):
        onehot = np.arange(n) == i
        piv = A[..., i, i][..., None]
        ra, rb = A[..., i, :] / piv, B[..., i, :] / piv
        f = A[..., :, i] * (1.0 - onehot)
        A = jnp.where(onehot[:, None], ra[..., None, :], A - f[..., None] * ra[..., None, :])
        B = jnp.where(onehot[:, None], rb[..., None, :], B - f[..., None] * rb[..., None, :])
    return B


def _iso_q(E, nu, G):
    z = jnp.zeros_like(E)
    f = E / (1 - nu**2)
    return jnp.stack([jnp.stack([f, nu * f, z], -1), jnp.stack([nu * f, f, z], -1),
                      jnp.stack([z, z, G], -1)], -2)


def _at(wing: Wing, value, s):
    if jnp.ndim(value) == 0:
        return jnp.broadcast_to(jnp.asarray(value, jnp.float64), jnp.shape(s))
    return _interp(s, wing.stations, value)


def _interp(x, xp, fp):
    """`jnp.interp(x, xp, fp)`, its formula step for step, with the interval found by comparing
    x with every station (`searchsorted(method="compare_all")`, a few elementwise ops) instead of
    the default search's while loop: the same values, cheaper to trace and to compile for the
    handful of stations of a wing (a plate core calls it about ten times)."""
    x, xp, fp = (jnp.asarray(v, jnp.float64) for v in (x, xp, fp))
    i = jnp.clip(jnp.searchsorted(xp, x, side="right", method="compare_all"), 1, len(xp) - 1)
    df = fp[i] - fp[i - 1]
    dx = xp[i] - xp[i - 1]
    delta = x - xp[i - 1]
    dx0 = jnp.abs(dx) <= np.spacing(np.finfo(np.float64).eps)  # no NaN gradients at dx ~ 0
    f = jnp.where(dx0, fp[i - 1], fp[i - 1] + (delta / jnp.where(dx0, 1, dx)) * df)
    f = jnp.where(x < xp[0], fp[0], f)
    return jnp.where(x > xp[-1], fp[-1], f)


def _laminate(wing: Wing, s, xc, sc):
    """ABD (…, 6, 6), transverse shear (…, 2, 2), mass per area (m0, m1, m2) at spanwise
    fractions s (E, P); layers cover an element when its centroid (xc, sc) (E,) lies inside."""
    t = _at(wing, wing.thickness, s)
    E = _at(wing, wing.youngs_modulus, s)
    rho = _at(wing, wing.plate_density(), s)
    nu = wing.poisson_ratio
    G = wing.shear_modulus if wing.shear_modulus is not None else E / (2 * (1 + nu))
    G = jnp.broadcast_to(G, s.shape)
    Q = _iso_q(E, nu, G)
    A, Bc, D = Q * t[..., None, None], jnp.zeros_like(Q), Q * (t**3 / 12)[..., None, None]
    Gs = G * t
    m0, m1, m2 = rho * t, jnp.zeros_like(t), rho * t**3 / 12
    c_c, le_c = _planform(wing, sc)
    for la in wing.layers:
        if la.shape != "rect":
            continue  # rods are beams: flapjax.modes.stiffener adds them through `extra`
        w = c_c if la.width is None else _at(wing, la.width, sc)
        x0 = le_c - c_c / 2 if la.x is None else _at(wing, la.x, sc)
        cover = ((sc >= la.start - 1e-12) & (sc <= la.end + 1e-12)
                 & (jnp.abs(xc - x0) <= w / 2 + 1e-12))
        a = cover.astype(jnp.float64)[:, None]  # (E, 1)
        h = _at(wing, la.thickness, s) * a
        z = {"top": (t + h) / 2, "bottom": -(t + h) / 2, "mid": jnp.zeros_like(t)}[la.side]
        Ql = _iso_q(jnp.broadcast_to(la.youngs_modulus, s.shape), la.poisson_ratio,
                    jnp.broadcast_to(la.shear, s.shape))
        A = A + Ql * h[..., None, None]
        Bc = Bc + Ql * (h * z)[..., None, None]
        D = D + Ql * (h**3 / 12 + h * z**2)[..., None, None]
        Gs = Gs + la.shear * h
        m0, m1, m2 = m0 + la.density * h, m1 + la.density * h * z, \
            m2 + la.density * (h**3 / 12 + h * z**2)
    C = jnp.concatenate([jnp.concatenate([A, Bc], -1), jnp.concatenate([Bc, D], -1)], -2)
    S = SHEAR_CORRECTION * Gs[..., None, None] * jnp.eye(2)
    return C, S, (m0, m1, m2), t


def _elements(wing: Wing, mesh: PlateMesh):
    """Element stiffness (E, 24, 24), component mass (E, 3, 3, 24, 24), condensation rows
    R (E, 4, 24) (incompatible modes alpha = R d) and the DOF indices (E, 24)."""
    X = mesh.nodes[mesh.quads]  # (E, 4, 2)
    ne = X.shape[0]
    gx, gy = np.meshgrid(_XG2, _XG2, indexing="ij")
    xi = jnp.broadcast_to(jnp.asarray(gx.ravel()), (ne, 4))
    eta = jnp.broadcast_to(jnp.asarray(gy.ravel()), (ne, 4))
    Bmb, Bs, Bi, det, _ = _strain_rows(X, xi, eta)
    rows = np.repeat(np.arange(mesh.rows), mesh.cols)
    s0, s1 = mesh.s[rows], mesh.s[rows + 1]
    s = jnp.asarray(s0[:, None] + 0.5 * (1 + gy.ravel()[None, :]) * (s1 - s0)[:, None])
    sc = jnp.asarray(0.5 * (s0 + s1))
    xc = jnp.mean(X[..., 0], axis=1)
    C, S, (m0, m1, m2), _ = _laminate(wing, s, xc, sc)
    wd = det  # Gauss weights are 1 for the 2 x 2 rule
    # one contraction for the 24 nodal DOFs and the 4 incompatible modes (membrane rows only)
    Bfull = jnp.concatenate([Bmb, jnp.concatenate([Bi, jnp.zeros_like(Bi)], -2)], -1)
    Kfull = (jnp.einsum("ep,epai,epab,epbj->eij", wd, Bfull, C, Bfull))
    Kdd = Kfull[:, :24, :24] + jnp.einsum("ep,epai,epab,epbj->eij", wd, Bs, S, Bs)
    Kda, Kaa = Kfull[:, :24, 24:], Kfull[:, 24:, 24:]
    R = -_spd_solve(Kaa, jnp.swapaxes(Kda, -1, -2))  # (E, 4, 24)
    Ke = Kdd + Kda @ R
    Ke = 0.5 * (Ke + jnp.swapaxes(Ke, -1, -2))
    mq = _mass_matrix(m0, m1, m2)
    Me = jnp.einsum("ep,epst,spia,tpib->eab", wd, mq, _PHI, _PHI)
    idx = (NDOF * mesh.quads[:, :, None] + np.arange(NDOF)[None, None, :]).reshape(ne, -1)
    X_gp = jnp.einsum("pa,eac->epc", _N_GP, X)
    return Ke, Me, R, idx, dict(wd=wd, mq=mq, xy=X_gp)


def _mass_matrix(m0, m1, m2):
    """[[m0, m1], [m1, m2]] per point (..., 2, 2): the through-thickness moments of the mass."""
    return jnp.stack([jnp.stack([m0, m1], -1), jnp.stack([m1, m2], -1)], -2)


def _displacement_rows():
    """3-D displacement rows at the 2 x 2 Gauss points: Phi0 (u, v, w) and Phi1 (their z
    coefficients r_y, -r_x, 0), each (4 points, 3, 24), and N (4 points, 4 nodes) (numpy)."""
    gx, gy = np.meshgrid(_XG2, _XG2, indexing="ij")
    N, _ = _shape(gx.ravel(), gy.ravel())
    phi0, phi1 = np.zeros((4, 3, 4, NDOF)), np.zeros((4, 3, 4, NDOF))
    for i in range(3):
        phi0[:, i, :, i] = N
    phi1[:, 0, :, 4], phi1[:, 1, :, 3] = N, -N
    return phi0.reshape(4, 3, -1), phi1.reshape(4, 3, -1), N


_PHI0, _PHI1, _N_GP = _displacement_rows()
_PHI = np.stack([_PHI0, _PHI1])


def _assemble(values, idx, n):
    return jnp.zeros((n, n)).at[idx[:, :, None], idx[:, None, :]].add(values)


def _matrices(wing: Wing, s, eta, extra, root):
    mesh = plate_mesh(wing, s, eta)
    Ke, Me, R, idx, gp = _elements(wing, mesh)
    n = NDOF * mesh.plate_nodes
    K = _assemble(Ke, idx, n)
    M = _assemble(Me, idx, n)
    active = np.ones(n, bool)
    active[NDOF - 1::NDOF] = False  # no drilling stiffness in the plate
    clamp = np.zeros(n, bool)
    if root == "clamped":
        clamp[(NDOF * mesh.root[:, None] + np.arange(NDOF)).ravel()] = True
    extra_split = None
    if extra is not None:
        ex = extra(mesh)
        if not isinstance(ex, Extra):
            ex = Extra(*ex)
        n2 = NDOF * ex.mesh.nodes.shape[0]
        if ex.K.shape != (n2, n2) or ex.M.shape != (n2, n2):
            raise InputError(f"extra K, M must be {n2} x {n2} for the mesh it returns")
        pad = n2 - n
        K = jnp.pad(K, ((0, pad), (0, pad))) + ex.K
        M = jnp.pad(M, ((0, pad), (0, pad))) + ex.M
        if ex.active is None:
            active = np.concatenate([active, np.ones(pad, bool)])
        else:
            ea = np.asarray(ex.active, bool)
            active = np.concatenate([active | ea[:n], ea[n:]])
        clamp = np.concatenate([clamp, np.zeros(pad, bool)])
        if ex.clamp is not None:
            clamp = clamp | np.asarray(ex.clamp, bool)
        mesh = ex.mesh
        extra_split = ex.M if ex.M_split is None else ex.M_split
    free = active & ~clamp
    return mesh, K, M, free, dict(R=R, idx=idx, gp=gp, extra_split=extra_split)


def plate_matrices(wing: Wing, elements: int = PLATE_ELEMENTS,
                   chord_elements: int = PLATE_CHORD_ELEMENTS, *, extra=None,
                   root: str = "clamped"):
    """Stiffness and mass matrices of the plate model (module docstring).

    **Returns:** `(mesh, K, M, free)`: the `PlateMesh`, K and M (6 N x 6 N, all DOFs, supports
    not applied) and the numpy bool mask of the DOFs kept in the eigenproblem (clamped DOFs and
    DOFs without stiffness removed).
    """
    _check_root(root)
    s, eta = mesh_lines(wing, elements, chord_elements)
    mesh, K, M, free, _ = _matrices(wing, s, eta, extra, root)
    return mesh, K, M, free


def _check_root(root):
    if root not in ROOTS:
        raise InputError(f"modes.root must be one of {', '.join(ROOTS)}, got {root!r}")


# ---- eigen-solve and Modes ----------------------------------------------------------------

def _solve_parts(K, M, free):
    r"""The primal of `_solve`: every eigenpair of the condensed problem and the pieces its
    derivative reuses, `(lam (t,), Phi (t, t), X (r, t), Lri (r, r))` with
    $K_{rr}^{-1} = L_{ri}^T L_{ri}$ and $\Phi^T M_r \Phi = I$."""
    t, r = _split(free)
    Ktr, Krr = K[np.ix_(t, r)], K[np.ix_(r, r)]
    # two triangular inverses (each a TriangularSolve, the costly op to compile) do the work
    Lr = jnp.linalg.cholesky(0.5 * (Krr + Krr.T))
    Lri = jsl.solve_triangular(Lr, jnp.eye(len(r)), lower=True)
    X = -(Lri.T @ (Lri @ Ktr.T))  # -K_rr^-1 K_rt, (r, t)
    Kr = K[np.ix_(t, t)] + Ktr @ X
    Mtt, Mtr, Mrr = M[np.ix_(t, t)], M[np.ix_(t, r)], M[np.ix_(r, r)]
    Mr = Mtt + Mtr @ X + X.T @ Mtr.T + X.T @ Mrr @ X
    Kr, Mr = 0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T)
    Li = jsl.solve_triangular(jnp.linalg.cholesky(Mr), jnp.eye(len(t)), lower=True)
    A = Li @ Kr @ Li.T
    lam, U = safe_eigh(0.5 * (A + A.T))
    return lam, Li.T @ U, X, Lri


def _split(free):
    dof = np.arange(len(free)) % NDOF
    return np.flatnonzero(free & (dof < 3)), np.flatnonzero(free & (dof >= 3))


def _full(V_t, X, free):
    t, r = _split(free)
    return jnp.zeros((len(free),) + V_t.shape[1:]).at[t].set(V_t).at[r].set(X @ V_t)


@functools.partial(jax.custom_jvp, nondiff_argnums=(2, 3))
def _solve(K, M, free, count):
    """Guyan-condensed (rotations) mass-normalised eigenpairs: (lam (n,), V (6N, n)).

    `free` (numpy bool mask) and `count` are static. The derivative is the generalised
    eigenproblem's own (`_solve_jvp`), not the chain rule through the Cholesky factors and
    triangular inverses, which cost 2.7-3.5x the solve in reverse mode (measured on the resonant
    wing: 762 free DOFs, 444 after condensation)."""
    lam, Phi, X, _ = _solve_parts(K, M, free)
    return lam[:count], _full(Phi[:, :count], X, free)


@_solve.defjvp
def _solve_jvp(free, count, primals, tangents):
    r"""Derivative of the condensed eigenpairs, linear in $(dK, dM)$ and built from the
    primal's factors only, so that reverse mode transposes a handful of thin products.

    With $T = [I; X]$, $X = -K_{rr}^{-1}K_{rt}$, the mode vectors $v = T\phi$ and
    $\Phi^T M_r\Phi = I$:

    - $dX = -K_{rr}^{-1}(dK\,T)_r$;
    - $dK_r = T^T dK\,T$ (the terms in $dX$ cancel: the $r$ rows of $KT$ are zero);
    - $dM_r = T^T dM\,T + dX^T (MT)_r + (MT)_r^T dX$;
    - with $P = \Phi^T dK_r \Phi_c$, $Q = \Phi^T dM_r \Phi_c$ (kept columns $c$):
      $d\lambda_i = P_{ii} - \lambda_i Q_{ii}$ and $d\phi_i = \Phi C_{:i}$,
      $C_{ji} = (P_{ji} - \lambda_i Q_{ji})/(\lambda_i - \lambda_j)$ for $j \ne i$,
      $C_{ii} = -Q_{ii}/2$ (the modal expansion of Fox & Kapoor 1968, with the mass
      normalisation);
    - a pair whose gap is below `DEGENERATE_GAP` times its own eigenvalues is degenerate: its
      terms take $C_{ji} = -Q_{ji}/2$, the symmetric split of the normalisation
      ($C_{ij} + C_{ji} = -Q_{ij}$), so the cluster's basis stays M-orthonormal and its span
      (and every quantity that depends only on it) has the right derivative;
    - $dv = [d\phi;\; dX\,\phi + X d\phi]$.

    Every product is thin (n x n times n x count), so the tangent costs O(n^2 count)."""
    K, M = primals
    dK, dM = tangents
    dK = 0.5 * (dK + dK.T)
    dM = 0.5 * (dM + dM.T)
    t, r = _split(free)
    lam, Phi, X, Lri = _solve_parts(K, M, free)
    Phc, lc = Phi[:, :count], lam[:count]
    V = _full(Phc, X, free)
    Kinv_r = lambda y: Lri.T @ (Lri @ y)  # K_rr^-1 y

    def T_t(y):  # T^T y for y over all DOFs
        return y[t] + X.T @ y[r]

    dKV = dK @ V  # (6N, c)
    dX_phi = -Kinv_r(dKV[r])  # dX phi_c, (r, c)
    MT_r = M[np.ix_(r, t)] + M[np.ix_(r, r)] @ X  # (M T)_r, (r, t)
    y = MT_r @ Phc  # (r, c)
    # dX^T y = -(dK T)_r^T K_rr^-1 y = -T^T dK [0; K_rr^-1 y]
    z = jnp.zeros((len(free), count)).at[r].set(Kinv_r(y))
    dKr_phi = T_t(dKV)
    dMr_phi = T_t(dM @ V) - T_t(dK @ z) + MT_r.T @ dX_phi
    P = Phi.T @ dKr_phi  # (t, c)
    Q = Phi.T @ dMr_phi
    G = P - lc[None, :] * Q
    gap = lc[None, :] - lam[:, None]  # lambda_i - lambda_j, (t, c)
    # relative to the pair's own eigenvalues, not the spectrum's largest (the membrane DOFs'
    # ~1e13 would make distinct low modes of a film "degenerate")
    scale = jnp.maximum(jnp.abs(lc)[None, :], jnp.abs(lam)[:, None])
    ok = jnp.abs(gap) > DEGENERATE_GAP * scale
    C = jnp.where(ok, G / jnp.where(ok, gap, 1.0), 0.0)
    idx = np.arange(count)
    diag = np.arange(len(t))[:, None] == idx[None, :]
    C = jnp.where(diag | ~ok, -0.5 * Q, C)
    dlam = G[idx, idx]
    dphi = Phi @ C
    dV = (jnp.zeros((len(free), count)).at[t].set(dphi, unique_indices=True)
          .at[r].set(dX_phi + X @ dphi, unique_indices=True))
    return (lc, V), (dlam, dV)


def plate_modes(
    wing: Wing,
    count: int = 1,
    *,
    elements: int = PLATE_ELEMENTS,
    chord_elements: int = PLATE_CHORD_ELEMENTS,
    natural_frequency_hz=None,
    damping_ratio=0.0,
    chord_points: int = 2,
    span_points: int = 2,
    root: str = "clamped",
    extra=None,
) -> Modes:
    """Modes of `wing` from the plate finite-element model (module docstring).

    **Arguments:**

    - `wing`: the `Wing` (planform, sections, rect layers as laminate regions, gauges).
    - `count`: number of modes kept (lowest natural frequencies).
    - `elements`, `chord_elements`: mesh size along the span and across the chord (lines are
      added at station breaks, layer ends and gauge grids).
    - `natural_frequency_hz`, `damping_ratio`: measured values that replace the FE frequencies
      (the FE shapes are kept) and the modal damping.
    - `chord_points`, `span_points`: Gauss points per element across the chord and along the
      span of the area quadrature.
    - `root`: `"clamped"` (the root edge) or `"free"` (a support comes from `extra`).
    - `extra`: callable `mesh -> Extra` adding stiffeners, stubs and supports.

    **Returns:** `Modes` with the in-plane fields (`inplane_shape`, `inplane_moment`,
    `mass_coupling`, `chord_line`).
    """
    count = check_count(count)
    _check_root(root)
    for key, v in (("chord_points", chord_points), ("span_points", span_points)):
        _positive_int(key, v)
    s, eta = mesh_lines(wing, elements, chord_elements)
    gauges = _gauge_cells(wing, s, eta)
    modes = _plate_core(wing, count, tuple(map(float, s)), tuple(map(float, eta)),
                       chord_points, span_points, root, extra, gauges)
    c_shape = concrete(modes.shape)
    if c_shape is not None:
        character = mode_character(modes.x, modes.y, modes.area, c_shape,
                                   inplane=modes.inplane_shape)
        modes = Modes(**{f.name: getattr(modes, f.name) for f in dataclasses.fields(modes)
                         if f.name != "character"}, character=character)
    _warn_degenerate(modes.natural_frequency)
    return modes.with_measured(natural_frequency_hz, damping_ratio)


def _gauge_cells(wing: Wing, s, eta):
    """Per gauge: (element rows under the grid, for each the chordwise column holding the
    gauge's x at 3 Gauss points in eta) as hashable tuples (needs concrete geometry)."""
    if not wing.gauges:
        return ()
    span = float(concrete(wing.span))
    with jax.ensure_compile_time_eval():  # eager on concrete geometry inside a trace
        c, le = (concrete(v) for v in _planform(wing, jnp.asarray(s)))
    if le is None or c is None:
        raise InputError("plate modes with gauges need a concrete planform")
    g3, _ = np.polynomial.legendre.leggauss(3)
    out = []
    for g in wing.gauges:
        y, length, gx = float(concrete(g.y)), float(concrete(g.length)), float(concrete(g.x))
        s1, s2 = (y - length / 2) / span, (y + length / 2) / span
        rows = [i for i in range(len(s) - 1) if s[i] >= s1 - 1e-12 and s[i + 1] <= s2 + 1e-12]
        cols = []
        for i in rows:
            f = 0.5 * (1 + g3)
            le_p, c_p = le[i] + f * (le[i + 1] - le[i]), c[i] + f * (c[i + 1] - c[i])
            e = np.clip((le_p - gx) / c_p, 0.0, 1.0)  # chord fraction of the gauge
            cols.append(tuple(int(min(np.searchsorted(eta, v, side="right") - 1,
                                      len(eta) - 2)) for v in e))
        out.append((tuple(rows), tuple(cols)))
    return tuple(out)


def _plate_core_fn(wing, count, s, eta, chord_points, span_points, root, extra, gauges):
    s, eta = np.asarray(s), np.asarray(eta)
    mesh, K, M, free, el = _matrices(wing, s, eta, extra, root)
    if count > int(np.sum(free & (np.arange(len(free)) % NDOF < 3))):
        raise InputError(f"modes.count = {count} exceeds the plate's translational DOFs; "
                         "raise modes.elements")
    lam, V = _solve(K, M, free, count)
    nr, nc = len(s) - 1, len(eta) - 1
    Vn = V.reshape(-1, NDOF, count)  # (nodes, 6, n)
    # deterministic sign: W of the tip's leading-edge node > 0 (u + v for in-plane modes)
    tip_le = mesh.node(nr, 0)
    w_le = Vn[tip_le, 2]
    big = jnp.max(jnp.abs(Vn[:, 2]), axis=0)
    ref = jnp.where(jnp.abs(w_le) > 1e-6 * big, w_le, Vn[tip_le, 0] + Vn[tip_le, 1])
    sgn = jnp.where(ref >= 0, 1.0, -1.0)
    V, Vn = V * sgn, Vn * sgn
    Vp = Vn[:mesh.plate_nodes].reshape(nr + 1, nc + 1, NDOF, count)
    X = mesh.nodes[:mesh.plate_nodes].reshape(nr + 1, nc + 1, 2)

    # area quadrature along strips: (row, span point, col, chord point)
    ge, we = np.polynomial.legendre.leggauss(span_points)
    gc, wc = np.polynomial.legendre.leggauss(chord_points)
    fe = 0.5 * (1 + ge)  # fraction along the element row
    fc = 0.5 * (1 + gc)  # fraction across the element column (towards the trailing edge)
    def lerp_r(a):  # (rows + 1, ...) -> (rows, P, ...) along each element row
        f = jnp.asarray(fe).reshape((1, -1) + (1,) * (a.ndim - 1))
        return a[:-1, None] + f * (a[1:, None] - a[:-1, None])

    Xr = lerp_r(X)  # (nr, P, nc+1, 2)
    Vr = lerp_r(Vp)  # (nr, P, nc+1, 6, n)
    def lerp_c(a):  # (rows, P, cols + 1, ...) -> (rows, P, cols, C, ...) across each column
        f = jnp.asarray(fc).reshape((1, 1, 1, -1) + (1,) * (a.ndim - 3))
        return a[:, :, :-1, None] + f * (a[:, :, 1:, None] - a[:, :, :-1, None])

    Xq = lerp_c(Xr)  # (nr, P, nc, C, 2)
    Vq = lerp_c(Vr)  # (nr, P, nc, C, 6, n)
    # area weight: |dx/dxi_c| |dy/deta| (rows at constant y) per unit fractions
    dx = jnp.abs(Xr[:, :, :-1, 0] - Xr[:, :, 1:, 0])  # (nr, P, nc)
    dy = (X[1:, 0, 1] - X[:-1, 0, 1])  # (nr,)
    area = (dx[..., None] * dy[:, None, None, None] * (we / 2)[None, :, None, None]
            * (wc / 2)[None, None, None, :])
    m = area.size
    xq, yq = Xq[..., 0].reshape(-1), Xq[..., 1].reshape(-1)
    shape = Vq[..., 2, :].reshape(m, count).T
    inplane = jnp.stack([Vq[..., 0, :].reshape(m, count).T, Vq[..., 1, :].reshape(m, count).T],
                        1)
    le_s = Xr[:, :, 0, 0]  # (nr, P)
    te_s = Xr[:, :, -1, 0]
    c_s = le_s - te_s
    slope = (Vr[:, :, 0, 2] - Vr[:, :, -1, 2]) / c_s[..., None]  # (nr, P, n)
    line0 = Vr[:, :, 0, 2] - le_s[..., None] * slope
    bshape = (nr, span_points, nc, chord_points)
    per_pt = lambda a: jnp.broadcast_to(a[:, :, None, None], bshape).reshape(-1)  # noqa: E731
    per_pt_n = lambda a: jnp.broadcast_to(  # noqa: E731
        a[:, :, None, None, :], bshape + (count,)).reshape(m, count).T

    # mass integrals from the 3-D displacement field at the Gauss points of the mass matrix
    idx, gp = el["idx"], el["gp"]
    de = V[idx]  # (E, 24, n) (plate elements)
    phi = jnp.einsum("spia,ean->sepin", _PHI, de)  # (0th, 1st order in z, E, P, 3, n)
    wd, mq = gp["wd"], gp["mq"]
    B = jnp.einsum("ep,epst,sepin,teplm->nmil", wd, mq, phi, phi)
    f_gp = jnp.concatenate([jnp.ones(wd.shape + (1,)), gp["xy"]], -1)  # (E, P, 3): 1, x, y
    # (n, 3 components, 3 fields); f carries no z: only m0 and m1 enter
    moments = jnp.einsum("ep,eps,sepin,epf->nif", wd, mq[..., 0], phi, f_gp)
    if el["extra_split"] is not None:
        B, moments = _extra_mass(el["extra_split"], V, mesh.nodes, B, moments)

    # tip: W at x = 0 on the tip row, and the tip chord line's slope
    xt, wt = X[-1, :, 0], Vp[-1, :, 2]  # x decreasing with j
    x0 = jnp.clip(0.0, xt[-1], xt[0])
    ft = (xt[:-1] - x0) / (xt[:-1] - xt[1:])  # position in each tip segment
    inside = ((ft >= 0) & ((ft < 1) | (np.arange(nc) == nc - 1))).astype(jnp.float64)
    first = inside * (jnp.cumsum(inside) == 1).astype(jnp.float64)  # the segment of x = 0
    tip_shape = jnp.einsum("k,kn->n", first, wt[:-1] + ft[:, None] * (wt[1:] - wt[:-1]))
    tip_twist = (wt[0] - wt[-1]) / (xt[0] - xt[-1])

    gauge_strain = _gauge_strain(wing, mesh, el, V, gauges, count)
    return Modes(
        natural_frequency=jnp.sqrt(lam), damping_ratio=jnp.zeros(count),
        x=xq, y=yq, area=area.reshape(-1), shape=shape,
        mass_moment_0=moments[:, 2, 0], mass_moment_x=moments[:, 2, 1],
        mass_moment_y=moments[:, 2, 2], tip_shape=tip_shape, gauge_strain=gauge_strain,
        tip_twist=tip_twist, shape_dx=per_pt_n(slope), chord=per_pt(c_s),
        leading_edge=per_pt(le_s), inplane_shape=inplane, inplane_moment=moments[:, :2],
        mass_coupling=B, chord_line=per_pt_n(line0), gauge_names=wing.gauge_names,
        strip_points=nc * chord_points,
    )


# The ~200 small fusions of the element, assembly and quadrature graph dominate a cold
# `plate_modes`; XLA:CPU's classic loop emitters (`top_level_jit`) compile them in about half
# the CPU time of its MLIR fusion emitters (resonant wing with rod, 20 x 6: 4.3 s -> 2.1 s of
# compile CPU), with bitwise-equal results and no slower run time (`benchmarks/plate_modes.py`).
_plate_core = top_level_jit(_plate_core_fn)


def _extra_mass(Ms, V, nodes, B, moments):
    """Add an extra contribution's mass to the couplings and moments: from its component split
    (3, 3, 6N', 6N'), or from the translational blocks of its M (6N', 6N')."""
    f = jnp.stack([jnp.ones(nodes.shape[0]), nodes[:, 0], nodes[:, 1]], -1)  # (N', 3)
    Vn = V.reshape(nodes.shape[0], NDOF, -1)
    if Ms.ndim == 2:
        nn = nodes.shape[0]
        Mt = Ms.reshape(nn, NDOF, nn, NDOF)[:, :3, :, :3]  # (a, i, b, l)
        B = B + jnp.einsum("ain,aibl,blm->nmil", Vn[:, :3], Mt, Vn[:, :3])
        Mi = Mt[:, np.arange(3), :, np.arange(3)]  # (i, a, b)
        return B, moments + jnp.einsum("ain,iab,bf->nif", Vn[:, :3], Mi, f)
    B = B + jnp.einsum("an,ilab,bm->nmil", V, Ms, V)
    g = jnp.zeros((nodes.shape[0], NDOF, 3, 3)).at[:, np.arange(3), np.arange(3), :].set(
        f[:, None, :]).reshape(-1, 3, 3)  # (DOF, component, field)
    Mi = Ms[np.arange(3), np.arange(3)]
    return B, moments + jnp.einsum("an,iab,bif->nif", V, Mi, g)


def _gauge_strain(wing, mesh, el, V, gauges, count):
    if not wing.gauges:
        return jnp.zeros((0, count))
    g3, w3 = np.polynomial.legendre.leggauss(3)
    R, idx = el["R"], el["idx"]
    X = mesh.nodes[mesh.quads]
    rows_out = []
    for g, (rows, cols) in zip(wing.gauges, gauges, strict=True):
        eids = np.array([i * mesh.cols + j for i, cc in zip(rows, cols, strict=True) for j in cc])
        etas = jnp.asarray(np.tile(g3, len(rows)))
        wts = np.tile(w3, len(rows))
        Xe = X[eids]  # (P, 4, 2)
        # x(xi) at fixed eta is linear: edge xi = -1 (nodes 0, 3), edge xi = +1 (nodes 1, 2)
        fa, fb = 0.5 * (1 - etas), 0.5 * (1 + etas)
        xa = fa * Xe[:, 0, 0] + fb * Xe[:, 3, 0]
        xb = fa * Xe[:, 1, 0] + fb * Xe[:, 2, 0]
        xi = jnp.clip(2 * (g.x - xa) / (xb - xa) - 1, -1.0, 1.0)
        Bmb, _, Bi, _, _ = _strain_rows(Xe, xi[:, None], etas[:, None])
        Bm, Bb = Bmb[:, :, :3], Bmb[:, :, 3:]
        de = V[idx[eids]]  # (P, 24, n)
        alpha = jnp.einsum("pkd,pdn->pkn", R[eids], de)
        e0 = jnp.einsum("pkd,pdn->pkn", Bm[:, 0], de) + jnp.einsum("pkd,pdn->pkn", Bi[:, 0], alpha)
        kap = jnp.einsum("pkd,pdn->pkn", Bb[:, 0], de)
        t = _at(wing, wing.thickness, g.y / wing.span)
        zg = (t / 2 + g.grid_height) * (1.0 if g.side == "top" else -1.0)
        eps = e0 + zg * kap  # (P, 3, n)
        c, sn = jnp.cos(g.angle), jnp.sin(g.angle)
        read = c**2 * eps[:, 1] + sn**2 * eps[:, 0] + sn * c * eps[:, 2]
        dy = (Xe[:, 2, 1] - Xe[:, 1, 1]) / 2  # dy / d eta
        rows_out.append(jnp.sum((jnp.asarray(wts) * dy)[:, None] * read, axis=0) / g.length)
    return jnp.stack(rows_out)
