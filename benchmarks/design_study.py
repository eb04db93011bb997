"""Study 1 of notebook 06 (the paper wing: least 3w gauge strain at 10 Hz, f1 >= 25 Hz, mass at
most the card's, plate thickness at 0 / 0.5 / 1 of the span, 10 beam elements, 64 steps per
period) from the card's start: the default optimiser (L-BFGS-B in the augmented Lagrangian,
stopping on the KKT residual) against the Adam defaults of the previous release (100 steps,
rate 0.1 with a cosine decay, penalty 100, multipliers every 10 steps), same run.

    python benchmarks/design_study.py [--json] [--adam-steps 100]

Each method gets a fresh `DesignProblem`, so its time includes the compilation of the merit
function (what a user waits for); `warm_s` is a second run on the same problem. Prints JSON: per
method the objective reached [microstrain], converged, KKT residual, evaluations, the design
[mm], f1 [Hz], the mass relative to the bound, and seconds.
"""

import argparse
import json
import os
import time

import numpy as np

from flapjax.design import Constraint, DesignProblem, Objective, Spanwise, optimize
from flapjax.presets import PRESETS


def study1():
    cfg = PRESETS["schwab2019-air-beam"]()
    cfg["modes"].update(elements=10, count=1, damping_ratio=[0.0129])
    problem = DesignProblem(cfg, Spanwise("thickness", (0.0, 0.5, 1.0), 50e-6, 500e-6),
                            steps_per_period=64)
    m0 = float(problem.base_wing.total_mass)
    return problem, Objective("harmonic", sensor="gauge", order=3), [
        Constraint("natural_frequency", lower=25.0, mode=1), Constraint("mass", upper=m0)], m0


def run(label, **kwargs):
    problem, objective, constraints, m0 = study1()
    t0 = time.perf_counter()
    res = optimize(problem, objective, constraints, progress=False, **kwargs)
    cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    optimize(problem, objective, constraints, progress=False, **kwargs)
    warm = time.perf_counter() - t0
    (f1,) = res.constraints["25 <= natural_frequency (mode=1)"]["value"]
    (mass,) = res.constraints[f"mass <= {m0:g}"]["value"]
    return {"method": label, "objective_microstrain": res.objective,
            "baseline_microstrain": res.baseline_objective, "converged": res.converged,
            "kkt_residual": res.kkt["residual"], "evaluations": res.evaluations,
            "design_mm": [round(1e3 * v, 5) for v in res.values], "f1_hz": float(f1),
            "mass_over_bound": float(mass) / m0, "active": res.active, "seconds": cold,
            "warm_s": warm}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--json", action="store_true")
    p.add_argument("--adam-steps", type=int, default=100)
    args = p.parse_args()
    new = run("lbfgsb (default)")
    old = run(f"adam, {args.adam_steps} steps (previous default)", method="adam",
              steps=args.adam_steps, learning_rate=0.1, penalty=100.0, inner=10)
    out = {"study": "notebook 06 study 1 (paper wing, 10 elements, 64 steps per period)",
           "cpus": os.cpu_count(), "runs": [new, old],
           "verified_optimum_microstrain": 10.36,
           "within_5_percent": bool(new["objective_microstrain"] <= 10.36 * 1.05),
           "objective_ratio_adam_over_default": old["objective_microstrain"]
           / new["objective_microstrain"]}
    print(json.dumps(out) if args.json else json.dumps(out, indent=1))
    return 0 if np.isfinite(new["objective_microstrain"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
