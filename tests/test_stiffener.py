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

from flapjax.config.build import build_wing
from flapjax.config.published import resonant_wing_config
from flapjax.errors import InputError
from flapjax.modes.beam import beam_modes
from flapjax.modes.plate import plate_matrices, plate_modes
from flapjax.modes.stiffener import (
    _section,
    element_matrices,
    split_stub,
    stiffen,
    stiffener_layers,
    stiffeners,
)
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


def test_stub_and_line_make_one_cantilever_bending_both_planes_and_torsion():
    """A 3-column 'plate' mesh whose rows start 10 mm out and a 3 x 1 mm strip on top at
    x = -3.5 mm: the stub from the clamp and the line through the nearest column (x = -4 mm)
    form one cantilever of the full 110 mm. The rigid links only change variables, so the bare
    beam's frequencies are those of a centred one: Euler-Bernoulli in both planes and
    St-Venant torsion (Blevins tables 8-1, 8-19), within 0.5 %."""
    L, w, h, s0 = 0.110, 3e-3, 1e-3, 0.010 / 0.110
    la = Layer(name="s", thickness=h, width=w, x=-0.0035, youngs_modulus=E_ROD,
               density=RHO_ROD, poisson_ratio=NU, side="top")
    wing = Wing(span=L, chord=0.012, thickness=2e-3, youngs_modulus=1.0, density=1.0,
                root_offset=0.03, layers=(la,))
    y = 0.03 + L * np.linspace(s0, 1, N_EL - 1)  # + 2 stub elements
    xs = np.array([-0.004, 0.0, 0.004])
    nodes = np.stack(np.broadcast_arrays(xs[None, :], y[:, None]), -1).reshape(-1, 2)
    st = stiffen(nodes, wing, layers=("s",), support="rod")
    n = len(nodes)
    assert st.plate_nodes == n and len(st.nodes) == n + 2
    np.testing.assert_allclose(np.asarray(st.nodes)[n:, 1], [0.03, 0.035])
    assert np.all(np.asarray(st.nodes)[st.lines[0], 0] == -0.004)
    assert np.flatnonzero(st.clamped).tolist() == list(range(6 * n, 6 * n + 6))
    f, v = _modes(st)
    A = w * h
    f_out = BETA1**2 / (2 * np.pi) * np.sqrt(E_ROD * w * h**3 / 12 / (RHO_ROD * A * L**4))
    f_in = BETA1**2 / (2 * np.pi) * np.sqrt(E_ROD * h * w**3 / 12 / (RHO_ROD * A * L**4))
    # St-Venant: J of a rectangle (Roark's series), I_p = (w h^3 + h w^3)/12
    r = h / w
    J = w * h**3 * (1 / 3 - 0.21 * r * (1 - r**4 / 12))
    Ip = (w * h**3 + h * w**3) / 12
    f_t = np.sqrt(G_ROD * J / (RHO_ROD * Ip)) / (4 * L)
    comp = np.sum(v.reshape(-1, 6, v.shape[1]) ** 2, axis=0)  # (6, modes)
    share = comp / np.sum(comp, axis=0)
    # the links mix some w, u into the twist of the offset axis: "dominated" is > 90 %
    assert f[share[2] > share[0]][0] == pytest.approx(f_out, rel=5e-3)
    assert f[share[0] > share[2]][0] == pytest.approx(f_in, rel=5e-3)
    assert f[share[4] > 0.9][0] == pytest.approx(f_t, rel=5e-3)


def test_round_section():
    """d = thickness: A = pi d^2/4, I = pi d^4/64 in both planes, J = I_p = pi d^4/32."""
    la = Layer(name="r", shape="round", thickness=1.2e-3, youngs_modulus=E_ROD, density=RHO_ROD)
    w = Wing(span=0.1, chord=0.02, thickness=1e-4, youngs_modulus=1.0, density=1.0, layers=(la,))
    E, G, rho, A, I2, I3, J, Ip = (float(np.asarray(q)[0])
                                   for q in _section(w, la, jnp.array([0.5])))
    d = 1.2e-3
    assert (E, G, rho) == pytest.approx((E_ROD, G_ROD, RHO_ROD), rel=1e-14)
    assert (A, I2, I3, J, Ip) == pytest.approx((np.pi * d**2 / 4, np.pi * d**4 / 64,
                                                np.pi * d**4 / 64, np.pi * d**4 / 32,
                                                np.pi * d**4 / 32), rel=1e-14)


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
    st = stiffen(nodes, wing)
    assert np.flatnonzero(st.clamped).tolist() == list(range(6))  # the node at y = 0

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


# ---- with the plate (flapjax.modes.plate) --------------------------------------------------
def _narrow(side, plate_modulus=1.11e8):
    """A 100 x 10 mm plate (aspect ratio 10) with a 1 mm CFRP rod along its leading edge."""
    d = 1e-3
    rod = Layer(name="rod", shape="round", thickness=d, x=-d / 2, youngs_modulus=E_ROD,
                density=RHO_ROD, side=side)
    return Wing(span=0.1, chord=0.01, leading_edge=0.0, thickness=1e-3,
                youngs_modulus=plate_modulus, density=316.6, poisson_ratio=NU, layers=(rod,))


@pytest.mark.slow
def test_plate_with_a_mid_plane_rod_matches_the_beam_fe():
    """Rod in the mid-plane: the composite beam (`beam_modes`, rod in its section) and the
    plate + beam elements agree on the first bending frequency (measured: 0.04 %)."""
    wing = _narrow("mid")
    fb = float(beam_modes(wing, 1, elements=40).natural_frequency[0])
    fp = float(plate_modes(wing, 1, elements=20, chord_elements=4,
                           extra=stiffeners(wing)).natural_frequency[0])
    assert fp == pytest.approx(fb, rel=5e-3)


@pytest.mark.slow
def test_plate_with_a_top_rod_bends_unsymmetrically():
    """Rod on top of the leading edge: the section's principal axes are inclined (product of
    inertia EI_xz between the rod at (x, z) = (-d/2, (t + d)/2) and the plate at (-c/2, 0)), so
    the vertical stiffness is EI_xx - EI_xz^2/EI_zz, which the beam FE (symmetric bending about
    its neutral axis) leaves out. The plate + offset beam follows the unsymmetric value."""
    wing = _narrow("top")
    d, t, c, L = 1e-3, 1e-3, 0.01, 0.1
    Ar, Ir = np.pi * d**2 / 4, np.pi * d**4 / 64
    Ep = 1.11e8
    parts = [(E_ROD * Ar, -d / 2, (t + d) / 2), (Ep * c * t, -c / 2, 0.0)]
    EA = sum(p[0] for p in parts)
    xn = sum(p[0] * p[1] for p in parts) / EA
    zn = sum(p[0] * p[2] for p in parts) / EA
    EIxx = E_ROD * Ir + Ep * c * t**3 / 12 + sum(p[0] * (p[2] - zn) ** 2 for p in parts)
    EIzz = E_ROD * Ir + Ep * t * c**3 / 12 + sum(p[0] * (p[1] - xn) ** 2 for p in parts)
    EIxz = sum(p[0] * (p[1] - xn) * (p[2] - zn) for p in parts)
    mu = RHO_ROD * Ar + 316.6 * c * t
    f_sym = BETA1**2 * np.sqrt(EIxx / (mu * L**4))
    f_unsym = BETA1**2 * np.sqrt((EIxx - EIxz**2 / EIzz) / (mu * L**4))
    fb = float(beam_modes(wing, 1, elements=40).natural_frequency[0])
    fp = float(plate_modes(wing, 1, elements=20, chord_elements=4,
                           extra=stiffeners(wing)).natural_frequency[0])
    assert fb == pytest.approx(f_sym, rel=5e-3)  # the beam FE is the symmetric formula
    # measured: plate 64.03 Hz, unsymmetric 64.96 Hz, beam FE 68.38 Hz (-6.4 %)
    assert fp == pytest.approx(f_unsym, rel=0.03)
    assert fp < 0.96 * fb


def _row_shape(modes, k, fraction, root=0.04, span=0.1):
    """(LE, TE) of the chord line fitted to W of mode k on the strip nearest `fraction`."""
    x, y, W = (np.asarray(a) for a in (modes.x, modes.y, modes.shape[k]))
    ys = np.unique(np.round(y, 9))
    yy = ys[np.argmin(np.abs(ys - (root + span * fraction)))]
    m = np.abs(y - yy) < 1e-9
    xi = (x[m].max() - x[m]) / (x[m].max() - x[m].min())
    c = np.polyfit(xi, W[m], 2)
    amp = np.max(np.abs(W))
    return np.polyval(c, 0.0) / amp, np.polyval(c, 1.0) / amp


@pytest.mark.slow
def test_resonant_wing_model2_rod_stub_mode_sequence():
    """`003_216a003558f2dc3b.txt` sect. 3.1, model 2, measured: chordwise bending (31.5 Hz),
    spanwise bending coupled with chordwise bending (84 Hz), the 2nd (137 Hz) and 3rd (268 Hz)
    plate modes. The plate + rod (clamped 10 mm from the plate) has these shapes in this order
    among its out-of-plane modes; frequencies are reported in /work/notes, not asserted."""
    plate, stub = split_stub(build_wing(resonant_wing_config(2)), 0.010 / 0.110)
    assert stub == pytest.approx(0.010) and float(plate.root_offset) == pytest.approx(0.040)
    modes = plate_modes(plate, 6, elements=20, chord_elements=6, root="free",
                        extra=stiffeners(plate, support="rod", stub_length=stub))
    out = [k for k in range(6) if modes.character[k] != "in-plane"]
    assert len(out) >= 4
    k1, k2, k3, k4 = out[:4]
    le, te = _row_shape(modes, k1, 0.25)
    assert abs(le) < 0.1 and te > 0.5  # the plate bends about the rod: chordwise bending
    le_tip, _ = _row_shape(modes, k2, 1.0)
    _, te75 = _row_shape(modes, k2, 0.75)
    assert le_tip > 0.25 and te75 > 0.25  # the rod bends, the plate with it
    signs = []
    for k in (k2, k3, k4):
        te = np.array([_row_shape(modes, k, f)[1] for f in np.linspace(0.05, 1.0, 20)])
        big = te[np.abs(te) > 0.1]
        signs.append(int(np.sum(np.diff(np.sign(big)) != 0)))
    # higher plate modes: more nodal lines cross the trailing edge than in the 2nd mode (whose
    # only one is at the free root corner of the plate); measured [1, 2, 2]
    assert signs[1] > signs[0] and signs[2] > signs[0]


@pytest.mark.slow
def test_rod_stub_mass_and_gradient_through_the_plate():
    """The augmented model's rigid translation has the mass of plate + rod + stub; the gradient
    of f1 with respect to the rod diameter through `plate_modes` matches central differences
    (the extra is built from the same wing inside the differentiated function)."""
    plate, stub = split_stub(build_wing(resonant_wing_config(2)), 0.010 / 0.110)
    ex = stiffeners(plate, support="rod", stub_length=stub, rows=8)
    mesh, K, M, free = plate_matrices(plate, 8, 3, root="free", extra=ex)
    g = np.zeros(M.shape[0])
    g[2::6] = 1.0
    d = 1.2e-3
    stub_mass = RHO_ROD * np.pi * d**2 / 4 * stub  # the plate's total_mass has the rod on it
    assert g @ np.asarray(M) @ g == pytest.approx(float(plate.total_mass) + stub_mass, rel=1e-9)

    def f1(diameter):
        w = eqx.tree_at(lambda w: w.layers[0].thickness, plate, diameter)
        ex = stiffeners(w, support="rod", stub_length=stub, rows=8)
        return plate_modes(w, 1, elements=8, chord_elements=3, root="free",
                           extra=ex).natural_frequency[0]

    x0 = jnp.asarray(d)
    gr = float(jax.grad(f1)(x0))
    h = 1e-3 * d  # eigenvalue round-off ~1e-11 rules out a smaller step
    fd = float((f1(x0 + h) - f1(x0 - h)) / (2 * h))
    assert gr == pytest.approx(fd, rel=1e-5)
