"""Repeated single steady-state solves (a design loop, a notebook cell per frequency): the
compiled `steady_state` against the same solve run uncompiled (`_steady_core.__wrapped__`,
which is how the Newton loop ran before it was jitted: its `while_loop` closes over new
functions on every call and is traced and compiled again each time). Same model, same run.

    python benchmarks/steady_repeat.py [--repeats 5] [--json]

Prints JSON: seconds per solve after the first call, the ratio, and the largest difference
between the two answers (they must agree to round-off).
"""

import argparse
import json
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import flapjax as fj
from flapjax.config import build_model
from flapjax.presets import PRESETS
from flapjax.solve import _steady_core


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    cfg = PRESETS["resonant_wing_model2-beam"]()
    cfg["modes"].update(count=2, elements=10)
    model = build_model(cfg)
    freqs = np.linspace(50.0, 70.0, args.repeats + 1)

    def at(f):
        return eqx.tree_at(lambda m: m.kinematics.frequency, model, jnp.asarray(f))

    def timed(solve):
        solve(at(freqs[0]))  # warm-up (compiles the jitted path)
        out, t0 = [], time.perf_counter()
        for f in freqs[1:]:
            out.append(jax.block_until_ready(solve(at(f)).z))
        return (time.perf_counter() - t0) / args.repeats, out

    opts = dict(steps=240, solver=fj.solve.default_solver(), adjoint=None, max_newton=20,
                rtol=1e-12, throw=True, batched=False)
    jit_s, z_jit = timed(lambda m: fj.steady_state(m, steps_per_period=240))
    eager_s, z_eager = timed(lambda m: _steady_core.__wrapped__(m, **opts))
    diff = max(float(jnp.max(jnp.abs(a - b)) / jnp.max(jnp.abs(b)))
               for a, b in zip(z_jit, z_eager, strict=True))
    res = {"model": "resonant_wing_model2 (2 modes, 10 elements, quasi-steady)",
           "steps_per_period": 240, "repeats": args.repeats, "compiled_s_per_solve": jit_s,
           "uncompiled_s_per_solve": eager_s, "speedup": eager_s / jit_s,
           "max_rel_diff": diff}
    print(json.dumps(res) if args.json else json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
