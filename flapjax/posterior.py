r"""Posterior uncertainty of a calibration by NUTS (blackjax, the optional `posterior` extra).

The likelihood is the fit's own Gaussian model of the rows: with the prediction $\hat p(u)$ of
the unconstrained coordinates $u$ (`flapjax.calibration`), the measured $p$ and the per-row
standard deviation $\sigma_r$ (the table's `std_microstrain`; without one, 1 microstrain times
the fit's residual scale $s$, as its standard errors),

$$\log \pi(u \mid p) = -\tfrac12 \sum_r \left(\frac{\hat p_r(u) - p_r}{\sigma_r}\right)^2
+ \text{const},$$

with a flat prior on $u$: uniform in $\log\theta$ for a positive parameter (scale-invariant),
uniform in the logistic coordinate for a bounded one. The solver is differentiable, so the
gradient of $\log\pi$ goes through the periodic solve (implicit function theorem).

NUTS runs in whitened coordinates $z$, $u = \hat u + L z$ with $L L^\top$ the Gauss-Newton
covariance of $u$ at the fit: where the problem is nearly linear the posterior of $z$ is nearly
standard normal, so a short warm-up (blackjax `window_adaptation`: step size and a diagonal
mass matrix) suffices. Reported per parameter: mean, standard deviation, 5 % and 95 %
quantiles, split R-hat and effective sample size (`blackjax.diagnostics`), beside the
Gauss-Newton value and 90 % interval $\hat\theta \pm 1.645\,\mathrm{se}$.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from .calibration import CalibrationResult
from .errors import InputError

#: the normal quantile of a two-sided 90 % interval
Z90 = 1.6448536269514722


def require_blackjax():
    try:
        import blackjax  # optional dependency: pip install "flapjax[posterior]"
    except ImportError:
        raise InputError('--posterior needs blackjax: pip install "flapjax[posterior]"') from None
    return blackjax


@dataclass
class Posterior:
    """NUTS samples of the fitted parameters and their summary.

    `samples`: name -> (chains, draws) array in the units of the name; `summary`: name ->
    dict(mean, sd, q05, q95, rhat, ess, gauss_newton=dict(value, stderr, q05, q95));
    `divergences`: the number of divergent transitions; `chains`, `draws`, `warmup`."""

    samples: dict
    summary: dict
    divergences: int
    chains: int
    draws: int
    warmup: int

    def as_dict(self) -> dict:
        return {"method": "NUTS (blackjax), flat prior on the unconstrained coordinates",
                "chains": self.chains, "draws": self.draws, "warmup": self.warmup,
                "divergences": self.divergences, "params": self.summary}


def _whitening(fit: CalibrationResult):
    if fit.predict_fn is None or fit.u is None:
        raise InputError("the posterior needs a harmonic or waveform fit from flapjax.calibrate")
    if fit.covariance_u is None or not np.all(np.isfinite(fit.covariance_u)):
        raise InputError("no posterior: the Gauss-Newton covariance is singular ("
                         + ("; ".join(fit.warnings) or "a parameter is not identifiable") + ")")
    cov = np.asarray(fit.covariance_u, dtype=float)
    try:
        L = np.linalg.cholesky(0.5 * (cov + cov.T))
    except np.linalg.LinAlgError:
        raise InputError("no posterior: the Gauss-Newton covariance is not positive "
                         "definite") from None
    return jnp.asarray(fit.u, dtype=jnp.float64), jnp.asarray(L)


def make_sampler(fit: CalibrationResult, *, draws: int = 500, warmup: int = 300,
                 chains: int = 4):
    """A jittable, vmappable function `(key, measured) -> (theta, divergent)` running `chains`
    NUTS chains on the likelihood of `fit` for the measured values `measured` (one per row of
    the fit, same sigma): `theta` (chains, draws, P) in SI, `divergent` (chains, draws).

    The whitening (the Gauss-Newton covariance at `fit`) is a preconditioner only: it does not
    change the posterior, so one sampler serves many data sets of the same rows (the coverage
    test of `tests/test_posterior.py`)."""
    blackjax = require_blackjax()
    for name, v in (("draws", draws), ("warmup", warmup), ("chains", chains)):
        if not (isinstance(v, int) and v >= 1):
            raise InputError(f"posterior {name} must be a positive integer, got {v!r}")
    u_hat, L = _whitening(fit)
    spec, P = fit.spec, len(fit.spec)
    sigma = jnp.asarray(fit.sigma) * jnp.sqrt(fit.s2)
    predict = fit.predict_fn

    def physical(z):
        u = u_hat + L @ z
        return jnp.stack([jnp.ravel(p.to_physical(u[k]))[0] for k, p in enumerate(spec)])

    def run_chain(key, measured):
        def logdensity(z):
            r = (predict(u_hat + L @ z) - measured) / sigma
            ld = -0.5 * jnp.sum(r * r)
            return jnp.where(jnp.isfinite(ld), ld, -jnp.inf)

        k0, k1, k2 = jax.random.split(key, 3)
        z0 = 0.5 * jax.random.normal(k0, (u_hat.shape[0],))
        adapt = blackjax.window_adaptation(blackjax.nuts, logdensity, initial_step_size=0.7)
        (state, params), _ = adapt.run(k1, z0, num_steps=warmup)
        step = blackjax.nuts(logdensity, **params).step

        def one(state, k):
            state, info = step(k, state)
            return state, (physical(state.position), info.is_divergent)

        _, (theta, div) = jax.lax.scan(one, state, jax.random.split(k2, draws))
        return theta, div

    def run(key, measured):
        theta, div = jax.vmap(run_chain, in_axes=(0, None))(jax.random.split(key, chains),
                                                              measured)
        return theta[..., :P], div

    return run


def summarise(fit: CalibrationResult, theta, divergent, *, warmup: int) -> Posterior:
    """`Posterior` of samples `theta` (chains, draws, P) in SI of `fit`'s parameters."""
    blackjax = require_blackjax()
    theta = np.asarray(theta, dtype=float)
    chains, draws = theta.shape[:2]
    samples, summary = {}, {}
    for k, p in enumerate(fit.spec):
        x = theta[:, :, k] / p.axis.factor
        samples[p.name] = x
        value, se = fit.params[p.name], fit.stderr[p.name]
        # split chains in halves for R-hat (Gelman et al., BDA3 eq. 11.4)
        half = draws // 2
        split = np.concatenate([x[:, :half], x[:, half:2 * half]], axis=0)
        rhat = float(blackjax.diagnostics.potential_scale_reduction(jnp.asarray(split)))
        ess = float(blackjax.diagnostics.effective_sample_size(jnp.asarray(x)))
        summary[p.name] = {
            "mean": float(x.mean()), "sd": float(x.std(ddof=1)),
            "q05": float(np.quantile(x, 0.05)), "q95": float(np.quantile(x, 0.95)),
            "rhat": rhat, "ess": ess,
            "gauss_newton": {"value": value, "stderr": se, "q05": value - Z90 * se,
                             "q95": value + Z90 * se},
        }
    return Posterior(samples=samples, summary=summary, divergences=int(np.sum(divergent)),
                     chains=int(chains), draws=int(draws), warmup=int(warmup))


def posterior(fit: CalibrationResult, draws: int = 500, *, warmup: int = 300, chains: int = 4,
              seed: int = 0) -> Posterior:
    """NUTS on the Gaussian likelihood of `fit` (see the module doc).

    **Arguments:** `fit` from `flapjax.calibrate`; `draws` kept per chain after `warmup`
    adaptation steps; `chains` independent chains (started around the fit); `seed`.

    **Returns:** `Posterior` (mean, sd, 5-95 % quantiles, R-hat, ESS per parameter, with the
    Gauss-Newton interval beside).
    """
    run = jax.jit(make_sampler(fit, draws=draws, warmup=warmup, chains=chains))
    # blackjax mixes Python scalars and integer counters: standard promotion, as for optax
    with jax.numpy_dtype_promotion("standard"):
        theta, div = run(jax.random.key(seed), jnp.asarray(fit.measured))
    return summarise(fit, theta, div, warmup=warmup)


__all__ = ["Posterior", "make_sampler", "posterior", "require_blackjax", "summarise"]
