r"""Free-decay (ring-down) fitting: natural frequency and damping ratio of a released wing.

Model of a segment starting at $t_0$ (`004_...txt` ch. 4, twisted-wing release test):

$$x(t) = a(t)\cos(\omega_d (t - t_0) + \varphi) + c + d\,(t - t_0), \qquad
\omega_d = \omega_n\sqrt{1-\zeta^2},$$

with a linear baseline drift d, the linear (viscous) envelope $a(t) = A e^{-\zeta\omega_n (t-t_0)}$,
or, with `quadratic=True`, the envelope of $\dot a = -\zeta\omega_n a - \beta a^2$ (an
amplitude-dependent, aerodynamic damping: in air the decay rate grows with amplitude,
`000_...txt`),

$$a(t) = \frac{\lambda A e^{-\lambda(t-t_0)}}{\lambda + \beta A (1 - e^{-\lambda (t-t_0)})},
\qquad \lambda = \zeta\omega_n.$$

Fitted by nonlinear least squares (`scipy.optimize.least_squares`) on the raw samples (gaps need
no resampling); standard errors from the Gauss-Newton covariance $s^2 (J^\top J)^{-1}$ with
$s^2$ the residual variance.

**A whole fling test** (`fit_decays`): a record of many hand-flung decays. Each decay is found
from the record alone (`find_decays`): the record is cut into blocks of one period of the
dominant frequency, and in each block the amplitude at that frequency, a mean and the residual
are fitted by linear least squares (robust to logger gaps). A block is an *event* (the hand, not
the free plate) when it holds a sample at the ADC limits (clipping), when its amplitude jumps
above the previous block's by `JUMP` (a free decay only falls, by $e^{-2\pi\zeta}$ per period),
or when its residual is large against its amplitude (contact: the hand's motion is not a
sinusoid). A decay runs from the first block after an event to `END_MARGIN` blocks before the
next event (a hand closing in slowly is seen a block or two late), cut where the amplitude
reaches the noise floor; after a tap (a jump without clipping or contact) it starts at the
largest swing of the jump block. Each decay is fitted with starting
values from its spectral peak and the log decrement of its block amplitudes, then judged by a
quality gate (`gate`): $\zeta > 0$ and determined, $f_n$ near the spectral peak, a residual
small against the decay. A rejected decay keeps its reason and is never a result.

**Damping against amplitude.** With quadratic air damping the equivalent damping ratio grows
linearly with the amplitude a, $\zeta(a) = \zeta_0 + \zeta_1 a$ (a drag $c_2\dot x|\dot x|$
gives $\zeta_1 = 4c_2/(3\pi)$ by harmonic balance), so $\beta = \zeta_1\omega_n$ above. The
linear fit of one decay weighs the log-envelope with $a^2$; for the weighted regression slope of
$\ln a$ over t, integration by parts gives
$\hat\lambda = \int W \lambda\,dt / \int W\,dt$ with $W(t) = \int_t^{T} a^2 (s - \bar s)\,ds
\ge 0$ ($\bar s$ the $a^2$-weighted mean time), hence $\hat\zeta = \zeta_0 + \zeta_1 a_{ref}$
with the *reference amplitude* $a_{ref} = \int W a\,dt/\int W\,dt$ of each decay. The summary
fits $\zeta_0, \zeta_1$ to the accepted decays' $(a_{ref}, \hat\zeta)$ by least squares.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from .errors import InputError
from .signal import estimate_fundamental

#: block-amplitude ratio above which a block is an event (an external input, not a free decay)
JUMP = 1.25
#: blocks (periods) left out before the event that ends a decay
END_MARGIN = 2
#: quality gate: largest |f_n / spectral peak - 1|, residual rms / decay rms, stderr(zeta)/zeta
GATE_FREQUENCY = 0.02
GATE_RESIDUAL = 0.3
GATE_ZETA_STDERR = 0.25


@dataclass
class RingdownFit:
    """Result of `fit_ringdown`. Frequencies in Hz, `amplitude` and `offset` in signal units,
    `phase` in rad, `beta` in 1/(signal unit s) (0 unless quadratic), `drift` in signal units
    per s. `accepted` and `reason` are the quality gate's verdict (`gate`);
    `peak_frequency_hz` the spectral peak of the segment; `reference_amplitude` the amplitude
    the fitted damping belongs to (module docstring)."""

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
    drift: float = 0.0
    peak_frequency_hz: float = float("nan")
    reference_amplitude: float = float("nan")
    rms_decay: float = float("nan")
    success: bool = True
    accepted: bool = True
    reason: str = ""
    params: tuple = field(default=(), repr=False)
    quadratic: bool = False

    def as_dict(self) -> dict:
        """JSON-ready: values that are not known (non-finite) are None."""
        return _clean({
            "natural_frequency_hz": self.natural_frequency_hz,
            "damping_ratio": self.damping_ratio,
            "amplitude": self.amplitude,
            "phase": self.phase,
            "offset": self.offset,
            "drift": self.drift,
            "beta": self.beta,
            "stderr": self.stderr,
            "start_s": self.start,
            "stop_s": self.stop,
            "rms_residual": self.rms_residual,
            "samples": self.samples,
            "peak_frequency_hz": self.peak_frequency_hz,
            "reference_amplitude": self.reference_amplitude,
            "accepted": self.accepted,
            "reason": self.reason,
        })

    def evaluate(self, t):
        """The fitted model at times `t` [s] (absolute, as the record)."""
        t = np.asarray(t, dtype=float)
        return _model(np.asarray(self.params), t - self.start, self.quadratic)


def _known(v) -> bool:
    return not (isinstance(v, float | np.floating) and not np.isfinite(v))


def _clean(obj):
    """`obj` JSON-ready: a value that is not known (a non-finite float, e.g. the standard error
    of a singular fit) is left out of its dict, and is None in a list; None values of a dict
    are left out too."""
    if isinstance(obj, float | np.floating):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items() if v is not None and _known(v)}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    return obj


def _model(p, t, quadratic):
    fn, zeta, A, phi, c, d = p[:6]
    beta = p[6] if quadratic else 0.0
    wn = 2 * np.pi * fn
    lam = zeta * wn
    wd = wn * np.sqrt(max(1 - zeta * zeta, 1e-12))
    e = np.exp(-lam * t)
    env = A * e if not quadratic else lam * A * e / (lam + beta * A * (1 - e))
    return env * np.cos(wd * t + phi) + c + d * t


def _jacobian(p, t):
    """d model / d (fn, zeta, A, phi, c, d) of the linear-envelope model (`_model`)."""
    fn, zeta, A, phi = p[:4]
    wn = 2 * np.pi * fn
    s = np.sqrt(max(1 - zeta * zeta, 1e-12))
    th = wn * s * t + phi
    e = np.exp(-zeta * wn * t)
    ec, es = e * np.cos(th), e * np.sin(th)
    return np.stack([A * t * 2 * np.pi * (-zeta * ec - s * es),
                     A * t * wn * (-ec + zeta / s * es),
                     ec, -A * es, np.ones_like(t), t], axis=1)


def _reference_amplitude(ts, env):
    """$a_{ref}$ of the module docstring on the samples `ts` with envelope `env`."""
    w = env**2
    tbar = np.sum(w * ts) / np.sum(w)
    W = np.cumsum((w * (ts - tbar))[::-1])[::-1]  # sum over j >= i
    k = W[1:] * np.diff(ts)
    return float(np.sum(k * env[1:]) / np.sum(k)) if np.sum(k) > 0 else float(np.mean(env))


def gate(fit: RingdownFit) -> str:
    """Reason why `fit` is not a result ("" if it passes): zeta not positive or at a bound,
    zeta not determined, f_n away from the spectral peak, or a residual large against the
    decay. Thresholds: `GATE_FREQUENCY`, `GATE_RESIDUAL`, `GATE_ZETA_STDERR`."""
    z, se = fit.damping_ratio, fit.stderr.get("damping_ratio", np.nan)
    fn, fp = fit.natural_frequency_hz, fit.peak_frequency_hz
    if not fit.success:
        return "the least-squares fit did not converge"
    if not np.isfinite(z) or z <= 1e-6:
        return f"zeta = {z:.3g} is not positive (no decay in the segment)"
    if z >= 0.5:
        return f"zeta = {z:.3g} is at the bound (not a lightly damped decay)"
    if np.isfinite(fp) and abs(fn / fp - 1) > GATE_FREQUENCY:
        return (f"f_n = {fn:.4g} Hz is {100 * abs(fn / fp - 1):.1f} % from the spectral peak "
                f"{fp:.4g} Hz")
    if not np.isfinite(fit.rms_decay) or fit.rms_residual > GATE_RESIDUAL * fit.rms_decay:
        pct = 100 * fit.rms_residual / fit.rms_decay
        return (f"residual rms {fit.rms_residual:.3g} is {pct:.0f} % of the decay's rms "
                f"{fit.rms_decay:.3g}")
    if not np.isfinite(se) or se > GATE_ZETA_STDERR * z:
        return f"zeta = {z:.3g} is not determined (stderr {se:.2g})"
    return ""


def _block_amplitude(t, x, f, t0=None):
    """Per-period blocks from `t0`: (block start times, amplitude, residual rms, sample
    counts, block index of every sample), by a linear least-squares fit of a mean and
    cos/sin at `f` in each block (vectorised with `np.add.reduceat`)."""
    P = 1.0 / f
    t0 = t[0] if t0 is None else t0
    k = np.floor((t - t0) / P).astype(np.int64)
    nb = int(k[-1]) + 1
    starts = np.searchsorted(k, np.arange(nb))
    tl = t - (t0 + k * P)
    c, s = np.cos(2 * np.pi * f * tl), np.sin(2 * np.pi * f * tl)
    cols = [np.ones_like(t), c, s]
    n = np.add.reduceat(np.ones_like(t), starts)
    present = np.diff(np.append(starts, t.size)) > 0
    G = np.empty((nb, 3, 3))
    r = np.empty((nb, 3))
    for i in range(3):
        r[:, i] = np.add.reduceat(cols[i] * x, starts)
        for j in range(i, 3):
            G[:, i, j] = G[:, j, i] = np.add.reduceat(cols[i] * cols[j], starts)
    n = np.where(present, n, 0)
    expected = P / float(np.median(np.diff(t)))
    ok = present & (n >= max(0.5 * expected, 6))
    coef = np.full((nb, 3), np.nan)
    G_ok = G[ok] + 1e-12 * np.eye(3)
    coef[ok] = np.linalg.solve(G_ok, r[ok][..., None])[..., 0]
    amp = np.hypot(coef[:, 1], coef[:, 2])
    xx = np.add.reduceat(x * x, starts)
    # residual sum of squares = x.x - coef . r (normal equations)
    rss = np.maximum(xx - np.einsum("bi,bi->b", np.nan_to_num(coef), r), 0)
    res = np.where(ok, np.sqrt(rss / np.maximum(n, 1)), np.nan)
    return t0 + P * np.arange(nb), np.where(ok, amp, np.nan), res, n, k


def _dominant_frequency(t, x, nominal_hz=None):
    """Largest peak of the spectrum of dx/dt (the derivative weighs the ringing above the
    hand's slow motion and the drift) of the record resampled on its median step."""
    dt = float(np.median(np.diff(t)))
    tu = np.arange(t[0], t[-1], dt)
    xu = np.diff(np.interp(tu, t, x)) / dt
    n = 2 * int(2 ** np.ceil(np.log2(xu.size)))
    X = np.abs(np.fft.rfft((xu - xu.mean()) * np.hanning(xu.size), n))
    f = np.fft.rfftfreq(n, dt)
    sel = (f > 2.0 / (t[-1] - t[0])) & (f < 0.4 / dt)
    if nominal_hz is not None:
        sel &= (f > 0.7 * nominal_hz) & (f < 1.3 * nominal_hz)
    if not sel.any():
        raise InputError("no frequency in the search band of the ring-down record")
    return float(f[sel][np.argmax(X[sel])])


def _auto_clipped(x):
    """Samples at the record's extreme values where those look like ADC limits: the value
    repeats in runs of at least 2 consecutive samples and occurs at least 3 times."""
    mask = np.zeros(x.size, bool)
    for v in (x.max(), x.min()):
        at = x == v
        if at.sum() >= 3 and np.any(at[1:] & at[:-1]):
            mask |= at
    return mask


@dataclass
class Segment:
    """A candidate decay of `find_decays`: `start` and `stop` (s), the event that starts it and the
    reason it is not fitted ("" if it is)."""

    start: float
    stop: float
    onset: str
    reason: str = ""


def detect_decays(t, x, *, frequency_hz=None, nominal_hz=None, clipped=None, min_cycles=5,
                  min_ratio=1.5, floor_ratio=4.0):
    """Candidate decays of a record (see the module docstring): a list of `Segment`.

    `clipped`: boolean mask of samples at the ADC limits (default: detected, `_auto_clipped`).
    A candidate shorter than `min_cycles` periods, or whose block amplitude falls by less than
    `min_ratio`, keeps its reason; the end is cut where the amplitude falls below
    `floor_ratio` times the noise floor (the median block residual).

    **Returns:** (segments, dominant frequency [Hz]).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.size < 50:
        raise InputError(f"ring-down record has {t.size} samples")
    f = frequency_hz or _dominant_frequency(t, x, nominal_hz)
    clipped = _auto_clipped(x) if clipped is None else np.asarray(clipped, bool)
    if clipped.shape != x.shape:
        raise InputError("clipped mask must have one entry per sample")
    bstart, amp, res, n, k = _block_amplitude(t, x, f)
    nb = amp.size
    valid = np.isfinite(amp)
    noise = float(np.nanmedian(res[valid])) if valid.any() else 0.0
    floor = floor_ratio * noise
    clip_block = np.zeros(nb, bool)
    clip_block[np.unique(k[clipped])] = True
    # jump: above the previous valid block by JUMP (gap blocks are skipped)
    prev = np.full(nb, np.nan)
    idx = np.flatnonzero(valid)
    prev[idx[1:]] = amp[idx[:-1]]
    jump = valid & (amp > JUMP * prev) & (amp - prev > floor)
    irregular = valid & (res > 0.5 * amp) & (res > 3 * noise)
    event = clip_block | jump | irregular
    # the record's start counts as an onset when it begins ringing
    segs = []
    P = 1.0 / f
    b = 0
    while b < nb:
        if event[b] or not valid[b]:
            b += 1
            continue
        onset_kind = ("clipping" if b > 0 and clip_block[b - 1] else "contact" if b > 0 and
                      irregular[b - 1] else "amplitude jump" if b > 0 and jump[b - 1]
                      else "record start" if b == 0 else "gap")
        e = b
        while e + 1 < nb and not event[e + 1]:
            e += 1
        run = np.arange(b, e + 1)
        good = run[valid[run]]
        b_next = e + 1
        if good.size == 0 or amp[good[0]] <= floor:
            b = b_next
            continue
        # end: the last block above the floor, before the amplitude first falls below it
        below = good[amp[good] <= max(floor, amp[good[0]] / 100)]
        # ending at the next event: leave out the last END_MARGIN blocks before it (a hand
        # that closes in slowly is seen an event block or two late)
        last = (below[0] - 1) if below.size else good[-1] - (END_MARGIN if e + 1 < nb else 0)
        last = max(last, good[0])
        start = float(bstart[good[0]])
        if onset_kind == "amplitude jump" and not (clip_block[b - 1] or irregular[b - 1]):
            # an impulse (a tap): the decay starts at the largest swing of the jump block
            i0, i1 = np.searchsorted(k, [b - 1, b])
            if i1 - i0 > 2:
                j0, j1 = np.searchsorted(k, [b, b + 1])
                mid = np.median(x[j0:j1]) if j1 > j0 else np.median(x[i0:i1])
                start = float(t[i0 + int(np.argmax(np.abs(x[i0:i1] - mid)))])
        stop = float(bstart[last] + P)
        seg = Segment(start, stop, onset_kind)
        cycles = (stop - start) * f
        in_seg = good[good <= last]
        ratio = amp[in_seg[0]] / max(amp[in_seg[-1]], 1e-300)
        if amp[good[0]] < 3 * floor:
            seg.reason = (f"amplitude {amp[good[0]]:.3g} near the noise floor "
                          f"({noise:.2g} rms)")
        elif cycles < min_cycles:
            seg.reason = f"too short ({cycles:.1f} cycles, fewer than {min_cycles})"
        elif ratio < min_ratio:
            seg.reason = f"no decay (the amplitude falls by a factor {ratio:.2f} only)"
        if onset_kind == "gap" and seg.reason:
            b = b_next
            continue
        if cycles >= 2 or not seg.reason:
            segs.append(seg)
        b = b_next
    return segs, f


def find_decays(t, x, *, min_ratio=4.0, min_cycles=5, frequency_hz=None, clipped=None,
                nominal_hz=None):
    """Segments (start, stop) [s] of a record where the oscillation decays freely (see
    `detect_decays`): from the first period after an onset (clipping, an amplitude jump, hand
    contact) to the next one or to the noise floor, at least `min_cycles` periods long and
    falling by at least `min_ratio`."""
    segs, _ = detect_decays(t, x, frequency_hz=frequency_hz, nominal_hz=nominal_hz,
                            clipped=clipped, min_cycles=min_cycles, min_ratio=min_ratio)
    return [(s.start, s.stop) for s in segs if not s.reason]


def fit_ringdown(t, x, *, start=None, stop=None, quadratic=False,
                 frequency_hz=None) -> RingdownFit:
    """Fit one free decay between `start` and `stop` [s] (default: the whole record).

    Starting values: the spectral peak of the segment (near `frequency_hz` if given), the log
    decrement of its per-period amplitudes, then a linear fit of amplitude and phase. The
    returned fit carries the quality gate's verdict (`accepted`, `reason`, `gate`): check it
    before using the numbers.

    **Returns:** `RingdownFit` with standard errors (`stderr` keys as the attributes).
    """

    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    lo = t[0] if start is None else start
    hi = t[-1] if stop is None else stop
    i0, i1 = np.searchsorted(t, lo, side="left"), np.searchsorted(t, hi, side="right")
    if i1 - i0 < 20:
        raise InputError(f"ring-down segment [{lo:g}, {hi:g}] s has {max(i1 - i0, 0)} samples")
    ts, xs = t[i0:i1] - t[i0], x[i0:i1]
    c0 = float(np.median(xs))
    try:
        # to 1e-4: a starting value, and the gate's reference (at GATE_FREQUENCY)
        if frequency_hz is None:
            f0 = estimate_fundamental(ts, xs - c0, harmonics=1, tol=1e-4)
        else:
            f0 = estimate_fundamental(ts, xs - c0, harmonics=1, nominal_hz=frequency_hz,
                                      band=0.1, tol=1e-4)
    except InputError:
        f0 = frequency_hz or _dominant_frequency(ts, xs)
    # log decrement: regression of the log of the per-period amplitudes on time
    bstart, amp, _, _, _ = _block_amplitude(ts, xs, f0, t0=0.0)
    ok = np.isfinite(amp) & (amp > 0)
    lam = 0.0
    if ok.sum() >= 3:
        lam = -np.polyfit(bstart[ok] + 0.5 / f0, np.log(amp[ok]), 1, w=amp[ok])[0]
    if not np.isfinite(lam) or lam <= 0:
        n3 = max(ts.size // 3, 5)
        r1, r2 = np.std(xs[:n3]), np.std(xs[-n3:])
        dt = ts[-n3:].mean() - ts[:n3].mean()
        lam = np.log(max(r1, 1e-300) / max(r2, 1e-300)) / max(dt, 1e-12)
    lam = max(float(lam), 1e-4 * 2 * np.pi * f0)
    zeta0 = min(lam / (2 * np.pi * f0), 0.4)
    e = np.exp(-lam * ts)
    B = np.stack([np.cos(2 * np.pi * f0 * ts) * e, np.sin(2 * np.pi * f0 * ts) * e,
                  np.ones_like(ts), ts], 1)
    cf, *_ = np.linalg.lstsq(B, xs, rcond=None)
    phi0 = float(np.arctan2(-cf[1], cf[0]))
    A0 = float(np.hypot(cf[0], cf[1])) or float(np.std(xs))
    p0 = [f0, zeta0, A0, phi0, float(cf[2]), float(cf[3])] + ([0.0] if quadratic else [])
    lower = [0.5 * f0, 0.0, 0.0, -np.inf, -np.inf, -np.inf] + ([0.0] if quadratic else [])
    upper = [1.5 * f0, 0.99, np.inf, np.inf, np.inf, np.inf] + ([np.inf] if quadratic else [])
    if quadratic:
        res = least_squares(lambda p: _model(p, ts, True) - xs, p0, bounds=(lower, upper),
                            x_scale="jac", xtol=1e-10, ftol=1e-10, gtol=1e-10)
    else:  # unbounded Levenberg-Marquardt with the exact Jacobian: a zeta <= 0 is gated
        res = least_squares(lambda p: _model(p, ts, False) - xs, p0,
                            jac=lambda p: _jacobian(p, ts), method="lm", x_scale="jac",
                            xtol=1e-10, ftol=1e-10, gtol=1e-10)
    p = res.x
    dof = max(len(ts) - len(p), 1)
    s2 = float(np.sum(res.fun**2) / dof)
    try:
        cov = s2 * np.linalg.inv(res.jac.T @ res.jac)
        se = np.sqrt(np.maximum(np.diag(cov), 0))
    except np.linalg.LinAlgError:
        se = np.full(len(p), np.nan)
    names = ["natural_frequency_hz", "damping_ratio", "amplitude", "phase", "offset",
             "drift"] + (["beta"] if quadratic else [])
    wn = 2 * np.pi * p[0]
    e = np.exp(-p[1] * wn * ts)
    env = p[2] * e if not quadratic else (
        p[1] * wn * p[2] * e / (p[1] * wn + p[6] * p[2] * (1 - e)))
    phase = float((p[3] + np.pi) % (2 * np.pi) - np.pi)
    fit = RingdownFit(
        natural_frequency_hz=float(p[0]), damping_ratio=float(p[1]), amplitude=float(p[2]),
        phase=phase, offset=float(p[4]), beta=float(p[6]) if quadratic else 0.0,
        stderr={k: float(v) for k, v in zip(names, se, strict=True)},
        start=float(t[i0]), stop=float(t[i1 - 1]),
        rms_residual=float(np.sqrt(np.mean(res.fun**2))), samples=int(i1 - i0),
        drift=float(p[5]), peak_frequency_hz=float(f0),
        reference_amplitude=_reference_amplitude(ts, env),
        rms_decay=float(np.sqrt(np.mean(env**2) / 2)), success=bool(res.success),
        params=tuple(float(v) for v in p), quadratic=quadratic,
    )
    fit.reason = gate(fit)
    fit.accepted = not fit.reason
    return fit


@dataclass
class RingdownAnalysis:
    """Every decay of a record (`fit_decays`).

    **Attributes:** `decays`: a list of `RingdownFit` (accepted or not, each with its
    `reason`); `segments`: the candidates of `detect_decays` that were not fitted, with their
    reasons; `frequency_hz`: the record's dominant frequency; `summary`: n, median and spread
    of f_n and zeta over the accepted decays; `damping_fit`: zeta = zeta0 + zeta1 a_ref
    across accepted decays (None with fewer than 3), with `beta` = zeta1 omega_n.
    """

    decays: list
    segments: list
    frequency_hz: float
    summary: dict
    damping_fit: dict | None

    @property
    def accepted(self) -> list:
        return [d for d in self.decays if d.accepted]

    def as_dict(self) -> dict:
        """JSON-ready (non-finite values are None)."""
        return _clean({
            "frequency_hz": self.frequency_hz,
            "summary": self.summary,
            "damping_vs_amplitude": self.damping_fit or {
                "reason": "needs at least 3 accepted decays of different amplitudes"},
            "decays": [d.as_dict() for d in self.decays],
            "skipped": [{"start_s": s.start, "stop_s": s.stop, "onset": s.onset,
                         "reason": s.reason} for s in self.segments],
        })


def _spread(v):
    v = np.asarray(v, dtype=float)
    q1, q3 = np.percentile(v, [25, 75])
    return {"median": float(np.median(v)), "iqr": float(q3 - q1), "min": float(v.min()),
            "max": float(v.max())}


def summarise(decays) -> tuple[dict, dict | None]:
    """(summary, damping-vs-amplitude fit) over the accepted fits in `decays`."""
    acc = [d for d in decays if d.accepted]
    summary = {"n": len(acc), "rejected": len(decays) - len(acc)}
    if acc:
        summary["natural_frequency_hz"] = _spread([d.natural_frequency_hz for d in acc])
        summary["damping_ratio"] = _spread([d.damping_ratio for d in acc])
    fit = None
    a = np.array([d.reference_amplitude for d in acc])
    z = np.array([d.damping_ratio for d in acc])
    if len(acc) >= 3 and np.ptp(a) > 0:
        A = np.stack([np.ones_like(a), a], 1)
        coef, *_ = np.linalg.lstsq(A, z, rcond=None)
        r = z - A @ coef
        dof = len(z) - 2
        se = (np.sqrt(np.diag(np.sum(r**2) / dof * np.linalg.inv(A.T @ A))) if dof > 0
              else np.full(2, np.nan))
        wn = 2 * np.pi * float(np.median([d.natural_frequency_hz for d in acc]))
        fit = {"zeta0": float(coef[0]), "zeta1": float(coef[1]), "zeta0_stderr": float(se[0]),
               "zeta1_stderr": float(se[1]), "beta": float(coef[1] * wn),
               "amplitude_range": [float(a.min()), float(a.max())], "decays": len(acc),
               "model": "zeta(a) = zeta0 + zeta1 a (a: reference amplitude, signal units); "
                        "beta = zeta1 omega_n of da/dt = -zeta0 omega_n a - beta a^2"}
    return summary, fit


def fit_decays(t, x, *, start=None, stop=None, quadratic=False, frequency_hz=None,
               nominal_hz=None, clipped=None, min_cycles=5, min_ratio=1.5) -> RingdownAnalysis:
    """Find (`detect_decays`) and fit (`fit_ringdown`) every free decay of a record, gate
    each fit and summarise the accepted ones (`summarise`).

    With `start` or `stop`, the one user-given segment is fitted instead (its verdict in
    `decays[0].accepted` / `.reason`).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.shape != x.shape or t.ndim != 1:
        raise InputError("ring-down record: t and x must be 1-D arrays of the same length")
    if start is not None or stop is not None:
        d = fit_ringdown(t, x, start=start, stop=stop, quadratic=quadratic,
                         frequency_hz=frequency_hz)
        decays, skipped, f = [d], [], d.peak_frequency_hz
    else:
        segs, f = detect_decays(t, x, frequency_hz=frequency_hz, nominal_hz=nominal_hz,
                                clipped=clipped, min_cycles=min_cycles, min_ratio=min_ratio)
        decays, skipped = [], []
        for s in segs:
            if s.reason:
                skipped.append(s)
                continue
            try:
                d = fit_ringdown(t, x, start=s.start, stop=s.stop, quadratic=quadratic,
                                 frequency_hz=f)
            except InputError as e:
                s.reason = str(e)
                skipped.append(s)
                continue
            decays.append(d)
    summary, damping = summarise(decays)
    return RingdownAnalysis(decays, skipped, float(f), summary, damping)
