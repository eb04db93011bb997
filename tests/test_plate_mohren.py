"""Mohren's flapping plate with plate modes (issue 12): inertial sensing against Table 5.1 of
`004_d85614fd45cd03be.txt`.

Table 5.1 (FE column, constant rotation at 3 rev/s, 10 Hz flapping, 15 deg): a left-right
strain difference at f_f of 7.30e-6 about X and 4.85e-6 about Y. `tests/test_mohren_axes.py`
derives that a linear model with the exact kinematics has no f_f load for X (the twist load
vanishes identically and the in-plane load has only even harmonics); for Y the Coriolis force
of the flapping velocity lies in the wing's plane, and only the plate's in-plane mode carries
it. One plate build per module (the kinematics are swapped on it).
"""

import dataclasses

import numpy as np
import pytest

import flapjax as fj
from flapjax.config.build import build_kinematics, build_wing
from flapjax.config.published import (
    MOHREN2015_PLATE_FE_HZ,
    MOHREN2015_PLATE_SELECT,
    mohren2015_config,
)
from flapjax.modes.plate import plate_modes
from flapjax.presets import mohren2015

pytestmark = pytest.mark.slow

TABLE_5_1_FE = {"x": 7.30e-6, "y": 4.85e-6}  # 004_...txt Table 5.1, FE, constant rotation


@pytest.fixture(scope="module")
def plate():
    return mohren2015(structure="plate")


def _with(model, rotation, axis, rate_sign=1.0):
    k = mohren2015_config(rotation, axis)["kinematics"]
    if rate_sign < 0:
        k["body_rotation"]["rate_hz"] *= -1.0
    return dataclasses.replace(model, kinematics=build_kinematics(k))


def _difference(model):
    sol = fj.steady_state(model)
    assert int(sol.status) == 0
    d = 1e-6 * (np.asarray(sol.output("left")) - np.asarray(sol.output("right")))
    c = 2 * np.fft.rfft(d) / d.size  # amplitude per bin of 1/T
    return c, float(model.period)


def test_kept_modes_are_the_documented_ones(plate):
    cfg = mohren2015_config(structure="plate")
    m = cfg["modes"]
    full = plate_modes(build_wing(cfg), m["count"], elements=m["elements"],
                       chord_elements=m["chord_elements"])
    fe = np.asarray(full.natural_frequency)[list(MOHREN2015_PLATE_SELECT)] / (2 * np.pi)
    np.testing.assert_allclose(fe[2:], MOHREN2015_PLATE_FE_HZ, rtol=2e-3)
    assert plate.modes.character == ("bending", "torsion", "bending", "in-plane")


def test_constant_rotation_about_y_table_5_1(plate):
    c, T = _difference(_with(plate, "constant", "y"))
    n = int(round(10.0 * T))
    assert np.argmax(np.abs(c[1:])) + 1 == n  # the largest component is at f_f
    assert TABLE_5_1_FE["y"] / 2 < abs(c[n]) < TABLE_5_1_FE["y"] * 2
    back, _ = _difference(_with(plate, "constant", "y", -1.0))
    np.testing.assert_allclose(back[n], -c[n], rtol=1e-6)  # the sign flips with the rotation


def test_constant_rotation_about_x_has_no_first_harmonic(plate):
    """The linear model's answer for X (derivation in test_mohren_axes.py): nothing at f_f
    beyond the elastic motion's own small gyroscopic terms, a 2 f_f in-plane response."""
    c, T = _difference(_with(plate, "constant", "x"))
    n = int(round(10.0 * T))
    assert abs(c[n]) < 1e-3 * TABLE_5_1_FE["x"]
    assert abs(c[2 * n]) > 100 * abs(c[n])


def test_no_rotation_no_difference(plate):
    c, _ = _difference(plate)
    assert np.max(np.abs(c)) < 1e-11


def test_periodic_rotation_gives_side_bands(plate):
    """30 deg at 3 Hz (Fig. 2.2): f_f +- f_r components (7 and 13 Hz) for both axes."""
    for axis in ("x", "y"):
        c, T = _difference(_with(plate, "periodic", axis))
        a = np.abs(c)
        n_f, n_r = int(round(10.0 * T)), int(round(3.0 * T))
        for n in (n_f - n_r, n_f + n_r):
            assert a[n] > 1e-8 and a[n] > 1e3 * a[n_f]
