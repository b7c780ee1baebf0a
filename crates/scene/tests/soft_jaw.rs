//! The soft-jaw law against the fit's values (no physics: the scene's pads
//! following it are tested in `grasper`).

use scene::{soft_jaw_compression_m, soft_jaw_force_n, soft_jaw_stiffness_n_m, zero_root_mm};

#[test]
fn soft_jaw_law_matches_design_values() {
    // Zero root about -7.3 mm at 2.5 psi; force 0 at zero compression.
    assert!((zero_root_mm(2.5) + 7.3006).abs() < 1e-3);
    assert_eq!(soft_jaw_force_n(2.5, 0.0), 0.0);
    assert_eq!(soft_jaw_force_n(2.5, -0.001), 0.0);
    assert_eq!(soft_jaw_force_n(2.5, f64::NAN), 0.0);
    // Slope about 1.03 N/mm at 2.5 psi, rising with pressure.
    let k = [1.5, 2.5, 3.5].map(soft_jaw_stiffness_n_m);
    assert!((k[1] - 1031.9).abs() < 1.0, "{k:?}");
    assert!(k[0] < k[1] && k[1] < k[2]);
    // F(2.5 psi, 5 mm) = (b5 P^b4 + b0)(b1^5 x^2 + b2^2.5 x + b3) at x = -2.3006 mm: 5.166 N.
    assert!((soft_jaw_force_n(2.5, 0.005) - 5.1658).abs() < 1e-3);
    for p in [1.5, 2.5, 3.5] {
        for f in [0.3, 3.0, 15.0] {
            let d = soft_jaw_compression_m(p, f);
            assert!((soft_jaw_force_n(p, d) - f).abs() < 1e-9, "P {p} F {f}");
        }
    }
}
