"""Circulation lag against Theodorsen's exact C(k) (issue 17 acceptance): a 2-D plate in
harmonic plunge and pitch, lift amplitude within 3 % and phase within 3 deg for k <= 1.

The exact lift is written out here (not imported from the model's code): Theodorsen (1935,
NACA Report 496), h down, alpha nose-up, a the axis aft of mid-chord in semichords,
L = pi rho b^2 (h'' + U alpha' - b a alpha'') + 2 pi rho U b C(k) [h' + U alpha + b (1/2 - a)
alpha'], C(k) = H1(k) / (H1(k) + i H0(k)) with Hankel functions of the second kind."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.special import hankel2

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))
from theodorsen import CHORD, RHO, SPEED, flapjax_lift  # noqa: E402

AXIS = 0.25  # pitch axis at the quarter chord: a = -1/2


def exact_lift(k, motion, amplitude):
    b = CHORD / 2
    w, a, U = k * SPEED / b, 2 * AXIS - 1, SPEED
    C = hankel2(1, k) / (hankel2(1, k) + 1j * hankel2(0, k))
    if motion == "plunge":  # root heave z = amplitude sin(wt) up: h = Re(i amplitude e^{iwt})
        h = 1j * amplitude
        hd, hdd, al, ald, aldd = 1j * w * h, -w**2 * h, 0, 0, 0
    else:  # nose-up alpha = amplitude sin(wt) = Re(-i amplitude e^{iwt})
        al = -1j * amplitude
        h = hd = hdd = 0
        ald, aldd = 1j * w * al, -w**2 * al
    return (math.pi * RHO * b**2 * (hdd + U * ald - b * a * aldd)
            + 2 * math.pi * RHO * U * b * C * (hd + U * al + b * (0.5 - a) * ald))


def _check(k, motion):
    amp = 0.01 * CHORD if motion == "plunge" else math.radians(0.5)
    ref = exact_lift(k, motion, amp)
    got = flapjax_lift(k, motion, amp)
    assert abs(abs(got) / abs(ref) - 1) < 0.03, (motion, k, abs(got) / abs(ref))
    assert abs(math.degrees(np.angle(got / ref))) < 3.0, (motion, k, np.angle(got / ref))


@pytest.mark.slow
@pytest.mark.parametrize("motion", ["plunge", "pitch"])
@pytest.mark.parametrize("k", [0.05, 0.1, 0.2, 0.4, 0.7, 1.0])
def test_theodorsen_over_k(k, motion):
    _check(k, motion)


@pytest.mark.slow
def test_quasi_steady_misses_the_lag():
    """Without the lag the same model is off Theodorsen by far more than the tolerance at
    k = 0.2 (so the test above can fail)."""
    amp = 0.01 * CHORD
    ref = exact_lift(0.2, "plunge", amp)
    got = flapjax_lift(0.2, "plunge", amp, lag=False)
    assert abs(abs(got) / abs(ref) - 1) > 0.2
