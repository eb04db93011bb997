"""Cost of a gradient through the periodic solve against the forward solve (issue 14).

1. Single mode: the schwab2019 air two-way 3w gauge strain (peak to peak) with respect to the
   drag coefficient C, by `jax.grad` (reverse mode through the final variational pass) and by
   `jax.jacfwd` (one tangent), each against the compiled forward solve in the same run, and the
   gradient against a central difference of the forward solve.
2. Design steps (`--part design`), each a whole `DesignProblem` evaluation (wing from the design
   values, beam modes, periodic solve, objective) against `jax.value_and_grad` of it, both
   compiled, same run; and the gradient against central differences:
   - notebook 06 study 1: the paper wing (`schwab2019-air-beam`, 10 elements, one mode), card
     thickness at 0 / 0.5 / 1 of the span, 3w gauge strain, 64 steps per period;
   - notebook 06 study 3: the resonant wing (`resonant_wing_model2-beam`, 2 modes, quasi-steady
     two-way air, 44 Hz, 12 deg), rod thickness at root and tip, mean thrust, 64 steps.

    python benchmarks/gradients.py [--part single|design|all] [--repeats 20] [--json]
"""

import argparse
import json
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import flapjax as fj
from flapjax.design import DesignProblem, Objective, Spanwise
from flapjax.presets import PRESETS


def _best(fn, x, repeats):
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(x))
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(x))
        times.append(time.perf_counter() - t0)
    return first - min(times), min(times), out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=20)
    p.add_argument("--json", action="store_true")
    p.add_argument("--part", choices=("single", "design", "all"), default="single")
    a = p.parse_args(argv)
    out = {"device": str(jax.devices()[0]), "repeats": a.repeats}
    if a.part in ("single", "all"):
        out["single_mode"] = single_mode(a)
    if a.part in ("design", "all"):
        out["design_steps"] = design_steps(a)
    print(json.dumps(out) if a.json else json.dumps(out, indent=1))


def design_steps(a):
    cases = {}
    cfg = PRESETS["schwab2019-air-beam"]()
    cfg["modes"].update(elements=10, count=1, damping_ratio=[0.0129])
    cases["paper wing, card thickness, 3w gauge strain"] = (
        DesignProblem(cfg, Spanwise("thickness", (0.0, 0.5, 1.0), 50e-6, 500e-6),
                      steps_per_period=64),
        Objective("harmonic", sensor="gauge", order=3))
    cfg = PRESETS["resonant_wing_model2-beam"]()
    cfg["modes"].update(count=2, elements=10)
    cfg["kinematics"].update(frequency_hz=44.0, amplitude_deg=12.0)
    cases["resonant wing (quasi-steady), rod thickness, mean thrust"] = (
        DesignProblem(cfg, Spanwise("layers.rod.thickness", (0.0, 1.0), 0.5e-3, 1.2e-3),
                      steps_per_period=64),
        Objective("mean_force", "maximize", axis="x"))
    rows = {}
    for name, (problem, obj) in cases.items():
        v0 = jnp.asarray(problem.initial())
        f = jax.jit(lambda v, problem=problem, obj=obj: obj.value(problem.evaluate(v)))
        vg = jax.jit(jax.value_and_grad(f))
        c_f, t_f, value = _best(f, v0, a.repeats)
        c_g, t_g, (_, g) = _best(vg, v0, a.repeats)
        fd = []
        for i in range(v0.size):
            h = 1e-4 * float(v0[i])
            e = jnp.zeros(v0.size).at[i].set(h)
            fd.append((float(f(v0 + e)) - float(f(v0 - e))) / (2 * h))
        g, fd = np.asarray(g), np.asarray(fd)
        rows[name] = {"forward_s": t_f, "forward_compile_s": c_f, "value_and_grad_s": t_g,
                      "value_and_grad_compile_s": c_g, "ratio": t_g / t_f,
                      "objective": float(value),
                      "max_rel_diff_vs_central_difference":
                          float(np.max(np.abs(g - fd)) / np.max(np.abs(fd)))}
    return rows


def single_mode(a):
    model = fj.presets.schwab2019("air", "two-way")

    def strain_3w(C):
        m = eqx.tree_at(lambda x: x.aero.C, model, C)
        return fj.steady_state(m).harmonics("gauge", (3,))[0]

    C = jnp.asarray(float(model.aero.C))
    fwd = jax.jit(strain_3w)
    rows = {}
    c_f, t_f, value = _best(fwd, C, a.repeats)
    rows["forward"] = {"s": t_f, "compile_s": c_f, "value_microstrain": float(value)}
    h = 1e-4 * float(C)
    fd = float((fwd(C + h) - fwd(C - h)) / (2 * h))
    for name, d in (("grad", jax.grad), ("jacfwd", jax.jacfwd)):
        c, t, g = _best(jax.jit(d(strain_3w)), C, a.repeats)
        rows[name] = {"s": t, "compile_s": c, "ratio": t / t_f, "derivative": float(g),
                      "rel_diff_vs_central_difference": abs(float(g) / fd - 1)}
    return {"case": "schwab2019 air two-way, d(3w strain)/dC", **rows}


if __name__ == "__main__":
    main()
