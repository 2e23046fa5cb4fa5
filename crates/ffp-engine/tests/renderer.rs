//! The library surface renders exactly what the crates it wraps render, refuses what they
//! refuse, and honours its Control and Limits.

// Test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::num::NonZeroUsize;
use std::sync::Arc;

use ffp_core::mpr::{Mpr, MprOptions};
use ffp_engine::{
    Angles, Control, EngineError, ImageLattice, KernelSpec, Limits, Method, RayMethod, RayOptions,
    Renderer, Rotation, SamplingOptions, Source, View, ViewDetails, Volume,
};
use ffp_fourier::{Projector, Spectrum};
use ffp_raycast::{RayCaster, SlabOptions};

fn volume() -> Arc<Volume<f32>> {
    Source::parse("phantom:blobs:24x20x16")
        .load(&Default::default(), &Control::none())
        .unwrap()
        .volume
}

fn oblique(v: &Volume<f32>) -> View {
    View::covering(
        v,
        Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap()),
        None,
    )
    .unwrap()
}

fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

fn render(v: &Arc<Volume<f32>>, method: Method, view: &View) -> Vec<f32> {
    Renderer::prepare(Arc::clone(v), method, &Limits::system(), &Control::none())
        .unwrap()
        .render(view)
        .unwrap()
        .data
}

#[test]
fn every_method_gives_the_image_of_the_crate_it_wraps_bit_for_bit() {
    let v = volume();
    let view = oblique(&v);
    let (r, l) = (&view.rotation, &view.lattice);

    let spectrum = Spectrum::prepare(&v, &Default::default(), &Control::none()).unwrap();
    let (direct, _) = Projector::new(&spectrum).render_image(r, l).unwrap();
    assert!(
        same_bits(&render(&v, Method::ffp(1e-3), &view), &direct),
        "ffp"
    );

    let caster = RayCaster::new(&v).unwrap();
    for m in [
        RayMethod::Sum,
        RayMethod::Mip,
        RayMethod::Minip,
        RayMethod::Mean,
    ] {
        let direct = caster.render(r, l, &RayOptions::new(m)).unwrap().data;
        assert!(
            same_bits(&render(&v, Method::ray(m), &view), &direct),
            "{m}"
        );
    }

    let slab = View {
        depth_mm: 2.5,
        ..view
    };
    let direct = caster
        .render_slab(
            r,
            l,
            &SlabOptions {
                thickness_mm: 6.0,
                depth_mm: 2.5,
                mode: RayMethod::Mip,
            },
            &SamplingOptions::default(),
        )
        .unwrap()
        .data;
    let method = Method::Slab {
        thickness_mm: 6.0,
        mode: RayMethod::Mip,
        sampling: SamplingOptions::default(),
    };
    assert!(same_bits(&render(&v, method, &slab), &direct), "slab");

    let options = MprOptions {
        depth_mm: 2.5,
        kernel: KernelSpec::Cubic,
    };
    let direct = Mpr::new(&v).render(r, l, &options).unwrap();
    let got = render(&v, Method::Mpr(KernelSpec::Cubic), &slab);
    assert!(same_bits(&got, &direct), "mpr");

    let (direct, _) = ffp_fourier::bandlimit::band_limited(
        &v,
        r,
        l,
        &Limits::system(),
        |fine: &ImageLattice| -> Result<Vec<f32>, EngineError> {
            Ok(caster
                .render(r, fine, &RayOptions::new(RayMethod::Sum))?
                .data)
        },
    )
    .unwrap();
    let got = render(
        &v,
        Method::SumBandLimited(SamplingOptions::default()),
        &view,
    );
    assert!(same_bits(&got, &direct), "band-limited sum");
}

#[test]
fn a_pool_of_one_thread_gives_the_same_images() {
    let v = volume();
    let view = oblique(&v);
    let one = Limits::system().with_threads(NonZeroUsize::new(1));
    for method in [Method::ffp(1e-4), Method::ray(RayMethod::Mip)] {
        let mut r =
            Renderer::prepare(Arc::clone(&v), method.clone(), &one, &Control::none()).unwrap();
        let image = r.render(&view).unwrap();
        assert!(same_bits(&image.data, &render(&v, method, &view)));
    }
}

#[test]
fn render_into_checks_the_buffer_and_a_depth_needs_a_slice() {
    let v = volume();
    let view = oblique(&v);
    let mut r = Renderer::prepare(
        Arc::clone(&v),
        Method::ffp(1e-3),
        &Limits::system(),
        &Control::none(),
    )
    .unwrap();
    let mut short = vec![0.0f32; view.lattice.len() - 1];
    let e = r
        .render_into(&view, &mut short, &Control::none())
        .unwrap_err();
    assert!(matches!(e, EngineError::Core(_)), "{e}");
    let e = r.render(&view.at_depth(3.0)).unwrap_err();
    assert!(e.to_string().contains("depth"), "{e}");
    let mut buf = vec![7.0f32; view.lattice.len()];
    let report = r.render_into(&view, &mut buf, &Control::none()).unwrap();
    assert!(matches!(report.details, ViewDetails::Ffp(_)));
    assert!(same_bits(&buf, &r.render(&view).unwrap().data));
    let mut mpr = r.with_method(Method::mpr(), &Control::none()).unwrap();
    assert!(mpr.render(&view.at_depth(f64::NAN)).is_err());
}

#[test]
fn the_memory_budget_refuses_before_the_work_and_names_the_bytes() {
    let v = volume();
    let tiny = Limits::system().with_memory(4096);
    let e =
        Renderer::prepare(Arc::clone(&v), Method::ffp(1e-3), &tiny, &Control::none()).unwrap_err();
    assert!(e.to_string().contains("bytes"), "{e}");
    // Bricks fit in 4 KiB here (a 3x3x2 grid of bricks), the image does not.
    let mut r = Renderer::prepare(
        Arc::clone(&v),
        Method::ray(RayMethod::Mip),
        &tiny,
        &Control::none(),
    )
    .unwrap();
    let big = View::new(
        Rotation::identity(),
        ImageLattice::new([64, 64], [1.0, 1.0]).unwrap(),
    );
    let e = r.render(&big).unwrap_err();
    assert!(e.to_string().contains("16384 bytes"), "{e}");
    let views = vec![oblique(&v); 40];
    let e = r.render_all(&views, &Control::none()).unwrap_err();
    assert!(e.to_string().contains("the frames"), "{e}");
}

#[test]
fn a_cancelled_control_stops_preparation_and_cines() {
    let v = volume();
    let control = Control::none();
    control.cancel();
    let e = Renderer::prepare(
        Arc::clone(&v),
        Method::ffp(1e-3),
        &Limits::system(),
        &control,
    )
    .unwrap_err();
    assert!(e.is_cancel(), "{e}");
    let mut r = Renderer::prepare(
        Arc::clone(&v),
        Method::ray(RayMethod::Sum),
        &Limits::system(),
        &Control::none(),
    )
    .unwrap();
    let e = r.render_all(&[oblique(&v)], &control).unwrap_err();
    assert!(e.is_cancel(), "{e}");
    let e = Source::parse("phantom:blobs:8")
        .load(&Default::default(), &control)
        .unwrap_err();
    assert!(e.is_cancel(), "{e}");
}

#[test]
fn another_method_shares_the_bricks_and_renders_as_a_fresh_renderer() {
    let v = volume();
    let view = oblique(&v);
    let mip = Renderer::prepare(
        Arc::clone(&v),
        Method::ray(RayMethod::Mip),
        &Limits::system(),
        &Control::none(),
    )
    .unwrap();
    let mut sum = mip
        .with_method(Method::ray(RayMethod::Sum), &Control::none())
        .unwrap();
    assert_eq!(sum.prepare_report().prepare_ms, 0.0);
    assert_eq!(sum.prepare_report().method, "sum");
    assert!(same_bits(
        &sum.render(&view).unwrap().data,
        &render(&v, Method::ray(RayMethod::Sum), &view)
    ));
}

#[test]
fn a_turntable_shares_one_lattice_that_covers_every_angle() {
    let v = volume();
    let views = View::turntable(&v, 8);
    let views = views.unwrap();
    assert_eq!(views.len(), 8);
    for view in &views {
        assert_eq!(view.lattice, views[0].lattice);
        let own = ImageLattice::covering(&v, &view.rotation, None).unwrap();
        assert!(own.size()[0] <= view.lattice.size()[0] && own.size()[1] <= view.lattice.size()[1]);
    }
    let frames = Renderer::prepare(
        Arc::clone(&v),
        Method::ffp(1e-3),
        &Limits::system(),
        &Control::none(),
    )
    .unwrap()
    .render_all(&views, &Control::none())
    .unwrap();
    assert_eq!(frames.len(), 8);
    assert_eq!(frames[3].size(), views[0].lattice.size());
    assert!(ffp_engine::turntable(Angles::default(), 4, 10.0, 3).is_err());
}

#[test]
fn turning_avx2_off_gives_the_same_bits() {
    if ffp_core::simd::Avx2::detect(&Limits::system()).is_none() {
        eprintln!("SKIPPED: no AVX2 on this CPU, so both runs take the portable code");
        return;
    }
    let v = volume();
    let view = oblique(&v);
    let off = Limits {
        avx2: false,
        ..Limits::system()
    };
    let methods = [
        Method::ffp(1e-5),
        Method::ray(RayMethod::Mip),
        Method::ray(RayMethod::Minip),
        Method::Mpr(KernelSpec::Cubic),
    ];
    for method in methods {
        let mut r =
            Renderer::prepare(Arc::clone(&v), method.clone(), &off, &Control::none()).unwrap();
        let portable = r.render(&view).unwrap().data;
        assert!(
            same_bits(&portable, &render(&v, method.clone(), &view)),
            "{}",
            method.name()
        );
    }
}

/// Two Gaussians at different depths (widths 3 and 2.5 voxels): smooth, so that point-sampled
/// rays and the band-limited answer agree closely; values below `floor` set to 0.
fn two_gaussians(floor: f32) -> Arc<Volume<f32>> {
    let dims = ffp_core::Dims::new([32, 28, 24]).unwrap();
    Arc::new(
        Volume::from_fn(dims, ffp_core::Spacing::isotropic_mm(1.0), |i| {
            let g = |c: [f64; 3], sd: f64| {
                let r2: f64 = (0..3).map(|a| (i[a] as f64 - c[a]).powi(2)).sum();
                (-r2 / (2.0 * sd * sd)).exp()
            };
            let v = (g([12.0, 14.0, 6.0], 3.0) + 0.7 * g([19.0, 13.0, 17.0], 2.5)) as f32;
            if v < floor { 0.0 } else { v }
        })
        .unwrap(),
    )
}

/// The shaded image is the depth-cued one `V` plus the light's `S G`. Against ffp's exact answer
/// the ray caster's `V` errs as the cued sum does (measured here, `e_V`), and its `S G` as the
/// gradient of its trilinear interpolant does: for a Gaussian of width `sigma` voxels the
/// central difference's `sqrt(15/4) / (6 sigma^2)` of the in-plane light's image, times
/// `|l| / |(l1, l2)|` for the light's component along the rays, which errs as much though its exact
/// sum is small (`ffp-raycast`'s `tests/shading.rs` derives and tests this against the closed
/// form). So `||shaded sum - shaded ffp|| <= e_V ||V|| + e_G ||S G||`, with `sigma` the narrower
/// blob's, `V` and `S G` from ffp (`S G` = shaded - cued), and ffp's own error (1e-3 of each
/// part) on top.
#[test]
fn shaded_ffp_and_sum_agree_as_their_plain_views_do() {
    use ffp_core::metrics::rel_l2;
    use ffp_fourier::{Cue, Light, PrepareOptions};
    let v = two_gaussians(0.0);
    let view = oblique(&v);
    let l = [0.5, -0.6, 0.62];
    let cue = |depth_cue, strength| Cue {
        depth_cue,
        light: Some(Light {
            direction: l,
            strength,
        }),
    };
    let cued = view.with_cue(Cue::depth(0.8));
    let shaded = view.with_cue(cue(0.8, 2.0));
    let ffp = |view: &View| {
        let method = Method::Ffp(PrepareOptions {
            depth_cue: true,
            ..PrepareOptions::default()
        });
        render(&v, method, view)
    };
    let sum = |view: &View| render(&v, Method::ray(RayMethod::Sum), view);
    let as64 = |x: &[f32]| x.iter().map(|&y| f64::from(y)).collect::<Vec<_>>();
    let norm = |x: &[f32]| x.iter().map(|&y| f64::from(y).powi(2)).sum::<f64>().sqrt();
    let (ffp_cued, ffp_shaded) = (ffp(&cued), ffp(&shaded));
    let (sum_cued, sum_shaded) = (sum(&cued), sum(&shaded));
    let e_v = rel_l2(&ffp_cued, &as64(&sum_cued));
    let light: Vec<f32> = ffp_shaded
        .iter()
        .zip(&ffp_cued)
        .map(|(a, b)| a - b)
        .collect();
    let l12 = l[0_usize].hypot(l[1]);
    let len = (l12 * l12 + l[2] * l[2]).sqrt();
    let sigma: f64 = 2.5;
    let e_g = (15.0f64 / 4.0).sqrt() / (6.0 * sigma * sigma) * len / l12;
    let bound = ((e_v + 1e-3) * norm(&ffp_cued) + (e_g + 1e-3) * norm(&light)) / norm(&ffp_shaded);
    let err = rel_l2(&ffp_shaded, &as64(&sum_shaded));
    let plain = rel_l2(&ffp(&view), &as64(&sum(&view)));
    eprintln!(
        "plain {plain:.3e}, cued {e_v:.3e}, shaded {err:.3e} (bound {bound:.3e}); light part {:.3e} of the image",
        norm(&light) / norm(&ffp_shaded)
    );
    assert!(err < bound, "shaded {err:.3e}, bound {bound:.3e}");
    // The light changed the picture by far more than that, in the ray caster as in ffp.
    let change = rel_l2(&sum_shaded, &as64(&sum_cued));
    assert!(change > 4.0 * err, "change {change:.3e}, shaded {err:.3e}");
    // A light of strength 0 is the cued sum, bit for bit; skipping changes nothing (on a volume
    // with empty bricks, which these Gaussians have not: the same cut off at 1e-3), and the
    // light's samples are counted.
    assert!(same_bits(&sum(&view.with_cue(cue(0.8, 0.0))), &sum_cued));
    let blobs = two_gaussians(1e-3);
    let lit = oblique(&blobs).with_cue(cue(0.5, 1.0));
    let skipping = |skipping| {
        let method = Method::Ray(RayOptions {
            method: RayMethod::Sum,
            sampling: SamplingOptions {
                skipping,
                ..SamplingOptions::default()
            },
        });
        let mut r = Renderer::prepare(
            Arc::clone(&blobs),
            method,
            &Limits::system(),
            &Control::none(),
        )
        .unwrap();
        let image = r.render(&lit).unwrap();
        let ViewDetails::Rays { stats, .. } = image.report.details else {
            panic!("a ray-cast view reports rays");
        };
        (image.data, stats)
    };
    let (on, on_stats) = skipping(ffp_raycast::Skipping::Bricks);
    let (off, off_stats) = skipping(ffp_raycast::Skipping::Off);
    assert!(same_bits(&on, &off));
    assert!(on_stats.samples_skipped > 0);
    assert_eq!(on_stats.samples_due(), off_stats.samples_due());
    let cued_blobs = render(
        &blobs,
        Method::ray(RayMethod::Sum),
        &oblique(&blobs).with_cue(Cue::depth(0.5)),
    );
    assert!(!same_bits(&on, &cued_blobs));
    // The other ray methods refuse a light.
    let mut mip = Renderer::prepare(
        Arc::clone(&blobs),
        Method::ray(RayMethod::Mip),
        &Limits::system(),
        &Control::none(),
    )
    .unwrap();
    assert!(matches!(mip.render(&lit), Err(EngineError::Request(_))));
}

#[test]
fn depth_cued_ffp_and_sum_agree_as_their_plain_views_do() {
    use ffp_fourier::{Cue, PrepareOptions};
    let v = two_gaussians(0.0);
    let view = oblique(&v);
    let cued_view = view.with_cue(Cue::depth(0.8));
    let ffp = |view: &View, depth_cue| {
        let method = Method::Ffp(PrepareOptions {
            depth_cue,
            ..PrepareOptions::default()
        });
        render(&v, method, view)
    };
    let sum = |view: &View| render(&v, Method::ray(RayMethod::Sum), view);
    let as64 = |x: &[f32]| x.iter().map(|&y| f64::from(y)).collect::<Vec<_>>();
    let plain = ffp_core::metrics::rel_l2(&ffp(&view, false), &as64(&sum(&view)));
    let cued_sum = sum(&cued_view);
    let cued = ffp_core::metrics::rel_l2(&ffp(&cued_view, true), &as64(&cued_sum));
    // The two differ by interpolation (the ray caster's trilinear point samples against the
    // band-limited answer) for the plain and the weighted voxels alike.
    assert!(
        cued < 1.25 * plain + 1e-3,
        "cued {cued:.3e}, plain {plain:.3e}"
    );
    // And the cue changed the picture by far more than that.
    let change = ffp_core::metrics::rel_l2(&cued_sum, &as64(&sum(&view)));
    assert!(change > 2.0 * cued, "change {change:.3e}, cued {cued:.3e}");
    // A zero cue is the plain sum, bit for bit; the other ray methods refuse a cue.
    assert!(same_bits(
        &sum(&view.with_cue(Cue::depth(0.0))),
        &sum(&view)
    ));
    let mut mip = Renderer::prepare(
        Arc::clone(&v),
        Method::ray(RayMethod::Mip),
        &Limits::system(),
        &Control::none(),
    )
    .unwrap();
    assert!(matches!(
        mip.render(&cued_view),
        Err(EngineError::Request(_))
    ));
}
