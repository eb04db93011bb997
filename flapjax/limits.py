"""Upper bounds on the sizes that scale memory or time, and the one switch that lifts them.

A size that no wing needs but a typo produces (`solver.steps_per_period = 1e8`,
`modes.elements = 1e6`, a grid of 10^9 points) would otherwise end in a memory error or an
hours-long run. Each size is checked where it is read, before any work, against `LIMITS`; a
size over its limit is a one-line `InputError` naming the key, the value, the limit and the
override:

- on the command line `--allow-large` (every command that solves or reads);
- in Python `with flapjax.limits.lifted(): ...`.

The limits are generous: each is at least 10x what the published wings use (128 steps per
period, 20 beam elements, 320 quadrature points, 4 modes, 10^5-point sweeps). Derived sizes are
checked too: the automatic step count of `flapjax.solve.auto_steps` grows with the fastest
natural frequency times the period, so an extreme frequency (1e300 Hz, or flapping at 1e-300 Hz)
is refused as a step count, not met by an overflow.
"""

from __future__ import annotations

import contextlib
import contextvars
import math

from .errors import InputError

#: name -> (limit, what it counts). The names are config keys where there is one.
LIMITS: dict[str, tuple[int, str]] = {
    "solver.steps_per_period": (1_048_576, "integration steps per response period"),
    "modes.count": (64, "modes"),
    "modes.quadrature_points": (4096, "spanwise quadrature points"),
    "modes.elements": (2000, "beam elements"),
    "modes.chord_points": (512, "chordwise points per strip"),
    "grid points": (50_000_000, "sweep grid points"),
    "--chunk-size": (1_000_000, "points per compiled batch"),
    "--workers": (1024, "worker threads"),
    "optimizer steps": (100_000, "optimiser iterations"),
    "posterior draws": (1_000_000, "NUTS draws (all chains)"),
    "design starts": (1000, "optimiser starts"),
}

_LIFTED: contextvars.ContextVar[bool] = contextvars.ContextVar("flapjax_limits_lifted",
                                                               default=False)


def is_lifted() -> bool:
    """True inside `lifted()` (or after `--allow-large`)."""
    return _LIFTED.get()


@contextlib.contextmanager
def lifted(on: bool = True):
    """Context in which `check` lets every size through (`on=False`: a no-op context)."""
    token = _LIFTED.set(bool(on) or _LIFTED.get())
    try:
        yield
    finally:
        _LIFTED.reset(token)


def check(name: str, value, *, where: str | None = None, detail: str = "") -> None:
    """Raise a one-line `InputError` if `value` exceeds the limit of `name` (see `LIMITS`).

    `where` replaces `name` in the message (e.g. a file and line); `detail` adds how the value
    came about (for derived sizes). Non-finite values are always refused, lifted or not.
    """
    limit, what = LIMITS[name]
    label = where or name
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        v = math.inf
    if not math.isfinite(v):
        raise InputError(f"{label} = {value!r} is not a finite number of {what}"
                         + (f" ({detail})" if detail else ""))
    if v > limit and not _LIFTED.get():
        shown = f"{value:.3g}" if isinstance(value, float) else f"{value}"
        raise InputError(
            f"{label} = {shown} exceeds the limit of {limit:,} {what}"
            + (f" ({detail})" if detail else "")
            + "; pass --allow-large (Python: flapjax.limits.lifted()) to run it anyway")
