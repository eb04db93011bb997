"""The resonant wing of `003_216a003558f2dc3b.txt` with plate + rod modes and quasi-steady air
(issue 12). One plate build per wing; the kinematics are swapped for the frequency sweep.

Published (sect. 3.2, Fig. 9; sect. 4, Fig. 11): model 2 thrust peaks at 35.9 gf at 57.9 Hz
(measured; computed 33.9 gf at 60 Hz); at 60 Hz the feathering at 50 % span is 58.2 deg and
leads the flapping by about 95 deg. Model 1: 18.7 gf at 45.9 Hz (measured).

Measured here (README "Plate wings"): model 2 peaks at 60 Hz with 31.6 gf among the orbits the
solver reports stable (stable at 20-30, 60 and 65 Hz only); at 35-55 and 70-75 Hz the
quasi-steady orbits are unstable (Floquet multipliers up to 1.9) and at 80-90 Hz the solve
fails; at the peak the chord line of the 50 % section turns to a slope of 2.1 (an angle of
64.6 deg, half range; fundamental 72.8 deg), leading by 100 deg. These are the linear
model's numbers far outside its small-rotation range (the model warns): the wing flaps
broadside, so a strip's angle of attack stays 90 deg whatever its feathering, and a chord
line at 65 deg would stretch the chord 2.3x (README "Plate wings").
"""

import dataclasses

import numpy as np
import pytest

import flapjax as fj
from flapjax.config.build import build_kinematics
from flapjax.config.published import resonant_wing_config
from flapjax.loads import section_angles, section_fundamentals
from flapjax.outputs import OUTPUTS
from flapjax.presets import resonant_wing_model2

pytestmark = pytest.mark.slow

GF = 9.80665e-3  # N per gram-force
PEAK_HZ, PEAK_GF = 57.9, 35.9  # 003_...txt sect. 3.2, model 2, measured


@pytest.fixture(scope="module")
def sweep():
    model = resonant_wing_model2()
    k = resonant_wing_config(2, "plate")["kinematics"]
    rows = []
    for f in np.arange(20.0, 92.5, 5.0):
        m = dataclasses.replace(model, kinematics=build_kinematics(dict(k, frequency_hz=f)))
        sol = fj.steady_state(m, throw=False)
        rows.append((f, float(OUTPUTS["thrust"](sol)) / GF, int(sol.status),
                     float(sol.floquet_max_abs), m, sol))
    return rows


def test_four_out_of_plane_plate_modes():
    m = resonant_wing_model2()
    assert m.modes.count == 4 and m.modes.inplane_shape is not None
    assert "in-plane" not in m.modes.character


def test_unstable_orbits_are_flagged(sweep):
    for _, _, status, mu, _, _ in sweep:
        if status == 0:
            assert mu < 1.0 + 1e-6
        if mu > 1.0 + 1e-3 and np.isfinite(mu):
            assert status != 0  # never reported "ok"


def test_thrust_peak_frequency_and_size(sweep):
    """Among the stable orbits the thrust peaks within 15 % of 57.9 Hz and reaches 35.9 gf
    within +-35 % (the issue's acceptance bands)."""
    ok = [(f, t) for f, t, status, *_ in sweep if status == 0]
    f_peak, t_peak = max(ok, key=lambda r: r[1])
    assert abs(f_peak / PEAK_HZ - 1) <= 0.15
    assert abs(t_peak / PEAK_GF - 1) <= 0.35


def test_feathering_at_the_peak_amplitude_and_lead(sweep):
    """sect. 4 (model 2 at 60 Hz, 50 % semi-span): feathering amplitude 58.2 deg, 95.1 deg ahead
    of the flapping; the issue's bands 58 +- 15 deg and 95 +- 25 deg. The amplitude is the half
    range of the deformed chord line's angle over the period (the paper reads its amplitude off
    the time history, Fig. 11b); the lead is that of the fundamentals. The fundamental's
    amplitude, 72.8 deg, lies at the band's edge; both are the linear model's numbers at a
    chord-line slope of 2.1, outside its small-rotation range (module docstring)."""
    ok = [r for r in sweep if r[2] == 0]
    f, _, _, _, m, sol = max(ok, key=lambda r: r[1])
    y50 = 0.030 + 0.5 * 0.110  # 50 % of the 110 mm semi-span from the 30 mm arm
    flap, feather = section_angles(m, sol.t, sol.z, y50)
    half_range = 0.5 * (float(np.max(feather)) - float(np.min(feather)))
    _, _, lead = section_fundamentals(flap, feather)
    assert abs(np.degrees(half_range) - 58.0) <= 15.0
    assert abs(float(lead) - 95.0) <= 25.0
