"""Named parameters (flapjax.params): one range definition behind --set, --grid, --params and
design files; the same string in all four; the unconstrained maps (round trip, gradient
against finite differences)."""

import dataclasses
import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax import cli
from flapjax.config import apply_set, load_config, validate
from flapjax.design import ModelLeaf, Spanwise, load_design
from flapjax.errors import InputError
from flapjax.params import REGISTRY, Transform, lookup, resolve, set_value

NAMES = ("aero.C", "aero.density", "kinematics.frequency_hz", "kinematics.amplitude_deg",
         "modes.damping_ratio")


def _design_file(tmp_path, name, lower, upper, steps=1):
    p = tmp_path / "d.toml"
    p.write_text(f'[design]\nvariable = "{name}"\nlower = {lower}\nupper = {upper}\n'
                 f'[objective]\noutput = "mass"\n[optimizer]\nsteps = {steps}\n')
    return p


def _table(tmp_path, rows=("10,1,300",)):
    p = tmp_path / "t.csv"
    p.write_text("frequency_hz,order,pp_microstrain\n" + "\n".join(rows) + "\n")
    return p


def _refusals(tmp_path, name, bad):
    """stderr of the four entry points given the value `bad` of `name` (units of the name)."""
    lo, hi = sorted((bad, bad + 1.0)) if bad < 0 else (1e-3, bad)
    runs = {
        "--set": ["steady", "schwab2019-air", "--set", f"{name}={bad}"],
        "--grid": ["sweep", "schwab2019-air", "--grid", f"{name}={bad},{abs(bad)}"],
        "--params": ["fit", "schwab2019-air", "--data", str(_table(tmp_path)), "--params",
                     f"{name}={lo}:{hi}"],
        "design": ["optimize", "schwab2019-air", "--design",
                   str(_design_file(tmp_path, name, lo, hi))],
    }
    return runs


@pytest.mark.parametrize("name", ["aero.C", "aero.density", "modes.damping_ratio",
                                  "kinematics.amplitude_deg"])
def test_negative_value_refused_by_all_four_with_the_registry_message(tmp_path, capsys, name):
    with pytest.raises(InputError) as e:
        REGISTRY[name].check(-1.0)
    rule = str(e.value)  # e.g. "aero.C must be non-negative, got -1"
    assert rule == f"{name} must be non-negative, got -1"
    for where, argv in _refusals(tmp_path, name, -1.0).items():
        assert cli.main(argv) == 2, where
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("flapjax: error:"), (where, err)
        assert rule in err[0], (where, err[0])


def test_changing_the_one_definition_changes_every_entry_point(tmp_path, capsys, monkeypatch):
    """With C limited to [0, 4] in the registry (and nowhere else; the preset has C = 3),
    C = 4.5 is refused by --set, --grid, --params bounds and a design bound alike."""
    monkeypatch.setitem(REGISTRY, "aero.C", dataclasses.replace(REGISTRY["aero.C"],
                                                                range=(0.0, 4.0)))
    runs = _refusals(tmp_path, "aero.C", 4.5)
    for where, argv in runs.items():
        assert cli.main(argv) == 2, where
        err = capsys.readouterr().err
        assert "aero.C must be in [0, 4], got 4.5" in err, (where, err)
    with pytest.raises(InputError, match=r"aero.C must be in \[0, 4\]"):
        fj.sweep(fj.presets.schwab2019("air"), {"aero.C": [4.5]})


def test_constructor_checks_agree_with_the_registry(air2):
    """The model classes keep their own eager checks; their rule is the registry's: the
    boundary value is accepted and a value just outside it refused, for every registered
    model leaf with a one-sided range."""
    for name, p in REGISTRY.items():
        if p.path is None or p.path != name:
            continue
        axis = resolve(air2, name)
        edge = 0.0 if p.range == "non-negative" else 1e-300
        outside = -1e-9 if p.range == "non-negative" else 0.0
        p.check(edge)
        with pytest.raises(InputError):
            p.check(outside)
        leaf = np.asarray(fj.params.get(air2, axis.path))
        owner_path, field = axis.path.rsplit(".", 1)
        owner = fj.params.get(air2, owner_path)
        fields = {f.name: getattr(owner, f.name) for f in dataclasses.fields(owner)}
        type(owner)(**{**fields, field: np.full(leaf.shape, edge)})
        with pytest.raises(InputError):
            type(owner)(**{**fields, field: np.full(leaf.shape, outside)})


def test_config_and_model_spellings():
    cfg = load_config("schwab2019-air")
    # a model path in SI and the config key in degrees set the same value
    a = apply_set(cfg, f"kinematics.amplitude={math.radians(30.0)}")["kinematics"]
    assert a["amplitude_deg"] == pytest.approx(30.0, rel=1e-14)
    f = apply_set(cfg, "kinematics.frequency=12")["kinematics"]
    assert f["frequency_hz"] == 12.0 and "frequency" not in f
    validate(apply_set(cfg, "aero.C=2.5"))
    with pytest.raises(InputError, match="kinematics.amplitude must be non-negative"):
        apply_set(cfg, "kinematics.amplitude=-0.1")
    assert lookup("wing.layers.rod.thickness").range == "positive"
    assert lookup("modes.damping_ratio[1]") is REGISTRY["modes.damping_ratio"]
    assert lookup("aero.nope") is None


def test_indexed_names_set_one_entry_of_a_list_key():
    """--set NAME[k]=VALUE sets entry k of a list-valued config key (a scalar is broadcast to
    modes.count first), checked against the registry range and converted to the key's units."""
    cfg = apply_set(load_config("schwab2019-air"), "modes.count=2")
    cfg["modes"]["damping_ratio"] = 0.01
    del cfg["modes"]["natural_frequency_hz"]
    c = apply_set(cfg, "modes.damping_ratio[1]=0.02")
    assert c["modes"]["damping_ratio"] == [0.01, 0.02]
    model = fj.config.build_model(c)
    np.testing.assert_array_equal(np.asarray(model.modes.damping_ratio), [0.01, 0.02])
    c = apply_set(apply_set(cfg, "modes.natural_frequency_hz=[30, 180]"),
                  f"modes.natural_frequency[1]={2 * math.pi * 200.0}")  # rad/s -> Hz
    assert c["modes"]["natural_frequency_hz"] == pytest.approx([30.0, 200.0], rel=1e-14)
    with pytest.raises(InputError, match=r"modes.damping_ratio\[2\].*index 2 out of range"):
        apply_set(cfg, "modes.damping_ratio[2]=0.02")
    with pytest.raises(InputError, match=r"modes.damping_ratio\[1\] must be non-negative"):
        apply_set(cfg, "modes.damping_ratio[1]=-0.02")
    with pytest.raises(InputError, match="unknown config key"):
        apply_set(cfg, "modes.nope[1]=0.02")
    with pytest.raises(InputError, match="not a list"):
        apply_set(cfg, "aero.C[0]=2.5")


def test_grid_names_map_onto_the_model(air2):
    m = air2
    for name, v, path, si in [("aero.C", 2.5, "aero.C", 2.5),
                              ("kinematics.amplitude_deg", 30.0, "kinematics.amplitude",
                               math.pi / 6),
                              ("kinematics.frequency_hz", 12.0, "kinematics.frequency", 12.0),
                              ("modes.damping_ratio", 0.03, "modes.damping_ratio", 0.03)]:
        axis = resolve(m, name)
        assert axis.path == path
        m2 = set_value(m, axis, v * axis.factor)
        np.testing.assert_allclose(np.asarray(fj.params.get(m2, path)), si, rtol=1e-15)
    with pytest.raises(InputError, match="property of the wing"):
        resolve(m, "wing.thickness")


@pytest.mark.slow
def test_design_file_variables(tmp_path):
    cfg = load_config("schwab2019-air")
    for name in NAMES:
        lo, hi = {"kinematics.frequency_hz": (5, 15), "kinematics.amplitude_deg": (10, 60),
                  "modes.damping_ratio": (0.001, 0.1)}.get(name, (0.5, 5.0))
        problem, *_ = load_design(_design_file(tmp_path, name, lo, hi), cfg)
        assert isinstance(problem.parametrisation, ModelLeaf)
        assert problem.names == [name]
        v0 = problem.initial()
        assert lo < v0[0] < hi
    # the wing strings as in the config, and the old ones as aliases
    beam = load_config("schwab2019-air-beam")
    for name in ("wing.thickness", "thickness"):
        problem, *_ = load_design(_design_file(tmp_path, name, 3e-5, 5e-4), beam)
        assert isinstance(problem.parametrisation, Spanwise)
        assert problem.names == [name]
    with pytest.raises(InputError, match="design.lower: wing.thickness must be positive"):
        Spanwise("wing.thickness", None, -1e-4, 5e-4)
    with pytest.raises(InputError, match="has one value"):
        load_design({"design": {"variable": "aero.C", "stations": [0, 1], "lower": 1,
                                "upper": 2}, "objective": {"output": "mass"}}, cfg)
    with pytest.raises(InputError, match="also set by operating_points"):
        load_design({"design": {"variable": "kinematics.frequency_hz", "lower": 5,
                                "upper": 15},
                     "operating_points": [{"frequency_hz": 8.0}],
                     "objective": {"output": "mass"}}, cfg)


@pytest.mark.parametrize("t, v", [
    (Transform("log"), np.array([1e-4, 2.5, 300.0])),
    (Transform("linear"), np.array([-3.0, 0.0, 7.0])),
    (Transform("logistic", 0.5, 5.0), np.array([0.6, 2.5, 4.9])),
    (Transform("log-logistic", 1e-3, 10.0), np.array([2e-3, 0.1, 9.0])),
    (Transform("logistic", (1.0, 2.0, 3.0), (2.0, 4.0, 9.0)), np.array([1.5, 3.9, 3.1])),
])
def test_round_trip_and_gradient(t, v):
    u = t.to_unconstrained(v)
    np.testing.assert_allclose(np.asarray(t.to_physical(u)), v, rtol=1e-12)
    # the Jacobian (diagonal) of to_physical against central differences of the same map
    g = np.asarray(jax.vmap(jax.grad(lambda x, i: t.to_physical(
        jnp.asarray(u).at[i].set(x))[i]), in_axes=(0, 0))(jnp.asarray(u), jnp.arange(3)))
    h = 1e-6
    fd = (np.asarray(t.to_physical(u + h)) - np.asarray(t.to_physical(u - h))) / (2 * h)
    np.testing.assert_allclose(g, fd, rtol=1e-7)
    # and against the closed forms: v for log, (v - l)(h - v)/(h - l) for the logistic
    if t.kind == "log":
        np.testing.assert_allclose(g, v, rtol=1e-12)
    if t.kind == "logistic":
        lo, hi = np.broadcast_to(t.lo, v.shape), np.broadcast_to(t.hi, v.shape)
        np.testing.assert_allclose(g, (v - lo) * (hi - v) / (hi - lo), rtol=1e-10)


def test_bounds_choose_the_map():
    C = REGISTRY["aero.C"]
    assert C.transform().kind == "log"
    assert C.transform(0.5, 5.0).kind == "log-logistic"
    assert C.transform(0.0, 5.0).kind == "logistic"  # non-negative: a zero bound is allowed
    assert C.transform(0.5, 5.0, log=False).kind == "logistic"
    with pytest.raises(InputError, match="lower < upper"):
        C.transform(5.0, 0.5)
    with pytest.raises(InputError, match="need both"):
        C.transform(0.5, None)
    assert fj.params.parameter("kinematics.stroke.amplitude").transform().kind == "linear"
    with pytest.raises(InputError, match="kinematics.frequency_hz must be positive"):
        REGISTRY["kinematics.frequency_hz"].transform(0.0, 10.0)


@pytest.mark.slow
def test_same_string_in_all_four_entry_points(tmp_path, capsys, air2):
    """aero.C, aero.density, kinematics.frequency_hz, kinematics.amplitude_deg and
    modes.damping_ratio through --set, --grid, --params and a design file."""
    sets = ["aero.C=2.5", "aero.density=1.2", "kinematics.frequency_hz=11",
            "kinematics.amplitude_deg=40", "modes.damping_ratio=0.02"]
    argv = ["steady", "schwab2019-air", "--json"]
    for s in sets:  # the damping ratio as the indexed entry modes.damping_ratio[0]
        argv += ["--set", s.replace("modes.damping_ratio=", "modes.damping_ratio[0]=")]
    assert cli.main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frequency_hz"] == 11.0 and out["amplitude_deg"] == 40.0
    # the same values on the grid (one point, damping_ratio without an index) give the same strain
    argv = ["sweep", "schwab2019-air", "--json", "--quiet", "--out", str(tmp_path / "s.nc")]
    for s in sets:
        argv += ["--grid", s]
    assert cli.main(argv) == 0
    capsys.readouterr()
    ds = fj.sweeps.load(tmp_path / "s.nc")
    assert ds["status"].size == 1
    np.testing.assert_allclose(ds["strain_pp"].values.ravel(),
                               [out["harmonics"]["gauge"]["1"], out["harmonics"]["gauge"]["3"]],
                               rtol=1e-4)  # 64 sweep steps against 128
    # a fit from the model's own harmonics starts at the optimum
    cfg = load_config("schwab2019-air")
    base = fj.config.build_model(cfg)
    rows = []
    for f in (8.0, 12.0):
        m = set_value(base, resolve(base, "kinematics.frequency_hz"), f)
        h = np.asarray(fj.steady_state(m).harmonics("gauge", (1, 3)))
        rows += [f"{f},1,{float(h[0])!r}", f"{f},3,{float(h[1])!r}"]
    table = _table(tmp_path, rows)
    fit = [n for n in NAMES if n != "kinematics.frequency_hz"]
    code = cli.main(["fit", "schwab2019-air", "--data", str(table), "--params",
                     ",".join(fit), "--steps", "0", "--json"])
    res = json.loads(capsys.readouterr().out)
    assert code == 0 and set(res["params"]) == set(fit)
    assert res["params"]["kinematics.amplitude_deg"] == pytest.approx(
        cfg["kinematics"]["amplitude_deg"], rel=1e-6)
    # the flapping frequency is the table's own condition: named, and refused as such
    assert cli.main(["fit", "schwab2019-air", "--data", str(table), "--params",
                     "kinematics.frequency_hz"]) == 2
    assert "both fitted and a per-row condition" in capsys.readouterr().err
    for name in NAMES:
        lo, hi = {"kinematics.frequency_hz": (5, 15), "kinematics.amplitude_deg": (10, 60),
                  "modes.damping_ratio": (0.001, 0.1)}.get(name, (0.5, 5.0))
        assert cli.main(["optimize", "schwab2019-air", "--quiet", "--json", "--design",
                         str(_design_file(tmp_path, name, lo, hi))]) == 0
        assert list(json.loads(capsys.readouterr().out)["variables"]) == [name]


@pytest.mark.slow
def test_design_of_the_operating_frequency_gradient():
    """d(1w strain)/d(frequency) of a `ModelLeaf` design against central differences."""
    from flapjax.design import DesignProblem, Objective

    cfg = load_config("schwab2019-air")
    problem = DesignProblem(cfg, ModelLeaf("kinematics.frequency_hz", 5.0, 15.0),
                            steps_per_period=64)

    def f(v):
        ev = problem.evaluate(v)
        return Objective(lambda e: e.solutions[0].harmonics("gauge", (1,))[0]).value(ev)

    v = jnp.array([10.0])
    g = float(jax.grad(f)(v)[0])
    fd = float((f(v + 1e-4) - f(v - 1e-4)) / 2e-4)
    assert g == pytest.approx(fd, rel=1e-5)
