"""Quasi-steady strip-theory aerodynamics (`004_...txt` eqs. 1.8-1.14)."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from reference import psi
from scipy.integrate import quad

import flapjax as fj
from flapjax.aero import (
    AddedMass,
    Rotational,
    Translational,
    dickinson_drag,
    dickinson_lift,
    strip_state,
)
from flapjax.config import build_modes
from flapjax.kinematics import BodyRotation, Harmonic, StrokeDeviationPitch
from flapjax.presets import PRESETS

BETA1 = 1.875104068711961
RHO, C, L, M = 1.22, 0.02, 0.05, 0.21e-3


@pytest.fixture(scope="module")
def paper():
    return fj.presets.schwab2019("air")


def revolving(pitch, rate, pitch_rate=0.0):
    """A rigid wing pitched by `pitch` about its span, revolving about the wing-normal axis."""
    shape = Harmonic(amplitude=pitch_rate / (2 * np.pi * 10.0), offset=pitch)
    flap = StrokeDeviationPitch(frequency=10.0, stroke=Harmonic(0.0), pitch=shape)
    return BodyRotation(flapping=flap, axis=(0.0, 0.0, 1.0), rate=rate)


def test_coefficients_match_eqs_1_10_1_11():
    a = np.linspace(0, 90, 19)
    # 004_...txt eqs. 1.10-1.11 with alpha in degrees
    np.testing.assert_allclose(dickinson_lift(np.deg2rad(a)),
                               0.225 + 1.58 * np.sin(np.deg2rad(2.13 * a - 7.2)), rtol=1e-13)
    np.testing.assert_allclose(dickinson_drag(np.deg2rad(a)),
                               1.92 - 1.55 * np.cos(np.deg2rad(2.04 * a - 9.82)), rtol=1e-13)


@pytest.mark.parametrize("pitch_deg", [20.0, 45.0, 70.0])
def test_revolving_rigid_wing_matches_strip_integral(paper, pitch_deg):
    """Steady revolution at rate W, pitch a: every strip has U = W y and alpha = a, so
    F = 1/2 rho c C_N(a) W^2 (L^3/3) and Q_1 = int 1/2 rho c C_N W^2 y^2 phi_1 dy."""
    a, W = np.deg2rad(pitch_deg), 20.0
    mo = revolving(a, W).motion(jnp.asarray(0.0))
    qs = fj.QuasiSteady(density=RHO, terms=(Translational(),))
    zero = jnp.zeros(1)
    cn = float(np.hypot(dickinson_lift(a), dickinson_drag(a)))
    p = qs.pressure(paper.modes, mo, zero, zero)
    np.testing.assert_allclose(float(jnp.sum(paper.modes.area * p)),
                               0.5 * RHO * C * cn * W**2 * L**3 / 3, rtol=1e-12)
    q1 = quad(lambda y: 0.5 * RHO * C * cn * W**2 * y**2 * psi(y / L, BETA1) / np.sqrt(M), 0, L)
    np.testing.assert_allclose(float(qs.modal_force(paper.modes, mo, zero, zero)[0]), q1[0],
                               rtol=1e-10)


def test_rotational_force_closed_form(paper):
    """Pitching at rate r while revolving: F_rot = -pi (0.75 - x0) rho U c^2 r per strip
    (eqs. 1.13-1.14) with the pitch axis at mid-chord (x0 = 0.5, C_rot = 0.785)."""
    W, r = 20.0, 3.0
    mo = revolving(np.deg2rad(30), W, pitch_rate=r).motion(jnp.asarray(0.0))
    np.testing.assert_allclose(mo.omega[1], r, rtol=1e-12)
    qs = fj.QuasiSteady(density=RHO, terms=(Rotational(),))
    zero = jnp.zeros(1)
    F = float(jnp.sum(paper.modes.area * qs.pressure(paper.modes, mo, zero, zero)))
    np.testing.assert_allclose(F, -np.pi * 0.25 * RHO * C**2 * r * W * L**2 / 2, rtol=1e-10)


def test_added_mass_lowers_the_natural_frequency_as_measured(paper):
    """000_...txt Table 2: 30.23 Hz in vacuum, 29.06 Hz in air, "due to added mass". The
    strip added mass rho pi c^2/4 gives M_a = rho pi c^2/4 L/m for the mass-normalised mode."""
    qs = fj.QuasiSteady(density=RHO)
    Ma = float(qs.added_mass_matrix(paper.modes)[0, 0])
    np.testing.assert_allclose(Ma, RHO * np.pi * C**2 / 4 * L / M, rtol=1e-10)
    f_air = 30.23 / np.sqrt(1 + Ma)
    np.testing.assert_allclose(f_air, 29.06, rtol=0.01)  # 28.94 Hz


def test_translational_face_on_equals_exact_normal_drag(paper):
    """Single-axis flapping with no pitch: every strip is face-on (alpha = 90 deg), so the
    translational term is the exact normal drag with C = C_N(90 deg)."""
    cn90 = float(np.hypot(dickinson_lift(np.pi / 2), dickinson_drag(np.pi / 2)))
    qs = eqx.tree_at(lambda m: m.aero, paper, fj.QuasiSteady(density=RHO,
                                                              terms=(Translational(),)))
    nd = eqx.tree_at(lambda m: m.aero, paper, fj.NormalDrag(C=cn90, density=RHO,
                                                            linearised=False))
    a = fj.steady_state(qs).harmonics("gauge", (1, 3))
    b = fj.steady_state(nd).harmonics("gauge", (1, 3))
    np.testing.assert_allclose(a, b, rtol=1e-9)


@pytest.mark.slow
def test_quasisteady_steady_state_and_gradient(paper):
    model = eqx.tree_at(lambda m: m.aero, paper, fj.QuasiSteady(density=RHO))
    sol = fj.steady_state(model)
    assert int(sol.status) == 0 and int(sol.newton_steps) > 1

    def h3(rho):
        m = eqx.tree_at(lambda x: x.aero.density, model, rho)
        return fj.steady_state(m).harmonics("gauge", (3,))[0]

    g = float(jax.grad(h3)(jnp.asarray(RHO)))
    e = 1e-4
    fd = (float(h3(jnp.asarray(RHO + e))) - float(h3(jnp.asarray(RHO - e)))) / (2 * e)
    np.testing.assert_allclose(g, fd, rtol=1e-5)


def test_twist_enters_the_two_way_angle_of_attack():
    """A beam wing with a twist mode: the two-way strip state sees the elastic twist."""

    modes = build_modes(PRESETS["mohren2015-beam"]())
    k = list(modes.character).index("torsion")
    q = jnp.zeros(modes.count).at[k].set(1e-3)
    mo = revolving(np.deg2rad(30), 20.0).motion(jnp.asarray(0.0))
    one = strip_state(modes, mo, q, jnp.zeros(modes.count), two_way=False)
    two = strip_state(modes, mo, q, jnp.zeros(modes.count), two_way=True)
    assert float(jnp.max(jnp.abs(two.alpha - one.alpha))) > 1e-4
    with pytest.raises(fj.ConfigError, match="one-way"):
        fj.QuasiSteady(density=1.0, coupling="both")
    assert isinstance(fj.QuasiSteady(density=1.0).terms[2], AddedMass)
