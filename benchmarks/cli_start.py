"""Process start to JSON of `flapjax steady`, `fit` and `modes` (issue 14, fast start): cold
(an empty compilation cache), warm (the cache filled by an earlier run) and with the cache off
(`FLAPJAX_NO_CACHE=1`), against `python -c "import jax"` and `flapjax --help` in the same run.

    python benchmarks/cli_start.py [--repeats 3] [--commands steady,fit,modes] [--json]

Every figure is the wall time of a fresh `python -m flapjax ...` process, from its start to its
exit right after it printed its JSON (the JSON is parsed: a run that fails is an error). Cold:
each repeat gets its own empty cache folder; warm: one folder, filled by an untimed warm-up
run; off: `FLAPJAX_NO_CACHE=1`. The load of the machine (os.getloadavg) is printed before and
after: on a shared 2-core machine take the minimum, and the CPU time (user + system of the
process, all threads), which the load changes least.

`fit` fits C and zeta (the default `--params aero.C,modes.damping_ratio`) of schwab2019-air to
a 22-row table: 1w and 3w at 11 flapping frequencies 5-15 Hz, written from the model itself
(C = 2.4, zeta = 0.018, against the preset's 3.0 and 0.0129 as the start; the rows carry a
+-1 % deterministic ripple and a 1 % + 0.5 microstrain standard deviation), the shape of
the paper wing's Table 3 harmonics (Schwab, Reid & Jankauski 2019).
"""

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import flapjax  # noqa: F401  (float64)
from flapjax.calibration import HarmonicData, predict
from flapjax.config import apply_set, build_model, load_config, validate

TRUE = {"aero.C": 2.4, "modes.damping_ratio[0]": 0.018}


def write_table(path: Path) -> int:
    """The 22-row harmonic table of the module docstring; returns the row count."""
    cfg = validate(load_config("schwab2019-air"))
    for key, value in TRUE.items():
        cfg = apply_set(cfg, f"{key}={value}")
    model = build_model(validate(cfg))
    f = np.repeat(np.linspace(5.0, 15.0, 11), 2)
    order = np.tile([1, 3], 11)
    pp = predict(model, HarmonicData(frequency_hz=f, order=order, pp=np.ones(f.size)))
    pp = pp * (1 + 0.01 * np.sin(1.7 * np.arange(f.size)))
    lines = ["frequency_hz,order,pp_microstrain,std_microstrain"]
    lines += [f"{a:.4f},{k},{p:.6f},{0.01 * p + 0.5:.6f}" for a, k, p in zip(f, order, pp,
                                                                          strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return f.size


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed(argv, env) -> tuple[float, float]:
    """(wall, CPU) seconds from the start of `argv` to its exit; its stdout's last line must be
    JSON. CPU (user + system, all threads) is what a loaded shared machine changes least."""
    c0, t0 = _children_cpu(), time.perf_counter()
    out = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=600)
    dt, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} exited {out.returncode}: {out.stderr[-2000:]}")
    if argv[-1] == "--json":
        json.loads(out.stdout.strip().splitlines()[-1])
    return dt, cpu


def stats(runs) -> dict:
    wall, cpu = [w for w, _ in runs], [c for _, c in runs]
    return {"min_s": min(wall), "median_s": statistics.median(wall), "runs_s": wall,
            "cpu_min_s": min(cpu), "cpu_runs_s": cpu}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--commands", default="steady,fit,modes")
    p.add_argument("--json", action="store_true", help="one line")
    args = p.parse_args()
    work = Path(tempfile.mkdtemp(prefix="flapjax-cli-start-"))
    table = work / "table.csv"
    rows = write_table(table)
    py = [sys.executable]
    commands = {
        "steady": py + ["-m", "flapjax", "steady", "schwab2019-air", "--json"],
        "fit": py + ["-m", "flapjax", "fit", "schwab2019-air", "--data", str(table), "--json"],
        "modes": py + ["-m", "flapjax", "modes", "schwab2019-air", "--json"],
    }
    base = {k: v for k, v in os.environ.items()
            if k not in ("FLAPJAX_NO_CACHE", "FLAPJAX_CACHE_DIR")}
    load_before = os.getloadavg()
    res = {"cpus": os.cpu_count(), "python": sys.version.split()[0],
           "fit_table_rows": rows, "load_before": load_before, "repeats": args.repeats}
    baseline = {}
    for name, argv in {"python -c pass": py + ["-c", "pass"],
                       "python -c 'import jax'": py + ["-c", "import jax"],
                       "flapjax --help": py + ["-m", "flapjax", "--help"]}.items():
        timed(argv, base)  # warm-up (the file system cache)
        baseline[name] = stats([timed(argv, base) for _ in range(args.repeats)])
    res["baseline"] = baseline
    for name in args.commands.split(","):
        argv = commands[name]
        warm_dir = work / f"warm-{name}"
        warm_env = {**base, "FLAPJAX_CACHE_DIR": str(warm_dir)}
        timed(argv, warm_env)  # fills the warm cache
        cold, warm, off = [], [], []
        for i in range(args.repeats):
            cold.append(timed(argv, {**base, "FLAPJAX_CACHE_DIR": str(work / f"cold-{name}-{i}")}))
            warm.append(timed(argv, warm_env))
            off.append(timed(argv, {**base, "FLAPJAX_NO_CACHE": "1"}))
        size = sum(f.stat().st_size for f in warm_dir.rglob("*") if f.is_file())
        res[name] = {"cold": stats(cold), "warm": stats(warm), "cache_off": stats(off),
                     "cache_entries": sum(1 for _ in warm_dir.iterdir()),
                     "cache_mb": size / 1e6,
                     "warm_over_import_jax": min(w for w, _ in warm) / baseline[
                         "python -c 'import jax'"]["min_s"]}
    res["load_after"] = os.getloadavg()
    res["acceptance_fit"] = {"warm_le_5s": None, "cold_le_15s": None}
    if "fit" in res:
        res["acceptance_fit"] = {"warm_le_5s": res["fit"]["warm"]["min_s"] <= 5.0,
                                 "cold_le_15s": res["fit"]["cold"]["min_s"] <= 15.0,
                                 "warm_cpu_le_5s": res["fit"]["warm"]["cpu_min_s"] <= 5.0,
                                 "cold_cpu_le_15s": res["fit"]["cold"]["cpu_min_s"] <= 15.0}
    print(json.dumps(res) if args.json else json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
