r"""Vibration modes of the wing.

`Modes` holds everything the modal equations need, sampled once at fixed quadrature points so
that every integral in the vector field is a weighted sum. The builder here is the analytic
uniform Euler-Bernoulli cantilever.

Uniform cantilever (clamped at $s=0$, free at $s=L$, $\xi = s/L$): the mode shapes are

$$\psi_n(\xi) = \cosh\beta_n\xi - \cos\beta_n\xi - \sigma_n(\sinh\beta_n\xi - \sin\beta_n\xi),
\qquad \sigma_n = \frac{\cosh\beta_n + \cos\beta_n}{\sinh\beta_n + \sin\beta_n},$$

with $\cos\beta_n\cosh\beta_n = -1$ ($\beta_1 = 1.8751$, $\beta_2 = 4.6941$, $\beta_3 = 7.8548$)
and $\int_0^1\psi_n^2\,d\xi = 1$. Mass normalisation $\int\phi_n^2\,dm = 1$ with
$dm = \mu\,ds$, $\mu = m/L$, gives $\phi_n(s) = \psi_n(s/L)/\sqrt{m}$ [kg$^{-1/2}$], and the
natural frequencies are $\omega_n = \beta_n^2\sqrt{EI/(\mu L^4)}$.

The hyperbolic terms are evaluated in a cancellation-free form
($\cosh x - \sigma\sinh x = \tfrac12[e^x(1-\sigma) + e^{-x}(1+\sigma)]$ with $1-\sigma$
computed without subtraction of large numbers), so any mode count is accurate.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._checks import ConfigError, check_nonnegative, check_positive, concrete
from .wing import Wing


def cantilever_betas(count: int) -> np.ndarray:
    """Roots beta_n L of cos(b) cosh(b) = -1, n = 1..count (numpy, static)."""
    out = []
    for n in range(1, count + 1):
        b = (2 * n - 1) * np.pi / 2
        for _ in range(50):  # Newton on g(b) = cos b + 1/cosh b (well scaled for large b)
            g = np.cos(b) + 1 / np.cosh(b)
            dg = -np.sin(b) - np.tanh(b) / np.cosh(b)
            step = g / dg
            b -= step
            if abs(step) < 1e-15:
                break
        out.append(b)
    return np.array(out)


def _cantilever_shape(beta, xi):
    """psi, psi'/beta, psi''/beta^2 at xi in [0, 1]; beta (n, 1), xi (m,) -> (n, m) each."""
    # 1 - sigma = (sin b - cos b - e^{-b}) / (sinh b + sin b); scaled by e^{-b} to avoid overflow.
    eb = jnp.exp(-beta)
    denom = 0.5 * (1 - eb**2) + jnp.sin(beta) * eb  # (sinh b + sin b) e^{-b}
    one_minus_sigma_scaled = (jnp.sin(beta) - jnp.cos(beta) - eb) / denom  # (1-sigma) e^{b}
    one_plus_sigma = 2.0 - one_minus_sigma_scaled * eb
    sigma = 1.0 - one_minus_sigma_scaled * eb
    x = beta * xi
    grow = 0.5 * jnp.exp(x - beta) * one_minus_sigma_scaled  # e^x (1 - sigma) / 2
    decay = 0.5 * jnp.exp(-x) * one_plus_sigma  # e^{-x} (1 + sigma) / 2
    ch_s_sh = grow + decay  # cosh x - sigma sinh x
    sh_s_ch = grow - decay  # sinh x - sigma cosh x
    psi = ch_s_sh - jnp.cos(x) + sigma * jnp.sin(x)
    dpsi = sh_s_ch + jnp.sin(x) + sigma * jnp.cos(x)
    ddpsi = ch_s_sh + jnp.cos(x) - sigma * jnp.sin(x)
    return psi, dpsi, ddpsi


class Modes(eqx.Module):
    """Modal description of the wing, sampled at spanwise quadrature points.

    All integrals over the wing are $\\int f\\,dA \\approx \\sum_j w_j c_j f(y_j)$ and
    $\\int f\\,dm \\approx \\sum_j w_j \\mu_j f(y_j)$; the cantilever modes do not vary along the
    chord.

    **Arguments:**

    - `natural_frequency`: $\\omega_k$ [rad/s], shape (n,).
    - `damping_ratio`: viscous modal damping ratios $\\zeta_k$ [-], shape (n,).
    - `y`: quadrature points, spanwise distance from the flapping axis [m], shape (m,).
    - `weight`: quadrature weights along the span [m], shape (m,).
    - `chord`: chord at the quadrature points [m], shape (m,).
    - `mass_per_length`: $\\mu$ at the quadrature points [kg/m], shape (m,).
    - `shape`: mass-normalised mode shapes $\\phi_k(y_j)$ [kg$^{-1/2}$], shape (n, m).
    - `tip_shape`: $\\phi_k$ at the wing tip [kg$^{-1/2}$], shape (n,).
    - `gauge_strain`: modal strain $\\varepsilon_k$ at each gauge, strain per unit $q_k$
      [kg$^{-1/2}$ m$^{-1}$], shape (g, n).
    - `gauge_names`: names of the gauges, in row order of `gauge_strain`.
    """

    natural_frequency: Float[Array, " n"]
    damping_ratio: Float[Array, " n"]
    y: Float[Array, " m"]
    weight: Float[Array, " m"]
    chord: Float[Array, " m"]
    mass_per_length: Float[Array, " m"]
    shape: Float[Array, "n m"]
    tip_shape: Float[Array, " n"]
    gauge_strain: Float[Array, "g n"]
    # static: labels that select output rows; they never change inside a compiled function.
    gauge_names: tuple[str, ...] = eqx.field(static=True, default=())

    def __check_init__(self):
        check_positive("modes.natural_frequency", self.natural_frequency)
        check_nonnegative("modes.damping_ratio", self.damping_ratio)
        if self.damping_ratio.shape != self.natural_frequency.shape:
            raise ConfigError(
                f"modes.damping_ratio has {self.damping_ratio.shape[-1:]} values for "
                f"{self.natural_frequency.shape[-1:]} modes"
            )

    @property
    def count(self) -> int:
        return self.natural_frequency.shape[-1]

    def integral_dm(self, f: Array) -> Array:
        """$\\int \\phi_k f\\,dm$ for a field f sampled at the quadrature points; shape (n,)."""
        return self.shape @ (self.weight * self.mass_per_length * f)

    def integral_dA(self, p: Array) -> Array:
        """$\\int \\phi_k p\\,dA$ for a pressure p [Pa] at the quadrature points; shape (n,)."""
        return self.shape @ (self.weight * self.chord * p)

    def gauge_index(self, name: str) -> int:
        try:
            return self.gauge_names.index(name)
        except ValueError:
            raise ConfigError(
                f"unknown sensor {name!r}; gauges are {list(self.gauge_names)}"
            ) from None


def cantilever_modes(
    wing: Wing,
    count: int = 1,
    *,
    natural_frequency_hz=None,
    damping_ratio=0.0,
    quadrature_points: int | None = None,
) -> Modes:
    """Analytic uniform Euler-Bernoulli cantilever modes of `wing`.

    **Arguments:**

    - `wing`: the `Wing` (uniform section; plain rectangular cross-section).
    - `count`: number of bending modes kept.
    - `natural_frequency_hz`: optional measured natural frequencies [Hz] (sequence of `count`
      values) that replace the analytic ones; the analytic shapes are kept.
    - `damping_ratio`: viscous damping ratio per mode (number or sequence of `count` values).
    - `quadrature_points`: Gauss-Legendre points along the span (default `max(24, 6 count)`).

    **Returns:** `Modes`. Modal strain at a gauge is $-\\tfrac{t}{2}$ times the curvature
    $\\phi_k''$ averaged over the grid, which is exactly
    $-\\tfrac{t}{2}[\\phi_k'(s_2) - \\phi_k'(s_1)]/(s_2 - s_1)$ for a grid on $[s_1, s_2]$.
    """
    if not isinstance(count, (int, np.integer)) or isinstance(count, bool) or count < 1:
        raise ConfigError(f"modes.count must be a positive integer, got {count!r}")
    count = int(count)
    if quadrature_points is not None and (
        not isinstance(quadrature_points, (int, np.integer)) or quadrature_points < 2
    ):
        raise ConfigError(
            f"modes.quadrature_points must be an integer >= 2, got {quadrature_points!r}"
        )
    nq = int(quadrature_points) if quadrature_points is not None else max(24, 6 * count)
    betas = cantilever_betas(count)[:, None]
    L, m = wing.span, wing.mass
    xi_gl, w_gl = np.polynomial.legendre.leggauss(nq)
    xi = 0.5 * (xi_gl + 1.0)
    psi, _, _ = _cantilever_shape(jnp.asarray(betas), jnp.asarray(xi))
    sqrt_m = jnp.sqrt(m)
    shape = psi / sqrt_m
    psi_tip, _, _ = _cantilever_shape(jnp.asarray(betas), jnp.ones(1))
    tip_shape = psi_tip[:, 0] / sqrt_m

    if wing.gauges:
        s1 = jnp.stack([(g.y - g.length / 2) / L for g in wing.gauges])
        s2 = jnp.stack([(g.y + g.length / 2) / L for g in wing.gauges])
        _, d1, _ = _cantilever_shape(jnp.asarray(betas), s1)
        _, d2, _ = _cantilever_shape(jnp.asarray(betas), s2)
        lengths = jnp.stack([g.length for g in wing.gauges])
        # phi' = beta psi'(xi)/(L sqrt m); mean curvature = delta slope / grid length.
        mean_curv = (betas * (d2 - d1)) / (L * sqrt_m) / lengths  # (n, g)
        gauge_strain = (-0.5 * wing.thickness * mean_curv).T
    else:
        gauge_strain = jnp.zeros((0, count))

    analytic = jnp.asarray(betas[:, 0] ** 2) * jnp.sqrt(
        wing.bending_stiffness / (wing.mass_per_length * L**4)
    )
    if natural_frequency_hz is None:
        omega = analytic
    else:
        f = jnp.atleast_1d(jnp.asarray(natural_frequency_hz, dtype=jnp.float64))
        if f.shape != (count,):
            raise ConfigError(
                f"modes.natural_frequency_hz has {f.shape[0]} values for modes.count = {count}"
            )
        check_positive("modes.natural_frequency_hz", f)
        omega = 2 * jnp.pi * f
    zeta_c = concrete(damping_ratio)
    if zeta_c is not None and zeta_c.ndim >= 1 and zeta_c.shape != (count,):
        raise ConfigError(
            f"modes.damping_ratio has {zeta_c.size} values for modes.count = {count}"
        )
    zeta = jnp.broadcast_to(jnp.asarray(damping_ratio, dtype=jnp.float64), (count,))
    check_nonnegative("modes.damping_ratio", zeta)
    return Modes(
        natural_frequency=omega,
        damping_ratio=zeta,
        y=wing.root_offset + L * jnp.asarray(xi),
        weight=L * jnp.asarray(0.5 * w_gl),
        chord=jnp.full(nq, 1.0) * wing.chord,
        mass_per_length=jnp.full(nq, 1.0) * wing.mass_per_length,
        shape=shape,
        tip_shape=tip_shape,
        gauge_strain=gauge_strain,
        gauge_names=wing.gauge_names,
    )
