import os
import sys
from pathlib import Path

import jax
import pytest
from hypothesis import settings

import flapjax as fj  # turns on float64

jax.config.update("jax_numpy_dtype_promotion", "strict")

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
sys.path.insert(0, str(Path(__file__).parent))
os.environ.setdefault("MPLBACKEND", "Agg")

# hypothesis profiles (tests/test_fuzz.py): the default pass of the default suite, and a deep one,
# `python -m pytest tests/test_fuzz.py --hypothesis-profile=long`.
settings.register_profile("default", max_examples=40, deadline=None, derandomize=True)
settings.register_profile("long", max_examples=int(os.environ.get("FLAPJAX_FUZZ_EXAMPLES", 2000)),
                          deadline=None)


@pytest.fixture(scope="session")
def air2():
    return fj.presets.schwab2019("air", "two-way")


@pytest.fixture(scope="session")
def air1():
    return fj.presets.schwab2019("air", "one-way")


@pytest.fixture(scope="session")
def vac():
    return fj.presets.schwab2019("vacuum", "two-way")
