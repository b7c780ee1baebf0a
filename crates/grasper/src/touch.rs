//! Touch beyond the pads (docs/scene.md, "Touch sensors"): contact sensors
//! on each jaw's top and outer faces, a scene option (`touch_sensors` = 1;
//! off by default, when nothing here runs and nothing is drawn). The pad
//! sensors read the radial force on a jaw's inner face; these read what
//! the pads cannot: the vertical force of a jaw pressed onto an object's
//! top (the paper's Fig. 7 failure, "the jaws made contact with the object
//! ... stuck on top") and the inward force of an object against a jaw's
//! outer face. Sensed like the pads: the physics force plus Gaussian noise
//! (`touch_noise_n`, a stream of its own so the gantry sensor's draws are
//! unchanged), clipped to [0, `jaw_max_force_n`].

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rapier3d::prelude::*;

use scene::SceneParams;

/// Readings per jaw: top faces of jaws 1-3, then outer faces of jaws 1-3.
pub const TOUCH_READINGS: usize = 6;

/// The forces (N) on each jaw's top and outer faces from its contact with
/// the object, from the solver's normal impulses: the contact normal's
/// upward component on the jaw (the object below it pushes it up) and its
/// inward radial component (the object outside it pushes it in). `radials`
/// are the jaws' outward unit vectors.
pub(crate) fn touch_forces_n(
    narrow_phase: &NarrowPhase,
    jaws: &[ColliderHandle; 3],
    object: ColliderHandle,
    radials: &[Vec3; 3],
    inv_dt: f64,
) -> [f64; TOUCH_READINGS] {
    let mut out = [0.0; TOUCH_READINGS];
    for (i, &jaw) in jaws.iter().enumerate() {
        let Some(pair) = narrow_phase.contact_pair(jaw, object) else {
            continue;
        };
        // The manifold normal points from collider1 into collider2; the
        // force on the jaw points from the object into the jaw.
        let sign: f32 = if pair.collider1 == jaw { -1.0 } else { 1.0 };
        let (mut up, mut inward) = (0.0_f32, 0.0_f32);
        for m in pair.manifolds() {
            let total: f32 = m.points.iter().map(|p| p.data.impulse).sum();
            let on_jaw = sign * m.data.normal;
            up += on_jaw.z.max(0.0) * total;
            inward += (-on_jaw.dot(radials[i])).max(0.0) * total;
        }
        out[i] = f64::from(up) * inv_dt;
        out[3 + i] = f64::from(inward) * inv_dt;
    }
    out
}

/// The sensors' noise: its own stream, seeded from the reset's seed.
#[derive(Debug, Clone)]
pub(crate) struct TouchNoise {
    rng: ChaCha8Rng,
    noise: Option<Normal<f64>>,
}

impl TouchNoise {
    /// The noise of `p`'s sensors after a reset with `seed`.
    pub(crate) fn new(p: &SceneParams, seed: u64) -> TouchNoise {
        TouchNoise {
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x7011_c45e_0000_0001),
            noise: (p.touch_noise_n > 0.0)
                .then(|| Normal::new(0.0, p.touch_noise_n).ok())
                .flatten(),
        }
    }

    /// The sensed readings of the true forces `f` (N): plus noise, clipped
    /// to the jaw's force range.
    pub(crate) fn sense(
        &mut self,
        f: &[f64; TOUCH_READINGS],
        limit_n: f64,
    ) -> [f64; TOUCH_READINGS] {
        f.map(|v| {
            let n = self.noise.map_or(0.0, |d| d.sample(&mut self.rng));
            (v + n).clamp(0.0, limit_n)
        })
    }
}
