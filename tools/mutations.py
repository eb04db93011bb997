"""Mutation check: are the physics tests able to fail?

Applies a curated list of physical mutations (signs, factors, reference points) one at a time
to a temporary copy of the repository, runs the tests each mutation names there, and reports
whether the mutation was caught (the tests failed). Not part of CI: run it before resolving an
issue that touches physics, and put its table in the note.

    python tools/mutations.py                 # every mutation: progress lines, then a table
    python tools/mutations.py --json out.json # and the JSON report
    python tools/mutations.py --only cp_025 inertial_sign
    python tools/mutations.py --list

The copy is the working tree (without .git, .venv and caches; `--ref HEAD`: a commit, when
others' edits in progress break the tree) beside a link to ../shared, so
the tests' data paths hold. Before the mutations, the union of the named test subsets runs once
on the unmutated copy (the baseline); a mutation counts as caught only if the baseline passed.
The venv's `python` runs pytest with `PYTHONPATH` set to the copy, and the copy's `flapjax`
is checked to be the one imported.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFS = "tests/test_references.py"


@dataclass
class Mutation:
    name: str
    what: str  # the physics that is broken
    file: str
    old: str
    new: str
    tests: list[str]  # pytest node ids or files
    k: str | None = None  # pytest -k expression
    count: int = 1  # occurrences of `old` that must exist (all are replaced)
    result: dict = field(default_factory=dict)


MUTATIONS = [
    Mutation("inertial_sign", "sign of the inertial (Euler) forcing -alpha'' S^y (model eq.)",
             "flapjax/model.py", "inertial = -(", "inertial = (",
             [REFS, "tests/test_physics.py"], k="cross_products or two_way_lowers_3w"),
    Mutation("inertial_sign_table3", "the same sign, against Table 3 of 000_...txt alone "
             "(the 28-45 % window of the two-way 3w reduction)",
             "flapjax/model.py", "inertial = -(", "inertial = (",
             ["tests/test_physics.py"], k="two_way_lowers_3w"),
    Mutation("centrifugal_sign", "sign of the centrifugal softening -(W_x^2 + W_y^2) q",
             "flapjax/model.py",
             "stiffness = self.natural_frequency**2 - (w[0] ** 2 + w[1] ** 2)",
             "stiffness = self.natural_frequency**2 + (w[0] ** 2 + w[1] ** 2)",
             [REFS, "tests/test_solve.py"],
             k="cross_products or (against_independent_scipy and vacuum)"),
    Mutation("gyroscopic_sign", "sign of the gyroscopic term W_z W_y S^y (004 eq. 3.55)",
             "flapjax/model.py", "(wd[0] + w[2] * w[1]) * self.mass_moment_y",
             "(wd[0] - w[2] * w[1]) * self.mass_moment_y", [REFS], k="cross_products"),
    Mutation("coriolis_x_sign", "sign of W_z W_x S^x (body rotation x flapping, twist forcing)",
             "flapjax/model.py", "(w[2] * w[0] - wd[1]) * self.mass_moment_x",
             "(-w[2] * w[0] - wd[1]) * self.mass_moment_x", [REFS], k="cross_products"),
    Mutation("zeta_factor", "factor 2 in the modal damping 2 zeta w qdot",
             "flapjax/model.py", "damping = 2.0 * self.damping_ratio",
             "damping = 1.0 * self.damping_ratio",
             [REFS, "tests/test_solve.py"],
             k="cross_products or (against_independent_scipy and vacuum)"),
    Mutation("aero_damping_sign", "sign of the aerodynamic damping Q_zeta (000 eq. 13)",
             "flapjax/aero.py", "damping = 2.0 * k * (modes.shape",
             "damping = -2.0 * k * (modes.shape",
             ["tests/test_solve.py", "tests/test_physics.py"],
             k="(against_independent_scipy and air-two-way-True) or two_way_lowers_3w"),
    Mutation("drag_half", "1/2 of the dynamic pressure in the normal drag (000 eq. 7)",
             "flapjax/aero.py", "k = -0.5 * self.density * self.C\n        if self.coupling",
             "k = -1.0 * self.density * self.C\n        if self.coupling",
             ["tests/test_solve.py"], k="against_independent_scipy and air-two-way-False"),
    Mutation("qs_half", "1/2 of the dynamic pressure in the translational force (004 eq. 1.9)",
             "flapjax/aero.py", "f = -sgn * 0.5 * density", "f = -sgn * 1.0 * density",
             [REFS], k="each_strip_term and trans"),
    Mutation("cp_025", "quasi-steady centre of pressure 0.05 -> 0.25 chord (Dickinson 1999)",
             "flapjax/aero.py", "0.82 * alpha / jnp.pi + 0.05", "0.82 * alpha / jnp.pi + 0.25",
             [REFS], k="twisting_wing_matches"),
    Mutation("rot_force_point", "rotational force at the quarter chord -> mid-chord",
             "flapjax/aero.py", "s.x_le - 0.25 * s.chord", "s.x_le - 0.5 * s.chord",
             [REFS], k="each_strip_term and rot"),
    Mutation("rot_axis_coeff", "C_rot = pi (0.75 - x0) -> pi (0.5 - x0) (004 eq. 1.13)",
             "flapjax/aero.py", "jnp.pi * (0.75 - s.axis_fraction)",
             "jnp.pi * (0.5 - s.axis_fraction)", [REFS], k="each_strip_term and rot"),
    Mutation("twist_in_alpha", "sign of the elastic twist in the normal velocity",
             "flapjax/aero.py", "vz = vz + w_ref - twist * vx", "vz = vz + w_ref + twist * vx",
             [REFS], k="twisting_wing_matches and two-way"),
    Mutation("twist_rate_sign", "sign of the elastic twist rate in the pitch rate",
             "flapjax/aero.py", "pitch = pitch - twist_rate", "pitch = pitch + twist_rate",
             [REFS], k="each_strip_term and rot"),
    Mutation("added_mass_coeff", "added mass pi/4 c^2 -> pi/2 c^2 (004 eq. 1.8), matrix",
             "flapjax/aero.py", "return jnp.pi / 4 * chord**2", "return jnp.pi / 2 * chord**2",
             [REFS, "tests/test_quasisteady.py"],
             k="twisting_wing_matches or added_mass_lowers"),
    Mutation("added_mass_force", "added-mass force pi/4 -> pi/2 (rigid acceleration part)",
             "flapjax/aero.py", "-density * jnp.pi / 4 * s.chord**2",
             "-density * jnp.pi / 2 * s.chord**2", [REFS], k="each_strip_term and am"),
    Mutation("rigid_un_sign", "sign of -Omega_y x in the rigid normal velocity",
             "flapjax/aero.py", "motion.omega[0] * modes.y - motion.omega[1] * modes.x",
             "motion.omega[0] * modes.y + motion.omega[1] * modes.x",
             [REFS], k="loads_instant"),
    Mutation("strain_zg", "gauge height z_g = t/2 + h_g -> t + h_g (beam modes)",
             "flapjax/modes/beam.py", "zg = (sec.thickness / 2 + g.grid_height)",
             "zg = (sec.thickness + g.grid_height)", [REFS], k="patch_wing_frequencies"),
    Mutation("strain_zg_cantilever", "gauge height z_g = t/2 + h_g -> t + h_g (cantilever)",
             "flapjax/modes/cantilever.py", "zg = (wing.thickness / 2 + g.grid_height)",
             "zg = (wing.thickness + g.grid_height)",
             ["tests/test_structure.py"], k="gauge_strain"),
    Mutation("neutral_axis_offset", "strain from the plate mid-plane instead of the neutral axis",
             "flapjax/modes/beam.py", "dist = zg - sec.z_na", "dist = zg",
             [REFS], k="patch_wing_frequencies"),
    Mutation("parallel_axis", "EI about the plate mid-plane instead of the neutral axis",
             "flapjax/wing.py", "(Io + A * (z - z_na) ** 2)", "(Io + A * z ** 2)",
             [REFS], k="composite_section"),
    Mutation("mass_coupling_sign", "sign of the bending-twist mass coupling mu (x_cg - x_ea)",
             "flapjax/modes/beam.py", "outer(sec.mass_per_length * e, Bw, Bt)",
             "outer(-sec.mass_per_length * e, Bw, Bt)", [REFS], k="beam_matrices and rod"),
    Mutation("rotor_normalisation", "U = 2 f Phi R -> f Phi R in C_l, C_d (002 eq. 3)",
             "flapjax/loads.py", "U = 2 * frequency * stroke_amplitude * radius",
             "U = frequency * stroke_amplitude * radius", [REFS], k="rotor_coefficients"),
    Mutation("aero_power_sign", "sign of the aerodynamic power -int p u_n dA",
             "flapjax/loads.py", '"aero_power": -jnp.sum(', '"aero_power": jnp.sum(',
             [REFS], k="loads_series"),
    Mutation("root_torque_qdq", "factor 2 in d/dt (alpha' q.q) of the drive torque",
             "flapjax/loads.py", "2 * ad * (q @ qd)", "ad * (q @ qd)", [REFS],
             k="root_torque_is_the_rate"),
    Mutation("thrust_tilt_sign", "sign of the twist tilt of the force, n = (-W_x, 0, 1)",
             "flapjax/loads.py", "-jnp.sum(md.area * p * slope)", "jnp.sum(md.area * p * slope)",
             [REFS], k="loads_instant"),
]


def copy_tree(dst: Path, ref: str | None = None) -> Path:
    """The working tree (or the commit `ref`) at dst/main, with dst/shared linked to the real
    ../shared."""
    main = dst / "main"
    if ref is None:
        ignore = shutil.ignore_patterns(".git", ".venv", "__pycache__", ".pytest_cache",
                                        "*.egg-info", ".ruff_cache", "site",
                                        ".ipynb_checkpoints")
        shutil.copytree(ROOT, main, ignore=ignore)
    else:
        main.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", ref], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(main)], input=archive, check=True)
    shared = ROOT.parent / "shared"
    if shared.exists():
        (dst / "shared").symlink_to(shared)
    return main


def run_tests(main: Path, tests: list[str], k: str | None,
              timeout: float) -> tuple[int, str, float]:
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
           "-m", "slow or not slow", *tests]
    if k:
        cmd += ["-k", k]
    env = dict(os.environ, PYTHONPATH=str(main), JAX_PLATFORMS="cpu")
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, cwd=main, env=env, capture_output=True, text=True,
                           timeout=timeout)
        rc, out = p.returncode, p.stdout + p.stderr
    except subprocess.TimeoutExpired as e:
        rc, out = -1, f"timeout after {timeout:g} s\n{e.stdout or ''}"
    return rc, out, time.perf_counter() - t0


def check_import(main: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(main))
    p = subprocess.run([sys.executable, "-c", "import flapjax; print(flapjax.__file__)"],
                       cwd=main, env=env, capture_output=True, text=True)
    path = p.stdout.strip()
    if not path.startswith(str(main)):
        raise SystemExit(f"the copy imports flapjax from {path!r}, not from {main}: "
                         f"{p.stderr.strip()[-300:]}")


def apply(main: Path, m: Mutation) -> str:
    f = main / m.file
    text = f.read_text()
    n = text.count(m.old)
    if n != m.count:
        raise ValueError(f"{m.name}: {m.old!r} occurs {n} times in {m.file}, expected {m.count}")
    f.write_text(text.replace(m.old, m.new))
    return text


def summary_line(out: str) -> str:
    lines = [s for s in out.strip().splitlines() if s.strip()]
    for s in reversed(lines):
        if " passed" in s or " failed" in s or " error" in s or "timeout" in s:
            return s.strip("= ")
    return lines[-1] if lines else ""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", help="names of the mutations to run")
    ap.add_argument("--list", action="store_true", help="list the mutations and exit")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated run")
    ap.add_argument("--ref", help="copy this commit (git archive) instead of the working tree")
    ap.add_argument("--timeout", type=float, default=600.0, help="per test run [s]")
    ap.add_argument("--json", help="also write the JSON report to this file ('-': stdout)")
    args = ap.parse_args(argv)
    todo = [m for m in MUTATIONS if not args.only or m.name in args.only]
    if args.list:
        for m in todo:
            print(f"{m.name:22s} {m.file:28s} {m.what}")
        return 0
    unknown = set(args.only or ()) - {m.name for m in MUTATIONS}
    if unknown:
        raise SystemExit(f"unknown mutations: {sorted(unknown)}")
    with tempfile.TemporaryDirectory(prefix="flapjax-mut-") as tmp:
        main_dir = copy_tree(Path(tmp), args.ref)
        check_import(main_dir)
        for m in todo:  # every mutation must apply to the current code
            apply(main_dir, m)
            (main_dir / m.file).write_text((ROOT / m.file).read_text())
        baseline_ok = True
        if not args.no_baseline:
            files = sorted({t for m in todo for t in m.tests})
            ks = [f"({m.k})" for m in todo if m.k]
            k = None if any(m.k is None for m in todo) else " or ".join(sorted(set(ks)))
            rc, out, dt = run_tests(main_dir, files, k, args.timeout)
            baseline_ok = rc == 0
            print(f"baseline: {'pass' if baseline_ok else 'FAIL'} ({dt:.0f} s) "
                  f"{summary_line(out)}", flush=True)
            if not baseline_ok:
                print(out[-3000:])
        for m in todo:
            original = apply(main_dir, m)
            try:
                rc, out, dt = run_tests(main_dir, m.tests, m.k, args.timeout)
            finally:
                (main_dir / m.file).write_text(original)
            # 1: tests failed. 2-5 (interrupted, internal or usage error, none collected) and
            # timeouts are not a catch: the mutation itself may be broken.
            caught = rc == 1 and baseline_ok
            m.result = {"caught": caught, "returncode": rc, "seconds": round(dt, 1),
                        "summary": summary_line(out)}
            print(f"{m.name:22s} {'caught' if caught else 'NOT CAUGHT':10s} {dt:6.0f} s  "
                  f"{m.result['summary']}", flush=True)
    rows = [("mutation", "file", "caught", "s", "tests (-k)")]
    for m in todo:
        rows.append((m.name, m.file, "yes" if m.result["caught"] else "NO",
                     f"{m.result['seconds']:.0f}", f"{' '.join(m.tests)} -k '{m.k}'"))
    print()
    print("| " + " | ".join(rows[0]) + " |")
    print("|" + "---|" * len(rows[0]))
    for r in rows[1:]:
        print("| " + " | ".join(r) + " |")
    caught = sum(m.result["caught"] for m in todo)
    print(f"\n{caught} of {len(todo)} mutations caught"
          + ("" if baseline_ok or args.no_baseline else " (baseline failed: none counted)"))
    report = {"baseline_ok": baseline_ok, "caught": caught, "total": len(todo),
              "mutations": [asdict(m) for m in todo]}
    if args.json == "-":
        print(json.dumps(report, indent=1))
    elif args.json:
        Path(args.json).write_text(json.dumps(report, indent=1) + "\n")
    return 0 if caught == len(todo) else 1


if __name__ == "__main__":
    sys.exit(main())
