"""Chordwise beam stiffeners (`flapjax.modes.stiffener.ChordwiseBeam`) and the plate preset of
the rotor wing DW-A of `002_587c5dec4a8e472e.txt` (`pan2024_dw_a`)."""

import copy

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad

from flapjax.config.build import build_modes, build_wing, plate_parts
from flapjax.config.published import PAN2024_PLATE_SELECT, pan2024_config
from flapjax.config.schema import validate
from flapjax.errors import InputError
from flapjax.modes.plate import plate_matrices
from flapjax.modes.stiffener import ChordwiseBeam, chordwise_beams, stiffen, with_stations
from flapjax.wing import Layer, Wing

E, RHO, NU = 200e9, 1500.0, 0.3
L, C, D1, D2 = 0.1, 0.04, 1e-3, 0.6e-3


def _frame():
    """A spanwise rod on the leading-edge line and two chordwise rods on a 5 x 4 mesh (the
    plate itself is not assembled: `stiffen`): `tip` across the tip row in the mid-plane, and
    `offset` on top of the plate with its station between two rows (link offset (0, dy, e))."""
    wing = Wing(span=L, chord=C, thickness=1e-5, youngs_modulus=1e3, density=1.0,
                leading_edge=0.0, root_offset=0.02,
                layers=(Layer(name="rod", thickness=D1, youngs_modulus=E, density=RHO,
                              x=-D1 / 2, shape="round", side="mid"),))
    beams = chordwise_beams([
        dict(name="tip", station=1.0, diameter=D2, youngs_modulus=E, density=RHO,
             poisson_ratio=NU, side="mid"),
        dict(name="offset", station=0.6, diameter=D2, youngs_modulus=E, density=RHO,
             poisson_ratio=NU, side="top")])
    ys = 0.02 + L * np.linspace(0.0, 1.0, 5)
    xs = -C * np.linspace(0.0, 1.0, 4)
    nodes = jnp.asarray([[x, y] for y in ys for x in xs])
    return stiffen(nodes, wing, chordwise=beams)


def test_chordwise_rods_on_a_spanwise_rod():
    """Static tip load P at the trailing-edge end of the tip rib, which meets the
    leading-edge rod (axis d1/2 ahead of the line, on its rigid link): an L-frame, by hand
    delta = P c^3/(3 EI_2) + P L^3/(3 EI_1) + P (c - d1/2)^2 L/(G J_1) (Hermite and linear
    elements are exact for end loads; the other rib is a free branch and carries nothing).
    The six rigid motions of the nodes cost no energy (the offset rib's links included), a
    heave has the rods' mass rho (A_1 L + 2 A_2 c), and the component split sums to M."""
    st = _frame()
    K, M, S = np.asarray(st.stiffness), np.asarray(st.mass), np.asarray(st.mass_split)
    le, tip, off = st.lines
    assert len(tip) == 4 and tip[0] == le[-1]  # the tip row, sharing the LE node
    assert off[0] == le[2]  # station 0.6: the row at 0.5 is the nearest (dy = 0.01 m)
    dofs = np.unique(np.concatenate([6 * np.asarray(ln)[:, None] + np.arange(6)
                                     for ln in st.lines]).ravel())
    dofs = dofs[~st.clamped[dofs]]
    f = np.zeros(K.shape[0])
    f[6 * tip[-1] + 2] = 1.0
    d = np.linalg.solve(K[np.ix_(dofs, dofs)], f[dofs])
    w = d[np.searchsorted(dofs, 6 * tip[-1] + 2)]
    G = E / (2 * (1 + NU))
    I1, J1, I2 = np.pi * D1**4 / 64, np.pi * D1**4 / 32, np.pi * D2**4 / 64
    ref = C**3 / (3 * E * I2) + L**3 / (3 * E * I1) + (C - D1 / 2) ** 2 * L / (G * J1)
    assert w == pytest.approx(ref, rel=1e-9)

    heave = np.zeros(K.shape[0])
    heave[2::6] = 1.0
    assert heave @ M @ heave == pytest.approx(
        RHO * np.pi / 4 * (D1**2 * L + 2 * D2**2 * C), rel=1e-12)
    np.testing.assert_allclose(S[0, 0] + S[1, 1] + S[2, 2], M, atol=1e-12 * np.abs(M).max())
    xyz = np.column_stack([np.asarray(st.nodes), np.zeros(len(st.nodes))])
    for k in range(6):
        r = np.zeros((len(xyz), 6))
        if k < 3:
            r[:, k] = 1.0
        else:
            r[:, :3] = np.cross(np.eye(3)[k - 3], xyz)
            r[:, 3:] = np.eye(3)[k - 3]
        assert np.abs(K @ r.ravel()).max() < 1e-9 * np.abs(K).max()
    assert np.all(st.active[6 * np.concatenate([tip, off]) + 5])  # the ribs' nodes keep r_z


def test_with_stations_keeps_the_wing():
    """Added stations interpolate every per-station value: the same piecewise-linear wing."""
    wing = build_wing(pan2024_config())
    more = with_stations(wing, [0.0, 0.3, 0.5, 0.97])
    assert len(more.stations) == len(wing.stations) + 2
    s = np.linspace(0.0, 1.0, 41)

    def values(w):
        out = [w.chord, w.leading_edge, w.thickness, w.youngs_modulus, w.density]
        for la in w.layers:
            out += [la.thickness, la.width, la.x]
        return [np.interp(s, np.asarray(w.stations), np.broadcast_to(np.asarray(v),
                                                                     np.shape(w.stations)))
                for v in out]

    for a, b in zip(values(wing), values(more), strict=True):
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-18)


def _cfg(**modes):
    cfg = pan2024_config("plate")
    cfg["modes"].update(modes)
    return cfg


@pytest.mark.parametrize("change, key", [
    (dict(station=1.5), "station"), (dict(diameter=-1.0), "diameter"),
    (dict(start=0.8, end=0.2), "start"), (dict(side="under"), "side"),
    (dict(colour="red"), "colour"), (dict(density=float("nan")), "density"),
])
def test_bad_chordwise_beam_is_one_line(change, key):
    cfg = _cfg()
    cfg["modes"]["chordwise_beams"][1].update(change)
    with pytest.raises(InputError, match=rf"modes\.chordwise_beams\[1\]\.{key}") as e:
        validate(cfg)
    assert "\n" not in str(e.value)


def test_plate_only_keys_and_beam_layers():
    cfg = copy.deepcopy(pan2024_config())
    cfg["modes"]["chordwise_beams"] = _cfg()["modes"]["chordwise_beams"]
    with pytest.raises(InputError, match="modes.chordwise_beams applies to"):
        validate(cfg)
    cfg = _cfg(beam_layers=["no_such_layer"])
    with pytest.raises(InputError, match="modes.beam_layers: 'no_such_layer'"):
        build_modes(validate(cfg))


def _le_participation(m):
    """max |W| on the leading edge (from the chord line) over max |W|, per mode."""
    W = np.asarray(m.shape)
    le = np.asarray(m.chord_line) + np.asarray(m.leading_edge) * np.asarray(m.shape_dx)
    return np.max(np.abs(le), axis=1) / np.max(np.abs(W), axis=1)


@pytest.mark.slow
def test_pan2024_plate_modes_and_static_stiffness():
    """The preset's kept modes are the two of its 39 lowest in which the leading-edge beam
    moves (the selection rule in `pan2024_config`), and the plate's static cantilever EI of
    `002_...txt` eq. 12 (a point load on the leading edge, EI = P r^3/(3 delta)) is the
    tapered strip's, integrated by hand: delta = int_0^r (r - y)^2 / EI(y) dy with
    EI(y) = E w(y) h^3/12 (the film adds its own little, here below 2 %). The mass of a rigid
    heave is the film's, the strip's and the two rods' by hand."""
    cfg = pan2024_config("plate")
    plain = copy.deepcopy(cfg)
    del plain["modes"]["select"]
    plain["modes"]["damping_ratio"] = 0.0
    m = build_modes(validate(plain))
    p = _le_participation(m)
    sel = np.asarray(PAN2024_PLATE_SELECT)
    assert np.all(p[sel] > 0.2)
    assert np.all(np.delete(p, sel) < 0.2)
    f = np.asarray(m.natural_frequency) / (2 * np.pi)
    assert np.all(f[: sel[0]] < 10.0 * 2.5)  # film-panel modes below the frame's bending

    plate, extra = plate_parts(cfg["modes"], build_wing(cfg))
    mesh, K, M, free = plate_matrices(plate, 20, 6, extra=extra)
    K, fi = np.asarray(K), np.flatnonzero(np.asarray(free))
    Es, h = 230e9, 0.3e-3
    # rigid heave: film rho t S + strip rho h int w ds along its axis (x = -w/2: inclined by
    # 1 mm over the span) + the two rods rho pi d^2/4 c
    heave = np.zeros(K.shape[0])
    heave[2::6] = 1.0
    area = 0.16 * (0.5 * 0.060 + 0.3 * (0.060 + 0.045) / 2 + 0.2 * (0.045 + 0.015) / 2)
    strip = 1490.0 * h * 0.16 * (3.5e-3 + 1.5e-3) / 2 * np.hypot(1.0, 1e-3 / 0.16)
    mass = (1420.0 * 15e-6 * area + strip
            + 1490.0 * np.pi / 4 * (1e-3**2 + 0.6e-3**2) * 0.060)
    assert heave @ np.asarray(M) @ heave == pytest.approx(mass, rel=1e-9)

    def ei(y):
        return Es * h**3 / 12 * (3.5e-3 - 2e-3 * y / 0.16)

    for r in (0.4, 1.0):
        i = int(np.argmin(np.abs(mesh.s - r)))
        n = int(mesh.node(i, 0))
        load = np.zeros(K.shape[0])
        load[6 * n + 2] = 1.0
        d = np.linalg.solve(K[np.ix_(fi, fi)], load[fi])[np.searchsorted(fi, 6 * n + 2)]
        R = mesh.s[i] * 0.16
        ref = R**3 / (3 * quad(lambda y, R=R: (R - y) ** 2 / ei(y), 0.0, R)[0])
        assert 1.0 < (R**3 / (3 * d)) / ref < 1.02


@pytest.mark.slow
def test_chordwise_rod_deflection_gradient():
    """jax.grad of the L-frame's tip deflection with respect to the rib's diameter and
    modulus: by hand d delta/d d2 = -4 delta_rib/d2 and d delta/d E2 = -delta_rib/E2, with
    delta_rib = P c^3/(3 E2 I2) (the rib's own share)."""
    st0 = _frame()
    wing = Wing(span=L, chord=C, thickness=1e-5, youngs_modulus=1e3, density=1.0,
                leading_edge=0.0, root_offset=0.02,
                layers=(Layer(name="rod", thickness=D1, youngs_modulus=E, density=RHO,
                              x=-D1 / 2, shape="round", side="mid"),))
    nodes = st0.nodes
    le, tip, _ = st0.lines
    dofs = np.unique(np.concatenate([6 * np.asarray(ln)[:, None] + np.arange(6)
                                     for ln in (le, tip)]).ravel())
    dofs = dofs[~st0.clamped[dofs]]
    at = int(np.searchsorted(dofs, 6 * tip[-1] + 2))

    def deflection(p):
        beam = ChordwiseBeam(name="tip", station=1.0, diameter=p[0], youngs_modulus=p[1],
                             density=jnp.asarray(RHO), poisson_ratio=jnp.asarray(NU),
                             side="mid")
        K = stiffen(nodes, wing, chordwise=(beam,)).stiffness[np.ix_(dofs, dofs)]
        f = jnp.zeros(len(dofs)).at[at].set(1.0)
        return jnp.linalg.solve(K, f)[at]

    p = jnp.asarray([D2, E])
    g = np.asarray(jax.grad(deflection)(p))
    rib = C**3 / (3 * E * np.pi * D2**4 / 64)
    np.testing.assert_allclose(g, [-4 * rib / D2, -rib / E], rtol=1e-8)
