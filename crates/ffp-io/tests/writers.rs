//! Every writer, checked by decoding its output with an independent decoder (the `image`, `tiff`
//! and `gif` crates' decoders, `flate2`) or byte for byte against the format's specification.

// Test helpers outside #[test] functions panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used)]

use std::fs::File;
use std::io::Read;
use std::path::PathBuf;

use ffp_core::{Dims, Spacing, Volume};
use ffp_io::{
    ImageF32, ImageWriteOptions, IoError, Lut, PngDepth, Window, WindowChoice, write_image,
    write_stack, write_volume,
};

fn out(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ffp-io-writers");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A 5x3 image whose pixel (u, v) is `u + 10 v`, so rows and columns are told apart.
fn ramp() -> ImageF32 {
    let (m1, m2) = (5, 3);
    ImageF32::new(
        [m1, m2],
        (0..m1 * m2)
            .map(|k| (k % m1 + 10 * (k / m1)) as f32)
            .collect(),
    )
    .unwrap()
}

#[test]
fn image_rejects_wrong_length() {
    assert!(ImageF32::new([2, 2], vec![0.0; 3]).is_none());
    assert!(ImageF32::new([0, 2], vec![]).is_none());
}

#[test]
fn npy_image_shape_is_rows_then_columns() {
    let img = ramp();
    let path = out("ramp.npy");
    write_image(&path, &img, &ImageWriteOptions::default()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let header_len = 10 + usize::from(u16::from_le_bytes([bytes[8], bytes[9]]));
    assert_eq!(header_len % 64, 0);
    let header = std::str::from_utf8(&bytes[10..header_len]).unwrap();
    assert!(header.contains("'shape': (3, 5)"), "{header}");
    assert!(header.contains("'descr': '<f4'"), "{header}");
    assert_eq!(bytes.len(), header_len + 4 * 15);
    // C order: element [v=1, u=2] is at 1 * 5 + 2 and holds 2 + 10.
    let at = header_len + 4 * 7;
    let v = f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    assert_eq!(v, 12.0);
    let back = ffp_io::npy::read_npy_f32(&path, &ffp_core::Limits::system()).unwrap();
    assert_eq!(back.shape, vec![3, 5]);
    assert_eq!(back.data, img.data());
}

#[test]
fn npy_stack_and_nan_count() {
    let mut a = ramp().into_data();
    a[4] = f32::NAN;
    let frames = vec![ImageF32::new([5, 3], a).unwrap(), ramp()];
    let path = out("stack.npy");
    let summary = write_stack(&path, &frames, &ImageWriteOptions::default()).unwrap();
    assert_eq!(summary.nan_count, 1);
    let back = ffp_io::npy::read_npy_f32(&path, &ffp_core::Limits::system()).unwrap();
    assert_eq!(back.shape, vec![2, 3, 5]);
    assert!(back.data[4].is_nan());
    assert_eq!(&back.data[15..], ramp().data());
}

#[test]
fn stack_of_mixed_sizes_is_refused() {
    let frames = vec![ramp(), ImageF32::new([1, 1], vec![0.0]).unwrap()];
    let err = write_stack(&out("mixed.npy"), &frames, &ImageWriteOptions::default()).unwrap_err();
    assert!(matches!(err, IoError::BadArgument { .. }), "{err}");
    assert!(err.to_string().contains("mixed.npy"), "{err}");
    let err = write_stack(&out("empty.gif"), &[], &ImageWriteOptions::default()).unwrap_err();
    assert!(matches!(err, IoError::BadArgument { .. }), "{err}");
}

#[test]
fn tiff_is_float_gray_and_pages() {
    use tiff::decoder::{Decoder, DecodingResult};
    use tiff::tags::Tag;
    let img = ramp();
    let path = out("ramp.tiff");
    write_image(&path, &img, &ImageWriteOptions::default()).unwrap();
    let mut dec = Decoder::new(File::open(&path).unwrap()).unwrap();
    assert_eq!(dec.dimensions().unwrap(), (5, 3));
    // SampleFormat 3 = IEEE floating point, one sample of 32 bits.
    assert_eq!(dec.get_tag_u64(Tag::SampleFormat).unwrap(), 3);
    assert_eq!(dec.get_tag_u64(Tag::SamplesPerPixel).unwrap(), 1);
    assert_eq!(dec.get_tag_u64(Tag::BitsPerSample).unwrap(), 32);
    match dec.read_image().unwrap() {
        DecodingResult::F32(v) => assert_eq!(v, img.data()),
        _ => panic!("not f32"),
    }
    assert!(!dec.more_images());

    let mut second = img.clone().into_data();
    second[0] = -1.5;
    let frames = vec![img.clone(), ImageF32::new([5, 3], second.clone()).unwrap()];
    let path = out("pages.tif");
    write_stack(&path, &frames, &ImageWriteOptions::default()).unwrap();
    let mut dec = Decoder::new(File::open(&path).unwrap()).unwrap();
    let _ = dec.read_image().unwrap();
    assert!(dec.more_images());
    dec.next_image().unwrap();
    match dec.read_image().unwrap() {
        DecodingResult::F32(v) => assert_eq!(v, second),
        _ => panic!("not f32"),
    }
}

/// The windowed 8-bit level of `x` under the window `lo..hi`, by the definition in `window.rs`.
fn level8(x: f32, lo: f64, hi: f64) -> u8 {
    (((f64::from(x) - lo) / (hi - lo)).clamp(0.0, 1.0) * 255.0).round() as u8
}

#[test]
fn png8_auto_window_row0_top_and_nan_black() {
    let mut data = ramp().into_data();
    data[0] = f32::NAN; // (u, v) = (0, 0)
    let img = ImageF32::new([5, 3], data.clone()).unwrap();
    let path = out("ramp8.png");
    let summary = write_image(&path, &img, &ImageWriteOptions::default()).unwrap();
    assert_eq!(summary.nan_count, 1);
    // Finite values run from 1 (pixel (1,0)) to 24 (pixel (4,2)).
    assert_eq!(summary.window, Some(Window::from_range(1.0, 24.0)));
    let png = image::open(&path).unwrap();
    assert_eq!(png.color(), image::ColorType::L8);
    let png = png.to_luma8();
    assert_eq!(png.dimensions(), (5, 3));
    assert_eq!(png.get_pixel(0, 0).0[0], 0);
    assert_eq!(png.get_pixel(1, 0).0[0], 0);
    assert_eq!(png.get_pixel(4, 2).0[0], 255);
    for v in 0..3u32 {
        for u in 0..5u32 {
            let x = img.at(u as usize, v as usize);
            if !x.is_nan() {
                assert_eq!(png.get_pixel(u, v).0[0], level8(x, 1.0, 24.0), "({u},{v})");
            }
        }
    }
}

#[test]
fn png16_fixed_window() {
    let img = ramp();
    let opts = ImageWriteOptions {
        window: WindowChoice::Fixed(Window {
            center: 10.0,
            width: 20.0,
        }),
        png_depth: PngDepth::Sixteen,
        ..ImageWriteOptions::default()
    };
    let path = out("ramp16.png");
    write_image(&path, &img, &opts).unwrap();
    let png = image::open(&path).unwrap();
    assert_eq!(png.color(), image::ColorType::L16);
    let png = png.to_luma16();
    // Window 0..20: value 10 (pixel (0,1)) is t = 0.5 -> round(32767.5) = 32768; 24 clips to white.
    assert_eq!(png.get_pixel(0, 1).0[0], 32768);
    assert_eq!(png.get_pixel(0, 0).0[0], 0);
    assert_eq!(png.get_pixel(4, 2).0[0], 65535);
    assert_eq!(png.get_pixel(2, 0).0[0], 6554); // t = 0.1 -> 6553.5 rounds up
}

#[test]
fn png_colour_lut() {
    let img = ramp();
    let opts = ImageWriteOptions {
        lut: Lut::rgb(|t| [ffp_test_u8(t), 0, 255 - ffp_test_u8(t)]),
        ..ImageWriteOptions::default()
    };
    let path = out("lut.png");
    write_image(&path, &img, &opts).unwrap();
    let png = image::open(&path).unwrap().to_rgb8();
    assert_eq!(png.get_pixel(0, 0).0, [0, 0, 255]);
    assert_eq!(png.get_pixel(4, 2).0, [255, 0, 0]);
    let sixteen = ImageWriteOptions {
        png_depth: PngDepth::Sixteen,
        ..opts
    };
    assert!(matches!(
        write_image(&out("lut16.png"), &img, &sixteen),
        Err(IoError::BadArgument { .. })
    ));
}

fn ffp_test_u8(t: f64) -> u8 {
    (t * 255.0).round() as u8
}

#[test]
fn bad_window_is_the_callers_fault() {
    let opts = ImageWriteOptions {
        window: WindowChoice::Fixed(Window {
            center: f64::NAN,
            width: 1.0,
        }),
        ..ImageWriteOptions::default()
    };
    let err = write_image(&out("bad.png"), &ramp(), &opts).unwrap_err();
    assert!(matches!(err, IoError::BadArgument { .. }), "{err}");
}

#[test]
fn gif_frames_share_one_gray_window() {
    let a = ramp();
    let b = ImageF32::new([5, 3], a.data().iter().map(|v| v + 24.0).collect()).unwrap();
    let path = out("cine.gif");
    let summary = write_stack(&path, &[a.clone(), b], &ImageWriteOptions::default()).unwrap();
    assert_eq!(summary.window, Some(Window::from_range(0.0, 48.0)));
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut dec = opts.read_info(File::open(&path).unwrap()).unwrap();
    assert_eq!((dec.width(), dec.height()), (5, 3));
    let palette = dec.global_palette().unwrap().to_vec();
    assert_eq!(palette.len(), 256 * 3);
    let mut frames = Vec::new();
    while let Some(f) = dec.read_next_frame().unwrap() {
        assert_eq!(f.delay, 10);
        frames.push(f.buffer.to_vec());
    }
    assert_eq!(frames.len(), 2);
    // Gray palette entry k is (k, k, k), so the index is the gray level.
    for (k, x) in a.data().iter().enumerate() {
        assert_eq!(frames[0][k], level8(*x, 0.0, 48.0));
        assert_eq!(frames[1][k], level8(*x + 24.0, 0.0, 48.0));
        let g = usize::from(frames[0][k]);
        assert_eq!(&palette[3 * g..3 * g + 3], &[frames[0][k]; 3]);
    }
}

#[test]
fn unknown_extension_names_the_supported_ones() {
    let err = write_image(&out("x.jpg"), &ramp(), &ImageWriteOptions::default()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, IoError::UnknownFormat { .. }));
    assert!(
        msg.contains("x.jpg") && msg.contains(".png") && msg.contains(".npy"),
        "{msg}"
    );
    assert!(!msg.contains('\n'));
    let err = write_stack(&out("x.png"), &[ramp()], &ImageWriteOptions::default()).unwrap_err();
    assert!(err.to_string().contains(".gif"), "{err}");
}

fn test_volume() -> Volume<f32> {
    let dims = Dims::new([4, 3, 2]).unwrap();
    Volume::from_fn(dims, Spacing::new([0.5, 2.0, 3.0]).unwrap(), |i| {
        (i[0] + 10 * i[1] + 100 * i[2]) as f32
    })
    .unwrap()
}

fn f32_at(b: &[u8], at: usize) -> f32 {
    f32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

fn i16_at(b: &[u8], at: usize) -> i16 {
    i16::from_le_bytes(b[at..at + 2].try_into().unwrap())
}

/// Checks the NIfTI-1 header fields against the specification's offsets (nifti1.h).
fn check_nifti_bytes(b: &[u8], vol: &Volume<f32>) {
    assert_eq!(i32::from_le_bytes(b[0..4].try_into().unwrap()), 348);
    assert_eq!(&b[344..348], b"n+1\0");
    let dims: Vec<i16> = (0..4).map(|k| i16_at(b, 40 + 2 * k)).collect();
    assert_eq!(dims, [3, 4, 3, 2]);
    assert_eq!(i16_at(b, 70), 16); // FLOAT32
    assert_eq!(i16_at(b, 72), 32);
    assert_eq!(
        [f32_at(b, 80), f32_at(b, 84), f32_at(b, 88)],
        [0.5, 2.0, 3.0]
    );
    assert_eq!(f32_at(b, 108), 352.0);
    assert_eq!(b[123] & 7, 2); // mm
    assert!(i16_at(b, 252) > 0 && i16_at(b, 254) > 0);
    // sform rows: diag(d), translation -floor(n/2) d = (-1, -2, -3).
    assert_eq!([f32_at(b, 280), f32_at(b, 292)], [0.5, -1.0]);
    assert_eq!([f32_at(b, 300), f32_at(b, 308)], [2.0, -2.0]);
    assert_eq!([f32_at(b, 320), f32_at(b, 324)], [3.0, -3.0]);
    assert_eq!(
        [f32_at(b, 268), f32_at(b, 272), f32_at(b, 276)],
        [-1.0, -2.0, -3.0]
    );
    assert_eq!(b.len(), 352 + 4 * 24);
    let data: Vec<f32> = (0..24).map(|k| f32_at(b, 352 + 4 * k)).collect();
    assert_eq!(data, vol.data());
}

#[test]
fn nifti_header_and_data_bytes() {
    let vol = test_volume();
    let path = out("vol.nii");
    write_volume(&path, &vol).unwrap();
    check_nifti_bytes(&std::fs::read(&path).unwrap(), &vol);

    let path = out("vol.nii.gz");
    write_volume(&path, &vol).unwrap();
    let mut b = Vec::new();
    flate2::read::GzDecoder::new(File::open(&path).unwrap())
        .read_to_end(&mut b)
        .unwrap();
    check_nifti_bytes(&b, &vol);
}

#[test]
fn volume_npy_is_slowest_axis_first() {
    let vol = test_volume();
    let path = out("vol.npy");
    write_volume(&path, &vol).unwrap();
    let back = ffp_io::npy::read_npy_f32(&path, &ffp_core::Limits::system()).unwrap();
    assert_eq!(back.shape, vec![2, 3, 4]);
    assert_eq!(back.data, vol.data());
    let err = write_volume(&out("vol.png"), &vol).unwrap_err();
    assert!(err.to_string().contains(".nii.gz"), "{err}");
}

/// NumPy itself reads the `.npy` files, where a Python with NumPy exists (`FFP_PYTHON`, the
/// project venv, or `python3`); elsewhere the byte-level tests above stand alone.
#[test]
fn npy_reads_in_numpy_if_available() {
    let candidates = [
        std::env::var("FFP_PYTHON").unwrap_or_default(),
        "/work/venv/bin/python".to_owned(),
        "python3".to_owned(),
    ];
    let Some(python) = candidates.iter().filter(|p| !p.is_empty()).find(|p| {
        std::process::Command::new(p)
            .args(["-c", "import numpy"])
            .output()
            .is_ok_and(|o| o.status.success())
    }) else {
        eprintln!("skipped: no Python with NumPy found");
        return;
    };
    let path = out("numpy.npy");
    let stack = vec![ramp(), ramp()];
    write_stack(&path, &stack, &ImageWriteOptions::default()).unwrap();
    let script = "import sys, numpy as np; a = np.load(sys.argv[1]); \
                  print(a.shape, a.dtype, a.dtype.byteorder, a[1, 2, 3])";
    let o = std::process::Command::new(python)
        .args(["-c", script, path.to_str().unwrap()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    // Frame 1, row v = 2, column u = 3 holds 3 + 10 * 2.
    assert_eq!(
        text.trim(),
        "(2, 3, 5) float32 = 23.0",
        "{text} {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn stack_percentile_window_is_over_the_finite_values_of_all_frames() {
    let frames: Vec<ImageF32> = (0..3)
        .map(|k| {
            let mut data: Vec<f32> = (0..20).map(|i| (i * 7 % 20 + 100 * k) as f32).collect();
            data[k] = f32::NAN;
            data[k + 5] = f32::INFINITY;
            ImageF32::new([5, 4], data).unwrap()
        })
        .collect();
    let all: Vec<f32> = frames.iter().flat_map(|f| f.data().to_vec()).collect();
    let opts = ImageWriteOptions {
        window: WindowChoice::Percentiles(10.0, 90.0),
        ..ImageWriteOptions::default()
    };
    let summary = write_stack(&out("pct.gif"), &frames, &opts).unwrap();
    assert_eq!(summary.window, Some(Window::percentiles(&all, 10.0, 90.0)));
    assert_eq!(summary.nan_count, 3);
}
