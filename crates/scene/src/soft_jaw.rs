//! The soft-jaw force law (docs/scene.md): pad contact force (N) versus pad
//! compression (m) at pad pressure P (psi), fitted to the real jaw.
//!
//! This module is pure math (no physics engine). The scene in `grasper::Env`
//! makes each jaw's position servo follow this law.

/// Fit coefficients `b0..b5` of `F(P, x) = (b5 P^b4 + b0)(b1^(2P) x^2 + b2^P x + b3)`,
/// x in mm, F in N.
const B: [f64; 6] = [0.0416, 0.1791, 0.8912, 5.4641, 1.0647, 0.5050];

/// The law at one pressure, its pressure terms evaluated once (the scene
/// evaluates it for every jaw at every step). Every function of this module
/// goes through it, so the cached and the direct forms are the same
/// arithmetic, bit for bit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftJawLaw {
    pressure_psi: f64,
    /// Pressure gain `b5 P^b4 + b0`.
    gain: f64,
    /// Quadratic coefficients in x (mm): `b1^(2P)`, `b2^P`, `b3`.
    a: f64,
    b: f64,
    c: f64,
    /// The zero of the law nearest to the origin (mm).
    zero_root_mm: f64,
}

impl SoftJawLaw {
    pub fn new(pressure_psi: f64) -> SoftJawLaw {
        let p = pressure_psi;
        let (a, b, c) = (B[1].powf(2.0 * p), B[2].powf(p), B[3]);
        let disc = (b * b - 4.0 * a * c).max(0.0);
        SoftJawLaw {
            pressure_psi,
            gain: B[5] * p.powf(B[4]) + B[0],
            a,
            b,
            c,
            // Numerically stable form of the root with the smaller magnitude.
            zero_root_mm: -2.0 * c / (b + disc.sqrt()),
        }
    }

    /// The fitted law itself: force (N) at abscissa `x_mm` (mm, not shifted).
    fn law_n(&self, x_mm: f64) -> f64 {
        self.gain * (self.a * x_mm * x_mm + self.b * x_mm + self.c)
    }

    /// See [`soft_jaw_force_n`].
    pub fn force_n(&self, compression_m: f64) -> f64 {
        if !(compression_m.is_finite() && compression_m > 0.0 && self.pressure_psi.is_finite()) {
            return 0.0;
        }
        let x_mm = self.zero_root_mm + compression_m * 1000.0;
        self.law_n(x_mm).max(0.0)
    }

    /// See [`soft_jaw_stiffness_n_m`].
    pub fn stiffness_n_m(&self) -> f64 {
        self.gain * (2.0 * self.a * self.zero_root_mm + self.b) * 1000.0
    }

    /// See [`soft_jaw_secant_stiffness_n_m`].
    pub fn secant_stiffness_n_m(&self, compression_m: f64) -> f64 {
        let d = compression_m.abs();
        if d < 1e-6 {
            self.stiffness_n_m()
        } else {
            self.force_n(d) / d
        }
    }
}

/// The zero of the law nearest to the origin (mm): about -7.3 mm at 2.5 psi.
/// Zero compression of the pad maps to this abscissa.
pub fn zero_root_mm(pressure_psi: f64) -> f64 {
    SoftJawLaw::new(pressure_psi).zero_root_mm
}

/// Pad contact force (N) at pressure `pressure_psi` (psi) and compression
/// `compression_m` (m, measured from the law's zero root). 0 for compression
/// <= 0 or a non-finite input.
///
/// At 2.5 psi the slope is about 1.03 N/mm; at 1.5 psi 0.63 N/mm, at 3.5 psi 1.31 N/mm.
pub fn soft_jaw_force_n(pressure_psi: f64, compression_m: f64) -> f64 {
    SoftJawLaw::new(pressure_psi).force_n(compression_m)
}

/// Pad stiffness at zero compression (N/m) at `pressure_psi` (psi).
pub fn soft_jaw_stiffness_n_m(pressure_psi: f64) -> f64 {
    SoftJawLaw::new(pressure_psi).stiffness_n_m()
}

/// Secant stiffness `F(d) / d` (N/m) at compression `compression_m` (m):
/// the spring constant that gives exactly the law's force at this compression.
/// Falls back to the zero-compression stiffness for |d| < 1 µm.
pub fn soft_jaw_secant_stiffness_n_m(pressure_psi: f64, compression_m: f64) -> f64 {
    SoftJawLaw::new(pressure_psi).secant_stiffness_n_m(compression_m)
}

/// Compression (m) at which the pad force equals `force_n` (N) at `pressure_psi`
/// (psi): the inverse of [`soft_jaw_force_n`]. 0 for force <= 0.
pub fn soft_jaw_compression_m(pressure_psi: f64, force_n: f64) -> f64 {
    if !(force_n.is_finite() && force_n > 0.0) {
        return 0.0;
    }
    let law = SoftJawLaw::new(pressure_psi);
    let (a, b) = (law.a, law.b);
    // Solve a x^2 + b x + (c - F/gain) = 0 for the root on the rising branch.
    let c2 = law.c - force_n / law.gain;
    let disc = (b * b - 4.0 * a * c2).max(0.0);
    let x_mm = -2.0 * c2 / (b + disc.sqrt());
    ((x_mm - law.zero_root_mm) / 1000.0).max(0.0)
}
