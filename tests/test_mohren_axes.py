r"""What constant body rotation does to a flapping plate in a linear model (issue 12, Mohren).

Derivation (exact kinematics, `004_d85614fd45cd03be.txt` ch. 2: flapping $\alpha(t)$ about the
wing-frame x axis, the body turning at a constant rate $\Omega$ about a body axis $e_b$). The
wing frame's angular velocity in wing axes is $\omega = \alpha' e_x + \Omega R_x(\alpha)^T e_b$.
The rigid acceleration of the plate point $r_0 = (x, y, 0)$ is
$a = \dot\omega\times r_0 + \omega\times(\omega\times r_0)$, and the two parts of it that load
the plate antisymmetrically about the span axis (a left-right strain difference) are

- the twist load $\partial a_z/\partial x = -\dot\omega_y + \omega_z\omega_x$, and
- the in-plane (chordwise) shear load $\partial a_x/\partial y = -\dot\omega_z + \omega_x\omega_y$,
  which bends the plate in its plane (membrane strain of opposite signs at x = +-8 mm).

Thesis axis X (about the wing normal at mid-stroke, $e_b = e_z$; eq. 3.20 puts $\Omega_X$ in
the z slot): $\omega = (\alpha', \Omega\sin\alpha, \Omega\cos\alpha)$, so the twist load is
$-\Omega\alpha'\cos\alpha + \Omega\cos\alpha\,\alpha' = 0$ identically, and the shear load is
$2\Omega\alpha'\sin\alpha$, which for $\alpha = A\sin\theta$ holds only even harmonics of the
flapping ($\cos\theta\sin(A\sin\theta)$ has none at $f_f$). **A linear model with the exact
kinematics gives no left-right difference at f_f for X** (the thesis' analytic
4.15e-6 comes from holding $\Omega$ fixed in wing axes, `frame="wing"`, where the twist load is
$\Omega\alpha'$, at $f_f$).

Thesis axis Y (about the span at mid-stroke, $e_b = e_y$): $\omega = (\alpha', \Omega\cos\alpha,
-\Omega\sin\alpha)$, twist load $\Omega\alpha'\sin\alpha - \Omega\sin\alpha\,\alpha' = 0$, shear
load $2\Omega\alpha'\cos\alpha$ (the Coriolis acceleration of the flapping velocity): at $f_f$
its amplitude is $2\Omega A\omega_f\,[J_0(A) + J_2(A)]$ (from
$\cos(A\sin\theta) = J_0(A) + 2J_2(A)\cos 2\theta + \dots$). Only in-plane modes respond to it.

The tests evaluate both loads from flapjax's kinematics (the wing frame built by
`BodyRotation`, not the formulas above) and compare with the closed forms.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.special import jv

from flapjax.config import build_model
from flapjax.config.published import mohren2015_config

A = np.deg2rad(15.0)  # ch. 2.2
OMEGA_F = 2 * np.pi * 10.0
OMEGA_B = 2 * np.pi * 3.0
N = 1000


def _loads(axis, frame="inertial"):
    cfg = mohren2015_config("constant", axis=axis, frame=frame)
    cfg["modes"] = {"source": "cantilever", "count": 1}  # the loads need only the frame
    k = build_model(cfg).kinematics
    t = jnp.arange(N, dtype=jnp.float64) * float(k.period) / N
    mo = jax.jit(jax.vmap(lambda kk, tt: kk.motion(tt), in_axes=(None, 0)))(k, t)
    w, wd = np.asarray(mo.omega), np.asarray(mo.omega_dot)
    twist = -wd[:, 1] + w[:, 2] * w[:, 0]
    shear = -wd[:, 2] + w[:, 0] * w[:, 1]
    amp = lambda s, n: 2 * abs(np.fft.rfft(s)[n]) / N  # noqa: E731
    n_f = int(round(10.0 * float(k.period)))  # the f_f bin (the period is 1 s)
    return twist, shear, (lambda s, h=1: amp(s, h * n_f))


def test_axis_x_gives_no_first_harmonic():
    twist, shear, amp = _loads("x")
    scale = OMEGA_B * A * OMEGA_F
    assert np.max(np.abs(twist)) < 1e-12 * scale  # identically zero
    assert amp(shear) < 1e-12 * scale  # no f_f
    # the 2 f_f part of 2 Omega alpha' sin(alpha): 2 Omega A w_f * 2 J_1(A) cos^2 -> J_1 terms
    # cos(t) sin(A sin t) = J1(A) sin 2t + ..., amplitude 2 Omega A w_f (J1(A) + J3(A))
    expected = 2 * OMEGA_B * A * OMEGA_F * (jv(1, A) + jv(3, A))
    assert amp(shear, 2) == pytest.approx(expected, rel=1e-6)


def test_axis_y_in_plane_coriolis_at_flapping_frequency():
    twist, shear, amp = _loads("y")
    scale = OMEGA_B * A * OMEGA_F
    assert np.max(np.abs(twist)) < 1e-12 * scale
    expected = 2 * OMEGA_B * A * OMEGA_F * (jv(0, A) + jv(2, A))
    assert amp(shear) == pytest.approx(expected, rel=1e-6)
    assert amp(shear, 2) < 1e-12 * scale


def test_wing_frame_approximation_twists_at_flapping_frequency():
    """`frame="wing"` (the thesis' eq. 3.20): the twist load is Omega alpha', at f_f."""
    twist, _, amp = _loads("x", frame="wing")
    assert amp(twist) == pytest.approx(OMEGA_B * A * OMEGA_F, rel=1e-6)
