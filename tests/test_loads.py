"""Forces, power balance, section motion and motor matching (flapjax.loads)."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax.aero import Rotational, StripState, Translational
from flapjax.config import build_model, build_wing
from flapjax.kinematics import Harmonic, StrokeDeviationPitch
from flapjax.loads import (
    loads,
    motor_match,
    passive_rotation_rate,
    rotor_coefficients,
    section_motion,
)
from flapjax.presets import PRESETS


@pytest.fixture(scope="module")
def paper():
    cfg = PRESETS["schwab2019-air"]()
    return build_model(cfg), build_wing(cfg)


@pytest.mark.parametrize("aero", [
    fj.NormalDrag(C=3.0, density=1.22, linearised=False),
    fj.QuasiSteady(density=1.22, terms=(Translational(), Rotational())),
], ids=["exact-drag", "quasi-steady"])
def test_energy_balance(paper, aero):
    """<P_in> = <P_aero> + <P_damp> over a period (module docstring of flapjax.loads); the
    measured residual is 9e-9 (exact drag) and 1e-7 (quasi-steady) at 128 steps."""
    model, wing = paper
    sol = fj.steady_state(eqx.tree_at(lambda m: m.aero, model, aero))
    m = loads(sol, wing=wing)["mean"]
    assert m["aero_power"] > 0 and m["damping_power"] > 0
    np.testing.assert_allclose(m["input_power"], m["aero_power"] + m["damping_power"],
                               rtol=1e-6)


def test_rigid_torque_averages_out_and_vacuum_power(paper):
    model, wing = paper
    vac = eqx.tree_at(lambda m: m.aero, model, fj.Vacuum())
    sol = fj.steady_state(vac)
    with_i, without = loads(sol, wing=wing), loads(sol)
    assert np.max(np.abs(with_i["root_torque"] - without["root_torque"])) > 1e-6
    np.testing.assert_allclose(with_i["mean"]["input_power"], without["mean"]["input_power"],
                               rtol=1e-9)
    np.testing.assert_allclose(with_i["mean"]["input_power"], with_i["mean"]["damping_power"],
                               rtol=1e-6)
    np.testing.assert_allclose(with_i["force"], 0.0, atol=0.0)


def test_face_on_flapping_has_no_thrust_and_zero_mean_normal_force(paper):
    model, _ = paper
    L = loads(fj.steady_state(model))
    # the plain plate does not twist, so the force stays along its normal (no thrust) ...
    np.testing.assert_allclose(L["force_wing"][:, 0], 0.0, atol=1e-15)
    # ... and the normal force of the symmetric stroke averages out
    assert abs(L["mean"]["force_wing"][2]) < 1e-6 * np.max(np.abs(L["force_wing"][:, 2]))


def test_section_motion_of_a_rigid_pitching_wing(paper):
    """Rigid wing (vacuum, stiff): flapping amplitude = stroke amplitude, feathering = pitch
    amplitude, and a cosine pitch on a sine stroke leads it by 90 deg."""

    model, _ = paper
    kin = StrokeDeviationPitch(frequency=1.0, stroke=Harmonic(np.deg2rad(30)),
                               pitch=Harmonic(np.deg2rad(45), cosine=True))
    rigid = eqx.tree_at(lambda m: (m.kinematics, m.aero), model, (kin, fj.Vacuum()))
    sm = section_motion(fj.steady_state(rigid), 0.025)
    np.testing.assert_allclose(sm["flapping_amplitude_deg"], 30.0, rtol=1e-3)
    np.testing.assert_allclose(sm["feathering_amplitude_deg"], 45.0, rtol=1e-9)
    np.testing.assert_allclose(sm["feathering_lead_deg"], 90.0, atol=0.1)


def test_motor_match_known_crossing():
    f = np.linspace(10, 80, 71)
    need = 1e-5 * f**2  # wing torque rising with f^2
    speed = np.linspace(0, 200, 201)  # rev/s
    torque = 0.05 - 2.5e-4 * speed  # linear motor curve, stall 0.05 N m
    # crossing: 1e-5 f^2 = 0.05 - 2.5e-4 f (ratio 1): f = 61.2 Hz
    root = (-2.5e-4 + np.sqrt(2.5e-4**2 + 4e-5 * 0.05)) / 2e-5
    assert motor_match(f, need, speed, torque) == pytest.approx(root, rel=2e-3)
    # a 2:1 reduction doubles the torque and the motor speed
    r2 = motor_match(f, need, speed, torque, ratio=2.0)
    root2 = (-1e-3 + np.sqrt(1e-3**2 + 4e-5 * 0.1)) / 2e-5
    assert r2 == pytest.approx(root2, rel=2e-3)
    assert np.isnan(motor_match(f, 1e-9 * f, speed, torque))
    with pytest.raises(fj.ConfigError, match="increasing"):
        motor_match(f[::-1], need, speed, torque)


def test_rotor_coefficients_definitions():
    out = rotor_coefficients(0.09, 0.03, density=1.22, area=0.01, frequency=10.0,
                             stroke_amplitude=np.deg2rad(60), radius=0.16, input_power=3.0)
    U = 2 * 10.0 * np.deg2rad(60) * 0.16  # 002_...txt: U = 2 f Phi R
    np.testing.assert_allclose(out["C_l"], 0.09 / (0.5 * 1.22 * U**2 * 0.01))
    np.testing.assert_allclose(out["P_f"], out["C_l"] / (out["C_l"] - out["C_d"]))
    np.testing.assert_allclose(out["S_P"], 0.03)
    assert jnp.isfinite(out["C_d"])


@pytest.mark.slow
def test_resonant_wing_thrust_peaks_near_first_natural_frequency():
    """003_...txt sect. 3.2: thrust of model 2 peaks near its first natural frequency (35.9 gf
    at 57.9 Hz measured, 33.9 gf at 60 Hz computed). flapjax (beam modes, quasi-steady air,
    arm 30 mm): the peak lies within 15 % of the first spanwise-bending frequency in air
    (78.7 Hz with the strip added mass); its magnitude (3.6 gf) is ten times below the
    paper's, whose feathering comes from a chordwise plate mode the beam model lacks."""
    cfg = PRESETS["resonant_wing_model2-beam"]()
    cfg["wing"]["root_offset"] = 0.03
    cfg["aero"] = {"model": "quasi-steady", "density": 1.22}
    cfg["modes"].update(count=2, elements=10)
    model, wing = build_model(cfg), build_wing(cfg)
    Ma = np.asarray(model.aero.added_mass_matrix(model.modes))
    K = np.diag(np.asarray(model.modes.natural_frequency) ** 2)
    f_air = np.sqrt(np.min(np.linalg.eigvals(np.linalg.solve(np.eye(2) + Ma, K)).real)) / (
        2 * np.pi)
    fs = np.arange(50.0, 91.0, 10.0)
    thrust = []
    for f in fs:
        m = eqx.tree_at(lambda x: x.kinematics.frequency, model, jnp.asarray(f))
        L = loads(fj.steady_state(m, steps_per_period=240), wing=wing)
        thrust.append(L["mean"]["force"][0])
    thrust = np.asarray(thrust)
    assert np.all(thrust[:3] > 0) and thrust.max() > 1.5 * thrust[0]
    assert abs(fs[np.argmax(thrust)] / f_air - 1) < 0.15  # 70 Hz against 78.7 Hz


def test_sign_width_smooths_only_near_zero_normal_velocity():
    """tanh(v_z / w) replaces sgn(v_z) of eq. 1.9: equal to it to 1e-12 where |v_z| >> w, and
    odd and continuous through v_z = 0."""

    vz = jnp.array([-2.0, -1e-3, 0.0, 1e-3, 2.0])
    s = StripState(vx=jnp.ones(5), vz=vz, speed=jnp.sqrt(1 + vz**2),
                   alpha=jnp.arctan2(jnp.abs(vz), 1.0), pitch_rate=jnp.zeros(5),
                   accel_mid=jnp.zeros(5), chord=jnp.full(5, 0.02), x_le=jnp.zeros(5),
                   x_mid=jnp.full(5, -0.01), axis_fraction=jnp.zeros(5))
    exact = np.asarray(Translational().normal_force(s, 1.2)[0])
    smooth = np.asarray(Translational(sign_width=0.05).normal_force(s, 1.2)[0])
    np.testing.assert_allclose(smooth[[0, 4]], exact[[0, 4]], rtol=1e-12)
    assert smooth[2] == 0.0 and exact[1] == -exact[3] != 0.0
    assert abs(smooth[1]) < 0.03 * abs(exact[1])  # tanh(0.02) ~ 0.02


@pytest.mark.slow
def test_passive_rotation_rate_zeroes_the_mean_yaw_moment():
    """A free rotor settles where <M . a> = 0 (002_...txt): flapjax's Brent search on steady
    states, checked by a steady solve at the returned rate. The paper measures 45 rad/s for the
    RW wings at 10.5 Hz (sect. 3.3.3); the coarse quasi-steady model here gives the same order."""

    cfg = PRESETS["pan2024_dw_a-beam"]()
    cfg["modes"].update(elements=6)
    cfg["aero"]["sign_width"] = 0.05
    model, wing = build_model(cfg), build_wing(cfg)
    r = passive_rotation_rate(model, (-2 * np.pi * 5, -2 * np.pi * 10), steps_per_period=80,
                              wing=wing, xtol=1e-6)
    m = eqx.tree_at(lambda x: x.kinematics.rate, model, jnp.asarray(r["rate"]))
    mean = loads(fj.steady_state(m, steps_per_period=80), wing=wing)["mean"]
    at4 = abs(loads(fj.steady_state(model, steps_per_period=80), wing=wing)["mean"]["moment"][2])
    assert abs(mean["moment"][2]) < 1e-5 * at4
    assert 20.0 < abs(r["rate"]) < 90.0
    with pytest.raises(fj.ConfigError, match="same sign"):
        passive_rotation_rate(model, (-2 * np.pi * 1, -2 * np.pi * 3), steps_per_period=80)
