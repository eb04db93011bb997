"""Cost of a gradient through the periodic solve against the forward solve (issue 14), single
mode: the schwab2019 air two-way 3w gauge strain (peak to peak) with respect to the drag
coefficient C, by `jax.grad` (reverse mode through the final variational pass) and by
`jax.jacfwd` (one tangent), each against the compiled forward solve in the same run, and the
gradient against a central difference of the forward solve.

    python benchmarks/gradients.py [--repeats 20] [--json]
"""

import argparse
import json
import time

import equinox as eqx
import jax
import jax.numpy as jnp

import flapjax as fj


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
    a = p.parse_args(argv)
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
    out = {"case": "schwab2019 air two-way, d(3w strain)/dC", "device": str(jax.devices()[0]),
           "repeats": a.repeats, **rows}
    print(json.dumps(out) if a.json else json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
