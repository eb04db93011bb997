"""`flapjax calibrate MANIFEST.toml` (issue 13 item 5): manifest checks and the end-to-end run.

The end-to-end test writes raw logger records made by the model itself at a known C and zeta
(the acrylic plate of `004_...txt` with normal drag in air) at frequencies and amplitudes
other than the shared record's: jittered ~630 Hz time stamps with SD-card gaps, a start-up
ramp, a drifting baseline, noise, and 10-bit ADC counts through a quarter bridge; and a
ring-down record of the same plate. The shared record `../shared/data/mohren2015/` runs in the
same manifest as a held-out record (analysed, its start-up window rejected, compared with
the fitted model, not fitted: the model's first mode is 13.1 Hz where the plate's release
test measured 22.5 Hz, so its harmonics cannot be matched by C and zeta; see the note).
"""

import json
import math
import os
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax import cli
from flapjax.config import build_model, load_config, to_toml
from flapjax.data import Bridge
from flapjax.manifest import load_manifest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data" / "mohren2015" / "fd_flapping_qb_xrot3_flap10.CSV"
TRUE_C, TRUE_ZETA = 2.0, 0.03
BRIDGE = Bridge(bridge="quarter", gain=100.0)  # 19.6 microstrain per count: no clipping


def _config():
    cfg = load_config("mohren2015-beam")
    cfg["aero"] = {"model": "normal-drag", "C": 3.0, "density": 1.22, "coupling": "two-way",
                   "linearised": True}
    cfg["modes"].pop("mass_proportional_damping", None)
    cfg["modes"]["damping_ratio"] = [0.01] * cfg["modes"]["count"]
    return cfg


def _times(rng, duration, rate=630.0):
    """Logger time stamps [s]: jittered steps and an SD-card gap of 6-10 ms every ~40 samples."""
    n = int(duration * rate * 1.1)
    dt = rng.normal(1 / rate, 0.05 / rate, n)
    dt[rng.integers(0, n, n // 40)] += rng.uniform(6e-3, 10e-3, n // 40)
    t = np.cumsum(dt)
    return t[t < duration]


def _write_counts(path, t, strain_micro, rng):
    counts = np.round(BRIDGE.strain_to_counts(strain_micro * 1e-6) + rng.normal(0, 0.3, t.size))
    assert counts.min() > 0 and counts.max() < 1023  # the generator itself does not clip
    path.write_text("micros,A0\n" + "".join(f"{int(round(ti * 1e6)) + 161024},{int(c)}\n"
                                            for ti, c in zip(t, counts, strict=True)))


def _flapping_record(path, truth, f, amp_deg, rng, duration=14.0):
    """The model's periodic 'left' strain at (f, amplitude), as a Fourier series on the logger
    times, ramped up over the first 2 s (start-up), plus drift and noise."""
    m = eqx.tree_at(lambda m: (m.kinematics.frequency, m.kinematics.amplitude), truth,
                    (jnp.asarray(f), jnp.asarray(math.radians(amp_deg))))
    x = np.asarray(fj.steady_state(m).output("left"))
    c = np.fft.rfft(x) / x.size
    t = _times(rng, duration)
    k = np.arange(1, x.size // 2)
    phase = 2 * np.pi * f * (t[:, None] + 0.013) * k[None, :]
    wave = c[0].real + 2 * np.sum(c[k].real * np.cos(phase) - c[k].imag * np.sin(phase), axis=1)
    ramp = np.clip(t / 2.0, 0, 1) ** 2
    drift = 40.0 * t / duration + 15.0 * np.sin(2 * np.pi * t / 9.0)
    _write_counts(path, t, ramp * wave + drift + rng.normal(0, 12.0, t.size), rng)
    return t


def _ringdown_record(path, fn, zeta, rng):
    t = _times(rng, 4.0)
    wn = 2 * np.pi * fn
    s = np.where(t > 0.3, 1500 * np.exp(-zeta * wn * (t - 0.3))
                 * np.cos(wn * np.sqrt(1 - zeta**2) * (t - 0.3)), 0.0)
    _write_counts(path, t, s + 10.0 * t + rng.normal(0, 8.0, t.size), rng)


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    """A bench folder: wing.toml, three synthetic flapping records, one ring-down record."""
    d = tmp_path_factory.mktemp("bench")
    cfg = _config()
    (d / "wing.toml").write_text(to_toml(cfg))
    model = build_model(cfg)
    truth = eqx.tree_at(lambda m: (m.aero.C, m.modes.damping_ratio), model,
                        (jnp.asarray(TRUE_C), jnp.full(model.modes.damping_ratio.shape,
                                                       TRUE_ZETA)))
    rng = np.random.default_rng(5)
    runs = [(8.0, 12.0), (10.0, 10.0), (12.0, 6.0)]
    for f, a in runs:
        _flapping_record(d / f"run_{f:g}hz_{a:g}deg.csv", truth, f, a, rng)
    fn = float(model.modes.natural_frequency[0]) / (2 * np.pi)
    _ringdown_record(d / "decay.csv", fn, TRUE_ZETA, rng)
    return d, runs


def _manifest(d, runs, shared=True, extra=""):
    lines = ['model = "wing.toml"', "steps = 40", "orders = [1, 3]", "",
             "[params]", '"aero.C" = [0.2, 20.0]', '"modes.damping_ratio" = [1e-3, 0.3]', "",
             "[defaults]", 'channel = "A0"', 'gauge = "left"', "window_s = 2.0",
             "bridge = { bridge = \"quarter\", gain = 100.0 }", ""]
    for f, a in runs:
        lines += ["[[records]]", f'file = "run_{f:g}hz_{a:g}deg.csv"', f"frequency_hz = {f}",
                  f"amplitude_deg = {a}", ""]
    lines += ["[[records]]", 'kind = "ringdown"', 'file = "decay.csv"', ""]
    if shared:
        lines += ["[[records]]", f'file = "{SHARED}"', 'name = "mohren2015_xrot3"',
                  "frequency_hz = 10.0", "amplitude_deg = 15.0", "rotation_hz = 3.0",
                  "window_s = 5.0", "bridge = { bridge = \"quarter\", gain = 1000.0 }",
                  "holdout = true", ""]
    p = d / "bench.toml"
    p.write_text("\n".join(lines) + extra)
    return p


@pytest.mark.slow
def test_calibrate_end_to_end_recovers_known_C_and_zeta(bench, capsys):
    if not SHARED.exists():
        pytest.skip("shared record ../shared/data/mohren2015/ absent")
    d, runs = bench
    man = _manifest(d, runs)
    out = d / "out"
    code = cli.main(["calibrate", str(man), "--out", str(out), "--json"])
    cap = capsys.readouterr()
    res = json.loads(cap.out)
    assert code == 0, cap.err
    assert "flapjax calibrate: [1/5]" in cap.err and "fitting aero.C" in cap.err  # progress
    # known truth within the reported uncertainty (3 standard errors), errors meaningful
    for name, true in (("aero.C", TRUE_C), ("modes.damping_ratio", TRUE_ZETA)):
        est, se = res["params"][name], res["stderr"][name]
        assert abs(est - true) < 3 * se, (name, est, se)
        assert se < 0.2 * true, (name, se)
    assert res["converged"] is True
    # rows: 3 records x (1w, 3w) fitted + the ring-down's damping ratio
    assert len([r for r in res["rows"] if "order" in r]) == 6
    (obs,) = [r for r in res["rows"] if r.get("observation")]
    assert obs["observation"] == "modes.damping_ratio"
    assert abs(obs["measured"] / TRUE_ZETA - 1) < 0.15
    # every synthetic record lost its start-up window; the shared one too
    recs = {r["name"]: r for r in res["records"]}
    for f, a in runs:
        rej = recs[f"run_{f:g}hz_{a:g}deg"]["rejected_windows"]
        assert rej and rej[0]["start_s"] == 0.0 and "start-up" in rej[0]["reason"]
    shared = recs["mohren2015_xrot3"]
    assert shared["holdout"] and "start-up" in shared["rejected_windows"][0]["reason"]
    assert abs(shared["frequency_hz"] - 11.12) < 0.05
    held = res["holdout_rows"]
    assert len(held) == 2 and all(r["predicted_pp"] > 0 for r in held)
    assert any("rig rotation 3 Hz" in w for w in res["warnings"])
    # files: the table (the flapjax fit format), the fit, a figure per record and harmonic
    table = (out / "harmonics.csv").read_text().splitlines()
    assert table[0].startswith("frequency_hz,order,pp_microstrain,std_microstrain,gauge")
    assert len(table) == 1 + 8
    assert json.loads((out / "fit.json").read_text())["params"] == res["params"]
    for name in [f"run_{f:g}hz_{a:g}deg" for f, a in runs] + ["mohren2015_xrot3"]:
        for k in (1, 3):
            assert (out / "figures" / f"{name}_{k}w.png").stat().st_size > 1000
    assert (out / "figures" / "decay_ringdown.png").stat().st_size > 1000
    assert (out / "fit.png").stat().st_size > 1000


def _bad(tmp_path, capsys, text, files=()):
    for f in files:
        (tmp_path / f).write_text("micros,A0\n0,1\n1,2\n")
    p = tmp_path / "m.toml"
    p.write_text(text)
    assert cli.main(["calibrate", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


GOOD_RECORD = '[[records]]\nfile = "r.csv"\nchannel = "A0"\nfrequency_hz = 10.0\n' \
              'amplitude_deg = 15.0\n'


@pytest.mark.parametrize("text, match", [
    ('steps = 3\n' + GOOD_RECORD, "model: missing"),
    ('model = "schwab2019-air"\nbogus = 1\n' + GOOD_RECORD, "bogus: unknown key"),
    ('model = "schwab2019-air"\n', "records: missing"),
    ('model = "nowing"\n' + GOOD_RECORD, "model:"),
    ('model = "schwab2019-air"\n[params]\n"aero.C" = [1]\n' + GOOD_RECORD,
     "params.aero.C: must be [LOWER, UPPER]"),
    ('model = "schwab2019-air"\n' + GOOD_RECORD.replace('frequency_hz = 10.0\n', ''),
     "records[0].frequency_hz: missing"),
    ('model = "schwab2019-air"\n' + GOOD_RECORD.replace('10.0', '-1.0'),
     "records[0].frequency_hz: must be a positive number"),
    ('model = "schwab2019-air"\n' + GOOD_RECORD + 'units = "volts"\n',
     "records[0].units: must be one of counts, microstrain"),
    ('model = "schwab2019-air"\n' + GOOD_RECORD + 'bridge = { bridge = "third" }\n',
     "records[0].bridge.bridge: must be one of quarter, half, full"),
    ('model = "schwab2019-air"\n' + GOOD_RECORD + 'bridge = { gain = -5.0 }\n',
     "records[0].bridge: gain must be positive"),
    ('model = "schwab2019-air"\n' + GOOD_RECORD + 'colour = "red"\n',
     "records[0].colour: unknown key"),
    ('model = "schwab2019-air"\n' + GOOD_RECORD.replace('file = "r.csv"\n', ''),
     "records[0].file: missing"),
    ('model = "schwab2019-air"\n[[records]]\nkind = "ringdown"\n', "records[0].file: missing"),
    ('model = "schwab2019-air"\n' + GOOD_RECORD + 'holdout = true\n', "no flapping record"),
    ('model = "schwab2019-air"\nsteps = 1.5\n' + GOOD_RECORD, "steps: must be a non-negative"),
    ('model = "schwab2019-air"\n' + GOOD_RECORD + 'start_s = 5.0\nstop_s = 2.0\n',
     "records[0].stop_s: must be after start_s"),
    ('model = "schwab2019-air"\n[defaults]\nfile = "x"\n' + GOOD_RECORD,
     "defaults.file: unknown key"),
    ('model = "schwab2019-air"\nsteps = \n', "invalid TOML"),
])
def test_bad_manifests_get_one_line_errors_naming_the_key(tmp_path, capsys, text, match):
    err = _bad(tmp_path, capsys, text, files=["r.csv"])
    assert match in err and str(tmp_path / "m.toml") in err, err
    assert len(err) < 600  # the preset list of an unknown model is the longest


def test_manifest_file_checks(tmp_path, capsys):
    p = tmp_path / "fifo.toml"
    os.mkfifo(p)  # refused before opening (opening a FIFO blocks)
    assert cli.main(["calibrate", str(p)]) == 2
    assert "FIFO" in capsys.readouterr().err
    b = tmp_path / "bin.toml"
    b.write_bytes(b"model = \x00\x01")
    assert cli.main(["calibrate", str(b)]) == 2
    assert "binary" in capsys.readouterr().err


@pytest.mark.slow
def test_manifest_model_checks(tmp_path, capsys):
    """An unknown gauge and a fitted name the model lacks: refused before any analysis
    (builds the model: ~7 s)."""
    (tmp_path / "r.csv").write_text("micros,A0\n0,1\n1,2\n")
    m = tmp_path / "m.toml"
    m.write_text('model = "schwab2019-air"\n' + GOOD_RECORD + 'gauge = "tip"\n')
    assert cli.main(["calibrate", str(m), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "records[0].gauge" in err and "'tip' is not a gauge" in err
    m.write_text('model = "schwab2019-air"\n[params]\n"aero.nope" = []\n' + GOOD_RECORD)
    assert cli.main(["calibrate", str(m), "--out", str(tmp_path / "o")]) == 2
    assert "params.aero.nope" in capsys.readouterr().err
    man = load_manifest(tmp_path / "m.toml")
    assert man.params == ["aero.nope"] and man.records[0].options["channel"] == "A0"


def test_manifest_defaults_and_overrides(tmp_path):
    (tmp_path / "r.csv").write_text("micros,A0\n0,1\n1,2\n")
    m = tmp_path / "m.toml"
    m.write_text('model = "schwab2019-air"\n[defaults]\nchannel = "A1"\nwindow_s = 2.5\n'
                 'bridge = { bridge = "half", gain = 500.0 }\n' + GOOD_RECORD
                 + 'bridge = { gain = 250.0 }\n[[records]]\nkind = "ringdown"\n'
                 'natural_frequency_hz = 22.5\ndamping_ratio = 0.02\n')
    man = load_manifest(m)
    flap, ring = man.records
    assert flap.options["channel"] == "A0" and flap.options["window_s"] == 2.5
    assert flap.options["bridge"] == Bridge(bridge="half", gain=250.0)
    assert flap.file == tmp_path / "r.csv" and flap.name == "r"
    assert ring.kind == "ringdown" and ring.file is None and ring.name == "ringdown1"
    assert man.params == ["aero.C", "modes.damping_ratio"] and man.orders == (1, 3)
