"""Fuzz: malformed inputs of every kind, through every command (hypothesis).

Each example builds one command line in a fresh folder: a command, its config (a preset, or a
preset's TOML text mutated line by line or byte by byte), `--set` overrides drawn from every
schema key with bad values, input files (records, harmonic tables, mode tables, design files,
manifests) mutated from valid ones or replaced by special files (a FIFO, a folder, a device,
binary bytes, latin-1, UTF-16, links), flags with bad values, and output destinations that
cannot be written. It runs `flapjax.cli.main` in-process and allows two outcomes only:

- exit 2: exactly one line on stderr, `flapjax: error: ...`, at most `MAX_ERROR_CHARS` long,
  and no file in the folder created, changed or removed;
- exit 0 or 1: with `--json`, the last line of stdout is JSON without NaN or inf, and on exit 0
  without null outside the keys that are null by design (`NULL_OK`); on exit 1 no file is
  written; exit 1 says why on stderr.

Anything else fails the example: a traceback (any exception out of `main`), another exit code,
a run over `CASE_TIMEOUT_S`. Profiles (registered in conftest.py): the default (a quick pass
in the default suite) and `--hypothesis-profile=long` (thousands of cases). With
`FLAPJAX_FUZZ_REPORT=FILE.json` set, every case's command and outcome is tallied there (the
README's fuzz table comes from such a run).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import tempfile
import time
import traceback
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flapjax import cli
from flapjax.config import SCHEMA, to_toml
from flapjax.presets import PRESETS

CASE_TIMEOUT_S = 60
MAX_ERROR_CHARS = 400
#: keys whose value is null by design: no --out given, no plot, and the fit's quantities that
#: are not defined (standard errors with no residual dof, the condition number and correlation
#: of a singular Jacobian), each explained in the result's `warnings`.
NULL_OK = {"out", "plot", "windows_csv", "append", "stderr", "std", "reason", "correlation",
           "standard_errors", "posterior", "start_s", "stop_s", "lower", "upper",
           "condition_number", "matrix"}

REPORT: Counter = Counter()
FAILURES: list = []

# ---------------------------------------------------------------------------------------------
# the pools of bad values

BAD_TOKENS = ["nan", "inf", "-inf", "-1", "0", "-0", "1e300", "-1e300", "1e-300", "1e999", "abc",
              "", "[]", "[1, 2]", "[[1]]", "{a = 1}", "true", "'x'", "\"\"",
              "99999999999999999999999", "0.5", "3", "1e6", "-1e-9", "[nan]", "[0, 0, 0]",
              "[" * 40 + "]" * 40, "é", "1_000", "0x10", "=", "0.0001"]
CELL_TOKENS = ["nan", "inf", "-inf", "", "abc", "1e999", "-1", "0", "1e300", "-1e300", "1e-300",
               "\"", "1,2", "é", "0x1F", " ", "--", "1e", "3"]
FLOAT_FLAGS = ["nan", "inf", "-inf", "-1", "0", "1e300", "1e-300", "abc", "", "0.5", "5", "1e6"]
INT_FLAGS = ["-1", "0", "1", "2", "3", "abc", "1.5", "100000000", "99999999999999999999", ""]

CONFIG_KEYS = [f"{sec}.{key}" for sec, keys in SCHEMA.items() if sec != "gauges"
               for key in keys] + [f"gauges[0].{k}" for k in SCHEMA["gauges"]]
SET_PATHS = CONFIG_KEYS + ["wing.nope", "nope", "wing", "modes.damping_ratio[99]",
                           "modes.damping_ratio[-1]", "gauges[9].y", "aero.C.x", ".", "wing..span",
                           "kinematics.body_rotation.rate_hz", "kinematics.body_rotation.axis",
                           "wing.layers.patch.thickness", "modes.natural_frequency_hz[0]"]
PRESET_NAMES = ["schwab2019-air", "schwab2019-vacuum", "schwab2019-air-beam"]


def _config_text(name: str) -> str:
    return to_toml(PRESETS[name]())


def _record_text(kind: str = "flap") -> str:
    """A valid logger CSV: 12 Hz flapping strain (or a 22 Hz decay) in 10-bit counts, 630 Hz."""
    t = np.arange(0.0, 6.0, 1 / 630.0)
    if kind == "flap":
        x = 512 + 150 * np.sin(2 * np.pi * 12 * t) + 40 * np.sin(2 * np.pi * 36 * t + 1)
    else:
        x = 512 + 300 * np.exp(-0.02 * 2 * np.pi * 22 * t) * np.sin(2 * np.pi * 22 * t)
    rows = "\n".join(f"{int(ti * 1e6)},{int(round(xi))},{int(round(1023 - xi))}"
                     for ti, xi in zip(t, x, strict=True))
    return "micros,A0,A1\n" + rows + "\n"


TABLE_TEXT = ("frequency_hz,order,pp_microstrain,std_microstrain,gauge\n"
              "10,1,1395,10,gauge\n10,3,415,5,gauge\n12,1,1700,12,gauge\n8,1,1000,8,gauge\n")
MODE_TABLE_TEXT = ("kind,name,x,y,mode_1\nfrequency_hz,,,,30\ndamping_ratio,,,,0.01\n"
                   + "".join(f"shape,,{x},{y},{(y / 0.05) ** 2 * 10:.4f}\n"
                             for y in (0.0, 0.0125, 0.025, 0.0375, 0.05)
                             for x in (-0.01, 0.0, 0.01))
                   + "strain,gauge,,,-15\n")
DESIGN_TEXT = """[design]
variable = "wing.thickness"
stations = [0.0, 1.0]
lower = 50e-6
upper = 500e-6

[objective]
output = "harmonic"
sense = "minimize"
sensor = "gauge"
order = 3

[[constraints]]
output = "natural_frequency"
mode = 1
lower = 20.0

[optimizer]
steps = 2
steps_per_period = 32
"""
MANIFEST_TEXT = """model = "schwab2019-air"

[params]
"aero.C" = [0.5, 10.0]

[defaults]
channel = "A0"
window_s = 2.0

[[records]]
file = "rec.csv"
frequency_hz = 12.0
amplitude_deg = 45.0
"""


# ---------------------------------------------------------------------------------------------
# strategies: text mutations and special files


@st.composite
def mutated_text(draw, base: str, cells: bool = False):
    """`base` with one to three edits: a line dropped, doubled or swapped, a value or a CSV cell
    replaced by a bad token, bytes inserted, the text truncated."""
    lines = base.splitlines()
    for _ in range(draw(st.integers(1, 3))):
        if not lines:
            break
        op = draw(st.sampled_from(["drop", "double", "swap", "value", "truncate", "garbage",
                                   "header"]))
        i = draw(st.integers(0, len(lines) - 1))
        if op == "drop":
            del lines[i]
        elif op == "double":
            lines.insert(i, lines[i])
        elif op == "swap" and len(lines) > 2:
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "value":
            tok = draw(st.sampled_from(CELL_TOKENS if cells else BAD_TOKENS))
            if cells and "," in lines[i]:
                parts = lines[i].split(",")
                parts[draw(st.integers(0, len(parts) - 1))] = tok
                lines[i] = ",".join(parts)
            elif "=" in lines[i]:
                lines[i] = lines[i].split("=")[0] + "= " + tok
            else:
                lines[i] = tok
        elif op == "truncate":
            lines = lines[: i + 1]
            lines[-1] = lines[-1][: draw(st.integers(0, len(lines[-1])))]
        elif op == "garbage":
            lines.insert(i, draw(st.text(max_size=20)))
        elif op == "header":
            lines[0] = draw(st.sampled_from(["", "a,b", lines[0] + ",extra", lines[0].upper(),
                                             lines[0].replace(",", ";")]))
    return "\n".join(lines) + "\n"


SPECIAL = ["fifo", "folder", "device", "missing", "binary", "latin1", "utf16", "empty",
           "link-fifo", "link-missing", "huge-line"]


def _materialise(kind_or_text, folder: Path, name: str) -> str:
    """Write an input file (text, or a special kind) under `folder`; return its path."""
    p = folder / name
    if isinstance(kind_or_text, str) and kind_or_text not in SPECIAL:
        p.write_text(kind_or_text)
    elif kind_or_text == "fifo":
        os.mkfifo(p)
    elif kind_or_text == "folder":
        p.mkdir()
    elif kind_or_text == "device":
        return "/dev/zero"
    elif kind_or_text == "missing":
        pass
    elif kind_or_text == "binary":
        p.write_bytes(bytes(range(256)) * 4)
    elif kind_or_text == "latin1":
        p.write_bytes("micros,A0\n1,caf\xe9\n2,3\n".encode("latin-1"))
    elif kind_or_text == "utf16":
        p.write_bytes("micros,A0\n1,2\n2,3\n".encode("utf-16"))
    elif kind_or_text == "empty":
        p.write_text("")
    elif kind_or_text == "link-fifo":
        os.mkfifo(folder / (name + ".fifo"))
        p.symlink_to(folder / (name + ".fifo"))
    elif kind_or_text == "link-missing":
        p.symlink_to(folder / "nowhere")
    elif kind_or_text == "huge-line":
        p.write_text("micros,A0\n" + "1" * 200_000 + ",2\n")
    return str(p)


def input_file(base: str, cells: bool = False):
    """A valid file, a mutated one, or a special file, for one input."""
    return st.one_of(st.just(base), mutated_text(base, cells), st.sampled_from(SPECIAL))


DESTINATIONS = ["ok", "nodir", "folder", "fifo", "file-as-folder", "link-out", "dev-null"]


def _destination(kind: str, folder: Path, name: str) -> str:
    if kind == "ok":
        return str(folder / name)
    if kind == "nodir":
        return str(folder / "no" / "such" / name)
    if kind == "folder":
        (folder / "outdir").mkdir(exist_ok=True)
        return str(folder / "outdir")
    if kind == "fifo":
        os.mkfifo(folder / ("fifo-" + name))
        return str(folder / ("fifo-" + name))
    if kind == "file-as-folder":
        (folder / "afile").write_text("x")
        return str(folder / "afile" / name)
    if kind == "link-out":  # a link planted at the destination pointing at a victim
        (folder / "victim.txt").write_text("victim")
        (folder / name).symlink_to(folder / "victim.txt")
        return str(folder / name)
    return "/dev/null"


# ---------------------------------------------------------------------------------------------
# one strategy per command: (argv builder, the files it needs)


def _sets(min_size=0):
    value = st.one_of(st.sampled_from(BAD_TOKENS), st.floats(allow_nan=True).map(repr),
                      st.integers(-10**12, 10**12).map(str))
    one = st.one_of(st.tuples(st.sampled_from(SET_PATHS), value).map(lambda pv: "=".join(pv)),
                    st.sampled_from(["noequals", "=3", "aero.C=", "aero.C==1"]))
    return st.lists(one, min_size=min_size, max_size=2)


#: every command in the deep profile; the default profile (a quick pass in the default suite)
#: leaves out the ones whose valid cases compile gradients or grids (tens of seconds each):
#: their refusals are covered by the regressions below and by the deep profile.
COMMANDS = ["steady", "sweep", "modes", "config", "fit", "optimize", "harmonics", "ringdown",
            "demo", "presets", "calibrate"]
QUICK = ["steady", "modes", "config", "harmonics", "ringdown", "demo", "presets"]


FLAGS = {  # command -> (flag, pool of values) that the "flag" fault draws from
    "sweep": [("--chunk-size", INT_FLAGS), ("--workers", INT_FLAGS),
              ("--orders", ["0", "1,1", "a", "1,3", "999", "-1", ""]),
              ("--outputs", ["nope", "harmonics(orders=[0])", "tip(", "thrust", "", "power",
                             "harmonic(order=99)", "floquet,floquet"]),
              ("--grid", ["aero.C=1:2:0", "aero.C=1:2:-1", "a:b:c", "aero.C=1:2", "aero.C=1,nan",
                          "aero.C=1e300:1e301:2", "aero.C=0:0:1", "aero.C=1:2:2.5", "",
                          "aero.C=1:2:100000000", "kinematics.frequency_hz=5,15", "aero.C=-1,1",
                          "nope=1:2:2", "modes.damping_ratio[3]=0.1,0.2", "=1:2:3", "aero.C",
                          "kinematics.frequency_hz=1e-9,1", "modes.natural_frequency_hz=1e9,1"])],
    "steady": [("--outputs", ["nope", "harmonic(order=0)", "thrust(", "feathering_lead(y=1e9)",
                              "tip_deflection", "harmonic(sensor=nope)", "power,power", ""])],
    "fit": [("--steps", ["0", "-1", "abc", "1e9", "100000000"]),
            ("--params", ["aero.C,aero.C", "nope", "aero.C=5:1", "aero.C=-1:2", "aero.C=a:b", "",
                          "modes.damping_ratio=0:1e300", "aero.C=1:2", "wing.span", ",",
                          "modes.damping_ratio[7]"])],
    "harmonics": [(f, FLOAT_FLAGS) for f in ("--window", "--start", "--stop", "--nominal-hz",
                                             "--gauge-factor", "--vref", "--gain", "--offset",
                                             "--excitation", "--sidebands")]
    + [("--adc-bits", INT_FLAGS), ("--time-unit", ["parsec", "", "ms"]),
       ("--units", ["microstrain", "volts", ""]), ("--bridge", ["half", "full", "third"]),
       ("--orders", ["0", "1,a", "99", "1,1", ""]), ("--channel", ["A1", "micros", "nope", ""]),
       ("--scaling", ["pp", "dft", "amplitude", "rms", ""])],
    "ringdown": [(f, FLOAT_FLAGS) for f in ("--start", "--stop", "--nominal-hz",
                                            "--gauge-factor", "--gain", "--offset")]
    + [("--adc-bits", INT_FLAGS), ("--min-cycles", INT_FLAGS),
       ("--units", ["microstrain", "volts"]), ("--channel", ["A1", "micros", "nope", ""])],
}
#: the faults of one case (most cases get one; a few get two, or none: a valid case).
FAULTS = ["none", "preset", "config-file", "set", "set", "dest", "flag", "flag", "input",
          "input"]
#: commands whose valid cases take tens of seconds (a gradient or a grid to compile): always
#: at least one fault that is not "none", and "flag" means "input" where they have no flags.
SLOW = ("optimize", "fit", "sweep", "calibrate")


@st.composite
def case(draw):
    """The spec of one case: a valid command line of `cmd` with one or two faults in it."""
    deep = settings().max_examples > 100
    cmd = draw(st.sampled_from(COMMANDS if deep else QUICK))
    spec = {"cmd": cmd, "src": ("preset", "schwab2019-air"), "sets": [], "flags": [],
            "json": draw(st.booleans()), "dest": "ok"}
    if cmd == "optimize":
        spec["src"] = ("preset", "schwab2019-air-beam")
    if cmd == "sweep":
        spec["flags"] = ["--grid=aero.C=1:2:2"]
    if cmd == "fit":
        spec["flags"] = ["--steps=2", "--params=aero.C"]
    if cmd in ("harmonics", "ringdown"):
        spec["record"] = _record_text("flap" if cmd == "harmonics" else "decay")
        spec["flags"] = ["--channel=A0"]
    if cmd == "fit":
        spec["table"] = TABLE_TEXT
    if cmd == "optimize":
        spec["design"] = DESIGN_TEXT
    if cmd == "calibrate":
        spec["manifest"], spec["record"] = MANIFEST_TEXT, _record_text("flap")
    faults = draw(st.lists(st.sampled_from(FAULTS[1:] if cmd in SLOW else FAULTS),
                           min_size=1, max_size=2))
    for fault in faults:
        if fault == "flag" and cmd not in FLAGS:
            fault = "input"
        if fault == "preset":
            spec["src"] = ("preset", draw(st.sampled_from(
                PRESET_NAMES + ["nope", "", "../x", "schwab2019-air "])))
        elif fault == "config-file":
            base = _config_text(draw(st.sampled_from(PRESET_NAMES)))
            spec["src"] = ("file", draw(input_file(base)))
        elif fault == "set":
            spec["sets"] += draw(_sets(1))
        elif fault == "dest":
            spec["dest"] = draw(st.sampled_from(DESTINATIONS[1:]))
        elif fault == "flag" and cmd in FLAGS:
            flag, pool = draw(st.sampled_from(FLAGS[cmd]))
            spec["flags"] = [f for f in spec["flags"] if not f.startswith(flag + "=")
                             or flag == "--grid"] + [f"{flag}={draw(st.sampled_from(pool))}"]
        elif fault == "input":
            key = {"harmonics": "record", "ringdown": "record", "fit": "table",
                   "optimize": "design", "calibrate": "manifest", "modes": "modetable"}.get(cmd)
            if key == "modetable":
                spec[key] = draw(input_file(MODE_TABLE_TEXT, cells=True))
            elif key:
                spec[key] = draw(input_file(spec[key], cells=key in ("record", "table")))
    return spec


def _argv(spec, folder: Path) -> list[str]:
    cmd = spec["cmd"]
    kind, src = spec["src"]
    config = src if kind == "preset" else _materialise(src, folder, "wing.toml")
    sets = [x for s in spec["sets"] for x in ("--set", s)]
    js = ["--json"] if spec["json"] else []
    dest = lambda name: _destination(spec["dest"], folder, name)  # noqa: E731
    if cmd == "presets":
        return ["presets"] + js
    if cmd == "config":
        return ["config", config] + sets
    if cmd == "demo":  # a valid demo runs for minutes: only destinations that cannot be written
        bad = spec["dest"] if spec["dest"] not in ("ok", "link-out") else "file-as-folder"
        return ["demo", "--out", _destination(bad, folder, "demo")]
    if cmd == "steady":
        return ["steady", config] + sets + spec["flags"] + js
    if cmd == "modes":
        argv = ["modes", config] + sets + js
        if "modetable" in spec:
            path = _materialise(spec["modetable"], folder, "modes.csv")
            argv += ["--set", "modes.source=table", "--set", f"modes.table={path!r}"]
        if spec["dest"] != "ok":
            argv += ["--plot", dest("modes.png")]
        return argv
    if cmd == "sweep":
        return (["sweep", config, "--quiet", "--out", dest("s.nc")] + sets + spec["flags"]
                + js)
    if cmd in ("harmonics", "ringdown"):
        rec = _materialise(spec["record"], folder, "rec.csv")
        out = (["--append", dest("table.csv")] if cmd == "harmonics"
               else ["--plot", dest("decays.png")]) if spec["dest"] != "ok" else []
        return [cmd, rec] + spec["flags"] + out + js
    if cmd == "fit":
        table = _materialise(spec["table"], folder, "table.csv")
        out = ["--plot", dest("fit.png")] if spec["dest"] != "ok" else []
        return ["fit", config, "--data", table] + spec["flags"] + sets + out + js
    if cmd == "optimize":
        design = _materialise(spec["design"], folder, "design.toml")
        out = ["--plot", dest("d.png")] if spec["dest"] != "ok" else []
        return ["optimize", config, "--design", design, "--quiet"] + sets + out + js
    if cmd == "calibrate":
        _materialise(spec["record"], folder, "rec.csv")
        man = _materialise(spec["manifest"], folder, "manifest.toml")
        return ["calibrate", man, "--out", dest("cal")] + js
    raise AssertionError(cmd)


# ---------------------------------------------------------------------------------------------
# running one case and judging it


def _snapshot(folder: Path) -> dict:
    out = {}
    for root, dirs, files in os.walk(folder):
        for n in dirs + files:
            p = Path(root) / n
            st_ = os.lstat(p)
            out[str(p)] = (st_.st_mode, st_.st_size, st_.st_mtime_ns)
    return out


class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout


def run_case(argv):
    """(exit code, stdout, stderr, seconds, traceback or None) of `flapjax ARGV` in-process."""
    out, err = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(CASE_TIMEOUT_S)
    t0 = time.perf_counter()
    tb = None
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = cli.main(argv)
            except SystemExit as e:  # argparse
                rc = e.code if isinstance(e.code, int) else 2
    except _Timeout:
        rc, tb = None, f"over {CASE_TIMEOUT_S} s"
    except BaseException:  # noqa: BLE001 - a traceback is the defect being looked for
        rc, tb = None, traceback.format_exc()
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return rc, out.getvalue(), err.getvalue(), time.perf_counter() - t0, tb


def _nulls(obj, key="") -> list[str]:
    if obj is None:
        return [] if key.split(".")[-1].split("[")[0] in NULL_OK else [key]
    if isinstance(obj, dict):
        return [p for k, v in obj.items() for p in _nulls(v, f"{key}.{k}" if key else k)]
    if isinstance(obj, list):
        return [p for i, v in enumerate(obj) for p in _nulls(v, f"{key}[{i}]")]
    return []


def judge(argv, rc, out, err, seconds, tb, before, after) -> str | None:
    """None if the outcome is one of the allowed ones, else what is wrong."""
    if tb is not None:
        return "traceback: " + tb.strip().splitlines()[-1]
    if seconds > CASE_TIMEOUT_S:
        return f"ran {seconds:.0f} s"
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if rc == 2:
        if len(lines) != 1 or not lines[0].startswith("flapjax: error: "):
            return f"exit 2 without a one-line error: {lines[:3]!r}"
        if len(lines[0]) > MAX_ERROR_CHARS:
            return f"error line of {len(lines[0])} characters"
        if before != after:
            return "exit 2 but files changed: " + ", ".join(
                sorted(set(before) ^ set(after) | {k for k in before if after.get(k) !=
                                                   before[k]}))[:300]
        return None
    if rc not in (0, 1):
        return f"exit code {rc!r}"
    if rc == 1:
        if not any(ln.startswith(("flapjax: error:", "flapjax: warning:")) for ln in lines):
            return f"exit 1 without saying why: {lines[-3:]!r}"
        if set(after) - set(before) or any(after[k] != before[k] for k in before if k in after):
            return "exit 1 but files were written"
    if "--json" in argv and out.strip():
        last = out.strip().splitlines()[-1]

        def bad_constant(c):
            raise ValueError(c)
        try:
            obj = json.loads(last, parse_constant=bad_constant)
        except ValueError as e:
            return f"--json output is not finite JSON: {e}"
        if rc == 0:
            nulls = _nulls(obj)
            if nulls:
                return f"exit 0 with null at {nulls[:3]}"
    return None


def _check(spec):
    with tempfile.TemporaryDirectory(prefix="flapjax-fuzz-") as d:
        folder = Path(d)
        argv = _argv(spec, folder)
        before = _snapshot(folder)
        rc, out, err, seconds, tb = run_case(argv)
        after = _snapshot(folder)
        problem = judge(argv, rc, out, err, seconds, tb, before, after)
        outcome = "defect" if problem else {0: "ok", 1: "failed (exit 1)",
                                            2: "refused (exit 2)"}[rc]
        REPORT[(spec["cmd"], outcome)] += 1
        REPORT[("seconds", spec["cmd"])] += seconds
        if problem:
            FAILURES.append({"argv": argv, "problem": problem, "stderr": err[-500:]})
        if os.environ.get("FLAPJAX_FUZZ_REPORT"):  # a line per case as it ends, for long runs
            with open(os.environ["FLAPJAX_FUZZ_REPORT"] + ".jsonl", "a") as fh:
                fh.write(json.dumps({"cmd": spec["cmd"], "rc": rc, "s": round(seconds, 2),
                                     "problem": problem, "argv": argv,
                                     "stderr": err[-300:] if problem else ""}) + "\n")
        if os.environ.get("FLAPJAX_FUZZ_COLLECT"):  # a deep run tallies every defect
            return
        assert problem is None, f"flapjax {' '.join(argv)}: {problem}\n{err[-2000:]}"


@pytest.fixture(scope="module", autouse=True)
def _report():
    yield
    path = os.environ.get("FLAPJAX_FUZZ_REPORT")
    if path:
        cases = Counter()
        for (a, _b), v in REPORT.items():
            if a != "seconds":
                cases[a] += v
        table = {cmd: {o: REPORT[(cmd, o)] for (c, o) in REPORT if c == cmd}
                 for cmd in sorted(cases)}
        Path(path).write_text(json.dumps({
            "cases": sum(cases.values()), "by_command": table,
            "seconds": {c: round(REPORT[("seconds", c)], 1) for c in cases},
            "defects": FAILURES}, indent=1))


@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.filter_too_much], deadline=None)
@given(case())
def test_fuzz_every_command(spec):
    _check(spec)


# ---------------------------------------------------------------------------------------------
# the reproductions of the issue, as fixed regressions (each also reachable by the fuzz)

REGRESSIONS = [
    # (argv with {d} for the folder, expected exit code)
    (["steady", "schwab2019-air", "--set", "modes.natural_frequency_hz=1e300"], 2),
    (["steady", "schwab2019-air", "--set", "kinematics.frequency_hz=1e-300"], 2),
    (["steady", "schwab2019-air", "--set", "solver.steps_per_period=100000000"], 2),
    (["modes", "schwab2019-air", "--set", "modes.quadrature_points=10000000"], 2),
    (["modes", "schwab2019-air-beam", "--set", "modes.elements=1000000"], 2),
    (["sweep", "schwab2019-air", "--grid", "aero.C=1:2:1000000000"], 2),
    (["fit", "schwab2019-air", "--data", "{d}/t.csv", "--params", "aero.C,aero.C"], 2),
    (["steady", "schwab2019-air", "--set", "wing=" + "[" * 5000 + "]" * 5000], 2),
    (["modes", "schwab2019-air", "--set", "modes.source=table", "--set",
      "modes.table='{d}/fifo'"], 2),
    (["harmonics", "{d}/fifo", "--channel", "A0"], 2),
    (["ringdown", "{d}/rec.csv", "--channel", "A0", "--gauge-factor", "1e-300"], 2),
    # found by CI's fuzz pass: a strain of ~1e-300 underflowed inside the decay fit's SVD
    (["ringdown", "{d}/rec.csv", "--channel", "A0", "--gauge-factor", "1e300"], 2),
    (["harmonics", "{d}/rec.csv", "--channel", "A0", "--gauge-factor", "1e300"], 2),
    # a valid value whose modes are not finite: "failed", exit 1, not null strains with exit 0
    (["modes", "schwab2019-air-beam", "--set", "wing.youngs_modulus=1e-300", "--json"], 1),
    (["steady", "schwab2019-air", "--set", "gauges[0].grid_height=1e300", "--json"], 2),
    (["fit", "schwab2019-air", "--data", "{d}/zero_hz.csv", "--params", "aero.C"], 2),
    (["fit", "schwab2019-air", "--data", "{d}/negative.csv", "--params", "aero.C"], 2),
    (["modes", "schwab2019-air", "--set", "modes.source=table", "--set",
      "modes.table='{d}/account'"], 2),
    (["harmonics", "{d}/latin1.csv", "--channel", "A0"], 2),
    (["fit", "schwab2019-air", "--data", "{d}/utf16.csv"], 2),
    (["sweep", "schwab2019-air", "--grid", "aero.C=1:2:2", "--out", "{d}/fifo"], 2),
    # found by the deep fuzz
    (["harmonics", "{d}/rec.csv", "--channel", "A0", "--stop=inf"], 2),
    (["fit", "schwab2019-air", "--data", "{d}/t.csv", "--steps=100000000"], 2),
    pytest.param(["fit", "schwab2019-air", "--data", "{d}/t.csv", "--steps=2",
                  "--params=modes.damping_ratio=0:1e300"], 1, marks=pytest.mark.slow,
                 id="fit a bound of 1e300"),  # 9 s of solves: in CI's slow set
    # a fit that cannot converge (aero.C has no effect in vacuum): exit 1, no plot written
    pytest.param(["fit", "schwab2019-vacuum", "--data", "{d}/t.csv", "--steps=2",
                  "--params=aero.C", "--plot", "{d}/fit.png"], 1, marks=pytest.mark.slow,
                 id="fit that cannot converge writes no plot"),  # 7 s: in CI's slow set
    (["modes", "schwab2019-air", "--set", "modes.source=table", "--set",
      "modes.table='{d}/long_field.csv'"], 2),
]


@pytest.mark.parametrize("argv, code", REGRESSIONS, ids=lambda v: " ".join(v)[:60]
                         if isinstance(v, list) else str(v))
def test_reproductions_of_the_issue(argv, code, tmp_path):
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "t.csv").write_text(TABLE_TEXT)
    (tmp_path / "zero_hz.csv").write_text(TABLE_TEXT.replace("\n10,1,", "\n0,1,", 1))
    (tmp_path / "negative.csv").write_text(TABLE_TEXT.replace(",1395,", ",-1395,"))
    (tmp_path / "account").write_text("root:x:0:0:secret-first-line:/root:/bin/bash\n")
    (tmp_path / "latin1.csv").write_bytes("micros,A0\n1,caf\xe9\n".encode("latin-1"))
    (tmp_path / "utf16.csv").write_bytes(TABLE_TEXT.encode("utf-16"))
    (tmp_path / "long_field.csv").write_text('kind,name,x,y,mode_1\n"' + "a" * 200_000 + "\n")
    (tmp_path / "rec.csv").write_text(_record_text("decay"))
    argv = [a.replace("{d}", str(tmp_path)) for a in argv]
    before = _snapshot(tmp_path)
    rc, out, err, seconds, tb = run_case(argv)
    assert tb is None, tb
    assert rc == code, err
    assert judge(argv, rc, out, err, seconds, tb, before, _snapshot(tmp_path)) is None
    assert "secret" not in err  # a file that is not a mode table is not echoed


def test_beyond_the_linear_model_is_a_warning():
    """The undamped vacuum wing at resonance: a tip deflection of 26 spans peak-to-peak is
    reported ("ok" only with a warning), not silently; the warning's ratio is checked against
    the reported deflection and the span (50 mm)."""
    argv = ["steady", "schwab2019-vacuum", "--set", "modes.damping_ratio=0", "--set",
            "kinematics.frequency_hz=29.06", "--json"]
    rc, out, err, _, tb = run_case(argv)
    assert tb is None and rc == 0, err
    res = json.loads(out.strip().splitlines()[-1])
    ratio = 0.5 * res["tip_deflection_pp_m"] / 0.05
    assert ratio > 10 and len(res["warnings"]) == 1 and "linear" in res["warnings"][0]
    assert f"{100 * ratio:.0f} %"[:2] in res["warnings"][0]  # the ratio is the one reported
    assert "flapjax: warning: tip deflection" in err


def test_the_judge_catches_defects(tmp_path):
    """The fuzz's own check fails on each defect it looks for (so that it can fail)."""
    snap = {"a": (1, 1, 1)}
    assert judge([], None, "", "", 1.0, "Traceback\nValueError: x", snap, snap)
    assert judge([], 2, "", "usage: x\nflapjax: error: y\n", 1.0, None, snap, snap)
    assert judge([], 2, "", "flapjax: error: y\n", 1.0, None, snap, {**snap, "b": (1, 1, 1)})
    assert judge(["--json"], 0, '{"x": NaN}\n', "", 1.0, None, snap, snap)
    assert judge(["--json"], 0, '{"value": null}\n', "", 1.0, None, snap, snap)
    assert judge([], 1, "", "", 1.0, None, snap, snap)
    assert judge([], 3, "", "", 1.0, None, snap, snap)
    assert judge([], 1, "", "flapjax: error: z\n", 1.0, None, snap, {**snap, "c": (1, 2, 3)})
    assert judge([], 2, "", "flapjax: error: y\n", 1.0, None, snap, snap) is None
    assert judge(["--json"], 0, '{"out": null, "x": 1.5}\n', "", 1.0, None, snap, snap) is None
