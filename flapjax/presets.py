"""Published wings and experiments as ready-made models."""

from __future__ import annotations

import copy

from ._checks import ConfigError

SCHWAB2019_PAPER = {
    # Table 3 of 000_458aeb0ddcb5d5c1.txt, in-air, 10 Hz, 45 deg, peak-to-peak microstrain.
    "one-way": {1: 351.0, 3: 111.0},
    "two-way": {1: 350.0, 3: 69.0},
    "experiment": {1: 305.0, 3: 64.5},
}


def schwab2019_config(medium: str = "air", coupling: str = "two-way") -> dict:
    """Config dict of the paper wing of Schwab, Reid & Jankauski (2019), `000_...txt`.

    Sources and assumptions:

    - Wing (Table 1): free length 5 cm, width 2 cm, thickness 0.17 mm, E = 9.5 GPa.
    - Mass: Table 1 gives the *total* mass 0.21 g. We take it as the mass of the free part
      (with the gauge). Check: 0.21 g over 5 x 2 cm of 0.17 mm card is 1235 kg/m^3, and with it
      the analytic cantilever gives w1 = 30.5 Hz, between the FEA 31.5 Hz and the measured
      30.23 Hz; the clamped part of the card is therefore not in the 0.21 g, or is small.
    - Natural frequency and damping (Table 2): w1 = 29.06 Hz, zeta1 = 1.29 % in air;
      30.23 Hz, 0.89 % in vacuum. One mode, as in the paper. The measured w1 already contains
      the gauge's local stiffening and, in air, the added mass.
    - Gauge: "near the wing base" (the paper gives no position). Assumed: the gauge backing
      (L_g = 5.65 mm, Table 1) starts at the clamp, so its centre is at y = 2.825 mm from the
      clamped root and the strain is averaged over the full 5.65 mm. The gauge's stiffening of the
      section (t_g = 0.13 mm, E_g = 2.5 GPa) is *not* modelled in the modal strain: plain
      section, t/2 x curvature; the stiffened section would move the neutral axis and lower the
      curvature under the gauge (the structure issue adds composite sections).
    - Root offset: the paper's frame (Fig. 1) puts the rotation axis at the clamp; we take
      root_offset = 0 (the wing root on the flapping axis).
    - Kinematics: A = 45 deg, f = 10 Hz, sinusoidal (section "Rotation Stage").
    - Aerodynamics: C = 3.0, rho_f = 1.22 kg/m^3 in air and 0 in vacuum (section "Model-Theory
      Comparison"; the chamber at 500 mTorr has 0.05 % of ambient density, neglected).
    """
    if medium not in ("air", "vacuum"):
        raise ConfigError(f"medium must be 'air' or 'vacuum', got {medium!r}")
    if coupling not in ("two-way", "one-way"):
        raise ConfigError(f"coupling must be 'two-way' or 'one-way', got {coupling!r}")
    air = medium == "air"
    cfg = {
        "wing": {
            "span": 0.05,
            "chord": 0.02,
            "thickness": 0.17e-3,
            "youngs_modulus": 9.5e9,
            "mass": 0.21e-3,
            "root_offset": 0.0,
        },
        "gauges": [{"name": "gauge", "y": 5.65e-3 / 2, "length": 5.65e-3}],
        "modes": {
            "source": "cantilever",
            "count": 1,
            "natural_frequency_hz": [29.06 if air else 30.23],
            "damping_ratio": [0.0129 if air else 0.0089],
        },
        "kinematics": {"type": "sinusoidal", "frequency_hz": 10.0, "amplitude_deg": 45.0},
        "aero": {
            "model": "normal-drag",
            "C": 3.0,
            "density": 1.22 if air else 0.0,
            "coupling": coupling,
            "linearised": True,
        },
    }
    return copy.deepcopy(cfg)


def schwab2019(medium: str = "air", coupling: str = "two-way"):
    """The paper wing of `000_458aeb0ddcb5d5c1.txt` as a `FlappingWing` (see `schwab2019_config`).

    **Arguments:**

    - `medium`: `"air"` (Table 2 air values, rho = 1.22 kg/m^3) or `"vacuum"` (rho = 0).
    - `coupling`: `"two-way"` or `"one-way"` aerodynamic coupling.
    """
    from .config import build_model

    return build_model(schwab2019_config(medium, coupling))


schwab2019.__doc__ += "\n" + (schwab2019_config.__doc__ or "")

#: preset names accepted wherever a CONFIG is expected (command line).
PRESETS = {
    "schwab2019-air": lambda: schwab2019_config("air", "two-way"),
    "schwab2019-air-one-way": lambda: schwab2019_config("air", "one-way"),
    "schwab2019-vacuum": lambda: schwab2019_config("vacuum", "two-way"),
}
