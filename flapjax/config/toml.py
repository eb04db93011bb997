"""Reading configs (TOML files or preset names), `--set PATH=VALUE`, and writing TOML."""

from __future__ import annotations

import copy
import re
import tomllib
from pathlib import Path

from .._io import read_text
from ..errors import InputError
from ..params import REGISTRY, lookup
from .published import CONFIGS as PRESETS
from .schema import BODY_ROTATION_SCHEMA, LAYER_SCHEMA, LIST, NUMBERS, SCHEMA, _is_number


def _families() -> list[str]:
    """The preset names up to their first '-' (one entry per wing, in order)."""
    return list(dict.fromkeys(n.split("-")[0] for n in PRESETS))


def load_config(source: str | Path) -> dict:
    """A config dict from a TOML file path or a preset name (see `flapjax.presets.PRESETS`)."""
    name = str(source)
    if name in PRESETS:
        return PRESETS[name]()
    path = Path(name)
    if not path.is_file():
        raise InputError(
            f"CONFIG {name!r} is neither a file nor a preset (presets: "
            f"{', '.join(_families())}, each with variants: `flapjax presets` lists them)"
        )
    text = read_text(path, "config")
    try:
        cfg = tomllib.loads(text)
        table = cfg.get("modes", {}).get("table") if isinstance(cfg.get("modes"), dict) else None
        if isinstance(table, str) and not Path(table).is_absolute():
            cfg["modes"]["table"] = str(path.parent / table)
        return cfg
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: invalid TOML: {e}") from None
    except RecursionError:
        raise InputError(f"{path}: invalid TOML: arrays or tables nested too deeply") from None


def _parse_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # bare strings: aero.coupling=one-way
    except RecursionError:
        raise InputError(f"--set value nested too deeply: {text[:30]!r}...") from None


def apply_set(cfg: dict, assignment: str) -> dict:
    """Return a copy of `cfg` with one `PATH=VALUE` applied (`aero.C=2.5`, `gauges.0.y=3e-3`).

    A name of `flapjax.params.REGISTRY` is checked against its range, and a model path or
    unit alias of a config key is converted to that key's units
    (`kinematics.amplitude=0.5` [rad] sets `kinematics.amplitude_deg`). `NAME[k]=VALUE` sets
    entry k of a list-valued key (`modes.damping_ratio[1]=0.02`)."""
    if "=" not in assignment:
        raise InputError(f"--set expects PATH=VALUE, got {assignment!r}")
    path, text = assignment.split("=", 1)
    path = path.strip()
    cfg = copy.deepcopy(cfg)
    value = _parse_value(text.strip())
    if "[" in path:
        return _apply_indexed(cfg, path, value)
    param = lookup(path)
    if param is not None and _numbers(value):
        param.check(value)
        if param.config != param.name:  # another spelling of a config key: convert
            scale = param.factor / REGISTRY[param.config].factor
            value = [v * scale for v in value] if isinstance(value, list) else value * scale
            path = param.config
    parts = path.split(".")
    if parts[0] in cfg and not isinstance(cfg[parts[0]], (dict, list)):
        raise InputError(f"config section {parts[0]!r} must be a table, got {cfg[parts[0]]!r}")
    if parts[0] == "gauges":
        if not isinstance(cfg.get("gauges", []), list):
            raise InputError("gauges must be an array of tables ([[gauges]])")
        if len(parts) != 3:
            raise InputError(f"--set gauges path must be gauges.INDEX_OR_NAME.KEY, got {path!r}")
        gauges = cfg.get("gauges", [])
        idx = next((i for i, g in enumerate(gauges) if g.get("name") == parts[1]), None)
        if idx is None and parts[1].isdigit() and int(parts[1]) < len(gauges):
            idx = int(parts[1])
        if idx is None:
            raise InputError(f"--set {path}: no gauge {parts[1]!r}")
        if parts[2] not in SCHEMA["gauges"]:
            raise InputError(f"--set {path}: unknown config key gauges.{parts[2]}")
        gauges[idx][parts[2]] = value
        return cfg
    if parts[:2] == ["wing", "layers"]:
        layers = cfg.get("wing", {}).get("layers", [])
        if len(parts) != 4:
            raise InputError(f"--set layer path must be wing.layers.INDEX_OR_NAME.KEY, "
                              f"got {path!r}")
        idx = next((i for i, la in enumerate(layers) if la.get("name") == parts[2]), None)
        if idx is None and parts[2].isdigit() and int(parts[2]) < len(layers):
            idx = int(parts[2])
        if idx is None:
            raise InputError(f"--set {path}: no layer {parts[2]!r}")
        if parts[3] not in LAYER_SCHEMA:
            raise InputError(f"--set {path}: unknown config key wing.layers.{parts[3]}")
        layers[idx][parts[3]] = value
        return cfg
    if parts[:2] == ["kinematics", "body_rotation"]:
        if len(parts) != 3 or parts[2] not in BODY_ROTATION_SCHEMA:
            raise InputError(f"--set {path}: unknown config key {path!r} "
                              f"(known: {', '.join(BODY_ROTATION_SCHEMA)})")
        if BODY_ROTATION_SCHEMA[parts[2]] == LIST and not isinstance(value, list):
            raise InputError(f"--set {path}: expects a list such as [0, 0, 1]")
        cfg.setdefault("kinematics", {}).setdefault("body_rotation", {})[parts[2]] = value
        return cfg
    if len(parts) != 2 or parts[0] not in SCHEMA:
        raise InputError(f"--set {path}: unknown config key {path!r}")
    section, key = parts
    if key not in SCHEMA[section]:
        raise InputError(f"--set {path}: unknown config key {path!r}")
    if SCHEMA[section][key] in (NUMBERS, LIST) and _is_number(value):
        value = [value] if SCHEMA[section][key] == LIST else value
    cfg.setdefault(section, {})[key] = value
    return cfg


_INDEXED = re.compile(r"^([A-Za-z_][A-Za-z0-9_.]*)\[(\d+)\]$")


def _apply_indexed(cfg: dict, path: str, value) -> dict:
    """Set entry k of a list-valued config key from `NAME[k]=VALUE` (`modes.damping_ratio[1]`);
    NAME is a registered parameter, checked and converted to the config key's units. A scalar
    config value is broadcast to `modes.count` entries first."""
    m = _INDEXED.match(path)
    param = lookup(m.group(1)) if m else None
    if param is None or param.config is None or param.config not in REGISTRY:
        raise InputError(f"--set {path}: unknown config key {path!r} (an index [k] is allowed "
                         "for list-valued parameters such as modes.damping_ratio[1])")
    section, key = param.config.split(".", 1)
    if SCHEMA.get(section, {}).get(key) not in (NUMBERS, LIST):
        raise InputError(f"--set {path}: {param.config} is not a list; drop the index [k]")
    if not _is_number(value):
        raise InputError(f"--set {path}: expects one number, got {value!r}")
    param.check(value, name=path)
    value = value * param.factor / REGISTRY[param.config].factor  # to the config key's units
    index = int(m.group(2))
    body = cfg.setdefault(section, {})
    if not isinstance(body, dict):
        raise InputError(f"config section {section!r} must be a table, got {body!r}")
    current = body.get(key, 0.0 if param.config == "modes.damping_ratio" else None)
    if _is_number(current):
        count = cfg.get("modes", {}).get("count") if section == "modes" else None
        if not isinstance(count, int) or isinstance(count, bool):
            raise InputError(f"--set {path}: {param.config} is one number and modes.count is "
                             "not set; give the whole list instead")
        current = [current] * count
    if not isinstance(current, list):
        raise InputError(f"--set {path}: {param.config} is not set; give the whole list instead")
    if index >= len(current):
        raise InputError(f"--set {path}: index {index} out of range for {param.config} "
                         f"({len(current)} entries)")
    current = list(current)
    current[index] = value
    body[key] = current
    return cfg


def _numbers(value) -> bool:
    return _is_number(value) or (isinstance(value, list) and bool(value)
                                 and all(_is_number(v) for v in value))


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
            tables = [k for k, v in body.items()  # arrays of tables: wing.layers,
                      if isinstance(v, list) and v and all(isinstance(t, dict) for t in v)]
            lines += [f"{k} = {fmt(v)}" for k, v in body.items()  # modes.chordwise_beams
                      if k != "layers" and k not in tables and not isinstance(v, dict)]
            lines.append("")
            for k, v in body.items():
                if isinstance(v, dict):
                    lines.append(f"[{section}.{k}]")
                    lines += [f"{kk} = {fmt(vv)}" for kk, vv in v.items()]
                    lines.append("")
            for k in tables:
                for la in body[k]:
                    lines.append(f"[[{section}.{k}]]")
                    lines += [f"{kk} = {fmt(vv)}" for kk, vv in la.items()]
                    lines.append("")
    return "\n".join(lines)
