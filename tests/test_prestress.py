"""Geometric (stress) stiffness of plate modes (`flapjax.modes.prestress`, issue 12).

References written here, independent of the code:

- K_G energy of a bilinear w field under uniform resultants: for w = p x + q y + r x y on a
  rectangle, w_x = p + r y and w_y = q + r x, and
  d^T K_G d = int Nxx w_x^2 + Nyy w_y^2 + 2 Nxy w_x w_y dA (polynomials integrated in closed
  form over the rectangle).
- Spanwise centrifugal tension of a free-edged strip clamped at the root: a_y = y gives the
  body force -rho y, N_yy(y) = -rho t (R_t^2 - y^2) / 2 (equilibrium of the outboard part).
- Southwell's coefficient of the first flap mode of a uniform cantilever strip rotating about
  an axis at the root offset R0: the Rayleigh quotient
  K = int (R_t^2 - y^2)/2 phi'^2 dy / int phi^2 dy with the closed-form cantilever mode
  (1.193 at R0 = 0).
- `periodic_linear` against the closed-form steady response of a damped oscillator and against
  shooting with scipy for a Mathieu-type (time-varying) equation.
"""

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flapjax.modes.plate import NDOF, PlateMesh
from flapjax.modes.prestress import (
    PrestressedSystem,
    coefficients,
    geometric_stiffness,
    periodic_linear,
    plate_prestress,
)
from flapjax.wing import Wing

SPAN, CHORD, T, RHO, R0 = 0.2, 0.02, 0.5e-3, 1200.0, 0.05


def _strip():
    return Wing(span=SPAN, chord=CHORD, thickness=T, youngs_modulus=3e9, density=RHO,
                poisson_ratio=0.3, root_offset=R0)


@pytest.fixture(scope="module")
def strip():
    return plate_prestress(_strip(), 2, elements=16, chord_elements=2)


def _rect_mesh(rows=3, cols=2):
    """A rectangular `PlateMesh` (x from 0.01 down to -0.01, y from 0.01 to 0.05), built by hand
    in the plate's node and quad convention (counter-clockwise quads, x falling with j)."""
    s, eta = np.linspace(0, 1, rows + 1), np.linspace(0, 1, cols + 1)
    x = 0.01 - 0.02 * eta
    y = 0.01 + 0.04 * s
    X, Y = np.meshgrid(x, y)  # (rows + 1, cols + 1)
    n = lambda a, b: a * (cols + 1) + b  # noqa: E731
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    quads = np.stack([n(i, j + 1), n(i, j), n(i + 1, j), n(i + 1, j + 1)], -1).reshape(-1, 4)
    return PlateMesh(nodes=jnp.asarray(np.stack([X.ravel(), Y.ravel()], -1)), quads=quads,
                     root=np.arange(cols + 1), s=s, eta=eta, plate_nodes=X.size)


def test_geometric_stiffness_energy_closed_form():
    mesh = _rect_mesh()
    nodes = np.asarray(mesh.nodes)
    x, y = nodes[:, 0], nodes[:, 1]
    nxx, nyy, nxy = 3.0, 5.0, -1.5
    E = len(mesh.quads)
    N = jnp.broadcast_to(jnp.array([nxx, nyy, nxy]), (E, 4, 3))
    KG = np.asarray(geometric_stiffness(mesh, N))
    p, q, r = 0.3, -0.7, 11.0
    d = np.zeros(NDOF * len(x))
    d[2::NDOF] = p * x + q * y + r * x * y
    x0, x1, y0, y1 = x.min(), x.max(), y.min(), y.max()

    def I(f):  # noqa: E743  int over the rectangle of x^a y^b
        a, b = f
        return ((x1 ** (a + 1) - x0 ** (a + 1)) / (a + 1)
                * (y1 ** (b + 1) - y0 ** (b + 1)) / (b + 1))

    # w_x^2 = p^2 + 2 p r y + r^2 y^2; w_y^2 = q^2 + 2 q r x + r^2 x^2
    # w_x w_y = p q + p r x + q r y + r^2 x y
    ex = p**2 * I((0, 0)) + 2 * p * r * I((0, 1)) + r**2 * I((0, 2))
    ey = q**2 * I((0, 0)) + 2 * q * r * I((1, 0)) + r**2 * I((2, 0))
    exy = p * q * I((0, 0)) + p * r * I((1, 0)) + q * r * I((0, 1)) + r**2 * I((1, 1))
    expected = nxx * ex + nyy * ey + 2 * nxy * exy
    assert d @ KG @ d == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(KG, KG.T, atol=1e-14 * np.max(np.abs(KG)))
    # only w DOFs are touched; zero resultants give zero
    mask = np.arange(len(d)) % NDOF != 2
    assert np.max(np.abs(KG[mask])) == 0.0
    assert np.max(np.abs(np.asarray(geometric_stiffness(mesh, 0 * N)))) == 0.0


@pytest.mark.slow
def test_centrifugal_tension_of_a_strip(strip):
    # field 5 (y on v): unit a_y = y -> body force -rho y: compression toward the root
    N = np.asarray(strip.N[5])  # (E, 4, 3)
    mesh = strip.mesh
    gy = np.asarray(jnp.einsum("pa,ea->ep", jnp.asarray(_n_gp()), mesh.nodes[mesh.quads][..., 1]))
    Rt = R0 + SPAN
    exact = -RHO * T * (Rt**2 - gy**2) / 2
    # element means (the bilinear v gives v_,y constant along the span within an element)
    fe, ex = N[..., 1].mean(1), exact.mean(1)
    away = gy.mean(1) > R0 + 0.25 * SPAN  # away from the clamp's Poisson constraint
    np.testing.assert_allclose(fe[away], ex[away], rtol=5e-3)
    assert np.max(np.abs(N[..., 0][away])) < 2e-2 * np.max(np.abs(exact))


def _n_gp():
    g = np.array([-1.0, 1.0]) / np.sqrt(3.0)
    gx, gy = np.meshgrid(g, g, indexing="ij")
    xi, eta = gx.ravel()[:, None], gy.ravel()[:, None]
    return 0.25 * (1 + xi * np.array([-1, 1, 1, -1])) * (1 + eta * np.array([-1, -1, 1, 1]))


def _southwell_beam(L, R0):
    bl = 1.8751040687119611
    sig = (np.cosh(bl) + np.cos(bl)) / (np.sinh(bl) + np.sin(bl))
    xi = np.linspace(0.0, 1.0, 4001)
    phi = np.cosh(bl * xi) - np.cos(bl * xi) - sig * (np.sinh(bl * xi) - np.sin(bl * xi))
    dphi = (bl * (np.sinh(bl * xi) + np.sin(bl * xi))
            - sig * bl * (np.cosh(bl * xi) - np.cos(bl * xi))) / L
    y = R0 + L * xi
    return (np.trapezoid(((R0 + L)**2 - y**2) / 2 * dphi**2, y) / np.trapezoid(phi**2, y))


@pytest.mark.slow
def test_southwell_coefficient_of_the_first_bending_mode(strip):
    assert _southwell_beam(1.0, 0.0) == pytest.approx(1.193, abs=1e-3)  # the classical value
    # flapping about x: s6 = -alpha'^2, so K = -K_G^{(5)}_00 (per unit alpha'^2)
    K = -float(strip.modal[5, 0, 0])
    assert K == pytest.approx(_southwell_beam(SPAN, R0), rel=1e-2)


def test_coefficients_formula():
    w, wd, a0 = np.array([0.3, -1.2, 2.1]), np.array([4.0, 0.5, -0.7]), np.array([1.0, 2.0, 3.0])
    s = np.asarray(coefficients(w, wd, a0))
    for x, y in ((0.01, 0.03), (-0.02, 0.05)):
        r = np.array([x, y, 0.0])
        a = a0 + np.cross(wd, r) + np.cross(w, np.cross(w, r))
        pred = np.array([s[0] + s[2] * x + s[3] * y, s[1] + s[4] * x + s[5] * y])
        np.testing.assert_allclose(pred, a[:2], rtol=1e-12)


@pytest.mark.slow
def test_periodic_linear_oscillator():
    w0, zeta, W, F = 7.0, 0.05, 3.0, 2.0
    vf = lambda t, z: jnp.array([z[1], -2 * zeta * w0 * z[1] - w0**2 * z[0]  # noqa: E731
                                 + F * jnp.cos(W * t)])
    freq, Z = periodic_linear(vf, 2, 2 * np.pi / W, 3)
    X = F / (w0**2 - W**2 + 2j * zeta * w0 * W)
    i = int(np.argmin(np.abs(freq - W / (2 * np.pi))))
    assert 2 * Z[i, 0] == pytest.approx(X, rel=1e-10)


@pytest.mark.slow
def test_periodic_linear_time_varying_against_shooting():
    def A(t):
        return np.array([[0.0, 1.0], [-(4.0 + 1.5 * np.cos(t)), -0.3]])

    def b(t):
        return np.array([0.0, np.sin(t) + 0.5 * np.cos(2 * t)])

    vf = lambda t, z: jnp.array([z[1], -(4.0 + 1.5 * jnp.cos(t)) * z[0] - 0.3 * z[1]  # noqa: E731
                                 + jnp.sin(t) + 0.5 * jnp.cos(2 * t)])
    freq, Z = periodic_linear(vf, 2, 2 * np.pi, 24)
    P = 2 * np.pi
    rhs = lambda t, y: np.concatenate([A(t) @ y[:2] + b(t),  # noqa: E731
                                       (A(t) @ y[2:].reshape(2, 2)).ravel()])
    sol = solve_ivp(rhs, (0, P), np.concatenate([np.zeros(2), np.eye(2).ravel()]),
                    rtol=1e-11, atol=1e-12)
    Phi, p = sol.y[2:, -1].reshape(2, 2), sol.y[:2, -1]
    z0 = np.linalg.solve(np.eye(2) - Phi, p)
    np.testing.assert_allclose(np.real(Z.sum(0)), z0, rtol=1e-7, atol=1e-9)
    # affine check: a nonlinear field is refused
    with pytest.raises(Exception, match="affine"):
        periodic_linear(lambda t, z: z**2, 2, 1.0, 2)


# ---- the Mohren plate (slow: one plate build, one prestress build) -------------------------

@pytest.fixture(scope="module")
def mohren():
    # local imports keep the default tests above free of the preset's build cost
    import dataclasses

    from flapjax.config import build_model
    from flapjax.config.build import build_kinematics, build_wing
    from flapjax.config.published import mohren2015_config
    from flapjax.modes.prestress import align_signs

    cfg = mohren2015_config("constant", "x", structure="plate")
    model = build_model(cfg)
    m = cfg["modes"]
    P = align_signs(plate_prestress(build_wing(cfg), m["count"], elements=m["elements"],
                                    chord_elements=m["chord_elements"], select=m["select"]),
                    model.modes)

    def with_rotation(rotation, sign=1.0):
        k = mohren2015_config(rotation, "x")["kinematics"]
        if rotation is not None:
            k["body_rotation"]["rate_hz"] *= sign
        return dataclasses.replace(model, kinematics=build_kinematics(k))

    return model, P, with_rotation


def _difference_at_ff(model, P, scale, f_f=10.0):
    """Left-right strain difference at f_f (complex, one-sided). With constant rotation and the
    exact kinematics the wing-axis loads repeat every 1/f_f (10 Hz, ch. 2.2), so the harmonic
    balance runs over one flapping period (checked in benchmarks/mohren_prestress.py)."""
    rs = model.reduced()
    n = model.modes.count
    sysm = PrestressedSystem(rs, P.modal, scale)
    freq, Z = periodic_linear(sysm.vector_field, 2 * n, 1.0 / f_f, 8)
    md = model.modes
    g = np.asarray(md.gauge_strain[md.gauge_index("left")]
                   - md.gauge_strain[md.gauge_index("right")])
    D = Z[:, :n] @ g
    return 2 * D[int(np.argmin(np.abs(freq - f_f)))]


@pytest.mark.slow
def test_mohren_x_stress_stiffening(mohren):
    """Stress stiffening gives axis X an f_f left-right difference that the linear model lacks;
    it flips with the rotation's direction and vanishes without rotation (the number itself is
    a measurement: printed, and reported in notes/benchmarks, not asserted)."""
    _, P, with_rotation = mohren
    plus, minus = with_rotation("constant"), with_rotation("constant", -1.0)
    d_lin = _difference_at_ff(plus, P, 0.0)
    d_pos, d_neg = _difference_at_ff(plus, P, 1.0), _difference_at_ff(minus, P, 1.0)
    d_none = _difference_at_ff(with_rotation(None), P, 1.0)
    print(f"\nMohren X, f_f left-right: linear {abs(d_lin):.3e}, prestressed {abs(d_pos):.3e} "
          "(Table 5.1 FE 7.30e-6)")
    assert abs(d_pos) > 100 * abs(d_lin)
    # odd in the rate: what stays is the linear model's own (rate-even) round-off-size f_f part
    assert abs(d_neg + d_pos) < 2 * abs(d_lin) + 1e-9 * abs(d_pos)
    assert abs(d_none) < 1e-4 * abs(d_pos)  # round-off of the symmetric plate's modes
