"""Steady-state 1w/3w strain of schwab2019 (air, two-way) over a 101 x 31 grid
(5-15 Hz x 30-60 deg): flapjax against the usual way of solving the paper's model.

Baseline (run in the same process): scipy `solve_ivp` (DOP853, rtol 1e-8, atol 1e-12) for 50
periods from rest per point, FFT of the last 10 periods, on a random subsample of grid points.
The baseline's right-hand side is the same reduced model (same modal integrals), written in
numpy, so the comparison measures the solution method, not the model.

    python benchmarks/steady_sweep.py --json
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from scipy.integrate import solve_ivp

import flapjax as fj


def build_grid():
    f = np.linspace(5.0, 15.0, 101)
    a = np.linspace(30.0, 60.0, 31)
    F, A = np.meshgrid(f, a, indexing="ij")
    return F.ravel(), A.ravel()


def flapjax_sweep(model, steps):
    @eqx.filter_jit
    def run(freq_hz, amp_rad):
        batch = eqx.filter_vmap(
            lambda f, a: eqx.tree_at(lambda m: (m.kinematics.frequency, m.kinematics.amplitude),
                                     model, (f, a))
        )(freq_hz, amp_rad)
        sol = fj.steady_state_batch(batch, steps_per_period=steps)
        return sol.harmonics("gauge", (1, 3)), sol.status

    return run


def baseline_point(model, f_hz, a_rad, periods=50, last=10, samples_per_period=64):
    """The paper's model integrated from rest with scipy, FFT of the last `last` periods."""
    red = model.reduced()
    wn = float(red.natural_frequency[0])
    zeta = float(red.damping_ratio[0])
    Sy = float(red.mass_moment_y[0])
    a = float(red.aero.forcing[0])
    b = float(red.aero.damping[0, 0])
    eps = float(model.modes.gauge_strain[0, 0])
    om = 2 * np.pi * f_hz

    def rhs(t, s):
        q, qd = s
        ad = a_rad * om * np.cos(om * t)
        add = -a_rad * om * om * np.sin(om * t)
        return [qd, -2 * zeta * wn * qd - (wn * wn - ad * ad) * q - add * Sy
                + a * ad * abs(ad) + abs(ad) * b * qd]

    T = 1 / f_hz
    n = last * samples_per_period
    t_eval = (periods - last) * T + np.arange(n) * T / samples_per_period
    sol = solve_ivp(rhs, (0, periods * T), [0.0, 0.0], method="DOP853", rtol=1e-8, atol=1e-12,
                    t_eval=t_eval)
    X = np.fft.rfft(1e6 * eps * sol.y[0])
    return np.array([4 * abs(X[last * k]) / n for k in (1, 3)])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--subsample", type=int, default=24, help="baseline points (>= 20)")
    p.add_argument("--steps", type=int, default=fj.solve.DEFAULT_STEPS)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)

    model = fj.presets.schwab2019("air", "two-way")
    F, A = build_grid()
    f_j, a_j = jnp.asarray(F), jnp.asarray(np.deg2rad(A))
    run = flapjax_sweep(model, args.steps)

    t0 = time.perf_counter()
    jax.block_until_ready(run(f_j, a_j))
    first = time.perf_counter() - t0
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        h, status = jax.block_until_ready(run(f_j, a_j))
        times.append(time.perf_counter() - t0)
    warm = min(times)
    h = np.asarray(h)

    rng = np.random.default_rng(args.seed)
    idx = rng.choice(F.size, size=max(20, args.subsample), replace=False)
    t0 = time.perf_counter()
    base = np.stack([baseline_point(model, F[i], np.deg2rad(A[i])) for i in idx])
    base_s = (time.perf_counter() - t0) / idx.size
    rel = np.abs(h[idx] / base - 1)

    result = {
        "points": int(F.size),
        "steps_per_period": args.steps,
        "compile_s": first - warm,
        "flapjax_s_per_point": warm / F.size,
        "baseline_s_per_point": base_s,
        "speedup": base_s / (warm / F.size),
        "max_rel_diff": float(rel.max()),
        "baseline_points": int(idx.size),
        "all_ok": bool(np.all(np.asarray(status) == 0)),
        "paper_s_per_cycle": 0.075,
        "device": str(jax.devices()[0]),
    }
    if args.json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k:22s} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
