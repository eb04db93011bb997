"""PteraSoftware 5.1.0 (unsteady ring vortex lattice method) on a rigid flat plate flapping in
forward flight: the peer of flapjax's quasi-steady strip model (issue 17).

The case (one wing of a mirrored pair; the pair's forces are halved):
a rectangular flat plate, span 50 mm, chord 20 mm, root on the flapping axis, flapping
$\\phi(t) = 30^\\circ\\sin(2\\pi f t)$ about the root chord axis, in a free stream U = 5 m/s at
the body angle of attack alpha0; f from the reduced frequency k = pi f c / U. 320 panels on the
pair (8 chordwise x 20 spanwise per wing), prescribed wake, `--cycles` flapping cycles (the
last one is reported).

Usage (minutes per case)::

    pip install -e .[validation]
    python validation/uvlm/run_uvlm.py --k 0.2 --alpha 10

writes `validation/uvlm/cases/k{k}_a{alpha}.json`: time series of the last cycle (lift, thrust,
side force per wing [N], phase t/T), their means and the wall time of the solve.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import time
from pathlib import Path

import numpy as np

SPAN, CHORD, SPEED, AMPLITUDE_DEG, RHO = 0.05, 0.02, 5.0, 30.0, 1.225
HERE = Path(__file__).resolve().parent


def flapping_frequency(k: float) -> float:
    """f [Hz] of the reduced frequency k = pi f c / U."""
    return k * SPEED / (math.pi * CHORD)


def run(k: float, alpha_deg: float, cycles: int = 3, chordwise: int = 8, spanwise: int = 20,
        steps_per_cycle: int = 40) -> dict:
    import pterasoftware as ps  # optional dependency: the `validation` extra

    logging.getLogger("pterasoftware").setLevel(logging.WARNING)
    f = flapping_frequency(k)
    period = 1.0 / f
    # the lattice lies on the mean camber line: a symmetric section is a flat plate
    plate = ps.geometry.airfoil.Airfoil(name="naca0012")
    wing = ps.geometry.wing.Wing(
        wing_cross_sections=[
            ps.geometry.wing_cross_section.WingCrossSection(
                airfoil=plate, num_spanwise_panels=spanwise, chord=CHORD,
                spanwise_spacing="uniform", control_surface_symmetry_type="symmetric"),
            ps.geometry.wing_cross_section.WingCrossSection(
                airfoil=plate, num_spanwise_panels=None, chord=CHORD,
                Lp_Wcsp_Lpp=(0.0, SPAN, 0.0), control_surface_symmetry_type="symmetric"),
        ],
        name="plate", symmetric=True, symmetryNormal_G=(0.0, 1.0, 0.0),
        symmetryPoint_G_Cg=(0.0, 0.0, 0.0), num_chordwise_panels=chordwise,
        chordwise_spacing="uniform")
    airplane = ps.geometry.airplane.Airplane(wings=[wing], name="plate pair")
    # Rigid flapping of the mirrored pair: a rotation of the wing axes would tear the
    # symmetry plane (PteraSoftware refuses it), so the tip section moves on the circle of
    # radius SPAN instead, y = S cos(phi), z = S sin(phi) with phi = A sin(2 pi t / T); the
    # ruled surface between root and tip is the flat plate rotated by phi about the root chord.
    amp = math.radians(AMPLITUDE_DEG)

    def spacing_z(x):
        return float(np.sin(amp * np.sin(x)) / np.sin(amp))

    def spacing_y(x):
        return float((np.cos(amp * np.sin(x)) - 1.0) / ((1.0 - np.cos(amp)) / 2.0))

    wcs_movements = [
        ps.movements.wing_cross_section_movement.WingCrossSectionMovement(
            base_wing_cross_section=wing.wing_cross_sections[0]),
        ps.movements.wing_cross_section_movement.WingCrossSectionMovement(
            base_wing_cross_section=wing.wing_cross_sections[1],
            ampLp_Wcsp_Lpp=(0.0, SPAN * (1.0 - np.cos(amp)) / 2.0, SPAN * np.sin(amp)),
            periodLp_Wcsp_Lpp=(0.0, period, period),
            spacingLp_Wcsp_Lpp=("sine", spacing_y, spacing_z)),
    ]
    wing_movement = ps.movements.wing_movement.WingMovement(
        base_wing=wing, wing_cross_section_movements=wcs_movements)
    airplane_movement = ps.movements.airplane_movement.AirplaneMovement(
        base_airplane=airplane, wing_movements=[wing_movement])
    op = ps.operating_point.OperatingPoint(rho=RHO, vCg__E=SPEED, alpha=alpha_deg)
    op_movement = ps.movements.operating_point_movement.OperatingPointMovement(
        base_operating_point=op)
    movement = ps.movements.movement.Movement(
        airplane_movements=[airplane_movement], operating_point_movement=op_movement,
        delta_time=period / steps_per_cycle, num_cycles=cycles)
    problem = ps.problems.UnsteadyProblem(movement=movement)
    solver = ps.unsteady_ring_vortex_lattice_method.UnsteadyRingVortexLatticeMethodSolver(
        unsteady_problem=problem)
    t0 = time.perf_counter()
    solver.run(prescribed_wake=True, calculate_streamlines=False, show_progress=False)
    wall = time.perf_counter() - t0
    steps = solver.steady_problems
    n_last = steps_per_cycle
    forces = np.array([sp.airplanes[0].forces_W for sp in steps[-n_last:]])  # wind axes
    dt = period / steps_per_cycle
    t = dt * np.arange(len(steps))[-n_last:]
    # wind axes: x along the free stream (drag), z down (minus lift); halve the mirrored pair
    lift, thrust, side = -forces[:, 2] / 2, forces[:, 0] / 2, forces[:, 1] / 2
    return {"k": k, "alpha_deg": alpha_deg, "frequency_hz": f, "speed": SPEED,
            "span": SPAN, "chord": CHORD, "amplitude_deg": AMPLITUDE_DEG, "density": RHO,
            "cycles": cycles, "panels_per_wing": chordwise * spanwise,
            "steps_per_cycle": steps_per_cycle, "wall_s": wall,
            "phase": ((t / period) % 1.0).tolist(), "lift": lift.tolist(),
            "thrust": thrust.tolist(), "side": side.tolist(),
            "mean_lift": float(lift.mean()), "mean_thrust": float(thrust.mean()),
            "pterasoftware": ps.__version__ if hasattr(ps, "__version__") else "5.1.0"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--k", type=float, required=True)
    ap.add_argument("--alpha", type=float, required=True, help="body angle of attack [deg]")
    ap.add_argument("--cycles", type=int, default=3)
    ap.add_argument("--steps", type=int, default=40, help="time steps per cycle")
    ap.add_argument("--chordwise", type=int, default=8)
    ap.add_argument("--spanwise", type=int, default=20)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    res = run(a.k, a.alpha, a.cycles, a.chordwise, a.spanwise, a.steps)
    out = a.out or HERE / "cases" / f"k{a.k:g}_a{a.alpha:g}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    tmp.write_text(json.dumps(res, indent=1))
    tmp.replace(out)
    print(f"{out.name}: mean lift {res['mean_lift']*1e3:.3f} mN, mean thrust "
          f"{res['mean_thrust']*1e3:.3f} mN, {res['wall_s']:.0f} s")


if __name__ == "__main__":
    main()
