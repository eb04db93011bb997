import os
import sys
from pathlib import Path

import jax
import pytest
from hypothesis import settings

import flapjax as fj  # turns on float64

jax.config.update("jax_numpy_dtype_promotion", "strict")

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
sys.path.insert(0, str(Path(__file__).parent))
os.environ.setdefault("MPLBACKEND", "Agg")
# the CLI's compilation cache (flapjax._cache) stays off in tests: nothing is written to the
# user's cache folder, in this process (run_cli) or in a subprocess (inherits the variable)
os.environ.setdefault("FLAPJAX_NO_CACHE", "1")



@pytest.fixture(autouse=True, scope="module")
def _release_compiled_code(request):
    """In the slow set (`-m slow`), drop JAX's compiled executables after each test module.
    XLA's CPU code of every executable stays mapped in memory while it is cached, and one
    process running the whole slow set passed the kernel's limit on memory mappings
    (vm.max_map_count, 65530) and aborted in a compile. The default set keeps its caches (its
    modules share compiled functions, and it stays far below the limit)."""
    yield
    if request.config.getoption("markexpr", "") == "slow":
        jax.clear_caches()


# hypothesis profiles (tests/test_fuzz.py): the default pass of the default suite, and a deep one,
# `python -m pytest tests/test_fuzz.py --hypothesis-profile=long`.
settings.register_profile("default", max_examples=40, deadline=None, derandomize=True)
settings.register_profile("long", max_examples=int(os.environ.get("FLAPJAX_FUZZ_EXAMPLES", 2000)),
                          deadline=None)


#: default-suite tests moved to the slow set to keep `python -m pytest` under 5 minutes on 2
#: cores (each 4-11 s, mostly compilation). Every property they check keeps a cheaper test in
#: the default set, or is a second instance of one (another kinematics, another layer); CI
#: runs them all (`python -m pytest -m slow`).
SLOW_IN_CI_ONLY = {
    # the plate instance (7-9 s); the beam instance of the same reference stays in the default
    "test_qs_numpy_reference.py::test_vector_field_equals_the_numpy_reference[resonant_wing_model2]",
    "test_calibrate.py::test_fit_gradients_match_finite_differences",
    "test_references.py::test_loads_series_and_energy_balance_against_numpy",
    "test_references.py::test_beam_matrices_match_a_numpy_assembly[patch]",
    "test_solve.py::test_fixed_step_convergence_order[solver0-5]",
    "test_solve.py::test_unrolled_rk_equals_diffeqsolve",
    "test_solve.py::test_monodromy_equals_jacfwd_of_flow_map",
    "test_design.py::test_frequency_and_mass_outputs_against_hand_values",
    "test_kinematics3d.py::test_kinematics_conformance[stroke-deviation-pitch]",
    "test_kinematics3d.py::test_kinematics_conformance[triangular-fourier]",
    "test_kinematics3d.py::test_kinematics_conformance[body-constant]",
    "test_kinematics3d.py::test_kinematics_conformance[rotor]",
    "test_config_cli.py::test_demo_writes_results",
    "test_outputs.py::test_sweep_of_registry_outputs_equals_a_loop",
    "test_outputs.py::test_rotor_outputs_match_previous",
    "test_loads.py::test_energy_balance[exact-drag]",
    "test_loads.py::test_section_motion_of_a_rigid_pitching_wing",
    "test_structure.py::test_high_modes_finite_and_stable",
    "test_sweep.py::test_more_workers_than_points_per_chunk",
    "test_sweep.py::test_neutral_orbits_are_not_flagged_at_low_frequency",
    "test_beam.py::test_mode_table_without_strain_rows_uses_curvature",
    # session 8: the default set had grown to 332 s on 2 cores (460 tests); these 4-9 s
    # tests keep it under 5 minutes. The last two were the default set's only instances of
    # their check (the fit Jacobian against central differences, Heun's order 2).
    "test_quasisteady.py::test_translational_face_on_equals_exact_normal_drag",
    "test_kinematics3d.py::test_kinematics_conformance[body-periodic]",
    "test_beam.py::test_flapjax_mass_normalised_to_1e10",
    "test_beam.py::test_frequencies_equal_scipy_generalised_eigh",
    "test_sweep.py::test_auto_steps_low_frequency",
    "test_references.py::test_section_motion_against_numpy",
    "test_calibrate.py::test_the_fits_own_jacobian_matches_finite_differences",
    "test_solve.py::test_fixed_step_convergence_order[solver1-2]",
    "test_solve.py::test_against_independent_scipy[air-two-way-False]",
    # session 9: the default set measured 353 s on the CI clone (the machine ran about 1.3x
    # slower than in session 8). The slow set (CI) runs these. The default set keeps a check of
    # the same kind for each but the design-file errors: the other case of the parametrised
    # ones, vmap over frequency (test_solve), the three-parameter sweep product.
    "test_design.py::test_design_file_errors",
    "test_solve.py::test_grad_3w_matches_central_differences[zeta]",
    "test_beam.py::test_vmap_over_thickness_equals_loop",
    "test_references.py::test_beam_matrices_match_a_numpy_assembly[rod]",
    "test_kinematics3d.py::test_kinematics_conformance[base-excitation]",
    "test_sweep.py::test_product_two_params_uneven_chunks",
    # session 14: the default set measured 256 s and 303 s at two moments of the same hour
    # (460 tests); the other two cases keep the check
    "test_sweep.py::test_zip_and_more_params[1]",
}


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.nodeid.split("/")[-1] in SLOW_IN_CI_ONLY:
            item.add_marker(pytest.mark.slow)


def run_cli(*args, cwd=None):
    """`flapjax ARGS` in this process (no interpreter and JAX start, about 4 s each): an object
    with `returncode`, `stdout` and `stderr`, like `subprocess.run`. The tests that are about
    the process itself (exit status, no traceback) keep a real subprocess."""
    import contextlib
    import io
    from types import SimpleNamespace

    from flapjax import cli

    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = cli.main([str(a) for a in args])
            except SystemExit as e:  # argparse
                code = e.code if isinstance(e.code, int) else 2
    finally:
        os.chdir(old)
    return SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


@pytest.fixture(scope="session")
def air2():
    return fj.presets.schwab2019("air", "two-way")


@pytest.fixture(scope="session")
def air1():
    return fj.presets.schwab2019("air", "one-way")


@pytest.fixture(scope="session")
def vac():
    return fj.presets.schwab2019("vacuum", "two-way")
