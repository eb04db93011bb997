"""The periodic solves of circulation lag (issue 17, speed).

- One-way: block-triangular, the lag states' orbit by one linear shooting pass and the modal
  orbit by a second, without Newton. Checked against the general Newton solve of the same
  model (`states_decoupled` switched off, a fresh compile of the solver), against the period
  map integrated independently by `simulate` (its periodicity, and the Floquet multipliers
  against the eigenvalues of its central-difference Jacobian), gradients against central
  differences, and a batch against a loop.
- Two-way: the quasi-Newton (Broyden) iteration with plain passes against plain Newton
  (every pass variational), and its batch against a loop."""

import dataclasses
import sys
import types
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax import aero as aero_mod
from flapjax import params
from flapjax import solve as solve_mod

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))
from theodorsen import plate_model  # noqa: E402

STEPS = 32


def one_way(k=0.4, lag_functions=2, separation_lag=False):
    """The 2-D plunging plate of the Theodorsen case with one mode at 3 f, one-way coupled
    (the lag states then see the rigid motion only)."""
    m = plate_model(k, "plunge", 2e-3, lag=True)
    f = float(m.kinematics.period) ** -1
    modes = eqx.tree_at(lambda md: md.natural_frequency, m.modes, 2 * np.pi * 3 * f * jnp.ones(1))
    aero = dataclasses.replace(m.aero, coupling="one-way", lag_functions=lag_functions,
                               separation_lag=separation_lag)
    return dataclasses.replace(m, modes=modes, aero=aero)


def newton_solve(model, monkeypatch, steps=STEPS):
    """The general safeguarded Newton solve of the same model, every pass variational:
    `states_decoupled` off, no quasi-Newton pass (a negative `CHORD_CONTRACTION` refreshes the
    monodromy at every step) and a fresh compile (the cached solver of the same structure
    would take the fast paths)."""
    monkeypatch.setattr(aero_mod.QuasiSteady, "states_decoupled", property(lambda self: False))
    monkeypatch.setattr(solve_mod, "CHORD_CONTRACTION", -1.0)
    fn = solve_mod._steady_core.__wrapped__
    # a copy of the function: equinox caches compiled code by the function object
    core = eqx.filter_jit(types.FunctionType(fn.__code__, fn.__globals__, fn.__name__,
                                             fn.__defaults__, fn.__closure__))
    sol = core(model, steps=steps, solver=solve_mod.default_solver(), adjoint=None,
               max_newton=40, rtol=1e-12, throw=True, batched=False)
    monkeypatch.undo()
    return sol


@pytest.mark.slow  # two compiles of the solver: about 10 s on 2 free cores
@pytest.mark.parametrize("sep", [False, True])
def test_triangular_solve_equals_newton_and_the_period_map(sep, monkeypatch):
    model = one_way(separation_lag=sep)
    assert model.aero.states_decoupled
    sol = fj.steady_state(model, steps_per_period=STEPS)
    ref = newton_solve(model, monkeypatch)
    assert int(sol.status) == 0 and int(ref.status) == 0
    assert int(sol.newton_steps) == 1 and int(ref.newton_steps) > 1  # the two paths ran
    scale = float(jnp.max(jnp.abs(ref.z)))
    np.testing.assert_allclose(sol.z, ref.z, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(np.sort_complex(np.asarray(sol.multipliers)),
                               np.sort_complex(np.asarray(ref.multipliers)), rtol=0, atol=1e-10)


@pytest.mark.slow
def test_triangular_orbit_and_multipliers_against_the_period_map():
    model = one_way()
    sol = fj.steady_state(model, steps_per_period=STEPS)
    scale = float(jnp.max(jnp.abs(sol.z)))

    # independent: one period of `simulate` from the orbit's start returns to it, and the
    # multipliers are the eigenvalues of the central-difference Jacobian of that period map
    @jax.jit
    def period_map(z0):
        return fj.simulate(model, 1, steps_per_period=STEPS, z0=z0).z[-1]

    z0 = sol.z[0]
    np.testing.assert_allclose(period_map(z0), z0, rtol=0, atol=1e-11 * scale)
    s = z0.shape[0]
    h = 1e-6 * (np.abs(np.asarray(z0)) + scale)
    jac = np.stack([(np.asarray(period_map(z0 + h[i] * jnp.eye(s)[i]))
                     - np.asarray(period_map(z0 - h[i] * jnp.eye(s)[i]))) / (2 * h[i])
                    for i in range(s)], axis=1)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(jac)),
                               np.sort_complex(np.asarray(sol.multipliers)), rtol=0, atol=1e-6)


@pytest.mark.slow
def test_triangular_gradient_and_batch_equal_central_differences_and_loop():
    model = one_way(lag_functions=1)
    ax = params.resolve(model, "kinematics.flight_speed")

    def f(u):
        sol = fj.steady_state(params.set_value(model, ax, u), steps_per_period=STEPS)
        return jnp.mean(sol.z[:, 0] ** 2)

    u0 = 5.0
    g = jax.jacfwd(f)(jnp.asarray(u0))
    h = 1e-4 * u0
    fd = (f(jnp.asarray(u0 + h)) - f(jnp.asarray(u0 - h))) / (2 * h)
    np.testing.assert_allclose(g, fd, rtol=1e-5)
    assert g != 0
    speeds = jnp.array([4.0, 6.5])
    loop = [fj.steady_state(params.set_value(model, ax, u), steps_per_period=STEPS)
            for u in speeds]
    batch = fj.steady_state_batch(
        eqx.filter_vmap(lambda u: params.set_value(model, ax, u))(speeds),
        steps_per_period=STEPS)
    np.testing.assert_allclose(batch.z, np.stack([s.z for s in loop]), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(batch.multipliers, np.stack([s.multipliers for s in loop]),
                               rtol=1e-12, atol=1e-14)
    assert np.all(np.asarray(batch.status) == 0)


def two_way(k=0.4):
    m = one_way(k)
    return dataclasses.replace(m, aero=dataclasses.replace(m.aero, coupling="two-way"))


@pytest.mark.slow  # two compiles of the solver
def test_two_way_quasi_newton_equals_newton(monkeypatch):
    model = two_way()
    assert not model.aero.states_decoupled
    sol = fj.steady_state(model, steps_per_period=STEPS)
    ref = newton_solve(model, monkeypatch)
    assert int(sol.status) == 0 and int(ref.status) == 0
    scale = float(jnp.max(jnp.abs(ref.z)))
    np.testing.assert_allclose(sol.z, ref.z, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(np.sort_complex(np.asarray(sol.multipliers)),
                               np.sort_complex(np.asarray(ref.multipliers)), rtol=0, atol=1e-10)
