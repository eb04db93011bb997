r"""Design optimisation of the wing's stiffness and mass distribution by gradient descent.

The question behind the source documents, "how stiff should the wing be, and where?"
(`002_...txt`: stiffness falling towards the tip; `003_...txt`: tune rod and plate to resonate
near the drive frequency; `000_...txt`: keep the first mode away from the 3rd harmonic), posed
as a constrained optimisation over a few spanwise design variables and solved with optax.

**Pieces.**

- A *parametrisation* (`Spanwise`) maps design variables to the `Wing`: the plate thickness,
  or a layer's thickness or width, at control stations (fractions of the span), linear in
  between (as every per-station value of `Wing`); two stations (0 and 1) make a linear taper,
  one value (`stations=None`) a uniform scale. Each variable lives in [lower, upper] through
  $v = l + (u - l)\,\sigma(\xi)$ of an unconstrained $\xi$ (the optimiser works on $\xi$).
  The mass follows from geometry and density (a wing given by its `mass` is converted to the
  equivalent density once), so stiffer costs mass.
- A `DesignProblem` rebuilds the modes (beam finite elements, `[modes] source = "beam"`) and the
  `FlappingWing` at each design, for one or several *operating points* (flapping frequency
  and amplitude); the periodic responses come from `steady_state` (its Newton fixed point is
  differentiated through the final linearised pass, exact at convergence).
- *Outputs* (`OUTPUTS`) are pure functions of an `Evaluation` (wing, modes, models and their
  steady states): mass, natural frequency, frequency ratio, strain harmonic, peak strain, tip
  deflection, mean force, power, lift per power, peak root torque, feathering amplitude and
  lead at a station, Floquet multiplier. Each returns one value per operating point.
- An `Objective` (an output to minimise or maximise, averaged over the operating points: a
  robust objective) and `Constraint`\ s (an output between bounds at every operating point).
- `optimize` minimises the augmented Lagrangian (Powell-Hestenes-Rockafellar)
  $L = J/|J_0| + \sum_i [\max(0, \lambda_i + \mu g_i)^2 - \lambda_i^2]/(2\mu)$ with
  normalised constraint violations $g_i$ (e.g. $(f_{min} - f)/f_{min}$), updating the
  multipliers $\lambda_i \leftarrow \max(0, \lambda_i + \mu g_i)$ every `inner` steps and
  doubling $\mu$ when the worst violation has not fallen to a quarter since the last update.
  With `multiplier_updates=False` it is a plain quadratic penalty.

**Units.** SI inside (m, kg, N, W); natural frequencies in Hz and angles in degrees at the edges
(outputs named `*_hz`, `*_deg`), strain in microstrain.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
import tomllib
from collections.abc import Callable
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from ._checks import ConfigError

__all__ = [
    "Spanwise", "DesignProblem", "Evaluation", "Objective", "Constraint", "DesignResult",
    "optimize", "OUTPUTS", "load_design",
]


# ---- parametrisation -------------------------------------------------------------------------
_WING_TARGETS = ("thickness", "youngs_modulus", "chord")
_LAYER_TARGETS = ("thickness", "width")


def _floats(x) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in np.atleast_1d(np.asarray(x, dtype=float)))
    except (TypeError, ValueError):
        raise ConfigError(f"design bounds must be numbers, got {x!r}") from None


class Spanwise(eqx.Module):
    """Design variables: a spanwise distribution of one section property.

    - `target`: `"thickness"` (plate), `"youngs_modulus"`, or `"layers.NAME.thickness"` /
      `"layers.NAME.width"` (a leading-edge beam, rod or patch) [SI units].
    - `stations`: control stations (fractions of the span, increasing, 0 first and 1 last), or
      None for one uniform value.
    - `lower`, `upper`: bounds [SI], a number or one per station.
    """

    target: str = eqx.field(static=True)
    stations: tuple[float, ...] | None = eqx.field(static=True)
    lower: tuple[float, ...] = eqx.field(static=True, converter=_floats)
    upper: tuple[float, ...] = eqx.field(static=True, converter=_floats)

    def __check_init__(self):
        parts = self.target.split(".")
        ok = (len(parts) == 1 and parts[0] in _WING_TARGETS) or (
            len(parts) == 3 and parts[0] == "layers" and parts[2] in _LAYER_TARGETS)
        if not ok:
            raise ConfigError(
                f"design variable {self.target!r} is not known (use one of "
                f"{', '.join(_WING_TARGETS)}, or layers.NAME.thickness / layers.NAME.width)")
        if self.stations is not None:
            s = np.asarray(self.stations, dtype=float)
            if s.size < 2 or s[0] != 0.0 or s[-1] != 1.0 or np.any(np.diff(s) <= 0):
                raise ConfigError(f"design.stations must increase from 0 to 1, got {s.tolist()}")
        n = self.size
        for name in ("lower", "upper"):
            v = np.asarray(getattr(self, name))
            if v.size not in (1, n) or not np.all(np.isfinite(v)) or np.any(v <= 0):
                raise ConfigError(f"design.{name} must be positive, one value or one per "
                                  f"station ({n}), got {v.tolist()}")
        lo, hi = self.bounds()
        if np.any(lo >= hi):
            raise ConfigError(f"design bounds reversed or empty: lower {list(self.lower)} "
                              f">= upper {list(self.upper)}")

    @property
    def size(self) -> int:
        return 1 if self.stations is None else len(self.stations)

    @property
    def names(self) -> list[str]:
        if self.stations is None:
            return [self.target]
        return [f"{self.target}@{s:g}" for s in self.stations]

    def bounds(self):
        n = self.size
        return (np.broadcast_to(np.asarray(self.lower), (n,)).copy(),
                np.broadcast_to(np.asarray(self.upper), (n,)).copy())

    def to_physical(self, xi):
        lo, hi = self.bounds()
        return lo + (hi - lo) * jax.nn.sigmoid(xi)

    def to_unconstrained(self, v):
        lo, hi = self.bounds()
        r = np.clip((np.asarray(v, dtype=float) - lo) / (hi - lo), 1e-9, 1 - 1e-9)
        return jnp.asarray(np.log(r / (1 - r)))

    # -- reading and writing the wing --
    def _field(self, wing):
        parts = self.target.split(".")
        if len(parts) == 1:
            return getattr(wing, parts[0])
        return getattr(_layer(wing, parts[1]), parts[2])

    def initial(self, wing) -> np.ndarray:
        """The wing's current values at the control stations, at least 2 % of the range
        inside the bounds."""
        field = np.asarray(self._field(wing), dtype=float)
        if field.ndim == 0 or field.size == 1:
            v = np.full(self.size, float(field.reshape(-1)[0]))
        elif self.stations is None:
            v = np.array([float(np.mean(field))])
        else:
            v = np.interp(self.stations, np.asarray(wing.stations), field)
        lo, hi = self.bounds()
        # a start on a bound would saturate the sigmoid (no gradient): keep 2 % inside
        return np.clip(v, lo + 0.02 * (hi - lo), hi - 0.02 * (hi - lo))

    def apply(self, wing, v):
        """The wing with the designed property `v` (one value per control station)."""
        v = jnp.asarray(v)
        if self.stations is None:
            field = self._field(wing)
            # a uniform scale of the (possibly tapered) distribution, normalised at its mean
            base = jnp.asarray(field)
            values = base * (v[0] / jnp.mean(base))
        else:
            values = jnp.interp(jnp.asarray(wing.stations), jnp.asarray(self.stations), v)
        parts = self.target.split(".")
        if len(parts) == 1:
            return dataclasses.replace(wing, **{parts[0]: values})
        layers = tuple(dataclasses.replace(la, **{parts[2]: values}) if la.name == parts[1]
                       else la for la in wing.layers)
        return dataclasses.replace(wing, layers=layers)


def _layer(wing, name):
    for la in wing.layers:
        if la.name == name:
            return la
    raise ConfigError(f"design variable layers.{name}: the wing has no layer {name!r} (layers: "
                      f"{', '.join(la.name for la in wing.layers) or 'none'})")


def _on_stations(wing, stations):
    """The same wing with its per-station values resampled (linearly, so unchanged) onto the
    union of its stations and `stations`; the mass given as a density."""
    from .wing import Wing

    old = None if wing.stations is None else np.asarray(wing.stations, dtype=float)
    new = np.asarray(stations, dtype=float)
    if old is not None:
        new = np.union1d(old, new)
    k = new.size

    def resample(v):
        if v is None:
            return None
        a = np.asarray(v, dtype=float)
        if a.ndim == 0 or a.size == 1:
            return np.full(k, float(a.reshape(-1)[0]))
        return np.interp(new, old, a)

    density = wing.density if wing.density is not None else wing.plate_density()
    layers = tuple(dataclasses.replace(
        la, thickness=resample(la.thickness),
        width=None if la.width is None else resample(la.width),
        x=None if la.x is None else resample(la.x)) for la in wing.layers)
    fields = {f.name: getattr(wing, f.name) for f in dataclasses.fields(Wing)}
    fields.update(stations=new, chord=resample(wing.chord), thickness=resample(wing.thickness),
                  youngs_modulus=resample(wing.youngs_modulus), density=resample(density),
                  mass=None, layers=layers,
                  leading_edge=None if wing.leading_edge is None else resample(wing.leading_edge))
    return Wing(**fields)


# ---- the problem -----------------------------------------------------------------------------
class Evaluation:
    """Everything an output may need at one design: `values` (the design variables),
    `wing`, `modes`, `models` (one `FlappingWing` per operating point) and, computed on first
    use, `solutions` (their steady states) and `series` (their loads over the period)."""

    def __init__(self, problem, values):
        self.problem = problem
        self.values = values
        self.wing = problem.wing(values)
        self.modes = problem.modes_of(self.wing)
        self.models = [problem.model_of(self.modes, kin) for kin in problem.kinematics]
        self._sol = None
        self._series = None

    @property
    def solutions(self):
        from .solve import steady_state

        if self._sol is None:
            self._sol = [steady_state(m, throw=False, **self.problem.solver)
                         for m in self.models]
        return self._sol

    @property
    def series(self):
        from .loads import _series, rigid_inertia

        if self._series is None:
            ixx = rigid_inertia(self.wing)
            self._series = [_series(s.model, s.t, s.z, ixx) for s in self.solutions]
        return self._series


class DesignProblem:
    """The wing of a config and how to rebuild its model at a design.

    **Arguments:** `cfg` (a validated config dict with `[modes] source = "beam"`; measured
    natural frequencies in `[modes]` are dropped, as they would hide the design's effect),
    `parametrisation` (a `Spanwise`), `operating_points` (a list of dicts with `frequency_hz`
    and/or `amplitude_deg` overriding `[kinematics]`; default: the config's own point), and
    `steps_per_period` for the periodic solves (default: the config's `[solver]` or 128).
    """

    def __init__(self, cfg, parametrisation, operating_points=None, steps_per_period=None):
        import copy

        from .config import build_aero, build_kinematics, build_wing, validate

        cfg = copy.deepcopy(cfg)
        cfg.get("modes", {}).pop("natural_frequency_hz", None)
        validate(cfg)
        if cfg["modes"].get("source", "cantilever") != "beam":
            raise ConfigError("design needs [modes] source = \"beam\" (the modes must follow the "
                              "section properties)")
        self.cfg = cfg
        self.parametrisation = parametrisation
        wing = build_wing(cfg)
        parametrisation._field(wing)  # the target exists
        stations = parametrisation.stations or (0.0, 1.0)
        self.base_wing = _on_stations(wing, stations)
        with jax.ensure_compile_time_eval():
            self._quadrature_y = np.asarray(self.modes_of(self.base_wing).y)
        points = operating_points or [{}]
        self.operating_points = []
        self.kinematics = []
        for p in points:
            bad = set(p) - {"frequency_hz", "amplitude_deg"}
            if bad:
                raise ConfigError(f"operating point: unknown key {sorted(bad)[0]!r} "
                                  "(known: frequency_hz, amplitude_deg)")
            k = {**cfg["kinematics"], **p}
            self.operating_points.append({"frequency_hz": k["frequency_hz"],
                                          "amplitude_deg": k["amplitude_deg"]})
            self.kinematics.append(build_kinematics(k))
        self.aero = build_aero(cfg)
        steps = steps_per_period or cfg.get("solver", {}).get("steps_per_period")
        self.solver = {"steps_per_period": int(steps)} if steps else {}

    @property
    def names(self):
        return self.parametrisation.names

    @property
    def quadrature_y(self) -> np.ndarray:
        """Spanwise positions [m] of the modes' area quadrature (the same at every design)."""
        return self._quadrature_y

    def initial(self):
        return self.parametrisation.initial(self.base_wing)

    def wing(self, values):
        return self.parametrisation.apply(self.base_wing, values)

    def modes_of(self, wing):
        from .config import build_modes

        return build_modes(self.cfg, wing)

    def model_of(self, modes, kinematics):
        from .model import FlappingWing

        return FlappingWing(modes=modes, kinematics=kinematics, aero=self.aero)

    def evaluate(self, values) -> Evaluation:
        return Evaluation(self, jnp.asarray(values, dtype=jnp.float64))


# ---- outputs ---------------------------------------------------------------------------------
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
        raise ConfigError(f"mean_force frame must be inertial, wing or body, got {frame!r}")
    if axis not in _AXES:
        raise ConfigError(f"mean_force axis must be x, y or z, got {axis!r}")

    def f(i):
        s = ev.series[i]
        if key not in s:
            raise ConfigError(f"mean_force frame {frame!r} needs a rotating body")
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
    from .kinematics import BodyRotation

    def f(i):
        kin = ev.models[i].kinematics
        if not isinstance(kin, BodyRotation):
            raise ConfigError("yaw_moment needs a body rotation")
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
            raise ConfigError("peak_torque needs single-axis flapping")
        return jnp.max(jnp.abs(s["root_torque"]))
    return _per_point(ev, f)


def _feathering(ev, y, which):
    from .signal import harmonic_coefficients

    md = ev.modes
    if md.shape_dx is None:
        raise ConfigError("feathering needs modes with a chordwise slope (beam modes)")
    # the twist W_x of each mode at the station y [m]: linear interpolation between the
    # quadrature's spanwise points (the slope is constant across the chord in the beam model);
    # the points do not move with the design (same span and mesh), so take them concrete
    yu, idx = np.unique(np.round(ev.problem.quadrature_y, 12), return_index=True)
    if not (yu[0] <= y <= yu[-1]):
        raise ConfigError(f"feathering station y = {y:g} m is off the wing [{yu[0]:g}, "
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
        kin = ev.models[i].kinematics
        if not hasattr(kin, "angle"):
            kin = getattr(kin, "flapping", None)
        if not hasattr(kin, "angle"):
            raise ConfigError("feathering outputs need single-axis flapping (the phase is "
                              "taken against its angle)")
        flap = jax.vmap(kin.angle)(sol.t) + sol.z[:, :n] @ bend / y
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
        raise ConfigError(f"unknown design output {name!r} (known: {', '.join(OUTPUTS)})")
    fn, allowed, _, _ = OUTPUTS[name]
    bad = set(options) - set(allowed)
    if bad:
        raise ConfigError(f"design output {name!r} takes no option {sorted(bad)[0]!r} "
                          f"(options: {', '.join(allowed) or 'none'})")
    return lambda ev: fn(ev, **options)


class Objective:
    """An output to `sense` = "minimize" or "maximize", averaged over the operating points.
    `output` is a name in `OUTPUTS` (with its `options`) or a function `ev -> array`."""

    def __init__(self, output, sense="minimize", **options):
        if sense not in ("minimize", "maximize"):
            raise ConfigError(f"objective sense must be minimize or maximize, got {sense!r}")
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
            raise ConfigError(f"constraint on {output!r} needs lower or upper")
        if lower is not None and upper is not None and lower >= upper:
            raise ConfigError(f"constraint on {output!r}: bounds reversed ({lower} >= {upper})")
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


# ---- the optimiser ---------------------------------------------------------------------------
@dataclasses.dataclass
class DesignResult:
    """Outcome of `optimize`.

    - `names`, `values` (final design, SI), `initial` (the baseline design);
    - `objective`, `baseline_objective` (the objective's own units) and `improvement` (relative,
      positive = better);
    - `constraints`: label -> dict(value (per operating point), lower, upper, satisfied);
    - `sensitivity`: d objective / d variable at the final design (objective units per SI
      unit), and `relative_sensitivity`, d ln|J| / d ln v;
    - `history`: per step `objective`, `max_violation`, `values`;
    - `converged`: the last `inner` steps moved the design by less than `xtol` (relative) and
      the constraints hold to `ctol`.
    """

    names: list[str]
    values: np.ndarray
    initial: np.ndarray
    objective: float
    baseline_objective: float
    improvement: float
    constraints: dict
    sensitivity: np.ndarray
    relative_sensitivity: np.ndarray
    history: dict
    converged: bool
    problem: DesignProblem
    objective_label: str
    seconds: float

    @property
    def feasible(self) -> bool:
        return all(c["satisfied"] for c in self.constraints.values())

    def wing(self):
        """The optimal `Wing`."""
        return self.problem.wing(jnp.asarray(self.values))

    def summary(self) -> dict:
        """A JSON-ready summary."""
        return {
            "objective": self.objective_label,
            "baseline": self.baseline_objective, "optimum": self.objective,
            "improvement": self.improvement, "feasible": self.feasible,
            "converged": self.converged, "steps": len(self.history["objective"]),
            "seconds": self.seconds,
            "variables": {n: {"initial": float(a), "optimum": float(b), "sensitivity": float(s),
                              "relative_sensitivity": float(r)}
                          for n, a, b, s, r in zip(self.names, self.initial, self.values,
                                                   self.sensitivity,
                                                   self.relative_sensitivity, strict=True)},
            "constraints": {k: {"value": [float(x) for x in v["value"]], "lower": v["lower"],
                                "upper": v["upper"], "satisfied": v["satisfied"]}
                            for k, v in self.constraints.items()},
        }


def optimize(problem: DesignProblem, objective: Objective, constraints=(), *, optimizer=None,
             steps: int = 100, learning_rate: float = 0.1, penalty: float = 100.0,
             inner: int = 10, multiplier_updates: bool = True, xtol: float = 1e-4,
             ctol: float = 1e-3, progress: bool = True, initial=None) -> DesignResult:
    """Minimise (or maximise) `objective` over the design variables of `problem` subject to
    `constraints` (module docstring: augmented Lagrangian, normalised objective).

    **Arguments:**

    - `optimizer`: an optax `GradientTransformation` acting on the unconstrained variables
      (default `optax.adam(learning_rate)` with a cosine decay to 1 % over `steps`).
    - `steps`: gradient steps; `penalty` $\\mu$; `inner`: steps between multiplier updates.
    - `progress`: a line on stderr every tenth of the run (step, objective, worst violation).
    - `initial`: starting design (SI), default the config's wing.

    One compiled value-and-gradient function serves the whole run.
    """
    if not isinstance(steps, int) or steps < 1:
        raise ConfigError(f"optimizer steps must be a positive integer, got {steps!r}")
    if penalty <= 0 or inner < 1:
        raise ConfigError("optimizer penalty must be positive and inner at least 1")
    param = problem.parametrisation
    constraints = tuple(constraints)
    v0 = problem.initial() if initial is None else np.asarray(initial, dtype=float)
    if v0.shape != (param.size,):
        raise ConfigError(f"initial design must have {param.size} values, got {v0.shape}")
    sign = -1.0 if objective.sense == "maximize" else 1.0
    t0 = time.perf_counter()

    def raw(values):
        ev = problem.evaluate(values)
        J = objective.value(ev)
        vals = tuple(jnp.atleast_1d(c.fn(ev)) for c in constraints)
        g = (jnp.concatenate([c.violations_of(v) for c, v in zip(constraints, vals,
                                                                  strict=True)])
             if constraints else jnp.zeros(0))
        return J, g, vals

    # One compiled forward pass with two pullbacks serves every step: the gradient of the
    # merit function (cotangents sign/|J0| on J and dL/dg = max(0, lam + mu g) on g) and the
    # objective's own gradient (the sensitivity). It is kept on the problem, so further runs
    # with the same objective and constraints (other starts) reuse the compiled function.
    key = (id(objective), tuple(id(c) for c in constraints))
    cache = problem.__dict__.setdefault("_compiled", {})
    if key not in cache:  # the objects are kept with it, so their ids stay theirs
        cache[key] = (eqx.filter_jit(_pullbacks(raw, sign)), objective, constraints)
    evaluate = cache[key][0]

    n_g = sum(len(c.bounds) * len(problem.kinematics) for c in constraints)
    lam = jnp.zeros(n_g)
    mu = jnp.asarray(float(penalty))
    J0, g0, _, _, _ = evaluate(jnp.asarray(v0), lam, mu, jnp.asarray(1.0))
    J0 = float(J0)
    if not math.isfinite(J0):
        raise ConfigError("the objective is not finite at the initial design")
    scale = jnp.asarray(max(abs(J0), 1e-30))

    if optimizer is None:
        optimizer = optax.adam(optax.cosine_decay_schedule(learning_rate, steps, alpha=0.01))

    @eqx.filter_jit
    def update(xi, state, g_merit):
        # chain rule through v = l + (u - l) sigmoid(xi); optax mixes int step counters with
        # floats, so trace it under standard promotion
        _, dv = jax.jvp(param.to_physical, (xi,), (jnp.ones_like(xi),))
        grad = g_merit * dv
        with jax.numpy_dtype_promotion("standard"):
            updates, state = optimizer.update(grad, state, xi)
            new = optax.apply_updates(xi, updates)
        return new, state, jnp.all(jnp.isfinite(grad))

    xi = param.to_unconstrained(v0)
    with jax.numpy_dtype_promotion("standard"):
        state = optimizer.init(xi)
    hist = {"objective": [], "max_violation": [], "values": []}
    report = max(1, steps // 10)
    prev_violation = np.inf
    converged = False
    last = np.asarray(param.to_physical(xi))
    for k in range(steps):
        v = param.to_physical(xi)
        J, g, _, g_merit, _ = evaluate(v, lam, mu, scale)
        xi_next, state, finite = update(xi, state, g_merit)
        if not bool(finite):
            raise FloatingPointError(f"design step {k}: non-finite gradient (the solve failed "
                                     "at this design; narrow the bounds or lower the rate)")
        xi = xi_next
        g = np.asarray(g)
        hist["objective"].append(float(J))
        hist["max_violation"].append(float(np.max(g)) if g.size else 0.0)
        hist["values"].append(np.asarray(v))
        if progress and (k % report == 0 or k == steps - 1):
            print(f"design step {k + 1}/{steps}: {objective.name} = {float(J):.6g}, worst "
                  f"violation {hist['max_violation'][-1]:+.2e}", file=sys.stderr, flush=True)
        if (k + 1) % inner == 0:
            if multiplier_updates and g.size:
                lam = jnp.maximum(0.0, lam + mu * jnp.asarray(g))
                worst = hist["max_violation"][-1]
                if worst > ctol and worst > 0.25 * prev_violation:
                    mu = jnp.minimum(2.0 * mu, 1e6)  # not falling fast enough: stiffen
                prev_violation = worst
            vn = np.asarray(param.to_physical(xi))
            moved = float(np.max(np.abs(vn - last) / np.abs(last)))
            last = vn
            converged = moved < xtol and hist["max_violation"][-1] < ctol

    v_final = np.asarray(param.to_physical(xi))
    J, g, vals, _, sens = evaluate(jnp.asarray(v_final), lam, mu, scale)
    sens = np.asarray(sens)
    cons = {}
    for c, val in zip(constraints, vals, strict=True):
        ok = bool(np.all(np.asarray(c.violations_of(val)) <= ctol))
        cons[c.label()] = {"value": np.asarray(val), "lower": c.lower, "upper": c.upper,
                           "satisfied": ok}
    J = float(J)
    scale = float(scale)
    improvement = sign * (J0 - J) / scale
    result = DesignResult(
        names=param.names, values=v_final, initial=np.asarray(v0), objective=J,
        baseline_objective=J0, improvement=improvement, constraints=cons,
        sensitivity=sens, relative_sensitivity=sens * v_final / (abs(J) if J else 1.0),
        history={k: np.asarray(v) for k, v in hist.items()}, converged=converged,
        problem=problem, objective_label=objective.label(),
        seconds=time.perf_counter() - t0)
    if progress:
        print(f"design: {objective.name} {J0:.6g} -> {J:.6g} ({100 * improvement:+.1f} %), "
              f"{'feasible' if result.feasible else 'CONSTRAINTS VIOLATED'}, "
              f"{result.seconds:.1f} s", file=sys.stderr, flush=True)
    return result


def _pullbacks(raw, sign):
    def evaluate(values, lam, mu, scale):
        (J, g, vals), pullback = jax.vjp(raw, values)
        zero_vals = jax.tree.map(jnp.zeros_like, vals)
        w = jnp.maximum(0.0, lam + mu * g)
        (g_merit,) = pullback((sign / scale, w, zero_vals))
        (g_obj,) = pullback((jnp.ones_like(J), jnp.zeros_like(g), zero_vals))
        return J, g, vals, g_merit, g_obj
    return evaluate


# ---- design files ----------------------------------------------------------------------------
DESIGN_KEYS = {
    "design": {"variable", "stations", "lower", "upper"},
    "objective": None,  # output name, sense, and the output's options
    "constraints": None,
    "operating_points": {"frequency_hz", "amplitude_deg"},
    "optimizer": {"name", "learning_rate", "steps", "penalty", "inner", "steps_per_period"},
}
_OPTIMIZERS = {"adam": optax.adam, "sgd": optax.sgd, "adamw": optax.adamw}


def load_design(source, cfg) -> tuple[DesignProblem, Objective, list, dict]:
    """Parse a design file (TOML path or dict) for the config `cfg`: returns the problem,
    objective, constraints and keyword arguments for `optimize`. Layout::

        [design]          variable = "thickness" | "layers.NAME.thickness" | ...,
                          stations = [0, 0.5, 1] (omit for one uniform value),
                          lower, upper (SI, a number or one per station)
        [objective]       output = NAME (see OUTPUTS), sense = "minimize" | "maximize",
                          and the output's options (sensor, order, mode, axis, frame, y)
        [[constraints]]   output = NAME, lower and/or upper, options
        [[operating_points]]  frequency_hz, amplitude_deg (robust design: the objective is
                          averaged over them, the constraints hold at each)
        [optimizer]       name = "adam" | "sgd" | "adamw", learning_rate, steps, penalty,
                          inner, steps_per_period
    """
    if isinstance(source, dict):
        d = source
    else:
        path = Path(source)
        if not path.is_file():
            raise ConfigError(f"design file not found: {path}")
        try:
            d = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(f"design file {path}: {e}") from None
    for section in d:
        if section not in DESIGN_KEYS:
            raise ConfigError(f"unknown design section {section!r} (known: "
                              f"{', '.join(DESIGN_KEYS)})")
    for section in ("design", "objective"):
        if section not in d:
            raise ConfigError(f"design file needs a [{section}] table")
    des = d["design"]
    bad = set(des) - DESIGN_KEYS["design"]
    if bad:
        raise ConfigError(f"unknown design key design.{sorted(bad)[0]} (known: "
                          f"{', '.join(sorted(DESIGN_KEYS['design']))})")
    for key in ("variable", "lower", "upper"):
        if key not in des:
            raise ConfigError(f"missing design key design.{key}")
    param = Spanwise(target=des["variable"],
                     stations=None if des.get("stations") is None else tuple(
                         float(s) for s in des["stations"]),
                     lower=des["lower"], upper=des["upper"])
    opt = dict(d.get("optimizer", {}))
    bad = set(opt) - DESIGN_KEYS["optimizer"]
    if bad:
        raise ConfigError(f"unknown design key optimizer.{sorted(bad)[0]} (known: "
                          f"{', '.join(sorted(DESIGN_KEYS['optimizer']))})")
    points = d.get("operating_points")
    problem = DesignProblem(cfg, param, operating_points=points,
                            steps_per_period=opt.pop("steps_per_period", None))
    obj = dict(d["objective"])
    if "output" not in obj:
        raise ConfigError("missing design key objective.output")
    objective = Objective(obj.pop("output"), obj.pop("sense", "minimize"), **obj)
    constraints = []
    for i, c in enumerate(d.get("constraints", [])):
        c = dict(c)
        if "output" not in c:
            raise ConfigError(f"missing design key constraints[{i}].output")
        constraints.append(Constraint(c.pop("output"), c.pop("lower", None),
                                      c.pop("upper", None), **c))
    kwargs = {}
    name = opt.pop("name", "adam")
    if name not in _OPTIMIZERS:
        raise ConfigError(f"optimizer.name must be one of {', '.join(_OPTIMIZERS)}, got {name!r}")
    lr = float(opt.pop("learning_rate", 0.1))
    steps = int(opt.pop("steps", 100))
    kwargs["optimizer"] = _OPTIMIZERS[name](optax.cosine_decay_schedule(lr, steps, alpha=0.01))
    kwargs["steps"] = steps
    kwargs.update(opt)
    return problem, objective, constraints, kwargs
