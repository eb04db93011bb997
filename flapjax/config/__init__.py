r"""TOML configuration <-> model, and dotted `--set` paths.

- `flapjax.config.schema`: the keys, their types and `validate`;
- `flapjax.config.toml`: `load_config` (a TOML file or a preset name), `apply_set`, `to_toml`;
- `flapjax.config.build`: config dict -> `Wing`, `Modes`, kinematics, aero, `FlappingWing`;
- `flapjax.config.published`: the published wings of the source documents as config data.

Every error is an `InputError` (alias `InputError`) with a one-line message naming the key and
the value.
"""

from .build import (
    build_aero,
    build_kinematics,
    build_mode_table,
    build_model,
    build_modes,
    build_wing,
    solver_options,
)
from .published import CONFIGS, DESCRIPTIONS
from .schema import QS_TERMS, SCHEMA, validate
from .toml import apply_set, load_config, to_toml

__all__ = [
    "CONFIGS",
    "DESCRIPTIONS",
    "QS_TERMS",
    "SCHEMA",
    "apply_set",
    "build_aero",
    "build_kinematics",
    "build_mode_table",
    "build_model",
    "build_modes",
    "build_wing",
    "load_config",
    "solver_options",
    "to_toml",
    "validate",
]
