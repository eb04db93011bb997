"""Plate mode tables (issue 12, items 6-7): U, V and W rows (`flapjax.modes.table`),
`plate_mode_table`, the plate contour plot and `flapjax modes --table/--plot`."""

import numpy as np
import pytest
from conftest import run_cli
from scipy.interpolate import RegularGridInterpolator

from flapjax.errors import InputError
from flapjax.modes import ModeTable, read_mode_table, table_modes, write_mode_table
from flapjax.wing import Wing

L, C, T, RHO = 0.08, 0.04, 0.4e-3, 1200.0
FREQ = np.array([12.0, 80.0, 150.0])
PNG = b"\x89PNG\r\n\x1a\n"


def _wing():
    return Wing(span=L, chord=C, thickness=T, youngs_modulus=3e9, density=RHO,
                poisson_ratio=0.3)


def _fields(s, xi):
    """(U, V, W) of three synthetic modes, polynomials of degree <= 3 in s and <= 2 in xi (the
    table's splines reproduce them): 1 bending with a small twist, 2 in-plane (U), 3 chordwise
    bending (zero mean and zero slope across the chord)."""
    z = 0 * s
    x = -C / 2 + C * xi  # the default planform: leading edge at +C/2
    U = np.stack([z, s**2, z])
    V = np.stack([z, 0.1 * s**3, z])
    W = np.stack([s**2 * (1 + x / C), z, s * ((2 * xi - 1) ** 2 - 1 / 3)])
    return U, V, W


def _synthetic_table(inplane=True):
    # 12 x 4 = 48 points: the count of the reader's spanwise quadrature, so that the eager
    # section evaluations of both share their compilations
    S, XI = np.meshgrid(np.linspace(0, 1, 12), np.linspace(0, 1, 4), indexing="ij")
    s, xi = S.ravel(), XI.ravel()
    U, V, W = _fields(s, xi)
    return ModeTable(frequency_hz=FREQ, x=-C / 2 + C * xi, y=L * s, shape=W.T,
                     inplane=np.stack([U, V], 1).transpose(2, 1, 0) if inplane else None)


def _reference_integrals():
    """$\\int\\phi_{k,i}(1, x, y) dm$ and $B_{kj,il}$ of the synthetic fields on the uniform
    plate, by a 12 x 12 Gauss rule (exact for these polynomials), independent of the reader."""
    g, w = np.polynomial.legendre.leggauss(12)
    S, XI = np.meshgrid(0.5 * (g + 1), 0.5 * (g + 1), indexing="ij")
    dm = (np.outer(w, w) * 0.25 * L * C * RHO * T).ravel()
    s, xi = S.ravel(), XI.ravel()
    phi = np.stack(_fields(s, xi), axis=1)  # (n, 3, p)
    f = np.stack([np.ones_like(s), -C / 2 + C * xi, L * s])  # (3, p)
    return np.einsum("p,nip,fp->nif", dm, phi, f), np.einsum("p,kip,jlp->kjil", dm, phi, phi)


def test_plate_table_file_round_trip_and_exact_fields(tmp_path):
    tab = _synthetic_table()
    write_mode_table(tab, tmp_path / "p.csv")
    back = read_mode_table(tmp_path / "p.csv")
    assert np.array_equal(back.inplane, tab.inplane) and np.array_equal(back.shape, tab.shape)
    m = table_modes(_wing(), tmp_path / "p.csv", normalise="none")
    assert np.array_equal(np.asarray(m.natural_frequency) / (2 * np.pi), FREQ)
    s, xi = np.asarray(m.y) / L, (np.asarray(m.x) + C / 2) / C
    U, V, W = _fields(s, xi)
    # interpolation is exact for these polynomials (cubic splines, 12 x 4 points): round-off
    np.testing.assert_allclose(np.asarray(m.shape), W, atol=1e-12)
    np.testing.assert_allclose(np.asarray(m.inplane_shape), np.stack([U, V], 1), atol=1e-12)
    moment, coupling = _reference_integrals()
    # four Gauss mass points across the chord, 48 along the span: exact for these fields
    np.testing.assert_allclose(np.asarray(m.inplane_moment), moment[:, :2], rtol=0,
                               atol=1e-12 * np.abs(moment).max())
    np.testing.assert_allclose(np.asarray(m.mass_moment_y), moment[:, 2, 2], rtol=0,
                               atol=1e-12 * np.abs(moment).max())
    np.testing.assert_allclose(np.asarray(m.mass_coupling), coupling, rtol=0,
                               atol=1e-12 * np.abs(coupling).max())
    # each strip's chord line (leading to trailing edge): mode 1 s^2 (1 + x/C), mode 3 flat
    np.testing.assert_allclose(np.asarray(m.chord_line[0]), s**2, atol=1e-12)
    np.testing.assert_allclose(np.asarray(m.shape_dx[0]), s**2 / C, atol=1e-9)
    np.testing.assert_allclose(np.asarray(m.chord_line[2]), 2 * s / 3, atol=1e-12)
    np.testing.assert_allclose(np.asarray(m.shape_dx[2]), 0.0, atol=1e-9)
    assert m.character == ("bending", "in-plane", "chordwise")
    # "apply": unit generalised mass of (U, V, W) together
    a = table_modes(_wing(), tab)
    norm = np.einsum("kkii->k", np.asarray(a.mass_coupling))
    np.testing.assert_allclose(norm, 1.0, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(a.shape),
                               W / np.sqrt(np.einsum("kkii->k", coupling))[:, None], atol=1e-9)


def test_table_without_inplane_rows_reads_as_before(tmp_path):
    write_mode_table(_synthetic_table(inplane=False), tmp_path / "w.csv")
    assert "shape_u" not in (tmp_path / "w.csv").read_text()
    m = table_modes(_wing(), tmp_path / "w.csv", normalise="none")
    assert m.inplane_shape is None and m.mass_coupling is None and m.chord_line is None


def _lines(tmp_path):
    write_mode_table(_synthetic_table(), tmp_path / "p.csv")
    return (tmp_path / "p.csv").read_text().splitlines()


@pytest.mark.parametrize("edit, match", [
    (lambda ls: [ln for ln in ls if not ln.startswith("shape_v,,0.02,0.08,")], "no shape_v row"),
    (lambda ls: ls + ["shape_u,,0.0,0.5,1,2,3"], "no shape row"),
    (lambda ls: ls + [next(ln for ln in ls if ln.startswith("shape_u"))], "repeated shape_u"),
    (lambda ls: ls + ["shape_w,,0.0,0.0,1,2,3"], "unknown row kind"),
    (lambda ls: ["shape_u,,0.02,0.08,nan,1.0,0.0" if ln.startswith("shape_u,,0.02,0.08,")
                 else ln for ln in ls], "finite"),
])
def test_bad_plate_tables_name_the_problem(tmp_path, edit, match):
    p = tmp_path / "bad.csv"
    p.write_text("\n".join(edit(_lines(tmp_path))) + "\n")
    with pytest.raises(InputError, match=match):
        table_modes(_wing(), p)


CONFIG = """[wing]
span = {L}
chord = {C}
thickness = {T}
youngs_modulus = 3e9
density = {RHO}
poisson_ratio = 0.3

[modes]
{modes}

[kinematics]
type = "sinusoidal"
frequency_hz = 20.0
amplitude_deg = 10.0

[aero]
model = "vacuum"
"""


def _config(tmp_path, modes, name="wing.toml"):
    p = tmp_path / name
    p.write_text(CONFIG.format(L=L, C=C, T=T, RHO=RHO, modes=modes))
    return p


def test_cli_names_plate_characters_and_refuses_bad_options(tmp_path):
    write_mode_table(_synthetic_table(), tmp_path / "p.csv")
    cfg = _config(tmp_path, 'source = "table"\ncount = 3\ntable = "p.csv"')
    r = run_cli("modes", cfg)
    assert r.returncode == 0, r.stderr
    assert "in-plane" in r.stdout and "chordwise" in r.stdout
    # bad options: one line, exit 2, nothing written
    for args, out in ((["--plot", tmp_path / "m.xyz"], "m.xyz"),
                      (["--table", tmp_path / "t.csv"], "t.csv")):
        r = run_cli("modes", cfg, *args)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert r.stderr.startswith("flapjax: error:") and not (tmp_path / out).exists()


def _grid(tab, v):
    xs, ys = np.unique(tab.x.round(12)), np.unique(tab.y.round(12))
    G = np.full((ys.size, xs.size), np.nan)
    G[np.searchsorted(ys, tab.y.round(12)), np.searchsorted(xs, tab.x.round(12))] = v
    assert np.all(np.isfinite(G))
    return RegularGridInterpolator((ys, xs), G)


@pytest.mark.slow
def test_plate_modes_round_trip_through_a_table(tmp_path):
    """8 x 4 plate elements, 3 modes: export (`flapjax modes --table --plot`), then read back
    with [modes] source = "table"."""
    from flapjax.config import build_modes, load_config
    from flapjax.modes import plate_mesh, plate_modes
    from flapjax.modes.plate import mesh_lines

    cfg = _config(tmp_path, 'source = "plate"\ncount = 3\nelements = 8\nchord_elements = 4')
    r = run_cli("modes", cfg, "--table", tmp_path / "t.csv", "--plot", tmp_path / "p.png")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "p.png").read_bytes()[:8] == PNG
    # the plot of plate-table modes (in-plane and chordwise panels)
    write_mode_table(_synthetic_table(), tmp_path / "s.csv")
    r = run_cli("modes", _config(tmp_path, 'source = "table"\ncount = 3\ntable = "s.csv"',
                                 name="s.toml"), "--plot", tmp_path / "s.png")
    assert r.returncode == 0 and (tmp_path / "s.png").read_bytes()[:8] == PNG, r.stderr
    wing = _wing()
    fe = plate_modes(wing, 3, elements=8, chord_elements=4)
    tab = read_mode_table(tmp_path / "t.csv")
    assert tab.inplane is not None and tab.shape.shape == (45, 3)
    nodes = np.asarray(plate_mesh(wing, *mesh_lines(wing, 8, 4)).nodes)
    np.testing.assert_array_equal(np.stack([tab.x, tab.y], 1), nodes)
    # the table's nodal values are the FE field: bilinear on each element reproduces the
    # plate's quadrature values (x, y here: the plate is a rectangle) to round-off
    pts = np.column_stack([np.asarray(fe.y), np.asarray(fe.x)])
    for k in range(3):
        scale = np.abs(np.asarray(fe.shape[k])).max()
        np.testing.assert_allclose(_grid(tab, tab.shape[:, k])(pts), np.asarray(fe.shape[k]),
                                   atol=1e-12 * scale)
        for c in range(2):
            np.testing.assert_allclose(_grid(tab, tab.inplane[:, c, k])(pts),
                                       np.asarray(fe.inplane_shape[k, c]), atol=1e-12 * scale)
    back = build_modes(load_config(str(_config(
        tmp_path, 'source = "table"\ncount = 3\ntable = "t.csv"\nnormalise = "none"',
        name="back.toml"))))
    np.testing.assert_allclose(np.asarray(back.natural_frequency),
                               np.asarray(fe.natural_frequency), rtol=1e-15)  # repr, Hz round trip
    assert back.character == fe.character
    # shapes at the table's quadrature: the reader's cubic splines against the FE's bilinear
    # field differ by the linear interpolant's error, |e| <= (h_s^2 max|W_ss| + h_x^2 max|W_xx|)/8
    # ~ (max |2nd difference along s| + along x)/8 of the nodal values (x 2 margin)
    pts = np.column_stack([np.asarray(back.y), np.asarray(back.x)])
    S = tab.shape.reshape(9, 5, 3)
    for k in range(3):
        d2 = (np.abs(np.diff(S[..., k], 2, axis=0)).max()
              + np.abs(np.diff(S[..., k], 2, axis=1)).max())
        err = np.abs(_grid(tab, tab.shape[:, k])(pts) - np.asarray(back.shape[k])).max()
        assert err <= 2 * d2 / 8, (k, err, d2)
        for c in range(2):
            Q = tab.inplane[:, c, k].reshape(9, 5)
            bound = (np.abs(np.diff(Q, 2, axis=0)).max() + np.abs(np.diff(Q, 2, axis=1)).max())
            err = np.abs(_grid(tab, tab.inplane[:, c, k])(pts)
                         - np.asarray(back.inplane_shape[k, c])).max()
            assert err <= 2 * bound / 8 + 1e-12 * np.abs(tab.shape[:, k]).max(), (k, c, err)
    # beam modes export through the same option and come back with their frequencies
    beam = _config(tmp_path, 'source = "beam"\ncount = 2\nelements = 10', name="beam.toml")
    r = run_cli("modes", beam, "--table", tmp_path / "b.csv")
    assert r.returncode == 0, r.stderr
    assert read_mode_table(tmp_path / "b.csv").inplane is None
    # generalised masses of the read-back modes: the FE's 1 to the interpolation accuracy
    norm = np.einsum("kkii->k", np.asarray(back.mass_coupling))
    np.testing.assert_allclose(norm, 1.0, atol=0.05)


def test_chord_mass_rule_of_a_plate_with_a_rod():
    """The chordwise mass rule of a plate table: for a uniform plate (mu_p over chord c) plus a
    rod (point mass m_r at x_r) it puts mu_p on the Gauss points and m_r at x_r, so it
    integrates a cubic f(x) as mu_p/c int f dx + m_r f(x_r), written here by hand."""
    from flapjax.modes.table import _chord_mass_rule

    c, te, mu_p = np.array([0.03, 0.02]), np.array([-0.015, -0.012]), np.array([0.05, 0.03])
    m_r, x_r = np.array([0.02, 0.01]), te + c - 0.5e-3  # the rod 0.5 mm behind the LE
    xm = te + c / 2
    mu = mu_p + m_r
    xcg = (mu_p * xm + m_r * x_r) / mu
    x2 = mu_p * (xm**2 + c**2 / 12) + m_r * x_r**2
    xs, w = _chord_mass_rule(te, c, mu, xcg, x2)
    assert np.all(w >= 0)
    f = lambda x: 1 + 30 * x - 2e3 * x**2 + 4e5 * x**3  # noqa: E731
    F = lambda x: x + 15 * x**2 - 2e3 / 3 * x**3 + 1e5 * x**4  # noqa: E731
    exact = mu_p / c * (F(te + c) - F(te)) + m_r * f(x_r)
    np.testing.assert_allclose((w * f(xs)).sum(1), exact, rtol=1e-12)
    # a plain plate: the quadratic (uniform) density, no point mass
    xs, w = _chord_mass_rule(te, c, mu_p, xm, mu_p * (xm**2 + c**2 / 12))
    np.testing.assert_allclose(w[:, -2:], 0.0, atol=1e-15)
    np.testing.assert_allclose((w * f(xs)).sum(1), mu_p / c * (F(te + c) - F(te)), rtol=1e-12)


def test_plate_table_of_a_rod_stub_support_is_refused():
    """The resonant wing's plate hangs on a rod stub outside the plate: its modes are not all on
    the plate's grid, so no table is written (before any solve)."""
    from flapjax.config import build_mode_table, validate
    from flapjax.config.published import resonant_wing_config

    cfg = validate(resonant_wing_config(2, structure="plate"))
    with pytest.raises(InputError, match="modes.support"):
        build_mode_table(cfg)
