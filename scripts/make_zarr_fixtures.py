#!/usr/bin/env python3
"""Writes the OME-Zarr fixtures of ffp-io with zarr-python and ome-zarr-py (independent writers:
the reference Zarr implementation and the OME-NGFF one), and the broken stores of tests/data/bad.

Run once, commit the output (a few KB of files):

    /work/venv/bin/pip install zarr ome-zarr
    /work/venv/bin/python scripts/make_zarr_fixtures.py

Each fixture holds v[x, y, z] = x + 10 y + 100 z (plus 1000 per channel and 2000 per time point
in the multi-channel and 5D stores; smaller steps for uint8) on a 5 x 6 x 7 grid (x, y, z: NGFF
arrays are C order, shape (z, y, x)), so an axis mix-up changes the dimensions and the values.
`tests/data/fixtures/zarr_manifest.json` records, per case, the store, the read options
(channel, time, level, memory budget) and what the writers' own reader says: the level read, its
dimensions (n1, n2, n3) = (x, y, z), the spacing in mm (NGFF scale times any multiscales-wide
scale, in the axes' units), the stored sample type and every voxel value (first index fastest),
as zarr-python reads them back (pyramid levels that ome-zarr-py computed by resizing are read,
not recomputed). ffp-io's test `fixtures.rs` compares against it. Rerunning rewrites the gzip
chunks with a new timestamp in their header (the values are the same), and adds the fuzz seeds
that `scripts/fuzz/run.sh` later folds into its minimized corpus.
"""

import json
import pathlib
import shutil

import numcodecs
import numpy as np
import zarr
from ome_zarr.format import FormatV04, FormatV05
from ome_zarr.writer import write_image, write_multiscale
from zarr.codecs import BloscCodec, GzipCodec, ZstdCodec
from fixture_expected import update_expected

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "tests" / "data" / "fixtures"
BAD = ROOT / "tests" / "data" / "bad"
SHAPE = (7, 6, 5)  # (z, y, x): n1 = 5, n2 = 6, n3 = 7
MM = {"millimeter": 1.0, "micrometer": 1e-3, "nanometer": 1e-6, None: 1e-3}
manifest = {}
bad_expect = {}


def ramp(shape=SHAPE, step=(100, 10, 1)):
    z, y, x = np.meshgrid(*(np.arange(n) for n in shape), indexing="ij")
    return (step[0] * z + step[1] * y + step[2] * x).astype(np.float64)


def flat(zyx):
    """Values in ffp's order, first index fastest: a (z, y, x) array in C order is exactly that."""
    return [float(v) for v in np.asarray(zyx, dtype=np.float64).ravel(order="C")]


def fresh(path):
    if path.exists():
        shutil.rmtree(path)
    return path


def ome_attrs(group):
    """The multiscales list: top level (0.4) or under `ome` (0.5)."""
    attrs = dict(group.attrs)
    return attrs["ome"]["multiscales"] if "ome" in attrs else attrs["multiscales"]


def spacing_of(store, level, units):
    """(d1, d2, d3) in mm of a level, from the metadata as written: (x, y, z) of its scale (times
    a multiscales-wide scale, where there is one)."""
    ms = ome_attrs(zarr.open_group(OUT / store, mode="r"))[0]
    names = [a["name"] for a in ms["axes"]]
    scale = np.ones(len(names))
    for t in ms["datasets"][level]["coordinateTransformations"]:
        if t["type"] == "scale":
            scale *= np.asarray(t["scale"], dtype=np.float64)
    for t in ms.get("coordinateTransformations", []):
        if t["type"] == "scale":
            scale *= np.asarray(t["scale"], dtype=np.float64)
    out = []
    for ax in "xyz":
        if ax in names:
            out.append(scale[names.index(ax)] * MM[units.get(ax)])
        else:
            out.append(None)
    return out


def record(key, store, level, dtype, sel=(), options=None, units=None, notes_contain=(),
           spacing=None):
    """An entry: the level's array as zarr-python reads it, `sel` picking (t, c) in front."""
    ms = ome_attrs(zarr.open_group(OUT / store, mode="r"))[0]
    path = ms["datasets"][level]["path"]
    arr = zarr.open_array(OUT / store / path, mode="r")[...]
    zyx = arr[sel] if sel else arr
    if zyx.ndim == 2:
        zyx = zyx[None]
    nz, ny, nx = zyx.shape
    if spacing is None:
        spacing = spacing_of(store, level, units or {})
    manifest[key] = {
        "file": store,
        "options": options or {},
        "level": level,
        "dims": [nx, ny, nz],
        "spacing": [float(s) for s in spacing],
        "dtype": dtype,
        "values": flat(zyx),
        "orientation": None,
        "notes_contain": list(notes_contain),
    }


def v04_zstd_u16():
    """ome-zarr-py's own writer, NGFF 0.4 on Zarr v2 (its default codec there: zstd), with the
    pyramid it computes (a second level halving y and x) and micrometre units."""
    name = "zarr_v04_zstd_u16.zarr"
    g = zarr.open_group(fresh(OUT / name), mode="w", zarr_format=2)
    units = {a: "micrometer" for a in "zyx"}
    write_image(ramp().astype(np.uint16), g, scale_factors=[2], fmt=FormatV04(), axes="zyx",
                scale={"z": 2.0, "y": 0.5, "x": 0.25}, axes_units=units,
                storage_options={"chunks": (4, 3, 3)})
    record(name, name, 0, "u16", units=units, notes_contain=["level 0 of 2"])
    record(f"{name} level 1", name, 1, "u16", options={"level": 1}, units=units,
           notes_contain=["level 1 of 2"])


def v04_blosc_i16_tczyx():
    """zarr-python's Zarr v2 arrays with Blosc/LZ4 and byte shuffle (zarr 2's default compressor),
    5D (t, c, z, y, x), nanometres, written through ome-zarr-py's write_multiscale with a pyramid
    given (every second voxel: exact values) and a multiscales-wide scale of 2 on x."""
    name = "zarr_v04_blosc_i16_tczyx.zarr"
    g = zarr.open_group(fresh(OUT / name), mode="w", zarr_format=2)
    t, c, z, y, x = np.meshgrid(*(np.arange(n) for n in (2, 3) + SHAPE), indexing="ij")
    data = (100 * z + 10 * y + x + 1000 * c + 2000 * t - 300).astype(np.int16)
    pyramid = [data, data[:, :, ::2, ::2, ::2]]
    units = {"t": "second", "z": "nanometer", "y": "nanometer", "x": "nanometer"}
    blosc = numcodecs.Blosc(cname="lz4", clevel=5, shuffle=numcodecs.Blosc.SHUFFLE)
    transforms = [[{"type": "scale", "scale": [1.0, 1.0, 300.0, 100.0, 50.0]}],
                  [{"type": "scale", "scale": [1.0, 1.0, 600.0, 200.0, 100.0]}]]
    write_multiscale(pyramid, g, fmt=FormatV04(), axes="tczyx", axes_units=units,
                     coordinate_transformations=transforms,
                     storage_options={"chunks": (1, 1, 4, 3, 3), "compressor": blosc})
    # NGFF 0.4 allows one transformation for all levels, after the levels' own.
    ms = g.attrs["multiscales"]
    ms[0]["coordinateTransformations"] = [{"type": "scale", "scale": [1.0, 1.0, 1.0, 1.0, 2.0]}]
    g.attrs["multiscales"] = ms
    arr = zarr.open_array(OUT / name / ms[0]["datasets"][0]["path"], mode="r")
    assert arr.metadata.compressor.codec_id == "blosc", arr.metadata.compressor
    record(name, name, 0, "i16", sel=(0, 0), units=units,
           notes_contain=["3 channels: read channel 0", "2 time points: read time point 0"])
    record(f"{name} c2 t1", name, 0, "i16", sel=(1, 2), options={"channel": 2, "time": 1},
           units=units)
    record(f"{name} level 1 c1", name, 1, "i16", sel=(0, 1), options={"channel": 1, "level": 1},
           units=units)


def v05_zstd_f32_czyx():
    """ome-zarr-py's default: NGFF 0.5 on Zarr v3 (zarr 3's default codec: zstd), two channels
    of float32 with halves, one level, nanometres."""
    name = "zarr_v05_zstd_f32_czyx.zarr"
    g = zarr.open_group(fresh(OUT / name), mode="w", zarr_format=3)
    data = np.stack([ramp() / 2, ramp() / 2 + 1000.5]).astype(np.float32)
    units = {"z": "nanometer", "y": "nanometer", "x": "nanometer"}
    write_image(data, g, scale_factors=[], fmt=FormatV05(), axes="czyx",
                scale={"c": 1.0, "z": 250.0, "y": 125.0, "x": 125.0}, axes_units=units,
                storage_options={"chunks": (1, 4, 4, 4)})
    arr = zarr.open_array(OUT / name / ome_attrs(g)[0]["datasets"][0]["path"], mode="r")
    assert [type(c).__name__ for c in arr.compressors] == ["ZstdCodec"], arr.compressors
    record(name, name, 0, "f32", sel=(0,), units=units, notes_contain=["2 channels"])
    record(f"{name} c1", name, 0, "f32", sel=(1,), options={"channel": 1}, units=units)


def v05_hand(name, data, dtype, chunks, units, compressors=None, shards=None, levels=1,
             fill=0, drop=None):
    """NGFF 0.5 metadata written by hand on arrays zarr-python writes (Zarr v3), levels made by
    taking every second voxel; `drop` deletes one chunk so the fill value shows."""
    g = zarr.open_group(fresh(OUT / name), mode="w", zarr_format=3)
    datasets = []
    for k in range(levels):
        level = data[:: 2**k, :: 2**k, :: 2**k]
        a = g.create_array(str(k), shape=level.shape, dtype=dtype, chunks=chunks, shards=shards,
                           compressors=compressors, fill_value=fill,
                           dimension_names=["z", "y", "x"])
        a[...] = level
        datasets.append({"path": str(k), "coordinateTransformations": [
            {"type": "scale", "scale": [2.0**k * 3.0, 2.0**k * 0.5, 2.0**k * 0.5]},
            {"type": "translation", "translation": [0.0, 0.0, 0.0]}]})
    axes = [{"name": a, "type": "space", "unit": units[a]} for a in "zyx"]
    g.attrs["ome"] = {"version": "0.5", "multiscales": [
        {"name": name, "axes": axes, "datasets": datasets}]}
    if drop is not None:
        (OUT / name / "0" / "c" / drop).unlink()
    return units


def v05_gzip_f64_missing_chunk():
    name = "zarr_v05_gzip_f64_fill.zarr"
    data = ramp() / 4
    units = v05_hand(name, data, "float64", (4, 3, 3), {"z": "millimeter", "y": "micrometer",
                     "x": "micrometer"}, compressors=[GzipCodec(level=5)], fill=-1.5,
                     drop="1/1/0")
    record(name, name, 0, "f64", units=units)
    assert manifest[name]["values"].count(-1.5) == 3 * 3 * 3, "the dropped chunk shows as fill"


def v05_sharded_u8_pyramid():
    name = "zarr_v05_sharded_u8.zarr"
    data = ramp(step=(30, 5, 1))
    units = v05_hand(name, data, "uint8", (2, 3, 3), {a: "micrometer" for a in "zyx"},
                     compressors=[ZstdCodec(level=3)], shards=(4, 6, 6), levels=3)
    record(name, name, 0, "u8", units=units, notes_contain=["level 0 of 3"])
    record(f"{name} level 2", name, 2, "u8", options={"level": 2}, units=units)
    # A budget of 900 bytes takes level 1 (4 x 3 x 3 voxels of f32 and one decoded shard of
    # 4 x 6 x 6 bytes: 288) but not level 0 (5 x 6 x 7 x 4 + 144 = 984).
    record(f"{name} budget", name, 1, "u8", options={"memory": 900}, units=units,
           notes_contain=["level 1 of 3", "memory budget"])


def v04_2d_u8():
    """A 2D image (y, x): one slice."""
    name = "zarr_v04_2d_u8.zarr"
    g = zarr.open_group(fresh(OUT / name), mode="w", zarr_format=2)
    units = {"y": "micrometer", "x": "micrometer"}
    write_image(ramp((1, 6, 5))[0].astype(np.uint8), g, scale_factors=[],
                fmt=FormatV04(), axes="yx", scale={"y": 0.5, "x": 0.25}, axes_units=units,
                storage_options={"chunks": (4, 4)})
    d = spacing_of(name, 0, units)
    record(name, name, 0, "u8", spacing=[d[0], d[1], min(d[0], d[1])], units=units,
           notes_contain=["2D"])


def plain_array_i32():
    """A plain Zarr v2 array (no OME metadata): axes taken as (z, y, x), spacing 1 mm."""
    name = "zarr_plain_i32.zarr"
    a = zarr.create_array(fresh(OUT / name), shape=SHAPE, chunks=(3, 3, 3), dtype="int32",
                          zarr_format=2)
    a[...] = (ramp() - 300).astype(np.int32)
    manifest[name] = {"file": name, "options": {}, "level": 0, "dims": [5, 6, 7],
                      "spacing": [1.0, 1.0, 1.0], "dtype": "i32",
                      "values": flat(zarr.open_array(OUT / name, mode="r")[...]),
                      "orientation": None, "notes_contain": ["no OME-Zarr metadata"]}


def small_v2(path, compressor=None):
    """A small NGFF 0.4 store on Zarr v2 (3 x 2 x 2, uint16), for the broken variants."""
    g = zarr.open_group(fresh(path), mode="w", zarr_format=2)
    a = g.create_array("0", shape=(3, 2, 2), chunks=(2, 2, 2), dtype="uint16",
                       compressors=compressor or numcodecs.Zstd(level=1))
    a[...] = np.arange(12, dtype=np.uint16).reshape(3, 2, 2) + 1
    g.attrs["multiscales"] = [{"version": "0.4", "axes": [
        {"name": a, "type": "space", "unit": "micrometer"} for a in "zyx"],
        "datasets": [{"path": "0", "coordinateTransformations": [
            {"type": "scale", "scale": [1.0, 1.0, 1.0]}]}]}]
    return path


def edit_json(path, fn):
    v = json.loads(path.read_text())
    fn(v)
    path.write_text(json.dumps(v))


def bad_stores():
    """Broken stores, each a small good one with one thing wrong, and the error kind expected."""
    def bad(name, kind, compressor=None):
        bad_expect[name] = kind
        return small_v2(BAD / name, compressor)

    p = bad("zarr_broken_json.zarr", "file")
    (p / ".zattrs").write_text((p / ".zattrs").read_text()[:40])
    p = bad("zarr_huge_shape.zarr", "limit")
    edit_json(p / "0" / ".zarray", lambda v: v.update(shape=[1 << 20, 1 << 20, 1 << 20]))
    p = bad("zarr_zero_chunk.zarr", "file")
    edit_json(p / "0" / ".zarray", lambda v: v.update(chunks=[0, 2, 2]))
    p = bad("zarr_huge_chunk.zarr", "limit")
    edit_json(p / "0" / ".zarray", lambda v: v.update(chunks=[1 << 20, 1 << 20, 1 << 20]))
    p = bad("zarr_axes_mismatch.zarr", "file")
    edit_json(p / ".zattrs", lambda v: v["multiscales"][0]["axes"].pop(0))
    p = bad("zarr_scale_length.zarr", "file")
    edit_json(p / ".zattrs", lambda v: v["multiscales"][0]["datasets"][0][
        "coordinateTransformations"][0].update(scale=[1.0, 1.0]))
    p = bad("zarr_missing_level.zarr", "file")
    edit_json(p / ".zattrs", lambda v: v["multiscales"][0]["datasets"][0].update(path="7"))
    p = bad("zarr_path_escape.zarr", "file")
    edit_json(p / ".zattrs", lambda v: v["multiscales"][0]["datasets"][0].update(
        path="../zarr_huge_shape.zarr/0"))
    p = bad("zarr_nan_scale.zarr", "file")
    # Python's json writes NaN as the bare word, which JSON does not have.
    edit_json(p / ".zattrs", lambda v: v["multiscales"][0]["datasets"][0][
        "coordinateTransformations"][0].update(scale=[1.0, float("nan"), 1.0]))
    assert "NaN" in (p / ".zattrs").read_text()
    p = bad("zarr_no_multiscales.zarr", "file")
    (p / ".zattrs").write_text('{"omero": {}}')
    p = bad("zarr_unknown_codec.zarr", "unsupported")
    edit_json(p / "0" / ".zarray", lambda v: v.update(compressor={"id": "lzma9000"}))
    p = bad("zarr_bool.zarr", "unsupported")
    edit_json(p / "0" / ".zarray", lambda v: v.update(dtype="|b1", fill_value=False))
    p = bad("zarr_truncated_chunk.zarr", "file")
    chunk = p / "0" / "0.0.0"
    chunk.write_bytes(chunk.read_bytes()[:9])
    p = bad("zarr_garbage_chunk.zarr", "file",
            numcodecs.Blosc(cname="lz4", clevel=5, shuffle=numcodecs.Blosc.SHUFFLE))
    (p / "0" / "0.0.0").write_bytes(bytes((37 * k + 11) % 256 for k in range(40)))
    p = bad("zarr_short_chunk.zarr", "file", numcodecs.Zstd(level=1))
    # A valid zstd frame of fewer bytes than a chunk holds.
    (p / "0" / "0.0.0").write_bytes(numcodecs.Zstd(level=1).encode(bytes(10)))
    # Zarr v3: broken zarr.json, and a shard whose index points outside it.
    p = fresh(BAD / "zarr_v3_broken_json.zarr")
    shutil.copytree(OUT / "zarr_v05_sharded_u8.zarr", p)
    (p / "zarr.json").write_text((p / "zarr.json").read_text()[:-30])
    bad_expect[p.name] = "file"
    p = fresh(BAD / "zarr_v3_bad_shard_index.zarr")
    shutil.copytree(OUT / "zarr_v05_sharded_u8.zarr", p)
    shard = p / "0" / "c" / "0" / "0" / "0"
    b = bytearray(shard.read_bytes())
    b[-20:] = bytes(range(200, 220))  # the index (at the end) corrupted, its checksum too
    shard.write_bytes(bytes(b))
    bad_expect[p.name] = "file"


V2_KEYS = ["0.0.0", "0.0.1", "0.1.0", "1.0.0", "1.1.1", "0/0/0", "0.0", "0.0.0.0.0"]
V3_KEYS = ["c/0/0/0", "c/0/0/1", "c/0/1/0", "c/1/0/0", "c/1/1/1", "0.0.0", "c/0/0", "c/0/0/0/0/0"]


def fuzz_seeds():
    """Seeds of the read_zarr fuzz target (layout: fuzz/fuzz_targets/zarr_store.rs): small stores
    whose dataset is `0`, each as flags, group metadata, NUL, array metadata, NUL, chunk files."""
    seeds = pathlib.Path(ROOT / "fuzz" / "corpus" / "read_zarr")
    seeds.mkdir(parents=True, exist_ok=True)
    tmp = pathlib.Path(ROOT / "fuzz" / "target" / "zarr-seeds")
    cases = {
        "seed_v2_zstd": small_v2(fresh(tmp / "a.zarr")),
        "seed_v2_blosc": small_v2(fresh(tmp / "b.zarr"), numcodecs.Blosc(cname="lz4", clevel=5)),
        "seed_v2_gzip": small_v2(fresh(tmp / "c.zarr"), numcodecs.GZip(level=5)),
    }
    for name, p in cases.items():
        write_seed(seeds / name, p, False)
    for name, shards, codecs in [("seed_v3_zstd", None, [ZstdCodec(level=1)]),
                                 ("seed_v3_gzip", None, [GzipCodec(level=1)]),
                                 ("seed_v3_blosc", None, [BloscCodec(cname="lz4")]),
                                 ("seed_v3_sharded", (2, 2, 2), [ZstdCodec(level=1)])]:
        p = fresh(tmp / f"{name}.zarr")
        g = zarr.open_group(p, mode="w", zarr_format=3)
        a = g.create_array("0", shape=(3, 2, 2), dtype="uint16", chunks=(1, 2, 2) if shards
                           else (2, 2, 2), shards=shards, compressors=codecs,
                           dimension_names=["z", "y", "x"])
        a[...] = np.arange(12, dtype=np.uint16).reshape(3, 2, 2) + 1
        g.attrs["ome"] = {"version": "0.5", "multiscales": [{"axes": [
            {"name": x, "type": "space", "unit": "micrometer"} for x in "zyx"],
            "datasets": [{"path": "0", "coordinateTransformations": [
                {"type": "scale", "scale": [2.0, 0.5, 0.5]}]}]}]}
        write_seed(seeds / name, p, True)
    shutil.rmtree(tmp)


def write_seed(file, store, v3):
    group = (store / ("zarr.json" if v3 else ".zattrs")).read_bytes()
    array = (store / "0" / ("zarr.json" if v3 else ".zarray")).read_bytes()
    out = bytearray([1 if v3 else 0]) + group + b"\0" + array + b"\0"
    for key in V3_KEYS if v3 else V2_KEYS:
        f = store / "0" / key
        data = f.read_bytes() if f.is_file() else b""
        out += len(data).to_bytes(2, "little") + data
    file.write_bytes(bytes(out))


def write_expected():
    update_expected(BAD / "expected.txt", bad_expect)


def main():
    v04_zstd_u16()
    v04_blosc_i16_tczyx()
    v05_zstd_f32_czyx()
    v05_gzip_f64_missing_chunk()
    v05_sharded_u8_pyramid()
    v04_2d_u8()
    plain_array_i32()
    bad_stores()
    write_expected()
    fuzz_seeds()
    text = json.dumps(manifest, indent=1, sort_keys=True)
    (OUT / "zarr_manifest.json").write_text(text + "\n")
    print(f"{len(manifest)} OME-Zarr fixture entries, {len(bad_expect)} broken stores")


if __name__ == "__main__":
    main()
