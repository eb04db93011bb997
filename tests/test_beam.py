"""Beam finite elements, composite sections, mode tables and the structure presets."""

import json
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg
from conftest import run_cli
from scipy.optimize import brentq

import flapjax as fj
from flapjax.config import build_modes, build_wing
from flapjax.modes.beam import _beam_core, _gauge_elements, beam_mesh
from flapjax.presets import PRESETS

ROOT = Path(__file__).resolve().parents[1]
# beta_n L of the clamped-free beam, cos(bL) cosh(bL) = -1 (Blevins, table 8-1).
BETA_L = np.array([1.875104068711961, 4.694091132974175, 7.854757438237613])
GAUGE = fj.StrainGauge("gauge", 2.825e-3, 5.65e-3)


def plate(**kw):
    d = dict(span=0.05, chord=0.02, thickness=0.17e-3, youngs_modulus=9.5e9, mass=0.21e-3,
             gauges=(GAUGE,))
    d.update(kw)
    return fj.Wing(**d)


@pytest.fixture(scope="module")
def uniform_modes():
    return {n: fj.beam_modes(plate(), 6, elements=n) for n in (5, 10, 20, 40)}


def test_uniform_beam_bending_and_torsion_frequencies(uniform_modes):
    w = plate()
    analytic = BETA_L**2 * np.sqrt(float(w.bending_stiffness) / (float(w.mass_per_length)
                                                                  * 0.05**4))
    sec = w.section(jnp.array([0.5]))
    # St-Venant torsion of a clamped-free shaft: w_t = (pi/2) sqrt(GJ / (I_p L^2)).
    torsion = np.pi / 2 * np.sqrt(float(sec.GJ[0]) / (float(sec.polar_moment[0]) * 0.05**2))
    m = uniform_modes[40]
    f = np.asarray(m.natural_frequency)
    bend = f[[i for i, c in enumerate(m.character) if c == "bending"]][:3]
    tors = f[[i for i, c in enumerate(m.character) if c == "torsion"]][0]
    np.testing.assert_allclose(bend, analytic, rtol=1e-3)  # issue: 0.1 % with 40 elements
    np.testing.assert_allclose(tors, torsion, rtol=5e-3)  # issue: 0.5 %
    # convergence: the error falls with the element count (Hermite: h^4; linear twist: h^2).
    errs_b = [abs(uniform_modes[n].natural_frequency[0] / analytic[0] - 1) for n in (5, 10, 20)]
    tor = [np.asarray(uniform_modes[n].natural_frequency)[
        list(uniform_modes[n].character).index("torsion")] for n in (5, 10, 20, 40)]
    errs_t = [abs(t / torsion - 1) for t in tor]
    assert errs_b[0] > errs_b[1] > errs_b[2]
    assert errs_t[0] > errs_t[1] > errs_t[2] > errs_t[3]
    rate = np.log2(errs_t[1] / errs_t[2])
    assert 1.8 < rate < 2.2  # linear twist elements converge as h^2


def test_uniform_beam_equals_analytic_model():
    cfg = PRESETS["schwab2019-air"]()
    cfg["modes"].pop("natural_frequency_hz")
    cant = fj.presets.schwab2019()
    beam_cfg = {**cfg, "modes": {**cfg["modes"], "source": "beam"}}
    a = fj.steady_state(eqx_replace_modes(cant, build_modes(cfg))).harmonics("gauge", (1, 3))
    b = fj.steady_state(eqx_replace_modes(cant, build_modes(beam_cfg))).harmonics("gauge", (1, 3))
    np.testing.assert_allclose(b, a, rtol=1e-4)


def eqx_replace_modes(model, modes):
    return eqx.tree_at(lambda m: m.modes, model, modes)


def _numpy_beam(L, c, t_root, t_tip, E, rho, nu, ne):
    """Independent assembly: Hermite bending + linear torsion, plate section, scipy eigh."""
    G = E / (2 * (1 + nu))
    xg, wg = np.polynomial.legendre.leggauss(5)
    ndof = 3 * (ne + 1)
    K, M = np.zeros((ndof, ndof)), np.zeros((ndof, ndof))
    h = L / ne
    for e in range(ne):
        ke, me = np.zeros((6, 6)), np.zeros((6, 6))
        for xq, wq in zip(0.5 * (xg + 1), 0.5 * wg, strict=True):
            s = (e + xq) / ne
            t = t_root + (t_tip - t_root) * s
            EI = E * c * t**3 / 12
            a, b = c, t
            J = a * b**3 * (1 / 3 - 0.21 * (b / a) * (1 - b**4 / (12 * a**4)))
            mu = rho * c * t
            Ip = mu * (c**2 + t**2) / 12
            N = np.array([1 - 3 * xq**2 + 2 * xq**3, h * (xq - 2 * xq**2 + xq**3), 0,
                          3 * xq**2 - 2 * xq**3, h * (-(xq**2) + xq**3), 0])
            B = np.array([-6 + 12 * xq, h * (-4 + 6 * xq), 0, 6 - 12 * xq, h * (-2 + 6 * xq),
                          0]) / h**2
            T = np.array([0, 0, 1 - xq, 0, 0, xq])
            Tp = np.array([0, 0, -1, 0, 0, 1]) / h
            ke += wq * h * (EI * np.outer(B, B) + G * J * np.outer(Tp, Tp))
            me += wq * h * (mu * np.outer(N, N) + Ip * np.outer(T, T))
        sl = slice(3 * e, 3 * e + 6)
        K[sl, sl] += ke
        M[sl, sl] += me
    lam = scipy.linalg.eigh(K[3:, 3:], M[3:, 3:], eigvals_only=True)
    return np.sqrt(lam)


def test_tapered_beam_matches_independent_assembly():
    w = fj.Wing(span=0.05, chord=0.02, thickness=[0.25e-3, 0.1e-3], stations=[0.0, 1.0],
                youngs_modulus=9.5e9, density=1200.0)
    m = fj.beam_modes(w, 5, elements=30)
    ref = _numpy_beam(0.05, 0.02, 0.25e-3, 0.1e-3, 9.5e9, 1200.0, 0.3, 30)[:5]
    np.testing.assert_allclose(m.natural_frequency, ref, rtol=1e-6)


def _tapered(t):
    return fj.Wing(span=0.05, chord=0.02, thickness=t, stations=[0.0, 0.5, 1.0],
                   youngs_modulus=9.5e9, density=1200.0, gauges=(GAUGE,))


@pytest.mark.slow
def test_gradients_match_finite_differences():
    t0 = jnp.array([0.2e-3, 0.17e-3, 0.12e-3])

    def f1(t):
        return fj.beam_modes(_tapered(t), 2, elements=12).natural_frequency[0]

    def strain(t):
        return fj.beam_modes(_tapered(t), 2, elements=12).gauge_strain[0, 0]

    for fn in (f1, strain):
        g = np.asarray(jax.grad(fn)(t0))
        for i in range(3):
            h = 3e-4 * float(t0[i])  # FD truncation vs eigen-solve round-off (~1e-9)
            e = jnp.zeros(3).at[i].set(h)
            fd = (float(fn(t0 + e)) - float(fn(t0 - e))) / (2 * h)
            np.testing.assert_allclose(g[i], fd, rtol=1e-5)


def test_vmap_over_thickness_equals_loop():
    ts = jnp.array([[0.2e-3, 0.17e-3, 0.12e-3], [0.17e-3, 0.17e-3, 0.17e-3],
                    [0.1e-3, 0.15e-3, 0.2e-3]])

    def f(t):
        m = fj.beam_modes(_tapered(t), 3, elements=10)
        return m.natural_frequency, m.gauge_strain

    fb, sb = jax.vmap(f)(ts)
    for i in range(3):
        fi, si = f(ts[i])
        np.testing.assert_allclose(fb[i], fi, rtol=1e-10)
        np.testing.assert_allclose(sb[i], si, rtol=1e-10, atol=1e-11)


def test_frequencies_equal_scipy_generalised_eigh():
    cfg = PRESETS["resonant_wing_model2-beam"]()  # coupled bending-torsion, tapered, a rod layer
    wing = build_wing(cfg)
    m = fj.beam_modes(wing, 4, elements=20)
    K, M = fj.beam_matrices(wing, 20)
    lam = scipy.linalg.eigh(np.asarray(K), np.asarray(M), eigvals_only=True)
    np.testing.assert_allclose(np.asarray(m.natural_frequency), np.sqrt(lam[:4]), rtol=1e-8)
    assert m.character[0] == "bending" and "coupled" in m.character


def test_mass_moments_equal_area_quadrature():
    # plate only: dm = rho t(y) dA, and the area quadrature is exact for these integrands
    wing = fj.Wing(span=0.05, chord=[0.02, 0.012], thickness=[0.25e-3, 0.1e-3],
                   stations=[0.0, 1.0], youngs_modulus=9.5e9, density=1200.0,
                   leading_edge=0.004, root_offset=0.01)
    m = fj.beam_modes(wing, 4, elements=16)
    s = (np.asarray(m.y) - 0.01) / 0.05
    dm = np.asarray(m.area) * 1200.0 * (0.25e-3 + (0.1e-3 - 0.25e-3) * s)
    W = np.asarray(m.shape)
    tol = dict(rtol=1e-9, atol=1e-13)
    np.testing.assert_allclose(m.mass_moment_0, W @ dm, **tol)
    np.testing.assert_allclose(m.mass_moment_x, W @ (dm * np.asarray(m.x)), **tol)
    np.testing.assert_allclose(m.mass_moment_y, W @ (dm * np.asarray(m.y)), **tol)
    # and int W_j W_k dm = I up to the twist rotary inertia of the plate thickness (t^2 << c^2)
    np.testing.assert_allclose((W * dm) @ W.T, np.eye(4), atol=2e-3)


def test_flapjax_mass_normalised_to_1e10():
    wing = build_wing(PRESETS["pan2024_dw_a-beam"]())
    asm_K, asm_M = fj.beam_matrices(wing, 40)

    nodes = beam_mesh(wing, 40)
    _, d = _beam_core(wing, 3, 2, tuple(float(v) for v in nodes), _gauge_elements(wing, nodes))
    V = np.asarray(d)[3:]
    np.testing.assert_allclose(V.T @ np.asarray(asm_M) @ V, np.eye(3), atol=1e-10)


@pytest.mark.slow
def test_mode_table_roundtrip(tmp_path):
    cfg = PRESETS["schwab2019-air-beam"]()
    wing = build_wing(cfg)
    model = fj.presets.schwab2019(structure="beam")
    fj.write_mode_table(fj.beam_mode_table(wing, 1, elements=40), tmp_path / "modes.csv")
    tab = fj.table_modes(wing, tmp_path / "modes.csv", natural_frequency_hz=[29.06],
                         damping_ratio=[0.0129])
    a = fj.steady_state(model).harmonics("gauge", (1, 3))
    b = fj.steady_state(eqx_replace_modes(model, tab)).harmonics("gauge", (1, 3))
    np.testing.assert_allclose(b, a, rtol=1e-4)
    # mass normalisation: a table scaled by 3 is restored by "apply" and refused by "check"
    t = fj.read_mode_table(tmp_path / "modes.csv")
    scaled = fj.ModeTable(frequency_hz=t.frequency_hz, x=t.x, y=t.y, shape=3 * t.shape,
                          strain={k: 3 * v for k, v in t.strain.items()})
    again = fj.table_modes(wing, scaled)
    np.testing.assert_allclose(again.gauge_strain, tab.gauge_strain, rtol=1e-6)
    fj.table_modes(wing, t, normalise="check")
    with pytest.raises(fj.ConfigError, match="not mass-normalised"):
        fj.table_modes(wing, scaled, normalise="check")


def test_mode_table_without_strain_rows_uses_curvature(tmp_path):
    wing = plate()
    t = fj.beam_mode_table(wing, 1, elements=40)
    bare = fj.ModeTable(frequency_hz=t.frequency_hz, x=t.x, y=t.y, shape=t.shape)
    m = fj.table_modes(wing, bare)
    ref = fj.beam_modes(wing, 1).gauge_strain
    np.testing.assert_allclose(m.gauge_strain, ref, rtol=2e-3)


@pytest.mark.parametrize("body, match", [
    ("kind,name,x,y,mode_1\nfrequency_hz,,,,30\nshape,,0,0,nan\nshape,,0,0.01,1\n"
     "shape,,0.01,0.02,1\nshape,,0,0.05,1\n", "finite"),
    ("kind,name,x,y,mode_1\nfrequency_hz,,,,30\nshape,,0,0,0\nshape,,0.5,0.01,1\n"
     "shape,,0,0.02,1\nshape,,0,0.05,1\n", "off the wing"),
    ("kind,name,x,y,mode_1\nfrequency_hz,,,,30\nshape,,0,0,0\nshape,,0,0.05,1\n", "at least 4"),
    ("kind,name,x,y,mode_1,mode_2\nfrequency_hz,,,,30\nshape,,0,0,0\n", "1 mode values"),
    ("kind,name,x,y,mode_1\nshape,,0,0,0\n", "no frequency_hz"),
])
def test_bad_mode_tables(tmp_path, body, match):
    p = tmp_path / "t.csv"
    p.write_text(body)
    with pytest.raises(fj.ConfigError, match=match):
        fj.table_modes(plate(), p)


def test_gauge_patch_lowers_modal_strain_as_hand_calculation():
    """Schwab et al. Table 1 gauge (000_...txt): composite section under the gauge."""
    cfg = PRESETS["schwab2019-vacuum-beam"]()
    cfg["modes"].pop("natural_frequency_hz")
    patched = build_modes(cfg)
    plain_cfg = PRESETS["schwab2019-vacuum-beam"]()
    plain_cfg["modes"].pop("natural_frequency_hz")
    plain_cfg["wing"]["layers"] = []
    plain = build_modes(plain_cfg)
    # hand calculation of the composite section (transformed section, plate mid-plane z = 0):
    Ew, tw, b = 9.5e9, 0.17e-3, 0.02
    Eg, tg, bg = 2.5e9, 0.13e-3, 6.35e-3
    A1, A2, z2 = b * tw, bg * tg, tw / 2 + tg / 2
    zna = Eg * A2 * z2 / (Ew * A1 + Eg * A2)
    EI0 = Ew * b * tw**3 / 12
    EI = Ew * (b * tw**3 / 12 + A1 * zna**2) + Eg * (bg * tg**3 / 12 + A2 * (z2 - zna) ** 2)
    # the bending moment at the gauge is set by the inertia of the whole wing, which the short
    # patch hardly changes: M ~ w^2 x (mass-normalised shape). So the strain ratio is
    # (w_p/w_0)^2 (EI_0/EI) (t/2 - z_na)/(t/2) at the grid on the bonded surface.
    wr = float(patched.natural_frequency[0] / plain.natural_frequency[0])
    hand = wr**2 * (EI0 / EI) * (tw / 2 - zna) / (tw / 2)
    ratio = float(patched.gauge_strain[0, 0] / plain.gauge_strain[0, 0])
    assert ratio < 1.0  # the patch lowers the modal strain at the gauge
    np.testing.assert_allclose(ratio, hand, rtol=0.03)
    np.testing.assert_allclose(zna, 9.0e-6, rtol=0.02)  # neutral axis 9 um up (docstring)


def test_schwab2019_beam_frequency():
    # 000_...txt: FE w1 = 31.5 Hz with the gauge, measured 30.23 Hz in vacuum (Table 2).
    cfg = PRESETS["schwab2019-vacuum-beam"]()
    cfg["modes"].pop("natural_frequency_hz")
    f1 = float(build_modes(cfg).natural_frequency[0]) / (2 * np.pi)
    # beam theory spreads the 6.35 mm patch over the 20 mm section, stiffening the root more
    # than the plate FE does: 33.5 Hz, 6 % above the FE value (preset docstring).
    assert 31.5 < f1 < 31.5 * 1.08


def test_mohren2015_modes():
    # 004_...txt ch. 4.3: measured 22.5 Hz (bending) and 122.5 Hz (twisting); the thesis'
    # computed eigenfrequencies are "quite a bit lower". Plate mass 1.5e-4 kg (dimensions).
    cfg = PRESETS["mohren2015-beam"]()
    wing = build_wing(cfg)
    m = build_modes(cfg, wing)
    f = np.asarray(m.natural_frequency) / (2 * np.pi)
    assert m.character[:2] == ("bending", "torsion")
    assert f[0] < 22.5 and f[1] < 122.5
    np.testing.assert_allclose(f[1] / f[0], 122.5 / 22.5, rtol=0.2)  # ratio 4.7 vs 5.4
    np.testing.assert_allclose(float(wing.total_mass), 1.5e-4, rtol=0.01)
    # symmetric probes read the same bending strain and opposite strain from twist (plate
    # torsion: the twist bends the chordwise fibres, W_yy = w'' + x theta'')
    bend = [i for i, c in enumerate(m.character) if c == "bending"]
    np.testing.assert_allclose(m.gauge_strain[0, bend], m.gauge_strain[1, bend], rtol=1e-8)
    np.testing.assert_allclose(m.gauge_strain[0, 1], -m.gauge_strain[1, 1], rtol=1e-8)
    assert abs(float(m.gauge_strain[0, 1])) > 1.0
    # mass-proportional damping eta = 0.66 1/s (eq. 3.53): zeta = eta / (2 w)
    np.testing.assert_allclose(m.damping_ratio * 2 * m.natural_frequency, 0.66, rtol=1e-12)


def test_resonant_wing_modes():
    # 003_...txt sect. 3.1: model 1 FE spanwise bending 64.4 Hz (measured first mode 48 Hz,
    # lowered by the air's added mass); model 2 measured spanwise bending 84 Hz.
    f1, f2 = (np.asarray(build_modes(PRESETS[f"resonant_wing_model{k}-beam"]()).natural_frequency)
              / 2 / np.pi for k in (1, 2))
    np.testing.assert_allclose(f1[0], 64.4, rtol=0.2)  # 73.6 Hz; planform approximated
    np.testing.assert_allclose(f2[0], 84.0, rtol=0.1)  # 86.0 Hz


def test_pan2024_geometry():
    # 002_...txt sect. 2.1-2.2: semi-span 160 mm, aspect ratio R/c = 2.67, LE beam 3.5 -> 1.5 mm
    cfg = PRESETS["pan2024_dw_a-beam"]()
    wing = build_wing(cfg)
    np.testing.assert_allclose(0.160 / float(wing.section(jnp.zeros(1)).chord[0]), 2.67,
                               rtol=0.01)
    w = np.asarray(cfg["wing"]["layers"][0]["width"])
    np.testing.assert_allclose([w[0], w[-1]], [3.5e-3, 1.5e-3])
    sec = wing.section(jnp.array([0.0, 1.0]))
    # the beam dominates EI, so EI falls with the beam width: ratio 3.5/1.5
    np.testing.assert_allclose(float(sec.EI[0] / sec.EI[1]), 3.5 / 1.5, rtol=0.02)
    m = build_modes(cfg, wing)
    assert np.all(np.diff(np.asarray(m.natural_frequency)) > 0)


@pytest.mark.parametrize("kw, match", [
    (dict(thickness=-1e-3), "wing.thickness"),
    (dict(thickness=[1e-4, 2e-4], stations=[0.0, 0.0]), "wing.stations"),
    (dict(thickness=[1e-4, 2e-4], stations=[0.0, 0.6, 1.0]), "wing.thickness"),
    (dict(layers=(fj.Layer("rod", 1e-3, 1e11, 1500.0, width=1e-3, x=0.0105),)),
     "outside the chord"),
])
def test_bad_wing_input(kw, match):
    with pytest.raises(fj.ConfigError, match=match):
        plate(**kw)


def test_bad_layer_extent():
    with pytest.raises(fj.ConfigError, match="start/end"):
        fj.Layer("rod", 1e-3, 1e11, 1500.0, start=0.5, end=0.2)


def _vlasov_first_torsion(GJ, EG, Ip, L, guess):
    """First root of the clamped (warping restrained) - free Vlasov bar,
    E Gamma theta'''' - GJ theta'' = w^2 I_p theta, theta(0) = theta'(0) = 0,
    theta''(L) = 0, GJ theta'(L) - E Gamma theta'''(L) = 0 (independent of flapjax)."""

    def det(w):
        r = np.sqrt(GJ**2 + 4 * EG * w**2 * Ip)
        a, b = np.sqrt((GJ + r) / (2 * EG)), np.sqrt((r - GJ) / (2 * EG))
        ch, sh, c, s_ = np.cosh(a * L), np.sinh(a * L), np.cos(b * L), np.sin(b * L)
        # theta = A (cosh ay - cos by) + B (sinh ay - (a/b) sin by) meets theta(0) = theta'(0) = 0
        m = np.array([
            [a**2 * ch + b**2 * c, a**2 * sh + a * b * s_],
            [GJ * (a * sh + b * s_) - EG * (a**3 * sh - b**3 * s_),
             GJ * (a * ch - a * c) - EG * (a**3 * ch + a * b**2 * c)],
        ])
        return np.linalg.det(m) / np.cosh(a * L) ** 2

    ws = np.linspace(0.5 * guess, 1.5 * guess, 400)
    vals = [det(w) for w in ws]
    i = next(i for i in range(len(ws) - 1) if np.sign(vals[i]) != np.sign(vals[i + 1]))
    return brentq(det, ws[i], ws[i + 1], xtol=1e-12)


def test_plate_torsion():
    """torsion="plate": Hermite twist with the plate's E Gamma = E t^3 c^3/144 and restrained
    warping, against the exact clamped-free Vlasov bar solved in the test; bending modes are
    unchanged by the option."""
    w = plate(gauges=())
    sv = fj.beam_modes(w, 4, elements=40)
    pl = fj.beam_modes(w, 4, elements=40, torsion="plate")
    ib = [i for i, c in enumerate(sv.character) if c == "bending"]
    np.testing.assert_allclose(np.asarray(pl.natural_frequency)[ib],
                               np.asarray(sv.natural_frequency)[ib], rtol=1e-9)
    sec = w.section(jnp.array([0.5]))
    E, t, c = 9.5e9, 0.17e-3, 0.02
    np.testing.assert_allclose(float(sec.warping[0]), E * t**3 * c**3 / 144, rtol=1e-12)
    GJ, EG, Ip = float(sec.GJ[0]), float(sec.warping[0]), float(sec.polar_moment[0])
    ws = float(sv.natural_frequency[list(sv.character).index("torsion")])
    wp = float(pl.natural_frequency[list(pl.character).index("torsion")])
    exact = _vlasov_first_torsion(GJ, EG, Ip, 0.05, wp)
    assert ws < wp
    np.testing.assert_allclose(wp, exact, rtol=1e-4)
    with pytest.raises(fj.ConfigError, match="torsion"):
        fj.beam_modes(w, 1, torsion="vlasov")


def test_cantilever_refuses_nonuniform_wing():
    with pytest.raises(fj.ConfigError, match="source = 'beam'"):
        fj.cantilever_modes(plate(thickness=[2e-4, 1e-4], stations=[0.0, 1.0]))


def _cli(*args):
    return run_cli(*args, cwd=ROOT)


@pytest.mark.slow
def test_cli_modes_json_and_plot(tmp_path):
    r = _cli("modes", "mohren2015-beam", "--json", "--plot", str(tmp_path / "m.png"))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert len(out["natural_frequency_hz"]) == 3
    assert set(out["modal_strain"]) == {"left", "right"}
    assert out["character"][:2] == ["bending", "torsion"]
    assert (tmp_path / "m.png").stat().st_size > 10_000


@pytest.mark.parametrize("setting, match", [
    ("wing.thickness=-1", "wing.thickness"),
    ("wing.stations=[0.0, 1.0]", "wing.chord"),
    ("wing.layers.rod.x=0.02", "outside the chord"),
    ("modes.source=table", "modes.table"),
])
def test_cli_modes_bad_input(setting, match):
    r = _cli("modes", "resonant_wing_model1-beam", "--set", setting)
    assert r.returncode == 2
    assert match in r.stderr and r.stderr.count("\n") == 1


def test_cli_modes_table_nan(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("kind,name,x,y,mode_1\nfrequency_hz,,,,30\nshape,,0,0,nan\nshape,,0,0.01,1\n"
                 "shape,,0.01,0.02,1\nshape,,0,0.05,1\n")
    r = _cli("modes", "schwab2019-vacuum", "--set", "modes.source=table", "--set",
             f"modes.table={json.dumps(str(p))}")
    assert r.returncode == 2 and "finite" in r.stderr


@pytest.mark.slow
def test_example_rod_wing_config():
    r = _cli("modes", str(ROOT / "examples" / "rod_wing.toml"), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["character"][0] == "bending" and len(out["natural_frequency_hz"]) == 4
    r = _cli("modes", str(ROOT / "examples" / "rod_wing.toml"), "--set",
             "wing.layers.rod.thickness=1.2e-3")
    assert r.returncode == 2 and "outside the chord" in r.stderr
