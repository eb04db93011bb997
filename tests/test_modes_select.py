"""`[modes] select`: keep chosen modes of the `count` lowest (e.g. a plate's in-plane mode)."""

import numpy as np
import pytest

from flapjax.config import build_model
from flapjax.config.published import mohren2015_config
from flapjax.errors import InputError


def _cfg(**modes):
    cfg = mohren2015_config()
    cfg["modes"] = {"source": "beam", "count": 4, "elements": 12, "torsion": "plate", **modes}
    return cfg


def test_select_slices_every_per_mode_field():
    full = build_model(_cfg(damping_ratio=[0.01, 0.02, 0.03, 0.04])).modes
    kept = build_model(_cfg(select=[1, 3], damping_ratio=[0.02, 0.04])).modes
    np.testing.assert_array_equal(kept.natural_frequency, full.natural_frequency[np.array([1, 3])])
    np.testing.assert_array_equal(kept.damping_ratio, [0.02, 0.04])
    np.testing.assert_array_equal(kept.shape, full.shape[np.array([1, 3])])
    np.testing.assert_array_equal(kept.gauge_strain, full.gauge_strain[:, np.array([1, 3])])
    for key in ("mass_moment_0", "mass_moment_x", "mass_moment_y", "tip_shape", "tip_twist",
                "shape_dx"):
        np.testing.assert_array_equal(getattr(kept, key), getattr(full, key)[np.array([1, 3])])
    assert kept.character == (full.character[1], full.character[3])


def test_measured_frequencies_are_per_kept_mode():
    kept = build_model(_cfg(select=[0, 2], natural_frequency_hz=[22.5, 100.0])).modes
    np.testing.assert_allclose(kept.natural_frequency / (2 * np.pi), [22.5, 100.0])


@pytest.mark.parametrize("bad", [[0, 0], [2, 1], [0, 4], [-1], [1.5], [True]])
def test_bad_selection_names_the_key(bad):
    with pytest.raises(InputError, match="modes.select"):
        build_model(_cfg(select=bad))


def test_lists_must_match_the_selection():
    with pytest.raises(InputError, match="modes.natural_frequency_hz has 4 values for the 2"):
        build_model(_cfg(select=[0, 1], natural_frequency_hz=[1.0, 2.0, 3.0, 4.0]))


@pytest.mark.parametrize("key, value", [("support", "rod"), ("stub_length", 0.01),
                                        ("chord_elements", 4)])
def test_plate_keys_refused_for_other_sources(key, value):
    with pytest.raises(InputError, match=f"modes.{key} applies to modes.source = \"plate\""):
        build_model(_cfg(**{key: value}))


def test_rod_stub_must_end_on_a_station():
    from flapjax.config.published import resonant_wing_config

    cfg = resonant_wing_config(2, "plate")
    cfg["modes"]["stub_length"] = 0.005
    with pytest.raises(InputError, match="modes.stub_length = 0.005 m must end on a wing"):
        build_model(cfg)
