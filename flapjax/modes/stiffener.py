r"""Beam stiffeners and rod-stub supports for the plate finite elements (pure JAX).

A stiffener is a layer of the `Wing` (a CFRP rod) that the plate mesh carries as 3-D beam
elements along one of its spanwise mesh lines, sharing the plate's nodes, or a `ChordwiseBeam`
(a rod across the chord) along one of its node rows. Entry points:

- `stiffeners(wing, support=..., stub_length=...)`: the `extra` of
  `flapjax.modes.plate.plate_modes` (a `Stiffeners`, called with the plate's `PlateMesh`
  inside its trace; returns a `plate.Extra`: the nodes of a rod stub appended, K, M, the mass
  split, the clamp and the DOFs made active).
- `split_stub(wing, s0)`: the plate part of a wing whose first s0 of the span is the bare rod
  (`resonant_wing_config` models the stub as a 1 mm strip for the beam model), and the stub's
  length.
- `stiffen(nodes, wing, ...)`: the same matrices on any mesh given as nodes in rows of equal y.
- `chordwise_beams(tables)`: `ChordwiseBeam`s of config tables (`[[modes.chordwise_beams]]`);
  `with_stations(wing, fractions)`: the same wing with stations (so mesh rows) added.

By default the stiffeners are the `"round"` layers: `flapjax.modes.plate` takes every `"rect"`
layer (a leading-edge strip such as the rotor wing's, a membrane, a gauge patch) as a laminate
region of its elements, so a rect layer is a beam here only when asked for (`layers=`) on a
mesh whose plate leaves it out.

**Degrees of freedom.** Six per node, in the order $[u, v, w, r_x, r_y, r_z]$: displacements
along the wing's x (chordwise), y (span), z (normal) and right-handed rotations about them
(Kirchhoff: $r_x = \partial w/\partial y$, $r_y = -\partial w/\partial x$). The plate's
mid-plane is z = 0. Stiffener nodes keep $r_z$: the beam's in-plane bending needs it.

**Element.** Euler-Bernoulli bending in two planes, St-Venant torsion and axial stretching
(Przemieniecki, *Theory of Matrix Structural Analysis*, 1968, sect. 5.6; Cook et al.,
*Concepts and Applications of FEA*, 4th ed., sects. 2.4, 11.2). Local axes: $e_1$ along the beam
axis from node i to node j, $e_2 = \hat z\times e_1/|\hat z\times e_1|$, $e_3 = e_1\times e_2$
(for a spanwise beam $e_1 = \hat y$, $e_2 = -\hat x$, $e_3 = \hat z$). With the element length
L, Hermite cubics for the two transverse displacements and linear shape functions for the axial
displacement and the twist give the energies

$$U = \tfrac12\int_0^L [EA\,u_1'^2 + EI_3\,u_2''^2 + EI_2\,u_3''^2 + GJ\,\theta_1'^2]\,ds,$$
$$T = \tfrac12\int_0^L [\rho A(\dot u_1^2 + \dot u_2^2 + \dot u_3^2) + \rho I_3\,\dot u_2'^2
      + \rho I_2\,\dot u_3'^2 + \rho I_p\,\dot\theta_1^2]\,ds,$$

with $\theta_3 = u_2'$ and $\theta_2 = -u_3'$ (right-handed rotations). The mass matrix is the
consistent one with rotary inertia ($\rho I/(30L)$ terms) and polar inertia
$\rho I_p$, $I_p = I_2 + I_3$. Sections (`Layer.shape`):

- `"round"` (diameter d = `thickness`): $A = \pi d^2/4$, $I_2 = I_3 = \pi d^4/64$,
  $J = I_p = \pi d^4/32$.
- `"rect"` (`width` w chordwise, `thickness` h normal): $A = wh$, $I_2 = wh^3/12$ (bending out
  of the plane), $I_3 = hw^3/12$ (in-plane bending), $J$ = `wing._torsion_constant_rect`
  (Roark's series for a rectangle), $I_p = (wh^3 + hw^3)/12$.

E, G (`Layer.shear`) and $\rho$ are the layer's; the section is averaged over two Gauss points of
the element (a tapered layer).

**Mass split.** The plate's modal couplings need $S_{il} = \int\Phi_i^T\Phi_l\,dm$ for the
global displacement components i, l of the material points (`Extra.M_split`). In local axes a
section point at $(0, a_2, a_3)$ from the axis moves by $u + \theta\times(0, a_2, a_3)$; with
$\int a_2^2\,dA = I_3$, $\int a_3^2\,dA = I_2$, $\int a_2 a_3\,dA = 0$ the local split is
$\rho A\int H_a^T H_b$ plus the rotary blocks
$S_{11} \mathrel{+}= \rho\int(I_2 G_2^TG_2 + I_3 G_3^TG_3)$,
$S_{22} \mathrel{+}= \rho I_2\int G_1^TG_1$, $S_{33} \mathrel{+}= \rho I_3\int G_1^TG_1$,
$S_{12} \mathrel{+}= -\rho I_2\int G_2^TG_1$, $S_{13} \mathrel{+}= -\rho I_3\int G_3^TG_1$
(H, G the interpolation rows of the axis
translation and of the section rotation; 4-point Gauss, exact), rotated by $\Lambda$ and
carried to the nodes by $\Lambda T$; $\sum_i S_{ii} = M$ (tested). The plate's mass moments
$\int\phi_i\,(x, y)\,dm$ take x, y at the nodes, i.e. the rod's mass on its mesh line: an
error of the line offset (d/2 = 0.6 mm on the resonant wing's 43 mm chord) times the rod's
mass.

**Unsymmetric bending.** A rod on top of the leading edge puts the section's principal axes
at an angle: the product $EI_{xz} = \sum EA\,(x - x_n)(z - z_n)$ between the rod and the plate
makes the vertical stiffness $EI_{xx} - EI_{xz}^2/EI_{zz}$. The plate with offset beams has
this (the plate bends in its plane as the rod bends out of it); the beam FE
(`flapjax.modes.beam`, symmetric bending about its neutral axis) does not. On a 100 x 10 mm
plate (E = 111 MPa, 1 mm) with a 1 mm CFRP rod on top the beam FE's f1 is 6.4 % above the
plate's, which is within 1.5 % of the unsymmetric formula (`tests/test_stiffener.py`); with the
rod in the mid-plane the two agree to 0.04 %.

**Offset.** The beam's axis lies at $r = (x_{layer} - x_{node},\,0,\,e)$ from its node:
$e = (t + h)/2$ for a layer on the top, $-(t + h)/2$ on the bottom, 0 at the mid-plane (t the
plate thickness, h the layer's thickness, both at the node's station), and the chordwise part is
the layer's true x minus the x of the mesh line that carries it (the rod at x = -d/2 on the
leading-edge line x = 0). A rigid link ties the axis to the node:
$u_{axis} = u_{node} + \theta\times r$, $\theta_{axis} = \theta_{node}$, i.e.
$T = \begin{bmatrix} I & -[r]_\times\\ 0 & I\end{bmatrix}$ per end, and with the rotation
$\Lambda = [e_1, e_2, e_3]^T$ to the local axes the element matrices on the nodes are
$K = (\Lambda T)^T K_{loc} (\Lambda T)$, $M = (\Lambda T)^T M_{loc} (\Lambda T)$. With
Kirchhoff's rotations the link reproduces $u(z) = u_0 - z\,w_{,x}$, $v(z) = v_0 - z\,w_{,y}$ at
the axis, so an eccentric stiffener couples the plate's membrane and bending as it should: with
the mid-plane held unstretched, bending about the mid-plane costs $EI + EA\,e^2$ (parallel axes).
The link is exact for rigid motions ($K$ of a rigid motion of the nodes is zero).

**Placement.** The plate mesh has its nodes in rows of equal y (a structured mesh over the
stations). In each row the stiffener takes the node nearest to the layer's x at that station;
consecutive rows give the elements. An element is kept where its mid-station lies in the layer's
[start, end].

**Chordwise beams** (`ChordwiseBeam`: a rod across the chord at the span fraction `station`,
e.g. the sub-beams of the rotor wing, `002_587c5dec4a8e472e.txt` sect. 2.1) run along the node
row nearest to their station, from the column nearest to the chord fraction `start` (from the
leading edge) to the one nearest to `end`; consecutive nodes of the row give the elements (the
same element, its local axes now $e_1$ along the row towards the trailing edge, $e_3 = \hat z$).
The link carries the rest: $r = (0,\,y_{station} - y_{row},\,e)$, e as above with the plate
thickness at the station. `with_stations` adds the stations to the wing's so that the plate
mesh has rows there (`flapjax.modes.plate.mesh_lines` puts lines at station breaks) and the
spanwise part of the link is zero; the config (`[[modes.chordwise_beams]]`) does this. The rod's
nodes keep $r_z$ as for a spanwise stiffener.

**Supports.** `support="root"` (with the plate's `root="clamped"`): the six DOFs of each
stiffener's node on the root row are clamped too (the beam's $r_z$ included).
`support="rod"` (with `root="free"`): the plate root is free; the rod (the first stiffener)
runs on from the plate's root row to the clamp through beam-only nodes on the same line (the
resonant wing, `003_216a003558f2dc3b.txt` sect. 2.1: the rod is clamped 10 mm from the plate):
for `stiffeners`, `stub_length` inboard of the plate root (y = `root_offset - stub_length`);
for `stiffen`, from the mesh's first row in to y = `wing.root_offset`. The stub's nodes carry
the same offset link (the rod axis stays straight) and its first node is clamped in all six
DOFs, which through the link clamps the rod's axis. The stub's section is the rod's at the
plate root; the thin EPP strip of the beam model's stub (`resonant_wing_config`) is left out
(under 0.1 % of the rod's stiffness and mass).

**Derivatives.** Topology (lines, stub nodes, kept elements) comes from concrete values; every
layer value (thickness, width, E, G, density) and the plate thickness enter as arrays. For a
gradient through `plate_modes`, build the `Stiffeners` from the same wing inside the
differentiated function (its planform stays concrete, only the leaves differentiated are
traced), or let the plate call it as `extra(mesh, wing)`.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float

from .._checks import concrete
from ..errors import InputError
from ..wing import Layer, Wing, _torsion_constant_rect
from .plate import PLATE_ELEMENTS, Extra, PlateMesh

SUPPORTS = ("root", "rod")
_GX = 0.5 * (1.0 + np.array([-1.0, 1.0]) / np.sqrt(3.0))  # 2-point Gauss on [0, 1]


# ---- one element ------------------------------------------------------------------------
def _hermite_np(L):
    """Hermite beam on (w_i, w'_i, w_j, w'_j) with unit EI, rho A, rho I: stiffness, consistent
    translational mass and rotary inertia [Przemieniecki 1968, eqs. 5.116, 11.17; Cook et al.
    eq. 11.3-6], each (4, 4)."""
    k = np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L**2, -6 * L, 2 * L**2],
                  [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L**2, -6 * L, 4 * L**2]]) / L**3
    m = np.array([[156, 22 * L, 54, -13 * L], [22 * L, 4 * L**2, 13 * L, -3 * L**2],
                  [54, 13 * L, 156, -22 * L], [-13 * L, -3 * L**2, -22 * L, 4 * L**2]]) * L / 420
    r = np.array([[36, 3 * L, -36, 3 * L], [3 * L, 4 * L**2, -3 * L, -(L**2)],
                  [-36, -3 * L, 36, -3 * L], [3 * L, -(L**2), -3 * L, 4 * L**2]]) / (30 * L)
    return k, m, r


def _local_np(L):
    """Local 12 x 12 matrices of the eight section values (EA, GJ, EI3, EI2 | rho A, rho I_p,
    rho I3, rho I2) set to one, at length L: a (8, 12, 12) array (stiffness 0-3, mass 4-7)."""
    out = np.zeros((8, 12, 12))
    bar_k = np.array([[1.0, -1.0], [-1.0, 1.0]]) / L
    bar_m = np.array([[2.0, 1.0], [1.0, 2.0]]) * L / 6
    k, m, r = _hermite_np(L)
    flip = np.array([1.0, -1.0, 1.0, -1.0])  # theta2 = -u3'
    for i, dofs, mat in ((0, [0, 6], bar_k), (1, [3, 9], bar_k), (4, [0, 6], bar_m),
                         (5, [3, 9], bar_m),
                         (2, [1, 5, 7, 11], k), (3, [2, 4, 8, 10], flip[:, None] * k * flip),
                         (4, [1, 5, 7, 11], m), (4, [2, 4, 8, 10], flip[:, None] * m * flip),
                         (6, [1, 5, 7, 11], r), (7, [2, 4, 8, 10], flip[:, None] * r * flip)):
        out[i][np.ix_(dofs, dofs)] += mat
    return out


def _split_np(L):
    """Component split of the local mass for unit rho A, rho I2, rho I3: (3, 3, 3, 12, 12),
    [group, a, b]: $\\int \\Phi_a^T \\Phi_b\\,dm$ with $\\Phi_a$ the local component a of the
    displacement of the section's points (axis translation + theta x rho), 4-point Gauss (exact:
    the integrands are of degree 6 at most)."""
    xg, wg = np.polynomial.legendre.leggauss(4)
    xi, w = 0.5 * (xg + 1.0), 0.5 * wg * L
    H = np.stack([1 - 3 * xi**2 + 2 * xi**3, L * (xi - 2 * xi**2 + xi**3),
                  3 * xi**2 - 2 * xi**3, L * (-(xi**2) + xi**3)])
    dH = np.stack([-6 * xi + 6 * xi**2, L * (1 - 4 * xi + 3 * xi**2), 6 * xi - 6 * xi**2,
                   L * (-2 * xi + 3 * xi**2)]) / L
    flip = np.array([1.0, -1.0, 1.0, -1.0])[:, None]
    u = np.zeros((3, 12, len(xi)))  # axis translation rows
    g = np.zeros((3, 12, len(xi)))  # section rotation rows
    u[0, [0, 6]] = [1 - xi, xi]
    u[1, [1, 5, 7, 11]] = H
    u[2, [2, 4, 8, 10]] = flip * H
    g[0, [3, 9]] = [1 - xi, xi]
    g[1, [2, 4, 8, 10]] = -flip * dH  # theta2 = -u3'
    g[2, [1, 5, 7, 11]] = dH  # theta3 = u2'

    def q(a, b):
        return np.einsum("kp,lp,p->kl", a, b, w)

    out = np.zeros((3, 3, 3, 12, 12))
    for a in range(3):
        for b in range(3):
            out[0, a, b] = q(u[a], u[b])
    # theta x rho over the section (0, a2, a3): int a2^2 = I3, int a3^2 = I2, int a2 a3 = 0.
    out[1, 0, 0], out[2, 0, 0] = q(g[1], g[1]), q(g[2], g[2])
    out[1, 0, 1], out[2, 0, 2] = -q(g[1], g[0]), -q(g[2], g[0])
    out[1, 1, 0], out[2, 2, 0] = -q(g[0], g[1]), -q(g[0], g[2])
    out[1, 1, 1], out[2, 2, 2] = q(g[0], g[0]), q(g[0], g[0])
    return out


def _monomials(f):
    """Coefficients and integer powers of L of an array function of L whose every entry is one
    monomial c L^p (true of the beam matrices: the DOF groups are disjoint)."""
    c = f(1.0)
    p = np.round(np.log2(np.where(c != 0, np.abs(f(2.0)), 1.0) / np.where(c != 0, np.abs(c), 1.0)))
    assert np.allclose(f(0.37), c * 0.37**p, rtol=1e-12, atol=1e-14)
    return c, p


_C, _P = _monomials(_local_np)
_SC, _SP = _monomials(_split_np)


def beam_element(E, G, rho, A, I2, I3, J, Ip, L):
    """Local 12 x 12 stiffness and consistent mass of a 3-D Euler-Bernoulli/St-Venant beam.

    Local DOFs per end $[u_1, u_2, u_3, \\theta_1, \\theta_2, \\theta_3]$ (axis $e_1$), node i
    first. $I_2$, $I_3$: second moments of area about $e_2$, $e_3$ [m^4]; J: torsion
    constant, $I_p$: polar second moment [m^4]; L: length [m].

    **Returns:** `(K, M, S)`: K and M (12, 12) and the component split S (3, 3, 12, 12) of M,
    $S_{ab} = \\int\\Phi_a^T\\Phi_b\\,dm$ in local components ($\\sum_a S_{aa} = M$).
    """
    c = jnp.stack([E * A, G * J, E * I3, E * I2, rho * A, rho * Ip, rho * I3, rho * I2])
    mats = c[:, None, None] * jnp.asarray(_C) * L ** jnp.asarray(_P)
    cs = jnp.stack([rho * A, rho * I2, rho * I3])
    split = jnp.sum(cs[:, None, None, None, None] * jnp.asarray(_SC) * L ** jnp.asarray(_SP), 0)
    return jnp.sum(mats[:4], axis=0), jnp.sum(mats[4:], axis=0), split


def _skew(r):
    """[r]_x with [r]_x a = r x a."""
    z = jnp.zeros_like(r[..., 0])
    return jnp.stack([jnp.stack([z, -r[..., 2], r[..., 1]], -1),
                      jnp.stack([r[..., 2], z, -r[..., 0]], -1),
                      jnp.stack([-r[..., 1], r[..., 0], z], -1)], -2)


def link(r):
    """Rigid-link transformation (6, 6): node DOFs to the DOFs of a point at offset r (3,)."""
    top = jnp.concatenate([jnp.eye(3), -_skew(r)], axis=-1)
    bot = jnp.concatenate([jnp.zeros((3, 3)), jnp.eye(3)], axis=-1)
    return jnp.concatenate([top, bot], axis=-2)


def element_matrices(p_i, p_j, r_i, r_j, section):
    """Element stiffness, mass and mass split on the DOFs of nodes i, j (global axes).

    `p_i`, `p_j`: node positions (3,) [m]; `r_i`, `r_j`: offsets of the beam axis from them (3,);
    `section`: (E, G, rho, A, I2, I3, J, Ip) scalars.

    **Returns:** `(K, M, S)`: (12, 12), (12, 12) and (3, 3, 12, 12) with
    $S_{il} = \\int\\Phi_i^T\\Phi_l\\,dm$ for the global components i, l = x, y, z.
    """
    a_i, a_j = p_i + r_i, p_j + r_j
    d = a_j - a_i
    L = jnp.sqrt(jnp.sum(d**2))
    e1 = d / L
    e2 = jnp.cross(jnp.array([0.0, 0.0, 1.0]), e1)
    e2 = e2 / jnp.sqrt(jnp.sum(e2**2))
    e3 = jnp.cross(e1, e2)
    lam = jnp.stack([e1, e2, e3])
    R = jax.scipy.linalg.block_diag(lam, lam)
    T = jax.scipy.linalg.block_diag(R @ link(r_i), R @ link(r_j))
    Kl, Ml, Sl = beam_element(*section, L)
    S = jnp.einsum("ai,bl,abkm->ilkm", lam, lam, Sl)
    return T.T @ Kl @ T, T.T @ Ml @ T, jnp.einsum("kp,ilkm,mq->ilpq", T, S, T)


# ---- sections and placement --------------------------------------------------------------
def _at(wing: Wing, value, s):
    if jnp.ndim(value) == 0:
        return jnp.broadcast_to(jnp.asarray(value, dtype=jnp.float64), jnp.shape(s))
    return jnp.interp(s, wing.stations, value)


def _layer_x(wing: Wing, layer: Layer, s):
    c = _at(wing, wing.chord, s)
    le = c / 2 if wing.leading_edge is None else _at(wing, wing.leading_edge, s)
    return le - c / 2 if layer.x is None else _at(wing, layer.x, s)


def _section(wing: Wing, layer: Layer, s):
    """(E, G, rho, A, I2, I3, J, Ip) of the layer at fractions s (arrays like s)."""
    h = _at(wing, layer.thickness, s)
    if layer.shape == "round":
        A, I2, J = jnp.pi * h**2 / 4, jnp.pi * h**4 / 64, jnp.pi * h**4 / 32
        I3, Ip = I2, J
    else:
        w = _at(wing, layer.width, s)
        A, I2, I3 = w * h, w * h**3 / 12, h * w**3 / 12
        J, Ip = _torsion_constant_rect(w, h), I2 + I3
    one = jnp.ones_like(s)
    return (layer.youngs_modulus * one, layer.shear * one, layer.density * one, A, I2, I3, J, Ip)


def _offset(wing: Wing, layer: Layer, s, x_node):
    """Offsets (.., 3) of the layer's axis from nodes at fractions s and chordwise x_node."""
    t = _at(wing, wing.thickness, s)
    h = _at(wing, layer.thickness, s)
    e = {"top": (t + h) / 2, "bottom": -(t + h) / 2, "mid": jnp.zeros_like(s)}[layer.side]
    return jnp.stack([_layer_x(wing, layer, s) - x_node, jnp.zeros_like(s), e], axis=-1)


def stiffener_layers(wing: Wing) -> tuple[str, ...]:
    """Names of the layers built as beams by default: the `"round"` ones (rods).

    `flapjax.modes.plate` takes every `"rect"` layer (a leading-edge strip, a membrane, a gauge
    patch) as a laminate region; a rect layer passed here as well would be counted twice.
    """
    return tuple(la.name for la in wing.layers if la.shape == "round")


def _rows(y: np.ndarray, span: float) -> list[np.ndarray]:
    """Node indices grouped by equal y (tolerance 1e-9 of the span), rows by increasing y."""
    order = np.argsort(y, kind="stable")
    ys = y[order]
    cut = np.flatnonzero(np.diff(ys) > 1e-9 * span) + 1
    return np.split(order, cut)


class _Line(NamedTuple):
    """Concrete plan of one stiffener line."""

    layer: int  # index into wing.layers
    nodes: np.ndarray  # node indices along the line, root first (stub nodes included)
    s: np.ndarray  # spanwise fractions of those nodes (negative below the plate root)
    elements: np.ndarray  # kept elements k (from nodes[k] to nodes[k + 1])


def _check_layers(wing: Wing, names) -> tuple[int, ...]:
    index = {la.name: i for i, la in enumerate(wing.layers)}
    out = []
    for n in names:
        if n not in index:
            raise InputError(f"stiffener layer {n!r} is not a layer of the wing "
                             f"(layers: {list(index)})")
        la = wing.layers[index[n]]
        if la.shape != "round" and la.width is None:
            raise InputError(f"wing.layers[{n}] covers the chord (no width): a laminate, "
                             "not a stiffener")
        out.append(index[n])
    return tuple(out)


def _check_chordwise(beams) -> tuple[ChordwiseBeam, ...]:
    beams = tuple(beams)
    for b in beams:
        if not isinstance(b, ChordwiseBeam):
            raise InputError(f"chordwise beams must be ChordwiseBeam, got {type(b).__name__}")
    return beams


def _kept(s, start, end, stub_nodes):
    """Elements whose mid-station lies in [start, end]; the stub's (the first `stub_nodes`
    nodes) always."""
    mid = 0.5 * (s[:-1] + s[1:])
    keep = (mid >= start - 1e-12) & (mid <= end + 1e-12)
    keep[:stub_nodes] = True
    return np.flatnonzero(keep)


def _build(nodes, wing: Wing, lines, n_nodes: int, n_plate: int, clamp_nodes):
    """K, M (6n, 6n), the mass split (3, 3, 6n, 6n), active and clamped masks of the lines."""
    ndof = 6 * n_nodes
    lines = tuple(ln for ln in lines if len(ln.elements))
    idx = np.zeros((0, 12), dtype=int)
    if lines:
        idx = np.concatenate([np.concatenate([6 * ln.nodes[ln.elements, None] + np.arange(6),
                                              6 * ln.nodes[ln.elements + 1, None]
                                              + np.arange(6)], axis=1) for ln in lines])
    plan = tuple((ln.layer, ln.nodes, np.asarray(ln.s, dtype=float), ln.elements)
                 for ln in lines)
    K, M, S = _matrices(nodes, wing, plan, ndof)
    active = np.zeros(ndof, dtype=bool)
    if lines:
        touched = np.unique(idx // 6)
        active[6 * touched + 5] = True
        active[6 * n_plate:] = True
    clamped = np.zeros(ndof, dtype=bool)
    for n in clamp_nodes:
        clamped[6 * n:6 * n + 6] = True
    return K, M, S, active, clamped


@eqx.filter_jit
def _matrices(nodes, wing: Wing, plan, ndof: int):
    """Assembled K, M and mass split of the stiffener lines in `plan` (per line: the layer's
    index, static; node indices, their fractions and the kept elements, arrays): one
    compilation per layer choice and array shapes."""
    K = jnp.zeros((ndof, ndof))
    M = jnp.zeros((ndof, ndof))
    S = jnp.zeros((3, 3, ndof, ndof))
    for layer, line, s_line, elements in plan:
        la, i = wing.layers[layer], elements
        px, py = nodes[line, 0], nodes[line, 1]
        r = _offset(wing, la, s_line, px)  # (n, 3)
        p = jnp.stack([px, py, jnp.zeros_like(px)], -1)
        s_g = s_line[i, None] + (s_line[i + 1] - s_line[i])[:, None] * jnp.asarray(_GX)
        sec = tuple(jnp.mean(q, axis=-1) for q in _section(wing, la, s_g))
        Ke, Me, Se = jax.vmap(element_matrices)(p[i], p[i + 1], r[i], r[i + 1], sec)
        idx = jnp.concatenate([6 * line[i, None] + jnp.arange(6),
                               6 * line[i + 1, None] + jnp.arange(6)], axis=1)
        a, b = idx[:, :, None], idx[:, None, :]
        K = K.at[a, b].add(Ke)
        M = M.at[a, b].add(Me)
        S = S.at[:, :, a, b].add(jnp.moveaxis(Se, 0, 2))
    return K, M, S


def _stub_count(length: float, first_row: float, stub_elements) -> int:
    if stub_elements is None:
        return max(2, int(np.ceil(length / first_row - 1e-9)))
    if (not isinstance(stub_elements, (int, np.integer)) or isinstance(stub_elements, bool)
            or stub_elements < 1):
        raise InputError(f"modes.stub_elements must be a positive integer, got {stub_elements!r}")
    return int(stub_elements)


# ---- chordwise beams -------------------------------------------------------------------------
CHORDWISE_KEYS = ("name", "station", "diameter", "youngs_modulus", "density", "shear_modulus",
                  "poisson_ratio", "start", "end", "side")
_SIDES = ("top", "bottom", "mid")


class ChordwiseBeam(eqx.Module):
    """A round rod across the chord (a sub-beam, a rib) at one span fraction (module docstring).

    - `name`: label. `station`: span fraction of its axis (0 root, 1 tip), concrete.
    - `diameter` [m], `youngs_modulus` [Pa], `density` [kg/m^3], `shear_modulus` [Pa]
      (default $E/(2(1+\nu))$ with `poisson_ratio`, default 0.3): differentiable.
    - `start`, `end`: chord fractions from the leading edge it spans (default 0 and 1).
    - `side`: `"top"` (default), `"bottom"` or `"mid"` of the plate.
    """

    name: str = eqx.field(static=True)
    station: float = eqx.field(static=True)
    diameter: Float[Array, ""]
    youngs_modulus: Float[Array, ""]
    density: Float[Array, ""]
    shear_modulus: Float[Array, ""] | None = None
    poisson_ratio: Float[Array, ""] = 0.3
    start: float = eqx.field(static=True, default=0.0)
    end: float = eqx.field(static=True, default=1.0)
    side: str = eqx.field(static=True, default="top")

    @property
    def shear(self):
        if self.shear_modulus is not None:
            return self.shear_modulus
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))


def chordwise_beams(tables, key: str = "modes.chordwise_beams") -> tuple[ChordwiseBeam, ...]:
    """`ChordwiseBeam`s of config tables (`[[modes.chordwise_beams]]`: the keys of
    `CHORDWISE_KEYS`, SI units); a one-line `InputError` naming the key for a bad value."""
    if not isinstance(tables, (list, tuple)):
        raise InputError(f"{key} must be an array of tables, got {tables!r}")
    out, names = [], set()
    for i, t in enumerate(tables):
        where = f"{key}[{i}]"
        if not isinstance(t, dict):
            raise InputError(f"{where} must be a table, got {t!r}")
        for k in t:
            if k not in CHORDWISE_KEYS:
                raise InputError(f"unknown config key {where}.{k} "
                                 f"(known: {', '.join(CHORDWISE_KEYS)})")
        for k in ("name", "station", "diameter", "youngs_modulus", "density"):
            if k not in t:
                raise InputError(f"missing config key {where}.{k}")
        if not isinstance(t["name"], str) or not t["name"] or t["name"] in names:
            raise InputError(f"{where}.name must be a new non-empty string, got {t['name']!r}")
        names.add(t["name"])
        num = {}
        for k in ("station", "diameter", "youngs_modulus", "density", "shear_modulus",
                  "poisson_ratio", "start", "end"):
            if k in t:
                v = t[k]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                    raise InputError(f"{where}.{k} must be a finite number, got {v!r}")
                num[k] = float(v)
        for k in ("diameter", "youngs_modulus", "density", "shear_modulus"):
            if k in num and num[k] <= 0:
                raise InputError(f"{where}.{k} must be positive, got {t[k]!r}")
        if not 0.0 <= num["station"] <= 1.0:
            raise InputError(f"{where}.station must be a span fraction in [0, 1], "
                             f"got {t['station']!r}")
        if "poisson_ratio" in num and not -1.0 < num["poisson_ratio"] < 0.5:
            raise InputError(f"{where}.poisson_ratio must lie in (-1, 0.5), "
                             f"got {t['poisson_ratio']!r}")
        start, end = num.get("start", 0.0), num.get("end", 1.0)
        if not 0.0 <= start < end <= 1.0:
            raise InputError(f"{where}.start, end must be chord fractions with "
                             f"0 <= start < end <= 1, got {start!r}, {end!r}")
        side = t.get("side", "top")
        if side not in _SIDES:
            raise InputError(f"{where}.side must be one of {', '.join(_SIDES)}, got {side!r}")
        out.append(ChordwiseBeam(
            name=t["name"], station=num["station"], diameter=jnp.asarray(num["diameter"]),
            youngs_modulus=jnp.asarray(num["youngs_modulus"]),
            density=jnp.asarray(num["density"]),
            shear_modulus=None if "shear_modulus" not in num else jnp.asarray(
                num["shear_modulus"]),
            poisson_ratio=jnp.asarray(num.get("poisson_ratio", 0.3)), start=start, end=end,
            side=side))
    return tuple(out)


def with_stations(wing: Wing, fractions) -> Wing:
    """The same wing with stations added at `fractions` (span fractions; the per-station
    values linearly interpolated, i.e. the same piecewise-linear wing), so that the plate mesh
    has node rows there (chordwise beams)."""
    new = np.asarray([float(f) for f in fractions], dtype=float)
    old = None if wing.stations is None else concrete(wing.stations)
    if wing.stations is not None and old is None:
        raise InputError("chordwise beams need concrete wing stations (they set the mesh)")
    base = np.array([0.0, 1.0]) if old is None else np.asarray(old, dtype=float)
    st = np.union1d(base, new[(new > 0.0) & (new < 1.0)])
    if len(st) == len(base) and old is not None:
        return wing
    grid = jnp.asarray(st)

    def at(v):
        if v is None or (jnp.ndim(v) == 0):
            return v
        return jnp.interp(grid, jnp.asarray(base), v)

    layers = tuple(dataclasses.replace(la, thickness=at(la.thickness), width=at(la.width),
                                       x=at(la.x)) for la in wing.layers)
    return dataclasses.replace(
        wing, stations=grid, chord=at(wing.chord), thickness=at(wing.thickness),
        youngs_modulus=at(wing.youngs_modulus), density=at(wing.density),
        leading_edge=at(wing.leading_edge), layers=layers)


class _ChordLine(NamedTuple):
    """Concrete plan of one chordwise beam: its index and its row's node indices, LE first."""

    beam: int
    nodes: np.ndarray


def _chord_line(k: int, beam: ChordwiseBeam, s_rows, eta_of_row) -> _ChordLine:
    """Plan of beam k: the row nearest its station, the columns between start and end."""
    i = int(np.argmin(np.abs(np.asarray(s_rows) - beam.station)))
    idx, eta = eta_of_row(i)
    order = np.argsort(eta, kind="stable")
    idx, eta = np.asarray(idx)[order], np.asarray(eta)[order]
    j0 = int(np.argmin(np.abs(eta - beam.start)))
    j1 = int(np.argmin(np.abs(eta - beam.end)))
    if j1 <= j0:
        raise InputError(f"modes.chordwise_beams[{beam.name}]: start {beam.start:g} and end "
                         f"{beam.end:g} fall on the same mesh column (refine "
                         "modes.chord_elements)")
    return _ChordLine(k, idx[j0:j1 + 1])


@eqx.filter_jit
def _chord_matrices(nodes, wing: Wing, beams: tuple[ChordwiseBeam, ...], plan, ndof: int):
    """Assembled K, M and mass split of the chordwise beams (plan: beam index, its row's nodes,
    static)."""
    K = jnp.zeros((ndof, ndof))
    M = jnp.zeros((ndof, ndof))
    S = jnp.zeros((3, 3, ndof, ndof))
    for k, line in plan:
        b = beams[k]
        line = np.asarray(line)
        s = jnp.asarray(b.station)
        t = _at(wing, wing.thickness, s)
        d = b.diameter
        e = {"top": (t + d) / 2, "bottom": -(t + d) / 2, "mid": 0.0 * t}[b.side]
        y_b = wing.root_offset + wing.span * s
        px, py = nodes[line, 0], nodes[line, 1]
        r = jnp.stack([jnp.zeros_like(px), y_b - py, jnp.broadcast_to(e, px.shape)], -1)
        p = jnp.stack([px, py, jnp.zeros_like(px)], -1)
        A, I2, J = jnp.pi * d**2 / 4, jnp.pi * d**4 / 64, jnp.pi * d**4 / 32
        sec = tuple(jnp.broadcast_to(q, (len(line) - 1,)) for q in
                    (b.youngs_modulus, b.shear, b.density, A, I2, I2, J, J))
        Ke, Me, Se = jax.vmap(element_matrices)(p[:-1], p[1:], r[:-1], r[1:], sec)
        idx = np.concatenate([6 * line[:-1, None] + np.arange(6),
                              6 * line[1:, None] + np.arange(6)], axis=1)
        a, bb = idx[:, :, None], idx[:, None, :]
        K = K.at[a, bb].add(Ke)
        M = M.at[a, bb].add(Me)
        S = S.at[:, :, a, bb].add(jnp.moveaxis(Se, 0, 2))
    return K, M, S


def _add_chordwise(nodes, wing, beams, chord_lines, K, M, S, active):
    """K, M, S and active with the chordwise beams added (rz of their nodes made active)."""
    if not chord_lines:
        return K, M, S, active
    plan = tuple((ln.beam, tuple(int(n) for n in ln.nodes)) for ln in chord_lines)
    Kc, Mc, Sc = _chord_matrices(nodes, wing, tuple(beams), plan, K.shape[0])
    active = active.copy()
    for ln in chord_lines:
        active[6 * np.asarray(ln.nodes) + 5] = True
    return K + Kc, M + Mc, S + Sc, active


# ---- on any mesh with rows of equal y -------------------------------------------------------
class Stiffened(NamedTuple):
    """Stiffener matrices on a mesh (see `stiffen`)."""

    nodes: Float[Array, "n 2"]  # mesh nodes first, then the stub's beam-only nodes [m]
    stiffness: Float[Array, "d d"]  # d = 6 n, DOFs [u, v, w, rx, ry, rz] per node
    mass: Float[Array, "d d"]
    mass_split: Float[Array, "3 3 d d"]  # int Phi_i^T Phi_l dm, i, l = x, y, z
    clamped: Bool[np.ndarray, " d"]  # DOFs held
    active: Bool[np.ndarray, " d"]  # DOFs the stiffeners stiffen (keep them free)
    plate_nodes: int  # number of mesh nodes (the first rows of `nodes`)
    lines: tuple[np.ndarray, ...]  # node indices of each stiffener line, root first (spanwise)
    #                                then of each chordwise beam, leading edge first


def stiffen(
    nodes,
    wing: Wing,
    *,
    layers: tuple[str, ...] | None = None,
    support: str = "root",
    stub_elements: int | None = None,
    chordwise: tuple[ChordwiseBeam, ...] = (),
) -> Stiffened:
    """Stiffness and mass of the wing's beam stiffeners on a mesh, and their support.

    **Arguments:**

    - `nodes`: (N, 2) mesh nodes (x, y) in the wing frame [m], y from the flapping axis, in
      rows of equal y (concrete: they set the topology; see the module docstring).
    - `wing`: the `Wing`; its layers named in `layers` become beams.
    - `layers`: names of the stiffener layers; default `stiffener_layers(wing)`.
    - `support`: `"root"` (the stiffeners' nodes on a row at y = `wing.root_offset` are
      clamped) or `"rod"` (the first stiffener runs on from the mesh's first row as a bare stub
      to the clamp at y = `wing.root_offset`, the layout of `resonant_wing_config`, whose plate
      starts 10 mm out).
    - `stub_elements`: elements of the stub; default: the stub length over the first row
      spacing, at least 2.
    - `chordwise`: `ChordwiseBeam`s, each along the row nearest its station (chord fractions
      of the nodes from the wing's leading edge and chord at the row).

    **Returns:** a `Stiffened`. Differentiable in every layer and beam value.
    """
    if support not in SUPPORTS:
        raise InputError(f"modes.support must be one of {', '.join(SUPPORTS)}, got {support!r}")
    xy = concrete(nodes)
    span, y_root = concrete(wing.span), concrete(wing.root_offset)
    if xy is None or span is None or y_root is None:
        raise InputError("stiffeners need a concrete mesh, span and root offset (they set the "
                         "topology); do not batch them")
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise InputError(f"mesh nodes must have shape (N, 2), got {xy.shape}")
    span, y_root = float(span), float(y_root)
    picked = _check_layers(wing, stiffener_layers(wing) if layers is None else layers)
    if support == "rod" and not picked:
        raise InputError('modes.support = "rod" needs a stiffener layer (the rod)')
    chordwise = _check_chordwise(chordwise)
    rows = _rows(xy[:, 1], span)
    y_rows = np.array([xy[r[0], 1] for r in rows])
    s_rows = (y_rows - y_root) / span
    n_plate = len(xy)
    all_nodes = jnp.asarray(nodes, dtype=jnp.float64)
    stub_s = np.zeros(0)
    if support == "rod":
        if s_rows[0] <= 1e-9:
            raise InputError('modes.support = "rod" needs the mesh to start outboard of the '
                             f"clamp: first row y = {y_rows[0]:g} m, clamp y = {y_root:g} m")
        first = s_rows[1] - s_rows[0] if len(s_rows) > 1 else s_rows[0]
        n = _stub_count(s_rows[0], first, stub_elements)
        stub_s = np.linspace(0.0, s_rows[0], n + 1)[:-1]
    lines, clamp_nodes = [], []
    for k, li in enumerate(picked):
        la = wing.layers[li]
        x_at = concrete(_layer_x(wing, la, jnp.asarray(s_rows)))
        if x_at is None:
            raise InputError(f"wing.layers[{la.name}].x must be concrete (it picks the line)")
        line = np.array([r[np.argmin(np.abs(xy[r, 0] - x))]
                         for r, x in zip(rows, x_at, strict=True)])
        s = s_rows
        n_stub = 0
        if k == 0 and len(stub_s):
            n_stub = len(stub_s)
            base = len(all_nodes)
            stub_xy = jnp.stack([jnp.broadcast_to(all_nodes[line[0], 0], stub_s.shape),
                                 y_root + span * jnp.asarray(stub_s)], -1)
            all_nodes = jnp.concatenate([all_nodes, stub_xy])
            line = np.concatenate([base + np.arange(n_stub), line])
            s = np.concatenate([stub_s, s_rows])
            clamp_nodes.append(base)
        elif support == "root" and abs(s_rows[0]) <= 1e-9:
            clamp_nodes.append(line[0])
        keep = _kept(s, float(concrete(la.start)), float(concrete(la.end)), n_stub)
        lines.append(_Line(li, line, s, keep))
    K, M, S, active, clamped = _build(all_nodes, wing, lines, len(all_nodes), n_plate,
                                      clamp_nodes)

    def eta_of_row(i):
        with jax.ensure_compile_time_eval():
            c = float(concrete(_at(wing, wing.chord, jnp.asarray(s_rows[i]))))
            le = (c / 2 if wing.leading_edge is None
                  else float(concrete(_at(wing, wing.leading_edge, jnp.asarray(s_rows[i])))))
        return rows[i], (le - xy[rows[i], 0]) / c

    chord_lines = [_chord_line(k, b, s_rows, eta_of_row) for k, b in enumerate(chordwise)]
    K, M, S, active = _add_chordwise(all_nodes, wing, chordwise, chord_lines, K, M, S, active)
    return Stiffened(nodes=all_nodes, stiffness=K, mass=M, mass_split=S, clamped=clamped,
                     active=active, plate_nodes=n_plate,
                     lines=tuple(ln.nodes for ln in lines) + tuple(ln.nodes for ln in chord_lines))


# ---- the plate's `extra` --------------------------------------------------------------------
class Stiffeners(eqx.Module):
    """Beam stiffeners (and a rod stub) as the `extra` of `flapjax.modes.plate.plate_modes`.

    Built with `stiffeners(wing, ...)` from the concrete wing (the plan: which mesh column each
    stiffener takes, the stub's nodes); called inside the plate's trace as `extra(mesh)` or
    `extra(mesh, wing)` (then the values come from that wing, so derivatives with respect to
    it flow through the stiffeners too).
    """

    wing: Wing
    # static: the plan fixes the topology (mesh columns, element counts) of the compiled solve.
    layers: tuple[int, ...] = eqx.field(static=True)
    chord_fraction: tuple[tuple[tuple[float, ...], tuple[float, ...]], ...] = eqx.field(
        static=True)
    extent: tuple[tuple[float, float], ...] = eqx.field(static=True)
    stub: tuple[float, ...] = eqx.field(static=True)
    support: str = eqx.field(static=True)
    chordwise: tuple[ChordwiseBeam, ...] = ()

    def __call__(self, mesh: PlateMesh, wing: Wing | None = None) -> Extra:
        wing = self.wing if wing is None else wing
        s_rows = np.asarray(mesh.s)
        eta = np.asarray(mesh.eta)
        n_plate = mesh.plate_nodes
        nodes = mesh.nodes[:n_plate]
        stub_s = np.asarray(self.stub)
        lines, clamp_nodes = [], []
        for k, li in enumerate(self.layers):
            grid, frac = (np.asarray(v) for v in self.chord_fraction[k])
            e = np.interp(s_rows, grid, frac)
            cols = np.argmin(np.abs(eta[None, :] - e[:, None]), axis=1)
            line = np.asarray(mesh.node(np.arange(len(s_rows)), cols))
            s = s_rows
            n_stub = 0
            if k == 0 and len(stub_s):
                n_stub = len(stub_s)
                base = nodes.shape[0]
                stub_xy = jnp.stack([jnp.broadcast_to(nodes[line[0], 0], stub_s.shape),
                                     wing.root_offset + wing.span * jnp.asarray(stub_s)], -1)
                nodes = jnp.concatenate([nodes, stub_xy])
                line = np.concatenate([base + np.arange(n_stub), line])
                s = np.concatenate([stub_s, s_rows])
                clamp_nodes.append(base)
            elif self.support == "root" and abs(s_rows[0]) <= 1e-12:
                clamp_nodes.append(line[0])
            keep = _kept(s, *self.extent[k], n_stub)
            lines.append(_Line(li, line, s, keep))
        K, M, S, active, clamped = _build(nodes, wing, lines, nodes.shape[0], n_plate,
                                          clamp_nodes)
        cols = np.arange(mesh.cols + 1)
        chord_lines = [_chord_line(k, b, s_rows, lambda i: (mesh.node(i, cols), eta))
                       for k, b in enumerate(self.chordwise)]
        K, M, S, active = _add_chordwise(nodes, wing, self.chordwise, chord_lines, K, M, S,
                                         active)
        return Extra(mesh=dataclasses.replace(mesh, nodes=nodes), K=K, M=M, clamp=clamped,
                     active=active, M_split=S)


def stiffeners(
    wing: Wing,
    *,
    layers: tuple[str, ...] | None = None,
    support: str = "root",
    stub_length=None,
    stub_elements: int | None = None,
    rows: int = PLATE_ELEMENTS,
    chordwise: tuple[ChordwiseBeam, ...] = (),
) -> Stiffeners:
    """The `extra` of `plate_modes` for the wing's beam stiffeners and support.

    **Arguments:**

    - `wing`: the plate's `Wing` (concrete: the plan is taken from it).
    - `layers`: names of the stiffener layers; default `stiffener_layers(wing)` (the rods).
    - `support`: `"root"` (use with the plate's `root="clamped"`) or `"rod"` (use with
      `root="free"`): the first stiffener runs on below the plate's root as a bare stub of
      `stub_length` [m] to a clamp at y = `wing.root_offset - stub_length` (`split_stub`
      turns a wing whose stub is a narrow strip of its own span into this layout).
    - `stub_elements`: beam elements of the stub; default: `stub_length` over the plate's
      spanwise element length for `rows` rows, at least 2.
    - `chordwise`: `ChordwiseBeam`s (sub-beams across the chord), each along the mesh row
      nearest its station; give the plate a row there with `with_stations`.

    **Returns:** a `Stiffeners` (call it with the plate's `PlateMesh`).
    """
    if support not in SUPPORTS:
        raise InputError(f"modes.support must be one of {', '.join(SUPPORTS)}, got {support!r}")
    picked = _check_layers(wing, stiffener_layers(wing) if layers is None else layers)
    span = concrete(wing.span)
    if span is None:
        raise InputError("stiffeners need a concrete wing.span (it sets the topology)")
    span = float(span)
    if support == "rod" and not picked:
        raise InputError('modes.support = "rod" needs a stiffener layer (the rod)')
    chordwise = _check_chordwise(chordwise)
    stub = ()
    if support == "rod":
        length = concrete(stub_length)
        if length is None or not np.isfinite(length) or length <= 0:
            raise InputError(f'modes.support = "rod" needs stub_length > 0 [m], '
                             f"got {stub_length!r}")
        n = _stub_count(float(length), span / rows, stub_elements)
        stub = tuple(float(v) for v in np.linspace(-float(length) / span, 0.0, n + 1)[:-1])
    grid = np.linspace(0.0, 1.0, 401)
    if wing.stations is not None:
        grid = np.union1d(grid, np.asarray(concrete(wing.stations)))
    fractions, extents = [], []
    for li in picked:
        la = wing.layers[li]
        g = jnp.asarray(grid)
        c = concrete(_at(wing, wing.chord, g))
        le = c / 2 if wing.leading_edge is None else concrete(_at(wing, wing.leading_edge, g))
        x = concrete(_layer_x(wing, la, g))
        if c is None or le is None or x is None:
            raise InputError("stiffeners need a concrete planform and layer x (they pick the "
                             "mesh column)")
        fractions.append((tuple(map(float, grid)), tuple(map(float, (le - x) / c))))
        extents.append((float(concrete(la.start)), float(concrete(la.end))))
    return Stiffeners(wing=wing, layers=picked, chord_fraction=tuple(fractions),
                      extent=tuple(extents), stub=stub, support=support, chordwise=chordwise)


def split_stub(wing: Wing, start) -> tuple[Wing, float]:
    """The plate part (fractions `start`..1) of a wing whose first `start` of the span is a bare
    rod, and the stub's length [m].

    `resonant_wing_config` models the 10 mm of bare rod as a 1 mm-wide strip of the span (for
    the beam model); the plate model takes the plate from `start` on and the stub from
    `stiffeners(..., support="rod", stub_length=...)`. Stations below `start` are dropped
    (the one at `start` becomes 0), the root offset moves out by the stub, layer extents and
    gauge positions are rescaled to the shorter span.
    """
    f = concrete(start)
    span, y0 = concrete(wing.span), concrete(wing.root_offset)
    if f is None or span is None or y0 is None or not (0.0 < float(f) < 1.0):
        raise InputError(f"stub start must be a concrete fraction in (0, 1), got {start!r}")
    f, span, y0 = float(f), float(span), float(y0)
    if wing.mass is not None:
        raise InputError("split_stub needs wing.density (wing.mass would be spread over the "
                         "shorter plate)")
    if wing.stations is None:
        keep, stations = None, None
    else:
        st = np.asarray(concrete(wing.stations))
        keep = np.flatnonzero(st >= f - 1e-9)
        if abs(st[keep[0]] - f) > 1e-9:
            raise InputError(f"split_stub needs a wing station at the stub's end {f:g}")
        stations = (st[keep] - f) / (1 - f)
        stations[0], stations[-1] = 0.0, 1.0

    def cut(v):
        if v is None or jnp.ndim(v) == 0:
            return v
        return jnp.asarray(v)[keep]

    layers = []
    for la in wing.layers:
        s0, s1 = float(concrete(la.start)), float(concrete(la.end))
        if s1 <= f + 1e-12:
            continue  # lies on the stub only
        layers.append(dataclasses.replace(
            la, thickness=cut(la.thickness), width=cut(la.width), x=cut(la.x),
            start=max(0.0, (s0 - f) / (1 - f)), end=(s1 - f) / (1 - f)))
    gauges = tuple(dataclasses.replace(g, y=g.y - f * span) for g in wing.gauges)
    plate = dataclasses.replace(
        wing, span=span * (1 - f), root_offset=y0 + f * span, stations=stations,
        chord=cut(wing.chord), thickness=cut(wing.thickness),
        youngs_modulus=cut(wing.youngs_modulus), density=cut(wing.density),
        leading_edge=cut(wing.leading_edge), layers=tuple(layers), gauges=gauges)
    return plate, f * span
