"""The rigid flat plate of the validation cases (issue 17), as a flapjax config.

A rectangular plate, span 50 mm, chord 20 mm, root on the flapping axis, flapping
$\\phi = 30^\\circ\\sin(2\\pi f t)$ about the root chord axis (`Sinusoidal`), in forward flight
at U = 5 m/s with the body at the angle of attack alpha0: the flight velocity in body axes is
$U(\\cos\\alpha_0, 0, -\\sin\\alpha_0)$ (the leading edge, +x, first; the air meets the plate from
below for alpha0 > 0). f comes from the reduced frequency k = pi f c / U. The plate is made
rigid by one cantilever mode whose natural frequency is 10 f and one-way coupling (the
aerodynamic loads are those of the rigid plate). The leading edge is at x = +c/4 (the pitch
axis, x = 0, at the quarter chord); for a rigid plate without pitch this only moves the
centres of pressure.
"""

from __future__ import annotations

import copy
import math

from flapjax.aero import lifting_line_efficiency

SPAN, CHORD, SPEED, AMPLITUDE_DEG, RHO = 0.05, 0.02, 5.0, 30.0, 1.225
#: aspect ratio of the mirrored pair, (2 span)^2 / (2 span chord)
PAIR_ASPECT_RATIO = 2 * SPAN / CHORD
#: span efficiency of the pair's rectangular planform (Glauert's lifting line, 0.963), used
#: with the aspect ratio for the induced drag C_L^2/(pi e A) of the attached flow
PAIR_SPAN_EFFICIENCY = lifting_line_efficiency([0.0, SPAN], [CHORD, CHORD], SPAN)


def frequency(k: float) -> float:
    """Flapping frequency [Hz] of the reduced frequency k = pi f c / U."""
    return k * SPEED / (math.pi * CHORD)


def plate_config(k: float = 0.2, alpha_deg: float = 10.0, *,
                 terms=("translational", "rotational", "added-mass"),
                 circulation_lag: bool = False, speed: float = SPEED,
                 aspect_ratio: float | None = None) -> dict:
    """Config dict of the plate case at reduced frequency `k` and body angle `alpha_deg`
    (`aspect_ratio`: that of the mirrored pair, 2 span / chord = 5, for the finite-span lift
    slope of the attached flow, with the planform's span efficiency `PAIR_SPAN_EFFICIENCY` for
    its induced drag; None: strip theory)."""
    f = frequency(k)
    a = math.radians(alpha_deg)
    aero = {"model": "quasi-steady", "density": RHO, "terms": list(terms),
            "coupling": "one-way"}
    if circulation_lag:
        aero["circulation_lag"] = True
    if aspect_ratio is not None:
        aero["aspect_ratio"] = aspect_ratio
        aero["span_efficiency"] = PAIR_SPAN_EFFICIENCY
    return copy.deepcopy({
        "wing": {"span": SPAN, "chord": CHORD, "thickness": 1e-3, "youngs_modulus": 5e9,
                 "density": 1000.0, "leading_edge": CHORD / 4},
        "modes": {"source": "cantilever", "count": 1, "natural_frequency_hz": [10 * f],
                  "damping_ratio": 0.05},
        "kinematics": {"type": "sinusoidal", "frequency_hz": f, "amplitude_deg": AMPLITUDE_DEG,
                       "flight_velocity": [speed * math.cos(a), 0.0, -speed * math.sin(a)]},
        "aero": aero,
    })
