"""Flight velocity (issue 17 item 1): the free stream in every aerodynamic velocity."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax import params
from flapjax.config import published
from flapjax.config.build import build_kinematics
from flapjax.config.schema import validate
from flapjax.errors import InputError
from flapjax.kinematics import (
    BodyRotation,
    Harmonic,
    Sinusoidal,
    StrokeDeviationPitch,
    flight_from_velocity,
    rot_x,
    rot_y,
    rot_z,
)

U = np.array([4.0, 0.5, -1.0])


@eqx.filter_jit
def _velocity(kin, t):
    return kin.motion(jnp.asarray(t)).velocity


def test_flight_velocity_in_wing_axes_is_R_transpose_U():
    """v0 = R_wb^T U_b with R_wb the wing-to-body rotation written here from the angles."""
    speed, direction = flight_from_velocity(U)
    kin = StrokeDeviationPitch(frequency=10.0, stroke=Harmonic(0.5), deviation=Harmonic(0.1),
                               pitch=Harmonic(0.3, 0.2, 0.1, cosine=True), flight_speed=speed,
                               flight_direction=direction)
    t = 0.013
    p = 10.0 * t
    phi = 0.5 * np.sin(2 * np.pi * p)
    th = 0.1 * np.sin(2 * np.pi * p)
    al = 0.3 * np.cos(2 * np.pi * p + 0.2) + 0.1
    R = np.asarray(rot_x(phi) @ rot_z(th) @ rot_y(al))
    np.testing.assert_allclose(np.asarray(_velocity(kin, t)), R.T @ U,
                               rtol=1e-12, atol=1e-14)
    sin = Sinusoidal(frequency=10.0, amplitude=0.5, flight_speed=speed,
                     flight_direction=direction)
    np.testing.assert_allclose(np.asarray(_velocity(sin, t)),
                               np.asarray(rot_x(phi)).T @ U, rtol=1e-12, atol=1e-14)
    # with a body rotation the flight velocity is fixed in the (turning) body's axes
    body = BodyRotation(flapping=kin, axis=(0.0, 0.0, 1.0), rate=3.0, cycles=1)
    np.testing.assert_allclose(np.asarray(_velocity(body, t)), R.T @ U,
                               rtol=1e-12, atol=1e-14)


def _hover_and_zero_flight(model):
    kin = model.kinematics
    return eqx.tree_at(lambda m: m.kinematics, model,
                       Sinusoidal(frequency=kin.frequency, amplitude=kin.amplitude,
                                  flight_speed=0.0, flight_direction=(1.0, 0.0, 0.0)))


def test_zero_flight_speed_reproduces_hover_vector_field(air2):
    """The paper wing (normal drag, two-way): the same vector field with a flight speed of 0
    (the projected hover integrals against the quadrature of the flight path)."""
    fly = _hover_and_zero_flight(air2)
    a, b = air2.reduced(), fly.reduced()
    z = jnp.asarray([1e-5, -2e-3])
    for t in (0.0, 0.013, 0.061):
        np.testing.assert_allclose(np.asarray(b.vector_field(t, z)),
                                   np.asarray(a.vector_field(t, z)), rtol=1e-12)


@pytest.mark.slow
def test_zero_flight_speed_reproduces_hover(air2):
    """The paper wing (normal drag, two-way) with a flight speed of 0: the same orbit."""
    fly = _hover_and_zero_flight(air2)
    a = fj.steady_state(air2, steps_per_period=64)
    b = fj.steady_state(fly, steps_per_period=64)
    np.testing.assert_allclose(np.asarray(b.z), np.asarray(a.z), rtol=1e-12, atol=1e-18)


def test_flight_speed_is_a_registered_sweepable_leaf():
    k = build_kinematics({"frequency_hz": 10.0, "amplitude_deg": 30.0,
                          "flight_velocity": [3.0, 0.0, -4.0]})
    assert float(k.flight_speed) == pytest.approx(5.0)
    np.testing.assert_allclose(k.flight_direction, (0.6, 0.0, -0.8))
    model = fj.FlappingWing(modes=None, kinematics=k, aero=fj.Vacuum())
    ax = params.resolve(model, "kinematics.flight_speed")
    assert ax.range == params.NON_NEGATIVE
    m2 = params.set_value(model, ax, 2.0)
    np.testing.assert_allclose(np.asarray(m2.kinematics.flight_velocity), [1.2, 0.0, -1.6])
    # through a body rotation (the flapping holds the leaf)
    body = fj.FlappingWing(modes=None, aero=fj.Vacuum(),
                           kinematics=BodyRotation(flapping=k, axis=(0, 0, 1.0), rate=0.0))
    m3 = params.set_value(body, params.resolve(body, "kinematics.flight_speed"), 1.0)
    assert float(m3.kinematics.flapping.flight_speed) == 1.0
    with pytest.raises(InputError, match="kinematics.flight_speed"):
        Sinusoidal(frequency=10.0, amplitude=0.5, flight_speed=-1.0)


def test_flight_velocity_config_errors():
    cfg = published.schwab2019_config()
    cfg["kinematics"]["flight_velocity"] = [1.0, 2.0]
    with pytest.raises(InputError, match="kinematics.flight_velocity must have 3 values"):
        validate(cfg)
    cfg["kinematics"]["flight_velocity"] = "fast"
    with pytest.raises(InputError, match="kinematics.flight_velocity"):
        validate(cfg)


@pytest.mark.slow
def test_flight_outputs_are_wind_axis_components():
    """flight_lift / flight_thrust of the forward-flight plate: the mean force along
    U(cos a, 0, -sin a) and normal to it (written here), the suction force positive (thrust),
    the body and inertial frames equal without a body rotation."""
    import sys
    from pathlib import Path

    from flapjax import outputs
    from flapjax.config.build import build_model
    from flapjax.loads import loads

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))
    from plate import plate_config

    a = np.deg2rad(10.0)
    sol = fj.steady_state(build_model(plate_config(
        0.2, 10.0, terms=("translational", "rotational", "added-mass", "suction"))))
    F = loads(sol)["mean"]["force"]
    out = outputs.evaluate([("flight_lift", {}), ("flight_thrust", {}), ("side_force", {}),
                            ("suction_force", {}),
                            ("flight_lift", {"frame": "inertial"})], sol)
    np.testing.assert_allclose(float(out["flight_thrust"]), F[0] * np.cos(a) - F[2] * np.sin(a),
                               rtol=1e-12)
    np.testing.assert_allclose(float(out["flight_lift"]), F[0] * np.sin(a) + F[2] * np.cos(a),
                               rtol=1e-12)
    # side = lift x thrust = (0, 1, 0) here
    np.testing.assert_allclose(float(out["side_force"]), F[1], rtol=1e-12)
    assert float(out["suction_force"]) > 0
