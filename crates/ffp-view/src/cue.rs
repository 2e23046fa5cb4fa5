//! The depth cue and the light of the window's views (`--depth-cue`, `--light`, `--shade` of the
//! command line; definitions in CONVENTIONS.md and [`ffp_fourier::cue`]).
//!
//! The light's direction is fixed in view coordinates, so it follows the camera: turning the
//! volume turns it under a light that stays where it is on the screen. A drag with the command
//! key (Ctrl) moves the light instead ([`light_dragged`]).

use glam::{DMat3, DVec3};

use ffp_core::Volume;
use ffp_fourier::{Cue, Light};
use ffp_raycast::RayMethod;

use crate::state::{JobKind, LiveMethod, State};

/// The window's depth cue and light, as the user set them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CueSettings {
    /// The depth cue `C` in `[0, 1]` (0: none).
    pub depth_cue: f64,
    /// Whether the light is on.
    pub light: bool,
    /// The direction the light travels in view coordinates `(l1, l2, l3)`, unit length.
    pub direction: [f64; 3],
    /// The shading strength, mm; `None` until the user sets one: the volume's smallest voxel
    /// spacing, the command line's default for `--shade`.
    pub shade_mm: Option<f64>,
}

impl Default for CueSettings {
    fn default() -> Self {
        Self {
            depth_cue: 0.0,
            light: false,
            direction: default_direction(),
            shade_mm: None,
        }
    }
}

/// [`Light::DEFAULT_DIRECTION`], normalized.
#[must_use]
pub fn default_direction() -> [f64; 3] {
    DVec3::from_array(Light::DEFAULT_DIRECTION)
        .normalize_or_zero()
        .to_array()
}

impl CueSettings {
    /// The shading strength for views of `volume`, mm: the one set, else the smallest voxel
    /// spacing (as `ffp render --light` without `--shade`).
    #[must_use]
    pub fn shade_mm(&self, volume: &Volume<f32>) -> f64 {
        self.shade_mm.unwrap_or_else(|| volume.spacing().min_mm())
    }

    /// The cue of views of `volume`.
    #[must_use]
    pub fn cue(&self, volume: &Volume<f32>) -> Cue {
        self.cue_with_shade(self.shade_mm(volume))
    }

    fn cue_with_shade(&self, strength: f64) -> Cue {
        Cue {
            depth_cue: self.depth_cue,
            light: self.light.then_some(Light {
                direction: self.direction,
                strength,
            }),
        }
    }

    /// These settings after checking them as the renderers will ([`Cue::validate`]), with the
    /// direction normalized; the reason in words when a value has no meaning.
    ///
    /// # Errors
    /// A depth cue outside `[0, 1]`, a direction of zero length or not finite, a negative or
    /// non-finite strength.
    pub fn validated(self) -> Result<Self, String> {
        // A light with the direction and any valid strength, so that each value is checked even
        // while the light is off.
        let probe = Cue {
            depth_cue: self.depth_cue,
            light: Some(Light {
                direction: self.direction,
                strength: self.shade_mm.unwrap_or(1.0),
            }),
        };
        let checked = probe.validate().map_err(|e| e.to_string())?;
        let direction = checked.light.map_or(self.direction, |l| l.direction);
        Ok(Self { direction, ..self })
    }
}

/// The part of `cue` that `method` renders, and, when something is left out, what and why (for
/// the status line). The one place that knows what each renderer takes (the engine refuses the
/// rest: `ffp_engine::Renderer::render`): Fourier projection and the ray-cast sum render all of
/// it (the sum is the reference of a cued Fourier view), other ray methods neither.
#[must_use]
pub fn renders(method: LiveMethod, cue: &Cue) -> (Cue, Option<String>) {
    match method {
        LiveMethod::Ffp | LiveMethod::Ray(RayMethod::Sum) => (*cue, None),
        LiveMethod::Ray(_) if cue.is_plain() => (Cue::none(), None),
        LiveMethod::Ray(m) => (
            Cue::none(),
            Some(format!(
                "{}: plain, it takes no depth cue or light",
                m.name()
            )),
        ),
    }
}

/// The light direction after a drag between two arcball points (normalized pane coordinates, as
/// [`crate::Command::Rotate`]): the light's source, `-L` on the ball, follows the pointer.
#[must_use]
pub fn light_dragged(direction: [f64; 3], from: [f64; 2], to: [f64; 2]) -> [f64; 3] {
    let q: DMat3 = crate::arcball::drag_rotation(from, to);
    (q * DVec3::from_array(direction))
        .normalize_or(DVec3::from_array(default_direction()))
        .to_array()
}

/// What the status line says of a cue: `depth cue 0.70 · light (0.58, 0.58, 0.58) 1.00 mm`, or
/// `None` for a plain view.
#[must_use]
pub fn describe(cue: &Cue) -> Option<String> {
    if cue.is_plain() {
        return None;
    }
    let mut parts = Vec::new();
    if cue.depth_cue > 0.0 {
        parts.push(format!("depth cue {:.2}", cue.depth_cue));
    }
    if let Some(l) = cue.light.filter(|l| l.strength > 0.0) {
        let [a, b, c] = l.direction;
        parts.push(format!(
            "light ({a:.2}, {b:.2}, {c:.2}) {:.2} mm",
            l.strength
        ));
    }
    Some(parts.join(" · "))
}

/// What the status line says of the depth cue and light: what is on, which spectrum the Fourier
/// views use, and which pane renders less of it than asked; `None` while the views are plain.
#[must_use]
pub fn status(state: &State) -> Option<String> {
    let cue = state.view_cue();
    let mut parts = vec![describe(&cue)?];
    parts.extend(renders(state.method, &cue).1);
    parts.extend(spectrum_note(state).map(str::to_owned));
    if !state.images.refined.is_empty()
        && let (_, Some(note)) = renders(LiveMethod::Ray(state.refine_method), &cue)
    {
        parts.push(format!("refined {note}"));
    }
    Some(parts.join(" · "))
}

/// Which spectrum the live Fourier views of a cue use: one prepared for cued views, or the plain
/// one meanwhile (or after its preparation was cancelled); `None` when no such view is shown.
#[must_use]
pub fn spectrum_note(state: &State) -> Option<&'static str> {
    if state.method != LiveMethod::Ffp || state.spectrum.is_none() || state.view_cue().is_plain() {
        return None;
    }
    Some(if state.spectrum_cued() {
        "cued spectrum"
    } else if state.jobs.get(JobKind::Prepare).running && state.ffp.cued {
        "plain spectrum until the cued one is ready"
    } else {
        "plain spectrum: cued views may miss the tolerance"
    })
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use ffp_core::{Angles, Control, Dims, ImageLattice, Limits, Rotation, Spacing};
    use ffp_engine::{Method, Renderer, View};

    use super::*;

    fn full_cue() -> Cue {
        Cue {
            depth_cue: 0.6,
            light: Some(Light {
                direction: default_direction(),
                strength: 1.0,
            }),
        }
    }

    /// [`renders`] keeps exactly what the engine takes: what it keeps renders, and what it leaves
    /// out the engine refuses (a ray method that learns a cue fails this until `renders` passes
    /// it on).
    #[test]
    fn renders_keeps_what_the_engine_takes_and_no_less() {
        let volume = Arc::new(
            Volume::from_fn(
                Dims::new([10, 9, 8]).unwrap(),
                Spacing::isotropic_mm(1.0),
                |i| (i[0] + 2 * i[1] + 3 * i[2]) as f32,
            )
            .unwrap(),
        );
        let r = Rotation::from_angles(Angles::new(30.0, 20.0, 10.0).unwrap());
        let lattice = ImageLattice::covering(&volume, &r, None).unwrap();
        let methods = std::iter::once((LiveMethod::Ffp, Method::ffp(1e-2))).chain(
            RayMethod::ALL
                .iter()
                .map(|&m| (LiveMethod::Ray(m), Method::ray(m))),
        );
        for (live, method) in methods {
            let mut renderer = Renderer::prepare(
                Arc::clone(&volume),
                method,
                &Limits::system(),
                &Control::none(),
            )
            .unwrap();
            for asked in [full_cue(), Cue::depth(0.6), Cue::none()] {
                let (kept, note) = renders(live, &asked);
                let view = View::new(r, lattice);
                let image = renderer.render(&view.with_cue(kept));
                assert!(
                    image.is_ok(),
                    "{}: {kept:?} refused: {:?}",
                    live.name(),
                    image.err()
                );
                let whole = renderer.render(&view.with_cue(asked));
                assert_eq!(
                    note.is_some(),
                    whole.is_err(),
                    "{}: {asked:?}, note {note:?}",
                    live.name()
                );
                if note.is_none() {
                    assert_eq!(kept, asked);
                }
            }
        }
    }

    #[test]
    fn a_light_drag_moves_its_source_with_the_pointer() {
        let d = default_direction();
        // The source, -L, is at the upper left in front; a drag to the right moves it right, so
        // the light travels less to the right.
        let moved = light_dragged(d, [0.0, 0.0], [0.4, 0.0]);
        assert!(
            moved[0] < d[0] && (moved[1] - d[1]).abs() < 1e-12,
            "{moved:?}"
        );
        let n: f64 = moved.iter().map(|x| x * x).sum();
        assert!((n - 1.0).abs() < 1e-12);
        let still = light_dragged(d, [0.2, 0.1], [0.2, 0.1]);
        assert!((0..3).all(|a| (still[a] - d[a]).abs() < 1e-15), "{still:?}");
    }

    #[test]
    fn the_status_says_what_is_on() {
        assert_eq!(describe(&Cue::none()), None);
        assert_eq!(
            describe(&Cue::depth(0.7)).as_deref(),
            Some("depth cue 0.70")
        );
        assert_eq!(
            describe(&full_cue()).as_deref(),
            Some("depth cue 0.60 · light (0.58, 0.58, 0.58) 1.00 mm")
        );
    }
}
