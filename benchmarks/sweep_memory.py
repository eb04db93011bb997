"""Peak memory of `flapjax.sweep` as the grid grows (10^4, 10^5 and 10^6 points), each in its own
process so the peak resident set size (ru_maxrss) belongs to that grid alone.

    python benchmarks/sweep_memory.py --json            # add --skip-million for a quick run
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
import numpy as np
import flapjax as fj
from flapjax.sweeps import sweep
n = int(sys.argv[1]); chunk = None if sys.argv[2] == "default" else int(sys.argv[2])
nf = int(round(np.sqrt(n)))
model = fj.presets.schwab2019("air", "two-way")
g = {"kinematics.frequency_hz": np.linspace(5, 15, nf),
     "kinematics.amplitude_deg": np.linspace(30, 60, n // nf)}
t0 = time.perf_counter()
ds = sweep(model, g, outputs=("harmonics", "floquet"), chunk_size=chunk, progress=False)
dt = time.perf_counter() - t0
print(json.dumps({"points": int(ds["status"].size), "seconds": dt,
                  "points_per_s": ds["status"].size / dt,
                  "all_ok": bool((ds["status"] == 0).all()),
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--chunk-size", default="default",
                   help="points per chunk (default: the sweep default)")
    p.add_argument("--skip-million", action="store_true")
    args = p.parse_args(argv)
    sizes = [10_000, 100_000] + ([] if args.skip_million else [1_000_000])
    runs = []
    for n in sizes:
        out = subprocess.run([sys.executable, "-c", CHILD, str(n), str(args.chunk_size)],
                             capture_output=True, text=True, check=True)
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    result = {"chunk_size": args.chunk_size, "runs": runs,
              "rss_ratio_10x_grid": runs[1]["peak_rss_mb"] / runs[0]["peak_rss_mb"]}
    if args.json:
        print(json.dumps(result))
    else:
        for r in runs:
            print(f"{r['points']:>9,d} points: peak RSS {r['peak_rss_mb']:7.0f} MB, "
                  f"{r['points_per_s']:,.0f} points/s")
        print(f"peak RSS ratio for a 10x larger grid: {result['rss_ratio_10x_grid']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
