"""Batches of views on a Dask cluster (``dask.distributed``).

::

    from dask.distributed import Client, LocalCluster
    import ffp, ffp.dask

    if __name__ == "__main__":          # worker processes re-import the script
        with LocalCluster(n_workers=2, threads_per_worker=1) as cluster, Client(cluster) as client:
            vol = ffp.read("scan.nii.gz")
            rots = [(0, a, 0) for a in range(360)]
            stack = ffp.dask.render_many(vol, "ffp", rots, client=client, tol=1e-3)

The volume goes to every worker once (``client.scatter(..., broadcast=True)``); each worker
prepares one renderer for the batch (the spectrum, or the ray caster's bricks), renders its
chunks of ``chunk`` views, and drops the renderer when the batch is done. Every view is rendered
on the lattice the whole batch needs, so the stack equals ``Renderer.render_many`` bit for bit.

The same call runs on any ``distributed`` cluster: a ``dask_jobqueue.SLURMCluster`` (or PBS,
SGE, LSF), a ``dask_kubernetes`` cluster, or ``dask-scheduler`` and ``dask-worker`` started by
hand; the workers need ``ffp`` installed (``pip install ffp``) and no shared file system.

Memory per worker: the volume (4 bytes a voxel), the renderer's preparation (for ``ffp`` the
spectrum: ``Renderer.prepare_report["prepare"]["spectrum_bytes"]``, about 2 to 4 times the
volume at ``tol=1e-3``; for ray casting its bricks, under 1 %), and one chunk of images
(``chunk * M1 * M2 * 4`` bytes) on its way back.
"""

from __future__ import annotations

import uuid
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import Renderer, Volume, lattice

__all__ = ["render_many"]

# Renderers prepared on this worker process, by batch.
_PREPARED: Dict[str, Renderer] = {}


def _worker_threads() -> Optional[int]:
    try:
        from distributed import get_worker

        return int(get_worker().state.nthreads)
    except (ImportError, ValueError, AttributeError):
        return None


def _render_chunk(
    volume: Volume,
    rots: List[Any],
    batch: str,
    method: str,
    options: Dict[str, Any],
    size: Tuple[int, int],
    pixel: Tuple[float, float],
    depth: float,
) -> np.ndarray:
    renderer = _PREPARED.get(batch)
    if renderer is None:
        opts = dict(options)
        if "threads" not in opts:
            opts["threads"] = _worker_threads()
        renderer = Renderer(volume, method, **opts)
        _PREPARED[batch] = renderer
    return renderer.render_many(rots, size=size, pixel=pixel, depth=depth)


def _forget(batch: str) -> None:
    _PREPARED.pop(batch, None)


def render_many(
    volume: Volume,
    method: str,
    rots: Sequence[Any],
    client: Optional[Any] = None,
    chunk: int = 32,
    *,
    size: Optional[Union[int, Tuple[int, int]]] = None,
    pixel: Optional[Union[float, Tuple[float, float]]] = None,
    depth: float = 0.0,
    **options: Any,
) -> np.ndarray:
    """Renders ``rots`` on the cluster of ``client`` (default: the current client), ``chunk``
    views a task: a float32 array ``(K, M2, M1)`` equal to
    ``Renderer(volume, method, **options).render_many(rots, size=size, pixel=pixel, depth=depth)``.

    ``options`` are :class:`ffp.Renderer`'s; ``threads`` defaults to each worker's thread count.
    """
    from distributed import get_client

    if chunk < 1:
        raise ValueError(f"chunk {chunk} must be at least 1")
    rots = [np.asarray(r, dtype=float).tolist() for r in rots]
    if not rots:
        raise ValueError("rots is empty: give at least one rotation")
    if not isinstance(volume, Volume):
        raise TypeError("volume must be an ffp.Volume")
    # Refuse a bad method or option here, with the caller's traceback, before the volume
    # travels: the same options on a tiny volume.
    Renderer(Volume(np.ones((4, 4, 4), np.float32)), method, **{**options, "threads": 1})
    m, p = lattice(volume, rots, size=size, pixel=pixel)
    client = client if client is not None else get_client()
    batch = uuid.uuid4().hex
    shared = client.scatter(volume, broadcast=True, hash=False)
    parts = [rots[k : k + chunk] for k in range(0, len(rots), chunk)]
    futures = [
        client.submit(
            _render_chunk, shared, part, batch, method, options, m, p, depth, pure=False
        )
        for part in parts
    ]
    try:
        stacks = client.gather(futures)
    finally:
        client.run(_forget, batch)
        client.cancel([shared])
    return np.concatenate(stacks, axis=0)
