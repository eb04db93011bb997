"""Design outputs, objectives and constraints."""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import InputError
from ..kinematics import BodyRotation
from ..signal import harmonic_coefficients


def _per_point(ev, fn):
    return jnp.stack([fn(i) for i in range(len(ev.models))])


def _mass(ev):
    return _per_point(ev, lambda i: ev.wing.total_mass)


def _natural_frequency(ev, mode=1):
    return _per_point(ev, lambda i: ev.modes.natural_frequency[mode - 1] / (2 * jnp.pi))


def _frequency_ratio(ev, mode=1):
    return _per_point(ev, lambda i: ev.modes.natural_frequency[mode - 1] / (2 * jnp.pi)
                      * ev.models[i].kinematics.period)


def _harmonic(ev, sensor, order=1):
    return _per_point(ev, lambda i: ev.solutions[i].harmonics(sensor, (order,))[0])


def _peak_strain(ev, sensor):
    return _per_point(ev, lambda i: jnp.max(jnp.abs(ev.solutions[i].output(sensor))))


def _tip_deflection(ev):
    def pp(i):
        w = ev.solutions[i].output("tip")
        return jnp.max(w) - jnp.min(w)
    return _per_point(ev, pp)


_AXES = {"x": 0, "y": 1, "z": 2}


def _mean_force(ev, axis="z", frame="inertial"):
    key = {"inertial": "force", "wing": "force_wing", "body": "force_body"}.get(frame)
    if key is None:
        raise InputError(f"mean_force frame must be inertial, wing or body, got {frame!r}")
    if axis not in _AXES:
        raise InputError(f"mean_force axis must be x, y or z, got {axis!r}")

    def f(i):
        s = ev.series[i]
        if key not in s:
            raise InputError(f"mean_force frame {frame!r} needs a rotating body")
        return jnp.mean(s[key][:, _AXES[axis]])
    return _per_point(ev, f)


def _power(ev):
    r"""Mean power the drives supply, $\langle P_{aero} + P_{damp}\rangle$ [W]: the
    aerodynamic plus structural dissipation over a period (`loads`).

    On a body turning at an imposed constant rate (a flapping-wing rotor held at its rotation
    speed) this is the power of both drives, flapping and rotation; the rotation drive's share
    is $-\langle M\cdot\hat a\rangle\Omega$, zero for a free rotor turning at its passive
    speed, where it is the flapping motor's power of `002_...txt` eq. 5."""
    return _per_point(ev, lambda i: jnp.mean(ev.series[i]["aero_power"]
                                             + ev.series[i]["damping_power"]))


def _yaw(ev):

    def f(i):
        kin = ev.models[i].kinematics
        if not isinstance(kin, BodyRotation):
            raise InputError("yaw_moment needs a body rotation")
        return jnp.mean(ev.series[i]["moment"] @ (kin.axis / jnp.linalg.norm(kin.axis)))
    return _per_point(ev, f)


def _lift_per_power(ev, axis="z"):
    """Mean force along the inertial `axis` per mean drive power [N/W] (S_P of `002_...txt`
    eq. 5; see `power`)."""
    lift, power = _mean_force(ev, axis), _power(ev)
    return lift / power


def _peak_torque(ev):
    def f(i):
        s = ev.series[i]
        if "root_torque" not in s:
            raise InputError("peak_torque needs single-axis flapping")
        return jnp.max(jnp.abs(s["root_torque"]))
    return _per_point(ev, f)


def _feathering(ev, y, which):

    md = ev.modes
    if md.shape_dx is None:
        raise InputError("feathering needs modes with a chordwise slope (beam modes)")
    # the twist W_x of each mode at the station y [m]: linear interpolation between the
    # quadrature's spanwise points (the slope is constant across the chord in the beam model);
    # the points do not move with the design (same span and mesh), so take them concrete
    yu, idx = np.unique(np.round(ev.problem.quadrature_y, 12), return_index=True)
    if not (yu[0] <= y <= yu[-1]):
        raise InputError(f"feathering station y = {y:g} m is off the wing [{yu[0]:g}, "
                          f"{yu[-1]:g}] m")
    twist = jnp.stack([jnp.interp(y, jnp.asarray(yu), md.shape_dx[k, idx])
                       for k in range(md.count)])
    # the section's flapping angle includes its bending, W(0, y) / y (as `section_motion`,
    # 003_...txt sect. 4); W at x = 0 of each point's strip is W - x W_x
    w0 = md.shape - jnp.asarray(md.x) * md.shape_dx
    bend = jnp.stack([jnp.interp(y, jnp.asarray(yu), w0[k, idx]) for k in range(md.count)])

    def f(i):
        sol = ev.solutions[i]
        n = md.count
        feather = sol.z[:, :n] @ twist
        stroke, _, pitch = jax.vmap(ev.models[i].kinematics.stroke_angles)(sol.t)
        feather = pitch + feather
        flap = stroke + sol.z[:, :n] @ bend / y
        ct = harmonic_coefficients(feather, (1,))[0]
        cf = harmonic_coefficients(flap, (1,))[0]
        if which == "amplitude":
            return jnp.rad2deg(jnp.abs(ct))
        return jnp.rad2deg(jnp.angle(ct / cf))
    return _per_point(ev, f)


def _floquet(ev):
    return _per_point(ev, lambda i: jnp.max(jnp.abs(ev.solutions[i].multipliers)))


#: name -> (function(ev, **options), options it takes, unit, description)
OUTPUTS: dict[str, tuple[Callable, tuple[str, ...], str, str]] = {
    "mass": (_mass, (), "kg", "total wing mass"),
    "natural_frequency": (_natural_frequency, ("mode",), "Hz", "natural frequency of `mode`"),
    "frequency_ratio": (_frequency_ratio, ("mode",), "-",
                        "natural frequency of `mode` / flapping frequency"),
    "harmonic": (_harmonic, ("sensor", "order"), "microstrain (m for tip)",
                 "peak-to-peak harmonic `order` of `sensor`"),
    "peak_strain": (_peak_strain, ("sensor",), "microstrain", "max |strain| at `sensor`"),
    "tip_deflection": (_tip_deflection, (), "m", "peak-to-peak tip deflection"),
    "mean_force": (_mean_force, ("axis", "frame"), "N", "cycle-averaged aerodynamic force"),
    "power": (_power, (), "W", "cycle-averaged drive power (aerodynamic + damping)"),
    "yaw_moment": (lambda ev: _yaw(ev), (), "N m",
                   "mean aerodynamic moment about a body-rotation axis (0: passive rotor)"),
    "lift_per_power": (_lift_per_power, ("axis",), "N/W", "mean force / mean power"),
    "peak_torque": (_peak_torque, (), "N m", "peak root torque (single-axis flapping)"),
    "feathering_amplitude": (lambda ev, y: _feathering(ev, y, "amplitude"), ("y",), "deg",
                             "elastic feathering amplitude at span station y [m]"),
    "feathering_lead": (lambda ev, y: _feathering(ev, y, "lead"), ("y",), "deg",
                        "phase of the feathering ahead of the section's flapping at y [m]"),
    "floquet": (_floquet, (), "-", "largest Floquet multiplier modulus (< 1: stable)"),
}


def _output(name, options):
    if name not in OUTPUTS:
        raise InputError(f"unknown design output {name!r} (known: {', '.join(OUTPUTS)})")
    fn, allowed, _, _ = OUTPUTS[name]
    bad = set(options) - set(allowed)
    if bad:
        raise InputError(f"design output {name!r} takes no option {sorted(bad)[0]!r} "
                          f"(options: {', '.join(allowed) or 'none'})")
    return lambda ev: fn(ev, **options)


class Objective:
    """An output to `sense` = "minimize" or "maximize", averaged over the operating points.
    `output` is a name in `OUTPUTS` (with its `options`) or a function `ev -> array`."""

    def __init__(self, output, sense="minimize", **options):
        if sense not in ("minimize", "maximize"):
            raise InputError(f"objective sense must be minimize or maximize, got {sense!r}")
        self.name = output if isinstance(output, str) else getattr(output, "__name__", "custom")
        self.fn = _output(output, options) if isinstance(output, str) else output
        self.sense = sense
        self.options = options

    def value(self, ev):
        """The objective in its own units (mean over the operating points)."""
        return jnp.mean(self.fn(ev))

    def label(self):
        opts = ", ".join(f"{k}={v}" for k, v in self.options.items())
        return f"{self.sense} {self.name}" + (f" ({opts})" if opts else "")


class Constraint:
    """`lower <= output <= upper` at every operating point (either bound may be None)."""

    def __init__(self, output, lower=None, upper=None, **options):
        if lower is None and upper is None:
            raise InputError(f"constraint on {output!r} needs lower or upper")
        if lower is not None and upper is not None and lower >= upper:
            raise InputError(f"constraint on {output!r}: bounds reversed ({lower} >= {upper})")
        self.name = output if isinstance(output, str) else getattr(output, "__name__", "custom")
        self.fn = _output(output, options) if isinstance(output, str) else output
        self.lower, self.upper, self.options = lower, upper, options

    @property
    def bounds(self):
        return [b for b in (self.lower, self.upper) if b is not None]

    def violations(self, ev):
        """Normalised violations (> 0 violated) of each bound at each point."""
        return self.violations_of(self.fn(ev))

    def violations_of(self, value):
        v = jnp.atleast_1d(value)
        g = []
        if self.lower is not None:
            g.append((self.lower - v) / max(abs(self.lower), 1e-30))
        if self.upper is not None:
            g.append((v - self.upper) / max(abs(self.upper), 1e-30))
        return jnp.concatenate(g)

    def label(self):
        opts = ", ".join(f"{k}={v}" for k, v in self.options.items())
        lo = "" if self.lower is None else f"{self.lower:g} <= "
        hi = "" if self.upper is None else f" <= {self.upper:g}"
        return f"{lo}{self.name}{hi}" + (f" ({opts})" if opts else "")
