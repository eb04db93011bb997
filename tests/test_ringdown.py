import json

import numpy as np
import pytest

import flapjax as fj
from flapjax import cli
from flapjax.data import Bridge
from flapjax.ringdown import find_decays, fit_ringdown

FN, ZETA = 22.5, 0.02  # the first mode of the acrylic plate of 004_...txt (ch. 4, 22.5 Hz)


def decay_record(seed, quadratic_beta=0.0, noise=3.0, duration=3.0, A=300.0):
    """Logger-like irregular samples (1.7 ms, a 10 ms gap every 40 samples) of a free decay."""
    rng = np.random.default_rng(seed)
    dt = rng.normal(1.7e-3, 5e-5, int(duration / 1.7e-3) + 100)
    dt[::40] += 0.01
    t = np.cumsum(dt)
    t = t[t < duration]
    wn = 2 * np.pi * FN
    lam, wd = ZETA * wn, wn * np.sqrt(1 - ZETA**2)
    e = np.exp(-lam * t)
    env = A * e if quadratic_beta == 0 else lam * A * e / (lam + quadratic_beta * A * (1 - e))
    return t, 5.0 + env * np.cos(wd * t + 0.7) + rng.normal(0, noise, t.size)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_linear_decay_recovered(seed):
    t, x = decay_record(seed)
    f = fit_ringdown(t, x)
    # acceptance: frequency to 0.5 %, damping to 5 %
    assert abs(f.natural_frequency_hz / FN - 1) < 0.005
    assert abs(f.damping_ratio / ZETA - 1) < 0.05
    # and the standard errors are honest: truth within 4 sigma
    assert abs(f.natural_frequency_hz - FN) < 4 * f.stderr["natural_frequency_hz"]
    assert abs(f.damping_ratio - ZETA) < 4 * f.stderr["damping_ratio"]


def test_quadratic_damping_recovered():
    t, x = decay_record(3, quadratic_beta=0.05)
    f = fit_ringdown(t, x, quadratic=True)
    assert abs(f.natural_frequency_hz / FN - 1) < 0.005
    assert abs(f.damping_ratio / ZETA - 1) < 0.10
    assert abs(f.beta / 0.05 - 1) < 0.10
    lin = fit_ringdown(t, x)
    assert lin.damping_ratio > 1.2 * ZETA  # a linear fit mistakes the extra damping for zeta


def test_find_decays_in_a_record():
    rng = np.random.default_rng(4)
    t = np.arange(0, 10, 1e-3)
    x = rng.normal(0, 2, t.size)
    wn = 2 * np.pi * FN
    for t0 in (1.0, 6.0):
        s = t >= t0
        x[s] += 200 * np.exp(-ZETA * wn * (t[s] - t0)) * np.cos(wn * (t[s] - t0))
    segs = find_decays(t, x)
    assert len(segs) == 2 and abs(segs[0][0] - 1.0) < 0.05 and abs(segs[1][0] - 6.0) < 0.05
    for a, b in segs:
        f = fit_ringdown(t, x, start=a, stop=b)
        assert abs(f.damping_ratio / ZETA - 1) < 0.05


def test_cli_ringdown(tmp_path, capsys):
    t, x = decay_record(5)
    counts = Bridge().strain_to_counts(x * 1e-6)
    p = tmp_path / "decay.csv"
    p.write_text("micros,A0\n" + "".join(f"{int(round(ti * 1e6))},{c:.5f}\n"
                                        for ti, c in zip(t, counts, strict=True)))
    assert cli.main(["ringdown", str(p), "--channel", "A0", "--start", "0", "--stop", "3",
                     "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert abs(out["natural_frequency_hz"] / FN - 1) < 0.005
    assert abs(out["damping_ratio"] / ZETA - 1) < 0.05
    assert set(out["stderr"]) >= {"natural_frequency_hz", "damping_ratio", "amplitude"}
    assert cli.main(["ringdown", str(p), "--channel", "A0", "--start", "5", "--stop", "6"]) == 2
    assert "samples" in capsys.readouterr().err


def test_too_short_segment():
    t, x = decay_record(6)
    with pytest.raises(fj.ConfigError, match="samples"):
        fit_ringdown(t, x, start=0.0, stop=0.01)


def test_cli_ringdown_finds_the_decays(tmp_path, capsys):
    rng = np.random.default_rng(7)
    t = np.arange(0, 8, 1.5e-3)
    x = rng.normal(0, 2, t.size)
    wn = 2 * np.pi * FN
    for t0 in (1.0, 5.0):
        s = t >= t0
        x[s] += 200 * np.exp(-ZETA * wn * (t[s] - t0)) * np.cos(wn * np.sqrt(1 - ZETA**2)
                                                               * (t[s] - t0))
    p = tmp_path / "two.csv"
    p.write_text("micros,S\n" + "".join(f"{int(round(ti * 1e6))},{v:.4f}\n"
                                       for ti, v in zip(t, x, strict=True)))
    assert cli.main(["ringdown", str(p), "--channel", "S", "--units", "microstrain",
                     "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["decays"]) == 2
    for d in out["decays"]:
        assert abs(d["natural_frequency_hz"] / FN - 1) < 0.005
        assert abs(d["damping_ratio"] / ZETA - 1) < 0.05


def test_jacobian_against_finite_differences():
    from flapjax.ringdown import _jacobian, _model

    t = np.linspace(0, 2, 400)
    p = np.array([FN, ZETA, 300.0, 0.7, 5.0, 1.0])
    J = _jacobian(p, t)
    for i in range(6):
        h = 1e-6 * max(abs(p[i]), 1.0)
        e = np.zeros(6)
        e[i] = h
        fd = (_model(p + e, t, False) - _model(p - e, t, False)) / (2 * h)
        np.testing.assert_allclose(J[:, i], fd, rtol=0, atol=1e-6 * np.max(np.abs(J[:, i])))
