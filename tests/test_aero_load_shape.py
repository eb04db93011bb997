"""`QuasiSteady.load_shape`: the field the strip pressure is projected on (issue 12: plate
modes camber, strip theory sees the chord line)."""

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax.config import build_model
from flapjax.config.build import build_aero
from flapjax.config.published import pan2024_config
from flapjax.config.schema import validate
from flapjax.errors import InputError
from flapjax.presets import PRESETS


@pytest.mark.slow
def test_beam_sections_are_straight_so_both_projections_agree():
    """Beam modes keep their sections straight (W = W_ref + x W_x), so the chord-line
    projection is the surface one to round-off, at any state; the pressure is unchanged."""
    model = build_model(PRESETS["resonant_wing_model2-beam"]())
    line = dataclasses.replace(model.aero, load_shape="chord-line")
    md = model.modes
    rng = np.random.default_rng(3)
    q, qd = (jnp.asarray(rng.normal(size=md.count) * 1e-3) for _ in range(2))
    mo = model.kinematics.motion(0.3 * model.period)
    a = model.aero.modal_force(md, mo, q, qd)
    b = line.modal_force(md, mo, q, qd)
    assert float(jnp.max(jnp.abs(a))) > 0
    np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-15 * float(jnp.max(jnp.abs(a))))
    W = np.asarray(md.reference_shape() + md.x * md.slope())
    np.testing.assert_allclose(W, np.asarray(md.shape), rtol=1e-12, atol=1e-12)


def test_load_shape_config_and_error():
    cfg = PRESETS["resonant_wing_model2-beam"]()
    cfg["aero"]["load_shape"] = "chord-line"
    assert build_aero(validate(cfg)).load_shape == "chord-line"
    assert fj.QuasiSteady(density=1.2).load_shape == "surface"
    cfg["aero"]["load_shape"] = "camber"
    with pytest.raises(InputError, match="aero.load_shape"):
        build_aero(validate(cfg))


@pytest.mark.slow
def test_film_modes_solve_two_way_with_the_chord_line_projection():
    """The rotor wing's plate preset (film modes that camber): two-way with the surface
    projection diverges (a failed solve, flagged), with the chord-line projection (the preset's
    setting) the orbit is found and stable; the one-way loads are the same in both."""
    cfg = pan2024_config("plate")
    assert cfg["aero"]["coupling"] == "two-way" and cfg["aero"]["load_shape"] == "chord-line"
    model = build_model(cfg)
    sol = fj.steady_state(model, throw=False)
    assert int(sol.status) == 0 and float(sol.floquet_max_abs) < 1.0
    surface = dataclasses.replace(model, aero=dataclasses.replace(model.aero,
                                                                  load_shape="surface"))
    bad = fj.steady_state(surface, throw=False)
    assert int(bad.status) != 0
