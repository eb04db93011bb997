"""Spanwise design variables on plate thickness (issue 12 item 6): the design step (plate modes,
periodic solve, objective) is differentiable in the thickness stations, checked against central
differences."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from flapjax.config.published import schwab2019_config
from flapjax.design import DesignProblem, Objective, Spanwise


@pytest.fixture(scope="module")
def plate_problem():
    cfg = schwab2019_config("air", "two-way", "plate")
    cfg["wing"]["layers"] = []
    cfg["modes"].update(elements=6, chord_elements=2, count=1)
    return DesignProblem(cfg, Spanwise("thickness", (0.0, 1.0), 5e-5, 5e-4),
                         steps_per_period=32)


@pytest.mark.slow
def test_plate_design_gradient_matches_finite_differences(plate_problem):
    """d(1w gauge strain)/d(thickness at the root and the tip): plate eigen-solve and two-way
    periodic solve, against central differences (relative step 1e-4)."""
    obj = Objective("harmonic", sensor="gauge", order=1)
    v0 = jnp.asarray(plate_problem.initial())
    f = jax.jit(lambda v: obj.value(plate_problem.evaluate(v)))
    g = np.asarray(jax.grad(f)(v0))
    for i in range(2):
        h = 1e-4 * float(v0[i])
        e = jnp.zeros(2).at[i].set(h)
        fd = (float(f(v0 + e)) - float(f(v0 - e))) / (2 * h)
        assert g[i] == pytest.approx(fd, rel=1e-5), i


@pytest.mark.slow
def test_plate_frequency_scales_with_thickness(plate_problem):
    """A uniform plate's frequencies scale linearly with its thickness (D ~ t^3, mass ~ t)."""
    obj = Objective("natural_frequency", mode=1)
    f1 = float(obj.value(plate_problem.evaluate(jnp.asarray([1e-4, 1e-4]))))
    f2 = float(obj.value(plate_problem.evaluate(jnp.asarray([2e-4, 2e-4]))))
    assert f2 / f1 == pytest.approx(2.0, rel=1e-3)  # shear deformation: O((t/L)^2)
