"""Circulation lag states inside the periodic solve (issue 17): gradients through the augmented
states against central differences, vmap against a loop, Floquet of the augmented system, the
Galerkin lag against one pair of states per point, and the quasi-steady limit k -> 0."""

import dataclasses
import sys
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax import params

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))
from theodorsen import plate_model  # noqa: E402


def flexible(k=0.4, lag=True, coupling="two-way", lag_functions=2):
    """The 2-D plunging plate of the Theodorsen case, made flexible (one mode at 3 f) and
    two-way coupled, so that the modal response depends on the lag states."""
    m = plate_model(k, "plunge", 2e-3, lag=lag)
    f = float(m.kinematics.period) ** -1
    modes = eqx.tree_at(lambda md: md.natural_frequency, m.modes, 2 * np.pi * 3 * f * jnp.ones(1))
    aero = dataclasses.replace(m.aero, coupling=coupling, lag_functions=lag_functions)
    return dataclasses.replace(m, modes=modes, aero=aero)


def amplitude(model):
    sol = fj.steady_state(model, steps_per_period=32)
    return jnp.mean(sol.z[:, 0] ** 2)


@pytest.mark.slow
def test_grad_through_lag_states_matches_central_differences():
    model = flexible(lag_functions=1)
    ax = params.resolve(model, "kinematics.flight_speed")

    def f(u):
        return amplitude(params.set_value(model, ax, u))

    u0 = 5.0
    # forward mode (one parameter, far cheaper to compile), compiled once: the differences'
    # values are the primal outputs of the same function (a second compile of the forward
    # solve alone doubled the test's time)
    jvp = jax.jit(lambda u: jax.jvp(f, (u,), (jnp.ones_like(u),)))
    _, g = jvp(jnp.asarray(u0))
    h = 1e-4 * u0
    fd = (jvp(jnp.asarray(u0 + h))[0] - jvp(jnp.asarray(u0 - h))[0]) / (2 * h)
    np.testing.assert_allclose(g, fd, rtol=1e-5)
    assert g != 0


@pytest.mark.slow
def test_vmap_over_flight_speed_equals_loop():
    model = flexible()
    ax = params.resolve(model, "kinematics.flight_speed")
    speeds = jnp.array([4.0, 5.0, 6.5])
    loop = np.stack([fj.steady_state(params.set_value(model, ax, u), steps_per_period=64).z
                     for u in speeds])
    batch = fj.steady_state_batch(
        eqx.filter_vmap(lambda u: params.set_value(model, ax, u))(speeds), steps_per_period=64)
    np.testing.assert_allclose(np.asarray(batch.z), loop, rtol=1e-10, atol=1e-16)
    assert np.all(np.asarray(batch.status) == 0)


@pytest.mark.slow
def test_augmented_state_floquet_and_galerkin():
    """The state carries 2 K lag states; Floquet multipliers of the augmented system lie
    inside the unit circle (the Jones states decay at b_i U / b); the uniform span (rigid
    plate, one-way) is represented exactly by K = 1, so K = 1 and one pair per point give the
    same orbit."""
    a = flexible(coupling="one-way", lag_functions=1)
    b = flexible(coupling="one-way", lag_functions=None)
    assert a.state_size == 2 + 2 and b.state_size == 2 + 2 * b.modes.y.shape[-1]
    sa = fj.steady_state(a, steps_per_period=64)
    sb = fj.steady_state(b, steps_per_period=64)
    assert int(sa.status) == 0 and sa.multipliers.shape == (4,)
    assert np.max(np.abs(np.asarray(sa.multipliers))) < 1
    np.testing.assert_allclose(np.asarray(sa.z[:, :2]), np.asarray(sb.z[:, :2]), rtol=1e-9,
                               atol=1e-14)


@pytest.mark.slow
def test_lag_reduces_to_quasi_steady_as_k_goes_to_zero():
    """At k = 0.005 the lagged and quasi-steady lift differ by < 1 %; at k = 0.4 by > 10 %.
    The Jones states decay at 0.3 U/b, i.e. 1.9/k per period: the automatic step count
    resolves it (1260 steps at k = 0.005, where 64 would be unstable)."""
    model = plate_model(0.005, "plunge", 2e-3, lag=True)
    assert fj.solve.auto_steps(model) >= 0.3 * 2 * np.pi / 0.005 / fj.solve.MAX_OMEGA_STEP

    def lift(k, lag):
        sol = fj.steady_state(plate_model(k, "plunge", 2e-3, lag=lag))
        fz = fj.loads.loads(sol)["force"][:, 2]
        return np.max(fz) - np.min(fz)

    assert abs(lift(0.005, True) / lift(0.005, False) - 1) < 0.01
    assert abs(lift(0.4, True) / lift(0.4, False) - 1) > 0.1
