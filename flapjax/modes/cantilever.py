r"""Vibration modes of the wing.

`Modes` holds everything the modal equations need, sampled once at fixed quadrature points so
that every integral in the vector field is a weighted sum. This module builds the analytic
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

from ..errors import InputError
from ..wing import Wing
from .base import Modes, _damping, check_count, gauge_strain_rows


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

    - `wing`: a uniform `Wing` (plain rectangular plate, no layers, no per-station values).
    - `count`: number of bending modes kept.
    - `natural_frequency_hz`: optional measured natural frequencies [Hz] (sequence of `count`
      values) that replace the analytic ones; the analytic shapes are kept.
    - `damping_ratio`: viscous damping ratio per mode (number or sequence of `count` values).
    - `quadrature_points`: Gauss-Legendre points along the span (default `max(24, 6 count)`);
      one chordwise point at x = 0 suffices because the shapes do not vary along the chord.

    **Returns:** `Modes`. Modal strain at a gauge is $-z_g$ times the curvature
    $\\phi_k''$ averaged over the grid, which is exactly
    $-z_g[\\phi_k'(s_2) - \\phi_k'(s_1)]/(s_2 - s_1)$ for a grid on $[s_1, s_2]$, with
    $z_g = t/2 + h_g$ the grid height above the mid-plane (times $\\cos^2\\beta$ for a gauge at
    the angle $\\beta$ to the span).
    """
    count = check_count(count)
    if not wing.uniform:
        raise InputError(
            "modes.source = 'cantilever' needs a uniform wing (no wing.layers, no per-station "
            "values); use modes.source = 'beam'"
        )
    if quadrature_points is not None and (
        not isinstance(quadrature_points, (int, np.integer)) or quadrature_points < 2
    ):
        raise InputError(
            f"modes.quadrature_points must be an integer >= 2, got {quadrature_points!r}"
        )
    nq = int(quadrature_points) if quadrature_points is not None else max(24, 6 * count)
    # one compiled function for the whole construction: eagerly, its ~60 small operations
    # each took a trace, a lowering and a cache lookup, 0.42 s of `flapjax fit`'s start on 2
    # CPU cores (compiled, with a warm cache: 0.06 s)
    modes = _cantilever_modes(wing, count, nq, _damping(damping_ratio, count))
    return modes.with_measured(natural_frequency_hz)


@eqx.filter_jit
def _cantilever_modes(wing: Wing, count: int, nq: int, damping) -> Modes:
    """The body of `cantilever_modes` (`count`, `nq` static; the wing's arrays traced)."""
    betas = cantilever_betas(count)[:, None]
    L = wing.span
    m = wing.mass_per_length * L
    xi_gl, w_gl = np.polynomial.legendre.leggauss(nq)
    xi = 0.5 * (xi_gl + 1.0)
    psi, _, _ = _cantilever_shape(jnp.asarray(betas), jnp.asarray(xi))
    sqrt_m = jnp.sqrt(m)
    shape = psi / sqrt_m
    psi_tip, _, _ = _cantilever_shape(jnp.asarray(betas), jnp.ones(1))
    tip_shape = psi_tip[:, 0] / sqrt_m
    y = wing.root_offset + L * jnp.asarray(xi)
    wq = L * jnp.asarray(0.5 * w_gl)
    mu = wing.mass_per_length
    # chord centre (0 unless a uniform wing moves its leading edge off chord/2).
    x_c = 0.0 if wing.leading_edge is None else wing.leading_edge - wing.chord / 2

    if wing.gauges:
        s1 = jnp.stack([(g.y - g.length / 2) / L for g in wing.gauges])
        s2 = jnp.stack([(g.y + g.length / 2) / L for g in wing.gauges])
        _, d1, _ = _cantilever_shape(jnp.asarray(betas), s1)
        _, d2, _ = _cantilever_shape(jnp.asarray(betas), s2)
        # phi' = beta psi'(xi)/(L sqrt m); mean curvature = delta slope / grid length.
        mean_curv = (betas * (d2 - d1)) / (L * sqrt_m)  # (n, g), times grid length

        def curvature(g):
            i = wing.gauges.index(g)
            zg = (wing.thickness / 2 + g.grid_height) * (1.0 if g.side == "top" else -1.0)
            return -zg * mean_curv[:, i] / g.length

        gauge_strain = gauge_strain_rows(wing, curvature, None)
    else:
        gauge_strain = jnp.zeros((0, count))

    analytic = jnp.asarray(betas[:, 0] ** 2) * jnp.sqrt(wing.bending_stiffness / (mu * L**4))
    modes = Modes(
        natural_frequency=analytic,
        damping_ratio=damping,
        x=jnp.full(nq, 1.0) * x_c,
        y=y,
        area=wq * wing.chord,
        shape=shape,
        mass_moment_0=shape @ (wq * mu),
        mass_moment_x=x_c * (shape @ (wq * mu)),
        mass_moment_y=shape @ (wq * mu * y),
        tip_shape=tip_shape,
        gauge_strain=gauge_strain,
        tip_twist=jnp.zeros(count),
        shape_dx=jnp.zeros_like(shape),
        chord=jnp.full(nq, 1.0) * wing.chord,
        leading_edge=jnp.full(nq, 1.0) * (x_c + wing.chord / 2),
        gauge_names=wing.gauge_names,
        character=("bending",) * count,
    )
    return modes
