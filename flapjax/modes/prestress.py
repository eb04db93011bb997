r"""Stress stiffening of plate modes by the rigid-body inertial prestress (issue 12, Mohren).

The modal equation of `flapjax.model` is exactly linear in the displacement in the rotating
frame. What it leaves out is the geometric (stress) stiffness: the membrane stress resultants
$N = (N_{xx}, N_{yy}, N_{xy})$ [N/m] that the rigid inertial body force sets up in the plate
couple with the transverse deflection through the second-order membrane strain
$\tfrac12 w_{,\alpha}w_{,\beta}$. Its strain energy $\tfrac12\int g^T\,\mathbf N\,g\,dA$ with
$g = (w_{,x}, w_{,y})$ and $\mathbf N = [[N_{xx}, N_{xy}], [N_{xy}, N_{yy}]]$ gives

$$K_G(N) = \int G_w^T\,\mathbf N\,G_w\,dA,\qquad G_w = \partial(w_{,x}, w_{,y})/\partial d,$$

from the bilinear w interpolation of the plate's quads at the same 2 x 2 Gauss points as its K
(`flapjax.modes.plate`: MITC4 bending shares the bilinear w; the standard flat-shell K_G). A
tensile N stiffens ($w^T K_G w = \int N_{yy} w_{,y}^2\,dA > 0$ for $N_{yy} > 0$). The in-plane
(u, v) parts of the geometric stiffness are left out: they change only the in-plane modes
(kept here at 1.9 kHz), by $N/(E t) \sim 10^{-7}$.

**Prestress fields.** The in-plane rigid acceleration of the plate point $r_0 = (x, y, 0)$ in
wing axes, from $a_0 + \dot\Omega\times r_0 + \Omega\times(\Omega\times r_0)$, is

$$a_x = a_{0,x} - (\Omega_y^2 + \Omega_z^2)\,x + (\Omega_x\Omega_y - \dot\Omega_z)\,y,\qquad
  a_y = a_{0,y} + (\Omega_x\Omega_y + \dot\Omega_z)\,x - (\Omega_x^2 + \Omega_z^2)\,y,$$

linear in the six coefficients $s = (a_{0,x}, a_{0,y}, -(\Omega_y^2+\Omega_z^2),
\Omega_x\Omega_y - \dot\Omega_z, \Omega_x\Omega_y + \dot\Omega_z, -(\Omega_x^2+\Omega_z^2))$
(`coefficients`) of the fields $g_c$ = (1, 0), (0, 1), (x, 0), (y, 0), (0, x), (0, y)
(`FIELDS`). The body force is $-\rho a$, so per coefficient the consistent load is
$f_c = -M g_c$ (M the plate's mass matrix, $g_c$ the nodal DOF vector of the field, exact in
the bilinear interpolation), the static response $K_{ff} d_c = f_c$ (clamped root, the plate's
K with its condensed QM6 incompatible modes) and $N_c = A\varepsilon^0 + B\kappa$ at the Gauss
points from the plate's strain recovery. The in-plane modes lie at 1.9 kHz for the Mohren plate,
far above the loads' harmonics (10-60 Hz), so the quasi-static membrane response is exact to
$(f/f_{in})^2 \sim 10^{-3}$. The transverse rigid load and the elastic motion add no first-order
membrane stress of a flat plate (the stretching of large deflection, $\tfrac12 w_{,y}^2$, is a
further nonlinearity, not included).

**Modal form.** $K^c_G = V^T K_G(N_c) V$ (V the mass-normalised mode vectors), and the modal
equation of `flapjax.model` gains $+\sum_c s_c(t)\,K^c_G\,q$ on its stiffness side.
`PrestressedSystem` adds it to a `flapjax.model.ReducedSystem`'s vector field (duck-typed:
this layer does not import the model); `periodic_linear` solves a linear time-periodic system
exactly by harmonic balance.

**Southwell check** (derivation). Flapping about x at the rate $\dot\alpha$, the spanwise
centrifugal body force $\rho\dot\alpha^2 y$ ($y$ from the flapping axis; the root sits at the
offset $R_0$) gives for a strip $N_{yy}(y) = \rho t\,\dot\alpha^2 (R_t^2 - y^2)/2$. The
transverse deflection w moves in the plane of this rotation (rotation about x, w along z), so
besides the tension's stiffening $K\dot\alpha^2$, with the Rayleigh quotient
$K = \int (R_t^2 - y^2)/2\;\phi'^2\,dy / \int\phi^2\,dy$ (1.193 for the first cantilever mode
at $R_0 = 0$, larger with an offset), the linear model already holds the centrifugal softening
$-\dot\alpha^2 q$ (`flapjax.model`, $-(\Omega_x^2+\Omega_y^2)q$): in total
$\omega^2 = \omega_0^2 + (K - 1)\dot\alpha^2$, the in-plane (lead-lag) form of Southwell's
formula.
"""

from __future__ import annotations

import dataclasses
import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from ..errors import InputError
from ..wing import Wing
from .base import Modes
from .plate import (
    _XG2,
    NDOF,
    PLATE_CHORD_ELEMENTS,
    PLATE_ELEMENTS,
    PlateMesh,
    _laminate,
    _matrices,
    _solve,
    _strain_rows,
    mesh_lines,
)

#: the in-plane acceleration fields (x component, y component) of `coefficients`, in order.
FIELDS = ("a0x", "a0y", "x_on_u", "y_on_u", "x_on_v", "y_on_v")


def coefficients(omega, omega_dot, a0):
    """The six coefficients s_c of the in-plane rigid acceleration (module docstring), (..., 6),
    from the wing frame's angular velocity, its rate and the origin's acceleration (wing axes,
    each (..., 3))."""
    w, wd, a = (jnp.asarray(v) for v in (omega, omega_dot, a0))
    wx, wy, wz = w[..., 0], w[..., 1], w[..., 2]
    return jnp.stack([a[..., 0], a[..., 1], -(wy**2 + wz**2), wx * wy - wd[..., 2],
                      wx * wy + wd[..., 2], -(wx**2 + wz**2)], -1)


def _gauss_points(mesh: PlateMesh):
    gx, gy = np.meshgrid(_XG2, _XG2, indexing="ij")
    ne = len(mesh.quads)
    xi = jnp.broadcast_to(jnp.asarray(gx.ravel()), (ne, 4))
    eta = jnp.broadcast_to(jnp.asarray(gy.ravel()), (ne, 4))
    return gx, gy, xi, eta


def w_gradient_rows(mesh: PlateMesh):
    """G_w (E, 4, 2, 24): rows of (w_,x, w_,y) at the 2 x 2 Gauss points from the bilinear w,
    and det J (E, 4) (the area weights of the unit-weight 2 x 2 rule)."""
    return _w_rows(mesh.nodes[mesh.quads])


@jax.jit
def _w_rows(X):
    ne = X.shape[0]
    gx, gy = np.meshgrid(_XG2, _XG2, indexing="ij")
    xi = jnp.broadcast_to(jnp.asarray(gx.ravel()), (ne, 4))
    eta = jnp.broadcast_to(jnp.asarray(gy.ravel()), (ne, 4))
    Bmb, _, _, det, _ = _strain_rows(X, xi, eta)
    # eps_xx = u,x and eps_yy = v,y rows carry dN/dx, dN/dy at the u and v columns
    u = NDOF * np.arange(4)
    G = jnp.zeros(Bmb.shape[:2] + (2, 4 * NDOF))
    G = G.at[:, :, 0, u + 2].set(Bmb[:, :, 0, u]).at[:, :, 1, u + 2].set(Bmb[:, :, 1, u + 1])
    return G, det


def _nmat(N):
    """(…, 3) (Nxx, Nyy, Nxy) -> (…, 2, 2)."""
    return jnp.stack([jnp.stack([N[..., 0], N[..., 2]], -1),
                      jnp.stack([N[..., 2], N[..., 1]], -1)], -2)


def _dof_index(mesh: PlateMesh):
    ne = len(mesh.quads)
    return (NDOF * mesh.quads[:, :, None] + np.arange(NDOF)[None, None, :]).reshape(ne, -1)


def geometric_stiffness(mesh: PlateMesh, N) -> Array:
    """Assembled K_G(N) (6 N_nodes x 6 N_nodes) for per-Gauss-point resultants N (E, 4, 3)
    [N/m] (module docstring)."""
    return _kg_assembled(mesh.nodes[mesh.quads], jnp.asarray(N), _dof_index(mesh),
                         NDOF * mesh.nodes.shape[0])


@functools.partial(jax.jit, static_argnums=3)
def _kg_assembled(X, N, idx, n):
    G, det = _w_rows(X)
    Ke = jnp.einsum("ep,epai,epab,epbj->eij", det, G, _nmat(N), G)
    return jnp.zeros((n, n)).at[idx[:, :, None], idx[:, None, :]].add(Ke)


def modal_geometric_stiffness(mesh: PlateMesh, N, V) -> Array:
    """V^T K_G(N) V (…, n, n) for resultants N (…, E, 4, 3) and mode vectors V (6 N_nodes, n),
    element by element (no assembly)."""
    return _kg_modal(mesh.nodes[mesh.quads], jnp.asarray(N), V, _dof_index(mesh))


@jax.jit
def _kg_modal(X, N, V, idx):
    G, det = _w_rows(X)
    grad = jnp.einsum("epai,ein->epan", G, V[idx])  # (E, 4, 2, n)
    return jnp.einsum("ep,epan,...epab,epbm->...nm", det, grad, _nmat(N), grad)


@dataclasses.dataclass(frozen=True)
class Prestress:
    """Unit prestress fields of a plate and its modes (module docstring).

    - `mesh`: the `PlateMesh`; `V`: (6 N_nodes, n) mass-normalised mode vectors (the plate's
      sign rule, or `signs` applied); `frequency`: FE natural frequencies [rad/s] (n,).
    - `N`: (6, E, 4, 3) membrane resultants [N/m] per unit coefficient of `FIELDS`.
    - `displacement`: (6, 6 N_nodes) the static responses d_c.
    - `modal`: (6, n, n) K_G^c = V^T K_G(N_c) V [1/s^2 per unit coefficient].
    - `moments`: (n, 3, 3) $\\int\\phi_{k,i}\\,(1, x, y)\\,dm$ (to match signs with `Modes`).
    """

    mesh: PlateMesh
    V: Array
    frequency: Array
    N: Array
    displacement: Array
    modal: Array
    moments: Array

    def stiffness(self, s) -> Array:
        """sum_c s_c K_G^c (…, n, n) for coefficients s (…, 6)."""
        return jnp.einsum("...c,cnm->...nm", s, self.modal)


def plate_prestress(wing: Wing, count: int = 1, *, elements: int = PLATE_ELEMENTS,
                    chord_elements: int = PLATE_CHORD_ELEMENTS, select=None) -> Prestress:
    """Unit membrane prestress fields and the modal geometric stiffness of the clamped plate
    (module docstring; no stiffeners). `select`: indices of the kept modes among the `count`
    lowest (as `[modes] select`), None keeps all. Mode signs follow `flapjax.modes.plate` (W of
    the tip's leading-edge node > 0, u + v there for in-plane modes)."""
    if wing.layers and any(la.shape != "rect" for la in wing.layers):
        raise InputError("plate_prestress: rods (stiffeners) are not supported")
    s, eta = mesh_lines(wing, elements, chord_elements)
    mesh, K, M, free, el = _matrices(wing, s, eta, None, "clamped")
    lam, V = _solve(K, M, free, count)
    nr = mesh.rows
    Vn = V.reshape(-1, NDOF, count)
    tip_le = mesh.node(nr, 0)
    w_le = Vn[tip_le, 2]
    big = jnp.max(jnp.abs(Vn[:, 2]), axis=0)
    ref = jnp.where(jnp.abs(w_le) > 1e-6 * big, w_le, Vn[tip_le, 0] + Vn[tip_le, 1])
    V = V * jnp.where(ref >= 0, 1.0, -1.0)
    if select is not None:
        V, lam = V[:, np.asarray(select)], lam[np.asarray(select)]

    # unit loads f_c = -M g_c and the static responses over the free DOFs
    nn = mesh.nodes.shape[0]
    x, y = mesh.nodes[:, 0], mesh.nodes[:, 1]
    one = jnp.ones(nn)
    g = jnp.zeros((6, nn, NDOF))
    for c, (comp, f) in enumerate(((0, one), (1, one), (0, x), (0, y), (1, x), (1, y))):
        g = g.at[c, :, comp].set(f)
    f = -(g.reshape(6, -1) @ M)  # M symmetric
    fi = np.flatnonzero(free)
    Kf = K[np.ix_(fi, fi)]
    d = jnp.zeros((6, len(free))).at[:, fi].set(jnp.linalg.solve(Kf, f[:, fi].T).T)

    # membrane resultants at the Gauss points: N = A eps0 + B kappa, eps0 with the QM6 modes
    gx, gy, xi, et = _gauss_points(mesh)
    X = mesh.nodes[mesh.quads]
    Bmb, _, Bi, _, _ = _strain_rows(X, xi, et)
    rows = np.repeat(np.arange(mesh.rows), mesh.cols)
    s0, s1 = mesh.s[rows], mesh.s[rows + 1]
    s_gp = jnp.asarray(s0[:, None] + 0.5 * (1 + gy.ravel()[None, :]) * (s1 - s0)[:, None])
    C, _, _, _ = _laminate(wing, s_gp, jnp.mean(X[..., 0], axis=1), jnp.asarray(0.5 * (s0 + s1)))
    de = d[:, el["idx"]]  # (6, E, 24)
    alpha = jnp.einsum("ekd,ced->cek", el["R"], de)
    e0 = jnp.einsum("epkd,ced->cepk", Bmb[:, :, :3], de) + jnp.einsum("epkm,cem->cepk", Bi, alpha)
    kap = jnp.einsum("epkd,ced->cepk", Bmb[:, :, 3:], de)
    N = (jnp.einsum("epkl,cepl->cepk", C[:, :, :3, :3], e0)
         + jnp.einsum("epkl,cepl->cepk", C[:, :, :3, 3:], kap))
    modal = modal_geometric_stiffness(mesh, N, V)
    modal = 0.5 * (modal + jnp.swapaxes(modal, -1, -2))
    G3 = jnp.zeros((3, 3, nn, NDOF))
    for i in range(3):
        for k, fld in enumerate((one, x, y)):
            G3 = G3.at[i, k, :, i].set(fld)
    moments = jnp.einsum("an,ab,ikb->nik", V, M, G3.reshape(3, 3, -1))
    return Prestress(mesh=mesh, V=V, frequency=jnp.sqrt(lam), N=N, displacement=d, modal=modal,
                     moments=moments)


def periodic_linear(vector_field, size: int, period: float, harmonics: int,
                    samples: int | None = None):
    r"""The periodic solution of a linear time-periodic system $\dot z = A(t) z + b(t)$ by
    harmonic balance, exact up to the truncation (no time stepping, so stiff in-plane modes cost
    nothing). `vector_field(t, z)` (z of `size` states) must be affine in z (checked); A and b
    are taken from it at `samples` (>= 4 `harmonics` + 1) points of the period and expanded in
    Fourier series.

    Returns `(freq_hz (2H+1,), Z (2H+1, s))`: complex harmonics $Z_h$ at $h/T$, h = -H..H, with
    $z(t) = \sum_h Z_h e^{2\pi i h t/T}$.
    """
    H = int(harmonics)
    ns = 4 * H + 8 if samples is None else int(samples)
    if ns < 4 * H + 1:
        raise InputError(f"periodic_linear: samples = {ns} < 4 harmonics + 1")
    t = period * np.arange(ns) / ns
    n = int(size)
    b = jax.vmap(lambda tt: vector_field(tt, jnp.zeros(n)))(jnp.asarray(t))
    A = jax.vmap(lambda tt: jax.jacfwd(lambda z: vector_field(tt, z))(jnp.zeros(n)))(
        jnp.asarray(t))
    z1 = jnp.ones(n) * 0.37
    lin = jax.vmap(lambda tt: vector_field(tt, z1))(jnp.asarray(t)) - b - A @ z1
    scale = float(jnp.max(jnp.abs(A))) + float(jnp.max(jnp.abs(b))) + 1e-300
    if float(jnp.max(jnp.abs(lin))) > 1e-8 * scale:
        raise InputError("periodic_linear: the vector field is not affine in the state")
    A_h = np.fft.fft(np.asarray(A), axis=0) / ns  # A_h[k] ~ e^{+2 pi i k t / T}
    b_h = np.fft.fft(np.asarray(b), axis=0) / ns
    hs = np.arange(-H, H + 1)
    m = len(hs)
    L = -A_h[(hs[:, None] - hs[None, :]) % ns]  # (m, m, n, n): -A_{h-k}
    L[np.arange(m), np.arange(m)] += (2j * np.pi * hs / period)[:, None, None] * np.eye(n)
    L = np.swapaxes(L, 1, 2)  # (m, n, m, n)
    rhs = b_h[hs % ns]
    Z = np.linalg.solve(L.reshape(m * n, m * n), rhs.reshape(-1)).reshape(m, n)
    return hs / period, Z


def align_signs(P: Prestress, modes: Modes, rtol: float = 1e-6) -> Prestress:
    """`P` with its mode signs matched to `modes` (the same plate modes, from `plate_modes`),
    by their mass moments; raises `InputError` where the modes are not the same."""
    ref = np.concatenate([np.asarray(modes.inplane_moment),
                          np.stack([modes.mass_moment_0, modes.mass_moment_x,
                                    modes.mass_moment_y], -1)[:, None]], 1)  # (n, 3, 3)
    mine = np.asarray(P.moments)
    if ref.shape != mine.shape:
        raise InputError(f"align_signs: {mine.shape[0]} prestress modes, {ref.shape[0]} modes")
    sign = np.ones(len(ref))
    for k in range(len(ref)):
        i = np.unravel_index(np.argmax(np.abs(ref[k])), ref[k].shape)
        sign[k] = np.sign(ref[k][i] / mine[k][i])
        if not np.allclose(sign[k] * mine[k], ref[k], rtol=rtol, atol=rtol * abs(ref[k][i])):
            raise InputError(f"align_signs: mode {k} of the prestress is not the model's")
    S = jnp.asarray(np.diag(sign))
    return dataclasses.replace(P, V=P.V * sign, modal=S @ P.modal @ S,
                               moments=P.moments * sign[:, None, None])


class PrestressedSystem(eqx.Module):
    """A `ReducedSystem` (duck-typed: `vector_field`, `kinematics`) plus the geometric
    stiffness: $\\ddot q$ gains $-$`scale`$\\sum_c s_c(t) K^c_G q$ (module docstring).
    `forcing`: optional extra modal acceleration f(t) (e.g. the first-order perturbation's
    $-\\sum_c s_c K^c_G q_0(t)$)."""

    system: eqx.Module
    modal: Array
    scale: float = 1.0
    forcing: object = None

    def vector_field(self, t, z, args=None):
        n = self.modal.shape[-1]
        base = self.system.vector_field(t, z)
        mo = self.system.kinematics.motion(t)
        s = coefficients(mo.omega, mo.omega_dot, mo.acceleration)
        acc = -self.scale * jnp.einsum("c,cnm,m->n", s, self.modal, z[:n])
        if self.forcing is not None:
            acc = acc + self.forcing(t)
        return base + jnp.concatenate([jnp.zeros(n), acc])
