//! The pruned real-to-complex 3D FFT into the half-spectrum layout that plane extraction reads.
//!
//! Layout: the spectrum `G[k0, k1, k2]` of the zero-padded `L0 x L1 x L2` grid is stored for
//! `k0 = -h ..= L0/2 + h` (the Hermitian half along the first axis, widened by `h` mirrored planes on
//! each side so that an interpolation stencil near `k0 = 0` or `k0 = L0/2` never leaves the array), and
//! for all `k1`, `k2` in FFT order. Stored index `s0 = k0 + h`. Only `(L0/2 + 1 + 2h) / L0`, about
//! half, of the full spectrum is kept.
//!
//! Pruning: a zero-padded input row is zero after its transform, so the first pass transforms only the
//! `m1 m2` rows that hold data (of `L1 L2`), the second only the planes `k2` that hold data; the third
//! pass is full. The skipped transforms are counted in [`FftCounts`].

use num_complex::Complex;
use rayon::prelude::*;
use realfft::RealFftPlanner;
use rustfft::FftPlanner;

use crate::{FourierError, Result};

/// Complex single precision, the sample type of the stored spectrum.
pub type C32 = Complex<f32>;

/// Columns gathered per batch in the strided passes: 8 complex f32 are one 64-byte cache line.
const BLOCK: usize = 8;

/// A prepared half spectrum.
#[derive(Debug, Clone)]
pub struct HalfSpectrum {
    /// Samples, `s0 + S0 * (k1 + L1 * k2)`.
    pub data: Vec<C32>,
    /// Stored dimensions `[S0, L1, L2]`, `S0 = L0/2 + 1 + 2h`.
    pub stored: [usize; 3],
    /// Padded grid `[L0, L1, L2]`.
    pub padded: [usize; 3],
    /// Mirrored planes `h` on each side of the first axis.
    pub margin: usize,
}

/// How many 1D transforms each pass ran and how many it skipped.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FftCounts {
    /// Transforms run.
    pub run: u64,
    /// Transforms skipped because their input was known to be zero.
    pub skipped: u64,
}

/// Where a padded-grid index `k` (FFT order, length `l`) takes its input from a centred source of
/// length `m`: source index `j` sits at `(j - floor(m/2)) mod l`.
#[must_use]
pub fn source_index(k: usize, m: usize, l: usize) -> Option<usize> {
    let c = m / 2;
    if k < m - c {
        Some(k + c)
    } else if k >= l - c {
        Some(k + c - l)
    } else {
        None
    }
}

/// Bytes the stored half spectrum of a padded grid needs.
#[must_use]
pub fn stored_bytes(padded: [usize; 3], margin: usize) -> u64 {
    let s0 = (padded[0] / 2 + 1 + 2 * margin) as u64;
    s0.saturating_mul(padded[1] as u64)
        .saturating_mul(padded[2] as u64)
        .saturating_mul(std::mem::size_of::<C32>() as u64)
}

/// Inputs of the 3D transform.
pub struct Fft3Input<'a> {
    /// Source sizes `[m0, m1, m2]`.
    pub source: [usize; 3],
    /// Fills one source row (`m0` values along the first axis) for source indices `(j1, j2)`.
    pub row: &'a (dyn Fn(usize, usize, &mut [f32]) + Sync),
    /// Padded sizes `[L0, L1, L2]`, each at least the source size.
    pub padded: [usize; 3],
    /// Mirrored planes `h`.
    pub margin: usize,
    /// Progress in `[0, 1]`, and cancelled to stop early with [`FourierError::Cancelled`].
    pub control: &'a ffp_core::Control,
    /// The memory budget of the stored buffer.
    pub limits: ffp_core::Limits,
}

/// Computes the half spectrum. The memory must have been checked by the caller (the stored buffer is
/// allocated here through [`ffp_core::Limits::alloc`], which checks again).
///
/// # Errors
/// [`FourierError::Core`] if the buffer cannot be allocated, [`FourierError::Cancelled`].
///
/// # Panics
/// If a padded size is smaller than its source size.
pub fn half_spectrum(input: &Fft3Input<'_>) -> Result<(HalfSpectrum, [FftCounts; 3])> {
    let [m0, m1, m2] = input.source;
    let [l0, l1, l2] = input.padded;
    assert!(
        l0 >= m0 && l1 >= m1 && l2 >= m2,
        "padded grid smaller than the source"
    );
    let h = input.margin;
    let h0 = l0 / 2 + 1;
    let s0 = h0 + 2 * h;
    let mut data = input
        .limits
        .alloc("half spectrum", s0 * l1 * l2, C32::default())?;
    let cancelled = || input.control.is_cancelled();
    let mut counts = [FftCounts::default(); 3];

    // Pass 1: real-to-complex along the first axis, rows with data only.
    let r2c = RealFftPlanner::<f32>::new().plan_fft_forward(l0);
    let rows_with_data = (m1 * m2) as u64;
    counts[0] = FftCounts {
        run: rows_with_data,
        skipped: (l1 * l2) as u64 - rows_with_data,
    };
    data.par_chunks_mut(s0).enumerate().for_each_init(
        || {
            (
                r2c.make_input_vec(),
                r2c.make_output_vec(),
                r2c.make_scratch_vec(),
                vec![0.0f32; m0],
            )
        },
        |(inp, out, scratch, src), (r, row)| {
            let (k1, k2) = (r % l1, r / l1);
            let (Some(j1), Some(j2)) = (source_index(k1, m1, l1), source_index(k2, m2, l2)) else {
                return;
            };
            if cancelled() {
                return;
            }
            (input.row)(j1, j2, src);
            inp.iter_mut().for_each(|x| *x = 0.0);
            let c0 = m0 / 2;
            for (j0, v) in src.iter().enumerate() {
                inp[(j0 + l0 - c0) % l0] = *v;
            }
            // The planned lengths match by construction, so the only error realfft can report
            // (a length mismatch) cannot happen.
            if r2c.process_with_scratch(inp, out, scratch).is_ok() {
                row[h..h + h0].copy_from_slice(out);
            }
        },
    );
    input.control.report(0.4);
    if cancelled() {
        return Err(FourierError::Cancelled);
    }

    let mut planner = FftPlanner::<f32>::new();
    // Pass 2: along the second axis, planes k2 with data only.
    let fft1 = planner.plan_fft_forward(l1);
    counts[1] = FftCounts {
        run: (m2 * h0) as u64,
        skipped: ((l2 - m2) * h0) as u64,
    };
    data.par_chunks_mut(s0 * l1).enumerate().for_each_init(
        || {
            (
                vec![C32::default(); BLOCK * l1],
                vec![C32::default(); fft1.get_inplace_scratch_len()],
            )
        },
        |(buf, scratch), (k2, plane)| {
            if source_index(k2, m2, l2).is_none() || cancelled() {
                return;
            }
            for b0 in (h..h + h0).step_by(BLOCK) {
                let nb = BLOCK.min(h + h0 - b0);
                for k1 in 0..l1 {
                    for b in 0..nb {
                        buf[b * l1 + k1] = plane[k1 * s0 + b0 + b];
                    }
                }
                fft1.process_with_scratch(&mut buf[..nb * l1], scratch);
                for k1 in 0..l1 {
                    for b in 0..nb {
                        plane[k1 * s0 + b0 + b] = buf[b * l1 + k1];
                    }
                }
            }
        },
    );
    input.control.report(0.6);
    if cancelled() {
        return Err(FourierError::Cancelled);
    }

    // Pass 3: along the third axis, all columns. Each task owns the rows (k1, all k2): the rows are
    // regrouped by k1 so that tasks get disjoint mutable slices without unsafe code.
    let fft2 = planner.plan_fft_forward(l2);
    counts[2] = FftCounts {
        run: (l1 * h0) as u64,
        skipped: 0,
    };
    let mut by_k1: Vec<Vec<&mut [C32]>> = (0..l1).map(|_| Vec::with_capacity(l2)).collect();
    for (r, row) in data.chunks_mut(s0).enumerate() {
        by_k1[r % l1].push(row);
    }
    by_k1.par_iter_mut().for_each_init(
        || {
            (
                vec![C32::default(); BLOCK * l2],
                vec![C32::default(); fft2.get_inplace_scratch_len()],
            )
        },
        |(buf, scratch), rows| {
            if cancelled() {
                return;
            }
            for b0 in (h..h + h0).step_by(BLOCK) {
                let nb = BLOCK.min(h + h0 - b0);
                for (k2, row) in rows.iter().enumerate() {
                    for b in 0..nb {
                        buf[b * l2 + k2] = row[b0 + b];
                    }
                }
                fft2.process_with_scratch(&mut buf[..nb * l2], scratch);
                for (k2, row) in rows.iter_mut().enumerate() {
                    for b in 0..nb {
                        row[b0 + b] = buf[b * l2 + k2];
                    }
                }
            }
        },
    );
    drop(by_k1);
    input.control.report(0.95);
    if cancelled() {
        return Err(FourierError::Cancelled);
    }

    // Mirrored planes: G[k0] for k0 outside [0, L0/2], from periodicity and conjugate symmetry.
    let mut spectrum = HalfSpectrum {
        data,
        stored: [s0, l1, l2],
        padded: input.padded,
        margin: h,
    };
    fill_margins(&mut spectrum);
    input.control.report(1.0);
    Ok((spectrum, counts))
}

/// `G[k0, k1, k2]` for any integer `k0` from the stored half `0 ..= L0/2`.
fn read_full(s: &HalfSpectrum, k0: i64, k1: usize, k2: usize) -> C32 {
    let [s0, l1, l2] = s.stored;
    let k = k0.rem_euclid(s.padded[0] as i64) as usize;
    let l0 = s.padded[0];
    if k <= l0 / 2 {
        s.data[s.margin + k + s0 * (k1 + l1 * k2)]
    } else {
        let (m1, m2) = ((l1 - k1) % l1, (l2 - k2) % l2);
        s.data[s.margin + (l0 - k) + s0 * (m1 + l1 * m2)].conj()
    }
}

fn fill_margins(s: &mut HalfSpectrum) {
    let [s0, l1, _] = s.stored;
    let h = s.margin;
    if h == 0 {
        return;
    }
    let h0 = s.padded[0] / 2 + 1;
    let margin_k0: Vec<(usize, i64)> = (0..h)
        .map(|s| (s, s as i64 - h as i64))
        .chain((h + h0..s0).map(|s| (s, s as i64 - h as i64)))
        .collect();
    let snapshot: &HalfSpectrum = s;
    let values: Vec<C32> = (0..snapshot.data.len() / s0)
        .into_par_iter()
        .flat_map_iter(|r| {
            let (k1, k2) = (r % l1, r / l1);
            margin_k0
                .iter()
                .map(move |&(_, k0)| read_full(snapshot, k0, k1, k2))
        })
        .collect();
    let per_row = margin_k0.len();
    s.data
        .par_chunks_mut(s0)
        .zip(values.par_chunks(per_row))
        .for_each(|(row, vals)| {
            for (&(idx, _), v) in margin_k0.iter().zip(vals) {
                row[idx] = *v;
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng, rngs::StdRng};

    /// Direct 3D DFT of a centred source on the padded grid, in f64.
    fn direct(src: &[f32], m: [usize; 3], l: [usize; 3], k: [i64; 3]) -> Complex<f64> {
        let mut acc = Complex::new(0.0, 0.0);
        for j2 in 0..m[2] {
            for j1 in 0..m[1] {
                for j0 in 0..m[0] {
                    let jc = [j0, j1, j2].map(|j| j as f64);
                    let c = m.map(|x| (x / 2) as f64);
                    let phase: f64 = (0..3)
                        .map(|a| k[a] as f64 * (jc[a] - c[a]) / l[a] as f64)
                        .sum();
                    let v = f64::from(src[j0 + m[0] * (j1 + m[1] * j2)]);
                    acc += Complex::from_polar(v, -2.0 * std::f64::consts::PI * phase);
                }
            }
        }
        acc
    }

    #[test]
    fn source_index_places_centre_at_zero() {
        // m = 5, l = 8: j = 2 at k = 0; j = 0, 1 at k = 6, 7; j = 3, 4 at k = 1, 2.
        let got: Vec<_> = (0..8).map(|k| source_index(k, 5, 8)).collect();
        assert_eq!(
            got,
            vec![
                Some(2),
                Some(3),
                Some(4),
                None,
                None,
                None,
                Some(0),
                Some(1)
            ]
        );
        assert_eq!(
            (0..4).map(|k| source_index(k, 4, 4)).collect::<Vec<_>>(),
            vec![Some(2), Some(3), Some(0), Some(1)]
        );
    }

    #[test]
    fn matches_direct_dft_including_margins() {
        for (m, l, h) in [
            ([5, 4, 3], [8, 6, 5], 3),
            ([1, 6, 7], [2, 9, 7], 4),
            ([6, 6, 6], [6, 6, 6], 1),
        ] {
            let mut rng = StdRng::seed_from_u64(7);
            let src: Vec<f32> = (0..m.iter().product())
                .map(|_| rng.random_range(-1.0..1.0))
                .collect();
            let row = |j1: usize, j2: usize, out: &mut [f32]| {
                out.copy_from_slice(&src[m[0] * (j1 + m[1] * j2)..m[0] * (j1 + m[1] * j2 + 1)]);
            };
            let control = ffp_core::Control::none();
            let input = Fft3Input {
                source: m,
                row: &row,
                padded: l,
                margin: h,
                control: &control,
                limits: ffp_core::Limits::system(),
            };
            let (s, counts) = half_spectrum(&input).unwrap();
            assert_eq!(counts[0].run + counts[0].skipped, (l[1] * l[2]) as u64);
            let [s0, l1, _] = s.stored;
            for k2 in 0..l[2] {
                for k1 in 0..l[1] {
                    for st in 0..s0 {
                        let k0 = st as i64 - h as i64;
                        let want = direct(&src, m, l, [k0, k1 as i64, k2 as i64]);
                        let got = s.data[st + s0 * (k1 + l1 * k2)];
                        let err = ((f64::from(got.re) - want.re).powi(2)
                            + (f64::from(got.im) - want.im).powi(2))
                        .sqrt();
                        // f32 FFT of <= 210 values of magnitude <= 1: a few 1e-6 absolute.
                        assert!(
                            err < 1e-5,
                            "m={m:?} l={l:?} k=({k0},{k1},{k2}): {got} vs {want}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn cancellation_stops() {
        let control = ffp_core::Control::none();
        control.cancel();
        let row = |_: usize, _: usize, out: &mut [f32]| out.fill(1.0);
        let input = Fft3Input {
            source: [4, 4, 4],
            row: &row,
            padded: [8, 8, 8],
            margin: 2,
            control: &control,
            limits: ffp_core::Limits::system(),
        };
        assert!(matches!(
            half_spectrum(&input),
            Err(FourierError::Cancelled)
        ));
    }
}
