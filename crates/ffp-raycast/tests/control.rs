//! Progress and cancel hooks: they never change the image, a flag set before the start cancels, and
//! progress reaches 1 exactly once per row.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test code

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use ffp_core::{Angles, Control, Dims, ImageLattice, Rotation, Spacing, Volume};
use ffp_raycast::{RayCaster, RayMethod, RayOptions, RaycastError, SamplingOptions, SlabOptions};

fn volume() -> Volume<f32> {
    let dims = Dims::new([20, 18, 16]).unwrap();
    Volume::from_fn(dims, Spacing::isotropic_mm(1.0), |i| {
        let r2: f64 = i.iter().map(|&x| (x as f64 - 9.0).powi(2)).sum();
        (-r2 / 20.0).exp() as f32
    })
    .unwrap()
}

fn view(volume: &Volume<f32>) -> (Rotation, ImageLattice) {
    let rotation = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
    let lattice = ImageLattice::covering(volume, &rotation, None).unwrap();
    (rotation, lattice)
}

#[test]
fn flag_set_before_start_cancels_render_and_slab() {
    let vol = volume();
    let (rotation, lattice) = view(&vol);
    let caster = RayCaster::new(&vol).unwrap();
    let calls = Arc::new(AtomicUsize::new(0));
    let control = Control::with_progress({
        let calls = Arc::clone(&calls);
        move |_| {
            calls.fetch_add(1, Ordering::Relaxed);
        }
    });
    control.cancel();
    let mut out = vec![0.0f32; lattice.len()];
    for method in [RayMethod::Sum, RayMethod::Mip] {
        let got = caster.render_into(
            &rotation,
            &lattice,
            &RayOptions::new(method),
            &mut out,
            &control,
        );
        assert_eq!(got, Err(RaycastError::Cancelled));
    }
    let got = caster.render_slab_into(
        &rotation,
        &lattice,
        &SlabOptions::default(),
        &SamplingOptions::default(),
        &mut out,
        &control,
    );
    assert_eq!(got, Err(RaycastError::Cancelled));
    assert_eq!(
        calls.load(Ordering::Relaxed),
        0,
        "a cancelled render did no row"
    );
    assert!(
        out.iter().all(|&p| p == 0.0),
        "a cancelled render wrote no pixel"
    );
}

#[test]
fn unset_flag_gives_the_plain_image_bit_for_bit_and_full_progress() {
    let vol = volume();
    let (rotation, lattice) = view(&vol);
    let caster = RayCaster::new(&vol).unwrap();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let control = Control::with_progress({
        let seen = Arc::clone(&seen);
        move |f| seen.lock().unwrap().push(f)
    });
    let rows = lattice.size()[1];
    for method in [
        RayMethod::Sum,
        RayMethod::Mip,
        RayMethod::Minip,
        RayMethod::Mean,
    ] {
        let options = RayOptions::new(method);
        let mut plain = vec![0.0f32; lattice.len()];
        let mut hooked = vec![0.0f32; lattice.len()];
        let a = caster
            .render_into(&rotation, &lattice, &options, &mut plain, &Control::none())
            .unwrap();
        seen.lock().unwrap().clear();
        let b = caster
            .render_into(&rotation, &lattice, &options, &mut hooked, &control)
            .unwrap();
        assert_eq!(a, b);
        // Bit-for-bit: the hooks touch no pixel, so compare bits, not values within a tolerance.
        assert!(
            plain
                .iter()
                .zip(&hooked)
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "{method:?}"
        );
        let seen = seen.lock().unwrap();
        assert_eq!(seen.len(), rows, "one report a row");
        // Rows finish in any order across threads, but the counter is shared: the largest fraction
        // reported is rows/rows, exactly 1.
        let max = seen.iter().copied().fold(0.0f32, f32::max);
        assert_eq!(max, 1.0);
        assert!(seen.iter().all(|&f| f > 0.0 && f <= 1.0));
    }
    let slab = SlabOptions::default();
    let sampling = SamplingOptions::default();
    let mut plain = vec![0.0f32; lattice.len()];
    let mut hooked = vec![0.0f32; lattice.len()];
    caster
        .render_slab_into(
            &rotation,
            &lattice,
            &slab,
            &sampling,
            &mut plain,
            &Control::none(),
        )
        .unwrap();
    caster
        .render_slab_into(&rotation, &lattice, &slab, &sampling, &mut hooked, &control)
        .unwrap();
    assert!(
        plain
            .iter()
            .zip(&hooked)
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
}

#[test]
fn flag_set_during_the_render_cancels() {
    let vol = volume();
    let (rotation, lattice) = view(&vol);
    let caster = RayCaster::new(&vol).unwrap();
    let cancel = Arc::new(AtomicBool::new(false));
    // The first finished row raises the flag, as an Esc arriving mid-render would.
    let control = Control::with_progress({
        let cancel = Arc::clone(&cancel);
        move |_| cancel.store(true, Ordering::Relaxed)
    })
    .with_cancel_flag(cancel);
    let mut out = vec![0.0f32; lattice.len()];
    let got = caster.render_into(
        &rotation,
        &lattice,
        &RayOptions::new(RayMethod::Sum),
        &mut out,
        &control,
    );
    assert_eq!(got, Err(RaycastError::Cancelled));
}
