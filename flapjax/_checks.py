"""Validation helpers shared by the model pieces and the config layer.

Checks run only on concrete values: under `jit`/`vmap` the leaves are tracers and are assumed
to have been validated where they entered (the config layer or the constructor call in eager
Python), so building batched models with `eqx.tree_at` never trips them.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError


def concrete(x):
    """Return `x` as a numpy array if it is concrete, else None (a tracer)."""
    try:
        return np.asarray(x, dtype=float)
    except Exception:  # jax tracers refuse conversion
        return None


def check_positive(name: str, value) -> None:
    v = concrete(value)
    if v is not None and not (np.all(np.isfinite(v)) and np.all(v > 0)):
        raise InputError(f"{name} must be positive and finite, got {_fmt(v)}")


def check_nonnegative(name: str, value) -> None:
    v = concrete(value)
    if v is not None and not (np.all(np.isfinite(v)) and np.all(v >= 0)):
        raise InputError(f"{name} must be non-negative and finite, got {_fmt(v)}")


def check_finite(name: str, value) -> None:
    v = concrete(value)
    if v is not None and not np.all(np.isfinite(v)):
        raise InputError(f"{name} must be finite, got {_fmt(v)}")


def _fmt(v) -> str:
    v = np.asarray(v)
    if v.ndim == 0:
        return f"{float(v):g}"
    return "[" + ", ".join(f"{float(x):g}" for x in v.ravel()) + "]"
