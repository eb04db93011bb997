"""The small-rotation validity warning of single solves (`solve.validity_warnings`)."""

from types import SimpleNamespace

import numpy as np

from flapjax import solve


def test_twist_beyond_the_small_rotation_limit_warns():
    model = SimpleNamespace(modes=SimpleNamespace(y=np.array([0.0, 0.05])))  # a 5 cm span
    limit = solve.LINEAR_TWIST_LIMIT
    assert solve.validity_warnings(model, 0.0, 2 * 0.9 * limit) == []
    (w,) = solve.validity_warnings(model, 0.0, 2 * 1.1 * limit)
    assert "twist" in w and f"{np.degrees(1.1 * limit):.0f} deg" in w
    # tan(0.5) / 0.5 - 1: the small-angle slope overstates the angle by 9 %
    assert 0.08 < np.tan(limit) / limit - 1 < 0.1
