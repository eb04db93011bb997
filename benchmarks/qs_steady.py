"""Cost of circulation lag in the periodic solve, and flapjax against the UVLM per case
(issue 17).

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

    python benchmarks/qs_steady.py [--repeats 3] [--uvlm] [--json]
"""

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import jax

import flapjax as fj
from flapjax.config import build_model
from flapjax.presets import PRESETS

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "validation"))
sys.path.insert(0, str(ROOT / "validation" / "uvlm"))

from plate import plate_config  # noqa: E402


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


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--uvlm", action="store_true")
    p.add_argument("--json", action="store_true")
    a = p.parse_args()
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
