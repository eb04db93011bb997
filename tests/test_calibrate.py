import json

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax import cli
from flapjax.calibration import HarmonicData, calibrate, read_table

TRUE_C, TRUE_ZETA = 2.2, 0.02


@pytest.fixture(scope="module")
def synthetic(air2):
    """1w and 3w strain of the model itself at known C and zeta over 6-14 Hz, 3 % noise."""
    truth = eqx.tree_at(lambda m: (m.aero.C, m.modes.damping_ratio), air2,
                        (jnp.asarray(TRUE_C), jnp.array([TRUE_ZETA])))
    f = np.linspace(6.0, 14.0, 9)
    batch = eqx.filter_vmap(lambda x: eqx.tree_at(lambda m: m.kinematics.frequency, truth, x))(
        jnp.asarray(f))
    h = np.asarray(fj.steady_state_batch(batch).harmonics("gauge", (1, 3)))
    rng = np.random.default_rng(0)
    pp = h.ravel() * (1 + 0.03 * rng.normal(size=h.size))
    return HarmonicData(frequency_hz=np.repeat(f, 2), order=np.tile([1, 3], 9), pp=pp,
                        std=0.03 * pp)


@pytest.mark.slow
def test_recovers_C_and_zeta(air2, synthetic):
    res = calibrate(air2, synthetic, ["aero.C", "modes.damping_ratio"], steps=40)
    assert res.converged
    C, z = res.params["aero.C"], res.params["modes.damping_ratio"]
    # acceptance: within 10 % and the truth within 3 standard errors
    assert abs(C / TRUE_C - 1) < 0.10 and abs(z / TRUE_ZETA - 1) < 0.10
    assert abs(C - TRUE_C) < 3 * res.stderr["aero.C"]
    assert abs(z - TRUE_ZETA) < 3 * res.stderr["modes.damping_ratio"]
    assert res.residuals.shape == (18,) and len(res.history) >= 40


def test_fit_gradients_match_finite_differences(air2, synthetic):
    # the gradient the optimiser uses: d loss / d log C through the periodic solve
    import jax

    def loss(logC):
        m = eqx.tree_at(lambda m: m.aero.C, air2, jnp.exp(logC))
        batch = eqx.filter_vmap(lambda x: eqx.tree_at(lambda mm: mm.kinematics.frequency, m, x))(
            jnp.asarray(synthetic.frequency_hz[::2]))
        h = fj.steady_state_batch(batch).harmonics("gauge", (1, 3)).ravel()
        r = (h - synthetic.pp) / synthetic.std
        return 0.5 * jnp.sum(r * r)

    x = jnp.log(3.0)
    g = jax.grad(loss)(x)
    fd = (loss(x + 1e-5) - loss(x - 1e-5)) / 2e-5
    np.testing.assert_allclose(g, fd, rtol=1e-5)


def test_the_fits_own_jacobian_matches_finite_differences(air2, synthetic):
    res = calibrate(air2, synthetic, ["aero.C", "modes.damping_ratio"], steps=0,
                    gauss_newton=1)
    u = jnp.asarray(res.u)
    J = np.asarray(res.jacobian_fn(u))
    for k in range(u.size):
        e = jnp.zeros_like(u).at[k].set(1e-5)
        fd = (np.asarray(res.residual_fn(u + e)) - np.asarray(res.residual_fn(u - e))) / 2e-5
        np.testing.assert_allclose(J[:, k], fd, rtol=1e-5, atol=1e-7 * np.abs(fd).max())


@pytest.mark.slow
def test_bounds_respected(air2, synthetic):
    res = calibrate(air2, synthetic, ["aero.C"], bounds={"aero.C": (2.5, 4.0)}, steps=30)
    assert 2.5 <= res.params["aero.C"] <= 4.0
    assert res.params["aero.C"] < 2.6  # pushed to the lower bound by the data (truth 2.2)


@pytest.mark.slow
def test_table_reader_and_cli(tmp_path, synthetic, capsys):
    p = tmp_path / "table.csv"
    lines = ["frequency_hz,order,pp_microstrain,std_microstrain,gauge"]
    lines += [f"{f},{k},{v},{s},gauge" for f, k, v, s in
              zip(synthetic.frequency_hz, synthetic.order, synthetic.pp, synthetic.std,
                  strict=True)]
    p.write_text("\n".join(lines) + "\n")
    data = read_table(p)
    np.testing.assert_allclose(data.pp, synthetic.pp)
    png = tmp_path / "fit.png"
    code = cli.main(["fit", "schwab2019-air", "--data", str(p), "--params",
                     "aero.C,modes.damping_ratio", "--steps", "20", "--json", "--plot", str(png)])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["converged"] is True and png.stat().st_size > 1000
    assert abs(out["params"]["aero.C"] / TRUE_C - 1) < 0.1
    assert set(out["stderr"]) == {"aero.C", "modes.damping_ratio"}


@pytest.mark.parametrize("text, params, match", [
    ("frequency_hz,order\n10,1\n", "aero.C", "missing column 'pp_microstrain'"),
    ("frequency_hz,order,pp_microstrain\n10,1,abc\n", "aero.C", "not a number"),
    ("frequency_hz,order,pp_microstrain\n10,1,300\n", "aero.nope", "unknown sweep path"),
    ("frequency_hz,order,pp_microstrain\n10,1,300\n", "modes.gauge_names", "not a floating"),
])
def test_cli_fit_bad_input(tmp_path, capsys, text, params, match):
    p = tmp_path / "t.csv"
    p.write_text(text)
    assert cli.main(["fit", "schwab2019-air", "--data", str(p), "--params", params]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0]


@pytest.mark.slow
def test_waveform_fit_with_unknown_phase_and_offset(air2):
    """Measured waveforms start at an arbitrary phase and carry a gauge offset: both are fitted
    with C and zeta (phase alignment is part of the fit)."""
    from flapjax.calibration import WaveformData

    truth = eqx.tree_at(lambda m: (m.aero.C, m.modes.damping_ratio), air2,
                        (jnp.asarray(TRUE_C), jnp.array([TRUE_ZETA])))
    rng = np.random.default_rng(2)
    waves = []
    for f in (8.0, 10.0, 12.0):
        sol = fj.steady_state(eqx.tree_at(lambda m: m.kinematics.frequency, truth,
                                          jnp.asarray(f)))
        x = np.asarray(sol.output("gauge"))
        n = x.size
        shift = rng.uniform(0, 1 / f)  # unknown start of the record
        t = np.sort(rng.uniform(0, 3 / f, 400))
        tau = ((t + shift) * f * n) % n  # periodic interpolation of the orbit
        xs = np.interp(tau, np.arange(n + 1), np.append(x, x[0]))
        waves.append(WaveformData(t=t, strain=xs + 40.0 + rng.normal(0, 10.0, t.size),
                                  frequency_hz=f, std=10.0))
    res = calibrate(air2, waves, ["aero.C", "modes.damping_ratio"], steps=30)
    assert res.converged
    assert abs(res.params["aero.C"] / TRUE_C - 1) < 0.10
    assert abs(res.params["modes.damping_ratio"] / TRUE_ZETA - 1) < 0.10
    assert abs(res.params["aero.C"] - TRUE_C) < 3 * res.stderr["aero.C"]
    assert abs(res.params["modes.damping_ratio"] - TRUE_ZETA) < 3 * res.stderr[
        "modes.damping_ratio"]


@pytest.mark.slow
def test_relative_and_custom_loss(air2, synthetic):
    data = HarmonicData(frequency_hz=synthetic.frequency_hz, order=synthetic.order,
                        pp=synthetic.pp)
    rel = calibrate(air2, data, ["aero.C", "modes.damping_ratio"], loss="relative", steps=20)
    assert rel.converged and abs(rel.params["aero.C"] / TRUE_C - 1) < 0.1
    huber = calibrate(air2, synthetic, ["aero.C"], steps=150,
                      loss=lambda r: jnp.sum(jnp.sqrt(1 + r * r) - 1))
    assert abs(huber.params["aero.C"] / TRUE_C - 1) < 0.15
    with pytest.raises(fj.ConfigError, match="loss"):
        calibrate(air2, synthetic, ["aero.C"], loss="cubic")
