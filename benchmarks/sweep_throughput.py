"""Sweep throughput: points per second of `flapjax.sweep` (single-mode schwab2019 air two-way,
1w and 3w strain) for 10^3, 10^4 and 10^5-point frequency x amplitude grids, and the speedup over
the scipy baseline of `benchmarks/steady_sweep.py`, measured in the same run.

`--quasi-steady`: instead, the quasi-steady resonant wing (`resonant_wing_model2-beam` with 2
modes, two-way) over a frequency x amplitude grid (`--qs-shape`, default 16 x 2: 40-70 Hz x
8-12 deg), against the same points solved one at a time by the compiled `steady_state` in the
same run (the orbit's largest difference between the two, relative).

    python benchmarks/sweep_throughput.py [--quasi-steady [--qs-shape 16 2]] --json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import flapjax as fj
from flapjax.config import build_model
from flapjax.presets import PRESETS
from flapjax.sweeps import SWEEP_STEPS, _workers, sweep

sys.path.insert(0, str(Path(__file__).parent))
from steady_sweep import baseline_point  # noqa: E402

SHAPES = {1_000: (40, 25), 10_000: (100, 100), 100_000: (400, 250)}


def grid(n):
    nf, na = SHAPES[n]
    return {"kinematics.frequency_hz": np.linspace(5.0, 15.0, nf),
            "kinematics.amplitude_deg": np.linspace(30.0, 60.0, na)}


def quasi_steady(shape, repeats):
    """Points per second of a quasi-steady sweep and of single solves of its points."""
    cfg = PRESETS["resonant_wing_model2-beam"]()
    cfg["modes"]["count"] = 2
    model = build_model(cfg)
    nf, na = shape
    g = {"kinematics.frequency_hz": np.linspace(40.0, 70.0, nf),
         "kinematics.amplitude_deg": np.linspace(8.0, 12.0, na)}
    kw = dict(outputs=("tip_deflection", "floquet"), progress=False)
    sweep(model, g, **kw)  # warm-up: compile
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ds = sweep(model, g, **kw)
        times.append(time.perf_counter() - t0)
    dt = float(np.median(times))
    # the same points one at a time (compiled single solves; the first compiles)
    pts = [(f, a) for f in g["kinematics.frequency_hz"] for a in g["kinematics.amplitude_deg"]]
    singles = []
    for i, (f, a) in enumerate(pts):
        cfg_i = PRESETS["resonant_wing_model2-beam"]()
        cfg_i["modes"]["count"] = 2
        cfg_i["kinematics"].update(frequency_hz=float(f), amplitude_deg=float(a))
        m = build_model(cfg_i)
        t0 = time.perf_counter()
        fj.steady_state(m, steps_per_period=int(ds.attrs.get("steps_per_period", 0)) or None,
                        throw=False).z.block_until_ready()
        if i:
            singles.append(time.perf_counter() - t0)
    single = float(np.median(singles))
    n = nf * na
    return {"model": "resonant_wing_model2-beam, 2 modes, quasi-steady two-way",
            "points": n, "seconds": dt, "points_per_s": n / dt, "repeats": repeats,
            "single_solve_s": single, "sweep_s_per_point_vs_single": dt / n / single,
            "all_ok": bool((ds["status"] == 0).all())}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--steps", type=int, nargs="+", default=[SWEEP_STEPS, 128])
    p.add_argument("--baseline-points", type=int, default=10)
    p.add_argument("--repeats", type=int, default=5, help="timed runs per grid (median)")
    p.add_argument("--workers", type=int, default=None, help="sweep threads (default: cores)")
    p.add_argument("--quasi-steady", action="store_true",
                   help="the quasi-steady resonant wing instead (see the module docstring)")
    p.add_argument("--qs-shape", type=int, nargs=2, default=[16, 2])
    args = p.parse_args(argv)
    if args.quasi_steady:
        r = quasi_steady(tuple(args.qs_shape), max(1, args.repeats // 2))
        print(json.dumps(r) if args.json else json.dumps(r, indent=1))
        return 0

    model = fj.presets.schwab2019("air", "two-way")
    rows = []
    ref = None
    for steps in args.steps:
        for n in SHAPES:
            g = grid(n)
            kw = dict(outputs=("harmonics",), steps_per_period=steps, progress=False,
                      workers=args.workers)
            sweep(model, g, **kw)  # warm-up: compile
            times = []
            for _ in range(args.repeats if n < 100_000 else max(1, args.repeats // 2)):
                t0 = time.perf_counter()
                ds = sweep(model, g, **kw)  # returns numpy-backed data: the work is done
                times.append(time.perf_counter() - t0)
            dt = float(np.median(times))
            rows.append({"points": n, "steps_per_period": steps, "seconds": dt,
                         "seconds_min": float(min(times)), "repeats": len(times),
                         "points_per_s": n / dt, "all_ok": bool((ds["status"] == 0).all())})
        if steps == max(args.steps):
            ref = ds
    # accuracy of the cheaper step counts against the finest, on the 10^5 grid
    for steps in args.steps:
        ds = sweep(model, grid(100_000), outputs=("harmonics",), steps_per_period=steps,
                   progress=False)
        err = float(np.max(np.abs(ds["strain_pp"].values / ref["strain_pp"].values - 1)))
        for r in rows:
            if r["steps_per_period"] == steps:
                r[f"max_rel_diff_vs_{max(args.steps)}_steps"] = err

    rng = np.random.default_rng(0)
    f = rng.uniform(5, 15, args.baseline_points)
    a = rng.uniform(30, 60, args.baseline_points)
    t0 = time.perf_counter()
    for fi, ai in zip(f, a, strict=True):
        baseline_point(model, fi, np.deg2rad(ai))
    base = (time.perf_counter() - t0) / args.baseline_points
    for r in rows:
        r["speedup_vs_scipy"] = r["points_per_s"] * base
    result = {"baseline_s_per_point": base, "workers": _workers(args.workers), "runs": rows}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"scipy baseline: {base:.3f} s per point")
        for r in rows:
            print(f"{r['points']:>8d} points, {r['steps_per_period']:>4d} steps: "
                  f"{r['points_per_s']:>10,.0f} points/s, speedup {r['speedup_vs_scipy']:,.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
