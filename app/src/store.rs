//! `ffp info` on an OME-Zarr store: its metadata (every level, the axes, the selections), read
//! before any voxel is, so it shows even when reading the level chosen fails or takes long.

use anyhow::Result;
use serde_json::{Value, json};

use crate::cli::InputArgs;

/// The store's metadata, if the input is an OME-Zarr store (a folder the Zarr reader takes).
///
/// # Errors
/// The reader's error for bad metadata, a level or selection the store does not have, or no level
/// within the memory budget.
pub fn describe(args: &InputArgs) -> Result<Option<ffp_io::zarr::StoreInfo>> {
    let path = std::path::Path::new(args.input.trim());
    if args.raw_dims.is_some() || !ffp_io::zarr::is_store(path) {
        return Ok(None);
    }
    Ok(Some(ffp_io::zarr::describe(
        path,
        &crate::input::read_options(args)?,
    )?))
}

/// The metadata as `ffp info` prints it, one line per level.
pub fn print(info: &ffp_io::zarr::StoreInfo) {
    let axes: Vec<String> = info
        .axes
        .iter()
        .map(|a| match &a.unit {
            Some(u) => format!("{} ({u})", a.name),
            None => a.name.clone(),
        })
        .collect();
    println!(
        "store      {} on Zarr v{}{}, {}",
        info.format,
        info.zarr_format,
        info.name
            .as_ref()
            .map_or_else(String::new, |n| format!(", image '{n}'")),
        info.dtype
    );
    println!("axes       {}", axes.join(", "));
    println!(
        "selection  channel {} of {}, time point {} of {}",
        info.channel, info.channels, info.time, info.times
    );
    // Microscopy voxels are small in mm: 9 significant digits, without the f64 noise of the
    // unit conversion (100 nm is 0.00009999999999999999 mm in binary).
    let mm = |x: f64| format!("{}", format!("{x:.8e}").parse::<f64>().unwrap_or(x));
    for (k, l) in info.levels.iter().enumerate() {
        let s = l.spacing_mm;
        println!(
            "level {k:<4} {} {}x{}x{} voxels, {} x {} x {} mm, shape {:?}, chunks {:?}, '{}'",
            if k == info.level { "*" } else { " " },
            l.dims[0],
            l.dims[1],
            l.dims[2],
            mm(s[0]),
            mm(s[1]),
            mm(s[2]),
            l.shape,
            l.chunks,
            l.path
        );
    }
}

/// The metadata as `ffp info --json` gives it, under the key `zarr`.
pub fn json(info: &ffp_io::zarr::StoreInfo) -> Value {
    json!({
        "format": info.format,
        "zarr_format": info.zarr_format,
        "name": info.name,
        "dtype": info.dtype.name(),
        "axes": info.axes.iter().map(|a| json!({"name": a.name, "type": a.kind, "unit": a.unit}))
            .collect::<Vec<_>>(),
        "levels": info.levels.iter().map(|l| json!({
            "path": l.path,
            "shape": l.shape,
            "chunks": l.chunks,
            "dims": l.dims,
            "spacing": l.spacing_mm,
        })).collect::<Vec<_>>(),
        "level": info.level,
        "channels": info.channels,
        "times": info.times,
        "channel": info.channel,
        "time": info.time,
    })
}
