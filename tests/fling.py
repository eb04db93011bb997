"""A synthetic fling test: a plate flung by hand about 20 times, logged as 10-bit ADC counts.

Every feature of the real records of issue 13 (a 22 Hz plate, 70 s, about 20 decays):

- hand contact before each release: the hand grabs the ringing plate, holds it deflected with a
  tremor for 0.1-0.4 s, and lets go at the hold deflection with zero velocity;
- clipping: the hold deflection is often beyond the ADC range (counts 0 and 1023);
- overlap: the next fling comes 1-4 s after the release, while the plate still rings;
- samples at about 630 Hz with jitter, short gaps every ~40 samples and a few long ones;
- 10 bits: the strain goes through `Bridge.strain_to_counts` and is rounded and clipped;
- a drifting baseline (slow sine plus a random walk, in strain);
- amplitude-dependent damping: the envelope of $\\ddot x + 2\\zeta(a)\\omega_n\\dot x +
  \\omega_n^2 x = 0$ with $\\zeta(a) = \\zeta_0 + \\zeta_1 a$ (linear viscous plus quadratic air
  damping, a the amplitude), $\\dot a = -\\zeta(a)\\omega_n a$, integrated in closed form:
  $a(t) = \\lambda A e^{-\\lambda t}/(\\lambda + \\beta A (1 - e^{-\\lambda t}))$ with
  $\\lambda = \\zeta_0\\omega_n$, $\\beta = \\zeta_1\\omega_n$.

Everything is written independently of `flapjax.ringdown` (the truth is returned with it).
"""

from __future__ import annotations

import numpy as np

from flapjax.data import Bridge

FN = 22.5            # Hz, the plate of issue 13
ZETA0 = 0.010        # viscous part
ZETA1 = 2.5e-5       # per microstrain: zeta = 0.01 + 0.025 at 1000 microstrain (0.01-0.04)
RATE = 630.0         # Hz


def envelope(t, A, zeta0=ZETA0, zeta1=ZETA1, fn=FN):
    """Amplitude a(t) of a free decay released at amplitude A (t >= 0)."""
    wn = 2 * np.pi * fn
    lam, beta = zeta0 * wn, zeta1 * wn
    e = np.exp(-lam * t)
    return lam * A * e / (lam + beta * A * (1 - e))


def times(duration, rng, rate=RATE):
    """Logger time stamps [s]: jittered steps, a 5-20 ms gap every ~40 samples, and a
    60-150 ms gap (an SD-card write) every ~10 s."""
    n = int(duration * rate * 1.2) + 100
    dt = rng.normal(1 / rate, 0.04 / rate, n)
    dt[rng.integers(30, 50)::40] += rng.uniform(5e-3, 20e-3, len(dt[rng.integers(30, 50)::40]))
    long_gaps = rng.choice(n, size=max(int(duration / 10), 1), replace=False)
    dt[long_gaps] += rng.uniform(0.06, 0.15, long_gaps.size)
    t = np.cumsum(np.abs(dt))
    return t[t < duration]


def fling_record(seed=0, duration=70.0, n_flings=20, fn=FN, zeta0=ZETA0, zeta1=ZETA1,
                 bridge=None):
    """(t [s], counts (10-bit integers as float), truth) of a fling test.

    `truth` is a list of dicts, one per decay: `release_s` (the hand lets go), `end_s` (the
    next contact, or the end of the record), `amplitude` at release [microstrain]."""
    rng = np.random.default_rng(seed)
    bridge = bridge or Bridge()
    t = times(duration, rng)
    wn = 2 * np.pi * fn
    x = np.zeros_like(t)  # strain [microstrain] without the baseline
    truth = []
    # contact instants: the first at 1-2 s, then every 1-4 s (the decays' lengths)
    contacts = [rng.uniform(1.0, 2.0)]
    while len(contacts) < n_flings:
        contacts.append(contacts[-1] + rng.uniform(0.4, 0.6) + rng.uniform(1.0, 4.0))
    contacts = [c for c in contacts if c < duration - 1.5]
    state_t, state_A, state_phi = None, 0.0, 0.0  # the decay ringing before each contact
    for i, c in enumerate(contacts):
        hold = rng.uniform(0.1, 0.4)
        release = c + hold
        nxt = contacts[i + 1] if i + 1 < len(contacts) else duration
        # before the contact: the previous decay (if any) rings
        # during the contact: from the plate's position at c to the hold deflection H, a
        # smooth hand motion with a 3-8 Hz tremor and a little damped chatter at fn
        H = rng.choice([-1, 1]) * rng.uniform(500, 1300)  # beyond +-1000: clipped
        m = (t >= c) & (t < release)
        tc = t[m] - c
        x0 = 0.0
        if state_t is not None:
            x0 = envelope(c - state_t, state_A, zeta0, zeta1, fn) * np.cos(
                wn * np.sqrt(1 - zeta0**2) * (c - state_t) + state_phi)
        ramp = np.clip(tc / (0.6 * hold), 0, 1)
        ramp = ramp * ramp * (3 - 2 * ramp)
        tremor = 0.05 * abs(H) * np.sin(2 * np.pi * rng.uniform(3, 8) * tc + rng.uniform(0, 6))
        chatter = 0.3 * x0 * np.exp(-tc / 0.03) * np.cos(wn * tc)
        x[m] = x0 * (1 - ramp) + H * ramp + tremor * ramp + chatter
        # the free decay from the release (zero velocity at the hold deflection) to the next
        # contact
        Hr = H + 0.05 * abs(H) * np.sin(2 * np.pi * 5.0 * hold)  # tremor at release, ~H
        A = abs(Hr)
        phi = 0.0 if Hr > 0 else np.pi
        m = (t >= release) & (t < nxt)
        td = t[m] - release
        x[m] = envelope(td, A, zeta0, zeta1, fn) * np.cos(wn * np.sqrt(1 - zeta0**2) * td + phi)
        truth.append({"release_s": float(release), "end_s": float(nxt), "amplitude": float(A)})
        state_t, state_A, state_phi = release, A, phi
    # the plate at rest before the first contact: a little noise only
    drift = 40 * np.sin(2 * np.pi * t / (1.3 * duration) + rng.uniform(0, 6))
    drift += np.cumsum(rng.normal(0, 0.15, t.size))  # random walk, ~ 30 microstrain over 70 s
    strain = (x + drift + rng.normal(0, 1.0, t.size)) * 1e-6
    counts = np.clip(np.round(bridge.strain_to_counts(strain)), 0, 2**bridge.adc_bits - 1)
    return t, counts, truth


def write_csv(path, t, counts):
    path.write_text("micros,A0\n" + "".join(f"{int(round(ti * 1e6))},{int(c)}\n"
                                            for ti, c in zip(t, counts, strict=True)))
    return path
