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
    [modes]       source = "cantilever" | "beam" | "plate" | "table", count,
                  natural_frequency_hz (optional list), damping_ratio (number or list),
                  quadrature_points, elements (beam, plate: spanwise), chord_elements (plate),
                  chord_points, table (CSV path, relative to the config
                  file), normalise = "apply" | "check" | "none" (table),
                  torsion = "st-venant" | "plate" (beam), mass_proportional_damping,
                  support = "root" | "rod" and stub_length [m] (plate: a bare rod stub
                  clamped at the root, the plate free at its own root),
                  select (0-based indices of the modes kept of the `count` lowest; the
                  measured frequencies and damping lists then have one value per kept mode),
                  beam_layers (plate: names of rect layers built as beam stiffeners on their
                  mesh line instead of laminate regions, e.g. a leading-edge strip)
    [[modes.chordwise_beams]] (plate) name, station (span fraction), diameter,
                  youngs_modulus, density, shear_modulus, poisson_ratio, start, end (chord
                  fractions from the leading edge), side = "top" | "bottom" | "mid": round
                  rods across the chord (`flapjax.modes.stiffener.ChordwiseBeam`)
    [kinematics]  type = "sinusoidal" | "stroke-deviation-pitch" | "flapping-rotor",
                  frequency_hz; sinusoidal: amplitude_deg, heave_amplitude (root heave [m],
                  003_...txt eq. 2); stroke-deviation-pitch: amplitude_deg (stroke),
                  stroke_shape = "sine" | "triangular", stroke_sharpness (K), pitch_deg,
                  pitch_shape = "sine" | "square", pitch_sharpness (C), pitch_timing_deg,
                  pitch_offset_deg, deviation_deg, deviation_phase_deg; flapping-rotor
                  (002_...txt eqs. 1-2): amplitude_deg (Phi, peak to peak), rotation_hz,
                  pitch_down_deg, pitch_up_deg, pitch_duration; every type: flight_velocity =
                  [U_x, U_y, U_z] (body axes [m/s]; the body's flight, the free stream is its
                  opposite; absent or zero: hover)
    [kinematics.body_rotation]  axis = [x, y, z], rate_hz (constant, rev/s) or
                  amplitude_deg and frequency_hz (periodic); frame = "inertial" (exact,
                  default) | "wing" (body rate fixed in wing axes, 004_...txt eq. 3.20)
    [aero]        model = "vacuum" | "normal-drag" | "quasi-steady", C, density,
                  coupling = "two-way" | "one-way", linearised (normal-drag),
                  terms = ["translational", "rotational", "added-mass"] (quasi-steady; add
                  "suction" for attached flow: the blend of the translational force with the
                  thin-airfoil normal force and the leading-edge suction, and
                  "pitch-added-mass" for Theodorsen's non-circulatory pi rho b^2 U alpha'),
                  sign_width [m/s] (quasi-steady: smooths sgn(v_z) of eq. 1.9 as tanh;
                  default 0.05, 0 is eq. 1.9 as printed),
                  stall_angle_deg (20), stall_width_deg (10) (the attached/separated blend),
                  suction_efficiency (1), aspect_ratio (of the wing pair; the finite-span
                  lift slope of the attached flow, Helmbold; absent: strip theory),
                  span_efficiency (1: elliptic loading; the induced drag C_L^2/(pi e A),
                  `flapjax.aero.lifting_line_efficiency` computes e of a planform),
                  load_shape = "surface" | "chord-line" (quasi-steady: the field the strip
                  pressure is projected on; `flapjax.aero.QuasiSteady`),
                  circulation_lag = true | false (Wagner/Jones states), separation_lag =
                  true | false (Leishman-Beddoes delay of the blend; needs circulation_lag)
    [solver]      steps_per_period (optional, default 128)

Every error is a `InputError` with a one-line message naming the key and the value. The
ranges of named values (`wing.thickness` positive, `aero.C` non-negative, ...) are those of
`flapjax.params.REGISTRY`.
"""

from __future__ import annotations

import math

from .. import limits
from ..errors import InputError
from ..modes.base import check_select
from ..modes.plate import PLATE_CHORD_ELEMENTS, PLATE_ELEMENTS, check_plate_size
from ..modes.stiffener import chordwise_beams
from ..params import REGISTRY
from ..wing import RESERVED_NAMES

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
#: optional quasi-steady terms (not in the default `terms`)
QS_EXTRA_TERMS = ("suction", "pitch-added-mass")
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
        "chord_elements": INT, "select": LIST, "support": STR, "stub_length": NUMBER,
        "chordwise_beams": TABLES, "beam_layers": STRS,
    },
    "kinematics": {
        "type": STR, "frequency_hz": NUMBER, "amplitude_deg": NUMBER, "heave_amplitude": NUMBER,
        "stroke_shape": STR, "stroke_sharpness": NUMBER, "pitch_deg": NUMBER,
        "pitch_shape": STR, "pitch_sharpness": NUMBER, "pitch_timing_deg": NUMBER,
        "pitch_offset_deg": NUMBER, "deviation_deg": NUMBER, "deviation_phase_deg": NUMBER,
        "rotation_hz": NUMBER, "pitch_down_deg": NUMBER, "pitch_up_deg": NUMBER,
        "pitch_duration": NUMBER, "body_rotation": TABLE, "flight_velocity": LIST,
    },
    "aero": {"model": STR, "C": NUMBER, "density": NUMBER, "coupling": STR, "linearised": BOOL,
             "terms": STRS, "sign_width": NUMBER, "circulation_lag": BOOL,
             "separation_lag": BOOL, "stall_angle_deg": NUMBER, "stall_width_deg": NUMBER,
             "suction_efficiency": NUMBER, "aspect_ratio": NUMBER, "span_efficiency": NUMBER,
             "load_shape": STR},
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
    ("modes", "source"): ("cantilever", "beam", "plate", "table"),
    ("modes", "support"): ("root", "rod"),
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
        raise InputError(f"{key} must be {article} {kind}, got {value!r}")
    if kind in (NUMBER, NUMBERS, LIST):
        vals = value if isinstance(value, list) else [value]
        if not all(math.isfinite(float(v)) for v in vals):
            raise InputError(f"{key} must be finite, got {value!r}")


def validate(cfg: dict) -> dict:
    """Check keys, types, choices and value ranges of a config dict; return it unchanged.

    Phases, each raising a one-line `InputError` naming the key: keys and types of every
    table, the required sections and keys, then the values of [wing], [modes], [kinematics]
    and [aero], the gauges and [solver]. The value ranges come from `flapjax.params.REGISTRY`.
    """
    if not isinstance(cfg, dict):
        raise InputError("config must be a TOML table")
    _check_keys(cfg)
    _check_required(cfg)
    _check_wing(cfg["wing"])
    _check_modes(cfg["modes"])
    _check_kinematics_and_aero(cfg["kinematics"], cfg["aero"])
    _check_gauges(cfg.get("gauges", []), cfg["wing"])
    steps = cfg.get("solver", {}).get("steps_per_period")
    if steps is not None and (steps < 16 or steps % 4):
        raise InputError(
            f"solver.steps_per_period must be a multiple of 4 and at least 16, got {steps!r}"
        )
    if steps is not None:
        limits.check("solver.steps_per_period", steps)
    return cfg


def _check_keys(cfg: dict) -> None:
    """Every section and key known, of its type and among its choices."""
    for section, body in cfg.items():
        if section not in SCHEMA:
            raise InputError(f"unknown config section {section!r} (known: {', '.join(SCHEMA)})")
        tables = body if section == "gauges" else [body]
        if section == "gauges" and not isinstance(body, list):
            raise InputError("gauges must be an array of tables ([[gauges]])")
        for i, table in enumerate(tables):
            where = f"gauges[{i}]" if section == "gauges" else section
            if not isinstance(table, dict):
                raise InputError(f"{where} must be a table, got {table!r}")
            for key, value in table.items():
                _check_key(section, where, key, value)
            for key in REQUIRED.get(section, ()):
                if key not in table:
                    raise InputError(f"missing config key {where}.{key}")


def _check_key(section: str, where: str, key: str, value) -> None:
    if key not in SCHEMA[section]:
        raise InputError(
            f"unknown config key {where}.{key} (known: {', '.join(SCHEMA[section])})"
        )
    _check_type(f"{where}.{key}", value, SCHEMA[section][key])
    if SCHEMA[section][key] == TABLES and key == "chordwise_beams":
        chordwise_beams(value, key=f"{where}.{key}")
    elif SCHEMA[section][key] == TABLES:
        _validate_layers(value)
    if SCHEMA[section][key] == TABLE:
        for sub, v in value.items():
            if sub not in BODY_ROTATION_SCHEMA:
                raise InputError(
                    f"unknown config key {where}.{key}.{sub} "
                    f"(known: {', '.join(BODY_ROTATION_SCHEMA)})")
            _check_type(f"{where}.{key}.{sub}", v, BODY_ROTATION_SCHEMA[sub])
    choices = CHOICES.get((section, key))
    if choices and value not in choices:
        raise InputError(f"{where}.{key} must be one of {', '.join(choices)}, got {value!r}")


def _check_required(cfg: dict) -> None:
    """The four sections, and the keys each aero model and mode source needs."""
    for section in ("wing", "modes", "kinematics", "aero"):
        if section not in cfg:
            raise InputError(f"missing config section [{section}]")
    aero = cfg["aero"]
    if aero["model"] == "quasi-steady":
        if "density" not in aero:
            raise InputError("missing config key aero.density (needed by quasi-steady)")
        known = QS_TERMS + QS_EXTRA_TERMS
        bad = [t for t in aero.get("terms", []) if t not in known]
        if bad:
            raise InputError(f"aero.terms: unknown term {bad[0]!r} (known: {', '.join(known)})")
        if "suction" in aero.get("terms", []) and "translational" not in aero["terms"]:
            raise InputError("aero.terms: 'suction' blends the 'translational' force with "
                             "attached flow; list both")
    if aero["model"] == "normal-drag":
        for key in ("C", "density"):
            if key not in aero:
                raise InputError(f"missing config key aero.{key} (needed by normal-drag)")
    w = cfg["wing"]
    if "mass" not in w and "density" not in w:
        raise InputError("missing config key wing.mass (or wing.density)")
    m = cfg["modes"]
    if m.get("source") == "table" and "table" not in m:
        raise InputError("missing config key modes.table (needed by source = 'table')")


def _check_wing(w: dict) -> None:
    # value ranges: one definition each, in flapjax.params.REGISTRY
    for key in ("span", "chord", "thickness", "youngs_modulus", "mass", "density"):
        if key in w:
            REGISTRY[f"wing.{key}"].check(w[key])
    for la in w.get("layers", []):
        for key in ("thickness", "width"):
            if key in la:
                REGISTRY[f"wing.layers.*.{key}"].check(
                    la[key], name=f"wing.layers.{la['name']}.{key}")
    REGISTRY["wing.root_offset"].check(w.get("root_offset", 0.0))


def _check_modes(m: dict) -> None:
    for key in ("elements", "chord_points", "chord_elements"):
        if key in m and m[key] < 1:
            raise InputError(f"modes.{key} must be at least 1, got {m[key]!r}")
    if m["count"] < 1:
        raise InputError(f"modes.count must be at least 1, got {m['count']!r}")
    for key in ("count", "quadrature_points", "elements", "chord_points"):
        if key in m:  # sizes that scale memory and time: flapjax.limits
            limits.check(f"modes.{key}", m[key])
    for key in ("support", "stub_length", "chord_elements", "chordwise_beams", "beam_layers"):
        if key in m and m.get("source") != "plate":
            raise InputError(f"modes.{key} applies to modes.source = \"plate\" only, not "
                             f"{m.get('source', 'cantilever')!r}")
    if m.get("source") == "plate":
        check_plate_size(m.get("elements", PLATE_ELEMENTS), m.get("chord_elements",
                                                                   PLATE_CHORD_ELEMENTS))
    kept, what = m["count"], f"modes.count = {m['count']}"
    if "select" in m:
        check_select(m["select"], m["count"])
        kept, what = len(m["select"]), f"the {len(m['select'])} modes of modes.select"
    zeta = m.get("damping_ratio", 0.0)
    REGISTRY["modes.damping_ratio"].check(zeta)
    if isinstance(zeta, list) and len(zeta) != kept:
        raise InputError(f"modes.damping_ratio has {len(zeta)} values for {what}")
    fn = m.get("natural_frequency_hz")
    if fn is not None:
        if len(fn) != kept:
            raise InputError(f"modes.natural_frequency_hz has {len(fn)} values for {what}")
        REGISTRY["modes.natural_frequency_hz"].check(fn)
    qp = m.get("quadrature_points")
    if qp is not None and qp < 2:
        raise InputError(f"modes.quadrature_points must be at least 2, got {qp!r}")


def _check_kinematics_and_aero(k: dict, aero: dict) -> None:
    REGISTRY["kinematics.frequency_hz"].check(k["frequency_hz"])
    REGISTRY["kinematics.amplitude_deg"].check(k["amplitude_deg"])
    if "flight_velocity" in k and len(k["flight_velocity"]) != 3:
        raise InputError(f"kinematics.flight_velocity must have 3 values [U_x, U_y, U_z] (m/s), "
                         f"got {k['flight_velocity']!r}")
    for key in ("C", "density"):
        if key in aero:
            REGISTRY[f"aero.{key}"].check(aero[key])
    stall, width = aero.get("stall_angle_deg", 20.0), aero.get("stall_width_deg", 10.0)
    if not (0.0 < width <= stall <= 90.0 - width):
        raise InputError(f"aero.stall_angle_deg and aero.stall_width_deg must satisfy 0 < width "
                         f"<= angle <= 90 - width, got {stall!r} and {width!r}")
    eta = aero.get("suction_efficiency", 1.0)
    if not 0.0 <= eta <= 1.0:
        raise InputError(f"aero.suction_efficiency must be in [0, 1], got {eta!r}")
    if "aspect_ratio" in aero and not aero["aspect_ratio"] > 0:
        raise InputError(f"aero.aspect_ratio must be positive, got {aero['aspect_ratio']!r}")
    e = aero.get("span_efficiency", 1.0)
    if not 0.0 < e <= 1.0:
        raise InputError(f"aero.span_efficiency must be in (0, 1], got {e!r}")


#: largest gauge grid height above the plate surface [m]: a foil gauge's grid lies within a
#: fraction of a millimetre of the surface; a centimetre is generous.
MAX_GRID_HEIGHT = 0.01


def _check_gauges(gauges: list, w: dict) -> None:
    """Names unique and not reserved, lengths positive, every grid on the wing."""
    names = []
    for i, g in enumerate(gauges):
        if g["name"] in RESERVED_NAMES:
            raise InputError(f"gauges[{i}].name {g['name']!r} is reserved for the tip output")
        if g["length"] <= 0:
            raise InputError(f"gauges[{i}].length must be positive, got {g['length']!r}")
        lo, hi = g["y"] - g["length"] / 2, g["y"] + g["length"] / 2
        if lo < -1e-12 or hi > w["span"] + 1e-12:
            raise InputError(
                f"gauges[{i}] ({g['name']!r}) y={g['y']!r} with length {g['length']!r} lies off "
                f"the wing (grid [{lo:g}, {hi:g}] m, span {w['span']:g} m)"
            )
        if g["name"] in names:
            raise InputError(f"gauges[{i}].name {g['name']!r} is used twice")
        h = g.get("grid_height", 0.0)
        if not 0.0 <= h <= MAX_GRID_HEIGHT:
            raise InputError(f"gauges[{i}].grid_height must be in [0, {MAX_GRID_HEIGHT:g}] m "
                              f"(the grid's height above the plate surface), got {h!r}")
        x = g.get("x", 0.0)
        if abs(x) > w["span"]:
            raise InputError(f"gauges[{i}].x = {x!r} m lies off the wing (span {w['span']:g} m)")
        names.append(g["name"])


def _validate_layers(layers) -> None:
    for i, la in enumerate(layers):
        where = f"wing.layers[{i}]"
        for key, value in la.items():
            if key not in LAYER_SCHEMA:
                raise InputError(f"unknown config key {where}.{key} "
                                  f"(known: {', '.join(LAYER_SCHEMA)})")
            _check_type(f"{where}.{key}", value, LAYER_SCHEMA[key])
        for key in ("name", "thickness", "youngs_modulus", "density"):
            if key not in la:
                raise InputError(f"missing config key {where}.{key}")
        for key in ("shape", "side"):
            choices = {"shape": ("rect", "round"), "side": ("top", "bottom", "mid")}[key]
            if key in la and la[key] not in choices:
                raise InputError(f"{where}.{key} must be one of {', '.join(choices)}, "
                                  f"got {la[key]!r}")
