"""Cost of the plate finite-element modes (issue 12).

The wing of `resonant_wing_config(2)` (`003_216a003558f2dc3b.txt`), plate only (the CFRP rod is
a `shape="round"` layer, a beam that `flapjax.modes.stiffener` adds; without it the 10 mm bare
segment is the 1.2 mm-wide EPP strip of the beam preset), its thickness given per station so
that the gradient has one entry per station; 4 modes on the default mesh (20 x 6 elements).

1. Cold: assembly + eigen-solve of `plate_modes`, first call (compilation included) in a fresh
   Python process (imports excluded).
2. Warm: the same call with a changed thickness (no recompilation), best of `--repeats`.
3. Gradient of f1 with respect to the station thicknesses (compiled `jax.grad`), warm, and its
   ratio to the warm solve (compiled `jax.jit` of the same function).
4. Baseline in the same run: `scipy.linalg.eigh(K, M)` of the same free-DOF matrices (the full
   5-DOF-per-node system), and the same with `subset_by_index` (4 modes).

    python benchmarks/plate_modes.py [--repeats 5] [--elements 20] [--chord-elements 6] [--json]
"""

import argparse
import json
import subprocess
import sys
import time

COLD = """
import time, jax
jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp, equinox as eqx
from flapjax.config import build_wing
from flapjax.config.published import resonant_wing_config
from flapjax.modes import plate_modes
cfg = resonant_wing_config(2)
cfg["wing"]["thickness"] = [cfg["wing"]["thickness"]] * len(cfg["wing"]["stations"])
wing = build_wing(cfg)
t0 = time.perf_counter()
m = plate_modes(wing, 4, elements={e}, chord_elements={c})
jax.block_until_ready(m.natural_frequency)
print(time.perf_counter() - t0)
"""


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--elements", type=int, default=20)
    p.add_argument("--chord-elements", type=int, default=6)
    p.add_argument("--json", action="store_true")
    a = p.parse_args()
    cold = float(subprocess.run(
        [sys.executable, "-c", COLD.format(e=a.elements, c=a.chord_elements)],
        capture_output=True, text=True, check=True).stdout.split()[-1])

    import equinox as eqx
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import numpy as np
    import scipy.linalg as sl

    from flapjax.config import build_wing
    from flapjax.config.published import resonant_wing_config
    from flapjax.modes import plate_matrices, plate_modes

    cfg = resonant_wing_config(2)
    k = len(cfg["wing"]["stations"])
    cfg["wing"]["thickness"] = [cfg["wing"]["thickness"]] * k
    wing = build_wing(cfg)
    kw = dict(elements=a.elements, chord_elements=a.chord_elements)

    def f1(th):
        w = eqx.tree_at(lambda w: w.thickness, wing, th)
        return plate_modes(w, 4, **kw).natural_frequency[0]

    th0 = wing.thickness
    solve = jax.jit(f1)
    grad = jax.jit(jax.grad(f1))

    def best(fn, x):
        jax.block_until_ready(fn(x))
        ts = []
        for i in range(a.repeats):
            xi = x * (1 + 1e-3 * (i + 1))
            t0 = time.perf_counter()
            jax.block_until_ready(fn(xi))
            ts.append(time.perf_counter() - t0)
        return min(ts)

    def modes_call(x):
        return plate_modes(eqx.tree_at(lambda w: w.thickness, wing, x), 4, **kw).natural_frequency

    warm_modes = best(modes_call, th0)
    warm_solve = best(solve, th0)
    warm_grad = best(grad, th0)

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
    out = {
        "wing": "resonant_wing_config(2), plate only",
        "mesh": [a.elements, a.chord_elements],
        "nodes": int(mesh.nodes.shape[0]),
        "dofs_free": int(free.sum()),
        "dofs_eigenproblem": int(np.sum(free & (np.arange(len(free)) % 6 < 3))),
        "frequencies_hz": [round(float(v), 3) for v in f_plate],
        "scipy_full_frequencies_hz": [round(float(v), 3)
                                      for v in np.sqrt(np.abs(lam_sp[:4])) / (2 * np.pi)],
        "cold_s": round(cold, 3),
        "warm_plate_modes_s": round(warm_modes, 4),
        "warm_jit_f1_s": round(warm_solve, 4),
        "warm_grad_f1_s": round(warm_grad, 4),
        "grad_over_solve": round(warm_grad / warm_solve, 2),
        "baseline_scipy_eigh_full_s": round(scipy_full, 4),
        "baseline_scipy_eigh_4_modes_s": round(scipy_subset, 4),
        "targets": {"cold_s": 3.0, "warm_s": 0.3, "grad_over_solve": 3.0},
        "device": str(jax.devices()[0]),
    }
    del jnp
    if a.json:
        print(json.dumps(out, indent=1))
    else:
        for key, v in out.items():
            print(f"{key:32s} {v}")


if __name__ == "__main__":
    main()
