"""Fit diagnostics (issue 13 item 3): converged, warnings, correlation, rows; table reading.

The diagnostic rules are checked on hand-made Jacobians and residuals (no solve), the real
fits of the issue's cases run in the slow set.
"""

import json
import math
import os
from types import SimpleNamespace

import numpy as np
import pytest

from flapjax import cli
from flapjax.calibration import DIAGNOSTICS, _diagnose, _params, read_table
from flapjax.errors import InputError


def _problem(model, names, bounds=None, rows=10, has_std=True):
    return SimpleNamespace(spec=_params(model, names, bounds), n_rows=rows, has_std=has_std,
                           custom_loss=None)


def _J(rows, cols, rng, corr=0.0):
    """A Jacobian whose two columns have correlation `corr` of their estimates."""
    A = rng.normal(size=(rows, cols))
    Q, _ = np.linalg.qr(A)
    if cols == 2 and corr:
        # J^T J = C^{-1} with C = [[1, c], [c, 1]]: the estimates correlate by c
        C = np.array([[1.0, corr], [corr, 1.0]])
        return Q @ np.linalg.cholesky(np.linalg.inv(C)).T
    return Q


def test_lower_bound_hit_of_a_log_parameter(air2):
    """zeta ran from 0.01 to 1e-106 (the issue's fit): sits at its bound 0, warning."""
    prob = _problem(air2, ["aero.C", "modes.damping_ratio"])
    u0 = np.array([math.log(3.0), math.log(0.01)])
    u = np.array([math.log(2.0), math.log(1e-106)])
    rng = np.random.default_rng(0)
    J, r = _J(10, 2, rng), rng.normal(size=10)
    r -= J @ np.linalg.lstsq(J, r, rcond=None)[0]  # stationary: r orthogonal to range(J)
    d = _diagnose(prob, u, u0, r, J, np.eye(2), 0.5 * r @ r, 8)
    assert d["at_bound"] == {"modes.damping_ratio": "lower bound 0"}
    assert d["optimality"] < 1e-20
    assert len(d["warnings"]) == 1 and "modes.damping_ratio" in d["warnings"][0]
    assert "lower bound 0" in d["warnings"][0]


def test_bounds_of_a_logistic_parameter(air2):
    prob = _problem(air2, ["aero.C"], {"aero.C": (2.5, 4.0)}, has_std=False)
    J, r = np.ones((10, 1)), np.zeros(10)
    for u, where in ((-20.0, "lower bound 2.5"), (20.0, "upper bound 4"), (0.0, None)):
        d = _diagnose(prob, np.array([u]), np.array([0.0]), r, J, np.eye(1), 0.0, 9)
        assert d["at_bound"] == ({} if where is None else {"aero.C": where})
        assert any(where in w for w in d["warnings"]) if where else not d["warnings"]


def test_zero_degrees_of_freedom_warning(air2):
    prob = _problem(air2, ["aero.C", "modes.damping_ratio"], rows=2)
    J = np.array([[1.0, 0.2], [0.1, 1.0]])
    d = _diagnose(prob, np.zeros(2), np.zeros(2), np.zeros(2), J, np.eye(2), 0.0, 0)
    (w,) = d["warnings"]
    assert "no residual degrees of freedom: 2 rows for 2 fitted parameters" in w
    assert "standard errors are null" in w


def test_a_parameter_without_effect_is_not_fitted(air2):
    """A zero Jacobian column (aero.C of a wing in vacuum) is named, whatever the optimality;
    a small but nonzero column is not."""
    prob = _problem(air2, ["aero.C", "modes.damping_ratio"])
    J = np.array([[0.0, 1.0], [0.0, 2.0], [0.0, -1.0], [0.0, 0.5]])
    d = _diagnose(prob, np.zeros(2), np.zeros(2), np.zeros(4), J, None, 0.0, 2)
    assert d["insensitive"] == ["aero.C"]
    assert any("aero.C does not change the predictions" in w for w in d["warnings"])
    J[:, 0] = 1e-6
    d = _diagnose(prob, np.zeros(2), np.zeros(2), np.zeros(4), J, None, 0.0, 2)
    assert d["insensitive"] == []


def test_correlation_condition_and_chi2(air2):
    prob = _problem(air2, ["aero.C", "modes.damping_ratio"], rows=40)
    rng = np.random.default_rng(1)
    J = _J(40, 2, rng, corr=0.99)
    cov = np.linalg.inv(J.T @ J)
    # chi^2 = dof: no chi^2 warning; |r| = 0.99 > 0.95: correlation warning
    r = rng.normal(size=40)
    r -= J @ np.linalg.lstsq(J, r, rcond=None)[0]
    r *= math.sqrt(38 / (r @ r))
    d = _diagnose(prob, np.zeros(2), np.zeros(2), r, J, cov, 19.0, 38)
    np.testing.assert_allclose(d["correlation"][0, 1], 0.99, rtol=1e-9)
    # condition number of [[1, c], [c, 1]]: (1 + c) / (1 - c)
    np.testing.assert_allclose(d["condition"], 1.99 / 0.01, rtol=1e-6)
    assert [w for w in d["warnings"] if "correlation" in w]
    assert not [w for w in d["warnings"] if "chi^2" in w]
    # chi^2/dof = 3 with 38 dof: far outside the 99 % range [0.56, 1.62]
    d = _diagnose(prob, np.zeros(2), np.zeros(2), r * math.sqrt(3), J, cov, 57.0, 38)
    (w,) = [w for w in d["warnings"] if "chi^2" in w]
    assert "chi^2/dof = 3" in w and "underestimates" in w
    # no std given: chi^2 says nothing (the errors are scaled by it)
    prob.has_std = False
    d = _diagnose(prob, np.zeros(2), np.zeros(2), r * 3, J, cov, 171.0, 38)
    assert not [w for w in d["warnings"] if "chi^2" in w]


def test_thresholds_are_named():
    assert DIAGNOSTICS["correlation"] == 0.95 and DIAGNOSTICS["optimality"] > 0


# --- reading fit tables: not regular, binary, not UTF-8, long lines --------------------------


def _one_line_error(capsys, argv):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("kind", ["fifo", "folder", "binary", "latin1"])
def test_fit_table_that_is_not_a_text_file(tmp_path, capsys, kind):
    p = tmp_path / "table.csv"
    if kind == "fifo":
        os.mkfifo(p)  # opening it would block: refused before opening
    elif kind == "folder":
        p.mkdir()
    elif kind == "binary":
        p.write_bytes(b"frequency_hz,order,pp_microstrain\n\x00\x01\x02" * 100)
    else:
        p.write_bytes("frequency_hz,order,pp_microstrain\n10,1,3\xb5\n".encode("latin-1"))
    err = _one_line_error(capsys, ["fit", "schwab2019-air", "--data", str(p)])
    assert str(p) in err
    assert {"fifo": "a FIFO", "folder": "a folder", "binary": "binary",
            "latin1": "not UTF-8"}[kind] in err
    assert len(err) < 200


def test_fit_table_errors_quote_a_short_excerpt(tmp_path, capsys):
    p = tmp_path / "t.csv"
    p.write_text("frequency_hz,order,pp_microstrain\n10,1," + "x" * 5000 + "\n")
    err = _one_line_error(capsys, ["fit", "schwab2019-air", "--data", str(p)])
    assert "pp_microstrain is not a number" in err and len(err) < 200
    p.write_text("frequency_hz,order,pp_microstrain\n10,1,3," + "y" * 5000 + "\n")
    err = _one_line_error(capsys, ["fit", "schwab2019-air", "--data", str(p)])
    assert "4 fields, expected 3" in err and len(err) < 200
    with pytest.raises(InputError, match="No such file"):
        read_table(tmp_path / "missing.csv")


def test_fit_posterior_flags_are_checked(tmp_path, capsys):
    p = tmp_path / "t.csv"
    p.write_text("frequency_hz,order,pp_microstrain\n10,1,300\n")
    err = _one_line_error(capsys, ["fit", "schwab2019-air", "--data", str(p),
                                   "--posterior", "-3"])
    assert "--posterior must be a non-negative integer" in err


@pytest.mark.slow
def test_issue_case_two_rows_two_params(tmp_path, capsys):
    """The issue's fit: Table 3's in-air point (305 and 64.5 microstrain, 10 Hz) against the
    paper wing, 2 rows for 2 parameters. No residual dof: the zero-dof warning, null standard
    errors; and where a parameter runs to its bound, converged false (exit 1)."""
    p = tmp_path / "t.csv"
    p.write_text("frequency_hz,order,pp_microstrain\n10,1,305\n10,3,64.5\n")
    code = cli.main(["fit", "schwab2019-air", "--data", str(p), "--steps", "30", "--json"])
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    assert any("no residual degrees of freedom" in w for w in out["warnings"])
    assert "no residual degrees of freedom" in cap.err
    assert out["dof"] == 0 and all(v is None for v in out["stderr"].values())
    assert len(out["rows"]) == 2 and {"measured_pp", "predicted_pp", "residual"} <= set(
        out["rows"][0])
    if out["at_bound"]:
        assert out["converged"] is False and code == 1
        assert "sits at its" in cap.err
    else:
        assert code == (0 if out["converged"] else 1)


@pytest.mark.slow
def test_bound_hit_gives_warning_and_not_converged(tmp_path, capsys):
    """Data made at C = 2.2 (schwab2019-air's own 1w and 3w at 8-12 Hz, 3 % std) fitted with
    C bounded to [2.5, 4]: C ends on its lower bound, a warning says so, converged is false."""
    import equinox as eqx
    import jax.numpy as jnp

    import flapjax as fj

    m = fj.presets.schwab2019("air")
    truth = eqx.tree_at(lambda m: m.aero.C, m, jnp.asarray(2.2))
    f = np.array([8.0, 10.0, 12.0])
    batch = eqx.filter_vmap(lambda x: eqx.tree_at(lambda mm: mm.kinematics.frequency, truth,
                                                  x))(jnp.asarray(f))
    h = np.asarray(fj.steady_state_batch(batch).harmonics("gauge", (1, 3)))
    p = tmp_path / "t.csv"
    p.write_text("frequency_hz,order,pp_microstrain,std_microstrain\n" + "".join(
        f"{fi},{k},{h[i, j]},{0.03 * h[i, j]}\n" for i, fi in enumerate(f)
        for j, k in enumerate((1, 3))))
    code = cli.main(["fit", "schwab2019-air", "--data", str(p), "--params", "aero.C=2.5:4",
                     "--steps", "60", "--json"])
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    assert code == 1 and out["converged"] is False
    assert out["at_bound"] == {"aero.C": "lower bound 2.5"}
    assert "aero.C" in cap.err and "sits at its lower bound 2.5" in cap.err


def test_fit_table_from_a_spreadsheet_reads_as_the_plain_one(tmp_path):
    plain = ("frequency_hz,order,pp_microstrain,std_microstrain,gauge\n"
             "10.5,1,1395.25,10.5,left\n10.5,3,415,5,left\n12,1,1700.75,12,right\n")
    sheet = ("# exported from a spreadsheet (semicolons, decimal commas)\n"
             "frequency_hz;order;pp_microstrain;std_microstrain;gauge\n"
             "10,5;1;1395,25;10,5;left\n# a note between rows\n10,5;3;415;5;left\n"
             "12;1;1700,75;12;right\n")
    (tmp_path / "plain.csv").write_text(plain)
    (tmp_path / "sheet.csv").write_text(sheet)
    (tmp_path / "tabs.csv").write_text(plain.replace(",", "\t"))
    a = read_table(tmp_path / "plain.csv")
    for name in ("sheet.csv", "tabs.csv"):
        b = read_table(tmp_path / name)
        for key in ("frequency_hz", "order", "pp", "std"):
            np.testing.assert_array_equal(getattr(b, key), getattr(a, key))
        assert list(b.gauge) == ["left", "left", "right"]
    (tmp_path / "bad.csv").write_text(sheet.replace("415;5", "415;x"))
    with pytest.raises(InputError, match=r"bad.csv:5: std_microstrain is not a number"):
        read_table(tmp_path / "bad.csv")
