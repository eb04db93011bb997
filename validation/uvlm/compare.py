"""flapjax against the committed PteraSoftware results (`cases/*.json`): writes the table of
`validation/uvlm/README.md` and `flapjax_results.json` (issue 17).

For every UVLM case, the same plate (`validation/plate.py`) is solved with flapjax's
quasi-steady strip model in the `SETTINGS`: all terms (suction, circulation lag and the
finite-span lift slope of the attached flow for the pair's aspect ratio 5), the same with the
separation delay, in the attached regime (stall 80 deg) and as plain strip theory, then
suction off (the lag then has nothing to act on), lag off, and both off (the quasi-steady
model of `004_...txt`). Lift and thrust are per wing,
in wind axes (lift normal to the flight velocity, thrust along it); the lift peak's phase
(t/T) is found on a Fourier interpolation (20 harmonics) of each periodic series. Times: the
UVLM's solve as run by `run_uvlm.py`; flapjax's repeated (compiled) `steady_state` on this
machine in the same session.

    python validation/uvlm/compare.py [--fresh] [--table]

Settings already in `flapjax_results.json` are reused unless `--fresh`; `--table` only
rewrites the table.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from plate import PAIR_ASPECT_RATIO, plate_config  # noqa: E402

import flapjax as fj  # noqa: E402
from flapjax._io import atomic_write  # noqa: E402
from flapjax.config.build import build_model  # noqa: E402
from flapjax.loads import loads  # noqa: E402

BASE = ("translational", "rotational", "added-mass")
FULL = BASE + ("suction", "pitch-added-mass")
A = PAIR_ASPECT_RATIO
#: name -> (terms, circulation lag, aspect ratio of the finite-span correction[, aero keys])
SETTINGS = {
    "all (suction + lag + finite span)": (FULL, True, A),
    "all + separation lag (dynamic-stall delay)": (FULL, True, A, {"separation_lag": True}),
    "all, attached flow (stall 80 deg: the UVLM's regime)": (
        FULL, True, A, {"stall_angle_deg": 80.0, "stall_width_deg": 10.0}),
    "all, strip theory (no finite span)": (FULL, True, None),
    # without the suction blend the lag has nothing to act on (and is refused)
    "suction off (so no lag)": (BASE + ("pitch-added-mass",), False, A),
    "lag off": (FULL, False, A),
    "suction and lag off (QS)": (BASE, False, None),
}


def peak_phase(phase, values, harmonics=20, points=4000):
    """Phase (t/T in [0, 1)) of the maximum of a periodic series sampled at `phase`."""
    phase, values = np.asarray(phase), np.asarray(values)
    order = np.argsort(phase)
    phase, values = phase[order], values[order]
    n = np.arange(1, harmonics + 1)
    E = np.exp(-2j * np.pi * np.outer(n, phase))
    c = E @ values / len(values)
    fine = np.linspace(0, 1, points, endpoint=False)
    series = 2 * np.real(np.exp(2j * np.pi * np.outer(fine, n)) @ c)
    return float(fine[np.argmax(series)])


def wind_axes(force, alpha_deg):
    """(lift, thrust) of inertial (= body) forces for the flight velocity U(cos a, 0, -sin a)."""
    a = math.radians(alpha_deg)
    lift = force[:, 0] * math.sin(a) + force[:, 2] * math.cos(a)
    thrust = force[:, 0] * math.cos(a) - force[:, 2] * math.sin(a)
    return lift, thrust


def flapjax_case(k, alpha_deg, terms, lag, aspect_ratio, extra=None, repeats=3):
    cfg = plate_config(k, alpha_deg, terms=terms, circulation_lag=lag,
                       aspect_ratio=aspect_ratio)
    cfg["aero"].update(extra or {})
    model = build_model(cfg)
    sol = fj.steady_state(model)
    sol.z.block_until_ready()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = fj.steady_state(model)
        sol.z.block_until_ready()
        times.append(time.perf_counter() - t0)
    series = loads(sol)
    lift, thrust = wind_axes(series["force"], alpha_deg)
    suction = series["suction_force_wing"][:, 0]
    phase = np.asarray(sol.t) / float(model.period)
    return {"status": int(sol.status), "mean_lift": float(lift.mean()),
            "mean_thrust": float(thrust.mean()), "mean_suction": float(suction.mean()),
            "peak_phase": peak_phase(phase, lift), "wall_s": min(times),
            "phase": phase.tolist(), "lift": lift.tolist(), "thrust": thrust.tolist()}


def main():
    if "--table" in sys.argv:  # the table again from the saved results
        write_results(json.loads((HERE / "flapjax_results.json").read_text()))
        return
    saved = HERE / "flapjax_results.json"
    previous = {}
    if saved.exists() and "--fresh" not in sys.argv:
        previous = {(r["k"], r["alpha_deg"]): r["flapjax"] for r in json.loads(saved.read_text())}
    # by angle: the flight direction is static, one compile per angle and setting
    cases = sorted(HERE.glob("cases/k*_a*.json"),
                   key=lambda p: (json.loads(p.read_text())["alpha_deg"], p.name))
    results = []
    for path in cases:
        u = json.loads(path.read_text())
        row = {"k": u["k"], "alpha_deg": u["alpha_deg"], "uvlm": {
            "mean_lift": u["mean_lift"], "mean_thrust": u["mean_thrust"],
            "peak_phase": peak_phase(u["phase"], u["lift"]), "wall_s": u["wall_s"],
            "phase": u["phase"], "lift": u["lift"], "thrust": u["thrust"]}, "flapjax": {}}
        done = previous.get((u["k"], u["alpha_deg"]), {})
        for name, (terms, lag, ar, *extra) in SETTINGS.items():
            if name in done:  # reuse the saved result of this setting
                row["flapjax"][name] = done[name]
                continue
            row["flapjax"][name] = flapjax_case(u["k"], u["alpha_deg"], terms, lag, ar,
                                                *extra)
            print(path.stem, name, {k: v for k, v in row["flapjax"][name].items()
                                    if not isinstance(v, list)}, flush=True)
        results.append(row)
    write_results(results)


def write_results(results):
    text = json.dumps(results, indent=1)
    atomic_write(HERE / "flapjax_results.json", lambda fh: fh.write(text), binary=False)
    readme = table(results)
    atomic_write(HERE / "README.md", lambda fh: fh.write(readme), binary=False)


def _dphase(a, b):
    return (a - b + 0.5) % 1.0 - 0.5


#: the acceptance cases of issue 17: k = 0.1, 0.2, 0.4 at alpha0 = 5 and 10 deg
ACCEPTANCE = [(k, a) for a in (5.0, 10.0) for k in (0.1, 0.2, 0.4)]


def acceptance(results):
    """Per setting: in how many of the acceptance cases the mean lift is within 10 %, the mean
    thrust of the same sign and within 30 %, the lift peak within 0.01 of a cycle, and which
    cases miss (issue 17's criteria, applied as stated)."""
    rows = {(r["k"], r["alpha_deg"]): r for r in results}
    cases = [rows[c] for c in ACCEPTANCE if c in rows]
    out = {}
    for name in SETTINGS:
        tally = {"lift": [], "thrust": [], "phase": []}
        for r in cases:
            f, u = r["flapjax"].get(name), r["uvlm"]
            if f is None:
                continue
            case = f"k={r['k']:g}/a0={r['alpha_deg']:g}"
            if abs(f["mean_lift"] / u["mean_lift"] - 1) > 0.10:
                tally["lift"].append(case)
            t = f["mean_thrust"] / u["mean_thrust"]
            if not (t > 0 and abs(t - 1) <= 0.30):
                tally["thrust"].append(case)
            if abs(_dphase(f["peak_phase"], u["peak_phase"])) > 0.01:
                tally["phase"].append(case)
        out[name] = {key: (len(cases) - len(miss), len(cases), miss)
                     for key, miss in tally.items()}
    return out


def acceptance_table(results):
    lines = ["", "**Acceptance (issue 17), generated:** cases met of the six (k = 0.1, 0.2, 0.4 x "
             "alpha0 = 5, 10 deg), and the cases that miss.", "",
             "| setting | lift within 10 % | thrust same sign, within 30 % | "
             "peak phase within 0.01 |", "|---|---|---|---|"]

    def cell(v):
        met, n, miss = v
        return f"{met}/{n}" + (f" (misses {', '.join(miss)})" if miss else "")

    for name, v in acceptance(results).items():
        lines.append(f"| {name} | {cell(v['lift'])} | {cell(v['thrust'])} | "
                     f"{cell(v['phase'])} |")
    return "\n".join(lines) + "\n"


def table(results):
    lines = [HEADER, "| k | alpha0 | setting | lift [mN] | UVLM | ratio | thrust [mN] | UVLM | "
             "ratio | peak phase - UVLM | suction [mN] | flapjax [s] | UVLM [s] | speed-up |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(results, key=lambda r: (r["alpha_deg"], r["k"])):
        u = r["uvlm"]
        for name, f in r["flapjax"].items():
            lines.append(
                f"| {r['k']:g} | {r['alpha_deg']:g} | {name} | {1e3 * f['mean_lift']:.2f} | "
                f"{1e3 * u['mean_lift']:.2f} | {f['mean_lift'] / u['mean_lift']:.3f} | "
                f"{1e3 * f['mean_thrust']:.2f} | {1e3 * u['mean_thrust']:.2f} | "
                f"{f['mean_thrust'] / u['mean_thrust']:.2f} | "
                f"{_dphase(f['peak_phase'], u['peak_phase']):+.3f} | "
                f"{1e3 * f['mean_suction']:.2f} | {f['wall_s']:.2f} | {u['wall_s']:.0f} | "
                f"{u['wall_s'] / f['wall_s']:.0f}x |")
    return "\n".join(lines) + "\n" + acceptance_table(results) + FOOTER


HEADER = """# flapjax against the unsteady vortex-lattice method (PteraSoftware 5.1.0)

Generated by `python validation/uvlm/compare.py` from the UVLM runs in `cases/`
(`python validation/uvlm/run_uvlm.py --k K --alpha A`, minutes each; `pip install -e
.[validation]`). Not part of the test suite.

**Case.** A rigid flat plate, span 50 mm, chord 20 mm, root on the flapping axis, flapping
30 deg sin(2 pi f t) about the root chord, in forward flight at U = 5 m/s, the body at the angle
of attack alpha0; k = pi f c / U. UVLM: a mirrored pair, 8 x 20 panels per wing (320 in all),
prescribed wake, 40 steps per cycle, 3 cycles (the last reported), forces halved (one wing).
flapjax: `validation/plate.py` (one rigid cantilever mode, one-way coupling, 24 strips;
circulation lag with the default `lag_functions` = 2), `steady_state` (periodic orbit). The
circulation lag acts on the attached flow only (the attached part of the blend and the
suction; the separated part of eqs. 1.10-1.11 is quasi-steady); "separation lag" adds the
Leishman-Beddoes delay of separation (T_p = 1.7, T_f = 3.0 semichords, literature constants).
Lift and thrust per wing in wind axes; "peak phase" is the lift peak's phase (fraction of the
cycle) minus the UVLM's; "suction" the mean chordwise suction force (wing axes). flapjax times
on this machine (2 shared CPU cores, other agents running: load average 4-7); the UVLM times
were taken on the same machine in an earlier session (load ~8).
"""

FOOTER = """
**Where strip theory is expected to differ.** The strips have no tip loss: a vortex-lattice
wing of aspect ratio 5 (the mirrored pair) has a lift slope near 2 pi AR / (AR + 2) ~ 0.7 x
2 pi, and the strip model carries 2 pi on every strip, so its lift is high where the flow is
attached (the "strip theory" rows; `aspect_ratio` gives Helmbold's slope). Nor do strips feel
each other's downwash or the spanwise flow of flapping (the flapping velocity grows along the
span, so the wake sheds spanwise vorticity the strips do not see). The UVLM in turn has no
separation: its leading edge never stalls and its suction is never lost, at any angle. The
default blend of flapjax (stall angle 20 deg, width 10 deg) separates the flow above 10 deg of
effective angle and fully above 30 deg; at k = 0.4 the tip's induced angle reaches ~45 deg, so
the default loses most of the suction that gives the UVLM its thrust there (Garrick-type
propulsion), and the lift peak, carried by the unlagged separated force, comes early. That is
a difference in the model, not an error of either: the "attached flow" rows move the stall to
80 deg to compare like with like, and meet the criteria in every case. The closest is the
thrust at k = 0.1, alpha0 = 10 deg (both drag, flapjax 0.79 of the UVLM): there the mean thrust
is the small difference of the suction and the pressure drag, and the induced drag of the
finite wing decides. flapjax takes it from lifting-line theory, C_L^2/(pi e A), with e = 0.963
of the rectangular pair from Glauert's method (`lifting_line_efficiency`, a planform property,
not fitted); the earlier shortcut tan(kappa alpha) overstated it by 19 % and gave 1.9x, and
e = 1 gives 0.58x. The separation delay (dynamic stall) keeps the flow attached longer in a
fast oscillation and recovers part of the thrust at k = 0.2-0.4 (e.g. 3.28 against 4.14 mN at
k = 0.4, alpha0 = 5 deg) with literature constants; it does not reach the inviscid UVLM, which
never separates.
"""


if __name__ == "__main__":
    main()
