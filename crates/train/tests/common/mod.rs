//! Shared by the integration tests: a small deterministic generator and
//! the finite-difference derivative the gradient checks compare with.

use train::params::{project, ParamId, ParamKind};

/// A small deterministic generator (SplitMix64) for test networks and data.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    #[allow(dead_code)]
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

/// The derivative at `p0` of parameter `id`'s loss `at(d)` (the loss at
/// `p0 + d`), Richardson-extrapolated from step sizes e and e/2 (e = 1e-5
/// of the value, of 0.01 s for a tau: the loss varies with tau on the
/// scale of dt); None when the two differ (a clip pattern or a rectified
/// synapse switching within the step; 1e-10 absolute is the rounding of
/// the loss over e). At a range boundary (tau = 0, v = 0, g = 0) the
/// one-sided derivative, from the quadratic through p0 + e, p0 + 2e,
/// p0 + 3e (not p0 itself: at v = 0 the engine takes its exact g = 1
/// path, whose rounding differs); elsewhere the central difference. Both
/// err as e^2.
pub fn finite_difference(id: ParamId, p0: f64, at: impl Fn(f64) -> f64) -> Option<f64> {
    let on_edge = project(id.kind, p0 - 1e-3) != p0 - 1e-3;
    let fd = |e: f64| {
        if on_edge {
            (-2.5 * at(e) + 4.0 * at(2.0 * e) - 1.5 * at(3.0 * e)) / e
        } else {
            (at(e) - at(-e)) / (2.0 * e)
        }
    };
    let floor = if id.kind == ParamKind::Tau { 0.01 } else { 1.0 };
    let e = 1e-5 * p0.abs().max(floor);
    let (f1, f2) = (fd(e), fd(e / 2.0));
    let scale = f1.abs().max(f2.abs()).max(1e-8);
    if (f1 - f2).abs() > 1e-7 * scale + 1e-10 {
        return None;
    }
    Some((4.0 * f2 - f1) / 3.0)
}
