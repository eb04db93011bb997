"""The paper-wing frequency study of `000_458aeb0ddcb5d5c1.txt` (used by `flapjax demo`, the
notebook and the tests): 1w and 3w strain over a frequency sweep in vacuum and in air, one-way
and two-way coupled."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .presets import schwab2019
from .solve import DEFAULT_STEPS, steady_state, steady_state_batch

CASES = {
    "vacuum": ("vacuum", "two-way"),
    "air one-way": ("air", "one-way"),
    "air two-way": ("air", "two-way"),
}


def with_frequency(model, frequency_hz):
    """`model` with the flapping frequency replaced (a new pytree; no recompilation)."""
    return eqx.tree_at(
        lambda m: m.kinematics.frequency, model, jnp.asarray(frequency_hz, dtype=jnp.float64)
    )


@eqx.filter_jit
def _sweep_harmonics(model, freqs, orders, steps):
    batch = eqx.filter_vmap(with_frequency, in_axes=(None, 0))(model, freqs)
    sol = steady_state_batch(batch, steps_per_period=steps)
    return sol.harmonics(model.modes.gauge_names[0], orders), sol.status


def frequency_sweep(model, freq_hz, orders=(1, 3), *, steps_per_period=DEFAULT_STEPS):
    """Peak-to-peak harmonics [microstrain] of the first gauge over flapping frequencies.

    **Returns:** (array (F, len(orders)), status array (F,) with 0 = ok).
    """
    h, status = _sweep_harmonics(
        model, jnp.asarray(freq_hz, dtype=jnp.float64), tuple(orders), steps_per_period
    )
    return np.asarray(h), np.asarray(status)


def paper_study(freq_hz=None, *, steps_per_period=DEFAULT_STEPS) -> dict:
    """Run the three cases of the paper over `freq_hz` (default 5-15 Hz, 0.1 Hz steps).

    **Returns:** dict with `freq_hz`, per case `(F, 2)` 1w/3w peak-to-peak [microstrain] and
    status, the 10 Hz Table-3 values and the 10 Hz wingbeat strain of one-way and two-way.
    """
    freq_hz = np.linspace(5.0, 15.0, 101) if freq_hz is None else np.asarray(freq_hz, float)
    out = {"freq_hz": freq_hz, "harmonics": {}, "status": {}, "table3": {}, "wingbeat": {}}
    for name, (medium, coupling) in CASES.items():
        model = schwab2019(medium, coupling)
        h, status = frequency_sweep(model, freq_hz, steps_per_period=steps_per_period)
        out["harmonics"][name], out["status"][name] = h, status
        if medium == "air":
            sol = steady_state(model, steps_per_period=steps_per_period)  # 10 Hz preset
            out["table3"][coupling] = np.asarray(sol.harmonics("gauge", (1, 3)))
            out["wingbeat"][coupling] = np.asarray(sol.output("gauge"))
            out["phase"] = np.asarray(sol.t / model.period)
    return out
