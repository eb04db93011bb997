"""A straightforward numpy/scipy implementation of the two-way quasi-steady resonant wing
(`resonant_wing_model2`: plate modes, sinusoidal flapping about the root axis), the baseline
of `qs_steady.py --part speed` (issue 14) and an independent check of flapjax's vector field
(`tests/test_qs_numpy_reference.py`).

Written from the equations, not from flapjax's code; only the model's data are taken from a
built flapjax model (`data_of`): the mode shapes at the quadrature points, their mass tensors,
frequencies and damping ratios, and the settings.

- Flapping alpha(t) = A sin(2 pi f t) about the wing-frame x axis: Omega = (alpha', 0, 0),
  no origin motion.
- Modal equation (plate modes phi_k = (U_k, V_k, W_k), mass-normalised; flapjax `model.py`
  docstring, derived there): q'' + 2 zeta w q' + w^2 q + [G(Omega') + C(Omega)] q
  + 2 G(Omega) q' = -F + Q. For Omega = (W_x, 0, 0) the tensors reduce by hand to
  G_kj(w) = w_x (B_kj,zy - B_kj,yz), C_kj = W_x^2 (B_kj,xx - delta_kj), and the rigid load
  F_k = int phi_k . (Omega' x r0 + Omega x (Omega x r0)) dm = W_x' S_k,zy - W_x^2 S_k,yy with
  r0 = (x, y, 0) and S_k,ia = int phi_k,i r_a dm.
- Strip theory per quadrature point (`004_...txt` eqs. 1.8-1.14): the normal velocity of the
  chord line at x = 0, v_z = W_x y + qdot . W_ref, the chordwise one v_x = 0 (no rotation
  about z), the pitch rate -qdot . W_,x; U = |v|, alpha = atan2(|v_z|, |v_x|);
  translational F = -tanh(v_z / w) rho c U^2 sqrt(C_L^2 + C_D^2) / 2 (Dickinson's fits) at
  x_le - (0.82 alpha / pi + 0.05) c; rotational F = -pi (0.75 - x_le / c) rho U c^2 omega_y
  at the quarter chord; added mass F = -rho pi c^2 a_mid / 4 (rigid a_mid = W_x' y) at
  mid-chord, its elastic part as the added-mass matrix on the left.
- Each force spread as the linear pressure with its centre of pressure as centroid,
  p = F / c [1 + 12 (x_cp - x_m)(x - x_m) / c^2], projected: Q_k = sum_j a_j W_kj p_j.

`periodic_orbit` integrates from rest with `scipy.integrate.solve_ivp` (DOP853) period after
period until the state repeats.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp


def data_of(model) -> dict:
    """The numbers of a built flapjax `FlappingWing` this implementation needs (numpy)."""
    md, kin, aero = model.modes, model.kinematics, model.aero
    names = [type(t).__name__ for t in aero.terms]
    if names != ["Translational", "Rotational", "AddedMass"] or aero.terms[0].attached:
        raise ValueError(f"terms {names}: this reference has the default three only")
    if type(kin).__name__ != "Sinusoidal" or float(kin.flight_speed) != 0.0:
        raise ValueError("this reference has hovering sinusoidal flapping only")
    if aero.coupling != "two-way" or model.gravity is not None:
        raise ValueError("this reference is the two-way model without gravity")
    a = lambda v: np.asarray(v, dtype=float)  # noqa: E731
    shape = a(md.shape)
    load = shape if aero.load_shape == "surface" else a(md.reference_shape()) + a(md.x) * a(
        md.slope())
    n = shape.shape[0]
    S = np.zeros((n, 3, 3))  # S[k, i, a]: component i of phi_k, moment a in (1, x, y)
    S[:, 2, :] = np.stack([a(md.mass_moment_0), a(md.mass_moment_x), a(md.mass_moment_y)], -1)
    B = np.zeros((n, n, 3, 3))
    if md.mass_coupling is not None:
        S[:, :2, :] = a(md.inplane_moment)
        B = a(md.mass_coupling)
    else:
        B[:, :, 2, 2] = np.eye(n)
    return dict(
        x=a(md.x), y=a(md.y), area=a(md.area), chord=a(md.chord), le=a(md.leading_edge),
        load=load, w_ref=a(md.reference_shape()), w_x=a(md.slope()), S=S, B=B,
        omega=a(md.natural_frequency), zeta=a(md.damping_ratio), rho=float(aero.density),
        sign_width=float(aero.terms[0].sign_width), frequency=float(kin.frequency),
        amplitude=float(kin.amplitude))


class QuasiSteadyWing:
    """The vector field dz/dt of the two-way quasi-steady wing, z = (q, qdot)."""

    def __init__(self, d: dict):
        self.d = d
        c, le = d["chord"], d["le"]
        xm = le - c / 2
        w_mid = d["w_ref"] + xm * d["w_x"]
        # added-mass matrix rho int (pi/4) c^2 W_mid_j W_mid_k dy (dy = area / chord)
        added = d["rho"] * (w_mid * (np.pi / 4 * c**2 * d["area"] / c)) @ w_mid.T
        self.mass_inverse = np.linalg.inv(np.eye(len(d["omega"])) + added)
        self.xm = xm
        B = d["B"]
        self.G_unit = B[:, :, 2, 1] - B[:, :, 1, 2]  # G(w) / w_x
        self.C_unit = B[:, :, 0, 0] - np.eye(len(d["omega"]))  # C(Omega) / W_x^2
        self.evaluations = 0

    def flap(self, t):
        w = 2 * np.pi * self.d["frequency"]
        A = self.d["amplitude"]
        return A * w * np.cos(w * t), -A * w * w * np.sin(w * t)

    def force(self, t, q, qdot):
        d = self.d
        rate, accel = self.flap(t)
        c, le, y, x = d["chord"], d["le"], d["y"], d["x"]
        vz = rate * y + qdot @ d["w_ref"]
        pitch = -(qdot @ d["w_x"])
        speed = np.abs(vz)
        alpha = np.arctan2(np.abs(vz), 0.0)
        a_deg = np.rad2deg(alpha)
        cl = 0.225 + 1.58 * np.sin(np.deg2rad(2.13 * a_deg - 7.2))
        cd = 1.92 - 1.55 * np.cos(np.deg2rad(2.04 * a_deg - 9.82))
        sign = np.tanh(vz / d["sign_width"]) if d["sign_width"] > 0 else np.sign(vz)
        f_tr = -sign * 0.5 * d["rho"] * c * speed**2 * np.sqrt(cl**2 + cd**2)
        x_tr = le - (0.82 * alpha / np.pi + 0.05) * c
        f_rot = -np.pi * (0.75 - le / c) * d["rho"] * speed * c**2 * pitch
        x_rot = le - 0.25 * c
        f_am = -d["rho"] * np.pi / 4 * c**2 * (accel * y)
        p = np.zeros_like(x)
        for f, xcp in ((f_tr, x_tr), (f_rot, x_rot), (f_am, self.xm)):
            p += f / c * (1.0 + 12.0 * (xcp - self.xm) * (x - self.xm) / c**2)
        return d["load"] @ (d["area"] * p)

    def __call__(self, t, z):
        self.evaluations += 1
        d = self.d
        n = len(d["omega"])
        q, qdot = z[:n], z[n:]
        rate, accel = self.flap(t)
        S = d["S"]
        rigid = accel * S[:, 2, 2] - rate**2 * S[:, 1, 2]
        lhs = (2 * d["zeta"] * d["omega"] * qdot + d["omega"] ** 2 * q
               + (accel * self.G_unit + rate**2 * self.C_unit) @ q
               + 2 * rate * self.G_unit @ qdot)
        acc = self.mass_inverse @ (-lhs - rigid + self.force(t, q, qdot))
        return np.concatenate([qdot, acc])


def periodic_orbit(d: dict, *, tol=1e-7, rtol=1e-10, max_periods=2000, samples=128):
    """Integrate from rest until |z(kT) - z((k-1)T)| <= tol |z(kT)|. Returns a dict: the
    orbit's state at `samples` phases of the last period (samples, 2n), the periods
    integrated, the right-hand-side evaluations, the wall time [s] and the defect."""
    f = QuasiSteadyWing(d)
    T = 1.0 / d["frequency"]
    z = np.zeros(2 * len(d["omega"]))
    t0 = time.perf_counter()
    for k in range(1, max_periods + 1):
        sol = solve_ivp(f, (0.0, T), z, method="DOP853", rtol=rtol, atol=1e-14 + rtol * 1e-6,
                        dense_output=False)
        zT = sol.y[:, -1]
        defect = np.linalg.norm(zT - z) / (np.linalg.norm(zT) + 1e-300)
        z, periods = zT, k
        if defect <= tol:
            break
    wall = time.perf_counter() - t0
    ts = T * np.arange(samples) / samples
    last = solve_ivp(f, (0.0, T), z, method="DOP853", rtol=rtol, atol=1e-14 + rtol * 1e-6,
                     t_eval=ts)
    return dict(z=last.y.T, periods=periods, evaluations=f.evaluations, s=wall, defect=defect,
                converged=bool(defect <= tol))
