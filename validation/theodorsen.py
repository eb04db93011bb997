r"""Theodorsen's 2-D thin plate in harmonic plunge and pitch against flapjax with circulation lag.

Exact (Theodorsen 1935, NACA Report 496; Bisplinghoff, Ashley & Halfman 1955, eq. 5-311),
h positive down, alpha nose-up, a the pitch axis aft of mid-chord in semichords b:

$$L = \pi\rho b^2(\ddot h + U\dot\alpha - b a\ddot\alpha)
    + 2\pi\rho U b\,C(k)\,[\dot h + U\alpha + b(\tfrac12 - a)\dot\alpha],\qquad
  C(k) = \frac{H_1^{(2)}(k)}{H_1^{(2)}(k) + iH_0^{(2)}(k)},\ k = \omega b/U.$$

flapjax: a rigid rectangular wing (every strip the same 2-D section) in forward flight U along
+x, with its root heaving (`BaseExcitation`, plunge) or pitching about the span axis at the
quarter chord (`StrokeDeviationPitch`), quasi-steady terms translational + suction (attached
flow) + rotational + added mass + pitch added mass, circulation lag on, one-way coupling. The
periodic solve gives the vertical force; its first harmonic is compared with L.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import hankel2

import flapjax as fj
from flapjax.aero import (
    AddedMass,
    LeadingEdgeSuction,
    PitchAddedMass,
    QuasiSteady,
    Rotational,
    Translational,
)
from flapjax.kinematics import BaseExcitation, Harmonic, Sinusoidal, StrokeDeviationPitch
from flapjax.loads import loads
from flapjax.modes import cantilever_modes
from flapjax.wing import Wing

RHO, SPEED, CHORD, SPAN, AXIS = 1.2, 5.0, 0.02, 0.05, 0.25


def theodorsen_C(k):
    """Theodorsen's function C(k) (exact, Hankel functions of the second kind)."""
    h1, h0 = hankel2(1, k), hankel2(0, k)
    return h1 / (h1 + 1j * h0)


def theodorsen_lift(k, motion, amplitude, *, axis=AXIS, rho=RHO, speed=SPEED, chord=CHORD):
    """Complex amplitude of the lift per unit span [N/m] (L(t) = Re(L e^{iwt})) for the plunge
    $h = $ `amplitude` $\\cdot\\sin\\omega t$ [m, up] or the pitch $\\alpha$ = `amplitude`
    $\\cdot\\sin\\omega t$ [rad, nose-up] about the axis at `axis` of the chord from the leading
    edge."""
    b = chord / 2
    w = k * speed / b
    a = 2 * axis - 1
    C = theodorsen_C(k)
    if motion == "plunge":
        h = -1j * (-amplitude)  # h (down) = -amplitude sin(wt) = Re(i amplitude e^{iwt})
        return math.pi * rho * b**2 * (-w**2 * h) + 2 * math.pi * rho * speed * b * C * (1j * w * h)
    al = -1j * amplitude  # sin(wt) = Re(-i e^{iwt})
    nc = math.pi * rho * b**2 * (1j * w * speed * al + b * a * w**2 * al)
    return nc + 2 * math.pi * rho * speed * b * C * (speed * al + b * (0.5 - a) * 1j * w * al)


def plate_model(k, motion, amplitude, *, lag=True, axis=AXIS):
    """The flapjax model of the 2-D case (see the module docstring)."""
    b = CHORD / 2
    f = k * SPEED / (2 * math.pi * b)
    wing = Wing(span=SPAN, chord=CHORD, thickness=1e-3, youngs_modulus=5e9, density=1000.0,
                leading_edge=axis * CHORD)
    modes = cantilever_modes(wing, 1, natural_frequency_hz=[10 * f], damping_ratio=0.05,
                             quadrature_points=2)
    flight = dict(flight_speed=SPEED, flight_direction=(1.0, 0.0, 0.0))
    if motion == "plunge":
        kin = BaseExcitation(flapping=Sinusoidal(frequency=f, amplitude=0.0, **flight),
                             heave=Harmonic(amplitude))
    else:  # pitch about +y is nose-down in wing axes
        kin = StrokeDeviationPitch(frequency=f, stroke=Harmonic(0.0),
                                   pitch=Harmonic(-amplitude), **flight)
    terms = (Translational(attached=True), LeadingEdgeSuction(), Rotational(), AddedMass(),
             PitchAddedMass())
    aero = QuasiSteady(density=RHO, terms=terms, coupling="one-way", circulation_lag=lag)
    return fj.FlappingWing(modes=modes, kinematics=kin, aero=aero)


def flapjax_lift(k, motion, amplitude, *, lag=True, steps_per_period=128):
    """Complex first-harmonic amplitude of the vertical force per unit span [N/m]."""
    sol = fj.steady_state(plate_model(k, motion, amplitude, lag=lag),
                          steps_per_period=steps_per_period)
    if int(sol.status) != 0:
        raise RuntimeError(f"steady_state failed at k = {k}: status {int(sol.status)}")
    fz = loads(sol)["force"][:, 2] / SPAN
    n = fz.size
    return 2.0 / n * np.sum(fz * np.exp(-2j * np.pi * np.arange(n) / n))


def compare(ks=(0.05, 0.1, 0.2, 0.4, 0.7, 1.0), *, lag=True):
    """Rows (motion, k, |L| ratio flapjax/exact, phase difference [deg])."""
    rows = []
    for motion, amp in (("plunge", 0.02 * CHORD / 2), ("pitch", math.radians(0.5))):
        for k in ks:
            ref = theodorsen_lift(k, motion, amp)
            got = flapjax_lift(k, motion, amp, lag=lag)
            dphi = math.degrees(np.angle(got / ref))
            rows.append((motion, k, abs(got) / abs(ref), dphi))
    return rows


if __name__ == "__main__":
    for lag in (True, False):
        print(f"circulation lag {'on' if lag else 'off'}")
        for motion, k, r, d in compare(lag=lag):
            print(f"  {motion:6s} k = {k:4.2f}: |L|/|L_T| = {r:.4f}, phase {d:+6.2f} deg")
