"""The circulation lag on the attached flow only, and the separation delay (issue 17): the
split of the translational blend on strip states written here, the states of the separation
lag, and (slow) their harmonic response in the periodic solve against the transfer function
of the two first-order lags written in the test."""

import dataclasses
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax.aero import QuasiSteady, StripState, Translational, _angle
from flapjax.config import published
from flapjax.config.build import build_aero
from flapjax.config.schema import validate
from flapjax.errors import InputError
from flapjax.modes import cantilever_modes
from flapjax.wing import Wing

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))
from theodorsen import CHORD, SPEED, plate_model  # noqa: E402

RHO, C = 1.2, 0.02
KAPPA = 0.7


def strip(vx, vz):
    vx, vz = jnp.asarray(vx, float), jnp.asarray(vz, float)
    one = jnp.ones_like(vx)
    return StripState(vx=vx, vz=vz, speed=jnp.sqrt(vx**2 + vz**2),
                      alpha=jnp.arctan2(jnp.abs(vz), jnp.abs(vx)), pitch_rate=0 * one,
                      accel_mid=0 * one, chord=C * one, x_le=0.25 * C * one,
                      x_mid=-0.25 * C * one, axis_fraction=0.25 * one)


def reference_split(vx, vz, vze):
    """Written out: the attached part f(alpha_e) kappa 2 pi sin cos at the effective flow,
    the separated part (1 - f(alpha_e)) sqrt(C_L^2 + C_D^2) of eqs. 1.10-1.11 (004_...txt,
    degrees inside) at the quasi-steady flow; f the smoothstep from 10 to 30 deg."""
    a = np.degrees(np.arctan2(np.abs(vz), np.abs(vx)))
    ae = np.degrees(np.arctan2(np.abs(vze), np.abs(vx)))
    x = np.clip((ae - 10.0) / 20.0, 0, 1)
    f = 1 - (3 * x**2 - 2 * x**3)
    cl = 0.225 + 1.58 * np.sin(np.radians(2.13 * a - 7.2))
    cd = 1.92 - 1.55 * np.cos(np.radians(2.04 * a - 9.82))
    sep = -np.sign(vz) * 0.5 * RHO * C * (vx**2 + vz**2) * np.hypot(cl, cd)
    att = (-np.sign(vze) * 0.5 * RHO * C * (vx**2 + vze**2) * KAPPA * 2 * np.pi
           * np.sin(np.radians(ae)) * np.cos(np.radians(ae)))
    return f * att, (1 - f) * sep


def test_blend_splits_attached_lagged_from_separated_quasi_steady():
    vx = np.array([5.0, 5.0, -4.0, 3.0, 2.0])
    vz = np.array([-0.5, -2.5, 1.0, 0.3, -3.0])   # quasi-steady
    vze = np.array([-0.3, -1.2, 0.4, -0.2, -1.0])  # effective (lagged); one sign flipped
    t = Translational(attached=True, span_factor=KAPPA)
    (fa, xa), (fs, xs) = t.strip_forces(strip(vx, vz), strip(vx, vze), RHO)
    ra, rs = reference_split(vx, vz, vze)
    np.testing.assert_allclose(np.asarray(fa), ra, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(np.asarray(fs), rs, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(np.asarray(xa), 0.0, atol=1e-15)  # the quarter chord
    # without the blend: eq. 1.9 at the quasi-steady flow alone, whatever the lag
    (f0, _), = Translational(span_factor=KAPPA).strip_forces(strip(vx, vz), strip(vx, vze), RHO)
    np.testing.assert_allclose(np.asarray(f0), np.asarray(
        Translational().normal_force(strip(vx, vz), RHO)[0]), rtol=1e-15)


def test_split_without_lag_is_the_blended_normal_force():
    """With the same flow for both parts the two parts' pressures add up to the blend's force
    and first moment (centre of pressure) of `normal_force`."""
    s = strip(np.full(4, 4.0), np.array([-0.4, -1.5, -2.5, -4.0]))
    t = Translational(attached=True)
    parts = t.strip_forces(s, s, RHO)
    F, xcp = t.normal_force(s, RHO)
    np.testing.assert_allclose(sum(np.asarray(f) for f, _ in parts), np.asarray(F), rtol=1e-13)
    np.testing.assert_allclose(sum(np.asarray(f * x) for f, x in parts),
                               np.asarray(F * xcp), rtol=1e-12)


def test_separation_lag_states_and_config():
    cfg = published.schwab2019_config()
    cfg["aero"] = {"model": "quasi-steady", "density": 1.2, "circulation_lag": True,
                   "separation_lag": True,
                   "terms": ["translational", "rotational", "added-mass", "suction"]}
    aero = build_aero(validate(cfg))
    assert aero.separation_lag
    modes = cantilever_modes(Wing(span=0.05, chord=C, thickness=1e-3, youngs_modulus=5e9,
                                  density=1000.0), 1, quadrature_points=2)
    assert aero.state_count(modes) == 4 * aero.lag_functions
    assert dataclasses.replace(aero, lag_functions=None).state_count(modes) == (
        4 * modes.y.shape[-1])
    # the delayed angle starts at zero state; at a stroke reversal vx = 0 on a step: its
    # derivative must be finite there (plain arctan2(0, 0) has a NaN one)
    g = jax.jacfwd(lambda v: _angle(v, jnp.array([0.0, 0.0, 2.0])))(jnp.array([0.0, 1.0, 1.0]))
    assert np.all(np.isfinite(np.asarray(g)))
    np.testing.assert_allclose(np.diag(np.asarray(g)), [0.0, 0.0, 2.0 / 5.0], atol=1e-15)
    cfg["aero"]["circulation_lag"] = False
    with pytest.raises(InputError, match="separation_lag"):
        build_aero(validate(cfg))
    with pytest.raises(InputError, match="separation_lag"):
        QuasiSteady(density=1.2, circulation_lag=True, separation_lag=1)
    # nothing attached to lag: the default terms (eq. 1.9 is the separated force)
    with pytest.raises(InputError, match="circulation_lag"):
        QuasiSteady(density=1.2, circulation_lag=True)
    cfg["aero"].update(circulation_lag=True, separation_lag=False,
                       terms=["translational", "rotational", "added-mass"])
    with pytest.raises(InputError, match="add 'suction'"):
        build_aero(validate(cfg))


@pytest.mark.slow
def test_separation_delay_is_two_first_order_lags_of_the_effective_flow():
    """On the 2-D plunging plate the last state of the separation delay is the effective
    normal velocity through 1/((1 + i k T_p)(1 + i k T_f)), k = omega b/U, T_p = 1.7 and
    T_f = 3.0 semichords (Leishman & Beddoes 1989): first harmonics from the orbit."""
    k = 0.3
    m = plate_model(k, "plunge", 2e-3, lag=True)
    m = dataclasses.replace(m, aero=dataclasses.replace(m.aero, separation_lag=True,
                                                        lag_functions=1))
    sol = fj.steady_state(m, steps_per_period=256)
    assert int(sol.status) == 0
    n, aero, modes = m.modes.count, m.aero.prepare(m.modes, m.kinematics), m.modes

    def at(t, z):
        s = fj.aero.strip_state(modes, m.kinematics.motion(t), z[:n], z[n:2 * n], True)
        _, _, eff, xs = aero._lag(modes, s, z[2 * n:])
        return eff.vz[0], xs[3][0]

    vz_e, x4 = jax.vmap(at)(sol.t, sol.z)
    h = lambda v: np.fft.rfft(np.asarray(v))[1]  # noqa: E731
    ratio = h(x4) / h(vz_e)
    kb = k  # omega b / U of the plate (b = c/2)
    assert 2 * np.pi * float(1 / m.period) * CHORD / 2 / SPEED == pytest.approx(kb)
    exact = 1 / ((1 + 1j * kb * 1.7) * (1 + 1j * kb * 3.0))
    np.testing.assert_allclose(ratio, exact, rtol=2e-3)
