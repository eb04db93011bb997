"""The persistent compilation cache of the `flapjax` command.

A `flapjax` process compiles its solves with XLA; the compiled executables are kept in a cache
folder between processes (JAX's persistent compilation cache), so that a second `flapjax fit`
of the same model structure loads them instead of compiling again. The command turns it on by
default (`enable`); `--no-cache` or the environment variable `FLAPJAX_NO_CACHE=1` turn it off,
`FLAPJAX_CACHE_DIR` moves it. The library itself (`import flapjax`) never turns it on.

Where: `$FLAPJAX_CACHE_DIR`, else `$XDG_CACHE_HOME/flapjax/jax` (Linux and other Unix; the
default `~/.cache`), `~/Library/Caches/flapjax/jax` (macOS) or `%LOCALAPPDATA%\\flapjax\\jax`
(Windows). The folder only grows (JAX evicts nothing without the `filelock` package): delete it
to reclaim the space; it is rebuilt on the next run.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import jax

#: environment variables: turn the cache off (any value but "", "0", "false", "no"), move it.
ENV_OFF = "FLAPJAX_NO_CACHE"
ENV_DIR = "FLAPJAX_CACHE_DIR"


def disabled_by_env(environ=None) -> bool:
    """True when `FLAPJAX_NO_CACHE` is set to a value that means yes."""
    value = (os.environ if environ is None else environ).get(ENV_OFF, "")
    return value.strip().lower() not in ("", "0", "false", "no", "off")


def cache_dir(environ=None, platform: str | None = None) -> Path:
    """The cache folder (module docstring): from the environment and the platform's rules."""
    env = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    if env.get(ENV_DIR):
        return Path(env[ENV_DIR]).expanduser()
    if platform == "darwin":
        base = Path("~/Library/Caches").expanduser()
    elif platform.startswith("win"):
        base = Path(env.get("LOCALAPPDATA") or Path("~/AppData/Local").expanduser())
    else:  # XDG base directory specification: a relative XDG_CACHE_HOME is ignored
        xdg = env.get("XDG_CACHE_HOME", "")
        base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path("~/.cache").expanduser()
    return base / "flapjax" / "jax"


def enable(path: Path | None = None) -> tuple[Path | None, str | None]:
    """Turn JAX's persistent compilation cache on in `path` (default `cache_dir()`).

    Every compiled executable is kept, however short its compile: the CLI's solves compile in
    0.1-2 s each, below JAX's default threshold of 1 s.

    **Returns:** (the folder, None), or (None, a one-line reason) when the folder cannot be
    made or written: the caller warns and runs without the cache.
    """
    path = cache_dir() if path is None else Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as e:
        return None, f"cannot write the compilation cache {str(path)!r} ({e.strerror or e})"
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
    return path, None
