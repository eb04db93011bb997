"""The Dask path of `flapjax.sweep` on a LocalCluster of two worker processes (loopback)."""

import numpy as np
import pytest

from flapjax.sweeps import sweep

distributed = pytest.importorskip("distributed")


@pytest.mark.slow
def test_dask_local_cluster_identical(air2):
    grid = {"kinematics.frequency_hz": np.linspace(6.0, 14.0, 9), "aero.C": [2.0, 3.0]}
    local = sweep(air2, grid, chunk_size=5)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = sweep(air2, grid, chunk_size=5, executor=client)
        workers = client.run(lambda: __import__("os").getpid())
    assert len(workers) == 2
    np.testing.assert_array_equal(remote["strain_pp"].values, local["strain_pp"].values)
    np.testing.assert_array_equal(remote["status"].values, local["status"].values)
    np.testing.assert_array_equal(remote["floquet_max_abs"].values,
                                  local["floquet_max_abs"].values)
