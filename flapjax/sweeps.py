"""Batched parameter sweeps over any floating leaf of a model.

`sweep(model, grid)` builds one model per grid point with `eqx.tree_at`, solves the periodic
steady state of each chunk of points as one batched ODE (`steady_state_batch`), and returns an
`xarray.Dataset` with one dimension per swept path (`mode="product"`) or one `point` dimension
(`mode="zip"`). Chunks are padded to a fixed size, so every chunk reuses one compiled function
and peak memory is set by `chunk_size`, not by the grid size.

Paths are dotted attribute paths into the model (`aero.C`, `aero.density`,
`kinematics.frequency`, `kinematics.amplitude`, `modes.damping_ratio`,
`modes.natural_frequency`, optionally indexed: `modes.damping_ratio[1]`); values are in the
model's SI units. Aliases in the config file's units are accepted and converted once:
`kinematics.frequency_hz` (Hz), `kinematics.amplitude_deg` (deg),
`modes.natural_frequency_hz` (Hz). A path to a vector leaf without an index sets every
entry (e.g. the same damping ratio for all modes).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr

from . import limits
from . import outputs as _outputs
from ._io import atomic_write
from ._version import __version__
from .config import to_toml
from .errors import InputError
from .params import (  # the path grammar; the other names stay importable from here
    _PATH,  # noqa: F401
    ALIASES,  # noqa: F401
    CONSTRAINTS,  # noqa: F401
    DERIVED,  # noqa: F401
    UNITS,  # noqa: F401
    Axis,  # noqa: F401
    resolve,
    set_value,
)
from .params import get as _get  # noqa: F401
from .solve import (
    LINEAR_DEFLECTION_LIMIT,
    RESULTS,
    STABILITY_TOL,
    STATUS,
    auto_steps,
    deflection_ratio,
    steady_state_batch,
)

#: default fixed steps per period of a sweep: 64 Tsit5 steps give a largest relative deviation
#: of 3.5e-6 from the converged 1w/3w strain over the paper-wing 5-15 Hz x 30-60 deg grid
#: (7e-8 with 128 steps, the `steady_state` default, at half the throughput).
SWEEP_STEPS = 64

#: largest w_max h (fastest natural frequency times the phase step) a sweep accepts before it
#: raises its step count: Tsit5 at w h = 0.6 keeps the strain harmonics to ~1e-5. Deliberately
#: twice `solve.MAX_OMEGA_STEP` (0.3, the single-solve rule of `steady_state`): a sweep trades
#: accuracy for throughput over many points, as `SWEEP_STEPS` (64 against 128) does, and a
#: ~1e-5 deviation is far below what a grid resolves.
SWEEP_MAX_OMEGA_STEP = 0.6
#: points whose largest Floquet modulus is within this of 1 are re-solved with twice the
#: steps, and called unstable only if |mu| - 1 exceeds the change between the two solves.
MARGIN = 1e-3

#: outputs a sweep can compute, by name: every output of the registry `flapjax.outputs`.
OUTPUTS = tuple(_outputs.OUTPUTS)
#: what a sweep computes when not told.
DEFAULT_OUTPUTS = ("harmonics", "floquet")

def _grid_points(axes, values, mode):
    if mode == "product":
        mesh = np.meshgrid(*values, indexing="ij")
        return [m.ravel() for m in mesh], tuple(len(v) for v in values)
    if mode == "zip":
        n = {len(v) for v in values}
        if len(n) != 1:
            raise InputError(
                "mode='zip' needs arrays of equal length, got "
                + ", ".join(f"{a.name}: {len(v)}" for a, v in zip(axes, values, strict=True))
            )
        return list(values), (n.pop(),)
    raise InputError(f"mode must be 'product' or 'zip', got {mode!r}")


@eqx.filter_jit
def _solve_chunk(model, axes, columns, specs, steps, wing=None):
    """Outputs for one chunk of points: `columns` is a tuple of (chunk,) SI arrays, `specs`
    the planned outputs (`flapjax.outputs.plan`), each evaluated per point (vmap)."""

    def build(*vals):
        m = model
        for axis, v in zip(axes, vals, strict=True):
            m = set_value(m, axis, v)
        return m

    batch = eqx.filter_vmap(build)(*columns)
    sol = steady_state_batch(batch, steps_per_period=steps)
    out = {"status": sol.status.astype(jnp.int32)}
    out.update(_outputs.batch(specs, sol, wing))
    out["floquet_max_abs"] = sol.floquet_max_abs  # always: the margin check needs it
    # always: the validity check (status "nonlinear") needs it
    out["_deflection_ratio"] = deflection_ratio(batch, jnp.ptp(sol.output("tip"), axis=-1))
    return out


def _grid_steps(model, axes, si) -> int:
    """Steps per period for a grid (`solve.auto_steps` with `SWEEP_STEPS` and
    `SWEEP_MAX_OMEGA_STEP`): the fastest natural frequency is resolved at every grid point."""
    f = np.full(si[0].shape, float(1.0 / model.period))
    w = np.full(si[0].shape, float(np.max(np.asarray(model.modes.natural_frequency))))
    for axis, v in zip(axes, si, strict=True):
        if axis.path == "kinematics.frequency":
            f = v
        elif axis.path == "modes.natural_frequency":
            w = np.maximum(w, v) if axis.index is not None else v
    return auto_steps(model, SWEEP_STEPS, SWEEP_MAX_OMEGA_STEP, omega=w, period=1.0 / f)


#: grids smaller than this are solved in one chunk (threads do not pay below it).
PARALLEL_MIN_POINTS = 256


_POOLS: dict = {}


def _thread_pool(workers: int):
    """A process-wide pool of `workers` threads, kept between sweeps (no start-up per call)."""

    if workers not in _POOLS:
        _POOLS[workers] = ThreadPoolExecutor(workers, thread_name_prefix="flapjax-sweep")
    return _POOLS[workers]


def _workers(workers) -> int:

    if workers is None:
        try:
            return max(1, len(os.sched_getaffinity(0)))
        except AttributeError:  # not on Linux
            return max(1, os.cpu_count() or 1)
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise InputError(f"workers must be a positive integer, got {workers!r}")
    limits.check("--workers", workers, where="workers")
    return int(workers)


def _refine_marginal(merged, model, plan):
    """Re-solve points with max|mu| within MARGIN of 1 at 2N steps (see `sweep`)."""

    mu = merged["floquet_max_abs"]
    idx = np.nonzero((np.abs(mu - 1.0) < MARGIN) & (merged["status"] != RESULTS.failed))[0]
    chunk = plan.chunk
    for lo in range(0, idx.size, chunk):
        sel = idx[lo : lo + chunk]
        pad = chunk - sel.size
        cols = tuple(np.concatenate([c[sel], np.repeat(c[sel[-1]], pad)]) for c in plan.si)
        fine = _chunk_numpy(model, plan.axes, cols, plan.specs, 2 * plan.steps, plan.wing)
        fine = {k: v[: sel.size] for k, v in fine.items()}
        change = np.abs(fine["floquet_max_abs"] - mu[sel])
        unstable = fine["floquet_max_abs"] - 1.0 > np.maximum(STABILITY_TOL, change)
        for k, v in fine.items():
            merged[k][sel] = v
        merged["status"][sel] = np.where(fine["status"] == RESULTS.failed, RESULTS.failed,
                                        np.where(unstable, RESULTS.unstable, RESULTS.ok))


def _mark_invalid(merged, plan):
    """Status per point after the solve: a point whose outputs are not all finite is `failed`
    (never a silent NaN); an ok point beyond the linear model's validity is `nonlinear`."""
    status = merged["status"]
    finite = np.ones(status.shape, bool)
    for name, _ in plan.specs:
        v = merged[_outputs.OUTPUTS[name].var]
        finite &= np.all(np.isfinite(v.reshape(v.shape[0], -1)), axis=1)
    status[~finite] = RESULTS.failed
    beyond = (status == RESULTS.ok) & (merged.pop("_deflection_ratio") > LINEAR_DEFLECTION_LIMIT)
    status[beyond] = RESULTS.nonlinear


def _chunk_numpy(model, axes, columns, specs, steps, wing=None):
    """Run one chunk and return numpy arrays (what an executor task returns)."""
    out = _solve_chunk(model, axes, tuple(jnp.asarray(c) for c in columns), specs, steps, wing)
    return {k: np.asarray(v) for k, v in out.items()}


class _Progress:
    def __init__(self, total_chunks, points, enabled):
        self.total, self.points, self.done = total_chunks, points, 0
        self.enabled, self.shown = enabled, False
        self.t0 = time.perf_counter()

    def update(self):
        self.done += 1
        el = time.perf_counter() - self.t0
        if not self.enabled or (el < 1.0 and not self.shown):
            return  # quiet for sweeps that finish in about a second
        self.shown = True
        rate = self.points * self.done / self.total / max(el, 1e-9)
        eta = el / self.done * (self.total - self.done)
        width = 30
        fill = int(width * self.done / self.total)
        sys.stderr.write(f"\rsweep [{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} "
                         f"chunks, {rate:,.0f} points/s, ETA {eta:5.1f} s ")
        if self.done == self.total and self.shown:
            sys.stderr.write("\n")
        sys.stderr.flush()


def sweep(
    model,
    grid: dict,
    *,
    outputs=DEFAULT_OUTPUTS,
    orders=(1, 3),
    mode: str = "product",
    chunk_size: int | None = None,
    progress: bool | None = None,
    executor=None,
    steps_per_period: int | None = None,
    config: dict | None = None,
    workers: int | None = None,
    wing=None,
):
    """Steady-state outputs of `model` over a grid of parameter values.

    **Arguments:**

    - `model`: the base `FlappingWing`.
    - `grid`: mapping of dotted paths (see module docstring) to 1-D arrays of values, in the
      units the path names (SI for model paths, Hz/deg for the `_hz`/`_deg` aliases).
    - `outputs`: outputs of the registry `flapjax.outputs.OUTPUTS`, each a name,
      `"NAME(key=value, ...)"` or `(NAME, {options})`, e.g. `("thrust", "power",
      "harmonics")`. Each becomes a variable with its `units`: `"harmonics"` is `strain_pp`
      (peak-to-peak strain per gauge and order, microstrain), `"tip_deflection"` is
      `tip_deflection_pp` (m), `"floquet"` is `floquet_max_abs` with a `stable` flag; the
      others keep their names (`thrust` [N], `power` [W], ...). Loads outputs need an aero
      model with loads. `status` is always included.
    - `orders`: harmonic orders for `"harmonics"` (unless its spec gives `orders`).
    - `mode`: `"product"` (every combination, one dimension per path) or `"zip"` (paths
      varied together, one `point` dimension).
    - `chunk_size`: most points per compiled batch; sets the peak memory (about 0.4 kB per
      point in flight for one mode at 64 steps). Chunks are balanced to equal sizes. Default
      2048 when several workers share the cores (two chunks of 4096 in flight fall out of
      cache: measured 100k against 197k points/s on the 10^5 benchmark), 4096 otherwise.
    - `progress`: progress bar on stderr; default on when stderr is a terminal.
    - `executor`: optional `dask.distributed.Client`; chunks become tasks on its workers.
    - `steps_per_period`: fixed steps per period of the periodic solve. Default: 64
      (`SWEEP_STEPS`), raised to a multiple of 4 that keeps $\\omega_{max} T / N$ at most
      `SWEEP_MAX_OMEGA_STEP` over the whole grid (low flapping frequencies need more steps per
      flapping period to resolve the wing's own vibration). Pass 128 to match `steady_state`.

    Stability: points whose largest Floquet modulus is within `MARGIN` of 1 are solved again
    with twice the steps; they count as unstable only if $|\\mu| - 1$ exceeds both
    `STABILITY_TOL` and the change of $|\\mu|$ between the two step counts (an error
    estimate), so a conservative (undamped) orbit is not flagged by integration error.
    - `config`: optional config dict of the base model, stored as TOML in the attributes.
    - `wing`: the `Wing` of the model, for the outputs that need it (`mass`, `peak_torque`:
      the rigid inertia of the root torque).
    - `workers`: local threads that solve chunks concurrently (default: the CPU cores this
      process may use). Each compiled chunk runs on one core, so a grid of at least
      `PARALLEL_MIN_POINTS` points is cut into a multiple of `workers` chunks; the values do not
      depend on the chunking (every point is solved independently). Ignored with `executor`.

    **Returns:** `xarray.Dataset` with variables per output, a `status` variable (0 ok,
    1 unstable, 2 failed: the solver failed or an output is not finite, 3 nonlinear: tip
    deflection amplitude beyond `solve.LINEAR_DEFLECTION_LIMIT` of the span; `flag_meanings`
    in its attributes), coordinates with `units`
    attributes, and the flapjax version and base model in the attributes.
    """
    plan = _plan(model, grid, outputs=outputs, orders=orders, mode=mode, chunk_size=chunk_size,
                 executor=executor, steps_per_period=steps_per_period, workers=workers,
                 wing=wing)
    show = sys.stderr.isatty() if progress is None else bool(progress)
    merged = _execute(model, plan, executor, _Progress(plan.n_chunks, plan.total, show))
    _refine_marginal(merged, model, plan)
    _mark_invalid(merged, plan)
    return _assemble(model, plan, merged, config)


@dataclass(frozen=True)
class _Plan:
    """What `sweep` solves: the axes and their values (user units), the SI columns of every
    point, the grid shape, steps per period, the planned outputs and the chunking."""

    axes: tuple
    values: list
    si: list
    shape: tuple
    steps: int
    specs: tuple
    mode: str
    total: int
    chunk: int
    n_chunks: int
    workers: int
    wing: object

    def columns(self, i):
        """SI columns of chunk `i`, padded to the chunk size, and its number of points."""
        lo, hi = i * self.chunk, min((i + 1) * self.chunk, self.total)
        pad = self.chunk - (hi - lo)  # repeat the last point so every chunk has one shape
        return tuple(np.concatenate([c[lo:hi], np.repeat(c[hi - 1], pad)])
                     for c in self.si), hi - lo


def _plan(model, grid, *, outputs, orders, mode, chunk_size, executor, steps_per_period,
          workers, wing) -> _Plan:
    """Check every argument (one-line `InputError`s before any solve) and plan the chunks."""
    if not isinstance(grid, dict) or not grid:
        raise InputError("grid must be a non-empty mapping of parameter path -> values")
    if isinstance(outputs, str):
        outputs = (outputs,)
    for spec in outputs:
        _outputs.parse(spec, kind="sweep output")
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(
            chunk_size, (int, np.integer)) or chunk_size < 1):
        raise InputError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    if chunk_size is not None:
        limits.check("--chunk-size", chunk_size, where="chunk_size")
    axes = tuple(resolve(model, name) for name in grid)
    seen = {}
    for a in axes:
        for b in seen.get(a.path, []):
            if a.index is None or b.index is None or a.index == b.index:
                raise InputError(f"sweep paths {b.name!r} and {a.name!r} set the same value")
        seen.setdefault(a.path, []).append(a)
    values = []
    for axis, v in zip(axes, grid.values(), strict=True):
        arr = np.asarray(v, dtype=float)
        if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
            raise InputError(
                f"grid values for {axis.name!r} must be a non-empty finite 1-D array")
        axis.parameter.check(arr, "grid values", axis.name)
        values.append(arr)
    sizes = [v.size for v in values]
    limits.check("grid points", math.prod(sizes) if mode != "zip" else max(sizes),
                 detail=" x ".join(map(str, sizes)))
    columns, shape = _grid_points(axes, values, mode)
    si = [c * a.factor for c, a in zip(columns, axes, strict=True)]
    if steps_per_period is None:
        steps_per_period = _grid_steps(model, axes, si)
    try:
        orders = tuple(int(k) for k in np.atleast_1d(orders))
    except (TypeError, ValueError):
        raise InputError(f"orders must be integers, got {orders!r}") from None
    specs = _outputs.plan(outputs, model, wing, defaults={"harmonics": {"orders": orders}},
                          kind="sweep output")
    for name, opts in specs:
        if name == "harmonics":
            k = tuple(dict(opts)["orders"])
            if not k or len(set(k)) != len(k) or min(k) < 1 or (
                    max(k) >= steps_per_period // 2):
                raise InputError(f"orders must be distinct integers in "
                                  f"1..{steps_per_period // 2 - 1} (steps_per_period "
                                  f"{steps_per_period}), got {k}")

    total = si[0].size
    workers = _workers(workers) if executor is None else 1
    if chunk_size is None:
        chunk_size = 2048 if workers > 1 else 4096
    chunk_size = int(chunk_size)
    # balanced chunks: the fewest chunks of at most chunk_size points (a multiple of `workers`
    # when the grid is large enough to share), all of one shape (one compilation), padded by
    # at most n_chunks - 1 repeated points in the last one
    n_chunks = -(-total // chunk_size)
    if workers > 1 and total >= PARALLEL_MIN_POINTS:
        n_chunks = workers * -(-n_chunks // workers)
    chunk = -(-total // n_chunks)
    n_chunks = -(-total // chunk)  # more workers than chunks of one point: no empty chunks
    return _Plan(axes=axes, values=values, si=si, shape=shape, steps=steps_per_period,
                 specs=specs, mode=mode, total=total, chunk=chunk, n_chunks=n_chunks,
                 workers=workers, wing=wing)


def _execute(model, plan: _Plan, executor, bar) -> dict:
    """Solve every chunk (in this process's threads or as tasks of a Dask `executor`) and
    return the per-point arrays, concatenated."""
    results = [None] * plan.n_chunks
    workers, n_chunks = plan.workers, plan.n_chunks
    if executor is None:
        # `workers` threads each run one compiled chunk at a time (XLA releases the GIL, and a
        # chunk's elementwise work runs on one core); at most 2 x workers chunks are in flight,
        # and only their small per-point outputs are held, so memory stays bounded.
        def run(i):
            cols, n = plan.columns(i)
            out = _solve_chunk(model, plan.axes, tuple(jnp.asarray(c) for c in cols),
                               plan.specs, plan.steps, plan.wing)
            return {k: np.asarray(v)[:n] for k, v in out.items()}

        if n_chunks == 1 or workers == 1:
            for i in range(n_chunks):
                results[i] = run(i)
                bar.update()
        else:
            pool = _thread_pool(workers)
            pending = [pool.submit(run, i) for i in range(min(n_chunks, 2 * workers))]
            try:
                for i in range(n_chunks):
                    results[i] = pending.pop(0).result()
                    bar.update()
                    nxt = i + 2 * workers
                    if nxt < n_chunks:
                        pending.append(pool.submit(run, nxt))
            finally:
                for f in pending:
                    f.cancel()
    else:
        from distributed import as_completed  # lazy: dask.distributed is optional

        model_f = executor.scatter(model, broadcast=True)
        futures = {}
        for i in range(n_chunks):
            cols, n = plan.columns(i)
            fut = executor.submit(_chunk_numpy, model_f, plan.axes, cols, plan.specs,
                                  plan.steps, plan.wing, pure=False)
            futures[fut] = (i, n)
        for fut in as_completed(futures):
            i, n = futures[fut]
            results[i] = {k: v[:n] for k, v in fut.result().items()}
            bar.update()
    return {k: np.concatenate([r[k] for r in results]) for k in results[0]}


def _assemble(model, plan: _Plan, merged: dict, config) -> xr.Dataset:
    """The Dataset: status, one variable per output (with its units), coordinates, records."""
    axes, values, shape = plan.axes, plan.values, plan.shape
    dim = (lambda a: a.name) if plan.mode == "product" else (lambda a: "point")
    dims = tuple(dict.fromkeys(dim(a) for a in axes))
    coords = {a.name: (dim(a), v, {"units": a.units}) for a, v in zip(axes, values,
                                                                      strict=True)}
    data = {}
    status = merged["status"].reshape(shape).astype(np.int8)
    data["status"] = (dims, status, {
        "flag_values": np.arange(len(STATUS), dtype=np.int8),
        "flag_meanings": " ".join(STATUS),
        "long_name": "steady-state solve status",
    })
    for name, opts in plan.specs:
        out = _outputs.OUTPUTS[name]
        arr = merged[out.var]
        extra = {} if out.coords is None else out.coords(model, dict(opts))
        for d, v in extra.items():
            coords[d] = (d, np.asarray(v, dtype=np.int32) if d == "order" else v)
        data[out.var] = (dims + tuple(extra), arr.reshape(shape + arr.shape[1:]),
                         {"units": out.units, "long_name": out.description})
        if name == "floquet":
            stable = (merged["status"] != RESULTS.unstable).reshape(shape).astype(np.int8)
            data["stable"] = (dims, stable, {"long_name": "periodic orbit stable (1) or not (0)"})
    attrs = {
        "flapjax_version": __version__,
        "sweep_mode": plan.mode,
        "steps_per_period": plan.steps,
        "base_model": json.dumps(model_leaves(model)),
    }
    if config is not None:
        attrs["config"] = to_toml(config)
    return xr.Dataset(data, coords=coords, attrs=attrs)


def model_leaves(model) -> dict:
    """Every small array leaf of `model` by dotted path, as plain Python numbers (for records)."""
    flat, _ = jax.tree_util.tree_flatten_with_path(model)
    out = {}
    for path, leaf in flat:
        if eqx.is_array(leaf) and leaf.size <= 16:
            key = ".".join(str(getattr(p, "name", getattr(p, "idx", p))) for p in path)
            out[key] = np.asarray(leaf).tolist()
    return out


def save(ds, path) -> None:
    """Write a sweep Dataset to netCDF atomically (netCDF4 if installed, else netCDF3/scipy)."""

    try:
        import netCDF4  # noqa: F401  (lazy probe: netCDF4 is optional)

        engine = "netcdf4"
    except ImportError:
        engine = "scipy"
    if engine == "scipy":
        atomic_write(path, lambda fh: ds.to_netcdf(fh, engine="scipy"))
    else:  # netCDF4 writes only to a file name
        atomic_write(path, lambda tmp: ds.to_netcdf(tmp, engine=engine), by_name=True)


def load(path):
    """Read a sweep Dataset written by `save`."""

    return xr.load_dataset(path)
