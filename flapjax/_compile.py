"""Compiled entry points whose top-level compile takes XLA options (`top_level_jit`).

XLA:CPU compiles a fusion either with its MLIR fusion emitters (the default) or with its
classic loop emitters (`xla_cpu_use_fusion_emitters=False`). On the graphs of this package,
hundreds of small fusions in loops, the classic emitters compile in 55-75 % of the time, with
results equal to round-off (1e-15) and run times within noise. Measured in one session on 2
CPU cores, default -> classic, the whole process's `XLA_FLAGS` set either way:

- `steady_state` of `resonant_wing_model2` (4 plate modes, quasi-steady): compile 4.45 ->
  2.74 s, run 33.0 -> 34.6 ms (best of 10; noise between runs is 20 %); its `jax.grad`
  compiled 6.8 -> 5.4 s, 45 -> 44 ms;
- the rotor design of notebook 06 (`pan2024_dw_a-beam`): the merit function's compile 12.2 ->
  7.8 s; the paper-wing design: 10.3 -> 7.5 s, an evaluation 4.4 -> 3.3 ms;
- the plate modes' core (`modes.plate`): 4.3 -> 2.1 s of compile CPU, bitwise-equal results.

But the single-mode wing's compiled `jax.grad`, a few dozen kernels on 128-element arrays
where the run time is the kernels' own, ran 117 -> 182 us. So the option is not set for the
process: JAX takes compiler options at the top level only, and `top_level_jit` applies them
to a call made outside any trace (a user's `steady_state`, a design study's merit, the plate
core); inside a trace (the user's own `jax.jit`, `grad`, `vmap`) the plain nested jit runs
and the caller's options hold. Sweeps keep the default emitters (their run time is the point).
"""

from __future__ import annotations

import equinox as eqx

try:  # private since JAX 0.5; without it every call takes the plain jit (slower compile only)
    from jax._src.core import trace_state_clean as top_level
except ImportError:  # pragma: no cover
    def top_level():
        return False

#: XLA options of a top-level compile (`top_level_jit`); other backends ignore them.
COMPILER_OPTIONS = {"xla_cpu_use_fusion_emitters": False}


class _TopLevelJit:
    def __init__(self, fn, kwargs):
        self.__wrapped__ = fn
        self._plain = eqx.filter_jit(fn, **kwargs)
        try:
            self._top = eqx.filter_jit(fn, compiler_options=COMPILER_OPTIONS, **kwargs)
        except TypeError:  # pragma: no cover - a JAX whose jit takes no compiler_options
            self._top = None

    def __call__(self, *args, **kwargs):
        if self._top is not None and top_level():
            try:
                return self._top(*args, **kwargs)
            except Exception as e:  # a jaxlib without the option: the plain jit from now on
                if "compile option" not in str(e):
                    raise
                self._top = None
        return self._plain(*args, **kwargs)


def top_level_jit(fn=None, **kwargs):
    """`eqx.filter_jit(fn, **kwargs)`, compiled with `COMPILER_OPTIONS` when called outside
    any trace (module docstring). Usable as a decorator."""
    if fn is None:
        return lambda f: _TopLevelJit(f, kwargs)
    return _TopLevelJit(fn, kwargs)
