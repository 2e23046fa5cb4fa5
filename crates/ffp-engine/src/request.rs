//! Methods asked for by name, with the options of the command line and the Python package, and
//! the one mapping from them to a [`Method`]. The `ffp` command line and the `ffp` Python package
//! both build a [`MethodRequest`], so that the same words mean the same rendering in both.

use std::str::FromStr;

use ffp_core::KernelSpec;
use ffp_fourier::{Accuracy, Cue, KernelFamily, Light, PrepareOptions, Preprocess};
use ffp_raycast::{Interpolation, RayMethod, RayOptions, Sampling, SamplingOptions, Skipping};

use crate::ct::CtGuess;
use crate::{EngineError, Method, Result};

/// How option names are spelled in messages: `--no-crop` on the command line, `no_crop` in
/// Python.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Spelling {
    /// `--no-crop`.
    #[default]
    Cli,
    /// `no_crop`.
    Python,
}

impl Spelling {
    /// The option `name` (snake case) as this front end spells it.
    #[must_use]
    pub fn option(self, name: &str) -> String {
        match self {
            Self::Cli => format!("--{}", name.replace('_', "-")),
            Self::Python => name.to_owned(),
        }
    }

    fn list(self, names: &[&str]) -> String {
        let names: Vec<String> = names.iter().map(|n| self.option(n)).collect();
        match names.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
            _ => names.concat(),
        }
    }
}

macro_rules! named_enum {
    ($(#[$doc:meta])* $name:ident, $what:literal { $($(#[$vdoc:meta])* $variant:ident => $text:literal),+ $(,)? }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
        pub enum $name {
            $($(#[$vdoc])* $variant),+
        }

        impl $name {
            /// Every value, in the order the help lists them.
            pub const ALL: &'static [Self] = &[$(Self::$variant),+];

            /// The name as the command line and Python spell it.
            #[must_use]
            pub fn name(self) -> &'static str {
                match self {
                    $(Self::$variant => $text),+
                }
            }
        }

        impl FromStr for $name {
            type Err = EngineError;

            fn from_str(s: &str) -> Result<Self> {
                Self::ALL
                    .iter()
                    .copied()
                    .find(|v| v.name().eq_ignore_ascii_case(s.trim()))
                    .ok_or_else(|| {
                        let all: Vec<&str> = Self::ALL.iter().map(|v| v.name()).collect();
                        EngineError::Request(format!(
                            concat!("unknown ", $what, " '{}' (one of {})"),
                            s,
                            all.join(", ")
                        ))
                    })
            }
        }
    };
}

named_enum!(
    /// The rendering methods of the command line's `--method` and Python's `method`.
    MethodName, "method" {
        /// Transparent projection by the Fourier projection-slice theorem.
        #[default]
        Ffp => "ffp",
        /// Transparent projection by ray casting.
        Sum => "sum",
        /// Maximum intensity projection.
        Mip => "mip",
        /// Minimum intensity projection.
        Minip => "minip",
        /// Mean along the ray inside the volume.
        Mean => "mean",
        /// An oblique slice (multiplanar reformat), or a thick slab with `slab`.
        Mpr => "mpr",
    }
);

named_enum!(
    /// The k-space kernels of `kernel`, overriding the tolerance's choice.
    FfpKernel, "kernel" {
        /// Exponential of semicircle (the tolerance's kernel).
        #[default]
        Es => "es",
        /// Kaiser-Bessel.
        Kb => "kb",
        /// Trilinear.
        Linear => "linear",
        /// Keys' cubic convolution.
        Cubic => "cubic",
        /// The 1992 paper's method: trilinear, no oversampling, no deapodization.
        Paper => "paper",
    }
);

named_enum!(
    /// Image-space interpolation of MPR and the ray caster (`interp`).
    Interp, "interpolation" {
        /// Nearest neighbour (MPR only).
        Nearest => "nearest",
        /// Trilinear.
        #[default]
        Linear => "linear",
        /// Keys' cubic convolution (a = -1/2).
        Cubic => "cubic",
    }
);

named_enum!(
    /// How a thick slab is combined (`slab_mode`).
    SlabMode, "slab mode" {
        /// Integral over the slab (value x mm).
        Sum => "sum",
        /// Maximum over the slab.
        #[default]
        Mip => "mip",
        /// Minimum over the slab.
        Minip => "minip",
        /// Mean over the slab.
        Mean => "mean",
    }
);

impl SlabMode {
    fn ray_method(self) -> RayMethod {
        match self {
            Self::Sum => RayMethod::Sum,
            Self::Mip => RayMethod::Mip,
            Self::Minip => RayMethod::Minip,
            Self::Mean => RayMethod::Mean,
        }
    }
}

impl Interp {
    /// MPR's interpolation kernel.
    #[must_use]
    pub fn kernel(self) -> KernelSpec {
        match self {
            Self::Nearest => KernelSpec::Nearest,
            Self::Linear => KernelSpec::Linear,
            Self::Cubic => KernelSpec::Cubic,
        }
    }
}

/// Whether a request maps Hounsfield units to attenuation, and why
/// ([`MethodRequest::for_volume`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HuDecision {
    /// The mapping is on.
    pub on: bool,
    /// Why: "asked for", "turned off", "a CT (DICOM Modality CT)", "not a CT (...)", ...
    pub why: String,
}

/// A method by name with every option the command line and the Python package take. The
/// defaults are the command line's: `ffp` at the tolerance 1e-3, linear interpolation, Joseph
/// slices with brick skipping, slabs by maximum.
///
/// Options that do not apply to the method are refused, not ignored, by [`MethodRequest::method`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MethodRequest {
    /// The method.
    pub method: MethodName,
    /// ffp: relative L2 error allowed against the exact discrete answer (default 1e-3).
    pub tol: Option<f64>,
    /// ffp: a k-space kernel overriding the tolerance's choice.
    pub kernel: Option<FfpKernel>,
    /// ffp: kernel width in taps (es, kb; default 6 with a kernel).
    pub width: Option<usize>,
    /// ffp: oversampling factor overriding the tolerance's choice.
    pub oversample: Option<f64>,
    /// ffp: do not divide by the kernel's Fourier transform (with a kernel).
    pub no_deapodize: bool,
    /// ffp: transform the whole volume, not just the bounding box of its nonzero voxels.
    pub no_crop: bool,
    /// ffp: values below this become 0 before the transform.
    pub threshold: Option<f32>,
    /// ffp: subtract this background level (negative results become 0) before the transform.
    pub background: Option<f32>,
    /// ffp, sum, mean: map Hounsfield units to attenuation (`max(HU + 1000, 0) / 1000`). A CT
    /// gets it by default ([`MethodRequest::for_volume`]).
    pub hu: bool,
    /// Keep a CT's Hounsfield units for a transparent projection (turns the default off).
    pub no_hu: bool,
    /// ffp: bytes the spectrum may use.
    pub memory: Option<u64>,
    /// mpr and the ray caster: image-space interpolation.
    pub interp: Interp,
    /// mpr: a thick slab of this many mm around the slice plane.
    pub slab: Option<f64>,
    /// mpr with a slab: how it is combined.
    pub slab_mode: SlabMode,
    /// The ray caster: sample every this many mm (default once per crossed voxel slice).
    pub ray_step: Option<f64>,
    /// sum: band-limit the ray-cast image to the pixels, as ffp's image is.
    pub band_limit: bool,
    /// The ray caster: do not skip bricks that cannot change the result.
    pub no_skip: bool,
    /// ffp and sum: the linear depth cue `C` in `[0, 1]` (nearest points weigh 1, the farthest
    /// `1 - C`; see `ffp_fourier::cue`).
    pub depth_cue: Option<f64>,
    /// ffp and sum: shading by a directional light travelling along `(l1, l2, l3)` in view
    /// coordinates (default `(1, 1, 1)`, from the upper left and the viewer's side, when `shade`
    /// is given).
    pub light: Option<[f64; 3]>,
    /// ffp and sum: the shading's strength, mm (default the smallest voxel spacing when `light`
    /// is given).
    pub shade: Option<f64>,
}

impl MethodRequest {
    /// `method` with every option at its default.
    #[must_use]
    pub fn new(method: MethodName) -> Self {
        Self {
            method,
            ..Self::default()
        }
    }

    /// Whether the method is a transparent projection (ffp, sum, mean): the methods for which a
    /// CT's Hounsfield units are mapped to attenuation.
    #[must_use]
    pub fn is_transparent(&self) -> bool {
        matches!(
            self.method,
            MethodName::Ffp | MethodName::Sum | MethodName::Mean
        )
    }

    /// This request for a volume judged by `ct` ([`crate::ct::detect`]): the Hounsfield mapping
    /// turned on when the volume is a CT, the method a transparent projection and neither `hu`
    /// nor `no_hu` was given; with the decision and its reason, for `--json` and the status line.
    #[must_use]
    pub fn for_volume(mut self, ct: &CtGuess) -> (Self, HuDecision) {
        let why = if self.hu {
            "asked for".to_owned()
        } else if self.no_hu {
            "turned off".to_owned()
        } else if !ct.is_ct {
            format!("not a CT ({})", ct.why)
        } else if !self.is_transparent() {
            format!("a CT, kept in Hounsfield units for {}", self.method.name())
        } else {
            self.hu = true;
            format!("a CT ({})", ct.why)
        };
        let decision = HuDecision { on: self.hu, why };
        (self, decision)
    }

    /// Whether this request's method reads a mapped copy of the volume: the ray-cast `sum` and
    /// `mean` with the Hounsfield mapping (the Fourier projector maps each voxel as it
    /// transforms, without a copy). [`crate::prepare_request`] makes the copy.
    #[must_use]
    pub fn maps_volume(&self) -> bool {
        self.hu && matches!(self.method, MethodName::Sum | MethodName::Mean)
    }

    /// The Fourier projector's accuracy: the tolerance alone picks everything; a kernel (with
    /// width, oversampling, no deapodization) fixes the setting; an oversampling alone keeps the
    /// tolerance's exponential-of-semicircle kernel, as wide as the calibration table says that
    /// oversampling needs for the tolerance.
    ///
    /// # Errors
    /// [`EngineError::Request`] for options that contradict each other.
    pub fn accuracy(&self, spelling: Spelling) -> Result<Accuracy> {
        let o = |n: &str| spelling.option(n);
        let tol = self.tol.unwrap_or(1e-3);
        let Some(kernel) = self.kernel else {
            if self.width.is_some() || self.no_deapodize {
                return Err(request(format!(
                    "{} go with {} (es, kb, linear, cubic)",
                    spelling.list(&["width", "no_deapodize"]),
                    o("kernel")
                )));
            }
            return Ok(match self.oversample {
                None => Accuracy::Tolerance(tol),
                Some(sigma) => Accuracy::Manual {
                    family: KernelFamily::ExpSemicircle,
                    width: Some(ffp_fourier::accuracy::width_for(tol, sigma).map_or(6, |(w, _)| w)),
                    sigma,
                    deapodize: true,
                },
            });
        };
        if self.tol.is_some() {
            return Err(request(format!(
                "{} picks the kernel itself; give either {} or {}",
                o("tol"),
                o("tol"),
                o("kernel")
            )));
        }
        let family = match kernel {
            FfpKernel::Paper => {
                if self.width.is_some() || self.oversample.is_some() || self.no_deapodize {
                    return Err(request(format!(
                        "kernel paper is the 1992 method exactly: no {}",
                        spelling
                            .list(&["width", "oversample", "no_deapodize"])
                            .replace(" and ", " or ")
                    )));
                }
                return Ok(Accuracy::Paper);
            }
            FfpKernel::Es => KernelFamily::ExpSemicircle,
            FfpKernel::Kb => KernelFamily::KaiserBessel,
            FfpKernel::Linear => KernelFamily::Linear,
            FfpKernel::Cubic => KernelFamily::Cubic,
        };
        Ok(Accuracy::Manual {
            family,
            width: self.width,
            sigma: self.oversample.unwrap_or(2.0),
            deapodize: !self.no_deapodize,
        })
    }

    /// Whether the views are cued ([`Cue::is_plain`] of [`MethodRequest::cue`] is false; any
    /// spacing stands in for the default strength, which is never 0). A Fourier spectrum is then
    /// prepared for cued views, as the window does, so that a shaded view meets the tolerance
    /// with the depth cue on or off. A cue that `cue` refuses counts as plain here: that call
    /// reports it.
    fn cued(&self) -> bool {
        self.cue(1.0, Spelling::Cli).is_ok_and(|c| !c.is_plain())
    }

    /// The depth cue and light of this request's views, with the shading's default strength
    /// `voxel_mm` (the volume's smallest spacing), validated.
    ///
    /// # Errors
    /// [`EngineError::Request`] naming the option: a depth cue outside `[0, 1]`, a light of zero
    /// length or not finite, a negative strength, or any of them for a method they do not apply
    /// to (both apply to ffp and sum, not to the band-limited sum).
    pub fn cue(&self, voxel_mm: f64, spelling: Spelling) -> Result<Cue> {
        let o = |n: &str| spelling.option(n);
        if self.depth_cue.is_some() && !matches!(self.method, MethodName::Ffp | MethodName::Sum) {
            return Err(request(format!(
                "{} applies to the transparent projections ffp and sum",
                o("depth_cue")
            )));
        }
        let shading = self.light.is_some() || self.shade.is_some();
        if shading && !matches!(self.method, MethodName::Ffp | MethodName::Sum) {
            return Err(request(format!(
                "{} apply to the transparent projections ffp and sum",
                spelling.list(&["light", "shade"])
            )));
        }
        if (self.depth_cue.is_some() || shading) && self.band_limit {
            let given = [
                ("depth_cue", self.depth_cue.is_some()),
                ("light", self.light.is_some()),
                ("shade", self.shade.is_some()),
                ("band_limit", true),
            ];
            let names: Vec<&str> = given.iter().filter(|g| g.1).map(|g| g.0).collect();
            return Err(request(format!(
                "{} do not go together (the band limit is ffp's own; use the method ffp)",
                spelling.list(&names)
            )));
        }
        let light = shading.then(|| Light {
            direction: self.light.unwrap_or(Light::DEFAULT_DIRECTION),
            strength: self.shade.unwrap_or(voxel_mm),
        });
        let cue = Cue {
            depth_cue: self.depth_cue.unwrap_or(0.0),
            light,
        };
        cue.validate().map_err(|e| {
            let which = if !(0.0..=1.0).contains(&cue.depth_cue) {
                o("depth_cue")
            } else if e.to_string().contains("direction") {
                o("light")
            } else {
                o("shade")
            };
            request(format!("{which}: {e}"))
        })
    }

    /// The library method of this request for views at `depth_mm`, after refusing options that
    /// do not apply to the method chosen.
    ///
    /// # Errors
    /// [`EngineError::Request`] naming the option (as `spelling` spells it) and why.
    pub fn method(&self, depth_mm: f64, spelling: Spelling) -> Result<Method> {
        let o = |n: &str| spelling.option(n);
        let ffp_only = self.tol.is_some()
            || self.kernel.is_some()
            || self.oversample.is_some()
            || self.threshold.is_some()
            || self.background.is_some()
            || self.no_crop
            || self.memory.is_some();
        if ffp_only && self.method != MethodName::Ffp {
            return Err(request(format!(
                "{} apply to the method ffp only",
                spelling.list(&[
                    "tol",
                    "kernel",
                    "oversample",
                    "threshold",
                    "background",
                    "no_crop",
                    "memory"
                ])
            )));
        }
        if self.hu && self.no_hu {
            return Err(request(format!(
                "{} and {} contradict each other",
                o("hu"),
                o("no_hu")
            )));
        }
        if self.hu && !self.is_transparent() {
            return Err(request(format!(
                "{} applies to the transparent projections ffp, sum and mean (a {} keeps \
                 Hounsfield units)",
                o("hu"),
                self.method.name()
            )));
        }
        let ray_method = matches!(
            self.method,
            MethodName::Sum | MethodName::Mip | MethodName::Minip | MethodName::Mean
        );
        if (self.ray_step.is_some() || self.no_skip) && !ray_method && self.slab.is_none() {
            return Err(request(format!(
                "{} apply to the ray caster (methods sum, mip, minip, mean, or mpr with {})",
                spelling.list(&["ray_step", "no_skip"]),
                o("slab")
            )));
        }
        if self.band_limit && self.method != MethodName::Sum {
            return Err(request(format!(
                "{} applies to the method sum (a transparent projection, as ffp's)",
                o("band_limit")
            )));
        }
        if self.slab.is_some() && self.method != MethodName::Mpr {
            return Err(request(format!("{} applies to the method mpr", o("slab"))));
        }
        if !depth_mm.is_finite() {
            return Err(request(format!("{} {depth_mm} must be finite", o("depth"))));
        }
        // The command line's parser refuses these already; other callers (Python) reach here.
        if let Some(t) = self.tol
            && !(t.is_finite() && t > 0.0)
        {
            return Err(request(format!(
                "{} {t} must be a positive number",
                o("tol")
            )));
        }
        for (name, value) in [
            ("threshold", self.threshold),
            ("background", self.background),
        ] {
            if let Some(v) = value
                && !v.is_finite()
            {
                return Err(request(format!("{} {v} must be finite", o(name))));
            }
        }
        if let Some(t) = self.slab
            && !(t.is_finite() && t >= 0.0)
        {
            return Err(request(format!(
                "{} {t} must be a non-negative number of mm",
                o("slab")
            )));
        }
        Ok(match self.method {
            MethodName::Mpr => match self.slab {
                Some(thickness_mm) => Method::Slab {
                    thickness_mm,
                    mode: self.slab_mode.ray_method(),
                    sampling: self.sampling(spelling)?,
                },
                None => Method::Mpr(self.interp.kernel()),
            },
            MethodName::Ffp => {
                if depth_mm != 0.0 {
                    return Err(request(format!(
                        "{} has no meaning for a transparent projection (the method ffp)",
                        o("depth")
                    )));
                }
                Method::Ffp(PrepareOptions {
                    accuracy: self.accuracy(spelling)?,
                    preprocess: Preprocess {
                        threshold: self.threshold,
                        background: self.background,
                        hounsfield: self.hu,
                    },
                    crop_to_support: !self.no_crop,
                    depth_cue: self.cued(),
                    memory_budget: self.memory,
                    ..PrepareOptions::default()
                })
            }
            MethodName::Sum | MethodName::Mip | MethodName::Minip | MethodName::Mean => {
                if depth_mm != 0.0 {
                    return Err(request(format!(
                        "{} has no meaning for a whole-ray projection; use the method mpr with {}",
                        o("depth"),
                        o("slab")
                    )));
                }
                let method = match self.method {
                    MethodName::Sum => RayMethod::Sum,
                    MethodName::Mip => RayMethod::Mip,
                    MethodName::Minip => RayMethod::Minip,
                    _ => RayMethod::Mean,
                };
                let sampling = self.sampling(spelling)?;
                if self.band_limit {
                    Method::SumBandLimited(sampling)
                } else {
                    Method::Ray(RayOptions { method, sampling })
                }
            }
        })
    }

    /// The ray caster's sampling options.
    fn sampling(&self, spelling: Spelling) -> Result<SamplingOptions> {
        let interpolation = match self.interp {
            Interp::Linear => Interpolation::Trilinear,
            Interp::Cubic => Interpolation::Cubic,
            Interp::Nearest => {
                return Err(request(
                    "the ray caster interpolates linearly or cubically, not by nearest neighbour"
                        .to_owned(),
                ));
            }
        };
        let sampling = match self.ray_step {
            None => Sampling::Slices,
            Some(h) if h.is_finite() && h > 0.0 => Sampling::StepMm(h),
            Some(h) => {
                return Err(request(format!(
                    "{} {h} must be a positive number of mm",
                    spelling.option("ray_step")
                )));
            }
        };
        let skipping = if self.no_skip {
            Skipping::Off
        } else {
            Skipping::Bricks
        };
        Ok(SamplingOptions {
            sampling,
            interpolation,
            skipping,
        })
    }
}

fn request(message: String) -> EngineError {
    EngineError::Request(message)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ct_gets_the_hounsfield_mapping_for_transparent_methods_only() {
        let ct = CtGuess {
            is_ct: true,
            why: "DICOM Modality CT".to_owned(),
        };
        let mr = CtGuess {
            is_ct: false,
            why: "DICOM Modality MR".to_owned(),
        };
        for (method, on) in [
            (MethodName::Ffp, true),
            (MethodName::Sum, true),
            (MethodName::Mean, true),
            (MethodName::Mip, false),
            (MethodName::Minip, false),
            (MethodName::Mpr, false),
        ] {
            let (r, d) = MethodRequest::new(method).for_volume(&ct);
            assert_eq!((r.hu, d.on), (on, on), "{method:?}: {}", d.why);
            assert!(r.method(0.0, Spelling::Cli).is_ok(), "{method:?}");
            assert_eq!(r.maps_volume(), on && method != MethodName::Ffp);
            let (r, d) = MethodRequest::new(method).for_volume(&mr);
            assert!(!r.hu && !d.on && d.why == "not a CT (DICOM Modality MR)");
        }
        let off = MethodRequest {
            no_hu: true,
            ..MethodRequest::new(MethodName::Sum)
        };
        let (r, d) = off.for_volume(&ct);
        assert!(!r.hu && d.why == "turned off");
        let both = MethodRequest {
            hu: true,
            no_hu: true,
            ..MethodRequest::new(MethodName::Ffp)
        };
        let e = both.method(0.0, Spelling::Python).unwrap_err().to_string();
        assert!(e.contains("hu and no_hu contradict"), "{e}");
        let mip = MethodRequest {
            hu: true,
            ..MethodRequest::new(MethodName::Mip)
        };
        let e = mip.method(0.0, Spelling::Cli).unwrap_err().to_string();
        assert!(
            e.contains("--hu applies to the transparent projections"),
            "{e}"
        );
    }

    #[test]
    fn names_round_trip_and_unknown_names_list_the_choices() {
        for m in MethodName::ALL {
            assert_eq!(m.name().parse::<MethodName>().unwrap(), *m);
        }
        assert_eq!("MIP".parse::<MethodName>().unwrap(), MethodName::Mip);
        let e = "xray".parse::<MethodName>().unwrap_err().to_string();
        assert_eq!(
            e,
            "unknown method 'xray' (one of ffp, sum, mip, minip, mean, mpr)"
        );
        assert!("kb".parse::<FfpKernel>().is_ok());
        assert!("bilinear".parse::<Interp>().is_err());
        assert_eq!("sum".parse::<SlabMode>().unwrap(), SlabMode::Sum);
    }

    #[test]
    fn defaults_are_the_command_lines() {
        assert_eq!(
            MethodRequest::default().method(0.0, Spelling::Cli).unwrap(),
            Method::ffp(1e-3)
        );
        assert_eq!(
            MethodRequest::new(MethodName::Mip)
                .method(0.0, Spelling::Cli)
                .unwrap(),
            Method::ray(RayMethod::Mip)
        );
        assert_eq!(
            MethodRequest::new(MethodName::Mpr)
                .method(5.0, Spelling::Cli)
                .unwrap(),
            Method::mpr()
        );
    }

    #[test]
    fn options_of_other_methods_are_refused_in_the_callers_spelling() {
        let r = MethodRequest {
            no_crop: true,
            ..MethodRequest::new(MethodName::Mip)
        };
        let cli = r.method(0.0, Spelling::Cli).unwrap_err().to_string();
        let py = r.method(0.0, Spelling::Python).unwrap_err().to_string();
        assert!(cli.contains("--no-crop") && cli.contains("--tol"), "{cli}");
        assert!(py.contains("no_crop") && !py.contains("--"), "{py}");
        let depth = MethodRequest::default().method(3.0, Spelling::Python);
        assert!(depth.unwrap_err().to_string().contains("depth"));
        let both = MethodRequest {
            tol: Some(1e-3),
            kernel: Some(FfpKernel::Kb),
            ..MethodRequest::default()
        };
        assert!(both.method(0.0, Spelling::Cli).is_err());
        let paper = MethodRequest {
            kernel: Some(FfpKernel::Paper),
            oversample: Some(2.0),
            ..MethodRequest::default()
        };
        let e = paper.method(0.0, Spelling::Cli).unwrap_err().to_string();
        assert!(e.contains("--width, --oversample or --no-deapodize"), "{e}");
        let nearest_ray = MethodRequest {
            interp: Interp::Nearest,
            ..MethodRequest::new(MethodName::Sum)
        };
        assert!(nearest_ray.method(0.0, Spelling::Cli).is_err());
        let slab = MethodRequest {
            slab: Some(-1.0),
            ..MethodRequest::new(MethodName::Mpr)
        };
        assert!(slab.method(0.0, Spelling::Cli).is_err());
        let cued = |method, depth_cue, light, shade| MethodRequest {
            depth_cue,
            light,
            shade,
            ..MethodRequest::new(method)
        };
        let c = cued(MethodName::Ffp, Some(0.5), None, Some(2.0))
            .cue(0.8, Spelling::Cli)
            .unwrap();
        assert_eq!(c.depth_cue, 0.5);
        assert_eq!(c.light.unwrap().strength, 2.0);
        let c = cued(MethodName::Ffp, None, Some([0.0, 0.0, 2.0]), None)
            .cue(0.8, Spelling::Cli)
            .unwrap();
        assert_eq!(c.light.unwrap().direction, [0.0, 0.0, 1.0]);
        assert_eq!(c.light.unwrap().strength, 0.8);
        assert!(
            cued(MethodName::Sum, Some(1.0), None, None)
                .cue(1.0, Spelling::Cli)
                .unwrap()
                .light
                .is_none()
        );
        let c = cued(MethodName::Sum, Some(0.5), None, Some(1.5))
            .cue(0.8, Spelling::Cli)
            .unwrap();
        assert_eq!(c.light.unwrap().strength, 1.5);
        for (bad, word) in [
            (cued(MethodName::Mip, Some(0.5), None, None), "--depth-cue"),
            (cued(MethodName::Mip, None, None, Some(1.0)), "--light"),
            (
                MethodRequest {
                    band_limit: true,
                    ..cued(MethodName::Sum, None, Some([1.0, 0.0, 0.0]), None)
                },
                "--light and --band-limit",
            ),
            (cued(MethodName::Ffp, Some(1.5), None, None), "--depth-cue"),
            (cued(MethodName::Ffp, None, Some([0.0; 3]), None), "--light"),
            (cued(MethodName::Ffp, None, None, Some(-1.0)), "--shade"),
        ] {
            let e = bad.cue(1.0, Spelling::Cli).unwrap_err().to_string();
            assert!(e.contains(word), "{e}");
        }
        assert_eq!(
            cued(MethodName::Ffp, Some(0.3), None, None)
                .method(0.0, Spelling::Cli)
                .unwrap(),
            Method::Ffp(PrepareOptions {
                depth_cue: true,
                ..PrepareOptions::default()
            })
        );
        for (light, shade, prepared) in [
            (Some([1.0, 0.0, 0.0]), None, true),
            (None, Some(2.0), true),
            (Some([1.0, 0.0, 0.0]), Some(0.0), false),
        ] {
            let Method::Ffp(o) = cued(MethodName::Ffp, Some(0.0), light, shade)
                .method(0.0, Spelling::Cli)
                .unwrap()
            else {
                panic!()
            };
            assert_eq!(o.depth_cue, prepared, "{light:?} {shade:?}");
        }
        for bad in [
            MethodRequest {
                tol: Some(-1e-3),
                ..MethodRequest::default()
            },
            MethodRequest {
                threshold: Some(f32::NAN),
                ..MethodRequest::default()
            },
        ] {
            let e = bad.method(0.0, Spelling::Python).unwrap_err().to_string();
            assert!(e.contains("tol") || e.contains("threshold"), "{e}");
        }
    }
}
