"""The sign width of eq. 1.9 (`aero.sign_width`, issue 17 item 4): its effect on the published
quasi-steady numbers and on the convergence of the periodic solve.

Eq. 1.9 (`004_...txt`) keeps $|F'| = 0.39\\,\\tfrac12\\rho cU^2$ at $\\alpha = 0$ ($C_D(0)$ of
eq. 1.11), so the normal force jumps where a strip's normal velocity changes sign; `sign_width`
$w$ replaces $\\mathrm{sgn}(v_z)$ by $\\tanh(v_z/w)$. For each width: the resonant wing model 2
(`003_...txt`) mean thrust F_X at 60 Hz and 70 Hz (the thrust peak of docs/validation.md), the
flapping rotor DW-A (`002_...txt`) mean lift and rotor drag at 4 rev/s (C_l, C_d scale the same,
P_f with them), and at 8 rev/s (beyond the 6 rev/s where eq. 1.9 as
printed does not converge); each with its solve status and Newton steps. Prints one JSON object.

    python validation/sign_width.py [--widths 0 0.02 0.05 0.1]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

import flapjax as fj
from flapjax.config import build_model
from flapjax.config.published import pan2024_config, resonant_wing_config
from flapjax.loads import loads


def cases():
    """name -> (config, which mean force component(s) to report)."""
    out = {}
    for f in (60.0, 70.0):
        cfg = resonant_wing_config(2)
        cfg["kinematics"] = {**cfg["kinematics"], "frequency_hz": f}
        out[f"resonant wing model 2, {f:g} Hz: mean F_X [N]"] = (cfg, "thrust")
    cfg = pan2024_config()
    out["rotor DW-A, 4 rev/s: mean lift [N]"] = (cfg, "lift")
    fast = pan2024_config()
    fast["kinematics"] = {**fast["kinematics"], "rotation_hz": 8.0}
    out["rotor DW-A, 8 rev/s: mean lift [N]"] = (fast, "lift")
    return out


def solve(cfg, what):
    sol = fj.steady_state(build_model(cfg), throw=False)
    L = loads(sol)
    row = {"status": int(sol.status), "newton_steps": int(sol.newton_steps),
           "residual": float(sol.residual)}
    if what == "thrust":
        row["value"] = float(L["mean"]["force"][0])
    else:
        row["value"] = float(L["mean"]["force"][2])
        row["rotor_drag"] = float(np.mean(L["rotor_drag"]))
    return row


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--widths", type=float, nargs="+", default=[0.0, 0.02, 0.05, 0.1])
    a = p.parse_args()
    out = {}
    for name, (cfg0, what) in cases().items():
        row = {}
        for w in a.widths:
            cfg = {**cfg0, "aero": {**cfg0["aero"], "sign_width": w}}
            row[f"{w:g}"] = solve(cfg, what)
        ref = row[f"{a.widths[0]:g}"]["value"]
        for v in row.values():
            v["ratio"] = v["value"] / ref
        out[name] = row
        print(json.dumps({name: row}), flush=True)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
