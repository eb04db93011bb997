"""Speed of the quasi-steady periodic solve (issue 14), the cost of circulation lag in it, and
flapjax against the UVLM per case (issue 17).

0. `--part speed` (issue 14): `resonant_wing_model2` (4 plate modes) and its beam variant with
   2 and 4 modes, quasi-steady, two-way: the compiled single `steady_state` (compile, best of
   `--repeats`), a batch of `--batch` frequencies (50-70 Hz) through `steady_state_batch` (per
   point, against single), the gradient of the mean square tip deflection with respect to the
   modal damping ratios (value and gradient against the forward solve alone), and in the same
   run the previous implementation (forces per quadrature point, a tangent along every
   column, plain Newton): its time and the largest difference of the orbit. The baseline of
   the 4-mode plate case (`--no-scipy` leaves it out): the same model written in numpy
   (`qs_numpy.py`) and integrated from rest by scipy's `solve_ivp` to periodicity.
1. Quasi-steady `steady_state` with and without `circulation_lag` (Jones' two states per
   Legendre function of the span, `lag_functions` K = 2 by default, and one pair per point;
   and K = 2 with the separation delay `separation_lag`, four states per function),
   on the resonant wing (`resonant_wing_model2`, 2 beam modes, quasi-steady with suction,
   two-way) and on
   the rigid forward-flight plate of `validation/plate.py` (k = 0.2, alpha0 = 10 deg, suction
   on). Seconds per compiled solve (best of `--repeats`); the ratio lag / quasi-steady.
2. The plate against PteraSoftware: flapjax's compiled solve of the plate against the UVLM
   solve of the same case, `--uvlm` runs it now (minutes; the `validation` extra), otherwise
   the wall time recorded in `validation/uvlm/cases/k0.2_a10.json` by `run_uvlm.py` (same
   machine; say which in reports).

    python benchmarks/qs_steady.py [--part speed|lag|all] [--repeats 3] [--batch 64]
        [--uvlm] [--json]
"""

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import flapjax as fj
import flapjax.solve
from flapjax.aero import QuasiSteady
from flapjax.config import build_model
from flapjax.presets import PRESETS

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "validation"))
sys.path.insert(0, str(ROOT / "validation" / "uvlm"))

from plate import plate_config  # noqa: E402
from qs_numpy import data_of, periodic_orbit  # noqa: E402


def best(model, repeats):
    jax.block_until_ready(fj.steady_state(model).z)  # compile
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = fj.steady_state(model)
        jax.block_until_ready(sol.z)
        times.append(time.perf_counter() - t0)
    return min(times), int(sol.status), int(sol.z.shape[-1])


def with_lag(model, lag_functions, separation_lag=False):
    return dataclasses.replace(model, aero=dataclasses.replace(
        model.aero, circulation_lag=True, lag_functions=lag_functions,
        separation_lag=separation_lag))


def _timed(fn, repeats):
    """(compile + first call [s], best of `repeats` after it [s], last result)."""
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn())
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = jax.block_until_ready(fn())
        times.append(time.perf_counter() - t0)
    return first, min(times), out


def _per_point_previous():
    """The implementation before the strip folding (issue 14): forces per quadrature point,
    the variational equation by a tangent along every column, plain Newton. Returns the
    function that undoes it."""
    prepare = QuasiSteady.prepare
    QuasiSteady.prepare = lambda self, modes, kin: dataclasses.replace(
        prepare(self, modes, kin), strips=None)
    jax.clear_caches()  # the same model would reuse the compiled solve otherwise

    def undo():
        QuasiSteady.prepare = prepare
        jax.clear_caches()
    return undo


def scipy_baseline(model, flapjax_single_s, flapjax_batched_s, flapjax_orbit):
    """The same model by the numpy implementation of `qs_numpy.py`, integrated from rest by
    scipy's DOP853 (rtol 1e-8) period after period until the state repeats to 1e-7: its wall
    time against flapjax's compiled single and batched solves (per point), and the largest
    difference of the two orbits (relative to the largest state)."""
    r = periodic_orbit(data_of(model), tol=1e-7, rtol=1e-8, samples=flapjax_orbit.shape[0])
    scale = float(np.max(np.abs(flapjax_orbit)))
    return {"s": r["s"], "periods": r["periods"], "rhs_evaluations": r["evaluations"],
            "converged": r["converged"],
            "flapjax_single_speedup": r["s"] / flapjax_single_s,
            "flapjax_batched_speedup": r["s"] / flapjax_batched_s,
            "orbit_max_rel_diff": float(np.max(np.abs(r["z"] - np.asarray(flapjax_orbit))))
            / scale}


def speed(repeats, batch, scipy=True):
    """Issue 14's quasi-steady cases: single solve (compile, warm), a batch over `batch`
    frequencies (per point), the gradient of the mean square tip deflection with respect to
    the modal damping ratios against its forward solve, and the same single solve by the
    previous implementation in the same run (its time and the largest difference of the
    orbit)."""
    cfg2 = PRESETS["resonant_wing_model2-beam"]()
    cfg2["modes"]["count"] = 2
    cfg4 = PRESETS["resonant_wing_model2-beam"]()
    cfg4["modes"]["count"] = 4
    cases = {"resonant_wing_model2 (4 plate modes)": PRESETS["resonant_wing_model2"](),
             "resonant_wing_model2-beam (2 beam modes)": cfg2,
             "resonant_wing_model2-beam (4 beam modes)": cfg4}
    out = {}
    for name, cfg in cases.items():
        print(name, flush=True, file=sys.stderr)
        m = build_model(cfg)
        first, warm, sol = _timed(lambda m=m: fj.steady_state(m).z, repeats)

        def tip_ms(zeta, m=m):
            mm = eqx.tree_at(lambda x: x.modes.damping_ratio, m, zeta)
            return jnp.mean(fj.steady_state(mm).output("tip") ** 2)

        grad = jax.jit(jax.value_and_grad(tip_ms))
        fwd = jax.jit(tip_ms)
        zeta = m.modes.damping_ratio
        g_first, g_warm, _ = _timed(lambda g=grad, z=zeta: g(z), repeats)
        _, f_warm, _ = _timed(lambda f=fwd, z=zeta: f(z), repeats)
        freqs = np.linspace(50.0, 70.0, batch)
        models = fj.solve.stack_models([eqx.tree_at(lambda x: x.kinematics.frequency, m,
                                                    jnp.asarray(f)) for f in freqs])
        b_first, b_warm, _ = _timed(lambda b=models: fj.steady_state_batch(b).z, 1)
        undo = _per_point_previous()
        try:
            p_first, p_warm, psol = _timed(lambda m=m: fj.steady_state(m).z, repeats)
        finally:
            undo()
        scale = float(jnp.max(jnp.abs(psol)))
        if scipy and name.startswith("resonant_wing_model2 ("):  # minutes: the case
            print("  scipy baseline (minutes)", flush=True, file=sys.stderr)
            out[name + ", scipy baseline"] = scipy_baseline(m, warm, b_warm / batch, sol)
        out[name] = {
            "single": {"compile_s": first - warm, "s": warm},
            "batched": {"points": batch, "compile_s": b_first - b_warm, "s": b_warm,
                        "s_per_point": b_warm / batch, "vs_single": b_warm / batch / warm},
            "gradient": {"compile_s": g_first - g_warm, "s": g_warm, "forward_s": f_warm,
                         "ratio": g_warm / f_warm},
            "previous_implementation": {"s": p_warm, "compile_s": p_first - p_warm,
                                        "speedup": p_warm / warm,
                                        "max_rel_diff": float(jnp.max(jnp.abs(sol - psol)))
                                        / scale},
        }
    return out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--uvlm", action="store_true")
    p.add_argument("--json", action="store_true")
    p.add_argument("--part", choices=("speed", "lag", "all"), default="all",
                   help="speed: issue 14's quasi-steady cases; lag: the circulation lag and "
                        "the UVLM (issue 17)")
    p.add_argument("--batch", type=int, default=64, help="frequencies in the batch (speed)")
    p.add_argument("--no-scipy", action="store_true",
                   help="leave out the scipy baseline (speed; about 2-4 minutes)")
    a = p.parse_args()
    if a.part in ("speed", "all"):
        res = {"device": str(jax.devices()[0]), "repeats": a.repeats,
               "speed": speed(a.repeats, a.batch, scipy=not a.no_scipy)}
        print(json.dumps(res) if a.json else json.dumps(res, indent=1), flush=True)
    if a.part == "speed":
        return
    cfg = PRESETS["resonant_wing_model2-beam"]()
    cfg["modes"].update(count=2, elements=10)
    # the lag acts on the attached flow: "suction" (the blend) in the baseline and the lag
    cfg["aero"]["terms"] = ["translational", "rotational", "added-mass", "suction"]
    models = {
        "resonant_wing_model2 (2 beam modes, two-way)": build_model(cfg),
        "forward-flight plate (k = 0.2, alpha0 = 10 deg, suction)": build_model(plate_config(
            0.2, 10.0, terms=("translational", "rotational", "added-mass", "suction"))),
    }
    out = {"device": str(jax.devices()[0]), "repeats": a.repeats, "cases": {}}
    for name, model in models.items():
        print(name, flush=True, file=sys.stderr)
        qs, st, n = best(model, a.repeats)
        row = {"quasi_steady_s": qs, "states": n, "status": st}
        # one pair per point only on the plate (24 points); the beam wing has hundreds
        for K in (1, 2, 3) + ((None,) if name.startswith("forward") else ()):
            lag, st_l, n_l = best(with_lag(model, K), a.repeats)
            key = f"lag_K{K}" if K else "lag_per_point"
            row[key] = {"s": lag, "ratio": lag / qs, "states": n_l, "status": st_l}
        # the separation delay of Leishman & Beddoes: two more state fields (4 K in all)
        lag, st_l, n_l = best(with_lag(model, 2, separation_lag=True), a.repeats)
        row["lag_K2_separation_lag"] = {"s": lag, "ratio": lag / qs, "states": n_l,
                                        "status": st_l}
        out["cases"][name] = row
    plate = build_model(plate_config(0.2, 10.0, terms=(
        "translational", "rotational", "added-mass", "suction", "pitch-added-mass"),
        circulation_lag=True, aspect_ratio=5.0))
    fx, _, _ = best(plate, a.repeats)
    if a.uvlm:
        from run_uvlm import run  # optional dependency: pterasoftware (validation extra)
        uvlm = {"wall_s": run(0.2, 10.0)["wall_s"], "source": "run now"}
    else:
        rec = json.loads((ROOT / "validation/uvlm/cases/k0.2_a10.json").read_text())
        uvlm = {"wall_s": rec["wall_s"], "source": "validation/uvlm/cases/k0.2_a10.json"}
    out["uvlm_vs_flapjax"] = {"case": "plate k = 0.2, alpha0 = 10 deg, all terms",
                              "flapjax_s": fx, "uvlm": uvlm, "speedup": uvlm["wall_s"] / fx}
    print(json.dumps(out) if a.json else json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
