"""Published wings and experiments as ready-made models.

The config data (sources, assumptions) live in `flapjax.config.published`; the functions here
build the `FlappingWing` of each, one way: config data -> `flapjax.config.build_model`.
"""

from __future__ import annotations

from .config import build_model
from .config.published import (
    CONFIGS,
    DESCRIPTIONS,
    MOHREN2015_AXES,
    POLYIMIDE_DENSITY,
    RESONANT_WING,
    SCHWAB2019_GAUGE,
    SCHWAB2019_PAPER,
    mohren2015_config,
    pan2024_config,
    resonant_wing_config,
    schwab2019_config,
)

#: preset names accepted wherever a CONFIG is expected (command line): name -> config dict.
PRESETS = CONFIGS


def schwab2019(medium: str = "air", coupling: str = "two-way", structure: str = "cantilever"):
    """The paper wing of `000_458aeb0ddcb5d5c1.txt` as a `FlappingWing` (see `schwab2019_config`).

    **Arguments:**

    - `medium`: `"air"` (Table 2 air values, rho = 1.22 kg/m^3) or `"vacuum"` (rho = 0).
    - `coupling`: `"two-way"` or `"one-way"` aerodynamic coupling.
    - `structure`: `"cantilever"` (analytic plain plate) or `"beam"` (beam FE with the gauge
      patch).
    """
    return build_model(schwab2019_config(medium, coupling, structure))


schwab2019.__doc__ += "\n" + (schwab2019_config.__doc__ or "")

def mohren2015(rotation: str | None = None, axis: str = "x", frame: str = "inertial",
              structure: str = "plate"):
    """The flapping plate of `004_...txt` as a `FlappingWing` (see `mohren2015_config`): plate
    modes (`structure="plate"`, the presets `mohren2015*`) or beam modes (`"beam"`,
    `mohren2015-beam*`)."""
    return build_model(mohren2015_config(rotation, axis, frame, structure))


def resonant_wing_model1(structure: str = "plate"):
    """Model 1 of `003_...txt` as a `FlappingWing` (see `resonant_wing_config`): plate + rod
    modes (`structure="plate"`, the preset `resonant_wing_model1`) or beam modes (`"beam"`,
    `resonant_wing_model1-beam`)."""
    return build_model(resonant_wing_config(1, structure))


def resonant_wing_model2(structure: str = "plate"):
    """Model 2 of `003_...txt` as a `FlappingWing` (see `resonant_wing_config`): plate + rod
    modes (`structure="plate"`, the preset `resonant_wing_model2`) or beam modes (`"beam"`,
    `resonant_wing_model2-beam`)."""
    return build_model(resonant_wing_config(2, structure))


def pan2024_dw_a(structure: str = "plate"):
    """The wing DW-A of `002_...txt` as a `FlappingWing` (see `pan2024_config`): plate modes of
    the film with the leading-edge beam and the chordwise sub-beams (`structure="plate"`, the
    preset `pan2024_dw_a`) or beam modes (`"beam"`, `pan2024_dw_a-beam`)."""
    return build_model(pan2024_config(structure))


__all__ = [
    "CONFIGS", "DESCRIPTIONS", "MOHREN2015_AXES", "POLYIMIDE_DENSITY", "PRESETS", "RESONANT_WING",
    "SCHWAB2019_GAUGE", "SCHWAB2019_PAPER", "mohren2015", "mohren2015_config", "pan2024_config",
    "pan2024_dw_a", "resonant_wing_config", "resonant_wing_model1", "resonant_wing_model2",
    "schwab2019", "schwab2019_config",
]
