"""Physics of the paper wing of `000_458aeb0ddcb5d5c1.txt` (Schwab, Reid & Jankauski 2019)."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax.aero import AbstractAero, ProjectedNormalDrag
from flapjax.study import frequency_sweep

FREQS = np.linspace(5.0, 15.0, 101)


@pytest.fixture(scope="module")
def table3(air1, air2):
    return (np.asarray(fj.steady_state(air1).harmonics("gauge", (1, 3))),
            np.asarray(fj.steady_state(air2).harmonics("gauge", (1, 3))))


def test_two_way_lowers_3w_but_not_1w(table3):
    one, two = table3
    reduction = 1 - two[1] / one[1]
    # Table 3 of 000_...txt: 111 -> 69.0 microstrain, a 38 % reduction (the text: "40 % less").
    # flapjax: 31 % with the consistent inertial sign -alpha'' (model.py), 54 % with eq. 5's
    # printed +alpha'' (test below). Accepted: 28-45 %, which holds the model's 31 % and the
    # table's 38 % and fails the printed sign (54 %) and a flipped aerodynamic damping.
    assert 0.28 <= reduction <= 0.45, reduction
    # Table 3: 351 vs 350 microstrain at 1w; accepted: less than 3 % change
    assert abs(two[0] / one[0] - 1) < 0.03


def test_vacuum_3w_same_order_as_1w(vac):
    h = np.asarray(fj.steady_state(vac).harmonics("gauge", (1, 3)))
    # 000_...txt, "Model-Theory Comparison": at 10 Hz in vacuum the 1w and 3w peak-to-peak
    # strains are "almost identical"; accepted: within a factor of 2 of each other
    assert 0.5 < h[1] / h[0] < 2.0, h


@pytest.mark.parametrize("case, fn_hz", [("vac", 30.23), ("air1", 29.06), ("air2", 29.06)])
def test_3w_peak_near_a_third_of_w1(case, fn_hz, request):
    h, status = frequency_sweep(request.getfixturevalue(case), FREQS)
    assert np.all(status == 0)
    f_peak = FREQS[np.argmax(h[:, 1])]
    # 000_...txt: the large 3w response occurs when flapping at about 1/3 of w1 (Table 2)
    assert abs(f_peak - fn_hz / 3) <= 1.0, f_peak


def test_even_harmonics_vanish(air2):
    # the single-axis flapping and the drag are odd under t -> t + T/2 with q -> -q
    h = np.asarray(fj.steady_state(air2).harmonics("gauge", (1, 2, 4)))
    assert h[1] < 1e-9 * h[0] and h[2] < 1e-9 * h[0]


class _PaperSign(AbstractAero):
    """Eq. 5 as printed (+alpha''): equivalent, under q -> -q, to flipping Q_A only."""

    inner: fj.NormalDrag

    def modal_force(self, modes, motion, q, qdot):
        raise NotImplementedError

    @property
    def linear_in_state(self):
        return True

    def prepare(self, modes, kinematics):
        p = self.inner.prepare(modes, kinematics)
        return ProjectedNormalDrag(forcing=-p.forcing, damping=p.damping)


def test_inertial_sign_matters_for_two_way_3w(air2, air1):
    """The sign of the inertial term (consistent -alpha'' vs printed +alpha'') changes the two-way
    3w strain by tens of percent; one-way only by its small cross term."""
    flip = lambda m: eqx.tree_at(lambda m: m.aero, m, _PaperSign(m.aero))  # noqa: E731
    h2, p2 = (np.asarray(fj.steady_state(m).harmonics("gauge", (1, 3))) for m in (air2, flip(air2)))
    assert abs(p2[1] / h2[1] - 1) > 0.2
    h1, p1 = (np.asarray(fj.steady_state(m).harmonics("gauge", (1, 3))) for m in (air1, flip(air1)))
    assert abs(p1[1] / h1[1] - 1) < 0.05


def test_quasi_static_root_strain(vac):
    """At low frequency the 1w strain tends to the quasi-static beam value.

    Root moment of the inertial load mu alpha'' y on a cantilever from the axis (root_offset 0),
    averaged over the gauge grid [0, l]: M(s) = mu alpha''_max (L^3/3 - s L^2/2 + s^3/6);
    strain = M t / (2 EI); dynamic amplification 1/(1 - (f/f1)^2) for the single mode.
    A one-mode model captures the mode-1 share of the static moment only, so agree to 5 %.
    """
    f = 2.0
    model = eqx.tree_at(lambda m: m.kinematics.frequency, vac, jnp.asarray(f))
    h = float(fj.steady_state(model).harmonics("gauge", (1,))[0])
    L, c, t, E, m, lg = 0.05, 0.02, 0.17e-3, 9.5e9, 0.21e-3, 5.65e-3
    mu, EI = m / L, E * c * t**3 / 12
    acc = np.deg2rad(45) * (2 * np.pi * f) ** 2
    s = np.linspace(0, lg, 2001)
    M = mu * acc * (L**3 / 3 - s * L**2 / 2 + s**3 / 6)
    strain = np.trapezoid(M, s) / lg * t / (2 * EI)
    pp = 2 * strain * 1e6 / (1 - (f / 30.23) ** 2)
    assert abs(h / pp - 1) < 0.05, (h, pp)
