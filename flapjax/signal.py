r"""Harmonic analysis of periodic signals.

For N uniform samples $x_j$ of one period, the discrete Fourier coefficients are
$X_n = \sum_j x_j e^{-2\pi i n j/N}$. The real amplitude of harmonic n (n >= 1) is
$|c_n| = 2|X_n|/N$, so that $x(t) = c_0 + \sum_n |c_n|\cos(n\omega t + \varphi_n)$, and the
peak-to-peak value of that harmonic is $2|c_n|$ (the convention of Table 3 and Figs. 7-8 of
`000_458aeb0ddcb5d5c1.txt`).

Spectral scalings (`SCALINGS`, the factor on $|c_n|$): `pp` $= 2|c_n|$ (peak-to-peak, the
default), `amplitude` $= |c_n|$, and `dft` $= |X_n|/N = |c_n|/2$, the magnitude of one bin of a
two-sided DFT divided by the number of samples (for $x_j = |c_n|\cos(2\pi n j/N + \varphi)$,
$X_n = N |c_n| e^{i\varphi}/2$). So `pp` is 4 times `dft`.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ._io import write_text
from .errors import InputError

#: factor on the real amplitude $|c_n|$ of each spectral scaling (module docstring).
SCALINGS = {"pp": 2.0, "amplitude": 1.0, "dft": 0.5}
#: units text of each scaling (for JSON and tables).
SCALING_UNITS = {"pp": "peak-to-peak (2|c_n|)", "amplitude": "amplitude (|c_n|)",
                 "dft": "|X_n|/N of a two-sided DFT (|c_n|/2)"}


def check_scaling(scaling) -> str:
    """`scaling` if it is one of `SCALINGS`, else a one-line `InputError`."""
    if not isinstance(scaling, str) or scaling not in SCALINGS:
        raise InputError(f"scaling must be one of {', '.join(SCALINGS)}, got {scaling!r}")
    return scaling


def scale(pp, scaling: str = "pp"):
    """Peak-to-peak values `pp` ($2|c_n|$) in the spectral scaling `scaling` (`SCALINGS`)."""
    return pp * (SCALINGS[check_scaling(scaling)] / 2.0)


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


def harmonic_magnitude(x, orders, scaling: str = "pp"):
    """Magnitude of harmonics `orders` of one period of samples (last axis) in the spectral
    scaling `scaling`: `pp` $2|c_n|$, `amplitude` $|c_n|$ or `dft` $|X_n|/N$."""
    return SCALINGS[check_scaling(scaling)] * jnp.abs(harmonic_coefficients(x, orders))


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
    # normal equations where they are well conditioned (much faster than an SVD on long
    # records; cond(A^T A) < 1e8 keeps ~8 digits), else the SVD solution
    G = A.T @ A
    if np.linalg.cond(G) < 1e8:
        coef = np.linalg.solve(G, A.T @ x)
    else:
        coef, *_ = np.linalg.lstsq(A, x, rcond=None)
    c = coef[1::2] - 1j * coef[2::2]
    resid = x - A @ coef
    return c, coef[0], float(np.sqrt(np.mean(resid**2)))


def _harmonic_power(t, x, f, harmonics):
    r"""Explained power $\lVert A c\rVert^2 = c^\top A^\top x$ of the least-squares fit
    $c$ of `harmonics` harmonics of `f` (and a mean) to (t, x), by the normal equations; `t`
    centred for conditioning (the power does not depend on the time origin). Its maximum over
    `f` is the least-squares frequency (the residual is $\lVert x\rVert^2$ minus it). The sum of
    squared coefficients $\sum_k |c_k|^2$ is not: where the columns are not orthogonal (a
    window that does not hold whole cycles) its maximum is biased, by 5e-5 relative for a 5 s
    window of an 8 Hz signal with a strong third harmonic. The harmonics' columns come from
    powers of $e^{2\pi i f t}$."""
    e1 = np.exp(2j * np.pi * f * t)
    cols = [np.ones_like(t)]
    e = e1
    for _ in range(harmonics):
        cols += [e.real, e.imag]
        e = e * e1
    A = np.stack(cols, axis=1)
    G = A.T @ A
    b = A.T @ x
    try:
        coef = np.linalg.solve(G, b)
    except np.linalg.LinAlgError:
        coef, *_ = np.linalg.lstsq(A, x, rcond=None)
    return float(coef @ b)


def estimate_fundamental(t, x, *, nominal_hz=None, band=0.3, harmonics=3, tol=1e-6):
    """Fundamental frequency [Hz] of a nearly periodic record.

    The search starts at the largest spectral peak (within `band` x `nominal_hz` of the
    nominal frequency, if given) of the mean-removed, Hann-windowed, zero-padded spectrum of the
    record resampled on its median step, then maximises the power of the least-squares fit of
    `harmonics` harmonics over the frequency (golden section, to `tol` relative).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float) - np.mean(x)
    dt = float(np.median(np.diff(t)))
    tu = np.arange(t[0], t[-1], dt)
    xu = np.interp(tu, t, x)
    # zero padding: 8x for short records, 2x for long ones (the peak bin is then within a
    # quarter of an unpadded bin of the true peak; the golden section refines it)
    pad = 8 if tu.size < 2**16 else 2
    n = pad * int(2 ** np.ceil(np.log2(tu.size)))
    X = np.abs(np.fft.rfft(xu * np.hanning(tu.size), n))
    f = np.fft.rfftfreq(n, dt)
    if nominal_hz is not None:
        sel = (f > nominal_hz * (1 - band)) & (f < nominal_hz * (1 + band))
    else:
        sel = f > 2.0 / (t[-1] - t[0])
    if not sel.any():
        band_text = (f"{nominal_hz * (1 - band):.4g}-{nominal_hz * (1 + band):.4g} Hz around "
                     f"the nominal {nominal_hz:.4g} Hz" if nominal_hz is not None
                     else f"above {2.0 / (t[-1] - t[0]):.4g} Hz")
        raise InputError(f"no frequency of the record in the search band {band_text} (the "
                         f"record resolves {f[1]:.3g}-{f[-1]:.4g} Hz)")
    f0 = f[sel][np.argmax(X[sel])]
    tc = t - 0.5 * (t[0] + t[-1])

    def power(ff):
        return -_harmonic_power(tc, x, ff, harmonics)

    lo, hi = f0 - 2 * (f[1] - f[0]), f0 + 2 * (f[1] - f[0])
    g = (np.sqrt(5) - 1) / 2
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    pa, pb = power(a), power(b)
    while hi - lo > tol * f0:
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

    **Attributes** (over the windows used, see `windowed_harmonics`): `window_start` [s] (W,),
    `frequency` [Hz] (W,) the fundamental per window, `orders` (K,), `amplitude` (W, K) real
    amplitudes $|c_n|$, `phase` (W, K) [rad], `pp` (W, K) peak-to-peak $2|c_n|$ in the units of
    the signal; `mean_pp`, `std_pp` (K,) over windows (sample standard deviation, ddof=1);
    `scaling` (`SCALINGS`) with `value`, `mean_value`, `std_value` the same in that scaling;
    `mean_frequency`, `std_frequency`; `relative_phase` (W, K) $= \\varphi_k - k\\varphi_1$
    (needs order 1), with its circular mean and standard deviation `mean_relative_phase`,
    `std_relative_phase` [rad]. `rejected` lists the windows left out (dicts with `start_s`,
    `stop_s`, `reason`, and `frequency_hz`, `value_1w` where it was fitted); `rows` every
    window (`windows_csv`).
    """

    def __init__(self, window_start, frequency, orders, coeffs, *, scaling="pp", rejected=(),
                 rows=None, window_s=None):
        self.window_start = np.asarray(window_start)
        self.frequency = np.asarray(frequency)
        self.orders = tuple(orders)
        self.coeffs = np.asarray(coeffs)
        self.scaling = check_scaling(scaling)
        self.window_s = window_s
        self.rejected = list(rejected)
        self.rows = list(rows) if rows is not None else None
        self.amplitude = np.abs(self.coeffs)
        self.phase = np.angle(self.coeffs)
        self.pp = 2 * self.amplitude
        ddof = 1 if len(self.frequency) > 1 else 0
        self.mean_pp = self.pp.mean(axis=0)
        self.std_pp = self.pp.std(axis=0, ddof=ddof)
        self.value = scale(self.pp, self.scaling)
        self.mean_value = scale(self.mean_pp, self.scaling)
        self.std_value = scale(self.std_pp, self.scaling)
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
        """JSON-ready summary; each harmonic's magnitude is under the key of `scaling`
        (`pp` by default) with `std` in the same scaling."""
        return {
            "frequency_hz": self.mean_frequency,
            "frequency_std_hz": self.std_frequency,
            "windows": int(len(self.frequency)),
            "scaling": self.scaling,
            "harmonics": {str(k): {self.scaling: float(m), "std": float(s),
                                   "relative_phase": float(p), "relative_phase_std": float(q)}
                          for k, m, s, p, q in zip(self.orders, self.mean_value, self.std_value,
                                                   self.mean_relative_phase,
                                                   self.std_relative_phase, strict=True)},
            "rejected_windows": self.rejected,
        }

    def windows_csv(self) -> str:
        """The per-window table as CSV text: start_s, stop_s, samples, frequency_hz, then per
        order `{k}w_{scaling}` and `{k}w_phase_rad`, then `used` (0/1) and `reason`."""
        rows = self.rows or []
        head = ["start_s", "stop_s", "samples", "frequency_hz"]
        for k in self.orders:
            head += [f"{k}w_{self.scaling}", f"{k}w_phase_rad"]
        lines = [",".join([*head, "used", "reason"])]
        for r in rows:
            cells = [f"{r['start_s']:.6f}", f"{r['stop_s']:.6f}", str(r["samples"]),
                     f"{r['frequency_hz']:.6f}"]
            for v, ph in zip(r["values"], r["phases"], strict=True):
                cells += [f"{v:.6f}", f"{ph:.6f}"]
            reason = r["reason"].replace('"', "'")
            lines.append(",".join([*cells, str(int(r["used"])), f'"{reason}"']))
        return "\n".join(lines) + "\n"

    def write_windows_csv(self, path) -> None:
        """Write `windows_csv()` to `path` (atomically, `flapjax._io`)."""
        write_text(path, self.windows_csv())


#: steady-window rule of `windowed_harmonics`: tolerances on the 1w amplitude and the frequency
#: (relative to the median window, or `ROBUST_K` robust standard deviations if larger), and on
#: the change of the 1w amplitude between the two halves of a window.
STEADY_AMPLITUDE_TOL = 0.10
STEADY_FREQUENCY_TOL = 0.01
STEADY_HALVES_TOL = 0.10
ROBUST_K = 5.0


def _steady_reasons(freq, amp, halves):
    """Reason (or "") each window is not steady: 1w amplitude changing within the window, or
    frequency / 1w amplitude away from the median window (needs >= 3 windows)."""
    n = len(freq)
    reasons = [""] * n
    ok = np.isfinite(freq)
    if ok.sum() >= 3:
        mf, ma = np.median(freq[ok]), np.median(amp[ok])
        sf = max(ROBUST_K * 1.4826 * np.median(np.abs(freq[ok] - mf)), STEADY_FREQUENCY_TOL * mf)
        sa = max(ROBUST_K * 1.4826 * np.median(np.abs(amp[ok] - ma)), STEADY_AMPLITUDE_TOL * ma)
    for w in range(n):
        if not ok[w]:
            continue
        why = []
        if ok.sum() >= 3 and abs(amp[w] - ma) > sa:
            why.append(f"1w {100 * abs(amp[w] / ma - 1):.0f} % "
                       f"{'below' if amp[w] < ma else 'above'} the median window")
        if ok.sum() >= 3 and abs(freq[w] - mf) > sf:
            why.append(f"frequency {100 * abs(freq[w] / mf - 1):.1f} % "
                       f"{'below' if freq[w] < mf else 'above'} the median window")
        if halves[w] > STEADY_HALVES_TOL:
            why.append(f"1w changes by {100 * halves[w]:.0f} % between the window's halves")
        reasons[w] = "; ".join(why)
    return reasons


def windowed_harmonics(t, x, *, orders=(1, 2, 3), window_s=5.0, start_s=None, stop_s=None,
                       nominal_hz=None, frequency_hz=None, all_windows=False, scaling="pp"):
    """Harmonic amplitudes and phases of a record in consecutive windows (`004_...txt` ch. 4.2:
    5 s windows, mean and standard deviation of the peaks over windows).

    In each window the fundamental is estimated (`estimate_fundamental`, near the whole-record
    estimate) unless `frequency_hz` is given, and the harmonics are least-squares fitted on the
    raw (possibly irregular) samples, which avoids the leakage of a DFT whose window is not a
    whole number of periods.

    Only steady windows are averaged (unless `all_windows`): a window is left out when its
    fundamental or its 1w amplitude is away from the median window (by more than
    `STEADY_FREQUENCY_TOL` / `STEADY_AMPLITUDE_TOL` relative, or `ROBUST_K` robust standard
    deviations, whichever is larger; with >= 3 windows), when its 1w amplitude changes by more
    than `STEADY_HALVES_TOL` between its two halves, or when it has too few samples (a logger
    gap). Rejected windows before the first used one are `start-up`, after the last `run-out`,
    others `outlier`; `HarmonicTable.rejected` lists them with the reason. `scaling` is the
    spectral scaling of `HarmonicTable.value` (`SCALINGS`).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    scaling = check_scaling(scaling)
    orders = tuple(orders)
    lo = t[0] if start_s is None else start_s
    hi = t[-1] if stop_s is None else stop_s
    if not window_s > 0:
        raise InputError(f"window must be positive, got {window_s!r}")
    n_win = int(np.floor((hi - lo) / window_s + 1e-9))
    if n_win < 1:
        raise InputError(f"no complete {window_s:g} s window between {lo:g} and {hi:g} s")
    if frequency_hz is None:
        i0, i1 = np.searchsorted(t, lo, side="left"), np.searchsorted(t, hi, side="right")
        # the whole-record estimate only centres each window's search (band 5 %)
        f_all = estimate_fundamental(t[i0:i1], x[i0:i1], nominal_hz=nominal_hz, tol=1e-4)
    starts = lo + window_s * np.arange(n_win)
    bounds = np.searchsorted(t, np.append(starts, starts[-1] + window_s), side="left")
    need = 4 * max(orders) + 2
    K = len(orders)
    freq = np.full(n_win, np.nan)
    coeffs = np.full((n_win, K), np.nan + 0j)
    halves = np.zeros(n_win)
    counts = np.diff(bounds)
    for w in range(n_win):
        a, b = bounds[w], bounds[w + 1]
        if b - a < need:
            if all_windows:
                raise InputError(f"window at {starts[w]:g} s has too few samples ({b - a})")
            continue
        tw, xw = t[a:b] - starts[w], x[a:b]
        f0 = frequency_hz or estimate_fundamental(tw, xw, nominal_hz=f_all, band=0.05)
        c, _, _ = fit_sinusoids(tw, xw, [k * f0 for k in orders])
        freq[w], coeffs[w] = f0, c
        m = np.searchsorted(tw, 0.5 * window_s)
        if 1 in orders and min(m, b - a - m) >= 2 * need:
            h1 = abs(fit_sinusoids(tw[:m], xw[:m], [f0])[0][0])
            h2 = abs(fit_sinusoids(tw[m:], xw[m:], [f0])[0][0])
            halves[w] = abs(h2 - h1) / max(0.5 * (h1 + h2), 1e-300)
    j1 = orders.index(1) if 1 in orders else 0
    reasons = _steady_reasons(freq, np.abs(coeffs[:, j1]), halves)
    for w in np.flatnonzero(~np.isfinite(freq)):
        reasons[w] = f"too few samples ({counts[w]}, a logger gap)"
    steady = np.array([not r for r in reasons])
    used = np.isfinite(freq) if all_windows else steady
    if not used.any():
        raise InputError(f"no steady {window_s:g} s window between {lo:g} and {hi:g} s ("
                         f"{reasons[0]}); all_windows (--all-windows) keeps them")
    first, last = np.flatnonzero(steady if steady.any() else used)[[0, -1]]
    rows, rejected = [], []
    for w in range(n_win):
        kind = "start-up" if w < first else "run-out" if w > last else "outlier"
        reason = "" if steady[w] else f"{kind}: {reasons[w]}"
        vals = scale(2 * np.abs(coeffs[w]), scaling)
        rows.append({"start_s": float(starts[w]), "stop_s": float(starts[w] + window_s),
                     "samples": int(counts[w]), "frequency_hz": float(freq[w]),
                     "values": vals.tolist(), "phases": np.angle(coeffs[w]).tolist(),
                     "used": bool(used[w]), "reason": reason})
        if not used[w]:
            r = {"start_s": float(starts[w]), "stop_s": float(starts[w] + window_s),
                 "reason": reason}
            if np.isfinite(freq[w]):  # fitted (not a window left with too few samples)
                r.update(frequency_hz=float(freq[w]), value_1w=float(vals[j1]))
            rejected.append(r)
    return HarmonicTable(starts[used], freq[used], orders, coeffs[used], scaling=scaling,
                         rejected=rejected, rows=rows, window_s=window_s)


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
