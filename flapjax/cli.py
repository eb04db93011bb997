"""The `flapjax` command: `flapjax demo`, `flapjax steady`.

Bad input (unknown key, wrong type, bad value) prints one line `flapjax: error: ...` to stderr
and exits with status 2; nothing is written. An unstable or failed solve is reported and exits
with status 1.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import io
import json
import logging
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from . import limits
from ._io import append_text, check_destination, check_folder, write_text
from ._version import __version__
from .data import Bridge, read_csv
from .errors import FlapjaxError, InputError, SolveError


class _Later:
    """A module imported at its first attribute access.

    A command imports only what it uses: `flapjax --help` needs no JAX, `flapjax fit` no xarray
    or matplotlib (issue 14, fast start). The modules a command uses are named here, at the top,
    as the imports they stand for; `main` never imports anything else."""

    def __init__(self, name: str):
        self._name = name

    def __getattr__(self, attr):
        return getattr(importlib.import_module(self._name), attr)


_cache = _Later("flapjax._cache")
calibration = _Later("flapjax.calibration")
config = _Later("flapjax.config")
design = _Later("flapjax.design")
manifest = _Later("flapjax.manifest")
mode_tables = _Later("flapjax.modes.table")
outputs = _Later("flapjax.outputs")
params = _Later("flapjax.params")
plot = _Later("flapjax.plot")
posterior = _Later("flapjax.posterior")
presets = _Later("flapjax.presets")
ringdown = _Later("flapjax.ringdown")
signal = _Later("flapjax.signal")
solve = _Later("flapjax.solve")
study = _Later("flapjax.study")
sweeps = _Later("flapjax.sweeps")

EXIT_BAD_INPUT = 2
EXIT_SOLVE_FAILED = 1
#: the default of `flapjax sweep --outputs`, flapjax.sweeps.DEFAULT_OUTPUTS (written out so that
#: --help needs no import of flapjax.sweeps; tests/test_cli_start.py checks the two agree).
SWEEP_DEFAULT_OUTPUTS = "harmonics,floquet"


def _number(text: str) -> float:
    """argparse type of every number flag: a finite float (inf and nan are refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text[:30]!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text[:30]!r}")
    return value


class _Parser(argparse.ArgumentParser):
    """argparse with the one-line errors of the rest of the command: `flapjax: error: ...`
    (no usage block; `--help` shows it), exit status 2."""

    def error(self, message):
        message = " ".join(message.split())
        self.exit(EXIT_BAD_INPUT, f"flapjax: error: {self.prog}: {message} (see --help)\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="flapjax", description="Reduced-order flexible flapping-wing solver (JAX).",
        epilog=EXAMPLES["flapjax"], formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"flapjax {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    d = sub.add_parser("demo", help="paper-wing study of Schwab et al. 2019 (Figs. 7-9, Table 3)")
    d.add_argument("--out", default="flapjax-demo", help="output folder (default flapjax-demo)")
    s = sub.add_parser("steady", help="periodic steady state of one configuration")
    s.add_argument("config", help="TOML file or preset name (list: flapjax presets)")
    s.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                   help="override a config key, e.g. aero.C=2.5 or "
                        "modes.damping_ratio[1]=0.02 (repeatable)")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.add_argument("--outputs", default="", metavar="NAME,...",
                   help="also report these outputs of flapjax.outputs, each NAME or "
                        "NAME(key=value, ...), e.g. thrust,power,feathering_lead(y=0.085)")
    w = sub.add_parser("sweep", help="steady state over a grid of parameter values")
    w.add_argument("config", help="TOML file or preset name")
    w.add_argument("--grid", action="append", default=[], metavar="PATH=START:STOP:NUM",
                   help="swept key in the units it names, e.g. kinematics.frequency_hz=5:15:101 "
                        "(repeatable; also PATH=V1,V2,...)")
    w.add_argument("--set", action="append", default=[], metavar="PATH=VALUE")
    w.add_argument("--zip", action="store_true", help="vary the grids together (equal lengths)")
    w.add_argument("--orders", default="1,3", help="harmonic orders (default 1,3)")
    w.add_argument("--outputs", default=None, metavar="NAME,...",
                   help="outputs of flapjax.outputs, each NAME or NAME(key=value, ...) "
                        f"(default {SWEEP_DEFAULT_OUTPUTS}), e.g. thrust,power,harmonics")
    w.add_argument("--chunk-size", type=int, default=None,
                   help="points per compiled batch (default 2048 with several workers, else 4096)")
    w.add_argument("--workers", type=int, default=None,
                   help="threads solving chunks concurrently (default: the CPU cores)")
    w.add_argument("--out", help="write the Dataset to this netCDF file")
    w.add_argument("--plot", help="write a PNG figure")
    w.add_argument("--json", action="store_true", help="print one JSON summary object")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    h = sub.add_parser("harmonics", help="fundamental and harmonic strain of a measured record")
    _record_flags(h)
    h.add_argument("--window", type=_number, default=5.0, help="window length [s]")
    h.add_argument("--start", type=_number, help="analysis start [s from the first sample]")
    h.add_argument("--stop", type=_number, help="analysis stop [s]")
    h.add_argument("--nominal-hz", type=_number, help="nominal flapping frequency [Hz]")
    h.add_argument("--orders", default="1,2,3")
    h.add_argument("--sidebands", type=_number, metavar="F_R",
                   help="also fit f_f - F_R and f_f + F_R (rig rotation frequency [Hz])")
    h.add_argument("--append", metavar="TABLE.csv",
                   help="append rows frequency_hz,order,pp_microstrain,std_microstrain,gauge "
                        "(always peak-to-peak, the table of `flapjax fit`)")
    h.add_argument("--all-windows", action="store_true",
                   help="average every window (default: steady windows only; start-up, "
                        "run-out and outlier windows are listed in rejected_windows)")
    h.add_argument("--windows-csv", metavar="FILE.csv", help="write the per-window table")
    _scaling_flag(h)
    h.add_argument("--json", action="store_true")
    fp = sub.add_parser("fit", help="fit model parameters to a harmonic table")
    fp.add_argument("config", help="TOML file or preset name")
    fp.add_argument("--data", required=True, help="CSV: frequency_hz,order,pp_microstrain[,...]")
    fp.add_argument("--params", default="aero.C,modes.damping_ratio",
                    help="comma-separated names to fit, each optionally bounded as NAME=LO:HI "
                         "in its units (default aero.C,modes.damping_ratio)")
    fp.add_argument("--set", action="append", default=[], metavar="PATH=VALUE")
    fp.add_argument("--steps", type=int, default=100, help="optax (Adam) iterations")
    fp.add_argument("--plot", help="write data against the fitted model (PNG)")
    _posterior_flags(fp)
    fp.add_argument("--json", action="store_true")
    ca = sub.add_parser("calibrate", help="raw records -> harmonic table -> fitted C and zeta "
                                          "(one manifest)")
    ca.add_argument("manifest", metavar="MANIFEST.toml",
                    help="model, fitted parameters and bounds, records with their conditions "
                         "(docs/calibration.md, flapjax.manifest)")
    ca.add_argument("--out", help="output folder (default: the manifest's `out`, else "
                                  "MANIFEST-calibration beside it)")
    _posterior_flags(ca)
    ca.add_argument("--json", action="store_true", help="print the fit as one JSON object")
    ca.add_argument("--quiet", action="store_true", help="no progress lines")
    mo = sub.add_parser("modes", help="natural frequencies, modal strain and shapes of a wing")
    mo.add_argument("config", help="TOML file or preset name")
    mo.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                    help="override a config key, e.g. wing.thickness=0.2e-3 (repeatable)")
    mo.add_argument("--json", action="store_true", help="machine-readable output")
    mo.add_argument("--plot", metavar="FILE.png",
                    help="draw the mode shapes (plate modes: contours over the planform)")
    mo.add_argument("--table", metavar="FILE.csv",
                    help="write the modes as a mode table ([modes] source = beam or plate; read "
                         "back with source = table, flapjax.modes.table)")
    op = sub.add_parser("optimize", help="gradient-based design of the wing's stiffness")
    op.add_argument("config", help="TOML file or preset name ([modes] source = beam or plate)")
    op.add_argument("--design", required=True, metavar="DESIGN.toml",
                    help="design variables, objective, constraints (flapjax.design.load_design)")
    op.add_argument("--set", action="append", default=[], metavar="PATH=VALUE")
    op.add_argument("--json", action="store_true", help="print one JSON summary object")
    op.add_argument("--plot", metavar="FILE.png", help="draw the design and its history")
    op.add_argument("--write-config", metavar="OUT.toml",
                    help="write the optimised wing as a plain config (flapjax steady OUT.toml "
                         "reproduces the design's outputs)")
    op.add_argument("--quiet", action="store_true", help="no progress lines")
    r = sub.add_parser("ringdown", help="natural frequency and damping of free decays")
    _record_flags(r)
    r.add_argument("--start", type=_number, help="segment start [s]; default: find the decays")
    r.add_argument("--stop", type=_number, help="segment stop [s]")
    r.add_argument("--quadratic", action="store_true",
                   help="also fit an amplitude-dependent (quadratic) damping term")
    r.add_argument("--nominal-hz", type=_number,
                   help="look for the ringing within 30 %% of this frequency [Hz]")
    r.add_argument("--min-cycles", type=int, default=5,
                   help="shortest decay fitted, in periods (default 5)")
    r.add_argument("--plot", metavar="FILE.png", help="draw every decay with its fit")
    r.add_argument("--json", action="store_true")
    pr = sub.add_parser("presets", help="the preset wings: names and one-line descriptions")
    pr.add_argument("--json", action="store_true", help="print one JSON object name: description")
    c = sub.add_parser("config", help="print a preset's (or a file's) config as TOML, to start "
                                      "a wing from")
    c.add_argument("config", metavar="PRESET",
                   help="preset name (see flapjax presets) or TOML file")
    c.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                   help="override a config key before printing (repeatable)")
    for name, command in sub.choices.items():  # every --help ends with an example
        if name not in ("presets", "config"):
            command.add_argument("--allow-large", action="store_true",
                                 help="lift the size limits of flapjax.limits (steps, modes, "
                                      "elements, grid points, ...)")
            command.add_argument("--no-cache", action="store_true",
                                 help="do not keep compiled solves between runs (the "
                                      "compilation cache; also FLAPJAX_NO_CACHE=1)")
        command.epilog = EXAMPLES[name]
        command.formatter_class = argparse.RawDescriptionHelpFormatter
    return p


#: the example that ends each command's --help (every command has one; tests check it).
EXAMPLES = {
    "flapjax": """examples:
  flapjax presets
  flapjax config schwab2019-air > wing.toml
  flapjax steady wing.toml --set kinematics.frequency_hz=12
(flapjax COMMAND --help ends with an example of COMMAND)""",
    "demo": """example:
  flapjax demo --out flapjax-demo      # Figs. 7-9 and Table 3 of Schwab et al. 2019""",
    "steady": """examples:
  flapjax steady schwab2019-air
  flapjax steady wing.toml --set kinematics.frequency_hz=12 --set aero.C=2.5 --json
  flapjax steady resonant_wing_model2 --outputs 'thrust,power,feathering_lead(y=0.085)'""",
    "sweep": """example:
  flapjax sweep schwab2019-air --grid kinematics.frequency_hz=5:15:101 \\
      --grid kinematics.amplitude_deg=30,45 --out sweep.nc --plot sweep.png
  flapjax sweep resonant_wing_model2 --grid kinematics.frequency_hz=20:90:15 \\
      --outputs thrust,power --out thrust.nc""",
    "harmonics": """example:
  flapjax harmonics log.csv --channel A0 --nominal-hz 10 --window 5 --append table.csv""",
    "fit": """example:
  flapjax fit schwab2019-air --data table.csv --params aero.C,modes.damping_ratio \\
      --plot fit.png""",
    "calibrate": """example:
  flapjax calibrate bench.toml --out bench-fit      # harmonics.csv, fit.json, figures/
  flapjax calibrate bench.toml --posterior 500      # also NUTS intervals (pip: [posterior])""",
    "modes": """example:
  flapjax modes schwab2019-air-beam --set wing.thickness=0.2e-3 --plot modes.png""",
    "optimize": """example (the design file: docs/design.md, or flapjax.design.load_design):
  flapjax optimize schwab2019-air-beam --design design.toml --plot design.png""",
    "ringdown": """example:
  flapjax ringdown decay.csv --channel A0 --units microstrain --json""",
    "presets": """example:
  flapjax presets --json""",
    "config": """examples:
  flapjax config resonant_wing_model2 --set aero.C=2.0 > my_wing.toml
  flapjax steady my_wing.toml""",
}


def _record_flags(p) -> None:
    p.add_argument("file", help="logger CSV file")
    p.add_argument("--channel", required=True, help="channel (column) name")
    p.add_argument("--time-column", default="auto",
                   help="time column (default: the first whose name says time: micros, "
                        "millis, time, t, Time (s), ...)")
    p.add_argument("--time-unit", default="auto",
                   help="s, ms, us or ns (default: from the time column's name, micros = us)")
    p.add_argument("--delimiter", default="auto",
                   help=", ; tab or space (default: found from the header line)")
    p.add_argument("--units", default="counts", help="counts (ADC, default) or microstrain")
    p.add_argument("--adc-bits", type=int, default=10)
    p.add_argument("--vref", type=_number, default=5.0, help="ADC reference voltage [V]")
    p.add_argument("--gain", type=_number, default=1000.0, help="bridge amplifier gain")
    p.add_argument("--offset", type=_number, default=2.5, help="ADC voltage at zero strain [V]")
    p.add_argument("--excitation", type=_number, default=5.0, help="bridge excitation [V]")
    p.add_argument("--bridge", default="quarter", help="quarter, half or full")
    p.add_argument("--gauge-factor", type=_number, default=2.0)


def _scaling_flag(p) -> None:
    p.add_argument("--scaling", default="pp",
                   help="spectral scaling of the harmonics: pp = 2|c_n| (peak-to-peak, "
                        "default), amplitude = |c_n|, dft = |X_n|/N of a two-sided DFT "
                        "(= pp/4)")


def _read_microstrain(args):

    bridge = Bridge(bridge=args.bridge, gauge_factor=args.gauge_factor, excitation=args.excitation,
                    adc_bits=args.adc_bits, vref=args.vref, gain=args.gain, offset=args.offset)
    rec = read_csv(args.file, time_column=args.time_column, time_unit=args.time_unit,
                   units=args.units, delimiter=args.delimiter)
    return rec, rec.strain(args.channel, bridge) * 1e6


def run() -> None:
    """The console script and `python -m flapjax`: `main`, then the process ends at once.

    A normal interpreter exit after a JAX command spends 0.5-0.7 s (measured on 2 CPU cores
    after `flapjax fit`) in clean-up that does nothing for a finished command: clearing JAX's
    caches, freeing thousands of traced objects module by module and destroying the CPU
    client's thread pools. So once `main` has returned, its results written (every file it
    writes is closed when it returns; the compilation cache writes as it compiles), JAX's
    pending effects are waited for (`jax.effects_barrier`), the output streams flushed and the
    process ends with `os._exit`. `FLAPJAX_FULL_EXIT=1` keeps the normal exit. An exception
    out of `main` (argparse's `--help` and usage errors raise `SystemExit`) exits normally,
    but for a reader that closed the pipe (`flapjax ... | head`): status 1, no traceback."""
    try:
        rc = main()
    except BrokenPipeError:
        os._exit(1)  # (nothing can be written any more, a traceback neither)
    if os.environ.get("FLAPJAX_FULL_EXIT", "") not in ("", "0"):
        sys.exit(rc)
    if "jax" in sys.modules:  # (a command that never loaded JAX has nothing pending)
        sys.modules["jax"].effects_barrier()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: the normal exit would fail there too
            rc = rc or 1
    logging.shutdown()
    os._exit(0 if rc is None else rc if isinstance(rc, int) else 1)  # (as `sys.exit` reads it)


def main(argv=None) -> int:
    """Run the `flapjax` command; returns the exit status.

    A `flapjax.errors.FlapjaxError` ends the command with one line `flapjax: error: ...` on
    stderr and its `exit_code`: 2 for an `InputError` (bad input), 1 for a `SolveError`.
    """

    args = _parser().parse_args(argv)
    if not getattr(args, "no_cache", True) and not _cache.disabled_by_env():
        _, why = _cache.enable()
        if why:
            print(f"flapjax: warning: {why}; running without it", file=sys.stderr)
    commands = {"demo": _demo, "steady": _steady, "sweep": _sweep, "harmonics": _harmonics,
                "ringdown": _ringdown, "fit": _fit, "modes": _modes, "optimize": _optimize,
                "presets": _presets, "config": _config, "calibrate": _calibrate}
    try:
        with limits.lifted(getattr(args, "allow_large", False)):
            return commands[args.command](args)
    except FlapjaxError as e:
        message = "; ".join(x.strip() for x in str(e).splitlines() if x.strip())
        message = message or type(e).__name__
        print(f"flapjax: error: {message}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("flapjax: interrupted", file=sys.stderr)
        return 130


def _presets(args) -> int:

    if args.json:
        print(json.dumps(config.DESCRIPTIONS))
        return 0
    width = max(len(name) for name in config.DESCRIPTIONS)
    for name, text in config.DESCRIPTIONS.items():
        print(f"{name:{width}s}  {text}")
    return 0


def _config(args) -> int:

    cfg = _load_config(args)
    head = f"flapjax {__version__}: config {args.config}" + "".join(f" --set {a}" for a in args.set)
    print("# " + " ".join(head.split()))  # one comment line, whatever the arguments hold
    print(config.to_toml(cfg), end="")
    return 0


def _load_config(args) -> dict:
    """The config dict of CONFIG with the --set overrides, validated before and after."""

    cfg = config.load_config(args.config)
    config.validate(cfg)
    for assignment in args.set:
        cfg = config.apply_set(cfg, assignment)
    return config.validate(cfg)


def _load_model(args):
    """(config dict, model) from CONFIG and the --set overrides."""

    cfg = _load_config(args)
    return cfg, config.build_model(cfg)


def _steady(args) -> int:

    cfg, model = _load_model(args)
    wing = config.build_wing(cfg)
    # a bad output name: one-line error before the solve
    specs = outputs.plan(outputs.parse_list(args.outputs), model, wing)
    sol = solve.steady_state(model, throw=False, **config.solver_options(cfg))
    k = cfg["kinematics"]
    f_flap = float(k["frequency_hz"])
    # flapping cycles per response period (> 1 with a body rotation: period 1/gcd(f_f, f_r))
    cycles = int(round(float(model.period) * f_flap))
    orders = tuple(range(1, 8))
    harmonics, spectrum = {}, {}
    for name in model.modes.gauge_names:
        pp = np.asarray(sol.harmonics(name, tuple(cycles * o for o in orders)))
        harmonics[name] = {str(o): float(v) for o, v in zip(orders, pp, strict=True)}
        if cycles > 1:  # every line of the response spectrum up to 3 f_f, in Hz
            lines = np.asarray(sol.harmonics(name, tuple(range(1, 3 * cycles + 1))))
            spectrum[name] = {f"{j / float(model.period):g}": float(v)
                              for j, v in enumerate(lines, start=1) if v > 1e-6 * lines.max()}
    outcome = solve.RESULTS(int(sol.status))
    status = outcome.name
    tip_pp = np.ptp(np.asarray(sol.output("tip")))
    twist_pp = np.ptp(np.asarray(sol.output("twist")))
    warnings = solve.validity_warnings(model, tip_pp, twist_pp) if status == "ok" else []
    result = {
        "frequency_hz": f_flap,
        "amplitude_deg": float(k["amplitude_deg"]),
        "period_s": float(model.period),
        "harmonics": harmonics,
        "units": "microstrain peak-to-peak (2|c_n|)",
        "tip_deflection_pp_m": float(tip_pp),
        "floquet_max_abs": float(sol.floquet_max_abs),
        "stable": bool(sol.stable),
        "status": status,
        "warnings": warnings,
    }
    if spectrum:
        result["spectrum_hz"] = spectrum
    values = outputs.evaluate(specs, sol, wing)
    if specs:
        result["outputs"] = {
            name: {"value": np.asarray(values[outputs.OUTPUTS[name].var]).tolist(),
                   "units": outputs.OUTPUTS[name].units, "options": dict(opts)}
            for name, opts in specs}
    if args.json:
        _print_json(result)
    else:
        _require_finite(result)
        print(f"flapping {result['frequency_hz']:g} Hz, {result['amplitude_deg']:g} deg; "
              f"max |Floquet multiplier| {result['floquet_max_abs']:.4f} ({status})")
        for name, h in harmonics.items():
            row = "  ".join(f"{o}w {v:9.3f}" for o, v in h.items())
            print(f"{name}: {row}  [microstrain p-p]")
        for name, lines in spectrum.items():
            row = "  ".join(f"{hz} Hz {v:.4g}" for hz, v in lines.items())
            print(f"{name} spectrum (period {result['period_s']:g} s): {row}")
        for name, out in result.get("outputs", {}).items():
            opts = ", ".join(f"{k}={v}" for k, v in out["options"].items())
            value = np.asarray(out["value"])
            text = f"{float(value):.6g}" if value.ndim == 0 else np.array2string(
                value, precision=6)
            print(f"{name}{f' ({opts})' if opts else ''}: {text} [{out['units']}]")
    for text in warnings:
        print(f"flapjax: warning: {text}", file=sys.stderr)
    if status != "ok":
        print(f"flapjax: warning: steady state is {status}: {outcome.message}", file=sys.stderr)
        return EXIT_SOLVE_FAILED
    return 0


def _optimize(args) -> int:

    if args.plot:
        plot.check_writable(args.plot, image=True)
    if args.write_config:
        check_destination(args.write_config)
    cfg = _load_config(args)
    problem, objective, constraints, kwargs = design.load_design(args.design, cfg)
    res = design.optimize(problem, objective, constraints, progress=not args.quiet, **kwargs)
    if args.plot and res.feasible:  # an exit 1 (infeasible design) writes nothing
        plot.save(plot.design(res, title=f"{args.config}: {res.objective_label}"), args.plot)
    if (args.plot or args.write_config) and not res.feasible:
        print("flapjax: note: the design is infeasible (exit 1): --plot and --write-config "
              "are not written", file=sys.stderr)
    if args.write_config and res.feasible:
        write_text(args.write_config, config.to_toml(design.design_config(res)))
        if len(problem.operating_points) > 1:
            print(f"flapjax: note: {args.write_config} has the first of "
                  f"{len(problem.operating_points)} operating points", file=sys.stderr)
    out = res.summary()
    if args.json:
        _print_json(out)
    else:
        kkt = out["kkt"]
        print(f"{out['objective']}: {out['baseline']:.6g} -> {out['optimum']:.6g} "
              f"({100 * out['improvement']:+.2f} %), {out['method']}, {out['evaluations']} "
              f"evaluations, {'converged' if out['converged'] else 'NOT CONVERGED'} (KKT "
              f"residual {kkt['residual']:.2e}, tolerance {kkt['tolerance']:g})")
        if out.get("objective_note"):
            print(f"  note: {out['objective_note']}")
        for name, v in out["variables"].items():
            print(f"  {name:28s} {v['initial']:.4g} -> {v['optimum']:.4g}  "
                  f"(d objective / d variable {v['sensitivity']:.3g})")
        for name, c in out["constraints"].items():
            vals = ", ".join(f"{x:.4g}" for x in c["value"])
            lam = ", ".join(f"{x:.3g}" for x in c["multiplier"])
            print(f"  {name}: {vals} {'ok' if c['satisfied'] else 'VIOLATED'} "
                  f"(multiplier {lam})")
        print(f"  active: {', '.join(out['active']) or 'none'}")
        for i, o in enumerate(out.get("local_optima", [])):
            vals = ", ".join(f"{x:.4g}" for x in o["values"])
            print(f"  local optimum {i + 1}: {o['objective']:.6g} at [{vals}], KKT residual "
                  f"{o['kkt_residual']:.1e}, {'feasible' if o['feasible'] else 'infeasible'}, "
                  f"starts {[k + 1 for k in o['starts']]}, active: "
                  f"{', '.join(o['active']) or 'none'}")
    return 0 if res.feasible else 1


def _modes(args) -> int:


    if args.plot:
        plot.check_writable(args.plot, image=True)
    if args.table:
        check_destination(args.table)
    cfg = _load_config(args)
    source = cfg["modes"].get("source", "cantilever")
    if args.table and source not in ("beam", "plate"):
        raise InputError(f"--table writes beam or plate modes; modes.source is {source!r}")
    wing = config.build_wing(cfg)
    modes = config.build_modes(cfg, wing)
    # built before anything is written: a table that cannot be built leaves no plot behind
    table = config.build_mode_table(cfg, wing) if args.table else None
    f = np.asarray(modes.natural_frequency) / (2 * np.pi)
    strain = {name: [float(v) for v in np.asarray(modes.gauge_strain[i])]
              for i, name in enumerate(modes.gauge_names)}
    result = {
        "source": cfg["modes"].get("source", "cantilever"),
        "natural_frequency_hz": [float(v) for v in f],
        "damping_ratio": [float(v) for v in np.asarray(modes.damping_ratio)],
        "character": list(modes.character),
        "modal_strain": strain,
        "modal_strain_units": "strain per unit modal coordinate [kg^-1/2]",
        "tip_shape": [float(v) for v in np.asarray(modes.tip_shape)],
    }
    if "natural_frequency_hz" in cfg["modes"]:
        # the measured values replace the model's; report the model's beside them.
        raw = {**cfg, "modes": {k: v for k, v in cfg["modes"].items()
                                if k != "natural_frequency_hz"}}
        own = np.asarray(config.build_modes(raw).natural_frequency) / (2 * np.pi)
        result["model_natural_frequency_hz"] = [float(v) for v in own]
    if args.plot:
        plot.save(plot.mode_shapes(modes, wing, title=f"{args.config}: mode shapes"), args.plot)
    if table is not None:
        mode_tables.write_mode_table(table, args.table)
        result["table"] = str(args.table)
    if args.json:
        _print_json(result)
        return 0
    _require_finite(result)
    print(f"modes of {args.config} ({result['source']}):")
    names = list(strain)
    print("  mode  frequency [Hz]  character  " + "  ".join(f"{n:>12}" for n in names))
    for k, fk in enumerate(f):
        row = "  ".join(f"{strain[n][k]:12.4g}" for n in names)
        ch = modes.character[k] if modes.character else "-"
        print(f"  {k + 1:4d}  {fk:14.3f}  {ch:9s}  {row}")
    if names:
        print("  modal strain: strain per unit modal coordinate [kg^-1/2]")
    if "model_natural_frequency_hz" in result:
        own = ", ".join(f"{v:.3f}" for v in result["model_natural_frequency_hz"])
        print(f"  (measured frequencies from the config; the {result['source']} model gives "
              f"{own} Hz)")
    return 0


def _nonfinite(obj, path="") -> list[str]:
    """The key paths of every non-finite float in a result (nested dicts and lists)."""
    if isinstance(obj, float | np.floating):
        return [] if math.isfinite(obj) else [path or "value"]
    if isinstance(obj, dict):
        return [p for k, v in obj.items() for p in _nonfinite(v, f"{path}.{k}" if path else k)]
    if isinstance(obj, list | tuple):
        return [p for i, v in enumerate(obj) for p in _nonfinite(v, f"{path}[{i}]")]
    if isinstance(obj, np.ndarray):
        return _nonfinite(obj.tolist(), path)
    return []


def _require_finite(result) -> None:
    """A result holding NaN or inf is a failed solve, never exit 0: raise `SolveError` (exit 1)
    naming the first such value. `_print_json` prints the result first, `"status": "failed"`."""
    bad = _nonfinite(result)
    if bad:
        more = f" and {len(bad) - 1} more" if len(bad) > 1 else ""
        raise SolveError(f"the result is not finite at {bad[0]}{more}: the model is outside its "
                         "valid range (check the inputs' magnitudes)")


def _print_json(result) -> None:
    """Print `result` as one JSON object; non-finite values print as null, the status becomes
    "failed" and the command exits 1 (`_require_finite`)."""
    if _nonfinite(result) and isinstance(result, dict):
        result = {**result, "status": "failed"}
    print(json.dumps(_finite(result)))
    _require_finite(result)


def _finite(obj):
    """Replace non-finite floats by None, so that --json output is valid JSON."""

    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def parse_params(text: str):
    """`NAME[=LO:HI],...` -> (names, bounds {name: (lo, hi)} in the units of the name)."""

    names, bounds = [], {}
    for item in (p.strip() for p in text.split(",")):
        if not item:
            continue
        name, _, spec = (x.strip() for x in item.partition("="))
        if spec:
            try:
                lo, hi = (float(v) for v in spec.split(":"))
            except ValueError:
                raise InputError(f"--params {item!r}: expected NAME or NAME=LO:HI") from None
            bounds[name] = (lo, hi)
        if name in names:
            raise InputError(f"--params names {name!r} twice")
        names.append(name)
    if not names:
        raise InputError("--params names no parameter")
    return names, bounds


def parse_grid(text: str):
    """`PATH=START:STOP:NUM` or `PATH=V1,V2,...` -> (path, numpy array)."""

    if "=" not in text:
        raise InputError(f"--grid expects PATH=START:STOP:NUM, got {text!r}")
    path, spec = (x.strip() for x in text.split("=", 1))
    try:
        if ":" in spec:
            start, stop, num = spec.split(":")
            n = int(num)
            if n < 1:
                raise ValueError
            if n > limits.LIMITS["grid points"][0] and not limits.is_lifted():
                raise OverflowError
            values = np.linspace(float(start), float(stop), n)
        else:
            values = np.array([float(v) for v in spec.split(",")])
    except OverflowError:
        limits.check("grid points", n, where=f"--grid {path} NUM")
    except ValueError:
        raise InputError(
            f"--grid {text!r}: expected PATH=START:STOP:NUM (NUM a positive integer) or "
            "PATH=V1,V2,..."
        ) from None
    if not np.all(np.isfinite(values)):
        raise InputError(f"--grid {text!r}: values must be finite")
    return path, values


def _sweep(args) -> int:

    if not args.grid:
        raise InputError("flapjax sweep needs at least one --grid PATH=START:STOP:NUM")

    if args.out:
        plot.check_writable(args.out)
    if args.plot:
        plot.check_writable(args.plot, image=True)
    try:
        orders = tuple(int(k) for k in args.orders.split(","))
    except ValueError:
        raise InputError(f"--orders must be integers like 1,3, got {args.orders!r}") from None
    cfg, model = _load_model(args)
    grid = {}
    for g in args.grid:
        path, values = parse_grid(g)
        if path in grid:
            raise InputError(f"--grid {path} is given twice")
        grid[path] = values
    for name in grid:
        params.resolve(model, name)  # unknown path: one-line error before any work
    requested = outputs.parse_list(SWEEP_DEFAULT_OUTPUTS if args.outputs is None else args.outputs)
    if not requested:
        raise InputError("--outputs needs at least one output name")
    if args.plot and "harmonics" not in [name for name, _ in requested]:
        raise InputError("--plot draws the strain harmonics: add harmonics to --outputs")
    wing = config.build_wing(cfg)
    outputs.plan(requested, model, wing, kind="sweep output")  # one-line errors before work
    t0 = time.perf_counter()
    ds = sweeps.sweep(model, grid, outputs=requested, orders=orders,
                      mode="zip" if args.zip else "product", chunk_size=args.chunk_size,
                      workers=args.workers, progress=False if args.quiet else None,
                      config=cfg, wing=wing, **config.solver_options(cfg))
    elapsed = time.perf_counter() - t0
    if np.all(ds["status"].values == solve.RESULTS.failed):  # nothing to keep: no file is written
        raise SolveError(f"every point of the sweep failed: {solve.RESULTS.failed.message}")
    fig = None
    if args.plot:
        dims = list(ds["status"].dims)
        if len(dims) == 1:
            fig = _lines_all_orders(ds, dims[0])
        else:
            sub = ds.isel({d: 0 for d in dims[2:]})
            fig = plot.sweep_map(sub, dims[0], dims[1], order=orders[-1], log=True,
                                 title=f"log10 {orders[-1]}w strain p-p (hatched: unstable)")
    if args.out:
        sweeps.save(ds, args.out)
    if fig is not None:
        plot.save(fig, args.plot)
    counts = {r.name: int(np.sum(ds["status"].values == r)) for r in solve.RESULTS}
    summary = {"points": int(ds["status"].size), "dims": dict(ds["status"].sizes),
               "status": counts, "elapsed_s": elapsed, "out": args.out, "plot": args.plot,
               "variables": {k: ds[k].attrs.get("units", "") for k in ds.data_vars}}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"swept {summary['points']} points {summary['dims']} in {elapsed:.2f} s: "
              f"{counts['ok']} ok, {counts['unstable']} unstable, {counts['failed']} failed, "
              f"{counts['nonlinear']} beyond the linear model")
        if args.out:
            print(f"wrote {args.out}")
        if args.plot:
            print(f"wrote {args.plot}")
    if counts["nonlinear"]:
        print(f"flapjax: warning: {counts['nonlinear']} points beyond the linear model's "
              f"validity (status nonlinear): {solve.RESULTS.nonlinear.message}", file=sys.stderr)
    if counts["failed"]:  # some, not all (see above): kept, and marked by their status
        print(f"flapjax: warning: {counts['failed']} of {summary['points']} points failed "
              f"(status failed; their outputs are NaN): {solve.RESULTS.failed.message}",
              file=sys.stderr)
    return 0


def _harmonics(args) -> int:


    try:
        orders = tuple(int(k) for k in args.orders.split(","))
        if any(k < 1 for k in orders):
            raise ValueError
    except ValueError:
        raise InputError(f"--orders must be positive integers like 1,2,3, got {args.orders!r}")\
            from None
    if args.window <= 0:
        raise InputError(f"--window must be positive, got {args.window!r}")
    try:
        signal.check_scaling(args.scaling)
    except InputError:
        raise InputError(f"--scaling must be pp, amplitude or dft, got {args.scaling!r}")\
            from None
    if args.append:
        check_destination(args.append)
    if args.windows_csv:
        check_destination(args.windows_csv)
    rec, micro = _read_microstrain(args)
    try:
        table = signal.windowed_harmonics(rec.t, micro, orders=orders, window_s=args.window,
                                          start_s=args.start, stop_s=args.stop,
                                          nominal_hz=args.nominal_hz,
                                          all_windows=args.all_windows, scaling=args.scaling)
        sb = None
        if args.sidebands is not None:
            sb = signal.sidebands(rec.t, micro, table.mean_frequency, args.sidebands,
                                  window_s=args.window, start_s=args.start, stop_s=args.stop)
    except ValueError as e:
        raise InputError(str(e)) from None
    dt = np.diff(rec.t)
    gaps = rec.gaps(5 * float(np.median(dt)))
    result = table.as_dict()
    result.update({"channel": args.channel,
                   "units": f"microstrain {signal.SCALING_UNITS[args.scaling]}",
                   "samples": int(rec.t.size), "median_rate_hz": float(1 / np.median(dt)),
                   "gaps": len(gaps), "longest_gap_s": max((g[1] for g in gaps), default=0.0),
                   "notes": rec.notes})
    if sb is not None:
        result["sidebands"] = {
            "frequencies_hz": sb["frequencies"].tolist(),
            args.scaling: signal.scale(2 * sb["amplitude_mean"], args.scaling).tolist(),
            "std": signal.scale(2 * sb["amplitude_std"], args.scaling).tolist(),
        }
    if args.append:
        path = Path(args.append)
        new = not path.exists() or path.stat().st_size == 0
        lines = ["frequency_hz,order,pp_microstrain,std_microstrain,gauge\n"] if new else []
        for k, m, sd in zip(orders, table.mean_pp, table.std_pp, strict=True):
            lines.append(f"{table.mean_frequency:.6f},{k},{m:.6f},{sd:.6f},{args.channel}\n")
        append_text(path, "".join(lines))
    if args.windows_csv:
        table.write_windows_csv(args.windows_csv)
    label = {"pp": "p-p", "amplitude": "amplitude", "dft": "|X_n|/N"}[args.scaling]
    if args.json:
        _print_json(result)
    else:
        print(f"{args.file}: channel {args.channel}, {result['samples']} samples at "
              f"{result['median_rate_hz']:.0f} Hz (median), {result['gaps']} gaps "
              f"(longest {result['longest_gap_s'] * 1e3:.1f} ms)")
        print(f"fundamental {table.mean_frequency:.4f} +- {table.std_frequency:.4f} Hz over "
              f"{len(table.frequency)} windows of {args.window:g} s")
        for k, m, sd in zip(orders, table.mean_value, table.std_value, strict=True):
            print(f"  {k}w: {m:10.3f} +- {sd:.3f} microstrain {label}")
        if sb is not None:
            for f, p, sd in zip(sb["frequencies"],
                                signal.scale(2 * sb["amplitude_mean"], args.scaling),
                                signal.scale(2 * sb["amplitude_std"], args.scaling), strict=True):
                print(f"  {f:7.3f} Hz: {p:10.3f} +- {sd:.3f} microstrain {label}")
        for w in table.rejected:
            print(f"  window [{w['start_s']:.2f}, {w['stop_s']:.2f}] s left out: {w['reason']}")
        for n in rec.notes:
            print(f"note: {n}")
    return 0


def _posterior_flags(p) -> None:
    p.add_argument("--posterior", type=int, default=0, metavar="N",
                   help="also sample the posterior by NUTS, N draws per chain (needs the "
                        "'posterior' extra: blackjax)")
    p.add_argument("--chains", type=int, default=4, help="NUTS chains (default 4)")
    p.add_argument("--warmup", type=int, default=300, help="NUTS adaptation steps (default 300)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the NUTS chains")


def _check_posterior_flags(args) -> None:
    for flag, least in (("posterior", 0), ("chains", 1), ("warmup", 1), ("seed", 0)):
        v = getattr(args, flag)
        if v < least:
            kind = "non-negative" if least == 0 else "positive"
            raise InputError(f"--{flag} must be a {kind} integer, got {v}")
    limits.check("posterior draws", args.posterior * args.chains, where="--posterior x --chains")
    limits.check("posterior draws", args.warmup * args.chains, where="--warmup x --chains")
    if args.posterior:
        posterior.require_blackjax()  # refuse now, not after the fit, when blackjax is missing


def _fit_report(res, args, out: dict, n_rows: int) -> int:
    """The common end of `fit` and `calibrate`: posterior, warnings on stderr, the summary,
    the exit status (1 if the fit did not converge)."""
    post = None
    if args.posterior and res.converged:
        post = posterior.posterior(res, args.posterior, warmup=args.warmup,
                                   chains=args.chains, seed=args.seed)
        out["posterior"] = post.as_dict()
    elif args.posterior:
        res.warnings.append("no posterior: the fit did not converge")
        out["warnings"] = list(res.warnings)
    if args.json:
        # null standard errors (no residual dof) are results, not a failure: plain _finite
        print(json.dumps(_finite(out)))
    else:
        for k, v in res.params.items():
            print(f"{k} = {v:.6g} +- {res.stderr[k]:.3g}")
        print(f"loss {res.loss:.6g} ({n_rows} rows, {res.dof} dof); {res.message}")
        if post is not None:
            print(f"posterior (NUTS, {post.chains} chains x {post.draws} draws, "
                  f"{post.divergences} divergences):")
            for k, sm in post.summary.items():
                gn = sm["gauss_newton"]
                print(f"  {k}: mean {sm['mean']:.6g}, 90 % [{sm['q05']:.6g}, {sm['q95']:.6g}] "
                      f"(Gauss-Newton [{gn['q05']:.6g}, {gn['q95']:.6g}]), "
                      f"R-hat {sm['rhat']:.3f}, ESS {sm['ess']:.0f}")
    for w in res.warnings:
        print(f"flapjax: warning: {w}", file=sys.stderr)
    if not res.converged:
        print(f"flapjax: warning: the fit {res.message}", file=sys.stderr)
        return EXIT_SOLVE_FAILED
    return 0


def _fit(args) -> int:

    if args.plot:
        plot.check_writable(args.plot, image=True)
    if args.steps < 0:
        raise InputError(f"--steps must be non-negative, got {args.steps}")
    limits.check("optimizer steps", args.steps, where="--steps")
    _check_posterior_flags(args)
    cfg, model = _load_model(args)
    names, bounds = parse_params(args.params)
    for n in names:
        params.resolve(model, n)
    data = calibration.read_table(args.data)
    res = calibration.calibrate(model, data, names, bounds=bounds, steps=args.steps)
    out = res.as_dict()
    if args.plot and not res.converged:
        print("flapjax: note: the fit did not converge (exit 1): --plot is not written",
              file=sys.stderr)
    if args.plot and res.converged:  # an exit 1 (not converged) writes nothing

        fig, ax = plot._figure()
        for k in sorted(set(data.order)):
            sel = data.order == k
            yerr = None if data.std is None else data.std[sel]
            ax.errorbar(data.frequency_hz[sel], data.pp[sel], yerr=yerr, fmt="o",
                        label=f"{k}w measured")
            order = np.argsort(data.frequency_hz[sel])
            ax.plot(data.frequency_hz[sel][order], res.predicted[sel][order], "-",
                    label=f"{k}w fitted model")
        title = ", ".join(f"{k} = {v:.4g} +- {res.stderr[k]:.2g}" for k, v in res.params.items())
        plot._finish(ax, "flapping frequency [Hz]", "strain [microstrain p-p]", title)
        plot.save(fig, args.plot)
    return _fit_report(res, args, out, len(data))


#: the files `flapjax calibrate` writes into its output folder (and figures/RECORD_Kw.png).
CALIBRATE_FILES = ("harmonics.csv", "fit.json", "fit.png")


def _calibrate(args) -> int:
    _check_posterior_flags(args)
    man = manifest.load_manifest(args.manifest)
    out = Path(args.out) if args.out else (man.out or man.path.with_name(
        man.path.stem + "-calibration"))
    check_folder(out)
    check_folder(out / "figures")
    if out.is_dir():
        for name in CALIBRATE_FILES:
            check_destination(out / name)
    t0 = time.perf_counter()

    def say(line):
        if not args.quiet:
            print(f"flapjax calibrate: {line} ({time.perf_counter() - t0:.0f} s)",
                  file=sys.stderr, flush=True)

    cal = manifest.run(man, progress=say)
    res = cal.fit
    res.warnings[:0] = cal.warnings
    out_d = res.as_dict()
    out_d.update(_calibration_summary(cal))
    if not res.converged:  # an exit 1 writes nothing (README, "Exit status and errors")
        print(f"flapjax: note: the fit did not converge (exit 1): nothing is written to {out}",
              file=sys.stderr)
        out_d["files"] = []
        return _fit_report(res, args, out_d, len(res.residuals))
    try:
        (out / "figures").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"--out {str(out)!r}: cannot make the folder: {e.strerror}") from None
    write_text(out / "harmonics.csv", manifest.table_csv(cal.rows))
    say("figures")
    figures = _calibration_figures(cal, out / "figures")
    plot.save(_calibration_overview(cal), out / "fit.png")
    out_d["files"] = [str(out / n) for n in CALIBRATE_FILES] + [str(f) for f in figures]
    code = _fit_report(res, args, out_d, len(res.residuals))
    write_text(out / "fit.json", json.dumps(_finite(out_d), indent=1) + "\n")
    say(f"wrote {out}/: {', '.join(CALIBRATE_FILES)} and {len(figures)} figures")
    return code


def _calibration_summary(cal) -> dict:
    fitted = [r for r in cal.rows if not r["holdout"]]
    held = [r for r in cal.rows if r["holdout"]]
    for r, p in zip(fitted, cal.fit.predicted, strict=False):
        r["predicted_pp"] = float(p)
    for r, p in zip(held, cal.holdout_predicted, strict=True):
        r["predicted_pp"] = float(p)
    return {"manifest": str(cal.manifest.path),
            "records": [{"name": a.spec.name, "kind": a.spec.kind,
                         "file": None if a.spec.file is None else str(a.spec.file),
                         "holdout": a.spec.options["holdout"], **a.summary}
                        for a in cal.analyses],
            "holdout_rows": held}


def _calibration_figures(cal, folder) -> list:
    """Per flapping record and harmonic: the steady and rejected windows, their mean with its
    standard error, and the fitted model; per ring-down record: its decays and fits."""
    files = []
    pred = {(r["record"], r["order"]): r.get("predicted_pp") for r in cal.rows}
    for a in cal.analyses:
        if a.ringdown is not None:
            fig = plot.ringdown_decays(a.t, a.x, a.ringdown.decays,
                                       title=f"{a.spec.name}: free decays")
            files.append(folder / f"{a.spec.name}_ringdown.png")
            plot.save(fig, files[-1])
            continue
        if a.table is None:
            continue
        rows = a.table.rows or []
        for j, k in enumerate(a.table.orders):
            fig, ax = plot._figure()
            used = [r for r in rows if r["used"]]
            rej = [r for r in rows if not r["used"]]
            ax.plot([r["start_s"] for r in used], [r["values"][j] for r in used], "o",
                    color="C0", label="steady windows")
            if rej:
                ax.plot([r["start_s"] for r in rej], [r["values"][j] for r in rej], "x",
                        color="C3", label="rejected windows")
            m = float(a.table.mean_pp[j])
            se = float(a.table.std_pp[j]) / max(len(a.table.frequency), 1) ** 0.5
            ax.axhspan(m - se, m + se, color="C0", alpha=0.2,
                       label=f"measured {m:.4g} +- {se:.2g}")
            p = pred.get((a.spec.name, k))
            if p is not None:
                ax.axhline(p, color="C1", label=f"model {p:.4g}"
                           + (" (held out)" if a.spec.options["holdout"] else ""))
            plot._finish(ax, "window start [s]", f"{k}w [microstrain p-p]",
                         f"{a.spec.name}: {k}w at {a.table.mean_frequency:.3f} Hz")
            files.append(folder / f"{a.spec.name}_{k}w.png")
            plot.save(fig, files[-1])
    return files


def _calibration_overview(cal):
    fig, ax = plot._figure()
    rows = [r for r in cal.rows if r.get("predicted_pp") is not None]
    for k in sorted({r["order"] for r in rows}):
        for held in (False, True):
            sel = [r for r in rows if r["order"] == k and r["holdout"] == held]
            if sel:
                ax.errorbar([r["predicted_pp"] for r in sel], [r["pp_microstrain"] for r in sel],
                            yerr=[r["std_microstrain"] for r in sel], fmt="x" if held else "o",
                            label=f"{k}w" + (" held out" if held else ""))
    lim = [min(min(r["predicted_pp"], r["pp_microstrain"]) for r in rows),
           max(max(r["predicted_pp"], r["pp_microstrain"]) for r in rows)]
    ax.plot(lim, lim, "k-", lw=0.6, label="measured = model")
    ax.set_xscale("log")
    ax.set_yscale("log")
    title = ", ".join(f"{k} = {v:.4g} +- {cal.fit.stderr[k]:.2g}"
                      for k, v in cal.fit.params.items())
    plot._finish(ax, "fitted model [microstrain p-p]", "measured [microstrain p-p]", title)
    return fig


def _ringdown(args) -> int:

    if args.plot:
        plot.check_writable(args.plot, image=True)
    if args.min_cycles < 2:
        raise InputError(f"--min-cycles must be an integer >= 2, got {args.min_cycles}")
    if args.nominal_hz is not None and not args.nominal_hz > 0:
        raise InputError(f"--nominal-hz must be positive, got {args.nominal_hz!r}")
    rec, micro = _read_microstrain(args)
    clipped = None
    if rec.units.get(args.channel) == "counts":  # samples at the ADC limits
        raw = rec.channel(args.channel)
        clipped = (raw <= 0) | (raw >= 2**args.adc_bits - 1)
    window = args.start is not None or args.stop is not None
    an = ringdown.fit_decays(rec.t, micro, start=args.start, stop=args.stop,
                             quadratic=args.quadratic, nominal_hz=args.nominal_hz,
                             clipped=clipped, min_cycles=args.min_cycles)
    if window and not an.decays[0].accepted:
        d = an.decays[0]
        raise SolveError(f"the fit of [{d.start:.3f}, {d.stop:.3f}] s is not a result: "
                         f"{d.reason}")
    if not window and not an.decays:
        why = "; ".join(sorted({s.reason for s in an.segments}))
        raise InputError(f"no free decay found in channel {args.channel!r}"
                         + (f" ({why})" if why else "") + "; give --start and --stop")
    out = an.as_dict()
    acc = an.accepted
    if window:
        result = dict(out["decays"][0])
    elif acc:
        result = {"natural_frequency_hz": out["summary"]["natural_frequency_hz"]["median"],
                  "damping_ratio": out["summary"]["damping_ratio"]["median"]}
    else:
        result = {}
    result.update(out)
    result.update({"channel": args.channel, "amplitude_units": "microstrain",
                   "notes": rec.notes})
    if args.plot and acc:  # an exit 1 (no decay accepted) writes nothing
        plot.save(plot.ringdown_decays(rec.t, micro, an.decays,
                                       title=f"{args.file}: channel {args.channel}"), args.plot)
    if args.json:
        _print_json(result)
    else:
        for k, d in enumerate(an.decays):
            se = d.stderr
            verdict = "" if d.accepted else f"  REJECTED: {d.reason}"
            print(f"decay {k + 1} [{d.start:.3f}, {d.stop:.3f}] s: "
                  f"f_n = {d.natural_frequency_hz:.4f} +- {se['natural_frequency_hz']:.4f} Hz, "
                  f"zeta = {d.damping_ratio:.5f} +- {se['damping_ratio']:.5f}, "
                  f"amplitude {d.amplitude:.2f} microstrain"
                  + (f", beta = {d.beta:.3g} +- {se['beta']:.2g}" if args.quadratic else "")
                  + verdict)
        sm = out["summary"]
        if not window and acc:
            fn, z = sm["natural_frequency_hz"], sm["damping_ratio"]
            print(f"{sm['n']} decays accepted, {sm['rejected']} rejected: f_n median "
                  f"{fn['median']:.4f} Hz (IQR {fn['iqr']:.4f}), zeta median {z['median']:.5f} "
                  f"(IQR {z['iqr']:.5f})")
        dfit = an.damping_fit
        if not window and dfit:
            print(f"damping vs amplitude: zeta = {dfit['zeta0']:.5f} (+- "
                  f"{dfit['zeta0_stderr']:.2g}) + {dfit['zeta1']:.4g} (+- "
                  f"{dfit['zeta1_stderr']:.2g}) / microstrain x a, for a in "
                  f"{dfit['amplitude_range'][0]:.0f}-{dfit['amplitude_range'][1]:.0f} microstrain")
        for n in rec.notes:
            print(f"note: {n}")
    if not window and not acc:
        print("flapjax: error: no decay passed the quality gate (reasons above); nothing "
              "written", file=sys.stderr)
        return EXIT_SOLVE_FAILED
    return 0


def _lines_all_orders(ds, x):

    fig, ax = plot._figure()
    for order in ds["order"].values:
        ax.plot(ds[x].values, plot._select(ds, "strain_pp", None, order).values,
                label=f"{order}w")
    plot._finish(ax, plot._label(ds, x), r"strain [$\mu\varepsilon$ peak-to-peak]")
    return fig


#: the files `flapjax demo` writes into its --out folder.
DEMO_FILES = ("results.csv", "fig7_vacuum.png", "fig8_air.png", "fig9_wingbeat.png")


def _demo(args) -> int:
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {str(out)!r} exists and is not a folder")
    check_folder(out)  # before the study: a folder that cannot be made or written is refused
    if out.is_dir():
        for name in DEMO_FILES:
            check_destination(out / name)
    t0 = time.perf_counter()


    print("flapjax demo: paper wing of Schwab, Reid & Jankauski (2019), A = 45 deg, "
          "frequency 5-15 Hz", flush=True)
    res = study.paper_study()
    f = res["freq_hz"]
    H = res["harmonics"]
    for name, status in res["status"].items():
        if np.any(status != 0):
            print(f"flapjax: warning: {name}: {int(np.sum(status != 0))} points not ok",
                  file=sys.stderr)

    # -- table -------------------------------------------------------------------------------
    cases = list(H)
    head = "  f [Hz] " + "".join(f"| {c:^21s} " for c in cases)
    sub = "         " + "".join("|   1w p-p    3w p-p  " for _ in cases)
    print(head + "\n" + sub + "   [microstrain]")
    for i in range(0, len(f), 10 if len(f) > 20 else 1):
        print(f"  {f[i]:6.2f} " + "".join(f"| {H[c][i, 0]:8.1f}  {H[c][i, 1]:8.1f}  "
                                           for c in cases))
    print("\nTable 3 comparison (air, 10 Hz, 45 deg), microstrain p-p:")
    print("                     1w      3w    3w/1w")
    paper = presets.SCHWAB2019_PAPER
    for coupling in ("one-way", "two-way"):
        h = res["table3"][coupling]
        print(f"  flapjax {coupling:8s} {h[0]:7.1f} {h[1]:7.1f}  {h[1] / h[0]:6.3f}")
        p = paper[coupling]
        print(f"  paper   {coupling:8s} {p[1]:7.1f} {p[3]:7.1f}  {p[3] / p[1]:6.3f}")
    e = paper["experiment"]
    print(f"  experiment (air)  {e[1]:7.1f} {e[3]:7.1f}  {e[3] / e[1]:6.3f}")
    ow, tw = res["table3"]["one-way"], res["table3"]["two-way"]
    print(f"  two-way vs one-way: 3w {100 * (tw[1] / ow[1] - 1):+.1f} % (paper "
          f"{100 * (paper['two-way'][3] / paper['one-way'][3] - 1):+.1f} %), "
          f"1w {100 * (tw[0] / ow[0] - 1):+.2f} %")
    for name in ("vacuum", "air two-way"):
        k = int(np.argmax(H[name][:, 1]))
        print(f"  {name}: 3w peak at {f[k]:.2f} Hz")

    # -- files (built in memory, then written atomically) --------------------------------------
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["frequency_hz"] + [f"{c} {k} pp_microstrain".replace(" ", "_")
                                   for c in cases for k in ("1w", "3w")])
    for i in range(len(f)):
        w.writerow([f"{f[i]:.4f}"] + [f"{H[c][i, j]:.6f}" for c in cases for j in (0, 1)])
    figs = {
        "fig7_vacuum.png": plot.harmonics_vs_frequency(
            f, {"1w (vacuum)": H["vacuum"][:, 0], "3w (vacuum)": H["vacuum"][:, 1]},
            title="Strain magnitude vs flap frequency, in vacuum (cf. Fig. 7)"),
        "fig8_air.png": plot.harmonics_vs_frequency(
            f, {"1w two-way": H["air two-way"][:, 0], "3w two-way": H["air two-way"][:, 1],
                "1w one-way": H["air one-way"][:, 0], "3w one-way": H["air one-way"][:, 1]},
            title="Strain magnitude vs flap frequency, in air (cf. Fig. 8)",
            styles={"1w two-way": "C0-", "3w two-way": "C1-", "1w one-way": "C0--",
                    "3w one-way": "C1--"}),
        "fig9_wingbeat.png": plot.wingbeat(
            res["phase"], {"one-way": res["wingbeat"]["one-way"],
                           "two-way": res["wingbeat"]["two-way"]},
            title="Strain over one wingbeat at 10 Hz (cf. Fig. 9)"),
    }
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"--out {str(out)!r}: cannot make the folder: {e.strerror}") from None
    write_text(out / "results.csv", buf.getvalue())
    for name, fig in figs.items():
        plot.save(fig, out / name)
    print(f"\nwrote {out / 'results.csv'} and {', '.join(figs)} in {out}/ "
          f"({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
