"""Posterior of a calibration by NUTS (flapjax.posterior, issue 13 item 4).

The model is the real solver on the paper wing (1 mode, two-way drag), made cheap by few rows
(5 frequencies x 1w, 3w) and 16 steps per period; the synthetic data come from the same solver
at the same resolution, so the only error is the noise that the test draws. (16 steps instead
of 32: the sampling half as long, 17 -> 8 s of the coverage test's run; its trace and compile,
about 13 s, do not depend on it.)
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax.calibration import HarmonicData, calibrate

blackjax = pytest.importorskip("blackjax")
from flapjax.posterior import make_sampler, posterior, summarise  # noqa: E402

TRUE_C, TRUE_ZETA = 2.2, 0.02
FREQS = np.linspace(6.0, 14.0, 5)
SPP = 16
NOISE = 0.02  # relative std of every row


@pytest.fixture(scope="module")
def clean(air2):
    truth = eqx.tree_at(lambda m: (m.aero.C, m.modes.damping_ratio), air2,
                        (jnp.asarray(TRUE_C), jnp.array([TRUE_ZETA])))
    batch = eqx.filter_vmap(lambda x: eqx.tree_at(lambda m: m.kinematics.frequency, truth, x))(
        jnp.asarray(FREQS))
    return np.asarray(fj.steady_state_batch(batch, steps_per_period=SPP).harmonics(
        "gauge", (1, 3))).ravel()


def _data(clean, pp):
    return HarmonicData(frequency_hz=np.repeat(FREQS, 2), order=np.tile([1, 3], FREQS.size),
                        pp=pp, std=NOISE * clean)


@pytest.fixture(scope="module")
def fit(air2, clean):
    rng = np.random.default_rng(0)
    data = _data(clean, clean + NOISE * clean * rng.normal(size=clean.size))
    return calibrate(air2, data, ["aero.C", "modes.damping_ratio"], steps=0,
                     steps_per_period=SPP)


@pytest.mark.slow
def test_posterior_agrees_with_gauss_newton_where_nearly_linear(fit):
    """2 % noise: the likelihood is nearly Gaussian in (log C, log zeta), so the posterior
    mean and sd equal the Gauss-Newton value and standard error to within the Monte Carlo
    error and the curvature of the log map (a few per cent of the sd)."""
    assert fit.converged and not fit.warnings, fit.warnings
    post = posterior(fit, 300, warmup=200, chains=2, seed=1)
    assert post.divergences == 0
    for name in ("aero.C", "modes.damping_ratio"):
        s = post.summary[name]
        gn = s["gauss_newton"]
        assert s["rhat"] < 1.05 and s["ess"] > 100, s
        # mean within 0.25 sd (Monte Carlo error of ESS > 100 draws: 0.1 sd; log-map skew)
        assert abs(s["mean"] - gn["value"]) < 0.25 * gn["stderr"], (name, s)
        assert abs(s["sd"] / gn["stderr"] - 1) < 0.2, (name, s)
        assert abs(s["q05"] - gn["q05"]) < 0.3 * gn["stderr"], (name, s)
        assert abs(s["q95"] - gn["q95"]) < 0.3 * gn["stderr"], (name, s)
    d = post.as_dict()
    assert set(d["params"]["aero.C"]) >= {"mean", "q05", "q95", "rhat", "ess", "gauss_newton"}


def _gauss_newton(fit, measured, iterations=4):
    """Per replicate: Gauss-Newton from the first fit's optimum (vmapped), then the value and
    the standard error of each parameter in its units."""
    sig = jnp.asarray(fit.sigma)
    spec = fit.spec

    def res(u, y):
        return (fit.predict_fn(u) - y) / sig

    @jax.jit
    @jax.vmap
    def step(u, y):
        # one compiled function (one trace of the Jacobian) serves every iteration: the next
        # iterate, and the value and standard error at this one
        # (the residual as jacfwd's aux: one solve in the compiled step, not two)
        J, r = jax.jacfwd(lambda v: (res(v, y),) * 2, has_aux=True)(u)
        JtJ = J.T @ J
        theta = jnp.stack([p.to_physical(u[k]) for k, p in enumerate(spec)])
        dth = jnp.stack([jax.grad(p.to_physical)(u[k]) for k, p in enumerate(spec)])
        se = dth * jnp.sqrt(jnp.diag(jnp.linalg.inv(JtJ)))
        return u - jnp.linalg.solve(JtJ, J.T @ r), theta, se

    u = jnp.broadcast_to(jnp.asarray(fit.u), (measured.shape[0], len(fit.u)))
    for _ in range(iterations):
        u, *_ = step(u, measured)
    return step(u, measured)[1:]


def _replicates(clean, n=50):
    """`n` synthetic measurements of the truth with 2 % noise (seeded)."""
    rng = np.random.default_rng(7)
    return jnp.asarray(clean[None, :] * (1 + NOISE * rng.normal(size=(n, clean.size))))


TRUTH = np.array([TRUE_C, TRUE_ZETA])


@pytest.mark.slow
def test_posterior_intervals_cover_the_truth(fit, clean):
    """Coverage over 50 synthetic replicates with known truth: the 90 % posterior intervals of
    C and zeta contain the truth in 80-97 % of them (binomial: with the nominal 90 %, 50
    replicates fall in that range with probability 0.97)."""
    measured = _replicates(clean)
    n = measured.shape[0]
    run = make_sampler(fit, draws=150, warmup=120, chains=2)
    keys = jax.random.split(jax.random.key(3), n)
    with jax.numpy_dtype_promotion("standard"):
        theta, div = jax.jit(jax.vmap(run))(keys, measured)
    theta = np.asarray(theta)
    lo = np.quantile(theta, 0.05, axis=(1, 2))  # (n, P)
    hi = np.quantile(theta, 0.95, axis=(1, 2))
    cover = np.mean((lo <= TRUTH) & (TRUTH <= hi), axis=0)
    print(f"posterior 90 % coverage C {cover[0]:.3f} zeta {cover[1]:.3f}; divergences "
          f"{int(np.sum(div))}")
    assert np.all((cover >= 0.80) & (cover <= 0.97)), cover
    # the summary of one replicate has the reported fields
    s = summarise(fit, theta[0], div[0], warmup=120).summary["aero.C"]
    assert s["q05"] < s["mean"] < s["q95"]


@pytest.mark.slow
def test_gauss_newton_intervals_cover_the_truth(fit, clean):
    """The Gauss-Newton 90 % intervals (value +- 1.645 standard errors) of the same 50
    replicates, reported beside the posterior's: at least 75 % cover the truth (the
    likelihood is nearly Gaussian at 2 % noise; a separate test, for the 30 s budget)."""
    gn_theta, gn_se = (np.asarray(a) for a in _gauss_newton(fit, _replicates(clean)))
    gn_cover = np.mean(np.abs(gn_theta - TRUTH) <= 1.6448536 * gn_se, axis=0)
    print(f"Gauss-Newton 90 % coverage C {gn_cover[0]:.3f} zeta {gn_cover[1]:.3f}")
    assert np.all(gn_cover >= 0.75), gn_cover
