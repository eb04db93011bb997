"""The three studies of notebook 06 converge (issue 18): the KKT residual under its tolerance at
the reported optimum, and an independent check of optimality: +-1 % moves of the design
variables (and moves along the active mass constraint) evaluated through the plain config path
(`build_model`, `steady_state`, `Wing.total_mass`), not through `flapjax.design`, find no
feasible design better than the optimum by more than the tolerance. Study 1 (the paper wing)
also against the verified optimum of the issue (an independent 3000-step Adam run: 10.36
microstrain at 0.449 / 0.090 / 0.051 mm, mass active, f1 = 55.5 Hz), its second basin from the
reverse-taper and uniform starts, and `--write-config` through `flapjax steady`. Notebook grids
(10 elements, 64 steps per period), so all slow."""

import copy
import itertools
import json
from types import SimpleNamespace

import numpy as np
import pytest

import flapjax as fj
from flapjax import cli
from flapjax.config import build_model, build_wing, load_config, solver_options, to_toml
from flapjax.design import (
    Constraint,
    DesignProblem,
    Objective,
    Spanwise,
    design_config,
    optimize,
)
from flapjax.outputs import OUTPUTS, evaluate, parse_list, plan
from flapjax.presets import PRESETS

pytestmark = pytest.mark.slow
SPP = 64
TOL = 1e-5  # the default KKT tolerance (flapjax.design.optimizer)


def paper_config(thickness=None):
    cfg = PRESETS["schwab2019-air-beam"]()
    cfg["modes"].update(elements=10, count=1, damping_ratio=[0.0129])
    cfg["modes"].pop("natural_frequency_hz", None)  # as the design does: the beam's own
    if thickness is not None:
        cfg["wing"].update(stations=[0.0, 0.5, 1.0], thickness=[float(t) for t in thickness])
    return cfg


def paper_direct(thickness):
    """3w gauge strain [microstrain], f1 [Hz] and mass [kg] of the paper wing with the plate
    thickness at 0 / 0.5 / 1 of the span, by the plain config path."""
    cfg = paper_config(thickness)
    model = build_model(cfg)
    sol = fj.steady_state(model, steps_per_period=SPP)
    return (float(sol.harmonics("gauge", (3,))[0]),
            float(model.modes.natural_frequency[0]) / (2 * np.pi),
            float(build_wing(cfg).total_mass))


@pytest.fixture(scope="module")
def paper():
    cfg = paper_config()
    problem = DesignProblem(cfg, Spanwise("thickness", (0.0, 0.5, 1.0), 50e-6, 500e-6),
                            steps_per_period=SPP)
    m0 = float(problem.base_wing.total_mass)
    objective = Objective("harmonic", sensor="gauge", order=3)
    constraints = [Constraint("natural_frequency", lower=25.0, mode=1),
                   Constraint("mass", upper=m0)]
    return problem, objective, constraints, m0


def _moves(v, lo, hi, mass_weights):
    """+-1 % of each variable, and +-1 % of one with another changed to keep the mass (linear
    in the thickness: `mass_weights`), inside the bounds."""
    out = []
    for i, s in itertools.product(range(v.size), (0.01, -0.01)):
        w = v.copy()
        w[i] *= 1 + s
        out.append(w)
        for j in range(v.size):
            if j != i:
                u = w.copy()
                u[j] -= mass_weights[i] * s * v[i] / mass_weights[j]
                out.append(u)
    return [w for w in out if np.all(w >= lo) and np.all(w <= hi)]


def test_paper_wing_reaches_the_verified_optimum_and_no_move_improves_it(paper):
    problem, objective, constraints, m0 = paper
    res = optimize(problem, objective, constraints, progress=False)
    assert res.converged and res.kkt["residual"] <= TOL
    assert res.objective <= 10.36 * 1.05  # issue 18: the verified optimum, +5 %
    np.testing.assert_allclose(res.values, [0.449e-3, 0.090e-3, 0.051e-3], atol=3e-6)
    assert "mass <= 0.000209936 (upper bound)" in res.active
    # independent evaluation of the optimum and of every +-1 % move
    J, f1, mass = paper_direct(res.values)
    assert J == pytest.approx(res.objective, rel=1e-9)
    assert f1 >= 25.0 and f1 == pytest.approx(55.5, abs=0.2)
    assert mass <= m0 * (1 + TOL) and mass >= m0 * (1 - 1e-4)  # the mass is active
    worse = 0
    for w in _moves(res.values, 50e-6, 500e-6, _mass_weights()):
        Jw, fw, mw = paper_direct(w)
        # the moves along the mass constraint keep the mass to the finite-difference accuracy
        # of `_mass_weights` (~1e-11 relative), so feasibility is judged to 1e-9, not to the
        # last bit (which round-off in the optimum then decides)
        if fw >= 25.0 and mw <= max(mass, m0) * (1 + 1e-9):
            assert Jw >= J - TOL * abs(res.baseline_objective), (w, Jw, J)
            worse += 1
    assert worse >= 6  # the test tested something: feasible moves along the mass constraint


def _mass_weights():
    """d mass / d thickness at each station, by differences of the plain config's mass (the
    mass is linear in the thickness)."""
    t0 = np.full(3, 2e-4)
    m = float(build_wing(paper_config(t0)).total_mass)
    return np.array([(float(build_wing(paper_config(t0 + 1e-5 * np.eye(3)[i])).total_mass) - m)
                     / 1e-5 for i in range(3)])


def test_several_starts_find_both_basins_and_return_the_better(paper):
    """Issue 18: from the uniform 0.12 mm plate a single start ends in another basin; from it
    and from the reverse taper, `starts = 8` reports the basins it found and returns the best,
    the optimum of the card start."""
    problem, objective, constraints, _ = paper
    single = optimize(problem, objective, constraints, initial=[0.12e-3] * 3, progress=False)
    assert single.converged and single.objective > 15.0  # trapped: not the 10.3 optimum
    for start in ([0.10e-3, 0.17e-3, 0.24e-3], [0.12e-3] * 3):
        res = optimize(problem, objective, constraints, initial=start, starts=8, seed=0,
                       progress=False)
        assert len(res.starts) == 8
        found = [o for o in res.local_optima if o["converged"] and o["feasible"]]
        assert len(found) >= 2
        objectives = sorted(o["objective"] for o in found)
        assert objectives[0] <= 10.36 * 1.05 and objectives[-1] > 15.0
        assert res.objective == pytest.approx(objectives[0]) and res.converged
        # the f1 = 25 Hz basin of the issue (0.42 / 0.05 / 0.157 mm, 19.5 microstrain)
        trapped = [o for o in found if any("natural_frequency" in a for a in o["active"])]
        assert trapped and trapped[0]["objective"] == pytest.approx(19.5, abs=0.5)


def test_write_config_round_trips_through_flapjax_steady(paper, tmp_path, capsys):
    """The optimiser's objective from `flapjax steady` on the config `--write-config` wrote,
    to 1e-9."""
    design = tmp_path / "d.toml"
    design.write_text('[design]\nvariable = "thickness"\nstations = [0, 0.5, 1]\n'
                      'lower = 50e-6\nupper = 500e-6\n[objective]\noutput = "harmonic"\n'
                      'sensor = "gauge"\norder = 3\n[[constraints]]\n'
                      'output = "natural_frequency"\nmode = 1\nlower = 25.0\n'
                      f'[[constraints]]\noutput = "mass"\nupper = {paper[3]!r}\n'
                      f'[optimizer]\nsteps_per_period = {SPP}\n')
    config = tmp_path / "c.toml"
    config.write_text(to_toml(paper_config()))
    out = tmp_path / "optimum.toml"
    assert cli.main(["optimize", str(config), "--design", str(design), "--quiet", "--json",
                     "--write-config", str(out)]) == 0
    opt = json.loads(capsys.readouterr().out)
    assert opt["converged"]
    assert cli.main(["steady", str(out), "--json", "--outputs",
                     "harmonic(sensor=gauge,order=3),natural_frequency(mode=1),mass"]) == 0
    steady = json.loads(capsys.readouterr().out)
    assert steady["outputs"]["harmonic"]["value"] == pytest.approx(opt["optimum"], rel=1e-9)
    assert steady["harmonics"]["gauge"]["3"] == pytest.approx(opt["optimum"], rel=1e-9)
    f1 = opt["constraints"]["25 <= natural_frequency (mode=1)"]["value"][0]
    assert steady["outputs"]["natural_frequency"]["value"] == pytest.approx(f1, rel=1e-9)
    written = load_config(str(out))
    np.testing.assert_allclose(written["wing"]["thickness"],
                               [v["optimum"] for v in opt["variables"].values()], rtol=1e-15)


def _direct(written, layer, stations, v, outputs):
    """`outputs` (text, as `flapjax steady --outputs`) of the written config with the designed
    thickness (of the plate, or of `layer`) set from the values `v` at the design's `stations`,
    by the plain config path."""
    c = copy.deepcopy(written)
    field = [float(x) for x in np.interp(c["wing"]["stations"], stations, v)]
    if layer is None:
        c["wing"]["thickness"] = field
    else:
        for la in c["wing"]["layers"]:
            if la["name"] == layer:
                la["thickness"] = field
    model, wing = build_model(c), build_wing(c)
    sol = fj.steady_state(model, **solver_options(c))
    vals = evaluate(plan(parse_list(outputs), model, wing), sol, wing)
    return {name: float(np.asarray(vals[OUTPUTS[name].var])) for name, _ in
            plan(parse_list(outputs), model, wing)}


def test_rotor_strip_converges_and_no_move_improves_it():
    cfg = PRESETS["pan2024_dw_a-beam"]()
    cfg["modes"].update(elements=6)
    cfg["aero"]["sign_width"] = 0.25  # notebook 06: a differentiable drag sign
    tol = 1e-4  # notebook 06: the pole of lift per power makes the scaled gradient ~40
    stations = (0.0, 0.5, 1.0)
    problem = DesignProblem(cfg, Spanwise("layers.leading_edge_beam.thickness", stations,
                                          0.1e-3, 1.2e-3), steps_per_period=80)
    lpp = Objective("lift_per_power", "maximize")
    text = "lift_per_power,mean_force(axis=z)"
    # the lift of the start by the plain config path, which the checks below compile anyway
    # (notebook 06 takes it from `problem.values`: a compile of its own, 4 s of this test)
    v0 = np.full(3, 0.3e-3)
    start = design_config(SimpleNamespace(problem=problem, values=v0))
    l0 = _direct(start, "leading_edge_beam", stations, v0, text)["mean_force"]
    res = optimize(problem, lpp, [Constraint("mean_force", lower=0.95 * l0, axis="z")],
                   tol=tol, progress=False)
    assert res.converged and res.kkt["residual"] <= tol and res.feasible
    written = design_config(res)
    at = _direct(written, "leading_edge_beam", stations, res.values, text)
    assert at["lift_per_power"] == pytest.approx(res.objective, rel=1e-9)
    tested = 0
    for w in _moves(res.values, 0.1e-3, 1.2e-3, np.ones(3)):
        out = _direct(written, "leading_edge_beam", stations, w, text)
        if out["mean_force"] >= 0.95 * l0:
            assert out["lift_per_power"] <= at["lift_per_power"] + tol * abs(
                res.baseline_objective), (w, out)
            tested += 1
    assert tested >= 2


def test_resonant_rod_converges_and_no_move_improves_it():
    cfg = PRESETS["resonant_wing_model2-beam"]()
    cfg["modes"].update(count=2, elements=10)
    cfg["kinematics"].update(frequency_hz=44.0, amplitude_deg=12.0)
    stations = (0.0, 1.0)
    problem = DesignProblem(cfg, Spanwise("layers.rod.thickness", stations, 0.5e-3, 1.2e-3),
                            steps_per_period=SPP)
    thrust = Objective("mean_force", "maximize", axis="x")
    res = optimize(problem, thrust, [Constraint("peak_torque", upper=0.0485)],
                   initial=[0.8e-3, 0.8e-3], progress=False)
    assert res.converged and res.kkt["residual"] <= TOL and res.feasible
    written = design_config(res)
    text = "mean_force(axis=x),peak_torque"
    at = _direct(written, "rod", stations, res.values, text)
    assert at["mean_force"] == pytest.approx(res.objective, rel=1e-9)
    tested = 0
    for w in _moves(res.values, 0.5e-3, 1.2e-3, np.ones(2)):
        out = _direct(written, "rod", stations, w, text)
        if out["peak_torque"] <= 0.0485:
            assert out["mean_force"] <= at["mean_force"] + TOL * abs(res.baseline_objective), \
                (w, out)
            tested += 1
    assert tested >= 1
