"""The modal equation of modes that also move in the wing's plane (`flapjax.model` docstring).

1. The general form (in-plane moments, mass tensors, gyroscopic coupling) evaluated for
   transverse-only modes gives today's transverse equation to round-off, for a rotating,
   accelerating frame with gravity and quasi-steady air.
2. The general form against an independent evaluation: a cloud of point masses whose "modes"
   move in all three directions, the absolute acceleration of every point taken from the vector
   formula a = a0 + dOmega x r + Omega x (Omega x r) + 2 Omega x du + ddu,
   projected on each mode by a plain sum over the points.
"""

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax.kinematics import FrameMotion
from flapjax.modes import Modes
from flapjax.modes.plate import plate_modes
from flapjax.presets import mohren2015, resonant_wing_model2


def _as_general(modes: Modes) -> Modes:
    """The same transverse modes written in the general (in-plane capable) form."""
    n, m = modes.shape.shape
    B = np.zeros((n, n, 3, 3))
    B[:, :, 2, 2] = np.eye(n)
    return dataclasses.replace(
        modes, inplane_shape=jnp.zeros((n, 2, m)), inplane_moment=jnp.zeros((n, 2, 3)),
        mass_coupling=jnp.asarray(B))


@pytest.fixture(scope="module")
def rotating_models():
    """Mohren's plate under constant body rotation (three-axis frame motion), with gravity."""
    base = mohren2015("constant", axis="x", structure="beam")
    model = dataclasses.replace(base, gravity=9.81)
    return model, dataclasses.replace(model, modes=_as_general(model.modes))


def test_transverse_modes_reduce_exactly(rotating_models):
    model, general = rotating_models
    rng = np.random.default_rng(0)
    n2 = model.state_size
    f, g = model.reduced(), general.reduced()
    assert f.moments is None and g.moments is not None
    field = jax.jit(jax.vmap(lambda s, t, z: s.vector_field(t, z), in_axes=(None, 0, 0)))
    t = jnp.asarray(rng.uniform(0.0, 0.1, 5))
    z = jnp.asarray(rng.normal(size=(5, n2))) * 1e-3
    for a, b in zip(field(f, t, z), field(g, t, z), strict=True):
        assert float(jnp.max(jnp.abs(a - b))) <= 1e-12 * float(jnp.max(jnp.abs(a)))


@pytest.mark.slow
def test_transverse_modes_reduce_exactly_quasi_steady():
    """Two-way quasi-steady air with suction (a chordwise traction, which does no work on
    transverse modes), at the resonant wing's 60 Hz."""
    cfg = fj.config.published.resonant_wing_config(2)
    model = resonant_wing_model2("beam")
    model = eqx.tree_at(lambda m: m.aero, model, dataclasses.replace(
        model.aero, terms=(*model.aero.terms, fj.aero.LeadingEdgeSuction())))
    general = dataclasses.replace(model, modes=_as_general(model.modes))
    rng = np.random.default_rng(1)
    f, g = model.reduced(), general.reduced()
    field = jax.jit(jax.vmap(lambda s, t, z: s.phase_vector_field(t, z), in_axes=(None, 0, 0)))
    tau = jnp.asarray(rng.uniform(0.0, 1.0, 4))
    z = jnp.asarray(rng.normal(size=(4, model.state_size))) * 1e-4
    for a, b in zip(field(f, tau, z), field(g, tau, z), strict=True):
        assert float(jnp.max(jnp.abs(a - b))) <= 1e-12 * float(jnp.max(jnp.abs(a)))
    assert cfg["modes"]["count"] == model.modes.count


def _point_cloud(n=3, P=40, seed=2):
    """Point masses at r0 = (x, y, 0) and mass-orthonormal 3-D mode vectors phi (n, P, 3)."""
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(-0.01, 0.01, P), rng.uniform(0.0, 0.05, P)
    mass = rng.uniform(0.5, 1.5, P) * 1e-4
    raw = rng.normal(size=(n, P, 3))
    # Gram-Schmidt in the mass inner product <a, b> = sum_p m_p a_p . b_p
    phi = []
    for v in raw:
        for u in phi:
            v = v - np.sum(mass[:, None] * v * u) * u
        phi.append(v / np.sqrt(np.sum(mass[:, None] * v * v)))
    return x, y, mass, np.array(phi)


def _modes_of(x, y, mass, phi, omega, zeta):
    rho = np.stack([np.ones_like(x), x, y], -1)  # (P, 3): 1, x, y
    S = np.einsum("p,kpi,pa->kia", mass, phi, rho)  # int phi_k,i rho_a dm
    B = np.einsum("p,kpi,jpl->kjil", mass, phi, phi)
    n = phi.shape[0]
    return Modes(
        natural_frequency=jnp.asarray(omega), damping_ratio=jnp.asarray(zeta),
        x=jnp.asarray(x), y=jnp.asarray(y), area=jnp.ones_like(jnp.asarray(x)),
        shape=jnp.asarray(phi[:, :, 2]), mass_moment_0=jnp.asarray(S[:, 2, 0]),
        mass_moment_x=jnp.asarray(S[:, 2, 1]), mass_moment_y=jnp.asarray(S[:, 2, 2]),
        tip_shape=jnp.zeros(n), gauge_strain=jnp.zeros((0, n)),
        inplane_shape=jnp.asarray(np.moveaxis(phi[:, :, :2], 2, 1)),
        inplane_moment=jnp.asarray(S[:, :2, :]), mass_coupling=jnp.asarray(B))


def test_general_form_against_point_masses():
    x, y, mass, phi = _point_cloud()
    n = phi.shape[0]
    omega_n, zeta = np.array([50.0, 120.0, 300.0]), np.array([0.02, 0.03, 0.01])
    modes = _modes_of(x, y, mass, phi, omega_n, zeta)
    model = fj.FlappingWing(modes=modes, kinematics=fj.Sinusoidal(frequency=10.0,
                                                                  amplitude=0.3),
                            aero=fj.Vacuum())
    system = model.reduced()
    rng = np.random.default_rng(3)
    for _ in range(5):
        w, wd, a0 = rng.normal(size=3) * 30, rng.normal(size=3) * 500, rng.normal(size=3) * 20
        q, qd = rng.normal(size=n) * 1e-3, rng.normal(size=n) * 1e-1
        mo = FrameMotion(omega=jnp.asarray(w), omega_dot=jnp.asarray(wd),
                         velocity=jnp.zeros(3), acceleration=jnp.asarray(a0))
        got = np.asarray(system._acceleration(mo, jnp.asarray(q), jnp.asarray(qd)))
        # independent: the absolute acceleration of each point but the u'' term
        r = np.stack([x, y, np.zeros_like(x)], -1) + np.einsum("k,kpi->pi", q, phi)
        ud = np.einsum("k,kpi->pi", qd, phi)
        a = (a0 + np.cross(wd, r) + np.cross(w, np.cross(w, r)) + 2.0 * np.cross(w, ud))
        # sum_p m_p phi_k . (a_p + u''_p) = -omega^2 q - 2 zeta omega qdot (no air)
        proj = np.einsum("p,kpi,pi->k", mass, phi, a)
        expected = -omega_n**2 * q - 2 * zeta * omega_n * qd - proj
        np.testing.assert_allclose(got, expected, rtol=1e-11, atol=1e-11 * np.abs(proj).max())


def test_gyroscopic_matrix_is_antisymmetric():
    """G(omega) is antisymmetric for any omega: the gyroscopic force does no work."""
    x, y, mass, phi = _point_cloud(n=3, P=30, seed=4)
    omega_n = np.array([40.0, 90.0, 200.0])
    modes = _modes_of(x, y, mass, phi, omega_n, np.zeros(3))
    model = fj.FlappingWing(modes=modes, kinematics=fj.Sinusoidal(frequency=10.0,
                                                                  amplitude=0.3),
                            aero=fj.Vacuum())
    system = model.reduced()
    G = np.einsum("m,mkj->kj", np.array([3.0, -2.0, 5.0]), np.asarray(system.gyroscopic))
    np.testing.assert_allclose(G, -G.T, atol=1e-14)


@pytest.mark.slow
def test_in_plane_modes_steady_state_jit_matches_eager():
    """The periodic solve runs on in-plane modes; jit equals eager, vmap over C equals a loop."""
    x, y, mass, phi = _point_cloud(n=2, P=20, seed=5)
    modes = _modes_of(x, y, mass, phi, np.array([300.0, 700.0]), np.array([0.05, 0.05]))
    model = fj.FlappingWing(modes=modes, kinematics=fj.Sinusoidal(frequency=20.0,
                                                                  amplitude=0.5),
                            aero=fj.Vacuum())
    sol = fj.steady_state(model, steps_per_period=64)
    assert int(sol.status) == 0
    eager = jax.disable_jit()
    with eager:
        z_eager = model.reduced().phase_vector_field(0.3, sol.z[5])
    z_jit = jax.jit(lambda m, z: m.reduced().phase_vector_field(0.3, z))(model, sol.z[5])
    np.testing.assert_allclose(z_jit, z_eager, rtol=1e-12, atol=1e-18)
    # periodic: one more period from z(0) returns to it
    tr = fj.simulate(model, 1, steps_per_period=64, z0=sol.z[0])
    np.testing.assert_allclose(tr.z[-1], sol.z[0], rtol=1e-8, atol=1e-12 * np.abs(sol.z).max())


@pytest.mark.slow
def test_transverse_only_plate_modes_reduce_exactly():
    """Plate modes whose fields are transverse only (U = V = 0: B_zz = the W mass matrix, the
    rest zero) give the transverse equation to round-off; with their in-plane parts (rotary
    inertia of the sections, the in-plane mode) they differ."""

    model = mohren2015("constant", axis="y", structure="beam")
    wing = fj.config.build.build_wing(fj.config.published.mohren2015_config("constant", "y"))
    full = plate_modes(wing, 3, elements=8, chord_elements=4, damping_ratio=0.01)
    n = full.count
    B = np.zeros((n, n, 3, 3))
    B[:, :, 2, 2] = np.asarray(full.mass_coupling[:, :, 2, 2])
    flat = dataclasses.replace(full, inplane_moment=jnp.zeros((n, 2, 3)),
                               mass_coupling=jnp.asarray(B))
    plain = dataclasses.replace(full, inplane_shape=None, inplane_moment=None,
                                mass_coupling=None, chord_line=None)
    # v^T M v = I over all three components: the W part alone is I to the sections' rotary
    # and in-plane share of the modal mass (4e-5 here)
    np.testing.assert_allclose(B[:, :, 2, 2], np.eye(n), atol=1e-4)
    field = jax.jit(jax.vmap(lambda s, t, z: s.vector_field(t, z), in_axes=(None, 0, 0)))
    rng = np.random.default_rng(7)
    t = jnp.asarray(rng.uniform(0.0, 1.0, 6))
    z = jnp.asarray(rng.normal(size=(6, 2 * n))) * 1e-3
    out = {}
    for name, md in (("flat", flat), ("plain", plain), ("full", full)):
        out[name] = np.asarray(field(dataclasses.replace(model, modes=md).reduced(), t, z))
    # the general form with the transverse equation's B_zz = I: exact reduction
    Bi = np.zeros((n, n, 3, 3))
    Bi[:, :, 2, 2] = np.eye(n)
    ident = dataclasses.replace(flat, mass_coupling=jnp.asarray(Bi))
    out["ident"] = np.asarray(field(dataclasses.replace(model, modes=ident).reduced(), t, z))
    scale = np.max(np.abs(out["plain"]))
    assert np.max(np.abs(out["ident"] - out["plain"])) <= 1e-12 * scale
    assert np.max(np.abs(out["flat"] - out["plain"])) <= 1e-3 * scale
    assert np.max(np.abs(out["full"] - out["plain"])) > 1e-9 * scale
