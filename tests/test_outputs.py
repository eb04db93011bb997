"""The output registry (flapjax.outputs): every output against its previous implementation
(the bodies of `flapjax/design/objectives.py` and `flapjax/sweeps.py` at commit 1d8ad0f, copied
below as references, on the unchanged `loads._series`), every output differentiable (jacfwd
against central finite differences), and a sweep against a Python loop of solves."""

import json

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax import cli
from flapjax import outputs as O
from flapjax.aero import ProjectedNormalDrag
from flapjax.config import build_model, build_wing
from flapjax.kinematics import BodyRotation
from flapjax.loads import _series, loads, rigid_inertia
from flapjax.presets import PRESETS
from flapjax.signal import harmonic_coefficients

STEPS = 32


# --- the previous implementations (1d8ad0f), one operating point ---------------------------
# design/objectives.py took an Evaluation and stacked fn(i) over its operating points; here the
# body of fn(i) for one point, with `sol`, `model`, `wing` and `s` = its loads series.

def old_series(sol, wing):
    return _series(sol.model, sol.t, sol.z, rigid_inertia(wing))


def old_natural_frequency(model, mode=1):
    return model.modes.natural_frequency[mode - 1] / (2 * jnp.pi)


def old_frequency_ratio(model, mode=1):
    return model.modes.natural_frequency[mode - 1] / (2 * jnp.pi) * model.kinematics.period


def old_harmonic(sol, sensor, order=1):
    return sol.harmonics(sensor, (order,))[0]


def old_peak_strain(sol, sensor):
    return jnp.max(jnp.abs(sol.output(sensor)))


def old_tip_deflection(sol):
    w = sol.output("tip")
    return jnp.max(w) - jnp.min(w)


def old_mean_force(s, axis="z", frame="inertial"):
    key = {"inertial": "force", "wing": "force_wing", "body": "force_body"}[frame]
    return jnp.mean(s[key][:, {"x": 0, "y": 1, "z": 2}[axis]])


def old_power(s):
    return jnp.mean(s["aero_power"] + s["damping_power"])


def old_yaw(s, kin):
    return jnp.mean(s["moment"] @ (kin.axis / jnp.linalg.norm(kin.axis)))


def old_lift_per_power(s, axis="z"):
    return old_mean_force(s, axis) / old_power(s)


def old_peak_torque(s):
    return jnp.max(jnp.abs(s["root_torque"]))


def old_feathering(sol, y, which):
    """design/objectives.py `_feathering` (1d8ad0f), the quadrature taken concrete, with the
    angles of the deformed lines (arctan of the slopes, `loads` docstring) since issue 12."""
    md = sol.model.modes
    yu, idx = np.unique(np.round(np.asarray(md.y), 12), return_index=True)
    twist = jnp.stack([jnp.interp(y, jnp.asarray(yu), md.shape_dx[k, idx])
                       for k in range(md.count)])
    w0 = md.shape - jnp.asarray(md.x) * md.shape_dx
    bend = jnp.stack([jnp.interp(y, jnp.asarray(yu), w0[k, idx]) for k in range(md.count)])
    n = md.count
    feather = jnp.arctan(sol.z[:, :n] @ twist)
    kin = sol.model.kinematics
    flap = jax.vmap(kin.angle)(sol.t) + jnp.arctan(sol.z[:, :n] @ bend / y)
    ct = harmonic_coefficients(feather, (1,))[0]
    cf = harmonic_coefficients(flap, (1,))[0]
    if which == "amplitude":
        return jnp.rad2deg(jnp.abs(ct))
    return jnp.rad2deg(jnp.angle(ct / cf))


def old_floquet(sol):
    return jnp.max(jnp.abs(sol.multipliers))


def old_sweep_harmonics(sol, orders):
    """sweeps.py `_solve_chunk` (1d8ad0f) for a batched solution."""
    names = sol.model.modes.gauge_names
    return jnp.stack([sol.harmonics(g, orders) for g in names], axis=1)


def old_sweep_tip(sol):
    tip = sol.output("tip")
    return jnp.max(tip, axis=-1) - jnp.min(tip, axis=-1)


# --- models -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def paper():
    """The cantilever paper wing in air (normal drag, two-way; 000_...txt)."""
    cfg = PRESETS["schwab2019-air"]()
    model, wing = build_model(cfg), build_wing(cfg)
    return model, wing, fj.steady_state(model, steps_per_period=STEPS)


def resonant_config():
    """Model 2 of 003_...txt: its leading-edge rod makes bending twist the plate, so the
    pressure normal tilts and gives thrust. Normal drag in air (linear: one Newton step)."""
    cfg = PRESETS["resonant_wing_model2-beam"]()
    cfg["modes"].update(count=2, elements=8)
    cfg["aero"] = {"model": "normal-drag", "C": 2.0, "density": 1.22}
    cfg["gauges"] = [{"name": "plate", "y": 0.02, "length": 3e-3, "x": -0.01}]
    return cfg


@pytest.fixture(scope="module")
def resonant():
    cfg = resonant_config()
    model, wing = build_model(cfg), build_wing(cfg)
    return model, wing, fj.steady_state(model, steps_per_period=STEPS)


@pytest.fixture(scope="module")
def rotor(paper):
    """The paper wing on a body turning at 10 rev/s (one flapping period) about an axis tilted
    from the vertical towards the flapping axis (the untwisted wing has a yaw moment then)."""
    model, wing, _ = paper
    kin = BodyRotation(model.kinematics, axis=(1.0, 0.0, 1.0), rate=2 * np.pi * 10.0)
    model = eqx.tree_at(lambda m: m.kinematics, model, kin)
    return model, wing, fj.steady_state(model, steps_per_period=STEPS)


Y = 0.03 + 0.055  # mid-span of the resonant wing (003_...txt figs. 10b-11b: 50 % semi-span)


def close(a, b, tol=1e-12):
    a, b = np.asarray(a), np.asarray(b)
    np.testing.assert_allclose(a, b, rtol=tol, atol=tol * max(1e-300, float(np.max(np.abs(b)))))


# --- (a) every output against its previous implementation ----------------------------------

def test_strain_and_modal_outputs_match_previous(paper):
    model, wing, sol = paper
    g = model.modes.gauge_names[0]
    close(O.get("harmonic")(sol, sensor=g, order=3), old_harmonic(sol, g, 3))
    close(O.get("harmonic")(sol, sensor="tip"), old_harmonic(sol, "tip"))
    close(O.get("peak_strain")(sol, sensor=g), old_peak_strain(sol, g))
    close(O.get("tip_deflection")(sol), old_tip_deflection(sol))
    close(O.get("floquet")(sol), old_floquet(sol))
    close(O.get("natural_frequency")(sol), old_natural_frequency(model))
    close(O.get("frequency_ratio")(sol, mode=1), old_frequency_ratio(model, 1))
    close(O.get("mass")(sol, wing), wing.total_mass)
    h = O.get("harmonics")(sol, orders=(1, 3))
    assert h.shape == (1, 2)
    close(h, jnp.stack([sol.harmonics(g, (1, 3))]))


def test_loads_outputs_match_previous(paper, resonant):
    for _, wing, sol in (paper, resonant):
        s = old_series(sol, wing)
        for axis in "xyz":
            for frame in ("inertial", "wing"):
                close(O.get("mean_force")(sol, wing, axis=axis, frame=frame),
                      old_mean_force(s, axis, frame))
        close(O.get("power")(sol, wing), old_power(s))
        close(O.get("lift_per_power")(sol, wing), old_lift_per_power(s))
        close(O.get("peak_torque")(sol, wing), old_peak_torque(s))
        # thrust and lift had no output before: the mean inertial force of `loads` along X
        # (the leading-edge direction, 003_...txt sect. 2.2) and Z (002_...txt eq. 3)
        mean = loads(sol, wing=wing)["mean"]["force"]
        close(O.get("thrust")(sol, wing), mean[0])
        close(O.get("lift")(sol, wing), mean[2])
    thrust = float(O.get("thrust")(resonant[2], resonant[1]))
    assert thrust > 1e-6  # N: the twisting wing makes thrust (003_...txt sect. 3.2)


def test_rotor_outputs_match_previous(rotor):
    model, wing, sol = rotor
    s = old_series(sol, wing)
    close(O.get("yaw_moment")(sol), old_yaw(s, model.kinematics))
    for axis in "xyz":
        close(O.get("mean_force")(sol, axis=axis, frame="body"),
              old_mean_force(s, axis, "body"))
    # thrust of a rotor: minus the rotor drag d of 002_...txt eq. 3 (loads docstring)
    close(O.get("thrust")(sol), -np.mean(loads(sol)["rotor_drag"]))


def test_feathering_outputs_match_previous(resonant):
    _, _, sol = resonant
    amp = O.get("feathering_amplitude")(sol, y=Y)
    assert float(amp) > 0.1  # degrees: a real twist
    close(amp, old_feathering(sol, Y, "amplitude"))
    close(O.get("feathering_lead")(sol, y=Y), old_feathering(sol, Y, "lead"))


# --- (b) differentiable ---------------------------------------------------------------------

def all_specs(model, wing, *, feathering=False, rotor=False):
    specs = ["harmonics", "tip_deflection", "floquet", "natural_frequency", "frequency_ratio",
             "mass", "thrust", "lift", "power", "lift_per_power",
             "mean_force(axis=x, frame=wing)"]
    g = model.modes.gauge_names
    if g:
        specs += [f"harmonic(sensor={g[0]})", f"peak_strain(sensor={g[0]})"]
    if model.kinematics.single_axis:
        specs.append("peak_torque")
    if feathering:  # the quasi-steady wing: also the forward-flight outputs (issue 17)
        specs += [f"feathering_amplitude(y={Y})", f"feathering_lead(y={Y})", "flight_lift",
                  "flight_thrust", "side_force", "suction_force", "aero_power"]
    if rotor:
        specs += ["yaw_moment"]
    return O.plan(specs, model, wing)


def output_function(model, wing, specs):
    """p = (damping scale, natural-frequency scale, plate-thickness scale) -> every output."""

    @eqx.filter_jit
    def f(p):
        m = eqx.tree_at(lambda m: (m.modes.damping_ratio, m.modes.natural_frequency), model,
                        (model.modes.damping_ratio * p[0], model.modes.natural_frequency * p[1]))
        w = eqx.tree_at(lambda w: w.thickness, wing, wing.thickness * p[2])
        sol = fj.steady_state(m, steps_per_period=STEPS, throw=False)
        return O.evaluate(specs, sol, w)

    return f


#: outputs checked against finite differences, per model (the others: finite derivatives)
FD_CHECKED = {
    "paper": ("strain_pp", "tip_deflection_pp", "power", "natural_frequency", "frequency_ratio",
              "peak_strain", "peak_torque", "floquet_max_abs"),
    # the paper wing is given by its mass; this one by its densities
    "resonant": ("thrust", "power", "mean_force", "feathering_amplitude", "feathering_lead",
                 "mass"),
    "rotor": ("yaw_moment", "power"),
}


@pytest.mark.slow  # 15-25 s each (a jacfwd and six solves)
@pytest.mark.parametrize("which", ["paper", "resonant", "rotor"])
def test_every_output_is_differentiable(which, request):
    """jacfwd of every registered output with respect to three model/wing leaves is finite and
    matches central finite differences for representative outputs (the Floquet multiplier
    included: the multipliers are eigenvalues of the differentiable monodromy matrix)."""
    model, wing, _ = request.getfixturevalue(which)
    specs = all_specs(model, wing, feathering=which == "resonant", rotor=which == "rotor")
    if which == "rotor":  # every registered output appears in one of the three models
        res = request.getfixturevalue("resonant")
        names = {n for n, _ in specs} | {n for n, _ in all_specs(*res[:2], feathering=True)}
        assert names == set(O.OUTPUTS)
    f = output_function(model, wing, specs)
    p0 = jnp.ones(3)
    J = jax.jacfwd(f)(p0)
    for name, v in J.items():
        assert np.all(np.isfinite(np.asarray(v))), name
    h = 1e-5
    up = [f(p0.at[i].add(h)) for i in range(3)]
    down = [f(p0.at[i].add(-h)) for i in range(3)]
    for name in FD_CHECKED[which]:
        fd = np.stack([(np.asarray(up[i][name]) - np.asarray(down[i][name])) / (2 * h)
                       for i in range(3)], axis=-1)
        jac = np.asarray(J[name])
        assert np.max(np.abs(fd)) > 0, name
        np.testing.assert_allclose(jac, fd, rtol=1e-5, atol=1e-6 * np.max(np.abs(fd)),
                                   err_msg=name)


# --- (c) a sweep equals a loop of solves ------------------------------------------------------

def test_sweep_of_registry_outputs_equals_a_loop(resonant):
    model, wing, _ = resonant
    freqs = np.array([50.0, 70.0])
    ds = fj.sweep(model, {"kinematics.frequency_hz": freqs},
                  outputs=("thrust", "power", "harmonics"), steps_per_period=STEPS, wing=wing)
    assert ds["thrust"].attrs["units"] == "N" and ds["power"].attrs["units"] == "W"
    assert ds["strain_pp"].dims == ("kinematics.frequency_hz", "gauge", "order")
    for i, f in enumerate(freqs):
        m = eqx.tree_at(lambda m: m.kinematics.frequency, model, jnp.asarray(f))
        sol = fj.steady_state(m, steps_per_period=STEPS)
        close(ds["thrust"].values[i], O.get("thrust")(sol, wing), 1e-10)
        close(ds["power"].values[i], O.get("power")(sol, wing), 1e-10)
        close(ds["strain_pp"].values[i], O.get("harmonics")(sol), 1e-10)
        # and the sweep's strain against its previous formula on a batch of one
        batch = fj.solve.steady_state_batch(fj.solve.stack_models([m]), steps_per_period=STEPS)
        close(ds["strain_pp"].values[i], old_sweep_harmonics(batch, (1, 3))[0], 1e-10)
        close(O.get("tip_deflection").batch(batch), old_sweep_tip(batch))


def test_output_errors(paper, rotor):
    model, wing, sol = paper
    with pytest.raises(fj.InputError, match="unknown output"):
        O.parse("thrusts")
    with pytest.raises(fj.InputError, match="needs the option 'y'"):
        O.plan(["feathering_amplitude"], model)
    with pytest.raises(fj.InputError, match="takes no option"):
        O.plan(["power(axis=z)"], model)
    with pytest.raises(fj.InputError, match="needs the wing"):
        O.plan(["mass"], model)
    with pytest.raises(fj.InputError, match="body rotation"):
        O.plan(["yaw_moment"], model)
    with pytest.raises(fj.InputError, match="single-axis"):
        O.plan(["peak_torque"], rotor[0], wing)
    with pytest.raises(fj.InputError, match="outside the wing"):
        O.plan(["feathering_lead(y=0.5)"], model)
    with pytest.raises(fj.InputError, match="given twice"):
        O.plan(["thrust", "thrust"], model)
    assert O.parse_list("thrust, harmonics(orders=(1, 2)),mean_force(axis=x,frame=wing)") == [
        ("thrust", {}), ("harmonics", {"orders": (1, 2)}),
        ("mean_force", {"axis": "x", "frame": "wing"})]
    proj = eqx.tree_at(lambda m: m.aero, model, model.aero.prepare(model.modes, model.kinematics))
    assert isinstance(proj.aero, ProjectedNormalDrag)
    with pytest.raises(fj.InputError, match="needs an aero model with loads"):
        fj.sweep(proj, {"modes.damping_ratio": [0.01]}, outputs=("thrust",))


def test_cli_steady_and_sweep_outputs(capsys):
    """`flapjax steady --outputs` prints and --json-reports the registry outputs (equal to the
    registry on the same solve); `flapjax sweep --outputs` writes them with units; bad names
    and missing options are one-line errors (exit 2)."""
    assert cli.main(["steady", "schwab2019-air", "--set", "solver.steps_per_period=32",
                     "--outputs", "power,tip_deflection,natural_frequency", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["outputs"]
    cfg = PRESETS["schwab2019-air"]()
    sol = fj.steady_state(build_model(cfg), steps_per_period=32)
    close(out["power"]["value"], O.get("power")(sol), 1e-10)
    assert out["power"]["units"] == "W" and out["natural_frequency"]["units"] == "Hz"
    assert cli.main(["steady", "schwab2019-air", "--set", "solver.steps_per_period=32",
                     "--outputs", "power"]) == 0
    assert "power: " in capsys.readouterr().out
    assert cli.main(["sweep", "schwab2019-air", "--grid", "aero.C=1,2", "--set",
                     "solver.steps_per_period=32", "--outputs", "power,tip_deflection",
                     "--json", "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["variables"] == {"status": "", "power": "W", "tip_deflection_pp": "m"}
    for argv in (["steady", "schwab2019-air", "--outputs", "thrust,nope"],
                 ["steady", "schwab2019-air", "--outputs", "feathering_lead"],
                 ["sweep", "schwab2019-air", "--grid", "aero.C=1,2", "--outputs", "nope"]):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("flapjax: error:") and err.count("\n") == 1


@pytest.mark.slow  # about 30 s on 2 cores: 15 points of the 2-mode resonant wing
def test_issue16_acceptance_command(tmp_path, capsys):
    """The acceptance command of issue 16, verbatim: thrust and power swept over the flapping
    frequency of the resonant wing. Near its first natural frequency (about 86 Hz, in the
    grid) the aerodynamic damping of the resonance turns the rise of thrust over, so the mean
    thrust peaks inside the grid, not at an end; drive power is positive."""
    out = tmp_path / "t.nc"
    assert cli.main(["sweep", "resonant_wing_model2-beam", "--grid",
                     "kinematics.frequency_hz=20:90:15", "--outputs", "thrust,power",
                     "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    # every point solved; those near the resonance are beyond the linear model's validity
    # (tip deflection amplitude > 30 % of the span: status nonlinear, issue 15), not failed
    st = summary["status"]
    assert st["ok"] + st["nonlinear"] == 15 and st["ok"] > 0, st
    assert summary["variables"]["thrust"] == "N"
    ds = fj.sweep_load(out)
    assert ds["thrust"].attrs["units"] == "N" and ds["power"].attrs["units"] == "W"
    thrust, power = ds["thrust"].values, ds["power"].values
    assert thrust.shape == power.shape == (15,)
    assert np.all(np.isfinite(thrust)) and np.all(np.isfinite(power)) and np.all(power > 0)
    peak = int(np.argmax(thrust))
    assert 0 < peak < 14, thrust
