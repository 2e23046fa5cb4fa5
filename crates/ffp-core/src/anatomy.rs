//! Patient orientation: the anatomical views of CONVENTIONS.md, a file's RAS+ affine read as the
//! patient directions of the array axes, the flips and axis order that bring an array closest to
//! RAS+ storage, and the orientation letters at an image's edges.
//!
//! Views are defined in the array frame (CONVENTIONS.md, Volume), and a rotation there is proper,
//! so flipped storage (LAS, whose affine has a negative determinant) cannot be shown as RAS by a
//! rotation alone. The anatomical views therefore render the volume in its closest RAS+ order
//! ([`PatientFrame::to_ras`], [`Reorder::apply`]: axes reversed or exchanged, no resampling), in
//! which every view of the anatomy is a proper rotation. The same anatomy stored as RAS, LPS or
//! LAS becomes the same array with the same centre voxel `floor(n/2)`, so its pictures are the same
//! bit for bit, not merely within a voxel (for an even size, reversing an axis alone would move the
//! centre of rotation by one voxel).
//!
//! ```
//! use ffp_core::anatomy::{AnatomicalView, PatientFrame};
//!
//! // LPS storage (DICOM's frame seen from RAS+): array axes 1 and 2 point left and posterior.
//! let lps = [[-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 2.5, 0.0], [0.0, 0.0, 0.0, 1.0]];
//! let frame = PatientFrame::from_affine(&lps)?;
//! assert_eq!(frame.code(), "LPS");
//! let reorder = frame.to_ras();
//! assert_eq!(reorder.flip, [true, true, false]);
//! let ras = frame.reordered(&reorder);
//! assert_eq!(ras.code(), "RAS");
//! let anterior = ras.rotation(AnatomicalView::Anterior)?;
//! let letters = ras.edge_letters(&anterior);
//! assert_eq!((letters.left.as_str(), letters.top.as_str()), ("R", "S"));
//! # Ok::<(), ffp_core::CoreError>(())
//! ```

use glam::{DMat3, DVec3};
use rayon::prelude::*;

use crate::{CoreError, Dims, Limits, Result, Rotation, Spacing, Volume};

/// The six standard views named by the side of the patient the viewer stands at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AnatomicalView {
    /// The radiograph as it is hung: rays anterior to posterior, superior at the top, the
    /// patient's right on the image's left.
    Anterior,
    /// From behind: rays posterior to anterior, superior at the top, the patient's right on the
    /// image's right.
    Posterior,
    /// From the patient's left: rays left to right, superior at the top, anterior on the left.
    Left,
    /// From the patient's right: rays right to left, superior at the top, anterior on the right.
    Right,
    /// From above the head: rays superior to inferior, anterior at the top, the patient's right
    /// on the image's right.
    Superior,
    /// From the feet, as axial images are read: rays inferior to superior, anterior at the top,
    /// the patient's right on the image's left.
    Inferior,
}

impl AnatomicalView {
    /// All six, in the order the window shows them.
    pub const ALL: [Self; 6] = [
        Self::Anterior,
        Self::Posterior,
        Self::Left,
        Self::Right,
        Self::Superior,
        Self::Inferior,
    ];

    /// The name on the command line (`--view anterior`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Anterior => "anterior",
            Self::Posterior => "posterior",
            Self::Left => "left",
            Self::Right => "right",
            Self::Superior => "superior",
            Self::Inferior => "inferior",
        }
    }

    /// The view of a name (any case).
    #[must_use]
    pub fn parse(text: &str) -> Option<Self> {
        let t = text.trim().to_ascii_lowercase();
        Self::ALL.into_iter().find(|v| v.name() == t)
    }

    /// `r1` (image right), `r2` (image down) and `r3` (the rays) in RAS+ patient axes. Each is a
    /// proper rotation (`r1 x r2 = r3`).
    #[must_use]
    pub fn patient_rows(self) -> [DVec3; 3] {
        let (r2, r3) = match self {
            Self::Anterior => (-DVec3::Z, -DVec3::Y),
            Self::Posterior => (-DVec3::Z, DVec3::Y),
            Self::Left => (-DVec3::Z, DVec3::X),
            Self::Right => (-DVec3::Z, -DVec3::X),
            Self::Superior => (-DVec3::Y, -DVec3::Z),
            Self::Inferior => (-DVec3::Y, DVec3::Z),
        };
        [r2.cross(r3), r2, r3]
    }
}

/// Components of a direction below this are rounding (a stored quaternion, a float32 affine) and
/// taken as zero, so that an axis-aligned scan gives exactly axis-aligned views.
pub const AXIS_SNAP: f64 = 1e-6;

/// A component of an edge's direction at least this large adds its letter (`RA`: mostly right,
/// partly anterior); smaller ones are left out, so a view within about 11 degrees of an axis shows
/// one letter.
pub const SECOND_LETTER: f64 = 0.2;

/// The patient directions (RAS+) of a volume's three array axes: column `a` of [`Self::axes`] is
/// the unit vector along array axis `a` (index `i_a` growing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatientFrame {
    axes: DMat3,
}

impl PatientFrame {
    /// Array axes taken as the patient's RAS+ axes: files without orientation and phantoms
    /// (CONVENTIONS.md: array axes as they are).
    #[must_use]
    pub fn identity() -> Self {
        Self {
            axes: DMat3::IDENTITY,
        }
    }

    /// The frame of a `world_from_voxel` affine in RAS+ (row-major 4x4, as ffp-io reads every
    /// format): its columns normalized, the nearest orthonormal matrix taken when they are sheared
    /// (a tilted gantry's slices), components below [`AXIS_SNAP`] set to zero.
    ///
    /// # Errors
    /// [`CoreError::BadOrientation`] when the affine is not finite or its axes are degenerate
    /// (a zero column, two columns nearly parallel).
    pub fn from_affine(affine: &[[f64; 4]; 4]) -> Result<Self> {
        let bad = |why: &str| CoreError::BadOrientation(format!("{why}: {affine:?}"));
        if !affine.iter().flatten().all(|x| x.is_finite()) {
            return Err(bad("the affine is not finite"));
        }
        let col = |a: usize| DVec3::new(affine[0][a], affine[1][a], affine[2][a]);
        let mut cols = [col(0), col(1), col(2)];
        for c in &mut cols {
            let len = c.length();
            if len < 1e-12 {
                return Err(bad("an array axis has no direction"));
            }
            *c /= len;
        }
        let m = DMat3::from_cols(cols[0], cols[1], cols[2]);
        if m.determinant().abs() < 1e-3 {
            return Err(bad("two array axes point (nearly) the same way"));
        }
        Ok(Self {
            axes: snapped(nearest_orthonormal(m)),
        })
    }

    /// The unit RAS+ directions of the array axes, as columns.
    #[must_use]
    pub fn axes(&self) -> DMat3 {
        self.axes
    }

    /// Whether the array axes form a right-handed frame (determinant +1): RAS, LPS, ... but not
    /// LAS, whose views need the array reordered first ([`Self::to_ras`]).
    #[must_use]
    pub fn is_proper(&self) -> bool {
        self.axes.determinant() > 0.0
    }

    /// The storage code (nibabel's `aff2axcodes`): for each array axis the letter of the patient
    /// direction it mostly points to, `RAS`, `LPS`, `LAS`, `PSR`, ...
    #[must_use]
    pub fn code(&self) -> String {
        (0..3).map(|a| dominant_letter(self.axes.col(a))).collect()
    }

    /// The flips and axis order that bring the array closest to RAS+ storage: the patient axis
    /// each array axis mostly points along, taken greedily from the largest component (as
    /// nibabel's `io_orientation` does), reversed where it points the negative way.
    #[must_use]
    pub fn to_ras(&self) -> Reorder {
        let mut source_axis = [0; 3];
        let mut flip = [false; 3];
        let (mut world_used, mut array_used) = ([false; 3], [false; 3]);
        for _ in 0..3 {
            // The largest component among the unused pairs (each round one of each is left).
            let (mut w, mut a, mut v, mut size) = (0, 0, 0.0, -1.0);
            for wi in (0..3).filter(|&wi| !world_used[wi]) {
                for ai in (0..3).filter(|&ai| !array_used[ai]) {
                    let vi = self.axes.col(ai)[wi];
                    if vi.abs() > size {
                        (w, a, v, size) = (wi, ai, vi, vi.abs());
                    }
                }
            }
            source_axis[w] = a;
            flip[w] = v < 0.0;
            world_used[w] = true;
            array_used[a] = true;
        }
        Reorder { source_axis, flip }
    }

    /// The frame of the array after `reorder`.
    #[must_use]
    pub fn reordered(&self, reorder: &Reorder) -> Self {
        let col = |w: usize| {
            let c = self.axes.col(reorder.source_axis[w]);
            if reorder.flip[w] { -c } else { c }
        };
        Self {
            axes: DMat3::from_cols(col(0), col(1), col(2)),
        }
    }

    /// The rotation (in this array's frame) of an anatomical view: rows `axes^T p_k` for the
    /// view's patient rows `p_k`.
    ///
    /// # Errors
    /// [`CoreError::BadOrientation`] when the frame is left-handed (reorder the array first with
    /// [`Self::to_ras`], whose result is right-handed for any affine within 45 degrees of the
    /// patient axes), or when even the RAS order is left-handed (an affine oblique by about 45
    /// degrees about two axes).
    pub fn rotation(&self, view: AnatomicalView) -> Result<Rotation> {
        if !self.is_proper() {
            return Err(CoreError::BadOrientation(format!(
                "the array axes ({}) are left-handed: no rotation shows them as the patient; \
                 reorder the volume to RAS first",
                self.code()
            )));
        }
        let t = self.axes.transpose();
        let rows = view.patient_rows().map(|p| (t * p).to_array());
        Rotation::from_rows(rows)
    }

    /// The patient directions at the four edges of an image of this volume at `rotation`: the
    /// right edge lies along `+r1`, the bottom along `+r2` (image rows grow downward).
    #[must_use]
    pub fn edge_letters(&self, rotation: &Rotation) -> EdgeLetters {
        let u = self.axes * rotation.u_axis();
        let v = self.axes * rotation.v_axis();
        EdgeLetters {
            left: letters(-u),
            right: letters(u),
            top: letters(-v),
            bottom: letters(v),
        }
    }
}

/// The orientation letters of the four edges of an image.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct EdgeLetters {
    /// At the left edge (column 0).
    pub left: String,
    /// At the right edge.
    pub right: String,
    /// At the top edge (row 0).
    pub top: String,
    /// At the bottom edge.
    pub bottom: String,
}

/// The letters of a patient direction (RAS+): `R`/`L`, `A`/`P`, `S`/`I` by decreasing component,
/// the first always, the others where at least [`SECOND_LETTER`] of the unit vector.
#[must_use]
pub fn letters(direction: DVec3) -> String {
    let d = direction.normalize_or_zero();
    let mut parts: Vec<(f64, char)> = (0..3)
        .map(|w| (d[w].abs(), letter(w, d[w])))
        .filter(|&(m, _)| m > 0.0)
        .collect();
    parts.sort_by(|a, b| b.0.total_cmp(&a.0));
    parts
        .iter()
        .enumerate()
        .filter(|(k, (m, _))| *k == 0 || *m >= SECOND_LETTER)
        .map(|(_, &(_, c))| c)
        .collect()
}

fn letter(world_axis: usize, sign: f64) -> char {
    let pos = sign >= 0.0;
    match (world_axis, pos) {
        (0, true) => 'R',
        (0, false) => 'L',
        (1, true) => 'A',
        (1, false) => 'P',
        (2, true) => 'S',
        _ => 'I',
    }
}

fn dominant_letter(d: DVec3) -> char {
    let w = (0..3)
        .max_by(|&a, &b| d[a].abs().total_cmp(&d[b].abs()))
        .unwrap_or(0);
    letter(w, d[w])
}

/// The orthonormal matrix nearest `m` (polar decomposition by Newton's iteration
/// `Q <- (Q + Q^-T) / 2`, quadratic from any nonsingular start; an orthonormal `m` is returned as
/// it is). Its determinant has the sign of `m`'s.
fn nearest_orthonormal(m: DMat3) -> DMat3 {
    let off = |q: DMat3| (q.transpose() * q - DMat3::IDENTITY).abs().to_cols_array();
    if off(m).iter().all(|&x| x < 1e-14) {
        return m;
    }
    let mut q = m;
    for _ in 0..60 {
        let next = (q + q.inverse().transpose()) * 0.5;
        let done = (next - q).abs().to_cols_array().iter().all(|&x| x < 1e-15);
        q = next;
        if done {
            break;
        }
    }
    q
}

/// `m` with components below [`AXIS_SNAP`] set to zero and its columns renormalized.
fn snapped(m: DMat3) -> DMat3 {
    let col = |a: usize| {
        let c = m.col(a);
        let s = DVec3::from_array(
            c.to_array()
                .map(|x| if x.abs() < AXIS_SNAP { 0.0 } else { x }),
        );
        if s == c { c } else { s.normalize_or_zero() }
    };
    DMat3::from_cols(col(0), col(1), col(2))
}

/// A reordering of a volume's array axes: new axis `w` is old axis `source_axis[w]`, reversed
/// where `flip[w]`. No voxel is resampled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reorder {
    /// The old axis each new axis takes.
    pub source_axis: [usize; 3],
    /// Whether each new axis runs against its old one.
    pub flip: [bool; 3],
}

impl Reorder {
    /// No change.
    #[must_use]
    pub fn identity() -> Self {
        Self {
            source_axis: [0, 1, 2],
            flip: [false; 3],
        }
    }

    /// Whether it leaves the array as it is.
    #[must_use]
    pub fn is_identity(&self) -> bool {
        *self == Self::identity()
    }

    /// Whether it exchanges axes (and so needs a copy of the voxels), not only reverses some.
    #[must_use]
    pub fn permutes(&self) -> bool {
        self.source_axis != [0, 1, 2]
    }

    /// What it does, for notes: `"axes 1 and 2 reversed"`, `"axes (3, 1, 2), axis 1 reversed"`.
    #[must_use]
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if self.permutes() {
            let [a, b, c] = self.source_axis.map(|a| a + 1);
            parts.push(format!("old axes ({a}, {b}, {c}) as axes 1, 2, 3"));
        }
        let flipped: Vec<String> = (0..3)
            .filter(|&w| self.flip[w])
            .map(|w| (w + 1).to_string())
            .collect();
        match flipped.len() {
            0 => {}
            1 => parts.push(format!("axis {} reversed", flipped[0])),
            2 => parts.push(format!("axes {} and {} reversed", flipped[0], flipped[1])),
            _ => parts.push("axes 1, 2 and 3 reversed".to_owned()),
        }
        if parts.is_empty() {
            "unchanged".to_owned()
        } else {
            parts.join(", ")
        }
    }

    /// The dimensions (or spacing) after reordering.
    #[must_use]
    pub fn dims<T: Copy>(&self, old: [T; 3]) -> [T; 3] {
        self.source_axis.map(|a| old[a])
    }

    /// The `world_from_voxel` affine of the reordered array (row-major 4x4) given the old one
    /// and the old dimensions: the same world point for the same voxel.
    #[must_use]
    pub fn affine(&self, old: &[[f64; 4]; 4], old_dims: [usize; 3]) -> [[f64; 4]; 4] {
        let mut new = *old;
        for (w, (&a, &flip)) in self.source_axis.iter().zip(&self.flip).enumerate() {
            let s = if flip { -1.0 } else { 1.0 };
            for (row, old_row) in new.iter_mut().zip(old).take(3) {
                row[w] = s * old_row[a];
            }
        }
        for w in (0..3).filter(|&w| self.flip[w]) {
            let a = self.source_axis[w];
            let steps = (old_dims[a] - 1) as f64;
            for r in 0..3 {
                new[r][3] += steps * old[r][a];
            }
        }
        new
    }

    /// The volume with its voxels in the new order: reversals in place in the volume's own vector
    /// (no second copy), a new vector when axes are exchanged (checked against `limits` first,
    /// the old one still held).
    ///
    /// # Errors
    /// [`CoreError::TooMuchMemory`] when a permuted copy does not fit.
    pub fn apply(&self, volume: Volume<f32>, limits: &Limits) -> Result<Volume<f32>> {
        if self.is_identity() {
            return Ok(volume);
        }
        let old_dims = volume.dims().get();
        let dims = Dims::new(self.dims(old_dims))?;
        let spacing = Spacing::new(self.dims(volume.spacing().mm()))?;
        if !self.permutes() {
            let mut data = volume.into_data();
            flip_in_place(&mut data, old_dims, self.flip);
            return Volume::from_vec(dims, spacing, data);
        }
        let [m1, m2, m3] = dims.get();
        let stride_old = [1, old_dims[0], old_dims[0] * old_dims[1]];
        // The old linear offset of index j along new axis w.
        let offsets = |w: usize, n: usize| -> Vec<usize> {
            let a = self.source_axis[w];
            (0..n)
                .map(|j| stride_old[a] * if self.flip[w] { n - 1 - j } else { j })
                .collect()
        };
        let (o1, o2, o3) = (offsets(0, m1), offsets(1, m2), offsets(2, m3));
        let mut data = limits.alloc_zeroed_f32("the volume in RAS order", dims.len())?;
        let old = volume.data();
        data.par_chunks_mut(m1 * m2)
            .zip(o3.par_iter())
            .for_each(|(slice, &k)| {
                for (row, &j) in slice.chunks_exact_mut(m1).zip(&o2) {
                    for (x, &i) in row.iter_mut().zip(&o1) {
                        *x = old[k + j + i];
                    }
                }
            });
        drop(volume);
        Volume::from_vec(dims, spacing, data)
    }
}

/// Reverses the flagged axes of `data` (dims `n`, first index fastest) in place.
fn flip_in_place(data: &mut [f32], n: [usize; 3], flip: [bool; 3]) {
    let [n1, n2, n3] = n;
    let plane = n1 * n2;
    if flip[0] || flip[1] {
        data.par_chunks_mut(plane).for_each(|slice| {
            if flip[0] {
                slice.chunks_exact_mut(n1).for_each(<[f32]>::reverse);
            }
            if flip[1] {
                for j in 0..n2 / 2 {
                    let (lo, hi) = slice.split_at_mut((n2 - 1 - j) * n1);
                    lo[j * n1..(j + 1) * n1].swap_with_slice(&mut hi[..n1]);
                }
            }
        });
    }
    if flip[2] {
        for k in 0..n3 / 2 {
            let (lo, hi) = data.split_at_mut((n3 - 1 - k) * plane);
            lo[k * plane..(k + 1) * plane].swap_with_slice(&mut hi[..plane]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn affine(cols: [[f64; 3]; 3], origin: [f64; 3]) -> [[f64; 4]; 4] {
        let mut a = [[0.0; 4]; 4];
        for r in 0..3 {
            for c in 0..3 {
                a[r][c] = cols[c][r];
            }
            a[r][3] = origin[r];
        }
        a[3][3] = 1.0;
        a
    }

    fn world(a: &[[f64; 4]; 4], i: [usize; 3]) -> [f64; 3] {
        [0, 1, 2].map(|r| a[r][3] + (0..3).map(|c| a[r][c] * i[c] as f64).sum::<f64>())
    }

    #[test]
    fn every_view_is_a_proper_rotation_with_the_stated_rows() {
        for v in AnatomicalView::ALL {
            let [r1, r2, r3] = v.patient_rows();
            assert!((r1.cross(r2) - r3).length() < 1e-15, "{v:?}");
            assert_eq!(AnatomicalView::parse(&v.name().to_uppercase()), Some(v));
        }
        // CONVENTIONS.md's anterior view, word for word.
        assert_eq!(
            AnatomicalView::Anterior.patient_rows(),
            [
                DVec3::new(-1.0, 0.0, 0.0),
                DVec3::new(0.0, 0.0, -1.0),
                DVec3::new(0.0, -1.0, 0.0)
            ]
        );
        let ras = PatientFrame::identity();
        let text = |v| {
            let l = ras.edge_letters(&ras.rotation(v).unwrap());
            format!("{} {} {} {}", l.left, l.right, l.top, l.bottom)
        };
        // left right top bottom, as radiographs and axial images are hung.
        assert_eq!(text(AnatomicalView::Anterior), "R L S I");
        assert_eq!(text(AnatomicalView::Posterior), "L R S I");
        assert_eq!(text(AnatomicalView::Left), "A P S I");
        assert_eq!(text(AnatomicalView::Right), "P A S I");
        assert_eq!(text(AnatomicalView::Superior), "L R A P");
        assert_eq!(text(AnatomicalView::Inferior), "R L A P");
        assert_eq!(AnatomicalView::parse("lateral"), None);
    }

    #[test]
    fn storage_codes_and_their_reorders() {
        type Case = ([[f64; 3]; 3], &'static str, [usize; 3], [bool; 3]);
        let cases: [Case; 4] = [
            (
                [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                "RAS",
                [0, 1, 2],
                [false; 3],
            ),
            (
                [[-0.8, 0.0, 0.0], [0.0, -0.8, 0.0], [0.0, 0.0, 2.0]],
                "LPS",
                [0, 1, 2],
                [true, true, false],
            ),
            (
                [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                "LAS",
                [0, 1, 2],
                [true, false, false],
            ),
            // A sagittal MR: rows run posterior, columns inferior, slices left to right.
            (
                [[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]],
                "PIR",
                [2, 0, 1],
                [false, true, true],
            ),
        ];
        for (cols, code, source, flip) in cases {
            let f = PatientFrame::from_affine(&affine(cols, [0.0; 3])).unwrap();
            assert_eq!(f.code(), code);
            let r = f.to_ras();
            assert_eq!((r.source_axis, r.flip), (source, flip), "{code}");
            let ras = f.reordered(&r);
            assert_eq!(ras.axes(), DMat3::IDENTITY, "{code}");
            assert_eq!(f.is_proper(), code != "LAS");
        }
        let all = Reorder {
            source_axis: [0, 2, 1],
            flip: [true; 3],
        };
        assert_eq!(
            all.describe(),
            "old axes (1, 3, 2) as axes 1, 2, 3, axes 1, 2 and 3 reversed"
        );
        assert_eq!(Reorder::identity().describe(), "unchanged");
    }

    #[test]
    fn a_left_handed_frame_has_no_view_until_reordered() {
        let las = affine(
            [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            [0.0; 3],
        );
        let f = PatientFrame::from_affine(&las).unwrap();
        let e = f.rotation(AnatomicalView::Anterior).unwrap_err();
        assert!(e.to_string().contains("left-handed"), "{e}");
        assert!(
            f.reordered(&f.to_ras())
                .rotation(AnatomicalView::Anterior)
                .is_ok()
        );
    }

    #[test]
    fn bad_affines_are_refused_by_name() {
        let mut a = affine(
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]],
            [0.0; 3],
        );
        assert!(PatientFrame::from_affine(&a).is_err());
        a[2][2] = f64::NAN;
        assert!(PatientFrame::from_affine(&a).is_err());
        let parallel = affine(
            [[1.0, 0.0, 0.0], [1.0, 1e-5, 0.0], [0.0, 0.0, 1.0]],
            [0.0; 3],
        );
        let e = PatientFrame::from_affine(&parallel).unwrap_err();
        assert!(e.to_string().contains("same way"), "{e}");
    }

    #[test]
    fn sheared_and_rounded_affines_give_orthonormal_frames() {
        // A tilted gantry: the slice axis leans 10 degrees toward anterior.
        let t = 10f64.to_radians();
        let f = PatientFrame::from_affine(&affine(
            [
                [0.5, 0.0, 0.0],
                [0.0, 0.5, 0.0],
                [0.0, 2.0 * t.sin(), 2.0 * t.cos()],
            ],
            [0.0; 3],
        ))
        .unwrap();
        let m = f.axes();
        assert!((m.transpose() * m).abs_diff_eq(DMat3::IDENTITY, 1e-12));
        assert!(f.is_proper());
        // A quaternion's float32 rounding snaps to the axes exactly.
        let g = PatientFrame::from_affine(&affine(
            [[1.0, 3e-8, 0.0], [-3e-8, 1.0, 0.0], [0.0, 0.0, 1.0]],
            [0.0; 3],
        ))
        .unwrap();
        assert_eq!(g.axes(), DMat3::IDENTITY);
        // An oblique view names two directions.
        assert_eq!(letters(DVec3::new(0.9, 0.3, 0.0)), "RA");
        assert_eq!(letters(DVec3::new(0.99, -0.1, 0.0)), "R");
        assert_eq!(letters(DVec3::new(-0.6, -0.6, -0.53)), "LPI");
    }

    #[test]
    fn reordering_keeps_every_voxel_at_its_world_point() {
        let dims = [4usize, 3, 5];
        let v = Volume::from_fn(
            Dims::new(dims).unwrap(),
            Spacing::new([0.7, 0.8, 2.0]).unwrap(),
            |i| (i[0] + 10 * i[1] + 100 * i[2]) as f32,
        )
        .unwrap();
        let cases = [
            [[-0.7, 0.0, 0.0], [0.0, -0.8, 0.0], [0.0, 0.0, 2.0]],
            [[0.0, 0.0, -0.7], [0.8, 0.0, 0.0], [0.0, -2.0, 0.0]],
            [[0.0, 0.7, 0.0], [0.0, 0.0, -0.8], [-2.0, 0.0, 0.0]],
        ];
        for cols in cases {
            let old_aff = affine(cols, [10.0, -20.0, 30.0]);
            let f = PatientFrame::from_affine(&old_aff).unwrap();
            let r = f.to_ras();
            let new_aff = r.affine(&old_aff, dims);
            let w = r.apply(v.clone(), &Limits::system()).unwrap();
            let nd = w.dims().get();
            assert_eq!(nd, r.dims(dims));
            assert_eq!(w.spacing().mm(), r.dims(v.spacing().mm()));
            for j3 in 0..nd[2] {
                for j2 in 0..nd[1] {
                    for j1 in 0..nd[0] {
                        let j = [j1, j2, j3];
                        let x = w.at(j);
                        let i = [(x as usize) % 10, (x as usize / 10) % 10, x as usize / 100];
                        let (a, b) = (world(&new_aff, j), world(&old_aff, i));
                        assert!(
                            (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12),
                            "{cols:?} {j:?}"
                        );
                    }
                }
            }
            // The reordered affine is RAS with positive steps.
            let nf = PatientFrame::from_affine(&new_aff).unwrap();
            assert_eq!(nf.code(), "RAS");
            assert_eq!(nf.to_ras(), Reorder::identity());
            assert!(r.describe().contains("reversed"), "{}", r.describe());
        }
        let too_small = Limits::system().with_memory(100);
        let permuting = PatientFrame::from_affine(&affine(cases[1], [0.0; 3]))
            .unwrap()
            .to_ras();
        let e = permuting.apply(v, &too_small).unwrap_err();
        assert!(e.to_string().contains("RAS order"), "{e}");
    }
}
