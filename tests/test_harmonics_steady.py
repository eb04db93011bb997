"""Harmonics on steady windows only, and the spectral scalings (issue 13 items 2 and 6)."""

import json

import numpy as np
import pytest
from conftest import SHARED

from flapjax import cli
from flapjax.data import Bridge
from flapjax.signal import harmonic_magnitude, scale, windowed_harmonics

MOHREN = SHARED / "data" / "mohren2015" / "fd_flapping_qb_xrot3_flap10.CSV"


def flapping(seed=0, duration=51.0, f0=11.0, a1=500.0):
    """Logger-like samples of a flapping record: a 4 s start-up ramp of the amplitude and the
    frequency, a steady middle with one disturbed window (35-40 s: the 1w amplitude 25 %
    higher), and a run-out (the drive switched off at 46 s: the amplitude decays)."""
    rng = np.random.default_rng(seed)
    dt = rng.normal(1.7e-3, 5e-5, int(duration / 1.7e-3) + 1000)
    dt[::40] += rng.uniform(5e-3, 20e-3, dt[::40].size)
    t = np.cumsum(dt)
    t = t[t < duration]
    ramp = np.clip(t / 4.0, 0, 1)
    f = f0 * (0.8 + 0.2 * ramp)
    phase = 2 * np.pi * np.cumsum(np.append(0, np.diff(t)) * f)
    a = a1 * ramp * np.where((t >= 35) & (t < 40), 1.25, 1.0) * np.where(
        t > 46, np.exp(-(t - 46) / 1.0), 1.0)
    x = 10 + a * np.cos(phase) + 0.15 * a * np.cos(2 * phase + 0.4)
    return t, x + rng.normal(0, 3.0, t.size)


def test_start_up_run_out_and_outlier_windows_rejected():
    t, x = flapping()
    h = windowed_harmonics(t, x, orders=(1, 2), window_s=5.0, nominal_hz=10.0)
    kinds = {round(w["start_s"]): w["reason"].split(":")[0] for w in h.rejected}
    # windows from t[0] ~ 0: [0, 5) has the ramp, [35, 40) the disturbance, [45, 50) the run-out
    assert kinds == {0: "start-up", 35: "outlier", 45: "run-out"}, h.rejected
    assert len(h.frequency) == 10 - 3, h.window_start  # 10 whole windows in 51 s
    # the steady windows give the steady amplitude: 2 x 500 p-p within 1 %, std < 1 %
    np.testing.assert_allclose(h.mean_pp[0], 1000.0, rtol=0.01)
    assert h.std_pp[0] < 0.01 * h.mean_pp[0]
    # all_windows keeps every window; the mean then carries the bias
    a = windowed_harmonics(t, x, orders=(1, 2), window_s=5.0, nominal_hz=10.0, all_windows=True)
    assert len(a.frequency) == 10 and a.rejected == [] and a.std_pp[0] > 0.1 * a.mean_pp[0]
    # every window has a row; used matches
    assert [r["used"] for r in h.rows] == [not r["reason"] for r in h.rows]


def test_scalings():
    # one period of x = 3 cos(2 pi 2 j/N + 0.3): the DFT bin 2 of numpy's two-sided FFT is
    # N * 3/2, so |X_2|/N = 1.5 (dft), the amplitude 3, the peak-to-peak 6
    N = 64
    j = np.arange(N)
    x = 0.7 + 3 * np.cos(2 * np.pi * 2 * j / N + 0.3)
    ref_dft = np.abs(np.fft.fft(x)[2]) / N
    np.testing.assert_allclose(ref_dft, 1.5, rtol=1e-12)
    np.testing.assert_allclose(harmonic_magnitude(x, (2,), "dft"), [ref_dft], rtol=1e-12)
    np.testing.assert_allclose(harmonic_magnitude(x, (2,), "amplitude"), [3.0], rtol=1e-12)
    np.testing.assert_allclose(harmonic_magnitude(x, (2,)), [6.0], rtol=1e-12)
    np.testing.assert_allclose(scale(np.array([8.0]), "dft"), [2.0])
    with pytest.raises(ValueError, match="scaling must be one of pp, amplitude, dft"):
        scale(1.0, "rms")


def test_cli_scaling_windows_csv_and_rejected(tmp_path, capsys):
    t, x = flapping(1)
    counts = Bridge().strain_to_counts(x * 1e-6)
    p = tmp_path / "rec.csv"
    p.write_text("micros,A0\n" + "".join(f"{int(round(ti * 1e6))},{c:.4f}\n"
                                        for ti, c in zip(t, counts, strict=True)))
    out = {}
    for s in ("pp", "amplitude", "dft"):
        assert cli.main(["harmonics", str(p), "--channel", "A0", "--nominal-hz", "10",
                         "--orders", "1,2", "--scaling", s, "--json"]) == 0
        out[s] = json.loads(capsys.readouterr().out)
        assert out[s]["scaling"] == s
    pp = out["pp"]["harmonics"]["1"]["pp"]
    np.testing.assert_allclose(pp, 1000.0, rtol=0.01)
    np.testing.assert_allclose(out["amplitude"]["harmonics"]["1"]["amplitude"], pp / 2,
                               rtol=1e-9)
    np.testing.assert_allclose(out["dft"]["harmonics"]["1"]["dft"], pp / 4, rtol=1e-9)
    np.testing.assert_allclose(out["dft"]["harmonics"]["1"]["std"],
                               out["pp"]["harmonics"]["1"]["std"] / 4, rtol=1e-9)
    assert [w["reason"].split(":")[0] for w in out["pp"]["rejected_windows"]] == [
        "start-up", "outlier", "run-out"]
    csv = tmp_path / "windows.csv"
    assert cli.main(["harmonics", str(p), "--channel", "A0", "--nominal-hz", "10",
                     "--orders", "1,2", "--windows-csv", str(csv), "--all-windows"]) == 0
    text = capsys.readouterr().out
    assert "left out" not in text
    rows = csv.read_text().splitlines()
    assert rows[0] == ("start_s,stop_s,samples,frequency_hz,1w_pp,1w_phase_rad,2w_pp,"
                       "2w_phase_rad,used,reason") and len(rows) == 1 + 10
    assert all(r.split(",")[8] == "1" for r in rows[1:])  # --all-windows: every window used
    assert '"start-up: ' in rows[1]  # the reason the steady rule gives is still written
    assert cli.main(["harmonics", str(p), "--channel", "A0", "--scaling", "rms"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--scaling" in err[0]


@pytest.mark.skipif(not MOHREN.exists(), reason="../shared/data/mohren2015 not present")
def test_real_record_without_start(capsys):
    # issue 13: without --start the start-up window (1w ~ 136 against ~990 microstrain p-p)
    # was averaged in (1w std 26 %); it is rejected, and the 1w std is <= 3 % of the mean
    assert cli.main(["harmonics", str(MOHREN), "--channel", "A0", "--nominal-hz", "10",
                     "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rej = out["rejected_windows"]
    assert rej and rej[0]["start_s"] == 0.0 and rej[0]["reason"].startswith("start-up")
    h1 = out["harmonics"]["1"]
    assert h1["std"] <= 0.03 * h1["pp"], h1
    assert 10.9 < out["frequency_hz"] < 11.3 and out["windows"] >= 11


@pytest.mark.slow
def test_long_record_in_10_s():
    import time

    rng = np.random.default_rng(2)
    dt = rng.normal(1.7e-3, 5e-5, 1_300_000)
    dt[::40] += 0.01
    t = np.cumsum(dt)
    x = 500 * np.cos(2 * np.pi * 11 * t) + 90 * np.cos(4 * np.pi * 11 * t + 1) + rng.normal(
        0, 5, t.size)
    c0 = time.process_time()
    h = windowed_harmonics(t, x, nominal_hz=10.0)
    # CPU time (the machine may be shared): measured 3.2 s on one core
    assert time.process_time() - c0 < 10.0
    np.testing.assert_allclose(h.mean_pp[0], 1000.0, rtol=2e-3)


def test_output_scaling_option_checked_before_any_solve(air2):
    from flapjax.errors import InputError
    from flapjax.outputs import plan

    ok = plan(["harmonics(scaling=dft)", "harmonic(sensor=gauge, scaling=amplitude)"], air2)
    assert dict(ok[0][1])["scaling"] == "dft" and dict(ok[1][1])["scaling"] == "amplitude"
    assert dict(plan(["harmonics"], air2)[0][1])["scaling"] == "pp"  # the default
    with pytest.raises(InputError, match="scaling must be pp, amplitude or dft, got 'rms'"):
        plan(["harmonics(scaling=rms)"], air2)
