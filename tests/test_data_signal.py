import numpy as np
import pytest
from conftest import SHARED

import flapjax as fj
from flapjax.data import Bridge, read_csv, resample
from flapjax.signal import estimate_fundamental, fit_sinusoids, sidebands, windowed_harmonics

MOHREN = SHARED / "data" / "mohren2015" / "fd_flapping_qb_xrot3_flap10.CSV"


# --- bridge conversions -----------------------------------------------------------------------


@pytest.mark.parametrize("bridge", ["quarter", "half", "full"])
def test_bridge_round_trip(bridge):
    b = Bridge(bridge=bridge, gauge_factor=2.1)
    strain = np.linspace(-2e-3, 2e-3, 41)
    np.testing.assert_allclose(b.counts_to_strain(b.strain_to_counts(strain)), strain,
                               rtol=1e-12, atol=1e-18)


def test_bridge_hand_values():
    # quarter bridge, K = 2, V_ex = 5 V, gain 1000, 10-bit ADC at 5 V, offset 2.5 V:
    # N = 614 counts -> V_in = 614 * 5 / 1023 = 3.000977 V -> V_G = 0.500977 mV
    # -> r = V_G / 5 = 1.001955e-4 -> eps = 4 r / (K (1 - 2 r)) = 2.004312e-4
    b = Bridge()
    v_in = 614 * 5 / 1023
    r = (v_in - 2.5) / 1000 / 5
    np.testing.assert_allclose(r, 1.0019550342e-4, rtol=1e-9)
    np.testing.assert_allclose(b.counts_to_strain(614), 4 * r / (2 * (1 - 2 * r)), rtol=1e-14)
    np.testing.assert_allclose(b.counts_to_strain(614), 2.0043117e-4, rtol=1e-6)
    # the exact quarter-bridge output of eq. 4.10 at that strain reproduces r
    eps = float(b.counts_to_strain(614))
    np.testing.assert_allclose(5 * ((1 + 2 * eps) / (2 + 2 * eps) - 0.5) / 5, r, rtol=1e-12)
    # half bridge, eq. 4.23: delta eps = 4 V_G / (5 K)
    np.testing.assert_allclose(Bridge(bridge="half").counts_to_strain(614), 4 * r * 5 / (5 * 2),
                               rtol=1e-14)
    # full bridge with +-eps arms: V_G / V_ex = K eps
    np.testing.assert_allclose(Bridge(bridge="full").counts_to_strain(614), r / 2, rtol=1e-14)
    # mid-scale count 511.5 is zero strain
    np.testing.assert_allclose(b.counts_to_strain(511.5), 0.0, atol=1e-18)


def test_bad_bridge():
    with pytest.raises(fj.ConfigError, match="bridge"):
        Bridge(bridge="third")
    with pytest.raises(fj.ConfigError, match="gauge_factor"):
        Bridge(gauge_factor=-2)


# --- reader -------------------------------------------------------------------------------------


def write(tmp_path, text):
    p = tmp_path / "log.csv"
    p.write_text(text)
    return p


def test_reader_ok_and_constant_channel(tmp_path):
    p = write(tmp_path, "micros,A0,A1\n1000,500,0\n2000,510,0\n3000,520,0\n")
    r = read_csv(p)
    np.testing.assert_allclose(r.t, [0, 1e-3, 2e-3])
    assert any("A1 is constant" in n for n in r.notes)
    with pytest.raises(fj.ConfigError, match="constant"):
        r.channel("A1")
    with pytest.raises(fj.ConfigError, match="unknown channel"):
        r.channel("A7")


# the logger dialects: one record (times in us, two channels) written as each would write it;
# every one must read to the plain comma-separated record's values exactly
_T = [1000, 2000, 3500, 4000]
_A0 = [512.0, 530.5, 498.25, 515.0]
_A1 = [-1.5, 2.0, 0.5, -0.25]


def _rows(fmt, dec="."):
    return "".join(fmt.format(t, f"{a}".replace(".", dec), f"{b}".replace(".", dec))
                   for t, a, b in zip(_T, _A0, _A1, strict=True))


DIALECTS = {
    "plain": "micros,A0,A1\n" + _rows("{},{},{}\n"),
    "crlf": "micros,A0,A1\r\n" + _rows("{},{},{}\r\n"),
    "bom": "\ufeffmicros,A0,A1\n" + _rows("{},{},{}\n"),
    "semicolon": "micros;A0;A1\n" + _rows("{};{};{}\n"),
    "semicolon, decimal comma": "micros;A0;A1\n" + _rows("{};{};{}\n", dec=","),
    "tab": "micros\tA0\tA1\n" + _rows("{}\t{}\t{}\n"),
    "white space": "micros   A0   A1\n" + _rows("{}  {}   {}\n"),
    "comments": "# logger v2.1\n% rate 1 kHz\nmicros,A0,A1\n// started\n" + _rows("{},{},{}\n"),
    "commented header": "# micros,A0,A1\n" + _rows("{},{},{}\n"),
    "trailing delimiter": "micros,A0,A1,\n" + _rows("{},{},{},\n"),
    "spaces": "micros, A0, A1\n" + _rows("{}, {}, {}\n"),
    "quoted": '"micros","A0","A1"\n' + _rows('"{}","{}","{}"\n'),
    "units row": "micros,A0,A1\nus,counts,counts\n" + _rows("{},{},{}\n"),
}


@pytest.mark.parametrize("dialect", list(DIALECTS))
def test_reader_logger_dialects(tmp_path, dialect):
    p = tmp_path / "log.csv"
    p.write_bytes(DIALECTS[dialect].encode("utf-8"))
    r = read_csv(p)
    np.testing.assert_allclose(r.t, (np.array(_T) - _T[0]) * 1e-6, rtol=1e-15, atol=1e-20)
    assert list(r.channels) == ["A0", "A1"]
    np.testing.assert_array_equal(r.channels["A0"], _A0)
    np.testing.assert_array_equal(r.channels["A1"], _A1)
    if dialect == "units row":
        assert any("line 2 is not numeric" in n for n in r.notes)


def test_reader_missing_values_are_left_out_and_noted(tmp_path):
    p = tmp_path / "log.csv"
    p.write_text("micros,A0,A1,spare\n1000,1,2,\n2000,,3,\n3000,4,nan,\n4000,5,6,\n"
                 "5000,7,8,\n")
    r = read_csv(p)
    assert list(r.channels) == ["A0", "A1"]  # the empty column is dropped
    np.testing.assert_allclose(r.t, [0, 3e-3, 4e-3], rtol=1e-15)  # lines 3 and 4 left out
    np.testing.assert_array_equal(r.channels["A0"], [1, 5, 7])
    assert any("spare have no values" in n for n in r.notes)
    assert any("2 row(s) with missing values" in n and "line 3" in n for n in r.notes)
    assert r.gaps(1.5e-3) == [(0.0, 3e-3)]
    p.write_text("micros,A0\n1000,1\n,2\n3000,3\n")
    with pytest.raises(fj.ConfigError, match=r"log.csv:3: non-finite value"):
        read_csv(p)
    p.write_text("micros,A0\n1000,1\n2000,inf\n3000,3\n")
    with pytest.raises(fj.ConfigError, match=r"log.csv:3: non-finite value"):
        read_csv(p)


@pytest.mark.parametrize("name, unit", [
    ("micros", "us"), ("time_us", "us"), ("Time [us]", "us"), ("millis", "ms"),
    ("t_ms", "ms"), ("Time (ms)", "ms"), ("time", "s"), ("t", "s"), ("Time (s)", "s"),
    ("time_s", "s"), ("elapsed seconds", "s"), ("time_ns", "ns"), ("timestamp", None),
    ("A0", None)])
def test_time_unit_from_the_column_name(name, unit):
    assert fj.data.time_unit_of(name) == unit


def test_time_column_found_and_its_unit_read(tmp_path):
    p = tmp_path / "log.csv"
    p.write_text("A0,Time (ms),A1\n5,0,1\n6,2.5,2\n7,5,3\n")
    r = read_csv(p)
    np.testing.assert_allclose(r.t, [0, 2.5e-3, 5e-3], rtol=1e-15)
    assert list(r.channels) == ["A0", "A1"]
    r = read_csv(p, time_column="Time (ms)", time_unit="s")  # the caller's unit wins
    np.testing.assert_allclose(r.t, [0, 2.5, 5.0], rtol=1e-15)
    p.write_text("micros;A0\n1;2\n2;3\n")
    with pytest.raises(fj.ConfigError, match=r"log.csv:3: non-numeric"):
        read_csv(p, delimiter=",")  # a wrong delimiter: one column, whose rows do not parse
    with pytest.raises(fj.ConfigError, match="delimiter must be one of"):
        read_csv(p, delimiter="|")


@pytest.mark.parametrize("text, match", [
    ("micros,A0\n1000,500\n2000,x5\n", r"log.csv:3: non-numeric"),
    ("micros,A0\n1000,500\n2000\n", r"log.csv:3: 1 fields"),
    ("micros,A0\n1000,500\n3000,501\n2000,502\n", r"log.csv:4: time stamp 2000 goes backwards"),
    ("micros,A0\n900000000,500\n900001000,501\n300,502\n", r"log.csv:4: .*wraps around"),
    ("stamp,A0\n1,2\n2,3\n", "no time column found"),
    ("timestamp,A0\n1,2\n2,3\n", "time column 'timestamp' does not say its unit"),
    ("micros,A0\n1000,500\n", "fewer than two"),
])
def test_reader_rejects(tmp_path, text, match):
    with pytest.raises(fj.ConfigError, match=match):
        read_csv(write(tmp_path, text))


def test_reader_unwraps_known_modulus(tmp_path):
    p = write(tmp_path, "micros,A0\n4294966000,500\n4294967000,501\n704,502\n")
    r = read_csv(p, wrap=2**32)
    np.testing.assert_allclose(np.diff(r.t), [1e-3, 1e-3], rtol=1e-9)
    assert any("wrapped" in n for n in r.notes)


@pytest.mark.parametrize("modulus, stamps", [
    (2**32, [4294965000, 4294966000, 4294967000, 704, 1704]),  # Arduino micros() at 71.6 min
    (2**16, [63536, 64536, 65535 - 465, 40, 1040]),  # a 16-bit counter (1000 per sample)
])
def test_reader_unwraps_a_counter_roll_over_by_itself(tmp_path, modulus, stamps):
    p = write(tmp_path, "micros,A0\n" + "".join(f"{s},{k}\n" for k, s in enumerate(stamps)))
    r = read_csv(p)
    expected = np.array(stamps, float)
    expected[3:] += modulus
    np.testing.assert_allclose(r.t, (expected - expected[0]) * 1e-6, rtol=1e-12)
    assert any(f"wrapped around {modulus:g}" in n for n in r.notes)


def test_resample_reports_gaps():
    t = np.concatenate([np.arange(0, 1, 0.002), np.arange(1.05, 2, 0.002)])
    x = np.sin(2 * np.pi * 3 * t)
    tu, xu, gaps = resample(t, x, 500.0)
    assert len(gaps) == 1 and abs(gaps[0][0] - 0.998) < 1e-9 and abs(gaps[0][1] - 0.052) < 1e-9
    assert np.allclose(np.diff(tu), 0.002)


# --- harmonic analysis ----------------------------------------------------------------------------


def synthetic(seed=0, f0=11.0, drift=0.05, noise=5.0, duration=40.0):
    """Irregular logger-like samples (~1.7 ms, a 5-20 ms gap every ~40 samples) of a 3-harmonic
    signal whose frequency drifts linearly by `drift` Hz over the record."""
    rng = np.random.default_rng(seed)
    dt = rng.normal(1.7e-3, 5e-5, int(duration / 1.7e-3) + 1000)
    dt[::40] += rng.uniform(5e-3, 20e-3, dt[::40].size)
    t = np.cumsum(dt)
    t = t[t < duration]
    phase = 2 * np.pi * (f0 * t + 0.5 * drift * t**2 / duration)  # f = f0 + drift t / T
    amps, phis = [500.0, 90.0, 12.0], [0.3, -1.1, 2.0]
    terms = enumerate(zip(amps, phis, strict=True), 1)
    x = 20.0 + sum(a * np.cos(k * phase + p) for k, (a, p) in terms)
    return t, x + rng.normal(0, noise, t.size), amps, phis


def test_fit_sinusoids_exact():
    t = np.sort(np.random.default_rng(3).uniform(0, 2, 500))
    x = 1.5 + 3 * np.cos(2 * np.pi * 4 * t + 0.4) + 0.5 * np.cos(2 * np.pi * 8 * t - 1.0)
    c, c0, rms = fit_sinusoids(t, x, [4.0, 8.0])
    np.testing.assert_allclose(np.abs(c), [3, 0.5], rtol=1e-10)
    np.testing.assert_allclose(np.angle(c), [0.4, -1.0], rtol=1e-10)
    assert abs(c0 - 1.5) < 1e-10 and rms < 1e-10


def test_estimate_fundamental_with_gaps_and_noise():
    t, x, _, _ = synthetic(drift=0.0)
    # 11 Hz, 5 microstrain noise on 500: recovered to 1e-4 relative
    assert abs(estimate_fundamental(t, x, nominal_hz=10.0) - 11.0) < 1.1e-3


@pytest.mark.parametrize("jitter", [0.0, 2e-4])
def test_fundamental_of_an_exactly_periodic_signal_is_unbiased(jitter):
    """An 8 Hz signal with a strong 3w, 5 s windows, on uniform and on jittered logger times:
    the least-squares fundamental is 8 Hz to 1e-6 relative (the sum of squared coefficients,
    maximised before, was 5e-5 off and smeared the 3w of each window by several %), and the
    windowed 3w is the 300 written, to 0.1 %."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 20.0, 1 / 630.0)
    t = np.sort(t + rng.normal(0.0, jitter, t.size)) if jitter else t
    x = 1000 * np.sin(2 * np.pi * 8 * t) + 300 * np.sin(2 * np.pi * 24 * t + 1.0)
    f = estimate_fundamental(t[t < 5.0], x[t < 5.0], nominal_hz=8.0)
    assert abs(f / 8.0 - 1) < 1e-6, f
    h = windowed_harmonics(t, x, nominal_hz=8.0, window_s=5.0, all_windows=True)
    np.testing.assert_allclose(h.pp[:, 2], 600.0, rtol=1e-3)  # 2 x 300: peak-to-peak


def test_windowed_harmonics_recover_amplitudes():
    t, x, amps, _ = synthetic()
    h = windowed_harmonics(t, x, orders=(1, 2, 3), window_s=5.0, nominal_hz=10.0)
    assert len(h.frequency) == 7  # 7 whole 5 s windows from the first sample to 40 s
    # per-window frequency follows the drift (11.0 -> 11.05 Hz over 40 s) to 2e-4 relative
    expected_f = 11.0 + 0.05 * (h.window_start + 2.5) / 40.0
    np.testing.assert_allclose(h.frequency, expected_f, rtol=2e-4)
    # amplitudes: 2|c_n| within 1 % (order 1, 2) and 10 % (order 3, 12 on 5 noise)
    np.testing.assert_allclose(h.mean_pp[:2], 2 * np.array(amps[:2]), rtol=0.01)
    np.testing.assert_allclose(h.mean_pp[2], 2 * amps[2], rtol=0.10)
    assert np.all(h.std_pp < 0.05 * h.mean_pp)


def test_windowed_harmonics_phases_fixed_frequency():
    t, x, amps, phis = synthetic(drift=0.0, noise=1.0)
    h = windowed_harmonics(t, x, orders=(1, 2), window_s=5.0, frequency_hz=11.0)
    # phase of harmonic k in a window starting at a: phi_k + 2 pi k f a
    for w, a in enumerate(h.window_start):
        for j, k in enumerate((1, 2)):
            expected = np.angle(np.exp(1j * (phis[j] + 2 * np.pi * k * 11.0 * a)))
            assert abs(np.angle(np.exp(1j * (h.phase[w, j] - expected)))) < 5e-3


def test_sidebands_recovered():
    rng = np.random.default_rng(5)
    t = np.sort(rng.uniform(0, 30, 20000))
    ff, fr = 11.1, 3.0
    x = (400 * np.cos(2 * np.pi * ff * t) + 5 * np.cos(2 * np.pi * (ff - fr) * t + 0.2)
         + 3 * np.cos(2 * np.pi * (ff + fr) * t) + rng.normal(0, 2, t.size))
    sb = sidebands(t, x, ff, fr)
    np.testing.assert_allclose(sb["amplitude_mean"], [5, 400, 3], rtol=0.05)


def test_empty_window_is_an_error():
    t, x, _, _ = synthetic(duration=3.0)
    with pytest.raises(ValueError, match="no complete"):
        windowed_harmonics(t, x, window_s=5.0)


# --- the real record (004_...txt ch. 4; skipped without ../shared/data) -----------------------


@pytest.mark.skipif(not MOHREN.exists(), reason="../shared/data/mohren2015 not present")
def test_mohren_record():
    r = read_csv(MOHREN)
    assert any("A2 is constant" in n for n in r.notes)  # unused channel, README of the data
    gaps = r.gaps(4e-3)
    assert len(gaps) > 100  # the logger pauses to write its SD card
    e = r.strain("A0") * 1e6
    h = windowed_harmonics(r.t, e, orders=(1, 2, 3), window_s=5.0, start_s=14.0,
                           nominal_hz=10.0)
    # nominal 10 Hz, measured close to 11 Hz (data README; thesis ch. 4)
    assert 10.9 < h.mean_frequency < 11.3 and h.std_frequency < 0.1
    assert h.mean_pp[0] > 5 * h.mean_pp[1] > 5 * h.mean_pp[2]
    # sidebands of the 3 rev/s rotation at f_f +- 3 Hz: what this record shows is that they
    # are below 1 % of the carrier and not above the floor at neighbouring offsets (the thesis
    # finds no significant quarter-bridge change for constant Omega_X rotation, ch. 5.2)
    sb = sidebands(r.t, e, h.mean_frequency, 3.0, start_s=14.0)
    carrier = sb["amplitude_mean"][1]
    assert np.all(sb["amplitude_mean"][[0, 2]] < 0.01 * carrier)
    floor = [sidebands(r.t, e, h.mean_frequency, fm, start_s=14.0)["amplitude_mean"][[0, 2]]
             for fm in (2.0, 2.5, 3.5, 4.0)]
    assert np.all(sb["amplitude_mean"][[0, 2]] < 2 * np.max(floor))


# --- command line -----------------------------------------------------------------------------


def test_cli_harmonics_synthetic(tmp_path, capsys):
    import json

    from flapjax import cli

    t, x, amps, _ = synthetic(drift=0.0, noise=2.0)
    counts = Bridge().strain_to_counts(x * 1e-6)
    p = tmp_path / "rec.csv"
    p.write_text("micros,A0\n" + "".join(f"{int(round(ti * 1e6))},{c:.4f}\n"
                                        for ti, c in zip(t, counts, strict=True)))
    table = tmp_path / "table.csv"
    assert cli.main(["harmonics", str(p), "--channel", "A0", "--nominal-hz", "10", "--json",
                     "--append", str(table)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert abs(out["frequency_hz"] - 11.0) < 2e-3
    np.testing.assert_allclose(out["harmonics"]["1"]["pp"], 2 * amps[0], rtol=0.01)
    rows = table.read_text().splitlines()
    assert rows[0] == "frequency_hz,order,pp_microstrain,std_microstrain,gauge" and len(rows) == 4


@pytest.mark.parametrize("extra, match", [
    (["--channel", "B"], "unknown channel"),
    (["--channel", "A0", "--bridge", "diagonal"], "bridge"),
    (["--channel", "A0", "--window", "100"], "no complete"),
    (["--channel", "A0", "--orders", "1,x"], "--orders"),
    (["--channel", "A0", "--time-column", "t"], "no time column"),
])
def test_cli_harmonics_bad_input(tmp_path, capsys, extra, match):
    from flapjax import cli

    p = tmp_path / "rec.csv"
    p.write_text("micros,A0\n" + "".join(f"{1000 * i},{500 + (i % 7)}\n" for i in range(3000)))
    assert cli.main(["harmonics", str(p), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0]


def test_windowed_phases_with_drift_noise_and_gaps():
    t, x, amps, phis = synthetic(drift=0.05, noise=5.0)
    h = windowed_harmonics(t, x, orders=(1, 2), window_s=5.0, nominal_hz=10.0)
    for w, a in enumerate(h.window_start):
        m = a + 2.5  # window centre: phase(m) = 2 pi (f0 m + drift m^2 / (2 T))
        phase_m = 2 * np.pi * (11.0 * m + 0.5 * 0.05 * m**2 / 40.0)
        for j, k in enumerate((1, 2)):
            expected = k * phase_m + phis[j] - 2 * np.pi * k * h.frequency[w] * (m - a)
            err = np.angle(np.exp(1j * (h.phase[w, j] - expected)))
            # a constant-frequency fit to the chirp: the phase of harmonic k departs from a
            # straight line by at most pi k (drift/T) 2.5^2 = 0.0245 k rad within the window,
            # which bounds the error of the fitted centre phase (measured: up to 0.011 k)
            assert abs(err) < 0.0245 * k, (w, k, err)


@pytest.mark.skipif(not MOHREN.exists(), reason="../shared/data/mohren2015 not present")
def test_cli_harmonics_on_the_real_record(capsys):
    import json

    from flapjax import cli

    assert cli.main(["harmonics", str(MOHREN), "--channel", "A0", "--start", "14",
                     "--nominal-hz", "10", "--sidebands", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert 10.9 < out["frequency_hz"] < 11.3 and out["windows"] == 11
    sb = out["sidebands"]
    assert abs(sb["frequencies_hz"][0] - (out["frequency_hz"] - 3)) < 1e-9
    assert max(sb["pp"][0], sb["pp"][2]) < 0.01 * sb["pp"][1]
