"""ffp.dask.render_many on a two-process LocalCluster equals Renderer.render_many bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

import distributed

import ffp
import ffp.dask


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.mark.parametrize(
    "method,options", [("ffp", {"tol": 1e-3}), ("mip", {}), ("mpr", {"slab": 6.0})]
)
def test_the_cluster_renders_what_one_process_renders(client, method, options):
    vol = ffp.read("phantom:shepp-logan:32")
    rots = [(0, a, 0) for a in range(0, 360, 17)]  # 22 views: chunks of 5, the last of 2
    depth = 1.5 if method == "mpr" else 0.0
    got = ffp.dask.render_many(vol, method, rots, client=client, chunk=5, depth=depth, **options)
    want = ffp.Renderer(vol, method, **options).render_many(rots, depth=depth)
    assert got.dtype == np.float32 and got.shape == want.shape
    np.testing.assert_array_equal(got, want)


def test_arrays_travel_and_each_worker_prepares_once(client):
    a = np.random.default_rng(4).random((24, 20, 16), dtype=np.float32)
    vol = ffp.Volume(a, spacing=(1.0, 1.2, 2.0))
    rots = [(a, 10, 0) for a in range(0, 360, 30)]
    got = ffp.dask.render_many(vol, "ffp", rots, client=client, chunk=2, size=(40, 30), pixel=0.9)
    want = ffp.Renderer(vol, "ffp").render_many(rots, size=(40, 30), pixel=0.9)
    np.testing.assert_array_equal(got, want)
    # Nothing stays behind on the workers once the batch is done.
    left = client.run(lambda: len(ffp.dask._PREPARED))
    assert set(left.values()) == {0}


def test_bad_options_fail_before_the_volume_travels(client):
    vol = ffp.read("phantom:blobs:16")
    with pytest.raises(ValueError, match="no_crop"):
        ffp.dask.render_many(vol, "mip", [(0, 0, 0)], client=client, no_crop=True)
    with pytest.raises(ValueError, match="chunk"):
        ffp.dask.render_many(vol, "mip", [(0, 0, 0)], client=client, chunk=0)


def test_a_prepared_volume_serves_several_batches(client):
    vol = ffp.read("phantom:vessels:32")
    r = ffp.Renderer(vol, "ffp", tol=1e-4)
    with ffp.dask.prepare(vol, "ffp", client=client, tol=1e-4) as prepared:
        # Every worker prepared once, with the spectrum of one process.
        assert len(prepared.prepare_reports) == 2
        assert all(p["prepare"] == r.prepare_report["prepare"] for p in prepared.prepare_reports)
        for rots in ([(0, a, 0) for a in range(0, 180, 20)], [(a, 90, 0) for a in range(0, 360, 45)]):
            np.testing.assert_array_equal(prepared.render_many(rots, chunk=3), r.render_many(rots))
        held = client.run(lambda: len(ffp.dask._PREPARED))
        assert set(held.values()) == {1}
    left = client.run(lambda: len(ffp.dask._PREPARED))
    assert set(left.values()) == {0}
