#!/usr/bin/env python3
"""Times the outside peers against ffp on the same volumes, views and images, and writes the JSON
that `ffp report --peers FILE.json` reads.

Peers (docs/PEERS.md says how each is lined up with docs/CONVENTIONS.md):
  RTK Joseph forward projector (sum) and RTK maximum intensity projection, parallel beam;
  VTK vtkImageReslice slab sum; scipy.ndimage.affine_transform (order 1) + sum along the ray;
  FINUFFT type 2 on the k-space plane + 2D inverse FFT (one view per call, eps = 1e-3).

Every peer renders the phantom volume written by `ffp phantom shepp-logan --size N -o x.nii`, at the
view (30, 20, 10) degrees on an N x N image of 1 mm pixels (the seed paper's Table 1 sizes), and is
compared with `ffp render` of the same file and view (relative L2): sums against our Joseph sum,
MIPs against our MIP, FINUFFT against `ffp --tol 1e-3`; sums also against `ffp --tol 5e-7`, the
exact discrete answer. Our own times come from `ffp cine --step 0 --json` in the same run.

Usage (after scripts/peers/setup.sh):
  $VENV/bin/python scripts/peers/run_peers.py --ffp target/release/ffp -o docs/report/peers.json
Not run by CI.
"""

import argparse
import datetime
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

VIEW = (30.0, 20.0, 10.0)


def rotation(a_deg, b_deg, c_deg):
    """CONVENTIONS.md's R = R1(a) R2(b) R3(c); rows r1, r2, r3 (u axis, v axis, view direction)."""
    a, b, c = (math.radians(x) for x in (a_deg, b_deg, c_deg))
    r1 = np.array([[1, 0, 0], [0, math.cos(a), math.sin(a)], [0, -math.sin(a), math.cos(a)]])
    r2 = np.array([[math.cos(b), 0, -math.sin(b)], [0, 1, 0], [math.sin(b), 0, math.cos(b)]])
    r3 = np.array([[math.cos(c), math.sin(c), 0], [-math.sin(c), math.cos(c), 0], [0, 0, 1]])
    return r1 @ r2 @ r3


def rel_l2(p, r):
    p = np.asarray(p, dtype=np.float64)
    r = np.asarray(r, dtype=np.float64)
    den = np.linalg.norm(r)
    return float(np.linalg.norm(p - r) / den) if den > 0 else float(np.linalg.norm(p))


def timed(fn, repeats, slow_s=1.5):
    """Median seconds of fn() over `repeats` runs after one warm-up (fewer runs when slow)."""
    t = time.perf_counter()
    out = fn()
    warm = time.perf_counter() - t
    runs = 1 if warm > 4 * slow_s else (2 if warm > slow_s else repeats)
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


class Ffp:
    def __init__(self, exe, work):
        self.exe = exe
        self.work = work

    def run(self, *args):
        r = subprocess.run([self.exe, *args], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"ffp {' '.join(args)}: {r.stderr.strip()}")
        return r.stdout

    def phantom(self, name, n):
        path = os.path.join(self.work, f"{name}-{n}.nii")
        if not os.path.exists(path):
            self.run("phantom", name, "--size", str(n), "-o", path)
        return path

    def render(self, vol, method, n, *extra):
        """Our image (rows v, columns u) and the `--json` facts of the render."""
        out = os.path.join(self.work, f"r-{method}-{n}-{'_'.join(extra) or 'def'}.npy")
        rot = ",".join(str(x) for x in VIEW)
        js = json.loads(self.run("render", vol, "--method", method, "--rot", rot, "--size",
                                 f"{n}x{n}", *extra, "--json", "-o", out))
        return np.load(out).astype(np.float64), js

    def cine_seconds(self, vol, method, n, frames, *extra):
        """Median per-view seconds of a turntable of `frames` views from VIEW (turning beta by
        360/frames degrees), after the first view (the warm-up). `--step 0` would give identical
        views; the ray caster's step is `--ray-step` (mm), apart from the cine's `--step` (degrees)."""
        out = os.path.join(self.work, f"c-{method}-{n}.npy")
        rot = ",".join(str(x) for x in VIEW)
        js = json.loads(self.run("cine", vol, "--method", method, "--rot", rot, "--size",
                                 f"{n}x{n}", "--frames", str(frames), *extra, "--json", "-o",
                                 out))
        each = js.get("view_ms_each") or [js["view_ms"]]
        return statistics.median(each[1:] if len(each) > 1 else each) / 1e3


# Views per turntable of our own timings (the first is a warm-up): a view's cost depends on its
# angle (up to 2x for Fourier projection, whose spectrum is read along or across its contiguous
# axis), so the median of 8 moved by up to 1.6x between runs; 24 steadies it at little cost.
TURNTABLE = 25


def geometry(n, m, d=1.0, p=1.0):
    """Voxel centre index c = floor(n/2), image centre f = floor(M/2)."""
    return n // 2, m // 2


def scipy_sum(vol, R, n, m, h=1.0):
    """affine_transform order 1, zero outside (mode constant), then sum over depth times h."""
    from scipy.ndimage import affine_transform
    r1, r2, r3 = R
    c, f = geometry(n, m)
    half = math.ceil((math.sqrt(3) * n / 2 + 2) / h)
    k = 2 * half + 1
    mat = np.stack([r1, r2, r3 * h], axis=1)  # input index = mat @ (u, v, k) + offset (d = 1 mm)
    offset = np.full(3, float(c)) - f * r1 - f * r2 - half * h * r3
    out = affine_transform(vol, mat, offset=offset, output_shape=(m, m, k), order=1,
                           mode="constant", cval=0.0, prefilter=False)
    return out.sum(axis=2).T * h  # [u, v] -> rows v, columns u


def vtk_slab_sum(vol, R, n, m, threads, h=1.0):
    import vtk
    from vtk.util import numpy_support
    r1, r2, r3 = R
    c, f = geometry(n, m)
    img = vtk.vtkImageData()
    img.SetDimensions(n, n, n)
    img.SetSpacing(1.0, 1.0, 1.0)
    img.SetOrigin(-c, -c, -c)
    flat = np.ascontiguousarray(vol.transpose(2, 1, 0)).ravel()  # x (i1) fastest
    img.GetPointData().SetScalars(numpy_support.numpy_to_vtk(flat, deep=True,
                                                             array_type=vtk.VTK_FLOAT))
    half = math.ceil((math.sqrt(3) * n / 2 + 2) / h)

    def run():
        rs = vtk.vtkImageReslice()
        rs.SetInputData(img)
        rs.SetResliceAxesDirectionCosines(*r1, *r2, *r3)
        rs.SetResliceAxesOrigin(0.0, 0.0, 0.0)
        rs.SetOutputSpacing(1.0, 1.0, h)
        rs.SetOutputOrigin(-f * 1.0, -f * 1.0, 0.0)
        rs.SetOutputExtent(0, m - 1, 0, m - 1, 0, 0)
        rs.SetInterpolationModeToLinear()
        rs.SetSlabModeToSum()
        rs.SetSlabNumberOfSlices(2 * half + 1)
        rs.SetSlabSliceSpacingFraction(1.0)
        rs.BorderOff()
        rs.SetBackgroundLevel(0.0)
        rs.SetNumberOfThreads(threads)
        rs.Update()
        out = rs.GetOutput()
        a = numpy_support.vtk_to_numpy(out.GetPointData().GetScalars())
        return a.reshape(m, m).astype(np.float64) * h

    return run


def rtk_volume(vol, n, m):
    """The volume as RTK reads it (built once: a copy of the whole volume)."""
    import itk
    c, _ = geometry(n, m)
    v = itk.image_from_array(np.ascontiguousarray(vol.transpose(2, 1, 0)).astype(np.float32))
    v.SetSpacing([1.0, 1.0, 1.0])
    v.SetOrigin([-float(c)] * 3)
    return v


def rtk_filters(vol, R, n, m, threads, kind, v=None):
    import itk
    from itk import RTK as rtk
    itk.MultiThreaderBase.SetGlobalDefaultNumberOfThreads(threads)
    c, f = geometry(n, m)
    image_type = itk.Image[itk.F, 3]
    if v is None:
        v = rtk_volume(vol, n, m)
    V = np.asarray(R).T
    out_of_plane = math.degrees(math.asin(-V[1, 2]))
    in_plane = math.degrees(math.atan2(V[1, 0], V[1, 1]))
    gantry = math.degrees(math.atan2(V[0, 2], V[2, 2]))
    geo = rtk.ThreeDCircularProjectionGeometry.New()
    sid = 4.0 * n
    geo.AddProjection(sid, 0.0, gantry, 0.0, 0.0, out_of_plane, in_plane)
    src = rtk.ConstantImageSource[image_type].New()
    src.SetOrigin([-float(f), -float(f), 0.0])
    src.SetSpacing([1.0, 1.0, 1.0])
    src.SetSize([m, m, 1])
    src.SetConstant(0.0)
    src.Update()
    proj = src.GetOutput()
    # RTK's MIP multiplies the maximum by the ray's step along the dominant axis: divide it out.
    r3 = np.asarray(R)[2]
    step = 1.0 / np.max(np.abs(r3))

    def run():
        if kind == "sum":
            flt = rtk.JosephForwardProjectionImageFilter[image_type, image_type].New()
        else:
            flt = rtk.MaximumIntensityProjectionImageFilter[image_type, image_type].New()
        flt.SetInput(0, proj)
        flt.SetInput(1, v)
        flt.SetGeometry(geo)
        flt.InPlaceOff()
        flt.Update()
        a = itk.array_from_image(flt.GetOutput())[0].astype(np.float64)
        return a / step if kind == "mip" else a

    return run


def rtk_turntable_seconds(vol, n, threads, kind, frames):
    """Median seconds per view of RTK over the views `ffp cine --frames FRAMES` renders from VIEW
    (beta turned by 360/frames degrees a view), after the first (the warm-up), as our own times
    are taken: the same views, since a view's cost depends on its angle for both."""
    v = rtk_volume(vol, n, n)
    times = []
    for i in range(frames):
        R = rotation(VIEW[0], VIEW[1] + i * 360.0 / frames, VIEW[2])
        run = rtk_filters(vol, R, n, n, threads, kind, v)
        t = time.perf_counter()
        run()
        times.append(time.perf_counter() - t)
    return statistics.median(times[1:])


def finufft_view(vol, R, n, m, eps, computed, threads):
    """The plane of `computed = [M1, M2]` samples (the size ffp computes so that the image does not
    wrap; the exact answer depends on the plane's sampling), inverse FFT, crop to m x m as ffp does."""
    import finufft
    r1, r2, _ = R
    mc1, mc2 = computed
    off1, off2 = mc1 // 2 - m // 2, mc2 // 2 - m // 2
    A, B = np.meshgrid(np.arange(mc1) - mc1 // 2, np.arange(mc2) - mc2 // 2)  # [b, a]
    k = A[..., None] * (r1 / mc1) + B[..., None] * (r2 / mc2)  # cycles per mm, d = p = 1
    inside = np.all(np.abs(k) <= 0.5 * (1 + 1e-12), axis=-1)
    theta = 2 * np.pi * k.reshape(-1, 3)
    coeffs = vol.astype(np.complex128)

    def run():
        F = finufft.nufft3d2(theta[:, 0].copy(), theta[:, 1].copy(), theta[:, 2].copy(), coeffs,
                             isign=-1, eps=eps, nthreads=threads)
        G = F.reshape(mc2, mc1) * inside
        full = np.real(np.fft.fftshift(np.fft.ifft2(np.fft.ifftshift(G))))
        return full[off2:off2 + m, off1:off1 + m]

    return run


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ffp", default="target/release/ffp", help="the ffp binary")
    ap.add_argument("--sizes", default="64,128,256", help="N of the N^3 volumes")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--slow-max", type=int, default=256,
                    help="largest N for scipy and FINUFFT (seconds to minutes per view)")
    ap.add_argument("-o", "--out", default="docs/report/peers.json")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    work = tempfile.mkdtemp(prefix="ffp-peers-")
    ffp = Ffp(args.ffp, work)
    R = rotation(*VIEW)
    rows, notes, versions = [], [], {}
    import nibabel
    import scipy
    versions["numpy"] = np.__version__
    versions["scipy"] = scipy.__version__
    have = {}
    for mod in ("itk", "vtk", "finufft"):
        try:
            m = __import__(mod)  # itk's first import is slow: outside any timing
            versions[mod] = getattr(m, "__version__", "?")
            have[mod] = True
        except Exception as e:  # noqa: BLE001 - a missing peer is a note, not a crash
            have[mod] = False
            notes.append(f"{mod} not importable ({e}); its rows are skipped")
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(l.split(":", 1)[1].strip() for l in fh if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    for n in sizes:
        print(f"N = {n}", file=sys.stderr)
        path = ffp.phantom("shepp-logan", n)
        vol = np.asarray(nibabel.load(path).dataobj, dtype=np.float32)  # [i1, i2, i3]
        ours, facts = {}, {}
        for key, method, extra in [("ffp", "ffp", ()), ("exact", "ffp", ("--tol", "5e-7")),
                                   ("sum", "sum", ()), ("sum_step1", "sum", ("--ray-step", "1")),
                                   ("mip", "mip", ())]:
            ours[key], facts[key] = ffp.render(path, method, n, *extra)
        computed = facts["ffp"].get("view", {}).get("computed_size", [n, n])
        own_s = {k: ffp.cine_seconds(path, k, n, TURNTABLE) for k in ("ffp", "sum", "mip")}
        rows.append({"peer": "ffp --tol 1e-3 (ours)", "kind": "sum", "size": n,
                     "image": [n, n], "threads": args.threads, "s_per_view": own_s["ffp"],
                     "compared_with": "ffp --tol 5e-7",
                     "rel_l2_vs_ours": rel_l2(ours["ffp"], ours["exact"]),
                     "rel_l2_vs_exact": rel_l2(ours["ffp"], ours["exact"]),
                     "ffp_s_per_view": own_s["ffp"], "ratio": 1.0,
                     "note": "ffp cine --json, median of 24 turntable views, same run"})
        for kind in ("sum", "mip"):
            rows.append({"peer": f"ffp ray-cast {kind} (ours)", "kind": kind, "size": n,
                         "image": [n, n], "threads": args.threads, "s_per_view": own_s[kind],
                         "compared_with": kind, "rel_l2_vs_ours": 0.0,
                         "rel_l2_vs_exact": rel_l2(ours[kind], ours["exact"]) if kind == "sum" else None,
                         "ffp_s_per_view": own_s["ffp"], "ratio": own_s[kind] / own_s["ffp"],
                         "note": "ffp cine --json, median of 24 turntable views, same run"})

        def add(peer, kind, threads, run, compare, note=""):
            try:
                s, img = timed(run, args.repeats)
            except Exception as e:  # noqa: BLE001 - report the peer's failure, keep the others
                notes.append(f"{peer} at {n}^3 failed: {e}")
                return
            rows.append({"peer": peer, "kind": kind, "size": n, "image": [n, n],
                         "threads": threads, "s_per_view": s, "compared_with": compare,
                         "rel_l2_vs_ours": rel_l2(img, ours[compare]),
                         "rel_l2_vs_exact": rel_l2(img, ours["exact"]) if kind == "sum" else None,
                         "ffp_s_per_view": own_s["ffp"], "ratio": s / own_s["ffp"],
                         "note": note})
            print(f"  {peer}: {s:.4f} s, vs ours {rows[-1]['rel_l2_vs_ours']:.2e}", file=sys.stderr)

        if have["itk"]:
            add("RTK Joseph forward projector", "sum", args.threads,
                rtk_filters(vol, R, n, n, args.threads, "sum"), "sum")
            rtk = rows[-1] if rows[-1]["peer"].startswith("RTK Joseph") else None
            if rtk is not None and rtk["rel_l2_vs_exact"]:
                # The comparison: ffp at an accuracy no worse than RTK's. The tolerance is
                # RTK's measured error rounded down to two digits; the row records the error ffp
                # then reaches (it must not exceed RTK's) and its time in this run.
                e = rtk["rel_l2_vs_exact"]
                unit = 10.0 ** (math.floor(math.log10(e)) - 1)
                tol = math.floor(e / unit) * unit
                tol_arg = f"{tol:.1e}"
                img, _ = ffp.render(path, "ffp", n, "--tol", tol_arg)
                err = rel_l2(img, ours["exact"])
                s_m = ffp.cine_seconds(path, "ffp", n, TURNTABLE, "--tol", tol_arg)
                rows.append({"peer": f"ffp --tol {tol_arg} (ours, RTK's accuracy)", "kind": "sum",
                             "size": n, "image": [n, n], "threads": args.threads,
                             "s_per_view": s_m, "compared_with": "ffp --tol 5e-7",
                             "rel_l2_vs_ours": err, "rel_l2_vs_exact": err,
                             "ffp_s_per_view": own_s["ffp"], "ratio": s_m / own_s["ffp"],
                             "note": "ffp cine --json, median of 24 turntable views, same run; "
                                     "tolerance = RTK's error rounded down"})
                rtk["matched_tol"] = tol
                rtk["matched_ffp_s_per_view"] = s_m
                rtk["matched_ffp_rel_l2_vs_exact"] = err
                rtk["matched_ratio"] = rtk["s_per_view"] / s_m
                print(f"  ffp --tol {tol_arg}: {s_m:.4f} s, error {err:.2e} (RTK {e:.2e}); "
                      f"RTK / ffp = {rtk['matched_ratio']:.1f}", file=sys.stderr)
                if err > e:
                    notes.append(f"at {n}^3 ffp --tol {tol_arg} reached {err:.2e}, above RTK's {e:.2e}")
            add("RTK maximum intensity projection", "mip", args.threads,
                rtk_filters(vol, R, n, n, args.threads, "mip"), "mip")
            for kind, peer in (("sum", "RTK Joseph forward projector"),
                               ("mip", "RTK maximum intensity projection")):
                s = rtk_turntable_seconds(vol, n, args.threads, kind, TURNTABLE)
                rows.append({"peer": f"{peer}, turntable", "kind": kind, "size": n,
                             "image": [n, n], "threads": args.threads, "s_per_view": s,
                             "compared_with": kind, "rel_l2_vs_ours": None,
                             "rel_l2_vs_exact": None, "ffp_s_per_view": own_s["ffp"],
                             "ratio": s / own_s["ffp"],
                             "note": "median of the 24 turntable views our own times take"})
                print(f"  {peer}, turntable: {s:.4f} s (ours {own_s[kind]:.4f} s)",
                      file=sys.stderr)
        if have["vtk"]:
            add("VTK vtkImageReslice slab sum", "sum", args.threads,
                vtk_slab_sum(vol, R, n, n, args.threads), "sum_step1",
                "1 mm slab steps, linear; compared with our sum at --ray-step 1")
        if n <= args.slow_max:
            add("scipy affine_transform order 1 + sum", "sum", 1,
                lambda: scipy_sum(vol, R, n, n), "sum_step1",
                "1 mm steps; compared with our sum at --ray-step 1")
            if have["finufft"]:
                add("FINUFFT type 2 on the plane + 2D inverse FFT", "sum", args.threads,
                    finufft_view(vol, R, n, n, 1e-3, computed, args.threads), "ffp",
                    f"eps 1e-3, one view per call, plane {computed[0]}x{computed[1]} as ffp's")
        else:
            notes.append(f"scipy and FINUFFT skipped at {n}^3 (--slow-max {args.slow_max})")
    out = {
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": f"{os.cpu_count()} threads, {cpu}, {platform.python_implementation()} "
                   f"{platform.python_version()}",
        "phantom": "shepp-logan",
        "view_deg": list(VIEW),
        "versions": versions,
        "peers": rows,
        "notes": notes + [
            "Images N x N at 1 mm (Table 1 sizes): an oblique view's corners fall outside, the same for every method.",
            "Relative L2 of a trilinear ray caster against the exact (band-limited) answer is its model error, ~1%.",
        ],
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as fh:
        json.dump(out, fh, indent=1)
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
