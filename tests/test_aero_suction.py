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
    lift = N * np.cos(a) + S * np.sin(-a)  # normal to the free stream
    np.testing.assert_allclose(drag, 0.0, atol=1e-12 * q * C)
    np.testing.assert_allclose(N[:1] / (q * C), 2 * np.pi * np.sin(a[:1]) * np.cos(a[:1]),
                               rtol=1e-12)
    assert np.all(lift > 0) and np.all(S > 0)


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
    cfg["aero"]["terms"] = ["suction"]
    with pytest.raises(InputError, match="list both"):
        validate(cfg)
    cfg["aero"]["terms"] = ["translational", "suction"]
    cfg["aero"]["stall_width_deg"] = 0.0
    with pytest.raises(InputError, match="stall_angle_deg"):
        validate(cfg)
