import functools

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from reference import PaperWing

import flapjax as fj
from flapjax import solve as S
from flapjax.config import build_model
from flapjax.config.published import resonant_wing_config
from flapjax.signal import peak_to_peak
from flapjax.solve import _eigvals, _solve

A45 = np.deg2rad(45.0)


def with_(model, **leaves):
    paths = {
        "C": lambda m: m.aero.C,
        "zeta": lambda m: m.modes.damping_ratio,
        "frequency": lambda m: m.kinematics.frequency,
        "amplitude": lambda m: m.kinematics.amplitude,
    }
    for k, v in leaves.items():
        model = eqx.tree_at(paths[k], model, jnp.asarray(v, dtype=jnp.float64))
    return model


@eqx.filter_jit
def h13(model):
    return fj.steady_state(model).harmonics("gauge", (1, 3))


# --- steady state against a long transient and against scipy ------------------------------------


@pytest.mark.parametrize("case, periods", [("air2", 80), ("vac", 120)])
def test_steady_equals_long_transient(case, periods, request):
    # the transient from rest decays like max|multiplier|^periods: 0.26^80 in air and
    # 0.845^120 = 2e-9 in vacuum, so the last period is periodic to well below 1e-6.
    model = request.getfixturevalue(case)
    tr = fj.simulate(model, periods)
    np.testing.assert_allclose(tr.harmonics("gauge", (1, 3)), h13(model), rtol=1e-6)
    assert tr.t.shape == (periods * 128 + 1,)


@pytest.mark.parametrize(
    "medium, coupling, linearised",
    [("air", "two-way", True), ("air", "one-way", True), ("vacuum", "two-way", True),
     ("air", "two-way", False)],
)
def test_against_independent_scipy(medium, coupling, linearised):
    model = fj.presets.schwab2019(medium, coupling)
    if not linearised:
        model = eqx.tree_at(lambda m: m.aero, model,
                            fj.NormalDrag(3.0, 1.22, coupling, linearised=False))
    air = medium == "air"
    ref = PaperWing(fn_hz=29.06 if air else 30.23, zeta=0.0129 if air else 0.0089,
                    rho=1.22 if air else 0.0, coupling=coupling, linearised=linearised)
    expected, z0 = ref.harmonics(10.0, A45, periods=100 if air else 160)
    sol = fj.steady_state(model)
    np.testing.assert_allclose(sol.harmonics("gauge", (1, 3)), expected, rtol=1e-6)
    np.testing.assert_allclose(sol.z[0], z0, rtol=1e-6, atol=1e-12)


def test_newton_stop_on_the_predicted_correction_keeps_the_orbit(air2):
    """Newton stops when the correction the next pass would make is predicted below rtol
    (the final pass makes it). Against the same solve run for two more Newton passes with
    rtol = 0 (every pass taken): the orbits agree to round-off, the multipliers too."""
    model = eqx.tree_at(lambda m: m.aero, air2, fj.NormalDrag(3.0, 1.22, linearised=False))
    sol = fj.steady_state(model)
    k = int(sol.newton_steps)
    more = fj.steady_state(model, max_newton=k + 1, rtol=0.0, throw=False)
    assert int(more.newton_steps) == k + 2
    scale = float(jnp.max(jnp.abs(more.z)))
    assert float(jnp.max(jnp.abs(sol.z - more.z))) < 1e-14 * scale
    np.testing.assert_allclose(sol.multipliers, more.multipliers, rtol=1e-12)
    assert int(sol.status) == 0 and float(sol.residual) < 1e-12


@pytest.mark.parametrize("mode", ["reverse", pytest.param("forward", marks=pytest.mark.slow)])
def test_floquet_multiplier_gradient_includes_the_orbit_shift(air2, mode):
    """d max|mu| / d zeta (`floquet_max_abs`, through `orbit_multipliers`) of the exact-drag
    orbit against central differences of the whole solve: the monodromy depends on the orbit,
    so its derivative needs dM/dz dz*/dzeta as well as dM/dzeta (without it: 1.6e-3 off, found
    in review). Reverse mode in the default set; forward mode, and a batch of two lanes giving
    the same values, in the slow set (each is a compile of its own)."""
    model = eqx.tree_at(lambda m: m.aero, air2, fj.NormalDrag(3.0, 1.22, linearised=False))

    def mu(zeta):
        m = eqx.tree_at(lambda x: x.modes.damping_ratio, model, zeta)
        return fj.steady_state(m).floquet_max_abs

    z0 = model.modes.damping_ratio
    h = 1e-6 * z0
    fd = (mu(z0 + h) - mu(z0 - h)) / (2 * h[0])
    if mode == "reverse":
        np.testing.assert_allclose(jax.grad(mu)(z0)[0], fd, rtol=1e-7)
        return
    np.testing.assert_allclose(jax.jacfwd(mu)(z0)[0], fd, rtol=1e-7)
    batch = fj.solve.stack_models([model, model])
    np.testing.assert_allclose(fj.steady_state_batch(batch).floquet_max_abs,
                               [mu(z0)] * 2, rtol=1e-12)


def test_rtol_as_a_numpy_scalar(air2):
    """`rtol` from numpy or JAX (a traced leaf of the compiled solve) works like a float."""
    model = eqx.tree_at(lambda m: m.aero, air2, fj.NormalDrag(3.0, 1.22, linearised=False))
    ref = fj.steady_state(model)
    for rtol in (np.float64(1e-12), jnp.asarray(1e-12)):
        sol = fj.steady_state(model, rtol=rtol)
        assert int(sol.status) == 0
        np.testing.assert_allclose(sol.z, ref.z, rtol=0, atol=1e-14 * float(jnp.max(ref.z)))


def test_nonlinear_newton_converges(air2):
    model = eqx.tree_at(lambda m: m.aero, air2, fj.NormalDrag(3.0, 1.22, linearised=False))
    sol = fj.steady_state(model)
    assert int(sol.newton_steps) <= 8 and float(sol.residual) < 1e-10
    assert int(sol.status) == 0
    # the exact drag differs from the paper's linearisation, but only slightly here
    np.testing.assert_allclose(sol.harmonics("gauge", (1,)), h13(air2)[:1], rtol=0.05)


# --- convergence order ----------------------------------------------------------------------


@pytest.mark.parametrize("solver, order", [(diffrax.Tsit5(), 5), (diffrax.Heun(), 2)])
def test_fixed_step_convergence_order(air1, solver, order):
    # The one-way drag |alpha'| alpha' has kinks at the stroke reversals; the phase grid puts
    # them on step boundaries, so the method keeps its classical order.
    Ns = [48, 64, 96, 128]
    ref = fj.steady_state(air1, steps_per_period=1024, solver=diffrax.Dopri8()).z[0]
    err = [float(jnp.max(jnp.abs(fj.steady_state(air1, steps_per_period=N, solver=solver).z[0]
                                 - ref))) for N in Ns]
    slope = -np.polyfit(np.log(Ns), np.log(err), 1)[0]
    # Tsit5's optimised error constants give a slightly steeper slope before the asymptotic
    # regime (5.3-5.5 measured here); a kink off the grid would drop either method to ~2.
    assert order - 0.3 < slope < order + 0.7, (slope, err)


def test_step_grid_must_contain_reversals(air2):
    with pytest.raises(fj.ConfigError, match="stroke reversal"):
        fj.steady_state(air2, steps_per_period=130)


# --- transformations ------------------------------------------------------------------------


def test_jit_equals_eager(air2):
    eager = fj.steady_state(air2)
    jitted = eqx.filter_jit(fj.steady_state)(air2)
    np.testing.assert_allclose(jitted.z, eager.z, rtol=1e-13, atol=1e-20)
    np.testing.assert_allclose(h13(air2), eager.harmonics("gauge", (1, 3)), rtol=1e-13)


def test_vmap_over_frequency_equals_loop(air2):
    freqs = jnp.array([6.0, 9.7, 12.5])
    loop = np.stack([h13(with_(air2, frequency=f)) for f in freqs])
    vm = eqx.filter_jit(eqx.filter_vmap(lambda f: h13(with_(air2, frequency=f))))(freqs)
    np.testing.assert_allclose(vm, loop, rtol=1e-12)
    batch = fj.steady_state_batch(eqx.filter_vmap(lambda f: with_(air2, frequency=f))(freqs))
    np.testing.assert_allclose(batch.harmonics("gauge", (1, 3)), loop, rtol=1e-12)
    assert batch.status.shape == (3,)


@pytest.mark.parametrize("name", ["C", "zeta"])
def test_grad_3w_matches_central_differences(air2, name):
    x0 = {"C": 3.0, "zeta": 0.0129}[name]

    def f(x):
        return h13(with_(air2, **{name: jnp.reshape(x, (-1,)) if name == "zeta" else x}))[1]

    g = jax.grad(f)(jnp.asarray(x0))
    h = 1e-4 * x0
    fd = (f(jnp.asarray(x0 + h)) - f(jnp.asarray(x0 - h))) / (2 * h)
    np.testing.assert_allclose(g, fd, rtol=1e-5)
    assert g != 0


@pytest.mark.slow  # (the default set checks the same pass end to end: values, gradients)
@pytest.mark.parametrize("case", ["air2", "vac", "mohren_beam"])
def test_parallel_affine_pass_equals_the_sequential_pass(case, request):
    """`solve._affine_period` (every step's affine map at once, then their compositions)
    against the sequential augmented pass from z = 0, Z = I: the value, its tangent along the
    model's own leaves (`jax.jvp`) and a cotangent pulled back (`jax.vjp`), which checks the
    custom derivative of `_compositions` against AD through the sequential loop."""

    if case == "mohren_beam":  # six states, no air (the inertial-sensing wing)
        model = fj.presets.mohren2015("periodic", "y", structure="beam")
    else:
        model = request.getfixturevalue(case)
    steps, n2 = S.auto_steps(model), model.state_size
    tableau = diffrax.Tsit5().tableau

    def parallel(system):
        return S._affine_period(system, n2, steps=steps, tableau=tableau)

    def sequential(system):
        return S._augmented_period(system, jnp.zeros(n2), steps=steps, solver=diffrax.Tsit5(),
                                   adjoint=None, save_steps=True, batched=False)

    system = model.reduced()
    tangent = jax.tree.map(lambda x: 0.1 * x, system)
    rng = np.random.default_rng(1)
    ct = (jnp.asarray(rng.normal(size=(steps + 1, n2))),
          jnp.asarray(rng.normal(size=(steps + 1, n2, n2))))

    reverse = case != "mohren_beam"  # (its 1720 steps: forward mode only, to keep it short)

    @functools.partial(jax.jit, static_argnums=0)
    def derivatives(f, s):
        value, vjp = jax.vjp(f, s)
        return value, jax.jvp(f, (s,), (tangent,))[1], (vjp(ct)[0] if reverse else None)

    p, dp, gp = derivatives(parallel, system)
    q, dq, gq = derivatives(sequential, system)
    for a, b in zip(jax.tree.leaves((p, dp)), jax.tree.leaves((q, dq)), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-13 * float(jnp.max(jnp.abs(b))))
    if not reverse:
        return
    leaves_p, leaves_q = jax.tree.leaves(gp), jax.tree.leaves(gq)
    scale = max(float(jnp.max(jnp.abs(x))) for x in leaves_q)
    for a, b in zip(leaves_p, leaves_q, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12 * scale)


@functools.lru_cache
def _small_quasisteady():
    """The resonant wing's beam (2 modes, 6 elements), quasi-steady two-way: a small model
    with `has_jacobian`."""

    cfg = resonant_wing_config(2, "beam")
    cfg["modes"].update(count=2, elements=6)
    return build_model(cfg)


_QS_STEPS = 64


@functools.partial(jax.jit, static_argnames=("save", "batched"))
def _sequential_pass(system, z, *, save, batched=False):
    """The sequential variational pass (`_augmented_period`) at `_QS_STEPS`: (Phi, M), or with
    `save` the trajectory and its tangent maps; batch axis first. Compiled once for the
    tests below."""
    out = S._augmented_period(system, z, steps=_QS_STEPS, solver=diffrax.Tsit5(), adjoint=None,
                              save_steps=save, batched=batched)
    out = S._batch_first(batched, *out)
    return out if save else jax.tree.map(lambda a: a[:, 0] if batched else a[0], out)


@pytest.mark.slow  # the default set checks the pass inside the orbit (test below)
@pytest.mark.parametrize("batched, tangent", [(False, False), (False, True), (True, True)])
def test_parallel_variational_pass_equals_the_sequential_pass(batched, tangent):
    """`solve._parallel_variational` (a plain pass saving the stages, the Jacobians at all of
    them at once, the steps' tangent maps and their product or running compositions) against
    the sequential variational pass (`_augmented_period`) of a quasi-steady two-way model,
    from a state near its orbit: Phi and M (the Newton passes), the trajectory and its
    tangent maps (the final pass), one lane and a batch of two frequencies, and the final
    pass's tangent along the model's own leaves (`jax.jvp`: the orbit's and the monodromy's
    derivative; slow, with the batch)."""

    model = _small_quasisteady()
    if batched:
        model = S.stack_models([with_(model, frequency=f) for f in (40.0, 52.0)])
    steps, n2 = _QS_STEPS, _small_quasisteady().state_size
    tableau = diffrax.Tsit5().tableau
    one = _small_quasisteady()
    # about 1 mm of deflection, its rates at the flapping frequency
    scale = 1e-3 / float(jnp.max(jnp.abs(one.modes.shape)))
    rate = 2 * np.pi / float(one.period)
    z = jnp.asarray(scale * np.random.default_rng(3).standard_normal((2, n2) if batched else n2)
                    * np.repeat([1.0, rate], n2 // 2))

    def parallel(system, save):
        return S._parallel_variational(system, z, steps=steps, tableau=tableau,
                                       batched=batched, save_steps=save)

    def sequential(system, save):
        return _sequential_pass(system, z, save=save, batched=batched)

    lift = eqx.filter_vmap if batched else (lambda f: f)
    system = lift(lambda m: m.reduced())(model)
    assert system.has_jacobian
    tangents = jax.tree.map(lambda x: 0.1 * x, system)

    def run(f, s):
        if not tangent:
            return f(s, False), f(s, True)
        return f(s, False), jax.jvp(lambda ss: f(ss, True), (s,), (tangents,))

    for a, b in zip(jax.tree.leaves(jax.jit(functools.partial(run, parallel))(system)),
                    jax.tree.leaves(run(sequential, system)), strict=True):
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12 * float(jnp.max(jnp.abs(b))))


def _plain_newton_root(system, n2):
    """The periodic orbit's start by plain Newton on the sequential variational pass
    (`_augmented_period`) from rest to 1e-13, written in the test."""
    z = jnp.zeros(n2)
    for _ in range(12):
        zT, M = _sequential_pass(system, z, save=False)
        z_next = z + jnp.linalg.solve(jnp.eye(n2) - M, zT - z)
        done = float(jnp.linalg.norm(z_next - z)) <= 1e-13 * float(jnp.linalg.norm(z_next))
        z = z_next
        if done:
            return z
    raise AssertionError("the reference Newton iteration did not converge")


def _qs_orbit(s, z_start, rtol=1e-10):
    return S._stage_parallel_orbit(s, z_start, steps=_QS_STEPS, solver=diffrax.Tsit5(),
                                   max_newton=40, rtol=rtol)


@pytest.mark.parametrize("tangent", [None, "damping",
                                     pytest.param("all", marks=pytest.mark.slow)])
def test_quasisteady_orbit_equals_newton_then_a_final_pass(tangent):
    """`solve._stage_parallel_orbit` (the Newton loop whose last pass is the final pass, with
    a derivative rule that differentiates the final pass from its start held fixed) against
    the solve written in the test: plain Newton on the sequential variational pass
    (`_augmented_period`) to round-off, and the sequential pass from the loop's last iterate
    with its `jax.jvp` along the modal damping alone (the other leaves' tangents symbolic
    zeros) and (slow) along all the model's own leaves. The last iterate's own Newton
    correction along that pass is at most 100 rtol, and after it the state is the root."""
    model = _small_quasisteady()
    system = model.reduced()
    n2 = model.state_size
    root = _plain_newton_root(system, n2)
    orbit = functools.partial(_qs_orbit, z_start=jnp.zeros(n2))

    if tangent == "all":
        tangents = jax.tree.map(lambda x: 0.1 * x, system)
        (zb, traj, Z, res, k), (_, dtraj, dZ, _, _) = jax.jit(
            lambda s: jax.jvp(orbit, (s,), (tangents,)))(system)
        ref, dref = jax.jvp(lambda s: _sequential_pass(s, zb, save=True), (system,),
                            (tangents,))
        pairs = list(zip((traj, Z, dtraj, dZ), (*ref, *dref), strict=True))
    elif tangent == "damping":
        def along(f, zeta):  # f's outputs as functions of the modal damping alone
            return f(eqx.tree_at(lambda s: s.damping_ratio, system, zeta))

        zeta, dzeta = system.damping_ratio, 0.3 * system.damping_ratio
        (zb, traj, Z, res, k), (_, dtraj, dZ, _, _) = jax.jit(
            lambda a: jax.jvp(lambda b: along(orbit, b), (a,), (dzeta,)))(zeta)
        ref, dref = jax.jvp(lambda b: along(lambda s: _sequential_pass(s, zb, save=True), b),
                            (zeta,), (dzeta,))
        assert float(jnp.max(jnp.abs(dref[0]))) > 1e-6 * float(jnp.max(jnp.abs(ref[0])))
        pairs = list(zip((traj, Z, dtraj, dZ), (*ref, *dref), strict=True))
    else:
        zb, traj, Z, res, k = jax.jit(orbit)(system)
        pairs = list(zip((traj, Z), _sequential_pass(system, zb, save=True), strict=True))
    assert 2 <= int(k) <= 10 and float(res) <= 1e-10
    np.testing.assert_array_equal(traj[0], zb)  # the final pass starts at the last iterate
    for a, b in pairs:
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-9 * float(jnp.max(jnp.abs(b))))
    # the last iterate's Newton correction along the final pass (`_finish` makes it)
    delta = jnp.linalg.solve(jnp.eye(n2) - Z[-1], traj[-1] - zb)
    assert float(jnp.linalg.norm(delta)) <= (100 * 1e-10 + 1e-14) * float(jnp.linalg.norm(zb))
    scale = float(jnp.max(jnp.abs(root)))
    np.testing.assert_allclose(zb + delta, root, rtol=0, atol=1e-12 * scale)


def test_quasisteady_orbit_from_a_prediction():
    """`_stage_parallel_orbit` from a start near the orbit (a batch's continuation) takes
    fewer passes to the same root; from a start worse than rest (defect above rest's, which
    is 1) it drops it after one pass and takes rest's iterations, to the same root."""
    model = _small_quasisteady()
    system = model.reduced()
    n2 = model.state_size
    root = _plain_newton_root(system, n2)
    run = jax.jit(lambda s, z: _qs_orbit(s, z, rtol=1e-12))

    def corrected(out):
        zb, traj, Z, res, k = out
        return zb + jnp.linalg.solve(jnp.eye(n2) - Z[-1], traj[-1] - zb), int(k)

    (z_rest, k_rest), (z_near, k_near), (z_far, k_far) = (
        corrected(run(system, z)) for z in (jnp.zeros(n2), 1.01 * root, 30.0 * root))
    assert k_near < k_rest and k_far == k_rest + 1
    for z in (z_rest, z_near, z_far):
        np.testing.assert_allclose(z, root, rtol=0, atol=1e-12 * float(jnp.max(jnp.abs(root))))


def test_weakly_typed_leaf_solves_as_the_strong_one(air2):
    """A leaf made from a Python float (`jnp.deg2rad(...)`, weakly typed) put into a model
    with `eqx.tree_at` reaches the compiled solve strongly typed (`solve._strong`), so it
    compiles nothing new, and solves as the same value given as float64."""
    weak = eqx.tree_at(lambda m: m.kinematics.amplitude, air2, jnp.deg2rad(30.0))
    strong = eqx.tree_at(lambda m: m.kinematics.amplitude, air2,
                         jnp.asarray(np.deg2rad(30.0)))
    assert weak.kinematics.amplitude.weak_type and not strong.kinematics.amplitude.weak_type
    a, b = fj.steady_state(weak), fj.steady_state(strong)
    assert not a.model.kinematics.amplitude.weak_type
    np.testing.assert_array_equal(a.z, b.z)


def test_quasisteady_batch_equals_single_solves():
    """A batch of quasi-steady models (`steady_state_batch`, a loop over single solves with
    the parallel variational pass) against single solves, lane by lane: the orbit, the
    multipliers, the Newton count, and the batch's per-lane attributes."""
    model = _small_quasisteady()
    freqs = (48.0, 48.2, 48.4)  # close: the later lanes start from their predecessors'
    batch = fj.steady_state_batch(fj.stack_models([with_(model, frequency=f) for f in freqs]),
                                  steps_per_period=64)
    assert batch.batched and batch.z.shape[0] == 3 and batch.status.shape == (3,)
    for k, f in enumerate(freqs):
        one = fj.steady_state(with_(model, frequency=f), steps_per_period=64, throw=False)
        np.testing.assert_allclose(batch.z[k], one.z, rtol=0,
                                   atol=1e-13 * float(jnp.max(jnp.abs(one.z))))
        # the monodromy is the final pass's, from a Newton iterate within 100 rtol = 1e-10 of
        # the orbit's start, which differs between the two (the multipliers to first order)
        np.testing.assert_allclose(batch.multipliers[k], one.multipliers, rtol=0, atol=1e-10)
        # (lanes after the first start from their predecessors' orbits: fewer passes)
        assert int(batch.newton_steps[k]) <= int(one.newton_steps) - min(k, 1)
        assert int(batch.status[k]) == int(one.status)
        np.testing.assert_allclose(batch.output("tip")[k], one.output("tip"), rtol=1e-12)


def test_quasisteady_batch_in_threads_equals_single_solves(monkeypatch):
    """At the top level a quasi-steady batch is shared among threads (`solve._threaded_lanes`)
    in contiguous groups of one shape, the last padded: 5 lanes in 2 groups of 3 against
    single solves, lane by lane and in order (the orbit, the multipliers, the status)."""
    model = _small_quasisteady()
    freqs = (47.0, 47.5, 48.0, 48.5, 49.0)
    calls, threaded = [], S._threaded_lanes
    monkeypatch.setattr(S, "_lane_threads", lambda n: 2)
    monkeypatch.setattr(S, "_threaded_lanes",
                        lambda m, t, **kw: calls.append(t) or threaded(m, t, **kw))
    batch = fj.steady_state_batch(fj.stack_models([with_(model, frequency=f) for f in freqs]),
                                  steps_per_period=64)
    assert calls == [2] and batch.batched
    assert batch.z.shape[0] == 5 and batch.status.shape == (5,) and batch.t.shape[0] == 5
    for k, f in enumerate(freqs):
        one = fj.steady_state(with_(model, frequency=f), steps_per_period=64, throw=False)
        np.testing.assert_allclose(batch.z[k], one.z, rtol=0,
                                   atol=1e-13 * float(jnp.max(jnp.abs(one.z))))
        np.testing.assert_allclose(batch.multipliers[k], one.multipliers, rtol=0, atol=1e-10)
        assert int(batch.status[k]) == int(one.status)
        assert float(batch.model.kinematics.frequency[k]) == f  # in order


def _reference_affine_h13(model, steps=128):
    """1w, 3w gauge strain of an affine model's orbit by plain AD through the discrete flow
    map: M = jacfwd of the one-period map, z0 = (I - M)^-1 Phi(0), the orbit a pass from z0
    (no implicit-function rule, no variational pass)."""

    system = model.reduced()

    def flow(z0):
        return S._integrate(S._phase_field, z0, system, steps=steps, periods=1,
                            solver=diffrax.Tsit5(), adjoint=None, save_steps=True)

    zero = jnp.zeros(model.state_size)
    M = jax.jacfwd(lambda z: flow(z)[-1])(zero)
    z0 = jnp.linalg.solve(jnp.eye(zero.size) - M, flow(zero)[-1])
    return peak_to_peak(model.output("gauge", flow(z0)[:-1]), (1, 3))


def test_affine_orbit_gradient_equals_plain_ad_through_the_flow_map(air2):
    """The affine orbit's derivative (the implicit function theorem along a plain pass, one
    state column in reverse mode; a single solve takes the parallel pass, so this is
    `solve._affine_orbit_parallel`: the steps' parameter tangents from the orbit's states, all
    at once, and their recurrence) against plain AD of the periodic orbit written from the
    flow map, for every float leaf of the model at once (aerodynamic, modal, kinematic,
    geometric), by jax.grad."""
    assert air2.aero.linear_in_state
    loss = lambda h: h[0] + 3.0 * h[1]  # noqa: E731
    steps = 128
    grad = eqx.filter_jit(eqx.filter_grad(
        lambda m: loss(fj.steady_state(m, steps_per_period=steps).harmonics("gauge", (1, 3)))))
    ref = eqx.filter_jit(eqx.filter_grad(lambda m: loss(_reference_affine_h13(m, steps))))
    g, r = grad(air2), ref(air2)
    leaves_g, leaves_r = jax.tree.leaves(g), jax.tree.leaves(r)
    assert len(leaves_g) == len(leaves_r) > 10
    scale = max(float(jnp.max(jnp.abs(x))) for x in leaves_r)
    for a, b in zip(leaves_g, leaves_r, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12 * scale)


@pytest.mark.slow  # (9 s: three compiles)
def test_affine_orbit_hessian_matches_central_differences_of_the_gradient(air2):
    """A second derivative through a single affine solve (`solve._affine_orbit_parallel`,
    whose rule is differentiated along its inputs' true tangents): d2(3w)/dC2 by
    `jax.hessian` against a central difference of `jax.grad` (step 1e-3 C: truncation
    ~1e-6 relative)."""
    f = lambda c: h13(with_(air2, C=c))[1]  # noqa: E731
    c = jnp.asarray(3.0)
    g = jax.jit(jax.grad(f))
    h = 1e-3 * 3.0
    fd = (g(c + h) - g(c - h)) / (2 * h)
    np.testing.assert_allclose(jax.jit(jax.hessian(f))(c), fd, rtol=1e-5)


@pytest.mark.slow
def test_affine_orbit_forward_mode_and_batch_equal_plain_ad(air2):
    """As above, along frequency and C by jacfwd and jacrev, and for a batch."""
    steps = 128
    f = lambda x: h13(with_(air2, frequency=x[0], C=x[1]))  # noqa: E731
    fr = lambda x: _reference_affine_h13(with_(air2, frequency=x[0], C=x[1]), steps)  # noqa: E731
    x = jnp.array([9.7, 3.0])
    jr = jax.jit(jax.jacfwd(fr))(x)
    np.testing.assert_allclose(jax.jit(jax.jacfwd(f))(x), jr, rtol=1e-9)
    np.testing.assert_allclose(jax.jit(jax.jacrev(f))(x), jr, rtol=1e-9)
    # a batch: the gradient of the batch's total against the sum of lane gradients
    freqs = jnp.array([6.0, 10.5, 13.0])

    def total(c):
        batch = eqx.filter_vmap(lambda fq: with_(air2, frequency=fq, C=c))(freqs)
        return jnp.sum(fj.steady_state_batch(batch, steps_per_period=steps).harmonics(
            "gauge", (1, 3))[:, 1])

    lane = jax.jit(jax.grad(lambda c, fq: _reference_affine_h13(
        with_(air2, frequency=fq, C=c), steps)[1]))
    lanes = [lane(jnp.asarray(3.0), fq) for fq in freqs]
    np.testing.assert_allclose(jax.jit(jax.grad(total))(jnp.asarray(3.0)), sum(lanes),
                               rtol=1e-9)
    # single solves' reverse mode under a user's vmap, against the same lanes
    vg = jax.jit(jax.vmap(jax.grad(lambda c, fq: h13(with_(air2, frequency=fq, C=c))[1]),
                          in_axes=(None, 0)))(jnp.asarray(3.0), freqs)
    np.testing.assert_allclose(vg, np.stack(lanes), rtol=1e-9)


def _harmonics_of_C(model, C, adjoint):
    return fj.steady_state(with_(model, C=C), adjoint=adjoint).harmonics("gauge", (1, 3))


@pytest.fixture(scope="module")
def reverse_harmonic_jacobian(air2):
    """d(1w, 3w)/dC of the unrolled path by `jax.jacrev` at C = 3, computed once."""
    return jax.jacrev(lambda c: _harmonics_of_C(air2, c, None))(jnp.asarray(3.0))


@pytest.mark.slow
@pytest.mark.parametrize("path", ["unrolled jacfwd", "diffeqsolve ForwardMode jacfwd",
                                  "diffeqsolve RecursiveCheckpointAdjoint jacrev"])
def test_forward_mode_matches_reverse(air2, reverse_harmonic_jacobian, path):
    """d(1w, 3w)/dC by forward mode (and through diffrax.diffeqsolve: ForwardMode for jacfwd,
    RecursiveCheckpointAdjoint for jacrev) against reverse mode on the unrolled path (one
    test per path: each compiles its own solve)."""
    jr = reverse_harmonic_jacobian
    c = jnp.asarray(3.0)
    if path == "unrolled jacfwd":
        j = jax.jacfwd(lambda c: _harmonics_of_C(air2, c, None))(c)
    elif path == "diffeqsolve ForwardMode jacfwd":
        j = jax.jacfwd(lambda c: _harmonics_of_C(air2, c, diffrax.ForwardMode()))(c)
    else:
        j = jax.jacrev(lambda c: _harmonics_of_C(air2, c, diffrax.RecursiveCheckpointAdjoint()))(c)
    assert float(jnp.max(jnp.abs(jr))) > 0
    np.testing.assert_allclose(j, jr, rtol=1e-10)


def test_unrolled_rk_equals_diffeqsolve(air2):
    a = fj.steady_state(air2)
    b = fj.steady_state(air2, adjoint=diffrax.RecursiveCheckpointAdjoint())
    np.testing.assert_allclose(a.z, b.z, rtol=1e-12, atol=1e-18)
    ta = fj.simulate(air2, 3)
    tb = fj.simulate(air2, 3, adjoint=diffrax.RecursiveCheckpointAdjoint())
    np.testing.assert_allclose(ta.z, tb.z, rtol=1e-12, atol=1e-18)


@pytest.mark.slow  # the unrolled stages of this field compile for 8-12 s
@pytest.mark.parametrize("batched", [False, True])
def test_looped_stages_equal_the_unrolled_stages(batched):
    """`solve._looped_rk_step` (the stages in a loop, for `QuasiSteady`) against `_rk_step` (the
    stages unrolled, the normal-drag models' step) on the variational state (z, Z) of the
    small quasi-steady wing with circulation lag (the tangent through the force along every
    column): 8 steps from a state of about 1 mm, one lane and a batch of two frequencies; and
    which step each force model gets."""
    cfg = resonant_wing_config(2, "beam")
    cfg["modes"].update(count=2, elements=6)
    cfg["aero"].update(circulation_lag=True, terms=["translational", "rotational", "added-mass",
                                                    "suction"])
    model = build_model(cfg)
    assert fj.QuasiSteady.stage_loop and not fj.NormalDrag.stage_loop
    tableau, steps, n2 = diffrax.Tsit5().tableau, 64, model.state_size
    scale = 1e-3 / float(jnp.max(jnp.abs(model.modes.shape)))
    z = jnp.asarray(scale * np.random.default_rng(5).standard_normal(n2))

    def steps_of(make, batched):
        def run(system, z):
            field = S._batched(S._augmented_field) if batched else S._augmented_field
            step = make(field, system, tableau=tableau, steps=steps)
            y = (z.T, jnp.broadcast_to(jnp.eye(n2)[:, :, None], (n2, n2, z.shape[0]))) \
                if batched else (z, jnp.eye(n2))
            return jax.lax.scan(lambda y, k: (step(k / steps, y), None), y,
                                jnp.arange(8.0))[0]
        return jax.jit(run)

    if batched:
        models = S.stack_models([with_(model, frequency=f) for f in (40.0, 52.0)])
        system, y0 = eqx.filter_vmap(lambda m: m.reduced())(models), jnp.stack([z, -z])
    else:
        system, y0 = model.reduced(), z
    a = steps_of(S._looped_rk_step, batched)(system, y0)
    b = steps_of(S._rk_step, batched)(system, y0)
    start = y0.T if batched else y0
    assert float(jnp.max(jnp.abs(b[0] - start))) > 1e-3 * float(jnp.max(jnp.abs(start)))
    for x, y in zip(a, b, strict=True):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-13 * float(jnp.max(jnp.abs(y))))


@pytest.mark.slow
def test_grad_through_nonlinear_newton_by_ift(air2):
    model = eqx.tree_at(lambda m: m.aero, air2, fj.NormalDrag(3.0, 1.22, linearised=False))

    def f(C):
        return fj.steady_state(with_(model, C=C)).harmonics("gauge", (3,))[0]

    g = jax.grad(f)(jnp.asarray(3.0))
    fd = (f(jnp.asarray(3.0003)) - f(jnp.asarray(2.9997))) / 6e-4
    np.testing.assert_allclose(g, fd, rtol=1e-5)


def test_no_recompilation_when_values_change(air2):
    @eqx.filter_jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def run(model):
        return fj.steady_state(model).harmonics("gauge", (1, 3))

    for C, f, zeta in [(3.0, 10.0, 0.0129), (2.0, 12.0, 0.02), (0.5, 7.0, 0.001)]:
        run(with_(air2, C=C, frequency=f, zeta=jnp.array([zeta])))


# --- Floquet and stability -------------------------------------------------------------------


def test_floquet_multipliers_of_a_damped_oscillator(vac):
    # with zero amplitude the monodromy matrix is exp(A T) of a damped oscillator:
    # multipliers exp((-zeta +- i sqrt(1 - zeta^2)) w T)
    model = with_(vac, amplitude=0.0)
    mult = np.sort_complex(np.asarray(fj.floquet(model, steps_per_period=512)))
    w, z, T = 2 * np.pi * 30.23, 0.0089, 0.1
    lam = np.exp((-z + 1j * np.array([-1, 1]) * np.sqrt(1 - z * z)) * w * T)
    # Tsit5 error of the monodromy matrix at w1 h = 0.037: ~1e-10 (7e-8 at 128 steps)
    np.testing.assert_allclose(mult, np.sort_complex(lam), rtol=1e-9)


def test_unstable_orbit_is_flagged(vac):
    model = eqx.tree_at(lambda m: m.modes.damping_ratio, vac, jnp.array([-0.01]))
    sol = fj.steady_state(model, throw=False)
    assert not bool(sol.stable) and fj.solve.STATUS[int(sol.status)] == "unstable"
    assert float(sol.floquet_max_abs) > 1.0
    with pytest.raises(Exception, match="unstable"):
        fj.steady_state(model)


def test_parametric_resonance_is_flagged(vac):
    # alpha'^2 = (A w)^2 (1 + cos 2wt)/2 modulates the stiffness at 2w (Mathieu equation
    # q'' + (d + e cos 2wt) q = ...): the principal instability tongue lies where the flapping
    # frequency equals the softened natural frequency, w^2 = w1^2 - A^2 w^2 / 2, i.e.
    # f = 30.23 / sqrt(1 + A^2/2) = 28.35 Hz for A = 30 deg; it needs e/d > ~4 zeta.
    def mult(f):
        model = with_(vac, frequency=f, amplitude=np.deg2rad(30.0))
        model = eqx.tree_at(lambda m: m.modes.damping_ratio, model, jnp.array([0.001]))
        return fj.steady_state(model, throw=False)

    inside, outside = mult(28.4), mult(26.0)
    assert not bool(inside.stable) and float(inside.floquet_max_abs) > 1.1
    assert bool(outside.stable)


def test_batched_outputs_per_lane(air2):
    # lanes with different gauge positions: every lane's strain uses its own modal strain
    def build(y):
        return eqx.tree_at(lambda m: m.modes.gauge_strain, air2, air2.modes.gauge_strain * y)

    scales = jnp.array([1.0, 0.5, 2.0])
    sol = fj.steady_state_batch(eqx.filter_vmap(build)(scales))
    h = np.asarray(sol.harmonics("gauge", (1, 3)))
    np.testing.assert_allclose(h, np.outer(np.abs(scales), h13(air2)), rtol=1e-12)
    assert sol.output("tip").shape == (3, 128)


def test_monodromy_equals_jacfwd_of_flow_map(air2):
    """The variational pass gives exactly jacfwd of the discrete one-period flow map, computed
    here independently through diffeqsolve with diffrax's ForwardMode adjoint."""
    system = air2.reduced()
    T = air2.period

    def flow(z0):
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(lambda tau, z, s: T * s.vector_field(T * tau, z)), diffrax.Tsit5(),
            0.0, 1.0, None, z0, args=system,
            stepsize_controller=diffrax.StepTo(ts=jnp.linspace(0.0, 1.0, 129)),
            max_steps=128, adjoint=diffrax.ForwardMode())
        return sol.ys[-1]

    M = jax.jacfwd(flow)(jnp.array([1e-5, 2e-4]))
    sol = fj.steady_state(air2)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(M)),
                               np.sort_complex(np.asarray(sol.multipliers)), rtol=1e-11)
    # and the orbit is a fixed point of that flow map
    np.testing.assert_allclose(flow(sol.z[0]), sol.z[0], rtol=1e-9, atol=1e-14)


def test_stack_models_equals_filter_vmap(air2):
    ms = [with_(air2, C=c) for c in (1.0, 2.0)]
    a = fj.steady_state_batch(fj.stack_models(ms)).harmonics("gauge", (1, 3))
    np.testing.assert_allclose(a, np.stack([h13(m) for m in ms]), rtol=1e-12)


def test_small_closed_forms_match_lapack():

    rng = np.random.default_rng(1)
    for _ in range(20):
        A = jnp.asarray(rng.normal(size=(2, 2)))
        b = jnp.asarray(rng.normal(size=2))
        np.testing.assert_allclose(_solve(A, b), np.linalg.solve(A, b), rtol=1e-10)
        np.testing.assert_allclose(np.sort_complex(_eigvals(A)),
                                   np.sort_complex(np.linalg.eigvals(A)), rtol=1e-10, atol=1e-14)
