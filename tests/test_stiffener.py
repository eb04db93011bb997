"""Beam stiffeners and rod-stub supports of the plate finite elements (`flapjax.modes.stiffener`).

References written here, independent of the code: Euler-Bernoulli cantilever frequencies
(beta_1 L = 1.8751, e.g. Blevins, *Formulas for Natural Frequency and Mode Shape*, table 8-1),
St-Venant torsion of a clamped-free shaft (omega_1 = pi/(2L) sqrt(GJ/(rho I_p)), Blevins
table 8-19), the parallel-axis theorem, and the rigid-body kinematics of a rigid link.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sl

from flapjax.errors import InputError
from flapjax.modes.stiffener import element_matrices, stiffen, stiffener_layers
from flapjax.wing import Layer, Wing

E_ROD, RHO_ROD, NU = 108.5e9, 1500.0, 0.3
G_ROD = E_ROD / (2 * (1 + NU))
BETA1 = 1.87510407
N_EL = 20  # elements of every cantilever here (one compilation of the element kernel)


def _strip(L=0.1, width=3e-3, h=1e-3, n=N_EL, shape="rect", side="mid", rows=1):
    """A wing whose only stiffness that matters is one layer on the line x = 0 (the plate's
    E and density are 1 Pa, 1 kg/m^3: nothing here uses them)."""
    la = Layer(name="s", shape=shape, thickness=h, width=None if shape == "round" else width,
               x=0.0, youngs_modulus=E_ROD, density=RHO_ROD, poisson_ratio=NU, side=side)
    wing = Wing(span=L, chord=0.02, thickness=1e-4, youngs_modulus=1.0, density=1.0,
                layers=(la,))
    y = np.linspace(0, L, n + 1)
    xs = np.linspace(-0.004, 0.004, rows) if rows > 1 else np.zeros(1)
    nodes = np.stack(np.broadcast_arrays(xs[None, :], y[:, None]), -1).reshape(-1, 2)
    return wing, nodes


def _keep(st):
    """Free DOFs of a stiffener without a plate: all six of every node on a line."""
    on_line = np.zeros(len(st.nodes), dtype=bool)
    on_line[np.concatenate(st.lines)] = True
    return np.flatnonzero(np.repeat(on_line, 6) & ~st.clamped)


def _modes(st):
    K, M = np.asarray(st.stiffness), np.asarray(st.mass)
    keep = _keep(st)
    w, v = sl.eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)])
    full = np.zeros((len(st.clamped), len(w)))
    full[keep] = v
    return np.sqrt(w) / (2 * np.pi), full


def test_cantilever_bending_both_planes_and_torsion():
    L, w, h = 0.1, 3e-3, 1e-3
    wing, nodes = _strip(L=L, width=w, h=h)
    st = stiffen(nodes, wing, layers=("s",))
    assert np.flatnonzero(st.clamped).tolist() == list(range(6))  # the node at y = 0
    f, v = _modes(st)
    A = w * h
    f_out = BETA1**2 / (2 * np.pi) * np.sqrt(E_ROD * w * h**3 / 12 / (RHO_ROD * A * L**4))
    f_in = BETA1**2 / (2 * np.pi) * np.sqrt(E_ROD * h * w**3 / 12 / (RHO_ROD * A * L**4))
    # St-Venant: J of a rectangle (Roark, 1 - 0.63 b/a series form), I_p = (w h^3 + h w^3)/12
    a, b = w, h
    J = a * b**3 * (1 / 3 - 0.21 * (b / a) * (1 - (b / a) ** 4 / 12))
    Ip = (w * h**3 + h * w**3) / 12
    f_t = np.pi / (2 * L) * np.sqrt(G_ROD * J / (RHO_ROD * Ip)) / (2 * np.pi)
    ry = np.sum(v.reshape(-1, 6, v.shape[1])[:, 4] ** 2, axis=0)
    z = np.sum(v.reshape(-1, 6, v.shape[1])[:, 2] ** 2, axis=0)
    x = np.sum(v.reshape(-1, 6, v.shape[1])[:, 0] ** 2, axis=0)
    torsion = f[ry / np.sum(v**2, axis=0) > 0.9][0]  # the first twist-dominated mode
    out = f[np.argmax(z > x)]
    inp = f[np.argmax(x > z)]
    assert out == pytest.approx(f_out, rel=5e-3)
    assert inp == pytest.approx(f_in, rel=5e-3)
    assert torsion == pytest.approx(f_t, rel=5e-3)


def _element():
    p_i = np.array([0.001, 0.02, 0.0])
    p_j = np.array([0.0015, 0.03, 0.0])
    r_i = np.array([-5e-4, 0.0, 8e-4])
    r_j = np.array([-4e-4, 0.0, 7e-4])
    d = 1e-3
    sec = (E_ROD, G_ROD, RHO_ROD, np.pi * d**2 / 4, np.pi * d**4 / 64, np.pi * d**4 / 64,
           np.pi * d**4 / 32, np.pi * d**4 / 32)
    return p_i, p_j, r_i, r_j, tuple(jnp.asarray(s) for s in sec)


@jax.jit
def _jit_element(p_i, p_j, r_i, r_j, sec):
    return element_matrices(p_i, p_j, r_i, r_j, sec)


def _one(p_i, p_j, r_i, r_j, sec):
    """`element_matrices` of one element (compiled once for the tests here)."""
    out = _jit_element(*(jnp.asarray(a, dtype=jnp.float64) for a in (p_i, p_j, r_i, r_j)),
                       tuple(jnp.asarray(c, dtype=jnp.float64) for c in sec))
    return tuple(np.asarray(o) for o in out)


def _rigid(p, t, th):
    """Node DOFs of the rigid motion u = t + th x p, rotation th."""
    return np.concatenate([t + np.cross(th, p), th])


def test_rigid_motion_has_no_strain_energy_and_the_right_mass():
    p_i, p_j, r_i, r_j, sec = _element()
    K, M, S = _one(p_i, p_j, r_i, r_j, sec)
    E, G, rho, A, I2, I3, J, Ip = (float(s) for s in sec)
    for k in range(6):
        t, th = np.eye(6)[k, :3], np.eye(6)[k, 3:]
        d = np.concatenate([_rigid(p_i, t, th), _rigid(p_j, t, th)])
        assert np.max(np.abs(K @ d)) < 1e-9 * np.max(np.abs(K))
    # mass of a translation: rho A L with L the length of the offset axis
    L = np.linalg.norm((p_j + r_j) - (p_i + r_i))
    for k in range(3):
        d = np.concatenate([np.eye(6)[k], np.eye(6)[k]])
        assert d @ M @ d == pytest.approx(rho * A * L, rel=1e-12)
    # z-translation + rotation of the axis about a parallel line: linked rotation of both nodes
    # about their own node line y -> the axis (at r_i, r_j from it) swings on radius |r|;
    # 2T = rho I_p L + rho A int |r_perp|^2 ds (parallel axes; r linear along the element).
    e1 = ((p_j + r_j) - (p_i + r_i)) / L
    th = e1  # rotate about the beam's direction, through the node line
    d = np.concatenate([_rigid(p_i, 0 * th, th) - np.concatenate([np.cross(th, p_i), 0 * th]),
                        _rigid(p_j, 0 * th, th) - np.concatenate([np.cross(th, p_j), 0 * th])])
    ri, rj = (r - (r @ e1) * e1 for r in (r_i, r_j))
    r2 = (ri @ ri + ri @ rj + rj @ rj) / 3  # int_0^1 |ri + (rj - ri) s|^2 ds
    # the Hermite interpolation of a linearly varying transverse motion is exact
    assert d @ M @ d == pytest.approx(rho * Ip * L + rho * A * L * r2, rel=1e-9)
    # the component split sums to M; a rigid rotation about the node line y = axis of the
    # nodes: x moves by r_y z, z by -r_y x: int z^2 dm = rho (A e^2 + I2) L for a constant
    # offset, int x^2 dm = rho (A dx^2 + I3) L (the section's own second moments)
    np.testing.assert_allclose(S[0, 0] + S[1, 1] + S[2, 2], M, atol=1e-12 * np.abs(M).max())
    np.testing.assert_allclose(S, np.swapaxes(np.swapaxes(S, 0, 1), 2, 3), atol=1e-20)
    r = np.array([-5e-4, 0.0, 8e-4])
    p_j2 = p_i + np.array([0.0, 0.01, 0.0])
    _, _, S2 = _one(p_i, p_j2, r, r, sec)
    th = np.array([0.0, 1.0, 0.0])
    d = np.concatenate([_rigid(p_i, 0 * th, th) - np.concatenate([np.cross(th, p_i), 0 * th]),
                        _rigid(p_j2, 0 * th, th) - np.concatenate([np.cross(th, p_j2), 0 * th])])
    assert d @ S2[0, 0] @ d == pytest.approx(rho * 0.01 * (A * r[2] ** 2 + I2), rel=1e-10)
    assert d @ S2[2, 2] @ d == pytest.approx(rho * 0.01 * (A * r[0] ** 2 + I3), rel=1e-10)
    assert d @ S2[0, 2] @ d == pytest.approx(-rho * 0.01 * A * r[0] * r[2], rel=1e-10)


def test_offset_bending_about_the_mid_plane_is_parallel_axis():
    """Constant curvature kappa about the plate mid-plane (w = kappa y^2/2, r_x = kappa y, the
    mid-plane unstretched): U = (EI_own + EA e^2) kappa^2 L / 2."""
    e, d, L, kappa = 1.3e-3, 1.2e-3, 0.01, 3.0
    A, Ia = np.pi * d**2 / 4, np.pi * d**4 / 64
    sec = tuple(jnp.asarray(s) for s in (E_ROD, G_ROD, RHO_ROD, A, Ia, Ia, 2 * Ia, 2 * Ia))
    p_i, p_j = np.array([0.0, 0.02, 0.0]), np.array([0.0, 0.02 + L, 0.0])
    r = np.array([0.0, 0.0, e])
    K, _, _ = _one(p_i, p_j, r, r, sec)

    def node(y):
        return np.array([0.0, 0.0, kappa * y**2 / 2, kappa * y, 0.0, 0.0])

    dv = np.concatenate([node(p_i[1]), node(p_j[1])])
    U = 0.5 * dv @ np.asarray(K) @ dv
    assert U == pytest.approx(0.5 * E_ROD * (Ia + A * e**2) * kappa**2 * L, rel=1e-10)
    # the same curvature with the axis free to stretch (u_axis = 0): only EI_own
    dv_free = dv.copy()
    dv_free[[1, 7]] = [e * kappa * p_i[1], e * kappa * p_j[1]]
    U_free = 0.5 * dv_free @ np.asarray(K) @ dv_free
    assert U_free == pytest.approx(0.5 * E_ROD * Ia * kappa**2 * L, rel=1e-9)


def test_line_follows_the_nearest_node_and_rod_stub_makes_one_cantilever():
    # and its torsion (Blevins table 8-19)
    """A 'plate' mesh of 3 nodes per row whose rows start 10 mm out: the stub from the clamp
    and the line through the node nearest x_layer = -d/2 (the x = -4 mm column is nearer than
    0 and +4 mm) form one round cantilever of the full 110 mm."""
    d, L, s0 = 1.2e-3, 0.110, 0.010 / 0.110
    la = Layer(name="rod", shape="round", thickness=d, x=-0.0035, youngs_modulus=E_ROD,
               density=RHO_ROD, side="top")
    wing = Wing(span=L, chord=0.012, thickness=2e-3, youngs_modulus=1.0, density=1.0,
                root_offset=0.03, layers=(la,))
    y = 0.03 + L * np.linspace(s0, 1, N_EL - 1)  # + 2 stub elements
    xs = np.array([-0.004, 0.0, 0.004])
    nodes = np.stack(np.broadcast_arrays(xs[None, :], y[:, None]), -1).reshape(-1, 2)
    st = stiffen(nodes, wing, support="rod")
    assert st.plate_nodes == len(nodes) and len(st.nodes) == len(nodes) + 2
    np.testing.assert_allclose(np.asarray(st.nodes[len(nodes):, 1]), [0.03, 0.035])
    assert np.all(np.asarray(st.nodes[st.lines[0], 0]) == -0.004)
    assert st.clamped.sum() == 6 and np.all(st.clamped[6 * len(nodes):6 * len(nodes) + 6])
    f, v = _modes(st)
    A, Ia = np.pi * d**2 / 4, np.pi * d**4 / 64
    f1 = BETA1**2 / (2 * np.pi) * np.sqrt(E_ROD * Ia / (RHO_ROD * A * L**4))
    assert f[0] == pytest.approx(f1, rel=5e-3) and f[1] == pytest.approx(f1, rel=5e-3)
    # a round shaft, J = I_p: omega_1 = pi/(2L) sqrt(G/rho) whatever the diameter (the rigid
    # links only change variables: the offsets leave the bare rod's frequencies alone)
    ry = np.sum(v.reshape(-1, 6, v.shape[1])[:, 4] ** 2, axis=0) / np.sum(v**2, axis=0)
    assert f[ry > 0.9][0] == pytest.approx(np.sqrt(G_ROD / RHO_ROD) / (4 * L), rel=5e-3)


def test_default_stiffeners_are_the_rods():
    wing, _ = _strip(shape="round")
    gauge = Layer(name="g", thickness=1e-4, width=5e-3, youngs_modulus=2e9, density=1400.0,
                  end=0.2)
    membrane = Layer(name="m", thickness=1e-4, youngs_modulus=2e9, density=1400.0)
    w2 = Wing(span=0.1, chord=0.02, thickness=1e-4, youngs_modulus=1.0, density=1.0,
              layers=(*wing.layers, gauge, membrane))
    assert stiffener_layers(w2) == ("s",)  # rect layers are the plate's laminate


@pytest.mark.slow
def test_frequency_scales_with_the_layer_values_through_grad():
    """Euler-Bernoulli: f1 of a round rod is proportional to d sqrt(E/rho), so
    d ln f1/d ln (d, E, rho) = (1, 1/2, -1/2); the gradient goes through `stiffen` and eigh."""
    wing, nodes = _strip(shape="round")
    la = wing.layers[0]

    def lnf(p):
        v = jnp.exp(p)
        new = eqx.tree_at(lambda a: (a.thickness, a.youngs_modulus, a.density), la,
                          (v[0], v[1], v[2]))
        w = eqx.tree_at(lambda w: w.layers, wing, (new,))
        st = stiffen(nodes, w)
        keep = _keep(st)
        K, M = st.stiffness[np.ix_(keep, keep)], st.mass[np.ix_(keep, keep)]
        Lc = jnp.linalg.cholesky(M)
        Ai = jax.scipy.linalg.solve_triangular(Lc, K, lower=True)
        A = jax.scipy.linalg.solve_triangular(Lc, Ai.T, lower=True)
        return 0.5 * jnp.log(jnp.linalg.eigvalsh(0.5 * (A + A.T))[0])

    p0 = jnp.log(jnp.array([la.thickness, la.youngs_modulus, la.density]))
    g = np.asarray(jax.grad(lnf)(p0))
    h = 1e-3
    fd = [(lnf(p0.at[k].add(h)) - lnf(p0.at[k].add(-h))) / (2 * h) for k in range(3)]
    np.testing.assert_allclose(g, np.asarray(fd), atol=1e-6)
    # rotary inertia (r_g / L)^2 ~ 1e-5 is the only departure from Euler-Bernoulli's scaling
    np.testing.assert_allclose(g, [1.0, 0.5, -0.5], atol=1e-4)


def test_bad_input_is_one_line():
    wing, nodes = _strip(n=2)
    with pytest.raises(InputError, match="support"):
        stiffen(nodes, wing, support="pinned")
    with pytest.raises(InputError, match="not a layer"):
        stiffen(nodes, wing, layers=("rod",))
    with pytest.raises(InputError, match="outboard"):
        stiffen(nodes, wing, support="rod", layers=("s",))
    m = Wing(span=0.1, chord=0.02, thickness=1e-4, youngs_modulus=1.0, density=1.0,
             layers=(Layer(name="m", thickness=1e-4, youngs_modulus=2e9, density=1400.0),))
    with pytest.raises(InputError, match="laminate"):
        stiffen(nodes, m, layers=("m",))
