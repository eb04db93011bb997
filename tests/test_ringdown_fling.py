"""Every decay of a fling test (issue 13 item 1), on the synthetic records of `fling.py`."""

import json

import numpy as np
import pytest
from fling import FN, ZETA0, ZETA1, envelope, fling_record, write_csv
from scipy.optimize import minimize_scalar

from flapjax import cli
from flapjax.data import Bridge
from flapjax.ringdown import fit_decays, fit_ringdown, gate

WN = 2 * np.pi * FN


def record(seed):
    t, counts, truth = fling_record(seed)
    x = Bridge().counts_to_strain(counts) * 1e6
    return t, counts, x, truth


def true_zeta(t, d, tr):
    """The damping ratio a linear-envelope fit of the segment [d.start, d.stop] should give,
    from the generator's envelope alone: the least-squares fit of A exp(-zeta omega_n t) to
    the true envelope a(t) on the segment's samples (A solved linearly for each zeta; a 1-D
    bounded search for zeta). With amplitude-dependent damping this is the segment's
    effective zeta; zeta(a) itself is checked through the damping-vs-amplitude fit."""
    ts = t[(t >= d.start) & (t <= d.stop)] - tr["release_s"]
    a = envelope(ts, tr["amplitude"])

    def cost(z):
        e = np.exp(-z * WN * (ts - ts[0]))
        return np.sum((a - (np.sum(a * e) / np.sum(e * e)) * e) ** 2)

    return minimize_scalar(cost, bounds=(1e-4, 0.3), method="bounded",
                           options={"xatol": 1e-8}).x


def match(decays, truth):
    """{true index: decay} for the accepted decays lying inside one true decay (from its
    release to the next contact); and the accepted decays lying in none."""
    found, stray = {}, []
    for d in decays:
        if not d.accepted:
            continue
        hit = [i for i, tr in enumerate(truth)
               if tr["release_s"] - 0.02 <= d.start and d.stop <= tr["end_s"] + 0.02]
        if hit:
            found.setdefault(hit[0], d)
        else:
            stray.append(d)
    return found, stray


def check_record(seed):
    t, counts, x, truth = record(seed)
    clipped = (counts <= 0) | (counts >= 1023)
    an = fit_decays(t, x, clipped=clipped)
    found, stray = match(an.decays, truth)
    # no accepted decay spans two flings or lies in a contact: every one is inside a true decay
    assert not stray, [(d.start, d.stop) for d in stray]
    # no failed fit is a result: every accepted decay is right to 1 % (f_n) and 15 % (zeta;
    # measured over seeds 0-8: at most 0.14 % and 4.3 %)
    zt = {i: true_zeta(t, d, truth[i]) for i, d in found.items()}
    for i, d in found.items():
        assert abs(d.natural_frequency_hz / FN - 1) < 0.01, (i, d)
        assert abs(d.damping_ratio / zt[i] - 1) < 0.15, (i, d.damping_ratio, zt[i])
    return an, found, zt, truth


def test_generator_has_every_feature():
    t, counts, x, truth = record(0)
    dt = np.diff(t)
    assert 600 < 1 / np.median(dt) < 660 and np.std(dt[dt < 2 / 630]) > 0  # ~630 Hz, jitter
    assert np.sum(dt > 5e-3) > 100 and dt.max() > 0.05  # short and long gaps
    assert np.all(counts == np.round(counts)) and counts.min() == 0 and counts.max() == 1023
    assert len(truth) >= 18
    lengths = [tr["end_s"] - tr["release_s"] for tr in truth[:-1]]
    assert min(lengths) > 0.9 and max(lengths) < 4.7  # decays of 1-4 s
    # overlap: most decays still ring (above 3x the 1 microstrain noise) at the next contact
    ringing = [envelope(tr["end_s"] - tr["release_s"], tr["amplitude"]) for tr in truth[:-1]]
    assert np.mean(np.array(ringing) > 3.0) > 0.5
    # amplitude-dependent damping: zeta(a) from 0.01 (small) to 0.04 (1200 microstrain)
    assert ZETA0 + ZETA1 * max(tr["amplitude"] for tr in truth) > 0.035


def test_every_decay_of_a_fling_test():
    an, found, zt, truth = check_record(0)
    # >= 90 % of the decays found
    assert len(found) >= 0.9 * len(truth), (len(found), len(truth))
    fn = np.median([d.natural_frequency_hz for d in found.values()])
    z = np.median([d.damping_ratio for d in found.values()])
    assert abs(fn / FN - 1) < 0.005
    # acceptance: 10 %; measured over seeds 0-8: at most 0.3 %
    assert abs(z / np.median(list(zt.values())) - 1) < 0.03
    # the summary is over the accepted decays
    assert an.summary["n"] == len(an.accepted) >= len(found)
    assert an.summary["damping_ratio"]["median"] == pytest.approx(
        np.median([d.damping_ratio for d in an.accepted]))
    # damping against amplitude: the generator's zeta(a) = zeta0 + zeta1 a
    fit = an.damping_fit
    assert abs(fit["zeta0"] / ZETA0 - 1) < 0.2 and abs(fit["zeta1"] / ZETA1 - 1) < 0.25, fit
    assert fit["beta"] == pytest.approx(fit["zeta1"] * 2 * np.pi * fn, rel=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5, 6, 7, 8])
def test_every_decay_more_records(seed):
    an, found, zt, truth = check_record(seed)
    assert len(found) >= 0.9 * len(truth)
    assert abs(np.median([d.natural_frequency_hz for d in found.values()]) / FN - 1) < 0.005
    z = np.median([d.damping_ratio for d in found.values()])
    assert abs(z / np.median(list(zt.values())) - 1) < 0.03  # acceptance: 10 %


def test_rejected_fits_carry_a_reason():
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 2, 1200))
    # noise only, and a steady (undamped) sinusoid: neither is a decay
    noise = fit_ringdown(t, rng.normal(0, 1, t.size), frequency_hz=FN)
    assert not noise.accepted and noise.reason and gate(noise) == noise.reason
    steady = fit_ringdown(t, 100 * np.cos(WN * t) + rng.normal(0, 1, t.size))
    assert not steady.accepted and "zeta" in steady.reason
    d = steady.as_dict()
    assert d["accepted"] is False and d["reason"] == steady.reason


@pytest.mark.slow
def test_cli_fling_test_plot(tmp_path, capsys):
    t, counts, _, truth = record(1)
    p = write_csv(tmp_path / "fling.csv", t, counts)
    png = tmp_path / "decays.png"
    assert cli.main(["ringdown", str(p), "--channel", "A0", "--plot", str(png)]) == 0
    assert png.stat().st_size > 10_000
    text = capsys.readouterr().out
    assert "decays accepted" in text and "damping vs amplitude" in text


def test_cli_fling_test_json(tmp_path, capsys):
    t, counts, _, truth = record(0)
    p = write_csv(tmp_path / "fling.csv", t, counts)
    assert cli.main(["ringdown", str(p), "--channel", "A0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    decays = out["decays"]
    assert len([d for d in decays if d["accepted"]]) >= 0.9 * len(truth)
    for d in decays:
        assert {"start_s", "stop_s", "natural_frequency_hz", "damping_ratio", "accepted",
                "reason"} <= set(d)
        assert d["accepted"] == (d["reason"] == "")
    assert out["summary"]["n"] == sum(d["accepted"] for d in decays)
    assert abs(out["natural_frequency_hz"] / FN - 1) < 0.005
    assert out["damping_vs_amplitude"]["zeta0"] > 0
    # a user-given window on one decay: a result; on the hand contact: exit 1 with the reason
    tr = truth[3]
    assert cli.main(["ringdown", str(p), "--channel", "A0", "--start",
                     f"{tr['release_s'] + 0.1:.3f}", "--stop", f"{tr['release_s'] + 1.2:.3f}",
                     "--json"]) == 0
    one = json.loads(capsys.readouterr().out)
    assert one["accepted"] and abs(one["natural_frequency_hz"] / FN - 1) < 0.005
    c = tr["release_s"] - 0.1  # inside the hold
    assert cli.main(["ringdown", str(p), "--channel", "A0", "--start", f"{c - 0.05:.3f}",
                     "--stop", f"{c + 0.05:.3f}", "--json"]) == 1
    cap = capsys.readouterr()
    assert cap.out == "" and "not a result" in cap.err and len(cap.err.splitlines()) == 1


@pytest.mark.slow
def test_long_fling_record_in_10_s():
    import time

    # 1.3 M rows: a 2500 s fling test with 700 decays
    t, counts, truth = fling_record(11, duration=2500.0, n_flings=700)
    assert t.size > 1.25e6
    x = Bridge().counts_to_strain(counts) * 1e6
    c0 = time.process_time()
    an = fit_decays(t, x, clipped=(counts <= 0) | (counts >= 1023))
    # CPU time (the machine may be shared): measured 3.7 s on one core
    assert time.process_time() - c0 < 10.0
    found, stray = match(an.decays, truth)
    assert len(found) >= 0.9 * len(truth) and not stray


@pytest.mark.slow
def test_quadratic_damping_per_decay():
    # --quadratic: each decay fitted with the envelope of da/dt = -zeta0 wn a - beta a^2, the
    # generator's own law: zeta0 and beta = zeta1 wn come back (measured: 0.02 % and 0.1 %)
    t, counts, x, truth = record(0)
    an = fit_decays(t, x, clipped=(counts <= 0) | (counts >= 1023), quadratic=True)
    acc = an.accepted
    assert len(acc) >= 0.9 * len(truth)
    assert abs(np.median([d.damping_ratio for d in acc]) / ZETA0 - 1) < 0.03
    assert abs(np.median([d.beta for d in acc]) / (ZETA1 * WN) - 1) < 0.05
