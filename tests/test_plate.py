"""Plate finite-element modes (`flapjax.modes.plate`, issue 12): published plate frequencies, the
beam and Euler-Bernoulli limits, laminate coupling, mass integrals, gradients and vmap."""

import copy

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from flapjax.config import build_modes, validate
from flapjax.config.published import resonant_wing_config
from flapjax.errors import InputError
from flapjax.modes import beam_modes, plate_matrices, plate_modes
from flapjax.modes import plate as P
from flapjax.wing import Layer, StrainGauge, Wing


def _plate(a=0.1, b=0.1, t=0.5e-3, nu=0.3, **kw):
    return Wing(span=a, chord=b, thickness=t, youngs_modulus=70e9, density=2700.0,
                poisson_ratio=nu, **kw)


@pytest.mark.slow  # 2.5-5 s of compilation; the default suite keeps the modes test below
def test_rigid_motions_have_no_strain_energy():
    """The DOF convention [u, v, w, rx, ry, rz] with rx = dw/dy, ry = -dw/dx: rigid rotations
    about x, y and z and rigid translations are in the null space of the unsupported K."""
    wing = _plate(b=0.06, leading_edge=0.01)

    def matrices(w):
        mesh, K, M, free = plate_matrices(w, 3, 2)
        return mesh.nodes, K, M, free

    nodes, K, M, free = jax.jit(matrices)(wing)
    free = np.asarray(free)
    x, y = np.asarray(nodes).T
    n = len(x)
    fields = []
    for comp in range(3):  # translations
        d = np.zeros((n, 6))
        d[:, comp] = 1.0
        fields.append(d)
    d = np.zeros((n, 6))
    d[:, 2], d[:, 3] = y, 1.0  # rotation about x: w = y, rx = 1
    fields.append(d)
    d = np.zeros((n, 6))
    d[:, 2], d[:, 4] = -x, 1.0  # rotation about y: w = -x, ry = 1
    fields.append(d)
    d = np.zeros((n, 6))
    d[:, 0], d[:, 1], d[:, 5] = -y, x, 1.0  # rotation about z
    fields.append(d)
    scale = float(jnp.max(jnp.abs(K)))
    for d in fields:
        assert float(jnp.max(jnp.abs(K @ jnp.asarray(d.ravel())))) < 1e-9 * scale
    # a bending field is not rigid: w = x^2/2 with ry = -x has energy
    d = np.zeros((n, 6))
    d[:, 2], d[:, 4] = x**2 / 2, -x
    assert float(d.ravel() @ np.asarray(K) @ d.ravel()) > 0
    # the mass of the rigid z translation is the plate's mass
    e = np.zeros((n, 6))
    e[:, 2] = 1.0
    mass = 2700.0 * 0.1 * 0.06 * 0.5e-3
    assert float(e.ravel() @ np.asarray(M) @ e.ravel()) == pytest.approx(mass, rel=1e-12)
    assert free.sum() == 5 * n - 5 * 3  # rz removed everywhere, the 3 root nodes clamped


def test_modes_mass_orthonormal_and_mass_integrals_match_the_quadrature():
    """M-orthonormality ($\\sum_i B_{kj,ii} = v_k^T M v_j = \\delta_{kj}$) and the mass moments
    from the FE mass matrix against the area quadrature of the shapes (exact for the bilinear
    fields of a uniform plate: rho t times a degree-2 polynomial per element)."""
    wing = _plate(b=0.06, t=1e-3, gauges=(StrainGauge(name="g", y=0.04, length=0.01,
                                                        x=0.01),))
    m = plate_modes(wing, 5, elements=4, chord_elements=3)
    B = np.asarray(m.mass_coupling)
    gram = np.einsum("kjii->kj", B)
    np.testing.assert_allclose(gram, np.eye(5), atol=1e-10)
    mu = 2700.0 * 1e-3
    a, x, y = (np.asarray(v) for v in (m.area, m.x, m.y))
    W = np.asarray(m.shape)
    np.testing.assert_allclose(m.mass_moment_0, mu * W @ a, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(m.mass_moment_x, mu * W @ (a * x), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(m.mass_moment_y, mu * W @ (a * y), rtol=1e-9, atol=1e-12)
    UV = np.asarray(m.inplane_shape)
    np.testing.assert_allclose(m.inplane_moment[:, :, 0], mu * UV @ a, atol=1e-9)
    # the area quadrature covers the planform; the chord line passes through W at the edges
    assert float(np.sum(a)) == pytest.approx(0.1 * 0.06, rel=1e-12)
    assert m.gauge_strain.shape == (1, 5)
    assert m.character[0] == "bending" and m.character[1] == "torsion"
    assert float(m.tip_shape[0]) > 0


@pytest.mark.slow
def test_cantilever_square_plate_against_barton():
    """First five frequency parameters of the cantilevered square plate, nu = 0.3:
    3.492, 8.525, 21.43, 27.33, 31.11 (Barton 1951, J. Appl. Mech. 18:129, as tabulated in
    Leissa, Vibration of Plates, NASA SP-160 (1969), table 4.50; also NAFEMS/Abaqus benchmark
    verification), with f = lambda^2 / (2 pi a^2) sqrt(D / (rho t)). Tolerance 1 % (issue 12).

    Mesh convergence (measured, MITC4 + QM6, consistent mass; 4 x 4, 8 x 8, 16 x 16 meshes):
    lambda_1 = 3.5028, 3.4804, 3.4736 and lambda_5 = 35.03, 31.95, 31.20, i.e. successive
    differences falling 3.3x and 4.1x per halving of h: order h^1.7 and h^2.0, Richardson
    limits 3.4706 and 30.95, 0.6 % and 0.5 % below Barton's Ritz values (upper bounds). The
    16 x 16 errors against Barton: -0.53, -0.09, +0.21, +0.13, +0.28 %."""
    a, t, E, rho, nu = 0.1, 0.5e-3, 70e9, 2700.0, 0.3
    m = plate_modes(_plate(a, a, t, nu), 5, elements=16, chord_elements=16)
    lam = np.asarray(m.natural_frequency) * a**2 / np.sqrt(E * t**2 / (12 * rho * (1 - nu**2)))
    barton = np.array([3.492, 8.525, 21.43, 27.33, 31.11])
    np.testing.assert_allclose(lam, barton, rtol=0.01)


@pytest.mark.slow
def test_narrow_plate_bending_and_torsion_against_the_beam():
    """Aspect ratio 10, t/c = 0.005: first bending and first torsion frequencies within 1 % of
    the beam FE with `torsion="plate"` (Kirchhoff twist energy with the warping restrained at the
    clamp, as the plate's clamped root does). The plate is 0.7 % stiffer in bending with
    nu = 0.3 (the clamp also stops the anticlastic curvature over about a chord, which the beam's
    E c t^3/12 leaves free; the gap halves at aspect ratio 20); with nu = 0 it is within 0.1 %."""
    L, c = 0.2, 0.02
    for nu, tol in ((0.3, 0.01), (0.0, 0.001)):
        wing = Wing(span=L, chord=c, thickness=0.005 * c, youngs_modulus=3e9, density=1200.0,
                    poisson_ratio=nu)
        p = plate_modes(wing, 4, elements=40, chord_elements=4)
        b = beam_modes(wing, 4, elements=60, torsion="plate")
        fp, fb = np.asarray(p.natural_frequency), np.asarray(b.natural_frequency)
        assert p.character[0] == "bending" and b.character[0] == "bending"
        ip, ib = p.character.index("torsion"), b.character.index("torsion")
        assert fp[0] == pytest.approx(fb[0], rel=tol)
        assert fp[ip] == pytest.approx(fb[ib], rel=0.01)


@pytest.mark.slow
def test_inplane_strip_against_euler_bernoulli():
    """Cantilevered strip, aspect ratio 20: the first in-plane bending mode within 1 % of
    Euler-Bernoulli, f = 1.8751^2 / (2 pi L^2) sqrt(E I / mu), I = t c^3/12, mu = rho t c.
    Shear deformation (Timoshenko) lowers it by about 3 E I / (kappa G A L^2) / 2 = 0.1 % here
    (the tip-load shear/bending compliance ratio; below the 0.3 % the tolerance allows for it)."""
    L, c, t, E, rho = 0.4, 0.02, 1e-4, 3e9, 1200.0
    wing = Wing(span=L, chord=c, thickness=t, youngs_modulus=E, density=rho)
    m = plate_modes(wing, 12, elements=60, chord_elements=4)
    assert "in-plane" in m.character
    k = m.character.index("in-plane")
    f_eb = 1.8751**2 / (2 * np.pi * L**2) * np.sqrt(E * t * c**3 / 12 / (rho * t * c))
    assert float(m.natural_frequency[k]) / (2 * np.pi) == pytest.approx(f_eb, rel=0.01)


@pytest.mark.slow
def test_offset_layer_equals_a_thicker_plate():
    """A top layer of the plate's own material over the whole planform is a plate of thickness
    t + h whose mid-plane is offset by h/2 from the reference plane: with the membrane-bending
    coupling B and the mass offset m_1 the frequencies equal those of the thick plate (without
    B the offset layer would be too stiff by the parallel-axis term. The rotary inertia enters
    the Guyan-condensed rotations to first order only, differently for the two reference planes:
    1e-6 apart in the 6th mode.)"""
    t, h = 1e-3, 0.5e-3
    layer = Layer(name="skin", thickness=h, youngs_modulus=70e9, density=2700.0,
                  poisson_ratio=0.3, side="top")
    thin = _plate(0.1, 0.04, t, layers=(layer,))
    thick = _plate(0.1, 0.04, t + h)
    f1 = np.asarray(plate_modes(thin, 6, elements=8, chord_elements=3).natural_frequency)
    f2 = np.asarray(plate_modes(thick, 6, elements=8, chord_elements=3).natural_frequency)
    np.testing.assert_allclose(f1, f2, rtol=1e-5)


def _station_wing(th):
    return Wing(span=0.1, chord=0.03, thickness=th, youngs_modulus=4e9, density=1400.0,
                stations=[0.0, 0.5, 1.0],
                gauges=(StrainGauge(name="g", y=0.02, length=0.01, x=0.005, angle=0.3),))


def _f1_and_strain(th):
    m = plate_modes(_station_wing(th), 3, elements=6, chord_elements=3)
    return jnp.stack([m.natural_frequency[0], m.gauge_strain[0, 0]])


@pytest.mark.slow
def test_gradients_match_central_differences_and_vmap_equals_a_loop():
    th = jnp.array([1.0e-3, 0.8e-3, 0.6e-3])
    J = np.asarray(jax.jacrev(_f1_and_strain)(th))
    h = 1e-4 * np.asarray(th)
    fd = np.stack([(np.asarray(_f1_and_strain(th.at[i].add(h[i])))
                    - np.asarray(_f1_and_strain(th.at[i].add(-h[i])))) / (2 * h[i])
                   for i in range(3)], -1)
    for row_ad, row_fd in zip(J, fd, strict=True):  # f1, then the gauge's modal strain
        np.testing.assert_allclose(row_ad, row_fd, rtol=1e-5, atol=1e-5 * np.abs(row_fd).max())
    batch = th[None] * jnp.array([[1.0], [1.2], [0.9]])
    v = np.asarray(jax.vmap(_f1_and_strain)(batch))
    loop = np.stack([np.asarray(_f1_and_strain(b)) for b in batch])
    np.testing.assert_allclose(v, loop, rtol=1e-9)  # batched LAPACK: 2e-10 apart


@pytest.mark.slow
def test_gauge_strain_of_a_narrow_plate_matches_the_beam():
    """Spanwise gauge at mid-span on the chord centre of a narrow plate: the first bending
    mode's modal strain within 2 % of the beam's -(z_g) w'' (same mass normalisation and sign
    convention)."""
    g = StrainGauge(name="g", y=0.1, length=0.01)
    wing = Wing(span=0.2, chord=0.02, thickness=2e-4, youngs_modulus=3e9, density=1200.0,
                poisson_ratio=0.0, gauges=(g,))
    p = plate_modes(wing, 1, elements=40, chord_elements=4)
    b = beam_modes(wing, 1, elements=40)
    assert float(p.gauge_strain[0, 0]) == pytest.approx(float(b.gauge_strain[0, 0]), rel=0.02)


@pytest.mark.slow
def test_config_source_plate_builds_modes():
    cfg = resonant_wing_config(2)
    cfg["modes"] = {"source": "plate", "count": 2, "elements": 4, "chord_elements": 2}
    m = build_modes(validate(cfg))
    assert m.count == 2 and m.inplane_shape is not None


@pytest.mark.parametrize("bad, key", [({"chord_elements": 0}, "modes.chord_elements"),
                                      ({"chord_elements": 2.5}, "modes.chord_elements"),
                                      ({"elements": 200, "chord_elements": 100}, "modes.elements")])
def test_config_plate_mesh_errors_name_the_key(bad, key):
    cfg = copy.deepcopy(resonant_wing_config(2))
    cfg["modes"] = {"source": "plate", "count": 2, **bad}
    with pytest.raises(InputError, match=key):
        validate(cfg)


def test_plate_modes_input_errors():
    wing = _plate()
    with pytest.raises(InputError, match="modes.chord_elements"):
        plate_modes(wing, 1, elements=2, chord_elements=0)
    with pytest.raises(InputError, match="modes.root"):
        plate_modes(wing, 1, elements=2, chord_elements=2, root="pinned")


@pytest.mark.slow
def test_narrow_plate_outputs_match_the_beam():
    """Off-centre chord (x in [-7, 13] mm), nu = 0: tip W at x = 0, tip twist and the three
    mass moments of the first bending and first torsion modes within 0.5 % of the beam FE
    (same mass normalisation and sign convention: W of the tip's leading edge > 0)."""
    w = Wing(span=0.2, chord=0.02, thickness=1e-4, youngs_modulus=3e9, density=1200.0,
             poisson_ratio=0.0, leading_edge=0.013)
    p = plate_modes(w, 4, elements=40, chord_elements=4)
    b = beam_modes(w, 4, elements=60, torsion="plate")
    assert p.character == b.character == ("bending", "bending", "bending", "torsion")
    for key in ("tip_shape", "mass_moment_0", "mass_moment_x", "mass_moment_y"):
        assert float(getattr(p, key)[0]) == pytest.approx(float(getattr(b, key)[0]), rel=5e-3)
    for key in ("tip_shape", "tip_twist", "mass_moment_x"):
        assert float(getattr(p, key)[3]) == pytest.approx(float(getattr(b, key)[3]), rel=5e-3)


@pytest.mark.slow
def test_angled_gauges_match_the_beam_in_bending_and_torsion():
    """Gauges at an angle to the span, on either side: modal strain of the first three bending
    modes and the first torsion mode within 2 % of the beam FE (`torsion="plate"`, whose gauge
    reads cos^2 b eps_yy + sin b cos b gamma_xy with gamma_xy = -2 z theta'), i.e. the plate's
    in-plane shear strain -2 z W_xy and the gauge angle convention (from the span towards +x)
    agree. Gauge a's third bending mode sits near a node of the curvature and is left out."""
    g = (StrainGauge(name="a", y=0.1, length=0.01, x=0.004, angle=np.pi / 4),
         StrainGauge(name="b", y=0.05, length=0.01, x=-0.005, angle=-0.5, side="bottom"))
    w = Wing(span=0.2, chord=0.02, thickness=1e-4, youngs_modulus=3e9, density=1200.0,
             poisson_ratio=0.0, gauges=g)
    p = plate_modes(w, 4, elements=40, chord_elements=4)
    b = beam_modes(w, 4, elements=40, torsion="plate")
    assert p.character == b.character == ("bending", "bending", "bending", "torsion")
    ps, bs = np.asarray(p.gauge_strain), np.asarray(b.gauge_strain)
    np.testing.assert_allclose(ps[0, [0, 1, 3]], bs[0, [0, 1, 3]], rtol=0.02)
    np.testing.assert_allclose(ps[1], bs[1], rtol=0.02)


def test_eigen_derivative_equals_the_chain_rule_and_its_transpose():
    """`plate._solve`'s own derivative (the generalised eigenproblem's, `_solve_jvp`) against
    the chain rule through the Cholesky factors and triangular inverses of its primal
    (`_solve_parts`), along the tangent of (K, M) that a thickness change makes; and reverse mode
    (the transposed rule) against the forward rule: <V-bar, J t> = <J^T V-bar, t>."""
    wing = _station_wing(jnp.array([1.0e-3, 0.8e-3, 0.6e-3]))
    s, eta = P.mesh_lines(wing, 4, 2)

    kept = []

    def km(th):
        _, K, M, free, _ = P._matrices(_station_wing(th), s, eta, None, "clamped")
        kept.append(free)  # numpy, made while tracing
        return K, M

    th = jnp.array([1.0e-3, 0.8e-3, 0.6e-3])
    dth = jnp.array([1.0e-4, -0.5e-4, 0.3e-4])
    (K, M), (dK, dM) = jax.jit(lambda a, b: jax.jvp(km, (a,), (b,)))(th, dth)
    free = kept[0]
    count = 3

    def chain(K, M):
        lam, Phi, X, _ = P._solve_parts(K, M, free)
        return lam[:count], P._full(Phi[:, :count], X, free)

    own = lambda K, M: P._solve(K, M, free, count)
    jvp = jax.jit(lambda f, *a: jax.jvp(f, a[:2], a[2:]), static_argnums=0)
    (l1, V1), (dl1, dV1) = jvp(own, K, M, dK, dM)
    (l2, V2), (dl2, dV2) = jvp(chain, K, M, dK, dM)
    np.testing.assert_allclose(l1, l2, rtol=1e-13)
    np.testing.assert_allclose(dl1, dl2, rtol=1e-8)
    np.testing.assert_allclose(dV1, dV2, rtol=0, atol=1e-7 * float(jnp.abs(dV2).max()))
    # reverse mode is the transposed rule
    lbar, Vbar = jnp.array([1.0, -0.3, 0.2]), jnp.sin(jnp.arange(V1.size).reshape(V1.shape))
    Kbar, Mbar = jax.jit(lambda K, M, ct: jax.vjp(own, K, M)[1](ct))(K, M, (lbar, Vbar))
    lhs = float(lbar @ dl1 + jnp.sum(Vbar * dV1))
    rhs = float(jnp.sum(Kbar * dK) + jnp.sum(Mbar * dM))
    assert rhs == pytest.approx(lhs, rel=1e-10)


def _two_node_problem(lams, rng):
    """K, M in `plate._solve`'s layout (two nodes: translations t, rotations r) with the
    generalised eigenvalues `lams` on t; r stiff and light."""
    t, r = np.r_[0:3, 6:9], np.r_[3:6, 9:12]
    Mtt = np.eye(6) + 0.2 * (lambda a: a @ a.T)(rng.standard_normal((6, 6)))
    L = np.linalg.cholesky(Mtt)
    Q, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    K, M = np.zeros((12, 12)), np.zeros((12, 12))
    K[np.ix_(t, t)], M[np.ix_(t, t)] = L @ Q @ np.diag(lams) @ Q.T @ L.T, Mtt
    K[np.ix_(r, r)], M[np.ix_(r, r)] = 1e3 * np.eye(6), 1e-3 * np.eye(6)
    sym = lambda a: 0.5 * (a + a.T)  # noqa: E731
    dK, dM = sym(rng.standard_normal((12, 12))), sym(rng.standard_normal((12, 12))) * 0.1
    return K, M, dK, dM


def _solve_and_tangent(K, M, dK, dM, count):
    free = np.ones(12, bool)
    solve = jax.jit(lambda K, M: P._solve(K, M, free, count))
    jvp = jax.jit(lambda *a: jax.jvp(lambda K, M: P._solve(K, M, free, count), a[:2], a[2:]))
    return solve, jvp(K, M, dK, dM)


def test_eigen_derivative_of_a_degenerate_pair_keeps_the_basis_orthonormal():
    """A generalised problem with an exactly repeated eigenvalue (1, 2, 2, 5, 7, 9), t and r
    coupled through K and M: along a random symmetric (dK, dM) the kept modes stay
    M-orthonormal to first order, and the cluster's projector V_c V_c^T and eigenvalue sum
    (basis-invariant) match central differences."""
    K, M, dK, dM = _two_node_problem([1.0, 2.0, 2.0, 5.0, 7.0, 9.0], np.random.default_rng(3))
    solve, ((lam, V), (dlam, dV)) = _solve_and_tangent(K, M, dK, dM, 4)
    np.testing.assert_allclose(lam, [1.0, 2.0, 2.0, 5.0], rtol=1e-10)
    dorth = dV.T @ M @ V + V.T @ dM @ V + V.T @ M @ dV
    np.testing.assert_allclose(dorth, 0.0, atol=1e-10)

    def invariants(K, M):
        lam, V = solve(K, M)
        return np.asarray(V[:, 1:3] @ V[:, 1:3].T), float(lam[1] + lam[2])

    h = 1e-5
    (Pp, sp), (Pm, sm) = invariants(K + h * dK, M + h * dM), invariants(K - h * dK, M - h * dM)
    dP = np.asarray(dV[:, 1:3] @ V[:, 1:3].T + V[:, 1:3] @ dV[:, 1:3].T)
    np.testing.assert_allclose(dP, (Pp - Pm) / (2 * h), atol=1e-6 * np.abs(dP).max())
    assert float(dlam[1] + dlam[2]) == pytest.approx((sp - sm) / (2 * h), rel=1e-7)


def test_eigen_derivative_of_close_modes_below_stiff_ones():
    """Distinct low modes (1, 1.001, 3) under stiff ones (1e6, 2e6, 3e6), as a film's panel
    modes sit under a membrane's: the degeneracy test is relative to the pair's own
    eigenvalues, so the 1e-3 gap keeps its terms (a threshold scaled by the spectrum's largest
    eigenvalue, 3e-3, dropped them and gave a wrong derivative). Mode 1's projector against
    central differences."""
    K, M, dK, dM = _two_node_problem([1.0, 1.001, 3.0, 1e6, 2e6, 3e6],
                                     np.random.default_rng(5))
    solve, ((lam, V), (dlam, dV)) = _solve_and_tangent(K, M, 1e-4 * dK, 1e-4 * dM, 3)
    # along the scaled tangent: 1e-5, inside the 1e-3 gap (truncation ~1e-4) and above the
    # eigen-solve's absolute noise, eps x 3e6 ~ 7e-10 (noise ~1e-4)
    h = 1e-1
    Pp, Pm = (np.asarray(solve(K + s * h * 1e-4 * dK, M + s * h * 1e-4 * dM)[1][:, :1])
              for s in (1, -1))
    fd = (Pp @ Pp.T - Pm @ Pm.T) / (2 * h)
    dP = np.asarray(dV[:, :1] @ V[:, :1].T + V[:, :1] @ dV[:, :1].T)
    np.testing.assert_allclose(dP, fd, atol=1e-3 * np.abs(fd).max())
