"""flapjax: differentiable reduced-order solver for flexible flapping wings.

Importing flapjax turns on float64 in JAX (`jax_enable_x64`). The public names load on first
use (PEP 562 `__getattr__`), so that `import flapjax` and `flapjax --help` do not import JAX,
diffrax, xarray or optax until a name that needs them is used.
"""

import importlib
import os
import sys
from typing import TYPE_CHECKING

from ._version import __version__

# float64 before any flapjax module creates an array: now if JAX is already imported, else at
# its import (JAX reads JAX_ENABLE_X64 from the environment when it defines its flags).
if "jax" in sys.modules:
    sys.modules["jax"].config.update("jax_enable_x64", True)
else:
    os.environ["JAX_ENABLE_X64"] = "1"

#: public name -> (submodule, attribute; None for the submodule itself): what `__getattr__`
#: loads. The imports under TYPE_CHECKING below are the same names, for readers, type
#: checkers and the import-graph test (tests/test_cli_start.py checks that the two agree).
_LAZY = {
    "AbstractAero": ("aero", "AbstractAero"),
    "AbstractKinematics": ("kinematics", "AbstractKinematics"),
    "AbstractSingleAxis": ("kinematics", "AbstractSingleAxis"),
    "beam_matrices": ("modes", "beam_matrices"),
    "beam_mode_table": ("modes", "beam_mode_table"),
    "beam_modes": ("modes", "beam_modes"),
    "calibrate": ("calibration", "calibrate"),
    "cantilever_modes": ("modes", "cantilever_modes"),
    "config": ("config", None),
    "ConfigError": ("errors", "ConfigError"),
    "design": ("design", None),
    "FlapjaxError": ("errors", "FlapjaxError"),
    "FlappingWing": ("model", "FlappingWing"),
    "floquet": ("solve", "floquet"),
    "harmonic_coefficients": ("signal", "harmonic_coefficients"),
    "InputError": ("errors", "InputError"),
    "Layer": ("wing", "Layer"),
    "mode_character": ("modes", "mode_character"),
    "Modes": ("modes", "Modes"),
    "modes": ("modes", None),
    "ModeTable": ("modes", "ModeTable"),
    "motion_from_rotation": ("kinematics", "motion_from_rotation"),
    "NormalDrag": ("aero", "NormalDrag"),
    "outputs": ("outputs", None),
    "params": ("params", None),
    "peak_to_peak": ("signal", "peak_to_peak"),
    "plot": ("plot", None),
    "presets": ("presets", None),
    "QuasiSteady": ("aero", "QuasiSteady"),
    "read_mode_table": ("modes", "read_mode_table"),
    "simulate": ("solve", "simulate"),
    "Sinusoidal": ("kinematics", "Sinusoidal"),
    "SolveError": ("errors", "SolveError"),
    "stack_models": ("solve", "stack_models"),
    "steady_state": ("solve", "steady_state"),
    "steady_state_batch": ("solve", "steady_state_batch"),
    "SteadyState": ("solve", "SteadyState"),
    "StrainGauge": ("wing", "StrainGauge"),
    "sweep": ("sweeps", "sweep"),
    "sweep_load": ("sweeps", "load"),
    "sweep_save": ("sweeps", "save"),
    "table_modes": ("modes", "table_modes"),
    "Transient": ("solve", "Transient"),
    "Vacuum": ("aero", "Vacuum"),
    "Wing": ("wing", "Wing"),
    "write_mode_table": ("modes", "write_mode_table"),
}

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


def __getattr__(name):
    try:
        module, attr = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'flapjax' has no attribute {name!r}") from None
    # the one deferred import of the package face: the point of it (see the module docstring)
    value = importlib.import_module(f"{__name__}.{module}")
    if attr is not None:
        value = getattr(value, attr)
    globals()[name] = value  # later look-ups skip __getattr__
    return value


def __dir__():
    return __all__


if TYPE_CHECKING:
    from . import config, design, modes, outputs, params, plot, presets
    from .aero import AbstractAero, NormalDrag, QuasiSteady, Vacuum
    from .calibration import calibrate
    from .errors import ConfigError, FlapjaxError, InputError, SolveError
    from .kinematics import (
        AbstractKinematics,
        AbstractSingleAxis,
        Sinusoidal,
        motion_from_rotation,
    )
    from .model import FlappingWing
    from .modes import (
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
    from .signal import harmonic_coefficients, peak_to_peak
    from .solve import (
        SteadyState,
        Transient,
        floquet,
        simulate,
        stack_models,
        steady_state,
        steady_state_batch,
    )
    from .sweeps import load as sweep_load
    from .sweeps import save as sweep_save
    from .sweeps import sweep
    from .wing import Layer, StrainGauge, Wing
