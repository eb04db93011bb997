import json
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from conftest import ROOT

import flapjax as fj
from flapjax import cli
from flapjax.config import apply_set, build_model, load_config, to_toml

EXAMPLE = ROOT / "examples" / "paper_wing.toml"


def test_example_equals_preset(air2):
    model = build_model(load_config(EXAMPLE))
    a = fj.steady_state(model).harmonics("gauge", (1, 3))
    b = fj.steady_state(air2).harmonics("gauge", (1, 3))
    np.testing.assert_allclose(a, b, rtol=1e-14)


def test_set_paths():
    cfg = load_config("schwab2019-air")
    cfg = apply_set(cfg, "aero.C=2.5")
    cfg = apply_set(cfg, "aero.coupling=one-way")
    cfg = apply_set(cfg, "kinematics.frequency_hz=12")
    cfg = apply_set(cfg, "modes.damping_ratio=0.01")
    cfg = apply_set(cfg, "gauges.gauge.y=3e-3")
    m = build_model(cfg)
    assert float(m.aero.C) == 2.5 and m.aero.coupling == "one-way"
    assert float(m.kinematics.frequency) == 12.0
    np.testing.assert_allclose(m.modes.damping_ratio, [0.01])


def test_toml_round_trip(tmp_path):
    cfg = load_config("schwab2019-vacuum")
    p = tmp_path / "c.toml"
    p.write_text(to_toml(cfg))
    assert tomllib.loads(p.read_text()) == cfg


BAD = [
    (["--set", "wing.spam=1"], "wing.spam"),
    (["--set", "aero.C=-1"], "aero.C"),
    (["--set", "aero.C=\"x\""], "aero.C"),
    (["--set", "wing.span=0"], "wing.span"),
    (["--set", "wing.thickness=-1e-3"], "wing.thickness"),
    (["--set", "modes.damping_ratio=-0.01"], "modes.damping_ratio"),
    (["--set", "gauges.gauge.y=0.049"], "off the wing"),
    (["--set", "aero.coupling=three-way"], "aero.coupling"),
    (["--set", "kinematics.frequency_hz=0"], "kinematics.frequency_hz"),
    (["--set", "modes.count=1.5"], "modes.count"),
]


@pytest.mark.parametrize("extra, key", BAD)
def test_bad_input_one_line_exit_2(extra, key, capsys):
    code = cli.main(["steady", "schwab2019-air", *extra])
    err = capsys.readouterr()
    assert code == 2
    lines = err.err.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and lines[0].startswith("flapjax: error:")
    assert err.out == ""


def test_bad_toml_file(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text(EXAMPLE.read_text().replace("[aero]", "[aero]\nfoo = 1"))
    assert cli.main(["steady", str(p)]) == 2
    assert "aero.foo" in capsys.readouterr().err
    assert cli.main(["steady", str(tmp_path / "missing.toml")]) == 2


def test_steady_json(capsys):
    assert cli.main(["steady", "schwab2019-air", "--json", "--set", "aero.coupling=one-way"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frequency_hz"] == 10.0 and out["stable"] is True
    assert set(out["harmonics"]["gauge"]) == {str(k) for k in range(1, 8)}
    assert 0 < out["floquet_max_abs"] < 1
    ref = fj.steady_state(fj.presets.schwab2019("air", "one-way")).harmonics("gauge", (1, 3))
    np.testing.assert_allclose([out["harmonics"]["gauge"]["1"], out["harmonics"]["gauge"]["3"]],
                               ref, rtol=1e-12)


def test_steady_unstable_exit_1(capsys):
    code = cli.main(["steady", "schwab2019-vacuum", "--json",
                     "--set", "kinematics.frequency_hz=28.4",
                     "--set", "kinematics.amplitude_deg=30",
                     "--set", "modes.damping_ratio=0.001"])
    cap = capsys.readouterr()
    assert code == 1 and json.loads(cap.out)["stable"] is False and "unstable" in cap.err


def test_subprocess_exit_status_and_no_traceback():
    r = subprocess.run([sys.executable, "-m", "flapjax", "steady", "schwab2019-air", "--set",
                        "wing.mass=-1"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == "flapjax: error: wing.mass must be positive, got -1"


def test_demo_writes_results(tmp_path, capsys):
    out = tmp_path / "demo"
    assert cli.main(["demo", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Table 3" in text
    names = sorted(p.name for p in out.iterdir())
    assert names == ["fig7_vacuum.png", "fig8_air.png", "fig9_wingbeat.png", "results.csv"]
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 102 and rows[0].startswith("frequency_hz,vacuum_1w")
    data = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)
    ref = fj.steady_state(fj.presets.schwab2019("air")).harmonics("gauge", (1, 3))
    np.testing.assert_allclose(data[50, 5:7], ref, rtol=1e-5)  # 10 Hz row, air two-way


def test_demo_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "x"
    f.write_text("keep")
    assert cli.main(["demo", "--out", str(f)]) == 2
    assert f.read_text() == "keep"


def test_more_bad_inputs(tmp_path, capsys):
    for extra, key in [(["--set", "gauges.gauge.name=tip"], "reserved"),
                       (["--set", "solver.steps_per_period=8"], "steps_per_period"),
                       (["--set", "modes.quadrature_points=-1"], "quadrature_points")]:
        assert cli.main(["steady", "schwab2019-air", *extra]) == 2
        assert key in capsys.readouterr().err
    p = tmp_path / "latin1.toml"
    p.write_bytes(b"[wing]\nspan = 0.05 # \xe9\n")
    assert cli.main(["steady", str(p)]) == 2
    assert "UTF-8" in capsys.readouterr().err
    p = tmp_path / "flat.toml"
    p.write_text(EXAMPLE.read_text().replace("[kinematics]\n", "kinematics = 5\n[k2]\n", 1))
    assert cli.main(["steady", str(p), "--set", "kinematics.frequency_hz=3"]) == 2
    assert capsys.readouterr().err.startswith("flapjax: error:")
