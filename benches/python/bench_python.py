"""The Python package's figures (issue: Python overhead per view, what Dask costs), measured in
one run on this machine, written to docs/report/python.json for `ffp report` (section 8).

    .venv/bin/python benches/python/bench_python.py [--size 256] [--views 64] [--out docs/report/python.json]

Run it after `scripts/test.sh` (which installs the package, built in release mode, into .venv).

1. Overhead: `Renderer.render(rot)` of a `--size`^3 Shepp-Logan phantom at `tol=1e-3` over a
   turntable of `--views` new angles; per view, the wall time of the Python call minus the wall
   time of the same view rendered by the engine's `Renderer::render_with` called from Rust in
   the same process (`Renderer._engine_render_ms`, interleaved view by view), as a fraction of
   the Rust call (medians). Also against the engine's own `view_ms` (which leaves out the
   image's allocation, which a Rust caller pays too).
2. Dask: `--views` views on a `LocalCluster(n_workers=2, threads_per_worker=1, processes=True)`
   against one in-process `Renderer(threads=2).render_many`: views a second of a prepared
   batch (each side warmed by one batch first), and end to end (scatter, prepare, render,
   gather) against in-process prepare plus render.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import platform
import statistics
import subprocess
import time

import numpy as np

import ffp
import ffp.dask


def _commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def _cpu() -> str:
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def overhead(vol: ffp.Volume, views: int) -> dict:
    r = ffp.Renderer(vol, "ffp", tol=1e-3)
    rots = [(0.0, 360.0 * k / views, 0.0) for k in range(views)]
    r.render((0.0, 1.0, 0.0))  # plans and buffers for the size
    walls, engine, rust = [], [], []
    for rot in rots:
        # Each view twice, interleaved: the Rust call alone (timed in Rust), then from Python.
        rust.append(r._engine_render_ms(rot))
        t0 = time.perf_counter()
        r.render(rot)
        walls.append((time.perf_counter() - t0) * 1e3)
        engine.append(r.last_report["view_ms"])
    over = [w - e for w, e in zip(walls, rust)]
    t0 = time.perf_counter()
    r.render_many(rots)
    many_ms = (time.perf_counter() - t0) * 1e3 / views
    many_engine = statistics.mean(r.last_report["view_ms_each"])
    return {
        "views": views,
        "rust_call_ms_median": statistics.median(rust),
        "view_ms_median": statistics.median(engine),
        "python_call_ms_median": statistics.median(walls),
        "overhead_ms_median": statistics.median(over),
        "overhead_fraction": statistics.median(over) / statistics.median(rust),
        "over_engine_view_ms_fraction": (statistics.median(walls) - statistics.median(engine))
        / statistics.median(engine),
        "render_many_ms_per_view": many_ms,
        "render_many_engine_ms_per_view": many_engine,
        "render_many_overhead_fraction": (many_ms - many_engine) / many_engine,
        "size": r.last_report["size"],
    }


def dask_cost(vol: ffp.Volume, views: int, repeats: int) -> dict:
    from distributed import Client, LocalCluster

    rots = [(0.0, 360.0 * k / views, 0.0) for k in range(views)]
    warm = [(10.0, 360.0 * k / views, 0.0) for k in range(views)]
    t0 = time.perf_counter()
    local = ffp.Renderer(vol, "ffp", tol=1e-3, threads=2)
    local_prepare = time.perf_counter() - t0
    local.render_many(warm)
    local_s = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        want = local.render_many(rots)
        local_s.append(time.perf_counter() - t0)
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, Client(cluster) as client:
        t0 = time.perf_counter()
        got = ffp.dask.render_many(vol, "ffp", rots, client=client, tol=1e-3)
        end_to_end = time.perf_counter() - t0
        assert np.array_equal(got, want), "the cluster's stack differs from the in-process one"
        with ffp.dask.prepare(vol, "ffp", client=client, tol=1e-3) as prepared:
            prepared.render_many(warm)
            dask_s = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                prepared.render_many(rots)
                dask_s.append(time.perf_counter() - t0)
    local_med, dask_med = statistics.median(local_s), statistics.median(dask_s)
    return {
        "views": views,
        "chunk": 32,
        "cluster": "LocalCluster(n_workers=2, threads_per_worker=1, processes=True)",
        "in_process": "Renderer(threads=2).render_many",
        "in_process_views_per_s": views / local_med,
        "dask_views_per_s": views / dask_med,
        "throughput_ratio": local_med / dask_med,
        "in_process_prepare_s": local_prepare,
        "end_to_end_in_process_s": local_prepare + local_med,
        "end_to_end_dask_s": end_to_end,
        "end_to_end_ratio": (local_prepare + local_med) / end_to_end,
        "bit_for_bit": True,
        "repeats": repeats,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--views", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="docs/report/python.json")
    a = ap.parse_args()
    vol = ffp.read(f"phantom:shepp-logan:{a.size}")
    result = {
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": _commit(),
        "machine": f"{_cpu()}, {os.cpu_count()} cores",
        "python": platform.python_version(),
        "ffp": ffp.__version__,
        "volume": f"phantom:shepp-logan:{a.size}",
        "method": "ffp tol=1e-3",
        "overhead": overhead(vol, a.views),
        "dask": dask_cost(vol, a.views, a.repeats),
    }
    out = pathlib.Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    tmp.write_text(json.dumps(result, indent=1) + "\n")
    tmp.replace(out)
    print(json.dumps(result, indent=1))


if __name__ == "__main__":  # the cluster's worker processes import this file
    main()
