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
prepares one renderer for the batch (the spectrum, or the ray caster's bricks), in parallel,
renders its chunks of ``chunk`` views, and drops the renderer when the batch is done. For several
batches of one volume, ``ffp.dask.prepare`` keeps the workers' renderers between them::

    with ffp.dask.prepare(vol, "ffp", client=client, tol=1e-3) as prepared:
        front = prepared.render_many([(0, a, 0) for a in range(360)])
        side = prepared.render_many([(a, 90, 0) for a in range(360)])

Every view is rendered on the lattice the whole batch needs, so the stack equals
``Renderer.render_many`` bit for bit.

The same call runs on any ``distributed`` cluster: a ``dask_jobqueue.SLURMCluster`` (or PBS,
SGE, LSF), a ``dask_kubernetes`` cluster, or ``dask-scheduler`` and ``dask-worker`` started by
hand; the workers need ``ffp`` installed (``pip install ffp``) and no shared file system.

Memory per worker: the volume (4 bytes a voxel), the renderer's preparation (for ``ffp`` the
spectrum, ``Renderer.prepare_report["prepare"]["spectrum_bytes"]``: at ``tol=1e-3`` about 6
times the volume for the Shepp-Logan phantom (64^3, 128^3), at most 16 times, half of a
twice-oversampled complex grid; for ray casting its bricks, under 1 %), and one chunk of images
(``chunk * M1 * M2 * 4`` bytes) on its way back.
"""

from __future__ import annotations

import uuid
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import Renderer, Volume, lattice

__all__ = ["render_many", "prepare", "Prepared"]

# Renderers prepared on this worker process, by batch.
_PREPARED: Dict[str, Renderer] = {}


def _worker_threads() -> Optional[int]:
    try:
        from distributed import get_worker

        return int(get_worker().state.nthreads)
    except (ImportError, ValueError, AttributeError):
        return None


def _renderer(volume: Volume, batch: str, method: str, options: Dict[str, Any]) -> Renderer:
    renderer = _PREPARED.get(batch)
    if renderer is None:
        opts = dict(options)
        if opts.get("threads") is None:
            opts["threads"] = _worker_threads()
        renderer = Renderer(volume, method, **opts)
        _PREPARED[batch] = renderer
    return renderer


def _prepare(volume: Volume, batch: str, method: str, options: Dict[str, Any]) -> Dict[str, Any]:
    return _renderer(volume, batch, method, options).prepare_report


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
    # A worker that joined after `prepare` prepares on its first chunk.
    renderer = _renderer(volume, batch, method, options)
    return renderer.render_many(rots, size=size, pixel=pixel, depth=depth)


def _forget(batch: str) -> None:
    _PREPARED.pop(batch, None)


def _check(volume: Volume, method: str, options: Dict[str, Any]) -> None:
    if not isinstance(volume, Volume):
        raise TypeError("volume must be an ffp.Volume")
    # Refuse a bad method or option here, with the caller's traceback, before the volume
    # travels: the same options on a tiny volume.
    Renderer(Volume(np.ones((4, 4, 4), np.float32)), method, **{**options, "threads": 1})


class Prepared:
    """A volume and method prepared on every worker of a cluster, for several batches.

    ``ffp.dask.prepare(vol, "ffp", client=client, tol=1e-3)`` sends the volume to every worker
    once and prepares a renderer on each (in parallel); :meth:`render_many` then renders any
    number of batches without preparing again; :meth:`close` (or leaving a ``with`` block)
    frees the workers' renderers and their copies of the volume.
    """

    def __init__(self, volume: Volume, method: str, client: Optional[Any] = None, **options: Any) -> None:
        from distributed import get_client

        _check(volume, method, options)
        self.volume = volume
        self.method = method
        self.options = options
        self.client = client if client is not None else get_client()
        self.batch = uuid.uuid4().hex
        self._shared = self.client.scatter(volume, broadcast=True, hash=False)
        workers = list(self.client.scheduler_info()["workers"])
        try:
            self.prepare_reports = self.client.gather(
                [
                    self.client.submit(
                        _prepare,
                        self._shared,
                        self.batch,
                        method,
                        options,
                        workers=[w],
                        allow_other_workers=False,
                        pure=False,
                    )
                    for w in workers
                ]
            )
        except BaseException:
            self.close()
            raise

    def render_many(
        self,
        rots: Sequence[Any],
        chunk: int = 32,
        *,
        size: Optional[Union[int, Tuple[int, int]]] = None,
        pixel: Optional[Union[float, Tuple[float, float]]] = None,
        depth: float = 0.0,
    ) -> np.ndarray:
        """Renders ``rots``, ``chunk`` views a task: ``(K, M2, M1)`` float32, equal to
        ``Renderer.render_many`` bit for bit."""
        if chunk < 1:
            raise ValueError(f"chunk {chunk} must be at least 1")
        rots = [np.asarray(r, dtype=float).tolist() for r in rots]
        if not rots:
            raise ValueError("rots is empty: give at least one rotation")
        m, p = lattice(self.volume, rots, size=size, pixel=pixel)
        parts = [rots[k : k + chunk] for k in range(0, len(rots), chunk)]
        futures = [
            self.client.submit(
                _render_chunk,
                self._shared,
                part,
                self.batch,
                self.method,
                self.options,
                m,
                p,
                depth,
                pure=False,
            )
            for part in parts
        ]
        return np.concatenate(self.client.gather(futures), axis=0)

    def close(self) -> None:
        """Drops the workers' renderers and their copies of the volume."""
        try:
            self.client.run(_forget, self.batch)
        finally:
            self.client.cancel([self._shared])

    def __enter__(self) -> "Prepared":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def prepare(volume: Volume, method: str, client: Optional[Any] = None, **options: Any) -> Prepared:
    """Sends ``volume`` to every worker and prepares ``method`` there: see :class:`Prepared`."""
    return Prepared(volume, method, client, **options)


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
    For several batches of one volume, :func:`prepare` once instead.
    """
    if chunk < 1:
        raise ValueError(f"chunk {chunk} must be at least 1")
    with Prepared(volume, method, client, **options) as prepared:
        return prepared.render_many(rots, chunk, size=size, pixel=pixel, depth=depth)
