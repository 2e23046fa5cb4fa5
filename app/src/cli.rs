//! The command line of CONVENTIONS.md (clap). Options beyond the contract are additions, never
//! changes of meaning.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

use crate::parse;

/// ffp: fast views of 3D medical volumes by Fourier projection, ray casting and MPR.
#[derive(Debug, Parser)]
#[command(name = "ffp", version, about, long_about = None, arg_required_else_help = false)]
pub struct Cli {
    /// What to do (default: the workstation window on a built-in phantom).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Open the workstation window (the default when no subcommand is given).
    View(OpenArgs),
    /// Render one view to a file.
    Render(RenderArgs),
    /// Render a turntable of views to a stack (.npy) or an animation (.gif).
    Cine(CineArgs),
    /// Describe a volume: dimensions, spacing, type, value range, missing voxels, memory per method.
    Info(InfoArgs),
    /// Write a built-in phantom to a volume file.
    Phantom(PhantomArgs),
    /// Regenerate docs/REPORT.md: error against time, scaling, stability, speed, peers (minutes).
    Report(ReportArgs),
}

/// How a view is rendered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Transparent projection by the Fourier projection-slice theorem.
    Ffp,
    /// Transparent projection by ray casting.
    Sum,
    /// Maximum intensity projection.
    Mip,
    /// Minimum intensity projection.
    Minip,
    /// Mean along the ray inside the volume.
    Mean,
    /// An oblique slice (multiplanar reformat).
    Mpr,
}

impl Method {
    /// The name used in `--json` and messages.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Ffp => "ffp",
            Self::Sum => "sum",
            Self::Mip => "mip",
            Self::Minip => "minip",
            Self::Mean => "mean",
            Self::Mpr => "mpr",
        }
    }
}

/// An anatomical view by name, for clap's `value_parser` (`--view`).
fn anatomical_view(text: &str) -> Result<ffp_engine::AnatomicalView, String> {
    ffp_engine::AnatomicalView::parse(text).ok_or_else(|| {
        let names: Vec<_> = ffp_engine::AnatomicalView::ALL
            .iter()
            .map(|v| v.name())
            .collect();
        format!("not a side of the patient; one of {}", names.join(", "))
    })
}

/// The k-space interpolation of `--method ffp`, overriding `--tol`'s choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FfpKernel {
    /// Exponential of semicircle (the `--tol` kernel).
    Es,
    /// Kaiser-Bessel.
    Kb,
    /// Trilinear.
    Linear,
    /// Keys' cubic convolution.
    Cubic,
    /// The 1992 paper's method: trilinear, no oversampling, no deapodization.
    Paper,
}

/// Image-space interpolation for MPR and ray casting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Interp {
    /// Nearest neighbour.
    Nearest,
    /// Trilinear.
    Linear,
    /// Keys' cubic convolution (a = -1/2).
    Cubic,
}

/// Look-up tables for pictures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LutArg {
    /// Linear gray.
    Gray,
    /// The seed paper's log-plus-linear table for projections: compresses the bright end.
    LogLinear,
    /// A perceptually ordered colour map (for MIPs and differences).
    Hot,
}

/// Options shared by every command that reads a volume.
#[derive(Debug, Clone, Args)]
pub struct InputArgs {
    /// A volume file (.nii, .nii.gz, .nrrd, .nhdr, .mha, .mhd, .tif/.tiff stacks incl. ImageJ and
    /// OME-TIFF, .raw), a DICOM folder, a folder of TIFF slices, an OME-Zarr store (.zarr), or a
    /// built-in phantom
    /// `phantom:NAME[:N1xN2xN3[:D1xD2xD3]]` (shepp-logan, blobs, vessels, ct-head).
    pub input: String,
    /// Raw input: dimensions N1xN2xN3 (first index fastest).
    #[arg(long, value_name = "N1xN2xN3")]
    pub raw_dims: Option<String>,
    /// Raw input: sample type (u8, i8, u16, i16, u32, i32, f32, f64).
    #[arg(long, value_name = "TYPE")]
    pub raw_type: Option<String>,
    /// Raw input: voxel spacing in mm (D or D1xD2xD3; default 1).
    #[arg(long, value_name = "D1xD2xD3")]
    pub raw_spacing: Option<String>,
    /// Raw input: byte order (little or big; default little).
    #[arg(long, value_name = "little|big")]
    pub raw_endian: Option<String>,
    /// DICOM folder with several series: the SeriesInstanceUID to open (default: the largest);
    /// OME-TIFF with several images: the image's index, ID or Name (default: the first); OME-Zarr
    /// with several multiscales images: the image's index or name.
    #[arg(long, value_name = "UID")]
    pub series: Option<String>,
    /// Multi-channel input (RGB or multi-sample TIFF, ImageJ or OME hyperstack, OME-Zarr): the
    /// channel to read, from 0 (default 0; `ffp info` lists how many there are).
    #[arg(long, value_name = "N")]
    pub channel: Option<usize>,
    /// Hyperstack with several time points (ImageJ frames, OME SizeT, OME-Zarr): the time point,
    /// from 0 (default 0).
    #[arg(long, value_name = "T")]
    pub time: Option<usize>,
    /// OME-Zarr pyramid: the resolution level, 0 the finest (default: the finest that fits the
    /// memory budget; `ffp info` lists the levels).
    #[arg(long, value_name = "N")]
    pub level: Option<usize>,
    /// Let a NRRD `data file` or MetaImage `ElementDataFile` lie outside the header's folder
    /// (refused by default: a header from elsewhere could name any file on the machine).
    #[arg(long)]
    pub allow_outside_data: bool,
}

/// View geometry and image lattice.
#[derive(Debug, Clone, Args)]
pub struct ViewArgs {
    /// View angles alpha,beta,gamma in degrees (CONVENTIONS.md: R = R1(alpha) R2(beta) R3(gamma)).
    #[arg(
        long,
        value_name = "A,B,C",
        default_value = "0,0,0",
        allow_hyphen_values = true
    )]
    pub rot: String,
    /// An anatomical view instead of --rot, from the file's orientation: anterior, posterior,
    /// left, right, superior or inferior, the viewer at that side of the patient (anterior: the
    /// radiograph as hung, the patient's right on the image's left).
    #[arg(
        long = "view",
        value_name = "SIDE",
        conflicts_with = "rot",
        value_parser = anatomical_view
    )]
    pub anatomical: Option<ffp_engine::AnatomicalView>,
    /// Image size M1xM2 in pixels (default: just covers the projected volume box).
    #[arg(long, value_name = "M1xM2")]
    pub size: Option<String>,
    /// Pixel spacing P1xP2 (or P) in mm (default: the smallest voxel spacing).
    #[arg(long, value_name = "P1xP2", allow_hyphen_values = true)]
    pub pixel: Option<String>,
    /// Depth of the MPR plane (or the slab's centre) along the viewing direction, mm.
    #[arg(
        long,
        value_name = "T",
        default_value_t = 0.0,
        allow_hyphen_values = true,
        value_parser = parse::finite_f64
    )]
    pub depth: f64,
}

/// Renderer settings.
#[derive(Debug, Clone, Args)]
pub struct MethodArgs {
    /// Rendering method.
    #[arg(long, value_enum, default_value = "ffp")]
    pub method: Method,
    /// ffp: relative L2 error allowed against the exact discrete answer (1e-1 down to 5e-7).
    #[arg(long, value_name = "E", allow_hyphen_values = true, value_parser = parse::positive_f64)]
    pub tol: Option<f64>,
    /// ffp: k-space kernel overriding --tol's choice.
    #[arg(long, value_enum)]
    pub kernel: Option<FfpKernel>,
    /// ffp: kernel width in taps (es, kb; default 6 with --kernel).
    #[arg(long, value_name = "W")]
    pub width: Option<usize>,
    /// ffp: oversampling factor (1 to 4) overriding --tol's choice.
    #[arg(long, value_name = "S", value_parser = parse::finite_f64)]
    pub oversample: Option<f64>,
    /// ffp: do not divide the volume by the kernel's Fourier transform (with --kernel).
    #[arg(long)]
    pub no_deapodize: bool,
    /// ffp: transform the whole volume, not just the bounding box of its nonzero voxels.
    #[arg(long)]
    pub no_crop: bool,
    /// ffp: values below this become 0 before the transform.
    #[arg(long, value_name = "V", allow_hyphen_values = true, value_parser = parse::finite_f32)]
    pub threshold: Option<f32>,
    /// ffp: subtract this background level (negative results become 0) before the transform.
    #[arg(long, value_name = "V", allow_hyphen_values = true, value_parser = parse::finite_f32)]
    pub background: Option<f32>,
    /// ffp, sum, mean: map Hounsfield units to attenuation (air and scanner padding to 0, water
    /// to 1). On by default for a CT (DICOM Modality CT, or values that look like HU; `ffp info`
    /// says which).
    #[arg(long)]
    pub hu: bool,
    /// ffp, sum, mean: keep a CT's Hounsfield units (turns the CT default off).
    #[arg(long, conflicts_with = "hu")]
    pub no_hu: bool,
    /// ffp: memory the spectrum may use (bytes, or with K/M/G suffix; default 3G or less if less is free).
    #[arg(long, value_name = "BYTES")]
    pub memory: Option<String>,
    /// mpr, sum, mip, minip, mean: interpolation in image space (the ray caster offers linear and cubic).
    #[arg(long, value_enum, default_value = "linear")]
    pub interp: Interp,
    /// mpr: a thick slab of this many mm centred on the slice plane (see --slab-mode).
    #[arg(long, value_name = "MM", allow_hyphen_values = true, value_parser = parse::non_negative_f64)]
    pub slab: Option<f64>,
    /// mpr with --slab: how the slab is combined.
    #[arg(long, value_enum, default_value = "mip")]
    pub slab_mode: SlabMode,
    /// sum, mip, minip, mean: sample every MM along the ray (default: once per crossed voxel slice, Joseph's scheme).
    #[arg(long, value_name = "MM", allow_hyphen_values = true, value_parser = parse::positive_f64)]
    pub ray_step: Option<f64>,
    /// sum: band-limit the ray-cast image to the pixels, as ffp's image is: render on pixels no
    /// coarser than the voxels, then keep only the frequencies the image's pixels can hold (at
    /// pixels coarser than the voxels, a point-sampled sum aliases the finer detail).
    #[arg(long)]
    pub band_limit: bool,
    /// sum, mip, minip, mean: do not skip bricks that cannot change the result (same image, slower).
    #[arg(long)]
    pub no_skip: bool,
    /// ffp, sum: linear depth cue C from 0 to 1: points nearest the viewer weigh 1, the farthest
    /// 1 - C (CONVENTIONS.md), so front and back views differ.
    #[arg(long, value_name = "C", allow_hyphen_values = true, value_parser = parse::finite_f64)]
    pub depth_cue: Option<f64>,
    /// ffp, sum: shade by a directional light travelling along L1,L2,L3 in view coordinates (u to
    /// the right, v down the image, rays away from the viewer; default 1,1,1 with --shade).
    #[arg(long, value_name = "L1,L2,L3", allow_hyphen_values = true)]
    pub light: Option<String>,
    /// ffp, sum: shading strength in mm, how far along the gradient the light reaches (default
    /// the smallest voxel spacing with --light).
    #[arg(long, value_name = "MM", allow_hyphen_values = true, value_parser = parse::non_negative_f64)]
    pub shade: Option<f64>,
}

/// How a thick slab is combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SlabMode {
    /// Integral over the slab (value x mm).
    Sum,
    /// Maximum over the slab.
    Mip,
    /// Minimum over the slab.
    Minip,
    /// Mean over the slab.
    Mean,
}

/// How pictures are written.
#[derive(Debug, Clone, Args)]
pub struct PictureArgs {
    /// Window for PNG/GIF as CENTER,WIDTH in image units (default: min..max of the image).
    #[arg(long, value_name = "C,W", allow_hyphen_values = true)]
    pub window: Option<String>,
    /// Window for PNG/GIF from percentiles LO,HI of the image's values (e.g. 0.5,99.5).
    #[arg(long, value_name = "LO,HI", conflicts_with = "window")]
    pub percentiles: Option<String>,
    /// Look-up table for PNG/GIF.
    #[arg(long, value_enum, default_value = "gray")]
    pub lut: LutArg,
    /// Write 16-bit PNG.
    #[arg(long)]
    pub png16: bool,
}

/// `ffp render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub input: InputArgs,
    #[command(flatten)]
    pub view: ViewArgs,
    #[command(flatten)]
    pub method: MethodArgs,
    #[command(flatten)]
    pub picture: PictureArgs,
    /// Output: .npy (float32), .tif/.tiff (float32), .png or .gif (after window/level).
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
    /// Print one JSON object describing the render on standard output.
    #[arg(long)]
    pub json: bool,
}

/// `ffp cine`.
#[derive(Debug, Args)]
pub struct CineArgs {
    #[command(flatten)]
    pub input: InputArgs,
    #[command(flatten)]
    pub view: ViewArgs,
    #[command(flatten)]
    pub method: MethodArgs,
    #[command(flatten)]
    pub picture: PictureArgs,
    /// Number of views.
    #[arg(long, value_name = "K", default_value_t = 36)]
    pub frames: usize,
    /// The angle that turns: 1 (alpha), 2 (beta) or 3 (gamma). With --view the patient turns
    /// about the image's vertical axis instead (from anterior toward the patient's left).
    #[arg(
        long,
        value_name = "1|2|3",
        default_value_t = 2,
        conflicts_with = "anatomical"
    )]
    pub axis: u8,
    /// Degrees between views (default 360/K).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true, value_parser = parse::finite_f64)]
    pub step: Option<f64>,
    /// Delay between GIF frames, ms.
    #[arg(long, value_name = "MS", default_value_t = 100)]
    pub delay: u32,
    /// Output: .npy stack (K, M2, M1), multi-page .tif, or animated .gif.
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
    /// Print one JSON object describing the render on standard output.
    #[arg(long)]
    pub json: bool,
}

/// `ffp view`.
#[derive(Debug, Args)]
pub struct OpenArgs {
    /// A volume file, a DICOM folder or a built-in phantom (default: phantom:shepp-logan:128).
    pub input: Option<String>,
}

/// `ffp info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    #[command(flatten)]
    pub input: InputArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `ffp phantom`.
#[derive(Debug, Args)]
pub struct PhantomArgs {
    /// shepp-logan, blobs, vessels or ct-head.
    pub name: String,
    /// Dimensions N or N1xN2xN3.
    #[arg(long, value_name = "N1xN2xN3", default_value = "128")]
    pub size: String,
    /// Voxel spacing D or D1xD2xD3 in mm.
    #[arg(long, value_name = "D1xD2xD3", default_value = "1")]
    pub spacing: String,
    /// Output volume: .nii, .nii.gz or .npy.
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
}

/// `ffp report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The markdown file; plots and data go to `report/` beside it.
    #[arg(long, value_name = "FILE", default_value = "docs/REPORT.md")]
    pub out: PathBuf,
    /// Small sizes only: a smoke test in seconds.
    #[arg(long)]
    pub quick: bool,
    /// Largest N of an N^3 volume in sections 1, 2 and 4 (512 needs about 6 GiB); section 10
    /// always measures 256 and 512.
    #[arg(long, value_name = "N", default_value_t = 256)]
    pub max_size: usize,
    /// Include the peers' results written by scripts/peers/run_peers.py.
    #[arg(long, value_name = "FILE.json")]
    pub peers: Option<PathBuf>,
    /// Include the guided-fuzzing runs written by scripts/fuzz/run.sh (section 6; a missing file
    /// leaves the section saying how to make one).
    #[arg(
        long,
        value_name = "FILE.json",
        default_value = "docs/report/fuzz.json"
    )]
    pub fuzz: PathBuf,
    /// Include the Python package's figures written by benches/python/bench_python.py (section 8;
    /// a missing file leaves the section saying how to make one).
    #[arg(
        long,
        value_name = "FILE.json",
        default_value = "docs/report/python.json"
    )]
    pub python: PathBuf,
    /// Folder of the real MRI volumes (skipped with a note when absent).
    #[arg(long, value_name = "DIR", default_value = "../shared/data")]
    pub data: PathBuf,
}

impl ReportArgs {
    /// The report's options, with this command line for its header.
    #[must_use]
    pub fn options(&self) -> ffp_report::ReportOptions {
        let args: Vec<String> = std::env::args().skip(1).collect();
        ffp_report::ReportOptions {
            out: self.out.clone(),
            quick: self.quick,
            max_size: self.max_size,
            peers: self.peers.clone(),
            fuzz: Some(self.fuzz.clone()),
            python: Some(self.python.clone()),
            data_dir: Some(self.data.clone()),
            command: format!("ffp {}", args.join(" ")),
        }
    }
}
