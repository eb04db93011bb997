"""Vibration modes of the wing: the `Modes` container and its builders.

- `cantilever_modes`: analytic uniform Euler-Bernoulli cantilever.
- `beam_modes`: bending-torsion beam finite elements of a spanwise-varying composite wing.
- `plate_modes`: flat-shell (MITC4 + QM6) plate finite elements of the planform.
- `table_modes`: modes read from an external FE mode table (`read_mode_table`);
  `beam_mode_table`, `plate_mode_table` write the FE modes as one.
"""

from .base import Modes, check_count, gauge_strain_rows, mode_character
from .beam import beam_matrices, beam_mesh, beam_mode_table, beam_modes, safe_eigh
from .cantilever import cantilever_betas, cantilever_modes
from .plate import Extra, PlateMesh, plate_matrices, plate_mesh, plate_modes
from .plate_table import plate_mode_table
from .table import ModeTable, read_mode_table, table_modes, write_mode_table

__all__ = [
    "Extra",
    "ModeTable",
    "Modes",
    "PlateMesh",
    "beam_matrices",
    "beam_mesh",
    "beam_mode_table",
    "beam_modes",
    "cantilever_betas",
    "cantilever_modes",
    "check_count",
    "gauge_strain_rows",
    "mode_character",
    "plate_matrices",
    "plate_mesh",
    "plate_mode_table",
    "plate_modes",
    "read_mode_table",
    "safe_eigh",
    "table_modes",
    "write_mode_table",
]
