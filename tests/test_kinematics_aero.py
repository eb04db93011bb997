import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax.aero import ProjectedNormalDrag

TS = jnp.linspace(0.0, 0.1, 7)


def test_sinusoidal_motion_matches_rotation_jvp_and_analytic():
    kin = fj.Sinusoidal(frequency=10.0, amplitude=np.deg2rad(45))
    A, om = np.deg2rad(45), 2 * np.pi * 10
    for t in TS:
        m = kin.motion(t)
        g = fj.motion_from_rotation(kin, t)  # jax.jvp of the 3x3 rotation
        np.testing.assert_allclose(m.omega, g.omega, atol=1e-12)
        np.testing.assert_allclose(m.omega_dot, g.omega_dot, atol=1e-9)
        np.testing.assert_allclose(m.omega[0], A * om * np.cos(om * t), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(m.omega_dot[0], -A * om**2 * np.sin(om * t), rtol=1e-12,
                                   atol=1e-9)


def _models(air2):
    return air2.modes, air2.kinematics


@pytest.mark.parametrize("coupling", ["one-way", "two-way"])
def test_projected_drag_equals_quadrature(air2, coupling):
    modes, kin = _models(air2)
    drag = fj.NormalDrag(C=3.0, density=1.22, coupling=coupling)
    proj = drag.prepare(modes, kin)
    assert isinstance(proj, ProjectedNormalDrag)
    for t in TS:
        mo = kin.motion(t)
        qd = jnp.array([0.37])
        np.testing.assert_allclose(proj.modal_force(modes, mo, None, qd),
                                   drag.modal_force(modes, mo, None, qd), rtol=1e-12, atol=1e-16)


def test_exact_drag_pressure(air2):
    modes, kin = _models(air2)
    drag = fj.NormalDrag(C=3.0, density=1.22, linearised=False)
    assert drag.prepare(modes, kin) is drag
    mo = kin.motion(jnp.asarray(0.013))
    qd = jnp.array([0.5])
    u = np.asarray(mo.omega[0] * modes.y + qd @ modes.shape)
    np.testing.assert_allclose(drag.pressure(modes, mo, qd), -0.5 * 1.22 * 3.0 * u * np.abs(u),
                               rtol=1e-13)
    # for small elastic velocity the exact drag tends to the linearised one (first order)
    lin = fj.NormalDrag(C=3.0, density=1.22)
    small = jnp.array([1e-6])
    d = drag.modal_force(modes, mo, None, small) - lin.modal_force(modes, mo, None, small)
    scale = np.abs(lin.modal_force(modes, mo, None, small))
    assert np.all(np.abs(d) < 1e-8 * scale)


def test_vacuum_zero(air2):
    modes, kin = _models(air2)
    assert np.all(fj.Vacuum().modal_force(modes, kin.motion(0.01), jnp.ones(1), jnp.ones(1)) == 0)


def test_aero_conformance_jit_vmap_grad(air2):
    """Every aero model: jit equals eager, vmap equals a loop, grad is finite."""
    modes, kin = _models(air2)
    aeros = [fj.Vacuum(), fj.NormalDrag(3.0, 1.22), fj.NormalDrag(3.0, 1.22, "one-way"),
             fj.NormalDrag(3.0, 1.22, linearised=False)]
    for aero in aeros:
        f = lambda t, qd, a=aero: a.modal_force(modes, kin.motion(t), None, qd)
        qd = jnp.array([0.2])
        np.testing.assert_allclose(jax.jit(f)(TS[2], qd), f(TS[2], qd), rtol=1e-14)
        batched = jax.vmap(f, in_axes=(0, None))(TS, qd)
        np.testing.assert_allclose(batched, jnp.stack([f(t, qd) for t in TS]), rtol=1e-14)
        g = jax.grad(lambda x, f=f: f(TS[2], x).sum())(qd)
        assert np.all(np.isfinite(g))


def test_bad_aero():
    with pytest.raises(fj.ConfigError, match="aero.C"):
        fj.NormalDrag(C=-1.0, density=1.22)
    with pytest.raises(fj.ConfigError, match="coupling"):
        fj.NormalDrag(C=1.0, density=1.22, coupling="three-way")


def test_tree_at_skips_checks_under_vmap(air2):
    # batched models are built from traced leaves without tripping the eager checks
    out = eqx.filter_vmap(lambda c: eqx.tree_at(lambda m: m.aero.C, air2, c).aero.C)(
        jnp.array([1.0, 2.0]))
    np.testing.assert_allclose(out, [1.0, 2.0])
