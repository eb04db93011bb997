"""Cost of the plate finite-element modes (issue 12).

The wing of `resonant_wing_config(2)` (`003_216a003558f2dc3b.txt`): by default (`--variant rod`)
the plate with the CFRP rod as a beam stiffener and its 10 mm bare stub clamped off the plate
(`flapjax.modes.stiffener`: `split_stub`, `stiffeners(support="rod")`, `root="free"`);
`--variant plate` is the plate alone (the rod is a `shape="round"` layer, which the plate
leaves out; the stub is then the beam preset's 1.2 mm-wide EPP strip). The thickness is given
per station so that the gradient has one entry per station; 4 modes on the default mesh
(20 x 6 elements).

1. Cold: assembly + eigen-solve of `plate_modes`, first call (compilation included) in a fresh
   Python process (imports excluded); best of `--cold-repeats` fresh processes (all reported).
   A concrete call compiles the plate core with `_compile.COMPILER_OPTIONS`
   (`_compile.top_level_jit`); the benchmark checks that the nested (plain) compile
   inside `jax.jit` gives the same frequencies and shapes (`top_level_vs_jit_max_rel_diff`).
2. Warm: the same call with a changed thickness (no recompilation), best of `--repeats`.
3. Gradient of f1 with respect to the station thicknesses (compiled `jax.grad`), warm, and its
   ratio to the warm solve (compiled `jax.jit` of the same function). Beside it, in the same
   run, the previous gradient: the chain rule through the eigen-solve's Cholesky factors and
   triangular inverses (`plate._solve` replaced by its undecorated primal, `_solve_parts`),
   and the largest relative difference of the two gradients.
4. Baseline in the same run: `scipy.linalg.eigh(K, M)` of the same free-DOF matrices (the full
   5-DOF-per-node system), and the same with `subset_by_index` (4 modes).

Wall times depend on the machine's load (reported: the 1-minute load average and the CPU
count); `cold_cpu_s` is the CPU time of the cold call (all threads), less load-dependent.

    python benchmarks/plate_modes.py [--variant rod|plate] [--repeats 5] [--cold-repeats 1]
        [--elements 20] [--chord-elements 6] [--json]
"""

import argparse
import json
import os
import subprocess
import sys
import time

SETUP = """
import time, jax
jax.config.update("jax_enable_x64", True)
import equinox as eqx, jax.numpy as jnp
from flapjax.config import build_wing
from flapjax.config.published import resonant_wing_config
from flapjax.modes import plate_modes
from flapjax.modes.stiffener import split_stub, stiffeners

def case(variant, elements, chord_elements):
    cfg = resonant_wing_config(2)
    s0 = cfg["wing"]["stations"][2]
    wing = build_wing(cfg)
    kw = dict(elements=elements, chord_elements=chord_elements)
    if variant == "rod":
        wing, length = split_stub(wing, s0)
        kw.update(root="free", extra=stiffeners(wing, support="rod", stub_length=length,
                                                 rows=elements))
    k = 1 if wing.stations is None else len(wing.stations)
    wing = eqx.tree_at(lambda w: w.thickness, wing, jnp.full(k, float(wing.thickness)))
    return wing, kw
"""
COLD = SETUP + """
wing, kw = case("{variant}", {e}, {c})
t0, c0 = time.perf_counter(), time.process_time()
m = plate_modes(wing, 4, **kw)
jax.block_until_ready(m.natural_frequency)
print(time.perf_counter() - t0, time.process_time() - c0)
"""


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--cold-repeats", type=int, default=1,
                   help="fresh processes for the cold call (the best is reported)")
    p.add_argument("--elements", type=int, default=20)
    p.add_argument("--chord-elements", type=int, default=6)
    p.add_argument("--json", action="store_true")
    p.add_argument("--variant", choices=("plate", "rod"), default="rod",
                   help="plate only, or with the CFRP rod and its 10 mm stub (stiffener.py)")
    a = p.parse_args()
    colds = []
    for _ in range(max(a.cold_repeats, 1)):
        colds.append(tuple(float(v) for v in subprocess.run(
            [sys.executable, "-c",
             COLD.format(variant=a.variant, e=a.elements, c=a.chord_elements)],
            capture_output=True, text=True, check=True).stdout.split()[-2:]))
        colds[-1] += (os.getloadavg()[0],)
    cold_wall, cold_cpu, cold_load = min(colds)

    import jax

    jax.config.update("jax_enable_x64", True)
    import equinox as eqx
    import numpy as np
    import scipy.linalg as sl

    from flapjax.modes import plate_matrices, plate_modes

    ns = {}
    exec(SETUP, ns)
    wing, kw = ns["case"](a.variant, a.elements, a.chord_elements)
    cnt = 4

    def f1(th):
        w = eqx.tree_at(lambda w: w.thickness, wing, th)
        return plate_modes(w, cnt, **kw).natural_frequency[0]

    th0 = wing.thickness
    solve = jax.jit(f1)
    grad = jax.jit(jax.grad(f1))

    cpu = {}

    def best(fn, x):
        """Best wall time of `--repeats` calls (and the best CPU time, kept in `cpu`)."""
        jax.block_until_ready(fn(x))
        ts, cs = [], []
        for i in range(a.repeats):
            xi = x * (1 + 1e-3 * (i + 1))
            t0, c0 = time.perf_counter(), time.process_time()
            jax.block_until_ready(fn(xi))
            ts.append(time.perf_counter() - t0)
            cs.append(time.process_time() - c0)
        cpu[fn] = min(cs)
        return min(ts)

    def modes_call(x):
        w = eqx.tree_at(lambda w: w.thickness, wing, x)
        return plate_modes(w, cnt, **kw).natural_frequency

    warm_modes = best(modes_call, th0)
    warm_solve = best(solve, th0)
    warm_grad = best(grad, th0)
    g_own = np.asarray(grad(th0))

    from flapjax.modes import plate as plate_mod  # after the cold runs, as the imports above

    own_solve = plate_mod._solve

    def chain_solve(K, M, free, count):
        lam, Phi, X, _ = plate_mod._solve_parts(K, M, free)
        return lam[:count], plate_mod._full(Phi[:, :count], X, free)

    plate_mod._solve = chain_solve
    jax.clear_caches()
    try:
        grad_chain = jax.jit(jax.grad(f1))
        warm_grad_chain = best(grad_chain, th0)
        g_chain = np.asarray(grad_chain(th0))
    finally:
        plate_mod._solve = own_solve
        jax.clear_caches()
    grad_diff = float(np.max(np.abs(g_own - g_chain)) / np.max(np.abs(g_chain)))

    mesh, K, M, free = plate_matrices(wing, **kw)
    Kf, Mf = (np.asarray(X)[np.ix_(free, free)] for X in (K, M))
    t0 = time.perf_counter()
    for _ in range(a.repeats):
        lam_sp = sl.eigh(Kf, Mf, eigvals_only=True)
    scipy_full = (time.perf_counter() - t0) / a.repeats
    t0 = time.perf_counter()
    for _ in range(a.repeats):
        sl.eigh(Kf, Mf, subset_by_index=[0, 3])
    scipy_subset = (time.perf_counter() - t0) / a.repeats
    f_plate = np.asarray(modes_call(th0)) / (2 * np.pi)

    def fields(x):
        m = plate_modes(eqx.tree_at(lambda w: w.thickness, wing, x), cnt, **kw)
        return m.natural_frequency, m.shape

    top, nested = fields(th0), jax.jit(fields)(th0)
    rel_diff = max(float(np.max(np.abs(np.asarray(u) - np.asarray(v))) / np.max(np.abs(v)))
                   for u, v in zip(top, nested, strict=True))
    out = {
        "wing": f"resonant_wing_config(2), {a.variant}",
        "mesh": [a.elements, a.chord_elements],
        "nodes": int(mesh.nodes.shape[0]),
        "dofs_free": int(free.sum()),
        "dofs_eigenproblem": int(np.sum(free & (np.arange(len(free)) % 6 < 3))),
        "frequencies_hz": [round(float(v), 3) for v in f_plate],
        "scipy_full_frequencies_hz": [round(float(v), 3)
                                      for v in np.sqrt(np.abs(lam_sp[:4])) / (2 * np.pi)],
        "cold_s": round(cold_wall, 3),
        "cold_cpu_s": round(cold_cpu, 3),
        "cold_load_average_1min": round(cold_load, 2),
        "cold_runs_s_cpu_load": [[round(v, 3) for v in c] for c in colds],
        "top_level_vs_jit_max_rel_diff": float(f"{rel_diff:.1e}"),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "cpus": os.cpu_count(),
        "warm_plate_modes_s": round(warm_modes, 4),
        "warm_jit_f1_s": round(warm_solve, 4),
        "warm_grad_f1_s": round(warm_grad, 4),
        "grad_over_solve": round(warm_grad / warm_solve, 2),
        "previous_warm_grad_f1_s": round(warm_grad_chain, 4),
        "previous_grad_over_solve": round(warm_grad_chain / warm_solve, 2),
        "grad_vs_previous_max_rel_diff": float(f"{grad_diff:.1e}"),
        "warm_jit_f1_cpu_s": round(cpu[solve], 4),
        "warm_grad_f1_cpu_s": round(cpu[grad], 4),
        "grad_over_solve_cpu": round(cpu[grad] / cpu[solve], 2),
        "baseline_scipy_eigh_full_s": round(scipy_full, 4),
        "baseline_scipy_eigh_4_modes_s": round(scipy_subset, 4),
        "targets": {"cold_s": 3.0, "warm_s": 0.3, "grad_over_solve": 3.0},
        "device": str(jax.devices()[0]),
    }
    if a.json:
        print(json.dumps(out, indent=1))
    else:
        for key, v in out.items():
            print(f"{key:32s} {v}")


if __name__ == "__main__":
    main()
