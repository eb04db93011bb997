"""Spanwise design variables on plate thickness (issue 12 item 6): the design step (plate modes,
periodic solve, objective) is differentiable in the thickness stations, checked against central
differences.

The gradient check runs in a fresh Python process: its compilation (the plate eigen-solve and
the two-way periodic solve under `jax.grad`) is the largest of the suite, and once, late in a
long slow-test session, XLA aborted the whole test process while compiling it (it passes
alone). A subprocess keeps such a crash to this test and reports it as a failure.
"""

import json
import subprocess
import sys

import jax.numpy as jnp
import pytest

from flapjax.config.published import schwab2019_config
from flapjax.design import DesignProblem, Objective, Spanwise

_PROBLEM = """
from flapjax.config.published import schwab2019_config
from flapjax.design import DesignProblem, Objective, Spanwise

cfg = schwab2019_config("air", "two-way", "plate")
cfg["wing"]["layers"] = []
cfg["modes"].update(elements=6, chord_elements=2, count=1)
problem = DesignProblem(cfg, Spanwise("thickness", (0.0, 1.0), 5e-5, 5e-4),
                        steps_per_period=32)
"""

_GRADIENT = _PROBLEM + """
import json
import jax
import jax.numpy as jnp

obj = Objective("harmonic", sensor="gauge", order=1)
v0 = jnp.asarray(problem.initial())
# one compiled program: the gradient, and the values for the differences (a compile of the
# plain objective less, 4 s of the test)
vg = jax.jit(jax.value_and_grad(lambda v: obj.value(problem.evaluate(v))))
g = [float(x) for x in vg(v0)[1]]
fd = []
for i in range(2):
    h = 1e-4 * float(v0[i])
    e = jnp.zeros(2).at[i].set(h)
    fd.append((float(vg(v0 + e)[0]) - float(vg(v0 - e)[0])) / (2 * h))
print(json.dumps({"grad": g, "fd": fd}))
"""


@pytest.mark.slow
def test_plate_design_gradient_matches_finite_differences():
    """d(1w gauge strain)/d(thickness at the root and the tip): plate eigen-solve and two-way
    periodic solve, against central differences (relative step 1e-4)."""
    out = subprocess.run([sys.executable, "-c", _GRADIENT], capture_output=True, text=True,
                         timeout=1200)
    assert out.returncode == 0, out.stderr[-2000:]
    res = json.loads(out.stdout.strip().splitlines()[-1])
    for g, fd in zip(res["grad"], res["fd"], strict=True):
        assert g == pytest.approx(fd, rel=1e-5)


@pytest.mark.slow
def test_plate_frequency_scales_with_thickness():
    """A uniform plate's frequencies scale linearly with its thickness (D ~ t^3, mass ~ t)."""
    cfg = schwab2019_config("air", "two-way", "plate")
    cfg["wing"]["layers"] = []
    cfg["modes"].update(elements=6, chord_elements=2, count=1)
    problem = DesignProblem(cfg, Spanwise("thickness", (0.0, 1.0), 5e-5, 5e-4),
                            steps_per_period=32)
    obj = Objective("natural_frequency", mode=1)
    f1 = float(obj.value(problem.evaluate(jnp.asarray([1e-4, 1e-4]))))
    f2 = float(obj.value(problem.evaluate(jnp.asarray([2e-4, 2e-4]))))
    assert f2 / f1 == pytest.approx(2.0, rel=1e-3)  # shear deformation: O((t/L)^2)
