"""The paper wing of `000_458aeb0ddcb5d5c1.txt` with plate modes and the gauge patch as a
laminate region (issue 12). Reported numbers (README "Plate wings"): FE f1 31.9 Hz with the
patch at the mid-plane (the preset), 34.1 Hz with it bonded on top, 31.7 Hz without (the
paper's ABAQUS model with the patch: 31.5 Hz)."""

import numpy as np
import pytest

import flapjax as fj
from flapjax.config import build_model
from flapjax.config.build import build_wing
from flapjax.config.published import SCHWAB2019_PAPER, schwab2019_config
from flapjax.modes.plate import plate_modes
from flapjax.outputs import OUTPUTS

pytestmark = pytest.mark.slow


def test_patch_stiffens_the_root_and_lowers_the_gauge_strain():
    """The patch (E = 2.5 GPa, 0.13 mm on the 0.17 mm card, Table 1) raises f1 above the plain
    plate's and lowers the bending strain the gauge reads; the plain plate's first frequency
    lies within 1 % of the analytic Kirchhoff-plate bounds: between the beam value
    (1.8751^2 sqrt(EI/(mu L^4)) / 2 pi) and the beam value with D = E t^3/(12 (1 - nu^2))."""
    cfg = schwab2019_config("air", "two-way", "plate", patch="top")
    plain = dict(cfg, wing=dict(cfg["wing"], layers=[]))
    m = cfg["modes"]
    patch = plate_modes(build_wing(cfg), 1, elements=m["elements"],
                        chord_elements=m["chord_elements"])
    bare = plate_modes(build_wing(plain), 1, elements=m["elements"],
                       chord_elements=m["chord_elements"])
    f_patch, f_bare = (float(x.natural_frequency[0]) / (2 * np.pi) for x in (patch, bare))
    w = cfg["wing"]
    EI = w["youngs_modulus"] * w["chord"] * w["thickness"] ** 3 / 12
    mu = w["density"] * w["chord"] * w["thickness"]
    f_beam = 1.8751**2 * np.sqrt(EI / (mu * w["span"] ** 4)) / (2 * np.pi)
    f_plate = f_beam / np.sqrt(1 - 0.3**2)
    assert f_beam * 0.99 < f_bare < f_plate * 1.01
    assert f_patch > 1.03 * f_bare
    assert abs(float(patch.gauge_strain[0, 0])) < abs(float(bare.gauge_strain[0, 0]))


def test_mid_plane_patch_first_frequency_against_the_paper_fe():
    """The preset's patch at the card's mid-plane: f1 within 3 % of the paper's ABAQUS 31.5 Hz
    (`000_...txt`, section "Experimental Paper Wing"; issue 12's band), above the plain plate
    (its own stiffness and mass: a little stiffer net) and well below the bonded patch."""
    m = schwab2019_config("air", "two-way", "plate")["modes"]
    f = {}
    for patch in ("mid", "top", None):
        cfg = schwab2019_config("air", "two-way", "plate", patch=patch or "mid")
        if patch is None:
            cfg["wing"]["layers"] = []
        f[patch] = float(plate_modes(build_wing(cfg), 1, elements=m["elements"],
                                     chord_elements=m["chord_elements"]
                                     ).natural_frequency[0]) / (2 * np.pi)
    assert f["mid"] == pytest.approx(31.5, rel=0.03)
    assert f["top"] > 1.05 * f["mid"]
    assert f[None] < f["mid"] < 1.02 * f[None]


def test_table3_one_and_two_way_agree_at_the_first_harmonic():
    """Table 3: the 1w strain of the one-way and two-way theories differ by 0.3 % (351, 350)."""
    h = {}
    for coupling in ("one-way", "two-way"):
        sol = fj.steady_state(build_model(schwab2019_config("air", coupling, "plate")))
        h[coupling] = float(OUTPUTS["harmonic"](sol, sensor="gauge", order=1, scaling="dft"))
    paper = SCHWAB2019_PAPER["one-way"][1] / SCHWAB2019_PAPER["two-way"][1]
    assert h["one-way"] / h["two-way"] == pytest.approx(paper, abs=0.02)
