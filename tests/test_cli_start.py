"""Fast start of the `flapjax` command (issue 14): what a command imports, and the persistent
compilation cache (flapjax._cache): where it lives, how it is turned off, a bad folder.

Speed itself is measured in benchmarks/cli_start.py, never asserted here."""

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import flapjax
from flapjax import _cache, cli, sweeps

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("jax", "diffrax", "equinox", "optax", "xarray", "matplotlib", "scipy")


def _python(code: str, env: dict | None = None) -> dict:
    """Run `code` in a fresh interpreter; it prints one JSON object, returned."""
    full = {**os.environ, **(env or {})}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, env=full, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_help_imports_no_jax_and_the_cache_persists_a_compile(tmp_path):
    """One fresh process: `flapjax --help` and `flapjax steady --help` import none of the
    numerical stack; importing flapjax alone neither; JAX imported after flapjax has float64;
    the cache goes to $XDG_CACHE_HOME/flapjax/jax and keeps even a tiny compile."""
    code = """
import contextlib, io, json, os, sys
from flapjax import cli
heavy = HEAVY
seen = {}
for argv in (["--help"], ["steady", "--help"], ["fit"]):  # the last: a usage error, exit 2
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        try:
            cli.main(argv)
        except SystemExit as e:
            seen[" ".join(argv) + " exit"] = e.code
    seen[" ".join(argv)] = sorted(m for m in heavy if m in sys.modules)
from flapjax import _cache  # imports JAX, after flapjax: float64 from the environment
import jax
path, why = _cache.enable()
jax.jit(lambda x: x * 3.0 + 1.0)(jax.numpy.ones(3)).block_until_ready()
files = [p for p in os.listdir(path)] if path else []
print(json.dumps({"seen": seen, "x64": bool(jax.config.jax_enable_x64), "path": str(path),
                  "why": why, "files": len(files),
                  "min_time": jax.config.jax_persistent_cache_min_compile_time_secs}))
""".replace("HEAVY", repr(HEAVY))
    env = {"XDG_CACHE_HOME": str(tmp_path), "FLAPJAX_CACHE_DIR": ""}
    res = _python(code, env)
    assert res["seen"]["--help"] == []
    assert res["seen"]["steady --help"] == []
    assert res["seen"]["fit"] == [] and res["seen"]["fit exit"] == 2
    assert res["x64"] is True
    assert res["why"] is None
    assert Path(res["path"]) == tmp_path / "flapjax" / "jax"
    assert res["files"] >= 1  # the 3x + 1 kernel, compiled in well under JAX's default 1 s
    assert res["min_time"] == 0.0


@pytest.mark.slow  # a fresh process that builds a model: 4-7 s on 2 cores
def test_fit_imports_neither_xarray_nor_matplotlib(tmp_path):
    """`flapjax fit` without --plot builds the model and reads the table, and imports neither
    the sweep's xarray nor matplotlib (the table is missing: exit 2 after the model)."""
    code = """
import contextlib, io, json, sys
from flapjax import cli
err = io.StringIO()
with contextlib.redirect_stderr(err):
    code = cli.main(["fit", "schwab2019-air", "--data", MISSING, "--no-cache"])
print(json.dumps({"code": code, "err": err.getvalue(),
                  "loaded": [m for m in ("xarray", "matplotlib", "flapjax.sweeps",
                             "flapjax.design", "flapjax.study", "flapjax.posterior",
                             "scipy.stats", "flapjax.config", "optax") if m in sys.modules]}))
""".replace("MISSING", repr(str(tmp_path / "missing.csv")))
    res = _python(code)
    assert res["code"] == 2 and "missing.csv" in res["err"], res
    assert res["loaded"] == ["flapjax.config", "optax"], res["loaded"]


def test_lazy_names_agree_with_all_and_the_static_imports():
    """The package face: `__all__`, the lazy table and the TYPE_CHECKING imports name the same
    objects, and every name loads."""
    lazy = flapjax._LAZY
    assert sorted(flapjax.__all__) == sorted([*lazy, "__version__"])
    tree = ast.parse((ROOT / "flapjax" / "__init__.py").read_text())
    block = next(n for n in tree.body if isinstance(n, ast.If)
                 and getattr(n.test, "id", None) == "TYPE_CHECKING")
    static = {}
    for node in block.body:
        for a in node.names:
            static[a.asname or a.name] = ((a.name, None) if node.module is None
                                          else (node.module, a.name))
    assert static == lazy
    for name in flapjax.__all__:
        assert getattr(flapjax, name) is not None
    assert flapjax.sweep_load is sweeps.load


def test_cache_dir_follows_the_platform_rules(tmp_path):
    home = Path("~").expanduser()
    assert _cache.cache_dir({}, "linux") == home / ".cache" / "flapjax" / "jax"
    assert _cache.cache_dir({"XDG_CACHE_HOME": str(tmp_path)}, "linux") == (
        tmp_path / "flapjax" / "jax")
    # a relative XDG_CACHE_HOME is invalid by the XDG specification: ignored
    assert _cache.cache_dir({"XDG_CACHE_HOME": "rel"}, "linux") == (
        home / ".cache" / "flapjax" / "jax")
    assert _cache.cache_dir({}, "darwin") == home / "Library" / "Caches" / "flapjax" / "jax"
    assert _cache.cache_dir({"LOCALAPPDATA": str(tmp_path)}, "win32") == (
        tmp_path / "flapjax" / "jax")
    assert _cache.cache_dir({"FLAPJAX_CACHE_DIR": str(tmp_path / "c"),
                             "XDG_CACHE_HOME": "/x"}, "linux") == tmp_path / "c"


def test_env_values_that_turn_the_cache_off():
    for value in ("1", "yes", "true", "on", "anything"):
        assert _cache.disabled_by_env({"FLAPJAX_NO_CACHE": value})
    for value in ("", "0", "false", "no", "off", " 0 "):
        assert not _cache.disabled_by_env({"FLAPJAX_NO_CACHE": value})
    assert not _cache.disabled_by_env({})


def test_flag_and_env_turn_the_cache_off(monkeypatch, tmp_path):
    """`--no-cache` and FLAPJAX_NO_CACHE=1 skip `enable`; by default a computing command calls
    it, `presets` (no compile) does not. The command then fails fast (a missing config)."""
    calls = []
    monkeypatch.setattr(_cache, "enable", lambda: calls.append(1) or (tmp_path, None))
    missing = str(tmp_path / "none.toml")
    monkeypatch.delenv("FLAPJAX_NO_CACHE", raising=False)
    assert cli.main(["steady", missing]) == 2
    assert len(calls) == 1
    assert cli.main(["steady", missing, "--no-cache"]) == 2
    monkeypatch.setenv("FLAPJAX_NO_CACHE", "1")
    assert cli.main(["steady", missing]) == 2
    assert len(calls) == 1
    monkeypatch.delenv("FLAPJAX_NO_CACHE")
    assert cli.main(["presets", "--json"]) == 0
    assert len(calls) == 1


def test_bad_cache_folder_warns_in_one_line_and_goes_on(monkeypatch, tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    monkeypatch.delenv("FLAPJAX_NO_CACHE", raising=False)
    monkeypatch.setenv("FLAPJAX_CACHE_DIR", str(blocker / "cache"))
    assert _cache.enable()[0] is None  # refused before any JAX setting
    assert cli.main(["steady", str(tmp_path / "none.toml")]) == 2  # went on to the config
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("flapjax: warning: cannot write the compilation cache")
    assert err[0].endswith("running without it")
    assert err[1].startswith("flapjax: error:")


def test_sweep_default_outputs_written_out_in_the_cli():
    assert cli.SWEEP_DEFAULT_OUTPUTS == ",".join(sweeps.DEFAULT_OUTPUTS)


@pytest.mark.slow  # four fresh processes, two of them build beam modes: 14 s on 2 cores
def test_the_console_process_ends_at_once_with_its_output_whole(tmp_path):
    """`python -m flapjax` ends with `os._exit` after `main` (`cli.run`): its JSON and the
    table it writes are whole and equal to those of the normal exit (`FLAPJAX_FULL_EXIT=1`),
    bad input still exits 2 with one line, and a closed pipe ends it with status 1 and no
    traceback."""
    def flapjax_(*args, full=False, **kw):
        env = {**os.environ, "FLAPJAX_NO_CACHE": "1", "FLAPJAX_FULL_EXIT": "1" if full else ""}
        return subprocess.run([sys.executable, "-m", "flapjax", *args], capture_output=True,
                              text=True, cwd=ROOT, env=env, timeout=120, **kw)

    runs = {}
    for full in (False, True):
        table = tmp_path / f"modes-{full}.csv"
        out = flapjax_("modes", "schwab2019-air-beam", "--json", "--table", str(table),
                       full=full)
        assert out.returncode == 0, out.stderr
        summary = json.loads(out.stdout.strip().splitlines()[-1])
        assert summary.pop("table") == str(table)
        runs[full] = (summary, table.read_text())
    assert runs[False] == runs[True]
    assert runs[False][1].count("\n") > 10 and runs[False][0]["natural_frequency_hz"]
    bad = flapjax_("modes", "schwab2019-air", "--set", "wing.thickness=-1")
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.count("\n") == 1 and bad.stderr.startswith("flapjax: error:"), bad.stderr
    closed = subprocess.run(f"{sys.executable} -m flapjax presets --json | head -c 1",
                            shell=True, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert "Traceback" not in closed.stderr, closed.stderr
