import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax import cli
from flapjax.sweeps import load, save, sweep


def single(model, steps=64, **leaves):
    paths = {
        "kinematics.frequency_hz": (lambda m: m.kinematics.frequency, 1.0),
        "kinematics.amplitude_deg": (lambda m: m.kinematics.amplitude, np.pi / 180),
        "aero.C": (lambda m: m.aero.C, 1.0),
        "aero.density": (lambda m: m.aero.density, 1.0),
        "modes.damping_ratio": (lambda m: m.modes.damping_ratio, 1.0),
    }
    for k, v in leaves.items():
        get, factor = paths[k]
        old = get(model)
        model = eqx.tree_at(get, model, jnp.broadcast_to(jnp.asarray(v * factor), old.shape))
    sol = fj.steady_state(model, throw=False, steps_per_period=steps)  # 64: the sweep default
    return np.asarray(sol.harmonics("gauge", (1, 3))), float(sol.floquet_max_abs)


def test_product_two_params_uneven_chunks(air2):
    grid = {"kinematics.frequency_hz": np.linspace(6, 14, 11),
            "kinematics.amplitude_deg": [30.0, 45.0, 60.0]}
    ds = sweep(air2, grid, chunk_size=7, outputs=("harmonics", "floquet", "tip_deflection"))
    assert ds["strain_pp"].dims == ("kinematics.frequency_hz", "kinematics.amplitude_deg",
                                    "gauge", "order")
    assert ds["kinematics.frequency_hz"].attrs["units"] == "Hz"
    assert ds["strain_pp"].attrs["units"] == "microstrain"
    # ok, or ok but beyond the linear model (3): exactly where the tip deflection amplitude
    # is above 30 % of the span (ptp of the quadrature points), from the swept output itself
    span = float(np.ptp(np.asarray(air2.modes.y)))
    beyond = 0.5 * ds["tip_deflection_pp"].values > 0.3 * span
    np.testing.assert_array_equal(ds["status"].values, np.where(beyond, 3, 0))
    assert 0 < beyond.sum() < beyond.size  # the grid's corner at 14 Hz, 60 deg is beyond
    for i, j in [(0, 0), (5, 1), (10, 2), (7, 0)]:
        f, a = float(ds["kinematics.frequency_hz"][i]), float(ds["kinematics.amplitude_deg"][j])
        h, mu = single(air2, **{"kinematics.frequency_hz": f, "kinematics.amplitude_deg": a})
        np.testing.assert_allclose(ds["strain_pp"].values[i, j, 0], h, rtol=1e-10)
        np.testing.assert_allclose(ds["floquet_max_abs"].values[i, j], mu, rtol=1e-10)
    assert ds.attrs["flapjax_version"] == fj.__version__


@pytest.mark.parametrize("n_params", [1, 3, 4])
def test_zip_and_more_params(air2, n_params):
    names = ["kinematics.frequency_hz", "aero.C", "modes.damping_ratio", "aero.density"]
    vals = [np.array([7.0, 9.5, 12.0, 14.0, 10.0]), np.array([1.0, 2.0, 3.0, 4.0, 2.5]),
            np.array([0.01, 0.02, 0.005, 0.03, 0.0129]), np.array([1.0, 1.2, 0.5, 1.3, 1.22])]
    grid = dict(zip(names[:n_params], vals[:n_params], strict=True))
    ds = sweep(air2, grid, mode="zip", chunk_size=3)
    assert ds["strain_pp"].dims == ("point", "gauge", "order")
    for k in (0, 3, 4):
        h, _ = single(air2, **{n: v[k] for n, v in grid.items()})
        np.testing.assert_allclose(ds["strain_pp"].values[k, 0], h, rtol=1e-10)


def test_product_three_params_shape(air2):
    ds = sweep(air2, {"aero.C": [1.0, 3.0], "kinematics.frequency_hz": [8.0, 10.0, 12.0],
                      "modes.damping_ratio": [0.01, 0.02]}, chunk_size=5)
    assert ds["status"].shape == (2, 3, 2)
    h, _ = single(air2, **{"aero.C": 3.0, "kinematics.frequency_hz": 12.0,
                           "modes.damping_ratio": 0.02})
    np.testing.assert_allclose(ds["strain_pp"].values[1, 2, 1, 0], h, rtol=1e-10)


def test_netcdf_round_trip(air2, tmp_path):
    ds = sweep(air2, {"kinematics.frequency_hz": [8.0, 10.0]},
               config=fj.presets.schwab2019_config())
    save(ds, tmp_path / "s.nc")
    back = load(tmp_path / "s.nc")
    np.testing.assert_array_equal(back["strain_pp"].values, ds["strain_pp"].values)
    np.testing.assert_array_equal(back["status"].values, ds["status"].values)
    assert "[wing]" in back.attrs["config"] and back.attrs["flapjax_version"] == fj.__version__
    assert not list(tmp_path.glob(".*tmp"))


@pytest.mark.parametrize("grid, match", [
    ({"kinematics.freq": [1.0]}, "unknown sweep path"),
    ({"modes.gauge_names": [1.0]}, "not a floating array leaf"),
    ({"modes.damping_ratio[3]": [0.1]}, "index out of range"),
    ({"aero.C": []}, "non-empty"),
])
def test_bad_paths(air2, grid, match):
    with pytest.raises(fj.ConfigError, match=match):
        sweep(air2, grid)


def test_bad_zip_and_output(air2):
    with pytest.raises(fj.ConfigError, match="equal length"):
        sweep(air2, {"aero.C": [1.0, 2.0], "aero.density": [1.0]}, mode="zip")
    with pytest.raises(fj.ConfigError, match="unknown sweep output"):
        sweep(air2, {"aero.C": [1.0]}, outputs=("no_such_output",))


# --- stability map against the Mathieu estimate ---------------------------------------------

F1 = 30.23  # Hz, in-vacuum w1 of the paper wing (000_...txt, Table 2)


def mathieu_tongue(amplitude_rad):
    """Principal instability interval of flapping frequency [Hz] for zero damping.

    alpha'^2 = (A w)^2 cos^2(w t): with s = w t the modal equation becomes the Mathieu equation
    x'' + (a - 2 q cos 2s) x = 0 with a = (w1/w)^2 - A^2/2 and q = A^2/4. Its first instability
    tongue is 1 - q < a < 1 + q to first order in q (Nayfeh & Mook, Nonlinear Oscillations,
    1979, sect. 5.2; McLachlan, Theory and Application of Mathieu Functions, 1947), i.e.
    w1 / sqrt(1 + 3A^2/4) < w < w1 / sqrt(1 + A^2/4). Second-order terms (-q^2/8) shift the edges
    by under 1 % of w for A <= 60 deg.
    """
    A = amplitude_rad
    return F1 / np.sqrt(1 + 3 * A**2 / 4), F1 / np.sqrt(1 + A**2 / 4)


@pytest.fixture(scope="module")
def stability(vac):
    undamped = eqx.tree_at(lambda m: m.modes.damping_ratio, vac, jnp.zeros(1))
    grid = {"kinematics.frequency_hz": np.linspace(20.0, 31.0, 221),
            "kinematics.amplitude_deg": np.array([30.0, 45.0, 60.0])}
    return grid, sweep(undamped, grid, outputs=("floquet",))


def test_stability_map_matches_mathieu(stability):
    grid, ds = stability
    f = grid["kinematics.frequency_hz"]
    df = f[1] - f[0]
    for j, a_deg in enumerate(grid["kinematics.amplitude_deg"]):
        unstable = ds["status"].values[:, j] == 1
        assert unstable.any()
        lo, hi = f[unstable].min(), f[unstable].max()
        m_lo, m_hi = mathieu_tongue(np.deg2rad(a_deg))
        # tolerance: one grid step plus 1 % of the frequency for the O(q^2) terms
        tol = df + 0.01 * m_hi
        assert abs(lo - m_lo) < tol and abs(hi - m_hi) < tol, (a_deg, lo, hi, m_lo, m_hi)
        # one contiguous region
        assert np.all(unstable[np.argmax(unstable):len(f) - np.argmax(unstable[::-1])])
    widths = [(ds["status"].values[:, j] == 1).sum() for j in range(3)]
    assert widths[0] < widths[1] < widths[2]  # widening with amplitude


def test_damping_and_air_shrink_the_region(stability, vac, air2):
    grid, ds = stability
    n0 = (ds["status"].values == 1).sum()
    damped = sweep(vac, grid, outputs=("floquet",))
    in_air = sweep(air2, grid, outputs=("floquet",))
    n1 = (damped["status"].values == 1).sum()
    n2 = (in_air["status"].values == 1).sum()
    assert n2 < n1 < n0


# --- command line ----------------------------------------------------------------------------


def test_cli_sweep_writes_netcdf_and_png(tmp_path, capsys):
    out, png = tmp_path / "r.nc", tmp_path / "r.png"
    code = cli.main(["sweep", "schwab2019-air", "--grid", "kinematics.frequency_hz=8:12:5",
                     "--grid", "kinematics.amplitude_deg=30,45", "--out", str(out),
                     "--plot", str(png), "--json", "--quiet"])
    assert code == 0
    ds = load(out)
    assert ds["strain_pp"].shape == (5, 2, 1, 2) and png.stat().st_size > 1000
    h, _ = single(fj.presets.schwab2019("air"), **{"kinematics.frequency_hz": 10.0,
                                                   "kinematics.amplitude_deg": 45.0})
    np.testing.assert_allclose(ds["strain_pp"].values[2, 1, 0], h, rtol=1e-10)


@pytest.mark.parametrize("grid", ["kinematics.frequency_hz=5:15", "kinematics.frequency_hz",
                                  "kinematics.frequency_hz=a:b:3", "wing.span=0.01:0.02:3",
                                  "kinematics.nope=1:2:3"])
def test_cli_sweep_bad_grid(tmp_path, capsys, grid):
    out = tmp_path / "r.nc"
    assert cli.main(["sweep", "schwab2019-air", "--grid", grid, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("flapjax: error:")
    assert not out.exists()


def test_neutral_orbits_are_not_flagged_at_low_frequency(vac):
    # zero damping, zero amplitude: exactly neutral (|mu| = 1); at 5-6 Hz the wing vibrates
    # 5-6 times per flapping period, where 64 steps alone gave |mu| - 1 = +6e-5 (integration
    # error). The margin re-solve at 2N must call these points stable.
    undamped = eqx.tree_at(lambda m: m.modes.damping_ratio, vac, jnp.zeros(1))
    grid = {"kinematics.frequency_hz": np.linspace(5.0, 45.0, 41),
            "kinematics.amplitude_deg": np.array([0.0, 30.0, 60.0])}
    ds = sweep(undamped, grid, outputs=("floquet",))
    assert np.all(ds["status"].values[:, 0] == 0)  # A = 0: neutral everywhere
    # the principal tongue is still found at 30 deg (27.5-29.2 Hz, see mathieu_tongue)
    f = ds["kinematics.frequency_hz"].values
    unstable30 = f[ds["status"].values[:, 1] == 1]
    assert np.any((unstable30 > 27.0) & (unstable30 < 29.5))


def test_auto_steps_low_frequency(air2):
    ds = sweep(air2, {"kinematics.frequency_hz": [1.0, 10.0]}, outputs=("harmonics",))
    # w1 T = 182.6 rad at 1 Hz: at most 0.6 rad per step -> 308 steps
    assert ds.attrs["steps_per_period"] == 308
    h, _ = single(air2, steps=308, **{"kinematics.frequency_hz": 1.0})
    np.testing.assert_allclose(ds["strain_pp"].values[0, 0], h, rtol=1e-10)
    # and close to steady_state's own automatic choice (612 steps at 0.3 rad per step)
    fine = eqx.tree_at(lambda m: m.kinematics.frequency, air2, jnp.asarray(1.0))
    ref = fj.steady_state(fine).harmonics("gauge", (1, 3))
    np.testing.assert_allclose(ds["strain_pp"].values[0, 0], ref, rtol=1e-5)


@pytest.mark.parametrize("kwargs, match", [
    (dict(grid={"kinematics.frequency_hz": [-10.0, 10.0]}), "must be positive"),
    (dict(grid={"modes.damping_ratio": [-0.5, 0.0]}), "must be non-negative"),
    (dict(grid={"aero.C": [-3.0]}), "must be non-negative"),
    (dict(grid={"kinematics.frequency": [5.0], "kinematics.frequency_hz": [6.0]}),
     "set the same value"),
    (dict(grid={"modes.mass_moment_y": [1.0]}), "derived from the wing"),
    (dict(grid={"aero.C": [1.0]}, orders=(0, 1)), "orders"),
    (dict(grid={"aero.C": [1.0]}, orders=(1, 40)), "orders"),
    (dict(grid={"aero.C": [1.0]}, chunk_size=True), "chunk_size"),
])
def test_sweep_rejects(air2, kwargs, match):
    grid = kwargs.pop("grid")
    with pytest.raises(fj.ConfigError, match=match):
        sweep(air2, grid, **kwargs)


def test_cli_sweep_bad_plot_type_writes_nothing(tmp_path, capsys):
    out, png = tmp_path / "r.nc", tmp_path / "r.xyz"
    assert cli.main(["sweep", "schwab2019-air", "--grid", "aero.C=1:3:3", "--out", str(out),
                     "--plot", str(png)]) == 2
    assert "unsupported image type" in capsys.readouterr().err
    assert not out.exists() and not png.exists()
    assert cli.main(["sweep", "schwab2019-air", "--grid", "aero.C=1:3:3", "--grid",
                     "aero.C=1,2"]) == 2
    assert "twice" in capsys.readouterr().err


def test_threaded_chunks_equal_one_thread(air2):
    # 288 points >= PARALLEL_MIN_POINTS: two workers cut the grid into two chunks solved
    # concurrently; every point is solved independently, so the values are the same.
    grid = {"kinematics.frequency_hz": np.linspace(6, 14, 24),
            "kinematics.amplitude_deg": np.linspace(30, 60, 12)}
    one = sweep(air2, grid, workers=1, chunk_size=144)
    two = sweep(air2, grid, workers=2, chunk_size=4096)
    np.testing.assert_array_equal(one["status"].values, two["status"].values)
    np.testing.assert_allclose(two["strain_pp"].values, one["strain_pp"].values, rtol=1e-13)
    np.testing.assert_allclose(two["floquet_max_abs"].values, one["floquet_max_abs"].values,
                               rtol=1e-13)
    with pytest.raises(fj.ConfigError, match="workers"):
        sweep(air2, grid, workers=0)


def test_more_workers_than_points_per_chunk(air2):
    """Issue 15, item 1: 300 points on 64 workers gave chunks past the end of the grid
    (`cannot reshape array of size 315 into shape (300,)`). Each point is solved on its own, so
    the values equal those of one worker."""
    grid = {"aero.C": np.linspace(1.0, 2.0, 300)}
    many = sweep(air2, grid, workers=64, chunk_size=144)
    one = sweep(air2, grid, workers=1, chunk_size=144)
    assert many["strain_pp"].shape == one["strain_pp"].shape
    np.testing.assert_array_equal(many["status"].values, one["status"].values)
    np.testing.assert_allclose(many["strain_pp"].values, one["strain_pp"].values, rtol=1e-13)
