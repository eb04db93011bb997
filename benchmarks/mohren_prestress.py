"""Stress stiffening of the Mohren plate (issue 12): the left-right strain difference at f_f.

Measures what the rigid-body inertial membrane prestress (`flapjax.modes.prestress`) adds to the
plate model of `mohren2015_config("constant", axis, structure="plate")` (exact kinematics), for
the thesis axes X and Y at 3 rev/s, against Table 5.1 of `004_d85614fd45cd03be.txt` (FE:
7.30e-6 about X, 4.85e-6 about Y). Nothing is tuned: the plate, its modes, the measured
frequencies and the damping are the preset's.

Solutions (all periodic, by harmonic balance, `prestress.periodic_linear`):

- `linear`: the preset's modal equation (flapjax.model) as it is;
- `prestressed`: plus sum_c s_c(t) K_G^c q on the stiffness side (exact for the linear
  time-periodic system);
- `first_order`: q0 + q1 with q1 the linear response to -sum_c s_c(t) K_G^c q0(t).

Also the centrifugal stiffening of the first bending mode at 10 Hz / 15 deg (no body rotation)
against the Rayleigh-quotient Southwell coefficient of a uniform cantilever strip at the same
root offset (derivation in `flapjax/modes/prestress.py`).

Usage: python benchmarks/mohren_prestress.py [--json] [--harmonics H]
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from flapjax.config import build_model
from flapjax.config.build import build_wing
from flapjax.config.published import mohren2015_config
from flapjax.modes.prestress import (
    Prestress,
    PrestressedSystem,
    align_signs,
    coefficients,
    periodic_linear,
    plate_prestress,
)

jax.config.update("jax_enable_x64", True)

TABLE_5_1_FE = {"x": 7.30e-6, "y": 4.85e-6}


def _diff(model, freq, Z, f_f):
    """One-sided amplitudes of the left-right strain difference at f_f, 2 f_f, 3 f_f."""
    md = model.modes
    n = md.count
    g = np.asarray(md.gauge_strain[md.gauge_index("left")] - md.gauge_strain[md.gauge_index(
        "right")])
    D = Z[:, :n] @ g
    out = {}
    for k in (1, 2, 3):
        i = int(np.argmin(np.abs(freq - k * f_f)))
        out[f"{k}f"] = float(2 * abs(D[i]))
        out[f"{k}f_complex"] = [float(2 * D[i].real), float(2 * D[i].imag)]
    return out


def _series(freq, Z):
    """q(t) from its harmonics (callable, traced)."""
    w = jnp.asarray(2 * np.pi * freq)
    Zq = jnp.asarray(Z)

    def q(t):
        return jnp.real(jnp.exp(1j * w * t) @ Zq)
    return q


@functools.lru_cache(maxsize=1)
def _prestress() -> Prestress:
    """The preset plate's prestress (the same plate for every axis, frame and frequency)."""
    cfg = mohren2015_config("constant", "x", structure="plate")
    m = cfg["modes"]
    return plate_prestress(build_wing(cfg), m["count"], elements=m["elements"],
                           chord_elements=m["chord_elements"], select=m["select"])


def axis_case(axis, harmonics, rate_sign=1.0, fe_frequencies=False, frame="inertial"):
    cfg = mohren2015_config("constant", axis, frame=frame, structure="plate")
    if fe_frequencies:  # the plate FE's own frequencies (13.5, 69.1 Hz), as a FE run has them
        cfg["modes"].pop("natural_frequency_hz")
    cfg["kinematics"]["body_rotation"]["rate_hz"] *= rate_sign
    model = build_model(cfg)
    P = align_signs(_prestress(), model.modes)
    rs = model.reduced()
    f_f = float(cfg["kinematics"]["frequency_hz"])
    n = model.modes.count
    # constant rotation, exact kinematics: the wing-axis rates depend on alpha(t) only, so the
    # modal equation repeats every flapping period 1/f_f (checked here), not only every 1 s
    T = 1.0 / f_f
    check = jax.vmap(lambda t, z: rs.vector_field(t + T, z) - rs.vector_field(t, z))
    tz = jnp.asarray(np.random.default_rng(0).uniform(0, 1, 5))
    zz = jnp.asarray(np.random.default_rng(1).normal(size=(5, 2 * n)))
    ref = jax.vmap(rs.vector_field)(tz, zz)
    if float(jnp.max(jnp.abs(check(tz, zz)))) > 1e-9 * float(jnp.max(jnp.abs(ref))):
        raise RuntimeError("the modal equation is not 1/f_f-periodic")
    res = {}
    lin = PrestressedSystem(rs, P.modal, 0.0)
    freq, Z0 = periodic_linear(lin.vector_field, 2 * n, T, harmonics)
    res["linear"] = _diff(model, freq, Z0, f_f)
    full = PrestressedSystem(rs, P.modal, 1.0)
    _, Z = periodic_linear(full.vector_field, 2 * n, T, harmonics)
    res["prestressed"] = _diff(model, freq, Z, f_f)
    q0 = _series(freq, Z0[:, :n])

    def forcing(t):
        mo = rs.kinematics.motion(t)
        s = coefficients(mo.omega, mo.omega_dot, mo.acceleration)
        return -jnp.einsum("c,cnm,m->n", s, P.modal, q0(t))

    # q1: the linear (homogeneous) system driven by the prestress forcing of q0 only
    pert = PrestressedSystem(rs, P.modal, 0.0, forcing)
    _, Zb = periodic_linear(lambda t, z: pert.vector_field(t, z) - lin.vector_field(t, 0 * z),
                            2 * n, T, harmonics)
    res["first_order"] = _diff(model, freq, Z0 + Zb, f_f)
    res["modes"] = list(model.modes.character)
    return res, P, model


def southwell(P: Prestress, model, cfg):
    """First bending mode: Delta(omega^2) per unit mean-square flapping rate, from K_G
    (tension) and from the linear model's softening, against the strip's Rayleigh quotient."""
    # s6 = -(Omega_x^2 + Omega_z^2): flapping about x alone gives s6 = -alpha'^2
    K_plate = -float(P.modal[5, 0, 0])
    B = np.asarray(model.modes.mass_coupling)[0, 0]  # (3, 3): softening -(|W|^2 ...) term
    soft = float(B[0, 0]) - 1.0  # C_00 = Omega_x^2 B_xx - |Omega|^2 for Omega = (a', 0, 0)
    # uniform cantilever strip, first mode (closed form), tension rho t a'^2 (Rt^2 - y^2) / 2
    w = cfg["wing"]
    L, R0 = w["span"], w.get("root_offset", 0.0)
    bl = 1.8751040687119611
    sig = (np.cosh(bl) + np.cos(bl)) / (np.sinh(bl) + np.sin(bl))
    xi = np.linspace(0.0, 1.0, 20001)
    phi = np.cosh(bl * xi) - np.cos(bl * xi) - sig * (np.sinh(bl * xi) - np.sin(bl * xi))
    dphi = np.gradient(phi, xi) / L
    y = R0 + L * xi
    Rt = R0 + L
    K_beam = np.trapezoid((Rt**2 - y**2) / 2 * dphi**2, y) / np.trapezoid(phi**2, y)
    bl0 = np.trapezoid((L**2 - (L * xi)**2) / 2 * dphi**2, y) / np.trapezoid(phi**2, y)
    A = np.deg2rad(cfg["kinematics"]["amplitude_deg"])
    wf = 2 * np.pi * cfg["kinematics"]["frequency_hz"]
    ms = (A * wf) ** 2 / 2  # mean-square flapping rate
    out = {"K_plate": K_plate, "K_beam_rayleigh": float(K_beam), "K_beam_no_offset": float(bl0),
           "softening_coefficient": soft, "mean_square_rate": ms}
    for name, w0 in (("fe", float(P.frequency[0])),
                     ("measured", float(model.modes.natural_frequency[0]))):
        f0 = w0 / (2 * np.pi)
        f = np.sqrt(w0**2 + (K_plate + soft) * ms) / (2 * np.pi)
        out[f"f0_{name}_hz"], out[f"df_{name}_hz"] = f0, f - f0
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--fe-frequencies", action="store_true",
                    help="keep the plate FE's frequencies instead of the measured 22.5, 122.5 Hz")
    ap.add_argument("--frame", default="inertial", choices=("inertial", "wing"),
                    help="'wing': the thesis' eq. 3.20 approximation (body rate fixed in wing "
                    "axes), for comparison")
    ap.add_argument("--harmonics", type=int, default=16,
                    help="harmonics of f_f kept (default 16: up to 160 Hz)")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    out = {"table_5_1_fe": TABLE_5_1_FE, "harmonics": a.harmonics,
           "frequencies": "fe" if a.fe_frequencies else "measured", "frame": a.frame}
    for axis in ("x", "y"):
        kw = dict(fe_frequencies=a.fe_frequencies, frame=a.frame)
        res, P, model = axis_case(axis, a.harmonics, **kw)
        back, _, _ = axis_case(axis, a.harmonics, -1.0, **kw)
        res["prestressed_reversed"] = back["prestressed"]
        out[axis] = res
        if axis == "x":
            out["southwell"] = southwell(P, model, mohren2015_config("constant", "x",
                                                                     structure="plate"))
    out["wall_s"] = time.perf_counter() - t0
    if a.json:
        json.dump(out, sys.stdout, indent=1)
        print()
    else:
        for axis in ("x", "y"):
            print(f"axis {axis.upper()} (Table 5.1 FE {TABLE_5_1_FE[axis]:.3g}):")
            for k in ("linear", "prestressed", "first_order"):
                r = out[axis][k]
                print(f"  {k:12s} f_f {r['1f']:.3e}  2f_f {r['2f']:.3e}  3f_f {r['3f']:.3e}")
        print("southwell:", out["southwell"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
