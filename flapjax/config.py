"""TOML configuration <-> model, and dotted `--set` paths.

Schema (SI units unless the key names another unit)::

    [wing]        span, chord, thickness, youngs_modulus, mass or density, root_offset,
                  stations (fractions of the span; then chord, thickness, youngs_modulus,
                  density, leading_edge may be lists, one value per station),
                  leading_edge, shear_modulus, poisson_ratio
    [[wing.layers]] name, thickness, youngs_modulus, density, width, x, start, end,
                  shear_modulus, poisson_ratio, shape = "rect" | "round",
                  side = "top" | "bottom" | "mid"   (see `flapjax.Layer`)
    [[gauges]]    name, y, length, x, angle_deg, grid_height, side = "top" | "bottom"
    [modes]       source = "cantilever" | "beam" | "table", count, natural_frequency_hz
                  (optional list), damping_ratio (number or list), quadrature_points,
                  elements (beam), chord_points, table (CSV path, relative to the config
                  file), normalise = "apply" | "check" | "none" (table),
                  torsion = "st-venant" | "plate" (beam), mass_proportional_damping
    [kinematics]  type = "sinusoidal" | "stroke-deviation-pitch" | "flapping-rotor",
                  frequency_hz; sinusoidal: amplitude_deg, heave_amplitude (root heave [m],
                  003_...txt eq. 2); stroke-deviation-pitch: amplitude_deg (stroke),
                  stroke_shape = "sine" | "triangular", stroke_sharpness (K), pitch_deg,
                  pitch_shape = "sine" | "square", pitch_sharpness (C), pitch_timing_deg,
                  pitch_offset_deg, deviation_deg, deviation_phase_deg; flapping-rotor
                  (002_...txt eqs. 1-2): amplitude_deg (Phi, peak to peak), rotation_hz,
                  pitch_down_deg, pitch_up_deg, pitch_duration
    [kinematics.body_rotation]  axis = [x, y, z], rate_hz (constant, rev/s) or
                  amplitude_deg and frequency_hz (periodic); frame = "inertial" (exact,
                  default) | "wing" (body rate fixed in wing axes, 004_...txt eq. 3.20)
    [aero]        model = "vacuum" | "normal-drag" | "quasi-steady", C, density,
                  coupling = "two-way" | "one-way", linearised (normal-drag),
                  terms = ["translational", "rotational", "added-mass"] (quasi-steady),
                  sign_width [m/s] (quasi-steady: smooths sgn(v_z) of eq. 1.9 as tanh)
    [solver]      steps_per_period (optional, default 128)

Every error is a `ConfigError` with a one-line message naming the key and the value.
"""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np

from ._checks import ConfigError

NUMBER = "number"
INT = "integer"
STR = "string"
BOOL = "boolean"
NUMBERS = "number or list of numbers"
LIST = "list of numbers"
TABLES = "array of tables"
TABLE = "table"
STRS = "list of strings"
QS_TERMS = ("translational", "rotational", "added-mass")
BODY_ROTATION_SCHEMA = {"axis": LIST, "rate_hz": NUMBER, "amplitude_deg": NUMBER,
                        "frequency_hz": NUMBER, "frame": STR}
LAYER_SCHEMA = {
    "name": STR, "thickness": NUMBERS, "youngs_modulus": NUMBER, "density": NUMBER,
    "width": NUMBERS, "x": NUMBERS, "start": NUMBER, "end": NUMBER, "shear_modulus": NUMBER,
    "poisson_ratio": NUMBER, "shape": STR, "side": STR,
}

SCHEMA: dict[str, dict[str, str]] = {
    "wing": {
        "span": NUMBER, "chord": NUMBERS, "thickness": NUMBERS, "youngs_modulus": NUMBERS,
        "mass": NUMBER, "density": NUMBERS, "root_offset": NUMBER, "stations": LIST,
        "leading_edge": NUMBERS, "shear_modulus": NUMBER, "poisson_ratio": NUMBER,
        "layers": TABLES,
    },
    "gauges": {"name": STR, "y": NUMBER, "length": NUMBER, "x": NUMBER, "angle_deg": NUMBER,
               "grid_height": NUMBER, "side": STR},
    "modes": {
        "source": STR, "count": INT, "natural_frequency_hz": LIST, "damping_ratio": NUMBERS,
        "quadrature_points": INT, "elements": INT, "chord_points": INT, "table": STR,
        "normalise": STR, "mass_proportional_damping": NUMBER, "torsion": STR,
    },
    "kinematics": {
        "type": STR, "frequency_hz": NUMBER, "amplitude_deg": NUMBER, "heave_amplitude": NUMBER,
        "stroke_shape": STR, "stroke_sharpness": NUMBER, "pitch_deg": NUMBER,
        "pitch_shape": STR, "pitch_sharpness": NUMBER, "pitch_timing_deg": NUMBER,
        "pitch_offset_deg": NUMBER, "deviation_deg": NUMBER, "deviation_phase_deg": NUMBER,
        "rotation_hz": NUMBER, "pitch_down_deg": NUMBER, "pitch_up_deg": NUMBER,
        "pitch_duration": NUMBER, "body_rotation": TABLE,
    },
    "aero": {"model": STR, "C": NUMBER, "density": NUMBER, "coupling": STR, "linearised": BOOL,
             "terms": STRS, "sign_width": NUMBER},
    "solver": {"steps_per_period": INT},
}
REQUIRED = {
    "wing": ("span", "chord", "thickness", "youngs_modulus"),
    "gauges": ("name", "y", "length"),
    "modes": ("count",),
    "kinematics": ("frequency_hz", "amplitude_deg"),
    "aero": ("model",),
}
CHOICES = {
    ("modes", "source"): ("cantilever", "beam", "table"),
    ("modes", "normalise"): ("apply", "check", "none"),
    ("modes", "torsion"): ("st-venant", "plate"),
    ("gauges", "side"): ("top", "bottom"),
    ("kinematics", "type"): ("sinusoidal", "stroke-deviation-pitch", "flapping-rotor"),
    ("kinematics", "stroke_shape"): ("sine", "triangular"),
    ("kinematics", "pitch_shape"): ("sine", "square"),
    ("aero", "model"): ("vacuum", "normal-drag", "quasi-steady"),
    ("aero", "coupling"): ("two-way", "one-way"),
}


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_type(key: str, value, kind: str) -> None:
    ok = {
        NUMBER: _is_number(value),
        INT: isinstance(value, int) and not isinstance(value, bool),
        STR: isinstance(value, str),
        BOOL: isinstance(value, bool),
        LIST: isinstance(value, list) and len(value) > 0 and all(_is_number(v) for v in value),
        NUMBERS: _is_number(value)
        or (isinstance(value, list) and len(value) > 0 and all(_is_number(v) for v in value)),
        TABLES: isinstance(value, list) and all(isinstance(v, dict) for v in value),
        TABLE: isinstance(value, dict),
        STRS: isinstance(value, list) and all(isinstance(v, str) for v in value),
    }[kind]
    if not ok:
        article = "an" if kind[0] in "aeiou" else "a"
        raise ConfigError(f"{key} must be {article} {kind}, got {value!r}")
    if kind in (NUMBER, NUMBERS, LIST):
        vals = value if isinstance(value, list) else [value]
        if not all(math.isfinite(float(v)) for v in vals):
            raise ConfigError(f"{key} must be finite, got {value!r}")


def validate(cfg: dict) -> dict:
    """Check keys, types, choices and value ranges of a config dict; return it unchanged."""
    if not isinstance(cfg, dict):
        raise ConfigError("config must be a TOML table")
    for section, body in cfg.items():
        if section not in SCHEMA:
            raise ConfigError(f"unknown config section {section!r} (known: {', '.join(SCHEMA)})")
        tables = body if section == "gauges" else [body]
        if section == "gauges" and not isinstance(body, list):
            raise ConfigError("gauges must be an array of tables ([[gauges]])")
        for i, table in enumerate(tables):
            where = f"gauges[{i}]" if section == "gauges" else section
            if not isinstance(table, dict):
                raise ConfigError(f"{where} must be a table, got {table!r}")
            for key, value in table.items():
                if key not in SCHEMA[section]:
                    raise ConfigError(
                        f"unknown config key {where}.{key} (known: {', '.join(SCHEMA[section])})"
                    )
                _check_type(f"{where}.{key}", value, SCHEMA[section][key])
                if SCHEMA[section][key] == TABLES:
                    _validate_layers(value)
                if SCHEMA[section][key] == TABLE:
                    for sub, v in value.items():
                        if sub not in BODY_ROTATION_SCHEMA:
                            raise ConfigError(
                                f"unknown config key {where}.{key}.{sub} "
                                f"(known: {', '.join(BODY_ROTATION_SCHEMA)})")
                        _check_type(f"{where}.{key}.{sub}", v, BODY_ROTATION_SCHEMA[sub])
                choices = CHOICES.get((section, key))
                if choices and value not in choices:
                    raise ConfigError(
                        f"{where}.{key} must be one of {', '.join(choices)}, got {value!r}"
                    )
            for key in REQUIRED.get(section, ()):
                if key not in table:
                    raise ConfigError(f"missing config key {where}.{key}")
    for section in ("wing", "modes", "kinematics", "aero"):
        if section not in cfg:
            raise ConfigError(f"missing config section [{section}]")
    aero = cfg["aero"]
    if aero["model"] == "quasi-steady":
        if "density" not in aero:
            raise ConfigError("missing config key aero.density (needed by quasi-steady)")
        bad = [t for t in aero.get("terms", []) if t not in QS_TERMS]
        if bad:
            raise ConfigError(f"aero.terms: unknown term {bad[0]!r} (known: {', '.join(QS_TERMS)})")
    if aero["model"] == "normal-drag":
        for key in ("C", "density"):
            if key not in aero:
                raise ConfigError(f"missing config key aero.{key} (needed by normal-drag)")
    w = cfg["wing"]
    for key in ("span", "chord", "thickness", "youngs_modulus", "mass", "density"):
        if key in w and any(v <= 0 for v in (w[key] if isinstance(w[key], list) else [w[key]])):
            raise ConfigError(f"wing.{key} must be positive, got {w[key]!r}")
    if "mass" not in w and "density" not in w:
        raise ConfigError("missing config key wing.mass (or wing.density)")
    m = cfg["modes"]
    if m.get("source") == "table" and "table" not in m:
        raise ConfigError("missing config key modes.table (needed by source = 'table')")
    for key in ("elements", "chord_points"):
        if key in m and m[key] < 1:
            raise ConfigError(f"modes.{key} must be at least 1, got {m[key]!r}")
    if w.get("root_offset", 0.0) < 0:
        raise ConfigError(f"wing.root_offset must be non-negative, got {w['root_offset']!r}")
    m = cfg["modes"]
    if m["count"] < 1:
        raise ConfigError(f"modes.count must be at least 1, got {m['count']!r}")
    zeta = m.get("damping_ratio", 0.0)
    if any(z < 0 for z in (zeta if isinstance(zeta, list) else [zeta])):
        raise ConfigError(f"modes.damping_ratio must be non-negative, got {zeta!r}")
    if isinstance(zeta, list) and len(zeta) != m["count"]:
        raise ConfigError(
            f"modes.damping_ratio has {len(zeta)} values for modes.count = {m['count']}"
        )
    fn = m.get("natural_frequency_hz")
    if fn is not None:
        if len(fn) != m["count"]:
            raise ConfigError(
                f"modes.natural_frequency_hz has {len(fn)} values for modes.count = {m['count']}"
            )
        if any(f <= 0 for f in fn):
            raise ConfigError(f"modes.natural_frequency_hz must be positive, got {fn!r}")
    k = cfg["kinematics"]
    if k["frequency_hz"] <= 0:
        raise ConfigError(f"kinematics.frequency_hz must be positive, got {k['frequency_hz']!r}")
    if k["amplitude_deg"] < 0:
        raise ConfigError(
            f"kinematics.amplitude_deg must be non-negative, got {k['amplitude_deg']!r}"
        )
    for key in ("C", "density"):
        if key in aero and aero[key] < 0:
            raise ConfigError(f"aero.{key} must be non-negative, got {aero[key]!r}")
    qp = m.get("quadrature_points")
    if qp is not None and qp < 2:
        raise ConfigError(f"modes.quadrature_points must be at least 2, got {qp!r}")
    names = []
    for i, g in enumerate(cfg.get("gauges", [])):
        if g["name"] in ("tip", "tip_deflection", "twist", "tip_twist"):
            raise ConfigError(f"gauges[{i}].name {g['name']!r} is reserved for the tip output")
        if g["length"] <= 0:
            raise ConfigError(f"gauges[{i}].length must be positive, got {g['length']!r}")
        lo, hi = g["y"] - g["length"] / 2, g["y"] + g["length"] / 2
        if lo < -1e-12 or hi > w["span"] + 1e-12:
            raise ConfigError(
                f"gauges[{i}] ({g['name']!r}) y={g['y']!r} with length {g['length']!r} lies off "
                f"the wing (grid [{lo:g}, {hi:g}] m, span {w['span']:g} m)"
            )
        if g["name"] in names:
            raise ConfigError(f"gauges[{i}].name {g['name']!r} is used twice")
        names.append(g["name"])
    steps = cfg.get("solver", {}).get("steps_per_period")
    if steps is not None and (steps < 16 or steps % 4):
        raise ConfigError(
            f"solver.steps_per_period must be a multiple of 4 and at least 16, got {steps!r}"
        )
    return cfg


def _validate_layers(layers) -> None:
    for i, la in enumerate(layers):
        where = f"wing.layers[{i}]"
        for key, value in la.items():
            if key not in LAYER_SCHEMA:
                raise ConfigError(f"unknown config key {where}.{key} "
                                  f"(known: {', '.join(LAYER_SCHEMA)})")
            _check_type(f"{where}.{key}", value, LAYER_SCHEMA[key])
        for key in ("name", "thickness", "youngs_modulus", "density"):
            if key not in la:
                raise ConfigError(f"missing config key {where}.{key}")
        for key in ("shape", "side"):
            choices = {"shape": ("rect", "round"), "side": ("top", "bottom", "mid")}[key]
            if key in la and la[key] not in choices:
                raise ConfigError(f"{where}.{key} must be one of {', '.join(choices)}, "
                                  f"got {la[key]!r}")


def build_wing(cfg: dict):
    """The `Wing` of a validated config dict."""
    from .wing import Layer, StrainGauge, Wing

    w = cfg["wing"]
    gauges = tuple(
        StrainGauge(name=g["name"], y=g["y"], length=g["length"], x=g.get("x", 0.0),
                    angle=np.deg2rad(g.get("angle_deg", 0.0)),
                    grid_height=g.get("grid_height", 0.0), side=g.get("side", "top"))
        for g in cfg.get("gauges", [])
    )
    layers = tuple(
        Layer(name=la["name"], thickness=la["thickness"], youngs_modulus=la["youngs_modulus"],
              density=la["density"], width=la.get("width"), x=la.get("x"),
              start=la.get("start", 0.0), end=la.get("end", 1.0),
              shear_modulus=la.get("shear_modulus"), poisson_ratio=la.get("poisson_ratio", 0.3),
              shape=la.get("shape", "rect"), side=la.get("side", "top"))
        for la in w.get("layers", [])
    )
    return Wing(
        span=w["span"], chord=w["chord"], thickness=w["thickness"],
        youngs_modulus=w["youngs_modulus"], mass=w.get("mass"), density=w.get("density"),
        root_offset=w.get("root_offset", 0.0), gauges=gauges, stations=w.get("stations"),
        leading_edge=w.get("leading_edge"), shear_modulus=w.get("shear_modulus"),
        poisson_ratio=w.get("poisson_ratio", 0.3), layers=layers,
    )


def build_modes(cfg: dict, wing=None):
    """The `Modes` of a validated config dict ([modes] source cantilever, beam or table)."""
    wing = build_wing(cfg) if wing is None else wing
    m = cfg["modes"]
    modes = _build_modes(m, wing)
    eta = m.get("mass_proportional_damping")
    if eta is not None:
        # mass-proportional damping C = eta M (004_...txt eq. 3.53): zeta_k = eta / (2 w_k).
        if "damping_ratio" in m:
            raise ConfigError("modes.damping_ratio and modes.mass_proportional_damping are both "
                              "given; give one")
        if eta < 0:
            raise ConfigError(f"modes.mass_proportional_damping must be non-negative, got {eta!r}")
        modes = modes.with_measured(damping_ratio=eta / (2.0 * modes.natural_frequency))
    return modes


def _build_modes(m, wing):
    from .beam import beam_modes
    from .modetable import table_modes
    from .structure import cantilever_modes

    source = m.get("source", "cantilever")
    common = dict(natural_frequency_hz=m.get("natural_frequency_hz"))
    if source == "cantilever":
        return cantilever_modes(wing, m["count"], damping_ratio=m.get("damping_ratio", 0.0),
                                quadrature_points=m.get("quadrature_points"), **common)
    if source == "beam":
        return beam_modes(wing, m["count"], elements=m.get("elements", 40),
                          chord_points=m.get("chord_points", 2),
                          torsion=m.get("torsion", "st-venant"),
                          damping_ratio=m.get("damping_ratio", 0.0), **common)
    return table_modes(wing, m["table"], m["count"], normalise=m.get("normalise", "apply"),
                       damping_ratio=m.get("damping_ratio"),
                       quadrature_points=m.get("quadrature_points", 48),
                       chord_points=m.get("chord_points", 3), **common)


def build_kinematics(k: dict):
    """The kinematics of a validated [kinematics] table (angles in degrees, rates in Hz)."""
    from . import kinematics as K

    d = np.deg2rad
    kind = k.get("type", "sinusoidal")
    f = k["frequency_hz"]
    if kind == "sinusoidal":
        kin = K.Sinusoidal(frequency=f, amplitude=d(k["amplitude_deg"]))
        if k.get("heave_amplitude"):
            kin = K.BaseExcitation(flapping=kin, heave=K.Harmonic(k["heave_amplitude"]))
    elif kind == "stroke-deviation-pitch":
        if k.get("stroke_shape", "sine") == "triangular":
            stroke = K.TriangularStroke(d(k["amplitude_deg"]), k.get("stroke_sharpness", 0.9))
        else:
            stroke = K.Harmonic(d(k["amplitude_deg"]))
        pitch = None
        if "pitch_deg" in k or "pitch_offset_deg" in k:
            if k.get("pitch_shape", "sine") == "square":
                pitch = K.SquarePitch(d(k.get("pitch_deg", 0.0)), k.get("pitch_sharpness", 3.0),
                                      d(k.get("pitch_timing_deg", 0.0)),
                                      d(k.get("pitch_offset_deg", 0.0)))
            else:
                pitch = K.Harmonic(d(k.get("pitch_deg", 0.0)), d(k.get("pitch_timing_deg", 0.0)),
                                   d(k.get("pitch_offset_deg", 0.0)), cosine=True)
        dev = None
        if "deviation_deg" in k:
            dev = K.Harmonic(d(k["deviation_deg"]), d(k.get("deviation_phase_deg", 0.0)))
        kin = K.StrokeDeviationPitch(frequency=f, stroke=stroke, deviation=dev, pitch=pitch)
    else:  # flapping-rotor
        kin = K.flapping_rotor(f, d(k["amplitude_deg"]), 2 * np.pi * k.get("rotation_hz", 0.0),
                               pitch_down=d(k.get("pitch_down_deg", -10.0)),
                               pitch_up=d(k.get("pitch_up_deg", 30.0)),
                               pitch_duration=k.get("pitch_duration", 0.2))
    b = k.get("body_rotation")
    if b:
        axis = b.get("axis", [1.0, 0.0, 0.0])
        if len(axis) != 3:
            raise ConfigError(f"kinematics.body_rotation.axis must have 3 values, got {axis!r}")
        if "rate_hz" in b:
            kin = K.BodyRotation(flapping=kin, axis=axis, rate=2 * np.pi * b["rate_hz"],
                                 frame=b.get("frame", "inertial"))
        else:
            if "amplitude_deg" not in b or "frequency_hz" not in b:
                raise ConfigError("kinematics.body_rotation needs rate_hz, or amplitude_deg "
                                  "and frequency_hz")
            kin = K.BodyRotation(flapping=kin, axis=axis, amplitude=d(b["amplitude_deg"]),
                                 frequency=b["frequency_hz"], frame=b.get("frame", "inertial"))
    return kin


def build_model(cfg: dict):
    """Validate a config dict and build the `FlappingWing` it describes."""
    from .model import FlappingWing

    validate(cfg)
    modes = build_modes(cfg)
    kin = build_kinematics(cfg["kinematics"])
    return FlappingWing(modes=modes, kinematics=kin, aero=build_aero(cfg))


def build_aero(cfg: dict):
    """The aerodynamic model of a validated config dict's [aero] table."""
    from .aero import NormalDrag, Vacuum

    a = cfg["aero"]
    if a["model"] == "vacuum":
        aero = Vacuum()
    elif a["model"] == "quasi-steady":
        from .aero import AddedMass, QuasiSteady, Rotational, Translational

        width = a.get("sign_width", 0.0)
        if width < 0:
            raise ConfigError(f"aero.sign_width must be non-negative, got {width!r}")
        make = {"translational": lambda: Translational(sign_width=float(width)),
                "rotational": Rotational, "added-mass": AddedMass}
        terms = tuple(make[t]() for t in a.get("terms", list(QS_TERMS)))
        aero = QuasiSteady(density=a["density"], terms=terms,
                           coupling=a.get("coupling", "two-way"))
    else:
        aero = NormalDrag(
            C=a["C"], density=a["density"], coupling=a.get("coupling", "two-way"),
            linearised=a.get("linearised", True),
        )
    return aero


def solver_options(cfg: dict) -> dict:
    """Keyword arguments for `steady_state`/`simulate` from the [solver] table."""
    s = cfg.get("solver", {})
    return {"steps_per_period": s["steps_per_period"]} if "steps_per_period" in s else {}


def load_config(source: str | Path) -> dict:
    """A config dict from a TOML file path or a preset name (see `flapjax.presets.PRESETS`)."""
    from .presets import PRESETS

    name = str(source)
    if name in PRESETS:
        return PRESETS[name]()
    path = Path(name)
    if not path.is_file():
        raise ConfigError(
            f"CONFIG {name!r} is neither a file nor a preset (presets: {', '.join(PRESETS)})"
        )
    try:
        with open(path, "rb") as fh:
            cfg = tomllib.load(fh)
        table = cfg.get("modes", {}).get("table") if isinstance(cfg.get("modes"), dict) else None
        if isinstance(table, str) and not Path(table).is_absolute():
            cfg["modes"]["table"] = str(path.parent / table)
        return cfg
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: invalid TOML: {e}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a UTF-8 text file") from None
    except OSError as e:
        raise ConfigError(f"{path}: cannot read: {e.strerror}") from None


def _parse_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # bare strings: aero.coupling=one-way


def apply_set(cfg: dict, assignment: str) -> dict:
    """Return a copy of `cfg` with one `PATH=VALUE` applied (`aero.C=2.5`, `gauges.0.y=3e-3`)."""
    if "=" not in assignment:
        raise ConfigError(f"--set expects PATH=VALUE, got {assignment!r}")
    path, text = assignment.split("=", 1)
    parts = path.strip().split(".")
    cfg = copy.deepcopy(cfg)
    value = _parse_value(text.strip())
    if parts[0] in cfg and not isinstance(cfg[parts[0]], (dict, list)):
        raise ConfigError(f"config section {parts[0]!r} must be a table, got {cfg[parts[0]]!r}")
    if parts[0] == "gauges":
        if not isinstance(cfg.get("gauges", []), list):
            raise ConfigError("gauges must be an array of tables ([[gauges]])")
        if len(parts) != 3:
            raise ConfigError(f"--set gauges path must be gauges.INDEX_OR_NAME.KEY, got {path!r}")
        gauges = cfg.get("gauges", [])
        idx = next((i for i, g in enumerate(gauges) if g.get("name") == parts[1]), None)
        if idx is None and parts[1].isdigit() and int(parts[1]) < len(gauges):
            idx = int(parts[1])
        if idx is None:
            raise ConfigError(f"--set {path}: no gauge {parts[1]!r}")
        if parts[2] not in SCHEMA["gauges"]:
            raise ConfigError(f"--set {path}: unknown config key gauges.{parts[2]}")
        gauges[idx][parts[2]] = value
        return cfg
    if parts[:2] == ["wing", "layers"]:
        layers = cfg.get("wing", {}).get("layers", [])
        if len(parts) != 4:
            raise ConfigError(f"--set layer path must be wing.layers.INDEX_OR_NAME.KEY, "
                              f"got {path!r}")
        idx = next((i for i, la in enumerate(layers) if la.get("name") == parts[2]), None)
        if idx is None and parts[2].isdigit() and int(parts[2]) < len(layers):
            idx = int(parts[2])
        if idx is None:
            raise ConfigError(f"--set {path}: no layer {parts[2]!r}")
        if parts[3] not in LAYER_SCHEMA:
            raise ConfigError(f"--set {path}: unknown config key wing.layers.{parts[3]}")
        layers[idx][parts[3]] = value
        return cfg
    if parts[:2] == ["kinematics", "body_rotation"]:
        if len(parts) != 3 or parts[2] not in BODY_ROTATION_SCHEMA:
            raise ConfigError(f"--set {path}: unknown config key {path!r} "
                              f"(known: {', '.join(BODY_ROTATION_SCHEMA)})")
        if BODY_ROTATION_SCHEMA[parts[2]] == LIST and not isinstance(value, list):
            raise ConfigError(f"--set {path}: expects a list such as [0, 0, 1]")
        cfg.setdefault("kinematics", {}).setdefault("body_rotation", {})[parts[2]] = value
        return cfg
    if len(parts) != 2 or parts[0] not in SCHEMA:
        raise ConfigError(f"--set {path}: unknown config key {path!r}")
    section, key = parts
    if key not in SCHEMA[section]:
        raise ConfigError(f"--set {path}: unknown config key {path!r}")
    if SCHEMA[section][key] in (NUMBERS, LIST) and _is_number(value):
        value = [value] if SCHEMA[section][key] == LIST else value
    cfg.setdefault(section, {})[key] = value
    return cfg


def to_toml(cfg: dict) -> str:
    """Serialise a config dict (as produced by `load_config`) to TOML text."""

    def fmt(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, list):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        return repr(v)

    lines = []
    for section, body in cfg.items():
        if section == "gauges":
            for g in body:
                lines.append("[[gauges]]")
                lines += [f"{k} = {fmt(v)}" for k, v in g.items()]
                lines.append("")
        else:
            lines.append(f"[{section}]")
            lines += [f"{k} = {fmt(v)}" for k, v in body.items()
                      if k != "layers" and not isinstance(v, dict)]
            lines.append("")
            for k, v in body.items():
                if isinstance(v, dict):
                    lines.append(f"[{section}.{k}]")
                    lines += [f"{kk} = {fmt(vv)}" for kk, vv in v.items()]
                    lines.append("")
            for la in body.get("layers", []) if section == "wing" else []:
                lines.append("[[wing.layers]]")
                lines += [f"{k} = {fmt(v)}" for k, v in la.items()]
                lines.append("")
    return "\n".join(lines)
