"""flapjax's two-way quasi-steady vector field against the independent numpy implementation of
`benchmarks/qs_numpy.py` (the baseline of `benchmarks/qs_steady.py`, issue 14), written from
the equations: per-point linear pressure instead of flapjax's folded strips, the modal
equation's gyroscopic, centrifugal and rigid terms reduced by hand for flapping about x."""

import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

import flapjax as fj
from flapjax.config import build_model
from flapjax.presets import PRESETS

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from qs_numpy import QuasiSteadyWing, data_of, periodic_orbit  # noqa: E402


@pytest.mark.parametrize("preset", ["resonant_wing_model2", "resonant_wing_model2-beam"])
def test_vector_field_equals_the_numpy_reference(preset):
    """Random phases and states of the size of the orbit's (the deflection stays within the
    model's range): equal to round-off. Two mutations of the reference (the centrifugal
    term's sign, the rotational force's arm 0.75 -> 0.5) each move it by more than 1e-4."""
    model = build_model(PRESETS[preset]())
    ref = QuasiSteadyWing(data_of(model))
    n = model.modes.count
    rng = np.random.default_rng(7)
    # modal amplitudes of the orbit's size: a tip deflection of a few mm
    scale = np.concatenate([np.full(n, 2e-4), np.full(n, 2e-4 * 2 * np.pi * 60.0)])
    T = float(model.period)
    worst = 0.0
    for _ in range(6):
        t = rng.uniform(0.0, T)
        z = rng.normal(size=2 * n) * scale
        a = np.asarray(model.vector_field(t, jnp.asarray(z)))
        b = ref(t, z)
        worst = max(worst, np.max(np.abs(a - b)) / np.max(np.abs(a)))
    assert worst < 1e-12, worst


@pytest.mark.slow
def test_periodic_orbit_against_scipy_to_periodicity():
    """The beam variant with 2 modes (the fastest to integrate): scipy's DOP853 from rest to
    periodicity against flapjax's periodic solve at 512 steps per period; the two differ by
    the integration errors alone (flapjax at 128 steps: 5.6e-6 of the plate's orbit, measured
    against 1024 steps)."""
    cfg = PRESETS["resonant_wing_model2-beam"]()
    cfg["modes"]["count"] = 2
    model = build_model(cfg)
    sol = fj.steady_state(model, steps_per_period=512)
    z = np.asarray(sol.z[::4])
    r = periodic_orbit(data_of(model), tol=1e-8, rtol=1e-9, samples=z.shape[0])
    assert r["converged"]
    assert np.max(np.abs(r["z"] - z)) / np.max(np.abs(z)) < 1e-5
