r"""Harmonic analysis of periodic signals.

For N uniform samples $x_j$ of one period, the discrete Fourier coefficients are
$X_n = \sum_j x_j e^{-2\pi i n j/N}$. The real amplitude of harmonic n (n >= 1) is
$|c_n| = 2|X_n|/N$, so that $x(t) = c_0 + \sum_n |c_n|\cos(n\omega t + \varphi_n)$, and the
peak-to-peak value of that harmonic is $2|c_n|$ (the convention of Table 3 and Figs. 7-8 of
`000_458aeb0ddcb5d5c1.txt`).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np


def harmonic_coefficients(x, orders):
    """Complex amplitudes $c_n = 2X_n/N$ of harmonics `orders` of one period along the last axis."""
    x = jnp.asarray(x)
    N = x.shape[-1]
    orders = tuple(int(k) for k in np.atleast_1d(orders))
    if any(k < 1 or k >= N / 2 for k in orders):
        raise ValueError(f"harmonic orders must be in 1..{N // 2 - 1}, got {orders}")
    X = jnp.fft.rfft(x, axis=-1)
    return 2.0 * X[..., list(orders)] / N


def peak_to_peak(x, orders):
    """Peak-to-peak $2|c_n|$ of harmonics `orders` of one period of samples (last axis)."""
    return 2.0 * jnp.abs(harmonic_coefficients(x, orders))
