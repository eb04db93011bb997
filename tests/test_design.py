"""Design optimisation (flapjax.design): gradients against finite differences, a problem with a
known optimum, the worked objectives and the design-file errors."""

import json
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import run_cli

import flapjax as fj
from flapjax.config import to_toml
from flapjax.design import (
    Constraint,
    DesignProblem,
    ModelLeaf,
    Objective,
    Spanwise,
    design_config,
    load_design,
    optimize,
)
from flapjax.design import optimizer as opt
from flapjax.errors import InputError
from flapjax.presets import PRESETS

ROOT = Path(__file__).resolve().parents[1]
BETA1 = 1.875104068711961  # first root of 1 + cos(bL) cosh(bL) = 0


def plain_plate_config(**wing):
    return {
        "wing": {"span": 0.05, "chord": 0.02, "thickness": 1e-4, "youngs_modulus": 3e9,
                 "density": 1180.0, **wing},
        "modes": {"source": "beam", "count": 1, "elements": 12, "damping_ratio": 0.02},
        "kinematics": {"frequency_hz": 10.0, "amplitude_deg": 30.0},
        "aero": {"model": "vacuum"},
    }


@pytest.mark.slow
def test_known_optimum_uniform_plate():
    """Place f1 at 20 Hz with a mass penalty: J(h) = (f1/f_t - 1)^2 + w m/m0 over the uniform
    thickness h. For a uniform cantilever f1 = k h with k = beta1^2 sqrt(E/(12 rho))/(2 pi L^2)
    and m = rho c L h, so dJ/dh = 0 gives h* = (f_t/k)(1 - w f_t/(2 k h0)). Asserted to 1e-3."""
    cfg = plain_plate_config()
    ft, w, h0, L = 20.0, 0.1, 1e-4, 0.05
    k = BETA1**2 * np.sqrt(3e9 / (12 * 1180.0)) / (2 * np.pi * L**2)
    h_star = ft / k * (1 - w * ft / (2 * k * h0))
    m0 = 1180.0 * 0.02 * L * h0

    def objective(ev):
        f1 = ev.modes.natural_frequency[0] / (2 * jnp.pi)
        return (f1 / ft - 1) ** 2 + w * ev.wing.total_mass / m0

    problem = DesignProblem(cfg, Spanwise("thickness", None, 3e-5, 5e-4))
    res = optimize(problem, Objective(objective), steps=300, learning_rate=0.1, progress=False)
    assert res.values[0] == pytest.approx(h_star, rel=1e-3)
    assert res.improvement > 0
    assert abs(res.sensitivity[0]) < 1e-3 * abs(res.baseline_objective) / h0


@pytest.fixture(scope="module")
def paper_problem():
    cfg = PRESETS["schwab2019-air-beam"]()
    cfg["modes"].update(elements=10, count=2)
    cfg["modes"]["damping_ratio"] = [0.0129, 0.02]
    return DesignProblem(cfg, Spanwise("thickness", (0.0, 0.5, 1.0), 5e-5, 5e-4),
                         steps_per_period=64)


@pytest.mark.slow
def test_design_gradient_matches_finite_differences(paper_problem):
    """d(3w strain)/d(thickness at 3 stations) through the beam eigen-solve and the two-way
    (nonlinear drag) periodic solve, against central differences (relative step 1e-4)."""
    obj = Objective("harmonic", sensor="gauge", order=3)
    v0 = jnp.asarray(paper_problem.initial())
    f = jax.jit(lambda v: obj.value(paper_problem.evaluate(v)))
    g = np.asarray(jax.grad(f)(v0))
    for i in range(3):
        h = 1e-4 * float(v0[i])
        e = jnp.zeros(3).at[i].set(h)
        fd = (float(f(v0 + e)) - float(f(v0 - e))) / (2 * h)
        assert g[i] == pytest.approx(fd, rel=1e-4), i


def test_problem_values_are_the_objectives_compiled_once():
    """`DesignProblem.values` returns `Objective.value(evaluate(v))` for each objective (here
    against the closed-form first frequency of a uniform cantilever plate strip and the
    eager evaluation), evaluating the design once per call and tracing once per set of
    objectives: a second design reuses the compiled function."""
    cfg = plain_plate_config()
    problem = DesignProblem(cfg, Spanwise("thickness", (0.0, 1.0), 3e-5, 5e-4))
    f1, ratio = Objective("natural_frequency", mode=1), Objective("frequency_ratio", mode=1)
    traced = []
    evaluate = problem.evaluate
    problem.evaluate = lambda v: (traced.append(1), evaluate(v))[1]
    k = BETA1**2 * np.sqrt(3e9 / (12 * 1180.0)) / (2 * np.pi * 0.05**2)
    for h in (1e-4, 2e-4):
        a, b = problem.values(np.full(2, h), f1, ratio)
        ev = evaluate(jnp.full(2, h))
        assert float(a) == pytest.approx(k * h, rel=1e-6)
        # (compiled against eager: the FE eigen-solve's round-off differs, 1e-10 measured)
        assert float(a) == pytest.approx(float(f1.value(ev)), rel=1e-9)
        assert float(b) == pytest.approx(float(ratio.value(ev)), rel=1e-9)
    assert len(traced) == 1
    with pytest.raises(InputError, match="at least one Objective"):
        problem.values(np.full(2, 1e-4))


def test_frequency_and_mass_outputs_against_hand_values():
    cfg = plain_plate_config()
    problem = DesignProblem(cfg, Spanwise("thickness", (0.0, 1.0), 3e-5, 5e-4))
    ev = problem.evaluate(jnp.asarray([1e-4, 1e-4]))
    k = BETA1**2 * np.sqrt(3e9 / (12 * 1180.0)) / (2 * np.pi * 0.05**2)
    f1 = float(Objective("natural_frequency", mode=1).value(ev))
    assert f1 == pytest.approx(k * 1e-4, rel=1e-6)
    assert float(Objective("frequency_ratio", mode=1).value(ev)) == pytest.approx(f1 / 10.0)
    # robust objectives: averaged over the operating points, constraints at each
    robust = DesignProblem(cfg, Spanwise("thickness", (0.0, 1.0), 3e-5, 5e-4),
                           operating_points=[{"frequency_hz": 5.0}, {"frequency_hz": 20.0}])
    ev2 = robust.evaluate(jnp.asarray([1e-4, 1e-4]))
    ratio = Objective("frequency_ratio", mode=1)
    assert float(ratio.value(ev2)) == pytest.approx(f1 * (1 / 5 + 1 / 20) / 2, rel=1e-9)
    g = Constraint("frequency_ratio", lower=1.0, mode=1).violations(ev2)
    np.testing.assert_allclose(g, [1 - f1 / 5, 1 - f1 / 20], rtol=1e-9)
    # linear taper 2e-4 -> 1e-4: mass = rho c L (mean thickness)
    ev = problem.evaluate(jnp.asarray([2e-4, 1e-4]))
    assert float(Objective("mass").value(ev)) == pytest.approx(1180 * 0.02 * 0.05 * 1.5e-4,
                                                               rel=1e-9)


@pytest.mark.slow
def test_constrained_design_meets_its_constraint():
    """Minimise mass with f1 >= 15 Hz on a linear taper: the constraint is active at the
    optimum (the optimiser may not trade it away) and the mass falls."""
    cfg = plain_plate_config()
    problem = DesignProblem(cfg, Spanwise("thickness", (0.0, 1.0), 3e-5, 5e-4))
    res = optimize(problem, Objective("mass"),
                   [Constraint("natural_frequency", lower=15.0, mode=1)],
                   steps=300, learning_rate=0.1, progress=False)
    f1 = res.constraints["15 <= natural_frequency (mode=1)"]["value"][0]
    assert res.feasible and f1 == pytest.approx(15.0, rel=3e-3)
    assert res.improvement > 0
    assert res.values[0] > res.values[1]  # thicker at the root


def test_design_file_errors(tmp_path):
    cfg = plain_plate_config()
    good = {"design": {"variable": "thickness", "lower": 3e-5, "upper": 5e-4},
            "objective": {"output": "mass"}}
    problem, obj, cons, kw = load_design(good, cfg)
    assert obj.name == "mass" and kw == {"method": "auto"}  # the optimiser's defaults
    three = {**good, "design": {**good["design"], "stations": [0, 0.5, 1],
                                "start": [2e-4, 1e-4, 5e-5], "starts": 4, "seed": 3},
             "optimizer": {"name": "lbfgsb", "tolerance": 1e-6, "steps": 50}}
    _, _, _, kw = load_design(three, cfg)
    np.testing.assert_array_equal(kw.pop("initial"), [2e-4, 1e-4, 5e-5])
    assert kw == {"starts": 4, "seed": 3, "method": "lbfgsb", "tol": 1e-6, "steps": 50}
    _, _, _, kw = load_design({**good, "optimizer": {"name": "adam"}}, cfg)
    assert kw["method"] == "adam" and kw["steps"] == 100
    bad = [
        ({"design": {"variable": "stiffness", "lower": 1, "upper": 2}}, "stiffness"),
        ({"design": {"variable": "thickness", "lower": 5e-4, "upper": 3e-5}}, "reversed"),
        ({"objective": {"output": "lift_per_watt"}}, "lift_per_watt"),
        ({"objective": {"output": "harmonic", "sensr": "g"}}, "sensr"),
        ({"design": {"variable": "layers.rod.thickness", "lower": 1e-4, "upper": 1e-3}},
         "no layer 'rod'"),
        ({"optimizer": {"name": "newton"}}, "optimizer.name"),
        # issue 15 item 4: these raised optax/numpy errors, or ran to a non-finite gradient
        ({"optimizer": {"steps": 0}}, "optimizer.steps must be a positive integer"),
        ({"optimizer": {"learning_rate": float("nan")}}, "optimizer.learning_rate"),
        ({"optimizer": {"inner": 1.5}}, "optimizer.inner"),
        ({"design": {"variable": "thickness", "stations": "abc", "lower": 3e-5,
                     "upper": 5e-4}}, "design.stations must be a list"),
        ({"design": {"variable": {"a": 1}, "lower": 1, "upper": 2}}, "design.variable"),
        # issue 18: starts and the optimiser's tolerance
        ({"design": {"variable": "thickness", "lower": 3e-5, "upper": 5e-4, "start": 1e-3}},
         r"design.start: thickness = 0.001 is outside its bounds \[3e-05, 0.0005\]"),
        ({"design": {"variable": "thickness", "lower": 3e-5, "upper": 5e-4,
                     "start": [1e-4, 2e-4]}}, "design.start must have one value"),
        ({"design": {"variable": "thickness", "lower": 3e-5, "upper": 5e-4, "start": "x"}},
         "design.start must be a number"),
        ({"design": {"variable": "thickness", "lower": 3e-5, "upper": 5e-4, "starts": 0}},
         "design.starts must be a positive integer"),
        ({"design": {"variable": "thickness", "lower": 3e-5, "upper": 5e-4, "seed": -1}},
         "design.seed must be a non-negative integer"),
        ({"optimizer": {"tolerance": 0}}, "optimizer.tolerance must be a positive"),
    ]
    for change, match in bad:
        d = {k: dict(v) for k, v in good.items()}
        for k, v in change.items():
            d[k] = v
        with pytest.raises(fj.ConfigError, match=match):
            load_design(d, cfg)
    # the command line: one line on stderr, exit status 2
    (tmp_path / "c.toml").write_text(to_toml(cfg))
    (tmp_path / "d.toml").write_text('[design]\nvariable = "thickness"\nlower = 5e-4\n'
                                     'upper = 3e-5\n[objective]\noutput = "mass"\n')
    r = run_cli("optimize", tmp_path / "c.toml", "--design", tmp_path / "d.toml", cwd=ROOT)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "reversed" in r.stderr


@pytest.mark.slow
def test_cli_optimize_json_and_plot(tmp_path):
    cfg = plain_plate_config()
    (tmp_path / "c.toml").write_text(to_toml(cfg))
    (tmp_path / "d.toml").write_text(
        '[design]\nvariable = "thickness"\nstations = [0, 1]\nlower = 3e-5\nupper = 5e-4\n'
        '[objective]\noutput = "mass"\n[[constraints]]\noutput = "natural_frequency"\n'
        'mode = 1\nlower = 8.0\n[optimizer]\nsteps = 100\nlearning_rate = 0.05\n')
    r = subprocess.run([sys.executable, "-m", "flapjax", "optimize", str(tmp_path / "c.toml"),
                        "--design", str(tmp_path / "d.toml"), "--json", "--plot",
                        str(tmp_path / "d.png")], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert set(out["variables"]) == {"thickness@0", "thickness@1"}
    assert out["optimum"] < out["baseline"]
    assert (tmp_path / "d.png").stat().st_size > 1000


@pytest.mark.slow
def test_feathering_outputs_match_section_motion():
    """The differentiable feathering amplitude and lead of `flapjax.design` against the numpy
    `loads.section_motion` of the same steady state (model 2 of 003_...txt, whose leading-edge
    rod puts the flexural axis forward so that bending twists the plate)."""
    from flapjax.loads import section_motion

    cfg = PRESETS["resonant_wing_model2-beam"]()
    cfg["modes"].update(count=2, elements=8)
    problem = DesignProblem(cfg, Spanwise("layers.rod.thickness", None, 0.5e-3, 1.3e-3),
                            steps_per_period=64)
    ev = problem.evaluate(jnp.asarray(problem.initial()))
    y = 0.03 + 0.055
    ref = section_motion(ev.solutions[0], y)
    amp = float(Objective("feathering_amplitude", y=y).value(ev))
    lead = float(Objective("feathering_lead", y=y).value(ev))
    assert amp > 0.5  # degrees: a real twist, not round-off
    assert amp == pytest.approx(ref["feathering_amplitude_deg"], rel=1e-9)
    assert lead == pytest.approx(ref["feathering_lead_deg"], rel=1e-9)


# -- issue 18: the KKT residual, active sets and several starts on problems solved by hand --

def _leaf_problem():
    """A design of aero.C in [0.5, 5] whose objective and constraint are functions of the
    variable alone (no solve): the optimiser's logic against hand solutions, cheaply."""
    cfg = {**plain_plate_config(), "aero": {"model": "normal-drag", "C": 2.5,
                                                    "density": 1.2}}
    cfg["modes"] = {"source": "cantilever", "count": 1, "damping_ratio": 0.02}
    return DesignProblem(cfg, ModelLeaf("aero.C", 0.5, 5.0))


def test_kkt_point_of_a_constrained_quadratic():
    """min (C - 3)^2 subject to C <= 2 on [0.5, 5], from C = 2.5: the constraint is active at
    C* = 2 with the multiplier of L = J/J_ref + lam (C - 2)/2, lam = 4 |C* - 3| / J_ref
    (dL/dC = 0; J_ref = (2.5 - 3)^2); L-BFGS-B in the augmented Lagrangian reaches it with
    the KKT residual under its tolerance."""
    problem = _leaf_problem()
    J = Objective(lambda ev: (ev.values[0] - 3.0) ** 2)
    g = Constraint(lambda ev: jnp.atleast_1d(ev.values[0]), upper=2.0)
    res = optimize(problem, J, [g], progress=False)
    assert res.method == "lbfgsb" and res.converged and res.kkt["residual"] <= 1e-5
    assert res.values[0] == pytest.approx(2.0, abs=1e-5)
    assert res.objective == pytest.approx(1.0, abs=2e-5)
    lam = res.constraints[g.label()]["multiplier"][0]
    assert lam == pytest.approx(4.0 / 0.25, rel=1e-3)
    assert res.active == [f"{g.label()} (upper bound)"]
    # the design as a config: the model parameter set, exactly (steady round trip of a wing
    # design: tests/test_design_studies.py)
    written = design_config(res)
    assert written["aero"]["C"] == float(res.values[0])
    assert written["kinematics"] == {**problem.cfg["kinematics"]}
    # the same without the constraint, C* = 6 lies beyond the box: the bound is active,
    # the projected gradient zero
    far = optimize(problem, Objective(lambda ev: (ev.values[0] - 6.0) ** 2), progress=False)
    assert far.values[0] == 5.0 and far.converged and far.active == ["aero.C at upper bound"]
    assert far.kkt["projected_gradient"] == 0.0


def test_several_starts_find_both_minima_of_a_double_well():
    """J = (C - 1)^2 (C - 4)^2 + 0.1 C has two minima in [0.5, 5] (roots of dJ/dC, found here
    by numpy): from C = 4.5 one start reaches the worse one; four starts (4.5 and three
    Latin-hypercube draws) report both and return the better."""
    problem = _leaf_problem()
    J = Objective(lambda ev: (ev.values[0] - 1.0) ** 2 * (ev.values[0] - 4.0) ** 2
                  + 0.1 * ev.values[0])
    p = np.polynomial.Polynomial.fromroots([1, 1, 4, 4]) + np.polynomial.Polynomial([0, 0.1])
    crit = np.sort(p.deriv().roots().real)
    left, right = crit[0], crit[2]
    assert p.deriv(2)(left) > 0 and p.deriv(2)(right) > 0
    one = optimize(problem, J, initial=[4.5], progress=False)
    assert one.values[0] == pytest.approx(right, abs=1e-5) and one.converged
    many = optimize(problem, J, initial=[4.5], starts=4, seed=0, progress=False)
    found = sorted(o["values"][0] for o in many.local_optima)
    assert len(found) == 2
    np.testing.assert_allclose(found, [left, right], atol=1e-5)
    assert many.values[0] == pytest.approx(left, abs=1e-5) and many.converged
    assert many.starts[0]["start"][0] == 4.5 and len(many.starts) == 4
    # the draws: one in each quarter of the box
    draws = (np.array([s["start"][0] for s in many.starts[1:]]) - 0.5) / 4.5
    assert sorted(np.floor(draws * 3).astype(int)) == [0, 1, 2]
    # Adam's result on the same problem says whether it met the tolerance (it cannot sit on
    # a bound exactly, so it is judged by the same KKT residual)
    adam = optimize(problem, J, method="adam", steps=20, initial=[4.5], progress=False)
    assert adam.converged == (adam.kkt["residual"] <= adam.tolerance)


@pytest.mark.slow  # two compiles of the merit: 15-20 s on 2 cores
def test_forward_and_reverse_merit_derivatives_agree():
    """The optimiser's merit takes its gradients by forward mode for up to
    `FORWARD_MAX_VARIABLES` design variables and by two pull-backs above: both give the same
    J, constraint values, merit gradient (with active multipliers) and objective gradient, and
    the objective's gradient matches central differences (relative step 1e-4: truncation
    error 3e-7 there, 4e-5 at 1e-3; round-off dominates below 1e-5)."""
    problem = DesignProblem(plain_plate_config(), Spanwise("thickness", (0.0, 0.5, 1.0), 3e-5,
                                                           5e-4), steps_per_period=32)
    tip = Objective(lambda ev: 1e6 * jnp.mean(ev.solutions[0].output("tip") ** 2))
    cons = (Constraint("natural_frequency", lower=25.0, mode=1),
            Constraint("mass", upper=0.9 * float(problem.base_wing.total_mass)))

    def raw(values):
        ev = problem.evaluate(values)
        vals = tuple(jnp.atleast_1d(c.fn(ev)) for c in cons)
        g = jnp.concatenate([c.violations_of(v) for c, v in zip(cons, vals, strict=True)])
        return tip.value(ev), g, vals

    v = jnp.asarray([1.2e-4, 0.9e-4, 0.7e-4])
    args = (v, jnp.asarray([0.3, 0.2]), jnp.asarray(2.0), jnp.asarray(1.7))
    forward = opt._tangents(problem, tip, cons, -1.0)
    fwd, rev = forward(*args), jax.jit(opt._pullbacks(raw, -1.0))(*args)
    for a, b in zip(jax.tree.leaves(fwd), jax.tree.leaves(rev), strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-9, atol=0)
    assert np.all(np.abs(np.asarray(fwd[3])) > 0) and np.any(np.asarray(fwd[1]) > -0.3)
    J = lambda x: forward(x, *args[1:])[0]  # noqa: E731  (the problem's compiled program)
    for i in range(3):
        h = 1e-4 * float(v[i])
        e = jnp.zeros(3).at[i].set(h)
        fd = (float(J(v + e)) - float(J(v - e))) / (2 * h)
        assert float(fwd[4][i]) == pytest.approx(fd, rel=2e-6), i
    assert problem.parametrisation.size <= opt.FORWARD_MAX_VARIABLES
    # the probe of the same outputs (`values`) runs the same compiled program, whatever the
    # bounds: one program on the problem
    programs = len(problem._programs)
    mass = Objective("mass")
    assert float(problem.values(v, tip, Objective("natural_frequency", mode=1), mass)[2]) \
        == pytest.approx(float(fwd[2][1][0]), rel=1e-14)
    assert len(problem._programs) == programs
