"""flapjax: differentiable reduced-order solver for flexible flapping wings.

Importing flapjax turns on float64 in JAX (`jax_enable_x64`).
"""

import jax as _jax

# float64 before any flapjax module creates an array (the modules below build constants).
_jax.config.update("jax_enable_x64", True)

from . import config, design, modes, outputs, params, plot, presets  # noqa: E402
from ._version import __version__  # noqa: E402
from .aero import AbstractAero, NormalDrag, QuasiSteady, Vacuum  # noqa: E402
from .calibration import calibrate  # noqa: E402
from .errors import ConfigError, FlapjaxError, InputError, SolveError  # noqa: E402
from .kinematics import (  # noqa: E402
    AbstractKinematics,
    AbstractSingleAxis,
    Sinusoidal,
    motion_from_rotation,
)
from .model import FlappingWing  # noqa: E402
from .modes import (  # noqa: E402
    Modes,
    ModeTable,
    beam_matrices,
    beam_mode_table,
    beam_modes,
    cantilever_modes,
    mode_character,
    read_mode_table,
    table_modes,
    write_mode_table,
)
from .signal import harmonic_coefficients, peak_to_peak  # noqa: E402
from .solve import (  # noqa: E402
    SteadyState,
    Transient,
    floquet,
    simulate,
    stack_models,
    steady_state,
    steady_state_batch,
)
from .sweeps import load as sweep_load  # noqa: E402
from .sweeps import save as sweep_save  # noqa: E402
from .sweeps import sweep  # noqa: E402
from .wing import Layer, StrainGauge, Wing  # noqa: E402

__all__ = [
    "AbstractAero",
    "AbstractKinematics",
    "AbstractSingleAxis",
    "ConfigError",
    "FlapjaxError",
    "FlappingWing",
    "InputError",
    "Layer",
    "ModeTable",
    "Modes",
    "NormalDrag",
    "QuasiSteady",
    "Sinusoidal",
    "SolveError",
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
    "config",
    "design",
    "floquet",
    "harmonic_coefficients",
    "mode_character",
    "modes",
    "motion_from_rotation",
    "outputs",
    "params",
    "peak_to_peak",
    "plot",
    "presets",
    "read_mode_table",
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
