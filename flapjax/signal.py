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

from .errors import InputError


def harmonic_coefficients(x, orders):
    """Complex amplitudes $c_n = 2X_n/N$ of harmonics `orders` of one period along the last axis."""
    x = jnp.asarray(x)
    N = x.shape[-1]
    orders = tuple(int(k) for k in np.atleast_1d(orders))
    if any(k < 1 or k >= N / 2 for k in orders):
        raise InputError(f"harmonic orders must be in 1..{N // 2 - 1}, got {orders}")
    X = jnp.fft.rfft(x, axis=-1)
    return 2.0 * X[..., list(orders)] / N


def peak_to_peak(x, orders):
    """Peak-to-peak $2|c_n|$ of harmonics `orders` of one period of samples (last axis)."""
    return 2.0 * jnp.abs(harmonic_coefficients(x, orders))


# --- measured records ------------------------------------------------------------------------


def _design(t, freqs):
    cols = [np.ones_like(t)]
    for f in freqs:
        w = 2 * np.pi * f * t
        cols += [np.cos(w), np.sin(w)]
    return np.stack(cols, axis=1)


def fit_sinusoids(t, x, freqs):
    """Least-squares fit $x \\approx c_0 + \\sum_k \\mathrm{Re}(c_k e^{2\\pi i f_k t})$.

    Works on irregular samples (logger gaps need no resampling).

    **Returns:** (complex amplitudes $c_k$, shape (K,): $|c_k|$ is the real amplitude and
    $\\arg c_k$ the phase of the cosine; the mean $c_0$; the residual RMS).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    A = _design(t, freqs)
    coef, *_ = np.linalg.lstsq(A, x, rcond=None)
    c = coef[1::2] - 1j * coef[2::2]
    resid = x - A @ coef
    return c, coef[0], float(np.sqrt(np.mean(resid**2)))


def estimate_fundamental(t, x, *, nominal_hz=None, band=0.3, harmonics=3):
    """Fundamental frequency [Hz] of a nearly periodic record.

    The search starts at the largest spectral peak (within `band` x `nominal_hz` of the
    nominal frequency, if given) of the mean-removed, Hann-windowed, zero-padded spectrum of the
    record resampled on its median step, then maximises the power of the least-squares fit of
    `harmonics` harmonics over the frequency (golden section, to 1e-6 relative).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float) - np.mean(x)
    dt = float(np.median(np.diff(t)))
    tu = np.arange(t[0], t[-1], dt)
    xu = np.interp(tu, t, x)
    n = 8 * int(2 ** np.ceil(np.log2(tu.size)))
    X = np.abs(np.fft.rfft(xu * np.hanning(tu.size), n))
    f = np.fft.rfftfreq(n, dt)
    if nominal_hz is not None:
        sel = (f > nominal_hz * (1 - band)) & (f < nominal_hz * (1 + band))
    else:
        sel = f > 2.0 / (t[-1] - t[0])
    if not sel.any():
        raise InputError("no frequency in the search band")
    f0 = f[sel][np.argmax(X[sel])]

    def power(ff):
        c, _, _ = fit_sinusoids(t, x, [k * ff for k in range(1, harmonics + 1)])
        return -float(np.sum(np.abs(c) ** 2))

    lo, hi = f0 - 2 * (f[1] - f[0]), f0 + 2 * (f[1] - f[0])
    g = (np.sqrt(5) - 1) / 2
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    pa, pb = power(a), power(b)
    while hi - lo > 1e-6 * f0:
        if pa < pb:
            hi, b, pb = b, a, pa
            a = hi - g * (hi - lo)
            pa = power(a)
        else:
            lo, a, pa = a, b, pb
            b = lo + g * (hi - lo)
            pb = power(b)
    return 0.5 * (lo + hi)


class HarmonicTable:
    """Harmonics of a measured record per window, with mean and standard deviation.

    **Attributes:** `window_start` [s] (W,), `frequency` [Hz] (W,) the fundamental per window,
    `orders` (K,), `amplitude` (W, K) real amplitudes, `phase` (W, K) [rad], `pp` (W, K)
    peak-to-peak $2|c_n|$ in the units of the signal; `mean_pp`, `std_pp` (K,) over windows
    (sample standard deviation, ddof=1); `mean_frequency`, `std_frequency`;
    `relative_phase` (W, K) $= \\varphi_k - k\\varphi_1$ (needs order 1), with its circular mean
    and standard deviation `mean_relative_phase`, `std_relative_phase` [rad].
    """

    def __init__(self, window_start, frequency, orders, coeffs):
        self.window_start = np.asarray(window_start)
        self.frequency = np.asarray(frequency)
        self.orders = tuple(orders)
        self.coeffs = np.asarray(coeffs)
        self.amplitude = np.abs(self.coeffs)
        self.phase = np.angle(self.coeffs)
        self.pp = 2 * self.amplitude
        ddof = 1 if len(self.frequency) > 1 else 0
        self.mean_pp = self.pp.mean(axis=0)
        self.std_pp = self.pp.std(axis=0, ddof=ddof)
        self.mean_frequency = float(self.frequency.mean())
        self.std_frequency = float(self.frequency.std(ddof=ddof))
        # phase of harmonic k relative to k times the fundamental's: independent of where a
        # window starts, so it can be averaged (circular mean and standard deviation)
        k = np.asarray(self.orders, dtype=float)
        rel = self.phase - k[None, :] * self.phase[:, :1] if 1 in self.orders else self.phase
        z = np.exp(1j * rel)
        self.relative_phase = np.angle(z)
        zm = z.mean(axis=0)
        self.mean_relative_phase = np.angle(zm)
        self.std_relative_phase = np.sqrt(np.maximum(-2 * np.log(np.abs(zm) + 1e-300), 0))

    def as_dict(self) -> dict:
        return {
            "frequency_hz": self.mean_frequency,
            "frequency_std_hz": self.std_frequency,
            "windows": int(len(self.frequency)),
            "harmonics": {str(k): {"pp": float(m), "std": float(s), "relative_phase": float(p),
                                   "relative_phase_std": float(q)}
                          for k, m, s, p, q in zip(self.orders, self.mean_pp, self.std_pp,
                                                   self.mean_relative_phase,
                                                   self.std_relative_phase, strict=True)},
        }


def windowed_harmonics(t, x, *, orders=(1, 2, 3), window_s=5.0, start_s=None, stop_s=None,
                       nominal_hz=None, frequency_hz=None):
    """Harmonic amplitudes and phases of a record in consecutive windows (`004_...txt` ch. 4.2:
    5 s windows, mean and standard deviation of the peaks over windows).

    In each window the fundamental is estimated (`estimate_fundamental`, near the whole-record
    estimate) unless `frequency_hz` is given, and the harmonics are least-squares fitted on the
    raw (possibly irregular) samples, which avoids the leakage of a DFT whose window is not a
    whole number of periods.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    lo = t[0] if start_s is None else start_s
    hi = t[-1] if stop_s is None else stop_s
    if not window_s > 0:
        raise InputError(f"window must be positive, got {window_s!r}")
    n_win = int(np.floor((hi - lo) / window_s + 1e-9))
    if n_win < 1:
        raise InputError(f"no complete {window_s:g} s window between {lo:g} and {hi:g} s")
    if frequency_hz is None:
        sel = (t >= lo) & (t <= hi)
        f_all = estimate_fundamental(t[sel], x[sel], nominal_hz=nominal_hz)
    starts, freqs, coeffs = [], [], []
    for w in range(n_win):
        a = lo + w * window_s
        sel = (t >= a) & (t < a + window_s)
        if sel.sum() < 4 * max(orders) + 2:
            raise InputError(f"window at {a:g} s has too few samples ({int(sel.sum())})")
        f0 = frequency_hz or estimate_fundamental(t[sel], x[sel], nominal_hz=f_all, band=0.05)
        c, _, _ = fit_sinusoids(t[sel] - a, x[sel], [k * f0 for k in orders])
        starts.append(a)
        freqs.append(f0)
        coeffs.append(c)
    return HarmonicTable(starts, freqs, orders, coeffs)


def sidebands(t, x, f_carrier, f_mod, *, window_s=5.0, start_s=None, stop_s=None):
    """Amplitudes at the carrier and its sidebands f_c - f_m, f_c + f_m (e.g. flapping at f_f on
    a rig rotating at f_r, `004_...txt` Table 5.1), per window, by one least-squares fit.

    **Returns:** dict with `frequencies` (3,) [Hz] and `amplitude_mean`, `amplitude_std` (3,)
    over windows (real amplitudes, signal units).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    lo = t[0] if start_s is None else start_s
    hi = t[-1] if stop_s is None else stop_s
    freqs = [f_carrier - f_mod, f_carrier, f_carrier + f_mod]
    n_win = int(np.floor((hi - lo) / window_s + 1e-9))
    if n_win < 1:
        raise InputError(f"no complete {window_s:g} s window between {lo:g} and {hi:g} s")
    amps = []
    for w in range(n_win):
        a = lo + w * window_s
        sel = (t >= a) & (t < a + window_s)
        c, _, _ = fit_sinusoids(t[sel], x[sel], freqs)
        amps.append(np.abs(c))
    amps = np.asarray(amps)
    ddof = 1 if n_win > 1 else 0
    return {"frequencies": np.asarray(freqs), "amplitude_mean": amps.mean(0),
            "amplitude_std": amps.std(0, ddof=ddof), "windows": n_win}
