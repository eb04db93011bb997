"""What the resonant plate wing's quasi-steady model misses at its thrust peak (issue 12): an
experiment that turns each strip's flow and force by the finite angle of its chord line.

flapjax's strip kinematics are small-rotation (`flapjax.aero.strip_state`): a strip whose chord
line has the slope s = W_x sees the normal velocity v_z - s v_x and keeps its chordwise
velocity v_x, and its force acts along (-s, 0, 1). The resonant wing of `003_...txt` flaps
broadside (v_x = 0), so its feathering never changes the angle of attack (90 deg) and at its
thrust peak the chord line reaches a slope of 2.1 (65 deg). Here, for the experiment only, the
relative velocity is resolved on the turned chord line, (v_x + s v_n, v_n - s v_x)/sqrt(1 + s^2)
with v_n = v_z + W_ref', the pitch rate is s'/(1 + s^2), and the pressure's wing-frame normal
component is p / sqrt(1 + s^2) (so the thrust is p sin(theta)). The structure stays linear: a
chord line at 65 deg then stretches by 1/cos 65 deg = 2.3x, which is the model's other limit.

Measured (README "Plate wings", issue 12 note): the orbits become stable from 50 to 70 Hz,
the thrust peaks at 16.9 gf at 60 Hz (35.9 gf measured), the feathering at 50 % span is 67.8
deg (half range) leading by 126 deg (58.2 deg, 95 deg in the paper).

    python validation/resonant_finite_rotation.py [--freqs 40,50,55,60,65,70] [--steps N]

Not part of the test suite (one plate build and a periodic solve per frequency, minutes).
"""

from __future__ import annotations

import argparse
import dataclasses

import jax.numpy as jnp
import numpy as np

import flapjax as fj
import flapjax.aero as aero
from flapjax.config.build import build_kinematics
from flapjax.config.published import resonant_wing_config
from flapjax.loads import section_angles, section_fundamentals
from flapjax.outputs import OUTPUTS
from flapjax.presets import resonant_wing_model2

GF = 9.80665e-3
Y50 = 0.030 + 0.5 * 0.110  # 50 % of the 110 mm semi-span from the 30 mm arm


def finite_rotation():
    """Patch strip kinematics and pressure direction of two-way QuasiSteady (experiment)."""
    small_angle = aero.strip_state
    pressure = aero.QuasiSteady.pressure

    def strip_state(modes, motion, q, qdot, two_way):
        s0 = small_angle(modes, motion, q, qdot, False)
        if not two_way:
            return s0
        dx = modes.slope()
        s, sd = q @ dx, qdot @ dx
        c = 1.0 / jnp.sqrt(1.0 + s**2)
        vn = s0.vz + qdot @ modes.reference_shape()
        vx, vz = (s0.vx + s * vn) * c, (vn - s * s0.vx) * c
        return dataclasses.replace(
            s0, vx=vx, vz=vz, speed=jnp.sqrt(vx**2 + vz**2),
            alpha=jnp.arctan2(jnp.abs(vz), jnp.abs(vx)), pitch_rate=s0.pitch_rate - sd * c**2)

    def turned_pressure(self, modes, motion, q, qdot, xa=None):
        p = pressure(self, modes, motion, q, qdot, xa)
        if self.coupling != "two-way":
            return p
        return p / jnp.sqrt(1.0 + (q @ modes.slope()) ** 2)

    aero.strip_state = strip_state
    aero.QuasiSteady.pressure = turned_pressure
    # per point (through the two patched functions), not the folded strips of `prepare`
    prepare = aero.QuasiSteady.prepare
    aero.QuasiSteady.prepare = lambda self, modes, kin: dataclasses.replace(
        prepare(self, modes, kin), strips=None)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--freqs", default="40,50,55,60,65,70")
    p.add_argument("--steps", type=int, default=None)
    args = p.parse_args(argv)
    finite_rotation()
    model = resonant_wing_model2()
    k = resonant_wing_config(2, "plate")["kinematics"]
    kw = {} if args.steps is None else {"steps_per_period": args.steps}
    print("f [Hz] status max|mu| thrust[gf] flap[deg] feathering[deg](half range, "
          "fundamental) lead[deg]")
    for f in (float(x) for x in args.freqs.split(",")):
        m = dataclasses.replace(model, kinematics=build_kinematics(dict(k, frequency_hz=f)))
        sol = fj.steady_state(m, throw=False, **kw)
        flap, feat = (np.asarray(a) for a in section_angles(m, sol.t, sol.z, Y50))
        _, fund, lead = section_fundamentals(flap, feat)
        print(f"{f:5.1f} {int(sol.status)} {float(sol.floquet_max_abs):.3f} "
              f"{float(OUTPUTS['thrust'](sol)) / GF:7.2f} {np.degrees(np.ptp(flap)) / 2:5.1f} "
              f"{np.degrees(np.ptp(feat)) / 2:5.1f} {float(fund):5.1f} {float(lead):6.1f}",
              flush=True)


if __name__ == "__main__":
    main()
