"""The one safe writer, `flapjax._io` (issue 16 item 1; the file-safety defects of issue 15):
no link planted at a temporary name is followed, nothing that is not a regular file is replaced,
destinations are checked before the work, and a failed write leaves nothing behind."""

from __future__ import annotations

import json
import os
import stat
import tempfile

import numpy as np
import pytest
import xarray as xr

from flapjax import _io, cli, plot
from flapjax.errors import InputError
from flapjax.sweeps import save


def _listing(folder):
    return sorted(p.name for p in folder.iterdir())


@pytest.fixture
def victim(tmp_path):
    v = tmp_path / "victim.txt"
    v.write_text("keep")
    return v


def test_link_at_the_old_temporary_names_is_not_followed(tmp_path, victim):
    # the names the former writers used: sweeps.save `.NAME.tmp`, plot.save `.STEM.tmp.SUFFIX`
    out = tmp_path / "out"
    out.mkdir()
    (out / ".r.nc.tmp").symlink_to(victim)
    (out / ".f.tmp.png").symlink_to(victim)
    save(xr.Dataset({"a": ("x", np.arange(3.0))}), out / "r.nc")
    plt = pytest.importorskip("matplotlib.pyplot")
    plot.save(plt.figure(), out / "f.png")
    assert victim.read_text() == "keep"
    for link in (".r.nc.tmp", ".f.tmp.png"):
        assert (out / link).is_symlink() and os.readlink(out / link) == str(victim)
    assert xr.load_dataset(out / "r.nc")["a"].values.tolist() == [0.0, 1.0, 2.0]
    assert (out / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _listing(out) == [".f.tmp.png", ".r.nc.tmp", "f.png", "r.nc"]


def test_link_at_the_drawn_temporary_name_is_not_followed(tmp_path, victim, monkeypatch):
    # force the random name generator to draw, first, the name where a link is planted:
    # mkstemp's O_EXCL must refuse it and draw again, never write through it.
    names = iter(["planted", "fresh"])
    monkeypatch.setattr(tempfile, "_get_candidate_names", lambda: names)
    planted = tmp_path / ".r.txt.planted.tmp"
    planted.symlink_to(victim)
    _io.write_text(tmp_path / "r.txt", "new")
    assert victim.read_text() == "keep" and os.readlink(planted) == str(victim)
    assert (tmp_path / "r.txt").read_text() == "new"
    assert _listing(tmp_path) == [".r.txt.planted.tmp", "r.txt", "victim.txt"]


def test_replaces_a_regular_file_atomically_keeping_its_mode(tmp_path):
    f = tmp_path / "t.csv"
    f.write_text("old")
    os.chmod(f, 0o640)
    _io.write_text(f, "new\n")
    assert f.read_text() == "new\n" and stat.S_IMODE(os.stat(f).st_mode) == 0o640
    g = tmp_path / "n.csv"
    _io.write_bytes(g, b"\x00\x01")
    umask = os.umask(0)
    os.umask(umask)
    assert g.read_bytes() == b"\x00\x01"
    assert stat.S_IMODE(os.stat(g).st_mode) == 0o666 & ~umask  # as open() would, not 0600
    assert _listing(tmp_path) == ["n.csv", "t.csv"]


def test_link_at_the_destination_is_replaced_not_written_through(tmp_path, victim):
    link = tmp_path / "r.txt"
    link.symlink_to(victim)
    _io.write_text(link, "new")
    assert victim.read_text() == "keep"
    assert not link.is_symlink() and link.read_text() == "new"


@pytest.mark.parametrize("kind", ["fifo", "folder", "link to fifo"])
def test_non_regular_destination_refused(tmp_path, kind):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    dest = {"fifo": fifo, "folder": tmp_path / "d", "link to fifo": tmp_path / "l"}[kind]
    if kind == "folder":
        dest.mkdir()
    if kind == "link to fifo":
        dest.symlink_to(fifo)
    before = _listing(tmp_path)
    with pytest.raises(InputError, match=str(dest)):
        _io.write_text(dest, "x")
    assert _listing(tmp_path) == before
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_device_destination_refused():
    # only checked, never written: a bug here must not replace a device node
    if not os.path.exists("/dev/null"):
        pytest.skip("no /dev/null")
    with pytest.raises(InputError, match="/dev/null is a device"):
        _io.check_destination("/dev/null")


def test_failing_write_leaves_no_file_and_no_temporary(tmp_path):
    def fail(fh):
        fh.write(b"half")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        _io.atomic_write(tmp_path / "r.nc", fail)
    assert _listing(tmp_path) == []
    old = tmp_path / "t.csv"
    old.write_text("old")

    def interrupt(fh):
        fh.write("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _io.atomic_write(old, interrupt, binary=False)
    assert _listing(tmp_path) == ["t.csv"] and old.read_text() == "old"


def test_by_name_writer(tmp_path):
    seen = []

    def write(tmp):
        seen.append(tmp)
        tmp.write_bytes(b"abc")  # a library that opens the name it is given

    _io.atomic_write(tmp_path / "x.nc", write, by_name=True)
    assert (tmp_path / "x.nc").read_bytes() == b"abc"
    assert seen[0].parent == tmp_path and seen[0].name.startswith(".x.nc.")
    assert _listing(tmp_path) == ["x.nc"]


def test_check_destination_and_folder(tmp_path):
    f = tmp_path / "afile"
    f.write_text("keep")
    with pytest.raises(InputError, match="does not exist"):
        _io.check_destination(tmp_path / "nope" / "x.nc")
    with pytest.raises(InputError, match="is not a folder"):
        _io.check_destination(f / "x.nc")
    with pytest.raises(InputError, match="exists and is not a folder"):
        _io.check_folder(f)
    with pytest.raises(InputError, match="is not a folder"):
        _io.check_folder(f / "sub" / "deeper")
    assert _io.check_folder(tmp_path / "new" / "sub") == tmp_path / "new" / "sub"
    assert not (tmp_path / "new").exists()  # checking makes nothing
    if os.geteuid() != 0:  # root may write anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            with pytest.raises(InputError, match="not writable"):
                _io.check_destination(ro / "x.nc")
        finally:
            ro.chmod(0o700)


def test_append_text(tmp_path):
    t = tmp_path / "t.csv"
    _io.append_text(t, "a\n")
    t.write_text(t.read_text() + "b")  # no final newline: the next row starts a new line
    _io.append_text(t, "c\n")
    assert t.read_text() == "a\nb\nc\n"
    assert _listing(tmp_path) == ["t.csv"]


# -- through the command line: refused with exit 2 before any work, nothing written ---------

def _one_error_line(capsys):
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("flapjax: error: "), err
    return err[0]


@pytest.mark.parametrize("flag", ["--out", "--plot"])
def test_cli_sweep_refuses_fifo_and_folder(tmp_path, capsys, flag):
    fifo, folder = tmp_path / "fifo.nc", tmp_path / "dir.png"
    os.mkfifo(fifo)
    folder.mkdir()
    for dest in (fifo, folder):
        assert cli.main(["sweep", "schwab2019-air", "--grid", "aero.C=1:2:3",
                         flag, str(dest)]) == 2
        assert str(dest) in _one_error_line(capsys)
    assert _listing(tmp_path) == ["dir.png", "fifo.nc"] and _listing(folder) == []
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_cli_sweep_out_missing_folder(tmp_path, capsys):
    assert cli.main(["sweep", "schwab2019-air", "--grid", "aero.C=1:2:3",
                     "--out", str(tmp_path / "nonexistent" / "x.nc")]) == 2
    assert "does not exist" in _one_error_line(capsys)


def test_cli_plot_destinations_checked_first(tmp_path, capsys):
    fifo = tmp_path / "m.png"
    os.mkfifo(fifo)
    for argv in (["modes", "schwab2019-air", "--plot", str(fifo)],
                 ["fit", "schwab2019-air", "--data", str(tmp_path / "missing.csv"),
                  "--plot", str(fifo)]):
        assert cli.main(argv) == 2
        assert "FIFO" in _one_error_line(capsys)
    assert _listing(tmp_path) == ["m.png"]


def test_cli_harmonics_append_checked_before_reading(tmp_path, capsys):
    # the record does not exist: the destination is refused first, by name
    for dest in (tmp_path, tmp_path / "nope" / "t.csv"):
        assert cli.main(["harmonics", str(tmp_path / "missing.csv"), "--channel", "A0",
                         "--append", str(dest)]) == 2
        assert str(dest) in _one_error_line(capsys)
    assert _listing(tmp_path) == []


def test_cli_demo_out_checked_before_the_study(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("keep")
    assert cli.main(["demo", "--out", str(f / "sub")]) == 2
    assert "afile" in _one_error_line(capsys)
    out = tmp_path / "out"
    (out / "results.csv").mkdir(parents=True)  # a folder where a result file goes
    assert cli.main(["demo", "--out", str(out)]) == 2
    assert "results.csv" in _one_error_line(capsys)
    assert f.read_text() == "keep" and _listing(out) == ["results.csv"]
    assert cli.DEMO_FILES == ("results.csv", "fig7_vacuum.png", "fig8_air.png",
                              "fig9_wingbeat.png")


@pytest.mark.slow
def test_a_20_mb_record_is_read_and_analysed_in_10_s(tmp_path, capsys):
    """Issue 15 item 9: `flapjax harmonics` on a valid 1.3 M-row record (about 19 MB) ends in
    <= 10 s. CPU time of the whole command (read, conversion, windows), since the machine may
    be shared; the mean 1w is checked against the signal written (500 counts amplitude)."""
    import time

    from flapjax.data import Bridge

    n = 1_300_000
    t = np.arange(n) * 1587  # microseconds: 630 Hz
    x = np.round(512 + 300 * np.sin(2 * np.pi * 25 * t * 1e-6)).astype(int)
    path = tmp_path / "big.csv"
    with open(path, "w") as fh:
        fh.write("micros,A0\n")
        np.savetxt(fh, np.c_[t, x], fmt="%d", delimiter=",")
    assert path.stat().st_size > 18e6
    c0 = time.process_time()
    rc = cli.main(["harmonics", str(path), "--channel", "A0", "--json"])
    cpu = time.process_time() - c0
    assert rc == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert cpu < 10.0, cpu
    # 300 counts amplitude through the default bridge, peak-to-peak in microstrain
    b = Bridge()
    expected = 1e6 * (b.counts_to_strain(812) - b.counts_to_strain(212))
    np.testing.assert_allclose(out["harmonics"]["1"]["pp"], expected, rtol=5e-3)
