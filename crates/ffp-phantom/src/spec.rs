//! Phantom specifications as CONVENTIONS.md writes them: `phantom:NAME[:N1xN2xN3[:D1xD2xD3]]`.
//!
//! One number `N` means `NxNxN`; the size defaults to [`DEFAULT_SIZE`] on every axis and the spacing to
//! 1 mm. A single spacing number `D` means `DxDxD`. Names and the `x` separators ignore ASCII case.

use ffp_core::{Dims, Spacing, Volume};

use crate::PhantomError;
use crate::phantom::{Phantom, Scene};

/// Voxels per axis when a specification gives no size.
pub const DEFAULT_SIZE: usize = 128;

/// A parsed phantom specification: which phantom, at what size and spacing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhantomSpec {
    /// The phantom.
    pub phantom: Phantom,
    /// Volume dimensions.
    pub dims: Dims,
    /// Voxel spacing (mm).
    pub spacing: Spacing,
}

impl PhantomSpec {
    /// The prefix that marks a phantom among volume inputs.
    pub const PREFIX: &'static str = "phantom:";

    /// Whether `input` names a phantom rather than a file (it starts with `phantom:`).
    #[must_use]
    pub fn is_spec(input: &str) -> bool {
        input
            .trim()
            .get(..Self::PREFIX.len())
            .is_some_and(|p| p.eq_ignore_ascii_case(Self::PREFIX))
    }

    /// Parses `phantom:NAME[:SIZE[:SPACING]]`.
    ///
    /// # Errors
    /// [`PhantomError::NotASpec`], [`PhantomError::UnknownName`], [`PhantomError::BadSize`],
    /// [`PhantomError::BadSpacing`] or [`PhantomError::TooManyFields`], each naming the bad part.
    pub fn parse(input: &str) -> Result<Self, PhantomError> {
        let text = input.trim();
        if !Self::is_spec(text) {
            return Err(PhantomError::NotASpec(input.to_owned()));
        }
        let mut fields = text[Self::PREFIX.len()..].split(':');
        let phantom = Phantom::from_name(fields.next().unwrap_or_default())?;
        let dims = fields
            .next()
            .map_or_else(|| Ok(default_dims()), parse_size)?;
        let spacing = fields
            .next()
            .map_or_else(|| Ok(Spacing::isotropic_mm(1.0)), parse_spacing)?;
        if fields.next().is_some() {
            return Err(PhantomError::TooManyFields(input.to_owned()));
        }
        Ok(Self {
            phantom,
            dims,
            spacing,
        })
    }

    /// The phantom placed in this volume (see [`Phantom::scene`]).
    #[must_use]
    pub fn scene(&self) -> Scene {
        self.phantom.scene(self.dims, self.spacing)
    }

    /// Generates the volume (see [`Phantom::generate`]).
    ///
    /// # Errors
    /// [`PhantomError::Core`] if the volume does not fit in memory.
    pub fn generate(&self) -> Result<Volume<f32>, PhantomError> {
        self.phantom.generate(self.dims, self.spacing)
    }

    /// [`PhantomSpec::generate`] within the memory budget of `limits`.
    ///
    /// # Errors
    /// [`PhantomError::Core`] if the volume does not fit the budget.
    pub fn generate_within(&self, limits: &ffp_core::Limits) -> Result<Volume<f32>, PhantomError> {
        self.phantom
            .generate_within(self.dims, self.spacing, limits)
    }
}

/// The canonical form, `phantom:NAME:N1xN2xN3:D1xD2xD3`, which parses back to the same value.
impl std::fmt::Display for PhantomSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [n1, n2, n3] = self.dims.get();
        let [d1, d2, d3] = self.spacing.mm();
        write!(
            f,
            "{}{}:{n1}x{n2}x{n3}:{d1}x{d2}x{d3}",
            Self::PREFIX,
            self.phantom
        )
    }
}

impl std::str::FromStr for PhantomSpec {
    type Err = PhantomError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s)
    }
}

fn default_dims() -> Dims {
    // 128^3 elements can neither overflow nor be zero, so this cannot fail.
    #[allow(clippy::expect_used)]
    Dims::new([DEFAULT_SIZE; 3]).expect("128^3 is a valid size")
}

/// Splits `N` or `N1xN2xN3` (separator `x` or `X`) into three parts, repeating a single one.
fn three_parts(text: &str) -> Option<[&str; 3]> {
    let parts: Vec<&str> = text.split(['x', 'X']).collect();
    match parts[..] {
        [one] => Some([one; 3]),
        [a, b, c] => Some([a, b, c]),
        _ => None,
    }
}

/// Parses a size, `N` or `N1xN2xN3` (positive integers), as used by `--size` and specifications.
///
/// # Errors
/// [`PhantomError::BadSize`] saying what is wrong.
pub fn parse_size(text: &str) -> Result<Dims, PhantomError> {
    let bad = |reason: String| PhantomError::BadSize {
        text: text.to_owned(),
        reason,
    };
    let parts = three_parts(text.trim()).ok_or_else(|| bad("not 1 or 3 numbers".to_owned()))?;
    let mut n = [0usize; 3];
    for (out, part) in n.iter_mut().zip(parts) {
        *out = part
            .trim()
            .parse()
            .map_err(|_| bad(format!("'{part}' is not a whole number")))?;
        if *out == 0 {
            return Err(bad("a size of 0".to_owned()));
        }
    }
    Dims::new(n).map_err(|e| bad(e.to_string()))
}

/// Parses a spacing in mm, `D` or `D1xD2xD3` (positive finite numbers), as used by `--spacing` and
/// specifications.
///
/// # Errors
/// [`PhantomError::BadSpacing`] saying what is wrong.
pub fn parse_spacing(text: &str) -> Result<Spacing, PhantomError> {
    let bad = |reason: String| PhantomError::BadSpacing {
        text: text.to_owned(),
        reason,
    };
    let parts = three_parts(text.trim()).ok_or_else(|| bad("not 1 or 3 numbers".to_owned()))?;
    let mut d = [0f64; 3];
    for (out, part) in d.iter_mut().zip(parts) {
        *out = part
            .trim()
            .parse()
            .map_err(|_| bad(format!("'{part}' is not a number")))?;
        if !(out.is_finite() && *out > 0.0) {
            return Err(bad(format!("{out} mm is not positive and finite")));
        }
    }
    Spacing::new(d).map_err(|e| bad(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn good_specifications() {
        let s = PhantomSpec::parse("phantom:shepp-logan").unwrap();
        assert_eq!(s.phantom, Phantom::SheppLogan);
        assert_eq!(s.dims.get(), [128; 3]);
        assert_eq!(s.spacing.mm(), [1.0; 3]);

        let s = PhantomSpec::parse("phantom:shepp-logan:256").unwrap();
        assert_eq!(s.dims.get(), [256; 3]);

        let s: PhantomSpec = "phantom:vessels:256x256x96:0.7x0.7x1.4".parse().unwrap();
        assert_eq!(s.phantom, Phantom::Vessels);
        assert_eq!(s.dims.get(), [256, 256, 96]);
        assert_eq!(s.spacing.mm(), [0.7, 0.7, 1.4]);

        let s = PhantomSpec::parse("  Phantom:CT-Head:64X32x16:0.5  ").unwrap();
        assert_eq!(s.phantom, Phantom::CtHead);
        assert_eq!(s.dims.get(), [64, 32, 16]);
        assert_eq!(s.spacing.mm(), [0.5; 3]);
    }

    #[test]
    fn display_round_trips() {
        for text in [
            "phantom:blobs",
            "phantom:vessels:256x256x96:0.7x0.7x1.4",
            "phantom:ct-head-padded:5:0.1x2x3e-1",
        ] {
            let s = PhantomSpec::parse(text).unwrap();
            let again = PhantomSpec::parse(&s.to_string()).unwrap();
            assert_eq!(s, again, "{text} -> {s}");
        }
        assert_eq!(
            PhantomSpec::parse("phantom:blobs:64").unwrap().to_string(),
            "phantom:blobs:64x64x64:1x1x1"
        );
    }

    #[test]
    fn bad_specifications() {
        let cases = [
            ("shepp-logan:128", "not a phantom"),
            ("phantom:", "unknown phantom ''"),
            ("phantom:sheep", "known phantoms: shepp-logan, blobs"),
            ("phantom:blobs:0", "a size of 0"),
            ("phantom:blobs:64x64", "not 1 or 3 numbers"),
            ("phantom:blobs:64x64x64x2", "not 1 or 3 numbers"),
            ("phantom:blobs:-4", "'-4' is not a whole number"),
            ("phantom:blobs:6.5", "'6.5' is not a whole number"),
            ("phantom:blobs:", "'' is not a whole number"),
            (
                "phantom:blobs:99999999999x99999999999x99999999999",
                "overflow",
            ),
            ("phantom:blobs:64:0", "not positive"),
            ("phantom:blobs:64:1x-1x1", "not positive"),
            ("phantom:blobs:64:1xnanx1", "not positive"),
            ("phantom:blobs:64:inf", "not positive"),
            ("phantom:blobs:64:1x1", "not 1 or 3 numbers"),
            ("phantom:blobs:64:abc", "'abc' is not a number"),
            ("phantom:blobs:64:1:extra", "too many fields"),
        ];
        for (text, needle) in cases {
            let err = PhantomSpec::parse(text).unwrap_err();
            let msg = err.to_string();
            assert!(msg.contains(needle), "{text}: {msg}");
        }
        assert!(matches!(
            PhantomSpec::parse("phantom:blobs:64x64"),
            Err(PhantomError::BadSize { .. })
        ));
        assert!(matches!(
            PhantomSpec::parse("phantom:blobs:64:0"),
            Err(PhantomError::BadSpacing { .. })
        ));
    }

    #[test]
    fn recognises_inputs() {
        assert!(PhantomSpec::is_spec("phantom:blobs"));
        assert!(PhantomSpec::is_spec("PHANTOM:blobs"));
        assert!(!PhantomSpec::is_spec("head.nii.gz"));
        assert!(!PhantomSpec::is_spec("phan"));
    }

    #[test]
    fn size_and_spacing_alone() {
        assert_eq!(parse_size("7").unwrap().get(), [7; 3]);
        assert_eq!(parse_size(" 3x4x5 ").unwrap().get(), [3, 4, 5]);
        assert_eq!(parse_spacing("0.25x0.5x2").unwrap().mm(), [0.25, 0.5, 2.0]);
        assert!(parse_spacing("0x1x1").is_err());
    }
}
