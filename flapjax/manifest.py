"""One-command calibration: a manifest of raw records -> harmonic table -> joint fit of C, zeta.

A manifest is a TOML file (`flapjax calibrate MANIFEST.toml`):

```toml
model = "mohren2015-beam"          # preset name or config TOML (relative to the manifest)
set = ["aero.model=normal-drag"]   # optional --set overrides of the model config
steps = 60                         # optional: Adam steps before Gauss-Newton (default 60)
orders = [1, 3]                    # harmonics fitted (default [1, 3])

[params]                           # the fitted names and their bounds (units of the name)
"aero.C" = [0.1, 20.0]
"modes.damping_ratio" = [1e-4, 0.3]   # or [] for the parameter's own range

[defaults]                         # conditions shared by the records (each may override)
channel = "A0"
gauge = "left"                     # the model's gauge this channel measures
time_column = "micros"                # default "auto": the first column whose name says time
time_unit = "us"                   # default "auto": from the column's name (micros = us)
delimiter = ","                    # default "auto": , ; tab or space, from the header line
units = "counts"                   # or "microstrain"
window_s = 5.0
bridge = { bridge = "quarter", gauge_factor = 2.0, excitation = 5.0, adc_bits = 10,
           vref = 5.0, gain = 1000.0, offset = 2.5 }   # a record's bridge keys override these

[[records]]
file = "run_10hz.csv"              # relative to the manifest
frequency_hz = 10.0                # nominal drive frequency (the actual one is measured)
amplitude_deg = 15.0               # stroke amplitude of this record
rotation_hz = 3.0                  # optional rig rotation (noted; see below)
# start_s, stop_s, window_s, channel, gauge, units, bridge, all_windows, holdout = true

[[records]]
kind = "ringdown"                  # a free decay: every decay is found and fitted
file = "decay.csv"                 # or, instead of a file: natural_frequency_hz, damping_ratio,
                                   #   damping_ratio_std (measured elsewhere)
```

What `run` does (`flapjax.signal.windowed_harmonics`, `flapjax.ringdown.fit_decays`):

- a flapping record: its steady windows only (start-up, run-out and outliers rejected, with
  reasons), the measured fundamental as the row's frequency, the record's `amplitude_deg` as a
  per-row condition, and per harmonic the mean peak-to-peak over the steady windows with the
  standard error of that mean ($s/\\sqrt{W}$, W windows) as the row's std. A record with
  `holdout = true` is analysed and compared with the fitted model but not fitted (a
  validation record).
- a ring-down record: the median natural frequency and damping ratio over its accepted decays
  (std: the spread over decays, 1.4826 MAD / sqrt(n), or the fits' standard error for one
  decay). The damping ratio enters the fit as an observation of a fitted
  `modes.damping_ratio` (a ring-down in still air or vacuum measures the structural damping
  when the aerodynamic part is small, which the summary's damping-vs-amplitude fit shows); the
  natural frequency is compared with the model's first mode, and a difference above 5 % is a
  warning.
- a rig rotation the model lacks is a warning (the harmonic at the flapping frequency is
  compared as without rotation; `004_...txt` finds no significant effect of constant
  rotation on it).

Every bad key or value is a one-line `InputError` naming the manifest and the key
(`records[2].channel`).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._io import excerpt, read_text
from .calibration import HarmonicData, calibrate, predict
from .config import apply_set, build_model, load_config
from .data import BRIDGES, DELIMITERS, TIME_UNITS, Bridge, read_csv
from .errors import InputError
from .params import resolve
from .ringdown import fit_decays
from .signal import windowed_harmonics

TOP_KEYS = {"model", "set", "steps", "orders", "params", "defaults", "records", "out",
            "steps_per_period"}
RECORD_KEYS = {"file", "kind", "name", "frequency_hz", "amplitude_deg", "rotation_hz",
               "channel", "gauge", "time_column", "time_unit", "delimiter", "units", "window_s",
               "start_s",
               "stop_s", "bridge", "all_windows", "holdout", "natural_frequency_hz",
               "damping_ratio", "damping_ratio_std"}
DEFAULT_KEYS = RECORD_KEYS - {"file", "name", "natural_frequency_hz", "damping_ratio",
                              "damping_ratio_std", "holdout"}
BRIDGE_KEYS = {"bridge", "gauge_factor", "excitation", "adc_bits", "vref", "gain", "offset"}
#: a ring-down natural frequency this far from the model's first mode is a warning
NATURAL_FREQUENCY_TOL = 0.05


@dataclass
class RecordSpec:
    """One record of a manifest, checked (paths resolved, units named)."""

    index: int
    name: str
    kind: str
    file: Path | None
    options: dict


@dataclass
class Manifest:
    """A checked calibration manifest (`load_manifest`)."""

    path: Path
    config: dict
    params: list
    bounds: dict
    orders: tuple
    steps: int
    steps_per_period: int
    records: list
    out: Path | None = None


@dataclass
class RecordAnalysis:
    """What the analysis of one record gave: `table` (`flapjax.signal.HarmonicTable`) of a
    flapping record or `ringdown` (`flapjax.ringdown.RingdownAnalysis`), the rows it adds
    (dicts), its warnings, and `t`/`x` for the figure."""

    spec: RecordSpec
    table: object = None
    ringdown: object = None
    rows: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    observation: dict | None = None
    summary: dict = field(default_factory=dict)
    t: np.ndarray | None = None
    x: np.ndarray | None = None


def _err(path, key, msg):
    return InputError(f"{path}: {key}: {msg}")


def _number(path, key, v, *, positive=False, non_negative=False, integer=False):
    ok = isinstance(v, (int, float)) and not isinstance(v, bool)
    if integer:
        ok = isinstance(v, int) and not isinstance(v, bool)
    if ok:
        ok = math.isfinite(v) and (not positive or v > 0) and (not non_negative or v >= 0)
    if not ok:
        rule = ("a positive integer" if integer and positive else "a non-negative integer"
                if integer else "a positive number" if positive else
                "a non-negative number" if non_negative else "a finite number")
        raise _err(path, key, f"must be {rule}, got {excerpt(v)}")
    return v


def _string(path, key, v, choices=None):
    if not isinstance(v, str) or not v:
        raise _err(path, key, f"must be a non-empty string, got {excerpt(v)}")
    if choices is not None and v not in choices:
        raise _err(path, key, f"must be one of {', '.join(choices)}, got {excerpt(v)}")
    return v


def _unknown(path, where, keys, known):
    bad = sorted(set(keys) - known)
    if bad:
        raise _err(path, f"{where}{bad[0]}", f"unknown key (known: {', '.join(sorted(known))})")


def load_manifest(path) -> Manifest:
    """Read and check a calibration manifest (module doc); a one-line `InputError` names the
    first bad key."""
    path = Path(path)
    text = read_text(path, "manifest")
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: invalid TOML: {str(e).splitlines()[0]}") from None
    _unknown(path, "", d, TOP_KEYS)
    if "model" not in d:
        raise _err(path, "model", "missing (a preset name or a config TOML file)")
    model = _string(path, "model", d["model"])
    source = path.parent / model if (path.parent / model).is_file() else model
    try:
        cfg = load_config(source)
        sets = d.get("set", [])
        if not isinstance(sets, list) or not all(isinstance(s, str) for s in sets):
            raise _err(path, "set", "must be a list of 'PATH=VALUE' strings")
        for s in sets:
            cfg = apply_set(cfg, s)
    except InputError as e:
        raise InputError(f"{path}: model: {e}") from None
    params, bounds = _params(path, d.get("params"))
    orders = d.get("orders", [1, 3])
    if not (isinstance(orders, list) and orders and all(
            isinstance(k, int) and not isinstance(k, bool) and k >= 1 for k in orders)):
        raise _err(path, "orders", f"must be a list of positive integers, got {excerpt(orders)}")
    steps = _number(path, "steps", d.get("steps", 60), integer=True, non_negative=True)
    spp = _number(path, "steps_per_period", d.get("steps_per_period", 128), integer=True,
                  positive=True)
    defaults = d.get("defaults", {})
    if not isinstance(defaults, dict):
        raise _err(path, "defaults", "must be a table")
    _unknown(path, "defaults.", defaults, DEFAULT_KEYS)
    records = d.get("records")
    if not isinstance(records, list) or not records:
        raise _err(path, "records", "missing: give at least one [[records]] table")
    specs = [_record(path, i, r, defaults) for i, r in enumerate(records)]
    names = [s.name for s in specs]
    for n in names:
        if names.count(n) > 1:
            raise _err(path, "records", f"two records are named {n!r}: give each a `name`")
    if not any(s.kind == "flapping" and not s.options["holdout"] for s in specs):
        raise _err(path, "records", "no flapping record to fit (all are ring-downs or holdout)")
    out = d.get("out")
    if out is not None:
        out = path.parent / _string(path, "out", out)
    return Manifest(path=path, config=cfg, params=params, bounds=bounds,
                    orders=tuple(sorted(set(orders))), steps=steps, steps_per_period=spp,
                    records=specs, out=out)


def _params(path, p):
    if p is None:
        return ["aero.C", "modes.damping_ratio"], {}
    if not isinstance(p, dict) or not p:
        raise _err(path, "params", "must be a table NAME = [LOWER, UPPER] (or [] for no "
                                   "bounds)")
    names, bounds = [], {}
    for name, b in p.items():
        names.append(name)
        if b in ([], True):
            continue
        if not (isinstance(b, list) and len(b) == 2 and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) for x in b)):
            raise _err(path, f"params.{name}", f"must be [LOWER, UPPER] or [], got {excerpt(b)}")
        bounds[name] = (float(b[0]), float(b[1]))
    return names, bounds


def _record(path, i, r, defaults) -> RecordSpec:
    where = f"records[{i}]"
    if not isinstance(r, dict):
        raise _err(path, where, "must be a table")
    _unknown(path, f"{where}.", r, RECORD_KEYS)
    o = {"kind": "flapping", "channel": None, "gauge": None, "time_column": "auto",
         "time_unit": "auto", "delimiter": "auto", "units": "counts", "window_s": 5.0,
         "start_s": None, "stop_s": None, "bridge": {}, "all_windows": False, "holdout": False,
         "frequency_hz": None, "amplitude_deg": None, "rotation_hz": 0.0}
    o.update(defaults)
    o.update(r)
    if isinstance(defaults.get("bridge"), dict) and isinstance(r.get("bridge"), dict):
        o["bridge"] = {**defaults["bridge"], **r["bridge"]}  # a record's keys override
    kind = _string(path, f"{where}.kind", o["kind"], ("flapping", "ringdown"))
    given = all(k in r for k in ("natural_frequency_hz", "damping_ratio"))
    file = None
    if "file" in r:
        f = Path(_string(path, f"{where}.file", r["file"]))
        file = f if f.is_absolute() else path.parent / f
    elif not (kind == "ringdown" and given):
        raise _err(path, f"{where}.file", "missing" + (" (or give natural_frequency_hz and "
                                                      "damping_ratio)" if kind == "ringdown"
                                                      else ""))
    name = r.get("name", file.stem if file is not None else f"ringdown{i}")
    _string(path, f"{where}.name", name)
    for key in ("frequency_hz", "window_s"):
        if o[key] is not None:
            _number(path, f"{where}.{key}", o[key], positive=True)
    for key in ("amplitude_deg", "rotation_hz"):
        if o[key] is not None:
            _number(path, f"{where}.{key}", o[key], non_negative=True)
    for key in ("start_s", "stop_s"):
        if o[key] is not None:
            _number(path, f"{where}.{key}", o[key], non_negative=True)
    if o["start_s"] is not None and o["stop_s"] is not None and o["stop_s"] <= o["start_s"]:
        raise _err(path, f"{where}.stop_s", f"must be after start_s ({o['start_s']:g})")
    for key in ("all_windows", "holdout"):
        if not isinstance(o[key], bool):
            raise _err(path, f"{where}.{key}", f"must be true or false, got {excerpt(o[key])}")
    if kind == "flapping":
        if o["frequency_hz"] is None:
            raise _err(path, f"{where}.frequency_hz", "missing (the nominal drive frequency)")
        if o["amplitude_deg"] is None:
            raise _err(path, f"{where}.amplitude_deg", "missing (the stroke amplitude)")
    if file is not None:
        _string(path, f"{where}.channel", o["channel"])
        _string(path, f"{where}.time_column", o["time_column"])
        _string(path, f"{where}.time_unit", o["time_unit"], (*TIME_UNITS, "auto"))
        _string(path, f"{where}.delimiter", o["delimiter"], (*DELIMITERS, "auto"))
        _string(path, f"{where}.units", o["units"], ("counts", "microstrain"))
    if o["gauge"] is not None:
        _string(path, f"{where}.gauge", o["gauge"])
    b = o["bridge"]
    if not isinstance(b, dict):
        raise _err(path, f"{where}.bridge", "must be a table (bridge, gauge_factor, ...)")
    _unknown(path, f"{where}.bridge.", b, BRIDGE_KEYS)
    if "bridge" in b:
        _string(path, f"{where}.bridge.bridge", b["bridge"], BRIDGES)
    try:
        o["bridge"] = Bridge(**b)
    except (InputError, TypeError) as e:
        raise _err(path, f"{where}.bridge", str(e)) from None
    if kind == "ringdown" and given:
        for key in ("natural_frequency_hz", "damping_ratio_std"):
            if key in r:
                _number(path, f"{where}.{key}", r[key], positive=True)
        _number(path, f"{where}.damping_ratio", r["damping_ratio"], non_negative=True)
    return RecordSpec(index=i, name=name, kind=kind, file=file, options=o)


def check_model(manifest: Manifest):
    """The model of the manifest with its fitted names and gauges checked."""
    try:
        model = build_model(manifest.config)
    except InputError as e:
        raise InputError(f"{manifest.path}: model: {e}") from None
    for name in manifest.params:
        try:
            resolve(model, name)
        except InputError as e:
            raise InputError(f"{manifest.path}: params.{name}: {e}") from None
    gauges = model.modes.gauge_names
    if not gauges:
        raise InputError(f"{manifest.path}: model: has no strain gauge to compare with")
    for s in manifest.records:
        g = s.options["gauge"]
        if s.kind == "flapping" and g is not None and g not in gauges:
            raise _err(manifest.path, f"records[{s.index}].gauge",
                       f"{g!r} is not a gauge of the model ({', '.join(gauges)})")
    return model


def analyse(spec: RecordSpec, orders, path="manifest") -> RecordAnalysis:
    """Analyse one record (module doc): the harmonic rows or the ring-down observation."""
    o = spec.options
    a = RecordAnalysis(spec)
    where = f"records[{spec.index}] ({spec.name})"
    if spec.file is None:  # a ring-down measured elsewhere: the numbers given
        std = o.get("damping_ratio_std", max(0.1 * o["damping_ratio"], 1e-6))
        a.observation = {"natural_frequency_hz": o["natural_frequency_hz"],
                         "damping_ratio": o["damping_ratio"], "damping_ratio_std": std,
                         "decays": None}
        a.summary = dict(a.observation)
        return a
    try:
        rec = read_csv(spec.file, time_column=o["time_column"], time_unit=o["time_unit"],
                       units=o["units"], delimiter=o["delimiter"])
        micro = rec.strain(o["channel"], o["bridge"]) * 1e6
    except InputError as e:
        raise InputError(f"{path}: {where}: {e}") from None
    a.t, a.x = rec.t, micro
    try:
        if spec.kind == "ringdown":
            _ringdown(a, rec.t, micro, o)
        else:
            _flapping(a, rec.t, micro, o, orders)
    except InputError as e:
        raise InputError(f"{path}: {where}: {e}") from None
    return a


def _ringdown(a: RecordAnalysis, t, x, o):
    an = fit_decays(t, x, start=o["start_s"], stop=o["stop_s"])
    a.ringdown = an
    acc = an.accepted
    if not acc:
        reasons = "; ".join(d.reason for d in an.decays[:3]) or "no decay found"
        raise InputError(f"no accepted free decay ({reasons})")
    fn = np.array([d.natural_frequency_hz for d in acc])
    z = np.array([d.damping_ratio for d in acc])
    if len(acc) >= 3:
        std = 1.4826 * float(np.median(np.abs(z - np.median(z)))) / math.sqrt(len(acc))
        std = max(std, float(np.std(z, ddof=1)) / math.sqrt(len(acc)) / 3)
    else:
        std = float(np.sqrt(np.mean([d.stderr["damping_ratio"] ** 2 for d in acc])))
    a.observation = {"natural_frequency_hz": float(np.median(fn)),
                     "damping_ratio": float(np.median(z)),
                     "damping_ratio_std": max(std, 1e-6), "decays": len(acc),
                     "rejected": len(an.decays) - len(acc)}
    a.summary = dict(a.observation)


def _flapping(a: RecordAnalysis, t, x, o, orders):
    table = windowed_harmonics(t, x, orders=orders, window_s=o["window_s"], start_s=o["start_s"],
                               stop_s=o["stop_s"], nominal_hz=o["frequency_hz"],
                               all_windows=o["all_windows"])
    a.table = table
    W = len(table.frequency)
    if W < 2:
        raise InputError(f"{W} steady window of {o['window_s']:g} s: the standard error needs "
                         "at least 2 (a longer record or a shorter window_s)")
    se = table.std_pp / math.sqrt(W)
    for k, m, s in zip(orders, table.mean_pp, se, strict=True):
        a.rows.append({"record": a.spec.name, "frequency_hz": table.mean_frequency, "order": k,
                       "pp_microstrain": float(m), "std_microstrain": float(max(s, 1e-9)),
                       "gauge": o["gauge"], "amplitude_deg": float(o["amplitude_deg"]),
                       "windows": W, "holdout": o["holdout"]})
    f_nom = o["frequency_hz"]
    if abs(table.mean_frequency / f_nom - 1) > 0.2:
        a.warnings.append(f"{a.spec.name}: measured fundamental {table.mean_frequency:.3f} Hz "
                          f"is far from the nominal {f_nom:g} Hz")
    a.summary = {"frequency_hz": table.mean_frequency, "windows": W,
                 "rejected_windows": table.rejected}


def harmonic_rows(analyses, gauges) -> list:
    """All harmonic rows of the analyses, the gauge filled in (the model's first)."""
    rows = []
    for a in analyses:
        for r in a.rows:
            rows.append({**r, "gauge": r["gauge"] or gauges[0]})
    return rows


def table_csv(rows) -> str:
    """The harmonic table (the `flapjax fit` format plus `amplitude_deg`, `record`,
    `windows`, `holdout`)."""
    head = "frequency_hz,order,pp_microstrain,std_microstrain,gauge,amplitude_deg,record," \
           "windows,holdout"
    lines = [head]
    for r in rows:
        lines.append(f"{r['frequency_hz']:.6f},{r['order']},{r['pp_microstrain']:.6f},"
                     f"{r['std_microstrain']:.6f},{r['gauge']},{r['amplitude_deg']:.6g},"
                     f"{r['record']},{r['windows']},{int(r['holdout'])}")
    return "\n".join(lines) + "\n"


def _data(rows) -> HarmonicData:
    return HarmonicData(
        frequency_hz=np.array([r["frequency_hz"] for r in rows]),
        order=np.array([r["order"] for r in rows], dtype=int),
        pp=np.array([r["pp_microstrain"] for r in rows]),
        std=np.array([r["std_microstrain"] for r in rows]),
        gauge=[r["gauge"] for r in rows],
        conditions={"kinematics.amplitude_deg": np.array([r["amplitude_deg"] for r in rows])})


@dataclass
class CalibrationRun:
    """The outcome of `run`: the analyses, the harmonic rows, the fit (`CalibrationResult`),
    the model's prediction for the held-out rows and the warnings of the analyses."""

    manifest: Manifest
    model: object
    analyses: list
    rows: list
    fit: object
    holdout_predicted: np.ndarray
    warnings: list


def run(manifest: Manifest, progress=None) -> CalibrationRun:
    """Analyse every record, then fit the manifest's parameters to all fitted rows jointly.

    **Arguments:** a `Manifest`; `progress`: optional callable taking one line of text.

    **Returns:** `CalibrationRun`.
    """
    say = progress or (lambda s: None)
    model = check_model(manifest)
    gauges = model.modes.gauge_names
    analyses, warnings = [], []
    n = len(manifest.records)
    for i, spec in enumerate(manifest.records, 1):
        say(f"[{i}/{n}] {spec.kind} record {spec.name}: analysing")
        a = analyse(spec, manifest.orders, manifest.path)
        analyses.append(a)
        warnings += a.warnings
        if a.table is not None:
            say(f"[{i}/{n}]   {len(a.table.frequency)} steady windows at "
                f"{a.table.mean_frequency:.4f} Hz, {len(a.table.rejected)} rejected")
        if a.observation is not None:
            ob = a.observation
            say(f"[{i}/{n}]   f_n {ob['natural_frequency_hz']:.4f} Hz, zeta "
                f"{ob['damping_ratio']:.5f} +- {ob['damping_ratio_std']:.2g}"
                + (f" over {ob['decays']} decays" if ob.get("decays") else " (given)"))
        if spec.options["rotation_hz"] and spec.kind == "flapping":
            warnings.append(f"{spec.name}: rig rotation {spec.options['rotation_hz']:g} Hz is "
                            "not in the model; its harmonics are compared as without rotation")
    rows = harmonic_rows(analyses, gauges)
    fitted = [r for r in rows if not r["holdout"]]
    observations = _ringdown_observations(manifest, model, analyses, warnings)
    say(f"fitting {', '.join(manifest.params)} to {len(fitted)} rows"
        + (f" and {len(observations)} ring-down observation(s)" if observations else ""))
    fit = calibrate(model, _data(fitted), manifest.params, bounds=manifest.bounds,
                    steps=manifest.steps, steps_per_period=manifest.steps_per_period,
                    observations=observations)
    held = [r for r in rows if r["holdout"]]
    pred = np.zeros(0)
    if held:
        say(f"predicting {len(held)} held-out rows")
        pred = predict(fit.model, _data(held), steps_per_period=manifest.steps_per_period)
    return CalibrationRun(manifest, model, analyses, rows, fit, pred, warnings)


def _ringdown_observations(manifest, model, analyses, warnings) -> dict:
    obs = {}
    fn_model = float(np.asarray(model.modes.natural_frequency)[0]) / (2 * math.pi)
    for a in analyses:
        if a.observation is None:
            continue
        fn = a.observation["natural_frequency_hz"]
        if abs(fn / fn_model - 1) > NATURAL_FREQUENCY_TOL:
            warnings.append(f"{a.spec.name}: ring-down natural frequency {fn:.4g} Hz differs "
                            f"from the model's first mode {fn_model:.4g} Hz by "
                            f"{100 * (fn / fn_model - 1):+.1f} %")
        if "modes.damping_ratio" in manifest.params:
            if "modes.damping_ratio" in obs:
                warnings.append(f"{a.spec.name}: a second ring-down damping ratio is not used "
                                "(one observation per parameter)")
                continue
            obs["modes.damping_ratio"] = (a.observation["damping_ratio"],
                                          a.observation["damping_ratio_std"])
        else:
            warnings.append(f"{a.spec.name}: modes.damping_ratio is not fitted; the ring-down "
                            "damping ratio is reported only")
    return obs


__all__ = ["CalibrationRun", "Manifest", "RecordAnalysis", "analyse", "check_model",
           "load_manifest", "run", "table_csv"]
