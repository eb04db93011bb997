"""`_compile.top_level_jit`: XLA options on a top-level compile only, same results."""

import jax
import jax.numpy as jnp
import numpy as np

from flapjax._compile import COMPILER_OPTIONS, top_level_jit


def test_top_level_jit_takes_its_options_at_the_top_level_only():
    """A call outside any trace runs the jit with `COMPILER_OPTIONS`; inside a caller's
    `jax.jit`, `jax.grad` or `jax.vmap` the plain nested jit (JAX takes compiler options at
    the top level only). Both give the function's values to round-off."""

    def fn(x, *, scale):
        return scale * jnp.sin(x) ** 2 + jnp.cumsum(x)

    f = top_level_jit(fn)
    assert f.__wrapped__ is fn and COMPILER_OPTIONS
    calls = []
    top, plain = f._top, f._plain
    f._top = lambda *a, **k: (calls.append("top"), top(*a, **k))[1]
    f._plain = lambda *a, **k: (calls.append("plain"), plain(*a, **k))[1]
    x = jnp.linspace(0.0, 1.0, 7)
    a = f(x, scale=2.0)
    b = jax.jit(lambda y: f(y, scale=2.0))(x)
    g = jax.grad(lambda y: jnp.sum(f(y, scale=2.0)))(x)
    v = jax.vmap(lambda y: f(y, scale=2.0))(x[None])
    assert calls == ["top", "plain", "plain", "plain"]
    ref = 2.0 * np.sin(np.asarray(x)) ** 2 + np.cumsum(np.asarray(x))
    for out in (a, b, v[0]):
        np.testing.assert_allclose(out, ref, rtol=1e-14)
    dref = 4.0 * np.sin(np.asarray(x)) * np.cos(np.asarray(x)) + np.arange(7, 0, -1)
    np.testing.assert_allclose(g, dref, rtol=1e-14)
