"""Three-dimensional kinematics, body rotation, base excitation, gravity and twist."""

import json
import tomllib
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import run_cli

import flapjax as fj
from flapjax.config import apply_set, build_kinematics, build_model, load_config, to_toml, validate
from flapjax.kinematics import (
    BaseExcitation,
    BodyRotation,
    Fourier,
    Harmonic,
    RotorPitch,
    SquarePitch,
    StrokeDeviationPitch,
    TriangularStroke,
    flapping_rotor,
)
from flapjax.presets import PRESETS, mohren2015
from flapjax.solve import _check_steps, auto_steps
from flapjax.sweeps import SWEEP_MAX_OMEGA_STEP, SWEEP_STEPS, sweep

D = np.deg2rad
KINEMATICS = {
    "sinusoidal": fj.Sinusoidal(frequency=10.0, amplitude=D(45)),
    "stroke-deviation-pitch": StrokeDeviationPitch(
        frequency=25.0, stroke=Harmonic(D(60)), deviation=Harmonic(D(5), shift=0.3),
        pitch=SquarePitch(D(40), sharpness=2.0, timing=0.2)),
    "triangular-fourier": StrokeDeviationPitch(
        frequency=25.0, stroke=TriangularStroke(D(60), 0.8),
        pitch=Fourier(cos=[D(30), D(5)], sin=[0.0, D(2)], offset=D(3))),
    "body-constant": BodyRotation(flapping=fj.Sinusoidal(frequency=10.0, amplitude=D(15)),
                                  axis=(1.0, 0.0, 0.0), rate=6 * np.pi),
    "body-periodic": BodyRotation(flapping=fj.Sinusoidal(frequency=10.0, amplitude=D(15)),
                                  axis=(0.0, 1.0, 0.0), amplitude=D(30), frequency=3.0),
    "base-excitation": BaseExcitation(flapping=fj.Sinusoidal(frequency=60.0, amplitude=D(10)),
                                      heave=Harmonic(0.003)),
    "rotor": flapping_rotor(10.0, D(60), 2 * np.pi * 3.0),
}
TS = jnp.array([0.0, 0.0071, 0.0133, 0.0377])


def _flat(m):
    return jnp.concatenate([m.omega, m.omega_dot, m.velocity, m.acceleration])


@pytest.mark.parametrize("name", list(KINEMATICS))
def test_kinematics_conformance(name):
    kin = KINEMATICS[name]
    eager = [np.asarray(_flat(kin.motion(t))) for t in TS]
    assert all(e.shape == (12,) and np.all(np.isfinite(e)) for e in eager)
    jitted = jax.jit(lambda k, t: _flat(k.motion(t)))
    for t, e in zip(TS, eager, strict=True):
        np.testing.assert_allclose(jitted(kin, t), e, rtol=1e-12, atol=1e-9)
    batched = jax.vmap(lambda t: _flat(kin.motion(t)))(TS)
    np.testing.assert_allclose(batched, np.stack(eager), rtol=1e-12, atol=1e-9)
    # phase_motion is motion at t = tau T
    tau = 0.37
    np.testing.assert_allclose(_flat(kin.phase_motion(jnp.asarray(tau))),
                               _flat(kin.motion(kin.period * tau)), rtol=1e-10, atol=1e-8)
    # gradient with respect to every floating leaf matches central differences on one of them
    t = TS[2]

    def energy(k):
        m = k.motion(t)
        return jnp.sum(m.omega**2) + 1e-4 * jnp.sum(m.omega_dot**2) + jnp.sum(m.acceleration**2)

    g = eqx.filter_grad(energy)(kin)
    leaves = [x for x in jax.tree.leaves(eqx.filter(g, eqx.is_inexact_array))]
    assert leaves and all(np.all(np.isfinite(x)) for x in leaves)
    freq = lambda k: k.flapping.frequency if hasattr(k, "flapping") else k.frequency  # noqa: E731
    if name == "rotor":
        freq = lambda k: k.flapping.frequency  # noqa: E731
    h = 1e-6 * float(freq(kin))
    fd = (energy(eqx.tree_at(freq, kin, freq(kin) + h))
          - energy(eqx.tree_at(freq, kin, freq(kin) - h))) / (2 * h)
    np.testing.assert_allclose(freq(g), fd, rtol=1e-6)


def test_body_rotation_closed_form_two_axis():
    """Flapping alpha = A sin(2 pi f t) about x on a body turning about z at a constant rate W:
    Omega = R_x(alpha)^T (0, 0, W) + (alpha', 0, 0) = (alpha', W sin(alpha), W cos(alpha))."""
    A, f, W = D(15), 10.0, 6 * np.pi
    kin = BodyRotation(flapping=fj.Sinusoidal(frequency=f, amplitude=A), axis=(0, 0, 1.0), rate=W)
    for t in np.asarray(TS):
        w = 2 * np.pi * f
        a, ad, add = A * np.sin(w * t), A * w * np.cos(w * t), -A * w**2 * np.sin(w * t)
        m = kin.motion(jnp.asarray(t))
        np.testing.assert_allclose(m.omega, [ad, W * np.sin(a), W * np.cos(a)], atol=1e-12)
        np.testing.assert_allclose(m.omega_dot, [add, W * np.cos(a) * ad, -W * np.sin(a) * ad],
                                   atol=1e-9)


def test_periodic_body_rotation_closed_form():
    """Periodic rotation theta = T sin(2 pi fr t) about y (004_...txt eq. 2.12):
    Omega = (alpha', theta' cos(alpha), -theta' sin(alpha))."""
    A, f, Th, fr = D(15), 10.0, D(30), 3.0
    kin = BodyRotation(flapping=fj.Sinusoidal(frequency=f, amplitude=A), axis=(0, 1.0, 0),
                       amplitude=Th, frequency=fr)
    for t in np.asarray(TS):
        a, ad = A * np.sin(2 * np.pi * f * t), A * 2 * np.pi * f * np.cos(2 * np.pi * f * t)
        thd = Th * 2 * np.pi * fr * np.cos(2 * np.pi * fr * t)  # eq. 2.13 prints sin: a typo
        m = kin.motion(jnp.asarray(t))
        np.testing.assert_allclose(m.omega, [ad, thd * np.cos(a), -thd * np.sin(a)], atol=1e-12)
    assert float(kin.period) == pytest.approx(1.0)  # 1 / gcd(10 Hz, 3 Hz)


def test_stroke_pitch_closed_form():
    """R = R_x(phi) R_y(alpha): Omega = R_y(alpha)^T (phi', 0, 0) + (0, alpha', 0)
    = (phi' cos(alpha), alpha', phi' sin(alpha))."""
    kin = StrokeDeviationPitch(frequency=20.0, stroke=Harmonic(D(50)),
                               pitch=Harmonic(D(30), shift=0.4, offset=D(5)))
    for t in np.asarray(TS):
        p = 2 * np.pi * 20 * t
        phid = D(50) * 2 * np.pi * 20 * np.cos(p)
        al = D(30) * np.sin(p + 0.4) + D(5)
        ald = D(30) * 2 * np.pi * 20 * np.cos(p + 0.4)
        m = kin.motion(jnp.asarray(t))
        np.testing.assert_allclose(m.omega, [phid * np.cos(al), ald, phid * np.sin(al)],
                                   atol=1e-11)
    assert kin.reversal_phases == (0.25, 0.75)


def test_rotor_pitch_profile():
    # 002_...txt sect. 2.2: -10 deg on the downstroke, 30 deg on the upstroke
    p = RotorPitch(down=D(-10), up=D(30), duration=0.2)
    vals = np.rad2deg(np.asarray(jax.vmap(p)(jnp.array([0.2, 0.3, 0.7, 0.8, 0.0, 0.5]))))
    np.testing.assert_allclose(vals[:4], [-10, -10, 30, 30], atol=1e-12)
    np.testing.assert_allclose(vals[4:], [10, 10], atol=1e-12)  # mid-turn at the reversals
    rate = jax.vmap(jax.grad(p))(jnp.linspace(0, 1, 401))
    assert np.all(np.isfinite(rate))
    # integral of eq. 2's rate over one turn is the pitch change
    assert float(jnp.max(jnp.abs(rate))) == pytest.approx(2 * D(40) / 0.2, rel=1e-3)


def test_base_heave_origin_acceleration():
    kin = KINEMATICS["base-excitation"]
    t = jnp.asarray(0.0031)
    w = 2 * np.pi * 60
    m = kin.motion(t)
    a = np.deg2rad(10) * np.sin(w * float(t))
    az_inertial = -0.003 * w**2 * np.sin(w * float(t))
    # origin acceleration in wing axes: R^T (0, 0, az) with R = R_x(a)
    np.testing.assert_allclose(m.acceleration, [0.0, az_inertial * np.sin(a),
                                                az_inertial * np.cos(a)], rtol=1e-10, atol=1e-9)


def test_bad_kinematics():
    with pytest.raises(fj.ConfigError, match="either rate"):
        BodyRotation(flapping=fj.Sinusoidal(frequency=10.0, amplitude=0.1))
    with pytest.raises(fj.ConfigError, match="axis"):
        BodyRotation(flapping=fj.Sinusoidal(frequency=10.0, amplitude=0.1), axis=(0, 0, 0),
                     rate=1.0)
    with pytest.raises(fj.ConfigError, match="sharpness"):
        TriangularStroke(D(60), 1.5)


@pytest.fixture(scope="module")
def mohren():
    return build_model(PRESETS["mohren2015-beam"]())


def _with_kinematics(model, kin):
    return eqx.tree_at(lambda m: m.kinematics, model, kin)


def test_symmetric_wing_does_not_twist_without_rotation(mohren):
    sol = fj.steady_state(mohren)
    twist = np.asarray(sol.output("twist"))
    tip = np.asarray(sol.output("tip"))
    # round-off of the eigen-solve (modes orthogonal to ~1e-10): twist / (tip / chord) ~ 3e-10
    assert np.max(np.abs(twist)) < 1e-8 * np.max(np.abs(tip)) / 0.02
    np.testing.assert_allclose(sol.output("left"), sol.output("right"), rtol=1e-8, atol=1e-8)


def test_periodic_rotation_twists_the_wing(mohren):
    """004_...txt Table 5.1 (analytic model): periodic rotation about Y twists the wing at f_r.

    For flapping about x on a body rotating about y, the forcing of a twist mode is
    -(Omega_z Omega_x - Omega_dot_y) S^x = theta_b'' cos(alpha) S^x (the other terms cancel):
    components at f_r and f_r +- 2 f_f, linear in the rotation amplitude."""
    kin = BodyRotation(flapping=mohren.kinematics, axis=(0.0, 1.0, 0.0), amplitude=D(30),
                       frequency=3.0)
    sol = fj.steady_state(_with_kinematics(mohren, kin))
    twist = np.asarray(sol.output("twist"))
    c = np.fft.rfft(twist) / twist.size  # period 1 s: bin k is k Hz
    mag = 2 * np.abs(c)
    assert np.argmax(mag) == 3  # f_r
    assert mag[3] > 100 * mag[10]  # nothing at f_f
    assert mag[17] > 1e-3 * mag[3] and mag[23] > 1e-3 * mag[3]  # f_r +- 2 f_f
    neg = BodyRotation(flapping=mohren.kinematics, axis=(0.0, 1.0, 0.0), amplitude=-D(30),
                       frequency=3.0)
    twist_neg = np.asarray(fj.steady_state(_with_kinematics(mohren, neg)).output("twist"))
    np.testing.assert_allclose(twist_neg, -twist, atol=1e-6 * np.max(np.abs(twist)))


def test_gravity_static_deflection():
    """No flapping (A = 0) and gravity along -Z on a wing lying in the horizontal plane:
    q = -g S0 / w^2 (static), W_tip = q phi_tip."""
    m = fj.presets.schwab2019("vacuum")
    m = eqx.tree_at(lambda x: x.kinematics.amplitude, m, jnp.asarray(0.0))
    g = fj.FlappingWing(modes=m.modes, kinematics=m.kinematics, aero=m.aero, gravity=9.81)
    sol = fj.steady_state(g)
    w = float(m.modes.natural_frequency[0])
    q = -9.81 * float(m.modes.mass_moment_0[0]) / w**2
    np.testing.assert_allclose(sol.output("tip"), q * float(m.modes.tip_shape[0]), rtol=1e-9)


def test_config_kinematics_types_and_body_rotation():
    cfg = PRESETS["mohren2015-beam-periodic-y"]()
    kin = build_model(cfg).kinematics
    assert isinstance(kin, BodyRotation) and kin.cycles == 10
    np.testing.assert_allclose(kin.axis, [0.0, 1.0, 0.0])

    assert tomllib.loads(to_toml(cfg))["kinematics"]["body_rotation"]["frequency_hz"] == 3.0
    cfg2 = apply_set(PRESETS["mohren2015-beam"](), "kinematics.body_rotation.rate_hz=3")
    validate(cfg2)
    assert build_kinematics(cfg2["kinematics"]).rate == pytest.approx(6 * np.pi)
    with pytest.raises(fj.ConfigError, match="body_rotation.spin"):
        apply_set(cfg2, "kinematics.body_rotation.spin=1")
    sdp = build_kinematics({"type": "stroke-deviation-pitch", "frequency_hz": 25.0,
                            "amplitude_deg": 60.0, "stroke_shape": "triangular",
                            "pitch_deg": 40.0, "pitch_shape": "square"})
    assert isinstance(sdp.stroke, TriangularStroke) and isinstance(sdp.pitch, SquarePitch)
    rotor = build_kinematics({"type": "flapping-rotor", "frequency_hz": 10.0,
                              "amplitude_deg": 60.0, "rotation_hz": 3.0})
    assert isinstance(rotor.flapping.pitch, RotorPitch)


@pytest.mark.slow
def test_cli_steady_reports_sidebands():
    r = run_cli("steady", "mohren2015-beam-periodic-x", "--json",
                cwd=Path(__file__).resolve().parents[1])
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["period_s"] == pytest.approx(1.0)
    assert out["harmonics"]["left"]["1"] == pytest.approx(out["spectrum_hz"]["left"]["10"])


def _difference_spectrum(model):
    sol = fj.steady_state(model)
    d = 1e-6 * (np.asarray(sol.output("left")) - np.asarray(sol.output("right")))  # strain
    return 2 * np.abs(np.fft.rfft(d)) / d.size  # amplitude per 1 Hz bin (period 1 s)


def test_mohren_table_5_1_periodic_rotations():
    """004_...txt Table 5.1, analytic model: periodic Omega_Y gives a left-right strain
    difference at f_r (1.34e-6), periodic Omega_X at f_f +- f_r (1.08e-6). flapjax (plate
    torsion, the thesis' axes mapped by MOHREN2015_AXES): 3.3e-6 at f_r and 4.4e-7 at 7 and
    13 Hz; order-of-magnitude agreement (within a factor 3) is what is asserted."""

    y = _difference_spectrum(mohren2015("periodic", "y", structure="beam"))
    assert np.argmax(y) == 3
    assert 1.34e-6 / 3 < y[3] < 1.34e-6 * 3
    x = _difference_spectrum(mohren2015("periodic", "x", structure="beam"))
    assert set(np.argsort(x)[::-1][:2]) == {7, 13}
    assert 1.08e-6 / 3 < x[7] < 1.08e-6 * 3 and 1.08e-6 / 3 < x[13] < 1.08e-6 * 3


def test_constant_rotation_gives_no_twist_in_the_modal_model():
    """For flapping about x on a body turning at a constant rate, the twist forcing
    -(W_z W_x - W'_y) S^x reduces to -W_bx W_z S^x, zero for rotation about one body axis:
    the modal model has no left-right difference at f_f (Table 5.1: 4.15e-6 analytic, 7.30e-6
    FE), see docs/validation.md ("Inertial sensing"). The bending strain still changes
    (centrifugal softening)."""

    for axis in ("x", "y"):
        d = _difference_spectrum(mohren2015("constant", axis, structure="beam"))
        assert np.max(d) < 1e-11  # round-off: 6e-13, against 1e-6 for periodic rotation


def test_constant_rotation_in_the_thesis_frame_table_5_1():
    """With the body rate held fixed in wing axes (the Euler-Lagrange model's eq. 3.20 of
    004_...txt, omega = [phi', 0, Omega_x]), the forcing Omega_x phi' S^x of eq. 3.45 is left
    uncancelled. Table 5.1, constant Omega_X: 4.15e-6 (analytic) and 7.30e-6 (FE) at f_f;
    flapjax gives 5.6e-6 at 10 Hz, asserted within a factor 2 of the analytic value, with the
    sign flipping with the rotation direction. For constant Omega_Y the thesis (ch. 5.1) states
    its analytic model has no response; so does flapjax in this frame (round-off)."""

    model = mohren2015("constant", "x", frame="wing", structure="beam")
    m = model.kinematics.motion(jnp.asarray(0.013))
    phi_d = jax.grad(model.kinematics.flapping.angle)(jnp.asarray(0.013))
    np.testing.assert_allclose(m.omega, [phi_d, 0.0, 6 * np.pi], rtol=1e-12, atol=1e-12)

    def spectrum(model):
        sol = fj.steady_state(model)
        d = 1e-6 * (np.asarray(sol.output("left")) - np.asarray(sol.output("right")))
        return 2 * np.fft.rfft(d) / d.size

    c = spectrum(model)
    assert np.argmax(np.abs(c)) == 10
    assert 4.15e-6 / 2 < abs(c[10]) < 4.15e-6 * 2
    back = eqx.tree_at(lambda m: m.kinematics.rate, model, -model.kinematics.rate)
    np.testing.assert_allclose(spectrum(back)[10], -c[10], rtol=1e-6)
    wing_frame_y = mohren2015("constant", "y", frame="wing", structure="beam")
    assert np.max(np.abs(spectrum(wing_frame_y))) < 1e-11


def test_sweep_refuses_body_rotation_frequencies():
    m = mohren2015("periodic", "y", structure="beam")
    for path in ("kinematics.frequency_hz", "kinematics.flapping.frequency"):
        with pytest.raises(fj.ConfigError, match="1/gcd"):
            sweep(m, {path: [2.0, 3.0]})


def test_automatic_steps_fall_on_every_reversal_of_a_body_rotation():
    """Issue 15 item 7: 10 Hz flapping on a 3 Hz rotation reverses at phases (j + 1/4)/10 of
    the 1 s period, so the step count must be a multiple of 40; the automatic count was a
    multiple of 4 only (308) and the solver refused its own choice."""
    cfg = apply_set(load_config("schwab2019-air"), "kinematics.body_rotation.rate_hz=3")
    model = build_model(cfg)
    assert model.kinematics.cycles == 10
    for n in (auto_steps(model), auto_steps(model, SWEEP_STEPS, SWEEP_MAX_OMEGA_STEP)):
        assert n % 40 == 0
        assert _check_steps(model, n) == n
        # still enough steps for the fastest mode (w1 T / N <= 0.6)
        assert float(model.modes.natural_frequency[0] * model.period) / n <= 0.6


def test_body_rotation_with_too_many_cycles_is_refused():
    """Issue 15 item 7: rate_hz = 1e-4 makes the period 1/gcd(10, 1e-4) = 1e4 s of 1e5 flaps;
    it raised a 4300-digit overflow."""
    cfg = apply_set(load_config("schwab2019-air"), "kinematics.body_rotation.rate_hz=0.0001")
    with pytest.raises(fj.InputError, match="100000 flapping cycles"):
        build_model(cfg)
