"""An independent numpy/scipy implementation of the single-mode paper-wing equations.

Written from the equations of `000_458aeb0ddcb5d5c1.txt` (eqs. 5-13, with the inertial sign
-alpha'' that follows from eq. 3) and the textbook cantilever mode, without using flapjax code:
integrals by adaptive `scipy.integrate.quad`, mode shape from the plain (naive) formula.
"""

import numpy as np
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

BETA1 = brentq(lambda b: np.cos(b) * np.cosh(b) + 1.0, 1.5, 2.5)


def psi(xi, b=BETA1):
    s = (np.cosh(b) + np.cos(b)) / (np.sinh(b) + np.sin(b))
    return np.cosh(b * xi) - np.cos(b * xi) - s * (np.sinh(b * xi) - np.sin(b * xi))


def dpsi(xi, b=BETA1):
    s = (np.cosh(b) + np.cos(b)) / (np.sinh(b) + np.sin(b))
    return b * (np.sinh(b * xi) + np.sin(b * xi) - s * (np.cosh(b * xi) - np.cos(b * xi)))


def d2psi(xi, b=BETA1):
    s = (np.cosh(b) + np.cos(b)) / (np.sinh(b) + np.sin(b))
    return b**2 * (np.cosh(b * xi) + np.cos(b * xi) - s * (np.sinh(b * xi) + np.sin(b * xi)))


class PaperWing:
    """One-mode model: span L, chord c, thickness t, mass m, root offset r0, gauge (yg, lg)."""

    def __init__(self, L=0.05, c=0.02, t=0.17e-3, m=0.21e-3, r0=0.0, yg=2.825e-3, lg=5.65e-3,
                 fn_hz=29.06, zeta=0.0129, rho=1.22, C=3.0, coupling="two-way",
                 linearised=True):
        norm = quad(lambda x: psi(x) ** 2, 0, 1, epsabs=1e-14)[0]
        self.phi = lambda s: psi(s / L) / np.sqrt(norm * m)  # mass-normalised
        mu = m / L
        self.Sy = quad(lambda s: mu * (r0 + s) * self.phi(s), 0, L, epsabs=1e-16)[0]
        self.a = quad(lambda s: c * (r0 + s) ** 2 * self.phi(s), 0, L, epsabs=1e-16)[0]
        self.b = quad(lambda s: c * (r0 + s) * self.phi(s) ** 2, 0, L, epsabs=1e-16)[0]
        curv = quad(lambda s: d2psi(s / L) / L**2 / np.sqrt(norm * m), yg - lg / 2, yg + lg / 2,
                    epsabs=1e-16)[0] / lg
        self.eps = -t / 2 * curv
        self.L, self.c, self.r0, self.rho, self.C = L, c, r0, rho, C
        self.wn, self.zeta = 2 * np.pi * fn_hz, zeta
        self.coupling, self.linearised = coupling, linearised
        if not linearised:  # Gauss points for the exact drag integral
            x, w = np.polynomial.legendre.leggauss(48)
            self.sq = L * (x + 1) / 2
            self.wq = L * w / 2
            self.phiq = self.phi(self.sq)

    def rhs(self, f, A):
        om = 2 * np.pi * f
        k = -0.5 * self.rho * self.C

        def rhs(t, s):
            q, qd = s
            ad = A * om * np.cos(om * t)
            add = -A * om**2 * np.sin(om * t)
            if self.coupling == "one-way":
                Q = k * self.a * ad * abs(ad)
            elif self.linearised:
                Q = k * (self.a * ad * abs(ad) + 2 * abs(ad) * self.b * qd)
            else:
                u = ad * (self.r0 + self.sq) + self.phiq * qd
                Q = np.sum(self.wq * self.c * k * u * np.abs(u) * self.phiq)
            return [qd, -2 * self.zeta * self.wn * qd - (self.wn**2 - ad**2) * q
                    - add * self.Sy + Q]

        return rhs

    def period(self, f, A, s0, ts=(), rtol=1e-11, atol=1e-15, method="DOP853"):
        """Integrate one period from s0, split at the stroke reversals T/4 and 3T/4 (the kinks).

        Returns the end state and the states at the phase times `ts` (in [0, T)).
        """
        T = 1 / f
        ts = np.asarray(ts, dtype=float)
        edges = [0.0, T / 4, 3 * T / 4, T]
        out = np.zeros((2, ts.size))
        s = np.asarray(s0, dtype=float)
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            sol = solve_ivp(self.rhs(f, A), (lo, hi), s, method=method, rtol=rtol, atol=atol,
                            dense_output=ts.size > 0)
            sel = (ts >= lo) & (ts < hi)
            if sel.any():
                out[:, sel] = sol.sol(ts[sel])
            s = sol.y[:, -1]
        return s, out

    def harmonics(self, f, A, periods=100, orders=(1, 3), samples=256, **kw):
        """Peak-to-peak strain [microstrain] of the last period of a transient from rest,
        and the state at the start of that period."""
        s = np.zeros(2)
        for _ in range(periods - 1):
            s, _ = self.period(f, A, s, **kw)
        ts = np.arange(samples) / samples / f
        _, y = self.period(f, A, s, ts=ts, **kw)
        x = 1e6 * self.eps * y[0]
        X = np.fft.rfft(x)
        return np.array([4 * abs(X[n]) / samples for n in orders]), y[:, 0]
