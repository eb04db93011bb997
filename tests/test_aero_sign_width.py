"""The default sign width of eq. 1.9 (issue 17 item 4): a config's quasi-steady translational
force smooths sgn(v_z) over `SIGN_WIDTH` = 0.05 m/s. Its effect on the published quasi-steady
numbers (docs/validation.md: the resonant wing's thrust, the rotor's C_l = 0.39 at 4 rev/s, to
two digits) is far inside their printed precision, and it makes the rotor's periodic solve
converge where eq. 1.9 as printed does not (slow: rotor solves)."""

import numpy as np
import pytest

import flapjax as fj
from flapjax.aero import SIGN_WIDTH
from flapjax.config import build_model
from flapjax.config.build import build_aero
from flapjax.config.published import pan2024_config, resonant_wing_config
from flapjax.config.schema import validate
from flapjax.loads import loads


def test_config_default_sign_width():
    cfg = pan2024_config()
    assert "sign_width" not in cfg["aero"]
    aero = build_aero(validate(cfg))
    assert aero.terms[0].sign_width == SIGN_WIDTH == 0.05
    cfg["aero"]["sign_width"] = 0.0  # eq. 1.9 as printed, on request
    assert build_aero(validate(cfg)).terms[0].sign_width == 0.0


def _mean(cfg, width=None, component=2):
    if width is not None:
        cfg = {**cfg, "aero": {**cfg["aero"], "sign_width": width}}
    sol = fj.steady_state(build_model(cfg), throw=False)
    return float(loads(sol)["mean"]["force"][component]), int(sol.status)


@pytest.mark.slow
def test_default_sign_width_keeps_the_published_numbers():
    """Relative change of the default against eq. 1.9 as printed: rotor mean lift (hence C_l)
    < 0.2 % (C_l = 0.39 is printed to 0.005, 1.3 %), resonant wing thrust < 1e-6."""
    cfg = pan2024_config()
    (lift, st), (lift0, st0) = _mean(cfg), _mean(cfg, 0.0)
    assert st == st0 == 0
    assert abs(lift / lift0 - 1) < 2e-3
    cfg = resonant_wing_config(2)
    cfg["kinematics"] = {**cfg["kinematics"], "frequency_hz": 60.0}
    (fx, st), (fx0, st0) = _mean(cfg, component=0), _mean(cfg, 0.0, component=0)
    assert st == st0 == 0 and fx > 0
    assert abs(fx / fx0 - 1) < 1e-6


@pytest.mark.slow
def test_default_sign_width_makes_the_fast_rotor_converge():
    """At 8 rev/s Newton cycles about v_z = 0 with the jump of eq. 1.9 (status 2, failed);
    the smoothed sign converges."""
    cfg = pan2024_config()
    cfg["kinematics"] = {**cfg["kinematics"], "rotation_hz": 8.0}
    (lift, st), (_, st0) = _mean(cfg), _mean(cfg, 0.0)
    assert st == 0 and st0 == fj.solve.RESULTS.failed.value
    assert np.isfinite(lift) and lift > 0
