"""Leading-edge suction and the attached/separated blend (issue 17 item 2), on strip states
written here (no solve)."""

import jax.numpy as jnp
import numpy as np
import pytest

from flapjax.aero import (
    LeadingEdgeSuction,
    StripState,
    Translational,
    attached_fraction,
    dickinson_drag,
    dickinson_lift,
    finite_span_factor,
    lifting_line_efficiency,
)
from flapjax.config import published
from flapjax.config.build import build_aero
from flapjax.config.schema import validate
from flapjax.errors import InputError

RHO, C, U = 1.2, 0.02, 5.0


def strip(alpha, speed=U, sign=1.0):
    a = jnp.atleast_1d(jnp.asarray(alpha, dtype=float))
    vx, vz = sign * speed * jnp.cos(a), -speed * jnp.sin(a)
    one = jnp.ones_like(a)
    return StripState(vx=vx, vz=vz, speed=speed * one, alpha=a, pitch_rate=0 * one,
                      accel_mid=0 * one, chord=C * one, x_le=0.25 * C * one,
                      x_mid=-0.25 * C * one, axis_fraction=0.25 * one)


def test_attached_flow_has_no_drag_in_steady_2d_flow():
    """d'Alembert: below the stall the normal force's drag N sin(alpha) is cancelled by the
    suction S cos(alpha) (thin-airfoil theory, kappa = 1), and the lift is 2 pi alpha q c for
    small alpha."""
    a = np.deg2rad(np.array([0.5, 2.0, 5.0, 9.0]))
    s = strip(a)
    N = np.asarray(Translational(attached=True).normal_force(s, RHO)[0])  # along +z
    S = np.asarray(LeadingEdgeSuction().chordwise_force(s, RHO))  # along +x (leading edge)
    q = 0.5 * RHO * U**2
    # the air comes from +x and below: drag is along -x (inertial) in the plate's frame
    drag = -(N * np.sin(-a) + S * np.cos(-a))  # force components along the free stream
    lift = N * np.cos(a) + S * np.sin(a)  # normal to the free stream, (sin a, cos a)
    np.testing.assert_allclose(drag, 0.0, atol=1e-12 * q * C)
    np.testing.assert_allclose(N[:1] / (q * C), 2 * np.pi * np.sin(a[:1]) * np.cos(a[:1]),
                               rtol=1e-12)
    assert np.all(lift > 0) and np.all(S > 0)


def test_finite_span_induced_drag_is_the_trefftz_plane_value():
    """A finite wing (Helmbold's slope for aspect ratio A = 5) in steady attached flow: the
    resultant of the normal force and the suction is tilted back by the induced angle
    alpha_i = C_N/(pi A) exactly (D/L = tan alpha_i), and the drag is the elliptic-loading
    induced drag C_D = C_L^2/(pi A) (Anderson, Fundamentals of Aerodynamics, eq. 5.62) at
    small angles, where C_N and C_L agree to O(alpha^2)."""
    A = 5.0
    k = finite_span_factor(A)
    a = np.deg2rad(np.array([0.5, 2.0, 5.0, 9.0]))
    s = strip(a)
    N = np.asarray(Translational(attached=True, span_factor=k).normal_force(s, RHO)[0])
    S = np.asarray(LeadingEdgeSuction(span_factor=k).chordwise_force(s, RHO))
    q = 0.5 * RHO * U**2
    drag = -(N * np.sin(-a) + S * np.cos(-a))
    lift = N * np.cos(a) + S * np.sin(a)
    np.testing.assert_allclose(N / (q * C), 2 * np.pi * k * np.sin(a) * np.cos(a), rtol=1e-12)
    np.testing.assert_allclose(drag / lift, np.tan(N / (q * C) / (np.pi * A)), rtol=1e-10)
    # a non-elliptic loading (span efficiency e): alpha_i = C_N / (pi e A)
    S9 = np.asarray(LeadingEdgeSuction(span_factor=k, span_efficiency=0.9).chordwise_force(
        s, RHO))
    drag9 = -(N * np.sin(-a) + S9 * np.cos(-a))
    lift9 = N * np.cos(a) + S9 * np.sin(a)
    np.testing.assert_allclose(drag9 / lift9, np.tan(N / (q * C) / (np.pi * 0.9 * A)),
                               rtol=1e-10)
    cl = lift / (q * C)
    np.testing.assert_allclose(drag[:2] / (q * C), cl[:2] ** 2 / (np.pi * A), rtol=2e-3)
    assert 4 * k / (1 - k * k) == pytest.approx(A, rel=1e-12)  # Helmbold's formula inverted


def horseshoe_efficiency(half_span, chord, panels=800):
    """Span efficiency of a planar wing from a discrete lifting line written here: `panels`
    horseshoe vortices (bound segment on the quarter-chord line, trailing legs to infinity),
    the downwash of the trailing legs at each panel centre (Biot-Savart, semi-infinite
    lines), Gamma from the section law Gamma = pi V c (alpha - w/V), and the induced drag in
    the lifting line, D = rho sum Gamma_i w_i dy_i (Kutta-Joukowski on the downwash; half the
    Trefftz plane's), L = rho V sum Gamma_i dy_i: e = C_L^2 / (pi A C_D)."""
    yb = np.linspace(-half_span, half_span, panels + 1)  # trailing-leg stations
    yc = 0.5 * (yb[1:] + yb[:-1])
    dy = np.diff(yb)
    c = chord(np.abs(yc))
    # downwash (positive down) at yc from unit Gamma_j: legs at yb[j] (+) and yb[j+1] (-)
    W = (1 / (4 * np.pi)) * (1 / (yc[:, None] - yb[None, 1:]) - 1 / (yc[:, None] - yb[None, :-1]))
    W = -W  # sign so that a positive-lift Gamma induces a positive downwash
    V, alpha, rho = 1.0, 0.05, 1.0
    G = np.linalg.solve(np.eye(panels) + np.pi * c[:, None] * W, np.pi * V * c * alpha)
    w = W @ G
    q, S = 0.5 * rho * V**2, np.sum(c * dy)
    cl = rho * V * np.sum(G * dy) / (q * S)
    cd = rho * np.sum(G * w * dy) / (q * S)
    return cl**2 / (np.pi * (2 * half_span) ** 2 / S * cd)


def test_lifting_line_efficiency_against_a_horseshoe_vortex_lattice():
    """Glauert's method (`lifting_line_efficiency`) against the discrete lifting line above:
    an elliptic planform is the ideal loading (e = 1), a rectangular wing of aspect ratio 5
    (the validation plate pair) and a tapered one lie below it, within 0.3 % (the discrete
    line converges as 1/panels: 0.12 % at 800)."""
    ys = np.linspace(0, 1, 4001)
    ell = lifting_line_efficiency(ys, 0.2 * np.sqrt(1 - ys**2), 1.0)
    assert ell == pytest.approx(1.0, abs=1e-6)
    rect = lifting_line_efficiency([0.0, 0.05], [0.02, 0.02], 0.05)
    ref = horseshoe_efficiency(0.05, lambda y: 0.02 + 0 * y)
    assert rect == pytest.approx(ref, rel=3e-3) and rect < 0.99
    taper = lifting_line_efficiency([0.0, 0.05], [0.025, 0.01], 0.05)
    ref_t = horseshoe_efficiency(0.05, lambda y: 0.025 - 0.3 * y)
    assert taper == pytest.approx(ref_t, rel=3e-3) and rect < taper


@pytest.mark.slow
def test_blend_goes_to_the_separated_force_and_is_smooth():
    a = np.deg2rad(np.array([35.0, 60.0]))
    s = strip(a)
    N = np.asarray(Translational(attached=True).normal_force(s, RHO)[0])
    cn = np.hypot(dickinson_lift(a), dickinson_drag(a))
    np.testing.assert_allclose(N, 0.5 * RHO * C * U**2 * cn, rtol=1e-12)
    assert np.all(np.asarray(LeadingEdgeSuction().chordwise_force(s, RHO)) == 0)
    f = np.asarray(attached_fraction(jnp.deg2rad(jnp.linspace(0, 90, 901)), np.deg2rad(20.0),
                                     np.deg2rad(10.0)))
    assert f[0] == 1 and f[-1] == 0 and np.all(np.diff(f) <= 0)
    # C1 smoothstep: largest slope 1.5 / (2 x 10 deg), i.e. 0.0075 per 0.1 deg, no jump
    assert np.max(np.abs(np.diff(f))) < 0.008
    # no jump at zero normal velocity: the force is odd and continuous in v_z
    up, down = strip(1e-6), strip(-1e-6)
    nu = float(Translational(attached=True).normal_force(up, RHO)[0][0])
    assert abs(nu) < 1e-5 * 0.5 * RHO * C * U**2
    assert float(Translational().normal_force(down, RHO)[0][0]) != 0  # eq. 1.9 as printed


def test_suction_follows_the_leading_edge_and_finite_span():
    s_fwd, s_back = strip(np.deg2rad(5.0)), strip(np.deg2rad(5.0), sign=-1.0)
    fwd = float(LeadingEdgeSuction().chordwise_force(s_fwd, RHO)[0])
    back = float(LeadingEdgeSuction().chordwise_force(s_back, RHO)[0])
    assert fwd > 0 and back == pytest.approx(-fwd)
    assert finite_span_factor(None) == 1.0
    assert finite_span_factor(5.0) == pytest.approx(5.0 / (2 + np.sqrt(29.0)))
    assert finite_span_factor(1e6) == pytest.approx(1.0, rel=1e-5)


def test_config_terms_and_errors():
    cfg = published.schwab2019_config()
    cfg["aero"] = {"model": "quasi-steady", "density": 1.2, "circulation_lag": True,
                   "terms": ["translational", "rotational", "added-mass", "suction"],
                   "aspect_ratio": 5.0}
    aero = build_aero(validate(cfg))
    assert aero.circulation_lag and aero.terms[0].attached
    assert aero.terms[0].span_factor == pytest.approx(finite_span_factor(5.0))
    assert aero.terms[-1].span_efficiency == 1.0
    for bad in (0.0, 1.5):
        with pytest.raises(InputError, match="aero.span_efficiency"):
            validate(dict(cfg, aero=dict(cfg["aero"], span_efficiency=bad)))
    cfg["aero"]["span_efficiency"] = 0.95
    assert build_aero(validate(cfg)).terms[-1].span_efficiency == 0.95
    del cfg["aero"]["span_efficiency"]
    cfg["aero"]["terms"] = ["suction"]
    with pytest.raises(InputError, match="list both"):
        validate(cfg)
    cfg["aero"]["terms"] = ["translational", "suction"]
    cfg["aero"]["stall_width_deg"] = 0.0
    with pytest.raises(InputError, match="stall_angle_deg"):
        validate(cfg)
