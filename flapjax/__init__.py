"""flapjax: differentiable reduced-order solver for flexible flapping wings.

Importing flapjax turns on float64 in JAX (`jax_enable_x64`).
"""

import jax as _jax

_jax.config.update("jax_enable_x64", True)

from . import plot, presets  # noqa: E402
from ._checks import ConfigError  # noqa: E402
from .aero import AbstractAero, NormalDrag, QuasiSteady, Vacuum  # noqa: E402
from .beam import beam_matrices, beam_mode_table, beam_modes  # noqa: E402
from .calibrate import calibrate  # noqa: E402
from .kinematics import (  # noqa: E402
    AbstractKinematics,
    AbstractSingleAxis,
    Sinusoidal,
    motion_from_rotation,
)  # noqa: E402
from .model import FlappingWing  # noqa: E402
from .modetable import ModeTable, read_mode_table, table_modes, write_mode_table  # noqa: E402
from .signal import harmonic_coefficients, peak_to_peak  # noqa: E402
from .solve import (  # noqa: E402
    SteadyState,
    Transient,
    floquet,
    simulate,
    stack_models,
    steady_state,
    steady_state_batch,
)  # noqa: E402
from .structure import Modes, cantilever_modes, mode_character  # noqa: E402
from .sweep import load as sweep_load  # noqa: E402
from .sweep import save as sweep_save  # noqa: E402
from .sweep import sweep  # noqa: E402
from .wing import Layer, StrainGauge, Wing  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "AbstractAero",
    "AbstractKinematics",
    "AbstractSingleAxis",
    "ConfigError",
    "FlappingWing",
    "Layer",
    "ModeTable",
    "Modes",
    "NormalDrag",
    "QuasiSteady",
    "Sinusoidal",
    "SteadyState",
    "StrainGauge",
    "Transient",
    "Vacuum",
    "Wing",
    "__version__",
    "beam_matrices",
    "beam_mode_table",
    "beam_modes",
    "calibrate",
    "cantilever_modes",
    "floquet",
    "harmonic_coefficients",
    "mode_character",
    "motion_from_rotation",
    "peak_to_peak",
    "read_mode_table",
    "plot",
    "presets",
    "simulate",
    "stack_models",
    "steady_state",
    "steady_state_batch",
    "sweep",
    "sweep_load",
    "sweep_save",
    "table_modes",
    "write_mode_table",
]
