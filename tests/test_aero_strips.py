"""Strip-folded quasi-steady forces (`flapjax.aero.StripSections`, issue 14): the section
forces evaluated once per strip, with the chordwise quadrature folded into matrices, equal
the per-point evaluation they replace (the previous implementation, `strips=None`) to round-off,
for beam and plate modes, one- and two-way, both load shapes, the suction's in-plane work and
the Galerkin lag states; and the periodic orbit is unchanged (slow)."""

import copy
import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax.aero import QuasiSteady
from flapjax.config import build_model
from flapjax.config.published import resonant_wing_config
from flapjax.presets import PRESETS


def _config(source, **aero):
    cfg = copy.deepcopy(resonant_wing_config(2, source))
    if source == "plate":  # a coarse mesh: the test is about the regrouping, not the modes
        cfg["modes"].update(elements=8, chord_elements=3)
    cfg["aero"].update(aero)
    return cfg


CASES = {
    "beam two-way": ("beam", {}),
    "plate two-way": ("plate", {}),
    "plate chord-line suction": ("plate", {"load_shape": "chord-line",
                                           "terms": ["translational", "rotational",
                                                     "added-mass", "suction"]}),
    "plate one-way lag": ("plate", {"coupling": "one-way", "circulation_lag": True,
                                    "terms": ["translational", "rotational", "added-mass",
                                              "suction"]}),
    "beam two-way lag": ("beam", {"circulation_lag": True,
                                  "terms": ["translational", "rotational", "added-mass",
                                            "suction"]}),
}


#: the default set runs the Jacobian test of the plate case with the in-plane suction and the
#: chord-line load shape (it compares the field too; the default set is at its 5-minute
#: budget); the beam, the lag states and the rest are slow
FAST = ("plate chord-line suction",)


@functools.lru_cache
def _model(case):
    if case == "rotor":
        return build_model(PRESETS["pan2024_dw_a-beam"]())
    if case == "rotor, 3 modes":  # n > 2: the Jacobian by `aero.jacobian_tensors`
        cfg = PRESETS["pan2024_dw_a-beam"]()
        cfg["modes"]["count"] = 3
        return build_model(cfg)
    source, aero = CASES[case]
    return build_model(_config(source, **aero))


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_strip_forces_equal_the_per_point_forces(case):
    m = _model(case)
    prepared = m.aero.prepare(m.modes, m.kinematics)
    assert prepared.strips is not None
    assert prepared.strips.y.shape[-1] == m.modes.y.shape[-1] // m.modes.strip_points
    per_point = dataclasses.replace(prepared, strips=None)
    n, sa = m.modes.count, m.aero.state_count(m.modes)
    rng = np.random.default_rng(3)
    scale = 1e-3 / float(jnp.max(jnp.abs(m.modes.shape)))  # deflections of about 1 mm
    k = 6
    t = jnp.linspace(0.0, float(m.period), k + 1)[:-1]
    q = jnp.asarray(scale * rng.standard_normal((k, n)))
    qd = jnp.asarray(scale * 2 * np.pi / float(m.period) * rng.standard_normal((k, n)))
    xa = jnp.asarray(rng.standard_normal((k, sa)))

    @jax.jit
    def evaluate(aero, modes, kin):
        def one(t, q, qd, xa):
            mo = kin.motion(t)
            x = xa if sa else None
            rate = aero.state_rate(modes, mo, q, qd, x) if sa else jnp.zeros(0)
            return aero.modal_force(modes, mo, q, qd, x), rate
        return jax.vmap(one)(t, q, qd, xa)

    for a, b in zip(evaluate(prepared, m.modes, m.kinematics),
                    evaluate(per_point, m.modes, m.kinematics), strict=True):
        if b.size == 0:  # no aerodynamic states
            continue
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * float(jnp.max(jnp.abs(b))))


def test_strip_points_must_group_the_strips():
    m = _model("plate chord-line suction")
    assert m.modes.strip_points == 6  # 3 chordwise elements x 2 Gauss points
    assert m.modes.y.shape[-1] == 8 * 2 * 6
    with pytest.raises(fj.InputError, match="strip_points"):
        dataclasses.replace(m.modes, strip_points=5)
    with pytest.raises(fj.InputError, match="modes.y differs"):
        dataclasses.replace(m.modes, strip_points=12)  # two strips in each group


@pytest.mark.slow
@pytest.mark.parametrize("case", ["plate two-way", "beam two-way lag"])
def test_orbit_unchanged_by_the_strip_folding(case, monkeypatch):
    """The periodic orbit and its Floquet multipliers against the previous (per-point)
    implementation: <= 1e-8 relative (issue 14)."""
    source, aero = CASES[case]
    m = build_model(_config(source, **aero))
    new = fj.steady_state(m, throw=False)
    prepare = QuasiSteady.prepare
    monkeypatch.setattr(QuasiSteady, "prepare", lambda self, modes, kin: dataclasses.replace(
        prepare(self, modes, kin), strips=None))
    jax.clear_caches()  # the compiled solve of the same model would be reused otherwise
    old = fj.steady_state(m, throw=False)
    assert int(new.status) == int(old.status)  # (the coarse plate's orbit is unstable)
    # both converged
    assert float(new.residual) < 1e-10 and float(old.residual) < 1e-10
    scale = float(jnp.max(jnp.abs(old.z)))
    np.testing.assert_allclose(new.z, old.z, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(new.multipliers, old.multipliers, rtol=0, atol=1e-10)


@pytest.mark.parametrize("case", [c if c in FAST else pytest.param(c, marks=pytest.mark.slow)
                                  for c in ("plate chord-line suction", "rotor",
                                            "rotor, 3 modes", "beam two-way",
                                            "plate two-way")])
def test_jacobian_of_the_variational_equation_equals_jacfwd(case):
    """`ReducedSystem.phase_jacobian` (the force's Jacobian from two per-strip tangents, the
    linear part's with the force held) against `jax.jacfwd` of the per-point vector field,
    the previous implementation's tangent, at states of about 1 mm and 2 phases. The rotor
    (`pan2024_dw_a-beam`) has chordwise flow, so the twist term dQ/dq is not zero."""
    m = _model(case)
    system = m.reduced()
    assert system.has_jacobian
    old = dataclasses.replace(system, aero=dataclasses.replace(system.aero, strips=None))
    assert not old.has_jacobian
    rng = np.random.default_rng(5)
    n = m.modes.count
    scale = 1e-3 / float(jnp.max(jnp.abs(m.modes.shape)))
    z = jnp.asarray(scale * np.concatenate([rng.standard_normal((2, n)),
                                            2 * np.pi / float(m.period)
                                            * rng.standard_normal((2, n))], axis=1))
    tau = jnp.asarray([0.13, 0.61])

    @jax.jit
    def both(system, old):
        new = jax.vmap(system.phase_jacobian)(tau, z)
        ref = jax.vmap(lambda t, zz: (old.phase_vector_field(t, zz),
                                      jax.jacfwd(old.phase_vector_field, 1)(t, zz)))(tau, z)
        force = system.aero.force_jacobian(system.modes, system.kinematics.phase_motion(tau[1]),
                                           z[1, :n], z[1, n:])
        return new, ref, force[1:]

    (dz, J), (dz0, J0), (Fq, Fqd) = both(system, old)
    np.testing.assert_allclose(dz, dz0, rtol=1e-12, atol=1e-12 * float(jnp.max(jnp.abs(dz0))))
    np.testing.assert_allclose(J, J0, rtol=1e-10, atol=1e-12 * float(jnp.max(jnp.abs(J0))))
    assert float(jnp.max(jnp.abs(Fqd))) > 0  # two-way
    if case.startswith("rotor"):
        assert float(jnp.max(jnp.abs(Fq))) > 0
