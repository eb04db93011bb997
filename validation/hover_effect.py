"""The new aerodynamic terms on the published hover cases (issue 17): how much they change.

- Resonant wing model 2 (`003_...txt`, quasi-steady): mean thrust at `--frequency` Hz.
- Flapping rotor DW-A (`002_...txt`, quasi-steady, at the preset's rotation rate): mean lift,
  hence C_l (the normalisation is the same).
- The paper wing (`000_...txt` Table 3) uses normal drag, which has none of the new terms: its
  Table 3 values do not change.

Each with: the published model (the config's default `sign_width` 0.05 m/s); the same with
eq. 1.9 as printed (`sign_width` 0); + "suction" (attached-flow blend and suction); + suction
and circulation lag (the lag acts on the attached flow only: without "suction" it has nothing
to act on and is refused); + both and the separation delay (`separation_lag`). Prints one
JSON object.

    python validation/hover_effect.py [--frequency 60]
"""

from __future__ import annotations

import argparse
import json

import flapjax as fj
from flapjax.config import build_model
from flapjax.config.published import pan2024_config, resonant_wing_config
from flapjax.loads import loads

BASE = ["translational", "rotational", "added-mass"]
VARIANTS = {"published": {}, "eq. 1.9 as printed (sign_width 0)": {"sign_width": 0.0},
            "suction": {"terms": BASE + ["suction"]},
            "suction + lag": {"terms": BASE + ["suction"], "circulation_lag": True},
            "suction + lag + separation lag": {"terms": BASE + ["suction"],
                                               "circulation_lag": True,
                                               "separation_lag": True}}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--frequency", type=float, default=60.0)
    a = p.parse_args()
    out = {}
    for case, cfg0 in (("resonant wing model 2: mean thrust F_X [N]", resonant_wing_config(2)),
                       ("flapping rotor DW-A: mean lift F_Z [N]", pan2024_config())):
        row = {}
        for name, extra in VARIANTS.items():
            cfg = {**cfg0, "aero": {**cfg0["aero"], **extra}}
            if case.startswith("resonant"):
                cfg["kinematics"] = {**cfg["kinematics"], "frequency_hz": a.frequency}
            sol = fj.steady_state(build_model(cfg), throw=False)
            m = loads(sol)["mean"]["force"]
            row[name] = {"value": float(m[0] if case.startswith("resonant") else m[2]),
                         "status": int(sol.status)}
        ref = row["published"]["value"]
        for v in row.values():
            v["ratio"] = v["value"] / ref
        out[case] = row
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
