"""Cycle-averaged lift coefficient of the dragonfly-like rotor wing (`002_...txt`), flexible and
rigid, at a few rotor speeds: the numbers quoted in docs/validation.md ("Flapping rotor").

    python examples/rotor_coefficients.py      # about 2 minutes on 2 cores
"""

import time

import equinox as eqx
import numpy as np

import flapjax as fj
from flapjax.config import build_model, build_wing
from flapjax.kinematics import flapping_rotor
from flapjax.loads import loads, rotor_coefficients
from flapjax.presets import PRESETS

cfg = PRESETS["pan2024_dw_a-beam"]()
cfg["aero"] = {"model": "quasi-steady", "density": 1.22}
cfg["modes"].update(count=2, elements=16)
flexible, wing = build_model(cfg), build_wing(cfg)
area = float(np.sum(np.asarray(flexible.modes.area)))
rigid = eqx.tree_at(lambda m: m.modes.natural_frequency, flexible,
                    flexible.modes.natural_frequency * 30)
t0 = time.time()
for label, model, steps in (("flexible", flexible, 240), ("rigid", rigid, 1200)):
    for n in (1.0, 3.0, 4.0):
        kin = flapping_rotor(10.0, np.deg2rad(60), 2 * np.pi * n)
        sol = fj.steady_state(eqx.tree_at(lambda m: m.kinematics, model, kin), throw=False,
                              steps_per_period=steps)
        mean = loads(sol, wing=wing)["mean"]
        c = rotor_coefficients(mean["force"][2], 0.0, density=1.22, area=area, frequency=10.0,
                               stroke_amplitude=np.deg2rad(60), radius=0.16)
        print(f"{label:8s} n = {n:.0f} rev/s: lift {mean['force'][2]:.4f} N, C_l {c['C_l']:.3f}, "
              f"mean yaw torque {mean['moment'][2]:+.2e} N m ({time.time() - t0:.0f} s)")
