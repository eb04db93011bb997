r"""Free-decay (ring-down) fitting: natural frequency and damping ratio of a released wing.

Model of a segment starting at $t_0$ (`004_...txt` ch. 4, twisted-wing release test):

$$x(t) = a(t)\cos(\omega_d (t - t_0) + \varphi) + c, \qquad \omega_d = \omega_n\sqrt{1-\zeta^2},$$

with the linear (viscous) envelope $a(t) = A e^{-\zeta\omega_n (t-t_0)}$, or, with
`quadratic=True`, the envelope of $\dot a = -\zeta\omega_n a - \beta a^2$ (an amplitude-dependent,
aerodynamic damping: in air the decay rate grows with amplitude, `000_...txt`),

$$a(t) = \frac{\lambda A e^{-\lambda(t-t_0)}}{\lambda + \beta A (1 - e^{-\lambda (t-t_0)})},
\qquad \lambda = \zeta\omega_n.$$

Fitted by nonlinear least squares (`scipy.optimize.least_squares`) on the raw samples (gaps need
no resampling); standard errors from the Gauss-Newton covariance $s^2 (J^\top J)^{-1}$ with
$s^2$ the residual variance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .errors import InputError
from .signal import estimate_fundamental


@dataclass
class RingdownFit:
    """Result of `fit_ringdown`. Frequencies in Hz, `amplitude` and `offset` in signal units,
    `phase` in rad, `beta` in 1/(signal unit s) (0 unless quadratic)."""

    natural_frequency_hz: float
    damping_ratio: float
    amplitude: float
    phase: float
    offset: float
    beta: float
    stderr: dict
    start: float
    stop: float
    rms_residual: float
    samples: int

    def as_dict(self) -> dict:
        return {
            "natural_frequency_hz": self.natural_frequency_hz,
            "damping_ratio": self.damping_ratio,
            "amplitude": self.amplitude,
            "phase": self.phase,
            "offset": self.offset,
            "beta": self.beta,
            "stderr": self.stderr,
            "start_s": self.start,
            "stop_s": self.stop,
            "rms_residual": self.rms_residual,
            "samples": self.samples,
        }


def _model(p, t, quadratic):
    fn, zeta, A, phi, c = p[:5]
    beta = p[5] if quadratic else 0.0
    wn = 2 * np.pi * fn
    lam = zeta * wn
    wd = wn * np.sqrt(max(1 - zeta * zeta, 1e-12))
    e = np.exp(-lam * t)
    env = A * e if not quadratic else lam * A * e / (lam + beta * A * (1 - e))
    return env * np.cos(wd * t + phi) + c


def fit_ringdown(t, x, *, start=None, stop=None, quadratic=False) -> RingdownFit:
    """Fit one free decay between `start` and `stop` [s] (default: the whole record).

    **Returns:** `RingdownFit` with standard errors (`stderr` keys as the attributes).
    """

    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    lo = t[0] if start is None else start
    hi = t[-1] if stop is None else stop
    sel = (t >= lo) & (t <= hi)
    if sel.sum() < 20:
        raise InputError(f"ring-down segment [{lo:g}, {hi:g}] s has {int(sel.sum())} samples")
    ts, xs = t[sel] - t[sel][0], x[sel]
    c0 = float(np.median(xs))
    f0 = estimate_fundamental(ts, xs - c0, harmonics=1)
    # envelope decay from the RMS of the first and last thirds
    n3 = max(len(ts) // 3, 5)
    r1 = np.sqrt(2) * np.std(xs[:n3])
    r2 = np.sqrt(2) * np.std(xs[-n3:])
    dt = ts[-n3:].mean() - ts[:n3].mean()
    lam = max(np.log(max(r1, 1e-300) / max(r2, 1e-300)) / max(dt, 1e-12), 1e-6)
    zeta0 = min(lam / (2 * np.pi * f0), 0.5)
    A0 = r1 * np.exp(lam * ts[:n3].mean())
    c, *_ = np.linalg.lstsq(np.stack([np.cos(2 * np.pi * f0 * ts) * np.exp(-lam * ts),
                                      np.sin(2 * np.pi * f0 * ts) * np.exp(-lam * ts)], 1),
                            xs - c0, rcond=None)
    phi0 = float(np.arctan2(-c[1], c[0]))
    A0 = float(np.hypot(*c)) or A0
    p0 = [f0, zeta0, A0, phi0, c0] + ([0.0] if quadratic else [])
    lower = [0.0, 0.0, 0.0, -np.inf, -np.inf] + ([0.0] if quadratic else [])
    upper = [np.inf, 0.99, np.inf, np.inf, np.inf] + ([np.inf] if quadratic else [])
    res = least_squares(lambda p: _model(p, ts, quadratic) - xs, p0, bounds=(lower, upper),
                        x_scale="jac", xtol=1e-12, ftol=1e-12, gtol=1e-12)
    p = res.x
    dof = max(len(ts) - len(p), 1)
    s2 = float(np.sum(res.fun**2) / dof)
    try:
        cov = s2 * np.linalg.inv(res.jac.T @ res.jac)
        se = np.sqrt(np.maximum(np.diag(cov), 0))
    except np.linalg.LinAlgError:
        se = np.full(len(p), np.nan)
    names = ["natural_frequency_hz", "damping_ratio", "amplitude", "phase", "offset"] + (
        ["beta"] if quadratic else [])
    phase = float((p[3] + np.pi) % (2 * np.pi) - np.pi)
    return RingdownFit(
        natural_frequency_hz=float(p[0]), damping_ratio=float(p[1]), amplitude=float(p[2]),
        phase=phase, offset=float(p[4]), beta=float(p[5]) if quadratic else 0.0,
        stderr={k: float(v) for k, v in zip(names, se, strict=True)},
        start=float(t[sel][0]), stop=float(t[sel][-1]),
        rms_residual=float(np.sqrt(np.mean(res.fun**2))), samples=int(sel.sum()),
    )


def find_decays(t, x, *, min_ratio=4.0, min_cycles=5, frequency_hz=None):
    """Segments (start, stop) [s] of a record where the oscillation decays freely: from a peak
    of the envelope until it has fallen by `min_ratio` (or the envelope rises again), lasting at
    least `min_cycles` periods of the dominant frequency."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float) - np.median(x)
    f = frequency_hz or estimate_fundamental(t, x, harmonics=1)
    T = 1.0 / f
    # envelope: max |x| in windows of one period, on a one-period grid
    edges = np.arange(t[0], t[-1] + T, T)
    idx = np.searchsorted(t, edges)
    env = np.array([np.max(np.abs(x[a:b])) if b > a else 0.0 for a, b in zip(idx[:-1], idx[1:],
                                                                            strict=True)])
    floor = np.median(env) if env.size else 0.0
    segs = []
    i = 0
    while i < env.size - min_cycles:
        if env[i] > 2 * floor and env[i] >= env[max(i - 1, 0)] and env[i] >= env[i + 1]:
            j = i + 1
            while j < env.size and env[j] <= env[j - 1] * 1.05 and env[j] > env[i] / 50:
                j += 1
            if j - i >= min_cycles and env[i] / max(env[j - 1], 1e-300) >= min_ratio:
                a, b = idx[i], idx[i + 1]
                start = t[a + int(np.argmax(np.abs(x[a:b])))]  # the largest swing: release
                segs.append((float(start), float(edges[j - 1] + T / 2)))
                i = j
                continue
        i += 1
    return segs
