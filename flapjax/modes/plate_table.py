r"""Plate modes as a mode table: the plate counterpart of `beam_mode_table`.

`plate_mode_table` writes the plate finite-element modes (`flapjax.modes.plate`) at the nodes of
the plate mesh: W (`shape` rows) and the mid-plane's in-plane displacements U, V (`shape_u`,
`shape_v` rows), the FE frequencies and the modal strain of every gauge (layout:
`flapjax.modes.table`). The nodes form a grid of chord fractions x span fractions (row i at
$s_i$, column j at $\eta_j$ from the leading edge), so `table_modes` reads the table back with its
tensor-product spline.

The nodal values are recovered from the plate's own `Modes` (no second solve and no copy of its
sign convention): with two Gauss points per element along the span and across the chord, the
values at an element's four Gauss points are the bilinear interpolation of its four nodal values
at fractions $f_{1,2} = (1 \mp 1/\sqrt 3)/2$, and linear extrapolation to fractions 0 and 1,
$v(0) = (f_2 v_1 - f_1 v_2)/(f_2 - f_1)$, $v(1) = ((1 - f_1) v_2 - (1 - f_2) v_1)/(f_2 - f_1)$,
along each direction returns the nodal values exactly (to round-off). It lives in its own module
because `flapjax.modes.table` sits below `flapjax.modes.plate` (which imports `beam`, which
imports `table`).
"""

from __future__ import annotations

import numpy as np

from .._checks import concrete
from ..errors import InputError
from ..wing import Wing
from .base import check_count
from .plate import PLATE_CHORD_ELEMENTS, PLATE_ELEMENTS, mesh_lines, plate_mesh, plate_modes
from .table import ModeTable

_F1, _F2 = 0.5 * (1 - 1 / np.sqrt(3.0)), 0.5 * (1 + 1 / np.sqrt(3.0))


def _to_nodes(q: np.ndarray, axis: int) -> np.ndarray:
    """Values at the two Gauss fractions (axis `axis` + 1 has length 2, per element along
    `axis`) to the values at the element ends: the nodes along `axis` (length elements + 1)."""
    q = np.moveaxis(q, (axis, axis + 1), (0, 1))  # (elements, 2, ...)
    v1, v2 = q[:, 0], q[:, 1]
    start = (_F2 * v1 - _F1 * v2) / (_F2 - _F1)
    end = ((1 - _F1) * v2 - (1 - _F2) * v1) / (_F2 - _F1)
    nodes = np.concatenate([start, end[-1:]], axis=0)
    return np.moveaxis(nodes, 0, axis)


def plate_mode_table(wing: Wing, count: int = 1, *, elements: int = PLATE_ELEMENTS,
                     chord_elements: int = PLATE_CHORD_ELEMENTS, root: str = "clamped",
                     extra=None) -> ModeTable:
    """The plate modes of `wing` as a `ModeTable` with U, V and W at every plate node
    (mass-normalised FE shapes, $\\int\\phi_j\\cdot\\phi_k\\,dm = \\delta_{jk}$), the FE
    frequencies and the modal strain of every gauge, e.g. to write with `write_mode_table`.

    **Arguments:** as `plate_modes` (`elements`, `chord_elements`: the mesh; `root`, `extra`:
    supports, stiffeners).

    **Returns:** `ModeTable` with `inplane` (module docstring of `flapjax.modes.table`); `y` is
    measured from the clamped root (the table's convention), x as in the wing frame.
    """
    count = check_count(count)
    modes = plate_modes(wing, count, elements=elements, chord_elements=chord_elements,
                        chord_points=2, span_points=2, root=root, extra=extra)
    x, y = np.asarray(modes.x), np.asarray(modes.y)
    W = np.asarray(modes.shape)  # (n, m)
    UV = np.asarray(modes.inplane_shape)  # (n, 2, m)
    # the quadrature is (row, span point, column, chord point), 2 points each way
    rows = int(np.unique(np.round(y / max(np.max(np.abs(y)), 1e-300), 10)).size) // 2
    cols = y.size // (4 * rows) if rows else 0
    if rows < 1 or 4 * rows * cols != y.size:
        raise InputError("plate_mode_table: the plate's quadrature is not a row x column grid")

    def nodal(a):  # (..., m) -> (..., rows + 1, cols + 1)
        q = a.reshape(a.shape[:-1] + (rows, 2, cols, 2))
        k = a.ndim - 1
        return _to_nodes(_to_nodes(q, k), k + 1)

    nodes = np.asarray(plate_mesh(wing, *mesh_lines(wing, elements, chord_elements)).nodes)
    size = np.max(np.abs(nodes))
    if nodes.shape[0] != (rows + 1) * (cols + 1) or not np.allclose(
            np.stack([nodal(x).ravel(), nodal(y).ravel()], 1), nodes, rtol=0, atol=1e-9 * size):
        raise InputError("plate_mode_table: the plate's quadrature does not match its mesh")
    Wn, UVn = nodal(W), nodal(UV)
    root_y = float(concrete(wing.root_offset))
    strain = {name: np.asarray(modes.gauge_strain[i]) for i, name in enumerate(wing.gauge_names)}
    return ModeTable(frequency_hz=np.asarray(modes.natural_frequency) / (2 * np.pi),
                     x=nodes[:, 0], y=nodes[:, 1] - root_y,
                     shape=Wn.reshape(count, -1).T,
                     damping_ratio=None, strain=strain,
                     inplane=UVn.reshape(count, 2, -1).transpose(2, 1, 0))
