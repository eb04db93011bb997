import jax.numpy as jnp
import numpy as np
import pytest
from reference import d2psi, dpsi, psi
from scipy.integrate import quad

import flapjax as fj

# beta_n L of the clamped-free Euler-Bernoulli beam, cos(bL) cosh(bL) = -1 (standard values,
# e.g. Blevins, Formulas for Natural Frequency and Mode Shape, table 8-1).
BETA_L = [1.875104068711961, 4.694091132974175, 7.854757438237613]


def paper_wing(**kw):
    d = dict(span=0.05, chord=0.02, thickness=0.17e-3, youngs_modulus=9.5e9, mass=0.21e-3,
             gauges=(fj.StrainGauge("g", 2.825e-3, 5.65e-3),))
    d.update(kw)
    return fj.Wing(**d)


def test_cantilever_frequencies_match_formula():
    wing = paper_wing()
    modes = fj.cantilever_modes(wing, 3)
    EI = 9.5e9 * 0.02 * (0.17e-3) ** 3 / 12
    mu = 0.21e-3 / 0.05
    expected = np.array(BETA_L) ** 2 * np.sqrt(EI / (mu * 0.05**4))
    np.testing.assert_allclose(modes.natural_frequency, expected, rtol=1e-12)
    # sanity: the paper's FEA gives 31.5 Hz and the vibrometer 30.23 Hz (000_...txt, Table 2)
    assert 29.0 < expected[0] / 2 / np.pi < 32.0


def test_modes_mass_normalised_and_orthogonal():
    wing = paper_wing(root_offset=0.01)
    modes = fj.cantilever_modes(wing, 8)
    M = (modes.shape * modes.area * (0.21e-3 / (0.05 * 0.02))) @ modes.shape.T
    np.testing.assert_allclose(M, np.eye(8), atol=1e-10)


def test_high_modes_finite_and_stable():
    modes = fj.cantilever_modes(paper_wing(), 30, quadrature_points=240)
    assert np.all(np.isfinite(modes.shape)) and np.all(np.isfinite(modes.gauge_strain))
    M = (modes.shape * modes.area * (0.21e-3 / (0.05 * 0.02))) @ modes.shape.T
    np.testing.assert_allclose(M, np.eye(30), atol=1e-8)


def test_shape_matches_naive_formula():
    # the cancellation-free evaluation equals the textbook formula where the latter is accurate
    wing = paper_wing()
    modes = fj.cantilever_modes(wing, 3)
    xi = np.asarray((modes.y - 0.0) / 0.05)
    norm = [quad(lambda x, b=b: psi(x, b) ** 2, 0, 1)[0] for b in BETA_L]
    for k, b in enumerate(BETA_L):
        np.testing.assert_allclose(norm[k], 1.0, rtol=1e-10)
        np.testing.assert_allclose(modes.shape[k], psi(xi, b) / np.sqrt(0.21e-3), rtol=1e-9,
                                   atol=1e-9)
        tip = psi(1.0, b) / np.sqrt(0.21e-3)
        np.testing.assert_allclose(modes.tip_shape[k], tip, rtol=1e-10)


def test_gauge_strain_is_mean_curvature_times_half_thickness():
    wing = paper_wing()
    modes = fj.cantilever_modes(wing, 3)
    L, t, yg, lg = 0.05, 0.17e-3, 2.825e-3, 5.65e-3
    for k, b in enumerate(BETA_L):
        mean = quad(lambda s, b=b: d2psi(s / L, b) / L**2, yg - lg / 2, yg + lg / 2)[0] / lg
        expected = -t / 2 * mean / np.sqrt(0.21e-3)
        np.testing.assert_allclose(modes.gauge_strain[0, k], expected, rtol=1e-9)
    # and the slope formula used for it is consistent with the curvature
    np.testing.assert_allclose(dpsi(1.0) - dpsi(0.0), quad(d2psi, 0, 1)[0], rtol=1e-10)


def test_frequency_override_and_damping():
    wing = paper_wing()
    modes = fj.cantilever_modes(wing, 2, natural_frequency_hz=[29.0, 180.0],
                                damping_ratio=[0.01, 0.02])
    np.testing.assert_allclose(modes.natural_frequency, 2 * np.pi * np.array([29.0, 180.0]))
    np.testing.assert_allclose(modes.damping_ratio, [0.01, 0.02])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(span=-0.05), "wing.span"),
        (dict(thickness=0.0), "wing.thickness"),
        (dict(gauges=(fj.StrainGauge("g", 0.049, 0.004),)), "off the wing"),
    ],
)
def test_bad_wing(kwargs, match):
    with pytest.raises(fj.ConfigError, match=match):
        paper_wing(**kwargs)


def test_bad_modes():
    with pytest.raises(fj.ConfigError, match="damping_ratio"):
        fj.cantilever_modes(paper_wing(), 1, damping_ratio=-0.1)
    with pytest.raises(fj.ConfigError, match="natural_frequency_hz"):
        fj.cantilever_modes(paper_wing(), 2, natural_frequency_hz=[30.0])
    with pytest.raises(fj.ConfigError, match="count"):
        fj.cantilever_modes(paper_wing(), 0)


def test_modes_differentiable_in_wing_properties():
    import jax

    def f1(E):
        return fj.cantilever_modes(paper_wing(youngs_modulus=E), 1).natural_frequency[0]

    E = jnp.asarray(9.5e9)
    g = jax.grad(f1)(E)
    np.testing.assert_allclose(g, f1(E) / (2 * E), rtol=1e-10)  # omega ~ sqrt(E)
